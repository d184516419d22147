"""
The sensor between the arm and the controller: seeded noise and encoder quantisation.

A real arm's controller reads its joints through encoders and a velocity estimate. The
`Sensor` adds to the state the controller sees (never to the plant's own state) white
Gaussian noise of standard deviation ``noise_q`` (rad) and ``noise_qd`` (rad/s), drawn from
``numpy.random.default_rng(seed)`` for the whole batch at once (the same seed gives the same
noise), and rounds the measured angle to the encoder's resolution ``quantum_q`` (rad per
count; noise first, then the rounding, as a shaft that jitters over an encoder's edges).
All zero by default: the controller then sees the plant's state exactly.
"""

from dataclasses import asdict, dataclass

import numba
import numpy as np

from puma_fuzzy_ctc.errors import UserError

__all__ = ['Sensor', 'measure']


@dataclass(frozen=True)
class Sensor:
    """
    What the controller's measurement adds to the state.

    Parameters
    ----------
    noise_q, noise_qd : float
        Standard deviation of the white noise on the measured q (rad) and q' (rad/s).
    quantum_q : float
        Encoder resolution, rad per count (0: none).
    seed : int
        Seed of the noise.

    """

    noise_q: float = 0.0
    noise_qd: float = 0.0
    quantum_q: float = 0.0
    seed: int = 0

    def __post_init__(self):
        """Check every field (one-line `UserError` naming it)."""
        for name in ('noise_q', 'noise_qd', 'quantum_q'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and 0.0 <= value < float('inf')):
                raise UserError(f'sensor {name} must be a finite number >= 0; got {value!r}')
            object.__setattr__(self, name, float(value))
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise UserError(f'sensor seed must be an integer >= 0; got {self.seed!r}')

    @property
    def noisy(self):
        """Whether the sensor adds noise."""
        return self.noise_q > 0.0 or self.noise_qd > 0.0

    def noise(self, n, n_time):
        """
        Return the noise of ``n`` runs of ``n_time`` ticks, shape (n, n_time, 6).

        Columns: q (3), then q' (3). Shape (0, 0, 6) when the sensor has no noise, which
        the compiled loop reads as "none".
        """
        if not self.noisy:
            return np.zeros((0, 0, 6))
        scale = np.array([self.noise_q] * 3 + [self.noise_qd] * 3)
        return np.random.default_rng(self.seed).standard_normal((n, n_time, 6)) * scale

    def to_dict(self):
        """Return the settings, for a run's settings record."""
        return asdict(self)


@numba.njit(cache=True, nogil=True)
def measure(x, noise, b, k, quantum, q_out, qd_out):
    """Write what run ``b``'s sensor reads of the state ``x`` at tick ``k`` into q/qd_out."""
    for j in range(3):
        q_out[j], qd_out[j] = x[j], x[3 + j]
    if noise.shape[0] > 0:
        for j in range(3):
            q_out[j] += noise[b, k, j]
            qd_out[j] += noise[b, k, 3 + j]
    if quantum > 0.0:
        for j in range(3):
            q_out[j] = np.round(q_out[j] / quantum) * quantum

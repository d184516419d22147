"""
A real arm's additions to the model, read from a params file: friction, sensor, delay, payload.

``config/puma560_real_arm.yaml`` is the documented PUMA-560 set (its sources are in the
file and docs/drive.md). `RealArm` turns such a file into the options `simulate` takes:
a `Drive` with the friction and command delay, a `Sensor`, and the payload a
`MujocoEngine` carries (the closed form has no payload: its constants are fitted).
"""

from dataclasses import dataclass, field, replace
from pathlib import Path

import yaml

from puma_fuzzy_ctc.errors import UserError, yaml_problem
from puma_fuzzy_ctc.resources import config_path
from puma_fuzzy_ctc.simulation.drive import Drive
from puma_fuzzy_ctc.simulation.sensor import Sensor

__all__ = ['RealArm', 'load_real_arm', 'DEFAULT_REAL_ARM']

DEFAULT_REAL_ARM = 'puma560_real_arm'
_FRICTION = ('viscous', 'coulomb_pos', 'coulomb_neg')
_SENSOR = ('noise_q', 'noise_qd', 'quantum_q')


@dataclass(frozen=True)
class RealArm:
    """
    What a real arm adds: friction per joint, sensor, command delay (ticks), payload (kg).

    ``friction`` maps `_FRICTION` names to 3 floats; ``sensor`` maps `_SENSOR` names to
    floats. All zero by default.
    """

    friction: dict = field(default_factory=dict)
    sensor: dict = field(default_factory=dict)
    delay: int = 0
    payload: float = 0.0
    source: str = ''

    def drive(self, base=None, friction=True, delay=True):
        """Return ``base`` (default `Drive()`) with this arm's friction and/or delay."""
        base = Drive() if base is None else base
        kw = dict(self.friction) if friction else {}
        if delay:
            kw['delay'] = self.delay
        return replace(base, **kw)

    def make_sensor(self, seed=0):
        """Return the `Sensor` of this arm with the noise seed ``seed``."""
        return Sensor(seed=seed, **self.sensor)

    def to_dict(self):
        """Return the settings, for a run's settings record."""
        return {'friction': {k: list(v) for k, v in self.friction.items()},
                'sensor': dict(self.sensor), 'delay': self.delay, 'payload': self.payload,
                'source': self.source}


def load_real_arm(name=DEFAULT_REAL_ARM):
    """
    Read a real-arm params file (a name in ``config/`` or a path).

    Raises
    ------
    UserError
        One line naming the file and the problem (missing, not YAML, unknown key, a
        friction entry that is not 3 numbers >= 0).

    """
    path = Path(name) if str(name).endswith(('.yaml', '.yml')) else config_path(f'{name}.yaml')
    try:
        data = yaml.safe_load(path.read_text())
    except OSError:
        raise UserError(f'cannot read the real-arm file {path}; give a file of config/ '
                        f'(e.g. {DEFAULT_REAL_ARM}) or a path') from None
    except yaml.YAMLError as exc:
        raise UserError(yaml_problem(f'real-arm file {str(path)!r}', exc)) from None
    if not isinstance(data, dict):
        raise UserError(f'{path}: expected a mapping with friction, sensor, delay, payload')
    unknown = set(data) - {'friction', 'sensor', 'delay', 'payload'}
    friction, sensor = data.get('friction') or {}, data.get('sensor') or {}
    unknown |= (set(friction) - set(_FRICTION)) | (set(sensor) - set(_SENSOR))
    if unknown:
        raise UserError(f'{path}: unknown key(s) {sorted(unknown)}; known: friction '
                        f'{list(_FRICTION)}, sensor {list(_SENSOR)}, delay, payload')
    arm = RealArm({k: tuple(v) for k, v in friction.items()}, dict(sensor),
                  data.get('delay', 0), float(data.get('payload', 0.0)), str(path))
    try:
        arm.drive()
        arm.make_sensor()
    except UserError as exc:
        raise UserError(f'{path}: {exc}') from None
    if not arm.payload >= 0:
        raise UserError(f'{path}: payload must be >= 0 kg; got {arm.payload}')
    return arm

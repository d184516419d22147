"""
Step and ramp reference trajectories with consistent q_d, q_d', q_d''.

A reference is a piecewise-linear position profile per joint, given by knots
``(times[k], positions[k])``. Two knots at the same time encode a jump (a step). Sampling is
right-continuous: at a jump time the value after the jump is returned. Between knots the
velocity is the segment's slope and the acceleration is zero (the impulses of a step's or a
ramp's corners are not represented, as the paper's step and ramp inputs do not have them).

The same knots travel in a ``trajectory_msgs/JointTrajectory`` from the reference node to
the controller, which samples them with this module, so the ROS graph and the offline
simulation see the same reference.
"""

import bisect
from dataclasses import dataclass, field

import numpy as np
import yaml

from puma_fuzzy_ctc.resources import config_path
from puma_fuzzy_ctc.errors import UserError, yaml_problem
from puma_fuzzy_ctc.model.arrays import joint_vector

__all__ = ['Reference', 'step', 'ramp', 'anchored', 'Scenario', 'load_scenario',
           'scenario_names', 'SCENARIO_KINDS']

SCENARIO_KINDS = ('step', 'ramp')
_ZERO3 = (0.0, 0.0, 0.0)


def _vec3(name, value):
    return joint_vector(name, value)


def _number(name, spec, key, default):
    """
    Return ``spec[key]`` (or ``default``) as a float, naming the scenario in errors.

    Range checks (finite, > 0, ordered) are the caller's, which knows the bounds.

    Raises
    ------
    UserError
        The value is not a number (text, a list, a mapping, a boolean).

    """
    value = spec.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise UserError(f'scenario {name!r}: {key} must be a number; got {value!r}')
    return float(value)


class Reference:
    """
    Piecewise-linear joint reference.

    Parameters
    ----------
    times : array_like, shape (K,)
        Knot times, s, non-decreasing; at most two knots share a time (a jump).
    positions : array_like, shape (K, 3)
        Joint positions at the knots, rad. Before the first knot the first position holds;
        after the last knot the last position holds.

    """

    def __init__(self, times, positions):
        t = np.asarray(times, dtype=float)
        p = np.asarray(positions, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise UserError(f'times must be a non-empty 1-D array; got shape {t.shape}')
        if p.shape != (t.size, 3):
            raise UserError(f'positions must have shape ({t.size}, 3); got {p.shape}')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise UserError('reference times and positions must be finite')
        if np.any(np.diff(t) < 0):
            raise UserError('reference knot times must be non-decreasing')
        if t.size > 2 and np.any((t[2:] == t[1:-1]) & (t[1:-1] == t[:-2])):
            raise UserError('at most two reference knots may share a time')
        self.times = t
        self.positions = p
        self._knots = None

    def sample(self, t):
        """
        Return ``(q_d, q_d', q_d'')`` at times ``t``.

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times, s.

        Returns
        -------
        tuple of ndarray, each shape (3,) for scalar ``t`` or (T, 3)

        """
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        kt, kp = self.times, self.positions
        # Right-continuous segment index: the last knot with time <= t.
        idx = np.searchsorted(kt, ts, side='right') - 1
        q = np.empty((ts.size, 3))
        qd = np.zeros((ts.size, 3))
        before = idx < 0
        after = idx >= kt.size - 1
        q[before] = kp[0]
        q[after & ~before] = kp[-1]
        mid = ~before & ~after
        if np.any(mid):
            k = idx[mid]
            dt = kt[k + 1] - kt[k]
            slope = (kp[k + 1] - kp[k]) / dt[:, None]
            q[mid] = kp[k] + slope * (ts[mid] - kt[k])[:, None]
            qd[mid] = slope
        qdd = np.zeros_like(q)
        if np.ndim(t) == 0:
            return q[0], qd[0], qdd[0]
        return q, qd, qdd

    def at(self, t):
        """
        Return ``(q_d, q_d', q_d'')`` at one time ``t`` as three 3-tuples (fast path).

        The same values as ``sample(t)`` (same segment rule, same arithmetic) without
        numpy's per-call overhead (about 2 us instead of 80 us): the controller node calls it
        on every 1 kHz tick.
        """
        if self._knots is None:
            self._knots = (self.times.tolist(), self.positions.tolist())
        kt, kp = self._knots
        k = bisect.bisect_right(kt, t) - 1
        if k < 0:
            return tuple(kp[0]), _ZERO3, _ZERO3
        if k >= len(kt) - 1:
            return tuple(kp[-1]), _ZERO3, _ZERO3
        p0, p1 = kp[k], kp[k + 1]
        dt = kt[k + 1] - kt[k]
        s = t - kt[k]
        v = ((p1[0] - p0[0]) / dt, (p1[1] - p0[1]) / dt, (p1[2] - p0[2]) / dt)
        return (p0[0] + v[0] * s, p0[1] + v[1] * s, p0[2] + v[2] * s), v, _ZERO3

    def to_dict(self):
        """Knots as plain lists (for JSON/YAML outputs)."""
        return {'times': self.times.tolist(), 'positions': self.positions.tolist()}


def step(start, target, t_step=0.0):
    """Step from ``start`` to ``target`` (rad, per joint) at time ``t_step`` (s)."""
    start, target = _vec3('start', start), _vec3('target', target)
    if t_step < 0:
        raise UserError(f't_step must be >= 0; got {t_step}')
    if t_step == 0.0:
        return Reference([0.0], [target])
    return Reference([0.0, t_step, t_step], [start, start, target])


def ramp(start, rate, t_start=0.0, t_end=1.0):
    """Ramp from ``start`` at ``rate`` (rad/s per joint) over [t_start, t_end], then hold."""
    start, rate = _vec3('start', start), _vec3('rate', rate)
    if not 0.0 <= t_start < t_end:
        raise UserError(f'ramp needs 0 <= t_start < t_end; got t_start={t_start}, '
                        f't_end={t_end}')
    end = start + rate * (t_end - t_start)
    return Reference([t_start, t_end], [start, end])


def anchored(reference, q_measured):
    """
    Return ``reference`` started from the measured pose when its first knot is after t = 0.

    joint_trajectory_controller's convention: a trajectory whose first point has
    ``time_from_start`` > 0 starts from the current state, interpolated to that point. Here
    the knot ``(0, q_measured)`` is put before the first one, so the reference moves
    linearly from where the arm is to the first point; a reference starting at t = 0 is
    returned as it is (it says where the arm must be from the start).

    Parameters
    ----------
    reference : Reference
        The trajectory as received.
    q_measured : array_like, shape (3,)
        The state's positions when the trajectory is taken up, rad (model angles).

    Returns
    -------
    Reference

    """
    if reference.times[0] <= 0.0:
        return reference
    q = _vec3('measured position', q_measured)
    return Reference(np.concatenate([[0.0], reference.times]),
                     np.vstack([q, reference.positions]))


@dataclass(frozen=True)
class Scenario:
    """
    A named reference scenario: the reference, start pose and duration.

    Attributes
    ----------
    name : str
    kind : {'step', 'ramp'}
    settings : dict
        Every setting the scenario was built from (written into every result).
    reference : Reference
    q0 : ndarray, shape (3,)
        Start pose of the plant, rad (the arm starts at rest).
    duration : float
        Run length, s.

    """

    name: str
    kind: str
    settings: dict
    reference: Reference = field(repr=False)
    q0: np.ndarray = field(repr=False)
    duration: float = 5.0

    @classmethod
    def from_dict(cls, name, spec):
        """Build a scenario from a mapping (a ``scenarios.yaml`` entry)."""
        if not isinstance(spec, dict):
            raise UserError(f'scenario {name!r} must be a mapping; got {spec!r}')
        kind = spec.get('kind')
        if kind not in SCENARIO_KINDS:
            raise UserError(f'scenario {name!r}: kind must be one of {list(SCENARIO_KINDS)}; '
                            f'got {kind!r}')
        allowed = {'step': {'kind', 'start', 'target', 't_step', 'duration', 'description'},
                   'ramp': {'kind', 'start', 'rate', 't_start', 't_end', 'duration',
                            'description'}}[kind]
        unknown = sorted(set(map(str, spec)) - allowed)
        if unknown:
            raise UserError(f'scenario {name!r}: unknown keys {unknown}; allowed: '
                            f'{sorted(allowed)}')
        duration = _number(name, spec, 'duration', 5.0)
        if not (np.isfinite(duration) and duration > 0):
            raise UserError(f'scenario {name!r}: duration must be > 0; got {duration}')
        start = _vec3(f'scenario {name!r} start', spec.get('start', 0.0))
        if kind == 'step':
            ref = step(start, spec.get('target', 1.0), _number(name, spec, 't_step', 0.0))
        else:
            ref = ramp(start, spec.get('rate', 0.5), _number(name, spec, 't_start', 0.0),
                       _number(name, spec, 't_end', 2.0))
        settings = {k: (np.asarray(v).tolist() if isinstance(v, (list, tuple, np.ndarray))
                        else v) for k, v in spec.items()}
        settings['duration'] = duration
        return cls(name, kind, settings, ref, start, duration)

    def to_dict(self):
        """Return the settings and knots, for writing into results."""
        return {'name': self.name, **self.settings, 'q0': self.q0.tolist(),
                'knots': self.reference.to_dict()}


def _scenario_file(path=None):
    path = config_path('scenarios.yaml') if path is None else path
    try:
        with open(path) as fh:
            data = yaml.safe_load(fh)
    except OSError as exc:
        raise UserError(f'cannot read scenario file {str(path)!r}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise UserError(yaml_problem(f'scenario file {str(path)!r}', exc)) from None
    if not isinstance(data, dict) or not isinstance(data.get('scenarios'), dict):
        raise UserError(f'scenario file {str(path)!r} needs a "scenarios" mapping')
    # YAML reads ``1:`` as an int key: scenarios are named by text (as on the command line).
    return {str(k): v for k, v in data['scenarios'].items()}


def scenario_names(path=None):
    """Names of the scenarios in ``config/scenarios.yaml`` (or ``path``)."""
    return sorted(_scenario_file(path))


def load_scenario(name, path=None, duration=None):
    """
    Load scenario ``name`` from ``config/scenarios.yaml`` or the YAML file ``path``.

    ``duration`` overrides the file's run length when given.
    """
    path = config_path('scenarios.yaml') if path is None else path
    scenarios = _scenario_file(path)
    if name not in scenarios:
        raise UserError(f'unknown scenario {name!r}; choose one of {sorted(scenarios)}')
    spec = scenarios[name]
    if not isinstance(spec, dict):
        raise UserError(f'scenario {name!r} in {str(path)!r} '
                        f'must be a mapping (kind, start, ...); got {spec!r}')
    spec = dict(spec)
    if duration is not None:
        spec['duration'] = duration
    return Scenario.from_dict(name, spec)

"""
An approach from where the arm stands to a target: time-synchronised trapezoids as knots.

A real arm is wherever it was left, not at a scenario's start pose. Stepping the reference
to the target the moment the controller activates asks for the peak torques at once (the
step scenario from rest: 97.6 / 186.4 / 89.4 N m). `plan_approach` instead moves every
joint from the measured pose to the target on a trapezoidal velocity profile (accelerate,
cruise, decelerate) within `APPROACH_SPEED_FRACTION` of the joint speed limits of
`puma_fuzzy_ctc.model.limits` (the URDF's ``<limit velocity>``) and an acceleration bound
(`DEFAULT_APPROACH_ACCELERATION`). The joints are time-synchronised: the slowest joint sets
the duration, the others lower their cruise speed so that all start and arrive together.

The plan is a `Reference` (piecewise-linear knots, the form the trajectory message carries),
sampled from the exact profiles at `KNOT_SPACING` and at every phase boundary. Between two
knots the speed is the profile's mean over the interval, so it never exceeds the cruise
speed; the change of speed between two segments, divided by their mean length, is the
profile's acceleration there, so the discrete acceleration never exceeds the bound either.
There are no step knots (no two knots share a time).

`approach_knots` drops the plan's first knot, so that the trajectory's first point has
``time_from_start`` > 0: joint_trajectory_controller's convention (and ours, the
controller's `puma_fuzzy_ctc.control.reference.anchored`) then starts it from the state
measured when the controller takes it up.
"""

import math

import numpy as np

from puma_fuzzy_ctc.control.reference import Reference
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.arrays import joint_vector
from puma_fuzzy_ctc.model.limits import VELOCITY_LIMITS

__all__ = ['plan_approach', 'approach_knots', 'approach_duration', 'trapezoid',
           'APPROACH_SPEED_FRACTION', 'DEFAULT_APPROACH_ACCELERATION', 'KNOT_SPACING']

#: Cruise speed bound of an approach, as a fraction of each joint's speed limit (issue 20:
#: half the URDF's velocity limits, 0.96 / 0.755 / 1.2 rad/s).
APPROACH_SPEED_FRACTION = 0.5
#: Acceleration bound of an approach, rad/s^2, every joint. With the PUMA-560's largest
#: diagonal inertias (rotors included, about 5 kg m^2 on joint 2, docs/urdf.md) this asks
#: at most about 5 N m above the gravity hold, under 6 % of any joint's torque limit: an
#: approach is a gentle move, and its torque is mostly the hold the arm needs anyway.
DEFAULT_APPROACH_ACCELERATION = 1.0
#: Largest time between two knots of a plan, s (a 3 s approach: 151 knots, 7 kB).
KNOT_SPACING = 0.02
#: At most this many knots: the plan's spacing grows for a very long approach (the
#: controller refuses a trajectory over 1000 points, control/gate.py).
_MAX_KNOTS = 500


def _min_time(distance, speed, accel):
    """Shortest time of a rest-to-rest move of ``distance`` within ``speed``, ``accel``."""
    if distance * accel >= speed * speed:  # reaches the cruise speed
        return distance / speed + speed / accel
    return 2.0 * math.sqrt(distance / accel)


def trapezoid(distance, duration, accel):
    """
    Return ``(cruise speed, ramp time)`` of the rest-to-rest move of ``distance`` in ``duration``.

    The profile accelerates at ``accel`` for the ramp time, cruises, and decelerates at
    ``accel``: ``distance = v (duration - v / accel)``, the smaller root (the slowest
    cruise that arrives in time). ``duration`` must be at least the shortest time,
    ``2 sqrt(distance / accel)``.
    """
    if distance <= 0.0:
        return 0.0, 0.0
    disc = max(accel * accel * duration * duration - 4.0 * accel * distance, 0.0)
    speed = (accel * duration - math.sqrt(disc)) / 2.0
    return speed, speed / accel


def _profile(t, distance, duration, speed, ramp):
    """Distance travelled at times ``t`` along the trapezoid (``speed``, ``ramp``)."""
    t = np.clip(t, 0.0, duration)
    if distance <= 0.0:
        return np.zeros_like(t)
    accel = speed / ramp
    up = 0.5 * accel * t * t
    cruise = 0.5 * speed * ramp + speed * (t - ramp)
    down = distance - 0.5 * accel * (duration - t) ** 2
    return np.where(t < ramp, up, np.where(t <= duration - ramp, cruise, down))


def _bounds(speed_fraction, accel):
    if not (0.0 < speed_fraction <= 1.0):
        raise UserError(f'approach speed fraction must be in (0, 1]; got {speed_fraction}')
    if not (math.isfinite(accel) and accel > 0.0):
        raise UserError(f'approach acceleration must be > 0 rad/s^2; got {accel}')
    return np.asarray(VELOCITY_LIMITS, dtype=float) * speed_fraction


def approach_duration(start, target, accel=DEFAULT_APPROACH_ACCELERATION,
                      speed_fraction=APPROACH_SPEED_FRACTION):
    """Planned duration of the approach from ``start`` to ``target``, s (the slowest joint)."""
    start, target = joint_vector('start', start), joint_vector('target', target)
    speeds = _bounds(speed_fraction, accel)
    dist = np.abs(target - start)
    return max(_min_time(d, v, accel) for d, v in zip(dist.tolist(), speeds.tolist()))


def plan_approach(start, target, accel=DEFAULT_APPROACH_ACCELERATION,
                  speed_fraction=APPROACH_SPEED_FRACTION):
    """
    Return the approach from ``start`` to ``target`` as a `Reference` (module docstring).

    Parameters
    ----------
    start, target : array_like, shape (3,)
        Measured pose and goal, rad (model angles).
    accel : float
        Acceleration bound, rad/s^2, every joint.
    speed_fraction : float
        Cruise speed bound as a fraction of the joint speed limits.

    Returns
    -------
    Reference
        Knots from ``(0, start)`` to ``(duration, target)``, then the target holds. A move
        of zero length is the two knots ``(0, target)``, ``(KNOT_SPACING, target)``.

    """
    start, target = joint_vector('start', start), joint_vector('target', target)
    duration = approach_duration(start, target, accel, speed_fraction)
    if duration <= 0.0:
        return Reference([0.0, KNOT_SPACING], [target, target])
    dist = np.abs(target - start)
    shapes = [trapezoid(d, duration, accel) for d in dist.tolist()]
    n = max(2, math.ceil(duration / KNOT_SPACING) + 1)
    n = min(n, _MAX_KNOTS - 2 * len(shapes))
    times = set(np.linspace(0.0, duration, n).tolist())
    times |= {r for _, r in shapes} | {duration - r for _, r in shapes}
    times = np.array(sorted(times))
    # phase boundaries that fall within 1 us of a grid knot would make a needlessly short
    # segment: keep the first of such a pair
    times = times[np.concatenate([[True], np.diff(times) > 1e-6])]
    times[-1] = duration
    cols = [_profile(times, d, duration, v, r) for d, (v, r) in zip(dist.tolist(), shapes)]
    positions = start + np.sign(target - start) * np.stack(cols, axis=1)
    positions[-1] = target
    return Reference(times, positions)


def approach_knots(plan):
    """Return ``plan`` without its first knot: a trajectory whose first point is at t > 0."""
    if plan.times.size < 2 or plan.times[1] <= 0.0:
        raise UserError('an approach needs a second knot after t = 0')
    return Reference(plan.times[1:], plan.positions[1:])

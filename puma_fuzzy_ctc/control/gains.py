"""
Per-joint gains of the control laws: the `Gains` record, its defaults and gains files.

For ``pd`` Kp and Kd are the PD gains (Ku unused); for the fuzzy modes Kp and Kd scale the
error and its rate onto the fuzzy universe and Ku scales the fuzzy output. Tuned gains are
data: a YAML file (the tuner's output) read by `load_gains`.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from puma_fuzzy_ctc.control.modes import mode_code
from puma_fuzzy_ctc.errors import UserError, yaml_problem
from puma_fuzzy_ctc.model.arrays import joint_vector

__all__ = ['Gains', 'default_gains', 'load_gains', 'fuzzy_output_scaling', 'MAX_GAIN',
           'PD_KP', 'PD_KD', 'FUZZY_KP', 'FUZZY_KD', 'FGS_KU', 'SCALING_MATCHES',
           'gains_file_modes']

#: Largest accepted gain (a guard against typos such as 1e9).
MAX_GAIN = 1e6

#: pd defaults: natural frequency 10 rad/s, critically damped e'' + Kd e' + Kp e = 0.
PD_KP, PD_KD = 100.0, 20.0
#: fgs: default input scaling of the gain schedule, 1/rad (control/laws.py)
FGS_KU = 4.0
#: Fuzzy input scaling: Kp maps a 1.2 rad error onto the universe edge (6); Kd keeps the
#: pd ratio Kd / Kp, so one output scaling Ku matches both pd gains.
FUZZY_KP, FUZZY_KD = 5.0, 1.0
#: Where the fuzzy modes' default Ku matches the pd loop: ``axis`` (the slope along the
#: axes, which is the gradient in the opposite-sign quadrants) or ``diagonal`` (the mean
#: slope on the same-sign diagonal, 4/3 steeper for the package's tables).
SCALING_MATCHES = ('axis', 'diagonal')


def fuzzy_output_scaling(mode, match='axis', table=None):
    """
    Return the default output scaling Ku of a fuzzy mode, from its table's slope.

    With ``x1 = Kp e``, ``x2 = Kd e'`` and ``F ~ g (x1 + x2)`` near the origin, the fuzzy
    loop linearises to ``Ku g Kp e + Ku g Kd e'``; ``Ku = PD_KP / (g FUZZY_KP)`` makes that
    the pd loop. ``g`` is `slopes.axis_slope` (``match='axis'``) or ``F(a, a) / (2 a)`` on
    the same-sign diagonal (``match='diagonal'``). ``table``: a custom rule table of the
    mode, whose own slope then sets Ku (default the mode's built-in table).
    """
    from puma_fuzzy_ctc.control.rules import resolve_rules, rule_table_for
    from puma_fuzzy_ctc.control.slopes import axis_slope, small_signal_output
    if match not in SCALING_MATCHES:
        raise UserError(f'unknown slope match {match!r}; choose one of '
                        f'{", ".join(SCALING_MATCHES)}')
    table = rule_table_for(mode) if table is None else resolve_rules(table, mode)
    if match == 'axis':
        g = axis_slope(table)
    else:
        g = small_signal_output(table, 1.0, 1.0) / 2.0
    return PD_KP / (g * FUZZY_KP)


def _defaults(mode, match, table=None):
    if mode == 'pd':
        return {'kp': PD_KP, 'kd': PD_KD, 'ku': 1.0}
    if mode == 'fgs':
        # pd's gains (fgs is pd to first order); Ku = 4 per rad puts a 1.5 rad error at
        # the universe's edge (6), so the schedule spans the scenarios' 1 rad moves
        return {'kp': PD_KP, 'kd': PD_KD, 'ku': FGS_KU}
    return {'kp': FUZZY_KP, 'kd': FUZZY_KD, 'ku': fuzzy_output_scaling(mode, match, table)}


def _gain_vector(name, value):
    arr = joint_vector(f'gain {name}', value, positive=True, maximum=MAX_GAIN)
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class Gains:
    """
    Per-joint gains (Kp, Kd, Ku), each a 3-tuple of positive floats.

    For ``pd`` Kp and Kd are the PD gains and Ku is unused; for the fuzzy modes Kp and Kd
    are the input scaling factors and Ku the output scaling factor.
    """

    kp: tuple
    kd: tuple
    ku: tuple = (1.0, 1.0, 1.0)

    def __post_init__(self):
        for name in ('kp', 'kd', 'ku'):
            object.__setattr__(self, name, _gain_vector(name, getattr(self, name)))

    def as_arrays(self):
        """Return ``(kp, kd, ku)`` as float arrays of shape (3,)."""
        return (np.array(self.kp), np.array(self.kd), np.array(self.ku))

    def as_matrix(self):
        """Return the gains as one (3, 3) array: rows Kp, Kd, Ku; columns the joints."""
        return np.array([self.kp, self.kd, self.ku])

    def to_dict(self):
        return {'kp': list(self.kp), 'kd': list(self.kd), 'ku': list(self.ku)}

    @classmethod
    def from_dict(cls, data, where='gains'):
        if not isinstance(data, dict):
            raise UserError(f'{where} must be a mapping with kp, kd, ku; got {data!r}')
        unknown = sorted(set(data) - {'kp', 'kd', 'ku'})
        if unknown:
            raise UserError(f'{where}: unknown keys {unknown}; expected kp, kd, ku')
        missing = [k for k in ('kp', 'kd') if k not in data]
        if missing:
            raise UserError(f'{where}: missing {missing}')
        return cls(data['kp'], data['kd'], data.get('ku', 1.0))


def default_gains(mode, match='axis', table=None):
    """
    Return the hand-set default gains of ``mode`` (docs/design.md).

    pd: ``Kp = 100``, ``Kd = 20``. Fuzzy modes: ``Kp = 5``, ``Kd = 1`` and ``Ku`` from
    `fuzzy_output_scaling`, so that near the origin the three modes have the same linear
    loop in the opposite-sign quadrants (``match='axis'``, the default) or on the
    same-sign diagonal (``match='diagonal'``). ``table``: a custom rule table of a fuzzy
    mode; its own small-signal slope sets Ku (so a table that changes the central rules
    keeps the equal small-signal loop). fgs: pd's Kp, Kd and ``Ku = FGS_KU``.
    """
    mode_code(mode)
    return Gains(**_defaults(mode, match, table))


def load_gains(path, mode):
    """
    Read the gains of ``mode`` from a gains YAML file (the tuner's output format).

    The file holds ``gains: {<mode>: {kp: [...], kd: [...], ku: [...]}}``, optionally with
    other modes and metadata; a file with a single top-level ``kp/kd/ku`` mapping is
    accepted too.
    """
    mode_code(mode)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise UserError(f'cannot read gains file {str(path)!r}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise UserError(yaml_problem(f'gains file {str(path)!r}', exc)) from None
    if isinstance(data, dict) and 'gains' in data:
        table = data['gains']
        if not isinstance(table, dict) or mode not in table:
            have = sorted(table) if isinstance(table, dict) else []
            raise UserError(f'gains file {str(path)!r} has no gains for mode {mode!r} '
                            f'(it has {have}); tune that mode or pick another file')
        return Gains.from_dict(table[mode], where=f'{path}: gains.{mode}')
    return Gains.from_dict(data, where=str(path))


def gains_file_modes(path):
    """
    Return the modes a gains file has gains for, as data (no error text to match).

    A file with ``gains: {<mode>: ...}`` has the modes it lists (known ones only); a flat
    file (one top-level ``kp/kd/ku`` mapping) applies to every mode, as in
    `load_gains`. An unreadable or invalid file raises the `UserError` of
    `load_gains` (one line naming the file).
    """
    from puma_fuzzy_ctc.control.modes import LAWS
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        load_gains(path, LAWS[0])   # raises its one-line UserError for the file
        raise   # not reached: load_gains failed on the same read or parse
    if isinstance(data, dict) and 'gains' in data:
        table = data['gains']
        return tuple(m for m in LAWS if isinstance(table, dict) and m in table)
    return LAWS

"""
The controller's gains as ROS parameters: per-mode specs, and the ``gains_file`` they yield to.

A ``gains_file`` is read as `puma_fuzzy_ctc.control.gains.load_gains` reads it (the one
gains-file reader), so the node, ``compare --gains`` and the studies accept the same files.
"""

from pathlib import Path

import yaml

from puma_fuzzy_ctc.control.gains import gains_file_modes, load_gains
from puma_fuzzy_ctc.control.laws import MODES, default_gains
from puma_fuzzy_ctc.control.modes import LAWS
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.graph.param_spec import ParamSpec

__all__ = ['gain_specs', 'gains_file_gains']


def gain_specs(mode):
    """Return the ROS parameters ``gains.<mode>.{kp,kd,ku}`` with their defaults and ranges."""
    g = default_gains(mode)
    unit = 'N m per unit of v' if mode == 'pd' else 'scaling factor'
    out = []
    for name, value, what in (('kp', g.kp, 'proportional gain' if mode == 'pd'
                               else 'error input scaling'),
                              ('kd', g.kd, 'derivative gain' if mode == 'pd'
                               else 'error-rate input scaling'),
                              ('ku', g.ku, 'unused in pd' if mode == 'pd'
                               else 'output scaling')):
        out.append(ParamSpec(f'gains.{mode}.{name}', tuple(value),
                             f'{mode}: {what} per joint ({unit})', length=3, low=1e-9,
                             high=1e6))
    return out


def gains_file_gains(path):
    """
    Return ``{mode: Gains}`` held by gains file ``path`` ('' gives {}), as `load_gains` reads it.

    A ``gains: {<mode>: ...}`` file has the modes it lists (a mode no law has is refused); a
    flat ``kp/kd/ku`` file applies to every mode, as it does for ``compare --gains``.
    """
    if not path:
        return {}
    try:
        modes = gains_file_modes(path)
        data = yaml.safe_load(Path(path).read_text())
        listed = data.get('gains') if isinstance(data, dict) else None
        unknown = sorted(set(listed) - set(LAWS)) if isinstance(listed, dict) else []
        if unknown:
            raise UserError(f'{path!r} has unknown modes {unknown}; valid modes: '
                            f'{", ".join(LAWS)}')
        return {m: load_gains(path, m) for m in modes if m in MODES}
    except UserError as exc:
        raise UserError(f"parameter 'gains_file': {exc}") from None

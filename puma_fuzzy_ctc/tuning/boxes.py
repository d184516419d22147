"""
The search boxes of the studies: which tuned gains lie at a bound, and how a box opens.

A box is ``{gain: (low, high)}``, the range the tuner searches for each gain of the three
joints (`tuning.search.default_bounds`). A study that opens its boxes (``--open-rounds``)
moves out every bound a tuned gain of any seed lies within `AT_BOUND_MARGIN` of, and tunes
again (`tuning.studies._tuned_entry`); a larger budget may start in the boxes an earlier
result ended in (`start_boxes_from`).
"""

from puma_fuzzy_ctc.errors import UserError

__all__ = ['AT_BOUND_MARGIN', 'at_bound', 'widened', 'start_boxes_from']

#: A tuned gain within this share of a bound of its box counts as at the bound.
AT_BOUND_MARGIN = 0.02


def at_bound(gains, bounds, margin=AT_BOUND_MARGIN):
    """
    Which gains lie within ``margin`` (relative) of their search box's bounds.

    Parameters
    ----------
    gains : mapping
        ``kp``, ``kd`` (and ``ku``) of 3 joints each.
    bounds : mapping
        ``{gain: (low, high)}``, the box the gains were tuned in.
    margin : float
        Share of a bound's value counted as at the bound (default 2 %).

    Returns
    -------
    dict
        ``{gain: [3 of None, 'low' or 'high']}``: ``low`` when ``g <= low (1 + margin)``,
        ``high`` when ``g >= high (1 - margin)``.

    """
    out = {}
    for name, (lo, hi) in bounds.items():
        flags = []
        for g in gains[name]:
            flags.append('low' if g <= lo * (1 + margin) else
                         'high' if g >= hi * (1 - margin) else None)
        out[name] = flags
    return out


def widened(bounds, flags_per_seed, factor):
    """Return the box with every bound a seed's gain touched moved out by ``factor``."""
    new = {k: list(v) for k, v in bounds.items()}
    for flags in flags_per_seed:
        for name, per_joint in flags.items():
            if 'low' in per_joint:
                new[name][0] = bounds[name][0] / factor
            if 'high' in per_joint:
                new[name][1] = bounds[name][1] * factor
    return {k: tuple(v) for k, v in new.items()}


def start_boxes_from(result):
    """
    Return the last search box of every mode of an earlier `table2_study` result.

    Raises `UserError` naming the problem when ``result`` is not such a result.
    """
    modes = result.get('modes') if isinstance(result, dict) else None
    if not isinstance(modes, dict) or not modes:
        raise UserError('--boxes-from needs a `study table2` result (its JSON has "modes")')
    out = {}
    for mode, entry in modes.items():
        box = entry.get('bounds') if isinstance(entry, dict) else None
        try:
            out[mode] = {k: [float(v[0]), float(v[1])] for k, v in box.items()}
        except (AttributeError, TypeError, IndexError, ValueError):
            raise UserError(f'--boxes-from: mode {mode!r} has no readable "bounds" '
                            f'({{gain: [low, high]}}); give a table2 result') from None
        if any(not 0 < lo < hi for lo, hi in out[mode].values()):
            raise UserError(f'--boxes-from: mode {mode!r} has a bound that is not '
                            f'0 < low < high: {out[mode]}')
    return out

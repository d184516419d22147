"""
Seeds of a finished table2 study taken into a larger one (``study table2 --seeds-from``).

A seed's tuned gains depend on its mode, its seed, the box it was tuned in and the settings
`TUNING_KEYS` (`tuning.studies.tuned_gains`), not on the other seeds: each is tuned on its
own. So a study of seeds 0..11 may take seeds 0..7 from a finished run of the same budget
and tune 8..11 alone, and get what tuning all twelve would give, to the bit. Which box a
seed was tuned in is checked round by round (`tuning.studies._tune_seeds`): a seed whose
box is not the round's is tuned again.
"""

import json
from dataclasses import dataclass

from puma_fuzzy_ctc.errors import UserError

__all__ = ['ReusedSeed', 'reusable_seeds', 'TUNING_KEYS']

#: The settings a seed's tuned gains depend on, besides its mode, seed and box.
TUNING_KEYS = ('population', 'generations', 'b', 'update', 'tune_duration', 'scenarios',
               'params')


@dataclass(frozen=True)
class ReusedSeed:
    """A seed's tuned gains taken from an earlier table2 result (`reusable_seeds`)."""

    gains: object
    cost: float
    box: dict
    source: str


def reusable_seeds(result, settings, source):
    """
    Return the tuned seeds of an earlier table2 result that ``settings`` may take as they are.

    When ``result`` agrees with ``settings`` (a `tuning.studies.StudySettings`) on
    `TUNING_KEYS`, its gains are what tuning the seed again in the same box would give.

    Returns
    -------
    dict
        ``{mode: {seed: ReusedSeed}}``. Raises `UserError` naming ``source`` when it is
        not a table2 result, or was tuned with other settings.

    """
    from puma_fuzzy_ctc.control.gains import Gains
    theirs = result.get('settings') if isinstance(result, dict) else None
    if not isinstance(theirs, dict) or not isinstance(result.get('modes'), dict):
        raise UserError(f'--seeds-from {source}: not a `study table2` result (needs '
                        '"settings" and "modes"); give the table2.json a run wrote')
    ours = json.loads(json.dumps(settings.to_dict()))
    differ = [k for k in TUNING_KEYS if theirs.get(k) != ours.get(k)]
    if differ:
        raise UserError(f'--seeds-from {source}: tuned with other {", ".join(differ)} '
                        f'({", ".join(f"{k} {theirs.get(k)!r}" for k in differ)}); give the '
                        'same options or another file')
    out = {}
    for mode, entry in result['modes'].items():
        try:
            box = {k: [float(v[0]), float(v[1])] for k, v in entry['bounds'].items()}
            out[mode] = {int(seed): ReusedSeed(
                Gains.from_dict({k: g[k] for k in ('kp', 'kd', 'ku')}, f'{source} {mode}'),
                float(g['cost']), box, source) for seed, g in entry['gains'].items()}
        except (AttributeError, KeyError, TypeError, ValueError, IndexError) as exc:
            raise UserError(f'--seeds-from {source}: mode {mode!r} has no readable gains and '
                            f'box ({exc!r}); give the table2.json a run wrote') from None
    return out

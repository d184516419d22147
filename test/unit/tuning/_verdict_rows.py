"""
The verdicts of a study JSON that are not ties, as rows (shared by the docs tests here).

A study's ``verdicts`` are dicts (scenario, plant case; or held-out case) ending in a list
per link of that link's pair verdicts (`evaluation.paired.paired_verdict` objects).
"""

__all__ = ['not_ties']


def not_ties(verdicts, where=()):
    """
    Yield ``(*where, link, lower, higher, seeds lower, p)`` for every verdict not a tie.

    ``where`` is the dict keys on the way down (scenario and case for Table 2, the case for
    the held-out study), ``link`` counts from 1, ``seeds lower`` is how many seeds have the
    lower mode below the higher one, and ``p`` is the p-value to two significant digits.
    """
    if isinstance(verdicts, dict):
        for key, below in verdicts.items():
            yield from not_ties(below, where + (key,))
        return
    for link, pairs in enumerate(verdicts, start=1):
        for v in pairs:
            if v['verdict'] == '~':
                continue
            low, high, lv, hv = ((v['a'], v['b'], v['values_a'], v['values_b'])
                                 if v['verdict'] == '<' else
                                 (v['b'], v['a'], v['values_b'], v['values_a']))
            yield where + (link, low, high, sum(x < y for x, y in zip(lv, hv)),
                           f"{v['p_value']:.2g}")

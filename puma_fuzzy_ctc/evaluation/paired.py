"""
Paired verdicts: whether one method is lower than another over the same seeds.

The studies run every method once per seed with the same seeds, so the runs pair by seed
and a paired test is the one that uses the data: the Wilcoxon signed-rank test (the
default; two-sided, exact for small samples) or the paired t-test. Each pair is judged on
its own (no chaining of neighbours in a sorted list): ``a < b`` when the test rejects
equality at ``alpha`` and ``a`` is lower (lower is better), ``a > b`` the other way, and
``a ~ b`` when it does not reject.

The two-sided exact Wilcoxon test cannot reach p < 0.05 with fewer than 6 pairs (its
smallest p is ``2 / 2^n``, 0.0625 at n = 5), so `paired_verdict` refuses fewer than
`MIN_PAIRS` pairs for it.

Every verdict is one dict with exactly the keys of `VERDICT_KEYS`; `ranking_text` writes
the verdicts of a set of methods as the sentence the docs quote.
"""

from itertools import combinations

import numpy as np

from puma_fuzzy_ctc.errors import UserError

__all__ = ['VERDICT_KEYS', 'TESTS', 'MIN_PAIRS', 'paired_verdict', 'pairwise_verdicts',
           'ranking_text']

VERDICT_KEYS = ('a', 'b', 'values_a', 'values_b', 'test', 'alpha', 'p_value', 'verdict')
TESTS = ('wilcoxon', 'paired_t')
#: Fewest pairs for which the two-sided exact Wilcoxon test can give p < 0.05.
MIN_PAIRS = 6


def _p_value(diff, test):
    from scipy import stats
    if not np.any(diff != 0.0):
        return 1.0   # identical runs: no evidence of any difference
    if test == 'wilcoxon':
        return float(stats.wilcoxon(diff).pvalue)
    if np.all(diff == diff[0]):
        return 0.0   # a constant nonzero difference: t is infinite
    return float(stats.ttest_1samp(diff, 0.0).pvalue)


def paired_verdict(a, b, values_a, values_b, test='wilcoxon', alpha=0.05):
    """
    Judge two methods' per-seed values with a paired two-sided test.

    Parameters
    ----------
    a, b : str
        What is compared (a mode, table or tuner name).
    values_a, values_b : sequence of float
        One value per seed, the same seeds in the same order; lower is better.
    test : {'wilcoxon', 'paired_t'}
        The Wilcoxon signed-rank test or the paired t-test, both two-sided.
    alpha : float
        Level of the test.

    Returns
    -------
    dict
        The keys of `VERDICT_KEYS`; ``verdict`` is ``'<'`` (a lower), ``'>'`` or ``'~'``.

    """
    if test not in TESTS:
        raise UserError(f'unknown test {test!r}; choose one of {", ".join(TESTS)}')
    if not 0.0 < alpha < 1.0:
        raise UserError(f'alpha must lie in (0, 1); got {alpha!r}')
    va = np.asarray(values_a, dtype=float)
    vb = np.asarray(values_b, dtype=float)
    if va.ndim != 1 or va.shape != vb.shape:
        raise UserError(f'{a} and {b} need one value per seed each, the same seeds; got '
                        f'{va.size} and {vb.size} values')
    if not (np.all(np.isfinite(va)) and np.all(np.isfinite(vb))):
        raise UserError(f'{a} vs {b}: every value must be finite')
    least = MIN_PAIRS if test == 'wilcoxon' else 2
    if va.size < least:
        raise UserError(f'{a} vs {b}: {va.size} seeds are too few for {test} (need at least '
                        f'{least}: the exact two-sided Wilcoxon test cannot reach p < 0.05 '
                        f'with fewer than 6); give more --seeds')
    diff = va - vb
    p = _p_value(diff, test)
    centre = float(np.median(diff)) if test == 'wilcoxon' else float(diff.mean())
    if centre == 0.0:
        centre = float(diff.mean())
    verdict = '~' if p >= alpha else ('<' if centre < 0 else '>')
    return {'a': str(a), 'b': str(b), 'values_a': va.tolist(), 'values_b': vb.tolist(),
            'test': test, 'alpha': float(alpha), 'p_value': p, 'verdict': verdict}


def pairwise_verdicts(values, test='wilcoxon', alpha=0.05):
    """
    `paired_verdict` for every pair of ``values`` (``{name: per-seed values}``), in order.

    Returns
    -------
    list of dict
        One verdict per unordered pair ``(a, b)``, ``a`` before ``b`` in ``values``.

    """
    names = list(values)
    return [paired_verdict(a, b, values[a], values[b], test, alpha)
            for a, b in combinations(names, 2)]


def ranking_text(verdicts):
    """
    Write a list of verdicts as one sentence, one clause per pair: ``a < b (p = 0.031)``.

    A ``>`` verdict is written with the lower one first, so every clause reads
    "lower < higher" or "a ~ b".
    """
    parts = []
    for v in verdicts:
        a, b, rel = v['a'], v['b'], v['verdict']
        if rel == '>':
            a, b, rel = b, a, '<'
        parts.append(f"{a} {rel} {b} (p = {v['p_value']:.2g})")
    return '; '.join(parts)

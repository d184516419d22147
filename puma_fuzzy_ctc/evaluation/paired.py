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

A study judges dozens of pairs at ``alpha`` each, so some "<" verdicts are expected by
chance alone; `family_wise` applies Holm's step-down correction over all the verdicts of one
study (the family) and says which of them remain. The exact two-sided Wilcoxon test over
``n`` seeds cannot give a p below ``2 / 2^n`` (0.0078 at 8 seeds), so with more than
``alpha / (2 / 2^n)`` pairs in the family (6 at 8 seeds and alpha 0.05) no verdict can
remain: a study that wants family-wise verdicts needs more seeds.
"""

import math
from itertools import combinations

import numpy as np

from puma_fuzzy_ctc.errors import UserError

__all__ = ['VERDICT_KEYS', 'TESTS', 'MIN_PAIRS', 'paired_verdict', 'pairwise_verdicts',
           'ranking_text', 'family_wise', 'smallest_wilcoxon_p', 'fewest_wilcoxon_seeds']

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


def smallest_wilcoxon_p(n):
    """Return the smallest p the exact two-sided Wilcoxon test gives over ``n`` pairs."""
    return 2.0 / 2.0 ** int(n)


def _flatten(tree, where=()):
    """Yield ``(where, verdict)`` for every verdict in nested dicts and lists of verdicts."""
    if isinstance(tree, dict) and set(VERDICT_KEYS) <= set(tree):
        yield ' / '.join(where), tree
    elif isinstance(tree, dict):
        for key, sub in tree.items():
            yield from _flatten(sub, where + (str(key),))
    elif isinstance(tree, (list, tuple)):
        for k, sub in enumerate(tree):
            # a list of lists of verdicts is the studies' per-link layout
            label = (f'link {k + 1}',) if isinstance(sub, (list, tuple)) else ()
            yield from _flatten(sub, where + label)


def family_wise(verdicts, alpha=None):
    """
    Holm's step-down correction over every verdict of one study.

    Parameters
    ----------
    verdicts : dict or list
        The study's verdicts, nested as it writes them (``{case: [links: [verdicts]]}``
        and the like).
    alpha : float, optional
        Family-wise level (default: the verdicts' own ``alpha``).

    Returns
    -------
    dict
        ``method`` (``holm``), ``alpha``, ``family_size`` (pairs judged), ``not_ties``
        (verdicts other than "~" at their own level, uncorrected), ``remaining`` (the
        verdicts whose difference Holm's correction keeps, each with ``where``, ``a``,
        ``b``, ``verdict``, ``p_value``), ``smallest_p`` and, for Wilcoxon verdicts,
        ``smallest_possible_p`` (`smallest_wilcoxon_p` of their seed count) and
        ``fewest_seeds`` (`fewest_wilcoxon_seeds` of the family).

    """
    flat = list(_flatten(verdicts))
    if not flat:
        return {'method': 'holm', 'alpha': alpha, 'family_size': 0, 'not_ties': 0,
                'remaining': [], 'smallest_p': None}
    level = float(flat[0][1]['alpha'] if alpha is None else alpha)
    m = len(flat)
    order = sorted(range(m), key=lambda i: flat[i][1]['p_value'])
    remaining = []
    for rank, i in enumerate(order):
        where, v = flat[i]
        if v['p_value'] > level / (m - rank) or v['verdict'] == '~':
            break
        remaining.append({'where': where, 'a': v['a'], 'b': v['b'], 'verdict': v['verdict'],
                          'p_value': v['p_value']})
    out = {'method': 'holm', 'alpha': level, 'family_size': m,
           'not_ties': sum(v['verdict'] != '~' for _, v in flat), 'remaining': remaining,
           'smallest_p': float(flat[order[0]][1]['p_value'])}
    tests = {v['test'] for _, v in flat}
    if tests == {'wilcoxon'}:
        out['smallest_possible_p'] = smallest_wilcoxon_p(min(len(v['values_a'])
                                                             for _, v in flat))
        out['fewest_seeds'] = fewest_wilcoxon_seeds(m, level)
    return out


def fewest_wilcoxon_seeds(family_size, alpha):
    """Return the fewest seeds with which one of ``family_size`` Wilcoxon pairs can pass Holm."""
    return max(MIN_PAIRS, math.ceil(math.log2(2.0 * family_size / alpha)))

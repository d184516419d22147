"""Paired verdicts (evaluation/paired.py), against hand-computed exact test values."""

import numpy as np
import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.evaluation.paired import (VERDICT_KEYS, family_wise,
                                              fewest_wilcoxon_seeds, paired_verdict,
                                              pairwise_verdicts, ranking_text)


def test_six_seeds_all_one_way_give_the_exact_wilcoxon_p():
    # all 6 differences positive: W- = 0, the most extreme of 2^6 equally likely sign
    # patterns either way, so the exact two-sided p is 2 / 64
    a = [2.0, 3.0, 4.5, 5.0, 7.0, 9.0]
    b = [1.0, 1.5, 2.0, 2.25, 3.0, 1.0]
    v = paired_verdict('x', 'y', a, b)
    assert tuple(v) == VERDICT_KEYS
    assert v['p_value'] == pytest.approx(2 / 64)
    assert v['verdict'] == '>' and v['values_a'] == a and v['values_b'] == b


def test_paired_t_by_hand():
    a, b = [1.0, 2.0, 3.0], [0.5, 1.0, 2.0]
    # differences 0.5, 1, 1: mean 5/6, sample sd sqrt(1/12), t = mean / (sd / sqrt(3))
    t = (5 / 6) / (np.sqrt(1 / 12) / np.sqrt(3))
    from scipy import stats
    p = 2 * stats.t.sf(t, df=2)
    v = paired_verdict('a', 'b', a, b, test='paired_t', alpha=0.1)
    assert v['p_value'] == pytest.approx(p) and v['verdict'] == ('>' if p < 0.1 else '~')


def test_pairs_are_judged_on_their_own_not_chained():
    # b sits between a and c, within noise of each; a and c differ on every seed
    rng = np.random.default_rng(0)
    base = rng.uniform(1.0, 2.0, 8)
    values = {'a': base, 'b': base + rng.normal(0.5, 2.0, 8), 'c': base + 1.0}
    verdicts = {(v['a'], v['b']): v['verdict'] for v in pairwise_verdicts(values)}
    assert verdicts[('a', 'c')] == '<'   # 8 of 8 one way: exact p = 2 / 256
    assert len(verdicts) == 3
    text = ranking_text(pairwise_verdicts(values))
    assert 'a < c (p = 0.0078)' in text


def test_identical_runs_are_a_tie_and_few_seeds_are_refused():
    v = paired_verdict('a', 'b', [1.0] * 6, [1.0] * 6)
    assert v['p_value'] == 1.0 and v['verdict'] == '~'
    with pytest.raises(UserError, match='too few for wilcoxon'):
        paired_verdict('a', 'b', [1.0] * 5, [2.0] * 5)
    with pytest.raises(UserError, match='same seeds'):
        paired_verdict('a', 'b', [1.0] * 6, [2.0] * 7)
    with pytest.raises(UserError, match='finite'):
        paired_verdict('a', 'b', [1.0] * 5 + [np.nan], [2.0] * 6)


def _verdict(a, b, p, verdict, alpha=0.05, test='paired_t', n=6):
    return {'a': a, 'b': b, 'values_a': [0.0] * n, 'values_b': [0.0] * n, 'test': test,
            'alpha': alpha, 'p_value': p, 'verdict': verdict}


def test_holm_steps_down_and_stops_at_the_first_pair_it_keeps_equal():
    # four pairs: thresholds 0.05/4, 0.05/3, 0.05/2, 0.05 for the sorted p values
    tree = {'step': [[_verdict('a', 'b', 0.01, '<'), _verdict('a', 'c', 0.2, '~')],
                     [_verdict('a', 'b', 0.001, '>')], [_verdict('b', 'c', 0.03, '<')]]}
    fw = family_wise(tree)
    assert fw['family_size'] == 4 and fw['not_ties'] == 3 and fw['alpha'] == 0.05
    # 0.001 <= 0.0125, 0.01 <= 0.0167, then 0.03 > 0.025: the third stays a tie
    assert [(r['where'], r['p_value'], r['verdict']) for r in fw['remaining']] == [
        ('step / link 2', 0.001, '>'), ('step / link 1', 0.01, '<')]
    assert fw['smallest_p'] == 0.001 and 'smallest_possible_p' not in fw
    # the step-down stops at the first failure: 0.04 would pass 0.05 on its own
    fw = family_wise([_verdict('a', 'b', 0.02, '<'), _verdict('a', 'c', 0.021, '<'),
                      _verdict('b', 'c', 0.04, '<')])
    assert fw['remaining'] == [] and fw['not_ties'] == 3


def test_eight_seeds_all_one_way_remain_in_six_pairs_not_in_seven():
    """The exact Wilcoxon p of 8 seeds one way is 2/256 = 0.0078: above 0.05/7, below 0.05/6."""
    a, b = np.arange(1.0, 9.0), np.arange(1.0, 9.0) + 1.0
    strong = paired_verdict('a', 'b', a, b)
    assert strong['p_value'] == pytest.approx(2 / 256) and strong['verdict'] == '<'
    weak = paired_verdict('a', 'c', a, a + np.array([1, -1, 1, -1, 1, -1, 1, -1.0]))
    assert weak['verdict'] == '~'
    six = family_wise([strong] + [weak] * 5)
    seven = family_wise([strong] + [weak] * 6)
    assert len(six['remaining']) == 1 and seven['remaining'] == []
    assert seven['smallest_possible_p'] == pytest.approx(2 / 256)
    # 2 / 2^n <= 0.05 / 144 first at n = 13 (2^13 = 8192 >= 5760 > 2^12)
    assert fewest_wilcoxon_seeds(144, 0.05) == 13
    assert six['fewest_seeds'] == 8 and seven['fewest_seeds'] == 9
    assert fewest_wilcoxon_seeds(1, 0.05) == 6    # never below what one pair needs

"""Paired verdicts (evaluation/paired.py), against hand-computed exact test values."""

import numpy as np
import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.evaluation.paired import (VERDICT_KEYS, paired_verdict,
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

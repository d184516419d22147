"""
Tests of the study command's paired comparison (`puma_fuzzy_ctc.tuning.study`).

References: the exact null distribution of the Wilcoxon signed-rank statistic (ten
differences of one sign: p = 2 / 2^10), the paired t statistic computed here by hand, and
the tie rule of docs/tuning.md.
"""

import numpy as np
import pytest

from puma_fuzzy_ctc.tuning.study import paired_test, tables


def test_ten_seeds_all_lower_give_the_exact_wilcoxon_p():
    de = np.linspace(1.0, 1.9, 10)
    game = de - 0.5 - 0.01 * np.arange(10)  # lower on every seed, distinct differences
    r = paired_test(game, de)
    assert r['wins'] == 10 and r['wilcoxon_w'] == 0
    assert r['wilcoxon_p'] == pytest.approx(2 / 2 ** 10)
    d = game - de
    assert r['t'] == pytest.approx(d.mean() / (d.std(ddof=1) / np.sqrt(10)))
    assert r['mean_diff'] == pytest.approx(d.mean())
    # the difference (-0.545) exceeds the spread (sd of de = 0.30): not a tie
    assert r['spread'] == pytest.approx(max(game.std(ddof=1), de.std(ddof=1)))
    assert r['verdict'] == 'variant lower'
    assert r['paired']['p_value'] == r['wilcoxon_p'] and r['paired']['verdict'] == '<'


def test_a_consistent_difference_within_the_seed_spread_is_not_a_tie():
    # issue 22: the runs pair by seed, so the paired test decides, not the spread
    de = np.linspace(1.0, 1.9, 10)
    r = paired_test(de - 0.05 - 0.001 * np.arange(10), de, names=('max', 'de'))
    assert r['wilcoxon_p'] < 0.01 and abs(r['mean_diff']) < r['spread']
    assert r['verdict'] == 'max lower'
    assert paired_test(de[:5] - 1, de[:5])['verdict'] == 'none (fewer than 6 seeds)'


def test_tables_show_the_paired_test_per_mode():
    # game - DE = -0.200, -0.198, -0.196, -0.194 on seeds 0-3: mean -0.197
    runs = {v: [{'seed': s, 'cost': c + (0.1 + g) * s, 'wall_time_s': 1.0, 'n_simulations': 9}
                for s in range(4)] for v, c, g in (('fuzzy', 1.0, 0.002), ('de', 1.2, 0.0))}
    data = {'settings': {'budget': '9 x 1', 'seeds': [0, 1, 2, 3], 'duration': 1.0,
                         'cost': {'plant_seed': 0}},
            'source': {'commit': 'abcdef0123'}, 'runs': {'pd': runs}, 'default': {'pd': 2.0},
            'robustness': {}}
    text = tables(data)
    assert 'commit abcdef0' in text
    row = [line for line in text.splitlines()
           if line.startswith('| pd | PD game (fuzzy') and 'differential evolution' in line]
    assert len(row) == 1 and '-0.1970' in row[0] and '4 of 4' in row[0]

"""The seeded studies (tuning/studies.py) at a tiny budget: shape, seeds, reproducibility."""

import numpy as np
import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.tuning.studies import (StudySettings, lyapunov_tables_study, link_errors,
                                           table2_study)

TINY = StudySettings(seeds=(0, 1), population=9, generations=1, draws=1,
                     scenarios=('ramp',), tune_duration=0.3)


def test_table2_shape_spread_and_ranking():
    res = table2_study(TINY, modes=('pd', 'flc'))
    assert res['settings']['seeds'] == [0, 1]
    for mode in ('pd', 'flc'):
        entry = res['modes'][mode]
        assert set(entry['gains']) == {0, 1}
        per = np.array([r['ramp']['nominal'] for r in entry['per_seed']])
        s = entry['summary']['ramp']['nominal']
        assert s['mean'] == pytest.approx(per.mean(axis=0).tolist())
        assert s['std'] == pytest.approx(per.std(axis=0, ddof=1).tolist())
    # two seeds are too few for a Wilcoxon verdict (p >= 0.5 whatever the data): none given
    assert res['verdicts'] is None and res['ranking'] is None


def test_table2_verdicts_pair_the_per_seed_errors_by_seed():
    from scipy import stats
    six = StudySettings(seeds=(3, 1, 4, 0, 5, 2), population=9, generations=1, draws=1,
                        scenarios=('ramp',), tune_duration=0.3)
    res = table2_study(six, modes=('pd', 'flc'))
    for j in range(3):
        (v,) = res['verdicts']['ramp']['uncertain'][j]
        assert (v['a'], v['b'], v['test'], v['alpha']) == ('pd', 'flc', 'wilcoxon', 0.05)
        for key, mode in (('values_a', 'pd'), ('values_b', 'flc')):
            assert v[key] == [r['ramp']['uncertain'][j] for r in res['modes'][mode]['per_seed']]
        assert v['p_value'] == pytest.approx(stats.wilcoxon(v['values_a'], v['values_b']).pvalue)
        assert res['ranking']['ramp']['uncertain'][j].count(';') == 0


def test_open_box_widens_every_bound_a_gain_touched():
    from puma_fuzzy_ctc.tuning.search import default_bounds
    s = StudySettings(seeds=(0,), population=9, generations=1, draws=1, scenarios=('ramp',),
                      tune_duration=0.3, open_rounds=1)
    res = table2_study(s, modes=('pd',))
    entry = res['modes']['pd']
    first, last = entry['boxes'][0]['bounds'], entry['bounds']
    flags0 = entry['gains'][0]['at_bound']
    assert set(flags0) == {'kp', 'kd'}
    if entry['boxes'][0]['any_at_bound']:
        assert len(entry['boxes']) == 2 and last != first
    assert first == {k: list(v) for k, v in default_bounds('pd').items()}


def test_lyapunov_tables_study_runs_each_table_and_is_seeded():
    a = lyapunov_tables_study(TINY, tables=('least_action', 'paper_example'))
    b = lyapunov_tables_study(TINY, tables=('least_action',))
    assert set(a['tables']) == {'least_action', 'paper_example'}
    assert a['tables']['least_action']['tuned']['gains'] == \
        b['tables']['least_action']['tuned']['gains']


def test_link_errors_uncertain_is_the_mean_over_draws():
    from puma_fuzzy_ctc.control import default_gains
    one = link_errors('pd', default_gains('pd'), StudySettings(draws=1, scenarios=('ramp',)))
    assert len(one['ramp']['nominal']) == 3 and len(one['ramp']['uncertain']) == 3
    assert one['ramp']['nominal'] != one['ramp']['uncertain']


def test_bad_settings():
    with pytest.raises(UserError, match='at least one tuner seed'):
        StudySettings(seeds=()).validate()


def test_matched_pd_box_spans_the_fuzzy_linearised_gains():
    from puma_fuzzy_ctc.tuning.search import default_bounds
    from puma_fuzzy_ctc.tuning.studies import _bounds
    f = default_bounds('flc')
    box = _bounds('pd', StudySettings(pd_box='matched'))
    assert box['kp'] == pytest.approx((1.5 * f['ku'][0] * f['kp'][0],
                                       1.5 * f['ku'][1] * f['kp'][1]))
    assert box['kd'][1] == pytest.approx(1.5 * f['ku'][1] * f['kd'][1])
    assert _bounds('pd', StudySettings()) is None and _bounds('flc', StudySettings(
        pd_box='matched')) is None
    with pytest.raises(UserError, match="unknown pd box 'wide'"):
        StudySettings(pd_box='wide').validate()


def test_seeds_taken_from_a_finished_study_change_no_number(monkeypatch):
    """
    Seeds taken from a finished run equal the same seeds tuned again, to the bit.

    Seeds 0..2 with seeds 0 and 1 taken from a run of seeds 0 and 1 equal seeds 0..2 run
    straight through, and only seed 2 is tuned. The seeds are tuned
    independently of each other, so this is what taking them must give. The file is read
    back from JSON, as --seeds-from reads it. A seed tuned in another box than the round's
    is tuned again; a result of another budget is refused.
    """
    import json
    from puma_fuzzy_ctc.tuning import studies
    from puma_fuzzy_ctc.tuning.seeds_from import reusable_seeds
    three = StudySettings(seeds=(0, 1, 2), population=9, generations=1, draws=1,
                          scenarios=('ramp',), tune_duration=0.3)
    straight = table2_study(three, modes=('pd',))
    first = json.loads(json.dumps(table2_study(TINY, modes=('pd',))))
    tuned, task = [], studies._tune_task

    def counted(t):
        tuned.append(t[1])
        return task(t)
    monkeypatch.setattr(studies, '_tune_task', counted)
    reuse = reusable_seeds(first, three, 'first.json')
    more = table2_study(three, modes=('pd',), reuse=reuse)
    assert tuned == [2]
    assert more['modes'] == straight['modes']
    assert more['settings']['reused_seeds'] == {'pd': [0, 1]}
    first['modes']['pd']['bounds']['kd'][0] /= 2      # as if tuned in another box
    tuned.clear()
    table2_study(three, modes=('pd',), reuse=reusable_seeds(first, three, 'f.json'))
    assert tuned == [0, 1, 2]
    bigger = StudySettings(seeds=(0, 1, 2), population=16, generations=1, draws=1,
                           scenarios=('ramp',), tune_duration=0.3)
    with pytest.raises(UserError, match=r'other population \(population 9\)'):
        reusable_seeds(first, bigger, 'f.json')

"""bench loop --engine: the extra run and its targets against the default run."""

from types import SimpleNamespace

from puma_fuzzy_ctc.benchmarks.engines import engine_runs, engine_targets
from puma_fuzzy_ctc.benchmarks.loop import target_met


def test_no_extra_run_for_the_default_engine():
    calls = []
    assert engine_runs(SimpleNamespace(engine='closed_form'), calls.append) == {}
    assert engine_runs(SimpleNamespace(), calls.append) == {}
    assert calls == []


def test_the_mujoco_run_is_judged_against_the_default_run():
    runs = engine_runs(SimpleNamespace(engine='mujoco'),
                       lambda e: {'cpu_per_sim_s_plant': 0.39, 'fresh_share': 99.9,
                                  'bag_fresh_share': 99.4, 'engine': e})
    assert runs['engine_mujoco']['engine'] == 'mujoco'
    runs['realtime_default'] = {'cpu_per_sim_s_plant': 0.3}
    t = engine_targets(runs, target_met)
    assert abs(t['plant_cpu_ratio_mujoco']['value'] - 1.3) < 1e-12      # 0.39 / 0.3
    assert t['fresh_share_mujoco']['value'] == 99.4     # the smaller of the two counts
    assert not t['fresh_share_mujoco']['met']


def test_the_report_shows_the_engine_runs_figures_beside_the_default_run():
    """The MuJoCo run's own steal and late steps are in the figure table, not just its verdict."""
    from puma_fuzzy_ctc.benchmarks.loop_report import markdown
    res = {'machine': {'nproc': 2, 'cpu': 'x', 'python': '3.11', 'load_average': [0.1]},
           'settings': {'loadavg_1min_at_end': 0.2}, 'ratios': {}, 'targets': {},
           'runs': {'realtime_no_priority': {'cpu_steal_share': 0.5},
                    'engine_mujoco': {'cpu_steal_share': 3.25},
                    'realtime_default': {'cpu_steal_share': 0.04}}}
    lines = markdown(res).splitlines()
    """The engine run's own figures (steal, late steps) are in the table, not only its verdict."""
    (row,) = [line for line in lines if line.startswith('| cpu_steal_share |')]
    assert row.split('|')[2:5] == [' 0.04 ', ' 0.5 ', ' 3.25 ']

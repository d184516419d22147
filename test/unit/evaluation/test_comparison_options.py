"""Comparison options of issue 9: rule files (``--rules``) and the model-free law."""

import json

import numpy as np
import pytest

from puma_fuzzy_ctc.cli.main import main as cli_main
from puma_fuzzy_ctc.evaluation.comparison import ComparisonConfig, result_to_json, run_comparison

METRICS = ('iae', 'ise', 'itae', 'rms', 'peak', 'final', 'overshoot', 'settling_time',
           'tau_peak', 'tau_rms', 'sat_time')


def _rows(path):
    data = json.loads(path.read_text())
    return {(r['scenario'], r['plant']): r for r in data['metrics']}, data['settings']


def test_exported_lyapunov_table_turns_flc_into_lyapunov(tmp_path, capsys):
    # the acceptance: `rules --mode lyapunov --yaml` fed to `compare --modes flc
    # --rules FILE --rules-mode flc` reproduces `compare --modes lyapunov` to 1e-9 in every
    # metric (a rule file serves only the mode it is given for, issue 22)
    assert cli_main(['rules', '--mode', 'lyapunov', '--yaml']) == 0
    rules = tmp_path / 'lyapunov.yaml'
    rules.write_text(capsys.readouterr().out)
    common = ['compare', '--duration', '1.0', '--no-plots']
    assert cli_main(common + ['--modes', 'flc', '--rules', str(rules), '--rules-mode', 'flc',
                              '--out', str(tmp_path / 'a')]) == 0
    assert cli_main(common + ['--modes', 'lyapunov', '--out', str(tmp_path / 'b')]) == 0
    a, sa = _rows(tmp_path / 'a' / 'comparison.json')
    b, sb = _rows(tmp_path / 'b' / 'comparison.json')
    assert set(a) == set(b) and len(a) == 4
    for key in a:
        assert set(a[key]) == set(b[key])
        for m in (m for m in METRICS if m in a[key]):
            np.testing.assert_allclose(a[key][m], b[key][m], rtol=0, atol=1e-9, err_msg=m)
    assert sa['rules']['flc'] == sb['rules']['lyapunov']
    assert sa['rules_file'] == str(rules)
    # and the default flc differs (the table is really replaced)
    assert cli_main(common + ['--modes', 'flc', '--out', str(tmp_path / 'c')]) == 0
    c, _ = _rows(tmp_path / 'c' / 'comparison.json')
    assert not np.allclose(c['step', 'nominal']['iae'], b['step', 'nominal']['iae'])


def test_bad_rule_file_is_one_line(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('rules:\n' + ''.join(f'  {r}: [Z, Z, Z, Z, Z, Z, Z]\n'
                                        for r in ('NB', 'NM', 'NS', 'Z', 'PS', 'PM'))
                   + '  PB: [Z, Z, Z, Q, Z, Z, Z]\n')
    code = cli_main(['compare', '--modes', 'flc', '--rules', str(bad), '--no-plots',
                     '--out', str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and 'row PB, column Z' in err and "'Q'" in err


@pytest.fixture(scope='module')
def free_and_full():
    cfg = dict(modes=('pd', 'flc'), scenarios=('step',), duration=1.0)
    return (run_comparison(ComparisonConfig(**cfg, model_free=True)),
            run_comparison(ComparisonConfig(**cfg)))


def test_model_free_law_is_a_inertia_only(free_and_full):
    # the model-free torque at every tick is A_hat(q) (q_d'' + v) with no N_hat: check it
    # against the full law minus N_hat at the same states (unsaturated ticks)
    from puma_fuzzy_ctc.control import ComputedTorqueController
    from puma_fuzzy_ctc.model.dynamics import Puma560
    free, _ = free_and_full
    run = free.runs['step', 'nominal', 'pd']
    arm = Puma560()
    full = ComputedTorqueController('pd', torque_limits=[1e9] * 3)
    args = (run.q, run.qd, run.q_ref, run.qd_ref, run.qdd_ref)
    expected = full(*args) - arm.velocity_torque(run.q, run.qd) - arm.gravity(run.q)
    inside = np.all(np.abs(run.tau) < 0.999 * run.torque_limits, axis=-1)
    assert inside.sum() > 100
    np.testing.assert_allclose(run.tau[inside], expected[inside], rtol=1e-10, atol=1e-9)


def test_model_free_is_written_and_changes_the_result(free_and_full):
    free, full = free_and_full
    assert result_to_json(free)['settings']['model_free'] is True
    assert result_to_json(full)['settings']['model_free'] is False
    a = free.metrics['step', 'nominal', 'flc']['final']
    b = full.metrics['step', 'nominal', 'flc']['final']
    assert np.abs(a - b).max() > 1e-4   # gravity is no longer compensated


def test_tuning_cost_takes_a_rule_file(tmp_path):
    # tune --rules FILE: the cost of flc with the lyapunov table is the lyapunov cost
    from puma_fuzzy_ctc.control import default_gains, format_rules_yaml, lyapunov_table
    from puma_fuzzy_ctc.tuning.cost import TuningCost
    path = tmp_path / 'lyapunov.yaml'
    path.write_text(format_rules_yaml(lyapunov_table()))
    g = default_gains('flc')
    gains = {k: np.array([getattr(g, k)]) for k in ('kp', 'kd', 'ku')}
    opts = dict(scenarios=('step',), duration=0.5)
    a = TuningCost('flc', rules=str(path), **opts)(gains)
    b = TuningCost('lyapunov', **opts)(gains)
    c = TuningCost('flc', **opts)(gains)
    assert a == pytest.approx(b, rel=1e-12)
    assert a != pytest.approx(c, rel=1e-6)
    assert TuningCost('flc', rules=str(path), **opts).settings()['rules'][3] == [2, 2, 2, 3, 4,
                                                                                 4, 4]


def test_slope_match_sets_the_fuzzy_defaults_and_is_written():
    cfg = dict(modes=('flc',), scenarios=('ramp',), duration=0.2)
    diag = run_comparison(ComparisonConfig(**cfg, slope_match='diagonal'))
    axis = run_comparison(ComparisonConfig(**cfg))
    assert diag.gains['flc'].ku[0] / axis.gains['flc'].ku[0] == pytest.approx(0.75)
    assert result_to_json(diag)['settings']['default_gains_slope_match'] == 'diagonal'
    with pytest.raises(ValueError, match=r"unknown slope match 'edge'"):
        run_comparison(ComparisonConfig(**cfg, slope_match='edge'))


def test_a_rule_file_serves_only_its_mode_and_sets_its_ku(tmp_path):
    # issue 22: the file replaced flc's table too, and Ku always came from the built-in one
    from puma_fuzzy_ctc.control import default_gains
    from puma_fuzzy_ctc.control.fuzzy import standard_table
    from puma_fuzzy_ctc.control.rules import format_rules_yaml
    from puma_fuzzy_ctc.control.slopes import axis_slope
    from puma_fuzzy_ctc.evaluation.comparison import ComparisonConfig, run_comparison
    table = standard_table()
    table[4, 3] = 5   # (PS, Z): PS -> PM, a steeper centre
    table[2, 3] = 1   # its mirror (NS, Z): NS -> NM
    path = tmp_path / 'steep.yaml'
    path.write_text(format_rules_yaml(table))
    cfg = ComparisonConfig(modes=('flc', 'lyapunov'), scenarios=('step',), duration=0.2,
                           rules_file=str(path), rules_mode='lyapunov')
    res = run_comparison(cfg)
    assert res.runs['step', 'nominal', 'flc'].settings['rules'] == \
        run_comparison(ComparisonConfig(modes=('flc',), scenarios=('step',), duration=0.2)) \
        .runs['step', 'nominal', 'flc'].settings['rules']
    # Ku = PD_KP / (g FUZZY_KP) with g the custom table's own axis slope (hand: PM at the
    # first set doubles the moment of the axis rule, so g is not the built-in 1.5)
    g = axis_slope(table)
    assert g != pytest.approx(1.5)
    assert res.gains['lyapunov'].ku[0] == pytest.approx(100.0 / (g * 5.0))
    assert default_gains('lyapunov', table=table).ku == res.gains['lyapunov'].ku

"""
`puma-fuzzy-ctc analyze` and `puma_fuzzy_ctc.evaluation.analysis` on bags of known content.

The fixture bag is written with the ``mcap`` + ``mcap-ros2-support`` writer (independently
of our recorder) from an offline simulation: its states are the simulated trajectory, with
joints in another order and an extra joint, plus an unrelated topic. So the analysis of the
bag must give the metrics of the simulation itself, and re-simulating it with the same
controller must reproduce them.
"""

import json
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from puma_fuzzy_ctc.evaluation.analysis import analyze_run, infer_kind, resimulate
from puma_fuzzy_ctc.bags import read_run
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.control.reference import load_scenario
from puma_fuzzy_ctc.simulation.simulate import simulate

T0 = 1_800_000_000_000_000_000
ORDER = ['joint_3', 'extra', 'joint_1', 'joint_2']


def _typestore():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _stamp(ns):
    return {'sec': ns // 10**9, 'nanosec': ns % 10**9}


def write_sim_bag(path, scenario, res, round_trip_ns=400_000):
    """Write a simulated run as a bare .mcap in the topics of a ROS run."""
    from mcap_ros2.writer import Writer
    ts = _typestore()
    with open(path, 'wb') as fh:
        w = Writer(fh)

        def schema(t):
            return w.register_msgdef(t, ts.generate_msgdef(t, ros_version=2)[0])

        js = schema('sensor_msgs/msg/JointState')
        cmd = schema('std_msgs/msg/Float64MultiArray')
        traj = schema('trajectory_msgs/msg/JointTrajectory')
        text = schema('std_msgs/msg/String')
        ref = scenario.reference
        pts = [{'positions': list(p), 'velocities': [], 'accelerations': [], 'effort': [],
                'time_from_start': _stamp(int(round(t * 1e9)))}
               for t, p in zip(ref.times, ref.positions)]
        w.write_message('/reference/trajectory', traj,
                        {'header': {'stamp': _stamp(T0), 'frame_id': ''},
                         'joint_names': ['joint_1', 'joint_2', 'joint_3'], 'points': pts},
                        log_time=T0)
        for k in range(res.t.size):
            ns = T0 + k * 1_000_000
            by = {'joint_1': 0, 'joint_2': 1, 'joint_3': 2}

            def col(a):
                return [float(a[k, by[n]]) if n in by else 7.0 for n in ORDER]
            w.write_message('/joint_states', js, {
                'header': {'stamp': _stamp(ns), 'frame_id': ''}, 'name': ORDER,
                'position': col(res.q), 'velocity': col(res.qd),
                'effort': col(res.tau)}, log_time=ns + 50_000)
            w.write_message('/effort_controller/commands', cmd, {
                'layout': {'dim': [{'label': f'state_stamp_ns={ns}', 'size': 3,
                                    'stride': 3}], 'data_offset': 0},
                'data': [float(x) for x in res.tau[k]]}, log_time=ns + 50_000 + round_trip_ns)
            if k % 100 == 0:
                w.write_message('/chatter', text, {'data': 'unrelated'}, log_time=ns)
        w.finish()
    return path


@pytest.fixture(scope='module')
def step_bag(tmp_path_factory):
    scn = load_scenario('step', duration=1.0)
    res = simulate(scn, 'flc')
    path = write_sim_bag(tmp_path_factory.mktemp('bags') / 'step_flc.mcap', scn, res)
    return path, scn, res


def test_bag_analysis_gives_the_simulation_metrics(step_bag):
    path, scn, res = step_bag
    a = analyze_run(read_run(path))
    assert a.kind == 'step'
    expected = tracking_metrics(res.t, res.q, res.q_ref, res.tau, res.torque_limits,
                                kind='step', start=scn.q0, target=scn.reference.positions[-1])
    for name, value in expected.items():
        # the bag holds the same doubles at the same (integer ns) times: equal to rounding
        assert_allclose(a.metrics[name], value, rtol=1e-12, atol=1e-15, err_msg=name)


def test_loop_timing_from_stamps(step_bag):
    path, _, res = step_bag
    a = analyze_run(read_run(path))
    period = a.timing['plant_period']
    assert period['p50'] == pytest.approx(1.0) and period['max'] == pytest.approx(1.0)
    # commands were written 0.4 ms after the state they name
    assert a.timing['round_trip']['p50'] == pytest.approx(0.4)
    assert a.timing['commands_matched'] == pytest.approx(1.0)


def test_resimulating_with_the_recorded_controller_reproduces_it(step_bag):
    path, _, res = step_bag
    run = read_run(path)
    recorded = analyze_run(run)
    again = resimulate(run, 'flc')
    for name in ('iae', 'itae', 'peak', 'rms'):
        assert_allclose(again.metrics[name], recorded.metrics[name], rtol=1e-9, err_msg=name)
    other = resimulate(run, 'lyapunov')
    # a different controller gives a different run (Lyapunov is slower on a 1 rad step)
    assert np.all(other.metrics['iae'] > 1.1 * recorded.metrics['iae'])


def test_infer_kind():
    step = load_scenario('step').reference
    ramp = load_scenario('ramp').reference
    assert infer_kind(step, np.zeros(3))[0] == 'step'
    assert infer_kind(ramp, np.zeros(3))[0] == 'ramp'


def _cli(*args):
    return subprocess.run([sys.executable, '-m', 'puma_fuzzy_ctc.cli', 'analyze', *args],
                          capture_output=True, text=True, timeout=300)


def test_cli_side_by_side_with_exports_and_plots(step_bag, tmp_path):
    path, _, _ = step_bag
    second = tmp_path / 'copy.mcap'
    second.write_bytes(path.read_bytes())
    res = _cli(str(path), str(second), '--resimulate', 'pd', '--json', str(tmp_path / 'a.json'),
               '--csv', str(tmp_path / 'a.csv'), '--out', str(tmp_path / 'plots'))
    assert res.returncode == 0, res.stderr
    assert '| step_flc.mcap | 1 |' in res.stdout and '| copy.mcap | 3 |' in res.stdout
    assert 'resimulated pd' in res.stdout
    data = json.loads((tmp_path / 'a.json').read_text())
    assert [d['label'] for d in data][:2] == ['step_flc.mcap', 'step_flc.mcap (resimulated pd)']
    rows = (tmp_path / 'a.csv').read_text().splitlines()
    assert len(rows) == 1 + 4 * 3
    for name in ('run', 'tracking', 'errors', 'torques', 'timing'):
        png = tmp_path / 'plots' / f'analysis_{name}.png'
        assert png.read_bytes()[:4] == b'\x89PNG'


@pytest.mark.parametrize('args, needle', [
    (['/nonexistent/bag'], 'bag not found'),
    (['BAG', '--resimulate', 'pid'], "unknown mode 'pid'"),
    (['BAG', '--joints', 'a', 'b', 'c'], 'not found'),
    (['BAG', '--gains', 'x.yaml'], '--gains goes with --resimulate'),
    (['BAG', '--csv', '/nonexistent/dir/a.csv'], "directory '/nonexistent/dir' does not exist"),
])
def test_cli_errors_are_one_line(step_bag, args, needle):
    path, _, _ = step_bag
    res = _cli(*[str(path) if a == 'BAG' else a for a in args], '--no-plots')
    assert res.returncode == 2, res.stdout + res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert 'Traceback' not in res.stderr


def test_not_a_bag_is_one_line(tmp_path):
    junk = tmp_path / 'junk.mcap'
    junk.write_text('this is not a bag')
    res = _cli(str(junk), '--no-plots')
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1


# ---- bags of other setups: another topic, six shuffled joints, no reference, driver angles

SIX = ['joint_4', 'joint_3', 'joint_6', 'joint_1', 'joint_5', 'joint_2']
OFFSETS, SIGNS = np.array([0.2, -1.0, 0.5]), np.array([1.0, -1.0, -1.0])


def write_driver_bag(path, res, storage):
    """
    Write the simulated states as a driver would record them (rosbags' Writer, no reference).

    Driver angles: q_driver = sign * q_model + offset (the inverse of the joint map).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    ts = _typestore()
    T = ts.types
    plugin = StoragePlugin.SQLITE3 if storage == 'sqlite3' else StoragePlugin.MCAP
    q, qd, tau = SIGNS * res.q + OFFSETS, SIGNS * res.qd, SIGNS * res.tau
    with Writer(path, version=9, storage_plugin=plugin) as w:
        c = w.add_connection('/arm/joint_states', 'sensor_msgs/msg/JointState', typestore=ts)
        for k in range(res.t.size):
            ns = T0 + k * 1_000_000

            def col(a):
                return np.array([a[k, int(n[-1]) - 1] if int(n[-1]) <= 3 else 0.0
                                 for n in SIX])
            m = T['sensor_msgs/msg/JointState'](
                header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
                    **_stamp(ns)), frame_id=''),
                name=SIX, position=col(q), velocity=col(qd), effort=col(tau))
            w.write(c, ns + 30_000, bytes(ts.serialize_cdr(m, 'sensor_msgs/msg/JointState')))
    return path


@pytest.fixture(scope='module', params=['sqlite3', 'mcap'])
def driver_bag(request, step_bag, tmp_path_factory):
    _, scn, res = step_bag
    return write_driver_bag(tmp_path_factory.mktemp('drv') / 'arm', res, request.param), scn, res


def _driver_run(path):
    from puma_fuzzy_ctc.control.joint_map import JointMap
    return read_run(path, joint_map=JointMap(tuple(OFFSETS), tuple(SIGNS)))


def test_without_reference_the_motion_figures(driver_bag):
    path, _, res = driver_bag
    a = analyze_run(_driver_run(path))
    assert a.kind == 'none' and a.metrics == {}
    m = a.motion
    assert_allclose(m['range'], np.ptp(res.q, axis=0), rtol=1e-9)
    assert_allclose(m['q_min'], res.q.min(axis=0), rtol=1e-9, atol=1e-12)
    assert_allclose(m['qd_peak'], np.abs(res.qd).max(axis=0), rtol=1e-12)
    assert_allclose(m['tau_peak'], np.abs(res.tau).max(axis=0), rtol=1e-12)
    assert_allclose(m['tau_rms'], np.sqrt(np.mean(res.tau ** 2, axis=0)), rtol=1e-9)
    assert m['period_ms']['p50'] == pytest.approx(1.0) and m['gaps'] == 0
    assert m['samples'] == res.t.size


def test_scenario_as_reference_gives_the_simulation_metrics(driver_bag):
    from puma_fuzzy_ctc.evaluation.analysis import with_reference
    path, scn, res = driver_bag
    a = analyze_run(with_reference(_driver_run(path), scn.reference, 0.0))
    expected = tracking_metrics(res.t, res.q, res.q_ref, res.tau, res.torque_limits,
                                kind='step', start=scn.q0, target=scn.reference.positions[-1])
    for name, value in expected.items():
        # q went through sign * q + offset and back: equal to a few ulps
        assert_allclose(a.metrics[name], value, rtol=1e-9, atol=1e-12, err_msg=name)


def test_cli_without_reference_exits_0_and_says_what_gives_metrics(driver_bag, tmp_path):
    path, _, _ = driver_bag
    res = _cli(str(path), '--no-plots', '--json', str(tmp_path / 'a.json'))
    assert res.returncode == 0, res.stderr
    assert 'tracking metrics need --scenario' in res.stdout
    assert '| arm | joint_1 |' in res.stdout and 'iae' not in res.stdout
    assert 'states from /arm/joint_states' in res.stderr
    data = json.loads((tmp_path / 'a.json').read_text())
    assert data[0]['kind'] == 'none' and data[0]['motion']['samples'] > 0


def test_cli_scenario_and_joint_map(driver_bag, tmp_path):
    path, scn, res = driver_bag
    args = [str(path), '--no-plots', '--scenario', 'step', '--json', str(tmp_path / 'a.json'),
            '--joint-offsets', *map(str, OFFSETS), '--joint-signs', *map(str, SIGNS)]
    out = _cli(*args)
    assert out.returncode == 0, out.stderr
    data = json.loads((tmp_path / 'a.json').read_text())[0]
    # the scenario file's own step (its default duration does not matter: knots only)
    expected = tracking_metrics(res.t, res.q, res.q_ref, res.tau, res.torque_limits,
                                kind='step', start=scn.q0, target=scn.reference.positions[-1])
    assert_allclose(data['metrics']['iae'], expected['iae'], rtol=1e-9)
    late = _cli(*args, '--start', '0.25')
    assert late.returncode == 0, late.stderr
    shifted = json.loads((tmp_path / 'a.json').read_text())[0]
    # the step 0.25 s later: metrics from then on, not the aligned ones
    assert shifted['samples'] < data['samples']
    assert not np.allclose(shifted['metrics']['iae'], data['metrics']['iae'])


@pytest.mark.parametrize('extra, needle', [
    (['--states-topic', '/nope'], 'states topic /nope is not in the bag'),
    (['--joints', 'joint_1', 'joint_2', 'elbow'], 'has no joint elbow'),
    (['--start', '1'], '--start goes with --scenario'),
    (['--scenario', 'nosuch'], "unknown scenario 'nosuch'"),
    (['--joint-signs', '1', '2', '1'], 'joint signs must be +1 or -1'),
    (['--resimulate', 'pd'], 're-simulating needs a reference'),
])
def test_cli_foreign_bag_errors_are_one_line(driver_bag, extra, needle):
    path, _, _ = driver_bag
    res = _cli(str(path), '--no-plots', *extra)
    assert res.returncode == 2, res.stdout + res.stderr
    lines = [ln for ln in res.stderr.strip().splitlines() if 'error:' in ln]
    assert len(lines) == 1 and needle in lines[0], res.stderr
    assert 'Traceback' not in res.stderr

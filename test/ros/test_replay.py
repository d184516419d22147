"""
``puma-fuzzy-ctc replay`` with real processes: a lockstep run's states through a controller.

A short lockstep ``puma-fuzzy-ctc run`` records a bag (the recorder stores the controller's
parameters with it); replaying it with the recorded mode and gains must give the recorded
commands to 1e-9 N m (the same node code on the same states, stamps and reference), and
another mode must differ. Each command runs in its own ROS domain (71-78, harness.py), discovery on
this host only, with bounded waits; no process of those domains may be left afterwards.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from puma_fuzzy_ctc.bags import read_run

CLI = [sys.executable, '-m', 'puma_fuzzy_ctc.cli']


def _cli(*args, timeout=300):
    return subprocess.run(CLI + [str(a) for a in args], capture_output=True, text=True,
                          timeout=timeout)


def _processes_in_domain(domain):
    """Pids of this machine's processes whose environment has ROS_DOMAIN_ID=domain."""
    found = []
    needle = f'ROS_DOMAIN_ID={domain}'.encode()
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            env = (entry / 'environ').read_bytes().split(b'\0')
        except OSError:
            continue
        if needle in env:
            found.append(int(entry.name))
    return found


@pytest.fixture(scope='module')
def lockstep_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('run')
    res = _cli('run', '--clock', 'lockstep', '--mode', 'flc', '--scenario', 'step',
               '--duration', '0.25', '--out', out, '--name', 'flc', '--domain-id', 71)
    assert res.returncode == 0, res.stdout + res.stderr
    assert not _processes_in_domain(71)
    return out / 'flc'


def _replay(bag, tmp_path, domain, *extra):
    js = tmp_path / f'replay_{domain}.json'
    res = _cli('replay', bag, '--out', tmp_path / f'out_{domain}', '--json', js,
               '--domain-id', domain, *extra)
    assert res.returncode == 0, res.stdout + res.stderr
    assert not _processes_in_domain(domain), 'replay left processes behind'
    return json.loads(js.read_text()), res


def test_same_controller_reproduces_the_recorded_commands(lockstep_bag, tmp_path):
    src = read_run(lockstep_bag)
    assert src.controller_parameters['mode'] == 'flc'    # stored by the recorder
    fig, _ = _replay(lockstep_bag, tmp_path, 72)        # mode and gains from the bag
    assert fig['mode'] == 'flc'
    n = int(np.unique(src.command_state_stamp[src.command_state_stamp >= 0]).size)
    assert fig['states_replayed'] == src.stamp.size and fig['states_unanswered'] == 0
    assert fig['commands_compared'] == n > 200
    assert max(fig['max_abs_difference_nm']) <= 1e-9, fig['max_abs_difference_nm']
    # the new bag: the same states, one command naming each
    out = read_run(fig['out'], require=('joint_states', 'commands', 'reference'))
    np.testing.assert_array_equal(out.stamp, src.stamp)
    np.testing.assert_array_equal(out.q, src.q)
    np.testing.assert_array_equal(np.sort(out.command_state_stamp), src.stamp)
    assert out.controller_parameters['mode'] == 'flc'      # the replay's own, stored with it


def test_another_mode_gives_what_if_torques_and_a_plot(lockstep_bag, tmp_path):
    fig, res = _replay(lockstep_bag, tmp_path, 73, '--mode', 'pd')
    assert fig['mode'] == 'pd' and fig['commands_compared'] > 200
    assert max(fig['max_abs_difference_nm']) > 1.0     # pd's law is not flc's
    png = next((tmp_path / 'out_143').glob('*_torques.png'))
    assert png.read_bytes()[:4] == b'\x89PNG'
    assert 'largest difference per joint' in res.stdout


def test_bad_input_is_one_line(lockstep_bag, tmp_path):
    res = _cli('replay', tmp_path / 'nope', '--out', tmp_path / 'o', '--domain-id', 74)
    assert res.returncode == 2 and 'bag not found' in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    res = _cli('replay', lockstep_bag, '--out', tmp_path / 'o', '--domain-id', 74,
               '--joints', 'joint_1', 'joint_2', 'elbow')
    assert res.returncode == 2 and 'has no joint elbow' in res.stderr
    assert 'Traceback' not in res.stderr
    assert not _processes_in_domain(74)


def _foreign_bag(path, src):
    """
    Write the lockstep run's states as another driver records them (rosbags, sqlite3).

    Six joints in another order on a namespaced topic, no reference and no commands.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    names = ['joint_6', 'joint_3', 'joint_1', 'joint_5', 'joint_2', 'joint_4']
    with Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c = w.add_connection('/arm/joint_states', 'sensor_msgs/msg/JointState', typestore=ts)
        for k, stamp in enumerate(src.stamp):
            def col(a):
                return np.array([a[k, int(n[-1]) - 1] if int(n[-1]) <= 3 else 0.5
                                 for n in names])
            sec, nsec = divmod(int(stamp), 10**9)
            m = T['sensor_msgs/msg/JointState'](
                header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
                    sec=sec, nanosec=nsec), frame_id=''),
                name=names, position=col(src.q), velocity=col(src.qd), effort=col(src.effort))
            w.write(c, int(stamp) + 1000,
                    bytes(ts.serialize_cdr(m, 'sensor_msgs/msg/JointState')))
    return path


def test_foreign_bag_with_a_scenario(lockstep_bag, tmp_path):
    src = read_run(lockstep_bag)
    bag = _foreign_bag(tmp_path / 'arm', src)
    fig, res = _replay(bag, tmp_path, 75, '--mode', 'flc', '--scenario', 'step')
    assert fig['states_topic'] == '/arm/joint_states'
    assert fig['states_replayed'] == src.stamp.size and fig['states_unanswered'] == 0
    assert fig['commands_compared'] == 0 and 'nothing to compare' in res.stdout
    # the scenario's step starting at the first state is the lockstep run's own reference:
    # the controller's code gives the recorded commands again
    out = read_run(fig['out'])
    pairs = np.isin(src.command_state_stamp, out.command_state_stamp)
    _, first = np.unique(src.command_state_stamp, return_index=True)
    mine = first[pairs[first]]
    order = np.argsort(out.command_state_stamp)
    np.testing.assert_allclose(out.commands[order], src.commands[mine], rtol=0, atol=1e-9)


def test_states_to_replay_sorts_and_leaves_out_what_the_controller_refuses(tmp_path):
    """Out-of-order and repeated stamps, and a gripper's own messages on the topic."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from puma_fuzzy_ctc.nodes.replayer import states_to_replay
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types

    def state(names, stamp):
        sec, nsec = divmod(stamp, 10**9)
        return bytes(ts.serialize_cdr(T['sensor_msgs/msg/JointState'](
            header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
                sec=sec, nanosec=nsec), frame_id=''),
            name=names, position=np.zeros(len(names)), velocity=np.zeros(len(names)),
            effort=np.zeros(0)), 'sensor_msgs/msg/JointState'))
    arm = ['joint_2', 'joint_1', 'joint_3']
    stamps = [0, 2, 1, 3, 3, 5, 4]            # two swaps and one repeat
    with Writer(tmp_path / 'b', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=ts)
        for k, s in enumerate(stamps):
            w.write(c, k, state(arm, 10**9 + s * 10**6))
            w.write(c, k, state(['gripper'], 10**9 + s * 10**6))
    states, warnings, _ = states_to_replay(tmp_path / 'b', '/joint_states',
                                           ['joint_1', 'joint_2', 'joint_3'])
    assert [s for s, _ in states] == [10**9 + s * 10**6 for s in range(6)]
    assert any('7 states lack' in w for w in warnings)
    assert any('1 states repeat the previous stamp' in w for w in warnings)


def test_states_the_controller_refuses_stop_the_replay_in_one_line(lockstep_bag, tmp_path):
    """A driver publishing positions only: the controller's gate refuses every state."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    with Writer(tmp_path / 'b', version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=ts)
        for k in range(50):
            m = T['sensor_msgs/msg/JointState'](
                header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
                    sec=100, nanosec=k * 10**6), frame_id=''),
                name=['joint_1', 'joint_2', 'joint_3'], position=np.zeros(3),
                velocity=np.zeros(0), effort=np.zeros(0))
            w.write(c, k, bytes(ts.serialize_cdr(m, 'sensor_msgs/msg/JointState')))
    res = _cli('replay', tmp_path / 'b', '--mode', 'flc', '--scenario', 'step',
               '--out', tmp_path / 'o', '--domain-id', 76)
    assert res.returncode == 2, res.stdout + res.stderr
    errors = [ln for ln in res.stderr.splitlines() if 'error:' in ln]
    assert len(errors) == 1 and 'answered none of the first 3 states' in errors[0], res.stderr
    assert 'Traceback' not in res.stderr
    assert not _processes_in_domain(76)


def test_controller_parameters_for_the_replay(lockstep_bag):
    from types import SimpleNamespace

    from puma_fuzzy_ctc.cli.replay import controller_parameters
    from puma_fuzzy_ctc.errors import UserError
    run = read_run(lockstep_bag)
    stored = dict(run.controller_parameters, gains_file='/nonexistent/gains.yaml')

    def args(**kw):
        return SimpleNamespace(**{'mode': '', 'gains': '', 'rules': '', 'bag': 'b', **kw})
    params, warnings = controller_parameters(stored, run, args())
    assert params['mode'] == 'flc' and params['gains.flc.kp'] == stored['gains.flc.kp']
    assert params['use_sim_time'] is True and params['max_state_age'] == 3600.0
    assert 'autostart' not in params and 'executor' not in params
    assert params['gains_file'] == '' and any('not here' in w for w in warnings)
    assert controller_parameters(stored, run, args(mode='pd'))[0]['mode'] == 'pd'
    with pytest.raises(UserError, match='give --mode'):
        controller_parameters(None, run, args())
    from puma_fuzzy_ctc.graph.schema import ControllerConfig
    if 'rules_file' not in {s.name for s in ControllerConfig.PARAMETERS}:
        with pytest.raises(UserError, match='no rules_file parameter yet'):
            controller_parameters(stored, run, args(rules='rules.yaml'))


def test_rules_file_parameter_replaces_the_fuzzy_table(lockstep_bag, tmp_path):
    """The controller's ``rules_file``: lyapunov mode with the flc table answers as flc."""
    table = tmp_path / 'flc_table.yaml'
    res = _cli('rules', '--mode', 'flc', '--yaml')
    assert res.returncode == 0, res.stderr
    table.write_text(res.stdout)
    # flc and lyapunov differ only by their table (same default gains), so the recorded flc
    # commands are reproduced once lyapunov mode runs on the flc table, and not without it
    fig, _ = _replay(lockstep_bag, tmp_path, 77, '--mode', 'lyapunov', '--rules', table)
    assert fig['commands_compared'] > 200
    assert max(fig['max_abs_difference_nm']) <= 1e-9, fig['max_abs_difference_nm']
    fig, _ = _replay(lockstep_bag, tmp_path, 78, '--mode', 'lyapunov')
    assert max(fig['max_abs_difference_nm']) > 1e-3

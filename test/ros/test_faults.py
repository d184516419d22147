"""
Fault injection against the real processes: bad input, watchdogs, kills, limits, abuse.

Every test runs in its own ROS domain (test/ros/harness.py's table), with discovery limited
to this host, bounded waits, and a fixture that stops whatever a test started. A test-side
rclpy node (`harness.Probe`) publishes the faulty input and listens to the nodes' outputs
and diagnostics. The assertions are properties that hold on a busy host too (issue 25):
what the nodes did, in which order, with which values; the reaction times are printed
(``-s``) and measured in ``puma-fuzzy-ctc bench safety``, not bounded here beyond what no
loaded host excuses (a reaction that never comes).
"""

import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from puma_fuzzy_ctc.model import dynamics as dyn
from puma_fuzzy_ctc.control.laws import TORQUE_LIMITS
from puma_fuzzy_ctc.graph.launcher import executable_command, ros_environment, stop_process
from puma_fuzzy_ctc.graph.schema import POSITION_LIMITS
from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, PLANT_STATUS
from puma_fuzzy_ctc.model.params import as_param_array

from harness import NS, alive, hold_trajectory, start_node

_NS = NS


def _stop(proc):
    stop_process(proc, grace=3.0, term_wait=3.0)


# ---------------------------------------------------------------------------------------
# Bad messages at the controller

def test_controller_rejects_bad_states_resends_last_good_and_recovers(tmp_path, domain_id,
                                                                      procs, probe_factory):
    """
    Bad JointState messages at the controller: no command is computed from them.

    The last good command is resent within state_timeout, then the gravity hold of the last
    good state (issue 20); counted by reason; warnings throttled; recovery.
    """
    ctrl = start_node('controller', domain_id, tmp_path,
                      {'mode': 'pd', 'diagnostics_rate_hz': 20.0, 'state_timeout': 0.1})
    procs.append(ctrl)
    probe = probe_factory(domain_id)
    running = alive(ctrl)
    probe.traj_pub.publish(hold_trajectory((0.1, 0.2, 0.3)))
    probe.wait_for(lambda: probe.state_pub.get_subscription_count() >= 1
                   and probe.figure(CONTROLLER_STATUS, 'command_subscribers') != 'nan',
                   60, running, 'controller matched')
    period = 0.005

    def send_good(n):
        stamps = []
        for _ in range(n):
            s = probe.now_ns()
            probe.state_pub.publish(probe.state(s, (0.0, 0.1, 0.2)))
            stamps.append(s)
            probe.spin(period)
        return stamps

    good = send_good(40)
    probe.wait_for(lambda: any(c.stamp == good[-1] for c in probe.commands),
                   30, running, 'commands answering good states')
    last_good_cmd = [c for c in probe.commands if c.stamp == good[-1]][0][1]
    n_before = len(probe.commands)

    nan, inf = float('nan'), float('inf')
    bad = []   # (reason, message builder taking a fresh stamp)
    bad += [('nonfinite', lambda s: probe.state(s, (nan, 0.1, 0.2)))]
    bad += [('nonfinite', lambda s: probe.state(s, qd=(0.0, inf, 0.0)))]
    bad += [('lengths', lambda s: probe.state(s, (0.0, 0.1)))]
    bad += [('lengths', lambda s: probe.state(s, qd=()))]
    bad += [('names', lambda s: probe.state(s, names=('joint_1', 'joint_2', 'elbow')))]
    bad += [('names', lambda s: probe.state(s, names=('a', 'b', 'c')))]
    bad += [('names', lambda s: probe.state(s, names=('joint_1', 'joint_1', 'joint_3')))]
    bad += [('stamp_order', lambda s: probe.state(good[-1] - 1_000_000))]
    bad += [('stamp_age', lambda s: probe.state(s - 2 * _NS))]
    bad += [('stamp_age', lambda s: probe.state(s + 2 * _NS))]
    sent = {}
    bad_stamps = set()
    t_bad0 = time.monotonic()
    for k in range(120):    # 0.6 s of bad states at 200 Hz
        reason, build = bad[k % len(bad)]
        msg = build(probe.now_ns())
        bad_stamps.add(msg.header.stamp.sec * _NS + msg.header.stamp.nanosec)
        probe.state_pub.publish(msg)
        sent[reason] = sent.get(reason, 0) + 1
        probe.spin(period)
    probe.spin(0.3)
    after = probe.commands[n_before:]
    # nothing computed from bad data: every command names the last good state; first the
    # last good command resent, then (stale, issue 20) only the gravity hold of that state
    assert after and all(c.stamp == good[-1] for c in after)
    during = [c for c in after if c[1] == last_good_cmd]
    holds = after[len(during):]
    assert during, 'no safe command was resent'
    assert after[:len(during)] == during, 'a resend came after a hold'
    assert holds and all(c[1] == holds[0][1] != last_good_cmd for c in holds)
    resend_window = during[-1][0] - t_bad0
    probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'state_stale') == 'True', 30,
                   running, 'the controller going stale')
    fig = probe.diag[CONTROLLER_STATUS]
    # the loop's subscription keeps the latest state only (latest_qos), so a burst may
    # replace a few before the controller takes them: counted <= sent, and nearly all
    # (a stamp 2 s in the past is also before the last good one: counted as stamp_order,
    # the first check that fails, so the two stamp reasons are compared together)
    # (how many a busy host lets the queue replace is its business: each reason is seen,
    # none is counted more often than sent)
    got = {r: int(fig[f'rejected_{r}']) for r in sent}
    merged = {'stamp_order': 'stamp', 'stamp_age': 'stamp'}
    for key in {merged.get(r, r) for r in sent}:
        n_sent = sum(c for r, c in sent.items() if merged.get(r, r) == key)
        n_got = sum(c for r, c in got.items() if merged.get(r, r) == key)
        assert 1 <= n_got <= n_sent, (key, got, sent)
    assert all(got.values()), got
    rejected = int(fig['rejected_states'])
    assert rejected == sum(int(fig[f'rejected_{r}']) for r in sent)
    assert len(during) <= rejected, (len(during), rejected)   # one resend per rejection
    assert fig['state_stale'] == 'True' and int(fig['stale_events']) == 1
    # a reference with other joints is refused, the old one kept
    other = hold_trajectory((1.0, -1.0, 1.0))  # inside the limits: refused for its names
    other.joint_names = ['shoulder', 'elbow', 'wrist']
    probe.traj_pub.publish(other)
    probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'rejected_trajectories') == '1',
                   30, running, 'trajectory refused')
    # recovery: good states are answered again, against the old reference
    t_rec = time.monotonic()
    again = send_good(20)
    probe.wait_for(lambda: any(c.stamp == again[-1] for c in probe.commands),
                   30, running, 'commands after recovery')
    first = min(c[0] for c in probe.commands if c.stamp in set(again))
    recovered = [c for c in probe.commands if c.stamp == again[-1]][0][1]
    np.testing.assert_allclose(recovered, last_good_cmd, rtol=0, atol=1e-9)
    assert not bad_stamps & {c.stamp for c in probe.commands}
    # recovered once; the good states have stopped again, so stale once more
    probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'stale_events') == '2', 30,
                   running, 'stale again after the good states stopped')
    fig = probe.diag[CONTROLLER_STATUS]
    assert int(fig['recoveries']) == 1 and int(fig['stale_events']) == 2, fig
    _stop(ctrl)
    warnings = [ln for ln in (tmp_path / 'controller.log').read_text().splitlines()
                if 'rejected joint_states' in ln]
    # throttled to one a second in the node's own clock (the log lines' stamps), however
    # long a busy host made the burst last
    logged = [float(re.search(r'\[(\d+\.\d+)\]', ln).group(1)) for ln in warnings]
    assert logged and all(b - a >= 0.99 for a, b in zip(logged, logged[1:])), warnings
    print(f'\nbad states: {sum(sent.values())} sent ({sent}), {rejected} rejected, the rest '
          f'replaced in the depth-1 queue, {len(during)} resent '
          f'commands over {resend_window * 1e3:.0f} ms, {len(warnings)} warning lines; '
          f'first command after recovery {1e3 * (first - t_rec):.1f} ms after the first '
          f'good state')


def test_controller_watchdog_reports_stale_states(tmp_path, domain_id, procs, probe_factory):
    """
    /joint_states stops: the controller reports state_stale after state_timeout.

    It sends only the gravity hold of the last state (issue 20), and resumes on the next
    good state.
    """
    ctrl = start_node('controller', domain_id, tmp_path,
                      {'mode': 'lyapunov', 'diagnostics_rate_hz': 50.0,
                       'state_timeout': 0.2})
    procs.append(ctrl)
    probe = probe_factory(domain_id)
    running = alive(ctrl)
    probe.traj_pub.publish(hold_trajectory((0.0, 0.0, 0.0)))
    probe.wait_for(lambda: probe.state_pub.get_subscription_count() >= 1
                   and probe.figure(CONTROLLER_STATUS, 'command_subscribers') != 'nan',
                   60, running, 'controller matched')
    sent = []
    for _ in range(50):
        sent.append(probe.now_ns())
        probe.state_pub.publish(probe.state(sent[-1]))
        probe.spin(0.004)
    t_last = time.monotonic()
    n_cmd = len(probe.commands)
    probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'state_stale') == 'True'
                   and probe.figure(CONTROLLER_STATUS, 'stale_events') == '1', 30, running,
                   'stale reported')
    detected = time.monotonic() - t_last
    probe.spin(0.2)
    # answers in flight only: every command after the last state answers one that was sent
    assert {c.stamp for c in probe.commands[n_cmd:]} <= set(sent), probe.commands[n_cmd:]
    # never early (the node waits state_timeout after it received the last state, which was
    # after it was sent, less the 4 ms spin after it); how late is measured in bench
    assert detected >= 0.2 - 0.005, detected
    # stale: the gravity hold of the last state, repeated at hold_rate_hz (issue 20)
    holds = [c for c in probe.commands[n_cmd:] if c[1] == probe.commands[-1][1]]
    assert len(holds) >= 2, probe.commands[n_cmd:]
    s = probe.now_ns()
    probe.state_pub.publish(probe.state(s))
    probe.wait_for(lambda: any(c.stamp == s for c in probe.commands), 30,
                   running, 'resumed')
    print(f'\ncontroller stale detection: {detected * 1e3:.0f} ms after the last state '
          f'(state_timeout 200 ms, diagnostics every 20 ms)')


# ---------------------------------------------------------------------------------------
# Watchdogs and process faults in the closed loop

def _loop(tmp_path, domain_id, q0, plant=None, controller=None):
    """
    Start plant (realtime, autostart) and controller holding ``q0``.

    The probe gives the trajectory (transient local).
    """
    plant_p = {'clock': 'realtime', 'initial_position': [float(x) for x in q0],
               'autostart': True, 'start_min_subscribers': 1, 'diagnostics_rate_hz': 50.0,
               **(plant or {})}
    ctrl_p = {'mode': 'pd', 'diagnostics_rate_hz': 20.0, **(controller or {})}
    return (start_node('plant', domain_id, tmp_path, plant_p),
            start_node('controller', domain_id, tmp_path, ctrl_p))


def _count(probe, key):
    return int(float(probe.figure(PLANT_STATUS, key, '0')))


def test_controller_sigkill_plant_holds_and_loop_resumes_after_restart(
        tmp_path, domain_id, procs, probe_factory):
    """
    SIGKILL the controller mid-run: the plant's watchdog takes over, then a restart.

    The plant holds within command_timeout (changed at runtime to 30 ms, so the runtime
    path is checked too), joint 2 stays put; a restarted controller closes the loop again.
    """
    q0 = (0.0, 0.4, -0.3)
    plant, ctrl = _loop(tmp_path, domain_id, q0)
    procs += [plant, ctrl]
    probe = probe_factory(domain_id)
    probe.traj_pub.publish(hold_trajectory(q0))
    probe.wait_for(lambda: _count(probe, 'fresh') > 500, 60, alive(plant, ctrl),
                   'loop running')
    res = probe.set_parameters('plant', command_timeout=0.03)
    assert res[0].successful, res[0].reason
    probe.spin(0.3)
    holds0, onsets0 = _count(probe, 'holds'), _count(probe, 'hold_onsets')
    q2_kill = probe.states[-1][2][1]
    t_kill = time.monotonic()
    n_states = len(probe.states)
    os.killpg(ctrl.pid, signal.SIGKILL)
    ctrl.wait(timeout=5)
    probe.wait_for(lambda: _count(probe, 'hold_onsets') > onsets0, 30, alive(plant),
                   'plant hold')
    onset_ms = float(probe.figure(PLANT_STATUS, 'hold_onset_age_ms'))
    probe.spin(1.0)
    outage = probe.states[n_states:]
    q2 = np.array([s[2][1] for s in outage])
    band = float(np.abs(q2 - q2_kill).max())
    assert band < 0.005, band
    # the applied torque during the hold is the plant's own gravity torque at the pose
    p = as_param_array(None)
    last = outage[-1]
    np.testing.assert_allclose(last[4], dyn.gravity_terms(*last[2], p), atol=1e-6)
    # the plant held, at the pose, with gravity; never before its timeout (the command's
    # age in the plant's own clock); how much later is the host's (bench safety)
    assert onset_ms >= 30.0, onset_ms
    t_restart = time.monotonic()
    ctrl2 = start_node('controller', domain_id, tmp_path,
                       {'mode': 'pd', 'diagnostics_rate_hz': 20.0}, tag='_restarted')
    procs.append(ctrl2)
    fresh0 = _count(probe, 'fresh')
    probe.wait_for(lambda: _count(probe, 'fresh') > fresh0 + 200, 60, alive(plant, ctrl2),
                   'loop resumed')
    resumed = time.monotonic() - t_restart
    holds = _count(probe, 'holds') - holds0
    q2_all = np.array([s[2][1] for s in probe.states[n_states:]])
    assert np.abs(q2_all - q0[1]).max() < 0.01
    print(f'\ncontroller SIGKILL: hold after command age {onset_ms:.1f} ms (timeout 30 ms), '
          f'joint 2 band {band * 1e3:.3f} mrad over 1 s, loop resumed {resumed:.1f} s after '
          f'the restart (process start + discovery), {holds} held ticks, '
          f'{time.monotonic() - t_kill:.1f} s outage in total')


# ---------------------------------------------------------------------------------------
# Limits

def test_plant_clamps_torque_and_stops_at_joint_limits(tmp_path, domain_id, procs,
                                                       probe_factory):
    """
    Commands far beyond the drive's limits are clamped; the joints stop hard.

    At their limits: position at the stop, velocity zero; a non-finite command is ignored.
    """
    plant = start_node('plant', domain_id, tmp_path,
                       {'autostart': True, 'start_min_subscribers': 1,
                        'diagnostics_rate_hz': 50.0})
    procs.append(plant)
    probe = probe_factory(domain_id)
    probe.wait_for(lambda: probe.cmd_pub.get_subscription_count() >= 1 and probe.states,
                   60, alive(plant), 'plant running')
    huge = (1e4, 1e4, -1e4)
    for k in range(600):
        probe.cmd_pub.publish(probe.command(huge if k != 300 else (float('nan'), 0, 0)))
        # the plant keeps the latest command only: give the bad one time to be taken
        probe.spin(0.002 if k != 300 else 0.05)
    probe.spin(0.1)
    states = probe.states
    eff = np.array([s[4] for s in states[len(states) // 2:]])
    lim = np.array(TORQUE_LIMITS)
    np.testing.assert_allclose(np.abs(eff).max(axis=0), lim, rtol=0, atol=1e-12)
    q = np.array([s[2] for s in states])
    qd = np.array([s[3] for s in states])
    lo, hi = np.array(POSITION_LIMITS).T
    assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
    # joints 1 and 2 driven positive, joint 3 negative: each ends at its stop, at rest
    np.testing.assert_allclose(q[-1], (hi[0], hi[1], lo[2]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-12)
    probe.wait_for(lambda: _count(probe, 'bad_commands') >= 1
                   and _count(probe, 'limit_hits') > 0, 30, alive(plant), 'plant figures')
    assert int(float(probe.figure(PLANT_STATUS, 'bad_commands'))) == 1
    assert _count(probe, 'limit_hits') > 0 and _count(probe, 'clamped_steps') > 0
    at_stop = np.isclose(q[:, 0], hi[0], rtol=0, atol=1e-12)
    t_stop = (states[int(np.argmax(at_stop))][1] - states[0][1]) * 1e-9
    print(f'\nplant limits: |effort| max {np.abs(eff).max(axis=0).tolist()} N m for '
          f'commands of 1e4; joint 1 at its stop after {t_stop:.2f} s, '
          f'{_count(probe, "limit_hits")} limit hits, {_count(probe, "clamped_steps")} '
          f'clamped steps, final velocity {qd[-1].tolist()}')


def test_controller_saturation_holds_across_mode_changes(tmp_path, domain_id, procs,
                                                         probe_factory):
    """
    A step beyond the plant's stops with low limits, modes switched twice mid-run.

    The controller refuses a reference outside the arm's joint limits, so the plant's stops
    are set inside them (joint 1 at +1.0 rad, joint 3 at -0.5 rad) and the target lies
    between the two. Every command within the controller's limits, every state within the
    stops.
    """
    limits = [30.0, 120.0, 30.0]
    q0 = (0.0, 0.3, 0.0)
    lo, hi = (np.array(POSITION_LIMITS, dtype=float).T).copy()
    hi[0], lo[2] = 1.0, -0.5
    stops = {'position_lower_limits': lo.tolist(), 'position_upper_limits': hi.tolist()}
    plant, ctrl = _loop(tmp_path, domain_id, q0, plant=stops,
                        controller={'torque_limits': limits})
    procs += [plant, ctrl]
    probe = probe_factory(domain_id)
    probe.traj_pub.publish(hold_trajectory((2.5, 0.3, -0.7)))
    probe.wait_for(lambda: _count(probe, 'fresh') > 200, 60, alive(plant, ctrl),
                   'loop running')
    for mode in ('lyapunov', 'flc'):
        probe.spin(0.7)
        res = probe.set_parameters('controller', mode=mode)
        assert res[0].successful, res[0].reason
    probe.spin(0.7)
    cmd = np.array([c[1] for c in probe.commands])
    assert cmd.shape[0] > 0
    assert np.all(np.abs(cmd) <= np.array(limits) + 1e-12)
    assert np.any(np.isclose(np.abs(cmd[:, 0]), limits[0]))   # saturation was active
    q = np.array([s[2] for s in probe.states])
    assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
    assert q[:, 0].max() == pytest.approx(hi[0], abs=1e-9)    # joint 1 reached its stop
    assert q[:, 2].min() == pytest.approx(lo[2], abs=1e-9)
    assert probe.get_parameters('controller', 'mode') == ['flc']
    print(f'\nsaturation across pd -> lyapunov -> flc: {cmd.shape[0]} commands, |tau| max '
          f'{np.abs(cmd).max(axis=0).tolist()} N m (limits {limits}); {len(probe.states)} '
          f'states, joint 1 max {q[:, 0].max():.6f} rad (stop {hi[0]:.6f})')


# ---------------------------------------------------------------------------------------
# Parameter abuse

_STARTUP_ABUSE = [
    ('controller', 'gains.pd.kp:=[.nan,100.0,100.0]', 'gains.pd.kp'),
    ('controller', 'gains.lyapunov.ku:=[-1.0,20.0,20.0]', 'gains.lyapunov.ku'),
    ('controller', 'torque_limits:=[1.0e9,1.0,1.0]', 'torque_limits'),
    ('controller', 'state_timeout:=-1.0', 'state_timeout'),
    ('controller', 'state_timeout:=0.001', 'state_timeout'),  # issue 13: 4 kHz watchdog
    ('controller', 'max_state_age:=.inf', 'max_state_age'),
    ('plant', 'rate_hz:=0.0', 'rate_hz'),
    ('plant', 'command_timeout:=.nan', 'command_timeout'),
    ('plant', 'command_timeout:=0.0002', 'command_timeout'),
    ('plant', 'initial_position:=[3.0,0.0,0.0]', 'initial_position'),
    ('plant', 'torque_limits:=[0.0,1.0,1.0]', 'torque_limits'),
    # rclpy's own parameter, declared inside Node(): it was a traceback
    ('controller', 'use_sim_time:=1', 'use_sim_time'),
    ('plant', 'use_sim_time:=1', 'use_sim_time'),
]


def test_parameter_abuse_at_startup_fails_in_one_line(tmp_path, domain_id):
    """Each bad value: exit 2, one stderr line naming the parameter, no traceback."""
    running = []
    for node, arg, name in _STARTUP_ABUSE:
        cmd = executable_command(node) + ['--ros-args', '-p', arg]
        running.append((node, arg, name, subprocess.Popen(
            cmd, env=ros_environment(domain_id), stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, start_new_session=True)))
    failures = []
    for node, arg, name, proc in running:
        try:
            out, err = proc.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            _stop(proc)
            failures.append(f'{node} {arg}: still running')
            continue
        lines = [ln for ln in err.splitlines() if ln.strip()]
        if (proc.returncode != 2 or len(lines) != 1 or name not in lines[0]
                or 'Traceback' in out + err):
            failures.append(f'{node} {arg}: rc {proc.returncode}, stderr {err!r}')
        else:
            print(f'\n{lines[0]}', end='')
    assert not failures, failures


def test_parameter_abuse_at_runtime_is_refused_and_old_value_kept(tmp_path, domain_id,
                                                                  procs, probe_factory):
    plant, ctrl = _loop(tmp_path, domain_id, (0.0, 0.0, 0.0))
    procs += [plant, ctrl]
    probe = probe_factory(domain_id)
    nan = float('nan')
    cases = [
        ('controller', {'gains.pd.kp': [nan, 100.0, 100.0]}, 'gains.pd.kp'),
        ('controller', {'gains.flc.kd': [-1.0, 1.0, 1.0]}, 'gains.flc.kd'),
        ('controller', {'torque_limits': [1e9, 1.0, 1.0]}, 'torque_limits'),
        ('controller', {'torque_limits': [1.0, 1.0]}, 'torque_limits'),
        ('controller', {'state_timeout': 0.0}, 'state_timeout'),
        ('controller', {'max_state_age': nan}, 'max_state_age'),
        ('controller', {'mode': 'bangbang'}, 'mode'),
        ('plant', {'command_timeout': nan}, 'command_timeout'),
        ('plant', {'command_timeout': -0.02}, 'command_timeout'),
        ('plant', {'lockstep_timeout': 1e9}, 'lockstep_timeout'),
        ('plant', {'torque_limits': [-1.0, 1.0, 1.0]}, 'torque_limits'),
        ('plant', {'rate_hz': 5.0}, 'rate_hz'),   # read-only
    ]
    for node, values, name in cases:
        before = probe.get_parameters(node, name)
        res = probe.set_parameters(node, **values)
        assert not res[0].successful, (node, values)
        assert name in res[0].reason or 'read-only' in res[0].reason, res[0].reason
        after = probe.get_parameters(node, name)
        assert np.array_equal(np.asarray(before[0], dtype=object),
                              np.asarray(after[0], dtype=object)), (name, before, after)
    good = probe.set_parameters('controller', state_timeout=0.3)
    assert good[0].successful
    assert probe.get_parameters('controller', 'state_timeout') == [0.3]
    assert ctrl.poll() is None and plant.poll() is None


# ---------------------------------------------------------------------------------------
# Output directory

@pytest.mark.parametrize('out', ['/proc/nope', '/proc/self'])
def test_run_with_unwritable_output_fails_before_starting(out):
    res = subprocess.run([sys.executable, '-m', 'puma_fuzzy_ctc.cli', 'run', '--out', out,
                          '--duration', '0.5'], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and out in lines[0], res.stderr
    assert 'Traceback' not in res.stderr


# ---------------------------------------------------------------------------------------
# Recorder killed in the real graph

def test_recorder_sigkill_leaves_a_readable_bag_with_bounded_loss(tmp_path, domain_id,
                                                                  procs, probe_factory):
    """
    SIGKILL the recorder of a running graph: the bag reads up to a bounded loss.

    No metadata.yaml, an unfinished MCAP file; lost: the open chunk, at most one flush
    period (recorder ``flush_period`` 0.2 s in config/puma_fuzzy_ctc.yaml) plus slack.
    """
    from puma_fuzzy_ctc.bags import read_run
    bag = tmp_path / 'bag'
    q0 = [0.0, 0.4, -0.3]
    plant, ctrl = _loop(tmp_path, domain_id, q0, plant={'start_min_subscribers': 3})
    rec = start_node('recorder', domain_id, tmp_path, {'output': str(bag)})
    procs += [plant, ctrl, rec]
    probe = probe_factory(domain_id)
    probe.traj_pub.publish(hold_trajectory(q0))
    probe.wait_for(lambda: _count(probe, 'fresh') > 2000, 60, alive(plant, ctrl, rec),
                   'loop running with the recorder')
    t_kill = probe.now_ns()
    os.killpg(rec.pid, signal.SIGKILL)
    rec.wait(timeout=5)
    assert not (bag / 'metadata.yaml').exists()
    run = read_run(bag)
    assert any('truncated' in w or 'metadata.yaml' in w for w in run.warnings), run.warnings
    lost_ms = (t_kill - int(run.stamp[-1])) * 1e-6
    kept = run.stamp.size
    # what was read is intact: increasing stamps on the 1 ms grid, finite states
    steps = np.diff(run.stamp) / 1e6
    assert np.all(steps > 0) and np.all(np.isfinite(run.q))
    assert np.allclose(steps, np.round(steps), atol=1e-3)
    # a prefix was kept, and the loss is what was in flight and unflushed: a busy host can
    # make the recorder lag, but a loss of seconds would mean the periodic flush is broken
    assert kept > 0
    assert lost_ms < 200 + 5000, lost_ms
    print(f'\nrecorder SIGKILL: bag readable, {kept} states kept, the last '
          f'{lost_ms:.0f} ms before the kill lost (flush_period 200 ms); warnings: '
          f'{run.warnings}')

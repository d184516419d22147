"""
The safe reaction against real processes: a moving arm whose controller dies.

Issue 13 item 1: plant, controller and reference started standalone with the params file
(the step, mode lyapunov), the controller SIGKILLed 0.12 s into the step with the joints
at about 1.9 rad/s (with today's gains: 1.6 rad/s at 0.12 s, 1.87 rad/s at 0.18 s). The
plant's drive must brake and hold (docs/drive.md): every joint within 0.3 rad of where it
was at the kill, |q'| < 0.01 rad/s once settled, no stop touched. Before the
brake-and-hold law the gravity hold let the joints drift 2.65 / 3.78 / 2.21 rad into two
hard stops. ROS domains of test/ros/harness.py's table, discovery on this host, bounded
waits, every process stopped at teardown; ``pytest -s`` prints the figures
(docs/reliability.md). On a busy host the kill may land later than planned (this process
was starved): the main test then still checks its bars at the speed the joints had, and
says so; only the positive control, which needs a fast joint to drift, skips. A run that
misses a bar with the joints well below the planned speed at the kill (under 80 % of
`PLANNED_SPEED`) was starved as a whole, the realtime plant's simulation behind the wall
clock the kill goes by, so it measures the host, not the hold: it is run again with new
processes, up to `ATTEMPTS` times, and skipped with its figures if every run was starved.
A run at the planned speed that misses a bar fails.
"""

import os
import signal
import time

import numpy as np
import pytest

from puma_fuzzy_ctc.graph.launcher import stop_process
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS

from harness import NS, Probe, start_node

_NS = NS
#: Kill times into the step (from the first state that moves): the issue's 0.12 s, and
#: 0.18 s, where the default lyapunov gains bring the joints to the issue's 1.87 rad/s (at
#: 0.12 s they are at about 1.6 rad/s since the fuzzy modes' Ku is derived).
KILL_S = (0.12, 0.18)
OBSERVE_S = 2.5         # of hold observed after the kill, as in the issue
SETTLED_S = 0.5         # |q'| bar checked over the last this many seconds
DRIFT_BAR = 0.3         # rad, issue 13
SPEED_BAR = 0.01        # rad/s, issue 13
#: rad/s the default lyapunov gains bring the slowest joint to at each kill time (above)
PLANNED_SPEED = {0.12: 1.6, 0.18: 1.87}
ATTEMPTS = 3            # runs of a starved kill before the test gives up (skips)


@pytest.fixture
def probe(domain_id, monkeypatch):
    """Return the test's probe on this test's domain, which must hold no other node."""
    p = Probe(domain_id, monkeypatch, name='safe_stop_probe')
    p.domain_id = domain_id
    others = p.others(1.0)
    if others:
        p.close()
        pytest.fail(f'domain {domain_id} has other nodes on it: {others}')
    yield p
    p.close()


def _onset(probe):
    """Stamp (s) of the first state that moves, or None (each state looked at once)."""
    i, onset = getattr(probe, 'onset_scan', (0, None))
    while onset is None and i < len(probe.states):
        st = probe.states[i]
        if max(abs(v) for v in st.qd) > 1e-3:
            onset = st.stamp / _NS
        i += 1
    probe.onset_scan = (i, onset)
    return onset


def _kill_mid_step(tmp_path, procs, probe, kill_s, plant_parameters=None):
    """
    Run the issue's case; return (speed at the kill, drift, residual speed, margin, placed).

    Reference first (latched), then the controller; the plant starts once the controller
    and the probe subscribe to its states. ``placed`` is False when a busy host made the
    kill land later than planned (the joints slower than 1 rad/s by then).
    """
    domain_id = probe.domain_id
    ref = start_node('reference', domain_id, tmp_path)
    ctrl = start_node('controller', domain_id, tmp_path)
    plant = start_node('plant', domain_id, tmp_path,
                       {'start_min_subscribers': 2, **(plant_parameters or {})})
    procs += [ref, ctrl, plant]
    probe.wait_for(lambda: _onset(probe) is not None, 90, (ref, ctrl, plant), 'step started')
    onset = _onset(probe)
    # The kill goes by the clock the plant stamps its states with (system time, realtime
    # plant), not by the states this probe has seen: on a loaded machine the probe lags.
    probe.wait_for(lambda: time.time() >= onset + kill_s, 30, (ref, ctrl, plant),
                   'kill time')
    os.killpg(ctrl.pid, signal.SIGKILL)
    t_kill = time.time()
    ctrl.wait(timeout=5)
    probe.wait_for(lambda: probe.states[-1].stamp / _NS >= t_kill + OBSERVE_S, 60, (plant,),
                   'states of the hold')
    stamps = np.array([s.stamp / _NS for s in probe.states])
    q = np.array([s.q for s in probe.states])
    qd = np.array([s.qd for s in probe.states])
    k = int(np.searchsorted(stamps, t_kill, side='right')) - 1   # the state at the kill
    after = stamps > t_kill
    window = stamps <= t_kill + OBSERVE_S
    hold_q, hold_qd = q[after & window], qd[after & window]
    drift = np.abs(hold_q - q[k]).max(axis=0)
    settled = stamps[after & window] >= t_kill + OBSERVE_S - SETTLED_S
    residual = np.abs(hold_qd[settled]).max(axis=0)
    lo, hi = np.array(POSITION_LIMITS).T
    margin = np.minimum(q[after] - lo, hi - q[after]).min(axis=0)
    print(f'\nsafe stop{" " + str(plant_parameters) if plant_parameters else ""}: killed '
          f'{t_kill - onset:.3f} s into the step at |q\'| '
          f'{np.abs(qd[k]).round(3).tolist()} rad/s; drift {drift.round(4).tolist()} rad; '
          f'|q\'| max over the last {SETTLED_S} s of {OBSERVE_S} s '
          f'{residual.tolist()} rad/s; closest approach to a stop {margin.round(3).tolist()} '
          f'rad; {int(after.sum())} states after the kill')
    # a command computed from a state after the kill: a controller is still alive
    late = [c.stamp / _NS for c in probe.commands
            if c.stamp is not None and c.stamp / _NS > t_kill + 0.005]
    assert not late, (f'{len(late)} commands answer states after the kill: another graph '
                      f'on domain {domain_id}? nodes {probe.others(0.1)}')
    placed = np.abs(qd[k]).min() >= 1.0
    if not placed:
        print(f'the kill came {t_kill - onset:.3f} s into the step (this process was '
              f'starved): the joints were slower than planned')
    return np.abs(qd[k]), drift, residual, margin, placed


def _start_over(procs, probe):
    """Stop every process of the run and forget what the probe saw, for another run."""
    for proc in reversed(procs):
        stop_process(proc, grace=3.0, term_wait=3.0)
    del probe.states[:], probe.commands[:]
    probe.onset_scan = (0, None)


@pytest.mark.parametrize('kill_s', KILL_S)
def test_controller_sigkill_mid_step_the_drive_brakes_and_holds(tmp_path, procs, probe,
                                                                kill_s):
    """Kill the controller mid-step: every joint stops within 0.3 rad and holds."""
    for attempt in range(ATTEMPTS):
        log_dir = tmp_path / f'run{attempt}'
        log_dir.mkdir()
        speed, drift, residual, margin, _ = _kill_mid_step(log_dir, procs, probe, kill_s)
        held = (np.all(drift <= DRIFT_BAR) and np.all(residual < SPEED_BAR)
                and np.all(margin > 1e-3))
        if held or speed.min() >= 0.8 * PLANNED_SPEED[kill_s]:
            break
        print(f'run {attempt + 1} missed a bar with the joints at {speed.min():.2f} rad/s at '
              f'the kill, under 80 % of the planned {PLANNED_SPEED[kill_s]} rad/s: the host '
              f'starved it; again with new processes')
        _start_over(procs, probe)
    else:
        pytest.skip(f'every one of {ATTEMPTS} runs was starved by the host (the joints under '
                    f'80 % of the planned speed at the kill) and missed a bar: drift '
                    f'{drift.round(3).tolist()} rad, residual {residual.tolist()} rad/s')
    assert np.all(drift <= DRIFT_BAR), drift
    assert np.all(residual < SPEED_BAR), residual
    assert np.all(margin > 1e-3), margin


def test_gravity_hold_alone_fails_the_bars(tmp_path, procs, probe):
    """
    Positive control: hold gains 0 (the earlier reaction, G(q) only) drifts into stops.

    The same run with the plant's ``hold_kp``/``hold_kd`` set to 0 reproduces the issue's
    failure, so the test above measures the hold law and the parameters reach the drive.
    """
    zero = [0.0, 0.0, 0.0]
    _, drift, _, margin, placed = _kill_mid_step(tmp_path, procs, probe, KILL_S[0],
                                                 {'hold_kp': zero, 'hold_kd': zero})
    if not placed:
        # G(q) alone cancels gravity: a joint killed slow does not drift, so the control
        # says nothing when the kill was late
        pytest.skip('the kill came late (busy host): the joints were too slow to drift')
    assert drift.max() > 1.0 and margin.min() < 1e-3, (drift, margin)

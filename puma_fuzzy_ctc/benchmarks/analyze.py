"""
Speed and peak memory of `puma-fuzzy-ctc analyze` on a 60 s, 1 kHz bag.

The bag is written with rosbags (MCAP storage) from a 60 s offline simulation:
60 001 states, 60 001 commands, 60 001 ``/clock`` messages (as in a lockstep run), 10 Hz
diagnostics and the reference, about 180 000 messages. Each timed round runs the analysis in
a fresh interpreter, so its peak resident memory (``ru_maxrss``) is that of the analysis.
"""

import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from puma_fuzzy_ctc.machine import machine_details
from puma_fuzzy_ctc.wire import DIAGNOSTICS_TOPIC, PLANT_STATUS

__all__ = ['run', 'write_bag']

_CHILD = r'''
import json, resource, sys, time
t0 = time.perf_counter()
from puma_fuzzy_ctc.bags import read_run
from puma_fuzzy_ctc.evaluation.analysis import analyze_run
t1 = time.perf_counter()
run = read_run(sys.argv[1])
t2 = time.perf_counter()
a = analyze_run(run)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "read_s": t2 - t1, "analyze_s": t3 - t2,
                  "messages": int(sum(run.topic_counts.values())),
                  "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
'''


def _stamp(m, ns):
    return m['builtin_interfaces/msg/Time'](sec=ns // 10**9, nanosec=ns % 10**9)


def _trajectory(ts, scn, names, t0):
    """Return the scenario's reference as a serialized JointTrajectory stamped ``t0``."""
    import numpy as np
    m = ts.types
    pts = [m['trajectory_msgs/msg/JointTrajectoryPoint'](
        positions=np.array(p), velocities=np.zeros(0), accelerations=np.zeros(0),
        effort=np.zeros(0),
        time_from_start=m['builtin_interfaces/msg/Duration'](sec=int(t), nanosec=0))
        for t, p in zip(scn.reference.times, scn.reference.positions)]
    traj = m['trajectory_msgs/msg/JointTrajectory'](
        header=m['std_msgs/msg/Header'](stamp=_stamp(m, t0), frame_id=''), joint_names=names,
        points=pts)
    return bytes(ts.serialize_cdr(traj, 'trajectory_msgs/msg/JointTrajectory'))


def _write_step(w, ts, conns, res, k, ns, names):
    """One 1 ms step of the bag: the state, its command, /clock, every 100th diagnostics."""
    m = ts.types
    c_js, c_cmd, c_clock, c_diag = conns
    js = m['sensor_msgs/msg/JointState'](
        header=m['std_msgs/msg/Header'](stamp=_stamp(m, ns), frame_id=''), name=names,
        position=res.q[k], velocity=res.qd[k], effort=res.tau[k])
    w.write(c_js, ns + 50_000, bytes(ts.serialize_cdr(js, 'sensor_msgs/msg/JointState')))
    dim = m['std_msgs/msg/MultiArrayDimension'](label=f'state_stamp_ns={ns}', size=3, stride=3)
    cmd = m['std_msgs/msg/Float64MultiArray'](
        layout=m['std_msgs/msg/MultiArrayLayout'](dim=[dim], data_offset=0), data=res.tau[k])
    w.write(c_cmd, ns + 400_000, bytes(ts.serialize_cdr(cmd, 'std_msgs/msg/Float64MultiArray')))
    clock = m['rosgraph_msgs/msg/Clock'](clock=_stamp(m, ns))
    w.write(c_clock, ns, bytes(ts.serialize_cdr(clock, 'rosgraph_msgs/msg/Clock')))
    if k % 100 == 0:
        kv = m['diagnostic_msgs/msg/KeyValue']
        status = m['diagnostic_msgs/msg/DiagnosticStatus'](
            level=0, name=PLANT_STATUS, message='', hardware_id='bench',
            values=[kv(key='cycles', value=str(k)), kv(key='overruns', value='0')])
        diag = m['diagnostic_msgs/msg/DiagnosticArray'](
            header=m['std_msgs/msg/Header'](stamp=_stamp(m, ns), frame_id=''), status=[status])
        w.write(c_diag, ns, bytes(ts.serialize_cdr(diag, 'diagnostic_msgs/msg/DiagnosticArray')))


def write_bag(path, duration=60.0):
    """Write a simulated run of ``duration`` s as a rosbag2 MCAP bag at ``path``."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from puma_fuzzy_ctc.control.reference import load_scenario
    from puma_fuzzy_ctc.simulation.simulate import simulate

    ts = get_typestore(Stores.ROS2_JAZZY)
    scn = load_scenario('ramp', duration=duration)
    res = simulate(scn, 'lyapunov')
    t0 = 1_800_000_000_000_000_000
    names = ['joint_1', 'joint_2', 'joint_3']
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = (w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=ts),
                 w.add_connection('/effort_controller/commands',
                                  'std_msgs/msg/Float64MultiArray', typestore=ts),
                 w.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=ts),
                 w.add_connection(DIAGNOSTICS_TOPIC, 'diagnostic_msgs/msg/DiagnosticArray',
                                  typestore=ts))
        c_ref = w.add_connection('/reference/trajectory', 'trajectory_msgs/msg/JointTrajectory',
                                 typestore=ts)
        w.write(c_ref, t0, _trajectory(ts, scn, names, t0))
        for k in range(res.t.size):
            _write_step(w, ts, conns, res, k, t0 + k * 1_000_000, names)
    return path


def run(args=None):
    """Median analysis time and peak memory over repeated fresh-process rounds."""
    repeat = max(3, min(getattr(args, 'repeat', 5) or 5, 7))
    duration = getattr(args, 'duration', None) or 60.0
    out = {'machine': machine_details(), 'figures': {}}
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'bench_60s'
        t = time.perf_counter()
        write_bag(bag, duration)
        out['figures']['bag_write_s'] = time.perf_counter() - t
        out['figures']['bag_mib'] = sum(f.stat().st_size for f in bag.iterdir()) / 2**20
        rounds = []
        for _ in range(repeat):
            res = subprocess.run([sys.executable, '-c', _CHILD, str(bag)], capture_output=True,
                                 text=True, timeout=600)
            if res.returncode != 0:
                raise RuntimeError(f'analysis round failed: {res.stderr.strip()[-500:]}')
            rounds.append(json.loads(res.stdout))
    fig = out['figures']
    fig['messages'] = rounds[0]['messages']
    fig['read_s'] = statistics.median(r['read_s'] for r in rounds)
    fig['analyze_s'] = statistics.median(r['analyze_s'] for r in rounds)
    fig['read_plus_analyze_s'] = statistics.median(r['read_s'] + r['analyze_s'] for r in rounds)
    fig['import_s'] = statistics.median(r['import_s'] for r in rounds)
    fig['peak_rss_mib'] = statistics.median(r['peak_rss_mib'] for r in rounds)
    out['targets'] = {'read_plus_analyze_s': {
        'value': fig['read_plus_analyze_s'], 'target': 5.0, 'unit': 's', 'sense': 'max',
        'met': fig['read_plus_analyze_s'] <= 5.0}}
    out['duration_s'] = duration
    out['rounds'] = repeat
    return out

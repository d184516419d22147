"""
Speed of the offline core: fuzzy inference, the control law and simulation.

Run with ``puma-fuzzy-ctc bench core``. Figures are medians over repeated rounds; the
scikit-fuzzy baseline is measured in the same process run.
"""

import numpy as np

from puma_fuzzy_ctc.benchmarks.timing import median_time
from puma_fuzzy_ctc.machine import machine_details

__all__ = ['run', 'TARGETS']

#: name -> (target, unit, 'max' or 'min'), from issue 2.
TARGETS = {
    'fuzzy_3joint_us': (10.0, 'us', 'max'),
    'fuzzy_batch_100k_ms': (20.0, 'ms', 'max'),
    'sim_10s_realtime_factor': (50.0, 'x real time', 'min'),
    'sim_256x10s_sim_s_per_s': (1000.0, 'sim s / wall s', 'min'),
}


def _skfuzzy_system(table):
    try:
        import skfuzzy as fuzz
        from skfuzzy import control as ctrl
    except ImportError:
        return None
    from puma_fuzzy_ctc.control.fuzzy import PEAKS, SET_NAMES
    universe = np.linspace(-6.0, 6.0, 1201)
    x1 = ctrl.Antecedent(universe, 'x1')
    x2 = ctrl.Antecedent(universe, 'x2')
    u = ctrl.Consequent(universe, 'u', defuzzify_method='centroid')
    for var in (x1, x2, u):
        for name, c in zip(SET_NAMES, PEAKS):
            var[name] = fuzz.trimf(universe, [c - 2.0, c, c + 2.0])
    rules = [ctrl.Rule(x1[SET_NAMES[i]] & x2[SET_NAMES[j]], u[SET_NAMES[table[i, j]]])
             for i in range(7) for j in range(7)]
    # cache=False: skfuzzy otherwise returns memoised outputs for repeated inputs
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)


def _mujoco_figures(scn, repeat):
    """
    Measure MuJoCo's speed beside the closed form's, same run (issue 21 item 5), sim s / wall s.

    Closed loop: `simulate(..., engine='mujoco')`, one arm, 10 s (the compiled loop around
    MuJoCo's step). Open loop: 32 constant-torque rollouts of 10 s with MuJoCo's rollout
    module on 1 and 2 threads. The plant node's tick: `_tick_figures`. None where mujoco is
    not installed.
    """
    from puma_fuzzy_ctc.errors import UserError
    from puma_fuzzy_ctc.simulation.simulate import simulate
    try:
        from puma_fuzzy_ctc.simulation.mujoco_engine import MujocoEngine
        engine = MujocoEngine()
    except UserError:
        return {'mujoco_sim_10s_sim_s_per_s': None}
    rounds = max(1, repeat // 3)
    t_mj, _ = median_time(lambda: simulate(scn, 'lyapunov', engine=engine), repeat=rounds)
    fig = {'mujoco_version': engine.mujoco.__version__,
           'mujoco_sim_10s_sim_s_per_s': 10.0 / t_mj}
    fig.update(_tick_figures(engine, rounds))
    rng = np.random.default_rng(1)
    q0 = rng.uniform(-0.5, 0.5, (32, 3))
    tau = np.tile([5.0, -20.0, 5.0], (32, 1))
    for threads in (1, 2):
        t_roll, _ = median_time(lambda: engine.rollout(q0, tau, 10_000, threads=threads),
                                repeat=rounds, warmup=0)
        fig[f'mujoco_rollout_32x10s_{threads}thread_sim_s_per_s'] = 320.0 / t_roll
    return fig


def _tick_figures(engine, rounds, n=500):
    """
    Time one plant tick as the plant node runs it: one tick per 1 ms sleep (caches cold).

    The closed form's `Plant.step`, MuJoCo's (the compiled tick) and the same MuJoCo tick
    written with the bindings (the engine's path before the tick was compiled: the drive's
    torque, the state through MuJoCo's arrays, ``mujoco.mj_step``, the drive's stops),
    interleaved round by round; medians of the rounds' medians, us.
    """
    import time
    from puma_fuzzy_ctc.simulation import Plant
    from puma_fuzzy_ctc.simulation.drive import apply_stops, drive_torque
    mj = engine.mujoco
    closed, arm = Plant(), Plant(engine=engine)
    for plant in (closed, arm):
        plant.warm_up()
    tau, p, d = closed.gravity(), arm.params, arm.drive.as_array()
    model = engine.model(p, arm.drive)
    data = mj.MjData(model)
    x, x_new = np.zeros(9), np.empty(9)
    x[6:9] = np.nan
    applied, ev = np.empty(3), np.zeros(len(closed.events), dtype=np.int64)

    def bindings_tick():
        drive_torque(x, tau, False, p, d, applied, ev)
        data.qpos[:], data.qvel[:] = x[0:3], x[3:6]
        data.qfrc_applied[:] = applied
        mj.mj_step(model, data)
        qp, qv = data.qpos, data.qvel
        apply_stops(x, qp[0], qp[1], qp[2], qv[0], qv[1], qv[2], d, x_new, ev)

    ticks = {'closed_form': lambda: closed.step(tau), 'mujoco': lambda: arm.step(tau),
             'mujoco_bindings': bindings_tick}
    medians = {name: [] for name in ticks}
    for _ in range(max(2, rounds)):
        for name, tick in ticks.items():
            samples = []
            for _ in range(n):
                t0 = time.perf_counter_ns()
                tick()
                samples.append(time.perf_counter_ns() - t0)
                time.sleep(0.001)
            medians[name].append(np.median(samples) / 1e3)
    fig = {f'plant_tick_{name}_us': float(np.median(m)) for name, m in medians.items()}
    fig['plant_tick_mujoco_over_bindings'] = (fig['plant_tick_mujoco_us']
                                              / fig['plant_tick_mujoco_bindings_us'])
    return fig


def _fuzzy_figures(rng, repeat):
    """Time the fuzzy inference: a 3-joint call, its scalar kernels, skfuzzy, a 100k batch."""
    from puma_fuzzy_ctc.control.fuzzy import FuzzyPD, fuzzy_pd, lyapunov_table
    fig = {}
    fz = FuzzyPD('lyapunov')
    table = lyapunov_table()
    x1 = rng.uniform(-6, 6, 3)
    x2 = rng.uniform(-6, 6, 3)
    # one 3-joint evaluation through the public array API
    t_api, _ = median_time(lambda: fz.evaluate(x1, x2), repeat=repeat, number=2000)
    # the same three evaluations as the controller's 1 kHz path runs them

    def three_scalar():
        fuzzy_pd(x1[0], x2[0], table)
        fuzzy_pd(x1[1], x2[1], table)
        fuzzy_pd(x1[2], x2[2], table)
    t_kernel, _ = median_time(three_scalar, repeat=repeat, number=2000)
    fig['fuzzy_3joint_us'] = t_api * 1e6
    fig['fuzzy_3joint_kernel_us'] = t_kernel * 1e6
    sk = _skfuzzy_system(table)
    if sk is not None:
        def sk_three():
            # fresh inputs each round, so no result can be reused
            for a, b in rng.uniform(-6, 6, (3, 2)):
                sk.input['x1'] = a
                sk.input['x2'] = b
                sk.compute()
        t_sk, _ = median_time(sk_three, repeat=max(3, repeat // 2), number=3)
        fig['skfuzzy_3joint_us'] = t_sk * 1e6
        fig['speedup_vs_skfuzzy'] = t_sk / t_api
    else:
        fig['skfuzzy_3joint_us'] = None
    b1 = rng.uniform(-7, 7, 100_000)
    b2 = rng.uniform(-7, 7, 100_000)
    t_batch, _ = median_time(lambda: fz.evaluate(b1, b2), repeat=repeat)
    fig['fuzzy_batch_100k_ms'] = t_batch * 1e3
    return fig


def _loop_figures(rng, repeat, scn):
    """Time one controller tick, one 10 s closed loop, 256 of them in a batch."""
    from puma_fuzzy_ctc.control.laws import ComputedTorqueController
    from puma_fuzzy_ctc.simulation.simulate import simulate
    fig = {}
    ctrl = ComputedTorqueController('lyapunov')
    q, qd = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.1, -0.1])
    qr, qdr, qddr = np.array([0.5, 0.5, 0.5]), np.zeros(3), np.zeros(3)
    t_ctrl, _ = median_time(lambda: ctrl.compute(q, qd, qr, qdr, qddr), repeat=repeat,
                            number=2000)
    fig['controller_tick_us'] = t_ctrl * 1e6
    t_sim, _ = median_time(lambda: simulate(scn, 'lyapunov'), repeat=max(3, repeat // 2))
    fig['sim_10s_wall_s'] = t_sim
    fig['sim_10s_realtime_factor'] = 10.0 / t_sim
    gains = {'kp': rng.uniform(2, 8, (256, 3)), 'kd': rng.uniform(0.5, 2, (256, 3)),
             'ku': rng.uniform(10, 30, (256, 3))}
    t_pop, _ = median_time(lambda: simulate(scn, 'lyapunov', gains=gains), repeat=3)
    fig['sim_256x10s_wall_s'] = t_pop
    fig['sim_256x10s_sim_s_per_s'] = 2560.0 / t_pop
    return fig


def run(args=None):
    """Measure the core figures; returns a dict of results with the machine details."""
    from puma_fuzzy_ctc.control.reference import load_scenario
    repeat = getattr(args, 'repeat', 7) if args is not None else 7
    rng = np.random.default_rng(0)
    out = {'machine': machine_details(), 'repeat': repeat, 'figures': {}}
    fig = out['figures']
    fig.update(_fuzzy_figures(rng, repeat))
    scn = load_scenario('step', duration=10.0)
    fig.update(_loop_figures(rng, repeat, scn))
    fig.update(_mujoco_figures(scn, repeat))
    out['targets'] = {}
    for name, (target, unit, sense) in TARGETS.items():
        value = fig.get(name)
        ok = value is not None and (value <= target if sense == 'max' else value >= target)
        out['targets'][name] = {'value': value, 'target': target, 'unit': unit,
                                'sense': sense, 'met': bool(ok)}
    return out

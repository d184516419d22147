"""
``puma-fuzzy-ctc replay``: a recorded run's states through a real controller node.

Open-loop replay through the node's own code, the complement of ``analyze --resimulate``
(closed loop, offline). A ``controller`` process and a ``replayer`` process
(`puma_fuzzy_ctc.nodes.replayer`) run in their own ROS domain on this host; the replayer
feeds the recorded states in stamp order, each answered before the next is sent, with the
bag's reference (or ``--scenario``). The controller's mode, gains, rules and joint mapping
are those the recorder stored with the run unless given here. The result: a new bag with
the states and the commands produced, per joint the largest difference from the bag's
recorded commands (same mode and gains: a regression check of the controller against
recorded data; another mode: what-if torques) and a plot of both.
"""

import json
import subprocess
import sys
from pathlib import Path

from puma_fuzzy_ctc.cli._bag_args import add_bag_options, read_bag
from puma_fuzzy_ctc.errors import UserError

__all__ = ['add_parser', 'controller_parameters', 'compare_commands']

#: Controller parameters the replay sets itself: simulated time from the replayer's /clock,
#: and the widest state-age window (recorded stamps are old), so no state is refused for
#: its age; neither changes a command's value.
_REPLAY_PARAMETERS = {'use_sim_time': True, 'max_state_age': 3600.0}
#: Stored parameters not passed on (the replay's own topics and process settings).
_NOT_PASSED = {'use_sim_time', 'max_state_age', 'effort_controller', 'executor',
               'diagnostics_rate_hz', 'state_timeout', 'autostart', 'configure_at_start'}


def add_parser(sub):
    p = sub.add_parser(
        'replay', help='replay a bag\'s states through a real controller node',
        description='Feed the recorded joint states, in order and with their stamps, through '
                    'a controller node process in lockstep, write a new bag with the '
                    'commands it produced and compare them with the recorded ones.')
    p.add_argument('bag', metavar='BAG', help='bag directory, .mcap or .db3 file')
    p.add_argument('--mode', default='', choices=('', 'pd', 'flc', 'lyapunov'),
                   metavar='MODE', help='control law (default: the recorded controller\'s)')
    p.add_argument('--gains', default='', metavar='YAML',
                   help='gains file (the tuner\'s format; default: the recorded gains)')
    p.add_argument('--rules', default='', metavar='FILE',
                   help='rule table file for the fuzzy modes (the controller\'s rules_file '
                        'parameter)')
    p.add_argument('--out', required=True, metavar='DIR',
                   help='directory for the new bag, the plot and the logs')
    p.add_argument('--json', default='', metavar='PATH', help='write the figures as JSON')
    p.add_argument('--no-plot', action='store_true', help='skip the torque plot')
    p.add_argument('--domain-id', type=int, default=None,
                   help='ROS domain id 1..232 (default: derived from the process id)')
    p.add_argument('--timeout', type=float, default=120.0, metavar='SECONDS',
                   help='wall seconds allowed beyond 20 ms per state (default 120)')
    add_bag_options(p)
    p.set_defaults(func=_run)


def controller_parameters(stored, run, args):
    """
    Return the controller's parameters for the replay, and warnings.

    The recorded ones (those the current schema still has), overridden by ``--mode``,
    ``--gains`` and ``--rules``, with the run's joints and the replay's own settings.
    """
    from puma_fuzzy_ctc.graph.schema import ControllerConfig
    known = {spec.name for spec in ControllerConfig.PARAMETERS}
    warnings = []
    params = {k: v for k, v in (stored or {}).items() if k in known and k not in _NOT_PASSED}
    if params.get('gains_file') and not Path(params['gains_file']).is_file():
        warnings.append(f'the recorded gains_file {params["gains_file"]} is not here; the '
                        'recorded gains.<mode>.* parameters are used')
        params['gains_file'] = ''
    if args.mode:
        params['mode'] = args.mode
    if 'mode' not in params:
        raise UserError(f'bag {args.bag} does not say which controller produced it (no '
                        'parameters stored with the run); give --mode MODE')
    if args.gains:
        params['gains_file'] = str(Path(args.gains).resolve())
    if args.rules:
        if 'rules_file' not in known:
            raise UserError('--rules: this controller has no rules_file parameter yet; '
                            'replay without --rules')
        params['rules_file'] = str(Path(args.rules).resolve())
    params['joints'] = list(run.joints)
    if not run.joint_map.is_identity:
        for key, value in run.joint_map.as_dict().items():
            if key not in known:
                raise UserError(f'a joint map needs the controller\'s {key} parameter, which '
                                'it does not have yet; replay this bag without '
                                '--joint-offsets/--joint-signs')
            params[key] = value
    params.update(_REPLAY_PARAMETERS)
    return params, warnings


def compare_commands(recorded, replayed):
    """
    Per joint, the largest difference of the replayed commands from the recorded ones.

    Commands are paired by the state stamp they name (a recorded command re-sent for a
    later state is paired by its first occurrence). Returns ``(pairs, max_abs)`` with
    ``max_abs`` a list of 3 floats (None without pairs).
    """
    import numpy as np

    def first_by_stamp(run):
        tags = run.command_state_stamp
        keep = tags >= 0
        tags, cmds = tags[keep], run.commands[keep]
        uniq, idx = np.unique(tags, return_index=True)
        return uniq, cmds[idx]
    a_tags, a_cmd = first_by_stamp(recorded)
    b_tags, b_cmd = first_by_stamp(replayed)
    common, ia, ib = np.intersect1d(a_tags, b_tags, assume_unique=True, return_indices=True)
    if not common.size:
        return 0, [None, None, None]
    diff = np.abs(a_cmd[ia] - b_cmd[ib])
    return int(common.size), [float(x) for x in np.nanmax(diff, axis=0)]


def _reference_spec(run, bag_reference_topic, from_bag):
    """How the replayer publishes the reference: the recorded message, or its knots."""
    if run.reference is None:
        raise UserError(f'bag {run.path} has no reference trajectory to replay against; give '
                        '--scenario NAME|FILE (or --reference-topic TOPIC)')
    if from_bag and bag_reference_topic:
        return {'raw_topic': bag_reference_topic}
    return {'times': run.reference.times.tolist(),
            'positions': run.reference.positions.tolist()}


def _start(cmd, env, log):
    return subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _run_processes(out, spec, params, args, n_states):
    """Start controller and replayer, wait for the replayer, stop both; return its result."""
    import yaml

    from puma_fuzzy_ctc.graph.launcher import (executable_command, free_domain_id,
                                               ros_environment, stop_process)
    domain = free_domain_id() if args.domain_id is None else args.domain_id
    if not 0 <= domain <= 232:
        raise UserError(f'--domain-id must be within 0..232; got {domain}')
    env = ros_environment(domain)
    logs = out / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    params_file = logs / 'controller_params.yaml'
    params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': params}}))
    spec_file = logs / 'replay_spec.json'
    spec_file.write_text(json.dumps(spec))
    procs = []
    try:
        with open(logs / 'controller.log', 'w') as clog, open(logs / 'replayer.log', 'w') as rlog:
            procs.append(_start(executable_command('controller') + [
                '--ros-args', '--params-file', str(params_file)], env, clog))
            rep = _start([sys.executable, '-m', 'puma_fuzzy_ctc.nodes.replayer',
                          str(spec_file)], env, rlog)
            procs.append(rep)
            try:
                code = rep.wait(timeout=args.timeout + 0.02 * n_states)
            except subprocess.TimeoutExpired:
                code = None
    finally:
        for p in reversed(procs):
            stop_process(p)
    tail = (logs / 'replayer.log').read_text().strip().splitlines()[-1:] or ['']
    if code != 0 or not Path(spec['result']).is_file():
        why = 'timed out' if code is None else f'exited with {code}'
        raise UserError(f'replay {why}: {tail[0]} (logs in {logs})')
    result = json.loads(Path(spec['result']).read_text())
    if result.get('gave_up'):
        refused = [ln for ln in (logs / 'controller.log').read_text().splitlines()
                   if 'rejected' in ln or 'ignoring' in ln][-1:] or ['(no reason logged)']
        raise UserError(f'the controller answered none of the first {result["unanswered"]} '
                        f'states; it says: {refused[0].split("]: ", 1)[-1]} (logs in {logs})')
    return result, domain


def _plot(path, recorded, replayed, mode):
    """Both runs' commands against the stamp of the state each was computed from."""
    from types import SimpleNamespace

    from puma_fuzzy_ctc.evaluation.plots import plot_torques

    def series(run):   # the first command naming each state, as compare_commands pairs
        keep = run.command_state_stamp >= 0
        tags, idx = np.unique(run.command_state_stamp[keep], return_index=True)
        return SimpleNamespace(t=(tags - recorded.t0) * 1e-9, tau=run.commands[keep][idx])
    import numpy as np
    runs = {'recorded': series(recorded), f'replayed ({mode})': series(replayed)}
    return plot_torques(path, runs, 'commanded torque by state stamp: recorded and replayed')


def _run(args):
    from puma_fuzzy_ctc.bags import RECORDER_STATS_KEY, check_output_path, read_run
    from puma_fuzzy_ctc.bags.runs import CONTROLLER_PARAMETERS
    from puma_fuzzy_ctc.cli.run import fresh_path

    run = read_bag(args.bag, args)
    params, warnings = controller_parameters(run.controller_parameters, run, args)
    changed = [c for c in run.parameter_changes if c['node'].endswith('/controller')]
    if changed:
        listing = ', '.join(f"{c['name']} at {c['t']:.3f} s" for c in changed[:5])
        warnings.append(f'the controller\'s parameters changed during the run ({listing}'
                        f'{", ..." if len(changed) > 5 else ""}); the replay uses those at '
                        'its start')
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bag_out = check_output_path(fresh_path(out / f'{Path(args.bag).stem}_replay_{params["mode"]}'))
    from_bag = not (args.scenario or args.reference_topic)
    spec = {'bag': str(Path(args.bag).resolve()), 'states_topic': run.topics['state'],
            'joints': list(run.joints), 'start_ns': int(run.t0),
            'reference': _reference_spec(run, run.topics['reference'], from_bag),
            'out': str(bag_out.resolve()), 'result': str((out / 'logs' / 'replay.json').resolve()),
            'custom': {RECORDER_STATS_KEY: json.dumps({
                'topics': {}, CONTROLLER_PARAMETERS: params,
                'replay_of': str(Path(args.bag).resolve())})},
            # offline, so a long wait costs nothing when answers come at once; 1 s left a
            # state unanswered on a busy host (load average 11, 20 % burst load)
            'connect_timeout': 60.0, 'answer_timeout': 5.0}
    print(f'replaying {run.stamp.size} states of {run.topics["state"]} through a controller '
          f'({params["mode"]}); bag {bag_out}', flush=True)
    result, domain = _run_processes(out, spec, params, args, run.stamp.size)
    replayed = read_run(bag_out, joints=run.joints, joint_map=run.joint_map)
    pairs, max_abs = compare_commands(run, replayed)
    figures = {'bag': str(args.bag), 'out': str(bag_out), 'mode': params['mode'],
               'joints': list(run.joints), 'states_topic': run.topics['state'],
               'states_replayed': result['states'], 'commands_received': result['answered'],
               'states_unanswered': result['unanswered'], 'resent': result['resent'],
               'commands_compared': pairs, 'max_abs_difference_nm': max_abs,
               'controller_parameters': params, 'domain_id': domain,
               'wall_time': result.get('wall_time'),
               'warnings': list(run.warnings) + warnings + result.get('warnings', [])}
    for w in figures['warnings']:
        print(f'warning: {w}', file=sys.stderr)
    print(f'states replayed {result["states"]}, commands {result["answered"]} '
          f'({result["unanswered"]} unanswered, {result["resent"]} re-sent) in '
          f'{result.get("wall_time", 0):.1f} s')
    if pairs:
        print(f'recorded commands compared: {pairs}; largest difference per joint [N m]: '
              + ', '.join(f'{name} {d:.3g}' for name, d in zip(run.joints, max_abs)))
    else:
        print('the bag has no recorded commands naming its states: nothing to compare')
    if not args.no_plot and replayed.commands.size:
        print(f'plot: {_plot(out / f"{bag_out.name}_torques.png", run, replayed, params["mode"])}')
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    return 0

"""
Options shared by the subcommands that read bags (``analyze``, ``replay``).

Which topics hold the states and the reference, which joints, the driver-to-model joint map
(`puma_fuzzy_ctc.control.joint_map`), and a scenario as the reference of a bag without one.
"""

from pathlib import Path

from puma_fuzzy_ctc.errors import UserError, yaml_problem

__all__ = ['add_bag_options', 'joint_map_from_args', 'scenario_from_arg', 'read_bag']


def add_bag_options(p):
    """Add --joints, --states-topic, --reference-topic, --scenario, --start, joint map."""
    p.add_argument('--joints', nargs=3, default=None, metavar='NAME',
                   help='joint names to read, in order (default joint_1 joint_2 joint_3); '
                        'other joints in the states are ignored')
    p.add_argument('--states-topic', default=None, metavar='TOPIC',
                   help='sensor_msgs/JointState topic of the states (default: joint_states in '
                        'the root or one namespace, else the bag\'s only JointState topic)')
    p.add_argument('--reference-topic', default=None, metavar='TOPIC',
                   help='a trajectory_msgs/JointTrajectory topic to use as the reference '
                        '(in the driver\'s angles; default: our reference/trajectory)')
    p.add_argument('--scenario', default='', metavar='NAME|FILE',
                   help='reference from a scenario (a name in config/scenarios.yaml, a YAML '
                        'file, or FILE:NAME), starting at the first state (or --start)')
    p.add_argument('--start', type=float, default=0.0, metavar='SECONDS',
                   help='with --scenario: its start, s after the first state (default 0)')
    p.add_argument('--joint-offsets', nargs=3, type=float, default=None, metavar='RAD',
                   help='driver angle at the model\'s zero, per joint: '
                        'q_model = sign * (q_driver - offset) (default 0 0 0)')
    p.add_argument('--joint-signs', nargs=3, type=float, default=None, metavar='SIGN',
                   help='+1 or -1 per joint (-1: the driver counts the other way; torques '
                        'change sign too) (default 1 1 1)')


def joint_map_from_args(args, stored=None):
    """Return the `JointMap` of the options, else of ``stored`` parameters, else identity."""
    from puma_fuzzy_ctc.control.joint_map import JointMap
    stored = stored or {}
    offsets = args.joint_offsets or stored.get('joint_offsets') or (0.0, 0.0, 0.0)
    signs = args.joint_signs or stored.get('joint_signs') or (1.0, 1.0, 1.0)
    return JointMap(tuple(offsets), tuple(signs))


def scenario_from_arg(text):
    """Return the `Scenario` named by ``--scenario``: NAME, FILE or FILE:NAME."""
    import yaml

    from puma_fuzzy_ctc.control.reference import Scenario, load_scenario
    path, _, name = text.partition(':') if ':' in text else (text, '', '')
    if not Path(path).is_file():
        return load_scenario(text)
    if name:
        return load_scenario(name, path=path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise UserError(f'--scenario {text}: cannot read it: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise UserError(yaml_problem(f'--scenario {text}', exc)) from None
    if isinstance(data, dict) and 'kind' in data:
        return Scenario.from_dict(Path(path).stem, data)
    scenarios = data.get('scenarios') if isinstance(data, dict) else None
    if isinstance(scenarios, dict) and len(scenarios) == 1:
        return load_scenario(next(iter(scenarios)), path=path)
    if isinstance(scenarios, dict):
        raise UserError(f'--scenario {text}: the file holds {sorted(scenarios)}; '
                        f'choose one with {text}:NAME')
    raise UserError(f'--scenario {text}: neither a scenario (kind: step|ramp ...) nor a '
                    '"scenarios" mapping')


def read_bag(path, args, require=('joint_states',)):
    """
    Read bag ``path`` with the options of `add_bag_options`; return a `RunData`.

    Where an option is not given, the controller's parameters the recorder stored with the
    run supply it (``joints``, ``joint_offsets``, ``joint_signs``). With ``--scenario`` the
    run gets its reference, aligned to the first state plus ``--start``.
    """
    from puma_fuzzy_ctc.bags import read_run
    from puma_fuzzy_ctc.evaluation.analysis import with_reference
    kwargs = dict(state_topic=args.states_topic, require=require)
    if args.reference_topic:
        kwargs.update(reference_topic=args.reference_topic, reference_frame='driver')
    run = read_run(path, joints=args.joints, joint_map=joint_map_from_args(args), **kwargs)
    stored = run.controller_parameters or {}
    joints = args.joints or stored.get('joints')
    jmap = joint_map_from_args(args, stored)
    if (joints and tuple(joints) != run.joints) or jmap != run.joint_map:
        run = read_run(path, joints=joints, joint_map=jmap, **kwargs)
    if args.scenario:
        if args.reference_topic:
            raise UserError('--scenario and --reference-topic both give a reference; '
                            'choose one')
        run = with_reference(run, scenario_from_arg(args.scenario).reference, args.start)
    elif args.start:
        raise UserError('--start goes with --scenario')
    return run

"""
``puma-fuzzy-ctc export BAG --out DIR``: a copy of a bag that Foxglove shows as an arm.

Adds ``/tf``, ``/tf_static`` and ``robot_description`` (`puma_fuzzy_ctc.bags.export`) to a
bag recorded before they were (ours, or a foreign one whose JointState joint names include
the URDF's). Bags the recorder writes now have them already.
"""

__all__ = ['add_parser']


def add_parser(sub):
    """Register the ``export`` subcommand."""
    p = sub.add_parser('export', help='copy a bag adding /tf, /tf_static and '
                                      'robot_description (Foxglove shows the arm)',
                       description=__doc__.split('\n\n')[1])
    p.add_argument('bag', help='the rosbag2 bag directory (MCAP or sqlite3)')
    p.add_argument('--out', required=True, metavar='DIR', help='the new bag directory')
    p.add_argument('--states-topic', default=None, metavar='TOPIC',
                   help='sensor_msgs/JointState topic (default: joint_states, else the '
                        'bag\'s only JointState topic)')
    p.add_argument('--urdf', default=None, metavar='FILE',
                   help='URDF of the arm (default: the bag\'s robot_description, else the '
                        'package\'s urdf/puma560.urdf)')
    p.set_defaults(func=_run)


def _run(args):
    from pathlib import Path

    from puma_fuzzy_ctc.bags.export import export_bag
    from puma_fuzzy_ctc.bags.tf import TF_EVERY
    urdf = Path(args.urdf).read_text() if args.urdf else None
    done = export_bag(args.bag, args.out, states_topic=args.states_topic, urdf=urdf)
    print(f"wrote {done['out']}: {done['messages']} messages copied, {done['tf']} /tf "
          f"messages (one per {TF_EVERY} states of {done['states_topic']}), /tf_static, "
          'robot_description')
    return 0

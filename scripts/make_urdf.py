#!/usr/bin/env python3
r"""
Write urdf/puma560.urdf from puma_fuzzy_ctc/model/urdf.py (``--check``: compare only).

Usage, from the repository root::

    .venv/bin/python scripts/make_urdf.py          # (re)write urdf/puma560.urdf
    .venv/bin/python scripts/make_urdf.py --check  # exit 1 if the file is out of date

Another hardware behind ros2_control (the committed file keeps the mock; ``--out`` is then
required, ``-`` for standard output)::

    scripts/make_urdf.py --hardware topic_based --param joint_states_topic=/arm/states \\
        --out /tmp/puma560_topic.urdf
    scripts/make_urdf.py --hardware gazebo --gz-parameters \\
        $(ros2 pkg prefix puma_fuzzy_ctc)/share/puma_fuzzy_ctc/config/ros2_controllers.yaml \\
        --out /tmp/puma560_gz.urdf
    scripts/make_urdf.py --hardware my_driver/MyArmSystem --param ip=192.168.0.2 --out -

Presets: ``mock`` (mock_components/GenericSystem), ``topic_based``
(topic_based_ros2_control/TopicBasedSystem), ``gazebo`` (gz_ros2_control/GazeboSimSystem);
any other ``package/Class`` is a driver's plugin.
"""

import argparse
import sys
from pathlib import Path

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.hardware import HARDWARE_PRESETS, hardware_preset, \
    parse_hardware_params
from puma_fuzzy_ctc.model.urdf import urdf_text, write_urdf

__all__ = ['main']

TARGET = Path(__file__).resolve().parents[1] / 'urdf' / 'puma560.urdf'


def _parser():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--check', action='store_true',
                        help='do not write; exit 1 if the committed file differs')
    parser.add_argument('--out', default=None,
                        help=f'output file, "-" for standard output (default {TARGET}, '
                             'only with the mock hardware)')
    parser.add_argument('--hardware', default='mock', metavar='PRESET_OR_PLUGIN',
                        help=f'one of {sorted(HARDWARE_PRESETS)} or a driver\'s plugin '
                             '"package/Class" (default mock)')
    parser.add_argument('--param', action='append', default=[], metavar='NAME=VALUE',
                        help='a <param> of the hardware plugin (repeatable; overrides a '
                             'preset\'s)')
    parser.add_argument('--gz-parameters', default='', metavar='PATH',
                        help='gazebo only: absolute path of the controllers YAML that '
                             'gz_ros2_control loads')
    return parser


def _run(args):
    hardware = hardware_preset(args.hardware, parse_hardware_params(args.param),
                               args.gz_parameters)
    default = args.hardware == 'mock' and not args.param
    if args.out is None and not default:
        raise UserError('a hardware other than the plain mock needs --out FILE (or --out -): '
                        f'{TARGET} is the committed mock description')
    out = Path(args.out) if args.out not in (None, '-') else (None if args.out else TARGET)
    if args.check:
        current = out.read_text() if out is not None and out.is_file() else ''
        if current != urdf_text(hardware=hardware):
            print(f'{out} is out of date: run scripts/make_urdf.py', file=sys.stderr)
            return 1
        print(f'{out} is up to date')
        return 0
    if out is None:
        sys.stdout.write(urdf_text(hardware=hardware))
    else:
        print(write_urdf(out, hardware))
    return 0


def main(argv=None):
    """Parse ``argv``, write (or check) the URDF; exit status 0 or 1, one line on error."""
    args = _parser().parse_args(argv)
    try:
        return _run(args)
    except UserError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())

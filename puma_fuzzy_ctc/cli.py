"""The ``puma-fuzzy-ctc`` command line: ``run``, ``compare``, ``rules``, ``tune``, ...

Errors a user can cause (bad arguments, unreadable files, bad values) end in one line on
stderr naming the problem and exit code 2; they never end in a traceback.
"""

import argparse
import importlib
import sys

from .commands import COMMANDS

__all__ = ['main', 'build_parser', 'UserError']


class UserError(Exception):
    """An error the user can fix; printed as one line without a traceback."""


def build_parser():
    """Build the argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog='puma-fuzzy-ctc',
        description='Fuzzy computed-torque control of a PUMA-560: simulate, compare, '
                    'tune, run the ROS 2 graph, analyse bags.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    sub.required = True
    for name in COMMANDS:
        try:
            module = importlib.import_module(f'.commands.{name}', __package__)
        except ModuleNotFoundError as exc:
            if exc.name == f'{__package__}.commands.{name}':
                continue  # subcommand not built yet
            raise
        module.add_parser(sub)
    return parser


def main(argv=None):
    """Entry point of the console script; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.func(args)
    except (UserError, ValueError, FileNotFoundError, FileExistsError, PermissionError,
            IsADirectoryError, NotADirectoryError) as exc:
        print(f'puma-fuzzy-ctc {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'puma-fuzzy-ctc {args.command}: interrupted', file=sys.stderr)
        return 130
    return 0 if code is None else int(code)


if __name__ == '__main__':
    sys.exit(main())

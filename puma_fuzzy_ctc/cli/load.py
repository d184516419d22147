"""
``puma-fuzzy-ctc load``: take a share of every CPU in bursts, alone or under a command.

``puma-fuzzy-ctc load --share 20 -- make test`` runs ``make test`` while a ``SCHED_FIFO``
spinner per CPU takes 20 % of it in bursts (`puma_fuzzy_ctc.benchmarks.load`), then prints
what the load took and what the window's CPUs did (busy and steal shares), and exits with the
command's exit code. Without a command it loads until ``--duration`` or Ctrl-C.
"""

import json
import signal
import subprocess
import sys
import time

from puma_fuzzy_ctc.errors import UserError

__all__ = ['add_parser']


def add_parser(sub):
    from puma_fuzzy_ctc.benchmarks.load import DEFAULT_PERIOD_MS, DEFAULT_PRIORITY
    p = sub.add_parser(
        'load', help='take a share of every CPU in bursts (a busy host on purpose)',
        description='Take SHARE % of every CPU in bursts at SCHED_FIFO priority above the '
                    'nodes (a busy host on purpose), while COMMAND runs (after --) or for '
                    '--duration seconds; print the busy and steal shares of the window.')
    p.add_argument('--share', required=True, help='percent of each CPU to take, 0..95')
    p.add_argument('--period-ms', type=float, default=DEFAULT_PERIOD_MS,
                   help=f'window of one burst, ms (default {DEFAULT_PERIOD_MS:g})')
    p.add_argument('--priority', type=int, default=DEFAULT_PRIORITY,
                   help=f'SCHED_FIFO priority of the spinners, 1..99; 0 for normal '
                        f'scheduling (default {DEFAULT_PRIORITY})')
    p.add_argument('--seed', type=int, default=0, help='seed of the bursts (default 0)')
    p.add_argument('--duration', type=float, default=None,
                   help='seconds to load when no command is given (default: until Ctrl-C)')
    p.add_argument('--json', default='', metavar='PATH', help='also write the report as JSON')
    p.add_argument('cmd', nargs='*', metavar='COMMAND',
                   help='command to run under the load (after --)')
    p.set_defaults(func=_run)


def _check(args):
    if not 1.0 <= args.period_ms <= 1000.0:
        raise UserError(f'--period-ms must be within 1..1000; got {args.period_ms:g}')
    if not 0 <= args.priority <= 99:
        raise UserError(f'--priority must be within 0..99; got {args.priority}')
    if args.duration is not None and not args.duration > 0:
        raise UserError(f'--duration must be > 0 s; got {args.duration:g}')
    if args.cmd and args.duration is not None:
        raise UserError('give a COMMAND or --duration, not both (the command decides '
                        'how long the load lasts)')
    if args.json:
        from puma_fuzzy_ctc.graph.processes import check_output_file
        check_output_file(args.json)


def _wait(args):
    """Run the command (its exit code) or sleep out the duration (0)."""
    if args.cmd:
        try:
            proc = subprocess.Popen(args.cmd)
        except OSError as exc:
            raise UserError(f'cannot run {args.cmd[0]!r}: {exc.strerror}') from None
        try:
            return proc.wait()
        except KeyboardInterrupt:
            proc.send_signal(signal.SIGINT)
            return proc.wait()
    try:
        time.sleep(args.duration if args.duration is not None else 10**9)
    except KeyboardInterrupt:
        pass
    return 0


def _run(args):
    from puma_fuzzy_ctc.benchmarks.load import BurstLoad
    _check(args)
    load = BurstLoad(args.share, args.period_ms, args.priority, args.seed)
    with load:
        code = _wait(args)
    print(load.summary(), file=sys.stderr)
    if args.json:
        with open(args.json, 'w') as f:
            json.dump(load.report, f, indent=1)
    return code

"""``puma-fuzzy-ctc bench``: speed benchmarks (medians, with the machine's details)."""

import importlib
import json
import sys
from pathlib import Path

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.graph.processes import check_output_file

__all__ = ['add_parser', 'SUITES']

#: benchmark suite -> module under puma_fuzzy_ctc.benchmarks exposing run(args) -> dict
SUITES = ('core', 'loop', 'tune', 'analyze', 'soak', 'safety', 'cluster')


def add_parser(sub):
    p = sub.add_parser('bench', help='run speed benchmarks',
                       description='Run benchmark suites and print medians with the '
                                   "machine's details. Suites: " + ', '.join(SUITES) +
                                   ' (default: core).')
    p.add_argument('suites', nargs='*', default=['core'], metavar='SUITE',
                   help='suites to run (default: core)')
    p.add_argument('--repeat', type=int, default=7, help='rounds per figure (default 7)')
    p.add_argument('--duration', type=float, default=None,
                   help='run length of timed loop suites, s (suite default when omitted)')
    p.add_argument('--json', default='', metavar='PATH', help='also write results as JSON')
    p.add_argument('--engine', default='closed_form', choices=('closed_form', 'mujoco'),
                   help='loop: also run the default run with the plant on this engine')
    p.set_defaults(func=_run)


def _load(name):
    if name not in SUITES:
        raise UserError(f'unknown benchmark suite {name!r}; choose from {", ".join(SUITES)}')
    try:
        return importlib.import_module(f'..benchmarks.{name}', __package__)
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.endswith(f'benchmarks.{name}'):
            raise UserError(f'benchmark suite {name!r} is not available in this build') from None
        raise


def _print(name, res):
    print(f'== bench {name} ==')
    machine = res.get('machine', {})
    if machine:
        print('machine: ' + ', '.join(f'{k}={v}' for k, v in machine.items()))
    for key, value in res.get('figures', {}).items():
        shown = f'{value:.4g}' if isinstance(value, float) else value
        print(f'  {key}: {shown}')
    for key, t in res.get('targets', {}).items():
        mark = 'met' if t['met'] else 'NOT met'
        rel = '<=' if t['sense'] == 'max' else '>='
        value = t['value']
        shown = f'{value:.4g}' if isinstance(value, (int, float)) else value
        print(f'  target {key}: {shown} {t["unit"]} ({rel} {t["target"]}): {mark}')


def _run(args):
    if args.repeat < 1:
        raise UserError(f'--repeat must be >= 1; got {args.repeat}')
    if args.json:
        check_output_file(args.json)  # before any suite runs, not after them
    results = {}
    for name in args.suites:
        module = _load(name)
        print(f'running bench {name} ...', file=sys.stderr, flush=True)
        results[name] = module.run(args)
        _print(name, results[name])
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1, default=str))
    return 0

"""``puma-fuzzy-ctc rules``: print a fuzzy rule table, or check its map's Lyapunov condition."""

import json
from pathlib import Path

from puma_fuzzy_ctc.errors import UserError

__all__ = ['add_parser']


def add_parser(sub):
    p = sub.add_parser('rules', help='print the fuzzy rule table of a mode',
                       description='Print the 7x7 fuzzy rule table (rows x1 = Kp e, columns '
                                   'x2 = Kd de/dt) as Markdown, or with --yaml as a rule file '
                                   'that --rules FILE of compare and tune reads back.')
    p.add_argument('--mode', choices=('lyapunov', 'flc', 'standard'), default='lyapunov',
                   help='lyapunov: the fuzzy-Lyapunov-synthesis table (Lyapunov FLCTC); '
                        'flc (alias standard): the PD-like table (FLCTC). Default: lyapunov')
    p.add_argument('--rules', default='', metavar='FILE',
                   help='print this rule file instead (after checking it)')
    p.add_argument('--table', default='', metavar='NAME',
                   help='print one of the tables that meet the Lyapunov condition instead: '
                        'least_action (= --mode lyapunov), closest_standard, '
                        'zeros_pd_magnitudes, paper_example (control/lyapunov.py; shipped '
                        'as config/rules/NAME.yaml)')
    p.add_argument('--yaml', action='store_true',
                   help='print a YAML rule file (rows = error set NB..PB, columns = '
                        'error-rate set NB..PB, entries = output labels)')
    p.add_argument('--notes', action='store_true',
                   help='also list how each Lyapunov rule was chosen (strict/extreme/push)')
    p.add_argument('--check-map', action='store_true',
                   help="check V' = x2 (x1 - F) < 0 of the defuzzified map on a grid of the "
                        "universe (x1' = x2, x2' = -F, V = (x1^2 + x2^2)/2) instead of "
                        "printing the table")
    p.add_argument('--all-tables', action='store_true',
                   help='with --check-map: check flc, lyapunov and every shipped rule file '
                        'of config/rules/')
    p.add_argument('--grid', type=int, default=601, metavar='N',
                   help='with --check-map: odd number of grid points per axis (default 601)')
    p.add_argument('--json', default='', metavar='FILE',
                   help='with --check-map: also write the result as JSON to FILE')
    p.set_defaults(func=_run)


def _selected(args):
    """Return the table the options name, and its name."""
    from puma_fuzzy_ctc.control.lyapunov import admissible_table
    from puma_fuzzy_ctc.control.rules import load_rule_table, resolve_rules
    mode = 'flc' if args.mode == 'standard' else args.mode
    if args.rules:
        return load_rule_table(args.rules), args.rules
    if args.table:
        return admissible_table(args.table), args.table
    return resolve_rules(None, mode), mode


def _check_map(args):
    from puma_fuzzy_ctc.control.lyapunov import ADMISSIBLE_TABLES, rule_file_path
    from puma_fuzzy_ctc.control.lyapunov_map import check_map
    from puma_fuzzy_ctc.control.rules import load_rule_table, resolve_rules
    if args.all_tables:
        tables = {'flc': resolve_rules(None, 'flc'), 'lyapunov': resolve_rules(None, 'lyapunov')}
        for name in ADMISSIBLE_TABLES:
            path = rule_file_path(name)
            tables[f'config/rules/{path.name}'] = load_rule_table(path)
        result = {'tables': {name: check_map(t, args.grid, name) for name, t in tables.items()}}
        checks = list(result['tables'].values())
    else:
        table, name = _selected(args)
        result = check_map(table, args.grid, name)
        checks = [result]
    for c in checks:
        print(_summary(c, args.grid))
    if args.json:
        try:
            Path(args.json).write_text(json.dumps(result, indent=1) + '\n')
        except OSError as exc:
            raise UserError(f'cannot write {args.json!r}: {exc.strerror}') from None
    return 0


def _summary(c, n):
    """One line per checked table: the shares, the region nearest the origin, the wedges."""
    near, big = c['origin_region'], c['largest_region']
    regions = ('none' if near is None else
               f"{len(c['regions'])} regions of V' > 0; the nearest spans "
               f"{near['distance_to_origin']:.3g}..{near['max_radius']:.3g} from the origin "
               f"({near['share']:.4f} of the grid), the largest {big['share']:.4f}")
    wedges = ', '.join(f"quadrant {w['quadrant']} where |x1| > {abs(w['ratio']):.3g} |x2|"
                       for w in c['origin_wedges']) or 'none'
    return (f"{c['table']}: V' >= 0 on {c['positive_share']:.4f} of the {n} x {n} grid "
            f"(V' > 0 on {c['strict_positive_share']:.4f}); {regions}; small-signal wedges "
            f"at the origin: {wedges}")


def _run(args):
    if args.check_map:
        return _check_map(args)
    if args.all_tables or args.json:
        raise UserError('--all-tables and --json go with --check-map; add it or drop them')
    from puma_fuzzy_ctc.control.fuzzy import SET_NAMES, format_table, lyapunov_rule_report
    from puma_fuzzy_ctc.control.rules import format_rules_yaml
    mode = 'flc' if args.mode == 'standard' else args.mode
    table, name = _selected(args)
    print(format_rules_yaml(table, name=name) if args.yaml else format_table(table), end='')
    if not args.yaml:
        print()
    if args.notes and mode == 'lyapunov' and not (args.rules or args.table):
        _, notes = lyapunov_rule_report()
        print('' if not args.yaml else '# notes:')
        for (i, j), how in sorted(notes.items()):
            if how != 'strict':
                line = f'x1={SET_NAMES[i]} x2={SET_NAMES[j]} -> {SET_NAMES[table[i, j]]} ({how})'
                print(('# ' if args.yaml else '') + line)
    return 0

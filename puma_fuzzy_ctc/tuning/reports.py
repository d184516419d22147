"""
The studies behind ``puma-fuzzy-ctc study`` that reuse a gains file, and every study's Markdown.

`tuning.studies` tunes and measures; this module runs the studies that take gains as given
(robustness, effort, closed-loop stability) and renders each study's result as the Markdown
table the CLI prints and writes next to the JSON. No argument parsing here: the CLI passes
plain values.
"""

from puma_fuzzy_ctc.control import MODES, default_gains, load_gains
from puma_fuzzy_ctc.evaluation.tables import markdown_table
from puma_fuzzy_ctc.tuning.gains_file import gains_file_modes

__all__ = ['gains_by_mode', 'best_gains_yaml', 'robustness_study', 'effort_study',
           'stability_study', 'tables_markdown', 'table2_markdown', 'robustness_markdown',
           'effort_markdown', 'stability_markdown', 'verdicts_markdown', 'heldout_markdown',
           'family_wise_study', 'family_wise_text', 'family_wise_markdown']


def gains_by_mode(path, modes=MODES):
    """Each mode's gains from ``path`` (empty: none), the defaults for the modes it lacks."""
    have = gains_file_modes(path) if path else ()
    return {m: load_gains(path, m) if m in have else default_gains(m) for m in modes}


def best_gains_yaml(result):
    """Return the gains file of a table2 result: each mode's lowest-cost seed (YAML text)."""
    from puma_fuzzy_ctc.tuning.gains_file import dump_gains_yaml, gains_document
    best = {mode: min(entry['gains'].items(), key=lambda kv: kv[1]['cost'])
            for mode, entry in result['modes'].items()}
    return dump_gains_yaml(gains_document(
        {m: g for m, (_, g) in best.items()},
        tuner='puma-fuzzy-ctc study table2 (lowest-cost seed per mode)',
        settings=result['settings'], seeds={m: int(seed) for m, (seed, _) in best.items()}))


def robustness_study(gains_path, noise_seeds, progress=None):
    """Run the gains of ``gains_path`` under friction, sensor noise and delay (step, ramp)."""
    from puma_fuzzy_ctc.control import load_scenario
    from puma_fuzzy_ctc.evaluation.robustness import robustness_table
    gains = gains_by_mode(gains_path)
    if progress:
        progress('simulating the conditions')
    rows = robustness_table(gains, [load_scenario(s) for s in ('step', 'ramp')],
                            noise_seeds=tuple(noise_seeds))
    return {'settings': {'gains_file': gains_path or None,
                         'gains': {m: g.to_dict() for m, g in gains.items()},
                         'noise_seeds': list(noise_seeds), 'scenarios': ['step', 'ramp'],
                         'plant': 'nominal constants', 'substeps': 4},
            'rows': rows}


def effort_study(gains_path, progress=None):
    """Scale the modes to pd's RMS torque on step and ramp (`evaluation.effort`)."""
    from puma_fuzzy_ctc.control import load_scenario
    from puma_fuzzy_ctc.evaluation.effort import equal_effort
    gains = gains_by_mode(gains_path)
    out = {'settings': {'gains_file': gains_path or None,
                        'gains': {m: g.to_dict() for m, g in gains.items()},
                        'effort': 'sqrt(sum over links of RMS torque^2), N m; target: pd',
                        'scale': 'pd: Kp, Kd x c; fuzzy: Ku x c'}, 'scenarios': {}}
    for name in ('step', 'ramp'):
        if progress:
            progress(f'{name}: scaling to equal effort')
        out['scenarios'][name] = equal_effort(load_scenario(name), MODES, gains)
    return out


def stability_study(gains_path, errors, duration, progress=None):
    """Find which initial errors per joint converge, each mode (`evaluation.stability`)."""
    from puma_fuzzy_ctc.evaluation.stability import convergence_grid
    gains = gains_by_mode(gains_path)
    if progress:
        progress('simulating the grid of initial errors')
    out = convergence_grid(gains, errors=errors, duration=duration)
    out['settings'].update({'gains_file': gains_path or None,
                            'gains': {m: g.to_dict() for m, g in gains.items()}})
    return out


def _cell(stats, j):
    return f'{stats["mean"][j]:.4g} ± {stats["std"][j]:.2g}'


def tables_markdown(result):
    """Render the Lyapunov-tables study per link: default IAE, tuned mean ± spread."""
    head = ['scenario', 'plant', 'table'] + [f'default IAE link {j + 1}' for j in range(3)] \
        + [f'tuned IAE link {j + 1} (mean ± sd)' for j in range(3)]
    rows = []
    scenarios = result['settings']['scenarios']
    for name in scenarios:
        for case in ('nominal', 'uncertain'):
            for table, entry in result['tables'].items():
                d = entry['default'][name][case]
                t = entry['tuned']['summary'][name][case]
                rows.append([name, case, table] + [f'{d[j]:.4g}' for j in range(3)]
                            + [_cell(t, j) for j in range(3)])
    return markdown_table(head, rows)


def table2_markdown(result):
    """Render the paper's Table 2 shape: IAE per link, mean ± spread, and the ranking."""
    head = ['scenario', 'plant', 'mode'] + [f'IAE link {j + 1} (mean ± sd)' for j in range(3)]
    rows = []
    for name in result['settings']['scenarios']:
        for case in ('nominal', 'uncertain'):
            for mode, entry in result['modes'].items():
                s = entry['summary'][name][case]
                rows.append([name, case, mode] + [_cell(s, j) for j in range(3)])
            if result.get('ranking'):
                rows.append([name, case, 'ranking'] + result['ranking'][name][case])
    return markdown_table(head, rows)


def robustness_markdown(result):
    """Render the robustness table: IAE per link per condition and mode (mean ± sd)."""
    head = ['scenario', 'condition', 'mode'] + [f'IAE link {j + 1}' for j in range(3)] \
        + ['IAE sum']
    rows = []
    for r in result['rows']:
        cells = [f'{m:.4g}' + (f' ± {s:.1g}' if r['runs'] > 1 else '')
                 for m, s in zip(r['iae_mean'], r['iae_std'])]
        rows.append([r['scenario'], r['condition'], r['mode']] + cells
                    + [f'{sum(r["iae_mean"]):.4g}' + (' (diverged)' if r['diverged'] else '')])
    return markdown_table(head, rows)


def effort_markdown(result):
    """Render the equal-effort table: scale, effort and IAE per link of each mode."""
    head = ['scenario', 'mode', 'effort at own gains [N m]', 'scale c', 'effort [N m]'] \
        + [f'IAE link {j + 1}' for j in range(3)] + ['IAE sum']
    rows = []
    for name, res in result['scenarios'].items():
        for mode, m in res['modes'].items():
            if m['c'] is None:
                lo, hi = m['reachable']
                rows.append([name, mode, f'{m["own"]:.4g}', '-',
                             f'unreachable ({lo:.4g}..{hi:.4g})', '-', '-', '-', '-'])
                continue
            iae = m['metrics']['iae']
            rows.append([name, mode, f'{m["own"]:.4g}', f'{m["c"]:.4g}', f'{m["effort"]:.4g}']
                        + [f'{x:.4g}' for x in iae] + [f'{sum(iae):.4g}'])
    return markdown_table(head, rows)


def stability_markdown(result):
    """Render the stability grid: per mode and joint, the converged range and the misses."""
    head = ['mode', 'joint', 'initial errors converged (grid range, rad)', 'not converged from']
    rows = []
    for mode, joints in result['modes'].items():
        for joint, e in joints.items():
            rng = e['converged_range']
            misses = [f"{r['e0']:+.3g}" for r in e['runs'] if not r['converged']]
            rows.append([mode, joint, 'none' if rng is None else f'{rng[0]:+.3g} .. {rng[1]:+.3g}',
                         ', '.join(misses) or '-'])
    return markdown_table(head, rows)


def verdicts_markdown(verdicts):
    """Render ``{scenario: {case: [3 lists of verdicts]}}`` as one row per pair and link."""
    head = ['scenario', 'plant', 'link', 'a', 'b', 'test', 'p', 'verdict']
    rows = []
    for name, cases in verdicts.items():
        for case, links in cases.items():
            for j, pairs in enumerate(links):
                rows += [[name, case, str(j + 1), v['a'], v['b'], v['test'],
                          f"{v['p_value']:.3g}", f"{v['a']} {v['verdict']} {v['b']}"]
                         for v in pairs]
    return markdown_table(head, rows)


def heldout_markdown(result):
    """Render the held-out study: mean IAE per link over the seeds, and each case's verdicts."""
    head = ['case', 'mode'] + [f'IAE link {j + 1} (mean over seeds)' for j in range(3)]
    rows = []
    for case in result['verdicts']:
        for mode, seeds in result['modes'].items():
            mean = [sum(s[case][j] for s in seeds.values()) / len(seeds) for j in range(3)]
            rows.append([case, mode] + [f'{m:.4g}' for m in mean])
        rows.append([case, 'verdicts'] + result['ranking'][case])
    return markdown_table(head, rows)


def family_wise_text(fw):
    """Write a study's family-wise summary (`evaluation.paired.family_wise`) as a paragraph."""
    if not fw['family_size']:
        return 'Family-wise: no paired verdicts to correct.'
    kept = '; '.join(f"{r['where']}: {r['a']} {r['verdict']} {r['b']} (p = {r['p_value']:.2g})"
                     for r in fw['remaining']) or 'none'
    text = (f"Family-wise (Holm over all {fw['family_size']} pairs, alpha {fw['alpha']:g}): "
            f"{len(fw['remaining'])} of the {fw['not_ties']} uncorrected non-ties remain "
            f"({kept}); smallest p {fw['smallest_p']:.2g}")
    if 'smallest_possible_p' in fw:
        text += (f", the smallest the exact Wilcoxon test can give over these seeds "
                 f"{fw['smallest_possible_p']:.2g}; {fw['fewest_seeds']} seeds could leave "
                 'one')
    return text + '.'


def family_wise_study(results):
    """`family_wise` of each ``(name, study result)`` with verdicts."""
    from puma_fuzzy_ctc.errors import UserError
    from puma_fuzzy_ctc.evaluation.paired import family_wise
    out = {'settings': {'results': [name for name, _ in results], 'method': 'holm',
                        'alpha': 'each result\'s own'}, 'results': {}}
    for name, result in results:
        if not isinstance(result, dict) or not result.get('verdicts'):
            raise UserError(f'{name} has no verdicts (a table2, lyapunov-tables or heldout '
                            'result has); give study results with verdicts')
        fw = family_wise(result['verdicts'])
        if not fw['family_size']:
            raise UserError(f'{name}: its verdicts hold no paired verdict (a, b, p_value, '
                            '...); give study results with verdicts')
        out['results'][name] = fw
    return out


def family_wise_markdown(result):
    """One row per result: pairs, uncorrected non-ties, what remains after Holm."""
    head = ['result', 'pairs', 'non-ties (uncorrected)', 'remain after Holm', 'smallest p',
            'smallest possible p', 'seeds that could leave one']
    rows = []
    for name, fw in result['results'].items():
        kept = '; '.join(f"{r['where']}: {r['a']} {r['verdict']} {r['b']}"
                         for r in fw['remaining']) or 'none'
        rows.append([name, str(fw['family_size']), str(fw['not_ties']),
                     f"{len(fw['remaining'])} ({kept})", f"{fw['smallest_p']:.2g}",
                     f"{fw['smallest_possible_p']:.2g}" if 'smallest_possible_p' in fw
                     else '- (paired t)', str(fw.get('fewest_seeds', '-'))])
    return markdown_table(head, rows)

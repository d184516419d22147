"""
Whether Table 2's ranking still changes with the tuning budget (issue 22, item 2).

`budget_study` reads `study table2` results of growing budget (population x generations),
each with its paired verdicts (`tuning.studies.verdicts`), and reports for each:

* its budget, seeds, and whether every mode's box was open in its last round (no tuned
  gain of any seed within `studies.AT_BOUND_MARGIN` of a bound);
* the verdicts that are not ties;
* against the previous budget, every verdict that changed (the same scenario, plant case,
  link and pair of modes, judged at both budgets);
* per mode, the tuned cost (the ITAE sum the tuner minimises) per seed, and against the
  previous budget a paired test over the seeds of that cost: whether the larger budget
  still found lower costs.

The ranking has stopped changing with the budget at the first budget whose verdicts every
larger one repeats (``settled_at``; None when the largest budget still changed one).

Each pair judged on its own at ``alpha`` is a rule a settled ranking cannot pass where most
pairs do not differ: of 36 such pairs about 1.8 come out "<" or ">" by chance at 0.05, and
another run of the same budget draws another 1.8. So the study also judges each budget's
pairs as one family (Holm's step-down correction, `evaluation.paired.family_wise`): a
verdict Holm does not keep counts as "~". That ranking has settled at the first budget
whose family-wise verdicts every larger one repeats (``settled_at_family_wise``), every box
open, and every one of those budgets with seeds enough that a difference could pass Holm at
all (the exact Wilcoxon test's smallest p over the seeds at most alpha over the family
size); with fewer, "all ties" would be the test's blindness, not a ranking.

Results with other scenarios, plant cases or modes cannot be compared and are refused
with one line naming the file.
"""

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.evaluation.paired import family_wise, paired_verdict

__all__ = ['budget_study', 'budget_markdown', 'verdict_map', 'family_wise_map']


def verdict_map(result, modes=None):
    """
    Return ``{(scenario, case, link, a, b): verdict}`` of a table2 result, ``a < b`` by name.

    The pair is put in name order and its verdict turned with it, so two results that list
    the modes in another order map to the same keys. With ``modes``, only the pairs of two
    of them.
    """
    out = {}
    flip = {'<': '>', '>': '<', '~': '~'}
    for scenario, cases in (result.get('verdicts') or {}).items():
        for case, links in cases.items():
            for j, pairs in enumerate(links):
                for v in pairs:
                    a, b, verdict = v['a'], v['b'], v['verdict']
                    if modes is not None and not (a in modes and b in modes):
                        continue
                    if a > b:
                        a, b, verdict = b, a, flip[verdict]
                    out[(scenario, case, j + 1, a, b)] = verdict
    return out


def _pairs_of(result, modes):
    """Return the result's verdict tree with only the pairs of two of ``modes``."""
    return {scenario: {case: [[v for v in pairs if v['a'] in modes and v['b'] in modes]
                              for pairs in links] for case, links in cases.items()}
            for scenario, cases in (result.get('verdicts') or {}).items()}


def family_wise_map(result, modes):
    """
    Return (`verdict_map` after Holm's correction over the pairs of ``modes``, the Holm summary).

    Every pair of the family is a key; a verdict Holm's correction does not keep is "~".
    The summary is `evaluation.paired.family_wise`'s, with ``detectable``: whether the
    seeds could give a p small enough for the family's first Holm step (for paired t,
    always).
    """
    tree = _pairs_of(result, modes)
    holm = family_wise(tree)
    out = {k: '~' for k in verdict_map(result, modes)}
    flip = {'<': '>', '>': '<'}
    for r in holm['remaining']:
        scenario, case, link = r['where'].split(' / ')
        a, b, verdict = r['a'], r['b'], r['verdict']
        if a > b:
            a, b, verdict = b, a, flip[verdict]
        out[(scenario, case, int(link.split()[1]), a, b)] = verdict
    smallest = holm.get('smallest_possible_p')
    holm['detectable'] = bool(holm['family_size']) and (
        smallest is None or smallest <= holm['alpha'] / holm['family_size'])
    return out, holm


def _entry(name, result, chosen, fw_map, holm):
    settings = result['settings']
    modes = {m: e for m, e in result['modes'].items() if m in chosen}
    missing = sorted(set(chosen) - set(modes))
    if missing:
        raise UserError(f'{name} has no mode {", ".join(missing)}; choose --modes among '
                        f'{", ".join(sorted(result["modes"]))}')
    verdicts = verdict_map(result, chosen)
    return {
        'name': name,
        'population': settings['population'], 'generations': settings['generations'],
        'evaluations_per_seed': settings['population'] * settings['generations'],
        'seeds': list(settings['seeds']), 'modes': sorted(modes),
        'open': {m: not e['boxes'][-1]['any_at_bound'] for m, e in modes.items()},
        'verdicts': len(verdicts),
        'not_ties': [list(k) + [v] for k, v in sorted(verdicts.items()) if v != '~'],
        'family_wise': {
            'family_size': holm['family_size'], 'alpha': holm['alpha'],
            'first_step_level': (holm['alpha'] / holm['family_size']
                                 if holm['family_size'] else None),
            'smallest_possible_p': holm.get('smallest_possible_p'),
            'smallest_p': holm['smallest_p'], 'detectable': holm['detectable'],
            'not_ties': [list(k) + [v] for k, v in sorted(fw_map.items()) if v != '~']},
        'cost': {m: [e['gains'][str(s)]['cost'] for s in settings['seeds']]
                 for m, e in modes.items()},
    }


def _check(name, result):
    if not isinstance(result, dict) or 'modes' not in result or not result.get('verdicts'):
        raise UserError(f'{name}: not a `study table2` result with paired verdicts (needs '
                        f'"modes" and "verdicts"; rerun it with 6 or more seeds)')


def _changed(prev_map, cur_map):
    return [list(k) + [prev_map[k], cur_map[k]] for k in sorted(cur_map)
            if prev_map[k] != cur_map[k]]


def _changes(prev, cur, prev_map, cur_map, test, alpha, prev_fw, cur_fw):
    if set(prev_map) != set(cur_map):
        raise UserError(f'{cur["name"]} does not judge the same scenarios, cases, links and '
                        f'modes as {prev["name"]}; give results of one study at other budgets')
    changed = _changed(prev_map, cur_map)
    changed_fw = _changed(prev_fw, cur_fw)
    cost, skipped = {}, None
    if prev['seeds'] == cur['seeds']:
        for m in cur['modes']:
            cost[m] = paired_verdict(cur['name'], prev['name'], cur['cost'][m],
                                     prev['cost'][m], test, alpha)
    else:   # a paired test needs the same seeds in the same order
        skipped = (f'no paired cost test: seeds {prev["seeds"]} against {cur["seeds"]}; '
                   'run both budgets with the same --seeds')
    return {'from': prev['name'], 'to': cur['name'], 'changed': changed,
            'n_changed': len(changed), 'n_verdicts': len(cur_map),
            'changed_family_wise': changed_fw, 'n_changed_family_wise': len(changed_fw),
            'cost_verdicts': cost,
            'cost_test_skipped': skipped}


def budget_study(results, modes, test='wilcoxon', alpha=0.05):
    """
    Compare table2 results given in order of growing budget.

    Parameters
    ----------
    results : list of (name, dict)
        Each a name (its file) and a `tuning.studies.table2_study` result.
    modes : sequence of str
        The modes whose ranking is followed (the verdicts between two of them, their boxes
        and costs); each result must have them all.
    test, alpha : str, float
        The paired test and level of the cost comparison between budgets.

    Returns
    -------
    dict
        ``budgets`` (one `_entry` each), ``changes`` (between each budget and the one
        before) and ``settled_at``: the name of the first budget whose verdicts the next
        one repeats with every box open at both, or None.

    """
    if len(results) < 2:
        raise UserError('give at least two table2 results, in order of growing budget')
    for name, result in results:
        _check(name, result)
    modes = tuple(modes)
    entries, maps, family = [], [], []
    for name, r in results:
        try:     # a hand-made or truncated file fails here, in one line naming it
            maps.append(verdict_map(r, modes))
            family.append(family_wise_map(r, modes))
            entries.append(_entry(name, r, modes, *family[-1]))
        except (KeyError, TypeError, AttributeError) as exc:
            raise UserError(f'{name}: not a `study table2` result (unreadable: {exc!r}); give the '
                            f'table2.json a `study table2` run wrote') from None
    changes = [_changes(entries[i - 1], entries[i], maps[i - 1], maps[i], test, alpha,
                        family[i - 1][0], family[i][0])
               for i in range(1, len(entries))]
    return {'settings': {'modes': list(modes), 'test': test, 'alpha': alpha,
                         'files': [name for name, _ in results],
                         'rule': 'settled at the first budget whose verdicts every larger '
                                 'budget repeats, every box open at all of them',
                         'rule_family_wise': 'settled at the first budget whose family-wise '
                                             "verdicts (Holm over the modes' pairs) every "
                                             'larger budget repeats, every box open and a '
                                             'difference detectable at all of them'},
            'budgets': entries, 'changes': changes,
            'settled_at': _settled(entries, changes, 'n_changed'),
            'settled_at_family_wise': _settled(entries, changes, 'n_changed_family_wise',
                                               detectable=True)}


def _settled(entries, changes, key, detectable=False):
    """Return the first budget after which no verdict (``key`` counts them) changes, or None."""
    def fit(e):
        return all(e['open'].values()) and (not detectable or e['family_wise']['detectable'])
    settled = None
    for i in range(len(changes) - 1, -1, -1):
        if changes[i][key] or not fit(entries[i + 1]):
            break
        if fit(entries[i]):
            settled = entries[i]['name']
    return settled


def _verdict_text(row):
    scenario, case, link, a, b, verdict = row[:6]
    return f'{scenario} {case} link {link}: {a} {verdict} {b}'


def budget_markdown(result):
    """Markdown tables of a `budget_study` result."""
    lines = ['| budget | evaluations per seed | seeds | every box open | verdicts not ties '
             '| changed from the budget before | family-wise: detectable | family-wise: not '
             'ties | family-wise: changed |', '|---|---|---|---|---|---|---|---|---|']
    changed = {c['to']: c['n_changed'] for c in result['changes']}
    changed_fw = {c['to']: c['n_changed_family_wise'] for c in result['changes']}
    for e in result['budgets']:
        fw = e['family_wise']
        smallest = fw['smallest_possible_p']
        can = (f'{"yes" if fw["detectable"] else "no"} (smallest p '
               f'{smallest:.2g} vs {fw["first_step_level"]:.2g})' if smallest is not None
               else 'yes' if fw['detectable'] else 'no')
        lines.append(f'| {e["population"]} x {e["generations"]} ({e["name"]}) | '
                     f'{e["evaluations_per_seed"]} | {len(e["seeds"])} | '
                     f'{"yes" if all(e["open"].values()) else "no"} | '
                     f'{len(e["not_ties"])} of {e["verdicts"]} | '
                     f'{changed.get(e["name"], "-")} | {can} | '
                     f'{len(fw["not_ties"])} of {fw["family_size"]} | '
                     f'{changed_fw.get(e["name"], "-")} |')
    for e in result['budgets']:
        lines += ['', f'Not ties at {e["population"]} x {e["generations"]}: '
                  + ('; '.join(_verdict_text(r) for r in e['not_ties']) or 'none')]
        if e['family_wise']['not_ties']:
            lines.append('- family-wise: ' + '; '.join(
                _verdict_text(r) for r in e['family_wise']['not_ties']))
    for c in result['changes']:
        lines += ['', f'From {c["from"]} to {c["to"]}: '
                  + ('; '.join(f'{s} {k} link {j}: {a} {v0} {b} -> {a} {v1} {b}'
                               for s, k, j, a, b, v0, v1 in c['changed']) or 'no change')]
        if c['changed_family_wise']:
            lines.append('- family-wise: ' + '; '.join(
                f'{s} {k} link {j}: {a} {v0} {b} -> {a} {v1} {b}'
                for s, k, j, a, b, v0, v1 in c['changed_family_wise']))
        for m, v in c['cost_verdicts'].items():
            lines.append(f'- {m} tuned cost, larger budget {v["verdict"]} smaller '
                         f'(p = {v["p_value"]:.2g})')
        if c.get('cost_test_skipped'):
            lines.append(f'- {c["cost_test_skipped"]}')
    lines += ['', f'Settled at: {result["settled_at"] or "not reached"} '
              f'({result["settings"]["rule"]}).',
              '', f'Settled at, family-wise: {result["settled_at_family_wise"] or "not reached"}'
              f' ({result["settings"]["rule_family_wise"]}).']
    return '\n'.join(lines)

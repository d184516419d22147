"""``study budget`` (tuning/budget.py): verdict changes and cost tests between budgets."""

import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.tuning.budget import budget_markdown, budget_study, verdict_map

SEEDS = list(range(8))
TWO = ('pd', 'flc')


def _verdict(a, b, verdict, p=None, n=8):
    """Return a verdict object as `evaluation.paired.paired_verdict` writes it (values made up)."""
    p = p if p is not None else (0.5 if verdict == '~' else 2 / 2 ** n)
    return {'a': a, 'b': b, 'values_a': [1.0] * n, 'values_b': [1.0] * n,
            'test': 'wilcoxon', 'alpha': 0.05, 'p_value': p, 'verdict': verdict}


def _result(population, generations, link1='~', costs=None, open_=True, fgs=None, p1=None,
            seeds=SEEDS):
    """
    Return a table2 result: modes pd and flc, one scenario, both cases, three links.

    ``link1`` is pd's verdict against flc on link 1 (``p1`` its p, default the smallest
    the seeds allow); with ``fgs`` (its verdict against flc on link 2) a third mode fgs.
    """
    modes = TWO + (('fgs',) if fgs else ())
    n = len(seeds)
    costs = costs or {m: [1.0] * n for m in modes}
    links = [[_verdict('pd', 'flc', link1, p1, n)], [_verdict('pd', 'flc', '~', n=n)],
             [_verdict('pd', 'flc', '~', n=n)]]
    if fgs:
        links[1].append(_verdict('flc', 'fgs', fgs, n=n))
    return {'settings': {'population': population, 'generations': generations,
                         'seeds': list(seeds), 'test': 'wilcoxon'},
            'modes': {m: {'boxes': [{'any_at_bound': not open_}],
                          'gains': {str(s): {'cost': c} for s, c in zip(seeds, costs[m])}}
                      for m in modes},
            'verdicts': {'step': {'nominal': links, 'uncertain': links}}}


def test_verdict_map_puts_each_pair_in_name_order_and_turns_its_verdict():
    m = verdict_map(_result(16, 10, '<'))
    assert m[('step', 'nominal', 1, 'flc', 'pd')] == '>'     # pd < flc, read flc > pd
    assert len(m) == 6


def test_a_budget_whose_verdicts_the_next_repeats_is_where_the_ranking_settled():
    res = budget_study([('a', _result(16, 10, '<')), ('b', _result(36, 20)),
                        ('c', _result(64, 30))], TWO)
    first, second = res['changes']
    assert first['n_changed'] == 2      # link 1, nominal and uncertain
    assert first['changed'][0] == ['step', 'nominal', 1, 'flc', 'pd', '>', '~']
    assert second['n_changed'] == 0
    assert res['settled_at'] == 'b'
    assert res['budgets'][0]['not_ties'][0] == ['step', 'nominal', 1, 'flc', 'pd', '>']
    assert res['budgets'][1]['not_ties'] == []
    assert 'Settled at: b' in budget_markdown(res)


def test_the_modes_followed_decide_which_verdicts_count():
    results = [('a', _result(16, 10, fgs='<')), ('b', _result(36, 20, fgs='~'))]
    assert budget_study(results, TWO)['settled_at'] == 'a'     # pd vs flc never changed
    every = budget_study(results, TWO + ('fgs',))
    assert every['settled_at'] is None and every['changes'][0]['n_changed'] == 2
    assert set(every['changes'][0]['cost_verdicts']) == {'pd', 'flc', 'fgs'}
    with pytest.raises(UserError, match='a has no mode lyapunov'):
        budget_study(results, TWO + ('lyapunov',))


def test_a_change_at_the_largest_budget_undoes_an_earlier_settling():
    res = budget_study([('a', _result(16, 10)), ('b', _result(36, 20)),
                        ('c', _result(64, 30, '<'))], TWO)
    assert [c['n_changed'] for c in res['changes']] == [0, 2]
    assert res['settled_at'] is None


def test_no_change_with_a_box_at_a_bound_is_not_settled():
    res = budget_study([('a', _result(16, 10)), ('b', _result(36, 20, open_=False))], TWO)
    assert res['changes'][0]['n_changed'] == 0 and res['settled_at'] is None


def test_the_cost_test_pairs_the_seeds_of_the_two_budgets():
    lower = {'pd': [0.5 + 0.01 * s for s in SEEDS],
             'flc': [1.0 + (0.01 if s % 2 else -0.01) for s in SEEDS]}   # 4 up, 4 down
    res = budget_study([('a', _result(16, 10)), ('b', _result(36, 20, costs=lower))], TWO)
    pd, flc = (res['changes'][0]['cost_verdicts'][m] for m in TWO)
    assert pd['verdict'] == '<' and pd['p_value'] == pytest.approx(2 / 2 ** 8)  # 8 of 8 lower
    assert flc['values_b'] == [1.0] * 8 and flc['values_a'] == lower['flc']
    assert flc['verdict'] == '~' and flc['p_value'] > 0.5
    assert flc['a'] == 'b' and flc['b'] == 'a'       # the larger budget first


def test_other_seeds_skip_the_cost_test_and_say_so():
    """A paired test needs the seeds in the same order: none is made, and both outputs say."""
    shuffled = _result(36, 20)
    shuffled['settings']['seeds'] = SEEDS[::-1]
    res = budget_study([('a', _result(16, 10)), ('b', shuffled)], TWO)
    change = res['changes'][0]
    assert change['cost_verdicts'] == {}
    assert 'no paired cost test' in change['cost_test_skipped']
    assert 'same --seeds' in change['cost_test_skipped']
    assert f'- {change["cost_test_skipped"]}' in budget_markdown(res).splitlines()
    same = budget_study([('a', _result(16, 10)), ('b', _result(36, 20))], TWO)
    assert same['changes'][0]['cost_test_skipped'] is None


@pytest.mark.parametrize('results, match', [
    ([('a', _result(16, 10))], 'at least two'),
    ([('a', _result(16, 10)), ('x.json', {'tables': {}})], 'x.json'),
    ([('a', _result(16, 10)), ('b', {**_result(36, 20), 'verdicts': None})], 'b'),
    ([('a', _result(16, 10)), ('heldout.json', {**_result(36, 20), 'settings': {}})],
     'heldout.json: not a `study table2` result'),
])
def test_results_that_cannot_be_compared_are_one_error(results, match):
    with pytest.raises(UserError, match=match):
        budget_study(results, TWO)


def test_results_of_other_scenarios_are_refused_naming_both():
    other = _result(36, 20)
    other['verdicts'] = {'ramp': other['verdicts']['step']}
    with pytest.raises(UserError, match='b does not judge the same .* as a'):
        budget_study([('a', _result(16, 10)), ('b', other)], TWO)


def test_a_chance_verdict_changes_the_pairwise_ranking_but_not_the_family_wise_one():
    """
    A p that passes alone but not Holm changes only the pairwise ranking.

    Six pairs at 0.05: a p of 0.02 is "<" on its own but not after Holm (0.05 / 6 for the
    first step), so its coming and going leaves the family-wise ranking settled; a p at the
    smallest 8 seeds allow (0.0078 < 0.0083) passes Holm at both budgets and is kept.
    """
    chance = [('a', _result(16, 10, '<', p1=0.02)), ('b', _result(36, 20))]
    res = budget_study(chance, TWO)
    assert res['settled_at'] is None and res['changes'][0]['n_changed'] == 2
    assert res['changes'][0]['n_changed_family_wise'] == 0
    assert res['settled_at_family_wise'] == 'a'
    fw = res['budgets'][0]['family_wise']
    assert fw['family_size'] == 6 and fw['not_ties'] == [] and fw['detectable']
    assert fw['first_step_level'] == pytest.approx(0.05 / 6)
    strong = budget_study([('a', _result(16, 10, '<')), ('b', _result(36, 20, '<'))], TWO)
    assert strong['budgets'][1]['family_wise']['not_ties'] == [
        ['step', 'nominal', 1, 'flc', 'pd', '>'], ['step', 'uncertain', 1, 'flc', 'pd', '>']]
    assert strong['settled_at_family_wise'] == 'a'
    gone = budget_study([('a', _result(16, 10, '<')), ('b', _result(36, 20))], TWO)
    assert gone['changes'][0]['changed_family_wise'][0] == [
        'step', 'nominal', 1, 'flc', 'pd', '>', '~']
    assert gone['settled_at_family_wise'] is None
    text = budget_markdown(strong)
    assert '- family-wise: step nominal link 1: flc > pd' in text
    assert 'Settled at, family-wise: a' in text


def test_seeds_too_few_for_holm_never_settle_the_family_wise_ranking():
    """
    Seeds too few for any p to pass Holm's first step leave "settled" unclaimed.

    With 6 seeds no p can be below 0.031, above Holm's 0.05 / 6: every pair is a tie
    whatever the data, so "no change" there is blindness and does not count as settled.
    """
    six = list(range(6))
    res = budget_study([('a', _result(16, 10, seeds=six)), ('b', _result(36, 20, seeds=six))],
                       TWO)
    assert res['changes'][0]['n_changed_family_wise'] == 0
    fw = res['budgets'][0]['family_wise']
    assert not fw['detectable'] and fw['smallest_possible_p'] == pytest.approx(2 / 2 ** 6)
    assert res['settled_at_family_wise'] is None and res['settled_at'] == 'a'
    assert '| no (smallest p 0.031 vs 0.0083) |' in budget_markdown(res)

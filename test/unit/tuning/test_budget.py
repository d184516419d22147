"""``study budget`` (tuning/budget.py): verdict changes and cost tests between budgets."""

import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.tuning.budget import budget_markdown, budget_study, verdict_map

SEEDS = list(range(8))
TWO = ('pd', 'flc')


def _result(population, generations, link1='~', costs=None, open_=True, fgs=None):
    """
    Return a table2 result: modes pd and flc, one scenario, both cases, three links.

    ``link1`` is pd's verdict against flc on link 1; with ``fgs`` (its verdict against flc
    on link 2) a third mode fgs.
    """
    modes = TWO + (('fgs',) if fgs else ())
    costs = costs or {m: [1.0] * 8 for m in modes}
    links = [[{'a': 'pd', 'b': 'flc', 'verdict': link1}],
             [{'a': 'pd', 'b': 'flc', 'verdict': '~'}],
             [{'a': 'pd', 'b': 'flc', 'verdict': '~'}]]
    if fgs:
        links[1].append({'a': 'flc', 'b': 'fgs', 'verdict': fgs})
    return {'settings': {'population': population, 'generations': generations,
                         'seeds': SEEDS},
            'modes': {m: {'boxes': [{'any_at_bound': not open_}],
                          'gains': {str(s): {'cost': c} for s, c in zip(SEEDS, costs[m])}}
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

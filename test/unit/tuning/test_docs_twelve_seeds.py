"""
docs/tuning.md "Twelve seeds" and paper_reading.md against the twelve-seed study JSON.

Issue 22, item 2: Table 2 with twelve seeds at 64 x 240 and 64 x 480, each budget in its
open box, judged pair by pair and as one family (Holm), and the budget at which the
family-wise ranking no longer changes (`study budget`'s ``settled_at_family_wise``).
"""

import json
from pathlib import Path

from puma_fuzzy_ctc.tuning.budget import budget_study

from _verdict_rows import not_ties

DOCS = Path(__file__).resolve().parents[3] / 'docs'
TWELVE = DOCS / 'paper_study_12seeds'


def _load(*parts):
    return json.loads(DOCS.joinpath(*parts).read_text())


def _text(name):
    return ' '.join((DOCS / name).read_text().split())


def _not_tie_rows(result):
    """(scenario, case, link, lower, higher, seeds lower, p) of every verdict not a tie."""
    return set(not_ties(result['verdicts']))


def _all_open(result):
    return not any(f for entry in result['modes'].values() for g in entry['gains'].values()
                   for fl in g['at_bound'].values() for f in fl)


def test_twelve_seed_sentences_match_the_json():
    """
    docs/tuning.md "Twelve seeds", paper_reading.md: 64 x 240 with seeds 0..11.

    All twelve seeds taken from the two files (none tuned), the errors of seeds 0-7 equal
    the eight-seed file's, every gain open; 5 verdicts not ties at 0.05, one left by Holm
    (pd < lyapunov, step link 2, uncertain, 12 of 12 seeds); the eight-seed budget rows are
    not family-wise detectable.
    """
    twelve = _load('paper_study_12seeds', '64x240', 'table2.json')
    eight = json.loads((DOCS / 'paper_study_open_64x240' / 'table2.json').read_text())
    s = twelve['settings']
    assert s['seeds'] == list(range(12)) and (s['population'], s['generations']) == (64, 240)
    assert s['reused_seeds'] == {m: list(range(12)) for m in ('pd', 'flc', 'lyapunov')}
    for mode, entry in twelve['modes'].items():
        assert entry['per_seed'][:8] == eight['modes'][mode]['per_seed'], mode
        assert not any(f for g in entry['gains'].values() for fl in g['at_bound'].values()
                       for f in fl), mode
    fw = twelve['family_wise']
    assert (fw['family_size'], fw['not_ties'], fw['smallest_possible_p']) == (36, 5, 2 / 2 ** 12)
    assert [(r['where'], r['a'], r['verdict'], r['b']) for r in fw['remaining']] == [
        ('step / uncertain / link 2', 'pd', '<', 'lyapunov')]
    (v,) = [v for v in twelve['verdicts']['step']['uncertain'][1]
            if {v['a'], v['b']} == {'pd', 'lyapunov'}]
    pd, lyap = (v['values_a'], v['values_b']) if v['a'] == 'pd' else (v['values_b'],
                                                                      v['values_a'])
    assert all(a < b for a, b in zip(pd, lyap))
    assert [f'{sum(x) / 12:.5f}' for x in (pd, lyap)] == ['0.20783', '0.20861']
    tuning_md = ' '.join((DOCS / 'tuning.md').read_text().split())
    assert 'IAE 0.20783 against 0.20861, 0.4 %' in tuning_md
    # the other four, none on the ramp: (scenario, case, link, lower, higher, seeds lower, p)
    assert _not_tie_rows(twelve) == {
        ('step', 'uncertain', 2, 'pd', 'lyapunov', 12, '0.00049'),
        ('step', 'uncertain', 2, 'pd', 'flc', 11, '0.0024'),
        ('step', 'uncertain', 1, 'pd', 'flc', 10, '0.012'),
        ('step', 'nominal', 1, 'lyapunov', 'pd', 9, '0.034'),
        ('step', 'uncertain', 1, 'lyapunov', 'flc', 10, '0.027')}
    for text in ('(11 of 12, p = 0.0024)', '(10 of 12, p = 0.012)', '(9 of 12, p = 0.034)',
                 '(10 of 12, p = 0.027)'):
        assert text in tuning_md, text
    costs = [f"{sum(g['cost'] for g in twelve['modes'][m]['gains'].values()) / 12:.4f}"
             for m in ('pd', 'flc', 'lyapunov')]
    assert costs == ['0.1224', '0.1220', '0.1221']
    assert 'Mean tuned cost 0.1224 (pd), 0.1220 (flc), 0.1221 (Lyapunov FLCTC)' in tuning_md
    for name in ('budget.json', 'all_modes/budget.json'):
        paper = json.loads((DOCS / 'paper_study_budget' / name).read_text())
        assert not any(b['family_wise']['detectable'] for b in paper['budgets']), name
        assert paper['settled_at_family_wise'] is None


def test_twelve_seed_box_sentences_match_the_json():
    """
    docs/tuning.md "Twelve seeds": seeds 8-11 at 64 x 480 widened two boxes.

    flc's and Lyapunov FLCTC's boxes were widened, and flc's seeds 9 and 11 slid along
    Kp Ku = constant.
    """
    new = json.loads((DOCS / 'paper_study_12seeds' / '64x480' / 'seeds_8_11'
                      / 'table2.json').read_text())['modes']
    old = json.loads((DOCS / 'paper_study_open_64x480' / 'table2.json').read_text())['modes']
    assert [b['any_at_bound'] for b in new['pd']['boxes']] == [False]
    assert [b['any_at_bound'] for b in new['flc']['boxes']] == [True, False]
    assert old['flc']['bounds']['kp'] == [0.5, 50.0] and new['flc']['bounds']['kp'] == [0.125,
                                                                                        200.0]
    assert [b['any_at_bound'] for b in new['lyapunov']['boxes']] == [True, True, False]
    assert old['lyapunov']['bounds']['kp'][0] == 0.5 and old['lyapunov']['bounds']['ku'][1] \
        == 12800
    assert new['lyapunov']['bounds']['kp'][0] == 0.125
    assert new['lyapunov']['bounds']['ku'][1] == 51200
    flc = new['flc']['gains']
    assert [f"{flc[s]['kp'][0]:.3f}" for s in ('9', '11')] == ['0.271', '0.248']
    assert [round(flc[s]['ku'][0]) for s in ('9', '11')] == [8651, 11523]
    assert [round(flc[s]['kp'][0] * flc[s]['ku'][0]) for s in ('9', '11')] == [2341, 2857]
    assert [f"{flc[s]['cost']:.4f}" for s in ('9', '11')] == ['0.1214', '0.1211']
    eight = old['flc']['gains'].values()
    products = [g['kp'][0] * g['ku'][0] for g in eight]
    assert (round(min(products)), round(max(products))) == (1050, 6149)
    assert (f"{min(g['kp'][0] for g in eight):.1f}", f"{max(g['kp'][0] for g in eight):.1f}",
            round(min(g['ku'][0] for g in eight)), round(max(g['ku'][0] for g in eight))) == (
        '2.4', '10.5', 136, 2589)
    assert (f"{min(g['cost'] for g in eight):.4f}", f"{max(g['cost'] for g in eight):.4f}") == (
        '0.1213', '0.1225')


def test_twelve_seeds_at_64x480_keep_the_one_family_wise_verdict():
    """
    docs/tuning.md "64 x 480 with twelve seeds", paper_reading.md.

    flc's and Lyapunov FLCTC's seeds 0-7 tuned again in seeds 8-11's widened boxes (pd's
    twelve taken), every box open in its first round; 5 verdicts not ties at 0.05, and
    Holm keeps the one of 64 x 240 (pd < lyapunov, step link 2, uncertain), now 11 of 12.
    """
    r = _load('paper_study_12seeds', '64x480', 'table2.json')
    widened = _load('paper_study_12seeds', '64x480', 'seeds_8_11', 'table2.json')['modes']
    s = r['settings']
    assert s['seeds'] == list(range(12)) and (s['population'], s['generations']) == (64, 480)
    assert s['reused_seeds'] == {'pd': list(range(12)), 'flc': [8, 9, 10, 11],
                                 'lyapunov': [8, 9, 10, 11]}
    assert _all_open(r)
    for mode, entry in r['modes'].items():
        assert [b['any_at_bound'] for b in entry['boxes']] == [False], mode
        assert entry['bounds'] == widened[mode]['bounds'], mode
    fw = r['family_wise']
    assert (fw['family_size'], fw['not_ties'], fw['smallest_possible_p']) == (36, 5, 2 / 2 ** 12)
    assert [(x['where'], x['a'], x['verdict'], x['b'], f"{x['p_value']:.2g}")
            for x in fw['remaining']] == [('step / uncertain / link 2', 'pd', '<', 'lyapunov',
                                           '0.00098')]
    assert _not_tie_rows(r) == {('step', 'uncertain', 2, 'pd', 'lyapunov', 11, '0.00098'),
                                ('step', 'uncertain', 2, 'pd', 'flc', 11, '0.0049'),
                                ('step', 'uncertain', 2, 'flc', 'lyapunov', 9, '0.034'),
                                ('ramp', 'nominal', 2, 'lyapunov', 'pd', 10, '0.042'),
                                ('ramp', 'nominal', 2, 'lyapunov', 'flc', 10, '0.034')}
    (v,) = [v for v in r['verdicts']['step']['uncertain'][1]
            if {v['a'], v['b']} == {'pd', 'lyapunov'}]
    pd, lyap = ((v['values_a'], v['values_b']) if v['a'] == 'pd' else
                (v['values_b'], v['values_a']))
    means = [sum(x) / 12 for x in (pd, lyap)]
    assert [f'{m:.5f}' for m in means] == ['0.20795', '0.21011']
    assert f'{100 * (means[1] / means[0] - 1):.1f}' == '1.0'
    assert [f'{lyap[k]:.4f}' for k in (2, 3, 5)] == ['0.2138', '0.2151', '0.2146']
    assert sorted(range(12), key=lambda k: -lyap[k])[:3] == [3, 5, 2]
    costs = [f"{sum(g['cost'] for g in r['modes'][m]['gains'].values()) / 12:.4f}"
             for m in ('pd', 'flc', 'lyapunov')]
    assert costs == ['0.1220', '0.1216', '0.1215']
    tuning_md = _text('tuning.md')
    for text in ('in 11 of 12 seeds (p = 0.00098; IAE 0.20795 against 0.21011, 1.0 %)',
                 '(11 of 12, p = 0.0049)', '(9 of 12, p = 0.034)', '(10 of 12, p = 0.042)',
                 '(10 of 12, p = 0.034)', 'IAE 0.2138, 0.2151, 0.2146',
                 '0.1220 (pd), 0.1216 (flc), 0.1215 (Lyapunov FLCTC)'):
        assert text in tuning_md, text
    assert '(11 of 12 seeds, p = 0.00098, IAE 0.2080 against 0.2101)' in _text('paper_reading.md')


def test_the_family_wise_ranking_settles_at_64x240():
    """
    docs/tuning.md "Where the ranking settles": `study budget` over the twelve-seed runs.

    The written budget.json is what `budget_study` gives for the three files now; every
    budget detectable and open; the one family-wise verdict appears at 64 x 240 and 64 x 480
    changes none (settled at 64 x 240), while 9 and 6 uncorrected verdicts change and the
    fuzzy modes' tuned costs still fall.
    """
    names = [f'docs/paper_study_12seeds/64x{g}/table2.json' for g in (120, 240, 480)]
    written = _load('paper_study_12seeds', 'budget', 'budget.json')
    again = budget_study([(n, json.loads((DOCS.parent / n).read_text())) for n in names],
                         ('pd', 'flc', 'lyapunov'))
    written_settings = dict(written.pop('settings'))
    assert written_settings.pop('cluster') == {'where': 'in process'}   # the CLI adds it
    assert again.pop('settings') == written_settings
    assert json.loads(json.dumps(again)) == written
    assert all(all(b['open'].values()) and b['family_wise']['detectable']
               for b in written['budgets'])
    assert [b['family_wise']['not_ties'] for b in written['budgets']] == [
        []] + [[['step', 'uncertain', 2, 'lyapunov', 'pd', '>']]] * 2
    assert [(c['n_changed_family_wise'], c['n_changed']) for c in written['changes']] == [
        (1, 9), (0, 6)]
    assert written['settled_at_family_wise'] == names[1] and written['settled_at'] is None
    cost = [{m: (v['verdict'], f"{v['p_value']:.2g}") for m, v in c['cost_verdicts'].items()}
            for c in written['changes']]
    assert written['changes'][1]['cost_verdicts']['flc']['a'] == names[2]   # a: the larger
    assert cost == [{'flc': ('<', '0.016'), 'lyapunov': ('<', '0.0049'), 'pd': ('~', '0.052')},
                    {'flc': ('<', '0.012'), 'lyapunov': ('<', '0.0049'), 'pd': ('~', '0.13')}]
    tuning_md, reading = _text('tuning.md'), _text('paper_reading.md')
    assert '`settled_at_family_wise` is **64 x 240** (15 360 evaluations per seed)' in tuning_md
    assert ('9 of its 36 verdicts change from 64 x 120 to 64 x 240 and 6 from 64 x 240 to '
            '64 x 480') in tuning_md
    assert 'as they did from 64 x 120 (p = 0.016 and 0.0049; pd p = 0.052)' in tuning_md
    assert '(flc p = 0.012, Lyapunov FLCTC p = 0.0049, seed-paired; pd\'s do not, p = 0.13)' \
        in tuning_md
    assert ('twelve seeds at 64 x 120 have none that passes Holm, so the family-wise ranking '
            'has settled at 64 x 240') in reading
    assert 'tuned costs still fall (p = 0.012 and 0.0049)' in reading


def test_twelve_seeds_at_64x120_have_no_family_wise_verdict():
    """
    docs/tuning.md "And with half the budget": seeds 0-7 taken, 8-11 tuned, all open.

    7 verdicts not ties at 0.05, none after Holm; pd < Lyapunov FLCTC on step link 2
    (uncertain) and pd below both fuzzy laws on ramp link 1 among them.
    """
    r = _load('paper_study_12seeds', '64x120', 'table2.json')
    eight = _load('paper_study_open_64x120', 'table2.json')['modes']
    s = r['settings']
    assert s['seeds'] == list(range(12)) and (s['population'], s['generations']) == (64, 120)
    assert s['reused_seeds'] == {m: list(range(8)) for m in ('pd', 'flc', 'lyapunov')}
    assert _all_open(r)
    for mode, entry in r['modes'].items():
        assert entry['per_seed'][:8] == eight[mode]['per_seed'], mode
        assert [b['any_at_bound'] for b in entry['boxes']] == [False], mode
        assert entry['bounds'] == eight[mode]['bounds'], mode
    fw = r['family_wise']
    assert (fw['not_ties'], fw['remaining'], f"{fw['smallest_p']:.2g}") == (7, [], '0.012')
    rows = {row[:5]: row[6] for row in _not_tie_rows(r)}
    assert len(rows) == 7 and rows[('step', 'uncertain', 2, 'pd', 'lyapunov')] == '0.042'
    for case in ('nominal', 'uncertain'):
        assert (rows[('ramp', case, 1, 'pd', 'flc')],
                rows[('ramp', case, 1, 'pd', 'lyapunov')]) == ('0.012', '0.034')
    costs = [f"{sum(g['cost'] for g in r['modes'][m]['gains'].values()) / 12:.4f}"
             for m in ('pd', 'flc', 'lyapunov')]
    assert costs == ['0.1234', '0.1225', '0.1229']
    tuning_md = _text('tuning.md')
    for text in ('7 of its 36 verdicts are not ties at 0.05 and none survives Holm (smallest '
                 'p 0.012 against 0.0014)', '(p = 0.042)', '(p = 0.012 and 0.034)',
                 'Mean tuned cost 0.1234 (pd), 0.1225 (flc), 0.1229 (Lyapunov FLCTC)'):
        assert text in tuning_md, text


def test_the_held_out_family_wise_verdict_moves_with_the_budget():
    """
    docs/tuning.md "Held-out with the twelve-seed gains", paper_reading.md.

    Each budget's held-out study (the seeds' own gains, 72 pairs) keeps one verdict after
    Holm, a different one at each budget, 12 of 12 seeds each; uncorrected 6, 10, 6 not
    ties, 0 shared between 64 x 120 and 64 x 240, 3 between 64 x 240 and 64 x 480.
    """
    held = {g: _load('paper_study_12seeds', f'64x{g}', 'heldout', 'heldout.json')
            for g in (120, 240, 480)}
    kept, rows = {}, {}
    for g, r in held.items():
        assert r['settings']['table2_settings']['generations'] == g
        assert r['settings']['seeds'] == [str(s) for s in range(12)]
        fw = r['family_wise']
        assert fw['family_size'] == 72
        (x,) = fw['remaining']
        assert x['p_value'] == 2 / 2 ** 12          # every seed one way
        case, link = x['where'].split(' / link ')
        (v,) = [v for v in r['verdicts'][case][int(link) - 1]
                if {v['a'], v['b']} == {x['a'], x['b']}]
        low, high = ((v['values_a'], v['values_b']) if v['verdict'] == '<' else
                     (v['values_b'], v['values_a']))
        assert all(a < b for a, b in zip(low, high))
        kept[g] = (x['where'], x['a'], x['verdict'], x['b'],
                   f'{sum(low) / 12:.4g}', f'{sum(high) / 12:.4g}')
        rows[g] = {row[:4] for row in not_ties(r['verdicts'])}   # (case, link, low, high)
    assert kept == {
        120: ('step 1 rad, plant +30 % / link 1', 'pd', '<', 'flc', '0.2504', '0.2568'),
        240: ('step 0.5 rad / link 3', 'pd', '>', 'lyapunov', '0.04805', '0.04935'),
        480: ('step 1 rad, plant +30 % / link 3', 'flc', '<', 'lyapunov', '0.1384', '0.1429')}
    assert [len(rows[g]) for g in (120, 240, 480)] == [6, 10, 6]
    assert rows[120] & rows[240] == set()
    assert rows[240] & rows[480] == {('step 0.5 rad', 1, 'lyapunov', 'pd'),
                                     ('step 1 rad, plant +30 %', 2, 'pd', 'lyapunov'),
                                     ('step 1 rad, plant +30 %', 3, 'pd', 'lyapunov')}
    tuning_md = _text('tuning.md')
    for g, (_, _, _, _, lo, hi) in kept.items():
        assert f'| 64 x {g} |' in tuning_md and f'| {lo} against {hi} |' in tuning_md
    assert 'Uncorrected, 6, 10 and 6 pairs are not ties' in tuning_md
    assert 'Family-wise each budget keeps exactly one, and a different one each time' in tuning_md
    assert 'At the budget where Table 2\'s family-wise ranking settles, the held-out one has ' \
        'not.' in _text('paper_reading.md')


def test_the_settled_gains_converge_from_every_initial_error():
    """docs/tuning.md "Held-out with the twelve-seed gains": stability with 64 x 240's gains."""
    stability = _load('paper_study_12seeds', '64x240', 'stability', 'stability.json')
    gains_file = 'docs/paper_study_12seeds/64x240/table2_gains.yaml'
    assert stability['settings']['gains_file'] == gains_file
    table2 = _load('paper_study_12seeds', '64x240', 'table2.json')['modes']
    for mode, gains in stability['settings']['gains'].items():   # each mode's lowest-cost seed
        best = min(table2[mode]['gains'].values(), key=lambda g: g['cost'])
        assert gains['kp'] == best['kp'] and gains['kd'] == best['kd'], mode
    runs = [run for joints in stability['modes'].values() for joint in joints.values()
            for run in joint['runs']]
    assert len(runs) == 3 * 3 * 11 and all(run['converged'] for run in runs)
    assert (min(r['e0'] for r in runs), max(r['e0'] for r in runs)) == (-2.3, 2.3)
    for name in ('effort.json', 'robustness.json', 'mismatch/mismatch.json'):
        out = _load('paper_study_12seeds', '64x240', *name.split('/'))
        assert out['settings']['gains_file'].endswith('paper_study_12seeds/64x240/'
                                                      'table2_gains.yaml'), name

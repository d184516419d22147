"""
Every ranking sentence of the docs against the study JSON it quotes (issue 22, item 1).

docs/paper_reading.md lists verdict lines ```table2 <scenario> <case> link <j>`: ...``; each
must equal the sentence `evaluation.paired.ranking_text` writes from the verdicts of the JSON
file, and those verdicts must follow from the JSON's own per-seed values by the paired test
they name. docs/tuning.md's table of paired verdicts must match `tuning.study.paired_test`
on docs/tuning_study.json.
"""

import hashlib
import json
import re
from pathlib import Path

import pytest

from puma_fuzzy_ctc.evaluation.paired import paired_verdict, ranking_text
from puma_fuzzy_ctc.tuning.study import paired_test

from _verdict_rows import not_ties

DOCS = Path(__file__).resolve().parents[3] / 'docs'
SOURCES = {'table2': DOCS / 'paper_study' / 'verdicts' / 'table2_paired_t.json',
           'lyapunov-tables': DOCS / 'paper_study' / 'verdicts' /
           'lyapunov_tables_paired_t.json'}
LINE = re.compile(r'^- `(table2|lyapunov-tables) (\w+) (\w+) link (\d)`: (.+)$')


def _doc_lines():
    text = (DOCS / 'paper_reading.md').read_text()
    return [m.groups() for m in map(LINE.match, text.splitlines()) if m]


def test_the_docs_quote_verdict_lines():
    kinds = {k for k, *_ in _doc_lines()}
    assert kinds == set(SOURCES)
    assert sum(k == 'table2' for k, *_ in _doc_lines()) == 12   # 2 scenarios x 2 cases x 3


@pytest.mark.parametrize('line', _doc_lines(), ids=lambda g: ' '.join(g[:4]))
def test_each_docs_verdict_line_is_the_json_sentence(line):
    kind, scenario, case, link, sentence = line
    data = json.loads(SOURCES[kind].read_text())
    verdicts = data['verdicts'][scenario][case][int(link) - 1]
    assert sentence == ranking_text(verdicts)
    per_seed = ({m: e['per_seed'] for m, e in data['modes'].items()} if 'modes' in data else
                {n: e['tuned']['per_seed'] for n, e in data['tables'].items()})
    for v in verdicts:
        # the values are the per-seed errors of that link, in the seed order of the study
        for key, name in (('values_a', v['a']), ('values_b', v['b'])):
            assert v[key] == [r[scenario][case][int(link) - 1] for r in per_seed[name]]
        again = paired_verdict(v['a'], v['b'], v['values_a'], v['values_b'], v['test'],
                               v['alpha'])
        assert again == v


NAMES = {'fuzzy game': 'fuzzy', 'MAX game': 'max', 'MAX': 'max', 'DE': 'de'}
ROW = re.compile(r'^\| (pd|flc|lyapunov) \| (fuzzy game|MAX game|MAX) vs (DE|fuzzy game) \|'
                 r'.*\| \**([a-zA-Z ]+?)\** \|$')


def test_tuning_md_paired_table_matches_the_study_json():
    data = json.loads((DOCS / 'tuning_study.json').read_text())
    rows = [m.groups() for m in map(ROW.match, (DOCS / 'tuning.md').read_text().splitlines())
            if m]
    assert len(rows) == 9
    for mode, var, ref, verdict in rows:
        runs = data['runs'][mode]
        v, r = NAMES[var], NAMES.get(ref, 'fuzzy')
        ref_cost = {e['seed']: e['cost'] for e in runs[r]}
        pairs = [(e['cost'], ref_cost[e['seed']]) for e in runs[v]]
        got = paired_test(*zip(*pairs), names=(var, ref))['verdict']
        assert verdict.strip() == got.replace('variant', var), (mode, var, ref)


# The held-out sentences of docs/paper_reading.md (open boxes, 64 x 30, eight seeds,
# Wilcoxon): (case, link, lower, higher, p as quoted)
HELDOUT_CLAIMS = [
    ('step 0.1 rad', 1, 'lyapunov', 'pd', '0.0078'),
    ('step 0.5 rad', 1, 'lyapunov', 'pd', '0.0078'),
    ('step 1 rad, plant +30 %', 2, 'pd', 'lyapunov', '0.0078'),
    ('step 1 rad, MuJoCo plant, 2.5 kg payload', 1, 'pd', 'lyapunov', '0.0078'),
    ('step 1 rad, MuJoCo plant, 2.5 kg payload', 3, 'flc', 'pd', '0.0078'),
    ('step 1 rad, plant -30 %', 3, 'pd', 'flc', '0.0078'),
    ('step 1 rad, plant -30 %', 3, 'pd', 'lyapunov', '0.016'),
]


def _shipped_urdf_sha256():
    return hashlib.sha256((DOCS.parent / 'urdf' / 'puma560.urdf').read_bytes()).hexdigest()


def _verdict(data, case, link, x, y):
    (v,) = [v for v in data['verdicts'][case][link - 1] if {v['a'], v['b']} == {x, y}]
    return v


def test_heldout_sentences_match_the_json():
    data = json.loads((DOCS / 'paper_study_open_64x30' / 'heldout' / 'heldout.json')
                      .read_text())
    assert data['settings']['test'] == 'wilcoxon' and len(data['settings']['seeds']) == 8
    assert {e['urdf_sha256'] for e in data['settings']['engines'].values()} \
        == {_shipped_urdf_sha256()}
    text = (DOCS / 'paper_reading.md').read_text()
    text = text[text.index('## Issue 22'):]
    for case, link, low, high, p in HELDOUT_CLAIMS:
        assert p in text
        v = _verdict(data, case, link, low, high)
        assert v['verdict'] == ('<' if v['a'] == low else '>'), (case, link)
        assert f"{v['p_value']:.2g}" == f'{float(p):.2g}', (case, link)
    # "Of 144 pairs ... 21 are not ties"; the sinusoid and the frictionless MuJoCo plant:
    # "no difference on any link"
    every = [v for links in data['verdicts'].values() for pairs in links for v in pairs]
    assert len(every) == 144 and sum(v['verdict'] != '~' for v in every) == 21
    assert 'Of 144 pairs' in text and '21 are\n  not ties' in text
    for case in ('sinusoid 0.5 rad 0.5 Hz', 'step 1 rad, MuJoCo plant'):
        assert all(v['verdict'] == '~' for pairs in data['verdicts'][case] for v in pairs)
    # "No case makes Lyapunov FLCTC lowest on every link"
    for case, links in data['verdicts'].items():
        lowest = [all(v['verdict'] == ('<' if v['a'] == 'lyapunov' else '>')
                      for v in pairs if 'lyapunov' in (v['a'], v['b'])) for pairs in links]
        assert not all(lowest), case
    # the boxed-in run "had found FLCTC below PD-CTC on all three links of the sinusoid"
    boxed = json.loads((DOCS / 'paper_study' / 'heldout' / 'heldout.json').read_text())
    for link in (1, 2, 3):
        v = _verdict(boxed, 'sinusoid 0.5 rad 0.5 Hz', link, 'flc', 'pd')
        assert v['verdict'] == ('<' if v['a'] == 'flc' else '>'), link


def _not_ties(data):
    """Return the verdicts of a held-out result that are not ties, as (case, link, low, high)."""
    return {row[:4] for row in not_ties(data['verdicts'])}


def test_heldout_verdicts_at_64x480_against_the_earlier_budgets():
    # docs/tuning.md: with the 64 x 480 gains "13 held-out pairs are not ties, none of them
    # among the 18 of 64 x 120 and 3 among the 21 of 64 x 30, and every stability run
    # converges"
    late, mid, early = (json.loads((DOCS / f'paper_study_open_{b}' / 'heldout' / 'heldout.json')
                                   .read_text()) for b in ('64x480', '64x120', '64x30'))
    assert late['settings']['table2_settings']['generations'] == 480
    late, mid, early = (_not_ties(data) for data in (late, mid, early))
    assert (len(late), len(mid), len(early)) == (13, 18, 21)
    assert len(late & mid) == 0 and len(late & early) == 3
    stability = json.loads((DOCS / 'paper_study_open_64x480' / 'stability' / 'stability.json')
                           .read_text())
    assert stability['settings']['gains_file'] == \
        'docs/paper_study_open_64x480/table2_gains.yaml'
    runs = [r for mode in stability['modes'].values() for joint in mode.values()
            for r in joint['runs']]
    assert runs and all(r['converged'] for r in runs)
    assert '13 held-out pairs are not ties, none of them among the' in ' '.join(
        (DOCS / 'tuning.md').read_text().split())


def test_heldout_verdicts_at_two_budgets_share_none():
    # docs/paper_reading.md "The held-out verdicts move with the tuning budget"
    at30, at120 = (json.loads((DOCS / f'paper_study_open_{b}' / 'heldout' / 'heldout.json')
                              .read_text()) for b in ('64x30', '64x120'))
    assert at120['settings']['table2_settings']['generations'] == 120
    assert {e['urdf_sha256'] for e in at120['settings']['engines'].values()} \
        == {_shipped_urdf_sha256()}
    low30, low120 = _not_ties(at30), _not_ties(at120)
    assert (len(low30), len(low120)) == (21, 18) and not low30 & low120
    for size in ('0.1', '0.5'):
        assert (f'step {size} rad', 1, 'lyapunov', 'pd') in low30
        assert _verdict(at120, f'step {size} rad', 1, 'lyapunov', 'pd')['verdict'] == '~'
    for link, p in ((1, '0.0078'), (3, '0.016')):
        assert ('step 1 rad, plant +30 %', link, 'pd', 'flc') in low120
        v = _verdict(at120, 'step 1 rad, plant +30 %', link, 'pd', 'flc')
        assert f"{v['p_value']:.2g}" == p
    stability = json.loads((DOCS / 'paper_study_open_64x120' / 'stability' / 'stability.json')
                           .read_text())
    assert stability['settings']['gains_file'] == \
        'docs/paper_study_open_64x120/table2_gains.yaml'
    assert all(run['converged'] for joints in stability['modes'].values()
               for joint in joints.values() for run in joint['runs'])


def test_open_box_sentences_match_the_json():
    # docs/tuning.md "Open boxes": no gain of the last round at a bound; the only verdicts
    # that are not ties are pd < lyapunov on step link 1, nominal and uncertain
    _, found = _open_study('paper_study_open')
    assert found == {('step', 'nominal', 1, 'pd', '<', 'lyapunov'),
                     ('step', 'uncertain', 1, 'pd', '<', 'lyapunov')}


def _open_study(name):
    """
    Return (data, verdicts that are not ties) of docs/<name>/table2.json.

    Checked on the way: no gain of the last round at a bound, 72 verdicts in all.
    """
    data = json.loads((DOCS / name / 'table2.json').read_text())
    for mode, entry in data['modes'].items():
        assert not entry['boxes'][-1]['any_at_bound'], mode
        assert not any(f for g in entry['gains'].values() for fl in g['at_bound'].values()
                       for f in fl), mode
    found = {(sc, case, j + 1, v['a'], v['verdict'], v['b'])
             for sc, cases in data['verdicts'].items() for case, links in cases.items()
             for j, pairs in enumerate(links) for v in pairs if v['verdict'] != '~'}
    assert sum(len(p) for c in data['verdicts'].values() for links in c.values()
               for p in links) == 72
    return data, found


def test_open_box_36x20_sentences_match_the_json():
    # docs/tuning.md "Open boxes at 36 x 20": lyapunov alone still at a bound (seed 1's
    # link-3 Kp at its lower bound), and the 18 verdicts that are not ties
    data = json.loads((DOCS / 'paper_study_open_36x20' / 'table2.json').read_text())
    at_bound = {m for m, e in data['modes'].items() if e['boxes'][-1]['any_at_bound']}
    assert at_bound == {'lyapunov'}
    assert data['modes']['lyapunov']['gains']['1']['at_bound']['kp'] == [None, None, 'low']
    step = {(2, 'pd', 'lyapunov'), (2, 'flc', 'lyapunov'), (2, 'fgs', 'lyapunov'),
            (3, 'pd', 'lyapunov')}
    ramp = {(3, 'flc', 'pd'), (3, 'lyapunov', 'pd'), (1, 'lyapunov', 'fgs'),
            (3, 'lyapunov', 'fgs'), (2, 'flc', 'fgs')}
    expected = {(sc, case, j, low, high) for case in ('nominal', 'uncertain')
                for sc, pairs in (('step', step), ('ramp', ramp)) for j, low, high in pairs}
    found = {(sc, case, j + 1) + ((v['a'], v['b']) if v['verdict'] == '<' else (v['b'], v['a']))
             for sc, cases in data['verdicts'].items() for case, links in cases.items()
             for j, pairs in enumerate(links) for v in pairs if v['verdict'] != '~'}
    assert found == expected
    assert sum(len(p) for c in data['verdicts'].values() for links in c.values()
               for p in links) == 72
    # "Lyapunov FLCTC is never first on the step"
    assert not any(low == 'lyapunov' for sc, _, _, low, _ in found if sc == 'step')


def test_open_box_64x30_sentences_match_the_json():
    # docs/tuning.md "Open boxes at Table 2's budget": every box open, one verdict not a tie
    data, found = _open_study('paper_study_open_64x30')
    assert data['settings']['population'] == 64 and data['settings']['generations'] == 30
    assert found == {('step', 'uncertain', 2, 'lyapunov', '>', 'fgs')}


def test_robustness_ranking_sentences_match_the_json():
    # docs/paper_reading.md, robustness with the open-box gains: "Under friction Lyapunov
    # FLCTC is first on ramps (0.0290 against flc 0.0305 and pd 0.0336); without it pd is
    # first on the ramp (0.00273 against lyapunov 0.00278 and flc 0.00290)"
    data = json.loads((DOCS / 'paper_study_open_64x30' / 'robustness.json').read_text())
    assert data['settings']['gains_file'] == 'docs/paper_study_open_64x30/table2_gains.yaml'
    text = (DOCS / 'paper_reading.md').read_text()
    for condition, quoted in (('friction', ('0.0290', '0.0305', '0.0336')),
                              ('none', ('0.00273', '0.00278', '0.00290'))):
        sums = {r['mode']: sum(r['iae_mean']) for r in data['rows']
                if r['scenario'] == 'ramp' and r['condition'] == condition}
        order = sorted(sums, key=sums.get)
        assert order == (['lyapunov', 'flc', 'pd'] if condition == 'friction'
                         else ['pd', 'lyapunov', 'flc']), (condition, sums)
        for mode, q in zip(order, quoted):
            assert f'{sums[mode]:.3g}' == f'{float(q):.3g}' and q in text, (condition, mode)


def test_effort_ramp_sentence_matches_the_json():
    # "at pd's effort both fuzzy laws have a lower error than pd with the open-box gains
    # (IAE sum 0.00249 Lyapunov FLCTC, 0.00252 FLCTC, 0.00273 pd: 8.7 % and 7.6 % below pd)"
    data = json.loads((DOCS / 'paper_study_open_64x30' / 'effort_tuned.json').read_text())
    modes = data['scenarios']['ramp']['modes']
    target = modes['pd']['effort']
    sums = {}
    for mode, quoted in (('lyapunov', '0.00249'), ('flc', '0.00252'), ('pd', '0.00273')):
        assert abs(modes[mode]['effort'] - target) < 0.01 * target, mode   # equal effort
        sums[mode] = sum(modes[mode]['metrics']['iae'])
        assert f'{sums[mode]:.3g}' == quoted, mode
    gain = [f'{100 * (1 - sums[m] / sums["pd"]):.1f} %' for m in ('lyapunov', 'flc')]
    assert gain == ['8.7 %', '7.6 %'], gain
    assert ('IAE sum 0.00249 Lyapunov FLCTC, 0.00252 FLCTC, 0.00273 pd: 8.7 % and 7.6 % below '
            'pd') in ' '.join((DOCS / 'paper_reading.md').read_text().split())


@pytest.mark.parametrize('folder, label, n_rows', [
    ('mismatch', None, 12),
    (Path('paper_study_open_64x30') / 'mismatch', 'tuned (open boxes)', 6)])
def test_mismatch_tables_are_the_json(folder, label, n_rows):
    # docs/paper_reading.md: the mismatch study, default and tuned gains and with the
    # open-box gains, IAE summed over links; every result made with the shipped URDF
    data = json.loads((DOCS / folder / 'mismatch.json').read_text())
    assert {e['engine']['urdf_sha256'] for e in data['settings']['per_condition'].values()} \
        == {_shipped_urdf_sha256()}
    conds = list(data['settings']['conditions'])
    pattern = re.compile(r'\| (step|ramp) \| (default|tuned) \| ' if label is None
                         else r'\| (step|ramp) \| ' + re.escape(label) + r' \| ')
    rows = [line.strip('|').split('|') for line in
            (DOCS / 'paper_reading.md').read_text().splitlines() if pattern.match(line)]
    assert len(rows) == n_rows
    for scenario, gains, mode, *cells in (map(str.strip, r) for r in rows):
        gains = gains if label is None else 'tuned'
        for cond, cell in zip(conds, cells, strict=True):
            (r,) = [r for r in data['rows'] if (r['scenario'], r['condition'], r['gains'],
                                                r['mode']) == (scenario, cond, gains, mode)]
            assert f"{sum(r['iae']):.3g}" == cell, (scenario, mode, cond)


def test_budget_sentences_match_the_json():
    # docs/tuning.md "Up to sixteen times the budget": every box open from 64 x 60 to
    # 64 x 480; the paper's three modes tie everywhere at 64 x 30 and 64 x 60, 64 x 120
    # changes 6 verdicts, 64 x 240 8 and 64 x 480 4, so nothing settled; the costs, which
    # stop falling from 64 x 240 to 64 x 480; with fgs, 5 verdicts change to 64 x 60, all
    # fgs's, and 12 to 64 x 120, 6 of them fgs's
    data, found = _open_study('paper_study_open_64x60')
    assert data['settings']['generations'] == 60
    assert found == {('step', 'nominal', 1, 'pd', '>', 'fgs'),
                     ('step', 'uncertain', 1, 'pd', '>', 'fgs'),
                     ('ramp', 'nominal', 3, 'flc', '<', 'fgs'),
                     ('ramp', 'uncertain', 3, 'flc', '<', 'fgs')}
    paper = json.loads((DOCS / 'paper_study_budget' / 'budget.json').read_text())
    assert paper['settings']['modes'] == ['pd', 'flc', 'lyapunov']
    assert [b['population'] * b['generations'] for b in paper['budgets']][-2:] == [15360,
                                                                                   30720]
    assert all(all(b['open'].values()) for b in paper['budgets'][2:])
    assert [len(b['not_ties']) for b in paper['budgets']] == [2, 10, 0, 0, 6, 4, 4]
    assert [c['n_changed'] for c in paper['changes']] == [12, 10, 0, 6, 8, 4]
    assert paper['settled_at'] is None
    # rows: scenario, case, link, a, b (in name order), verdict of a against b
    assert {tuple(r) for r in paper['budgets'][6]['not_ties']} == {
        ('step', 'nominal', 1, 'flc', 'pd', '<'),
        ('step', 'uncertain', 1, 'flc', 'lyapunov', '<'),
        ('step', 'uncertain', 2, 'flc', 'pd', '>'),
        ('step', 'uncertain', 2, 'lyapunov', 'pd', '>')}
    assert {tuple(r) for r in paper['budgets'][5]['not_ties']} == {
        ('step', 'nominal', 3, 'flc', 'pd', '<'), ('step', 'uncertain', 1, 'flc', 'pd', '>'),
        ('step', 'uncertain', 2, 'flc', 'pd', '>'),
        ('step', 'uncertain', 2, 'lyapunov', 'pd', '>')}
    assert {tuple(r) for r in paper['budgets'][4]['not_ties']} == {
        ('ramp', case, 1, fuzzy, 'pd', '>') for case in ('nominal', 'uncertain')
        for fuzzy in ('flc', 'lyapunov')} | {
        ('step', 'nominal', 1, 'lyapunov', 'pd', '>'), ('step', 'nominal', 3, 'flc', 'pd', '<')}
    # "at no budget is Lyapunov FLCTC below both others on any link"
    for b in paper['budgets']:
        beaten = {}
        for scenario, case, link, a, other, verdict in b['not_ties']:
            low, high = (a, other) if verdict == '<' else (other, a)
            beaten.setdefault((scenario, case, link, low), set()).add(high)
        assert not any(k[3] == 'lyapunov' and len(v) == 2 for k, v in beaten.items())
    tuning_md = ' '.join((DOCS / 'tuning.md').read_text().split())
    sixty = paper['changes'][2]['cost_verdicts']
    assert all(v['verdict'] == '<' and v['p_value'] < 0.008 for v in sixty.values())
    for mode, before, after in (('pd', '0.1279', '0.1246'), ('flc', '0.1264', '0.1237'),
                                ('lyapunov', '0.1282', '0.1247')):
        costs = [b['cost'][mode] for b in paper['budgets'][2:4]]
        assert [f'{sum(c) / len(c):.4f}' for c in costs] == [before, after], mode
        assert f'{before} -> {after} ({mode})' in tuning_md, mode
    at_120 = {m: v['verdict'] for m, v in paper['changes'][3]['cost_verdicts'].items()}
    assert at_120 == {'pd': '~', 'flc': '<', 'lyapunov': '<'}
    at_240 = paper['changes'][4]['cost_verdicts']
    assert {m: (v['verdict'], f"{v['p_value']:.2g}") for m, v in at_240.items()} == {
        'pd': ('<', '0.039'), 'flc': ('<', '0.0078'), 'lyapunov': ('<', '0.039')}
    means = [f"{sum(paper['budgets'][5]['cost'][m]) / 8:.4f}" for m in ('pd', 'flc', 'lyapunov')]
    assert means == ['0.1223', '0.1219', '0.1221']
    assert '0.1223, 0.1219 and 0.1221 at 64 x 240' in tuning_md
    # "From 64 x 240 to 64 x 480 it no longer falls: 0.1220, 0.1218 and 0.1217, with no
    # seed-paired difference (p = 0.55, 0.74 and 0.64)"
    means = [f"{sum(paper['budgets'][6]['cost'][m]) / 8:.4f}" for m in ('pd', 'flc', 'lyapunov')]
    assert means == ['0.1220', '0.1218', '0.1217']
    assert 'it no longer falls: 0.1220, 0.1218 and 0.1217' in tuning_md
    at_480 = paper['changes'][5]['cost_verdicts']
    assert {m: (v['verdict'], f"{v['p_value']:.2g}") for m, v in at_480.items()} == {
        'pd': ('~', '0.55'), 'flc': ('~', '0.74'), 'lyapunov': ('~', '0.64')}
    assert '(p = 0.55, 0.74 and 0.64)' in tuning_md
    # the two verdicts 64 x 240 and 64 x 480 share
    shared = ({tuple(r) for r in paper['budgets'][5]['not_ties']}
              & {tuple(r) for r in paper['budgets'][6]['not_ties']})
    assert shared == {('step', 'uncertain', 2, m, 'pd', '>') for m in ('flc', 'lyapunov')}
    every = json.loads((DOCS / 'paper_study_budget' / 'all_modes' / 'budget.json').read_text())
    to_60, to_120 = every['changes'][2]['changed'], every['changes'][3]['changed']
    assert len(to_60) == 5 and all('fgs' in row[3:5] for row in to_60)
    assert len(to_120) == 12 and sum('fgs' in row[3:5] for row in to_120) == 6
    assert every['settled_at'] is None
    assert all(all(b['open'].values()) for b in every['budgets'][2:])
    assert every['changes'][2]['cost_verdicts']['fgs']['verdict'] == '~'
    # docs/paper_reading.md: "the 64 x 480 result's own `family_wise` section says the same"
    fw = json.loads((DOCS / 'paper_study_open_64x480' / 'table2.json').read_text())['family_wise']
    assert fw['family_size'] == 72 and fw['not_ties'] == 4 and fw['remaining'] == []
    fgs_120 = every['changes'][3]['cost_verdicts']['fgs']
    assert fgs_120['verdict'] == '<' and f"p = {fgs_120['p_value']:.2g})" in tuning_md
    assert [sum('fgs' in row[3:5] for row in b['not_ties'])
            for b in every['budgets'][3:]] == [4, 2, 13, 0]
    assert [f"{sum(b['cost']['fgs']) / 8:.4f}" for b in every['budgets'][2:]] == [
        '0.1286', '0.1258', '0.1235', '0.1229', '0.1220']
    # "At 64 x 480 its search moved on again (cost 0.1229 -> 0.1220, p = 0.016, while the
    # other three no longer improved) ... 17 verdicts change ..., 13 of them fgs's, and the
    # 4 that are not ties at 64 x 480 are the three modes' above"
    to_480 = every['changes'][5]
    assert {m: v['verdict'] for m, v in to_480['cost_verdicts'].items()} == {
        'pd': '~', 'flc': '~', 'lyapunov': '~', 'fgs': '<'}
    assert f"{to_480['cost_verdicts']['fgs']['p_value']:.2g}" == '0.016'
    assert 'cost 0.1229 -> 0.1220, p = 0.016' in tuning_md
    assert to_480['n_changed'] == 17 and sum('fgs' in r[3:5] for r in to_480['changed']) == 13
    assert ({tuple(r) for r in every['budgets'][6]['not_ties']}
            == {tuple(r) for r in paper['budgets'][6]['not_ties']})
    to_240 = every['changes'][4]
    assert to_240['n_changed'] == 21 and sum('fgs' in r[3:5] for r in to_240['changed']) == 13
    assert f"{to_240['cost_verdicts']['fgs']['p_value']:.2f}" == '0.20'
    assert to_240['cost_verdicts']['fgs']['verdict'] == '~'
    # "10 of the 13 say one thing, fgs above the others on the ramp (links 2 and 3)"
    ramp = [r for r in every['budgets'][5]['not_ties'] if 'fgs' in r[3:5] and r[0] == 'ramp']
    assert len(ramp) == 10 and all(r[2] in (2, 3) and r[3] == 'fgs' and r[5] == '>'
                                   for r in ramp)
    assert every['settled_at'] is None


def test_family_wise_sentences_match_the_json():
    """docs/paper_reading.md "Judged as one family per study", from docs/familywise/."""
    from puma_fuzzy_ctc.evaluation.paired import family_wise
    out = json.loads((DOCS / 'familywise' / 'familywise.json').read_text())['results']
    for name, fw in out.items():     # the summary is the one the study files give now
        assert fw == family_wise(json.loads((DOCS.parent / name).read_text())['verdicts'])
    open_box = {n: fw for n, fw in out.items() if 'paper_study_open' in n}
    assert len(open_box) == 8 and all(fw['remaining'] == [] for fw in open_box.values())
    assert {fw['family_size'] for n, fw in open_box.items() if 'heldout' in n} == {144}
    assert {fw['family_size'] for n, fw in open_box.items() if 'heldout' not in n} == {72}
    assert {fw['fewest_seeds'] for fw in open_box.values()} == {12, 13}
    assert out['docs/paper_study_open/table2.json']['smallest_possible_p'] == 2 / 2 ** 6
    boxed = {n.split('/')[-1]: fw['remaining'] for n, fw in out.items()
             if 'paper_study/' in n}
    assert boxed['table2_paired_t.json'] == []
    (held,) = boxed['heldout.json']
    assert (held['where'], held['a'], held['verdict'], held['b']) == (
        'sinusoid 0.5 rad 0.5 Hz / link 3', 'pd', '>', 'flc')
    (table,) = boxed['lyapunov_tables_paired_t.json']
    assert (table['where'], table['a'], table['verdict'], table['b']) == (
        'step / uncertain / link 2', 'closest_standard', '<', 'paper_example')
    text = ' '.join((DOCS / 'paper_reading.md').read_text().split())
    assert (f"sinusoid, p = {held['p_value']:.1g})" in text
            and f"link 2, p = {table['p_value']:.2g})" in text)

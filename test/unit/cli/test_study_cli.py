"""``puma-fuzzy-ctc study``: its Markdown tables, its gains file and its options."""

import json
from pathlib import Path

import pytest
import yaml

from puma_fuzzy_ctc.cli.main import main as cli_main
from puma_fuzzy_ctc.cli.study import (_write_best_gains, effort_markdown, robustness_markdown,
                                      table2_markdown, tables_markdown)
from puma_fuzzy_ctc.control import load_gains

S = {'mean': [1.0, 2.0, 3.0], 'std': [0.1, 0.2, 0.3]}
SUMMARY = {'step': {'nominal': S, 'uncertain': S}}
GAINS = {0: {'kp': [1.0] * 3, 'kd': [2.0] * 3, 'ku': [3.0] * 3, 'cost': 2.0},
         1: {'kp': [4.0] * 3, 'kd': [5.0] * 3, 'ku': [6.0] * 3, 'cost': 1.0}}


def test_table2_markdown_and_best_gains(tmp_path):
    res = {'settings': {'scenarios': ['step']},
           'modes': {'pd': {'summary': SUMMARY, 'gains': GAINS},
                     'flc': {'summary': SUMMARY, 'gains': GAINS}},
           'ranking': {'step': {'nominal': ['pd ~ flc'] * 3, 'uncertain': ['flc < pd'] * 3}}}
    lines = table2_markdown(res).splitlines()
    assert lines[2] == '| step | nominal | pd | 1 ± 0.1 | 2 ± 0.2 | 3 ± 0.3 |'
    assert lines[4] == '| step | nominal | ranking | pd ~ flc | pd ~ flc | pd ~ flc |'
    path = tmp_path / 'g.yaml'
    _write_best_gains(path, res)
    assert load_gains(path, 'flc').kp == (4.0, 4.0, 4.0)     # the lowest-cost seed
    assert yaml.safe_load(path.read_text())['seeds'] == {'pd': 1, 'flc': 1}


def test_tables_markdown():
    entry = {'default': {'step': {'nominal': [1.0, 1.0, 1.0], 'uncertain': [2.0] * 3}},
             'tuned': {'summary': SUMMARY}}
    res = {'settings': {'scenarios': ['step']}, 'tables': {'least_action': entry}}
    lines = tables_markdown(res).splitlines()
    assert lines[2] == ('| step | nominal | least_action | 1 | 1 | 1 | 1 ± 0.1 | 2 ± 0.2 | '
                        '3 ± 0.3 |')


def test_robustness_and_effort_markdown():
    rows = [{'scenario': 'step', 'condition': 'noise', 'mode': 'pd', 'iae_mean': [1, 2, 3],
             'iae_std': [0.1, 0.1, 0.1], 'runs': 3, 'diverged': 0}]
    assert robustness_markdown({'rows': rows}).splitlines()[2] == \
        '| step | noise | pd | 1 ± 0.1 | 2 ± 0.1 | 3 ± 0.1 | 6 |'
    eff = {'scenarios': {'step': {'modes': {
        'pd': {'own': 40.0, 'c': 1.0, 'effort': 40.0, 'metrics': {'iae': [1.0, 1.0, 1.0]}},
        'lyapunov': {'own': 30.0, 'c': None, 'reachable': [20.0, 35.0]}}}}}
    lines = effort_markdown(eff).splitlines()
    assert lines[2] == '| step | pd | 40 | 1 | 40 | 1 | 1 | 1 | 3 |'
    assert 'unreachable (20..35)' in lines[3]


def test_missing_gains_file_is_one_line(tmp_path, capsys):
    code = cli_main(['study', 'robustness', '--gains', str(tmp_path / 'nope.yaml'),
                     '--out', str(tmp_path)])
    assert code == 2
    assert 'does not exist' in capsys.readouterr().err


def _no_study(*args, **kwargs):
    raise AssertionError('the study ran')


def test_unknown_mode_fails_before_tuning(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr('puma_fuzzy_ctc.tuning.studies.table2_study', _no_study)
    with pytest.raises(SystemExit) as exc:
        cli_main(['study', 'table2', '--modes', 'pd', 'foo', '--out', str(tmp_path)])
    assert exc.value.code == 2
    assert "invalid choice: 'foo'" in capsys.readouterr().err


def test_unwritable_out_fails_before_tuning(monkeypatch, capsys):
    monkeypatch.setattr('puma_fuzzy_ctc.tuning.studies.table2_study', _no_study)
    code = cli_main(['study', 'table2', '--modes', 'pd', '--out', '/proc/self'])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'is not writable' in err[0] and '--out' in err[0]


def test_boxes_from_reaches_the_study_and_a_bad_file_fails_first(monkeypatch, capsys,
                                                                 tmp_path):
    seen = {}

    def study(settings, **kwargs):
        seen['boxes'] = settings.start_boxes
        raise SystemExit(0)

    monkeypatch.setattr('puma_fuzzy_ctc.tuning.studies.table2_study', study)
    earlier = tmp_path / 'table2.json'
    earlier.write_text('{"modes": {"pd": {"bounds": {"kp": [10, 4000], "kd": [2, 800]}}}}')
    with pytest.raises(SystemExit):
        cli_main(['study', 'table2', '--modes', 'pd', '--boxes-from', str(earlier),
                  '--out', str(tmp_path / 'out')])
    assert seen['boxes'] == {'pd': {'kp': [10.0, 4000.0], 'kd': [2.0, 800.0]}}
    monkeypatch.setattr('puma_fuzzy_ctc.tuning.studies.table2_study', _no_study)
    code = cli_main(['study', 'table2', '--modes', 'pd', '--boxes-from',
                     str(tmp_path / 'nope.json'), '--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and 'nope.json' in err[0]


def test_a_rejudged_result_keeps_where_it_was_tuned(tmp_path):
    source = Path(__file__).resolve().parents[3] / 'docs' / 'paper_study_open' / 'table2.json'
    earlier = json.loads(source.read_text())
    earlier['settings']['cluster'] = {'where': 'local dask cluster', 'workers': 2}
    path = tmp_path / 'earlier.json'
    path.write_text(json.dumps(earlier))
    assert cli_main(['study', 'table2', '--from-json', str(path), '--test', 'paired_t',
                     '--out', str(tmp_path / 'out')]) == 0
    again = json.loads((tmp_path / 'out' / 'table2.json').read_text())['settings']
    assert again['cluster'] == {'where': 'local dask cluster', 'workers': 2}
    assert again['rejudged_from'] == str(path)
    del earlier['settings']['cluster']
    path.write_text(json.dumps(earlier))
    assert cli_main(['study', 'table2', '--from-json', str(path), '--out',
                     str(tmp_path / 'out')]) == 0
    again = json.loads((tmp_path / 'out' / 'table2.json').read_text())['settings']
    assert again['cluster'] == {'where': f'not recorded in {path}'}


def test_familywise_reads_study_results_and_a_study_writes_its_own(tmp_path, capsys):
    docs = Path(__file__).resolve().parents[3] / 'docs'
    held = docs / 'paper_study' / 'heldout' / 'heldout.json'     # paired t, five seeds
    table2 = docs / 'paper_study_open_64x240' / 'table2.json'      # Wilcoxon, eight seeds
    assert cli_main(['study', 'familywise', '--results', str(held), str(table2), '--out',
                     str(tmp_path)]) == 0
    out = json.loads((tmp_path / 'familywise.json').read_text())
    fw = out['results'][str(table2)]
    verdicts = json.loads(table2.read_text())['verdicts']
    n_pairs = sum(len(pairs) for cases in verdicts.values() for links in cases.values()
                  for pairs in links)
    assert fw['family_size'] == n_pairs and fw['remaining'] == []
    assert fw['smallest_possible_p'] == 2 / 2 ** 8 > 0.05 / n_pairs
    assert 'none' in (tmp_path / 'familywise.md').read_text()
    # a study with verdicts writes its own section (here a re-judged table2)
    assert cli_main(['study', 'table2', '--from-json', str(table2), '--out',
                     str(tmp_path / 'again')]) == 0
    again = json.loads((tmp_path / 'again' / 'table2.json').read_text())
    assert again['family_wise'] == {**fw, 'remaining': []}
    assert 'Family-wise (Holm over all' in (tmp_path / 'again' / 'table2.md').read_text()
    capsys.readouterr()
    empty = tmp_path / 'empty.json'
    empty.write_text(json.dumps({'verdicts': {'step': [[], [], []]}}))
    for bad in ([], ['--results', str(docs / 'mismatch' / 'mismatch.json')],
                ['--results', str(empty)]):
        code = cli_main(['study', 'familywise', *bad, '--out', str(tmp_path)])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and ('--results' in err[0] or 'no verdicts'
                                                in err[0] or 'no paired verdict'
                                                in err[0]), err


def test_resume_tunes_only_the_unfinished_modes(monkeypatch, capsys, tmp_path):
    """
    A stopped table2 run resumed with --resume equals one run straight through.

    The stopped run is a pd-only run into the same --out (its partial file holds pd); the
    resumed run of pd and flc must tune flc alone and give the straight run's numbers and
    verdicts to the bit. Other settings than the partial's are one line, before tuning.
    """
    from puma_fuzzy_ctc.tuning import studies
    tiny = ['--seeds', '0', '1', '--population', '9', '--generations', '1', '--draws', '1']
    assert cli_main(['study', 'table2', '--modes', 'pd', 'flc', *tiny,
                     '--out', str(tmp_path / 'straight')]) == 0
    assert cli_main(['study', 'table2', '--modes', 'pd', *tiny,
                     '--out', str(tmp_path / 'stopped')]) == 0
    tuned, entry = [], studies._tuned_entry

    def counted(mode, *args, **kwargs):
        tuned.append(mode)
        return entry(mode, *args, **kwargs)
    monkeypatch.setattr(studies, '_tuned_entry', counted)
    assert cli_main(['study', 'table2', '--modes', 'pd', 'flc', *tiny, '--resume',
                     '--out', str(tmp_path / 'stopped')]) == 0
    assert tuned == ['flc']
    straight, resumed = (json.loads((tmp_path / d / 'table2.json').read_text())
                         for d in ('straight', 'stopped'))
    assert resumed['modes'] == straight['modes']
    assert resumed['verdicts'] == straight['verdicts']
    assert resumed['settings']['resumed_from']['modes'] == ['pd']
    capsys.readouterr()
    monkeypatch.setattr('puma_fuzzy_ctc.tuning.studies.table2_study', _no_study)
    code = cli_main(['study', 'table2', '--modes', 'pd', 'flc', *tiny[:-1], '2', '--resume',
                     '--out', str(tmp_path / 'stopped')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and 'other settings (draws' in err[0], err
    code = cli_main(['study', 'table2', '--resume', *tiny, '--out', str(tmp_path / 'new')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and 'no ' in err[0] and 'table2.partial.json' in err[0]
    (tmp_path / 'bad').mkdir()
    partial = json.loads((tmp_path / 'stopped' / 'table2.partial.json').read_text())
    (tmp_path / 'bad' / 'table2.partial.json').write_text(json.dumps(
        {'settings': partial['settings'], 'modes': ['pd']}))     # modes not a mapping
    code = cli_main(['study', 'table2', '--resume', '--modes', 'pd', 'flc', *tiny,
                     '--out', str(tmp_path / 'bad')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and '(no modes)' in err[0], err
    code = cli_main(['study', 'table2', '--resume', '--from-json', 'a.json', '--out',
                     str(tmp_path / 'new')])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and '--from-json tunes nothing' in err[0], err


def test_seeds_from_reads_the_files_and_refuses_what_it_cannot_take(monkeypatch, capsys,
                                                                    tmp_path):
    """
    --seeds-from hands table2 the seeds of its files, or refuses them in one line.

    That taking them changes no number is test_studies' (reusable_seeds). Refused before
    anything is tuned: a file of another budget, an unreadable file, two files that
    disagree on a seed, and --from-json with it.
    """
    docs = Path(__file__).resolve().parents[3] / 'docs' / 'paper_study_open'
    first = docs / 'table2.json'      # 16 x 10, seeds 0..5
    budget = ['--population', '16', '--generations', '10', '--open-rounds', '2']
    seen = {}

    class Stop(Exception):
        pass

    def captured(settings, **kwargs):
        seen.update(kwargs['reuse'])
        raise Stop
    monkeypatch.setattr('puma_fuzzy_ctc.tuning.studies.table2_study', captured)
    with pytest.raises(Stop):
        cli_main(['study', 'table2', '--seeds', *map(str, range(8)), *budget,
                  '--seeds-from', str(first), '--out', str(tmp_path / 'x')])
    assert set(seen) == {'pd', 'flc', 'lyapunov', 'fgs'}
    assert all(sorted(seeds) == list(range(6)) for seeds in seen.values())
    data = json.loads(first.read_text())
    assert seen['flc'][3].gains.to_dict() == {k: data['modes']['flc']['gains']['3'][k]
                                              for k in ('kp', 'kd', 'ku')}
    data['modes']['pd']['gains']['1']['kp'][0] *= 1.5
    other = tmp_path / 'other.json'
    other.write_text(json.dumps(data))
    empty = tmp_path / 'empty.json'
    empty.write_text(json.dumps({'settings': {}}))
    capsys.readouterr()
    for options, words in (
            ([*budget, '--seeds-from', str(first), str(other)], 'pd seed 1 is in'),
            ([*budget, '--seeds-from', str(docs / 'table2.md')], 'cannot read'),
            ([*budget, '--seeds-from', str(empty)], 'not a `study table2` result'),
            ([*budget[:3], '20', '--seeds-from', str(first)],
             'other generations (generations 10)'),
            (['--from-json', str(first), '--seeds-from', str(first)], 'give one of them')):
        code = cli_main(['study', 'table2', *options, '--out', str(tmp_path / 'x')])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and words in err[0], (words, err)


def test_a_resumed_run_keeps_the_seeds_its_stopped_run_took(monkeypatch, tmp_path):
    """
    --resume with --seeds-from: the modes the stopped run finished keep its reused_seeds.

    The partial file is the 16 x 10 result with every mode finished, marked as if pd's
    seeds had come from files; the resumed run tunes nothing and must still say so.
    """
    source = Path(__file__).resolve().parents[3] / 'docs' / 'paper_study_open' / 'table2.json'
    data = json.loads(source.read_text())
    data['settings'].update(reused_seeds={'pd': [0, 1, 2, 3, 4, 5]}, start_boxes={})
    (tmp_path / 'table2.partial.json').write_text(json.dumps(data))
    monkeypatch.setattr('puma_fuzzy_ctc.tuning.studies._tuned_entry', _no_study)
    assert cli_main(['study', 'table2', '--seeds', *map(str, range(6)), '--population', '16',
                     '--generations', '10', '--open-rounds', '2', '--modes', 'pd', 'flc',
                     'lyapunov', 'fgs', '--resume', '--out', str(tmp_path)]) == 0
    out = json.loads((tmp_path / 'table2.json').read_text())['settings']
    assert out['reused_seeds'] == {'pd': [0, 1, 2, 3, 4, 5]}
    assert out['resumed_from']['modes'] == ['fgs', 'flc', 'lyapunov', 'pd']


@pytest.mark.parametrize('study, option', [
    ('robustness', ['--results', 'a.json']), ('heldout', ['--boxes-from', 'a.json']),
    ('effort', ['--resume']), ('table2', ['--gains', 'g.yaml']),
    ('mismatch', ['--from-json', 'a.json']), ('budget', ['--resume']),
    ('heldout', ['--seeds-from', 'a.json'])])
def test_an_option_the_study_does_not_read_is_one_line(monkeypatch, capsys, tmp_path,
                                                       study, option):
    """Silently ignored options mislead: each is refused before anything runs."""
    monkeypatch.setattr('puma_fuzzy_ctc.cli.study._study', _no_study)
    code = cli_main(['study', study, *option, '--out', str(tmp_path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert f'{option[0]} goes with' in err[0] and f'`study {study}` does not read it' in err[0]

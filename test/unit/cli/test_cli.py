"""The command line: help on every subcommand, compare outputs, one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from puma_fuzzy_ctc.cli.main import build_parser, main, output_directory
from puma_fuzzy_ctc.cli.commands import COMMANDS
from puma_fuzzy_ctc.control.fuzzy import SET_NAMES, lyapunov_table
from puma_fuzzy_ctc.errors import LaunchError, UserError


def _cli(*args, timeout=300):
    return subprocess.run([sys.executable, '-m', 'puma_fuzzy_ctc.cli', *args],
                          capture_output=True, text=True, timeout=timeout)


def _available():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == 'command')
    return sorted(sub.choices)


def test_core_subcommands_are_registered():
    names = _available()
    for required in ('compare', 'rules', 'bench'):
        assert required in names
    assert set(names) <= set(COMMANDS)


@pytest.mark.parametrize('name', _available())
def test_help_on_each_subcommand(name, capsys):
    with pytest.raises(SystemExit) as exc:
        main([name, '--help'])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert f'usage: puma-fuzzy-ctc {name}' in out


def test_rules_prints_the_generated_lyapunov_table(capsys):
    assert main(['rules', '--mode', 'lyapunov']) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith('| N')
             or ln.startswith('| Z') or ln.startswith('| P')]
    table = lyapunov_table()
    assert len(lines) == 7
    for i, line in enumerate(lines):
        cells = [c.strip() for c in line.strip('|').split('|')]
        assert cells[0] == SET_NAMES[i]
        assert cells[1:] == [SET_NAMES[k] for k in table[i]]


def test_compare_writes_table_json_and_figures(tmp_path):
    out = tmp_path / 'cmp'
    res = _cli('compare', '--duration', '0.5', '--out', str(out), '--monte-carlo', '3',
               '--json', str(tmp_path / 'r.json'))
    assert res.returncode == 0, res.stderr
    assert '| step | nominal | pd | 1 |' in res.stdout
    assert '| ramp | uncertain | lyapunov | 3 |' in res.stdout
    data = json.loads((tmp_path / 'r.json').read_text())
    settings = data['settings']
    # every setting needed to reproduce the run is in the output
    for key in ('scenarios', 'parameter_set', 'uncertain_plant', 'gains', 'integrator', 'dt',
                'substeps', 'torque_limits', 'monte_carlo', 'controller_model'):
        assert key in settings
    assert settings['uncertain_plant']['draw_seed'] == 1
    assert len(settings['uncertain_plant']['values']) == 34
    assert settings['scenarios']['step']['duration'] == 0.5
    # 2 scenarios x 2 plants x 3 modes
    assert len(data['metrics']) == 12
    assert len(data['monte_carlo']) == 6
    for png in ('step_nominal_tracking.png', 'ramp_uncertain_error.png'):
        assert (out / png).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_compare_uncertain_draw_is_reproducible_from_its_seed(tmp_path):
    from puma_fuzzy_ctc.model.params import PARAM_NAMES, load_parameter_set
    res = _cli('compare', '--duration', '0.2', '--out', str(tmp_path), '--no-plots',
               '--seed', '7', '--modes', 'pd', '--scenarios', 'step')
    assert res.returncode == 0, res.stderr
    data = json.loads((tmp_path / 'comparison.json').read_text())
    values = data['settings']['uncertain_plant']['values']
    expected = load_parameter_set().sample(7)
    np.testing.assert_array_equal([values[n] for n in PARAM_NAMES], expected)


@pytest.mark.parametrize('args, needle', [
    (['compare', '--modes', 'pid'], "unknown mode 'pid'"),
    (['compare', '--scenarios', 'sine'], "unknown scenario 'sine'"),
    (['compare', '--params', 'nope'], "unknown parameter set 'nope'"),
    (['compare', '--gains', '/nonexistent/gains.yaml'], 'does not exist'),
    (['bench', 'nosuchsuite'], "unknown benchmark suite 'nosuchsuite'"),
    (['run', '--thread-priority', '100'], '--thread-priority must be within 0..99'),
    (['run', '--params-file', '/nonexistent/p.yaml'], 'No such file or directory'),
])
def test_user_errors_are_one_line_without_traceback(args, needle, tmp_path):
    res = (_cli(*args, '--out', str(tmp_path)) if args[0] in ('compare', 'run')
           else _cli(*args))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert needle in lines[0]
    assert 'Traceback' not in res.stderr


@pytest.mark.parametrize('exc, code', [(UserError('bad --thing; use 1..3'), 2),
                                       (LaunchError('plant did not start'), 2)])
def test_user_facing_errors_become_one_line(monkeypatch, capsys, exc, code):
    def fail(args):
        raise exc
    monkeypatch.setattr('puma_fuzzy_ctc.cli.rules._run', fail)
    assert main(['rules', '--mode', 'flc']) == code
    err = capsys.readouterr().err.strip()
    assert err == f'puma-fuzzy-ctc rules: error: {exc}'


@pytest.mark.parametrize('exc', [ValueError('a numpy shape bug'), KeyError('oops'),
                                 TypeError('bad call')])
def test_other_exceptions_keep_their_traceback(monkeypatch, exc):
    """A plain ValueError is a defect of ours, not the user's mistake: it is not hidden."""
    def fail(args):
        raise exc
    monkeypatch.setattr('puma_fuzzy_ctc.cli.rules._run', fail)
    with pytest.raises(type(exc)):
        main(['rules', '--mode', 'flc'])


def test_unwritable_out_directory_is_one_line(tmp_path):
    # /proc/self takes no new file, even for root; a file is not a directory
    blocker = tmp_path / 'file'
    blocker.write_text('')
    for out in ('/proc/self', str(blocker), str(blocker / 'sub')):
        with pytest.raises(UserError, match='is not writable.*choose another --out'):
            output_directory(out)
    assert output_directory(tmp_path / 'new' / 'dir').is_dir()


@pytest.mark.parametrize('path, needle', [('/proc/self/bench.json', 'is not writable'),
                                          ('.', 'is a directory')])
def test_bench_json_path_is_checked_before_any_suite(monkeypatch, capsys, path, needle):
    ran = []
    monkeypatch.setattr('puma_fuzzy_ctc.cli.bench._load',
                        lambda name: ran.append(name) or pytest.fail('a suite ran'))
    assert main(['bench', 'core', '--json', path]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and '--json' in err[0]
    assert ran == []


@pytest.mark.parametrize('in_bag, steps, clock, priority, needles', [
    (4023, '10000', 'lockstep', 50, ['4023 of the 10001 states', '5978 missing',
                                     'leave the option out']),
    (4023, 10000, 'lockstep', None, ['4023 of the 10001', 'recorder fell behind']),
    (29990, 30000.0, 'realtime', 50, ['11 missing', 'custom_data']),
])
def test_run_warns_when_the_bag_lacks_published_states(in_bag, steps, clock, priority,
                                                       needles):
    from puma_fuzzy_ctc.cli.run import missing_states_warning
    text = missing_states_warning(in_bag, steps, clock, priority)
    assert text is not None and '\n' not in text
    for needle in needles:
        assert needle in text


@pytest.mark.parametrize('in_bag, steps', [(10001, '10000'), (10001, 10000), (5, None),
                                           (5, '?')])
def test_run_is_silent_when_the_bag_is_complete_or_the_count_unknown(in_bag, steps):
    from puma_fuzzy_ctc.cli.run import missing_states_warning
    assert missing_states_warning(in_bag, steps, 'lockstep', 50) is None


def test_run_refuses_a_misspelt_params_file_name_before_any_process(tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('/**/controller:\n  ros__parameters:\n    gains_pd_kp: [1.0, 2.0, 3.0]\n')
    res = _cli('run', '--params-file', str(params), '--out', str(tmp_path / 'out'))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "did you mean 'gains.pd.kp'?" in lines[0], res.stderr
    assert 'running' not in res.stdout  # refused before the run began
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').iterdir())


def test_every_help_text_reads_as_written():
    """No '%%' in any help text: argparse %-formats argument help, not descriptions."""
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == 'command')
    texts = [parser.format_help()] + [p.format_help() for p in sub.choices.values()]
    for text in texts:
        assert '%%' not in text, text[:200]

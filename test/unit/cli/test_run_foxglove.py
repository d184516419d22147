"""
``run --foxglove [PORT]``: the option's parsing and a taken port refused before any process.

The live view itself is tested with real processes in test/ros/test_live_view.py.
"""

import socket

import pytest

from puma_fuzzy_ctc.cli.main import build_parser, main
from puma_fuzzy_ctc.errors import LaunchError
from puma_fuzzy_ctc.graph.launcher import foxglove_view_spec


@pytest.mark.parametrize('argv, port', [([], None), (['--foxglove'], 8765),
                                        (['--foxglove', '9001'], 9001)])
def test_foxglove_option(argv, port):
    args = build_parser().parse_args(['run', *argv])
    assert args.foxglove == port


@pytest.fixture
def taken_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        s.listen()
        yield s.getsockname()[1]


def test_view_spec_names_the_node_and_port():
    with socket.socket() as s:   # a port free now
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    spec = foxglove_view_spec(port)
    assert spec.name == 'foxglove_view' and spec.parameters == {'port': port}
    assert 'foxglove_view' in ' '.join(spec.command)


def test_taken_port_is_a_one_line_error_before_anything_starts(taken_port, tmp_path, capsys):
    with pytest.raises(LaunchError, match=f'127.0.0.1:{taken_port}'):
        foxglove_view_spec(taken_port)
    code = main(['run', '--duration', '0.1', '--foxglove', str(taken_port),
                 '--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err
    assert code == 2 and err.count('\n') == 1 and '--foxglove PORT' in err
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').iterdir())

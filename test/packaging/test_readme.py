"""The README's library example runs as written, with the layer imports it documents."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / 'README.md'
PACKAGE = README.parent / 'puma_fuzzy_ctc'


def _blocks():
    blocks = re.findall(r'```python\n(.*?)```', README.read_text(), flags=re.S)
    assert blocks, 'the README has no python example'
    return blocks


def test_readme_library_example_runs(capsys):
    """Every ```python block of the README runs, and prints what its comments promise."""
    for code in _blocks():
        exec(compile(code, str(README), 'exec'), {'__name__': '__readme__'})
    out = capsys.readouterr().out
    assert 'False (100, 5001, 3)' in out    # no draw diverged; batch, time, joints


def test_readme_imports_from_the_layers():
    """The example imports from layer packages (docs/architecture.md), as new code should."""
    imported = re.findall(r'^from (puma_fuzzy_ctc[\w.]*) import', '\n'.join(_blocks()),
                          flags=re.M)
    assert imported, 'the example imports nothing from the package'
    for name in imported:
        parts = name.split('.')[1:]
        assert len(parts) >= 1 and (PACKAGE / parts[0] / '__init__.py').is_file(), \
            f'{name} is not a layer package or one of its modules'

"""
Size limits of issue 23, item 6: no function over 60 lines, no module over 400.

A function's length is counted from its ``def`` line (decorators excluded) to its last line,
without its docstring: the docstring documents, the body is what a reader has to hold in
mind. Nested functions count in their parent's length and on their own. A module's length
is its number of lines, docstring and comments included, as a reader scrolls it.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / 'puma_fuzzy_ctc'
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 400

MODULES = sorted(PACKAGE.rglob('*.py'))
IDS = [str(p.relative_to(PACKAGE)) for p in MODULES]

#: Files allowed over a limit (strict xfail: an entry must go as soon as its file complies).
#: Every file complied when the release closed (issue 23, item 6): keep these empty.
KNOWN_LONG_FUNCTIONS = {}
KNOWN_LONG_MODULES = set()


def _cases(known):
    return [pytest.param(path, id=name, marks=pytest.mark.xfail(
        strict=True, reason='over the limit when the test was written; split it'))
        if name in known else pytest.param(path, id=name)
        for path, name in zip(MODULES, IDS)]


def _docstring_lines(node):
    """Lines taken by the docstring of function ``node`` (0 without one)."""
    first = node.body[0] if node.body else None
    if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
            and isinstance(first.value.value, str)):
        return first.end_lineno - first.lineno + 1
    return 0


def function_lengths(source):
    """Yield ``(qualified name, line, length)`` of every function in ``source``."""
    tree = ast.parse(source)
    stack = [(tree, '')]
    while stack:
        parent, prefix = stack.pop()
        for node in ast.iter_child_nodes(parent):
            name = getattr(node, 'name', None)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1 - _docstring_lines(node)
                yield f'{prefix}{name}', node.lineno, length
            stack.append((node, f'{prefix}{name}.' if name else prefix))


def too_long(source, limit=MAX_FUNCTION_LINES):
    """Return ``'name (line N): L lines'`` for each function of ``source`` over ``limit``."""
    return [f'{name} (line {line}): {length} lines'
            for name, line, length in function_lengths(source) if length > limit]


@pytest.mark.parametrize('path', _cases(KNOWN_LONG_FUNCTIONS))
def test_no_function_over_60_lines(path):
    bad = too_long(path.read_text())
    assert not bad, (f'functions over {MAX_FUNCTION_LINES} lines (docstring excluded): '
                     f'{bad}; split them')


@pytest.mark.parametrize('path', _cases(KNOWN_LONG_MODULES))
def test_no_module_over_400_lines(path):
    lines = len(path.read_text().splitlines())
    assert lines <= MAX_MODULE_LINES, (f'{lines} lines, more than {MAX_MODULE_LINES}: split '
                                       'the module by concept')


def test_the_counter_sees_what_it_must():
    """Positive control: docstrings excluded, nested and method bodies counted, the limit."""
    body = '\n'.join(f'    x{i} = {i}' for i in range(59))
    doc = '    """\n    Doc.\n\n    More doc.\n    """\n'
    fits = f'def f():\n{doc}{body}\n'                       # def + 59 lines = 60
    over = 'class C:\n    def g(self):\n        y = 0\n' + body.replace('    ', '        ') + \
        '\n        return y\n'                              # def + 61 lines = 62
    nested = 'def outer():\n    def inner():\n' + body.replace('    ', '        ') + \
        '\n        return 1\n    return inner\n'
    assert too_long(fits) == []
    assert [length for _, _, length in function_lengths(fits)] == [60]
    assert too_long(over) == ['C.g (line 2): 62 lines']
    assert sorted(too_long(nested)) == ['outer (line 1): 63 lines',
                                        'outer.inner (line 2): 61 lines']


def test_no_two_test_files_share_a_name():
    """Two test files of one base name stop the collection (pytest imports them by name)."""
    names = [p.name for p in (PACKAGE.parent / 'test').rglob('test_*.py')]
    assert sorted({n for n in names if names.count(n) > 1}) == []

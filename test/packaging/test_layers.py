"""
The layer rule of docs/architecture.md, and the rclpy-free core.

Three checks. Statically, every ``puma_fuzzy_ctc`` import of every module, at module level
or inside a function, names only a layer that its own layer may import (model <- control
<- simulation <- evaluation / tuning / bags <- graph <- nodes and cli); and every import of
rclpy or of a ROS interface package, wherever it is written, is in ``nodes/``,
``benchmarks/`` or ``graph/monitor.py`` (the launcher's own node, which imports rclpy in
its methods only). Dynamically, every module outside ``nodes`` and ``benchmarks`` imports
in a fresh interpreter without pulling in rclpy, so modules this test session has already
imported (the ROS tests import rclpy) cannot hide or fake an import; that check cannot see
an import inside a function, which is what the static one is for.
"""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / 'puma_fuzzy_ctc'

#: Modules every layer may import.
COMMON = {'errors', 'wire', 'resources', 'machine', ''}
#: layer -> the layers it may import (besides itself and COMMON).
ALLOWED = {
    'model': set(),
    'control': {'model'},
    'simulation': {'model', 'control'},
    'bags': {'model', 'control'},
    'evaluation': {'model', 'control', 'simulation', 'bags'},
    'tuning': {'model', 'control', 'simulation', 'evaluation'},
    'graph': {'model', 'control', 'simulation', 'evaluation', 'tuning', 'bags'},
    'nodes': {'model', 'control', 'simulation', 'evaluation', 'tuning', 'bags', 'graph'},
    'cli': {'model', 'control', 'simulation', 'evaluation', 'tuning', 'bags', 'graph',
            'benchmarks'},
    # not cli: the command line runs the benchmarks, so they must not import it back
    'benchmarks': {'model', 'control', 'simulation', 'evaluation', 'tuning', 'bags',
                   'graph', 'nodes'},
}
#: Layers whose modules may import rclpy (at module load too).
ROS_LAYERS = ('nodes', 'benchmarks')
#: Modules outside them that may import rclpy, inside functions only: the launcher's node.
ROS_MODULES = {('graph', 'monitor')}
#: Top-level packages that need a ROS installation: the client library and interfaces.
ROS_PACKAGES = {'rclpy', 'rosidl_runtime_py', 'rosbag2_py', 'launch', 'launch_ros'}
ROS_SUFFIXES = ('_msgs', '_srvs', '_interfaces')


def _modules():
    for path in sorted(PACKAGE.rglob('*.py')):
        rel = path.relative_to(PACKAGE).with_suffix('')
        parts = rel.parts[:-1] if rel.name == '__init__' else rel.parts
        yield path, parts


def _layer(parts):
    return parts[0] if parts else ''


def _imported(path, parts):
    """Yield the ``puma_fuzzy_ctc`` subpackage or module named by each import in ``path``."""
    tree = ast.parse(path.read_text())
    package = list(parts if path.name == '__init__.py' else parts[:-1])
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = [node.module] if node.module else []
                names = ['.'.join(['puma_fuzzy_ctc', *base, *module])]
            else:
                names = [node.module or '']
        else:
            continue
        for name in names:
            if name == 'puma_fuzzy_ctc' or name.startswith('puma_fuzzy_ctc.'):
                rest = name.split('.')[1:]
                yield node.lineno, rest[0] if rest else ''


LAYERED = [(path, parts) for path, parts in _modules() if _layer(parts) in ALLOWED]


def test_every_module_belongs_to_a_known_layer():
    unknown = [str(p.relative_to(PACKAGE)) for p, parts in _modules()
               if _layer(parts) not in ALLOWED and _layer(parts) not in COMMON
               and parts != ('__main__',)]
    assert not unknown, f'modules outside the layers of docs/architecture.md: {unknown}'


@pytest.mark.parametrize('path,parts', LAYERED,
                         ids=[str(p.relative_to(PACKAGE)) for p, _ in LAYERED])
def test_imports_follow_the_layer_rule(path, parts):
    layer = _layer(parts)
    allowed = ALLOWED[layer] | COMMON | {layer}
    bad = [f'line {line}: imports {target}' for line, target in _imported(path, parts)
           if target not in allowed]
    assert not bad, f'{layer} may import only {sorted(allowed - {""})}: {bad}'


def ros_imports(source):
    """Yield ``(line, package)`` for each import of a ROS package in ``source``, anywhere."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names = [node.module or '']
        elif (isinstance(node, ast.Call) and getattr(node.func, 'attr', getattr(
                node.func, 'id', None)) in ('import_module', '__import__') and node.args
                and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)):
            names = [node.args[0].value]   # importlib.import_module('rclpy') counts too
        else:
            continue
        for name in names:
            top = name.split('.')[0]
            if top in ROS_PACKAGES or top.endswith(ROS_SUFFIXES):
                yield node.lineno, name


CORE_SOURCES = [(path, parts) for path, parts in _modules()
                if _layer(parts) not in ROS_LAYERS and parts not in ROS_MODULES]


@pytest.mark.parametrize('path,parts', CORE_SOURCES,
                         ids=[str(p.relative_to(PACKAGE)) for p, _ in CORE_SOURCES])
def test_no_ros_import_below_the_nodes(path, parts):
    """No rclpy in the core, not even inside a function (the fresh interpreter cannot see it)."""
    bad = [f'line {line}: imports {name}' for line, name in ros_imports(path.read_text())]
    assert not bad, (f'only nodes/, benchmarks/ and graph/monitor.py may import ROS '
                     f'packages (docs/architecture.md): {bad}')


def test_the_static_check_sees_imports_inside_functions():
    """Positive control: the import a fresh interpreter never runs is still found."""
    source = ('import numpy\n\n\ndef later():\n    import rclpy.node\n'
              '    from diagnostic_msgs.msg import DiagnosticArray\n'
              '    importlib.import_module("rclpy")\n    return DiagnosticArray\n')
    assert list(ros_imports(source)) == [(5, 'rclpy.node'), (6, 'diagnostic_msgs.msg'),
                                         (7, 'rclpy')]
    assert list(ros_imports('import rclpy_like\nfrom rosbags import x\n')) == []
    # and graph/monitor.py, the documented exception, does import rclpy in its methods
    monitor = PACKAGE / 'graph' / 'monitor.py'
    assert any(name == 'rclpy' for _, name in ros_imports(monitor.read_text()))


def test_common_modules_import_no_layer():
    for name in sorted(COMMON - {''}):
        path = PACKAGE / f'{name}.py'
        targets = [t for _, t in _imported(path, (name,)) if t not in COMMON]
        assert not targets, f'{name}.py must stand below every layer; imports {targets}'


CHECK = """
import importlib, sys
for name in sys.argv[1:]:
    importlib.import_module(name)
ros = sorted(m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.'))
if ros:
    sys.exit('imported rclpy: ' + ', '.join(ros[:5]))
"""

CORE = sorted('.'.join(['puma_fuzzy_ctc', *parts]) for path, parts in _modules()
              if _layer(parts) not in ROS_LAYERS and parts != ('__main__',)
              and parts != ('cli', '__main__'))


def _run(*modules):
    return subprocess.run([sys.executable, '-c', CHECK, *modules], capture_output=True,
                          text=True, timeout=300)


def test_core_modules_import_without_rclpy():
    """Each module outside nodes/ and benchmarks/ loads on a machine without ROS."""
    assert len(CORE) > 30  # the discovery above found the package's modules
    result = _run(*CORE)
    if result.returncode != 0:  # name the culprits
        culprits = [m for m in CORE if _run(m).returncode != 0]
        pytest.fail(f'{result.stderr.strip()}; modules that import rclpy: {culprits}')


def test_the_check_detects_rclpy():
    """Positive control: the same check fails when rclpy is imported."""
    result = _run('rclpy')
    assert result.returncode != 0
    assert 'imported rclpy' in result.stderr

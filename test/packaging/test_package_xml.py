"""
package.xml declares what the package imports and runs, and nothing it does not.

Every import of ``puma_fuzzy_ctc/`` and ``launch/`` outside the standard library and the
package itself must map to an ``exec_depend``; every ``exec_depend`` must be imported, or be
a package whose node or plugin a launch file or the URDF names. The map from import names
to rosdep keys is the rosdep convention (``python3-<name>``, ``-pip`` for pip-only keys).
"""

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: Import names whose rosdep key is not the ROS package of the same name.
PYTHON_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
               'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
               'tqdm': 'python3-tqdm', 'rosbags': 'python3-rosbags-pip'}
#: Imported only on a path that needs them, inside the function (documented in package.xml).
OPTIONAL = {'zstandard', 'lz4', 'skfuzzy', 'mujoco', 'foxglove', 'websockets',
            'distributed'}
#: Run by the hardware launch file or named by the URDF, not imported.
RUN_ONLY = {'controller_manager', 'robot_state_publisher', 'joint_state_broadcaster',
            'effort_controllers', 'hardware_interface'}


def _depends(kind):
    root = ET.parse(ROOT / 'package.xml').getroot()
    return {e.text.strip() for e in root.iter(kind)}


def _imports():
    names = set()
    files = list((ROOT / 'puma_fuzzy_ctc').rglob('*.py')) + list((ROOT / 'launch').glob('*.py'))
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return names - set(sys.stdlib_module_names) - {'puma_fuzzy_ctc'}


def test_every_import_is_an_exec_depend():
    declared = _depends('exec_depend')
    missing = sorted(name for name in _imports() - OPTIONAL
                     if PYTHON_KEYS.get(name, name) not in declared)
    assert not missing, f'imported but not in package.xml: {missing}'


def test_every_exec_depend_is_used():
    used = {PYTHON_KEYS.get(n, n) for n in _imports()} | RUN_ONLY
    unused = sorted(_depends('exec_depend') - used)
    assert not unused, f'in package.xml but never imported or run: {unused}'


def test_run_only_packages_are_named_by_the_launch_files_or_the_urdf():
    text = ''.join(p.read_text() for p in (ROOT / 'launch').glob('*.py'))
    text += (ROOT / 'urdf' / 'puma560.urdf').read_text()
    text += (ROOT / 'config' / 'ros2_controllers.yaml').read_text()
    # mock_components/GenericSystem is hardware_interface's plugin
    for pkg in RUN_ONLY - {'hardware_interface'}:
        assert pkg in text, pkg
    assert 'mock_components/GenericSystem' in text

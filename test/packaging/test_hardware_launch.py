"""
launch/puma560_hardware.launch.py, checked statically (``launch`` is not installable here).

It must parse, name only files that setup.py installs, start our nodes under their own
executables and names with parameters our schema (or the recorder) declares, and spawn the
controllers that config/ros2_controllers.yaml defines. Its default params file is the
hardware profile config/puma560_hardware.yaml: a valid params file in which nothing moves
until a person activates the controller, the reference is an approach, and the
controller's threads run below the controller manager's realtime priority.
"""

import ast
import glob
from pathlib import Path

import yaml

from puma_fuzzy_ctc.control.laws import MODES
from puma_fuzzy_ctc.graph.params_file import check_params_file
from puma_fuzzy_ctc.graph.schema import ControllerConfig, ReferenceConfig

ROOT = Path(__file__).resolve().parents[2]
LAUNCH = ROOT / 'launch' / 'puma560_hardware.launch.py'
PKG = 'puma_fuzzy_ctc'
OUR_NODES = {'controller', 'reference', 'recorder'}
#: ros2_control_node's default SCHED_FIFO priority of its update thread (kSchedPriority in
#: controller_manager's ros2_control_node.cpp, Jazzy), used when ``thread_priority`` is unset
CM_DEFAULT_PRIORITY = 50
RCLPY_PARAMETERS = {'use_sim_time'}
ROS_NODES = {('controller_manager', 'ros2_control_node'), ('controller_manager', 'spawner'),
             ('robot_state_publisher', 'robot_state_publisher')}


def _setup_call():
    tree = ast.parse((ROOT / 'setup.py').read_text())
    consts = {n.targets[0].id: n.value.value for n in tree.body
              if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant)}
    (call,) = [n for n in ast.walk(tree)
               if isinstance(n, ast.Call) and getattr(n.func, 'id', None) == 'setup']
    return {k.arg: k.value for k in call.keywords}, consts


def _eval(node, consts):
    """Evaluate setup.py's data_files expressions: strings, names, +, lists, glob()."""
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.Name):
        return consts[node.id]
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        return _eval(node.left, consts) + _eval(node.right, consts)
    if isinstance(node, (ast.List, ast.Tuple)):
        return [_eval(e, consts) for e in node.elts]
    if isinstance(node, ast.Call) and getattr(node.func, 'id', None) == 'glob':
        pattern = _eval(node.args[0], consts)
        return sorted(str(Path(p).relative_to(ROOT)) for p in glob.glob(str(ROOT / pattern)))
    raise AssertionError(f'setup.py: cannot evaluate {ast.dump(node)}')


def installed_files():
    """``{installed path relative to the prefix: source path}`` of setup.py's data_files."""
    kwargs, consts = _setup_call()
    out = {}
    for dest, sources in _eval(kwargs['data_files'], consts):
        for src in sources:
            out[f'{dest}/{Path(src).name}'] = src
    return out


def _console_scripts():
    kwargs, _ = _setup_call()
    entries = ast.literal_eval(kwargs['entry_points'])['console_scripts']
    return {s.split('=')[0].strip(): s.split('=')[1].strip() for s in entries}


def _tree():
    return ast.parse(LAUNCH.read_text())


def _constants(tree):
    return {n.targets[0].id: n.value.value for n in tree.body
            if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant)
            and isinstance(n.targets[0], ast.Name)}


def _value(node, consts):
    """Return a constant, a module constant or ``'prefix' + CONSTANT``; None otherwise."""
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.Name):
        return consts.get(node.id)
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        left, right = _value(node.left, consts), _value(node.right, consts)
        return None if left is None or right is None else left + right
    return None


def _calls(tree, name):
    return [n for n in ast.walk(tree)
            if isinstance(n, ast.Call) and getattr(n.func, 'id', None) == name]


def _launch_args(tree, consts):
    """``{argument: (default node, choices)}`` of every DeclareLaunchArgument."""
    out = {}
    for call in _calls(tree, 'DeclareLaunchArgument'):
        kw = {k.arg: k.value for k in call.keywords}
        choices = ast.literal_eval(kw['choices']) if 'choices' in kw else None
        out[ast.literal_eval(call.args[0])] = (kw.get('default_value'), choices)
    return out


def _nodes(tree, consts):
    nodes = []
    for call in _calls(tree, 'Node'):
        kw = {k.arg: k.value for k in call.keywords}
        nodes.append({'package': _value(kw['package'], consts),
                      'executable': _value(kw['executable'], consts),
                      'name': _value(kw['name'], consts), 'kw': kw})
    return nodes


def _dict_keys(params_node):
    """Keys of the dict literals in a ``parameters=[...]`` list."""
    keys = set()
    for element in params_node.elts:
        if isinstance(element, ast.Dict):
            keys |= {ast.literal_eval(k) for k in element.keys}
    return keys


def _declared_parameters(*modules):
    """
    Names the node modules declare.

    ``declare_parameter('name', ...)``, its method wrapper ``self._declare('name', ...)`` or
    the function ``_declare(node, 'name', ...)`` (the recorder's settings module).
    """
    names = set()
    for module in modules:
        tree = ast.parse((ROOT / PKG / 'nodes' / f'{module}.py').read_text())
        for c in ast.walk(tree):
            if not isinstance(c, ast.Call):
                continue
            if getattr(c.func, 'attr', None) in ('declare_parameter', '_declare'):
                arg = c.args[0] if c.args else None
            elif getattr(c.func, 'id', None) == '_declare':
                arg = c.args[1] if len(c.args) > 1 else None
            else:
                continue
            if isinstance(arg, ast.Constant):
                names.add(ast.literal_eval(arg))
    return names


def test_launch_file_parses_and_names_only_installed_files():
    tree = _tree()
    consts = _constants(tree)
    installed = installed_files()
    shared = [[ast.literal_eval(a) if isinstance(a, ast.Constant) else consts[a.id]
               for a in call.args] for call in _calls(tree, '_share')]
    assert len(shared) == 3
    for parts in shared:
        path = '/'.join(['share', PKG, *parts])
        assert path in installed, f'{path} is not installed by setup.py'
        assert (ROOT / installed[path]).is_file()
    assert {tuple(p) for p in shared} == {('urdf', consts['DESCRIPTION_FILE']),
                                          ('config', consts['CONTROLLERS_FILE']),
                                          ('config', consts['PARAMS_FILE'])}


def test_setup_installs_the_urdf_and_the_controllers_yaml():
    installed = installed_files()
    assert installed[f'share/{PKG}/urdf/puma560.urdf'] == 'urdf/puma560.urdf'
    assert installed[f'share/{PKG}/config/ros2_controllers.yaml'] == \
        'config/ros2_controllers.yaml'
    assert installed[f'share/{PKG}/launch/puma560_hardware.launch.py'] == \
        'launch/puma560_hardware.launch.py'


def test_our_nodes_are_the_console_scripts_and_no_plant():
    tree = _tree()
    nodes = _nodes(tree, _constants(tree))
    ours = [n for n in nodes if n['package'] == PKG]
    scripts = _console_scripts()
    assert {n['executable'] for n in ours} == OUR_NODES      # the hardware replaces the plant
    for node in ours:
        assert node['name'] == node['executable']
        assert scripts[node['executable']] == f'{PKG}.nodes.{node["executable"]}:main'
    others = {(n['package'], n['executable']) for n in nodes if n['package'] != PKG}
    assert others == ROS_NODES


def test_our_node_parameters_are_declared():
    tree = _tree()
    nodes = {n['executable']: n for n in _nodes(tree, _constants(tree)) if n['package'] == PKG}
    known = {'controller': {p.name for p in ControllerConfig.PARAMETERS},
             'reference': {p.name for p in ReferenceConfig.PARAMETERS},
             'recorder': _declared_parameters('recorder', 'recorder_settings')}
    known = {k: v | RCLPY_PARAMETERS for k, v in known.items()}
    for exe, node in nodes.items():
        keys = _dict_keys(node['kw']['parameters'])
        assert keys <= known[exe], f'{exe}: unknown parameters {sorted(keys - known[exe])}'
    assert _dict_keys(nodes['controller']['kw']['parameters']) >= {'mode', 'effort_controller'}


def test_launch_arguments_match_the_schema_and_the_controllers_yaml():
    tree = _tree()
    consts = _constants(tree)
    args = _launch_args(tree, consts)
    assert tuple(args['mode'][1]) == tuple(MODES)
    assert _value(args['effort_controller'][0], consts) == \
        ControllerConfig.spec('effort_controller').default
    controllers = yaml.safe_load((ROOT / 'config' / consts['CONTROLLERS_FILE']).read_text())
    defined = {name for name, value in controllers['controller_manager']['ros__parameters'].items()
               if isinstance(value, dict)}     # controllers; the rest are the manager's own
    assert {consts['BROADCASTER'], consts['EFFORT_CONTROLLER']} == defined


def test_spawners_activate_the_broadcaster_and_the_effort_controller():
    tree = _tree()
    consts = _constants(tree)
    spawned = []
    for node in _nodes(tree, consts):
        if node['executable'] != 'spawner':
            continue
        args = node['kw']['arguments'].elts
        flags = [a.value for a in args if isinstance(a, ast.Constant)]
        assert '--inactive' not in flags               # loaded, configured and activated
        assert flags[-2:] == ['--controller-manager', 'controller_manager']
        first = args[0]
        # the effort controller's name is the launch argument (a local LaunchConfiguration)
        spawned.append(_value(first, consts) if not isinstance(first, ast.Name)
                       or first.id in consts else f'<{first.id}>')
    assert sorted(spawned) == sorted([consts['BROADCASTER'], '<effort>'])


def test_controller_manager_gets_the_controllers_and_no_dead_remap():
    """Since controller_manager 4.6 a ``~/robot_description`` remap does nothing."""
    tree = _tree()
    nodes = _nodes(tree, _constants(tree))
    (cm,) = [n for n in nodes if n['executable'] == 'ros2_control_node']
    text = ast.unparse(cm['kw']['parameters'])
    assert "LaunchConfiguration('controllers_file')" in text
    assert 'remappings' not in cm['kw']
    (rsp,) = [n for n in nodes if n['executable'] == 'robot_state_publisher']
    assert _dict_keys(rsp['kw']['parameters']) == {'robot_description'}


def _assignment(tree, name):
    (node,) = [n.value for n in ast.walk(tree) if isinstance(n, ast.Assign)
               and isinstance(n.targets[0], ast.Name) and n.targets[0].id == name]
    return node


def test_every_node_gets_use_sim_time_from_the_launch_argument():
    tree = _tree()
    consts = _constants(tree)
    args = _launch_args(tree, consts)
    assert _value(args['use_sim_time'][0], consts) == 'false'
    assert tuple(args['use_sim_time'][1]) == ('true', 'false')
    sim_time = _assignment(tree, 'sim_time')
    assert [ast.literal_eval(k) for k in sim_time.keys] == ['use_sim_time']
    assert "LaunchConfiguration('use_sim_time')" in ast.unparse(sim_time.values[0])
    assert 'value_type=bool' in ast.unparse(sim_time.values[0])
    nodes = _nodes(tree, consts)
    assert len(nodes) == 7
    for node in nodes:
        elements = node['kw']['parameters'].elts
        assert any(isinstance(e, ast.Name) and e.id == 'sim_time' for e in elements), \
            node['name']


def test_every_node_is_inside_the_namespace_group():
    """One GroupAction pushes the ``namespace`` argument, and it holds all the nodes."""
    tree = _tree()
    consts = _constants(tree)
    assert _value(_launch_args(tree, consts)['namespace'][0], consts) == ''
    (group,) = _calls(tree, 'GroupAction')
    (actions,) = group.args
    first, rest = actions.elts[0], actions.elts[1:]
    assert getattr(first.func, 'id', None) == 'PushROSNamespace'
    assert ast.unparse(first.args[0]) == "LaunchConfiguration('namespace')"
    assert [type(e).__name__ for e in rest] == ['Starred']
    assert rest[0].value.func.id == '_nodes'
    (nodes_fn,) = [f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == '_nodes']
    assert len(_calls(nodes_fn, 'Node')) == len(_calls(tree, 'Node'))     # no node outside


def _profile():
    return yaml.safe_load((ROOT / 'config' / _constants(_tree())['PARAMS_FILE']).read_text())


def _section(data, node):
    (key,) = [k for k in data if k.split('/')[-1] == node]
    return data[key]['ros__parameters']


def test_the_default_params_file_is_the_hardware_profile_and_valid():
    consts = _constants(_tree())
    assert consts['PARAMS_FILE'] == 'puma560_hardware.yaml'
    check_params_file(ROOT / 'config' / consts['PARAMS_FILE'])   # names our nodes declare
    assert 'plant' not in {k.split('/')[-1] for k in _profile()}    # the hardware is the plant


def test_hardware_profile_starts_nothing_moving():
    """The controller starts inactive, for a person to activate; the reference approaches."""
    data = _profile()
    controller = _section(data, 'controller')
    assert controller['autostart'] is False and controller['configure_at_start'] is True
    for name in ('autostart', 'configure_at_start'):
        ControllerConfig.spec(name).check(controller[name])
    reference = _section(data, 'reference')
    assert reference['approach'] is True
    assert 0 < reference['approach_acceleration'] <= 2.0     # a gentle approach (docs/ros.md)


def test_hardware_profile_runs_the_controller_below_the_controller_manager():
    """
    Our controller's FIFO priority is below the manager's update loop, or off its CPUs.

    ros2_control_node's update thread runs at ``thread_priority`` (default 50) from the
    controllers YAML; a controller at the same priority would not be preempted by it.
    """
    controller = _section(_profile(), 'controller')
    cm = yaml.safe_load((ROOT / 'config' / 'ros2_controllers.yaml').read_text())
    cm = cm['controller_manager']['ros__parameters']
    cm_priority = cm.get('thread_priority', CM_DEFAULT_PRIORITY)
    ours = controller['thread_priority']
    cm_cpus = cm.get('cpu_affinity', [])
    cm_cpus = {cm_cpus} if isinstance(cm_cpus, int) else set(cm_cpus)
    our_cpus = set(controller['cpu_affinity'])
    pinned_apart = bool(cm_cpus) and bool(our_cpus) and not (cm_cpus & our_cpus)
    assert 0 < ours < cm_priority or pinned_apart, (ours, cm_priority, cm_cpus, our_cpus)

"""
A ROS params file checked before any node starts: YAML, layout, and parameter names.

rcl reads a params file in every process and ignores a parameter no node declares, so a
misspelt name (``gains_pd_kp`` for ``gains.pd.kp``) would change nothing and say nothing,
and a YAML error would stop the processes one by one, each with rcl's own traceback. The
launcher calls `check_params_file` first: a file that does not parse, a section without a
``ros__parameters`` mapping, or a name that none of the nodes it applies to declares is a
one-line `LaunchError` naming the file, the section and the nearest known name.

Sections are matched on their last name component (``/**/controller``, ``controller`` and
``/arm1/controller`` all apply to the controller; ``/**`` and ``*`` to every node); a
section for a node this package does not run (a hardware driver's, say) is not checked.
Values are checked by the nodes themselves at start-up (a one-line error each).
"""

import difflib
from pathlib import Path

import yaml

from puma_fuzzy_ctc.errors import LaunchError, yaml_problem
from puma_fuzzy_ctc.graph.schema import ControllerConfig, PlantConfig, ReferenceConfig

__all__ = ['check_params_file', 'node_parameters', 'RECORDER_PARAMETERS']

#: the recorder's parameters (nodes/recorder.py declares them one by one)
RECORDER_PARAMETERS = ('output', 'topics', 'discover', 'flush_period', 'qos_depth',
                       'executor', 'controller_node', 'display_rate_hz', 'progress_every')

#: what rclpy declares in every node, and its per-topic QoS overrides (a prefix)
_RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')
_RCLPY_PREFIXES = ('qos_overrides.',)


def node_parameters():
    """Return ``{node name: set of its parameter names}`` for the nodes a run starts."""
    schema = {'plant': PlantConfig, 'controller': ControllerConfig,
              'reference': ReferenceConfig}
    out = {name: {p.name for p in cls.PARAMETERS} for name, cls in schema.items()}
    out['recorder'] = set(RECORDER_PARAMETERS)
    for names in out.values():
        names.update(_RCLPY_PARAMETERS)
    return out


def _flatten(mapping, prefix=''):
    """Yield the dotted names of a nested ``ros__parameters`` mapping (as rcl reads them)."""
    for key, value in mapping.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            yield from _flatten(value, f'{name}.')
        else:
            yield name


def _known(name, names):
    return name in names or name.startswith(_RCLPY_PREFIXES)


def check_params_file(path, nodes=None):
    """
    Raise `LaunchError` (one line) unless ``path`` is a params file the run can use.

    ``nodes``: ``{node name: parameter names}`` (default: `node_parameters`).
    """
    nodes = node_parameters() if nodes is None else nodes
    path = Path(path)
    where = f'--params-file {str(path)!r}'
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise LaunchError(f'cannot read {where}: {getattr(exc, "strerror", None) or exc}; '
                          'give the path of a ROS params file') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise LaunchError(yaml_problem(where, exc)) from None
    layout = "map node names to {ros__parameters: {name: value}}"
    if not isinstance(data, dict):
        raise LaunchError(f'{where} must {layout}; it holds a {type(data).__name__}')
    for section, body in data.items():
        params = body.get('ros__parameters') if isinstance(body, dict) else None
        if not isinstance(params, dict):
            raise LaunchError(f'{where}: section {section!r} has no ros__parameters '
                              f'mapping (a params file must {layout})')
        last = str(section).rstrip('/').rsplit('/', 1)[-1]
        targets = sorted(nodes) if last in ('*', '**') else [last] if last in nodes else []
        if not targets:
            continue  # another program's node: not ours to check
        names = set().union(*(nodes[t] for t in targets))
        for name in _flatten(params):
            if _known(name, names):
                continue
            near = difflib.get_close_matches(name, sorted(names), n=1, cutoff=0.6)
            hint = f"; did you mean {near[0]!r}?" if near else ''
            who = (f'the {targets[0]} does' if len(targets) == 1 else
                   f'none of the nodes ({", ".join(targets)}) does')
            raise LaunchError(f'{where}: section {section!r} sets {name!r}, which {who} '
                              f'not declare (rcl would ignore it){hint}')

"""
The tuner's output file: tuned gains in the format `control.load_gains` reads, with metadata.

The controller node's ``gains_file`` parameter and ``puma-fuzzy-ctc compare --gains`` read
the ``gains: {<mode>: {kp, kd, ku}}`` mapping; everything else (method, update, seed, costs,
budget, settings, cost history, the command's arguments) records how the gains were found.
"""

from pathlib import Path

from puma_fuzzy_ctc.errors import UserError

__all__ = ['result_to_yaml_dict', 'write_gains_yaml', 'gains_file_modes']


def gains_file_modes(path):
    """
    Return the modes a gains file has gains for, as data (no error text to match).

    A file with ``gains: {<mode>: ...}`` has the modes it lists (known ones only); a flat
    file (one top-level ``kp/kd/ku`` mapping) applies to every mode, as in
    `control.load_gains`. An unreadable or invalid file raises the `UserError` of
    `control.load_gains` (one line naming the file).
    """
    import yaml
    from puma_fuzzy_ctc.control.gains import load_gains
    from puma_fuzzy_ctc.control.modes import MODES
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError):
        load_gains(path, MODES[0])   # raises its one-line UserError for the file
        raise   # not reached: load_gains failed on the same read or parse
    if isinstance(data, dict) and 'gains' in data:
        table = data['gains']
        return tuple(m for m in MODES if isinstance(table, dict) and m in table)
    return MODES


def result_to_yaml_dict(result, default_cost=None, command=None):
    """Return the gains file the controller node and ``compare --gains`` read, with metadata."""
    out = {'gains': {result.mode: result.gains.to_dict()},
           'mode': result.mode, 'method': result.method, 'update': result.update,
           'seed': result.seed, 'cost': result.cost, 'initial_best_cost': result.initial_best}
    if default_cost is not None:
        out['default_gains_cost'] = float(default_cost)
    out.update({'n_simulations': result.n_simulations, 'n_runs': result.n_runs,
                'n_batched_calls': result.n_calls, 'wall_time_s': round(result.wall_time, 3),
                'settings': result.settings,
                'history': [float(h) for h in result.history]})
    if command is not None:
        out['command'] = command
    return out


def write_gains_yaml(path, result, default_cost=None, command=None):
    """Write `result_to_yaml_dict` to ``path`` (YAML)."""
    import yaml
    data = result_to_yaml_dict(result, default_cost, command)
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise UserError(f'cannot write {str(path)!r}: directory {str(path.parent)!r} '
                        f'does not exist')
    path.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    return data

"""
The tuner's output file: tuned gains in the format `control.load_gains` reads, with metadata.

The controller node's ``gains_file`` parameter and ``puma-fuzzy-ctc compare --gains`` read
the ``gains: {<mode>: {kp, kd, ku}}`` mapping; everything else (method, update, seed, costs,
budget, settings, cost history, the command's arguments) records how the gains were found.
"""

from pathlib import Path

from puma_fuzzy_ctc.control.gains import gains_file_modes
from puma_fuzzy_ctc.errors import UserError

__all__ = ['result_to_yaml_dict', 'write_gains_yaml', 'gains_file_modes']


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

"""
Gains files: the one writer of the format `control.load_gains` reads, with metadata.

The controller node's ``gains_file`` parameter, ``puma-fuzzy-ctc compare --gains`` and the
studies read the ``gains: {<mode>: {kp, kd, ku}}`` mapping (`control.gains.load_gains`, the
one reader; `gains_file_modes` says which modes a file has, as data); everything else
(method, update, seed, costs, budget, settings, cost history, the command) records how the
gains were found. `gains_document` and `dump_gains_yaml` make every gains file written here:
the tuner's (`write_gains_yaml`), the tuning study's best per mode and ``study table2``'s.
"""

from pathlib import Path

from puma_fuzzy_ctc.control.gains import gains_file_modes
from puma_fuzzy_ctc.errors import UserError

__all__ = ['gains_document', 'dump_gains_yaml', 'result_to_yaml_dict', 'write_gains_yaml',
           'gains_file_modes']


def gains_document(gains, **metadata):
    """
    Return a gains file's content: ``{'gains': {mode: {kp, kd, ku}}, **metadata}``.

    ``gains`` maps modes to `Gains` or to mappings with ``kp``, ``kd``, ``ku`` (other keys
    are left out of the gains and belong in ``metadata``).
    """
    table = {}
    for mode, g in gains.items():
        g = g.to_dict() if hasattr(g, 'to_dict') else g
        table[mode] = {k: [float(x) for x in g[k]] for k in ('kp', 'kd', 'ku')}
    return {'gains': table, **metadata}


def dump_gains_yaml(document):
    """Return a `gains_document` as YAML text (its keys in order, lists inline)."""
    import yaml
    return yaml.safe_dump(document, sort_keys=False, default_flow_style=None)


def result_to_yaml_dict(result, default_cost=None, command=None):
    """Return the gains file the controller node and ``compare --gains`` read, with metadata."""
    out = gains_document({result.mode: result.gains},
                         mode=result.mode, method=result.method, update=result.update,
                         seed=result.seed, cost=result.cost,
                         initial_best_cost=result.initial_best)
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
    data = result_to_yaml_dict(result, default_cost, command)
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise UserError(f'cannot write {str(path)!r}: directory {str(path.parent)!r} '
                        f'does not exist')
    path.write_text(dump_gains_yaml(data))
    return data

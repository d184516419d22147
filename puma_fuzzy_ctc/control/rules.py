"""
Rule tables as data: the default table of each mode, and the YAML rule-file format.

A rule file holds one 7x7 table of output labels; rows are the error set (``x1 = Kp e``,
NB..PB from top to bottom), columns the error-rate set (``x2 = Kd e'``, NB..PB from left
to right)::

    name: lyapunov
    columns: [NB, NM, NS, Z, PS, PM, PB]
    rules:
      NB: [NB, NB, NB, NS, Z, Z, Z]
      ...
      PB: [Z, Z, Z, PS, PB, PB, PB]

``puma-fuzzy-ctc rules --mode M --yaml`` prints a mode's table in this format; `compare`,
`tune` and ``simulate(..., rules=...)`` read it back (`load_rule_table`). Bad files give
one line naming the file, the row and the column.
"""

import math
from pathlib import Path

import numpy as np
import yaml

from puma_fuzzy_ctc.control.fuzzy import SET_NAMES, lyapunov_table, rule_table, standard_table
from puma_fuzzy_ctc.errors import UserError, yaml_problem

__all__ = ['RULE_TABLE_NAMES', 'rule_table_for', 'format_rules_yaml', 'parse_rule_table',
           'load_rule_table', 'resolve_rules']

#: Table names accepted wherever a rule table is asked for (``standard`` = the flc table).
RULE_TABLE_NAMES = ('flc', 'standard', 'lyapunov')


def rule_table_for(mode):
    """Return the default rule table of a mode (``pd`` gets the standard table, unused)."""
    return lyapunov_table() if mode == 'lyapunov' else standard_table()


def format_rules_yaml(table, name='custom'):
    """Render a (7, 7) table of set indices as a rule file (YAML text, ends in a newline)."""
    table = rule_table(table)
    lines = [
        '# puma_fuzzy_ctc rule table: rows = error x1 = Kp e (NB..PB), columns = error rate',
        "# x2 = Kd e' (NB..PB), entries = output set; read with --rules FILE",
        f'name: {name}',
        'columns: [' + ', '.join(SET_NAMES) + ']',
        'rules:',
    ]
    for i, row_name in enumerate(SET_NAMES):
        cells = ', '.join(SET_NAMES[k] for k in table[i])
        lines.append(f'  {row_name}: [{cells}]')
    return '\n'.join(lines) + '\n'


def _label_index(value, where):
    if isinstance(value, str) and value in SET_NAMES:
        return SET_NAMES.index(value)
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise UserError(f'{where}: expected one of {" ".join(SET_NAMES)}; got {value!r}')
    if isinstance(value, float) and not math.isfinite(value):
        raise UserError(f'{where}: non-finite number {value!r}; expected one of '
                        f'{" ".join(SET_NAMES)}')
    raise UserError(f'{where}: unknown label {value!r}; expected one of {" ".join(SET_NAMES)}')


def _rows(rules, where):
    if isinstance(rules, dict):
        names = [str(k) for k in rules]
        if sorted(names) != sorted(SET_NAMES) or len(names) != 7:
            raise UserError(f'{where}: rules must have the 7 rows {" ".join(SET_NAMES)}; '
                            f'got {names}')
        return [(r, rules[r]) for r in SET_NAMES]
    if isinstance(rules, list):
        if len(rules) != 7:
            raise UserError(f'{where}: rules must have 7 rows (NB..PB); got {len(rules)}')
        return list(zip(SET_NAMES, rules))
    raise UserError(f'{where}: rules must be a mapping of the 7 rows NB..PB to 7 labels '
                    f'each; got {type(rules).__name__}')


def parse_rule_table(data, where='rules'):
    """
    Validate the parsed YAML of a rule file; return the (7, 7) table of set indices.

    Parameters
    ----------
    data : dict
        ``{'rules': {row label: [7 labels]}, 'columns': [...], 'name': ...}``; ``rules``
        may also be a list of 7 rows.
    where : str
        How error messages name the source (a file name).

    """
    if not isinstance(data, dict) or 'rules' not in data:
        raise UserError(f'{where}: a rule file needs a "rules" mapping (rows NB..PB); '
                        f'print one with `puma-fuzzy-ctc rules --mode flc --yaml`')
    unknown = sorted(set(map(str, data)) - {'name', 'columns', 'rules'})
    if unknown:
        raise UserError(f'{where}: unknown keys {unknown}; expected name, columns, rules')
    columns = data.get('columns', list(SET_NAMES))
    if not isinstance(columns, (list, tuple)):
        raise UserError(f'{where}: columns must be a list of the 7 labels '
                        f'{list(SET_NAMES)} in that order; got {columns!r}')
    if list(columns) != list(SET_NAMES):
        raise UserError(f'{where}: columns must be {list(SET_NAMES)} in that order; '
                        f'got {columns!r}')
    table = np.zeros((7, 7), dtype=np.int64)
    for i, (row_name, row) in enumerate(_rows(data['rules'], where)):
        if not isinstance(row, list) or len(row) != 7:
            n = len(row) if isinstance(row, list) else type(row).__name__
            raise UserError(f'{where}: row {row_name} must list 7 labels (columns NB..PB); '
                            f'got {n}')
        for j, value in enumerate(row):
            table[i, j] = _label_index(value, f'{where}: row {row_name}, column {SET_NAMES[j]}')
    return table


def load_rule_table(path):
    """
    Read and validate a rule file; return the (7, 7) int table of set indices.

    Raises
    ------
    UserError
        Unreadable file, invalid YAML, wrong shape, unknown label or non-finite number
        (one line naming the file and, for an entry, its row and column).

    """
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise UserError(f'cannot read rule file {str(path)!r}: {exc.strerror}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise UserError(yaml_problem(f'rule file {str(path)!r}', exc)) from None
    return parse_rule_table(data, where=f'rule file {str(path)!r}')


def resolve_rules(rules, mode):
    """
    Return the rule table a controller of ``mode`` uses.

    Parameters
    ----------
    rules : None, str, Path or array_like, shape (7, 7)
        ``None``: the mode's default table; a table name (``flc``/``standard``,
        ``lyapunov``); a rule-file path; or a table of set indices (0..6) or labels.
    mode : str
        The controller's mode (whose table ``None`` stands for).

    """
    if rules is None:
        return rule_table_for(mode)
    if isinstance(rules, str) and rules in RULE_TABLE_NAMES:
        return lyapunov_table() if rules == 'lyapunov' else standard_table()
    if isinstance(rules, (str, Path)):
        return load_rule_table(rules)
    return rule_table(rules)

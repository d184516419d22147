"""
PUMA-560 parameter sets: nominal constants, their +/- ranges, seeded draws.

A parameter vector holds, in this order, the inertial constants I1..I23, the reflected
motor inertias Im1..Im6 and the gravity constants g1..g5 (34 values; see `PARAM_NAMES`).
Sets are read from YAML files in the package's ``config/`` directory
(``params_<name>.yaml``) or from any YAML path with the same layout.
"""

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from puma_fuzzy_ctc.resources import config_dir
from puma_fuzzy_ctc.errors import UserError, yaml_problem

__all__ = ['PARAM_NAMES', 'N_PARAMS', 'DEFAULT_SET', 'ParameterSet', 'load_parameter_set',
           'available_sets', 'as_param_array']

PARAM_NAMES = tuple([f'I{k}' for k in range(1, 24)] + [f'Im{k}' for k in range(1, 7)]
                    + [f'g{k}' for k in range(1, 6)])
N_PARAMS = len(PARAM_NAMES)
DEFAULT_SET = 'armstrong1986'


@dataclass(frozen=True)
class ParameterSet:
    """
    Nominal values and symmetric uncertainty ranges of the 34 constants.

    Attributes
    ----------
    name : str
        Short name (``armstrong1986``, ``seed_appendix``, or the YAML's own name).
    values : ndarray, shape (34,)
        Nominal constants in `PARAM_NAMES` order.
    ranges : ndarray, shape (34,)
        Half-widths of the uncertainty intervals (``value +/- range``), non-negative.
    source : str
        Where the set was read from.

    """

    name: str
    values: np.ndarray
    ranges: np.ndarray
    source: str = ''

    def validate(self):
        """Raise ValueError unless shapes, finiteness and signs are right."""
        for label, arr in (('values', self.values), ('ranges', self.ranges)):
            if np.shape(arr) != (N_PARAMS,):
                raise UserError(f'parameter set {self.name!r}: {label} must have shape '
                                f'({N_PARAMS},); got {np.shape(arr)}')
            if not np.all(np.isfinite(arr)):
                raise UserError(f'parameter set {self.name!r}: {label} must be finite')
        if np.any(self.ranges < 0):
            bad = [n for n, r in zip(PARAM_NAMES, self.ranges) if r < 0]
            raise UserError(f'parameter set {self.name!r}: negative uncertainty for {bad}')
        return self

    def as_dict(self):
        """Return ``{name: [value, range]}`` in `PARAM_NAMES` order (for YAML/JSON)."""
        return {n: [float(v), float(r)]
                for n, v, r in zip(PARAM_NAMES, self.values, self.ranges)}

    def sample(self, seed, n=None):
        """
        Draw constants uniformly within ``values +/- ranges``.

        Parameters
        ----------
        seed : int or numpy.random.Generator
            Seed of the draw (the same seed gives the same draw).
        n : int, optional
            Number of draws. ``None`` gives one vector of shape (34,); an int gives a
            batch of shape (n, 34), which `Puma560` accepts as batched parameters.

        Returns
        -------
        ndarray, shape (34,) or (n, 34)

        """
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        size = (N_PARAMS,) if n is None else (int(n), N_PARAMS)
        unit = rng.uniform(-1.0, 1.0, size=size)
        return self.values + unit * self.ranges

    @classmethod
    def from_mapping(cls, name, constants, source=''):
        """Build a set from ``{constant: [value, range]}`` (or ``{constant: value}``)."""
        if not isinstance(constants, dict):
            raise UserError(f'parameter set {name!r}: "constants" must be a mapping of '
                            f'constant names to [value, range]')
        unknown = sorted(set(constants) - set(PARAM_NAMES), key=str)
        if unknown:
            raise UserError(f'parameter set {name!r}: unknown constants {unknown}; '
                            f'expected names from {PARAM_NAMES[0]}..{PARAM_NAMES[-1]}')
        missing = [n for n in PARAM_NAMES if n not in constants]
        if missing:
            raise UserError(f'parameter set {name!r}: missing constants {missing}')
        values, ranges = np.empty(N_PARAMS), np.empty(N_PARAMS)
        for k, key in enumerate(PARAM_NAMES):
            entry = constants[key]
            if _is_number(entry):
                entry = [entry, 0.0]
            if (not isinstance(entry, (list, tuple)) or len(entry) != 2
                    or not all(_is_number(x) for x in entry)):
                raise UserError(f'parameter set {name!r}: constant {key} must be a number '
                                f'or [value, range]; got {entry!r}')
            values[k], ranges[k] = float(entry[0]), float(entry[1])
        return cls(str(name), values, ranges, str(source)).validate()


def _is_number(x):
    """Tell real numbers from bools and strings (YAML's yes/no, quoted text)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def available_sets():
    """Names of the parameter sets shipped in ``config/``."""
    return sorted(p.stem[len('params_'):] for p in config_dir().glob('params_*.yaml'))


def load_parameter_set(name_or_path=DEFAULT_SET):
    """
    Load a parameter set by name (``armstrong1986``, ``seed_appendix``) or YAML path.

    Raises
    ------
    ValueError
        If the name is unknown, the file is not a parameter set, or constants are
        unknown, missing or not numbers.

    """
    if isinstance(name_or_path, ParameterSet):
        return name_or_path
    text = str(name_or_path)
    path = Path(text)
    if not (text.endswith(('.yaml', '.yml')) or path.is_file()):
        path = config_dir() / f'params_{text}.yaml'
        if not path.is_file():
            raise UserError(f'unknown parameter set {text!r}; choose one of '
                            f'{available_sets()} or give a YAML path')
    try:
        stamp = path.stat().st_mtime_ns
    except OSError as exc:
        raise UserError(f'cannot read parameter set {str(path)!r}: {exc.strerror}') from None
    return _load_file(str(path.resolve()), stamp)


@functools.lru_cache(maxsize=32)
def _load_file(path_text, stamp):
    """Parse a parameter-set YAML once per (path, modification time)."""
    path = Path(path_text)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise UserError(f'cannot read parameter set {str(path)!r}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise UserError(yaml_problem(f'parameter set {str(path)!r}', exc)) from None
    if not isinstance(data, dict) or 'constants' not in data:
        raise UserError(f'{str(path)!r} is not a parameter set: it needs a "constants" '
                        f'mapping of I1..I23, Im1..Im6, g1..g5 to [value, range]')
    pset = ParameterSet.from_mapping(data.get('name', path.stem), data['constants'],
                                     source=str(path))
    # cached and shared: make the arrays read-only so no caller can change the cache
    pset.values.flags.writeable = False
    pset.ranges.flags.writeable = False
    return pset


def as_param_array(params):
    """Convert any accepted parameter description to an array of shape (..., 34)."""
    if params is None:
        return load_parameter_set(DEFAULT_SET).values.copy()
    if isinstance(params, ParameterSet):
        return params.values.copy()
    if isinstance(params, (str, Path)):
        return load_parameter_set(params).values.copy()
    if isinstance(params, dict):
        return ParameterSet.from_mapping('custom', params).values.copy()
    arr = np.asarray(params, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != N_PARAMS:
        raise UserError(f'params must have shape (..., {N_PARAMS}) in PARAM_NAMES order; '
                        f'got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise UserError('params contains NaN or infinite values')
    # always a copy: a controller or plant must never share memory with the caller's draw
    return np.array(arr, dtype=float, order='C', copy=True)

"""
One ROS parameter (`ParamSpec`) and the base class of the nodes' configs (`SchemaConfig`).

No rclpy here: the schema is part of the core, and the CLI, the params file and the nodes
validate through it. `puma_fuzzy_ctc.graph.schema` has the nodes' configs.
"""

import math
import re
from dataclasses import dataclass
from typing import ClassVar

from puma_fuzzy_ctc.errors import UserError

__all__ = ['ParamSpec', 'SchemaConfig', 'check_joints', 'check_ros_name']


@dataclass(frozen=True)
class ParamSpec:
    """
    One ROS parameter of a node.

    Attributes
    ----------
    name : str
        Parameter name (dots for nested names, as in a ROS params file).
    default : bool, int, float, str, or tuple of float / str
        Default value; its type is the parameter's type (a tuple is an array).
    description : str
    choices : tuple of str
        Allowed values of a string parameter (empty: any).
    low, high : float, optional
        Inclusive range of a number (or of every element of a number array).
    length : int, optional
        Required length of an array.
    read_only : bool
        Fixed at start-up (changing it needs a restart).
    element : str, optional
        ``'int'`` for an integer array (its default may be empty); a single integer is
        accepted for it too (``cpu_affinity: 1``).

    """

    name: str
    default: object
    description: str
    choices: tuple = ()
    low: float = None
    high: float = None
    length: int = None
    read_only: bool = False
    element: str = None

    @property
    def kind(self):
        """One of 'bool', 'int', 'float', 'str', 'float[]', 'str[]', 'int[]'."""
        if self.element == 'int':
            return 'int[]'
        d = self.default
        if isinstance(d, bool):
            return 'bool'
        if isinstance(d, int):
            return 'int'
        if isinstance(d, float):
            return 'float'
        if isinstance(d, str):
            return 'str'
        if isinstance(d, tuple) and d and all(isinstance(x, str) for x in d):
            return 'str[]'
        return 'float[]'

    def check(self, value):
        """
        Convert ``value`` to this parameter's type and check it; return the value.

        Raises
        ------
        ValueError
            Naming the parameter, the value and what is accepted.

        """
        kind = self.kind
        try:
            if kind == 'bool':
                if not isinstance(value, bool):
                    raise TypeError
            elif kind == 'int':
                if isinstance(value, bool) or int(value) != value:
                    raise TypeError
                value = int(value)
            elif kind == 'float':
                if isinstance(value, bool):
                    raise TypeError
                value = float(value)
            elif kind == 'str':
                if not isinstance(value, str):
                    raise TypeError
            elif kind == 'str[]':
                value = tuple(value)
                if not all(isinstance(x, str) for x in value):
                    raise TypeError
            elif kind == 'int[]':
                # an empty list in a params file comes as no value at all
                value = (() if value is None else (value,) if isinstance(value, int)
                         else tuple(value))
                if any(isinstance(x, bool) or int(x) != x for x in value):
                    raise TypeError
                value = tuple(int(x) for x in value)
            else:
                value = tuple(float(x) for x in value)
        except (TypeError, ValueError):
            raise UserError(f'parameter {self.name!r} must be of type {kind}; '
                            f'got {value!r}') from None
        if self.choices and value not in self.choices:
            raise UserError(f'parameter {self.name!r} must be one of '
                            f'{", ".join(self.choices)}; got {value!r}')
        if self.length is not None and len(value) != self.length:
            raise UserError(f'parameter {self.name!r} needs {self.length} values; '
                            f'got {len(value)}')
        numbers = (value if kind in ('float[]', 'int[]') else
                   (value,) if kind in ('int', 'float') else ())
        for x in numbers:
            if not math.isfinite(x):
                raise UserError(f'parameter {self.name!r} must be finite; got {value!r}')
            if ((self.low is not None and x < self.low)
                    or (self.high is not None and x > self.high)):
                raise UserError(f'parameter {self.name!r} must be within '
                                f'[{self.low}, {self.high}]; got {value!r}')
        return value


def check_joints(joints):
    """Refuse a ``joints`` value that does not name 3 distinct joints."""
    if len(set(joints)) != 3 or not all(joints):
        raise UserError(f'parameter \'joints\' must name 3 distinct joints; got '
                        f'{list(joints)!r}')


def check_ros_name(name, parameter='effort_controller'):
    """Refuse a ``parameter`` value that is not a relative ROS name."""
    if not re.fullmatch(r'[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*', name):
        raise UserError(f'parameter {parameter!r} must be a ROS name (letters, '
                        f'digits, _ and /, not starting with a digit); got {name!r}')


class SchemaConfig:
    """Shared behaviour: building from ROS parameter values, validation, export."""

    PARAMETERS: ClassVar[tuple] = ()

    def check_needs(self, name, value, other, needed):
        """Refuse parameter ``name`` = ``value`` unless parameter ``other`` is ``needed``."""
        if getattr(self, name) == value and getattr(self, other) != needed:
            raise UserError(f'parameter {name!r} {value} needs {other} {needed}; got '
                            f'{getattr(self, other)!r}')

    @classmethod
    def spec(cls, name):
        """Return the `ParamSpec` called ``name``."""
        for p in cls.PARAMETERS:
            if p.name == name:
                return p
        raise KeyError(name)

    @classmethod
    def defaults(cls):
        """``{name: default}`` of every parameter."""
        return {p.name: p.default for p in cls.PARAMETERS}

    @classmethod
    def from_parameters(cls, values=None):
        """Build and validate a config from ``{name: value}`` (missing names: defaults)."""
        values = dict(values or {})
        unknown = sorted(set(values) - {p.name for p in cls.PARAMETERS})
        if unknown:
            raise UserError(f'unknown parameters {unknown}; known: '
                            f'{sorted(p.name for p in cls.PARAMETERS)}')
        checked = {p.name: p.check(values.get(p.name, p.default)) for p in cls.PARAMETERS}
        return cls._build(checked).validate()

    def to_parameters(self):
        """``{name: value}`` of every parameter (the inverse of `from_parameters`)."""
        return {p.name: getattr(self, p.name.replace('.', '_')) for p in self.PARAMETERS}

    @classmethod
    def _build(cls, checked):
        return cls(**{k.replace('.', '_'): v for k, v in checked.items()})

    def validate(self):
        """Check every field against the schema and the cross-field rules; return self."""
        for p in self.PARAMETERS:
            p.check(getattr(self, p.name.replace('.', '_')))
        self._validate_more()
        return self

    def _validate_more(self):
        pass

    def with_changes(self, changes):
        """Return a validated copy with ``{name: value}`` changed (the runtime-update path)."""
        values = self.to_parameters()
        values.update(changes)
        return type(self).from_parameters(values)

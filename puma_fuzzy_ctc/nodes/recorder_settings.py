"""
The recorder's parameters, declared and checked: `RecorderSettings.declare`.

Apart from `puma_fuzzy_ctc.nodes.recorder` so that what a recorder accepts reads in one
place. Every bad value is a one-line `BagError` naming the parameter and what it takes,
raised before the bag directory is created. The names are
`puma_fuzzy_ctc.graph.params_file.RECORDER_PARAMETERS` (tested).
"""

import time
from dataclasses import dataclass

from rclpy.exceptions import ParameterException

from puma_fuzzy_ctc.bags import DEFAULT_TOPICS, BagError
from puma_fuzzy_ctc.graph.schema import EXECUTORS
from puma_fuzzy_ctc.nodes.parameters import _short
from puma_fuzzy_ctc.wire import DISPLAY_RATE_HZ

__all__ = ['RecorderSettings']


def _declare(node, name, default):
    """Declare a parameter and return its value; a wrong type is a one-line BagError."""
    try:
        return node.declare_parameter(name, default).value
    except ParameterException as exc:
        raise BagError(_short(exc, name)) from None


@dataclass(frozen=True)
class RecorderSettings:
    """
    What the recorder does, from its parameters (docs/bags.md).

    ``output`` the new bag directory (default ``bag_<date>_<time>``), ``topics`` the names
    to record (relative names unresolved), ``discover`` whether topics that appear later
    are recorded too, ``flush_period`` (s; 0: no periodic flush), ``qos_depth`` of every
    subscription, ``executor`` (`graph.schema.EXECUTORS`), ``controller_node`` whose
    parameters are stored (empty: none), ``display_rate_hz`` of the display streams (0:
    none) and ``progress_every`` (steps between lockstep progress reports; 0: none).
    """

    output: str
    topics: tuple
    discover: bool
    flush_period: float
    qos_depth: int
    executor: str
    controller_node: str
    display_rate_hz: float
    progress_every: int

    @classmethod
    def declare(cls, node):
        """Declare the parameters on ``node`` and return them checked (else BagError)."""
        output = _declare(node, 'output', '') or time.strftime('bag_%Y%m%d_%H%M%S')
        topics = tuple(_declare(node, 'topics', list(DEFAULT_TOPICS)))
        discover = bool(_declare(node, 'discover', False))
        flush = float(_declare(node, 'flush_period', 0.2))
        depth = int(_declare(node, 'qos_depth', 1000))
        if depth < 1:
            raise BagError(f"parameter 'qos_depth' must be at least 1; got {depth}")
        executor = _declare(node, 'executor', 'events')
        if executor not in EXECUTORS:
            raise BagError(f"parameter 'executor' must be one of {', '.join(EXECUTORS)}; "
                           f'got {executor!r}')
        target = _declare(node, 'controller_node', 'controller')
        rate = float(_declare(node, 'display_rate_hz', DISPLAY_RATE_HZ))
        if not rate >= 0:   # a NaN too
            raise BagError(f"parameter 'display_rate_hz' must be at least 0 (0: no display "
                           f'streams); got {rate:g}')
        every = _declare(node, 'progress_every', 20)
        if not isinstance(every, int) or every < 0:
            raise BagError(f"parameter 'progress_every' must be an integer of at least 0 "
                           f'(0: no progress reports); got {every!r}')
        return cls(output, topics, discover, flush, depth, executor, target, rate, every)

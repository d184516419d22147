"""
Helpers shared by the node shells, re-exported from their modules.

`puma_fuzzy_ctc.nodes.parameters` (schema parameters, `ConfiguredNode`, `StartupError`),
`puma_fuzzy_ctc.nodes.managed` (lifecycle nodes), `puma_fuzzy_ctc.nodes.qos`,
`puma_fuzzy_ctc.nodes.spin` (executors, ``main_for``), `puma_fuzzy_ctc.nodes.convert`
(messages), `puma_fuzzy_ctc.nodes.histogram` and `puma_fuzzy_ctc.nodes.throttle`. Nothing
here does model or control math.
"""

from puma_fuzzy_ctc.nodes.convert import (diagnostic_array, hardware_id,
                                          reference_to_trajectory, stamp_ns,
                                          trajectory_to_reference)
from puma_fuzzy_ctc.nodes.histogram import Histogram
from puma_fuzzy_ctc.nodes.parameters import ConfiguredNode, StartupError
from puma_fuzzy_ctc.nodes.qos import latched_qos, latest_qos, realtime_qos, trajectory_qos
from puma_fuzzy_ctc.nodes.spin import main_for, make_executor
from puma_fuzzy_ctc.nodes.throttle import Throttle

__all__ = ['ConfiguredNode', 'StartupError', 'main_for', 'make_executor',
           'trajectory_qos', 'realtime_qos', 'latest_qos', 'latched_qos',
           'reference_to_trajectory', 'trajectory_to_reference', 'Histogram',
           'stamp_ns', 'diagnostic_array', 'hardware_id', 'Throttle']

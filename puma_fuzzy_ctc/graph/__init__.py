"""
The ROS graph: what the nodes accept and how a run of them is started.

Importing it needs no ROS: only `monitor`, the launcher's own node, uses rclpy, and it
imports rclpy inside its methods (the one place outside ``nodes/`` and ``benchmarks/``
that does; docs/architecture.md).

- `schema`: every node parameter once (`PlantConfig`, `ControllerConfig`, `ReferenceConfig`,
  frozen dataclasses with ``validate()``), from which the nodes declare their ROS
  parameters and which the command line and ``config/puma_fuzzy_ctc.yaml`` use too;
  `param_spec` holds the `ParamSpec` record and the shared checks.
- `launcher`: a run's graph (`Graph`, `run_graph`, `RunOutcome`): starts the node
  processes in order, drives their lifecycle transitions, watches them, stops them.
- `monitor`: the launcher's own ROS node (`GraphMonitor`, the base of `Graph`): the
  diagnostics it keeps, the watch for another graph, the connection and lifecycle waits.
- `params_file`: a ROS params file checked (YAML, layout, parameter names) before any node
  starts.
- `processes`: OS and process utilities (command lines of the executables, the ROS
  environment, spawning, stopping with SIGINT/SIGTERM/SIGKILL, CPU accounting, deadlines,
  whether an output directory or file can be written).
- `domain`: choosing a ROS domain a run has to itself (``ROS_DOMAIN_ID`` when set, else a
  free one by probing) and refusing one another graph uses.
"""

from puma_fuzzy_ctc.graph.launcher import Graph, NodeSpec, RunOutcome, run_graph
from puma_fuzzy_ctc.graph.param_spec import ParamSpec
from puma_fuzzy_ctc.graph.schema import (CLOCKS, EXECUTORS, ControllerConfig, PlantConfig,
                                         ReferenceConfig)

__all__ = ['ParamSpec', 'PlantConfig', 'ControllerConfig', 'ReferenceConfig', 'CLOCKS',
           'EXECUTORS', 'Graph', 'NodeSpec', 'RunOutcome', 'run_graph']

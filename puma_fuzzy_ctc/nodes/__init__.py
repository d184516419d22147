"""
The ROS 2 nodes: with the benchmarks and graph/monitor.py, the only modules importing rclpy.

One node per module, named as its executable (``plant``, ``controller``, ``reference``,
``recorder``; ``replayer`` for ``puma-fuzzy-ctc replay``), each with a ``main`` the console
script points at. They convert messages to arrays and back, hold parameters, timers and
lifecycle state, and call the core: the drive (`puma_fuzzy_ctc.simulation.drive`), the law
and the input gate (`puma_fuzzy_ctc.control`). The glue they share is one module per
concept: `parameters` (schema-declared parameters), `managed` (lifecycle nodes), `qos`,
`spin` (executors, ``main_for``), `convert` (messages), `histogram`, `realtime`
(thread priority, memory locking, CPU affinity), `ticker` (the plant's deadline thread) and
`controller_state` (the live reference/error/output stream); `_common` re-exports them for
older imports.
"""

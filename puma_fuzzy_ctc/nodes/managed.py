"""
Managed (lifecycle) nodes: the plant and the controller, as ros2_control's controllers are.

`ManagedNode` is an ``rclpy.lifecycle.LifecycleNode`` whose parameters come from the schema
(`SchemaParameters`). The standard lifecycle services (``~/change_state``,
``~/get_state``, ``~/get_available_states``, ``~/get_available_transitions``,
``~/get_transition_graph``) drive four hooks that subclasses implement:

- ``configure()``: re-read the parameters (read-only ones included: they are settable in the
  unconfigured state), build the model, load the compiled kernels, create the topics;
  a `ValueError` (a `UserError`) refuses the transition with its message logged.
- ``activate()``: start commanding or stepping; return a reason string to refuse (the plant
  refuses until its start condition holds) or None.
- ``deactivate()``: stop; called also when an active node shuts down or fails.
- ``cleanup()``: destroy what ``configure()`` created.

After ``configure()`` the realtime options (``thread_priority``, ``lock_memory``,
``cpu_affinity``, ``realtime_scope``; `puma_fuzzy_ctc.nodes.realtime`) are applied, and
what is in force is ``self.realtime`` (the diagnostics report it).

rclpy has no lifecycle subscription or timer, so the subclasses gate their callbacks by
hand on ``self.active``. With ``autostart`` (the default for a standalone start) the node
configures and activates itself once built, so ``ros2 run`` just works; with
``autostart: false`` and ``configure_at_start`` it configures itself and stays inactive, so
that one ``activate`` by a person starts it (the hardware profile's controller).
"""

import traceback

from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from puma_fuzzy_ctc.nodes.parameters import SchemaParameters, StartupError
from puma_fuzzy_ctc.nodes.realtime import apply_realtime

__all__ = ['ManagedNode', 'TransitionCallbackReturn']

_OK = TransitionCallbackReturn.SUCCESS
_FAIL = TransitionCallbackReturn.FAILURE


class ManagedNode(SchemaParameters, LifecycleNode):
    """A lifecycle node with schema parameters and configure/activate/... hooks."""

    def __init__(self, name, **kwargs):
        LifecycleNode.__init__(self, name, **kwargs)
        self.active = False
        self.configured = False
        self.failure = None        # why the last transition was refused
        self._starting = False     # inside start_lifecycle's configure
        self.realtime = {'realtime': 'SCHED_OTHER (not configured)', 'memory_locked': False,
                         'cpu_affinity': 'any'}
        self.declare_schema(configure_time=True)
        # rclpy 7.1 raises out of the executor (the process dies) when ~/change_state asks
        # for a transition the current state lacks: refuse those here instead
        self._change_state = self._service_change_state.callback
        self._service_change_state.callback = self._on_change_state

    def destroy_node(self):
        """
        Clean up if still configured, destroy the node, then its lifecycle state machine.

        rclpy 7.1's LifecycleNode leaves the state machine to the garbage collector, and
        while it, or a handle that configure made outside the node's lists, lives, the
        node's handle and with it the DDS participant stay: a process that ends without
        the interpreter's teardown (after a signal, `main_for`) then leaves the
        participant's shared-memory segment behind in /dev/shm.
        """
        if self.configured:  # after close(): the final holds went out (reliable readers acked)
            self.cleanup()     # destroys the handles no executor tracks (the polled reader)
            self.configured = False
        super().destroy_node()
        self._state_machine.destroy_when_not_in_use()

    # -- hooks (override) ------------------------------------------------------------------
    def configure(self):
        """Build what the node needs from ``self.config`` (raise ValueError to refuse)."""

    def activate(self):
        """Start; return None, or a reason (str) to stay inactive."""

    def deactivate(self):
        """Stop (the node stays configured)."""

    def cleanup(self):
        """Destroy what `configure` created."""

    def _on_change_state(self, request, response):
        t = request.transition
        if not any((d[1] == t.label) if t.label else (d[0] == t.id)
                   for d in self._state_machine.available_transitions):
            self.get_logger().warning(
                f'refused transition {t.label or t.id}: not available in state '
                f'{self.lifecycle_state()}', throttle_duration_sec=1.0)
            response.success = False
            return response
        return self._change_state(request, response)

    # -- state -----------------------------------------------------------------------------
    def lifecycle_state(self):
        """Return the label of the current lifecycle state (``'active'``, ...)."""
        return self._state_machine.current_state[1]

    def parameters_locked(self):
        """Read-only parameters are fixed while configured (inactive or active)."""
        return self.configured

    def start_lifecycle(self):
        """
        Configure (``autostart`` or ``configure_at_start``), then activate (``autostart``).

        Called once, at the process's start.

        Raises
        ------
        StartupError
            The configure at start was refused (the reason in one line).

        """
        autostart = self.config.autostart
        if not (autostart or self.config.configure_at_start):
            self.get_logger().info('unconfigured; waiting for the configure transition')
            return
        self._starting = True
        try:
            if self.trigger_configure() != _OK:
                raise StartupError(self.failure or 'configure failed')
        finally:
            self._starting = False
        if autostart:
            self.autostart_activate()
        else:
            self.get_logger().info(
                f'inactive; waiting for the activate transition (ros2 lifecycle set '
                f'{self.get_fully_qualified_name()} activate)')

    def autostart_activate(self):
        """Activate after an autostart configure (the plant waits for its condition)."""
        if self.trigger_activate() != _OK:
            self.get_logger().warning(f'autostart: not activated: {self.failure}')

    # -- lifecycle callbacks -----------------------------------------------------------------
    def on_configure(self, state):
        """Re-read every parameter, then `configure`."""
        try:
            self.config = self.read_config()
            self.configure()
            c = self.config  # after the kernels are loaded: compiling under FIFO holds a core
            self.realtime = apply_realtime(c.thread_priority, c.lock_memory, c.cpu_affinity,
                                           c.realtime_scope, self.get_logger())
            self.get_logger().info('realtime: ' + ', '.join(
                f'{k} {v}' for k, v in self.realtime.items()))
        except ValueError as exc:
            self.failure = str(exc)
            if not self._starting:  # at start-up main_for prints it, as one line
                self.get_logger().error(f'configure refused: {exc}')
            self.cleanup()
            return _FAIL
        except Exception:  # a bug: its traceback, which rclpy would swallow
            self.failure = 'configure raised (a bug; traceback logged)'
            self.get_logger().error('configure raised:\n' + traceback.format_exc())
            raise
        self.configured = True
        self.failure = None
        self.get_logger().info('configured')
        return _OK

    def on_activate(self, state):
        """`activate`, unless it gives a reason to stay inactive."""
        reason = self.activate()
        if reason:
            self.failure = reason
            self.get_logger().info(f'not activated: {reason}', throttle_duration_sec=1.0)
            return _FAIL
        self.active = True
        self.failure = None
        self.get_logger().info('active')
        return _OK

    def on_deactivate(self, state):
        """Stop (`deactivate`)."""
        self.active = False
        self.deactivate()
        self.get_logger().info('inactive')
        return _OK

    def on_cleanup(self, state):
        """Destroy the configured entities (`cleanup`)."""
        self.cleanup()
        self.configured = False
        self.get_logger().info('unconfigured')
        return _OK

    def on_shutdown(self, state):
        """Finalize: an active node deactivates first (its last command goes out)."""
        if self.active:
            self.active = False
            self.deactivate()
        return _OK

    def on_error(self, state):
        """Recover from a transition that raised: stop, clean up, back to unconfigured."""
        if self.active:
            self.active = False
            self.deactivate()
        self.cleanup()
        self.configured = False
        return _OK

    def close(self, timeout=0.5):
        """
        Before exit: shut down (an active node deactivates), wait for acknowledgements.

        Only reliable subscribers acknowledge; a best-effort reader (a
        JointGroupEffortController's) acknowledges nothing, which is why the controller
        sends its final hold several times (nodes/controller.py, `HOLD_REPEATS`).
        """
        if self.lifecycle_state() != 'finalized':
            self.trigger_shutdown()
        self.wait_acknowledged(timeout)

"""
Process main loop of a node: executor choice, signal handling, start-up errors, clean exit.

Two quirks of rclpy 7.1's ``EventsExecutor`` shaped it (docs/ros.md): its ``spin()`` did
not serve a steady-clock timer and did not return on SIGINT or SIGTERM, so the loop is
``spin_once(timeout_sec=0.1)`` with our own signal handlers setting a flag.
"""

import os
import signal
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.exceptions import ParameterException
from rclpy.signals import SignalHandlerOptions

from puma_fuzzy_ctc.nodes.parameters import StartupError, _short

__all__ = ['make_executor', 'main_for']


def make_executor(kind):
    """Return an executor of ``kind`` ('events' or 'single_threaded')."""
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return SingleThreadedExecutor()


class _StopFlag:
    """
    SIGINT/SIGTERM set a flag that the spin loop checks; rclpy's own handlers are off.

    With rclpy's handlers the context is shut down under the executor's feet, and a 1 kHz
    timer callback then fails to publish; with this flag the loop ends between callbacks,
    and the node is destroyed before the context.
    """

    def __init__(self):
        self.raised = None
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum, frame):
        self.raised = signum


def _spin(executor, stop):
    # EventsExecutor.spin() (rclpy 7.1) neither serves steady-clock timers nor returns on
    # a signal; spin_once in a loop does both, and the 0.1 s timeout bounds the stop
    # latency of an idle node (see docs/ros.md).
    while stop.raised is None and rclpy.ok():
        executor.spin_once(timeout_sec=0.1)


def main_for(node_class, executable, args=None):
    """
    Run ``node_class`` until SIGINT/SIGTERM; return the process exit code.

    A managed node's ``start_lifecycle()`` runs once it is built (autostart: configure, activate).
    A `StartupError` (bad parameters, a failed autostart configure) prints one line naming
    the node and the problem and returns 2; SIGINT, SIGTERM and external shutdown return 0
    (after a signal the process ends there, without the interpreter's teardown); the node's
    ``close()`` runs always.
    """
    rclpy.init(args=sys.argv if args is None else args,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = _StopFlag()
    node = executor = None
    code = 0
    try:
        node = node_class()
        start = getattr(node, 'start_lifecycle', None)
        if start is not None:
            start()
        executor = make_executor(node.config.executor)
        executor.add_node(node)
        _spin(executor, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except StartupError as exc:
        print(f'{executable}: error: {exc}', file=sys.stderr)
        code = 2
    except ParameterException as exc:  # rclpy's own parameters (use_sim_time), in Node()
        print(f'{executable}: error: {_short(exc, str(exc).rsplit(": ", 1)[-1])}',
              file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
        rclpy.get_default_context().destroy()
    if stop.raised is not None:
        # stopped by a signal, everything closed and rclpy's logging finished: skip the
        # interpreter's teardown, which (numba, llvmlite) took 0.4-1.2 s on a loaded machine,
        # so that SIGINT ends a node within a second (issue 13, item 6)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code

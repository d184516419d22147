"""
The ``plant`` node's message side: commands in, figures, /diagnostics and the URDF out.

A mixin of `puma_fuzzy_ctc.nodes.plant.PlantNode`, apart so that the node's module keeps
the loop (configure, activate, the tick) readable. Commands are decoded here (CDR bytes,
`puma_fuzzy_ctc.bags.codec`) and handed to the command watch
(`puma_fuzzy_ctc.simulation.command_watch`), which decides; the figures read the node's
counters (``n``, the watch's, the drive's events) and histograms (``h``); the round trips
pair a command's stamp tag with the publication time of the state it names.
"""

import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus
from std_msgs.msg import String

from puma_fuzzy_ctc.bags.codec import CdrError, decode_float64_multi_array
from puma_fuzzy_ctc.nodes.convert import diagnostic_array
from puma_fuzzy_ctc.nodes.histogram import Histogram
from puma_fuzzy_ctc.nodes.qos import latched_qos
from puma_fuzzy_ctc.nodes.throttle import Throttle
from puma_fuzzy_ctc.resources import urdf_path
from puma_fuzzy_ctc.wire import ROBOT_DESCRIPTION_TOPIC, parse_stamp_tag

__all__ = ['PlantIO', 'RING_MASK']

RING_MASK = 255
_EVENTS = ('clamped', 'stop_hits', 'holds', 'nonfinite')


class PlantIO:
    """Command intake, figures, diagnostics, round trips and the URDF of the plant node."""

    def init_io(self):
        """Create the histograms and the ring of recent states' publication times."""
        self._warn_bad_command = Throttle(1.0)
        self.h = {'period': Histogram(10_000, 20_000), 'command_age': Histogram(10_000, 20_000),
                  'rtt': Histogram(10_000, 20_000), 'probe_rtt': Histogram(10_000, 20_000),
                  'lockstep_wait': Histogram(10_000, 100_000),
                  'lockstep_step': Histogram(10_000, 100_000),
                  # the state's publish call: where the middleware can hold the tick
                  'publish': Histogram(10_000, 2_000)}
        self.reset_ring()

    def reset_ring(self):
        """Forget the recent states' publication times."""
        self._ring_stamp = [None] * (RING_MASK + 1)
        self._ring_pub = [0] * (RING_MASK + 1)

    def remember_publication(self, stamp):
        """Record when the state stamped ``stamp`` went out (the clock of DDS's receipts)."""
        k = self.n['cycles'] & RING_MASK
        self._ring_stamp[k] = stamp
        self._ring_pub[k] = time.time_ns()

    def _round_trip(self, name, tag, now):
        """Record the time from the publication of state ``tag`` to ``now``, if known."""
        if tag is None:
            return
        cycles = self.n['cycles']
        for back in range(4):  # the reply is almost always to one of the last states
            k = (cycles - back) & RING_MASK
            if self._ring_stamp[k] == tag:
                self.h[name].add(now - self._ring_pub[k])
                return

    def _publish_description(self, setting):
        """Publish the URDF on ``robot_description`` (latched), unless ``setting`` is none."""
        if setting == 'none':
            return
        try:
            path = Path(setting) if setting else urdf_path()
            text = path.read_text()
        except OSError as exc:  # FileNotFoundError included
            self.get_logger().warning(f'not publishing {ROBOT_DESCRIPTION_TOPIC}: {exc}')
            return
        pub = self.create_publisher(String, ROBOT_DESCRIPTION_TOPIC, latched_qos())
        self._entities.append((self.destroy_publisher, pub))
        pub.publish(String(data=text))
        self.get_logger().info(f'{ROBOT_DESCRIPTION_TOPIC}: {path} ({len(text)} characters)')

    def figures(self):
        """Return the timing figures since start (what its /diagnostics status reports)."""
        n = self._watch.n
        wall = 0.0
        if self._t_start is not None:
            wall = (self._t_end or time.perf_counter()) - self._t_start
        plant = self._plant
        steps = plant.steps if plant else 0
        out = {'clock': self.config.clock, 'lifecycle_state': self.lifecycle_state(),
               'command_semantics': self.config.command_semantics,
               'sim_time_s': plant.t if plant else 0.0, 'wall_time_s': wall, 'steps': steps,
               'running': self.running, 'finished': self.finished, 'diverged': self.diverged,
               **self.n, **n, **self._pace.n,
               'fresh_share': n['fresh'] / steps if steps else 0.0,
               'fresh_by_deadline_share': n['fresh_by_deadline'] / steps if steps else 0.0,
               # what the arm does now: the torque over the last tick, where it is
               'applied_effort': plant.applied.tolist() if plant else [],
               'position': plant.q.tolist() if plant else [],
               'states_paused': self._paused, **self.realtime}
        ev = plant.events if plant else dict.fromkeys(_EVENTS, 0)
        out.update(clamped_steps=ev['clamped'], limit_hits=ev['stop_hits'],
                   hold_steps=ev['holds'], nonfinite_torques=ev['nonfinite'])
        for name, hist in self.h.items():
            out.update(hist.summary(name))
        return out

    def _publish_diagnostics(self):
        fig = self.figures()
        level = DiagnosticStatus.OK
        if (fig['holds'] or fig['lockstep_timeouts'] or fig['limit_hits']
                or fig['clamped_steps'] or fig['bad_commands']):
            level = DiagnosticStatus.WARN
        if fig['diverged']:
            level = DiagnosticStatus.ERROR
        self._diag_pub.publish(diagnostic_array(
            self, 'timing', level,
            f"t={fig['sim_time_s']:.3f}s cycles={fig['cycles']} holds={fig['holds']} "
            f"overruns={fig['overruns']}", fig, 'puma560_sim', self._ros_clock.now().to_msg()))

    def _deactivate_on_fault(self):
        """Forward: a command of the wrong length deactivates, as the controller manager does."""
        if self._fault is not None and self.active:
            self.get_logger().error(f'{self._fault}: the effort controller deactivates '
                                    '(zero effort), as the controller manager does')
            self._fault = None
            self.trigger_deactivate()

    def _decode(self, raw):
        """Return (values, the stamp its label names or None) of a command's bytes."""
        try:
            data, label = decode_float64_multi_array(raw)
        except CdrError:
            return None, None
        return data, (parse_stamp_tag(label) if label is not None else None)

    def _warn_if_bad(self, before):
        if self._watch.n['bad_commands'] > before and self._warn_bad_command():
            self.get_logger().warning('ignoring a command that is not 3 finite numbers '
                                      f'({self._watch.n["bad_commands"]} so far)')

    def _on_command(self, msg):
        """Lockstep: step once the command for the last state comes (the executor's callback)."""
        if not self.active:  # rclpy has no lifecycle subscription: gated here
            self._watch.n['inactive_commands'] += 1
            return
        data, tag = self._decode(msg)
        bad = self._watch.n['bad_commands']
        watch = self._watch
        # a finished plant checks the command (counted if bad) but pairs nothing
        tau = watch.lockstep(data, tag, self._last_stamp) if self.running else watch.parse(data)
        self._warn_if_bad(bad)
        if tau is None or not self.running:
            return
        now = time.perf_counter_ns()
        self.h['lockstep_wait'].add(now - self._last_pub)
        # the recorder's pace: kept back while the bag is too far behind (_on_progress)
        if self._pace.admit(tau, self._last_stamp, now) is not None:
            self._step(tau, self._last_stamp + self._dt_ns)

    def _on_progress(self, msg):
        """Lockstep: the recorder's progress; step with a kept-back command once it may go."""
        self._pace.report(msg.sec * 1_000_000_000 + msg.nanosec)
        self._release_kept(time.perf_counter_ns())

    def _release_kept(self, now):
        """Step with the command kept back for the recorder, if it may go now."""
        tau = self._pace.release(self._last_stamp, now)
        if tau is not None and self.running:
            self._step(tau, self._last_stamp + self._dt_ns)

    def _take_command(self):
        """Realtime: take the newest command, if one came since the last tick."""
        taken = self._cmd_sub.take()
        if taken is None:
            return
        msg, info = taken
        # when DDS received it (system clock), not when this tick took it
        received = info['received_timestamp'] or time.time_ns()
        data, tag = self._decode(msg)
        bad = self._watch.n['bad_commands']
        if self._watch.offer(data, tag, received):
            self._round_trip('rtt', tag, received)
        elif self._watch.fault is not None:  # forward: the executor's timer deactivates
            self._fault, self._watch.fault = self._watch.fault, None
        self._warn_if_bad(bad)

    def _on_probe(self, msg):
        dims = msg.layout.dim
        tag = parse_stamp_tag(dims[0].label) if dims else None
        if not self._lockstep:
            self._round_trip('probe_rtt', tag, self._now())

"""
The controller's step: what it does with a joint state, and when it holds.

The controller node decodes states and encodes commands; every decision between the two is
made here, without ROS, so that it can be tested in process:

1. the **gate** (`puma_fuzzy_ctc.control.gate.StateGate`): a state that must not be used
   is refused with its reason (counted ``rejected_<reason>``), as is one for which the law
   gives a non-finite torque (``rejected_torques``: `NonFiniteTorque`, never sent);
2. the **joint map** both ways (`puma_fuzzy_ctc.control.joint_map`): driver angles to the
   model's on the way in (in the gate), model torques to the driver's signs on the way out;
3. the **reference**: sampled at the state's stamp; a trajectory stamped zero starts at
   the first state it is used for, and one whose first point is after t = 0 starts from
   that state's pose (joint_trajectory_controller's convention,
   `puma_fuzzy_ctc.control.reference.anchored`). Without one, the state is kept
   (``pending``) and answered once a trajectory comes (``without_reference``);
4. the **law** (`puma_fuzzy_ctc.control.laws.ComputedTorqueController`);
5. **resend**: a refused state is answered with the last good command (unchanged, naming
   its own state) while the last good state is younger than ``timeout_ns`` and the
   controller is not stale (``resent_commands``);
6. **stale hold** (`ControlStep.tick`, called on a timer): once no good state came for
   ``timeout_ns`` the step goes stale (``stale_events``) and asks for the gravity hold
   G(q) of the last good state, in the driver's signs and clamped to the torque limits,
   then again every ``hold_period_ns`` while stale (``hold_commands``). A hold is never
   asked for before a good state came since the last `restart`. The next good state
   resumes control (``recoveries``) with the law's torque for it: the law has no memory,
   so the first command after a hold is the one it would have sent without the stall.

Times are integer nanoseconds: ``now`` the controller's clock (ROS time, the states'
stamps), ``mono`` the monotonic clock of the timeout.
"""

from puma_fuzzy_ctc.control.gate import REASONS, StateGate
from puma_fuzzy_ctc.control.laws import NonFiniteTorque
from puma_fuzzy_ctc.control.reference import anchored

__all__ = ['ControlStep', 'SEND', 'RESEND', 'COUNTS']

#: Actions of `ControlStep.decide`: publish the new command; publish the last one again.
SEND, RESEND = 'send', 'resend'
#: The step's counters (the controller's diagnostics report them).
COUNTS = ('cycles', 'without_reference', 'rejected_states',
          *(f'rejected_{r}' for r in REASONS), 'rejected_torques', 'rejected_malformed',
          'resent_commands', 'stale_events', 'recoveries', 'hold_commands')


class ControlStep:
    """
    Gate, joint map, reference, law, resend and stale-hold policy of one controller.

    Parameters
    ----------
    law : ComputedTorqueController
        The control law (its ``limits`` clamp the hold too).
    arm : Puma560
        The law's model, for the gravity hold G(q).
    joints : sequence of str
        The controller's joints, in command order.
    max_age : float
        Seconds a state's stamp may lie behind the clock (the gate's).
    joint_map : JointMap
        Driver angles to model angles.
    timeout_ns : int
        Without a good state for this long the step goes stale and holds.
    hold_period_ns : int
        Period of the repeated hold while stale (0: no stale hold, silence).

    Attributes
    ----------
    n : dict
        Counters `COUNTS`.
    stale : bool
        No good state for ``timeout_ns`` (or none since `restart`).
    tau : tuple
        The last command decided (driver signs); ``r``, ``rd``: its reference sample.

    """

    def __init__(self, law, arm, joints, max_age, joint_map, timeout_ns, hold_period_ns):
        self.law, self.arm = law, arm
        self.gate = StateGate(joints, max_age)
        self.gate.set_joint_map(joint_map)
        self._signs = None if joint_map.is_identity else joint_map.signs
        self.timeout_ns, self.hold_period_ns = int(timeout_ns), int(hold_period_ns)
        self.n = dict.fromkeys(COUNTS, 0)
        self.reference = self.start_ns = self.pending = None
        self._anchor = False       # the reference is still to be started from a state
        self.tau = self.r = self.rd = None
        self.restart()

    def restart(self):
        """Start afresh (an activation): stale, no good state, no command to resend."""
        self.stale = True
        self.good_stamp = None     # stamp of the last good state, ns
        self.good_mono = 0         # its arrival (monotonic ns)
        self.have_cmd = False
        self._next_hold = 0

    def set_reference(self, reference, start_ns):
        """Use ``reference`` from ``start_ns`` (0 or None: the next state); return the pending."""
        self.reference, self.start_ns = reference, (start_ns or None)
        self._anchor = True
        pending, self.pending = self.pending, None
        return pending

    def driver(self, tau):
        """Return model torques ``tau`` in the driver's signs (tau_driver = sign * tau)."""
        if self._signs is None:
            return tuple(tau)
        return tuple(s * t for s, t in zip(self._signs, tau))

    def refuse(self, reason, mono):
        """Count a refused state; return `RESEND` if the last good command is to go again."""
        self.n['rejected_states'] += 1
        self.n['rejected_' + reason] += 1
        if self.have_cmd and not self.stale and mono - self.good_mono <= self.timeout_ns:
            self.n['resent_commands'] += 1
            return RESEND
        return None

    def decide(self, state, now, mono):
        """
        Decide on ``state`` (``name``, ``position``, ``velocity``, ``stamp_ns``).

        Returns (reason, action): ``reason`` a counter suffix if the state is refused (else
        None); ``action`` `SEND` (``tau`` is the new command), `RESEND` or None (nothing).
        """
        stamp = state.stamp_ns
        gate = self.gate
        reason = gate.check(state.name, state.position, state.velocity, stamp, now)
        if reason is not None:
            return reason, self.refuse(reason, mono)
        if self.reference is None:
            self.pending = state
            self.n['without_reference'] += 1
            return None, None
        if self.start_ns is None:
            self.start_ns = stamp
        if self._anchor:  # a first point after t = 0 starts from this state (anchored)
            self.reference, self._anchor = anchored(self.reference, gate.q), False
        r, rd, rdd = self.reference.at((stamp - self.start_ns) * 1e-9)
        try:
            tau = self.law.compute(gate.q, gate.qd, r, rd, rdd)
        except NonFiniteTorque:  # never published, never re-sent
            return 'torques', self.refuse('torques', mono)
        if self.stale and self.good_stamp is not None:
            self.n['recoveries'] += 1
        self.stale = False
        self.good_stamp, self.good_mono = stamp, mono
        gate.accept(stamp)
        self.tau, self.r, self.rd = self.driver(tau), r, rd
        self.have_cmd = True
        self.n['cycles'] += 1
        return None, SEND

    def hold(self):
        """Return G(q) of the last good state (driver signs, clamped), or None without one."""
        q = self.gate.q
        if q is None:
            return None
        lim = self.law.limits
        tau = [min(max(float(g), -m), m) for g, m in zip(self.arm.gravity(q), lim)]
        self.n['hold_commands'] += 1
        return self.driver(tau)

    def tick(self, mono):
        """
        Check on the timer: return the hold to publish now (driver signs), or None.

        Goes stale once the last good state is older than ``timeout_ns`` (the hold is due
        at once), then repeats the hold every ``hold_period_ns`` while stale.
        """
        if not self.stale:
            if mono - self.good_mono <= self.timeout_ns:
                return None
            self.stale = True
            self.n['stale_events'] += 1
        elif self.good_stamp is None or mono < self._next_hold:
            return None
        if not self.hold_period_ns:  # no stale hold: silence
            return None
        self._next_hold = mono + self.hold_period_ns
        return self.hold()

    def went_stale(self):
        """Whether the step is stale after a good state (the diagnostics' WARN)."""
        return self.stale and self.good_stamp is not None

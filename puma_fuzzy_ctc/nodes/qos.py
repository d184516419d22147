"""
QoS profiles of the nodes' publishers and subscriptions.

Our publishers are reliable (ros2_control's joint_state_broadcaster and the ros2 tools
offer reliable writers too); the control loop's subscriptions keep only the newest sample
and follow their publishers' reliability (`AdaptiveSubscription`), delivered by the
executor or taken by the caller (the plant's tick takes its command itself).
"""

from rclpy.exceptions import InvalidHandle
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['trajectory_qos', 'realtime_qos', 'latest_qos', 'latched_qos',
           'AdaptiveSubscription', 'PolledSubscription', 'WRITER_DEPTH']

#: History depth of the 1 kHz writers (`realtime_qos`).
WRITER_DEPTH = 100


def trajectory_qos():
    """Return the trajectory's QoS: reliable, depth 1, transient local (late joiners)."""
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def latched_qos():
    """Return the QoS of a latched topic (``robot_description``): as `trajectory_qos`."""
    return trajectory_qos()


def realtime_qos():
    """
    Return the QoS of the 1 kHz publishers (states, commands, /clock).

    Reliable, keep last `WRITER_DEPTH`. Reliable matches ros2_control's subscribers (and
    the default of every ros2 tool). The writer keeps 100 samples (0.1 s at 1 kHz) for a
    recorder that falls behind for a moment. It was 1000 until issue 12's fourth round:
    Fast DDS then did work in proportion to the history whenever a reader's
    acknowledgement came, under the writer's lock, and the plant's tick waited up to a
    millisecond in ``publish`` about twice a second (docs/benchmarks.md). With 100 the
    recorder kept every state and command in loaded realtime and lockstep runs, as with
    1000. Subscribers in the loop use `latest_qos` instead.
    """
    return QoSProfile(depth=WRITER_DEPTH, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def latest_qos(reliability=ReliabilityPolicy.RELIABLE):
    """
    Return the QoS of the control loop's subscriptions: keep last 1, volatile.

    A loop that falls behind must act on the newest state (or command), never work
    through a queue of stale ones: with a deeper queue one slow callback turns into tens of
    milliseconds of latency for every later cycle (measured: docs/ros.md).
    """
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=reliability,
                      durability=DurabilityPolicy.VOLATILE)


class PolledSubscription:
    """
    A subscription no executor sees: its owner takes the newest message when it wants one.

    rclpy has no public way to subscribe without handing the messages to an executor; this
    builds rclpy's own subscription handle on the node (the node's DDS reader, so the graph
    lists it under the node's name) and keeps it out of the node's list of subscriptions,
    which is what every executor waits on.
    """

    def __init__(self, node, msg_type, topic, qos, raw=False):
        from rclpy.impl.implementation_singleton import rclpy_implementation
        from rclpy.type_support import check_is_valid_msg_type
        check_is_valid_msg_type(msg_type)  # imports the type support the handle needs
        self.msg_type, self.raw = msg_type, raw
        with node.handle:
            self.handle = rclpy_implementation.Subscription(
                node.handle, msg_type, topic, qos.get_c_qos_profile())

    def take(self):
        """
        Return the newest ``(message, info)`` or None; info: rmw's timestamps.

        With ``raw`` the message is its serialized bytes (`puma_fuzzy_ctc.bags.codec`).
        """
        try:
            with self.handle:
                return self.handle.take_message(self.msg_type, self.raw)
        except InvalidHandle:  # destroyed meanwhile (re-created by a poll)
            return None

    def get_publisher_count(self):
        return self.handle.get_publisher_count()

    def destroy(self):
        self.handle.destroy_when_not_in_use()


class AdaptiveSubscription:
    """
    A keep-last-1 loop subscription whose reliability follows the publishers' offers.

    A reliable reader does not match a best-effort writer (a sensor-style driver), and a
    best-effort reader may lose samples from a reliable one (a lockstep run would then
    time out). So, as rosbag2's recorder does, the reader is reliable while every matched
    publisher offers reliable, and best effort as soon as one offers best effort: the
    publishers are looked up when it is created and every ``period`` seconds, and the
    subscription is re-created when the answer changes (logged once per change).

    Parameters
    ----------
    node : rclpy.node.Node
    msg_type : type
    topic : str
        Relative or absolute topic name (resolved in the node's namespace).
    callback : callable or None
        Called by the node's executor with each message; None: no executor sees the
        subscription, and `take` returns the newest message (the plant's tick thread
        takes its command this way, as ros2_control's update reads its command buffer).
    period : float
        Seconds between two looks at the publishers' QoS.
    raw : bool
        Deliver (or take) the serialized bytes instead of a message object.

    """

    def __init__(self, node, msg_type, topic, callback, period=1.0, raw=False):
        from rclpy.clock import Clock, ClockType
        self._node, self._type, self._callback, self._raw = node, msg_type, callback, raw
        self.topic = node.resolve_topic_name(topic)
        self.reliability = ReliabilityPolicy.RELIABLE
        self.subscription = self._create(self.reliability)
        self.poll()
        self._timer = node.create_timer(period, self.poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _create(self, reliability):
        if self._callback is None:
            return PolledSubscription(self._node, self._type, self.topic,
                                      latest_qos(reliability), self._raw)
        return self._node.create_subscription(self._type, self.topic, self._callback,
                                              latest_qos(reliability), raw=self._raw)

    def _destroy(self, subscription):
        if self._callback is None:
            subscription.destroy()
        else:
            self._node.destroy_subscription(subscription)

    def take(self):
        """Return the newest ``(message, info)`` not yet taken, or None (``callback`` None)."""
        return self.subscription.take()

    def offered(self):
        """Return the reliability the current publishers call for (RELIABLE if none)."""
        infos = self._node.get_publishers_info_by_topic(self.topic)
        if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos):
            return ReliabilityPolicy.BEST_EFFORT
        return ReliabilityPolicy.RELIABLE

    def poll(self):
        """Re-create the subscription if the publishers' offers call for another policy."""
        want = self.offered()
        if want == self.reliability:
            return
        old = self.subscription
        self.reliability = want
        self.subscription = self._create(want)  # a taker sees the old one or the new one
        self._destroy(old)
        self._node.get_logger().info(f'{self.topic}: subscribed {want.name.lower()}, as its '
                                     'publishers offer')

    def get_publisher_count(self):
        """Return the number of publishers matched by the subscription."""
        return self.subscription.get_publisher_count()

    def destroy(self):
        """Destroy the subscription and its poll timer."""
        self._node.destroy_timer(self._timer)
        self._destroy(self.subscription)

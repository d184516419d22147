"""
The ``foxglove_view`` node: a live view of a running graph in Foxglove, throttled for display.

A process of its own that subscribes to the graph's topics and serves them with the Foxglove
SDK's WebSocket server (protocol ``foxglove.sdk.v1``) on ``host:port`` (127.0.0.1:8765, the
app's default): open Foxglove, "Open connection", ``ws://127.0.0.1:8765``, and the layout
``config/foxglove/puma_fuzzy_ctc.json``. Channels carry the messages' CDR bytes as they
arrive (``ros2msg`` schemas from rosbags' Jazzy type store), under the names and types
foxglove_bridge would show:

- ``joint_states``, the command and the three ``controller_state`` topics: at most
  ``rate_hz`` (50) messages per second each (the first of each period is passed, the rest
  dropped here);
- ``/tf``: the moving links' transforms (`puma_fuzzy_ctc.bags.tf`) of every passed state,
  stamped with its stamp; ``/tf_static``, ``robot_description`` and the reference trajectory
  (all latched) are sent again every second and whenever a client subscribes;
- ``/diagnostics``: every message (a few per second).

Nothing here is on the 1 kHz path: the plant and the controller do not know this node; its
subscriptions are best effort, depth 1, so it never holds a writer back. The states and
commands come from the recorder's 50 Hz copies (``display/...``,
`puma_fuzzy_ctc.nodes.display_relay`) while those have a publisher, so that the view adds
no reader to the 1 kHz streams (each reader costs their writer a delivery per message);
without a recorder (after `RELAY_GRACE_S`, discovery's time) it subscribes to the streams
themselves, and it follows the relay's coming and going every second. ``source: direct``
always takes the streams. The URDF is the received ``robot_description``, else the
package's. Parameters: ``port``, ``host``, ``rate_hz``, ``source`` (``auto``, ``direct``).
The SDK (``foxglove-sdk``) is imported only here.
"""

import sys
import threading
import time
from types import SimpleNamespace

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.nodes.parameters import StartupError
from puma_fuzzy_ctc.nodes.convert import message_class
from puma_fuzzy_ctc.nodes.spin import main_for
from puma_fuzzy_ctc.nodes.throttle import Throttle
from puma_fuzzy_ctc.wire import (COMMAND_TOPIC, CONTROLLER_STATE_TOPICS, DIAGNOSTICS_TOPIC,
                                 DISPLAY_TOPICS, ROBOT_DESCRIPTION_TOPIC, STATE_TOPIC,
                                 TF_STATIC_TOPIC, TF_TOPIC, TF_TYPE, TOPIC_TYPES,
                                 TRAJECTORY_TOPIC, TRANSIENT_LOCAL_TOPICS)

__all__ = ['FoxgloveViewNode', 'VIEW_TOPICS', 'THROTTLED_TOPICS', 'DEFAULT_PORT',
           'DEFAULT_RATE_HZ', 'RELAY_GRACE_S', 'main']

DEFAULT_PORT = 8765
DEFAULT_RATE_HZ = 50.0
#: The graph's topics the view forwards (relative names resolve in the node's namespace).
VIEW_TOPICS = (STATE_TOPIC, COMMAND_TOPIC, *CONTROLLER_STATE_TOPICS, TRAJECTORY_TOPIC,
               ROBOT_DESCRIPTION_TOPIC, DIAGNOSTICS_TOPIC)
#: Those passed at most ``rate_hz`` times a second (the loop's 1 kHz streams).
THROTTLED_TOPICS = (STATE_TOPIC, COMMAND_TOPIC, *CONTROLLER_STATE_TOPICS)
_RESEND_S = 1.0   # latched messages are sent again this often (clients joining late)
#: Seconds the view waits for the recorder's display relay before it reads the streams.
RELAY_GRACE_S = 3.0


def _import_foxglove():
    try:
        import foxglove
    except ImportError:
        raise StartupError('the live view needs the Foxglove SDK: pip install '
                           'foxglove-sdk==0.30.3') from None
    return foxglove


def _schemas():
    from puma_fuzzy_ctc.bags.cdr import jazzy_typestore
    ts = jazzy_typestore()
    return ts, lambda msgtype: ts.generate_msgdef(msgtype, ros_version=2)[0].encode()


class FoxgloveViewNode(Node):
    """Subscribes to the graph's topics and serves them over the Foxglove WebSocket."""

    def __init__(self):
        super().__init__('foxglove_view')
        self.config = SimpleNamespace(executor='events')
        port = self._declare('port', DEFAULT_PORT)
        host = self._declare('host', '127.0.0.1')
        rate = float(self._declare('rate_hz', DEFAULT_RATE_HZ))
        source = self._declare('source', 'auto')
        if not 0 <= port <= 65535 or not rate > 0 or source not in ('auto', 'direct'):
            raise StartupError(f'port must be 0..65535, rate_hz > 0 and source auto or '
                               f'direct; got {port}, {rate:g}, {source!r}')
        foxglove = _import_foxglove()
        ts, msgdef = _schemas()
        self._ts, self._lock = ts, threading.Lock()
        self._latched = {}   # channel -> last raw message (sent again to late clients)

        def channel(topic, msgtype):
            return foxglove.Channel(topic, message_encoding='cdr', schema=foxglove.Schema(
                name=msgtype, encoding='ros2msg', data=msgdef(msgtype)))
        self._channels = {}
        for name in VIEW_TOPICS:
            topic = self.resolve_topic_name(name)
            self._channels[topic] = channel(topic, TOPIC_TYPES[name])
        self._tf = channel(TF_TOPIC, TF_TYPE)
        self._tf_static = channel(TF_STATIC_TOPIC, TF_TYPE)
        self._kin, self._urdf = None, None
        latched = [self.resolve_topic_name(t) for t in TRANSIENT_LOCAL_TOPICS]
        self._latched_topics = {TF_STATIC_TOPIC, *latched}
        self._server = self._start_server(foxglove, host, port)
        self._rate, self._subs = rate, {}   # view topic -> (source topic, subscription)
        for name in VIEW_TOPICS:
            relayed = source == 'auto' and name in DISPLAY_TOPICS
            self._subscribe(name, DISPLAY_TOPICS[name] if relayed else name)
        self._kin = self._kinematics()   # /tf_static at once (the package's URDF till then)
        self.create_timer(_RESEND_S, self._resend)
        if source == 'auto':
            self._grace_end = time.monotonic() + RELAY_GRACE_S
            self.create_timer(1.0, self._follow_relay)
        self.get_logger().info(f'Foxglove live view on ws://{host}:{self._server.port} '
                               f'({rate:g} Hz per loop topic)')

    def _declare(self, name, default):
        return self.declare_parameter(name, default).value

    def _start_server(self, foxglove, host, port):
        node = self

        class Listener(foxglove.ServerListener):
            def on_subscribe(self, client, channel):
                if channel.topic in node._latched_topics:   # a late client gets it now
                    node._resend()
        try:
            return foxglove.start_server(name='puma_fuzzy_ctc', host=host, port=port,
                                         server_listener=Listener())
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise StartupError(f'cannot serve the live view on {host}:{port} ({exc}); '
                               'choose another port') from None

    def _follow_relay(self):
        """Read the recorder's display copy of a stream while it has a publisher, else it."""
        if time.monotonic() < self._grace_end:
            return
        for name, shown in DISPLAY_TOPICS.items():
            want = shown if self.count_publishers(self.resolve_topic_name(shown)) else name
            if want != self._subs[name][0]:
                self.destroy_subscription(self._subs[name][1])
                self._subscribe(name, want)
                self.get_logger().info(f'{self.resolve_topic_name(name)} from '
                                       f'{self.resolve_topic_name(want)}')

    def _subscribe(self, name, source):
        """Forward view topic ``name``, read from topic ``source`` (itself or its relay)."""
        rate, topic = self._rate, self.resolve_topic_name(name)
        chan = self._channels[topic]
        latched = name in TRANSIENT_LOCAL_TOPICS
        qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE if latched
                         else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                         else DurabilityPolicy.VOLATILE)
        gate = Throttle(1.0 / rate) if name in THROTTLED_TOPICS else (lambda: True)
        is_state, is_description = name == STATE_TOPIC, name == ROBOT_DESCRIPTION_TOPIC

        def on_raw(raw):
            if not gate():   # first: the dropped 1 kHz messages cost one clock read
                return
            chan.log(bytes(raw), log_time=time.time_ns())
            if latched:
                with self._lock:
                    self._latched[chan] = bytes(raw)
            if is_description:   # this arm's URDF: the next state rebuilds the kinematics
                self._urdf, self._kin = bytes(raw), None
            if is_state:
                self._publish_tf(bytes(raw))
        sub = self.create_subscription(message_class(TOPIC_TYPES[name]),
                                       self.resolve_topic_name(source), on_raw, qos, raw=True)
        self._subs[name] = (source, sub)

    def _kinematics(self):
        """Parse the URDF (received, else the package's) and publish /tf_static."""
        from puma_fuzzy_ctc.bags.tf import decode_string, encode_tf, tf_frames
        from puma_fuzzy_ctc.model.kinematics import Kinematics
        from puma_fuzzy_ctc.model.urdf import urdf_file
        text = decode_string(self._urdf) if self._urdf else urdf_file().read_text()
        kin = Kinematics.from_urdf(text)
        static = kin.static_transforms()
        if static:
            import numpy as np
            raw = encode_tf([time.time_ns()], tf_frames(kin, static),
                            np.array([v[0] for v in static.values()])[None],
                            np.array([v[1] for v in static.values()])[None])[0]
            self._tf_static.log(raw, log_time=time.time_ns())
            with self._lock:
                self._latched[self._tf_static] = raw
        return kin

    def _publish_tf(self, raw):
        from puma_fuzzy_ctc.bags.cdr import decode_joint_states
        from puma_fuzzy_ctc.bags.tf import encode_tf, tf_frames
        if self._kin is False:
            return
        try:
            if self._kin is None:
                self._kin = self._kinematics()
            joints = self._kin.moving
            stamp, _, arrays, ok, _ = decode_joint_states([(0, raw)], joints, self._ts)
        except UserError as exc:
            self._kin = False   # not this arm: forward the rest, no /tf
            self.get_logger().warning(f'no /tf in the live view: {exc}')
            return
        if not ok[0]:
            return
        q = arrays[0]
        moving = self._kin.joint_transforms({n: q[:, k] for k, n in enumerate(joints)})
        import numpy as np
        xyz = np.stack([moving[n][0] for n in joints], axis=1)
        quat = np.stack([moving[n][1] for n in joints], axis=1)
        self._tf.log(encode_tf(stamp, tf_frames(self._kin, joints), xyz, quat)[0],
                     log_time=time.time_ns())

    def _resend(self):
        with self._lock:
            latched = list(self._latched.items())
        for chan, raw in latched:
            chan.log(raw, log_time=time.time_ns())

    def close(self):
        """Stop the WebSocket server."""
        self._server.stop()


def main(args=None):
    """Console script ``foxglove_view``: serve the live view until SIGINT or SIGTERM."""
    return main_for(FoxgloveViewNode, 'foxglove_view', args)


if __name__ == '__main__':
    sys.exit(main())

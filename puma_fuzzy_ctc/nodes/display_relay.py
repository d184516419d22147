"""
The display-rate relay: the recorder passes on the loop's 1 kHz streams at 50 Hz for display.

Every reader of ``joint_states`` costs the plant's writer a delivery of each state: with the
live view subscribed to it, the plant's CPU rose 3-22 % and the round trip's median 20-40 us
in four ``bench loop`` runs (docs/foxglove.md). The recorder reads every state and command
anyway, so it passes the first message of each ``1 / rate_hz`` s on to
``display/<topic>`` (`puma_fuzzy_ctc.wire.DISPLAY_TOPICS`: the same CDR bytes, best
effort, depth 1), and the live view reads those while they have a publisher. The recorder's
``display_rate_hz`` parameter sets the rate (0: no relay).
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from puma_fuzzy_ctc.nodes.convert import message_class
from puma_fuzzy_ctc.nodes.throttle import Throttle
from puma_fuzzy_ctc.wire import DISPLAY_TOPICS, TOPIC_TYPES

__all__ = ['display_qos', 'display_relays']


def display_qos():
    """Return the QoS of the display streams: best effort, depth 1, volatile."""
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def display_relays(node, rate_hz):
    """
    Create the display publishers on ``node``; return ``{resolved topic: relay(raw)}``.

    ``relay(raw)`` publishes the serialised message ``raw`` on the topic's display stream
    if ``1 / rate_hz`` s have passed since the last one it passed, else drops it (one clock
    read). ``rate_hz`` <= 0: no relays.
    """
    if not rate_hz > 0:
        return {}
    relays = {}
    for name, shown in DISPLAY_TOPICS.items():
        pub = node.create_publisher(message_class(TOPIC_TYPES[name]), shown, display_qos())

        def relay(raw, pub=pub, gate=Throttle(1.0 / rate_hz)):
            if gate():
                pub.publish(bytes(raw))
        relays[node.resolve_topic_name(name)] = relay
    return relays

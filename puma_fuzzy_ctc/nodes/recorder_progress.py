"""
The recorder's progress reports, which pace a lockstep plant (docs/bags.md, Pacing).

`progress_report` publishes on `puma_fuzzy_ctc.wire.PROGRESS_TOPIC`
(``builtin_interfaces/Time``) the stamp up to which the states, commands and /clock are in
the bag, as `puma_fuzzy_ctc.bags.recording.RecordedProgress` decides from the bytes the
recorder writes; the plant's `puma_fuzzy_ctc.simulation.command_watch.RecorderPace` waits
for it.
"""

from puma_fuzzy_ctc.bags.recording import RecordedProgress, command_stamp, header_stamp
from puma_fuzzy_ctc.wire import CLOCK_TOPIC, COMMAND_TOPIC, PROGRESS_TOPIC, STATE_TOPIC

__all__ = ['progress_report']


def progress_report(node, every, sim):
    """
    Create the progress publisher on ``node``; return ``(note(topic, raw), topics it follows)``.

    Every ``every`` steps of states, commands and /clock written, ``note`` publishes the
    stamp up to which all three are in the bag; the plant runs at most its
    ``lockstep_pace_lead`` steps ahead of it. Lockstep only (``sim``, the recorder's
    ``use_sim_time``): in realtime, or with ``every`` 0, there is nothing to follow.
    """
    if not sim or every == 0:
        return None, frozenset()
    from builtin_interfaces.msg import Time
    state = node.resolve_topic_name(STATE_TOPIC)
    streams = {state: header_stamp, node.resolve_topic_name(CLOCK_TOPIC): header_stamp,
               node.resolve_topic_name(COMMAND_TOPIC): command_stamp}
    pub = node.create_publisher(Time, PROGRESS_TOPIC, 10)
    progress = RecordedProgress(streams, every, state)

    def note(topic, raw):
        stamp = progress.note(topic, raw)
        if stamp is not None:
            sec, nanosec = divmod(stamp, 1_000_000_000)
            pub.publish(Time(sec=sec, nanosec=nanosec))
    return note, frozenset(streams)

"""
Reading recorded runs: `read_run` turns a bag into `RunData` (no rclpy).

The topics are picked by name and type (`wire`'s names by default), the raw messages loaded
by `storage.load`, decoded by `cdr`, the states matched to the wanted joints by name and put
on one time origin with the commands, the reference and the diagnostics. Problems with a
usable remainder (gaps, unsorted stamps, a truncated file, lost messages) become warnings in
`RunData.warnings`; a bag with nothing usable is a one-line `BagError`. See docs/bags.md.
"""

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from puma_fuzzy_ctc.bags.cdr import (decode_commands, decode_diagnostics, decode_joint_states,
                                     decode_parameter_changes, decode_reference,
                                     jazzy_typestore)
from puma_fuzzy_ctc.bags.storage import load
from puma_fuzzy_ctc.bags.topics import TopicChoice
from puma_fuzzy_ctc.control.joint_map import JointMap
from puma_fuzzy_ctc.control.reference import Reference
from puma_fuzzy_ctc.errors import BagError
from puma_fuzzy_ctc.wire import (COMMAND_TOPIC, COMMAND_TYPE, DEFAULT_JOINTS,
                                 RECORDER_STATS_KEY, TRAJECTORY_TOPIC, TRAJECTORY_TYPE)

__all__ = ['RunData', 'read_run', 'CONTROLLER_PARAMETERS']

_REQUIRABLE = ('joint_states', 'commands', 'reference')

#: Key, inside the recorder's statistics (`wire.RECORDER_STATS_KEY`), of the controller's
#: parameters the recorder fetched at the start of the run (``{name: value}``).
CONTROLLER_PARAMETERS = 'controller_parameters'


@dataclass
class RunData:
    """
    The signals of one recorded run.

    Time origin ``t0`` (ns, on the header-stamp clock): the reference's stamp if it is not
    zero; else the stamp of the first state a command was computed from (commands name it
    in their layout label); else the first ``/joint_states`` stamp.

    Attributes
    ----------
    path : Path
    joints : tuple of str
        Joint order of the columns of ``q``, ``qd``, ``effort``, ``commands``.
    t : ndarray, shape (N,)
        ``/joint_states`` header stamps relative to ``t0``, s.
    stamp : ndarray of int64, shape (N,)
        ``/joint_states`` header stamps, ns.
    log_time : ndarray of int64, shape (N,)
        Times the recorder received the states, ns (the recorder's clock).
    q, qd, effort : ndarray, shape (N, 3)
        Position (rad), velocity (rad/s), effort (N m) by joint name; NaN where a message
        carried no velocity or effort.
    command_t : ndarray, shape (M,)
        Receive times of the commands on the stamp clock, relative to ``t0``, s.
    command_log_time : ndarray of int64, shape (M,)
    commands : ndarray, shape (M, 3)
        Commanded torques in the order of ``joints`` (the command topic carries no names:
        its order is the controller's ``joints`` parameter, assumed equal to ``joints``).
    command_state_stamp : ndarray of int64, shape (M,)
        Stamp of the state each command was computed from, ns; -1 where not labelled.
    reference : Reference or None
        The last trajectory on the reference topic, columns in the order of ``joints``.
    reference_stamp : int or None
        Its header stamp, ns (0: starts with the first state used).
    diagnostics : list of dict
        One dict per ``DiagnosticStatus``: ``topic``, ``stamp`` (ns), ``t`` (s from ``t0``),
        ``name``, ``level``, ``message``, ``hardware_id`` and ``values`` (``{key: value}``
        strings).
    topic_counts : dict
        ``{topic: message count}`` of every topic in the bag (as read).
    topic_types : dict
        ``{topic: message type}``.
    recorder_stats : dict or None
        The recorder's per-topic loss accounting, if the bag carries it.
    topics : dict
        The topics read: ``{'state': ..., 'command': ..., 'reference': ...}`` (None where
        the bag has none).
    controller_parameters : dict or None
        The controller's parameters at the start of the run (``{name: value}``: mode,
        gains, rules, joint mapping ...), as the recorder stored them; None if not stored.
    parameter_changes : list of dict
        Parameters changed during the run (``/parameter_events``' ``changed_parameters``):
        ``stamp`` (ns), ``t`` (s from ``t0``), ``node``, ``name``, ``value``.
    joint_map : JointMap
        The driver-to-model map applied to the states, commands and (``reference_frame=
        'driver'``) the reference.
    missing_states : int
        States missing judging by the stamps: gaps longer than 1.5 median periods, each
        counted as its length in periods less one (an estimate, independent of the
        recorder's own accounting; meaningful for a source publishing at a fixed rate).
    t0 : int
        Time origin, ns.
    warnings : list of str

    """

    path: Path
    joints: tuple
    t: np.ndarray
    stamp: np.ndarray
    log_time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    command_t: np.ndarray
    command_log_time: np.ndarray
    commands: np.ndarray
    command_state_stamp: np.ndarray
    reference: object = None
    reference_stamp: object = None
    diagnostics: list = field(default_factory=list)
    topic_counts: dict = field(default_factory=dict)
    topic_types: dict = field(default_factory=dict)
    recorder_stats: object = None
    missing_states: int = 0
    t0: int = 0
    warnings: list = field(default_factory=list)
    topics: dict = field(default_factory=dict)
    controller_parameters: object = None
    joint_map: object = None
    parameter_changes: list = field(default_factory=list)

    @property
    def duration(self):
        """Span of the state stamps, s (0 for fewer than two states)."""
        return float(self.t[-1] - self.t[0]) if self.t.size > 1 else 0.0


def _check_arguments(joints, require):
    joints = tuple(DEFAULT_JOINTS if joints is None else joints)
    if len(joints) != 3 or len(set(joints)) != 3:
        raise BagError(f'joints must name 3 distinct joints; got {list(joints)}')
    require = set(require)
    unknown = require - set(_REQUIRABLE)
    if unknown:
        raise BagError(f'unknown required topics {sorted(unknown)}; choose from '
                       + ', '.join(_REQUIRABLE))
    return joints, require


def _states(path, src, topic, problem, joints, ts, warnings):
    """Decode and sort the states of ``topic``: (stamp, log_time, (3, N, 3) arrays, missing)."""
    if topic is None:
        raise BagError(f'bag {path} {problem}')
    msgs = src.messages.get(topic, [])
    if not msgs:
        raise BagError(f'bag {path} has no messages on {topic}')
    stamp, log_time, arr, ok, seen = decode_joint_states(msgs, joints, ts)
    if not ok.any():
        have = sorted({n for names in seen for n in names})
        lacking = [j for j in joints if j not in have]
        raise BagError(f'{topic} has no joint {", ".join(lacking)} (its messages name '
                       f'{have}); joints {list(joints)} not found: name the robot\'s joints '
                       'with --joints (joints=...)')
    if not ok.all():
        warnings.append(f'{int((~ok).sum())} of {ok.size} {topic} messages lack some of '
                        f'{list(joints)} and were skipped')
    stamp, log_time, arr = stamp[ok], log_time[ok], arr[:, ok]
    order = np.argsort(stamp, kind='stable')
    if np.any(order != np.arange(order.size)):
        warnings.append(f'{topic} stamps are not in receive order; sorted by stamp')
        stamp, log_time, arr = stamp[order], log_time[order], arr[:, order]
    repeated = int(np.sum(np.diff(stamp) == 0))
    if repeated:
        warnings.append(f'{topic} has {repeated} states with the stamp of the previous one')
    missing = _missing_states(stamp, topic, warnings)
    bad_q = int(np.isnan(arr[0]).any(axis=1).sum())
    if bad_q:
        warnings.append(f'{bad_q} {topic} messages carry no (or a malformed) position array; '
                        'their q is NaN')
    for k, what in ((1, 'velocity'), (2, 'effort')):
        if np.isnan(arr[k]).all():
            warnings.append(f'{topic} carries no {what}; it is NaN')
    return stamp, log_time, arr, missing


def _missing_states(stamp, topic, warnings):
    """States missing judging by the stamps (gaps over 1.5 median periods)."""
    dt = np.diff(stamp)
    period = float(np.median(dt)) if dt.size else 0.0
    if period <= 0:
        return 0
    big = dt > 1.5 * period
    missing = int(np.sum(np.rint(dt[big] / period) - 1))
    if missing:
        warnings.append(f'{topic} has {int(big.sum())} gaps in its stamps: about '
                        f'{missing} states missing at the {period * 1e-6:.3g} ms period')
    return missing


def _commands(path, src, topic, wanted_name, require, ts, warnings):
    msgs = src.messages.get(topic, []) if topic else []
    if msgs:
        return decode_commands(msgs, ts)
    if 'commands' in require:
        raise BagError(f'bag {path} has no messages on {wanted_name} ({COMMAND_TYPE})')
    warnings.append(f'no commands on {wanted_name}')
    return np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0, np.int64)


def _reference(path, src, topic, wanted_name, joints, require, ts, warnings):
    reference, stamp = decode_reference(src.messages.get(topic, []) if topic else [],
                                        joints, ts, warnings)
    if reference is None and 'reference' in require:
        raise BagError(f'bag {path} has no usable reference on {wanted_name} '
                       f'({TRAJECTORY_TYPE})')
    if reference is None and not any('reference' in w for w in warnings):
        warnings.append(f'no reference trajectory on {wanted_name}')
    return reference, stamp


def _on_stamp_clock(c_log, log_time, stamp, warnings):
    """
    Command receive times shifted onto the stamp clock when the two clocks differ.

    Commands carry only receive times (recorder clock); simulated stamps with a wall-clock
    recorder put the two clocks far apart.
    """
    offset = int(np.median(log_time - stamp)) if stamp.size else 0
    if abs(offset) <= 1_000_000_000:
        return c_log
    warnings.append('receive times and header stamps are on different clocks '
                    f'(offset {offset * 1e-9:.3f} s); command times shifted by it')
    return c_log - offset


def _time_origin(ref_stamp, tags, stamp):
    tagged = tags[tags >= 0]
    if ref_stamp:
        return int(ref_stamp)
    if tagged.size:
        return int(tagged.min())
    return int(stamp[0])


def _diagnostics(src, topics, t0, ts):
    diags = []
    for topic in topics:
        diags.extend(decode_diagnostics(topic, src.messages.get(topic, []), ts))
    for d in diags:
        d['t'] = (d['stamp'] - t0) * 1e-9
    diags.sort(key=lambda d: d['stamp'])
    return diags


def _parameter_changes(src, topics, t0, ts, warnings):
    changes = []
    for topic in topics:
        found, bad = decode_parameter_changes(src.messages.get(topic, []), ts)
        changes.extend(found)
        if bad:
            warnings.append(f'{bad} {topic} messages could not be decoded; ignored')
    for c in changes:
        c['t'] = (c['stamp'] - t0) * 1e-9
    return sorted(changes, key=lambda c: c['stamp'])


def _recorder_stats(custom, warnings):
    raw = custom.get(RECORDER_STATS_KEY)
    if not raw:
        return None
    try:
        stats = json.loads(raw)
    except (TypeError, ValueError):
        warnings.append('recorder statistics in the bag are not valid JSON; ignored')
        return None
    if stats:
        lost = {t: s.get('lost') for t, s in stats.get('topics', {}).items() if s.get('lost')}
        if lost:
            warnings.append(f'the recorder lost messages: {lost}')
    return stats


def _mapped_reference(reference, joint_map, frame):
    """Return the reference in model angles (converted when it was recorded in driver angles)."""
    if reference is None or frame == 'model' or joint_map.is_identity:
        return reference
    return Reference(reference.times, joint_map.positions(reference.positions))


def _controller_parameters(stats):
    params = (stats or {}).get(CONTROLLER_PARAMETERS)
    return dict(params) if isinstance(params, dict) else None


def read_run(path, joints=None, *, state_topic=None, command_topic=COMMAND_TOPIC,
             reference_topic=TRAJECTORY_TOPIC, require=('joint_states',), joint_map=None,
             reference_frame='model'):
    """
    Read the signals of a recorded run from a bag.

    Parameters
    ----------
    path : str or Path
        A rosbag2 directory (MCAP or sqlite3 storage), or a bare ``.mcap``/``.db3`` file.
    joints : sequence of str, optional
        Joint names to extract, in this column order (default ``joint_1..3``). States are
        matched by name; other joints in the messages are ignored.
    state_topic : str, optional
        The ``sensor_msgs/JointState`` topic of the states. Default: `wire.STATE_TOPIC` (in
        the root or one namespace), else the bag's only JointState topic.
    command_topic, reference_topic : str
        Topic names; with the defaults the bag's only topic of the type stands in.
    require : iterable of {'joint_states', 'commands', 'reference'}
        Topics whose absence is an error; the others only give a warning.
    joint_map : JointMap, optional
        Driver-to-model angles (`puma_fuzzy_ctc.control.joint_map`), applied to positions,
        velocities, efforts and commands. Default: the identity.
    reference_frame : {'model', 'driver'}
        Angles of the recorded trajectory: ``'model'`` (our reference node's) or
        ``'driver'`` (another controller's, e.g. a joint trajectory controller's).

    Returns
    -------
    RunData

    Raises
    ------
    BagError (a ValueError)
        Missing path, not a bag, no usable states, a required topic missing or empty.

    """
    path = Path(path)
    joints, require = _check_arguments(joints, require)
    jmap = JointMap() if joint_map is None else joint_map   # the default: the identity
    if reference_frame not in ('model', 'driver'):
        raise BagError(f"reference_frame must be 'model' or 'driver'; got {reference_frame!r}")
    topics = TopicChoice(state_topic, command_topic, reference_topic)
    src = load(path, topics)
    if topics.picked is None:
        topics(src.types)
    picked = topics.picked
    warnings = list(src.warnings) + picked['warnings']
    ts = jazzy_typestore()
    stamp, log_time, arr, missing = _states(path, src, picked['state'],
                                            picked['state_problem'], joints, ts, warnings)
    c_log, commands, tags = _commands(path, src, picked['command'], command_topic, require,
                                      ts, warnings)
    reference, ref_stamp = _reference(path, src, picked['reference'], reference_topic, joints,
                                      require, ts, warnings)
    c_stamp_clock = _on_stamp_clock(c_log, log_time, stamp, warnings)
    t0 = _time_origin(ref_stamp, tags, stamp)
    stats = _recorder_stats(src.custom, warnings)
    return RunData(
        path=path, joints=joints, t=(stamp - t0) * 1e-9, stamp=stamp, log_time=log_time,
        q=jmap.positions(arr[0]), qd=jmap.velocities(arr[1]),
        effort=jmap.torques_to_model(arr[2]), command_t=(c_stamp_clock - t0) * 1e-9,
        command_log_time=c_log, commands=jmap.torques_to_model(commands),
        command_state_stamp=tags,
        reference=_mapped_reference(reference, jmap, reference_frame),
        reference_stamp=ref_stamp, diagnostics=_diagnostics(src, picked['diag'], t0, ts),
        topic_counts=dict(src.counts), topic_types=dict(src.types), recorder_stats=stats,
        missing_states=missing, t0=t0, warnings=warnings,
        topics={k: picked[k] for k in ('state', 'command', 'reference')},
        controller_parameters=_controller_parameters(stats), joint_map=jmap,
        parameter_changes=_parameter_changes(src, picked['params'], t0, ts, warnings))

"""`puma_fuzzy_ctc.bags.recording`: the recorder's loss accounting and its output path check."""

import os

import pytest

from puma_fuzzy_ctc.bags import BagError, TopicLoss, check_output_path


def test_sequence_gaps_net_of_unnumbered_messages():
    loss = TopicLoss('/joint_states')
    loss.max_publishers = 1
    for seq in (5, 6, None, None, 9, 12):     # 7, 8 came unnumbered; 10 and 11 are lost
        loss.count(seq)
    s = loss.summary()
    assert s['received'] == 6 and s['numbered'] == 4
    assert s['lost'] == 2
    # sent up to seq 12 and not in the bag: 1..4 (before the recorder matched) and 10, 11
    assert s['missing'] == 12 - 6


def test_several_publishers_make_losses_unknown():
    loss = TopicLoss('/joint_states')
    loss.max_publishers = 2
    for seq in (1, 2, 1, 3):
        loss.count(seq)
    s = loss.summary()
    assert s['lost'] is None and s['missing'] is None and s['publishers'] == 2


def test_output_path(tmp_path):
    assert check_output_path(tmp_path / 'new' / 'bag') == tmp_path / 'new' / 'bag'
    (tmp_path / 'old').mkdir()
    with pytest.raises(BagError, match='already exists'):
        check_output_path(tmp_path / 'old')
    (tmp_path / 'file').write_text('x')
    with pytest.raises(BagError, match='is not a directory'):
        check_output_path(tmp_path / 'file' / 'bag')
    if os.geteuid() != 0:      # root writes anywhere
        ro = tmp_path / 'ro'
        ro.mkdir(mode=0o500)
        with pytest.raises(BagError, match='is not writable'):
            check_output_path(ro / 'bag')


# --- RecordedProgress: how far a lockstep run is in the bag (what paces the plant)

MS = 1_000_000


def _progress(every=20):
    from puma_fuzzy_ctc.bags.recording import RecordedProgress, command_stamp, header_stamp
    return RecordedProgress({'/joint_states': header_stamp, '/clock': header_stamp,
                             '/cmd': command_stamp}, every, '/joint_states')


def _state(stamp):
    from puma_fuzzy_ctc.bags.codec import JointStateEncoder
    return JointStateEncoder(['a', 'b', 'c']).encode(stamp, [0.0] * 3, [0.0] * 3, [0.0] * 3)


def _command(stamp):
    from puma_fuzzy_ctc.bags.codec import encode_float64_multi_array
    from puma_fuzzy_ctc.wire import stamp_tag
    return encode_float64_multi_array((1.0, 2.0, 3.0), stamp_tag(stamp))


@pytest.mark.parametrize('stamp', [0, 1, 999_999_999, 1_000_000_000, 12_345 * MS + 7])
def test_the_stamps_read_from_the_bytes_are_the_encoded_ones(stamp):
    from puma_fuzzy_ctc.bags.codec import encode_clock, encode_float64_multi_array
    from puma_fuzzy_ctc.bags.recording import command_stamp, header_stamp
    assert header_stamp(_state(stamp)) == stamp
    assert header_stamp(encode_clock(stamp)) == stamp
    assert command_stamp(_command(stamp)) == stamp
    assert command_stamp(encode_float64_multi_array((1.0,), 'no stamp here')) is None
    assert command_stamp(b'\x00\x01\x00\x00\x05') is None          # torn bytes: no stamp


def test_the_progress_is_the_stream_furthest_behind_every_so_many_steps():
    p = _progress(every=20)
    assert p.note('/joint_states', _state(0)) == 0          # the first is always reported
    reports = []
    for k in range(1, 101):
        reports.append(p.note('/joint_states', _state(k * MS)))
        if k <= 60:        # the commands lag: the progress is theirs
            reports.append(p.note('/cmd', _command((k - 1) * MS)))
    got = [r for r in reports if r is not None]
    # commands up to 59 ms: reported at 20, 40 (every 20 steps of 1 ms); then the commands
    # stop and the progress stays at theirs, 59 ms, not the states' 100
    assert got == [20 * MS, 40 * MS]
    assert p.note('/cmd', _command(60 * MS)) == 60 * MS
    assert p.note('/cmd', _command(100 * MS)) == 100 * MS


def test_a_stream_not_seen_and_an_unlabelled_command_do_not_hold_the_progress_back():
    from puma_fuzzy_ctc.bags.codec import encode_float64_multi_array
    p = _progress(every=1)
    p.note('/joint_states', _state(0))
    assert p.note('/cmd', encode_float64_multi_array((1.0, 2.0, 3.0), '')) is None
    assert p.note('/joint_states', _state(MS)) == MS


def test_an_older_message_changes_nothing():
    p = _progress(every=1)
    for k in range(3):
        p.note('/joint_states', _state(k * MS))
    assert p.note('/joint_states', _state(0)) is None
    assert p.latest['/joint_states'] == 2 * MS and p.step_ns == MS

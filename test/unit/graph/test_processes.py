"""`puma_fuzzy_ctc.graph.processes.busy_seconds`: what counts as this machine's CPU use."""

import os

from puma_fuzzy_ctc.graph.processes import busy_seconds


def test_busy_is_user_nice_system_irq_softirq_never_idle_iowait_or_steal(tmp_path):
    stat = tmp_path / 'stat'
    #                user nice system idle iowait irq softirq steal guest guest_nice
    stat.write_text('cpu  100 20 30 1000 50 5 7 400 0 0\ncpu0 1 2 3 4 5 6 7 8 9 10\n')
    assert busy_seconds(str(stat)) == (100 + 20 + 30 + 5 + 7) / os.sysconf('SC_CLK_TCK')


def test_an_unreadable_stat_is_none(tmp_path):
    assert busy_seconds(str(tmp_path / 'missing')) is None
    (tmp_path / 'bad').write_text('cpu  a b c\n')
    assert busy_seconds(str(tmp_path / 'bad')) is None

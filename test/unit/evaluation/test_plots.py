"""
The run's figure (`plot_run`): per joint, position against reference, error, torque and limit.

The data are made up by hand (a ramp reference, a lagging position, a sine torque), so each
curve the figure holds is checked against what it must be, not against the code's output.
"""

import numpy as np
from types import SimpleNamespace

from puma_fuzzy_ctc.evaluation.plots import plot_run, run_figure

T = np.linspace(0.0, 1.0, 101)
REF = np.stack([T, 2 * T, -T], axis=1)
Q = REF - 0.1 * np.stack([T ** 2, T, np.sin(T)], axis=1)
TAU = np.stack([np.sin(T), 50 * np.cos(T), -T], axis=1)
LIMITS = (97.6, 186.4, 89.4)


def _run():
    return SimpleNamespace(t=T, q=Q, q_ref=REF, tau=TAU)


def _lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_each_joint_has_position_reference_error_and_torque_with_limits():
    import matplotlib.pyplot as plt
    fig = run_figure({'run': _run()}, 'title', LIMITS)
    try:
        assert len(fig.axes) == 9
        for j in range(3):
            pos, err, tau = fig.axes[3 * j:3 * j + 3]
            lines = _lines(pos)
            np.testing.assert_array_equal(lines['reference'].get_ydata(), REF[:, j])
            np.testing.assert_array_equal(lines['run'].get_ydata(), Q[:, j])
            np.testing.assert_allclose(_lines(err)['run'].get_ydata(), 0.1 * np.stack(
                [T ** 2, T, np.sin(T)], axis=1)[:, j], atol=1e-15)
            np.testing.assert_array_equal(_lines(tau)['run'].get_ydata(), TAU[:, j])
            levels = sorted(float(line.get_ydata()[0]) for line in tau.get_lines()
                            if line.get_color() == 'r')
            assert levels == [-LIMITS[j], LIMITS[j]]
            assert 'torque' in tau.get_ylabel() and f'{j + 1}' in tau.get_ylabel()
    finally:
        plt.close(fig)


def test_plot_run_writes_a_png(tmp_path):
    path = plot_run(tmp_path / 'run.png', {'run': _run()}, 'title', LIMITS)
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'

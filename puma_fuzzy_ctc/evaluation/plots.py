"""PNG figures (matplotlib, Agg backend: no screen needed)."""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ['plot_run', 'run_figure', 'plot_tracking', 'plot_errors', 'plot_torques',
           'plot_timing_histogram']

_COLOURS = {'pd': 'tab:blue', 'flc': 'tab:orange', 'lyapunov': 'tab:green'}
_LABELS = {'pd': 'PD-CTC', 'flc': 'FLCTC', 'lyapunov': 'Lyapunov FLCTC'}


def _label(name):
    return _LABELS.get(name, name)


def _per_joint(path, title, draw, ylabel):
    """Draw a figure of three stacked joint subplots; ``draw(ax, j)`` fills subplot ``j``."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for j, ax in enumerate(axes):
        draw(ax, j)
        ax.set_ylabel(ylabel.format(j + 1))
        ax.grid(alpha=0.3)
    axes[0].legend(loc='best', fontsize=8)
    axes[-1].set_xlabel('time [s]')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_tracking(path, runs, title):
    """
    Each joint against its reference, one subplot per joint.

    ``runs`` maps a label (mode) to an object with ``t``, ``q`` (T, 3) and ``q_ref``.
    """
    first = next(iter(runs.values()))

    def draw(ax, j):
        ax.plot(first.t, first.q_ref[:, j], 'k--', lw=1.2, label='reference')
        for name, run in runs.items():
            ax.plot(run.t, run.q[:, j], color=_COLOURS.get(name), lw=1.1, label=_label(name))
    return _per_joint(path, title, draw, 'theta {} [rad]')


def plot_errors(path, runs, title):
    """Tracking error ``q_ref - q`` per link, one subplot per joint."""
    def draw(ax, j):
        for name, run in runs.items():
            ax.plot(run.t, run.q_ref[:, j] - run.q[:, j], color=_COLOURS.get(name), lw=1.1,
                    label=_label(name))
        ax.axhline(0.0, color='k', lw=0.6)
    return _per_joint(path, title, draw, 'error link {} [rad]')


def plot_torques(path, runs, title, limits=None):
    """Plot the applied torque per joint (``run.tau``, (T, 3)) with the saturation limits."""
    def draw(ax, j):
        for name, run in runs.items():
            ax.plot(run.t, run.tau[:, j], color=_COLOURS.get(name), lw=1.0, label=_label(name))
        if limits is not None:
            for sign in (-1, 1):
                ax.axhline(sign * limits[j], color='r', lw=0.6, ls=':')
    return _per_joint(path, title, draw, 'torque {} [N m]')


def _run_column(axes, runs, first, column, limits):
    """Fill one column (position, error or torque) of `plot_run`'s grid."""
    for j, ax in enumerate(axes):
        if column == 0:
            ax.plot(first.t, first.q_ref[:, j], 'k--', lw=1.2, label='reference')
        for name, run in runs.items():
            y = (run.q[:, j], run.q_ref[:, j] - run.q[:, j], run.tau[:, j])[column]
            ax.plot(run.t, y, color=_COLOURS.get(name), lw=1.0, label=_label(name))
        if column == 1:
            ax.axhline(0.0, color='k', lw=0.6)
        if column == 2 and limits is not None:
            for sign in (-1, 1):
                ax.axhline(sign * limits[j], color='r', lw=0.8, ls=':',
                           label='torque limit' if sign > 0 else None)
        ax.set_ylabel(('theta {} [rad]', 'error {} [rad]', 'torque {} [N m]')[column]
                      .format(j + 1))
        ax.grid(alpha=0.3)


def run_figure(runs, title, limits=None):
    """
    Return the figure of `plot_run` (the caller saves and closes it).

    Axes ``fig.axes`` are row-major: joint j's position, error and torque axes are
    ``3 j``, ``3 j + 1`` and ``3 j + 2``.
    """
    first = next(iter(runs.values()))
    fig, axes = plt.subplots(3, 3, figsize=(14, 8.5), sharex=True)
    for column, heading in enumerate(('position vs reference', 'error q_ref - q',
                                      'applied torque and limit')):
        _run_column(axes[:, column], runs, first, column, limits)
        axes[0, column].set_title(heading, fontsize=10)
        axes[0, column].legend(loc='best', fontsize=7)
        axes[-1, column].set_xlabel('time [s]')
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_run(path, runs, title, limits=None):
    """
    Write one figure of a run: per joint (rows) position and reference, error, torque.

    ``runs`` maps a label to an object with ``t`` (T,), ``q``, ``q_ref`` and ``tau`` (T, 3)
    (``q_ref`` NaN where there is no reference: those curves are left out); ``limits`` are
    the torque limits (N m, per joint), drawn as dotted red lines at +-limit. Returns
    ``path``.
    """
    fig = run_figure(runs, title, limits)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_timing_histogram(path, series, title):
    """Histograms of timing samples in ms: ``series`` maps a label to a 1-D array."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, values in series.items():
        if values is None or len(values) == 0:
            continue
        ax.hist(values, bins=100, histtype='step', lw=1.2, label=name)
    ax.set_yscale('log')
    ax.set_xlabel('ms')
    ax.set_ylabel('count')
    ax.grid(alpha=0.3)
    ax.legend(loc='best', fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

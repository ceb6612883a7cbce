"""
Figures of recorded runs (matplotlib, Agg backend); pure, no rclpy.

Each function takes a list of RunData (one run, or several to overlay) and a PNG path.
"""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MAX_POINTS = 4000
_UNITS = {'insertion': ('m', 'm/s', 'N')}


def _units(name):
    return _UNITS.get(name, ('rad', 'rad/s', 'N·m'))


def _thin(*arrays):
    """Return the arrays decimated along axis 0 to at most MAX_POINTS samples."""
    n = len(arrays[0])
    step = max(1, int(np.ceil(n / MAX_POINTS)))
    return [a[::step] for a in arrays]


def _joint_figure(runs, values, ylabel_index, title, path):
    first = runs[0]
    n = first.q.shape[1]
    names = list(first.joint_names) or [f'joint{j}' for j in range(n)]
    fig, axes = plt.subplots(n, 1, sharex=True, figsize=(8, 2.4 * n), squeeze=False)
    for run in runs:
        t, v = _thin(run.t, values(run))
        for j in range(n):
            axes[j, 0].plot(t, v[:, j], label=run.name, linewidth=1.0)
    for j, name in enumerate(names):
        axes[j, 0].set_ylabel(f'{name} [{_units(name)[ylabel_index]}]')
        axes[j, 0].grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel('t [s]')
    axes[0, 0].set_title(title)
    if len(runs) > 1:
        axes[0, 0].legend(loc='best', fontsize='small')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def joint_errors(runs, path):
    """Plot e = q_d − q (rad, m) of every joint over time."""
    return _joint_figure(runs, lambda r: r.q_d - r.q, 0, 'joint position error q_d − q', path)


def velocity_errors(runs, path):
    """Plot ė = q̇_d − q̇ (rad/s, m/s) of every joint over time."""
    return _joint_figure(runs, lambda r: r.qd_d - r.qd, 1,
                         'joint velocity error q̇_d − q̇', path)


def efforts(runs, path):
    """Plot the applied effort of every joint (N·m, N) over time."""
    return _joint_figure(runs, lambda r: r.effort, 2, 'applied joint effort', path)


def tip_path(runs, path):
    """Plot desired (dashed) vs actual tip path in 3-D (m); returns None without tip data."""
    runs = [r for r in runs if r.p_tip is not None]
    if not runs:
        return None
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection='3d')
    p_ref, = _thin(runs[0].p_ref)
    ax.plot(p_ref[:, 0], p_ref[:, 1], p_ref[:, 2], 'k--', linewidth=1.2, label='desired')
    for run in runs:
        p, = _thin(run.p_tip)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], linewidth=1.0,
                label=run.name if len(runs) > 1 else 'actual')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')
    ax.set_title('tip path (frame base)')
    ax.legend(loc='best', fontsize='small')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


FIGURES = (('joint_errors', joint_errors), ('velocity_errors', velocity_errors),
           ('efforts', efforts), ('tip_path_3d', tip_path))


def all_figures(runs, directory, prefix=''):
    """Write every figure of ``runs`` into ``directory``; return the written paths."""
    written = []
    for name, function in FIGURES:
        path = function(runs, directory / f'{prefix}{name}.png')
        if path is not None:
            written.append(path)
    return written

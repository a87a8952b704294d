"""Figures of a run, analogues of the paper's Figs. 2-8 (PNG, matplotlib's Agg backend).

* ``fig2_position.png``: task position tracking per axis (Fig. 2);
* ``fig3_velocity.png``: task velocity tracking per axis (Fig. 3);
* ``fig4_errors.png``: tracking errors per axis (Fig. 4), with an inset-style second row after the transient;
* ``fig5_control.png``: task control inputs Fx per axis (Fig. 5);
* ``fig6_path.png``: the path in the task plane, desired and actual (Fig. 6);
* ``fig7_errors_log.png``: |e| on a log scale, all controllers (the robust-term comparison, Fig. 7);
* ``fig8_control_zoom.png``: Fx over a short window after the human force starts (chattering, Fig. 8).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._io import atomic_path


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def _unit(axis: str, kind: str) -> str:
    rot = axis.startswith("r")
    return {"pos": "rad" if rot else "m", "vel": "rad/s" if rot else "m/s", "force": "N m" if rot else "N"}[kind]


def write_figures(
    logs: dict, axes: tuple[str, ...], out_dir: Path, *, transient: float = 2.0, t_force_on: float | None = None
) -> list[Path]:
    """Write the figures for the runs in ``logs`` (name -> SimulationLog) into ``out_dir``.

    Args:
        logs: controller name -> log (logs of failed runs are drawn up to where they stopped).
        axes: task axis names (m,).
        out_dir: the ``figures/`` folder (created).
        transient: start of the after-transient zoom [s].
        t_force_on: when the human force starts [s] (zoom window of Fig. 8), if known.

    Returns:
        The written files.
    """
    plt = _plt()
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    m = len(axes)
    names = list(logs)
    first = logs[names[0]]

    def per_axis(fname: str, title: str, series, kind: str, desired=None):
        fig, ax = plt.subplots(m, 1, figsize=(8, 2.4 * m + 0.6), sharex=True, squeeze=False)
        for i, a in enumerate(axes):
            axi = ax[i, 0]
            if desired is not None:
                axi.plot(first.t, desired(first)[:, i], "k--", lw=1.2, label="desired")
            for name in names:
                lg = logs[name]
                axi.plot(lg.t, series(lg)[:, i], lw=1.0, label=name)
            axi.set_ylabel(f"{a} [{_unit(a, kind)}]")
            axi.grid(alpha=0.3)
        ax[0, 0].legend(loc="upper right", fontsize=8, ncol=min(4, len(names) + 1))
        ax[-1, 0].set_xlabel("t [s]")
        fig.suptitle(title)
        fig.tight_layout()
        p = out_dir / fname
        _save(fig, p)
        plt.close(fig)
        written.append(p)

    per_axis(
        "fig2_position.png",
        "Task position tracking (cf. paper Fig. 2)",
        lambda lg: lg.x,
        "pos",
        desired=lambda lg: lg.xd,
    )
    per_axis(
        "fig3_velocity.png",
        "Task velocity tracking (cf. paper Fig. 3)",
        lambda lg: lg.edot + lg.xd_dot,
        "vel",
        desired=lambda lg: lg.xd_dot,
    )

    # Fig. 4: errors, full run and after the transient
    fig, ax = plt.subplots(m, 2, figsize=(11, 2.4 * m + 0.6), squeeze=False)
    for i, a in enumerate(axes):
        for name in names:
            lg = logs[name]
            ax[i, 0].plot(lg.t, lg.e[:, i], lw=1.0, label=name)
            sel = lg.t >= transient
            ax[i, 1].plot(lg.t[sel], lg.e[sel, i], lw=1.0, label=name)
        ax[i, 0].set_ylabel(f"e_{a} [{_unit(a, 'pos')}]")
        for j in range(2):
            ax[i, j].grid(alpha=0.3)
    ax[0, 0].set_title("whole run")
    ax[0, 1].set_title(f"after t = {transient:g} s")
    ax[0, 0].legend(fontsize=8)
    ax[-1, 0].set_xlabel("t [s]")
    ax[-1, 1].set_xlabel("t [s]")
    fig.suptitle("Tracking errors (cf. paper Fig. 4)")
    fig.tight_layout()
    p = out_dir / "fig4_errors.png"
    _save(fig, p)
    plt.close(fig)
    written.append(p)

    per_axis("fig5_control.png", "Task-space control input Fx (cf. paper Fig. 5)", lambda lg: lg.Fx, "force")

    # Fig. 6: path in the plane of the first two translational axes
    lin = [i for i, a in enumerate(axes) if not a.startswith("r")]
    fig, ax = plt.subplots(figsize=(6, 6))
    if len(lin) >= 2:
        i, j = lin[0], lin[1]
        ax.plot(first.xd[:, i], first.xd[:, j], "k--", lw=1.2, label="desired")
        for name in names:
            lg = logs[name]
            ax.plot(lg.x[:, i], lg.x[:, j], lw=1.0, label=name)
        ax.set_xlabel(f"{axes[i]} [m]")
        ax.set_ylabel(f"{axes[j]} [m]")
    else:
        ax.plot(first.p_des[:, 0], first.p_des[:, 1], "k--", lw=1.2, label="desired")
        for name in names:
            ax.plot(logs[name].p_ee[:, 0], logs[name].p_ee[:, 1], lw=1.0, label=name)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Path in the task plane (cf. paper Fig. 6)")
    fig.tight_layout()
    p = out_dir / "fig6_path.png"
    _save(fig, p)
    plt.close(fig)
    written.append(p)

    # Fig. 7: |e| on a log scale
    fig, ax = plt.subplots(m, 1, figsize=(8, 2.4 * m + 0.6), sharex=True, squeeze=False)
    for i, a in enumerate(axes):
        for name in names:
            lg = logs[name]
            ax[i, 0].semilogy(lg.t, np.maximum(np.abs(lg.e[:, i]), 1e-12), lw=0.9, label=name)
        ax[i, 0].set_ylabel(f"|e_{a}| [{_unit(a, 'pos')}]")
        ax[i, 0].grid(alpha=0.3, which="both")
    ax[0, 0].legend(fontsize=8)
    ax[-1, 0].set_xlabel("t [s]")
    fig.suptitle("Tracking errors, log scale (cf. paper Fig. 7)")
    fig.tight_layout()
    p = out_dir / "fig7_errors_log.png"
    _save(fig, p)
    plt.close(fig)
    written.append(p)

    # Fig. 8: Fx zoom after the force starts
    t0 = t_force_on if t_force_on is not None else transient
    fig, ax = plt.subplots(m, 1, figsize=(8, 2.4 * m + 0.6), sharex=True, squeeze=False)
    for i, a in enumerate(axes):
        for name in names:
            lg = logs[name]
            sel = (lg.t >= t0) & (lg.t <= t0 + 0.5)
            ax[i, 0].plot(lg.t[sel], lg.Fx[sel, i], lw=0.9, label=name)
        ax[i, 0].set_ylabel(f"Fx_{a} [{_unit(a, 'force')}]")
        ax[i, 0].grid(alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    ax[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"Control inputs from t = {t0:g} s (chattering; cf. paper Fig. 8)")
    fig.tight_layout()
    p = out_dir / "fig8_control_zoom.png"
    _save(fig, p)
    plt.close(fig)
    written.append(p)
    return written

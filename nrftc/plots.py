"""Figures of a run, analogues of the paper's Figs. 2-8 (PNG, matplotlib's Agg backend).

* ``fig2_position.png``: task position tracking per axis (Fig. 2);
* ``fig3_velocity.png``: task velocity tracking per axis (Fig. 3);
* ``fig4_errors.png``: tracking errors per axis (Fig. 4), with an inset-style second row after the transient;
* ``fig5_control.png``: task control inputs Fx per axis (Fig. 5);
* ``fig6_path.png``: the path in the task plane, desired and actual (Fig. 6);
* ``fig7_errors_log.png``: |e| on a log scale, all controllers (the robust-term comparison, Fig. 7);
* ``fig8_control_zoom.png``: Fx over a short window after the human force starts (chattering, Fig. 8).

Every time plot marks where a run that stopped early ended (a dotted line in its colour, named in
the legend); the path plot marks it with a cross. Controllers are drawn widest first and dashed or
thin after, and the desired trace on top, so no curve hides another; legends sit above the axes.
"""

from __future__ import annotations

import math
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
        # zlib level 3: ~10 % larger files than the default 6, a third less encoding time
        fig.savefig(tmp, dpi=110, format="png", pil_kwargs={"compress_level": 3})


_STYLES = [
    {"ls": "-", "lw": 2.2, "alpha": 0.75},
    {"ls": "--", "lw": 1.6, "alpha": 0.9},
    {"ls": "-", "lw": 1.0, "alpha": 1.0},
    {"ls": "-.", "lw": 1.2, "alpha": 0.9},
    {"ls": ":", "lw": 1.6, "alpha": 0.9},
]


def _style(k: int) -> dict:
    """Line style of the k-th controller: widest first and dashed/thin after, so no curve hides another."""
    return {**_STYLES[k % len(_STYLES)], "color": f"C{k}"}


def _stopped(lg) -> bool:
    return getattr(lg, "status", "ok") != "ok" and len(lg.t) > 0


def _mark_stop(ax, lg, k: int, name: str, t_window: tuple[float, float] | None = None, label: bool = False) -> None:
    """Mark where a run that stopped early ended: a dotted vertical line in its colour (if in the window)."""
    if not _stopped(lg):
        return
    t_end = float(lg.t[-1])
    if t_window is not None and not t_window[0] <= t_end <= t_window[1]:
        return
    ax.axvline(t_end, color=f"C{k}", ls=":", lw=1.2, label=f"{name} stopped at t = {t_end:.3g} s" if label else None)


#: Fixed figure margins [in]: left (tick labels and the y label), right, bottom (x ticks and label),
#: and the gap between rows and columns (tick labels of the row below, the next column's y label).
#: Fixed, not ``tight_layout``: that measures every text twice and took ~35 % of ``write_figures``.
MARGINS_IN = {"left": 0.95, "right": 0.25, "bottom": 0.55, "hspace": 0.5, "wspace": 1.0}


def _legend(fig, ax) -> None:
    """One legend for the whole figure, between the title and the axes (never over a trace); lays the figure out.

    Args:
        fig: the figure.
        ax: its axes grid (rows, cols).
    """
    handles, labels = [], []
    for a in fig.axes:
        for h, lab in zip(*a.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    width, height = fig.get_size_inches()  # [in]
    ncol = min(4, max(1, len(labels)))
    rows = -(-len(labels) // ncol) if labels else 0
    if handles:
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 1 - 0.42 / height), ncol=ncol, fontsize=8)
    m = MARGINS_IN
    n_rows, n_cols = np.shape(ax)
    top = 0.5 + 0.25 * rows + (0.25 if any(a.get_title() for a in fig.axes) else 0.0)
    axes_h = height - top - m["bottom"] - (n_rows - 1) * m["hspace"]
    axes_w = width - m["left"] - m["right"] - (n_cols - 1) * m["wspace"]
    fig.subplots_adjust(
        left=m["left"] / width,
        right=1 - m["right"] / width,
        bottom=m["bottom"] / height,
        top=1 - top / height,
        hspace=m["hspace"] * n_rows / max(axes_h, 1e-3),
        wspace=m["wspace"] * n_cols / max(axes_w, 1e-3),
    )


def _unit(axis: str, kind: str) -> str:
    rot = axis.startswith("r")
    return {"pos": "rad" if rot else "m", "vel": "rad/s" if rot else "m/s", "force": "N m" if rot else "N"}[kind]


PLANAR = 1e-3
"""A path is planar when its third principal spread is below this fraction of its first [-]."""


def path_planes(p: np.ndarray) -> list[tuple[int, int]]:
    """The world-axis pairs a path (k, 3) [m] is drawn on: its own plane when that is a world plane
    (normal within 1 degree of a world axis), else the two projections that carry most of its spread.

    Returns:
        One ``(i, j)`` pair of world axes (0 = x, 1 = y, 2 = z) for a planar path, two for a 3-D one.
    """
    P = np.asarray(p, dtype=float) - np.mean(p, axis=0)
    spread = P.std(axis=0)
    if not np.any(spread > 0):
        return [(0, 1)]
    _, sv, vt = np.linalg.svd(P, full_matrices=False)
    normal = np.abs(vt[-1])
    if sv[-1] <= PLANAR * sv[0] and normal.max() >= math.cos(math.radians(1.0)):
        i, j = sorted(k for k in range(3) if k != int(np.argmax(normal)))
        return [(i, j)]
    order = [int(k) for k in np.argsort(-spread, kind="stable")]
    if spread[order[2]] <= PLANAR * spread[order[0]]:  # flat along a world axis, tilted inside the other two
        return [tuple(sorted(order[:2]))]  # type: ignore[list-item]
    return [tuple(sorted((order[0], order[1]))), tuple(sorted((order[0], order[2])))]  # type: ignore[list-item]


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
            for k, name in enumerate(names):
                lg = logs[name]
                axi.plot(lg.t, series(lg)[:, i], label=name, **_style(k))
                _mark_stop(axi, lg, k, name, label=i == 0)
            if desired is not None:  # on top: the reference stays visible under close tracking
                axi.plot(first.t, desired(first)[:, i], "k--", lw=1.0, label="desired", zorder=5)
            axi.set_ylabel(f"{a} [{_unit(a, kind)}]")
            axi.grid(alpha=0.3)
        ax[-1, 0].set_xlabel("t [s]")
        fig.suptitle(title)
        _legend(fig, ax)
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
    t_last = max(float(lg.t[-1]) for lg in logs.values())
    for i, a in enumerate(axes):
        for k, name in enumerate(names):
            lg = logs[name]
            ax[i, 0].plot(lg.t, lg.e[:, i], label=name, **_style(k))
            sel = lg.t >= transient
            ax[i, 1].plot(lg.t[sel], lg.e[sel, i], label=name, **_style(k))
            _mark_stop(ax[i, 0], lg, k, name, label=i == 0)
            _mark_stop(ax[i, 1], lg, k, name, t_window=(transient, t_last))
        for j in range(2):
            ax[i, j].set_ylabel(f"e_{a} [{_unit(a, 'pos')}]")
            ax[i, j].grid(alpha=0.3)
    ax[0, 0].set_title("whole run")
    ax[0, 1].set_title(f"after t = {transient:g} s")
    ax[-1, 0].set_xlabel("t [s]")
    ax[-1, 1].set_xlabel("t [s]")
    fig.suptitle("Tracking errors (cf. paper Fig. 4)")
    _legend(fig, ax)
    p = out_dir / "fig4_errors.png"
    _save(fig, p)
    plt.close(fig)
    written.append(p)

    per_axis("fig5_control.png", "Task-space control input Fx (cf. paper Fig. 5)", lambda lg: lg.Fx, "force")

    # Fig. 6: the path in its own plane (two projections for a 3-D path), on the world axes it spans
    panels = path_planes(first.p_des)
    fig, axs = plt.subplots(1, len(panels), figsize=(6 * len(panels), 6), squeeze=False)
    world = "xyz"
    for ax, (i, j) in zip(axs[0], panels):
        for k, name in enumerate(names):
            lg = logs[name]
            ax.plot(lg.p_ee[:, i], lg.p_ee[:, j], label=name, **_style(k))
            if _stopped(lg):
                ax.plot(lg.p_ee[-1, i], lg.p_ee[-1, j], "x", color=f"C{k}", ms=9, mew=2, label=f"{name} stopped here")
        # the desired path on top, thin and dashed: visible even where the actual paths lie on it
        ax.plot(first.p_des[:, i], first.p_des[:, j], color="k", ls=(0, (4, 3)), lw=1.1, label="desired", zorder=5)
        ax.set_xlabel(f"world {world[i]} [m]")
        ax.set_ylabel(f"world {world[j]} [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best", framealpha=0.8)
    plane = " and ".join(world[i] + world[j] for i, j in panels)
    kind = "plane" if len(panels) == 1 else "projections"
    fig.suptitle(f"End-effector path, world {plane} {kind} (cf. paper Fig. 6)")
    fig.tight_layout()
    p = out_dir / "fig6_path.png"
    _save(fig, p)
    plt.close(fig)
    written.append(p)

    # Fig. 7: |e| on a log scale
    fig, ax = plt.subplots(m, 1, figsize=(8, 2.4 * m + 0.6), sharex=True, squeeze=False)
    for i, a in enumerate(axes):
        for k, name in enumerate(names):
            lg = logs[name]
            ax[i, 0].semilogy(lg.t, np.maximum(np.abs(lg.e[:, i]), 1e-12), label=name, **_style(k))
            _mark_stop(ax[i, 0], lg, k, name, label=i == 0)
        ax[i, 0].set_ylabel(f"|e_{a}| [{_unit(a, 'pos')}]")
        ax[i, 0].grid(alpha=0.3, which="both")
    ax[-1, 0].set_xlabel("t [s]")
    fig.suptitle("Tracking errors, log scale (cf. paper Fig. 7)")
    _legend(fig, ax)
    p = out_dir / "fig7_errors_log.png"
    _save(fig, p)
    plt.close(fig)
    written.append(p)

    # Fig. 8: Fx zoom after the force starts
    t0 = t_force_on if t_force_on is not None else transient
    fig, ax = plt.subplots(m, 1, figsize=(8, 2.4 * m + 0.6), sharex=True, squeeze=False)
    for i, a in enumerate(axes):
        for k, name in enumerate(names):
            lg = logs[name]
            sel = (lg.t >= t0) & (lg.t <= t0 + 0.5)
            ax[i, 0].plot(lg.t[sel], lg.Fx[sel, i], label=name, **_style(k))
            _mark_stop(ax[i, 0], lg, k, name, t_window=(t0, t0 + 0.5), label=i == 0)
        ax[i, 0].set_ylabel(f"Fx_{a} [{_unit(a, 'force')}]")
        ax[i, 0].grid(alpha=0.3)
    ax[-1, 0].set_xlabel("t [s]")
    stopped = [f"{n} (t = {float(logs[n].t[-1]):.3g} s)" for n in names if _stopped(logs[n]) and logs[n].t[-1] < t0]
    fig.suptitle(
        f"Control inputs from t = {t0:g} s (chattering; cf. paper Fig. 8)"
        + (f"\nstopped before the window: {', '.join(stopped)}" if stopped else "")
    )
    _legend(fig, ax)
    p = out_dir / "fig8_control_zoom.png"
    _save(fig, p)
    plt.close(fig)
    written.append(p)
    return written

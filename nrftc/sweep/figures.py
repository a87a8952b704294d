"""The figures of a sweep report, every axis and colour bar labelled with its unit.

* One axis (:func:`one_axis`): each main metric against the axis per controller (mean over
  repeats, min-max band), the success limit as a dashed line; the success rate below.
* Two axes of a grid (:func:`two_axes`): per controller a map of the success rate and one of
  log10 of the error metric (median over repeats); the boundary where the controller stops working
  (success rate 0.5) is drawn along the cell edges, a staircase, never through a cell.
* Otherwise (:func:`scatter`): the error against each axis, one marker per run: a filled circle
  works, an x does not; the success limit dashed; one legend for colours and markers.

Labels come from declarations, never from raw column names: a metric's name and unit from
:data:`~nrftc.sweep.spec.METRIC_LABELS` / :func:`~nrftc.sweep.spec.metric_unit`, an axis's unit
from the sweep file (``unit:``) or :data:`~nrftc.sweep.spec.AXIS_UNITS`. An axis is drawn on a log
scale only when its values are log-spaced (``logspace``, ``loguniform``, a geometric ``values``
list), else linearly.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .spec import PER_AXIS_METRICS
from .units import AXIS_UNITS, METRIC_LABELS, geometric, metric_unit


def plt_agg():
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def metric_value(row: dict[str, Any], metric: str, task_axes: Sequence[str]) -> float:
    """A row's value of ``metric``: the column itself, or the max over task axes for a per-axis metric."""
    if metric in row:
        v = row[metric]
        return math.nan if v is None else float(v)
    raw = [row.get(f"{metric}.{a}") for a in task_axes]
    vals = [math.nan if v is None else float(v) for v in raw]
    if not vals or any(math.isnan(v) for v in vals):
        return math.nan
    return max(vals)


def _with_unit(text: str, unit: str) -> str:
    return f"{text} [{unit}]" if unit else text


def metric_label(metric: str, task_axes: Sequence[str], log10: bool = False) -> str:
    """``max |e| after (worst axis) [m]``, or with ``log10`` ``log10(max |e| after, worst axis) [log10 m]``."""
    base, _, ax = metric.partition(".")
    name = METRIC_LABELS.get(metric, METRIC_LABELS.get(base, metric))
    if base in PER_AXIS_METRICS:
        name = f"{name}, axis {ax}" if ax else f"{name}, worst axis"
    unit = metric_unit(metric, list(task_axes))
    if unit == "1":
        unit = "1" if not log10 else ""
    if log10:
        return _with_unit(f"log10({name})", f"log10 {unit}" if unit else "")
    return _with_unit(name, unit)


def axis_unit(axis: dict[str, Any]) -> str:
    """An axis's unit from the results' metadata (older tables: from its key)."""
    if "unit" in axis:
        return str(axis["unit"])
    key = str(axis.get("key", ""))
    return AXIS_UNITS.get("urdf.mass" if key.startswith("urdf.mass") else key, "")


def axis_label(axis: dict[str, Any]) -> str:
    """``link_mass [kg]``: the axis's column and its unit (``[1]``: dimensionless)."""
    return _with_unit(str(axis["column"]), axis_unit(axis))


def axis_is_log(axis: dict[str, Any], values: Sequence[Any]) -> bool:
    """Whether to draw the axis on a log scale: its values are log-spaced (metadata, or a geometric list)."""
    if "scale" in axis:
        return axis["scale"] == "log"
    return bool(axis.get("log")) or geometric(tuple(values))


def upper_limit(success: dict[str, Any], metric: str) -> float | None:
    """The success threshold ``metric <= x`` (None if the metric has no upper bound)."""
    b = success.get(metric) or {}
    return float(b["max"]) if "max" in b else None


def _mean(xs: list[float]) -> float:
    good = [x for x in xs if not math.isnan(x)]
    return sum(good) / len(good) if good else math.nan


def _median(xs: list[float]) -> float:
    good = sorted(x for x in xs if not math.isnan(x))
    if not good:
        return math.nan
    n = len(good)
    return good[n // 2] if n % 2 else 0.5 * (good[n // 2 - 1] + good[n // 2])


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _limit_line(ax, limit: float | None, unit: str, horizontal: bool = True) -> None:
    if limit is not None and limit > 0:
        ax.axhline(limit, color="k", ls="--", lw=1.2, label=f"success limit {limit:g} {unit}".rstrip())


def one_axis(rows, axis, ctrls, metrics, task_axes, success, fig_dir: Path) -> list[Path]:
    """The one-axis figure (module docstring); returns its path in a list."""
    plt = plt_agg()
    col = axis["column"]
    xs = sorted({r[col] for r in rows}, key=lambda v: (isinstance(v, str), v))
    numeric = all(isinstance(x, (int, float)) for x in xs)
    pos = xs if numeric else list(range(len(xs)))
    fig, axs = plt.subplots(len(metrics) + 1, 1, figsize=(7, 3 * (len(metrics) + 1)), sharex=True)
    colors: dict[str, Any] = {}
    for k, metric in enumerate(metrics):
        ax = axs[k]
        for c in ctrls:
            mine = [r for r in rows if r["controller"] == c]
            mean, lo, hi = [], [], []
            for x in xs:
                vals = [metric_value(r, metric, task_axes) for r in mine if r[col] == x]
                good = [v for v in vals if not math.isnan(v)]
                mean.append(_mean(vals))
                lo.append(min(good) if good else math.nan)
                hi.append(max(good) if good else math.nan)
            (line,) = ax.plot(pos, mean, marker="o", label=f"{c} (mean; band: min-max)", color=colors.get(c))
            colors[c] = line.get_color()
            ax.fill_between(pos, lo, hi, color=colors[c], alpha=0.2)
        _limit_line(ax, upper_limit(success, metric), metric_unit(metric, task_axes))
        ax.set_ylabel(metric_label(metric, task_axes))
        ax.set_yscale("log")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    ax = axs[-1]
    for c in ctrls:
        mine = [r for r in rows if r["controller"] == c]
        rate = [_mean([1.0 if r["success"] else 0.0 for r in mine if r[col] == x]) for x in xs]
        ax.plot(pos, rate, marker="o", color=colors.get(c), label=c)
    ax.set_ylabel("success rate [1]")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel(axis_label(axis))
    ax.grid(True, alpha=0.3)
    if numeric and axis_is_log(axis, xs):
        ax.set_xscale("log")
    if not numeric:
        ax.set_xticks(range(len(xs)), [str(x) for x in xs])
    axs[0].set_title(f"against {col}: mean over repeats, band min-max")
    fig.tight_layout()
    p = fig_dir / "axis_metric.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return [p]


def boundary_segments(works: Any) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The edges between cells that work and cells that do not, in cell coordinates (cell (i, j) spans
    ``[j - 0.5, j + 0.5] x [i - 0.5, i + 0.5]``): a staircase along the cell boundaries.

    Args:
        works: (ny, nx) array: 1.0 works, 0.0 does not, NaN no data (no edge drawn next to it).

    Returns:
        Segments ``((x0, y0), (x1, y1))``.
    """
    import numpy as np

    w = np.asarray(works, dtype=float)
    segs = []
    ny, nx = w.shape
    for i in range(ny):
        for j in range(nx):
            if np.isnan(w[i, j]):
                continue
            if j + 1 < nx and not np.isnan(w[i, j + 1]) and w[i, j] != w[i, j + 1]:
                segs.append(((j + 0.5, i - 0.5), (j + 0.5, i + 0.5)))
            if i + 1 < ny and not np.isnan(w[i + 1, j]) and w[i, j] != w[i + 1, j]:
                segs.append(((j - 0.5, i + 0.5), (j + 0.5, i + 0.5)))
    return segs


def two_axes(rows, axes, ctrls, metric, task_axes, success, fig_dir: Path) -> list[Path]:
    """The robustness maps of a two-axis grid, one figure per controller (module docstring)."""
    import numpy as np
    from matplotlib.collections import LineCollection

    plt = plt_agg()
    cx, cy = (a["column"] for a in axes)
    xs = sorted({r[cx] for r in rows})
    ys = sorted({r[cy] for r in rows})
    limit = upper_limit(success, metric)
    out = []
    for c in ctrls:
        succ = np.full((len(ys), len(xs)), np.nan)
        err = np.full((len(ys), len(xs)), np.nan)
        cell: dict[tuple[int, int], list[dict]] = defaultdict(list)
        for r in rows:
            if r["controller"] == c:
                cell[(ys.index(r[cy]), xs.index(r[cx]))].append(r)
        for (i, j), rs in cell.items():
            succ[i, j] = _mean([1.0 if r["success"] else 0.0 for r in rs])
            e = _median([metric_value(r, metric, task_axes) for r in rs])
            err[i, j] = math.log10(e) if e > 0 else np.nan
        works = np.where(np.isnan(succ), np.nan, (succ >= 0.5).astype(float))
        segs = boundary_segments(works)
        fig, axs = plt.subplots(1, 2, figsize=(11.5, 4.8))
        panels = (
            (axs[0], succ, "success rate (share of runs that work)", "success rate [1]", "RdYlGn"),
            (axs[1], err, "error (median over repeats)", metric_label(metric, task_axes, log10=True), "viridis"),
        )
        for ax, data, title, bar_label, cmap in panels:
            im = ax.imshow(
                data,
                origin="lower",
                aspect="auto",
                cmap=cmap,
                vmin=0.0 if cmap == "RdYlGn" else None,
                vmax=1.0 if cmap == "RdYlGn" else None,
            )
            bar = fig.colorbar(im, ax=ax)
            bar.set_label(bar_label)
            if cmap != "RdYlGn" and limit is not None and limit > 0 and np.isfinite(np.nanmax(err)):
                lo, hi = np.nanmin(err), np.nanmax(err)
                if lo <= math.log10(limit) <= hi:
                    bar.ax.axhline(math.log10(limit), color="r", lw=3)
                    ax.set_title(f"{title}; red on the bar: the success limit", fontsize=10)
            if segs:
                ax.add_collection(LineCollection(segs, colors="k", linewidths=2.5))
            ax.set_xticks(range(len(xs)), [_fmt(x) for x in xs], rotation=45)
            ax.set_yticks(range(len(ys)), [_fmt(y) for y in ys])
            ax.set_xlim(-0.5, len(xs) - 0.5)
            ax.set_ylim(-0.5, len(ys) - 0.5)
            ax.set_xlabel(axis_label(axes[0]))
            ax.set_ylabel(axis_label(axes[1]))
            if not ax.get_title():
                ax.set_title(title)
        crit = (
            f"; works: {METRIC_LABELS.get(metric, metric)} <= {limit:g} {metric_unit(metric, task_axes)}"
            if limit
            else ""
        )
        fig.suptitle(f"{c}: robustness map (black edges: where it stops working{crit})")
        fig.tight_layout()
        p = fig_dir / f"map_{c}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    return out


def scatter(rows, axes, ctrls, metric, task_axes, success, fig_dir: Path) -> list[Path]:
    """The error against each axis, one figure per axis (module docstring)."""
    from matplotlib.lines import Line2D

    plt = plt_agg()
    limit = upper_limit(success, metric)
    unit = metric_unit(metric, task_axes)
    out = []
    for axis in axes:
        col = axis["column"]
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        handles = []
        cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for k, c in enumerate(ctrls):
            mine = [r for r in rows if r["controller"] == c and isinstance(r[col], (int, float))]
            x = [r[col] for r in mine]
            y = [metric_value(r, metric, task_axes) for r in mine]
            ok = [bool(r["success"]) for r in mine]
            color = cycle[k % len(cycle)]
            ax.scatter([a for a, s in zip(x, ok) if s], [b for b, s in zip(y, ok) if s], marker="o", s=30, color=color)
            ax.scatter([a for a, s in zip(x, ok) if not s], [b for b, s in zip(y, ok) if not s], marker="x", s=36,
                       color=color)  # fmt: skip
            handles.append(Line2D([], [], color=color, marker="s", ls="", ms=8, label=c))
        handles.append(Line2D([], [], color="0.3", marker="o", ls="", label="works"))
        handles.append(Line2D([], [], color="0.3", marker="x", ls="", label="does not work"))
        if limit is not None and limit > 0:
            _limit_line(ax, limit, unit)
            handles.append(Line2D([], [], color="k", ls="--", label=f"success limit {limit:g} {unit}".rstrip()))
        ax.set_yscale("log")
        if axis_is_log(axis, [r[col] for r in rows]):
            ax.set_xscale("log")
        ax.set_xlabel(axis_label(axis))
        ax.set_ylabel(metric_label(metric, task_axes))
        ax.legend(handles=handles, fontsize=8, loc="best")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title(f"{METRIC_LABELS.get(metric, metric)} against {col}, one marker per run")
        fig.tight_layout()
        safe = "".join(ch if ch.isalnum() else "_" for ch in col)
        p = fig_dir / f"scatter_{safe}.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        out.append(p)
    return out

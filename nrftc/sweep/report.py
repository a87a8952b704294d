"""``report.md`` and ``figures/`` of a sweep, from ``results.parquet`` alone.

* Figures (:mod:`nrftc.sweep.figures`): for one axis, each main metric against it per controller
  and the success rate; for a two-axis grid, per controller the robustness maps (success rate, log10
  error, the boundary where it stops working along the cell edges); otherwise the error against each
  axis (one marker per run). Every axis and colour bar carries its unit.
* Scorecard: per controller the success rate overall and per value of each axis, the counts of
  ``ok``/``failed``/``diverged`` runs, the median error; the overall score is the success rate.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..core.io import md_text
from ..output.rundir import write_text
from .figures import _fmt, _median, metric_label, metric_value, one_axis, scatter, two_axes
from .results import RESULTS, load_results
from .units import metric_unit

__all__ = ["metric_value", "render_report", "scorecard"]


def _error_metric(meta: dict[str, Any], columns: Sequence[str]) -> str:
    """The metric the maps show: the first success metric, else ``max_abs_after``; per-axis -> worst axis."""
    succ = list(meta.get("success") or {})
    return succ[0] if succ else "max_abs_after"


def scorecard(rows: list[dict[str, Any]], meta: dict[str, Any]) -> list[str]:
    """The scorecard tables (markdown lines): per controller overall, then per axis value."""
    ctrls = meta.get("controllers") or sorted({r["controller"] for r in rows})
    task_axes = meta.get("task_axes") or []
    metric = _error_metric(meta, list(rows[0]) if rows else [])
    median = md_text(f"median {metric_label(metric, task_axes)}")
    lines = [
        f"| controller | runs | works | score (success rate) | ok | failed | diverged | {median} |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in ctrls:
        mine = [r for r in rows if r["controller"] == c]
        if not mine:
            continue
        n = len(mine)
        works = sum(1 for r in mine if r["success"])
        counts = {s: sum(1 for r in mine if r["status"] == s) for s in ("ok", "failed", "diverged")}
        med = _median([metric_value(r, metric, task_axes) for r in mine])
        lines.append(
            f"| {c} | {n} | {works} | {works / n:.2f} | {counts['ok']} | {counts['failed']} | {counts['diverged']} | "
            f"{med:.3g} |"
        )
    for ax in meta.get("axes") or []:
        col = ax["column"]
        vals = sorted({r[col] for r in rows if col in r}, key=lambda v: (isinstance(v, str), v))
        groups: list[Any]
        edges: list[float] | None = None
        if len(vals) > 12:  # continuous axis: quartile bins
            import numpy as np

            nums = sorted(float(v) for v in vals)
            edges = [float(e) for e in np.quantile(nums, [0, 0.25, 0.5, 0.75, 1.0])]
            labels = [f"{edges[i]:.3g}-{edges[i + 1]:.3g}" for i in range(4)]
            groups = list(range(4))
        else:
            labels = [_fmt(v) for v in vals]
            groups = list(vals)

        def key(r: dict[str, Any], col: str = col, edges: list[float] | None = edges) -> Any:
            if edges is None:
                return r[col]
            v = float(r[col])
            return next((i for i in range(4) if v <= edges[i + 1]), 3)

        lines += [
            "",
            f"Success rate per value of `{col}`" + (" " + md_text(f"[{ax['unit']}]") if ax.get("unit") else "") + ":",
            "",
            "| controller | " + " | ".join(labels) + " |",
            "|---|" + "---|" * len(labels),
        ]
        for c in ctrls:
            cells = []
            for g in groups:
                rs = [r for r in rows if r["controller"] == c and key(r) == g]
                cells.append("-" if not rs else f"{sum(1 for r in rs if r['success']) / len(rs):.2f}")
            lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return lines


def render_report(out_dir: str | os.PathLike) -> Path:
    """Write ``report.md`` and ``figures/`` of a sweep folder from its ``results.parquet`` alone.

    Returns:
        The report path.

    Raises:
        FileNotFoundError (as :class:`~nrftc.sweep.SweepError`): no results table in the folder.
    """
    from .spec import SweepError

    d = Path(out_dir)
    if not (d / RESULTS).is_file():
        raise SweepError("--report", str(d), f"no {RESULTS} in this folder (not a sweep folder, or nothing ran)")
    rows, meta = load_results(d)
    fig_dir = d / "figures"
    fig_dir.mkdir(exist_ok=True)
    for old in fig_dir.glob("*.png"):
        old.unlink()
    ctrls = meta.get("controllers") or sorted({r["controller"] for r in rows})
    task_axes = meta.get("task_axes") or []
    axes = [a for a in meta.get("axes") or [] if len({repr(r.get(a["column"])) for r in rows}) > 1]
    metric = _error_metric(meta, list(rows[0]) if rows else [])  # a one-value axis is a constant here
    success = meta.get("success") or {}
    figs: list[Path] = []
    if rows and axes:
        if len(axes) == 1:
            figs = one_axis(rows, axes[0], ctrls, list(success or [metric]), task_axes, success, fig_dir)
        elif len(axes) == 2 and meta.get("mode") == "grid":
            figs = two_axes(rows, axes, ctrls, metric, task_axes, success, fig_dir)
        else:
            figs = scatter(rows, axes, ctrls, metric, task_axes, success, fig_dir)
    succ = meta.get("success") or {}
    crit = ", ".join(
        f"{k} {'<=' if 'max' in b else '>='} {b.get('max', b.get('min'))} {metric_unit(k, task_axes)}".rstrip()
        for k, b in succ.items()
    )
    points = len({r["config_hash"] for r in rows})
    lines = [
        f"# Sweep {meta.get('name', d.name)}",
        "",
        f"Base `{meta.get('base', '')}`; mode {meta.get('mode')}, {points} points x {len(ctrls)} controllers "
        f"({len(rows)} runs), repeats {meta.get('repeats')}, seed {meta.get('seed')}.",
        "",
        f"Works = the run finished (`ok`){' and ' + crit if crit else ''}.",
        "",
        "## Scorecard",
        "",
        *scorecard(rows, meta),
        "",
    ]
    if figs:
        lines += ["## Figures", ""] + [f"![{p.stem}](figures/{p.name})" for p in figs] + [""]
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        lines += ["## Runs that stopped early (first 20)", ""]
        lines += [f"- point {r['point_id']} {r['controller']}: {r['status']}: {r['reason']}" for r in bad[:20]]
        lines.append("")
    return write_text(d / "report.md", "\n".join(lines))

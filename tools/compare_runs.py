#!/usr/bin/env python3
"""Compare two run directories of the same config: how far apart their logs and metrics are.

For a change that is meant to alter results only in the last bits (a faster formula, another
summation order), run the config before and after (``nrftc run CONFIG --out DIR --no-html
--no-figures``) and compare: per controller, the largest difference of every ``.npz`` array (absolute,
and relative to the array's largest magnitude) and the relative difference of every numeric
``metrics.json`` field. Prints a table and exits 0; ``--max-rel X`` exits 1 when an array differs by
more than X relative.

Usage::

    python tools/compare_runs.py OLD_DIR NEW_DIR [--arrays tau e s] [--max-rel 1e-9]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np


def array_diffs(old: Path, new: Path, only: list[str] | None) -> list[tuple[str, float, float]]:
    """``(name, max |a - b|, max |a - b| / max |a|)`` for every float array the two ``.npz`` files share."""
    out = []
    with np.load(old) as a, np.load(new) as b:
        for key in a.files:
            if key not in b.files or (only and key not in only) or a[key].dtype.kind not in "fb":
                continue
            x, y = a[key].astype(float), b[key].astype(float)
            if x.shape != y.shape:
                out.append((key, math.inf, math.inf))
                continue
            d = float(np.max(np.abs(x - y))) if x.size else 0.0
            scale = float(np.max(np.abs(x))) if x.size else 0.0
            out.append((key, d, d / scale if scale > 0 else (0.0 if d == 0 else math.inf)))
    return out


def metric_diffs(old: Path, new: Path) -> list[tuple[str, str, float, float, float]]:
    """``(controller, metric, old, new, relative difference)`` for every numeric metric.

    A per-axis metric (a list) counts by its entry that differs most, relative to the list's largest magnitude.
    """
    a, b = json.loads(old.read_text()), json.loads(new.read_text())
    out = []
    for ctrl, ma in a.items():
        mb = b.get(ctrl, {})
        if not isinstance(ma, dict) or not isinstance(mb, dict):
            continue
        for key, va in ma.items():
            vb = mb.get(key)
            if key == "wall_time" or isinstance(va, bool):
                continue
            xa, xb = as_numbers(va), as_numbers(vb)
            if xa is None or xb is None or len(xa) != len(xb) or not xa:
                continue
            d = max(abs(p - q) for p, q in zip(xa, xb))
            scale = max(abs(p) for p in xa)
            rel = 0.0 if d == 0 else d / max(scale, 1e-300)
            i = max(range(len(xa)), key=lambda j: abs(xa[j] - xb[j]))
            out.append((ctrl, key, xa[i], xb[i], rel))
    return out


def as_numbers(value: object) -> list[float] | None:
    """A number or a flat list of numbers as a list of floats, else None."""
    items = value if isinstance(value, list) else [value]
    if items and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items):
        return [float(x) for x in items]
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--arrays", nargs="*", help="only these arrays (default: all)")
    ap.add_argument("--max-rel", type=float, help="exit 1 if an array differs by more than this, relative")
    ap.add_argument("--metrics", action="store_true", help="list every metric, not only the five that differ most")
    args = ap.parse_args()
    worst = 0.0
    for npz in sorted(args.old.glob("*.npz")):
        other = args.new / npz.name
        if not other.is_file():
            print(f"{npz.stem}: missing in {args.new}")
            worst = math.inf
            continue
        diffs = array_diffs(npz, other, args.arrays)
        top = sorted(diffs, key=lambda d: -d[2])
        worst = max([worst, *(d[2] for d in diffs)])
        shown = ", ".join(f"{k} {r:.1e}" for k, _, r in top[:6])
        print(f"{npz.stem:<8} arrays, max |diff| / max |old|: {shown}")
    mo, mn = args.old / "metrics.json", args.new / "metrics.json"
    if mo.is_file() and mn.is_file():
        md = sorted(metric_diffs(mo, mn), key=lambda d: -d[4])
        for ctrl, key, va, vb, rel in md if args.metrics else md[:5]:
            print(f"  metric {ctrl}.{key}: {va:.6g} -> {vb:.6g} (rel {rel:.1e})")
    if args.max_rel is not None and worst > args.max_rel:
        print(f"largest relative difference {worst:.2e} > {args.max_rel:g}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

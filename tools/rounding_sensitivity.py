#!/usr/bin/env python3
"""How much a config's results move when the start state moves by one unit in the last place.

A change that alters only the last bits of a control step (another summation order, a compiled
kernel) moves a sliding-mode run by however much the run amplifies rounding: little for a smooth
law, a lot where the robust term switches sign every few steps (chattering) or sensor noise drives
it. This measures that amplification directly, with the code as it is: each controller of the
config runs twice, once from ``q0`` and once from ``q0`` with every entry moved to the next float
(``np.nextafter``, about 1e-16 relative), and the tool prints the largest difference of the logs
(relative to each array's largest magnitude) and of the metrics, as ``tools/compare_runs.py`` does
for two runs. Compare its figures with those of ``compare_runs.py`` for a change: a change whose
differences are of the same size as one ulp of the start state's is rounding, not a new behaviour.

Usage::

    python tools/rounding_sensitivity.py configs/ur5_circle_pose.yaml [--controller NRFTC] [--set sim.T=5]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from compare_runs import _numbers  # noqa: E402

from nrftc.config import load_experiment  # noqa: E402
from nrftc.experiment import run_controller  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--controller", action="append", help="only these controllers (by name)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override")
    args = ap.parse_args()
    exp = load_experiment(args.config, overrides=args.set)
    q0 = exp.q0.copy()
    for i, (name, _) in enumerate(exp.controller_specs):
        if args.controller and name not in args.controller:
            continue
        runs = []
        for start in (q0, np.nextafter(q0, np.inf)):
            exp.q0 = start
            runs.append(run_controller(exp, exp.build_controllers()[i]))
        exp.q0 = q0
        (la, ma), (lb, mb) = runs
        diffs = []
        for key, x in la.arrays().items():
            y = lb.arrays()[key]
            if x.dtype.kind != "f" or x.shape != y.shape or not x.size:
                continue
            scale = float(np.max(np.abs(x)))
            d = float(np.max(np.abs(x - y)))
            diffs.append((d / scale if scale > 0 else 0.0, key))
        shown = ", ".join(f"{k} {r:.1e}" for r, k in sorted(diffs, reverse=True)[:6])
        print(f"{name:<8} arrays, max |diff| / max |base|: {shown}")
        md = []
        for key, va in ma.items():
            xa, xb = _numbers(va), _numbers(mb.get(key))
            if key == "wall_time" or xa is None or xb is None or len(xa) != len(xb):
                continue
            d = max(abs(p - q) for p, q in zip(xa, xb))
            md.append((d / max(max(abs(p) for p in xa), 1e-300) if d else 0.0, key))
        for rel, key in sorted(md, reverse=True)[:5]:
            print(f"  metric {name}.{key}: rel {rel:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

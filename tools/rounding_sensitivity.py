#!/usr/bin/env python3
"""How much a config's results move when the plant moves by one unit in the last place.

A change that alters only the last bits of a control step (another summation order, a compiled
kernel) moves a sliding-mode run by however much the run amplifies rounding: little for a smooth
law, a lot where the robust term switches sign every few steps (chattering) or sensor noise drives
it. This measures that amplification directly, with the code as it is: each controller of the
config runs twice, once as configured and once with every link mass of the plant moved to the next
float (``np.nextafter``, 1e-16 relative: a rounding-sized change of every step's dynamics, as a
change of summation order is; a one-ulp change of the start state alone can be damped out by the
transient before the sliding phase, where the amplification happens), and the tool prints the
largest difference of the logs (relative to each array's largest magnitude) and of the metrics, as
``tools/compare_runs.py`` does for two runs. Compare its figures with those of ``compare_runs.py``
for a change: differences of the same size as this one-ulp plant's are rounding, not a new behaviour.

Usage::

    python tools/rounding_sensitivity.py configs/ur5_circle_pose.yaml [--controller NRFTC] [--set sim.T=5] [--rel 1e-14]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from compare_runs import as_numbers  # noqa: E402

from nrftc.config import load_experiment  # noqa: E402
from nrftc.experiment import run_controller  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--controller", action="append", help="only these controllers (by name)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="config override")
    ap.add_argument(
        "--rel", type=float, default=0.0,
        help="change the masses by this relative amount instead of one ulp (e.g. 1e-14: the size of the "
        "per-step torque differences between two implementations)",
    )  # fmt: skip
    args = ap.parse_args()
    exp = load_experiment(args.config, overrides=args.set)
    model = exp.plant_model
    masses = [model.inertias[j].mass for j in range(len(model.inertias))]

    def set_masses(values: list[float]) -> None:
        for j, value in enumerate(values):
            inertia = model.inertias[j]
            inertia.mass = value
            model.inertias[j] = inertia

    # one ulp up on every link (a link whose centre of mass lies on its joint axis, as a UR5's first
    # link's does, would not change the dynamics alone)
    def nudge(mm: float) -> float:
        return (mm * (1.0 + args.rel) if args.rel else float(np.nextafter(mm, np.inf))) if mm > 0 else mm

    nudged = [nudge(mm) for mm in masses]
    for i, (name, _) in enumerate(exp.controller_specs):
        if args.controller and name not in args.controller:
            continue
        runs = []
        for values in (masses, nudged):
            set_masses(values)
            runs.append(run_controller(exp, exp.build_controllers()[i]))
        set_masses(masses)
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
            xa, xb = as_numbers(va), as_numbers(mb.get(key))
            if key == "wall_time" or xa is None or xb is None or len(xa) != len(xb):
                continue
            d = max(abs(p - q) for p, q in zip(xa, xb))
            md.append((d / max(max(abs(p) for p in xa), 1e-300) if d else 0.0, key))
        for rel, key in sorted(md, reverse=True)[:5]:
            print(f"  metric {name}.{key}: rel {rel:.1e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

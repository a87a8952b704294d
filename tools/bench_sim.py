#!/usr/bin/env python3
"""Wall time and real-time factor of full simulated runs, per controller.

Runs each config's controllers for its full T (the paper case: 10 s, RK4 plant at
1 ms, control at 1 kHz) exactly as ``nrftc run`` does (plant, controller, logging),
without writing files, and prints per controller: wall time [s], real-time factor
(simulated time / wall time) and the time per control step [us].

Usage::

    python tools/bench_sim.py [CONFIG ...] [--repeat 3]

Default configs: configs/paper_table2.yaml, and the larger-arm configs when present.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nrftc.config import load_experiment  # noqa: E402

DEFAULTS = ["configs/paper_table2.yaml", "configs/ur5_circle_pose.yaml", "configs/panda_figure8.yaml"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="*")
    ap.add_argument("--repeat", type=int, default=3, help="runs per controller; the fastest is reported")
    args = ap.parse_args()
    configs = args.configs or [c for c in DEFAULTS if (ROOT / c).is_file()]
    print(f"{'config':<28} {'controller':<18} {'T [s]':>6} {'wall [s]':>9} {'x real time':>12} {'us/step':>8}")
    for cfg in configs:
        exp = load_experiment(ROOT / cfg if not Path(cfg).is_absolute() else cfg)
        for i, (name, _) in enumerate(exp.controller_specs):
            best = float("inf")
            for _ in range(args.repeat):
                ctrl = exp.build_controllers()[i]
                t0 = time.perf_counter()
                log = exp.simulate(ctrl)
                best = min(best, time.perf_counter() - t0)
            T = float(log.t[-1]) if len(log.t) else 0.0
            steps = max(len(log.t) - 1, 1)
            status = "" if log.status == "ok" else f"  ({log.status})"
            print(
                f"{Path(cfg).stem:<28} {name:<18} {T:>6.2f} {best:>9.3f} {T / best:>12.1f} "
                f"{best / steps * 1e6:>8.1f}{status}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())

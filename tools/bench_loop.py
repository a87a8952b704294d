#!/usr/bin/env python3
"""The real-time loop on the loopback plant: the law's compute time and the loop's period error, per arm.

Runs ``nrftc hw run`` (:func:`nrftc.hw.run.hw_run`) for one controller of each config against a ``serve-plant``
process it starts, for ``--duration`` seconds, and prints per arm the law's compute time (p50 / p99 / p99.9 /
max [us], and p99 / p50), the period error (p50 / p99 / p99.9 / max [us]), the missed deadlines and the
machine's load average before and after (the numbers follow the load: report it with them).

Usage::

    python tools/bench_loop.py [CONFIG ...] [--controller NRFTC] [--duration 5] [--realtime]

Default configs: configs/paper_table2.yaml (two-link), configs/ur5_circle_pose.yaml (UR5 pose),
configs/panda_figure8.yaml (Panda pose).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from nrftc.hw.run import hw_run, machine_load  # noqa: E402

DEFAULT = ["configs/paper_table2.yaml", "configs/ur5_circle_pose.yaml", "configs/panda_figure8.yaml"]


def _pct(d: dict) -> str:
    return " / ".join(f"{d[k]:.1f}" for k in ("p50", "p99", "p99.9", "max"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="*", default=DEFAULT)
    ap.add_argument("--controller", default="NRFTC", help="the controller of each config (default NRFTC)")
    ap.add_argument("--duration", type=float, default=5.0, help="seconds of loop per arm (default 5)")
    ap.add_argument("--realtime", action="store_true", help="SCHED_FIFO for the loop and the plant")
    args = ap.parse_args(argv)
    os.chdir(ROOT)
    print(f"before: {machine_load()}; duration {args.duration:g} s per arm; realtime {args.realtime}")
    print(
        "| config | compute p50 / p99 / p99.9 / max [us] | compute p99 / p50 [-] | period error p50 / p99 / p99.9 / "
        "max [us] | missed [-] |"
    )
    print("|---|---|---|---|---|")
    for cfg in args.configs:
        with tempfile.TemporaryDirectory() as tmp:
            res = hw_run(cfg, controller=args.controller, duration=args.duration, out_dir=Path(tmp) / "run",
                         html=False, compare_sim=False, realtime=args.realtime)  # fmt: skip
        lp = res.metrics[args.controller]["loop"]
        c = lp["compute_us"]
        print(
            f"| {cfg} | {_pct(c)} | {c['p99'] / max(c['p50'], 1e-9):.2f} | {_pct(lp['period_error_us'])} | "
            f"{lp['missed_deadlines']} of {lp['ticks']} |"
        )
    print(f"after: {machine_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Wall time of whole simulated runs, and side by side with the perf floor's tight RK4 loop when it is there.

Runs each config's controllers for its full T (the paper case: 10 s, RK4 plant at 1 ms,
control at 1 kHz) exactly as ``nrftc run`` does (plant with the human force and the
disturbance, controller, reference, the full log), without writing files, and prints per controller
the wall time [s], the real-time factor and the time per control step [us]. With the optional perf
floor (an external folder: ``--floor DIR``, ``$NRFTC_PERF_FLOOR``, or found beside the checkout; see
:func:`_benchlib.floor_dir`) it also runs, in the same process and interleaved round by round, the
floor's 10 s RK4 loop with its ``tight`` step on the same kind of arm (no force, no disturbance, no
log) and prints its wall time and the ratio (median of the per-round ratios); without it those
columns are skipped (one line says so).

With ``--engine NAME`` (e.g. ``mujoco``) it also runs each controller with ``plant.engine: NAME``, interleaved
round by round with the config's own engine, and prints that run's wall time and its ratio to the first.

With ``--split`` it also times the control step inside the run (a wrapper around
``Controller.compute``) and prints the rest of the run per step (plant, reference, force,
disturbance, log) beside the floor's RK4 loop with no controller (tau = 0: its four ABA, three
integrates and the vector arithmetic), and their ratio: the part of a run outside the control step.

Usage::

    python tools/bench_sim.py [CONFIG ...] [--rounds 5] [--floor DIR] [--controller NAME] [--split] [--engine NAME]

With the perf floor's C++ build (its ``cxx/``, built once: minutes, into ``$NRFTC_CXX_FLOOR_DIR`` or
``~/.cache/nrftc/cxx-floor``) it also runs that binary once per round: its 10 s RK4 closed loop of the tight
law on Pinocchio's C++ API, scaled to the config's T; the ratio is the toolkit's run over the C++ run.

Default configs: configs/paper_table2.yaml, configs/ur5_circle_pose.yaml, configs/panda_figure8.yaml.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

import _benchlib as bl  # noqa: E402

from nrftc.experiment.config import load_experiment  # noqa: E402

DEFAULTS = ["configs/paper_table2.yaml", "configs/ur5_circle_pose.yaml", "configs/panda_figure8.yaml"]
FLOOR_ARM = {2: "planar2", 6: "ur5", 7: "panda"}  # by the number of joints


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="*")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds per controller")
    ap.add_argument("--floor", metavar="DIR", help=bl.FLOOR_HELP)
    ap.add_argument("--controller", action="append", help="only the controllers of this name (repeatable)")
    ap.add_argument("--split", action="store_true", help="also the run minus its control step vs the floor's RK4 part")
    ap.add_argument(
        "--engine", metavar="NAME", help="also the same runs on plant.engine NAME (e.g. mujoco), side by side"
    )
    args = ap.parse_args()
    configs = args.configs or [c for c in DEFAULTS if (ROOT / c).is_file()]
    fdir = bl.floor_dir(args.floor)
    floor = bl.load_floor(fdir) if fdir else None
    if (note := bl.floor_note(fdir)) is not None:
        print(note)
    cxx, cxx_note = bl.CxxFloor.find(fdir)
    if cxx_note is not None:
        print(cxx_note)
    print(
        f"{'config':<18} {'controller':<8} {'T [s]':>5} {'wall [s]':>8} {'x real':>7} {'us/step':>7}"
        + (f" {'floor [s]':>9} {'ratio':>6}" if floor else "")
        + (f" {'ctrl us':>7} {'rest us':>7}" if args.split else "")
        + (f" {'fl rk4 us':>9} {'rest ratio':>10}" if args.split and floor else "")
        + (f" {args.engine + ' [s]':>12} {'ratio':>6}" if args.engine else "")
        + (f" {'C++ [s]':>8} {'ratio':>6}" if cxx else "")
    )
    for cfg in configs:
        path = ROOT / cfg if not Path(cfg).is_absolute() else cfg
        exp = load_experiment(path)
        exp_e = load_experiment(path, [f"plant.engine={args.engine}"]) if args.engine else None
        for i, (name, _) in enumerate(exp.controller_specs):
            if args.controller and name not in args.controller:
                continue
            last: dict = {}
            ctrl_s: list[float] = []

            def run_toolkit(i=i, exp=exp, last=last, ctrl_s=ctrl_s):
                ctrl = exp.build_controllers()[i]
                if args.split:  # time the control step inside the run
                    compute, clock, spent = ctrl.compute, time.perf_counter, [0.0]

                    def timed(*a, _c=compute, _s=spent, **kw):
                        t0 = clock()
                        out = _c(*a, **kw)
                        _s[0] += clock() - t0
                        return out

                    ctrl.compute = timed
                last["log"] = exp.simulate(ctrl)
                if args.split:
                    ctrl_s.append(spent[0])

            fns = [run_toolkit]
            if floor is not None:
                ctrl_mod, models, sim = floor
                r = models.load(FLOOR_ARM[exp.robot.nv])
                n_floor = exp.sim.n_control

                def run_floor(r=r, n=n_floor, dt=exp.sim.dt, ctrl_mod=ctrl_mod, sim=sim):
                    sim.sim_rk4(r["model"], ctrl_mod.make_controller(r, dt, "tight"), r["q0"], n, dt)

                fns.append(run_floor)
                if args.split:

                    def run_floor_rk4(r=r, n=n_floor, dt=exp.sim.dt, sim=sim):
                        sim.sim_rk4(r["model"], None, r["q0"], n, dt)

                    fns.append(run_floor_rk4)
            if exp_e is not None:
                fns.append(lambda i=i, exp_e=exp_e: exp_e.simulate(exp_e.build_controllers()[i]))
            cxx_rounds: list[dict] = []
            if cxx is not None:  # its own 10 s RK4 run, once per round between the others
                fns.append(lambda cxx=cxx, rounds=cxx_rounds: rounds.append(cxx.measure(1000)))
            times = bl.interleaved(fns, args.rounds)
            if cxx is not None:
                times.pop()  # the binary's own figure counts, not its process's wall time
                # its loop is 10 s long: scaled to this config's T (both are 1 kHz loops)
                scale = exp.sim.T / 10.0
                times.append([r[bl.CXX_ARMS[exp.robot.nv]]["run_s"] * scale for r in cxx_rounds])
            log = last["log"]
            wall = statistics.median(times[0])
            T = float(log.t[-1]) if len(log.t) else 0.0
            steps = max(len(log.t) - 1, 1)
            status = "" if log.status == "ok" else f"  ({log.status})"
            line = f"{Path(cfg).stem:<18} {name:<8} {T:>5.1f} {wall:>8.3f} {T / wall:>7.1f} {wall / steps * 1e6:>7.1f}"
            if floor is not None:
                line += f" {statistics.median(times[1]):>9.3f} {bl.ratio(times[0], times[1]):>6.2f}"
            if args.split:
                rest = [w - c for w, c in zip(times[0], ctrl_s[-len(times[0]) :])]
                us = 1e6 / steps
                line += f" {statistics.median(ctrl_s) * us:>7.1f} {statistics.median(rest) * us:>7.1f}"
                if floor is not None:
                    fl = statistics.median(times[2]) / exp.sim.n_control * 1e6
                    line += f" {fl:>9.1f} {bl.ratio(rest, times[2]):>10.2f}"
            if exp_e is not None:
                k = -2 if cxx is not None else -1
                line += f" {statistics.median(times[k]):>12.3f} {bl.ratio(times[k], times[0]):>6.2f}"
            if cxx is not None:
                line += f" {statistics.median(times[-1]):>8.3f} {bl.ratio(times[0], times[-1]):>6.2f}"
            print(line + status, flush=True)
    print(
        f"(median of {args.rounds} interleaved rounds; ratio = toolkit / floor, median of the per-round ratios; "
        f"load {bl.load_average()}; floor: {bl.shown_path(fdir)})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

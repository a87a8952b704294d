#!/usr/bin/env python3
"""Time one control step: ``nrftc``'s ``ctrl.compute`` side by side with two tight hand-written steps.

* ``tight``: the toolkit's own law (NRFTC: NFTSM surface eq. 12, equivalent control eq. 15,
  super-twisting eq. 29, ``tau = J^T Fx``, the null-space posture term on the Panda) written
  by hand the way the perf floor writes a step: one ``computeAllTerms``, LAPACK Cholesky
  solves, the task inertia applied as a solve (never formed), the sliding-mode math in plain
  floats; no singularity check, no per-step record. The script first checks that it gives
  the toolkit's torque (to 1e-9 relative) over a trajectory of states.
* ``floor``: optional, an external comparator: the perf floor's own ``tight`` step (its ``ctrl.py``,
  ``--floor DIR`` or found as :func:`_benchlib.floor_dir` says), on its own model of the same arm,
  when that folder exists; without it its columns are skipped (one line says so).
* ``C++``: optional, the perf floor's C++ build (its ``cxx/``: the same tight step on Pinocchio's C++ API with
  Eigen, -O3), built once (minutes, into ``$NRFTC_CXX_FLOOR_DIR`` or ``~/.cache/nrftc/cxx-floor``) and run once
  per round between the others; its ratio is nrftc's step over the C++ step (the limit: issue 31's goal is 2x).

All run interleaved, round by round, in one process; the ratios (median over rounds of the
per-round ratio) are the figures that count on a shared machine.

Usage::

    python tools/bench_control.py [--steps 5000] [--rounds 9] [--arms two_link ur5 panda] [--floor DIR]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

import _benchlib as bl  # noqa: E402

import nrftc  # noqa: E402

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
FLOOR_ARMS = {"two_link": "planar2", "ur5": "ur5", "panda": "panda"}


def make_arm(name: str):
    """Robot, controller and start configuration of each benchmarked arm."""
    if name == "two_link":
        robot = nrftc.load_robot(ROOT / "urdf/two_link_planar.urdf", ee_frame="ee", task="xy", gravity=(0, -9.81, 0))
        q0 = np.array([-0.795, 1.591])
        spec: dict = {"law": "nrftc"}
    elif name == "ur5":
        robot = nrftc.load_robot("ur5", task="pose")
        q0 = np.array([0.2, -1.2, 1.5, -1.8, -1.5, 0.3])
        spec = {"law": "nrftc"}
    elif name == "panda":
        robot = nrftc.load_robot("panda", task="pose")
        q0 = np.array([0.0, -0.4, 0.0, -2.2, 0.0, 1.9, 0.8])
        spec = {"law": "nrftc", "null_space": {"kp": 10.0, "kd": 2.0}}
    else:
        raise SystemExit(f"unknown arm {name!r}; known: two_link, ur5, panda")
    ctrl = nrftc.build_controller(robot, spec, dt=1e-3, q_start=q0)
    return robot, ctrl, q0


def make_tight(robot, ctrl):
    """The toolkit's law as one tight hand-written function ``step(q, v, xd, xd_dot, xd_ddot) -> tau``.

    Returns:
        ``(step, reset)``; ``reset()`` clears the super-twisting integral.
    """
    model, data, fid = robot.model, robot.model.createData(), robot.ee_frame_id
    rows = robot.task.index
    full = robot.task.m == 6
    rot = robot.task.rotational
    P = ctrl.law.surface.params
    p = P["gamma"] / P["iota"]
    phim1, pm1, twomp = P["phi"] - 1.0, p - 1.0, 2.0 - p
    axes = [(l1, l2, l1 * P["phi"], 1.0 / (l2 * p)) for l1, l2 in zip(P["lambda1"].tolist(), P["lambda2"].tolist())]
    R = ctrl.law.robust.params
    k1s, k2dts = R["k1"].tolist(), (R["k2"] * ctrl.dt).tolist()
    z = [0.0] * robot.task.m
    ns = ctrl.null_space
    kp, kd, post = (None, None, None) if ns is None else (ns.kp, ns.kd, ns.posture)
    cat, ufp, gfj, gfca, log3 = (
        pin.computeAllTerms,
        pin.updateFramePlacement,
        pin.getFrameJacobian,
        pin.getFrameClassicalAcceleration,
        pin.log3,
    )
    sqrt, copysign = math.sqrt, math.copysign

    def step(q, v, xd, xd_dot, xd_ddot):
        cat(model, data, q, v)
        T = ufp(model, data, fid)
        J = gfj(model, data, fid, LWA)
        dJv = gfca(model, data, fid, LWA).vector
        if not full:
            J, dJv = J[rows], dJv[rows]
        if rot:
            e = (T.translation - xd.translation).tolist() + log3(T.rotation @ xd.rotation.T).tolist()
        else:
            e = (T.translation[rows] - xd).tolist()
        ed = (J @ v - xd_dot).tolist()
        add, b = xd_ddot.tolist(), dJv.tolist()
        rhs = []
        for i, (l1, l2, l1phi, inv_l2p) in enumerate(axes):
            ei, di = e[i], ed[i]
            aep = abs(ei) ** phim1
            ad = abs(di)
            si = ei + l1 * aep * ei + l2 * ad**pm1 * di  # eq. (12)
            sg = (si > 0.0) - (si < 0.0)
            u = -k1s[i] * sqrt(abs(si)) * sg - z[i]  # eq. (29)
            z[i] += k2dts[i] * sg
            a_eq = -inv_l2p * (1.0 + l1phi * aep) * copysign(ad**twomp, di) if di else 0.0  # eq. (15)
            rhs.append(add[i] + a_eq + u - b[i])
        X = dposv(data.M, J.T)[1]  # D^-1 J^T
        A = J @ X  # Lambda^-1
        if kp is None:  # tau = J^T Lambda (a - Jdot v + X^T nle)
            return J.T @ dposv(A, X.T @ data.nle + rhs)[1]
        tau0 = data.M @ (kp * (post - q) - kd * v) + data.nle
        return J.T @ dposv(A, X.T @ (data.nle - tau0) + rhs)[1] + tau0

    def reset():
        z[:] = [0.0] * len(z)

    return step, reset


def states(robot, q0, n, seed=0):
    """A smooth joint trajectory around q0 (n states) and a fixed reference near the start pose."""
    rng = np.random.default_rng(seed)
    amp = 0.2 * rng.uniform(0.5, 1.0, robot.nv)
    t = np.arange(n) * 1e-3
    qs = q0 + np.sin(np.outer(t, 2 * np.pi * 0.5 * np.ones(robot.nv))) * amp
    vs = np.cos(np.outer(t, 2 * np.pi * 0.5 * np.ones(robot.nv))) * amp * np.pi
    pl0 = robot.placement(q0)
    if robot.task.rotational:
        xd = pin.SE3(pl0.rotation, pl0.translation + 0.01)
    else:
        xd = pl0.translation[robot.task.rows] + 0.01
    return qs, vs, xd, np.zeros(robot.task.m)


def breakdown(name, ctrl, tight, q, v, xd, z, n) -> None:
    """Print the thread CPU time [us] of the pieces of one ``ctrl.compute`` at one state (each run n times).

    The whole step, its four Pinocchio calls, the staged step alone (``ctrl.step.run`` with the arguments of
    that state) and, by difference, the Python around them; then the same controller with ``NRFTC_JIT=0``
    (the same stage functions in plain Python), for comparison.
    """
    import os

    from nrftc.control import kernels

    model, data, fid = ctrl.robot.model, ctrl.data, ctrl.robot.ee_frame_id
    pieces = {
        "ctrl.compute (whole step)": lambda: ctrl.compute(0.0, q, v, xd, z, z),
        "tight step (comparator)": lambda: tight(q, v, xd, z, z),
    }

    def pin_calls():
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacement(model, data, fid)
        pin.getFrameJacobian(model, data, fid, LWA)
        pin.getFrameClassicalAcceleration(model, data, fid, LWA)

    pieces["  Pinocchio calls (4)"] = pin_calls
    step, rot = ctrl.step, ctrl.robot.task.rotational
    pin_calls()
    J6 = pin.getFrameJacobian(model, data, fid, LWA)
    a6 = pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector
    pieces["  the staged step (control_step)"] = lambda: step.run(J6, a6, None, q, v, xd, rot, z, z, z)
    os.environ["NRFTC_JIT"] = "0"
    kernels.jit_enabled.cache_clear()
    try:
        py = nrftc.build_controller(ctrl.robot, ctrl.spec, dt=ctrl.dt)
    finally:
        del os.environ["NRFTC_JIT"]
        kernels.jit_enabled.cache_clear()
    pieces["plain-Python stages (NRFTC_JIT=0)"] = lambda: py.compute(0.0, q, v, xd, z, z)
    print(f"-- {name}: CPU time per call [us] (time.thread_time, median of 5 x {n} calls)")
    got = {}
    for label, fn in pieces.items():
        runs = []
        for _ in range(5):
            t0 = time.thread_time()
            for _ in range(n):
                fn()
            runs.append((time.thread_time() - t0) / n * 1e6)
        got[label] = statistics.median(runs)
        print(f"   {got[label]:7.2f}  {label}")
        if label == "  the staged step (control_step)":
            rest = got["ctrl.compute (whole step)"] - got["  Pinocchio calls (4)"] - got[label]
            print(f"   {rest:7.2f}    the rest: argument checks, Python around the calls (by difference)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--arms", nargs="+", default=["two_link", "ur5", "panda"])
    ap.add_argument("--floor", metavar="DIR", help=bl.FLOOR_HELP)
    ap.add_argument("--breakdown", action="store_true", help="also time the pieces of one step (CPU time)")
    args = ap.parse_args()
    fdir = bl.floor_dir(args.floor)
    floor = bl.load_floor(fdir) if fdir else None
    if (note := bl.floor_note(fdir)) is not None:
        print(note)
    cxx, cxx_note = bl.CxxFloor.find(fdir)
    if cxx_note is not None:
        print(cxx_note)
    n = args.steps
    out = []
    for name in args.arms:
        robot, ctrl, q0 = make_arm(name)
        tight, reset = make_tight(robot, ctrl)
        qs, vs, xd, z = states(robot, q0, n)
        ctrl.reset()
        reset()
        worst = 0.0
        for k in range(300):
            a = ctrl.compute(0.0, qs[k], vs[k], xd, z, z)
            b = tight(qs[k], vs[k], xd, z, z)
            worst = max(worst, float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b))))))
        if worst > 1e-9:
            print(f"{name}: the toolkit and the tight step disagree (max rel diff {worst:.2e})", file=sys.stderr)
            return 1
        compute = ctrl.compute

        def run_toolkit(compute=compute, qs=qs, vs=vs, xd=xd, z=z):
            for k in range(n):
                compute(0.0, qs[k], vs[k], xd, z, z)

        def run_tight(tight=tight, qs=qs, vs=vs, xd=xd, z=z):
            for k in range(n):
                tight(qs[k], vs[k], xd, z, z)

        fns = [run_toolkit, run_tight]
        if floor is not None:
            ctrl_mod, models, _ = floor
            r = models.load(FLOOR_ARMS[name])
            fstep = ctrl_mod.make_controller(r, 1e-3, "tight")
            fq, fv, _, _ = states(robot, r["q0"], n)

            def run_floor(fstep=fstep, fq=fq, fv=fv):
                for k in range(n):
                    fstep(fq[k], fv[k], 0.3)

            fns.append(run_floor)
        cxx_rounds: list[dict] = []
        if cxx is not None:  # its own timing of n steps, once per round between the others
            fns.append(lambda cxx=cxx, rounds=cxx_rounds: rounds.append(cxx.measure(n)))
        times = bl.interleaved(fns, args.rounds)
        if cxx is not None:
            times.pop()  # the binary's own figures count, not its process's wall time
            arm = bl.CXX_ARMS[name]
            times.append([r[arm]["step_us"] * n / 1e6 for r in cxx_rounds])
        us = [statistics.median(t) / n * 1e6 for t in times]
        ratios = [bl.ratio(times[0], t) for t in times[1:]]
        out.append((name, robot.nv, ",".join(robot.task.axes), us, ratios, worst))
        if args.breakdown:
            breakdown(name, ctrl, tight, qs[7], vs[7], xd, z, n)
    head = f"{'arm':<9} {'nv':>2} {'task':<16} {'nrftc':>7} {'tight':>7} {'ratio':>6}"
    if floor is not None:
        head += f" {'floor':>7} {'ratio':>6}"
    if cxx is not None:
        head += f" {'C++':>7} {'ratio':>6}"
    print(head + "  same tau (rel)")
    for name, nv, task, us, ratios, worst in out:
        line = f"{name:<9} {nv:>2} {task:<16} {us[0]:>7.1f} {us[1]:>7.1f} {ratios[0]:>6.2f}"
        if floor is not None:
            line += f" {us[2]:>7.1f} {ratios[1]:>6.2f}"
        if cxx is not None:
            line += f" {us[-1]:>7.2f} {ratios[-1]:>6.2f}"
        print(line + f"  {worst:.1e}")
    print(
        f"(us per step, median of {args.rounds} interleaved rounds x {n} steps; ratio = nrftc / comparator, median "
        f"of the per-round ratios; load {bl.load_average()}; python {sys.version.split()[0]}, "
        f"pinocchio {pin.__version__}, numpy {np.__version__}; floor: {bl.shown_path(fdir)})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

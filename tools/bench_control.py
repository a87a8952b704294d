#!/usr/bin/env python3
"""Time one control step: ``nrftc``'s ``ctrl.compute`` vs a minimal hand-written loop.

Both compute the same NRFTC law (NFTSM surface eq. 12, equivalent control eq. 15,
super-twisting eq. 29, tau = J^T Fx, plus the null-space posture term where the arm
is redundant) with the same Pinocchio calls; the script first checks that they
return the same torque (to 1e-9 relative) over a trajectory of states, then times
them interleaved, several rounds, and reports the median per step.

Usage::

    python tools/bench_control.py [--steps 5000] [--rounds 7] [--arms two_link ur5 panda]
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
from scipy.linalg import lapack

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import nrftc  # noqa: E402
from nrftc.task_dynamics import sigma_min_of  # noqa: E402

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def make_arm(name: str):
    """Robot, controller spec, a start state and a reference for each benchmarked arm."""
    if name == "two_link":
        robot = nrftc.load_robot(ROOT / "urdf/two_link_planar.urdf", ee_frame="ee", task="xy", gravity=(0, -9.81, 0))
        q0 = np.array([-0.795, 1.591])
        spec = {"law": "nrftc"}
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


class HandWritten:
    """The same law in one function, with no toolkit objects: what a user would write by hand."""

    def __init__(self, robot, ctrl):
        self.model = robot.model
        self.data = robot.model.createData()
        self.fid = robot.ee_frame_id
        self.rows = robot.task.index
        self.rot = robot.task.rotational
        self.m = robot.task.m
        self.nv = robot.nv
        self.zeros = np.zeros(robot.nv)
        self.eye = np.eye(self.m)
        P = ctrl.law.surface.params
        self.l1 = P["lambda1"].tolist()
        self.l2 = P["lambda2"].tolist()
        self.phi = P["phi"]
        self.p = P["gamma"] / P["iota"]
        R = ctrl.law.robust.params
        self.k1 = R["k1"]
        self.k2dt = R["k2"] * 1e-3
        self.z = np.zeros(self.m)
        self.thr, self.damp = robot.sigma_threshold, robot.damping
        ns = ctrl.null_space
        self.ns = None if ns is None else (ns.kp, ns.kd, ns.posture)

    def step(self, q, v, xd, xd_dot, xd_ddot):
        model, data, fid, rows = self.model, self.data, self.fid, self.rows
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacement(model, data, fid)
        J = pin.getFrameJacobian(model, data, fid, LWA)[rows]
        pin.forwardKinematics(model, data, q, v, self.zeros)
        Jdv = pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector[rows]
        c = lapack.dpotrf(data.M, lower=0, clean=0)[0]
        MiJT = lapack.dpotrs(c, J.T.copy(), lower=0)[0]
        Li = J @ MiJT
        smin = sigma_min_of(J)
        if smin < self.thr:
            tr = float(np.trace(Li))
            Li = Li + max(self.damp**2 * (1 - (smin / self.thr) ** 2) * tr / self.m, 1e-12 * tr) * self.eye
        Dx = lapack.dpotrs(lapack.dpotrf(Li, lower=0, clean=0)[0], self.eye, lower=0)[0]
        Jbar = MiJT @ Dx
        hx = Jbar.T @ data.nle - Dx @ Jdv
        pl = data.oMf[fid]
        if self.rot:
            err = np.empty(6)
            err[:3] = pl.translation - xd.translation
            err[3:] = pin.log3(pl.rotation @ xd.rotation.T)
            e = err[rows]
        else:
            e = pl.translation[rows] - xd
        edot = J @ v - xd_dot
        p, phi = self.p, self.phi
        s, a, g = [], [], []
        for ei, di, l1, l2 in zip(e.tolist(), edot.tolist(), self.l1, self.l2):
            aep = abs(ei) ** (phi - 1)
            ad = abs(di)
            adp = ad ** (p - 1)
            s.append(ei + l1 * aep * ei + l2 * adp * di)
            a.append(-(1 + l1 * phi * aep) * math.copysign(ad ** (2 - p), di) / (l2 * p) if di else 0.0)
            g.append(l2 * p * adp)
        s = np.array(s)
        sg = np.sign(s)
        u = -self.k1 * np.sqrt(np.abs(s)) * sg - self.z
        self.z = self.z + self.k2dt * sg
        Fx = Dx @ (xd_ddot + np.array(a) + u) + hx
        tau = J.T @ Fx
        if self.ns is not None:
            kp, kd, post = self.ns
            tau0 = data.M @ (kp * pin.difference(model, q, post) - kd * v) + data.nle
            tau = tau + tau0 - J.T @ (Jbar.T @ tau0)
        return tau


def states(robot, q0, n, seed=0):
    """A smooth joint trajectory around q0 and a reference near the start pose."""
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
    z = np.zeros(robot.task.m)
    return qs, vs, xd, z


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--arms", nargs="+", default=["two_link", "ur5", "panda"])
    args = ap.parse_args()
    rows = []
    for name in args.arms:
        robot, ctrl, q0 = make_arm(name)
        hand = HandWritten(robot, ctrl)
        qs, vs, xd, z = states(robot, q0, args.steps)
        # same torque first
        ctrl.reset()
        worst = 0.0
        for k in range(200):
            a = ctrl.compute(0.0, qs[k], vs[k], xd, z, z)
            b = hand.step(qs[k], vs[k], xd, z, z)
            worst = max(worst, float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b))))))
        if worst > 1e-9:
            print(f"{name}: the two implementations disagree (max rel diff {worst:.2e})", file=sys.stderr)
            return 1
        t_tool, t_hand = [], []
        for _ in range(args.rounds):
            ctrl.reset()
            t0 = time.perf_counter()
            for k in range(args.steps):
                ctrl.compute(0.0, qs[k], vs[k], xd, z, z)
            t_tool.append((time.perf_counter() - t0) / args.steps * 1e6)
            hand.z[:] = 0.0
            t0 = time.perf_counter()
            for k in range(args.steps):
                hand.step(qs[k], vs[k], xd, z, z)
            t_hand.append((time.perf_counter() - t0) / args.steps * 1e6)
        tt, th = statistics.median(t_tool), statistics.median(t_hand)
        rows.append((name, robot.nv, list(robot.task.axes), tt, th, tt / th, worst))
    print(f"{'arm':<10} {'nv':>3} {'task':<32} {'nrftc [us]':>11} {'hand [us]':>10} {'ratio':>6}  same tau")
    for name, nv, task, tt, th, r, worst in rows:
        print(f"{name:<10} {nv:>3} {','.join(task):<32} {tt:>11.1f} {th:>10.1f} {r:>6.2f}  {worst:.1e}")
    print(
        f"(median of {args.rounds} rounds x {args.steps} steps; python {sys.version.split()[0]}, "
        f"pinocchio {pin.__version__}, numpy {np.__version__})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

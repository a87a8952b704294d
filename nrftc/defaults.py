"""A sensible default experiment for any arm: what ``nrftc run --urdf ARM`` runs.

Choices (each reported to the user by :func:`default_config`'s notes):

* end-effector frame: the shipped robot's default, else the frame deepest in the
  kinematic tree (most joints between it and the root);
* task: ``position`` for arms with 3+ joints, else the two translational axes the
  arm moves most along;
* start: among 400 seeded joint configurations inside the middle 80 % of the joint
  ranges, the one whose task Jacobian has the largest smallest singular value;
* trajectory: the paper's kind of circle (rate pi rad/s) centred on the start
  position, radius 5 cm (less for small arms), in the plane of the task axes the
  arm moves best in; checked reachable by IK along the circle, radius halved if not;
* human force: the paper's sinusoid (5 rad/s, from t = 4 s) on the first two task
  axes, amplitude min(5.5 N, 10 % of the arm's weight); f_bar 1.02x that bound (the
  paper's 5.6 vs 5.5 margin);
* joint disturbance: the paper's ``a_i sin(qdot_i)``, with a_i = 1 rad/s^2 x D_ii(q0)
  (scaled by each joint's inertia, so that it means the same on a light and a heavy arm);
* controllers: NRFTC with the paper's gains and ``bound`` force compensation, against
  the LSMC baseline of eq. (32) with the paper's gains;
* sim: 10 s, RK4 at 1 ms, control at 1 kHz.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from .robot import Robot, load_robot
from .task_dynamics import sigma_min_of


def tip_frame(model: pin.Model) -> str:
    """The frame deepest in the kinematic tree (ties: the last one defined)."""
    best, depth_best = model.frames[-1].name, -1
    for f in model.frames:
        depth = 0
        j = f.parentJoint
        while j > 0:
            depth += 1
            j = model.parents[j]
        if depth >= depth_best:
            best, depth_best = f.name, depth
    return best


def _best_start(robot: Robot, n: int = 400, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.q_lower), robot.q_lower, -np.pi)
    hi = np.where(np.isfinite(robot.q_upper), robot.q_upper, np.pi)
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)
    mid, half = 0.5 * (lo + hi), 0.4 * (hi - lo)
    best_q, best_s = robot.neutral(), -1.0
    if robot.nq != robot.nv:
        return best_q
    for _ in range(n):
        q = mid + half * rng.uniform(-1, 1, robot.nq)
        s = sigma_min_of(robot.jacobian6(q)[robot.task.rows])
        if s > best_s:
            best_q, best_s = q, s
    return best_q


def default_config(urdf: str, ee_frame: str | None = None, task: Any = None) -> tuple[dict, list[str]]:
    """Build the default experiment config for an arm, and the list of choices made (one line each).

    Args:
        urdf: a URDF path or a shipped robot name.
        ee_frame: end-effector frame (default: see the module docstring).
        task: task spec (default: see the module docstring).
    """
    notes: list[str] = []
    if ee_frame is None:
        from .urdf_loader import load_models

        loaded = load_models(urdf)
        if loaded.shipped is not None:
            ee_frame = loaded.shipped.ee_frame
            notes.append(f"end-effector frame: {ee_frame} (the shipped default)")
        else:
            ee_frame = tip_frame(loaded.model)
            notes.append(f"end-effector frame: {ee_frame} (the frame deepest in the tree)")
    probe = load_robot(urdf, ee_frame=ee_frame, task=["x"])
    ee_frame = probe.ee_frame
    if task is None:
        if probe.nv >= 3:
            task = "position"
        else:
            q = _best_start(probe)
            J = probe.jacobian6(q)[:3]
            order = np.argsort(-np.linalg.norm(J, axis=1))[:2]
            task = [("x", "y", "z")[i] for i in sorted(order)]
        notes.append(f"task: {task}")
    robot = load_robot(urdf, ee_frame=ee_frame, task=task)
    q0 = _best_start(robot)
    p0 = robot.placement(q0)
    lin = [a for a in robot.task.axes if not a.startswith("r")]
    if len(lin) < 2:
        raise ValueError(f"the default experiment needs a task with 2+ translational axes, got {list(robot.task.axes)}")
    # the plane: the pair of translational task axes with the best-conditioned Jacobian rows
    J6 = robot.jacobian6(q0)
    pairs = [(a, b) for i, a in enumerate(lin) for b in lin[i + 1 :]]
    idx = {"x": 0, "y": 1, "z": 2}
    plane = max(pairs, key=lambda ab: sigma_min_of(J6[[idx[ab[0]], idx[ab[1]]]]))
    plane_name = plane[0] + plane[1]
    # reach: distance from the base to the end-effector
    reach = float(np.linalg.norm(p0.translation)) or 0.5
    radius = min(0.05, 0.1 * reach)
    radius = _reachable_radius(robot, q0, p0, plane, radius)
    data = robot.model.createData()
    M = pin.crba(robot.model, data, q0)
    amp_dist = [round(float(d), 4) for d in np.diag(M) * 1.0]
    mass = sum(inert.mass for inert in robot.model.inertias)
    famp = round(min(5.5, 0.1 * mass * 9.81), 3)
    m = robot.task.m
    amplitude = [famp if i < 2 else 0.0 for i in range(m)]
    f_bar = [round(1.02 * a, 4) for a in amplitude]
    notes += [
        f"start: q0 = {np.round(q0, 3).tolist()} (best-conditioned of 400 seeded samples), "
        f"end-effector at {np.round(p0.translation, 3).tolist()} m",
        f"trajectory: circle of radius {radius:g} m at pi rad/s in the {plane_name} plane, centred on the start",
        f"human force: paper's sinusoid on {list(robot.task.axes[:2])}, amplitude {famp:g} N from t = 4 s; "
        f"f_bar = {f_bar[:2]}",
        f"disturbance: a_i sin(qdot_i) with a = {amp_dist} N m (1 rad/s^2 x D_ii(q0))",
        "controllers: NRFTC (paper's gains) vs LSMC (eq. 32, paper's gains); 10 s, RK4 1 ms, control 1 kHz",
    ]
    config = {
        "name": f"{robot.name}-default",
        "robot": {"urdf": str(urdf), "ee_frame": ee_frame, "task": task},
        "trajectory": {
            "type": "circle",
            "centre": p0.translation.tolist(),
            "radius": radius,
            "omega": math.pi,
            "phase": 0.0,
            "plane": plane_name,
        },
        "start": {"q0": q0.tolist()},
        "human_force": {
            "type": "sinusoid",
            "amplitude": amplitude,
            "omega": 5.0,
            "phase": [0.0, math.pi / 2] + [0.0] * (m - 2),
            "t_on": 4.0,
            "Kf": 1.0,
        },
        "disturbance": {"type": "paper", "amplitudes": amp_dist},
        "sim": {"T": 10.0, "dt": 1e-3, "control_dt": 1e-3, "integrator": "rk4"},
        "controllers": [
            {
                "name": "NRFTC",
                "law": "nrftc",
                "surface": "nfts",
                "robust": "super_twisting",
                "force_compensation": "bound",
                "params": {"f_bar": f_bar},
            },
            {"name": "LSMC", "law": "lsmc", "force_compensation": "none"},
        ],
    }
    if robot.task.rotational:
        config["trajectory"]["orientation"] = {"type": "constant"}
    if robot.is_redundant:
        config["controllers"][0]["null_space"] = {"kp": 10.0}
        config["controllers"][1]["null_space"] = {"kp": 10.0}
        notes.append("null space: posture PD (kp 10) toward q0 for the redundant arm")
    return config, notes


def _reachable_radius(robot: Robot, q0: np.ndarray, p0: pin.SE3, plane: tuple[str, str], radius: float) -> float:
    from .robot import IKError

    idx = {"x": 0, "y": 1, "z": 2}
    u = np.zeros(3)
    w = np.zeros(3)
    u[idx[plane[0]]] = 1.0
    w[idx[plane[1]]] = 1.0
    for _ in range(4):
        q = q0.copy()
        ok = True
        for th in np.linspace(0, 2 * np.pi, 25):
            p = p0.translation + radius * (np.cos(th) * u + np.sin(th) * w)
            target = robot.task.as_target(p, p0.rotation)
            try:
                q = robot.ik(target, q)
            except IKError:
                ok = False
                break
            if sigma_min_of(robot.jacobian6(q)[robot.task.rows]) < 2 * robot.sigma_threshold:
                ok = False
                break
        if ok:
            return radius
        radius *= 0.5
    return radius

"""The :class:`Robot`: a loaded arm, its end-effector frame, task, gravity and limits."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..core.exceptions import FrameNotFound, IKError, InputError, TaskError, short_repr
from . import task_dynamics as _td
from .loader import LoadedModel, load_models
from .task_dynamics import Task, TaskDynamics, parse_task

_EUCLIDEAN_JOINTS = frozenset(
    (
        "JointModelRX",
        "JointModelRY",
        "JointModelRZ",
        "JointModelPX",
        "JointModelPY",
        "JointModelPZ",
        "JointModelRevoluteUnaligned",
        "JointModelPrismaticUnaligned",
    )
)


def is_euclidean(model: pin.Model) -> bool:
    """True if every joint of ``model`` is a 1-DoF revolute/prismatic one (then ``q (+) dq = q + dq``)."""
    return all(j.nq == j.nv and j.shortname() in _EUCLIDEAN_JOINTS for j in model.joints[1:])


def frame_id(model: pin.Model, name: str, source: str = "") -> int:
    """Index of the frame called ``name``; a body frame wins when a joint frame shares the name.

    Raises:
        FrameNotFound: no such frame (with the closest name and the list of frames).
    """
    matches = [i for i, f in enumerate(model.frames) if f.name == name]
    if not matches:
        # the frames an end-effector can be: links and operational frames (joint frames left out)
        kinds = (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.SENSOR)
        names = list(dict.fromkeys(f.name for f in model.frames[1:] if f.type in kinds))
        raise FrameNotFound(name, names, source=source)
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or matches)[0]


F64 = np.dtype(float)


def input_array(where: str, name: str, value: Any, shape: tuple[int, ...], what: str = "") -> np.ndarray:
    """``value`` as a float array of ``shape``, all finite; the check of a public API argument.

    Args:
        where: the function, for the message (``Controller.compute``).
        name: the argument (``q``).
        value: what was given.
        shape: the expected shape, e.g. ``(nq,)``.
        what: what the shape's size is, for the message (``"nq of ur5"``).

    Returns:
        ``value`` itself when it already is a float64 array, else a converted copy.

    Raises:
        InputError: not numbers, another shape (naming it and the expected one), or NaN/inf.
    """
    if type(value) is np.ndarray and value.dtype is F64:
        arr = value
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(where, name, f"= {short_repr(value)}: expected numbers, shape {shape}") from None
    if arr.shape != shape:
        size = f" ({what})" if what else ""
        raise InputError(where, name, f"has shape {arr.shape}, expected {shape}{size}")
    if not bool(np.isfinite(arr).all()):
        raise InputError(where, name, f"is not finite: {short_repr(arr.tolist())}")
    return arr


def input_pose(where: str, name: str, value: Any) -> pin.SE3:
    """``value`` checked to be a ``pin.SE3`` with finite entries.

    Raises:
        InputError: another type, or NaN/inf in its rotation or translation.
    """
    if not isinstance(value, pin.SE3):
        raise InputError(where, name, f"is a {type(value).__name__}: a rotational task needs a pinocchio.SE3")
    if not bool(np.isfinite(value.homogeneous).all()):
        raise InputError(where, name, "is not finite (NaN or inf in the pose)")
    return value


class Robot:
    """A fixed-base arm ready for operational-space control.

    Attributes:
        model: the ``pin.Model`` (locked joints removed), gravity set.
        data: a ``pin.Data`` for it (scratch space; not thread-safe).
        visual_model: the visual ``pin.GeometryModel``.
        name: robot name.
        urdf_path: the URDF file.
        ee_frame: end-effector frame name; ``ee_frame_id`` its index.
        task: the :class:`~nrftc.model.task_dynamics.Task`.
        sigma_threshold, damping: singularity regularization settings (see task_dynamics).
        q_lower, q_upper: joint position limits (nq,) [rad or m] (+-inf where none).
        effort_limit: joint torque limits (nv,) [N m or N] (inf where none).
        velocity_limit: joint velocity limits (nv,) [rad/s or m/s] (inf where none).
        locked: every locked joint and its position [rad or m].
        chain: the controlled chain (:class:`nrftc.model.chain.Chain`: base link, tip frame, joints, candidates).
        off_chain: the joints locked because they are off the chain (or above its base).
        requested_locks: the joints locked because they were asked for (``locked_joints`` or a shipped list).
        posture: where the locked joints' positions come from, in words.
        inertia_findings: the link inertias found non-physical (:class:`nrftc.model.inertia.Finding`).
        missing_meshes: visual meshes that were not found.
    """

    def __init__(
        self,
        loaded: LoadedModel,
        ee_frame: str,
        task: Any = "position",
        gravity: Sequence[float] | None = None,
        sigma_threshold: float = _td.SIGMA_THRESHOLD,
        damping: float = _td.DAMPING,
    ):
        self._loaded = loaded
        self.model: pin.Model = loaded.model
        self.visual_model: pin.GeometryModel = loaded.visual_model
        self.name = loaded.name
        self.urdf_path: Path = loaded.path
        self.locked = dict(loaded.locked)
        self.missing_meshes = list(loaded.missing_meshes)
        self.ee_frame = ee_frame
        self.ee_frame_id = frame_id(self.model, ee_frame, source=str(loaded.path))
        self.task: Task = parse_task(task)
        if self.task.m > self.model.nv:
            raise TaskError(
                f"{loaded.path}: task [{', '.join(self.task.axes)}] has {self.task.m} axes but the arm has only "
                f"{self.model.nv} joints; choose a task with at most {self.model.nv} axes"
            )
        if gravity is not None:
            g = np.asarray(gravity, dtype=float)
            if g.shape != (3,) or not np.all(np.isfinite(g)):
                raise TaskError(f"gravity {gravity!r}: expected 3 finite numbers [m/s^2]")
            self.model.gravity.linear = g
        self.gravity = self.model.gravity.linear.copy()
        self.sigma_threshold = float(sigma_threshold)
        self.damping = float(damping)
        self.data = self.model.createData()
        lo, hi = self.model.lowerPositionLimit.copy(), self.model.upperPositionLimit.copy()
        none = lo >= hi  # <limit lower="0" upper="0"/> (exporters' placeholder): no limit
        self.q_lower = np.where(none, -np.inf, lo)
        self.q_upper = np.where(none, np.inf, hi)
        eff = self.model.effortLimit.copy()
        self.effort_limit = np.where(eff > 0, eff, np.inf)
        vel = self.model.velocityLimit.copy()
        self.velocity_limit = np.where(vel > 0, vel, np.inf)
        self.chain = loaded.chain
        self.off_chain = tuple(loaded.off_chain)
        self.requested_locks = tuple(loaded.requested)
        self.posture = loaded.posture
        self.inertia_findings = list(loaded.inertia)

    # ------------------------------------------------------------------ basics
    @property
    def nq(self) -> int:
        """Number of configuration coordinates."""
        return self.model.nq

    @property
    def nv(self) -> int:
        """Number of joint velocities (degrees of freedom)."""
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the (unlocked) joints, in order."""
        return list(self.model.names[1:])

    @property
    def is_redundant(self) -> bool:
        """True if the arm has more joints than task axes."""
        return self.model.nv > self.task.m

    def neutral(self) -> np.ndarray:
        """The neutral configuration (nq,)."""
        return pin.neutral(self.model)

    def link_inertias(self) -> dict[str, pin.Inertia]:
        """Each URDF link's own inertia (mass [kg], CoM [m], rotational inertia [kg m^2]) in its link frame.

        Pinocchio merges link inertias into their joints' bodies; this recovers them per link
        (for per-link model error, :mod:`nrftc.experiment.model_error`). Links without ``<inertial>`` are left out.
        """
        return {name: inertia.copy() for name, inertia in self._loaded.links.items()}

    def copy_model(self) -> pin.Model:
        """An independent copy of the model (for a plant that differs from the controller's)."""
        return self.model.copy()

    # --------------------------------------------------------------- kinematics
    def placement(self, q: np.ndarray) -> pin.SE3:
        """World placement of the end-effector frame at q (nq,).

        Raises:
            InputError: q of another shape, or not finite.
        """
        q = input_array("Robot.placement", "q", q, (self.nq,), f"nq of {self.name}")
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.ee_frame_id].copy()

    def task_coordinates(self, q: np.ndarray) -> np.ndarray | pin.SE3:
        """Task coordinates x at q: a vector (m,) [m], or a ``pin.SE3`` for rotational tasks."""
        return self.task.coordinates(self.placement(q))

    def jacobian6(self, q: np.ndarray) -> np.ndarray:
        """Full 6-row ``LOCAL_WORLD_ALIGNED`` end-effector Jacobian (6, nv) at q (nq,).

        Raises:
            InputError: q of another shape, or not finite.
        """
        q = input_array("Robot.jacobian6", "q", q, (self.nq,), f"nq of {self.name}")
        return pin.computeFrameJacobian(self.model, self.data, q, self.ee_frame_id, _td.LWA)

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """The joint torque (nv,) [N m or N] that holds the arm still against gravity at q (nq,) [rad or m]:
        G(q) of the joint-space dynamics, ``pin.computeGeneralizedGravity`` with the model's gravity vector.

        Raises:
            InputError: q of another shape than (nq,), or not finite.
        """
        q = input_array("Robot.gravity_torque", "q", q, (self.nq,), f"nq of {self.name}")
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def task_dynamics(self, q: np.ndarray, v: np.ndarray, *, with_cx: bool = True) -> TaskDynamics:
        """Operational-space terms at (q, v): ``x, xdot, J, Jdot_v, Dx, Cx, Gx`` and more.

        Args:
            q: configuration (nq,).
            v: joint velocity (nv,).
            with_cx: also compute the Cx matrix (slower).

        Returns:
            A frozen :class:`~nrftc.model.task_dynamics.TaskDynamics` (see its docstring).

        Raises:
            InputError: q or v of another shape than (nq,) / (nv,), or not finite.
        """
        q = input_array("Robot.task_dynamics", "q", q, (self.nq,), f"nq of {self.name}")
        v = input_array("Robot.task_dynamics", "v", v, (self.nv,), f"nv of {self.name}")
        return _td.compute(
            self.model,
            self.data,
            self.ee_frame_id,
            self.task,
            q,
            v,
            sigma_threshold=self.sigma_threshold,
            damping=self.damping,
            with_cx=with_cx,
        )

    def ik(
        self,
        target: np.ndarray | pin.SE3,
        q_seed: np.ndarray | None = None,
        *,
        elbow: int | None = None,
        elbow_joint: str | None = None,
        tol: float = 1e-10,
        max_iter: int = 500,
    ) -> np.ndarray:
        """Solve the task-space position (or pose) by damped least squares.

        Args:
            target: desired task coordinates (m,) [m], or a ``pin.SE3`` for rotational tasks.
            q_seed: start configuration (nq,); the neutral one by default.
            elbow: +1 or -1: require this sign of ``elbow_joint`` (default: the second joint),
                seeding it at +-0.5 rad if no seed is given.
            elbow_joint: the joint whose sign ``elbow`` fixes.
            tol: stop when the error norm is below this [m, rad].
            max_iter: iteration limit.

        Returns:
            A configuration q (nq,) within the joint limits.

        Raises:
            IKError: not reached (unreachable target or limits), naming the residual.
            InputError: a target or seed of the wrong shape or type, or not finite.
        """
        if self.task.rotational:
            target = input_pose("Robot.ik", "target", target)
        else:
            target = input_array("Robot.ik", "target", target, (self.task.m,), f"task [{', '.join(self.task.axes)}]")
        if q_seed is None:
            q = self.neutral()
        else:
            q = np.array(input_array("Robot.ik", "q_seed", q_seed, (self.nq,), f"nq of {self.name}"))
        ej = None
        if elbow is not None:
            name = elbow_joint or (self.joint_names[1] if self.nv > 1 else self.joint_names[0])
            if not self.model.existJointName(name):
                raise IKError(f"elbow joint {name!r} is not a joint of {self.name}: {self.joint_names}")
            ej = self.model.joints[self.model.getJointId(name)].idx_q
            if q_seed is None:
                q[ej] = 0.5 * np.sign(elbow)
        lo = np.where(np.isfinite(self.q_lower), self.q_lower, -np.inf)
        hi = np.where(np.isfinite(self.q_upper), self.q_upper, np.inf)
        err_norm = np.inf
        lam = 1e-4
        for _ in range(max_iter):
            pl = self.placement(q)
            e = self.task.error(self.task.coordinates(pl), target)
            err_norm = float(np.linalg.norm(e))
            if err_norm < tol:
                break
            J = self.jacobian6(q)[self.task.rows]
            dq = -J.T @ np.linalg.solve(J @ J.T + lam * np.eye(self.task.m), e)
            step = np.linalg.norm(dq)
            if step > 0.5:
                dq *= 0.5 / step
            q = pin.integrate(self.model, q, dq)
            if self.nq == self.nv:
                q = np.clip(q, lo, hi)
        if err_norm > max(tol, 1e-8) * 100:
            raise IKError(
                f"{self.name}: inverse kinematics did not reach the target (residual {err_norm:.3g}); "
                "is it within reach and the joint limits?"
            )
        if ej is not None and elbow is not None and np.sign(q[ej]) != np.sign(elbow):
            raise IKError(f"{self.name}: no IK solution with the requested elbow sign {elbow:+d}")
        return q

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, ee_frame={self.ee_frame!r}, task={list(self.task.axes)})"
        )


def load_robot(
    urdf: str | os.PathLike,
    ee_frame: str | None = None,
    task: Any = "position",
    gravity: Sequence[float] | None = None,
    locked_joints: list[str] | tuple[str, ...] | dict[str, float] | None = None,
    package_dirs: Sequence[str | os.PathLike] | None = None,
    *,
    sigma_threshold: float = _td.SIGMA_THRESHOLD,
    damping: float = _td.DAMPING,
    base: str | None = None,
    posture: str | dict[str, float] | None = None,
    srdf: str | os.PathLike | None = None,
    inertia: str = "repair",
    xacro_args: Mapping[str, str] | None = None,
    xacro_env: bool = False,
    loader: Callable[..., LoadedModel] = load_models,
) -> Robot:
    """Load an arm (one chain of any robot tree) from a URDF, xacro or MJCF file or a shipped robot.

    Args:
        urdf: a file path, or a shipped robot name (``nrftc list`` shows them: ``ur5``, ``panda``...).
        ee_frame: end-effector frame, the tip of the controlled chain; a shipped robot's default, else
            chosen by the rule of :mod:`nrftc.model.chain` (a tool frame at the end of the longest arm).
        task: ``"xy"``, ``"position"``, ``"pose"`` or a list of axes (see :mod:`nrftc.model.task_dynamics`).
        gravity: gravity vector (3,) [m/s^2]; Pinocchio's (0, 0, -9.81) if omitted.
        locked_joints: joints to lock (names, or name -> position); a shipped robot's default
            (its fingers) if omitted.
        package_dirs: extra folders for ``package://`` mesh URIs.
        sigma_threshold: smallest singular value of J below which the task inverse is damped.
        damping: relative damping at the singularity (dimensionless).
        base: the controlled chain's base link (default: the root); the joints above it are locked.
        posture: the locked joints' positions: an SRDF posture name or joint -> position [rad or m].
        srdf: an SRDF file (default: one beside the robot file).
        inertia: what to do with a non-physical link inertia on the chain: ``repair``, ``strict``, ``as_is``.
        xacro_args: a xacro file's ``$(arg NAME)`` values, name -> value (``--xacro-arg NAME:=VALUE``).
        xacro_env: let a xacro file's ``$(env)``/``$(optenv)`` read the environment.
        loader: the function that reads the description, with :func:`nrftc.model.loader.load_models`' arguments
            (default that function; :meth:`nrftc.model.loader.ModelCache.load` parses each file once).

    Raises:
        URDFError, RobotNotFound, FrameNotFound, JointNotFound, TaskError: bad input, one line each.
    """
    loaded = loader(
        urdf,
        locked_joints=locked_joints,
        package_dirs=list(package_dirs) if package_dirs else None,
        base=base,
        tip=ee_frame,
        posture=posture,
        srdf=srdf,
        inertia=inertia,
        **_xacro_kwargs(xacro_args, xacro_env),
    )
    assert loaded.chain is not None
    return Robot(loaded, loaded.chain.tip, task, gravity, sigma_threshold=sigma_threshold, damping=damping)


def _xacro_kwargs(xacro_args: Mapping[str, str] | None, xacro_env: bool) -> dict[str, Any]:
    """The xacro keywords of a load, only when set (a custom ``loader`` need not know them otherwise)."""
    out: dict[str, Any] = {}
    if xacro_args:
        out["xacro_args"] = dict(xacro_args)
    if xacro_env:
        out["xacro_env"] = True
    return out

"""Build a controller from a spec and run it in a control loop: ``tau = ctrl.compute(...)``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import ConfigError, InputError, TaskError, check_keys
from .force_compensation import ForceCompensation
from .integrators import is_euclidean
from .kernels.binding import compiled_step
from .laws import AccelerationLaw, ControlLaw, law_class
from .laws.compose import compose_law
from .params import as_float, as_vector
from .robot import _F64, input_array, input_pose
from .task_dynamics import CoreTerms

_log3 = pin.log3
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_cat, _ufp, _gfj, _gfca, _gfjtv, _ccm = (
    pin.computeAllTerms,
    pin.updateFramePlacement,
    pin.getFrameJacobian,
    pin.getFrameClassicalAcceleration,
    pin.getFrameJacobianTimeVariation,
    pin.computeCoriolisMatrix,
)

SPEC_KEYS = ("name", "law", "surface", "robust", "force_compensation", "params", "null_space")


@dataclass
class StepInfo:
    """What the last :meth:`Controller.compute` call saw and produced (overwritten each call).

    Attributes:
        e, edot: task error and rate (m,); s: sliding variable (m,); Fx: task force incl. Ff (m,) [N].
        sigma_min: smallest singular value of J; regularized: True if the inverse was damped.

    The arrays may be buffers that the next call overwrites (on the compiled path they are): copy what
    must outlive the call.
    """

    e: np.ndarray
    edot: np.ndarray
    s: np.ndarray
    Fx: np.ndarray
    sigma_min: float = 0.0
    regularized: bool = False


class NullSpacePosture:
    """Posture torque ``tau_0 = D(q) (kp (q_posture - q) - kd v) + C v + G``, applied through ``I - J^T Jbar^T``.

    The ``C v + G`` part compensates the bias forces in the null space (the task force already
    compensates their task part), so the posture does not sag under gravity.

    The gains act on accelerations (the PD is weighted by the joint inertia D), so the same
    values suit a heavy shoulder and a light wrist, and arms of any size: an unweighted PD
    with gains tuned for the shoulder makes a light wrist's discrete loop unstable.

    Args:
        model: the controller's model.
        kp: stiffness (nv,) [1/s^2], >= 0; kd: damping (nv,) [1/s], >= 0 (default 2 sqrt(kp): critical).
        posture: the posture q (nq,).
    """

    def __init__(self, model: pin.Model, kp: np.ndarray, kd: np.ndarray, posture: np.ndarray):
        self.model = model
        self.kp = kp
        self.kd = kd
        self.posture = posture
        # q_posture - q: pin.difference, which is the plain difference on a chain of 1-DoF joints
        self._euclidean = is_euclidean(model)

    def torque(self, q: np.ndarray, v: np.ndarray, M: np.ndarray, nle: np.ndarray) -> np.ndarray:
        """tau_0 (nv,) [N m] before projection, for the joint inertia M (nv, nv) and ``C v + G`` (nv,) at (q, v)."""
        dq = self.posture - q if self._euclidean else pin.difference(self.model, q, self.posture)
        return M @ (self.kp * dq - self.kd * v) + nle


class Controller:
    """A task-space controller for one robot: ``tau = compute(t, q, v, xd, xd_dot, xd_ddot, f_ext)``.

    Build it with :func:`build_controller`. It keeps its own ``pin.Data`` (and the
    state of its robust term), so one instance serves one control loop.

    Attributes:
        robot: the robot whose model the controller uses.
        law: the :class:`~nrftc.laws.ControlLaw`.
        force_compensation: the Ff term (eq. 18).
        null_space: posture term for redundant arms, or None.
        dt: control period [s].
        name: a label (e.g. "NRFTC").
        spec: the resolved spec (defaults filled in).
        last: :class:`StepInfo` of the last call.
        check_inputs: check every :meth:`compute` call's arguments (shapes against the model, all
            finite) before anything changes; False skips it in a loop that guarantees them.
        terms: the :class:`~nrftc.task_dynamics.CoreTerms` record of the last call (J, Dx, Jbar,
            hx, Cx, sigma_min, eps, placement, M, nle), filled in place by every :meth:`compute`.
    """

    def __init__(
        self,
        robot,
        law: ControlLaw,
        force_compensation: ForceCompensation,
        null_space: NullSpacePosture | None,
        dt: float,
        name: str,
        spec: dict,
    ):
        self.robot = robot
        self.law = law
        self.force_compensation = force_compensation
        self.null_space = null_space
        self.dt = dt
        self.name = name
        self.spec = spec
        self.terms = CoreTerms(
            robot.model,
            robot.ee_frame_id,
            robot.task.index,
            sigma_threshold=robot.sigma_threshold,
            damping=robot.damping,
            with_cx=law.needs_cx,
        )
        self._rows = robot.task.index
        self._rot = robot.task.rotational
        # the task's rows of the 6-D pose error, or None when it takes all six
        self._pose_rows = None if robot.task.m == 6 else robot.task.rows.tolist()
        # the computed-torque form Fx = Dx a + hx: the law's acceleration, applied through CoreTerms.task_force
        self._acceleration = law.acceleration if isinstance(law, AccelerationLaw) else None
        m = robot.task.m
        self._shapes = ((robot.nq,), (robot.nv,), (m,))
        self.last = StepInfo(np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m))
        # the compiled step (nrftc.kernels) when every part is a built-in it compiles, else None
        self.compiled = compiled_step(self, null_space is None or type(null_space) is NullSpacePosture)
        if self.compiled is not None:
            e, edot, s, Fx = self.compiled.rec
            self.last = StepInfo(e, edot, s, Fx)
        self._check = True

    @property
    def check_inputs(self) -> bool:
        """Check every :meth:`compute` call's arguments (shapes, finite values) before anything changes."""
        return self._check

    @check_inputs.setter
    def check_inputs(self, on: bool) -> None:
        self._check = bool(on)
        if self.compiled is not None:
            self.compiled.set_check(self._check)

    def reset(self) -> None:
        """Clear the law's internal state (super-twisting integrals)."""
        self.law.reset()

    def compute(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        xd: Any,
        xd_dot: np.ndarray,
        xd_ddot: np.ndarray,
        f_ext: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint torque for one control step.

        Args:
            t: time [s] (unused by the shipped laws; for user laws and logs).
            q: configuration (nq,); v: joint velocity (nv,) [rad/s].
            xd: desired task coordinates (m,) [m], or a ``pin.SE3`` for rotational tasks.
            xd_dot: desired task velocity (m,) [m/s, rad/s] (world frame, linear then angular).
            xd_ddot: desired task acceleration (m,) [m/s^2, rad/s^2].
            f_ext: sensed human force (m,) [N], needed by ``force_compensation: measured``.

        Returns:
            tau (nv,) [N m]: ``J^T (Fx + Ff) + (I - J^T Jbar^T) tau_0``.

        Raises:
            InputError: (when :attr:`check_inputs`) an argument of another shape than the model's, or
                NaN/inf in one, raised before any state (the super-twisting integral) changes.
        """
        if self.compiled is not None:
            return self._compute_compiled(q, v, xd, xd_dot, xd_ddot, f_ext)
        if self._check:
            q, v, xd, xd_dot, xd_ddot, f_ext = self._checked(q, v, xd, xd_dot, xd_ddot, f_ext)
        ct = self.terms.update(q, v)
        J, pl = ct.J, ct.placement
        if self._rot:
            # [p - p_d, log3(R R_d^T)] (pose_error), in plain floats
            e_l = (pl.translation - xd.translation).tolist() + _log3(pl.rotation @ xd.rotation.T).tolist()
            rows = self._pose_rows
            if rows is not None:
                e_l = [e_l[i] for i in rows]
            e = np.array(e_l)
        else:
            e = pl.translation[self._rows] - xd
            e_l = e.tolist()
        edot = J @ v - xd_dot
        acceleration = self._acceleration
        if acceleration is not None:
            # Fx = Dx a + hx, applied through the factorization of Lambda^-1 (Dx is not formed)
            a, s_l = acceleration(e_l, edot.tolist(), xd_dot.tolist(), xd_ddot.tolist())
            Fx = ct.task_force(a)
            s = np.array(s_l)
        else:
            Fx, s = self.law.force(ct.Dx, ct.hx, ct.Cx, e, edot, xd_dot, xd_ddot)
            Fx, s = np.array(Fx, dtype=float), np.array(s, dtype=float)  # the law may reuse its arrays
        Ff = self.force_compensation.value(f_ext)
        if Ff is not None:
            Fx = Fx + Ff
        if self.null_space is None:
            tau = J.T @ Fx
        else:
            # J^T Fx + (I - J^T Jbar^T) tau_0 = J^T (Fx - Jbar^T tau_0) + tau_0
            tau0 = self.null_space.torque(q, v, ct.M, ct.nle)
            tau = J.T @ (Fx - ct.null_space_force(tau0)) + tau0
        last = self.last
        last.e, last.edot, last.s, last.Fx = e, edot, s, Fx
        last.sigma_min, last.regularized = ct.sigma_min, ct.eps > 0.0
        return tau

    def _compute_compiled(self, q: Any, v: Any, xd: Any, xd_dot: Any, xd_ddot: Any, f_ext: Any) -> np.ndarray:
        """:meth:`compute` on the compiled path (:mod:`nrftc.kernels.control`): 4 Pinocchio calls, 1 kernel call."""
        rot = self._rot
        if not self._well_formed(q, v, xd, xd_dot, xd_ddot, f_ext):
            # convert (lists, other dtypes) or raise naming the argument; the kernel reads only this layout
            q, v, xd, xd_dot, xd_ddot, f_ext = self._converted(q, v, xd, xd_dot, xd_ddot, f_ext)
        k: Any = self.compiled
        ct = self.terms
        model, data, fid = ct.model, ct.data, ct.frame_id
        _cat(model, data, q, v)  # D, C v + G, joint Jacobians, and the bias accelerations (zero joint acceleration)
        _ufp(model, data, fid)
        J6 = _gfj(model, data, fid, _LWA)
        # the kernel's Jdot argument: LSMC's Cx needs Jdot itself (6, nv) (computeAllTerms filled data.dJ) and the
        # Coriolis matrix; the others need Jdot v (6,) (computeAllTerms left the bias accelerations)
        if k.lsmc:
            jdot = _gfjtv(model, data, fid, _LWA)
            _ccm(model, data, q, v)  # into data.C, a live view among the kernel's fixed arguments
        else:
            jdot = _gfca(model, data, fid, _LWA).vector
        if rot:
            xp, xR = xd.translation, xd.rotation
        else:
            xp, xR = xd, k.xR_none
        if f_ext is None:
            if k.needs_f:
                self.force_compensation.value(None)  # raises: the term needs the sensed force
            f, fixed = k.zeros_m, k.fixed_nof
        else:
            f, fixed = f_ext, k.fixed_f
        if not k.euclidean:
            k.ns[2] = pin.difference(model, q, self.null_space.posture)  # type: ignore[union-attr]
        try:
            status = k.kernel(J6, jdot, q, v, xp, xR, xd_dot, xd_ddot, f, *fixed)
        except TypeError:  # a read-only array (the compiled signature takes writable ones): run on copies
            args = (np.array(x) for x in (q, v, xp, xR, xd_dot, xd_ddot, f))
            status = k.kernel(J6, jdot, *args, *fixed)
        smin, eps, axis, _fault = k.out.tolist()
        ct.sigma_min, ct.eps = smin, eps
        ct.J, ct.Jdot_v, ct.MiJT, ct._lam_inv = k.record  # what the kernel wrote, whatever rebound them since
        ct._chol = ct._explicit = False
        ct._Dx = ct._Jbar = ct._hx = ct._h_acc = None
        if k.lsmc:
            ct._Dx, ct.Cx = k.Dx, k.Cx
        if status != 0.0:
            self._compiled_failure(status, int(axis), q, v, xd, xd_dot, xd_ddot, f_ext)
        last = self.last
        last.sigma_min, last.regularized = smin, eps > 0.0
        return k.tau.copy()

    def _compiled_failure(
        self, status: float, axis: int, q: Any, v: Any, xd: Any, xd_dot: Any, xd_ddot: Any, f_ext: Any
    ) -> None:
        """Raise the error of a kernel status (non-finite input, a surface fault, a failed factorization)."""
        if status == 1.0:
            self._checked(q, v, xd, xd_dot, xd_ddot, f_ext)  # raises, naming the argument
            raise InputError("Controller.compute", "input", "is not finite")  # pragma: no cover
        if status == 2.0:
            rec = self.compiled.rec  # type: ignore[union-attr]
            surface = self.law.surface  # type: ignore[attr-defined]
            surface.evaluate_floats(rec[0].tolist(), rec[1].tolist())  # raises the surface's error
        what = "D(q)" if status == 3.0 else "J D^-1 J^T"
        raise TaskError(f"{what} is not positive definite (Cholesky failed)")

    def _well_formed(self, q: Any, v: Any, xd: Any, xd_dot: Any, xd_ddot: Any, f_ext: Any) -> bool:
        """True if the arguments of :meth:`compute` are float64 arrays of the model's shapes (xd an SE3 for a
        rotational task; f_ext may be None): the layout both paths read without converting."""
        sq, sv, sm = self._shapes
        F = _F64
        return (
            type(q) is np.ndarray and q.shape == sq and q.dtype is F
            and type(v) is np.ndarray and v.shape == sv and v.dtype is F
            and type(xd_dot) is np.ndarray and xd_dot.shape == sm and xd_dot.dtype is F
            and type(xd_ddot) is np.ndarray and xd_ddot.shape == sm and xd_ddot.dtype is F
            and ((type(xd) is pin.SE3) if self._rot else (type(xd) is np.ndarray and xd.shape == sm and xd.dtype is F))
            and (f_ext is None or (type(f_ext) is np.ndarray and f_ext.shape == sm and f_ext.dtype is F))
        )  # fmt: skip

    def _converted(self, q: Any, v: Any, xd: Any, xd_dot: Any, xd_ddot: Any, f_ext: Any) -> tuple[Any, ...]:
        """The arguments of :meth:`compute` as float arrays of the model's shapes, or InputError naming one."""
        where, name = "Controller.compute", self.robot.name
        sq, sv, sm = self._shapes
        q = input_array(where, "q", q, sq, f"nq of {name}")
        v = input_array(where, "v", v, sv, f"nv of {name}")
        task = f"task {list(self.robot.task.axes)}"
        if not self._rot:
            xd = input_array(where, "xd", xd, sm, task)
        xd_dot = input_array(where, "xd_dot", xd_dot, sm, task)
        xd_ddot = input_array(where, "xd_ddot", xd_ddot, sm, task)
        if f_ext is not None:
            f_ext = input_array(where, "f_ext", f_ext, sm, task)
        if self._rot:
            xd = input_pose(where, "xd", xd)
        return q, v, xd, xd_dot, xd_ddot, f_ext

    def _checked(self, q: Any, v: Any, xd: Any, xd_dot: Any, xd_ddot: Any, f_ext: Any) -> tuple[Any, ...]:
        """The arguments of :meth:`compute`, checked (a fast path for float arrays of the right shapes)."""
        ok = self._well_formed(q, v, xd, xd_dot, xd_ddot, f_ext)
        if ok:  # a sum is finite iff every entry is (an overflow to inf is re-checked below); tolist: cheapest
            vals = q.tolist() + v.tolist() + xd_dot.tolist() + xd_ddot.tolist()
            vals += (xd.translation.tolist() + xd.rotation.ravel().tolist()) if self._rot else xd.tolist()
            if f_ext is not None:
                vals += f_ext.tolist()
            ok = math.isfinite(sum(vals))
        if not ok:  # the slow path: convert, or raise naming the argument
            return self._converted(q, v, xd, xd_dot, xd_ddot, f_ext)
        return q, v, xd, xd_dot, xd_ddot, f_ext

    @property
    def placement(self) -> pin.SE3:
        """The end-effector world placement at the state of the last :meth:`compute` call.

        A live view into :attr:`terms` (overwritten by the next call): copy it to keep it.
        """
        return self.terms.placement

    def __repr__(self) -> str:
        return f"Controller({self.name!r}, law={self.spec['law']!r}, robot={self.robot.name!r})"


def build_controller(
    robot,
    spec: Mapping[str, Any] | None = None,
    dt: float = 1e-3,
    *,
    path: str = "controller",
    q_start: np.ndarray | None = None,
    check_inputs: bool = True,
) -> Controller:
    """Build a controller for ``robot`` from a spec dict (the ``controllers[i]`` entry of a config).

    Args:
        robot: a :class:`~nrftc.robot.Robot` (its model is the controller's model).
        spec: ``{"law": "nrftc", "surface": "nfts", "robust": "super_twisting",
            "force_compensation": "bound", "params": {...}, "null_space": {...}, "name": ...}``.
            Everything is optional; parameters left out take the paper's Section V values
            (lambda1 5, lambda2 0.5, phi 2, gamma 9, iota 7, k1 9, k2 11, Kf 1; lsmc:
            sigma1 5, Kp 150, k1pp 9, k2pp 25). ``force_compensation`` defaults to ``none``.
            ``null_space: {kp, kd, posture}`` (redundant arms only; posture defaults to ``q_start``).
        dt: control period [s], > 0.
        path: key path of the spec, for messages (e.g. ``controllers[1]``).
        q_start: the start configuration, the default null-space posture.
        check_inputs: check each :meth:`Controller.compute` call's arguments (shapes, finite values);
            False for a tuned loop that guarantees them (see :attr:`Controller.check_inputs`).

    Raises:
        ConfigError / ParameterError / UnknownName: naming the key path, the value and the rule.
    """
    spec = dict(spec or {})
    law_cls = law_class(spec.get("law", "nrftc"), f"{path}.law")
    check_keys(spec, dict.fromkeys([*SPEC_KEYS, *law_cls.parts]), path)
    dt = as_float(dt, "dt", gt=0)
    m = robot.task.m
    law, fc, resolved = compose_law(spec, m, dt, path)
    null = None
    ns = spec.get("null_space")
    if ns:
        check_keys(ns, ("kp", "kd", "posture"), f"{path}.null_space")
        if not robot.is_redundant:
            raise ConfigError(f"{path}.null_space", ns, f"needs a redundant arm (nv = {robot.nv} > m = {m})")
        nv = robot.nv
        kp = as_vector(ns.get("kp", 10.0), nv, f"{path}.null_space.kp", ge=0)
        kd = as_vector(ns.get("kd", 2.0 * np.sqrt(max(float(np.max(kp)), 0.0))), nv, f"{path}.null_space.kd", ge=0)
        posture = ns.get("posture")
        if posture is None:
            posture = robot.neutral() if q_start is None else np.asarray(q_start, float)
        posture = as_vector(posture, robot.nq, f"{path}.null_space.posture", broadcast=False)
        null = NullSpacePosture(robot.model, kp, kd, posture)
    if ns:
        resolved["null_space"] = {"kp": kp.tolist(), "kd": kd.tolist(), "posture": posture.tolist()}
    name = str(spec.get("name", resolved["law"].upper()))
    resolved["name"] = name
    ctrl = Controller(robot, law, fc, null, dt, name, resolved)
    ctrl.check_inputs = bool(check_inputs)
    return ctrl

r"""ABA-based simulator: the plant, its integrators, the control loop and the log.

The plant is the joint-space model of eq. (1),

    ``D(q) qddot + C(q, qdot) qdot + G(q) = tau + tau_d - J^T Kf f(t)``,

solved for ``qddot`` by Pinocchio's ABA on the plant's *own* model (which may
differ from the controller's: model error), and integrated on the configuration
manifold with ``pin.integrate`` by fixed-step RK4 (default) or semi-implicit
Euler. The controller runs every ``control_dt`` (a multiple of ``dt``) and its
torque is held (zero-order hold) in between. ``tau_d`` is the joint disturbance,
``f`` the human force in task coordinates, applied through the plant's task
Jacobian (rows of the ``LOCAL_WORLD_ALIGNED`` frame Jacobian).

The log holds one sample per control step, taken before that step's control.
"""

from __future__ import annotations

import math
import sys
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import pinocchio as pin

from .exceptions import InputError, SimulationError, SingularityError
from .integrators import INTEGRATORS, STEPPERS, manifold_integrate, stepper
from .log import LOG_LAYOUT, LogColumn, SimulationLog, log_buffers
from .recorder import Recorder

if TYPE_CHECKING:
    from .controller import Controller
    from .engines.base import PlantBackend

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_aba = pin.aba

__all__ = [
    "INTEGRATORS",
    "LOG_LAYOUT",
    "LogColumn",
    "Plant",
    "ReferenceTable",
    "SimSettings",
    "SimulationLog",
    "energy_drift",
    "log_buffers",
    "simulate",
]


@dataclass(frozen=True)
class SimSettings:
    """Simulation settings (the ``sim`` section of a config).

    Attributes:
        T: duration [s] > 0.
        dt: plant step [s] > 0.
        control_dt: control period [s], an integer multiple of dt.
        integrator: ``"rk4"`` or ``"semi_implicit_euler"``.
        torque_limits: (nv,) [N m] clamp on the commanded torque, or None.
        v_max: divergence bound on |v| [rad/s]; the run stops beyond it.
    """

    T: float = 10.0
    dt: float = 1e-3
    control_dt: float = 1e-3
    integrator: str = "rk4"
    torque_limits: np.ndarray | None = None
    v_max: float = 1e3

    @property
    def substeps(self) -> int:
        """Plant steps per control step."""
        return round(self.control_dt / self.dt)

    @property
    def n_control(self) -> int:
        """Number of control steps in T."""
        return round(self.T / self.control_dt)


class Plant:
    """The simulated arm: its own model, the human force and the joint disturbance.

    Args:
        model: the plant's ``pin.Model`` (a copy; may differ from the controller's).
        frame_id: end-effector frame index in ``model``.
        rows: task rows of the 6-D twist: an index array (m,) or a slice (``Task.index``).
        human_force: object with ``force(t, p, pdot) -> (m,)`` (see :mod:`nrftc.human_forces`), or None.
        disturbance: object with ``torque(t, q, v) -> (nv,)`` (see :mod:`nrftc.disturbances`), or None.
        Kf: human input force gain (eq. 1/5).
        sensing: a :class:`~nrftc.plant.SensingChain` (what the controller sees), or None: the exact state.
        actuation: a :class:`~nrftc.plant.ActuationChain` (delay, clamp, lag, rate limit), or None.
        joint_torque: the plant's own joint torques (friction, pushes: :class:`~nrftc.plant.JointTorques`,
            ``torque(t, q, v) -> (nv,)``), added to ``tau_d``, or None.
    """

    def __init__(
        self,
        model: pin.Model,
        frame_id: int,
        rows: np.ndarray,
        human_force=None,
        disturbance=None,
        Kf: float = 1.0,
        *,
        sensing=None,
        actuation=None,
        joint_torque=None,
    ):
        self.model = model
        self.data = model.createData()
        self.frame_id = frame_id
        self.rows = rows
        self.human_force = human_force
        self.disturbance = disturbance
        self.Kf = float(Kf)
        self._force_needs_state = bool(getattr(human_force, "needs_state", True)) if human_force else False
        self._f_time: float | None = None
        self._f_value: np.ndarray | None = None
        self._integrate = manifold_integrate(model)
        # the realistic plant (nrftc.plant); None: the ideal plant's arithmetic, untouched
        self.sensing = sensing
        self.actuation = actuation
        self.joint_torque = joint_torque
        self._tau = np.zeros(model.nv)  # the torque held over the current step (set by step)
        self._kf_f: tuple[float, np.ndarray | None, np.ndarray | None] = (math.nan, None, None)

    def force(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """Human force f (m,) [N] in task coordinates at (t, q, v), or None when it is zero."""
        hf = self.human_force
        if hf is None or not hf.active(t):
            return None
        if not self._force_needs_state:
            # a force of time alone: RK4 asks for the same time twice per step (two mid-stages)
            # and the next step starts where this one ends, so remember the last value
            if t != self._f_time:
                self._f_time, self._f_value = t, hf.force(t, None, None)
            return self._f_value
        pin.forwardKinematics(self.model, self.data, q, v)
        pin.updateFramePlacement(self.model, self.data, self.frame_id)
        p = self.data.oMf[self.frame_id].translation
        pdot = pin.getFrameVelocity(self.model, self.data, self.frame_id, LWA).linear
        return hf.force(t, p, pdot)

    def external_torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
        """``tau_d + tau_plant - J^T Kf f`` (nv,) [N m] at (t, q, v), or None when all are zero.

        ``tau_plant`` is :attr:`joint_torque`'s (friction, pushes), when there is one.
        """
        tau = None if self.disturbance is None else self.disturbance.torque(t, q, v)
        if self.joint_torque is not None:  # the realistic plant's friction and pushes
            tp = self.joint_torque.torque(t, q, v)
            tau = tp if tau is None else tau + tp
        f = self.force(t, q, v)
        if f is not None:
            t_kf, f_kf, kf_f = self._kf_f
            if f_kf is not f or t_kf != t:  # Kf f once per value of f (RK4 stages share it)
                kf_f = self.Kf * f
                self._kf_f = (t, f, kf_f)
            J = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, LWA)[self.rows]
            jt = J.T @ kf_f
            tau = -jt if tau is None else tau - jt
        return tau

    def integrate(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``q (+) dq`` on the configuration manifold (``pin.integrate``; plain addition, which is
        what it computes, for chains of revolute/prismatic joints)."""
        return self._integrate(q, dq)

    def step(
        self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float, integrator: str = "rk4"
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance (q, v) by one plant step with the torque held constant (zero-order hold).

        The acceleration is ABA on the plant's model for ``tau`` plus :meth:`external_torque`.

        Args:
            t: time at the start of the step [s].
            q: configuration (nq,); v: joint velocity (nv,) [rad/s, m/s].
            tau: commanded joint torque (nv,) [N m].
            dt: step length [s].
            integrator: a name from :data:`~nrftc.integrators.INTEGRATORS`.

        Returns:
            ``(q', v')``: (nq,), (nv,).

        Raises:
            UnknownName: an unknown integrator.
        """
        try:
            step = STEPPERS[integrator]
        except KeyError:
            step = stepper(integrator)
        self._tau = tau
        return step(self._acc, self._integrate, t, q, v, dt)

    def compiled_step(self, dt: float, integrator: str) -> Callable[..., float] | None:
        """The compiled plant step (:func:`nrftc.kernels.plant.make_rk4`) for step length dt [s], or None.

        None when the kernels are off, for another integrator than RK4, a plant the kernels do not cover, or a
        plant whose :meth:`step` a caller replaced (on the instance or in a subclass): then :meth:`step` runs.
        """
        from .kernels import jit_enabled

        if not jit_enabled() or "step" in vars(self) or type(self).step is not Plant.step:
            return None
        from .kernels.plant import make_rk4  # (imports numba: only when the kernels are on)

        return make_rk4(self, dt, integrator)

    def _acc(self, ts: float, qs: np.ndarray, vs: np.ndarray) -> np.ndarray:
        """ABA at (ts, qs, vs) (nv,) for the torque of the current step plus :meth:`external_torque`."""
        ext = self.external_torque(ts, qs, vs)
        tau = self._tau
        return _aba(self.model, self.data, qs, vs, tau if ext is None else tau + ext)

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Total mechanical energy (kinetic + potential) [J]."""
        return float(
            pin.computeKineticEnergy(self.model, self.data, q, v) + pin.computePotentialEnergy(self.model, self.data, q)
        )


class ReferenceTable(NamedTuple):
    """The reference at every control time of a run, sampled before the loop (N rows).

    Attributes:
        xd: desired task coordinates (N, m) [m, rad] as the log holds them (rotational axes as ``log3(R_d)``).
        xd_dot: desired task velocity (N, m); xd_ddot: desired task acceleration (N, m).
        p: desired end-effector world position (N, 3) [m], or None: not known (the log then takes
            the end-effector's position with the task rows replaced by xd).
        R: desired rotations (N, 3, 3) for rotational tasks (the controller gets ``pin.SE3(R[k], p[k])``), else None.
    """

    xd: np.ndarray
    xd_dot: np.ndarray
    xd_ddot: np.ndarray
    p: np.ndarray | None = None
    R: np.ndarray | None = None


def _sample_reference(
    reference: Callable[[float], tuple[Any, np.ndarray, np.ndarray]],
    ts: np.ndarray,
    task: Any,
    desired_position: Callable[[float], np.ndarray] | None,
) -> tuple[ReferenceTable, list[Any] | None]:
    """The reference at every time of ``ts``, one ``reference(t)`` call per time (copies of its outputs).

    Returns:
        The table, and for a rotational task the list of the poses ``xd`` (copies), else None.

    Raises:
        InputError: a sample of another shape than (m,) (or an xd that is not a ``pin.SE3`` on a rotational task).
    """
    m, n = task.m, len(ts)
    xds, vel, acc, poses = [], [], [], []

    def vector(value: Any, name: str, t: float) -> np.ndarray:
        arr = np.array(value, dtype=float)  # a copy: a plug-in may reuse its arrays
        if arr.shape != (m,):
            raise InputError("simulate", "reference", f"gave {name} of shape {arr.shape} at t = {t:g}: expected ({m},)")
        return arr

    for t in ts.tolist():
        xd, xd_dot, xd_ddot = reference(t)
        vel.append(vector(xd_dot, "xd_dot", t))
        acc.append(vector(xd_ddot, "xd_ddot", t))
        if task.rotational:
            if not isinstance(xd, pin.SE3):
                raise InputError(
                    "simulate", "reference", f"gave xd = {type(xd).__name__} at t = {t:g}: expected a pin.SE3"
                )
            pose = pin.SE3(np.array(xd.rotation), np.array(xd.translation))  # a copy: a plug-in may reuse its pose
            poses.append(pose)
            xds.append(np.concatenate([pose.translation, pin.log3(pose.rotation)])[task.index])
        else:
            xds.append(vector(xd, "xd", t))
    xd_a, vel_a, acc_a = (np.array(c, dtype=float).reshape(n, m) for c in (xds, vel, acc))
    if task.rotational:
        p = np.array([pose.translation for pose in poses], dtype=float).reshape(n, 3)
        return ReferenceTable(xd_a, vel_a, acc_a, p), poses
    p_des = None
    if desired_position is not None:
        p_des = np.array([np.array(desired_position(t), dtype=float) for t in ts.tolist()]).reshape(n, 3)
    return ReferenceTable(xd_a, vel_a, acc_a, p_des), None


def simulate(
    controller: Controller,
    plant: Plant,
    reference: Callable[[float], tuple[Any, np.ndarray, np.ndarray]],
    q0: np.ndarray,
    v0: np.ndarray,
    settings: SimSettings,
    *,
    progress: bool = False,
    desired_position: Callable[[float], np.ndarray] | None = None,
    strict: bool = False,
    reference_samples: Callable[[np.ndarray], ReferenceTable] | None = None,
    backend: PlantBackend | None = None,
) -> SimulationLog:
    """Run one controller on the plant from (q0, v0) for ``settings.T``.

    The reference is sampled at every control time before the loop (``reference`` and
    ``desired_position`` must be functions of t alone); the rows are written by a
    :class:`~nrftc.recorder.Recorder`; the true state moves in ``backend`` (a
    :class:`~nrftc.engines.base.PlantBackend`), behind the plant's :class:`~nrftc.plant.SignalPath`.

    Args:
        controller: a :class:`~nrftc.controller.Controller` (reset before the run).
        plant: the :class:`Plant`.
        reference: ``t -> (xd, xd_dot, xd_ddot)`` in task coordinates (xd a ``pin.SE3`` for
            rotational tasks).
        q0: start configuration (nq,); v0: start velocity (nv,).
        settings: :class:`SimSettings`.
        progress: show a tqdm progress bar (on a terminal).
        desired_position: ``t -> p_d (3,)`` world position, for the log (default: from xd).
        strict: raise :class:`~nrftc.exceptions.SimulationError` when the run stops early,
            instead of returning a log whose ``status`` is not ``"ok"``.
        reference_samples: ``ts (N,) -> ReferenceTable``, the reference (and p_d) at all times at
            once, equal to ``reference``/``desired_position`` row by row (e.g.
            :meth:`~nrftc.scenario.Experiment.reference_samples`); None: ``reference`` per time.
        backend: the plant backend of this run (made for ``plant``); None: a
            :class:`~nrftc.engines.pinocchio.PinocchioBackend` on ``plant`` with ``settings.integrator``.

    Returns:
        The :class:`SimulationLog`; ``status`` is not ``"ok"`` if the run stopped early
        (a singular law or divergence), with the time and reason in ``message``; the log
        then holds the samples up to that point.

    Raises:
        SimulationError: only with ``strict``: the run stopped early; the error's ``log``
            holds the partial log and its message equals the log's ``message``.
        UnknownName: ``settings.integrator`` is not one of :data:`INTEGRATORS`.
        InputError: q0 / v0 of another shape than the plant's (nq,) / (nv,) or not finite, a plant
            or backend whose sizes differ from the controller's robot, or settings with T < control_dt.
    """
    from .engines.pinocchio import PinocchioBackend
    from .plant import TaskTruth
    from .plant.path import SignalPath

    task = controller.robot.task
    q0, v0 = _check_run(controller, plant, q0, v0, settings)
    n = settings.n_control + 1
    stepper(settings.integrator)  # an unknown name fails here, before the run, not at the first plant step
    backend = backend if backend is not None else PinocchioBackend(plant, settings.dt, settings.integrator)
    if (backend.nq, backend.nv) != (plant.model.nq, plant.model.nv):
        raise InputError("simulate", "backend", f"has nq, nv = {backend.nq}, {backend.nv}: expected the plant's")
    ts = np.arange(n) * settings.control_dt  # equal to k * control_dt, bit for bit
    poses = None
    if reference_samples is not None:
        table = reference_samples(ts)
    else:
        table, poses = _sample_reference(reference, ts, task, desired_position)
    signals = SignalPath(plant.sensing, plant.actuation, settings.torque_limits)
    truth = TaskTruth(controller.robot.model, controller.robot.ee_frame_id, task) if signals.senses else None
    rec = Recorder(n, task, plant.model.nq, plant.model.nv, truth)
    rec.buf["t"][:] = ts
    controller.reset()
    rec.buf["q"][0], rec.buf["v"][0] = q0, v0
    signals.reset(q0, v0, settings.control_dt)
    backend.reset(q0, v0, 0.0)
    bar = _progress_bar(n, controller.name) if progress else None
    wall0 = _time.perf_counter()
    try:
        end, status, stop = _loop(controller, plant, backend, signals, rec, table, poses, settings, bar)
    finally:
        if bar is not None:
            bar.close()
    wall = _time.perf_counter() - wall0
    log = rec.finish(
        end,
        table,
        plant.Kf,
        sensed=signals.senses,
        actuated=signals.actuates,
        clamped=signals.clamps,
        controller=controller.name,
        status=status,
        message="" if stop is None else str(stop),
        wall=wall,
    )
    if stop is not None and strict:
        stop.log = log
        raise stop
    return log


def _loop(
    controller: Controller,
    plant: Plant,
    backend: PlantBackend,
    signals: Any,
    rec: Recorder,
    table: ReferenceTable,
    poses: list[Any] | None,
    settings: SimSettings,
    bar: Any,
) -> tuple[int, str, SimulationError | None]:
    """The control loop of :func:`simulate`: rows 0.. of ``rec``; returns (rows written, status, why it stopped).

    Each control step: the true state (row k), what the controller sees (``signals.measure``), the law, the
    torque the arm gets (``signals.command``), the row's terms, then ``substeps`` plant steps of the backend
    under that torque (zero-order hold), whose end state is row k + 1.
    """
    buf = rec.buf
    Bq, Bv, Btau, Bsat, Btcmd = buf["q"], buf["v"], buf["tau"], buf["saturated"], buf["tau_cmd"]
    Bqm, Bvm, Bfm, Btapp = buf["q_meas"], buf["v_meas"], buf["f_meas"], buf["tau_applied"]
    XD, XDD, XDDD, R_d, P_d = table.xd, table.xd_dot, table.xd_ddot, table.R, table.p
    n, sub, dt, cdt = settings.n_control + 1, settings.substeps, settings.dt, settings.control_dt
    v_max = settings.v_max
    v_max2 = v_max * v_max
    no_force = np.zeros(controller.robot.task.m)
    senses, actuates, clamps = signals.senses, signals.actuates, signals.clamps
    apply, advance, state, measure, command = (
        backend.apply, backend.advance, backend.state, signals.measure, signals.command
    )  # fmt: skip
    force, compute, record = plant.force, controller.compute, rec.control
    contacts = getattr(backend, "record_contacts", None)  # an engine with contacts logs them per row
    SE3 = pin.SE3
    last = n - 1
    for k in range(n):
        t = k * cdt
        q, v = Bq[k], Bv[k]
        if poses is not None:
            xd = poses[k]
        elif R_d is not None and P_d is not None:
            xd = SE3(R_d[k], P_d[k])
        else:
            xd = XD[k]
        xd_dot = XDD[k]
        f = force(t, q, v)
        qc, vc, fc = q, v, f
        if senses:  # the controller sees the measurement
            qc, vc, fc = measure(q, v, f)
            Bqm[k], Bvm[k] = qc, vc
            if fc is not None:
                Bfm[k] = fc
        try:
            tau = compute(t, qc, vc, xd, xd_dot, XDDD[k], f_ext=fc if fc is not None else no_force)
        except SingularityError as err:
            return k, "singular", SimulationError(controller.name, t, str(err))
        if actuates or clamps:
            Btcmd[k] = tau
            tau, Bsat[k] = command(tau)
            if actuates:
                Btapp[k] = tau
        Btau[k] = tau
        record(k, controller, q, v, xd, xd_dot, f)
        if k == last:
            if contacts is not None:
                contacts(buf, k, True)
            break
        apply(Btau[k])  # the row: the controller may overwrite its own array at the next call
        for j in range(sub):
            vv = advance(dt, t + j * dt)
            if j == 0 and contacts is not None:  # the step's first stage was at row k's state
                contacts(buf, k)
        q, v = state()
        Bq[k + 1], Bv[k + 1] = q, v
        if bar is not None:
            bar.update(1)
        # cheap test first: |v|_2 <= v_max implies max |v_i| <= v_max (and a NaN fails it)
        if not (vv <= v_max2):
            vmax = float(np.abs(v).max())
            finite = math.isfinite(vmax) and bool(np.all(np.isfinite(q)))
            if not finite or vmax > v_max:
                what = "non-finite state" if not finite else f"|v| = {vmax:.3g} rad/s exceeds v_max = {v_max:g}"
                return k + 1, "diverged", SimulationError(controller.name, t + cdt, what)
    return n, "ok", None


def _check_run(
    controller: Controller, plant: Plant, q0: np.ndarray, v0: np.ndarray, settings: SimSettings
) -> tuple[np.ndarray, np.ndarray]:
    """The checked start state (q0 (nq,), v0 (nv,)) of a run; refuse a plant or settings the run cannot use."""
    from .robot import input_array

    nq, nv = plant.model.nq, plant.model.nv
    if (controller.robot.nq, controller.robot.nv) != (nq, nv):
        raise InputError(
            "simulate", "plant", f"has nq, nv = {nq}, {nv}; the controller's robot has {controller.robot.nq}, "
            f"{controller.robot.nv}",
        )  # fmt: skip
    q0 = input_array("simulate", "q0", q0, (nq,), "nq of the plant")
    v0 = input_array("simulate", "v0", v0, (nv,), "nv of the plant")
    _check_settings(settings)
    return q0, v0


def _progress_bar(n: int, name: str) -> Any:
    """A tqdm bar of n steps on stderr, or None without tqdm."""
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=n, desc=name, unit="step", leave=False, mininterval=0.25, file=sys.stderr)


def _check_settings(settings: SimSettings) -> None:
    """Refuse settings :func:`simulate` cannot run: dt, control_dt, T not finite and > 0, T < control_dt."""
    if not isinstance(settings, SimSettings):
        raise InputError("simulate", "settings", f"is a {type(settings).__name__}: expected a SimSettings")
    for key in ("T", "dt", "control_dt", "v_max"):
        value = getattr(settings, key)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise InputError("simulate", f"settings.{key}", f"= {value!r}: expected a finite number > 0")
    if settings.substeps < 1 or abs(settings.control_dt / settings.dt - settings.substeps) > 1e-9 * settings.substeps:
        raise InputError("simulate", "settings.control_dt", f"= {settings.control_dt:g}: not a multiple of dt")
    if settings.T < settings.control_dt * (1 - 1e-9):
        raise InputError("simulate", "settings.T", f"= {settings.T:g}: shorter than control_dt {settings.control_dt:g}")


def energy_drift(plant: Plant, q0: np.ndarray, v0: np.ndarray, T: float, dt: float, integrator: str = "rk4") -> float:
    """Relative drift of the total energy of the passive plant (tau = 0) over T [s]: ``max |E - E0| / |E0|``."""
    q, v = np.array(q0, float), np.array(v0, float)
    tau = np.zeros(plant.model.nv)
    e0 = plant.energy(q, v)
    worst = 0.0
    for k in range(round(T / dt)):
        q, v = plant.step(k * dt, q, v, tau, dt, integrator)
        worst = max(worst, abs(plant.energy(q, v) - e0))
    return worst / max(abs(e0), 1e-300)

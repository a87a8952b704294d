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
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from .exceptions import InputError, SimulationError, SingularityError
from .integrators import INTEGRATORS, STEPPERS, manifold_integrate, stepper

if TYPE_CHECKING:
    from .controller import Controller

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_aba = pin.aba

__all__ = [
    "INTEGRATORS",
    "LOG_LAYOUT",
    "LogColumn",
    "Plant",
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


@dataclass(frozen=True)
class LogColumn:
    """One array of the log: its name, per-sample shape, dtype, unit and meaning.

    Attributes:
        name: the attribute of :class:`SimulationLog` and the key in its ``.npz`` file.
        shape: the shape of one sample, in dimension names (``"m"`` task, ``"nq"``, ``"nv"``)
            or integers; ``()`` for a scalar per sample. The array is (N, *shape).
        dtype: ``float`` or ``bool``.
        unit: the unit, in the brackets' convention of the docs ("" for none).
        doc: what it holds.
        fallback: for a column added later, the column an older ``.npz`` without it is read as ("": none).
    """

    name: str
    shape: tuple[int | str, ...]
    dtype: type
    unit: str
    doc: str
    fallback: str = ""

    def array_shape(self, n: int, dims: Mapping[str, int]) -> tuple[int, ...]:
        """Shape (n, *shape) of the array for n samples, with ``dims`` giving m, nq and nv."""
        return (n, *(d if isinstance(d, int) else dims[d] for d in self.shape))


def _column(
    shape: tuple[int | str, ...], unit: str, doc: str, dtype: type = float, fallback: str = ""
) -> dict[str, Any]:
    """Field metadata declaring a log column (its name is the field's)."""
    return {"log": (shape, dtype, unit, doc, fallback)}


@dataclass
class SimulationLog:
    """One controller's run, sampled at every control step (N samples).

    The array fields are declared once, below, each with its :class:`LogColumn` (shape,
    dtype, unit, doc); :data:`LOG_LAYOUT`, :attr:`ARRAYS`, the buffers :func:`simulate`
    fills and the ``.npz`` keys of :meth:`save`/:meth:`load` all derive from them.
    Rotational task axes of ``x``/``xd`` are logged as the rotation vector ``log3(R)``.
    With a sensing model (``plant.sensing``, a sensing delay) ``q``, ``v``, ``x``, ``e``, ``edot``
    and ``p_ee`` are the true values and ``q_meas``, ``v_meas``, ``f_meas`` what the controller saw
    (``s``, ``Fx``, ``sigma_min`` are the controller's); ``tau`` equals ``tau_applied``.

    Attributes:
        controller: the controller's name.
        status: ``"ok"``, ``"singular"`` or ``"diverged"``; message: why it stopped (or "").
        wall_time: wall-clock duration of the run [s].
        meta: free-form extra information (not saved).
    """

    controller: str
    t: np.ndarray = field(metadata=_column((), "s", "time"))
    q: np.ndarray = field(metadata=_column(("nq",), "rad, m", "configuration"))
    v: np.ndarray = field(metadata=_column(("nv",), "rad/s, m/s", "joint velocity"))
    tau: np.ndarray = field(metadata=_column(("nv",), "N m, N", "applied torque (the clamped command, ideal plant)"))
    x: np.ndarray = field(metadata=_column(("m",), "m, rad", "actual task coordinates"))
    xd: np.ndarray = field(metadata=_column(("m",), "m, rad", "desired task coordinates"))
    xd_dot: np.ndarray = field(metadata=_column(("m",), "m/s, rad/s", "desired task velocity; xdot = edot + xd_dot"))
    e: np.ndarray = field(metadata=_column(("m",), "m, rad", "task error"))
    edot: np.ndarray = field(metadata=_column(("m",), "m/s, rad/s", "task error rate"))
    s: np.ndarray = field(metadata=_column(("m",), "m/s, rad/s", "sliding variable"))
    Fx: np.ndarray = field(metadata=_column(("m",), "N, N m", "task force incl. the compensation Ff"))
    f: np.ndarray = field(metadata=_column(("m",), "N, N m", "human force in task coordinates"))
    f_world: np.ndarray = field(metadata=_column((3,), "N", "the human's force on the robot, world frame"))
    p_ee: np.ndarray = field(metadata=_column((3,), "m", "actual end-effector world position"))
    p_des: np.ndarray = field(metadata=_column((3,), "m", "desired end-effector world position"))
    sigma_min: np.ndarray = field(metadata=_column((), "", "smallest singular value of J"))
    regularized: np.ndarray = field(metadata=_column((), "", "steps whose task inverse was damped", bool))
    saturated: np.ndarray = field(metadata=_column((), "", "steps whose torque was clamped", bool))
    q_meas: np.ndarray = field(metadata=_column(("nq",), "rad, m", "configuration the controller saw", fallback="q"))
    v_meas: np.ndarray = field(metadata=_column(("nv",), "rad/s, m/s", "velocity the controller saw", fallback="v"))
    f_meas: np.ndarray = field(metadata=_column(("m",), "N, N m", "human force the controller saw", fallback="f"))
    tau_cmd: np.ndarray = field(metadata=_column(("nv",), "N m, N", "the law's torque (before clamp)", fallback="tau"))
    tau_applied: np.ndarray = field(
        metadata=_column(("nv",), "N m, N", "torque the plant got (delay, clamp, lag, rate limit)", fallback="tau")
    )
    status: str = "ok"
    message: str = ""
    wall_time: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)

    #: the array names, in :data:`LOG_LAYOUT` order (the ``.npz`` keys besides status, message, controller)
    ARRAYS: ClassVar[tuple[str, ...]] = ()

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays by name (what ``<controller>.npz`` holds)."""
        return {k: getattr(self, k) for k in self.ARRAYS}

    def save(self, path: Any) -> None:
        """Write the arrays and status to an ``.npz`` file (atomically: temp file, then rename)."""
        from ._io import atomic_path

        payload: dict[str, Any] = {
            **self.arrays(),
            "status": np.array(self.status),
            "message": np.array(self.message),
            "controller": np.array(self.controller),
        }
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **payload)

    @classmethod
    def load(cls, path: Any) -> SimulationLog:
        """Read a log written by :meth:`save`."""
        with np.load(path) as z:
            kw = {c.name: z[c.name if c.name in z.files or not c.fallback else c.fallback] for c in LOG_LAYOUT}
            return cls(controller=str(z["controller"]), status=str(z["status"]), message=str(z["message"]), **kw)


#: the log's arrays, in order, as declared by :class:`SimulationLog`'s fields
LOG_LAYOUT: tuple[LogColumn, ...] = tuple(
    LogColumn(f.name, *f.metadata["log"]) for f in fields(SimulationLog) if "log" in f.metadata
)
SimulationLog.ARRAYS = tuple(c.name for c in LOG_LAYOUT)


def log_buffers(n: int, m: int, nq: int, nv: int) -> dict[str, np.ndarray]:
    """Zeroed arrays for n samples of every :data:`LOG_LAYOUT` column, by name.

    Args:
        n: number of samples; m: task dimension; nq, nv: the plant's configuration and velocity sizes.
    """
    dims = {"m": m, "nq": nq, "nv": nv}
    return {c.name: np.zeros(c.array_shape(n, dims), dtype=c.dtype) for c in LOG_LAYOUT}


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
) -> SimulationLog:
    """Run one controller on the plant from (q0, v0) for ``settings.T``.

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

    Returns:
        The :class:`SimulationLog`; ``status`` is not ``"ok"`` if the run stopped early
        (a singular law or divergence), with the time and reason in ``message``; the log
        then holds the samples up to that point.

    Raises:
        SimulationError: only with ``strict``: the run stopped early; the error's ``log``
            holds the partial log and its message equals the log's ``message``.
        UnknownName: ``settings.integrator`` is not one of :data:`INTEGRATORS`.
        InputError: q0 / v0 of another shape than the plant's (nq,) / (nv,) or not finite, a plant
            whose sizes differ from the controller's robot, or settings with T < control_dt.
    """
    import time as _time

    from .robot import input_array

    task = controller.robot.task
    m, nq, nv = task.m, plant.model.nq, plant.model.nv
    if (controller.robot.nq, controller.robot.nv) != (nq, nv):
        raise InputError(
            "simulate", "plant", f"has nq, nv = {nq}, {nv}; the controller's robot has {controller.robot.nq}, "
            f"{controller.robot.nv}",
        )  # fmt: skip
    q0 = input_array("simulate", "q0", q0, (nq,), "nq of the plant")
    v0 = input_array("simulate", "v0", v0, (nv,), "nv of the plant")
    _check_settings(settings)
    n = settings.n_control + 1
    sub = settings.substeps
    dt = settings.dt
    integ = settings.integrator
    stepper(integ)  # an unknown name fails here, before the run, not at the first plant step
    lim = settings.torque_limits
    # one list per log column, one entry per sample (appending costs a fraction of writing a row of
    # an array), stacked once at the end: every entry is a fresh array that nothing mutates later
    # (a copy where it would be a view or a plug-in's own array). Arrays, not lists of floats: the
    # garbage collector does not track them, so ten thousand samples do not slow its passes down
    cols: dict[str, list[Any]] = {c.name: [] for c in LOG_LAYOUT}
    b_t, b_q, b_v, b_tau = (cols[k].append for k in ("t", "q", "v", "tau"))
    b_x, b_xd, b_xddot, b_e, b_edot = (cols[k].append for k in ("x", "xd", "xd_dot", "e", "edot"))
    b_s, b_Fx, b_f, b_fw = (cols[k].append for k in ("s", "Fx", "f", "f_world"))
    b_pee, b_pdes, b_smin = (cols[k].append for k in ("p_ee", "p_des", "sigma_min"))
    b_reg, b_sat = cols["regularized"].append, cols["saturated"].append
    zero3 = np.zeros(3)
    b_tcmd = cols["tau_cmd"].append
    rows = task.index
    rotational = task.rotational
    step = plant.step
    v_max = settings.v_max
    v_max2 = v_max * v_max
    no_force = np.zeros(m)
    last = n - 1
    controller.reset()
    trans_rows = [i for i, a in enumerate(task.axes) if not a.startswith("r")]
    trans_axes = [("x", "y", "z").index(task.axes[i]) for i in trans_rows]
    q = np.array(q0, dtype=float)
    v = np.array(v0, dtype=float)
    # the realistic plant (nrftc.plant): each block below is skipped entirely when its part is off
    sensing, actuation = plant.sensing, plant.actuation
    if sensing is not None:
        from .plant import TaskTruth

        sensing.reset(q, v)
        truth = TaskTruth(controller.robot.model, controller.robot.ee_frame_id, task)
        b_qm, b_vm, b_fm = cols["q_meas"].append, cols["v_meas"].append, cols["f_meas"].append
    if actuation is not None:
        actuation.reset(settings.control_dt, lim)
        b_tapp = cols["tau_applied"].append
    status = "ok"
    stop: SimulationError | None = None  # why the run stopped early; its message goes to the log
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=n, desc=controller.name, unit="step", leave=False, mininterval=0.25, file=sys.stderr)
        except ImportError:  # pragma: no cover
            bar = None
    wall0 = _time.perf_counter()
    k = 0
    for k in range(n):
        t = k * settings.control_dt
        xd, xd_dot, xd_ddot = reference(t)
        f = plant.force(t, q, v)
        if sensing is None:
            qc, vc, fc = q, v, f
        else:  # the controller sees the measurement
            qc, vc, fc = sensing.measure(q, v, f)
            b_qm(np.array(qc, dtype=float))  # copies: a sensor may reuse its arrays
            b_vm(np.array(vc, dtype=float))
            b_fm(no_force if fc is None else np.array(fc, dtype=float))
        try:
            tau = controller.compute(t, qc, vc, xd, xd_dot, xd_ddot, f_ext=fc if fc is not None else no_force)
        except SingularityError as err:
            status, stop = "singular", SimulationError(controller.name, t, str(err))
            break
        if actuation is not None:  # delay, clamp, lag, rate limit
            b_tcmd(tau)
            tau = np.array(actuation.apply(tau), dtype=float)  # a copy: the actuator keeps its own state
            b_tapp(tau)
            b_sat(bool(actuation.saturated))
        elif lim is not None:
            b_tcmd(tau)
            clamped = np.clip(tau, -lim, lim)
            b_sat(bool((clamped != tau).any()))
            tau = clamped
        else:
            b_sat(False)
        info = controller.last
        pl = controller.placement
        e_k, edot_k = info.e, info.edot
        if sensing is not None:  # log the truth, not the controller's estimate
            pl, e_k, edot_k = truth.evaluate(q, v, xd, xd_dot)
            e_k, edot_k = np.array(e_k, dtype=float), np.array(edot_k, dtype=float)
        b_t(t)
        b_q(q)
        b_v(v)
        b_tau(tau)
        p_ee = pl.translation.copy()  # the placement is a live view: copy
        b_pee(p_ee)
        if rotational:
            b_x(np.concatenate([p_ee, pin.log3(pl.rotation)])[rows])
            pd = xd.translation.copy()  # a view into xd: copy
            b_xd(np.concatenate([pd, pin.log3(xd.rotation)])[rows])
            b_pdes(pd)
        else:
            b_x(p_ee[rows])
            b_xd(np.array(xd, dtype=float))  # copies of the plug-ins' outputs: a plug-in may reuse its arrays
            if desired_position is not None:
                b_pdes(np.array(desired_position(t), dtype=float))
            else:
                p_des = p_ee.copy()
                p_des[rows] = xd
                b_pdes(p_des)
        b_xddot(np.array(xd_dot, dtype=float))
        b_e(e_k.copy())  # copies: the controller's record may be a buffer it overwrites next step
        b_edot(edot_k.copy())
        b_s(info.s.copy())
        b_Fx(info.Fx.copy())
        b_smin(info.sigma_min)
        b_reg(info.regularized)
        if f is not None:
            b_f(np.array(f, dtype=float))
            fw = np.zeros(3)
            if trans_rows:
                fw[trans_axes] = -plant.Kf * f[trans_rows]
            b_fw(fw)
        else:
            b_f(no_force)
            b_fw(zero3)
        if k == last:
            break
        for j in range(sub):
            q, v = step(t + j * dt, q, v, tau, dt, integ)
        if bar is not None:
            bar.update(1)
        # cheap test first: |v|_2 <= v_max implies max |v_i| <= v_max (and a NaN fails it)
        if not (float(v @ v) <= v_max2) or not math.isfinite(float(q @ q)):
            vmax = float(np.abs(v).max())
            finite = math.isfinite(vmax) and bool(np.all(np.isfinite(q)))
            if not finite or vmax > v_max:
                status = "diverged"
                what = "non-finite state" if not finite else f"|v| = {vmax:.3g} rad/s exceeds v_max = {v_max:g}"
                stop = SimulationError(controller.name, t + settings.control_dt, what)
                k += 1
                break
    if bar is not None:
        bar.close()
    wall = _time.perf_counter() - wall0
    end = n if status == "ok" else k
    dims = {"m": m, "nq": nq, "nv": nv}
    arrays: dict[str, Any] = {}
    for c in LOG_LAYOUT:
        rows_k = cols[c.name][:end]
        shape = c.array_shape(end, dims)
        arrays[c.name] = np.array(rows_k, dtype=c.dtype).reshape(shape) if rows_k else np.zeros(shape, c.dtype)
    # the parts that are off: what the controller saw and the plant got is the state and the command
    if sensing is None:
        arrays["q_meas"], arrays["v_meas"], arrays["f_meas"] = (
            arrays["q"].copy(),
            arrays["v"].copy(),
            arrays["f"].copy(),
        )
    if actuation is None:
        arrays["tau_applied"] = arrays["tau"].copy()
        if lim is None:
            arrays["tau_cmd"] = arrays["tau"].copy()
    message = "" if stop is None else str(stop)
    log = SimulationLog(controller=controller.name, status=status, message=message, wall_time=wall, **arrays)
    if stop is not None and strict:
        stop.log = log
        raise stop
    return log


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

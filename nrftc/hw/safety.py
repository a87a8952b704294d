r"""The safety layer between a control law and :meth:`~nrftc.simulation.port.RobotInterface.write`.

:class:`SafetyFilter` guards every cycle:

* the **measured state** (:meth:`SafetyFilter.check_state`): every value finite; every joint at least
  ``q_margin`` inside its position limits; every joint speed below ``v_fraction`` of its velocity limit; every
  measured torque below ``tau_factor`` times its effort limit; every sensed force component below ``f_limit``
  (default: only finite). Anything else is a reason to stop (one line);
* the **torque** (:meth:`SafetyFilter.torque`), in libfranka's order: the law's torque must be finite (a NaN
  or inf is a violation, as libfranka rejects it), then optionally the first-order low-pass (``lowpass_hz``;
  libfranka's default is 100 Hz, off here: the law's own robust term is not to be filtered unless asked), then
  the rate limit (``rate``, default 1000 N m/s: 1 N m per 1 ms tick, libfranka's ``kMaxTorqueRate``) against the
  previous command that left, and **the effort clamp last**.

The invariants, for every command that leaves (the law's and the safe stop's), with ``prev`` the command that
left before it (at the start: the initial state :meth:`SafetyFilter.reset` set) and ``E`` the clamp (the effort
limits, capped at :data:`TORQUE_CEILING`):

1. it is finite;
2. ``|tau| <= E`` per joint;
3. ``|tau - prev| <= rate * period`` per joint (up to the rounding of ``prev +- rate * period``, half an ulp).

Proof. ``prev`` is always within ``[-E, E]``: :meth:`~SafetyFilter.reset` clamps the initial state and every
command that leaves is clamped. The rate limit puts the command ``r`` in ``[prev - s, prev + s]`` (``s = rate
* period``), an interval that contains ``prev``, hence meets ``[-E, E]``; clamping ``r`` into ``[-E, E]`` moves
it towards ``prev`` (if ``r > E >= prev``, the result ``E`` lies in ``[prev, r]``; alike below), so it stays in
both intervals: the clamp and the rate limit never conflict, and no case exists where one must win. No NaN
can reach the rate limit (the law's torque is checked finite; the stop's target is built from finite values),
every bound is finite (``|prev| <= E <= TORQUE_CEILING``), and ``max``/``min`` against finite bounds map
``+-inf`` to a bound: the result is finite (the low-pass ``prev + alpha (tau - prev)`` of a finite tau is finite:
``|prev| <= 1e9`` is far below half an ulp of the largest double). The property tests
(``tests/test_safety_properties.py``) check the three over 10,000 seeded adversarial sequences.

The initial state is a torque nrftc computed, never one the robot reports (a reported NaN or 5000 N m would
otherwise seed the rate limit): :class:`~nrftc.hw.loop.LoopRunner` passes the controller model's gravity torque
at the first measured q (when that q is finite and inside the position limits), else zero.

A violation returns a reason (a one-line string); the loop then performs the safe stop
(:meth:`SafetyFilter.stop_torque`): the target ``hold - D v``, its damping ramped to zero over ``stop_time`` (no
damping when v is not finite or the state is gone), through the same rate limit and clamp (not the low-pass:
the ramp is smooth already and must reach its end exactly), until the command that leaves is the clamped
``hold``; then ``stop()``. ``hold`` is a torque nrftc computed: the loop passes the model's gravity torque at the
newest measured q when that q is finite and inside the position limits, else zero. (nrftc's torques are full
joint torques, gravity included: a stop that ramped to zero would let the arm fall for ``stop_time`` before the
robot's own brakes or controller take over; with the hold, the UR and Franka adapters, which take the model's or
the robot's gravity off every command, send zero at the end of the stop: their own gravity compensation holds.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the largest torque [N m] the filter ever lets out, whatever the effort limits say (an unlimited URDF
#: joint, ``inf``): four orders of magnitude above the strongest industrial robot joints (about 1e5 N m), small
#: enough that every sum the filter forms (``prev +- rate * period``) is exact to far below a newton metre
#: and finite
TORQUE_CEILING = 1e9

_MAX = float(np.finfo(float).max)


def _finite_bound(x: np.ndarray) -> np.ndarray:
    """x with +-inf replaced by +-the largest double: a comparison ``v <= bound`` then also fails for v = +-inf."""
    return np.clip(x, -_MAX, _MAX)


@dataclass(frozen=True)
class SafetyLimits:
    """The safety filter's settings.

    Attributes:
        rate: the largest torque change [N m/s] (x period per cycle), > 0; inf: no rate limit.
        lowpass_hz: the first-order low-pass cutoff [Hz], or None: off.
        q_margin: how far inside its position limits [rad or m] every joint must stay.
        v_fraction: the share [-] of each joint's velocity limit its speed must stay under.
        tau_factor: the measured torque's bound [-] as a multiple of each joint's effort clamp; inf: only
            finite. The default, 2, lets through what the actuators apply (at most the clamp) plus an external
            load as large again (a contact, a payload); beyond it the reading is either a collision on the scale
            of the arm's whole strength or a broken sensor, and neither is to be controlled through.
        f_limit: the bound [N, N m] on each component of the sensed force ``f_ext``; inf (the default): only
            finite, since a force sensor's range belongs to the sensor and is not in the robot's description.
        damping: the safe stop's damping D [N m s/rad] (one value for every joint).
        stop_time: how long the safe stop ramps ``-D v`` to zero [s] (the command then reaches zero within the
            rate limit: at most ``max |tau| / rate`` longer).
    """

    rate: float = 1000.0
    lowpass_hz: float | None = None
    q_margin: float = 0.02
    v_fraction: float = 0.95
    tau_factor: float = 2.0
    f_limit: float = math.inf
    damping: float = 5.0
    stop_time: float = 0.1

    def __post_init__(self) -> None:
        for key in ("q_margin", "v_fraction", "damping", "stop_time"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"safety.{key} = {value!r}: expected a finite number >= 0")
        for key in ("rate", "tau_factor", "f_limit"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and value > 0):  # NaN fails the comparison
                raise ValueError(f"safety.{key} = {value!r}: expected a number > 0 (inf: no limit)")
        if self.lowpass_hz is not None and not (self.lowpass_hz > 0 and math.isfinite(self.lowpass_hz)):
            raise ValueError(f"safety.lowpass_hz = {self.lowpass_hz!r}: expected a finite number > 0 [Hz] or None")


def _limit_array(name: str, value: np.ndarray, n: int, what: str) -> np.ndarray:
    """value as a float array (n,) with no NaN, else a ValueError naming it."""
    arr = np.array(value, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"SafetyFilter: {name} has shape {arr.shape}, expected ({n},) ({what})")
    if np.isnan(arr).any():
        raise ValueError(f"SafetyFilter: {name} has NaN: {arr.tolist()}")
    return arr


class SafetyFilter:
    """Guards the measured state and shapes the torque of every cycle (see the module docstring).

    Args:
        effort: the torque limits (nv,) [N m] (>= 0; inf: none, the clamp is then :data:`TORQUE_CEILING`), e.g.
            the URDF's or ``sim.torque_limits``.
        q_lower, q_upper: the position limits (nq,) [rad or m] (+-inf: none).
        v_limit: the velocity limits (nv,) [rad/s or m/s] (inf: none).
        period: the control period [s].
        limits: :class:`SafetyLimits`.

    Attributes:
        nq, nv: the sizes; effort, q_lower, q_upper, v_limit: the limits as given (arrays, validated).
        clamp: the effort clamp (nv,) [N m] every command stays within.
        step: the largest change of a command per cycle [N m], ``rate * period``.
        prev: the last command that left (nv,) [N m] (the rate limit's and the low-pass's state).
        saturated: whether the last command was changed by the rate limit or the clamp.

    Raises:
        ValueError: limits of another shape, with NaN, a negative effort or velocity limit, or a period that is
            not a finite number > 0 (one line, naming it).
    """

    def __init__(
        self,
        effort: np.ndarray,
        q_lower: np.ndarray,
        q_upper: np.ndarray,
        v_limit: np.ndarray,
        period: float,
        limits: SafetyLimits | None = None,
    ):
        self.limits = lim = limits or SafetyLimits()
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ValueError(f"SafetyFilter: period = {period!r}: expected a finite number > 0 [s]")
        self.effort = np.array(effort, dtype=float).reshape(-1)
        nv = self.nv = len(self.effort)
        self.effort = _limit_array("effort", self.effort, nv, "nv")
        nq = self.nq = len(np.asarray(q_lower).reshape(-1))
        self.q_lower = _limit_array("q_lower", q_lower, nq, "nq")
        self.q_upper = _limit_array("q_upper", q_upper, nq, "nq")
        self.v_limit = v_lim = _limit_array("v_limit", v_limit, nv, "nv")
        if (self.effort < 0).any() or (v_lim < 0).any():
            raise ValueError("SafetyFilter: the effort and velocity limits must be >= 0")
        if (self.q_lower > self.q_upper).any():
            raise ValueError("SafetyFilter: q_lower is above q_upper")
        self.q_lo = self.q_lower + lim.q_margin
        self.q_hi = self.q_upper - lim.q_margin
        self.v_max = np.full(nv, math.inf)  # a joint with no velocity limit has no speed guard (and no inf x 0)
        np.multiply(v_lim, lim.v_fraction, out=self.v_max, where=np.isfinite(v_lim))
        self.period = float(period)
        self.clamp = np.minimum(self.effort, TORQUE_CEILING)
        self.tau_max = self.clamp * lim.tau_factor if math.isfinite(lim.tau_factor) else np.full(nv, math.inf)
        self.step = lim.rate * self.period  # the largest change per cycle [N m]
        if not self.step > 0:
            raise ValueError(f"SafetyFilter: rate x period = {self.step!r} N m per cycle: expected > 0")
        # |prev| <= clamp: a step of twice the clamp or more never binds (and prev +- step stays finite)
        self._rate_on = bool(self.step < 2.0 * float(self.clamp.max(initial=0.0)))
        lp = lim.lowpass_hz
        self.alpha = 1.0 if lp is None else self.period / (self.period + 1.0 / (2.0 * math.pi * lp))
        # the state guards' bounds, finite (a comparison against them is False for NaN and for +-inf)
        self._q_lo, self._q_hi = _finite_bound(self.q_lo), _finite_bound(self.q_hi)
        self._v_max, self._tau_max = _finite_bound(self.v_max), _finite_bound(self.tau_max)
        self._f_max = min(lim.f_limit, _MAX)
        ok = self._ok = np.zeros(2 * nq + 2 * nv, dtype=bool)
        self._ok_lo, self._ok_hi = ok[:nq], ok[nq : 2 * nq]
        self._ok_v, self._ok_tau = ok[2 * nq : 2 * nq + nv], ok[2 * nq + nv :]
        self._ok_f = np.zeros(0, dtype=bool)
        self._abs, self._abs_f = np.zeros(nv), np.zeros(0)
        self.prev = np.zeros(nv)
        self._neg_clamp = -self.clamp
        self._lo, self._hi = np.zeros(nv), np.zeros(nv)
        self._y, self._target = np.zeros(nv), np.zeros(nv)
        self._okt = np.zeros(nv, dtype=bool)
        self._hold = np.zeros(nv)  # the safe stop's hold, clamped
        self.saturated = False

    def reset(self, tau0: np.ndarray | None = None) -> None:
        """Start the rate limit and the low-pass from tau0 (nv,) [N m], a torque nrftc computed (the model's gravity
        torque at the first measured q, see :class:`~nrftc.hw.loop.LoopRunner`), never a reported one.

        None, or a tau0 of another shape or with NaN or inf: zero. tau0 is clamped, so the first command that
        leaves is within ``rate * period`` of a torque within the clamp.
        """
        self.saturated = False
        if tau0 is None:
            self.prev[:] = 0.0
            return
        t = np.asarray(tau0, dtype=float)
        if t.shape != (self.nv,) or not np.isfinite(t).all():
            self.prev[:] = 0.0
            return
        np.minimum(np.maximum(t, self._neg_clamp), self.clamp, out=self.prev)

    def check_state(
        self, q: np.ndarray, v: np.ndarray, tau_measured: np.ndarray | None = None, f: np.ndarray | None = None
    ) -> str | None:
        """None if the measured state is finite and inside the guards, else the reason (one line).

        Args:
            q: joint positions (nq,) [rad or m]; v: joint velocities (nv,) [rad/s or m/s].
            tau_measured: the torque the robot reports (nv,) [N m], or None: not checked.
            f: the sensed external force (m,) [N, N m], an empty array or None: the robot senses none.
        """
        if (
            q.shape != self._ok_lo.shape
            or v.shape != self._ok_v.shape
            or (tau_measured is not None and tau_measured.shape != self._ok_v.shape)
        ):
            return self._shape_reason(q, v, tau_measured)
        np.greater_equal(q, self._q_lo, out=self._ok_lo)  # False for NaN, and for +-inf against the finite bounds
        np.less_equal(q, self._q_hi, out=self._ok_hi)
        av = self._abs
        np.abs(v, out=av)
        np.less_equal(av, self._v_max, out=self._ok_v)
        if tau_measured is not None:
            np.abs(tau_measured, out=av)
            np.less_equal(av, self._tau_max, out=self._ok_tau)
        else:
            self._ok_tau.fill(True)
        ok = self._ok
        if np.count_nonzero(ok) != len(ok):
            return self._state_reason(q, v, tau_measured)
        if f is not None and len(f):
            if len(f) != len(self._ok_f):  # the first force seen: its size (m,) fixes the buffers
                self._ok_f, self._abs_f = np.zeros(len(f), dtype=bool), np.zeros(len(f))
            np.abs(f, out=self._abs_f)
            np.less_equal(self._abs_f, self._f_max, out=self._ok_f)
            if np.count_nonzero(self._ok_f) != len(f):
                i = int(np.argmin(self._ok_f))
                if not math.isfinite(float(f[i])):
                    return f"the sensed force is not finite (f[{i}] = {f[i]})"
                return f"the sensed force f[{i}] = {f[i]:.4g} exceeds its bound {self.limits.f_limit:g}"
        return None

    def _shape_reason(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray | None) -> str:
        """The reason for a measured state of the wrong shape."""
        for name, x, n in (("q", q, self.nq), ("v", v, self.nv), ("tau_measured", tau, self.nv)):
            if x is not None and x.shape != (n,):
                return f"the measured {name} has shape {x.shape}, expected ({n},)"
        return "the measured state has the wrong shape"  # pragma: no cover - one of the three differs

    def _state_reason(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray | None) -> str:
        """The reason for the first guard that failed (the slow path: only after a violation)."""
        for name, x in (("position q", q), ("velocity v", v), ("torque tau_measured", tau)):
            if x is not None and not np.isfinite(x).all():
                i = int(np.argmin(np.isfinite(x)))
                return f"the measured {name} is not finite (joint {i}: {x[i]})"
        if not (self._ok_lo.all() and self._ok_hi.all()):
            i = int(np.argmin(self._ok_lo & self._ok_hi))
            return (
                f"joint {i} at {q[i]:.4g} is within {self.limits.q_margin:g} of its position limits "
                f"[{self.q_lower[i]:.4g}, {self.q_upper[i]:.4g}]"
            )
        if not self._ok_v.all():
            i = int(np.argmin(self._ok_v))
            return (
                f"joint {i} speed {abs(v[i]):.4g} exceeds {self.limits.v_fraction:g} of its velocity limit "
                f"{self.v_limit[i]:.4g}"
            )
        i = int(np.argmin(self._ok_tau))
        if tau is None:  # pragma: no cover - the torque guard passes when there is no torque to check
            return "the measured state failed a guard"
        return (
            f"joint {i} measured torque {tau[i]:.4g} N m exceeds {self.limits.tau_factor:g} x its effort clamp "
            f"{self.clamp[i]:.4g} N m"
        )

    def torque(self, tau: np.ndarray, out: np.ndarray) -> str | None:
        """Shape the law's torque tau (nv,) [N m] into ``out`` (nv,), another array: the NaN guard, the low-pass,
        the rate limit, the clamp (the module docstring's order and invariants).

        Returns:
            None, or the reason when tau is not finite (``out`` then holds the previous command).
        """
        ok = self._okt
        np.isfinite(tau, out=ok)
        if np.count_nonzero(ok) != self.nv:
            out[:] = self.prev
            return "the law's torque is not finite (NaN or inf)"
        if self.alpha < 1.0:  # first-order low-pass: y = prev + alpha (u - prev)
            y = self._y
            np.subtract(tau, self.prev, out=y)
            y *= self.alpha
            y += self.prev
        else:
            y = tau
        self._limit(y, out)
        return None

    def _limit(self, y: np.ndarray, out: np.ndarray) -> None:
        """The rate limit against :attr:`prev`, then the clamp, into ``out``; y (nv,) has no NaN (+-inf may be)."""
        prev = self.prev
        src = y
        if self._rate_on:
            lo, hi = self._lo, self._hi
            np.subtract(prev, self.step, out=lo)
            np.add(prev, self.step, out=hi)
            np.maximum(y, lo, out=out)
            np.minimum(out, hi, out=out)
            src = out
        np.maximum(src, self._neg_clamp, out=out)
        np.minimum(out, self.clamp, out=out)
        np.not_equal(out, y, out=self._okt)
        self.saturated = bool(np.count_nonzero(self._okt))
        prev[:] = out

    def stop_length(self, n: int, hold: np.ndarray | None = None) -> int:
        """The most steps a safe stop with a ramp of n steps towards ``hold`` (nv,) [N m] (None: zero) can take from
        the command that left last: the ramp's n, then the rate limit's from the farthest command the ramp can
        reach (``max |prev - hold| + n * step``) to the hold (zero when it is not finite or of another shape, as
        in :meth:`stop_torque`), and two to spare (rounding). :meth:`stop_torque`
        says "done" by then (a bound for the caller's loop)."""
        far = np.abs(self.prev)
        if hold is not None and hold.shape == self.prev.shape and bool(np.isfinite(hold).all()):
            far = np.abs(self.prev - np.clip(hold, -self.clamp, self.clamp))
        return 2 * n + 2 + math.ceil(float(far.max(initial=0.0)) / self.step)

    def stop_torque(
        self, v: np.ndarray | None, i: int, n: int, out: np.ndarray, hold: np.ndarray | None = None
    ) -> bool:
        """The safe stop's command at its step i (0, 1, ...) of a ramp of n steps into ``out`` (nv,) [N m].

        The target is ``hold - D v (1 - i/n)`` (``hold`` alone from step n on) when v (nv,) [rad/s] is finite, else
        (v not finite, of another shape, or None: the state is gone) ``hold``; ``hold`` (nv,) [N m] is the torque
        that holds the arm (the loop's: the model's gravity torque at the newest good q), zero when None, not
        finite or of another shape. The command is the target through the same rate limit and clamp as every
        command, from the last command that left (not the low-pass).

        Returns:
            True when the stop is done: the ramp is over (i >= n) and the command is the clamped hold.
        """
        target, ok, base = self._target, self._okt, self._hold
        if hold is None or hold.shape != base.shape or np.count_nonzero(np.isfinite(hold, out=ok)) < len(hold):
            base[:] = 0.0
        else:
            np.clip(hold, -self.clamp, self.clamp, out=base)
        scale = -self.limits.damping * max(0.0, 1.0 - i / max(n, 1))
        if v is None or scale == 0.0 or v.shape != target.shape or np.count_nonzero(np.isfinite(v, out=ok)) < len(v):
            target[:] = base
        else:  # hold - D v (1 - i/n), v first cut where the product would pass twice the ceiling (the clamp's result
            # is the same, and the product cannot overflow)
            cut = 2.0 * TORQUE_CEILING / abs(scale)
            np.minimum(v, cut, out=target)
            np.maximum(target, -cut, out=target)
            target *= scale
            target += base
        self._limit(target, out)
        return i >= n and not np.count_nonzero(np.not_equal(out, base, out=ok))


__all__ = ["TORQUE_CEILING", "SafetyFilter", "SafetyLimits"]

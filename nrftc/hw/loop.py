r"""The real-time loop: the one control loop (:class:`~nrftc.simulation.cycles.ControlLoop`) on a robot, with the
safety filter as its guard and a real-time monitor, then a safe stop.

:class:`LoopRunner` runs one :class:`~nrftc.control.controller.Controller` on a
:class:`~nrftc.simulation.port.RobotInterface` for N cycles::

    state = robot.connect()
    safety.reset(G(q0))                           the filter's initial state: the model's gravity torque at the
                                                  first measured q (finite, inside its limits), else zero
    every cycle:  state = robot.read()            (or the host's Pacer.wait() first, when the robot does not
                                                  own the clock)
                  freshness, seq, status          the monitor: the watchdog, jumps (lost samples), repeats
                                                  and restarts of seq, the robot's status
                  safety.check_state(q, v, tau_measured, f)   finite, position, speed, torque, force guards
                  tau = controller.compute(...)   the law (timed)
                  safety.torque(tau, out)         NaN guard, low-pass, rate limit, the clamp last
                  robot.write(out)
                  the log row                     the Recorder's (the same rows as a simulation's)
    then:         the safe stop: the target hold - D v, the damping ramped to zero over stop_time (hold alone
                  when v is not finite or the robot went silent; hold: G(q) at the newest good q, else zero)
                  through the same rate limit and clamp until the command is the hold, robot.stop()

Whatever ends the loop (the last cycle, a guard, a silent robot, an exception of the law, N consecutive
missed deadlines, SIGINT or SIGTERM) goes through the safe stop; nothing escapes the loop with the motors
commanded. A signal is kept in :attr:`LoopResult.interrupt` for the caller to raise once the log is written.
The garbage collector is off inside the loop (objects alive before it are frozen); the loop's own work
allocates nothing that outlives a cycle (tests/test_hw_loop.py counts it with ``tracemalloc``).
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..simulation.cycles import ControlLoop
from ..simulation.port import STATUS_OK, RobotInterface, RobotSilent, State
from ..simulation.recorder import Recorder
from .safety import SafetyFilter
from .timing import CycleStats, Pacer

_now = time.monotonic_ns


@dataclass(frozen=True)
class LoopSettings:
    """The loop's settings.

    Attributes:
        abort_after: consecutive missed deadlines that abort the run, samples lost in a gap of the robot's ``seq``
            included: a jump of that many at once stops at the jump (libfranka aborts after 20 lost packets,
            ``communication_constraints_violation``).
        spin: the host pacer's spin window [s] (robots that do not own the clock).
        watchdog: the longest time [s] the robot's state may stay the same (its ``seq`` unchanged) before a safe stop
            (a robot that owns the clock raises :class:`~nrftc.simulation.port.RobotSilent` from ``read`` itself),
            and the oldest a state may be when the loop gets it (``now - received_ns``).
        max_seq_faults: states tolerated per run whose ``seq`` is not above the newest seen, a repeat (the same
            ``seq`` again from a robot that owns the clock: a duplicate) or a restart (``seq`` going back: a stream
            that restarted, or a reordered datagram); one more safe-stops. Default 0: the first one stops, as
            libfranka never controls on a state that is not newer than the last it took. Each tolerated one runs
            a cycle on that older sample.
    """

    abort_after: int = 20
    spin: float = 200e-6
    watchdog: float = 0.01
    max_seq_faults: int = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.abort_after, int) and self.abort_after >= 1):
            raise ValueError(f"--abort-after {self.abort_after!r}: expected an integer >= 1")
        if not (self.watchdog > 0):
            raise ValueError(f"watchdog = {self.watchdog!r}: expected a number of seconds > 0")
        if not (isinstance(self.max_seq_faults, int) and self.max_seq_faults >= 0):
            raise ValueError(f"max_seq_faults = {self.max_seq_faults!r}: expected an integer >= 0")


@dataclass
class LoopResult:
    """What one run of the loop did.

    Attributes:
        rows: the log rows written (cycles that reached ``write``).
        status: ``ok`` (every cycle ran) or ``stopped`` (a safe stop ended it early).
        reason: why it stopped ("" when ok); interrupt: the SIGINT/SIGTERM exception that stopped it, or None.
        stats: :meth:`~nrftc.hw.timing.CycleStats.summary` plus the robot's counts.
        ref_index: (rows,) the reference row (the robot's seq) each log row used.
    """

    rows: int
    status: str
    reason: str
    stats: dict[str, Any]
    ref_index: np.ndarray
    interrupt: BaseException | None = None
    extra: dict[str, Any] = field(default_factory=dict)


class LoopRunner:
    """Runs a controller on a robot (see the module docstring).

    Args:
        robot: a :class:`~nrftc.simulation.port.RobotInterface`.
        controller: the law: ``compute(t, q, v, xd, xd_dot, xd_ddot, f_ext=...) -> tau (nv,)`` with ``last``
            (e, edot, s, Fx, sigma_min, regularized) and ``placement``, as
            :class:`~nrftc.control.controller.Controller`.
        safety: the :class:`~nrftc.hw.safety.SafetyFilter`.
        reference: a :class:`~nrftc.simulation.loop.ReferenceTable` with a row per robot tick (row k: t = k period).
        buffers: the log's :func:`~nrftc.simulation.log.log_buffers` (N rows: the most cycles run).
        settings: :class:`LoopSettings`.

    The safety filter starts from a torque computed here, never one the robot reports: the gravity torque of the
    controller's model (``controller.robot.gravity_torque(q)``, :meth:`nrftc.model.robot.Robot.gravity_torque`) at
    the first measured q when that q is finite, of size nq and inside the position limits, else (or for a law
    without a robot model) zero; the first cycle's state check then stops a run whose first state is bad.
    """

    def __init__(
        self,
        robot: RobotInterface,
        controller: Any,
        safety: SafetyFilter,
        reference: Any,
        buffers: dict[str, np.ndarray] | Recorder,
        settings: LoopSettings | None = None,
    ):
        self.robot, self.controller, self.safety = robot, controller, safety
        self.ref = reference
        if isinstance(buffers, Recorder):
            self.rec = buffers
        else:  # bare log buffers: a recorder on them (rotational when the reference has rotations)
            task = SimpleNamespace(m=buffers["e"].shape[1], rotational=reference.R is not None)
            self.rec = Recorder(len(buffers["t"]), task, robot.nq, robot.nv, buffers=buffers)
        self.buf = self.rec.buf
        self.settings = settings or LoopSettings()
        self.n = len(self.buf["t"])
        self.stats = CycleStats(self.n, robot.period)
        self._tau = np.zeros(robot.nv)
        self._loop = ControlLoop(robot, controller, reference, self.rec, guard=safety)
        self._monitor: _RealTime | None = None

    @property
    def ref_index(self) -> np.ndarray:
        """(N,) the reference row (the robot's seq) each log row used."""
        return self.rec.ref_index

    def run(self, on_connect: Any = None) -> LoopResult:
        """Connect, run up to N cycles, safe-stop; never raises once connected (see :attr:`LoopResult.interrupt`).

        Args:
            on_connect: called with the first state once connected, before the first cycle (e.g. a progress line).

        Raises:
            RobotSilent, ProtocolError: from :meth:`~nrftc.simulation.port.RobotInterface.connect` (nothing commanded).
        """
        robot = self.robot
        reason, rows = "", 0
        interrupt: BaseException | None = None
        was = gc.isenabled()
        gc.collect()  # before the robot streams: a collection takes milliseconds
        gc.freeze()
        gc.disable()
        try:
            state = robot.connect()
        except BaseException:
            if was:
                gc.enable()
            gc.unfreeze()
            raise
        self._loop.state = state  # the safe stop starts from it if on_connect raises
        gone = False
        try:
            self.safety.reset(self.initial_torque(state))
            if on_connect is not None:
                on_connect(state)
            rows, reason = self._cycles(state)
        except RobotSilent as err:
            rows, reason, gone = self._loop.rows, f"robot silent: {err}", True
        except (KeyboardInterrupt, SystemExit) as err:
            rows, reason, interrupt = self._loop.rows, "stopped by SIGINT", err
        except Exception as err:  # the law (or a user's adapter) raised: stop safely, report it
            rows, reason = self._loop.rows, f"{type(err).__name__}: {err}"
        except BaseException as err:  # Terminated (SIGTERM, SIGHUP): stop safely, then let the caller raise it
            rows, reason, interrupt = self._loop.rows, str(err) or type(err).__name__, err
        finally:
            self._safe_stop(gone)
            if was:
                gc.enable()
            gc.unfreeze()
        stats = self.stats.summary()
        if self._monitor is not None:
            stats.update(self._monitor.counts())
        counted = getattr(robot, "stats", None)  # an adapter written before the port had stats() counts nothing
        if counted is not None:
            stats.update(counted())
        status = "ok" if not reason else "stopped"
        return LoopResult(rows, status, reason, stats, self.ref_index[:rows].copy(), interrupt)

    def _cycles(self, state: State) -> tuple[int, str]:
        """The hot loop: the one control loop with the safety filter and the real-time monitor."""
        loop = self._loop
        loop.monitor = self._monitor = _RealTime(self.robot, self.stats, self.settings, len(self.ref.xd), state)
        return loop.run(state, self.n)

    def initial_torque(self, state: State | None) -> np.ndarray:
        """The torque (nv,) [N m] that holds the arm at ``state``, computed, never reported: the controller model's
        gravity torque at its q when q is finite and inside the position limits, else (or with no state) zero.
        The safety filter's initial state (the first state) and the safe stop's hold (the newest)."""
        zero = np.zeros(self.robot.nv)
        gravity = getattr(getattr(self.controller, "robot", None), "gravity_torque", None)
        if gravity is None or state is None:
            return zero
        safety, q = self.safety, np.asarray(state.q, dtype=float)
        if q.shape != (safety.nq,) or not np.isfinite(q).all():
            return zero
        if (q < safety.q_lower).any() or (q > safety.q_upper).any():
            return zero
        try:
            g = np.asarray(gravity(q), dtype=float)
        except Exception:  # a model that cannot evaluate this q: start from zero, the state check decides
            return zero
        return g if g.shape == zero.shape and np.isfinite(g).all() else zero

    def _safe_stop(self, gone: bool = False) -> None:
        """The safe stop, then ``robot.stop()``; never raises.

        Each step's command is :meth:`~nrftc.hw.safety.SafetyFilter.stop_torque`: the target ``hold - D v`` from
        the newest state, its damping ramped to zero over ``stop_time`` (no damping when v is not finite or the
        state is ``gone``: the robot went silent, no more reads, the host paces), through the rate limit and the
        clamp from the last command that left, until the command is the hold (at most ``max |tau - hold| / rate``
        after the ramp). ``hold`` is :meth:`initial_torque` of the newest state when the stop begins: the model's
        gravity torque at its q (zero if that q is not finite or outside the limits), so the arm is held, not
        dropped, until ``robot.stop()`` hands it to the robot's own brakes or controller.
        """
        robot, safety = self.robot, self.safety
        steps = max(1, round(safety.limits.stop_time / robot.period))
        tau = self._tau
        try:
            state = self._loop.state
            hold = self.initial_torque(state)
            most = safety.stop_length(steps, hold)  # the loop ends on the filter's "done"; this bounds it
            v = None if gone or state is None else state.v
            for i in range(most):
                done = safety.stop_torque(v, i, steps, tau, hold)
                robot.write(tau)
                if done:
                    break
                if gone or not robot.owns_clock:
                    time.sleep(robot.period)
                if not gone:
                    try:
                        v = robot.read().v
                    except Exception:  # silent, or a broken sample: the state is gone, ramp down to the hold
                        gone, v = True, None
        except BaseException:  # a failed write, a second signal: go straight to stop()
            pass
        finally:
            try:
                robot.stop()
            except BaseException:  # stop() must not raise; if it does, nothing more can be done
                pass


class _RealTime:
    """The loop's real-time monitor (:class:`~nrftc.simulation.cycles.Monitor`): the host's pacer for a robot that
    does not own the clock; the robot's ``seq`` (jumps: lost samples, counted and aborting after ``abort_after`` in
    a row; repeats and restarts: counted, ``max_seq_faults`` tolerated); the watchdog on an unchanged or old state;
    the robot's status; the end of the reference; and the cycle statistics with the abort after ``abort_after``
    consecutive missed deadlines.

    Attributes:
        jumps, repeats, restarts: the states whose ``seq`` skipped ahead, repeated (from a robot that owns the clock)
            or went back.
    """

    def __init__(self, robot: RobotInterface, stats: CycleStats, settings: LoopSettings, n_ref: int, first: State):
        self.stats, self.n_ref, self.abort_after = stats, n_ref, settings.abort_after
        self.period_ns = round(robot.period * 1e9)
        self.pacer = None if robot.owns_clock else Pacer(robot.period, settings.spin)
        if self.pacer is not None:
            self.pacer.start()
        self.owns_clock, self.max_faults = robot.owns_clock, settings.max_seq_faults
        self.last_seq = first.seq - 1
        self.watchdog_ns, self.fresh_ns = round(settings.watchdog * 1e9), _now()
        self.start = self.lost = 0
        self.jumps = self.repeats = self.restarts = 0
        self.t = 0.0

    def counts(self) -> dict[str, int]:
        """The sequence counts for the ``loop`` section: ``seq_jumps``, ``seq_repeats``, ``seq_restarts``."""
        return {"seq_jumps": self.jumps, "seq_repeats": self.repeats, "seq_restarts": self.restarts}

    def wait(self) -> None:
        """The host paces a robot that does not own the clock."""
        if self.pacer is not None:
            self.pacer.wait()

    def begin(self, k: int, state: State) -> str | None:
        """None to run cycle k on ``state``, or why to stop ("" when the reference is over)."""
        now = _now()
        self.start = state.received_ns or now
        seq, last = state.seq, self.last_seq
        self.lost = 0
        if seq > last:
            lost = seq - last - 1
            if lost:
                self.jumps += 1
                if self.stats.run + lost >= self.abort_after:  # stop at the gap (it may pass the reference's end)
                    run = self.stats.lose(lost)
                    return (
                        f"{run} consecutive missed deadlines (the abort after {self.abort_after}): the robot's seq "
                        f"jumped from {last} to {seq} ({lost} samples lost) at t = {state.t:.3f} s"
                    )
                self.lost = lost
            self.last_seq, self.fresh_ns = seq, now
        else:
            if seq < last or self.owns_clock:  # a host-paced robot's read may return the same sample: not a fault
                what = "went back" if seq < last else "repeated"
                if seq < last:
                    self.restarts += 1
                else:
                    self.repeats += 1
                if self.repeats + self.restarts > self.max_faults:
                    return (
                        f"the robot's seq {what} ({seq} after {last}) at t = {state.t:.3f} s: "
                        f"{self.repeats + self.restarts} states not newer than the last (tolerated: {self.max_faults})"
                    )
            if (age := now - self.fresh_ns) > self.watchdog_ns:  # the watchdog: no newer sample for too long
                return f"the robot's state has not changed for {age / 1e6:.1f} ms at t = {state.t:.3f} s"
        if k and state.received_ns and now - state.received_ns > self.watchdog_ns:
            return f"the robot's state is {(now - state.received_ns) / 1e6:.1f} ms old at t = {state.t:.3f} s"
        if seq >= self.n_ref:
            return ""  # the reference (the run's duration) is over
        if state.status != STATUS_OK:
            return f"the robot reports status {state.status} (its watchdog or a stop) at t = {state.t:.3f} s"
        self.t = state.t
        return None

    def end(self, k: int, compute_ns: int) -> str | None:
        """Record cycle k's timing; why to stop after it (too many consecutive missed deadlines), or None."""
        start = self.start
        run = self.stats.record(start, compute_ns, _now(), start + self.period_ns, self.lost)
        if run >= self.abort_after:
            return f"{run} consecutive missed deadlines (the abort after {self.abort_after}) at t = {self.t:.3f} s"
        return None


__all__ = ["LoopResult", "LoopRunner", "LoopSettings"]

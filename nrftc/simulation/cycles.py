r"""The one control loop, on any robot port: :class:`ControlLoop`.

Every run of a controller goes through it, simulated or on a robot::

    state = robot.connect()
    every cycle k:  (monitor.wait(); state = robot.read())     after the first: the next state
                    monitor.begin(k, state)                     freshness, lost samples, the robot's status
                    guard.check_state(q, v, tau_measured, f)    the measured state: finite, inside its guards
                    tau = controller.compute(t, q, v, xd, ...)  the law, on what the robot reports
                    out = guard.torque(tau)                     NaN guard, low-pass, rate limit, the clamp last
                    robot.write(out)
                    the log row (Recorder)                      the controller's terms, the state, the torques
                    monitor.end(k, compute time)                timing, missed deadlines

:func:`nrftc.simulation.simulate` runs it on a :class:`~nrftc.simulation.simulated.SimulatedRobot` with no guard
and no monitor (unpaced, simulated time); ``nrftc hw run`` (:class:`nrftc.hw.loop.LoopRunner`) on any robot with
the :class:`~nrftc.hw.safety.SafetyFilter` as the guard and the real-time monitor (the pacer, the watchdog, the
cycle statistics). The loop calls only the port's methods (:class:`~nrftc.simulation.port.RobotInterface`).
"""

from __future__ import annotations

import time
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from .port import RobotInterface, State

__all__ = ["ControlLoop", "Guard", "Monitor"]

_now = time.monotonic_ns


class Guard(Protocol):
    """What stands between the law and ``write`` (:class:`nrftc.hw.safety.SafetyFilter` is one).

    Attributes:
        saturated: whether the last :meth:`torque` changed the command (logged per row).
    """

    saturated: bool

    def check_state(
        self, q: np.ndarray, v: np.ndarray, tau_measured: np.ndarray | None = None, f: np.ndarray | None = None
    ) -> str | None:
        """None if the measured state (q (nq,), v (nv,), tau_measured (nv,) [N m], the sensed force f (m,) or empty)
        may be controlled, else the reason (one line)."""
        ...

    def torque(self, tau: np.ndarray, out: np.ndarray) -> str | None:
        """Shape the law's torque tau (nv,) [N m] into ``out`` (nv,); None, or the reason to stop."""
        ...


class Monitor(Protocol):
    """The real-time side of a loop on a robot: pacing, freshness and timing (``nrftc.hw.loop``'s)."""

    def wait(self) -> None:
        """Before each read after the first: wait for the next period (a host-paced robot), or return."""
        ...

    def begin(self, k: int, state: State) -> str | None:
        """Cycle k's state arrived: None to go on, or why to stop ("" when the run is over normally)."""
        ...

    def end(self, k: int, compute_ns: int) -> str | None:
        """Cycle k wrote its command (its law took ``compute_ns`` [ns]): None, or why to stop after it."""
        ...


class ControlLoop:
    """One controller on one robot port, row by row into a recorder (see the module docstring).

    Args:
        robot: the :class:`~nrftc.simulation.port.RobotInterface`.
        controller: ``compute(t, q, v, xd, xd_dot, xd_ddot, f_ext=...) -> tau (nv,)`` with ``last`` and
            ``placement``, as :class:`~nrftc.control.controller.Controller`.
        table: the run's :class:`~nrftc.simulation.loop.ReferenceTable` (row i: the reference at i control periods;
            a state's ``seq`` picks the row).
        rec: the :class:`~nrftc.simulation.recorder.Recorder` (its rows are the cycles).
        poses: the desired poses of a rotational task as objects (``pin.SE3``, one per row), or None: from the table.
        guard: a :class:`Guard` or None; monitor: a :class:`Monitor` or None.

    Attributes:
        rows: the rows written so far (also when the law or the robot raised).
        state: the newest state read (the safe stop starts from it), or None before :meth:`run`.
    """

    def __init__(self, robot: RobotInterface, controller: Any, table: Any, rec: Any, poses: list[Any] | None = None,
                 guard: Guard | None = None, monitor: Monitor | None = None):  # fmt: skip
        self.robot, self.controller, self.table, self.rec = robot, controller, table, rec
        self.poses, self.guard, self.monitor = poses, guard, monitor
        self.rows = 0
        self.state: State | None = None
        self._out = np.zeros(robot.nv)

    def run(self, state: State, n: int) -> tuple[int, str]:
        """Up to n cycles from the connected robot's first ``state``; returns (rows written, why it stopped or "").

        Raises:
            whatever the law or the robot raise (a singular law, a diverged plant, a silent robot): :attr:`rows`
            then counts the rows written.
        """
        robot, ctrl, rec, guard, monitor = self.robot, self.controller, self.rec, self.guard, self.monitor
        table, poses = self.table, self.poses
        XD, XDD, XDDD, R_d, P_d = table.xd, table.xd_dot, table.xd_ddot, table.R, table.p
        compute, write, read, record, robot_row = ctrl.compute, robot.write, robot.read, rec.control, rec.robot_row
        no_force = np.zeros(len(XD[0]))  # f_ext when the robot senses no force: zero on the m task axes
        out = self._out
        SE3 = pin.SE3
        c0 = c1 = 0
        self.state = state
        for k in range(n):
            if k:
                if monitor is not None:
                    monitor.wait()
                state = self.state = read()
            if monitor is not None and (why := monitor.begin(k, state)) is not None:
                return k, why
            q, v, seq, f = state.q, state.v, state.seq, state.f_ext
            if guard is not None and (why := guard.check_state(q, v, state.tau_measured, f)) is not None:
                return k, f"{why} at t = {state.t:.3f} s"
            if poses is not None:
                xd = poses[seq]
            elif R_d is not None and P_d is not None:
                xd = SE3(R_d[seq], P_d[seq])
            else:
                xd = XD[seq]
            xd_dot = XDD[seq]
            fc = f if len(f) else None
            if monitor is not None:
                c0 = _now()
            tau = compute(state.t, q, v, xd, xd_dot, XDDD[seq], f_ext=fc if fc is not None else no_force)
            if monitor is not None:
                c1 = _now()
            cmd = tau
            if guard is not None:
                if (why := guard.torque(tau, out)) is not None:
                    return k, f"{why} at t = {state.t:.3f} s"
                cmd = out
            write(cmd)
            truth = state.truth
            if truth is None:  # a real robot: the log holds what it reports
                robot_row(k, state, tau, cmd, guard.saturated if guard is not None else False)
                record(k, ctrl, q, v, xd, xd_dot, fc)
            else:  # a simulated one wrote its side of the row; the controller's terms against the truth
                record(k, ctrl, truth[0], truth[1], xd, xd_dot, truth[2])
            self.rows = k + 1
            if monitor is not None and (why := monitor.end(k, c1 - c0)) is not None:
                return k + 1, why
        return n, ""

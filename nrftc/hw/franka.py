r"""The ``franka`` robot: a Franka Research 3 or Panda under joint-torque control through pylibfranka.

:class:`FrankaRobot` is the robot port (:class:`~nrftc.simulation.port.RobotInterface`) on pylibfranka (PyPI
``pylibfranka``, ``pip install "nrftc[franka]"``; imported when the robot connects, never by ``import nrftc``), the
external-loop API of libfranka (``include/franka/active_control.h``, ``pylibfranka/examples``):

=============  ===================================================================================================
port           pylibfranka
=============  ===================================================================================================
``connect()``  ``robot = Robot(host)`` (libfranka's default ``RealtimeConfig.kEnforce``), ``model =
               robot.load_model()``, ``ctrl = robot.start_torque_control()``, the first ``ctrl.readOnce()``
``read()``     ``state, _ = ctrl.readOnce()`` (blocks until the arm's next 1 kHz packet): ``q`` [rad], ``dq``
               [rad/s], ``tau_J`` [N m]; ``seq`` from ``state.time`` (the arm's clock, ms);
               ``model.gravity(state)`` [N m] for the next write
``write(tau)`` ``ctrl.writeOnce(Torques(tau - gravity))`` in Franka's joint order
``stop()``     a last ``Torques(zeros)`` with ``motion_finished = True`` (the arm's own controller takes over),
               then ``robot.stop()``; never raises
=============  ===================================================================================================

Gravity: libfranka's torque commands are "joint-level torque commands without gravity and friction"
(``include/franka/control_types.h``): the arm applies ``tau_c = tau_d + tau_f + tau_g`` ("External Controller",
``docs/overview.rst``), its own model's gravity ``tau_g`` (with the load set in Desk or ``set_load``) and motor
friction ``tau_f`` added. nrftc's law computes the full joint torque, its gravity term included, so the adapter
sends ``tau - model.gravity(state)``, the robot's own gravity at the state the command answers: the two cancel and
the joints get the law's torque (plus the arm's friction compensation), as in simulation.

Measured torque: ``tau_measured`` is ``tau_J``, the link-side joint torque sensors [N m] (``robot_state.h``): the
full torque, gravity included, the same convention as the law's.

Filters: with ``start_torque_control()`` libfranka applies neither its rate limiter nor its low-pass (those are
``Robot::control(callback, limit_rate, cutoff_frequency)``'s arguments; ``writeOnce`` only checks the command is
finite: ``src/robot_impl.cpp``), and pylibfranka's ``start_torque_control()`` takes no such arguments. The loop's
safety filter is the only one: its 1000 N m/s rate limit is libfranka's ``kMaxTorqueRate``; its low-pass is off
unless ``--lowpass-hz`` (libfranka's docs advise both off for the first tests of a controller). The collision
thresholds are left as configured on the robot (no ``set_collision_behavior``).

Stops: libfranka raises ``ControlException`` from ``readOnce`` or ``writeOnce`` when the arm stops (a reflex, a
joint limit, ``communication_constraints_violation`` after 20 lost packets), and a state's ``current_errors`` or
``robot_mode`` (Reflex, UserStopped) tell the same: the state's status becomes STATUS_STOPPED and a one-line
:class:`FrankaError` names the reason. ``control_command_success_rate`` (the share of the last 100 commands the arm
received) is counted in :meth:`FrankaRobot.stats`.

Written against pylibfranka 0.21.3's Python signatures and libfranka's sources; tested only against a recording
fake of its Python API (tests/test_adapter_franka.py), never on an arm.
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..core.exceptions import ConfigError
from ..simulation.port import STATUS_OK, STATUS_STOPPED, State
from .vendor import checked_command, joint_array, one_line

#: the arm's joints (Franka's order) by the names franka_description gives them, for each arm id
FRANKA_ARMS = ("panda", "fer", "fr3", "fp3")
#: the FCI's period [s] (1 kHz): one command per packet
FRANKA_PERIOD = 0.001
#: how to get pylibfranka
INSTALL = 'pip install "nrftc[franka]" (pylibfranka >= 0.21.3, matching the robot system version)'
#: robot modes in which the arm is not under our torque control
_STOPPED_MODES = ("Reflex", "UserStopped", "AutomaticErrorRecovery")
_NV = 7
_JOINTS = tuple(f"joint {i}" for i in range(1, _NV + 1))  # Franka's, in its order (for messages)


class FrankaError(RuntimeError):
    """The Franka adapter's one-line report: the arm or libfranka refused, stopped or sent something unusable."""


def import_pylibfranka() -> Any:
    """The ``pylibfranka`` module.

    Raises:
        ConfigError: pylibfranka is not installed (one line naming the extra), or has no ``start_torque_control``.
    """
    try:
        franka = importlib.import_module("pylibfranka")
    except ImportError as err:
        raise ConfigError(
            "--backend", "franka", f"needs the pylibfranka package ({one_line(err)}): {INSTALL}"
        ) from None
    if not hasattr(franka.Robot, "start_torque_control"):
        raise ConfigError("--backend", "franka", f"the installed pylibfranka has no start_torque_control: {INSTALL}")
    return franka


def _connect_hint(err: BaseException) -> str:
    """What to check for a failed connection, by libfranka's exception type."""
    kind = type(err).__name__
    if kind == "RealtimeException":
        return (
            "libfranka enforces real-time scheduling: run on a PREEMPT_RT kernel with rtprio rights (docs/hardware.md)"
        )
    if kind == "IncompatibleVersionException":
        return "install the pylibfranka version of the robot system's (libfranka's compatibility matrix)"
    return "is Control on, FCI activated in Desk, the brakes open, and the address Control's (not the arm's)?"


class FrankaRobot:
    """A Franka arm on pylibfranka's external torque loop, behind the robot port (see the module docstring).

    Args:
        host: Control's IP address or host name.
        order: (7,) the model's velocity index of each Franka joint (joint 1 first).
        effort: (7,) the effort limits [N m] in the model's order: a command above them is refused (the loop's
            safety filter clamps before; this is the last check before the arm).
        names: the model's joint names (7,), for messages.
        module: the ``pylibfranka`` module (default: imported at :meth:`connect`).

    Attributes:
        period: 0.001 [s]; owns_clock: True (``readOnce`` blocks until the arm's next packet); nq, nv: 7.
    """

    owns_clock = True
    period = FRANKA_PERIOD

    def __init__(self, host: str, order: Sequence[int], effort: np.ndarray, names: Sequence[str], module: Any = None):
        self.host = host
        self.order = np.array(order, dtype=int)
        self.nq = self.nv = _NV
        self.effort = np.array(effort, dtype=float)
        self.names = list(names)
        self._franka = module
        self._robot: Any = None
        self._ctrl: Any = None
        self._model: Any = None
        self._q, self._v, self._tau, self._g = (np.zeros(_NV) for _ in range(4))
        self._state = State(0.0, self._q, self._v, self._tau, STATUS_OK, 0, np.zeros(0), 0)
        self._t0 = 0.0
        self._read_last = False  # the last call on the control was a readOnce (a writeOnce is due)
        self._reads = self._low_rate = 0
        self._min_rate = 1.0

    # ------------------------------------------------------------------ the port

    def connect(self) -> State:
        """Connect, load the robot's model, start torque control; the first state.

        Raises:
            FrankaError: libfranka could not connect or start torque control (one line with its reason and what to
                check; whatever was started is stopped).
        """
        franka = self._franka = self._franka or import_pylibfranka()
        host = self.host
        try:
            self._robot = franka.Robot(host)
        except (RuntimeError, getattr(franka, "FrankaException", RuntimeError)) as err:
            raise FrankaError(f"--robot-ip {host}: libfranka could not connect: {one_line(err)}; "
                              f"{_connect_hint(err)}") from None  # fmt: skip
        try:
            self._model = self._robot.load_model()
            self._ctrl = self._robot.start_torque_control()
            state, _ = self._ctrl.readOnce()
            self._read_last = True
            self._t0 = float(state.time.to_sec())
            self._fill(state)
        except BaseException as err:
            self.stop()
            if isinstance(err, FrankaError) or not isinstance(err, Exception):
                raise
            raise FrankaError(f"--robot-ip {host}: libfranka could not start torque control: {one_line(err)}; "
                              f"{_connect_hint(err)}") from None  # fmt: skip
        return self._state

    def read(self) -> State:
        """The arm's next state (``readOnce`` blocks until its next packet).

        Raises:
            FrankaError: the arm stopped (a reflex, lost packets, an error: its status is STATUS_STOPPED), or a value
                is missing or not finite.
        """
        try:
            state, _ = self._ctrl.readOnce()
        except Exception as err:
            self._state.status = STATUS_STOPPED
            raise FrankaError(
                f"the Franka stopped: libfranka: {one_line(err)} (after t = {self._state.t:.3f} s)"
            ) from None
        self._read_last = True
        self._fill(state)
        return self._state

    def write(self, tau: np.ndarray) -> None:
        """Command tau (7,) [N m] (model order, the full torque): ``writeOnce(Torques(tau - gravity))``.

        Raises:
            FrankaError: tau is not finite or above the effort limits (nothing sent), or libfranka refused it.
        """
        tau = checked_command(tau, self.effort, self.names, FrankaError, "arm")
        command = self._franka.Torques((tau - self._g)[self.order].tolist())
        self._read_last = False
        try:
            self._ctrl.writeOnce(command)
        except Exception as err:
            self._state.status = STATUS_STOPPED
            raise FrankaError(
                f"the Franka refused a command: libfranka: {one_line(err)} (t = {self._state.t:.3f} s)"
            ) from None

    def stop(self) -> None:
        """Finish torque control (a zero command with ``motion_finished``), then ``robot.stop()``; never raises."""
        ctrl, robot, franka = self._ctrl, self._robot, self._franka
        self._ctrl = self._robot = None
        if ctrl is not None and franka is not None:
            try:
                if not self._read_last:
                    ctrl.readOnce()
                last = franka.Torques([0.0] * _NV)
                last.motion_finished = True
                ctrl.writeOnce(last)
            except BaseException:  # the arm stopped already (a reflex): robot.stop() is what is left
                pass
        if robot is not None:
            try:
                robot.stop()
            except BaseException:  # stop() must not raise
                pass

    def stats(self) -> dict[str, int]:
        """``franka_reads``, ``franka_low_success_reads`` (states whose ``control_command_success_rate`` was under 1)
        and ``franka_min_success_rate_pct`` (its lowest value [%])."""
        return {"franka_reads": self._reads, "franka_low_success_reads": self._low_rate,
                "franka_min_success_rate_pct": math.floor(100 * self._min_rate)}  # fmt: skip

    # ------------------------------------------------------------------ helpers

    def _fill(self, state: Any) -> None:
        """The port's state from a libfranka RobotState: validated, mapped to the model's order; the gravity."""
        errors = state.current_errors
        mode = getattr(state.robot_mode, "name", str(state.robot_mode))
        if errors or mode in _STOPPED_MODES:
            self._state.status = STATUS_STOPPED
            what = f"errors {one_line(errors)}" if errors else f"robot mode {mode}"
            raise FrankaError(f"the Franka stopped: it reports {what} (after t = {self._state.t:.3f} s)")
        got = [("q", state.q), ("dq", state.dq), ("tau_J", state.tau_J), ("Model.gravity", self._model.gravity(state))]
        checked = [
            joint_array(values, f"libfranka's {name}", _JOINTS, FrankaError) for name, values in got
        ]  # all valid before the state changes
        for out, values in zip((self._q, self._v, self._tau, self._g), checked):
            out[self.order] = values
        rate = float(state.control_command_success_rate)
        self._reads += 1
        if rate < 1.0:
            self._low_rate += 1
            self._min_rate = min(self._min_rate, rate)
        st = self._state
        st.t = float(state.time.to_sec()) - self._t0
        st.seq = round(st.t / FRANKA_PERIOD)
        st.received_ns = time.monotonic_ns()


__all__ = ["FRANKA_ARMS", "FRANKA_PERIOD", "INSTALL", "FrankaError", "FrankaRobot", "import_pylibfranka"]

r"""The ``ur`` robot: a Universal Robots e-Series arm under direct joint-torque control through ur_rtde.

:class:`URRobot` is the robot port (:class:`~nrftc.simulation.port.RobotInterface`) on ur_rtde's Python modules
(PyPI ``ur-rtde``, ``pip install "nrftc[ur]"``; imported when the robot connects, never by ``import nrftc``):

=============  ===================================================================================================
port           ur_rtde
=============  ===================================================================================================
``connect()``  ``dashboard_client.DashboardClient(host).connect(2000)``: ``polyscopeVersion()`` (PolyScope >= 5.26.0
               on e-Series, else refused: nothing is commanded, no other control mode is used instead) and
               ``isInRemoteControl()``; ``rtde_receive.RTDEReceiveInterface(host, 1 / period)`` (the arm must be
               running: robot mode 7, no protective or emergency stop); ``rtde_control.RTDEControlInterface(host,
               1 / period)`` (uploads ur_rtde's control script; the arm is not commanded before the first
               ``write``); ``setWatchdog(1 / timeout)``, ``kickWatchdog()``
``read()``     ``getTimestamp()`` (the controller's clock [s]: ``seq = round((ts - ts0) / period)``),
               ``getActualQ()`` [rad], ``getActualQd()`` [rad/s], ``getTargetMoment()`` [N m]; the safety status
               bits and the program's runtime state (a stop raises :class:`URError` with the reason)
``write(tau)`` ``directTorque(tau - G(q))`` in UR's joint order, then ``kickWatchdog()``
``stop()``     ``servoStop()``, ``stopScript()``, ``disconnect()`` (control), ``disconnect()`` (receive); never raises
=============  ===================================================================================================

Units: ur_rtde speaks SI, as nrftc does (rad, rad/s, N m, s): nothing is scaled, only reordered (UR's order is
base, shoulder, elbow, wrist 1-3; ``order[i]`` is the model's velocity index of UR joint i, mapped by name by
:class:`~nrftc.hw.robots.URPlugin`).

Gravity: UR's direct torque is "given after gravity compensation" (Universal_Robots_Client_Library,
``doc/architecture/reverse_interface.rst``, "Direct torque control mode": zero torque holds the arm when the
payload is set), while nrftc's law computes the full joint torque, its gravity term included. ur_rtde has no
gravity-torque getter, so the adapter subtracts the law's own model gravity ``G(q)`` at the measured q: the joints
then get ``tau - G_model(q) + G_UR(q)``, the law's torque with UR's gravity model (and its payload) in place of
the URDF's.

Measured torque: UR arms have no joint torque sensors. ``tau_measured`` is ``getTargetMoment()``, the RTDE field
``target_moment`` ("target joint moments (torques)" [N m]): what the controller commands the joints, its own
gravity compensation included (not verified on an arm). ``actual_current`` [A] would need torque constants UR does
not publish, and ``actual_current_as_torque`` (PolyScope >= 5.23) has no getter in ur_rtde 1.6.5's Python bindings.

Pacing: the host paces the loop (:attr:`URRobot.owns_clock` is False): the loop's :class:`~nrftc.hw.timing.Pacer`,
not ur_rtde's ``initPeriod``/``waitPeriod``. Both sleep then spin on a monotonic clock, but ``waitPeriod(t0)`` waits
for ``t0 + 1 / frequency`` from each cycle's own start (an overrun shifts every later cycle, uncounted), while the
Pacer keeps absolute deadlines, skips and counts the ones an overrun passed, and is what the loop's missed
deadlines are measured against; calling both would pace twice. The host clock drifts against the controller's
500 Hz: when :meth:`URRobot.read` finds the sample it already returned, it polls for up to one period for the next
one, so a drifting phase gives a wait, not a repeated sample (a controller that stops sending is the loop's
watchdog's).

Written against ur_rtde 1.6.5 (its Python signatures and the control script embedded in its library) and UR's
client library documentation; tested only against a recording fake of its Python API (tests/test_adapter_ur.py),
never on an arm or URSim.
"""

from __future__ import annotations

import importlib
import re
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..core.exceptions import ConfigError
from ..simulation.port import STATUS_OK, STATUS_STOPPED, State
from .vendor import checked_command, joint_array, one_line

#: the joint names of ur_description (UR's order: base, shoulder, elbow, wrist 1, 2, 3)
UR_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
#: the oldest PolyScope whose controller ur_rtde 1.6 sends ``direct_torque`` to (its control script keeps the
#: line from 5.26 on; its README: "directTorque() ... (From PolyScope 5.26)"); UR's own client library: 5.23.0
MIN_POLYSCOPE = (5, 26, 0)
#: the e-Series controller's cycle [s] (RTDE at 500 Hz): the loop's period must be a multiple of it
CONTROLLER_PERIOD = 0.002
#: how to get ur_rtde
INSTALL = 'pip install "nrftc[ur]" (ur-rtde >= 1.6.5)'
#: ``getRobotMode()`` values (ur_rtde's docstring)
ROBOT_MODES = {-1: "NO_CONTROLLER", 0: "DISCONNECTED", 1: "CONFIRM_SAFETY", 2: "BOOTING", 3: "POWER_OFF",
               4: "POWER_ON", 5: "IDLE", 6: "BACKDRIVE", 7: "RUNNING", 8: "UPDATING_FIRMWARE"}  # fmt: skip
_RUNNING = 7
#: ``getSafetyStatusBits()`` bits that mean the arm is stopped (bit: what)
SAFETY_STOPS = {2: "a protective stop", 4: "a safeguard stop", 5: "a system emergency stop",
                6: "a robot emergency stop", 7: "an emergency stop", 8: "a safety violation", 9: "a safety fault",
                10: "a stop by the safety system"}  # fmt: skip
#: ``getRuntimeState()``: the control script is playing
_PLAYING = 2
_VERSION = re.compile(r"(\d+)\.(\d+)(?:\.(\d+))?")


class URError(RuntimeError):
    """The UR adapter's one-line report: the arm or its controller refused, stopped or sent something unusable."""


def import_ur_rtde() -> tuple[Any, Any, Any]:
    """ur_rtde's ``(rtde_receive, rtde_control, dashboard_client)`` modules.

    Raises:
        ConfigError: ur_rtde is not installed (one line naming the extra), or is too old for ``directTorque``.
    """
    try:
        mods = tuple(importlib.import_module(n) for n in ("rtde_receive", "rtde_control", "dashboard_client"))
    except ImportError as err:
        raise ConfigError("--backend", "ur", f"needs the ur-rtde package ({one_line(err)}): {INSTALL}") from None
    if not hasattr(mods[1].RTDEControlInterface, "directTorque"):
        raise ConfigError("--backend", "ur", f"the installed ur_rtde has no directTorque: {INSTALL}")
    return mods[0], mods[1], mods[2]


def polyscope_version(text: str) -> tuple[int, int, int]:
    """``(major, minor, patch)`` from the dashboard server's ``polyscopeVersion()`` text (e.g. ``"URSoftware
    5.26.0.1234 (Jul 01 2025)"``).

    Raises:
        URError: no version number in the text.
    """
    m = _VERSION.search(str(text))
    if m is None:
        raise URError(f"could not read a PolyScope version from the dashboard server's answer {text!r}")
    return int(m.group(1)), int(m.group(2)), int(m.group(3) or 0)


def _check_version(host: str, text: str) -> None:
    """Refuse a controller without direct torque control (one line: the version found, the one needed, what to do)."""
    v = polyscope_version(text)
    found = ".".join(map(str, v))
    need = ".".join(map(str, MIN_POLYSCOPE))
    if v[0] == 5 and v >= MIN_POLYSCOPE:
        return
    if v[0] < 5:
        why = f"a CB-Series controller (PolyScope {found}) has no direct torque control; it needs an e-Series arm"
    elif v[0] > 5:
        why = (f"PolyScope X {found} takes ur_rtde through the External Control URCapX, which this adapter does "
               f"not drive; it supports e-Series PolyScope >= {need}")  # fmt: skip
    else:
        why = f"the controller runs PolyScope {found}; direct torque control through ur_rtde needs >= {need}"
    raise URError(f"--robot-ip {host}: {why}: update the robot's software (nothing was commanded, no other control "
                  f"mode is used instead)")  # fmt: skip


class URRobot:
    """A UR e-Series arm on ur_rtde, behind the robot port (see the module docstring).

    Args:
        host: the controller's IPv4 address or host name.
        order: (6,) the model's velocity index of each UR joint (base first).
        period: the control period [s], a multiple of :data:`CONTROLLER_PERIOD`.
        effort: (6,) the effort limits [N m] in the model's order: a command above them is refused (the loop's
            safety filter clamps before; this is the last check before the controller).
        names: the model's joint names (6,), for messages.
        gravity: ``G(q)``: the model's gravity torque (6,) [N m] at q (6,) [rad], both in the model's order.
        timeout: the loop's silence that stops it [s]: the RTDE watchdog's minimum frequency is its inverse.
        modules: ``(rtde_receive, rtde_control, dashboard_client)`` (default: imported at :meth:`connect`).

    Attributes:
        owns_clock: False: the host paces the loop; nq, nv: 6.
    """

    owns_clock = False

    def __init__(self, host: str, order: Sequence[int], period: float, effort: np.ndarray, names: Sequence[str],
                 gravity: Callable[[np.ndarray], np.ndarray], timeout: float = 0.01,
                 modules: tuple[Any, Any, Any] | None = None):  # fmt: skip
        self.host, self.period, self.timeout = host, float(period), float(timeout)
        self.order = np.array(order, dtype=int)
        self.nq = self.nv = len(UR_JOINTS)
        self.effort = np.array(effort, dtype=float)
        self.names = list(names)
        self._gravity = gravity
        self._modules = modules
        self._r: Any = None
        self._c: Any = None
        self._q, self._v, self._tau, self._g = (np.zeros(self.nv) for _ in range(4))
        self._state = State(0.0, self._q, self._v, self._tau, STATUS_OK, 0, np.zeros(0), 0)
        self._ts0 = self._ts = 0.0
        self._waits = self._repeats = self._commands = 0

    # ------------------------------------------------------------------ the port

    def connect(self) -> State:
        """Check the controller, open RTDE, start ur_rtde's control script and the watchdog; the first state.

        Raises:
            URError: no controller at the address, PolyScope without direct torque, not in remote control, the
                arm not running or stopped, or ur_rtde refused (one line each; whatever was opened is closed).
        """
        rtde_receive, rtde_control, dashboard = self._modules or import_ur_rtde()
        host = self.host
        self._check_controller(dashboard)
        try:
            try:
                self._r = rtde_receive.RTDEReceiveInterface(host, 1.0 / self.period)
            except RuntimeError as err:
                raise URError(f"--robot-ip {host}: ur_rtde could not open RTDE (TCP 30004): {one_line(err)}") from None
            self._check_running()
            self._ts0 = self._ts = float(self._r.getTimestamp())
            self._sample(self._ts)
            try:
                self._c = rtde_control.RTDEControlInterface(host, 1.0 / self.period)
            except RuntimeError as err:
                raise URError(f"--robot-ip {host}: ur_rtde could not start its control script: {one_line(err)}; is "
                              "Remote Control on and no other program running?") from None  # fmt: skip
            if not self._c.setWatchdog(1.0 / self.timeout):
                raise URError(f"--robot-ip {host}: ur_rtde's setWatchdog({1.0 / self.timeout:g} Hz) failed")
            self._c.kickWatchdog()  # the first command comes a few ms later
        except BaseException:
            self.stop()
            raise
        return self._state

    def read(self) -> State:
        """The newest sample (a sample already returned: up to one period's wait for the next).

        Raises:
            URError: the arm stopped (protective or emergency stop, the control script ended: its watchdog or the
                pendant), the RTDE link is down, or a value is missing or not finite.
        """
        r = self._r
        ts = float(r.getTimestamp())
        if ts == self._ts:
            self._waits += 1
            end = time.monotonic() + self.period
            while ts == self._ts and time.monotonic() < end:
                time.sleep(50e-6)
                ts = float(r.getTimestamp())
            if ts == self._ts:
                self._repeats += 1
                if not r.isConnected():
                    raise URError(f"the RTDE connection to {self.host} was lost at t = {self._state.t:.3f} s")
        self._ts = ts
        self._sample(ts)
        self._check_stop()
        return self._state

    def write(self, tau: np.ndarray) -> None:
        """Command tau (6,) [N m] (model order, the full torque): ``directTorque(tau - G(q))`` in UR's order.

        Raises:
            URError: tau is not finite or above the effort limits (nothing sent), or ur_rtde refused it.
        """
        tau = checked_command(tau, self.effort, self.names, URError, "controller")
        if not self._c.directTorque((tau - self._g)[self.order].tolist()):
            raise URError(f"ur_rtde's directTorque failed at t = {self._state.t:.3f} s (the control script stopped?)")
        self._c.kickWatchdog()
        self._commands += 1

    def stop(self) -> None:
        """End torque control (``servoStop``, ``stopScript``), close both interfaces; never raises."""
        c, r = self._c, self._r
        self._c = self._r = None
        calls = [] if c is None else [c.servoStop, c.stopScript, c.disconnect]
        for call in [*calls, *([] if r is None else [r.disconnect])]:
            try:
                call()
            except BaseException:  # stop() must not raise; each step is tried on its own
                pass

    def stats(self) -> dict[str, int]:
        """``ur_commands`` (directTorque calls), ``ur_waits`` (reads that waited for a new sample) and
        ``ur_repeated_samples`` (reads that found none within a period)."""
        return {"ur_commands": self._commands, "ur_waits": self._waits, "ur_repeated_samples": self._repeats}

    # ------------------------------------------------------------------ helpers

    def _check_controller(self, dashboard: Any) -> None:
        """The dashboard server (TCP 29999): the PolyScope version and remote control, before anything is opened."""
        host = self.host
        db = dashboard.DashboardClient(host)
        try:
            db.connect(2000)
        except RuntimeError as err:
            raise URError(f"--robot-ip {host}: no answer from a UR controller's dashboard server (TCP 29999) within "
                          f"2 s ({one_line(err)}); is the arm on, on this network, and is {host} its "
                          "address?") from None  # fmt: skip
        try:
            _check_version(host, db.polyscopeVersion())
            if not db.isInRemoteControl():
                raise URError(f"--robot-ip {host}: the UR controller is in local control: switch the pendant to "
                              "Remote Control (Settings > System > Remote Control) and retry")  # fmt: skip
        except URError:
            raise
        except RuntimeError as err:
            raise URError(f"--robot-ip {host}: the dashboard server: {one_line(err)}") from None
        finally:
            try:
                db.disconnect()
            except BaseException:
                pass

    def _check_running(self) -> None:
        """The arm is powered, its brakes released and no stop active."""
        mode = int(self._r.getRobotMode())
        if mode != _RUNNING:
            raise URError(f"--robot-ip {self.host}: the arm is in robot mode {mode} ({ROBOT_MODES.get(mode, '?')}), "
                          "not 7 (RUNNING): power it on and release the brakes on the pendant")  # fmt: skip
        stop = self._stop_reason(int(self._r.getSafetyStatusBits()))
        if stop:
            raise URError(f"--robot-ip {self.host}: the arm is held by {stop}: clear it on the pendant and retry")

    @staticmethod
    def _stop_reason(bits: int) -> str:
        """What stops the arm in the safety status bits ("" if nothing)."""
        return ", ".join(what for bit, what in SAFETY_STOPS.items() if bits >> bit & 1)

    def _check_stop(self) -> None:
        """The arm stopped or the control script ended: STATUS_STOPPED and a one-line :class:`URError`."""
        r = self._r
        why = self._stop_reason(int(r.getSafetyStatusBits()))
        if not why and self._c is not None and int(r.getRuntimeState()) != _PLAYING:
            why = "the end of ur_rtde's control script (its RTDE watchdog, or a stop on the pendant)"
        if why:
            self._state.status = STATUS_STOPPED
            raise URError(f"the UR arm stopped: {why} at t = {self._state.t:.3f} s")

    def _sample(self, ts: float) -> None:
        """q, v, the measured torque and the gravity torque from the receive interface's newest sample."""
        r = self._r
        q, v, tau = (
            joint_array(getattr(r, name)(), f"ur_rtde's {name}()", UR_JOINTS, URError)
            for name in ("getActualQ", "getActualQd", "getTargetMoment")
        )
        q_model = np.empty(self.nq)
        q_model[self.order] = q
        g = np.asarray(self._gravity(q_model), dtype=float)
        if g.shape != (self.nv,) or not np.isfinite(g).all():
            raise URError(f"the model's gravity torque is not finite at q = {q_model.tolist()!r}")
        for out, values in ((self._q, q), (self._v, v), (self._tau, tau)):  # all valid: the state changes
            out[self.order] = values
        self._g[:] = g
        st = self._state
        st.t = ts - self._ts0
        st.seq = round(st.t / self.period)
        st.received_ns = time.monotonic_ns()


__all__ = ["CONTROLLER_PERIOD", "INSTALL", "MIN_POLYSCOPE", "UR_JOINTS", "URError", "URRobot", "import_ur_rtde",
           "polyscope_version"]  # fmt: skip

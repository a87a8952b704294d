"""Robots as plug-ins: :data:`ROBOTS`, the robots ``nrftc hw run --backend NAME`` can drive.

A robot plug-in is a :class:`RobotPlugin` whose :meth:`~RobotPlugin.open` returns a
:class:`~nrftc.simulation.port.RobotInterface` for one controller's run; the loop
(:class:`~nrftc.hw.loop.LoopRunner`, the one control loop with the safety filter and the pacer) calls only the
port's methods. The built-ins:

==========  ===========================================================================================
name        robot
==========  ===========================================================================================
loopback    :class:`~nrftc.hw.wire.LoopbackRobot`: an ``nrftc serve-plant`` process on UDP (started unless
            ``--connect`` names one), the plant paced at the wall clock in its own process
sim         :class:`~nrftc.simulation.simulated.SimulatedRobot`: the config's plant in this process, paced
            at the wall clock by the loop (the quickest way to test a loop; its log is a simulation's)
ur          :class:`~nrftc.hw.ur.URRobot`: a Universal Robots e-Series arm, direct joint torque through ur_rtde
            (``--robot-ip``; ``pip install "nrftc[ur]"``)
franka      :class:`~nrftc.hw.franka.FrankaRobot`: a Franka FR3 or Panda, joint torque through pylibfranka
            (``--robot-ip``; ``pip install "nrftc[franka]"``)
==========  ===========================================================================================

The vendor packages are imported only when such a robot is checked or opened, never by ``import nrftc``.
``nrftc hw run --backend NAME --help`` prints a robot's own section (:meth:`RobotPlugin.describe`).

A user's robot: a :class:`RobotPlugin` subclass registered with :func:`register_robot` in a plug-in file, run by
``nrftc hw run CONFIG --backend NAME --plugin FILE.py``.
"""

from __future__ import annotations

import ipaddress
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..core.exceptions import ConfigError
from ..core.plugin import Context, Plugin
from ..core.registry import Registry
from ..simulation.port import RobotInterface
from ..simulation.recorder import Recorder

__all__ = [
    "ROBOTS",
    "FrankaPlugin",
    "LoopbackPlugin",
    "RobotContext",
    "RobotPlugin",
    "SimPlugin",
    "URPlugin",
    "franka_joint_order",
    "joint_order",
    "parse_robot_ip",
    "register_robot",
    "ur_joint_order",
]


@dataclass(frozen=True)
class RobotContext(Context):
    """What a robot plug-in gets to open a robot for one controller's run.

    Attributes:
        exp: the :class:`~nrftc.experiment.scenario.Experiment` (its robot: nq, nv, the task; ``sim.control_dt``
            the period [s]; the plant, for a simulated robot).
        n: the most rows (control periods) of the run; controller: the controller's name.
        address: an ``nrftc serve-plant``'s (host, port) when the plug-in asked for one
            (:attr:`RobotPlugin.needs_plant`), else None.
        timeout: the silence after which ``read`` gives up [s].
        robot_ip: the arm controller's address (``--robot-ip``: an IPv4/IPv6 literal or a host name) for a robot
            that asks for one (:attr:`RobotPlugin.needs_address`), else None.
    """

    exp: Any
    n: int
    controller: str = ""
    address: tuple[str, int] | None = None
    timeout: float = 0.01
    robot_ip: str | None = None


class RobotPlugin(Plugin):
    """Base of a robot ``nrftc hw run --backend NAME`` can drive: :meth:`open` gives its port.

    Class attributes:
        needs_plant: the robot is an ``nrftc serve-plant`` process (``hw run`` starts one unless ``--connect``).
        needs_address: the robot is an arm on the network: ``--robot-ip ADDR`` is required (refused otherwise).
        HELP: the robot's section of ``nrftc hw run --backend NAME --help`` ("": the class docstring's first line).
    """

    needs_plant: ClassVar[bool] = False
    needs_address: ClassVar[bool] = False
    HELP: ClassVar[str] = ""

    def __init__(self, params: Any = None, path: str = "--backend", context: Any = None):
        self._configure(params, path, context or {})

    def open(self, ctx: RobotContext) -> RobotInterface:
        """The robot's port for one controller's run (not connected yet: the loop connects)."""
        raise NotImplementedError

    def preflight(self, exp: Any, robot_ip: str | None) -> None:
        """Refuse, before any file is written or anything connected, what cannot run on this robot (a vendor
        package missing, a model that is not this arm, a period it cannot keep); nothing to refuse by default.

        Raises:
            ConfigError: one line naming the fault and what would be valid.
        """

    @classmethod
    def describe(cls) -> str:
        """The robot's section of ``nrftc hw run --backend NAME --help``: :attr:`HELP`, else the docstring's first
        line."""
        return cls.HELP.strip("\n") or (cls.__doc__ or "").strip().split("\n")[0]

    def recorder(self, ctx: RobotContext, robot: RobotInterface) -> Recorder:
        """The log rows of the run: a robot's own report (q, v as measured; the torque written; the torque it
        says it applied)."""
        rb = ctx.exp.robot
        return Recorder(ctx.n, rb.task, rb.nq, rb.nv)

    def log_flags(self, robot: RobotInterface) -> dict[str, bool]:
        """How the rows read (:meth:`~nrftc.simulation.recorder.Recorder.finish`'s keywords): a real robot's q, v
        are its measurement, and it reports the torque it applied over the period before."""
        return {"sensed": False, "actuated": True, "clamped": False, "applied_lags": True}


class LoopbackPlugin(RobotPlugin):
    """The loopback plant: an ``nrftc serve-plant`` process behind the UDP protocol of :mod:`nrftc.hw.wire`."""

    needs_plant = True

    def open(self, ctx: RobotContext) -> RobotInterface:
        """A :class:`~nrftc.hw.wire.LoopbackRobot` on ``ctx.address``."""
        from .wire import LoopbackRobot

        rb = ctx.exp.robot
        assert ctx.address is not None
        return LoopbackRobot(ctx.address, rb.nq, rb.nv, rb.task.m, ctx.exp.sim.control_dt, timeout=ctx.timeout)


class SimPlugin(RobotPlugin):
    """The config's plant in this process (:class:`~nrftc.simulation.simulated.SimulatedRobot`), paced by the loop.

    Its rows are a simulation's: the true state, what the controller saw, the torque the arm got after the
    plant's signal path (so with a safety filter that passes the law's torque unchanged, the log equals
    ``nrftc run``'s bit for bit).
    """

    def open(self, ctx: RobotContext) -> RobotInterface:
        """A :class:`~nrftc.simulation.simulated.SimulatedRobot` on a fresh plant and backend of the experiment."""
        from ..simulation.plant import TaskTruth
        from ..simulation.plant.path import SignalPath
        from ..simulation.simulated import SimulatedRobot

        exp, rb = ctx.exp, ctx.exp.robot
        plant = exp.make_plant()
        backend = exp.make_backend(plant)
        signals = SignalPath(plant.sensing, plant.actuation, exp.sim.torque_limits)
        truth = TaskTruth(rb.model, rb.ee_frame_id, rb.task) if signals.senses else None
        rec = Recorder(ctx.n, rb.task, plant.model.nq, plant.model.nv, truth)
        q0, v0 = np.array(exp.q0, dtype=float), np.array(exp.v0, dtype=float)
        return SimulatedRobot(plant, backend, signals, exp.sim, rec, q0, v0, ctx.controller)

    def recorder(self, ctx: RobotContext, robot: Any) -> Recorder:
        """The recorder the simulated robot fills."""
        return robot.rec

    def log_flags(self, robot: Any) -> dict[str, bool]:
        """A simulation's: by the plant's signal path."""
        sig = robot.signals
        return {"sensed": sig.senses, "actuated": sig.actuates, "clamped": sig.clamps, "applied_lags": False}


_LABEL = re.compile(r"(?!-)[A-Za-z0-9-]{1,63}(?<!-)")


def parse_robot_ip(text: str) -> str:
    """``--robot-ip``: an IPv4 or IPv6 literal (``172.16.0.2``, ``fe80::1%eth0``, ``[::1]``) or a host name
    (RFC 1123 labels, the last one not all digits); returned without blanks or brackets.

    Raises:
        ConfigError: anything else (``10.0.0.300``, ``robot_1``, ``""``).
    """
    s = str(text).strip()
    bare = s[1:-1] if s.startswith("[") and s.endswith("]") else s
    try:
        ipaddress.ip_address(bare)
        return bare
    except ValueError:
        pass
    labels = s.rstrip(".").split(".")
    if 0 < len(s) <= 253 and all(_LABEL.fullmatch(x) for x in labels) and not labels[-1].isdigit():
        return s
    raise ConfigError("--robot-ip", text, "expected an IPv4 or IPv6 address (e.g. 172.16.0.2) or a host name")


def joint_order(model: Any, vendor: Sequence[tuple[str, str]], backend: str, arm: str) -> tuple[list[int], list[str]]:
    """Map a vendor's joints to the model's by name.

    Args:
        model: the Pinocchio model (its movable joints, locked ones removed).
        vendor: per vendor joint, in the vendor's order, ``(label, pattern)``: its name for messages and a regular
            expression a model joint's name must match (``re.search``), e.g. ``("panda_joint1",
            r"(?:^|_)(?:panda|fr3)_joint1$")``.
        backend: the robot's registry name; arm: the arm in words (``"a UR arm's six"``), for the message.

    Returns:
        ``(order, names)``: ``order[i]`` the model's velocity index of vendor joint i; ``names`` the model's joint
        names by velocity index.

    Raises:
        ConfigError: the model's joints are not the vendor's, one each (one line naming them and what was expected).
    """
    joints = [(str(model.names[j]), model.joints[j]) for j in range(1, model.njoints)]
    names = [""] * model.nv
    for name, jm in joints:
        if jm.nq != 1 or jm.nv != 1:
            raise ConfigError("--backend", backend, f"joint {name} has nq = {jm.nq}, nv = {jm.nv}: an arm adapter "
                              "drives single-axis joints (a continuous joint is cos/sin in Pinocchio)")  # fmt: skip
        names[jm.idx_v] = name
    hits = [[i for i, (name, _) in enumerate(joints) if re.search(pattern, name)] for _, pattern in vendor]
    used = {i for h in hits for i in h}
    extra = [joints[i][0] for i in range(len(joints)) if i not in used]
    if extra or any(len(h) != 1 for h in hits):
        faults = [f"not the arm's: {extra}"] if extra else []
        missing = [label for (label, _), h in zip(vendor, hits) if not h]
        faults += [f"missing: {missing}"] if missing else []
        faults += [f"{label} matched by several: {[joints[i][0] for i in h]}"
                   for (label, _), h in zip(vendor, hits) if len(h) > 1]  # fmt: skip
        raise ConfigError("--backend", backend, f"the model's joints {[n for n, _ in joints]} are not {arm} "
                          f"{[label for label, _ in vendor]} (each once, any prefix; lock others with "
                          "robot.locked_joints): " + "; ".join(faults))  # fmt: skip
    return [joints[h[0]][1].idx_v for h in hits], names


def _effort(exp: Any) -> np.ndarray:
    """The effort limits (nv,) [N m] the loop's safety filter clamps to: the URDF's, or the smaller
    ``sim.torque_limits``."""
    rb, lim = exp.robot, exp.sim.torque_limits
    return np.array(rb.effort_limit if lim is None else np.minimum(rb.effort_limit, lim), dtype=float)


def _need_ip(ctx: RobotContext, backend: str) -> str:
    if ctx.robot_ip is None:
        raise ConfigError("--backend", backend, "needs --robot-ip ADDR, the arm controller's address")
    return ctx.robot_ip


class URPlugin(RobotPlugin):
    """A Universal Robots e-Series arm under direct joint torque through ur_rtde (:class:`~nrftc.hw.ur.URRobot`)."""

    needs_address = True
    HELP = """
ur: a Universal Robots e-Series arm under direct joint-torque control (ur_rtde's directTorque), paced by this host.
  NOT RUN ON AN ARM YET: tested only against a recording fake of ur_rtde 1.6.5's Python API (no arm, no URSim).
  Read docs/hardware.md ("ur", and the checklist before a first run) before you try it.
  needs      pip install "nrftc[ur]" (ur-rtde >= 1.6.5); --robot-ip ADDR, the control box's IPv4 address or name
  firmware   e-Series with PolyScope >= 5.26.0 (ur_rtde 1.6 sends direct_torque only from 5.26; refused otherwise,
             nothing commanded); CB-Series (3.x) has no torque control; PolyScope X (10.x) is refused
  the arm    powered on, brakes released, Remote Control on, the payload and mounting set on the pendant, no
             program running (ur_rtde uploads its own control script)
  network    a direct cable to the control box; TCP 29999 (dashboard), 30002 (script), 30004 (RTDE)
  config     the URDF's joints shoulder_pan_joint ... wrist_3_joint (any prefix, each once); sim.control_dt a
             multiple of 0.002 s, the controller's 500 Hz (e.g. --set sim.control_dt=0.002)
  torque     directTorque(tau - G(q)): the controller adds its own gravity compensation, so the law's model
             gravity at the measured q is taken off; tau_measured is getTargetMoment() (N m, the controller's
             target joint torques: UR joints have no torque sensors)
  limits     the loop's safety filter (effort clamp, --rate, --lowpass-hz); the adapter refuses anything above
             the effort limits; ur_rtde's RTDE watchdog at 1 / --timeout-ms stops the script if commands stop
  stop       servoStop, stopScript, disconnect (the loop's safe stop runs first)"""

    def preflight(self, exp: Any, robot_ip: str | None) -> None:
        """The model is a UR arm (its six joints by name), the period a multiple of 2 ms, the address IPv4 or a host
        name (ur_rtde opens IPv4 sockets), and ur_rtde importable."""
        from .ur import CONTROLLER_PERIOD, import_ur_rtde

        ur_joint_order(exp.robot.model)
        dt = float(exp.sim.control_dt)
        k = dt / CONTROLLER_PERIOD
        if not (round(k) >= 1 and abs(k - round(k)) < 1e-9):
            raise ConfigError("sim.control_dt", dt, "a UR e-Series controller runs at 500 Hz: --backend ur needs a "
                              "multiple of 0.002 s (e.g. --set sim.control_dt=0.002)")  # fmt: skip
        if robot_ip is not None and ":" in robot_ip:
            raise ConfigError("--robot-ip", robot_ip, "ur_rtde connects over IPv4 only: give the controller's IPv4 "
                              "address or a host name")  # fmt: skip
        import_ur_rtde()

    def open(self, ctx: RobotContext) -> RobotInterface:
        """A :class:`~nrftc.hw.ur.URRobot` on ``ctx.robot_ip`` (the gravity: the law's model, at the measured q)."""
        import pinocchio as pin

        from .ur import URRobot

        host = _need_ip(ctx, "ur")
        self.preflight(ctx.exp, host)
        model = ctx.exp.robot.model
        data = model.createData()
        order, names = ur_joint_order(model)

        def gravity(q: np.ndarray) -> np.ndarray:
            return pin.computeGeneralizedGravity(model, data, q)

        return URRobot(host, order, ctx.exp.sim.control_dt, _effort(ctx.exp), names, gravity, ctx.timeout)


def ur_joint_order(model: Any) -> tuple[list[int], list[str]]:
    """:func:`joint_order` for a UR arm: ``shoulder_pan_joint`` ... ``wrist_3_joint`` (ur_description), any prefix."""
    from .ur import UR_JOINTS

    return joint_order(model, [(j, rf"(?:^|[_/:]){j}$") for j in UR_JOINTS], "ur", "a UR arm's six")


class FrankaPlugin(RobotPlugin):
    """A Franka FR3 or Panda under joint torque through pylibfranka (:class:`~nrftc.hw.franka.FrankaRobot`)."""

    needs_address = True
    HELP = """
franka: a Franka Research 3 or Panda under joint-torque control (pylibfranka's readOnce / writeOnce at 1 kHz, paced by
the arm).
  NOT RUN ON AN ARM YET: tested only against a recording fake of pylibfranka 0.21.3's Python API (no arm).
  Read docs/hardware.md ("franka", and the checklist before a first run) before you try it.
  needs      pip install "nrftc[franka]" (pylibfranka >= 0.21.3; its libfranka must match the robot system version:
             libfranka's compatibility matrix); --robot-ip ADDR, Control's address (the shop-floor LAN port)
  the arm    FCI activated in Desk, brakes open, the end effector and load set in Desk, the external enabling
             device in hand
  this PC    a PREEMPT_RT kernel with rtprio rights (libfranka enforces real-time scheduling), CPU frequency
             scaling off; round trip + the law + the arm's processing < 1 ms per packet
  network    a direct cable to Control's LAN port (no switch)
  config     the URDF's joints panda_joint1..7 or fr3_joint1..7 (fer_, fp3_ too; any prefix, each once), fingers
             locked; sim.control_dt = 0.001 (one command per packet)
  torque     writeOnce(Torques(tau - g)), g = the robot's own Model.gravity(state): libfranka's commands are
             "without gravity and friction" (the arm adds both), so the joints get the law's torque;
             tau_measured is tau_J, the joint torque sensors (N m, gravity included)
  limits     the loop's safety filter is the only rate limit / low-pass (libfranka's external torque loop applies
             neither); the adapter refuses anything above the effort limits; the arm's reflexes and collision
             thresholds (as set on the robot) stay on; 20 lost packets stop it (communication_constraints_violation)
  stop       a zero torque with motion_finished, then robot.stop() (the loop's safe stop runs first); a reflex
             or libfranka error ends the run with its reason"""

    def preflight(self, exp: Any, robot_ip: str | None) -> None:
        """The model is a Franka arm (its seven joints by name), the period 1 ms, and pylibfranka importable."""
        from .franka import FRANKA_PERIOD, import_pylibfranka

        franka_joint_order(exp.robot.model)
        dt = float(exp.sim.control_dt)
        if abs(dt - FRANKA_PERIOD) > 1e-12:
            raise ConfigError("sim.control_dt", dt, "the Franka's FCI runs at 1 kHz: --backend franka needs 0.001 "
                              "(one command per packet)")  # fmt: skip
        import_pylibfranka()

    def open(self, ctx: RobotContext) -> RobotInterface:
        """A :class:`~nrftc.hw.franka.FrankaRobot` on ``ctx.robot_ip``."""
        from .franka import FrankaRobot

        host = _need_ip(ctx, "franka")
        self.preflight(ctx.exp, host)
        order, names = franka_joint_order(ctx.exp.robot.model)
        return FrankaRobot(host, order, _effort(ctx.exp), names)


def franka_joint_order(model: Any) -> tuple[list[int], list[str]]:
    """:func:`joint_order` for a Franka arm: ``{panda,fer,fr3,fp3}_joint1..7`` (franka_description), any prefix."""
    from .franka import FRANKA_ARMS

    arms = "|".join(FRANKA_ARMS)
    vendor = [(f"fr3_joint{i}", rf"(?:^|[_/:])(?:{arms})_joint{i}$") for i in range(1, 8)]
    return joint_order(model, vendor, "franka", "a Franka arm's seven (panda_, fer_, fr3_ or fp3_)")


ROBOTS: Registry[RobotPlugin] = Registry(
    "robot",
    RobotPlugin,
    {"loopback": LoopbackPlugin, "sim": SimPlugin, "ur": URPlugin, "franka": FrankaPlugin},
)
"""Every robot ``nrftc hw run --backend`` knows by name."""


def register_robot(name: str, cls: type[RobotPlugin], replace: bool = False) -> None:
    """Make a :class:`RobotPlugin` subclass usable as ``nrftc hw run --backend name`` (e.g. from a plug-in file)."""
    ROBOTS.register(name, cls, replace)

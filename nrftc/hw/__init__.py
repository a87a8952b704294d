"""From simulation to a robot: the real-time loop, its safety layer and a plant process on the wire.

=========================  ============================================================================
module                     what
=========================  ============================================================================
:mod:`.interface`          :class:`RobotInterface` (connect, read, write, stop, period) and its :class:`State`
:mod:`.safety`             :class:`SafetyFilter`: state guards, NaN guard, low-pass, rate limit, clamp (last), safe stop
:mod:`.timing`             :class:`Pacer` (absolute deadlines, sleep then spin), :class:`CycleStats`
:mod:`.wire`               the UDP protocol of ``nrftc serve-plant`` and :class:`LoopbackRobot`
:mod:`.loop`               :class:`LoopRunner`: any nrftc controller on a RobotInterface, then a safe stop
:mod:`.plant_server`       ``nrftc serve-plant``: the configured plant, paced at the wall clock, on UDP
:mod:`.robots`             :data:`~.robots.ROBOTS`: the robots ``hw run --backend`` drives (loopback, sim, ur, franka)
:mod:`.ur`                 :class:`~.ur.URRobot`: a UR e-Series arm under direct torque (ur_rtde, ``nrftc[ur]``)
:mod:`.franka`             :class:`~.franka.FrankaRobot`: a Franka FR3 / Panda (pylibfranka, ``nrftc[franka]``)
:mod:`.run`                ``nrftc hw run``: the loop into a normal run directory
:mod:`.commands`           the two commands' options and handlers
=========================  ============================================================================

See ``docs/hardware.md`` for the protocol, the safety defaults and how to write an adapter for a real arm.
"""

from __future__ import annotations

from ..simulation.port import STATUS_OK, STATUS_STOPPED, STATUS_WATCHDOG, RobotInterface, RobotSilent, State
from .loop import LoopResult, LoopRunner, LoopSettings
from .safety import SafetyFilter, SafetyLimits
from .timing import CycleStats, Pacer, percentiles
from .wire import LoopbackRobot, ProtocolError

__all__ = [
    "STATUS_OK",
    "STATUS_STOPPED",
    "STATUS_WATCHDOG",
    "CycleStats",
    "LoopResult",
    "LoopRunner",
    "LoopSettings",
    "LoopbackRobot",
    "Pacer",
    "ProtocolError",
    "RobotInterface",
    "RobotSilent",
    "SafetyFilter",
    "SafetyLimits",
    "State",
    "percentiles",
]

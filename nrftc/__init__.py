"""nrftc: robust finite-time trajectory control (NFTSM surface + super-twisting) for URDF arms.

Public API (stable names)::

    robot = nrftc.load_robot("urdf/two_link_planar.urdf", ee_frame="ee", task="xy",
                             gravity=(0.0, -9.81, 0.0))
    td = robot.task_dynamics(q, v)          # x, xdot, J, Jdot_v, Dx, Cx, Gx, ...
"""

from .exceptions import NrftcError
from .robot import Robot, load_robot
from .task_dynamics import Task, TaskDynamics, parse_task
from .urdf_loader import SHIPPED_ROBOTS

__version__ = "0.1.0"

__all__ = [
    "SHIPPED_ROBOTS",
    "NrftcError",
    "Robot",
    "Task",
    "TaskDynamics",
    "__version__",
    "load_robot",
    "parse_task",
]

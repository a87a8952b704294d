"""nrftc: robust finite-time trajectory control (NFTSM surface + super-twisting) for URDF arms.

Public API (stable names)::

    robot = nrftc.load_robot("urdf/two_link_planar.urdf", ee_frame="ee", task="xy",
                             gravity=(0.0, -9.81, 0.0))
    td = robot.task_dynamics(q, v)          # x, xdot, J, Jdot_v, Dx, Cx, Gx, ...
    ctrl = nrftc.build_controller(robot, {"law": "nrftc", "surface": "nfts",
                                          "robust": "super_twisting"}, dt=1e-3)
    tau = ctrl.compute(t, q, v, xd, xd_dot, xd_ddot)
    result = nrftc.run_experiment("configs/paper_table2.yaml", out_dir="runs/x")
    result.metrics["NRFTC"]["rms"]          # per task axis
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .controller import Controller, build_controller
    from .exceptions import NrftcError
    from .experiment import ExperimentResult, run_experiment
    from .robot import Robot, load_robot
    from .sweep import run_sweep
    from .task_dynamics import Task, TaskDynamics, parse_task
    from .tune import run_tune
    from .urdf_loader import SHIPPED_ROBOTS

__version__ = "0.1.0"

# public name -> the submodule that defines it; imported on first use (PEP 562), so that
# ``import nrftc`` and the ``nrftc`` command's --help do not pay for Pinocchio, NumPy or YAML
_LAZY = {
    "SHIPPED_ROBOTS": "urdf_loader",
    "Controller": "controller",
    "ExperimentResult": "experiment",
    "NrftcError": "exceptions",
    "Robot": "robot",
    "Task": "task_dynamics",
    "TaskDynamics": "task_dynamics",
    "build_controller": "controller",
    "load_robot": "robot",
    "parse_task": "task_dynamics",
    "run_experiment": "experiment",
    "run_sweep": "sweep",
    "run_tune": "tune",
}

__all__ = [
    "SHIPPED_ROBOTS",
    "Controller",
    "ExperimentResult",
    "NrftcError",
    "Robot",
    "Task",
    "TaskDynamics",
    "__version__",
    "build_controller",
    "load_robot",
    "parse_task",
    "run_experiment",
    "run_sweep",
    "run_tune",
]


def __getattr__(name: str) -> Any:
    """A public name (imported from its submodule on first use, then cached), or a submodule."""
    module = _LAZY.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value
    try:
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as err:
        if err.name != f"{__name__}.{name}":
            raise
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

"""Base class of the control laws: they turn task-space terms and errors into a task force Fx."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np


class ControlLaw(ABC):
    r"""A task-space control law ``Fx = law(Dx, hx, Cx, e, edot, xd_dot, xd_ddot)``.

    ``Fx`` [N, N m] (m,) is the task force *before* the force-compensation term
    ``Ff`` of eq. (18), which the controller adds; the joint torque is
    ``tau = J^T (Fx + Ff)`` (+ a null-space term). Subclasses declare which
    parameters they take (:meth:`parameter_names`), build their parts from the
    flat parameter dict, and implement :meth:`force`.

    Class attributes:
        name: registry name; equation: the paper's equation number(s).
        needs_cx: True if :meth:`force` uses the Cx matrix (costs a Coriolis matrix and Jdot).
    """

    name: ClassVar[str] = ""
    equation: ClassVar[str] = ""
    needs_cx: ClassVar[bool] = False

    @classmethod
    @abstractmethod
    def parameter_names(cls, surface: str | None, robust: str | None) -> dict[str, Any]:
        """Every parameter this law takes with the given parts, with its default."""

    @abstractmethod
    def force(
        self,
        Dx: np.ndarray,
        hx: np.ndarray,
        Cx: np.ndarray | None,
        e: np.ndarray,
        edot: np.ndarray,
        xd_dot: np.ndarray,
        xd_ddot: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(Fx, s)``: task force (m,) and sliding variable (m,).

        Args:
            Dx: task inertia (m, m); hx: ``Cx xdot + Gx`` (m,); Cx: (m, m) or None.
            e, edot: tracking error and its rate (m,).
            xd_dot, xd_ddot: desired velocity and acceleration (m,).
        """

    def reset(self) -> None:
        """Clear internal state (integrators)."""

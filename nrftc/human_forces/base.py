r"""Abstract base of the human (constraint) force models, paper eqs. (1), (5).

Convention, shared by every model:

- ``f`` is expressed in TASK coordinates: shape (m,), ordered as the task's axes
  (e.g. ``["x", "y"]``, or the six axes ``["x", "y", "z", "rx", "ry", "rz"]``), world
  frame. Translational entries are forces [N], rotational entries (``rx, ry, rz``)
  torques [N m].
- The plant applies it as the joint torque :math:`-J^T K_f f` (paper eq. (1),
  :math:`D\ddot q + C\dot q + G = \tau - J^T f`; task-space form eq. (5),
  :math:`D_x\ddot x + C_x\dot x + G_x = F_x - K_f f`). So ``f`` is the force the
  end-effector exerts ON the human / constraint, and the human's force on the robot is
  :math:`-K_f f`. (The paper's Section V writes eq. (31) with :math:`+K_f f`; nrftc keeps
  eq. (1)'s sign throughout.)
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from ..exceptions import ConfigError
from ..trajectories._common import construct, resolve_params

AXES = ("x", "y", "z", "rx", "ry", "rz")
"""Task axis names (same as :mod:`nrftc.task_dynamics`): translations, then rotations."""


def check_axes(axes: Sequence[str], path: str = "task") -> tuple[str, ...]:
    """Return ``axes`` as a tuple after checking they are distinct names from :data:`AXES`.

    Raises:
        ConfigError: empty, unknown or repeated axis names.
    """
    if isinstance(axes, str) or not isinstance(axes, Sequence):
        raise ConfigError(path, axes, f"expected a list of distinct task axis names from: {', '.join(AXES)}")
    out = tuple(axes)
    if not out or any(a not in AXES for a in out) or len(set(out)) != len(out):
        raise ConfigError(path, list(out), f"expected distinct task axis names from: {', '.join(AXES)}")
    return out


class HumanForce(ABC):
    """A human / constraint force f(t, p, pdot) in task coordinates (see the module docstring).

    Called up to four times per plant step (RK4), so ``force`` must be cheap.

    Subclassing: implement :meth:`force` (and :meth:`bound` if a bound is known), list the
    parameters in :attr:`defaults` and validate in ``__init__``, which receives ``axes``
    (and ``path``) as keywords if it accepts them; register with
    :func:`~nrftc.human_forces.register_human_force`.

    Attributes:
        defaults: every parameter name with its default (or REQUIRED), for ``nrftc list``.
        axes: the task axis names, length m.
    """

    defaults: ClassVar[Mapping[str, Any]] = {}
    #: True if :meth:`force` reads ``p``/``pdot`` (the plant then computes them; else it passes None).
    needs_state: ClassVar[bool] = False
    axes: tuple[str, ...] = ()

    @abstractmethod
    def force(self, t: float, p: np.ndarray, pdot: np.ndarray) -> np.ndarray:
        """Return f (m,) in task coordinates [N, N m].

        Args:
            t: time [s].
            p: end-effector position (3,) [m], world frame.
            pdot: end-effector linear velocity (3,) [m/s], world frame.
        """

    def bound(self) -> np.ndarray | None:
        """Upper bound (m,) on |f_i| over all time [N, N m], or None if none is known."""
        return None

    def active(self, t: float) -> bool:
        """False if f is certainly zero at time t [s] (the plant then skips the Jacobian); True otherwise."""
        return True

    @classmethod
    def from_spec(cls, params: Mapping[str, Any], path: str, *, axes: Sequence[str], **context: Any) -> HumanForce:
        """Validate ``params`` against :attr:`defaults` and construct.

        Args:
            params: the spec without its ``type`` key.
            path: key path for messages, e.g. ``human_force``.
            axes: the task axis names (m = len(axes)).
            **context: passed on only if the constructor accepts it.

        Raises:
            ConfigError: unknown or missing key, or a bad value (named by its key path).
        """
        values = resolve_params(params, cls.defaults, path)
        return construct(cls, values, path, axes=tuple(axes), **context)

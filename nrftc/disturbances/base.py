r"""Abstract base of the joint-torque disturbance models.

The disturbance :math:`\tau_d` (nv,) [N m] is added to the commanded joint torque by the
plant, :math:`D\ddot q + C\dot q + G = \tau + \tau_d - J^T K_f f` (the paper's Section V
uses :math:`\tau_d = [1.1\sin\dot q_1,\ 1.3\sin\dot q_2]^T`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ..params import as_int
from ..trajectories._common import construct, resolve_params


def check_nv(nv: Any, path: str = "nv") -> int:
    """Return ``nv`` (number of joint velocities) as an int >= 1, else raise ConfigError."""
    return as_int(nv, path, ge=1)


class Disturbance(ABC):
    """A joint-torque disturbance tau_d(t, q, v), added to the commanded torque.

    Called up to four times per plant step (RK4), so ``torque`` must be cheap, and it must
    be a function of its arguments only (not of the call history) so that results do not
    depend on the integrator.

    Subclassing: implement :meth:`torque` (and :meth:`bound` if a bound is known), list the
    parameters in :attr:`defaults` and validate in ``__init__``, which receives ``nv`` (and
    ``path``) as keywords if it accepts them. A random model should override
    :meth:`from_spec` to take the factory's ``seed``. Register with
    :func:`~nrftc.disturbances.register_disturbance`.

    Attributes:
        defaults: every parameter name with its default (or REQUIRED), for ``nrftc list``.
        nv: number of joint velocities (length of tau_d).
    """

    defaults: ClassVar[Mapping[str, Any]] = {}
    nv: int = 0

    @abstractmethod
    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return tau_d (nv,) [N m].

        Args:
            t: time [s].
            q: joint configuration (nq,).
            v: joint velocities (nv,) [rad/s or m/s].
        """

    def bound(self) -> np.ndarray | None:
        """Upper bound (nv,) on |tau_d_i| over all states and times [N m], or None if unknown."""
        return None

    @classmethod
    def from_spec(cls, params: Mapping[str, Any], path: str, *, nv: int, seed: int = 0, **context: Any) -> Disturbance:
        """Validate ``params`` against :attr:`defaults` and construct.

        Args:
            params: the spec without its ``type`` key.
            path: key path for messages, e.g. ``disturbance``.
            nv: number of joint velocities.
            seed: the run's seed (used by random models that override this method).
            **context: passed on only if the constructor accepts it.

        Raises:
            ConfigError: unknown or missing key, or a bad value (named by its key path).
        """
        values = resolve_params(params, cls.defaults, path)
        return construct(cls, values, path, nv=check_nv(nv), **context)

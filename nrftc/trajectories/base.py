"""Abstract base of the desired end-effector position trajectories."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple

import numpy as np

from ._common import construct, resolve_params


class TrajectorySample(NamedTuple):
    """Desired position and its time derivatives at one instant (world frame).

    Unpacks as a plain tuple: ``p, pdot, pddot = traj.sample(t)``.

    Attributes:
        p: position (3,) [m].
        pdot: velocity (3,) [m/s].
        pddot: acceleration (3,) [m/s^2].
    """

    p: np.ndarray
    pdot: np.ndarray
    pddot: np.ndarray


class Trajectory(ABC):
    """A desired end-effector position p_d(t) in world coordinates, always 3-D.

    The task layer selects the coordinates it controls (e.g. x and y for the paper's
    planar arm); a trajectory always gives all three. Derivatives are analytic.

    Subclassing: implement :meth:`sample`, list every constructor parameter in
    :attr:`defaults` (value or :data:`~nrftc.trajectories.REQUIRED`) and validate in
    ``__init__`` (which may take a ``path`` keyword for messages); the inherited
    :meth:`from_spec` then works as is. Register with
    :func:`~nrftc.trajectories.register_trajectory`.

    Attributes:
        defaults: every parameter name with its default (or REQUIRED), for ``nrftc list``.
    """

    defaults: ClassVar[Mapping[str, Any]] = {}

    @abstractmethod
    def sample(self, t: float) -> TrajectorySample:
        """Return the desired position and its derivatives at time ``t``.

        Args:
            t: time [s].

        Returns:
            ``(p (3,) [m], pdot (3,) [m/s], pddot (3,) [m/s^2])`` as a :class:`TrajectorySample`.
        """

    @classmethod
    def from_spec(cls, params: Mapping[str, Any], path: str, **context: Any) -> Trajectory:
        """Validate ``params`` against :attr:`defaults` and construct.

        Args:
            params: the spec without its ``type`` key.
            path: key path of the spec for error messages, e.g. ``trajectory``.
            **context: e.g. ``base_dir`` (folder of the config file); passed on to the
                constructor only if it accepts that keyword.

        Raises:
            ConfigError: unknown or missing key, or a bad value (named by its key path).
        """
        values = resolve_params(params, cls.defaults, path)
        return construct(cls, values, path, **context)

"""Abstract base of the desired end-effector orientation profiles (pose tasks)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .._common import construct, resolve_params


class OrientationSample(NamedTuple):
    """Desired orientation and its rates at one instant.

    Unpacks as a plain tuple: ``R, omega, omegadot = orient.sample(t)``.

    Attributes:
        R: rotation (3, 3) from the end-effector frame to the world frame.
        omega: angular velocity (3,) [rad/s] in WORLD coordinates (Rdot = [omega]x R).
        omegadot: its time derivative (3,) [rad/s^2], world coordinates.
    """

    R: np.ndarray
    omega: np.ndarray
    omegadot: np.ndarray


class Orientation(ABC):
    """A desired end-effector orientation R_d(t) for pose tasks.

    Angular velocity and acceleration are expressed in the world frame, matching the
    pose-task convention ``xdot = [v, omega]`` (world frame) and the error
    ``log3(R R_d^T)``.

    Subclassing: implement :meth:`sample`, list the parameters in :attr:`defaults` and
    validate in ``__init__`` (optionally taking ``path`` and ``start_rotation`` keywords);
    register with :func:`~nrftc.trajectories.register_orientation`.

    Attributes:
        defaults: every parameter name with its default (or REQUIRED), for ``nrftc list``.
    """

    defaults: ClassVar[Mapping[str, Any]] = {}

    @abstractmethod
    def sample(self, t: float) -> OrientationSample:
        """Return the desired orientation and its rates at time ``t``.

        Args:
            t: time [s].

        Returns:
            ``(R (3, 3), omega (3,) [rad/s], omegadot (3,) [rad/s^2])``, world frame.
        """

    @classmethod
    def from_spec(cls, params: Mapping[str, Any], path: str, **context: Any) -> Orientation:
        """Validate ``params`` against :attr:`defaults` and construct.

        Args:
            params: the spec without its ``type`` key.
            path: key path for messages, e.g. ``trajectory.orientation``.
            **context: e.g. ``start_rotation`` (3, 3), the end-effector's rotation in the
                start state; passed on only if the constructor accepts it.

        Raises:
            ConfigError: unknown or missing key, or a bad value (named by its key path).
        """
        values = resolve_params(params, cls.defaults, path)
        return construct(cls, values, path, **context)

"""Time-sinusoidal joint disturbance."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..params import as_vector
from ..trajectories._common import REQUIRED, as_window, join
from .base import Disturbance, check_nv


class SinusoidDisturbance(Disturbance):
    """tau_i(t) = offset_i + amplitude_i sin(omega_i t + phase_i) for t_on <= t < t_off, else 0.

    Each vector parameter may be one number, used on every joint.

    Args:
        amplitude: (nv,) [N m].
        omega: (nv,) [rad/s].
        phase: (nv,) [rad] (default 0).
        offset: (nv,) [N m] (default 0).
        t_on: switch-on time [s] (default 0).
        t_off: switch-off time [s] > t_on, or None (default): never.
        nv: number of joint velocities.
        path: key path for error messages.
    """

    defaults: ClassVar[dict[str, Any]] = {
        "amplitude": REQUIRED,
        "omega": REQUIRED,
        "phase": 0.0,
        "offset": 0.0,
        "t_on": 0.0,
        "t_off": None,
    }

    def __init__(
        self,
        amplitude: Any,
        omega: Any,
        phase: Any = 0.0,
        offset: Any = 0.0,
        t_on: float = 0.0,
        t_off: float | None = None,
        *,
        nv: int,
        path: str = "disturbance",
    ):
        self.nv = n = check_nv(nv)
        self.amplitude = as_vector(amplitude, n, join(path, "amplitude"))
        self.omega = as_vector(omega, n, join(path, "omega"))
        self.phase = as_vector(phase, n, join(path, "phase"))
        self.offset = as_vector(offset, n, join(path, "offset"))
        self.t_on, self.t_off = as_window(t_on, t_off, path)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return tau_d (nv,) [N m] at ``t`` [s]; ``q`` and ``v`` are unused."""
        if t < self.t_on or t >= self.t_off:
            return np.zeros(self.nv)
        tau = np.sin(self.omega * t + self.phase)
        tau *= self.amplitude
        tau += self.offset
        return tau

    def bound(self) -> np.ndarray:
        """|offset| + |amplitude| (nv,) [N m]."""
        return np.abs(self.offset) + np.abs(self.amplitude)

"""No joint disturbance."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from .base import Disturbance, check_nv


class NoDisturbance(Disturbance):
    """tau_d = 0 always (no parameters).

    Args:
        nv: number of joint velocities.
    """

    defaults: ClassVar[dict[str, Any]] = {}

    def __init__(self, *, nv: int):
        self.nv = check_nv(nv)

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Return zeros (nv,) [N m]."""
        return np.zeros(self.nv)

    def bound(self) -> np.ndarray:
        """Zeros (nv,)."""
        return np.zeros(self.nv)

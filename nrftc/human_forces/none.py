"""No human force."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from .base import HumanForce, check_axes


class NoForce(HumanForce):
    """f = 0 always (no parameters).

    Args:
        axes: task axis names (m of them).
    """

    defaults: ClassVar[dict[str, Any]] = {}

    def __init__(self, *, axes: Sequence[str]):
        self.axes = check_axes(axes)
        self._m = len(self.axes)

    def active(self, t: float) -> bool:
        """Never: f is zero."""
        return False

    def force(self, t: float, p: np.ndarray, pdot: np.ndarray) -> np.ndarray:
        """Return zeros (m,) [N, N m]."""
        return np.zeros(self._m)

    def bound(self) -> np.ndarray:
        """Zeros (m,)."""
        return np.zeros(self._m)

"""Linear sliding surface, paper eq. (9)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..params import as_vector
from .base import SlidingSurface


class LinearSurface(SlidingSurface):
    r"""``s = edot + sigma1 e`` (eq. 9); asymptotic, not finite-time, convergence on s = 0.

    ``sdot = eddot + sigma1 edot`` so ``a_eq = -sigma1 edot`` and ``g = 1``.

    Parameters:
        sigma1: slope (m,) [1/s], > 0 (paper: 5).
    """

    name = "linear"
    equation = "9"
    defaults: ClassVar[dict[str, Any]] = {"sigma1": 5.0}

    @classmethod
    def validate(cls, params, m, path):
        return {"sigma1": as_vector(params["sigma1"], m, f"{path}.sigma1", gt=0)}

    def evaluate(self, e, edot):
        sigma1 = self.params["sigma1"]
        s = edot + sigma1 * e  # eq. (9)
        return s, -sigma1 * edot, np.ones(self.m)

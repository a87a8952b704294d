"""Nonsingular terminal sliding surface, paper eq. (10)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..exceptions import ParameterError
from ..params import as_int, as_vector
from .base import SlidingSurface


class NTSSurface(SlidingSurface):
    r"""``s = e + sigma2 |edot|^(alpha1/beta1) sgn(edot)`` (eq. 10).

    With ``p = alpha1/beta1`` (1 < p < 2): ``g = sigma2 p |edot|^(p-1)`` and
    ``a_eq = -(1/(sigma2 p)) |edot|^(2-p) sgn(edot)``, bounded (no negative power).

    Parameters:
        sigma2: (m,) > 0 (paper: 1).
        alpha1, beta1: positive odd integers with 1 < alpha1/beta1 < 2 (paper: 9, 7).
    """

    name = "nts"
    equation = "10"
    defaults: ClassVar[dict[str, Any]] = {"sigma2": 1.0, "alpha1": 9, "beta1": 7}

    @classmethod
    def validate(cls, params, m, path):
        a = as_int(params["alpha1"], f"{path}.alpha1", odd=True)
        b = as_int(params["beta1"], f"{path}.beta1", odd=True)
        if not 1 < a / b < 2:
            raise ParameterError(f"{path}.alpha1", a, f"alpha1/beta1 = {a}/{b} must satisfy 1 < alpha1/beta1 < 2")
        return {"sigma2": as_vector(params["sigma2"], m, f"{path}.sigma2", gt=0), "alpha1": a, "beta1": b}

    def __init__(self, m: int, path: str = "params", **params: Any):
        super().__init__(m, path, **params)
        self._p = self.params["alpha1"] / self.params["beta1"]

    def evaluate(self, e, edot):
        p = self._p
        sigma2 = self.params["sigma2"]
        ad = np.abs(edot)
        sg = np.sign(edot)
        s = e + sigma2 * ad**p * sg  # eq. (10)
        g = sigma2 * p * ad ** (p - 1.0)
        a_eq = -(ad ** (2.0 - p)) * sg / (sigma2 * p)
        return s, a_eq, g

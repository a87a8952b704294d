"""Boundary-layer SMC term, paper eqs. (27)-(28)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..params import as_vector
from .base import RobustTerm


class SaturationTerm(RobustTerm):
    r"""``u = -(delta + eta) sat(s)`` (eq. 27), ``sat(s) = sgn(s)`` if ``|s| > phi_sat`` else ``s/phi_sat`` (eq. 28).

    Parameters:
        delta, eta: as for ``sign`` (defaults 9.9 and 0.1: delta + eta = 10).
        phi_sat: boundary-layer thickness (m,) [units of s], > 0 (the paper's phi in eq. 28: 0.002).
    """

    name = "saturation"
    equation = "27"
    defaults: ClassVar[dict[str, Any]] = {"delta": 9.9, "eta": 0.1, "phi_sat": 0.002}

    @classmethod
    def validate(cls, params, m, path):
        return {
            "delta": as_vector(params["delta"], m, f"{path}.delta", ge=0),
            "eta": as_vector(params["eta"], m, f"{path}.eta", gt=0),
            "phi_sat": as_vector(params["phi_sat"], m, f"{path}.phi_sat", gt=0),
        }

    def __init__(self, m: int, dt: float, path: str = "params", **params: Any):
        super().__init__(m, dt, path, **params)
        self._gain = self.params["delta"] + self.params["eta"]
        self._inv_phi = 1.0 / self.params["phi_sat"]

    def compute(self, s, g):
        sat = np.clip(s * self._inv_phi, -1.0, 1.0)  # eq. (28)
        return -self._gain * sat  # eq. (27)

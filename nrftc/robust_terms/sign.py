"""Discontinuous SMC term, paper eq. (17)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..params import as_vector
from .base import RobustTerm


class SignTerm(RobustTerm):
    r"""``u = -(delta + eta) sgn(s)`` (eq. 17): robust, but chatters.

    Parameters:
        delta: bound on the uncertainty (m,) [m/s^2], >= 0 (the paper gives no value; 9.9).
        eta: small positive margin (m,) [m/s^2], > 0 (0.1). The defaults make delta + eta = 10.
    """

    name = "sign"
    equation = "17"
    defaults: ClassVar[dict[str, Any]] = {"delta": 9.9, "eta": 0.1}

    @classmethod
    def validate(cls, params, m, path):
        return {
            "delta": as_vector(params["delta"], m, f"{path}.delta", ge=0),
            "eta": as_vector(params["eta"], m, f"{path}.eta", gt=0),
        }

    def __init__(self, m: int, dt: float, path: str = "params", **params: Any):
        super().__init__(m, dt, path, **params)
        self._gain = self.params["delta"] + self.params["eta"]

    def compute(self, s, g):
        return -self._gain * np.sign(s)  # eq. (17)

"""Super-twisting (high-order sliding mode) term, paper eq. (29): the NRFTC robust term."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..params import as_vector
from .base import RobustTerm


class SuperTwistingTerm(RobustTerm):
    r"""``u = -k1 |s|^(1/2) sgn(s) - z``, ``z = integral k2 sgn(s) dt`` (eq. 29).

    Discretized explicitly at the control period: the call at step k returns
    ``-k1 |s_k|^(1/2) sgn(s_k) - z_k`` and then sets ``z_{k+1} = z_k + k2 sgn(s_k) dt``
    (``z_0 = 0``). The sign acts on the derivative of the output only, so ``u`` is
    continuous in time (Remark 4).

    Parameters:
        k1: (m,) > 0 (paper: 9).
        k2: (m,) > 0 (paper: 11); Theorem 2 needs k2 >= the bound on the derivative of the
            lumped uncertainty.

    Attributes:
        z: the integral state (m,).
    """

    name = "super_twisting"
    equation = "29"
    defaults: ClassVar[dict[str, Any]] = {"k1": 9.0, "k2": 11.0}

    @classmethod
    def validate(cls, params, m, path):
        return {
            "k1": as_vector(params["k1"], m, f"{path}.k1", gt=0),
            "k2": as_vector(params["k2"], m, f"{path}.k2", gt=0),
        }

    def __init__(self, m: int, dt: float, path: str = "params", **params: Any):
        super().__init__(m, dt, path, **params)
        self._neg_k1 = -self.params["k1"]
        self._k2dt = self.params["k2"] * self.dt
        self.z = np.zeros(self.m)

    def compute(self, s, g):
        sg = np.sign(s)
        u = self._neg_k1 * np.sqrt(np.abs(s)) * sg - self.z  # eq. (29), uses z_k
        self.z = self.z + self._k2dt * sg  # z_{k+1} = z_k + k2 sgn(s_k) dt
        return u

    def reset(self):
        self.z = np.zeros(self.m)

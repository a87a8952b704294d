"""Nonsingular fast terminal sliding surface, paper eq. (12): the NRFTC surface."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..exceptions import ParameterError
from ..params import as_float, as_int, as_vector
from .base import SlidingSurface


def check_nfts_exponents(gamma: Any, iota: Any, phi: Any, path: str) -> tuple[int, int, float]:
    """Validate the NFTSM exponents: gamma, iota positive odd, 1 < gamma/iota < 2, phi > gamma/iota."""
    g = as_int(gamma, f"{path}.gamma", odd=True)
    i = as_int(iota, f"{path}.iota", odd=True)
    if not 1 < g / i < 2:
        raise ParameterError(f"{path}.gamma", g, f"gamma/iota = {g}/{i} must satisfy 1 < gamma/iota < 2")
    ph = as_float(phi, f"{path}.phi")
    if not ph > g / i:
        raise ParameterError(f"{path}.phi", phi, f"phi must be > gamma/iota = {g / i:.4g}")
    return g, i, ph


class NFTSSurface(SlidingSurface):
    r"""``s = e + lambda1 |e|^phi sgn(e) + lambda2 |edot|^(gamma/iota) sgn(edot)`` (eq. 12).

    With ``p = gamma/iota`` (1 < p < 2, phi > p):

    * ``g = ds/d(xddot) = lambda2 p |edot|^(p-1)`` (eq. 13);
    * ``a_eq = -(1/(lambda2 p)) (1 + lambda1 phi |e|^(phi-1)) |edot|^(2-p) sgn(edot)``,
      the bracket of eq. (15), so that ``sdot = 0``.

    Every power is non-negative (``phi - 1 > 0``, ``p - 1 > 0``, ``2 - p > 0``), so no
    sign combination of e, edot (zeros included) gives NaN or inf: the nonsingularity
    of Theorem 1.

    Parameters (paper Section V values as defaults):
        lambda1: (m,) > 0 (5); lambda2: (m,) > 0 (0.5); phi: > gamma/iota (2);
        gamma, iota: positive odd integers, 1 < gamma/iota < 2 (9, 7).
    """

    name = "nfts"
    equation = "12"
    defaults: ClassVar[dict[str, Any]] = {"lambda1": 5.0, "lambda2": 0.5, "phi": 2.0, "gamma": 9, "iota": 7}

    @classmethod
    def validate(cls, params, m, path):
        g, i, ph = check_nfts_exponents(params["gamma"], params["iota"], params["phi"], path)
        return {
            "lambda1": as_vector(params["lambda1"], m, f"{path}.lambda1", gt=0),
            "lambda2": as_vector(params["lambda2"], m, f"{path}.lambda2", gt=0),
            "phi": ph,
            "gamma": g,
            "iota": i,
        }

    def __init__(self, m: int, path: str = "params", **params: Any):
        super().__init__(m, path, **params)
        P = self.params
        self._p = P["gamma"] / P["iota"]
        self._l1 = P["lambda1"]
        self._l2 = P["lambda2"]
        self._inv_l2p = 1.0 / (P["lambda2"] * self._p)
        self._l2p = P["lambda2"] * self._p
        self._l1phi = P["lambda1"] * P["phi"]

    def evaluate(self, e, edot):
        p, phi = self._p, self.params["phi"]
        ae = np.abs(e)
        ad = np.abs(edot)
        se = np.sign(e)
        sd = np.sign(edot)
        ae_phi1 = ae ** (phi - 1.0)
        s = e + self._l1 * ae_phi1 * ae * se + self._l2 * ad**p * sd  # eq. (12)
        a_eq = -self._inv_l2p * (1.0 + self._l1phi * ae_phi1) * ad ** (2.0 - p) * sd  # eq. (15), bracket
        g = self._l2p * ad ** (p - 1.0)  # eq. (13)
        return s, a_eq, g

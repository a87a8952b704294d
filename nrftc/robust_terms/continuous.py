"""Continuous robust term, paper eq. (26)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..params import as_float, as_vector
from .base import RobustTerm


class ContinuousTerm(RobustTerm):
    r"""``u = -(k1p g s + k2p |s|^upsilon sgn(s))`` (eq. 26), ``g = lambda2 (gamma/iota) |edot|^(gamma/iota-1)``.

    The paper writes the first term with the NFTSM gain ``g``; here ``g`` is whatever
    the chosen surface's ds/d(xddot) is, which is that expression for ``nfts``.

    Parameters:
        k1p: k1' (m,) > 0 (paper Section V-B: 3).
        k2p: k2' (m,) > 0 (paper: diag(20, 10) on the two-link arm; default 20).
        upsilon: 0 < upsilon < 1 (paper: 0.25).
    """

    name = "continuous"
    equation = "26"
    defaults: ClassVar[dict[str, Any]] = {"k1p": 3.0, "k2p": 20.0, "upsilon": 0.25}

    @classmethod
    def validate(cls, params, m, path):
        return {
            "k1p": as_vector(params["k1p"], m, f"{path}.k1p", gt=0),
            "k2p": as_vector(params["k2p"], m, f"{path}.k2p", gt=0),
            "upsilon": as_float(params["upsilon"], f"{path}.upsilon", gt=0, lt=1),
        }

    def compute(self, s, g):
        P = self.params
        return -(P["k1p"] * g * s + P["k2p"] * np.abs(s) ** P["upsilon"] * np.sign(s))  # eq. (26)

"""Super-twisting (high-order sliding mode) term, paper eq. (29): the NRFTC robust term."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..params import Param, Vector
from .base import RobustTerm, compute_from_floats


def super_twisting_axis(s: float, g: float, z: float, c: Any) -> tuple[float, float]:
    """One axis of eq. (29): ``(u, z_next)`` for s, the integral z_k and ``c = (-k1, k2 dt)``; g is unused.

    ``u = -k1 |s|^(1/2) sgn(s) - z_k``, ``z_{k+1} = z_k + k2 sgn(s) dt``. Plain floats in the subset
    numba compiles (the control kernel runs this same function).
    """
    sg = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)  # sgn(s)
    return c[0] * math.sqrt(abs(s)) * sg - z, z + c[1] * sg


class SuperTwistingTerm(RobustTerm):
    r"""``u = -k1 |s|^(1/2) sgn(s) - z``, ``z = integral k2 sgn(s) dt`` (eq. 29).

    Discretized explicitly at the control period: the call at step k returns
    ``-k1 |s_k|^(1/2) sgn(s_k) - z_k`` and then sets ``z_{k+1} = z_k + k2 sgn(s_k) dt``
    (``z_0 = 0``). The sign acts on the derivative of the output only, so ``u`` is
    continuous in time (Remark 4). The math runs in plain floats (:meth:`compute_floats`).

    Parameters:
        k1: (m,) > 0 (paper: 9).
        k2: (m,) > 0 (paper: 11); Theorem 2 needs k2 >= the bound on the derivative of the
            lumped uncertainty.

    Attributes:
        z: the integral state (m,) (a copy; assign an (m,) array to set it).
    """

    name = "super_twisting"
    equation = "29"
    PARAMS = (
        Param("k1", 9.0, Vector(gt=0), "m/s^2 per (unit of s)^(1/2)", "gain on |s|^(1/2) sgn(s) (an acceleration)"),
        Param(
            "k2", 11.0, Vector(gt=0), "m/s^3", "integral gain; >= bound on the uncertainty's rate (rad/s^3: rotation)"
        ),
    )

    def axis_constants(self) -> list[tuple[float, ...]]:
        """Per axis ``(-k1, k2 dt)`` (eq. 29 discretized at the control period)."""
        return [(-float(k1), float(k2) * self.dt) for k1, k2 in zip(self.params["k1"], self.params["k2"])]

    @property
    def z(self) -> np.ndarray:
        """The integral state z_k (m,) (a copy of :attr:`state`)."""
        return self.state.copy()

    @z.setter
    def z(self, value: Any) -> None:
        self.state[:] = np.broadcast_to(np.asarray(value, dtype=float), (self.m,))

    AXIS = staticmethod(super_twisting_axis)
    compute = compute_from_floats

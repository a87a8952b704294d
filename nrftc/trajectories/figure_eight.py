"""Figure-eight (lemniscate of Gerono) at constant rate."""

from __future__ import annotations

import math
from typing import Any, ClassVar

from ..params import as_float, as_vector
from ._common import REQUIRED, join, plane_axes, refuse_plane_and_axes
from .base import Trajectory, TrajectorySample


class FigureEight(Trajectory):
    r"""Figure-eight about centre c in the plane spanned by unit vectors u, w.

    .. math::
        \theta = \omega t + \varphi,\qquad
        p = c + \tfrac{W}{2}\sin\theta\, u + \tfrac{H}{2}\sin 2\theta\, w

    ``width`` W and ``height`` H are the full (peak-to-peak) extents along u and w; the
    curve crosses itself at c, where it is at t = 0 for phase 0. One loop of the eight
    takes 2 pi / |omega| [s].

    Args:
        centre: c (3,) [m], world frame.
        width: W [m] > 0, extent along u.
        height: H [m] > 0, extent along w.
        omega: rate [rad/s] (may be negative).
        phase: phi [rad] (default 0).
        plane: ``"xy"`` (default), ``"yz"``, ``"zx"``, ``"xz"`` (first letter u, second w).
        axes: instead of ``plane``, explicit ``[u, w]``: two orthonormal 3-vectors.
        path: key path for error messages.
    """

    defaults: ClassVar[dict[str, Any]] = {
        "centre": REQUIRED,
        "width": REQUIRED,
        "height": REQUIRED,
        "omega": REQUIRED,
        "phase": 0.0,
        "plane": "xy",
        "axes": None,
    }

    def __init__(
        self,
        centre: Any,
        width: float,
        height: float,
        omega: float,
        phase: float = 0.0,
        plane: str | None = "xy",
        axes: Any = None,
        path: str = "trajectory",
    ):
        self.centre = as_vector(centre, 3, join(path, "centre"), broadcast=False)
        self.width = as_float(width, join(path, "width"), gt=0.0)
        self.height = as_float(height, join(path, "height"), gt=0.0)
        self.omega = as_float(omega, join(path, "omega"))
        self.phase = as_float(phase, join(path, "phase"))
        self.u, self.w = plane_axes(plane, axes, path)
        self._au = 0.5 * self.width * self.u
        self._bw = 0.5 * self.height * self.w

    def sample(self, t: float) -> TrajectorySample:
        """Position [m], velocity [m/s], acceleration [m/s^2] at ``t`` [s]; each (3,)."""
        om = self.omega
        th = om * t + self.phase
        s1, c1 = math.sin(th), math.cos(th)
        s2, c2 = math.sin(2.0 * th), math.cos(2.0 * th)
        au, bw = self._au, self._bw
        p = self.centre + s1 * au + s2 * bw
        v = (om * c1) * au + (2.0 * om * c2) * bw
        a = (-om * om * s1) * au + (-4.0 * om * om * s2) * bw
        return TrajectorySample(p, v, a)

    @classmethod
    def from_spec(cls, params: dict[str, Any], path: str, **context: Any) -> FigureEight:
        """Validate ``params`` (see the class docstring) and construct; ``context`` is unused.

        Raises:
            ConfigError: unknown/missing key, bad value, or both ``plane`` and ``axes``.
        """
        refuse_plane_and_axes(params, path)
        return super().from_spec(params, path, **context)

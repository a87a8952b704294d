"""The paper's LSMC baseline, eq. (32)."""

from __future__ import annotations

from typing import Any, ClassVar

from ..exceptions import ConfigError
from ..params import as_vector
from ..robust_terms.super_twisting import SuperTwistingTerm
from .base import ControlLaw


class LSMCLaw(ControlLaw):
    r"""``Fx = Dx (xd_ddot - sigma1 edot) + Cx (xd_dot - sigma1 e) + Gx + Fr - Kp s`` (eq. 32).

    ``s = edot + sigma1 e`` (eq. 9) and ``Fr = -k1'' |s|^(1/2) sgn(s) - integral k2'' sgn(s) dt``,
    a super-twisting term applied directly as a force (no ``Dx`` factor, as printed),
    discretized like :class:`~nrftc.robust_terms.SuperTwistingTerm`. ``Cx xdot + Gx``
    is available as ``hx``, so ``Cx (xd_dot - sigma1 e) + Gx = hx - Cx (edot + sigma1 e)``
    ``= hx - Cx s``. Eq. (32) has no force-compensation term.

    Parameters (paper Section V-A): sigma1 = 5, Kp = 150, k1pp (k1'') = 9, k2pp (k2'') = 25.
    """

    name = "lsmc"
    equation = "32"
    needs_cx = True
    defaults: ClassVar[dict[str, Any]] = {"sigma1": 5.0, "Kp": 150.0, "k1pp": 9.0, "k2pp": 25.0}

    @classmethod
    def parameter_names(cls, surface, robust):
        for key, val, own in (("surface", surface, "linear"), ("robust", robust, "super_twisting")):
            if val not in (None, own):
                raise ConfigError(key, val, f"law 'lsmc' (eq. 32) has its own {own} {key}; leave {key} out")
        return dict(cls.defaults)

    def __init__(
        self,
        m: int,
        dt: float,
        params: dict[str, Any],
        surface: str | None = None,
        robust: str | None = None,
        path: str = "params",
    ):
        self.parameter_names(surface, robust)
        P = dict(self.defaults)
        P.update(params)
        self.sigma1 = as_vector(P["sigma1"], m, f"{path}.sigma1", gt=0)
        self.Kp = as_vector(P["Kp"], m, f"{path}.Kp", gt=0)
        self.fr = SuperTwistingTerm(m, dt, path, k1=P["k1pp"], k2=P["k2pp"])
        self.params = {"sigma1": self.sigma1, "Kp": self.Kp, "k1pp": self.fr.params["k1"], "k2pp": self.fr.params["k2"]}

    def force(self, Dx, hx, Cx, e, edot, xd_dot, xd_ddot):
        s = edot + self.sigma1 * e  # eq. (9)
        Fr = self.fr.compute(s, None)
        # eq. (32): Dx (xd_ddot - sigma1 edot) + Cx (xd_dot - sigma1 e) + Gx + Fr - Kp s
        Fx = Dx @ (xd_ddot - self.sigma1 * edot) + hx - Cx @ s + Fr - self.Kp * s
        return Fx, s

    def reset(self):
        self.fr.reset()

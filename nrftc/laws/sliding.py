"""NRFTC (paper eqs. 15-18) and the laws that share its structure: NTSMC (surface 10), FTSMC (11)."""

from __future__ import annotations

from typing import Any, ClassVar

from ..exceptions import ConfigError
from ..robust_terms import RobustTerm, robust_term_class
from ..surfaces import SlidingSurface, surface_class
from .base import ControlLaw


class NRFTCLaw(ControlLaw):
    r"""``Fx = Feq + Fre`` (eq. 16; the controller adds ``Ff``, eq. 18).

    * ``Feq = Dx (xd_ddot + a_eq(e, edot)) + Cx xdot + Gx`` (eq. 15; ``a_eq`` from the surface),
    * ``Fre = Dx u(s, g)`` from the robust term (eqs. 17, 26, 27 or 29).

    With the exact model this gives ``sdot = g u``: the surface is reached in finite
    time and the error then converges in the finite time of eq. (25). Any registered
    surface and robust term can be combined; the paper's NRFTC is ``nfts`` with
    ``super_twisting``.
    """

    name = "nrftc"
    equation = "15-18"
    default_surface: ClassVar[str] = "nfts"
    default_robust: ClassVar[str] = "super_twisting"
    fixed_surface: ClassVar[str | None] = None

    @classmethod
    def resolve_parts(cls, surface: str | None, robust: str | None) -> tuple[str, str]:
        """The surface and robust-term names this law uses, defaults filled in."""
        if cls.fixed_surface is not None and surface not in (None, cls.fixed_surface):
            raise ConfigError(
                "surface",
                surface,
                f"law {cls.name!r} uses surface {cls.fixed_surface!r} (eq. of its name); "
                "use law 'nrftc' to combine other surfaces",
            )
        return surface or cls.fixed_surface or cls.default_surface, robust or cls.default_robust

    @classmethod
    def parameter_names(cls, surface, robust):
        sname, rname = cls.resolve_parts(surface, robust)
        out = dict(surface_class(sname).defaults)
        out.update(robust_term_class(rname).defaults)
        return out

    def __init__(
        self,
        m: int,
        dt: float,
        params: dict[str, Any],
        surface: str | None = None,
        robust: str | None = None,
        path: str = "params",
    ):
        sname, rname = self.resolve_parts(surface, robust)
        scls, rcls = surface_class(sname), robust_term_class(rname)
        self.surface: SlidingSurface = scls(m, path, **{k: v for k, v in params.items() if k in scls.defaults})
        self.robust: RobustTerm = rcls(m, dt, path, **{k: v for k, v in params.items() if k in rcls.defaults})

    def force(self, Dx, hx, Cx, e, edot, xd_dot, xd_ddot):
        s, a_eq, g = self.surface.evaluate(e, edot)
        u = self.robust.compute(s, g)
        return Dx @ (xd_ddot + a_eq + u) + hx, s  # eqs. (15)-(16) with Fre = Dx u

    def reset(self):
        self.robust.reset()


class NTSMCLaw(NRFTCLaw):
    """The paper's NTSMC baseline: surface (10) with its equivalent control and NRFTC's robust term."""

    name = "ntsmc"
    equation = "10"
    fixed_surface = "nts"


class FTSMCLaw(NRFTCLaw):
    """FTSMC: surface (11); singular as e -> 0 with edot != 0 (raises SingularityError), as the paper says."""

    name = "ftsmc"
    equation = "11"
    fixed_surface = "fts"

"""Control-law registry: ``nrftc`` (eqs. 15-18), ``ntsmc`` (surface 10), ``ftsmc`` (surface 11), ``lsmc`` (32)."""

from __future__ import annotations

from ..exceptions import UnknownName
from .base import ControlLaw
from .lsmc import LSMCLaw
from .sliding import FTSMCLaw, NRFTCLaw, NTSMCLaw

LAWS: dict[str, type[ControlLaw]] = {
    "nrftc": NRFTCLaw,
    "ntsmc": NTSMCLaw,
    "ftsmc": FTSMCLaw,
    "lsmc": LSMCLaw,
}


def register_law(name: str, cls: type[ControlLaw]) -> None:
    """Make ``cls`` usable as ``law: name``."""
    if not (isinstance(cls, type) and issubclass(cls, ControlLaw)):
        raise TypeError(f"register_law({name!r}, ...): expected a ControlLaw subclass, got {cls!r}")
    LAWS[name] = cls


def law_class(name: str, path: str = "law") -> type[ControlLaw]:
    """Look a law up by name; UnknownName lists the known ones."""
    try:
        return LAWS[name]
    except (KeyError, TypeError):
        raise UnknownName(path, name, "control law", sorted(LAWS)) from None


__all__ = ["LAWS", "ControlLaw", "FTSMCLaw", "LSMCLaw", "NRFTCLaw", "NTSMCLaw", "law_class", "register_law"]

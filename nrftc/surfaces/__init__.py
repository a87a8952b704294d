"""Sliding-surface registry: ``linear`` (eq. 9), ``nts`` (10), ``fts`` (11), ``nfts`` (12).

Register your own with :func:`register_surface`; it is then usable by name in YAML::

    from nrftc.surfaces import SlidingSurface, register_surface
    register_surface("my_surface", MySurface)
"""

from __future__ import annotations

from ..exceptions import UnknownName
from .base import SlidingSurface
from .fts import FTSSurface
from .linear import LinearSurface
from .nfts import NFTSSurface
from .nts import NTSSurface

SURFACES: dict[str, type[SlidingSurface]] = {
    "linear": LinearSurface,
    "nts": NTSSurface,
    "fts": FTSSurface,
    "nfts": NFTSSurface,
}


def register_surface(name: str, cls: type[SlidingSurface]) -> None:
    """Make ``cls`` usable as ``surface: name`` (replaces an existing entry of that name)."""
    if not (isinstance(cls, type) and issubclass(cls, SlidingSurface)):
        raise TypeError(f"register_surface({name!r}, ...): expected a SlidingSurface subclass, got {cls!r}")
    SURFACES[name] = cls


def surface_class(name: str, path: str = "surface") -> type[SlidingSurface]:
    """Look a surface up by name.

    Raises:
        UnknownName: not registered, listing the known names.
    """
    try:
        return SURFACES[name]
    except (KeyError, TypeError):
        raise UnknownName(path, name, "sliding surface", sorted(SURFACES)) from None


__all__ = [
    "SURFACES",
    "FTSSurface",
    "LinearSurface",
    "NFTSSurface",
    "NTSSurface",
    "SlidingSurface",
    "register_surface",
    "surface_class",
]

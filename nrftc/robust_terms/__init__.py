"""Robust-term registry: ``sign`` (eq. 17), ``saturation`` (27-28), ``continuous`` (26), ``super_twisting`` (29).

Register your own with :func:`register_robust_term`; it is then usable by name in YAML.
"""

from __future__ import annotations

from ..exceptions import UnknownName
from .base import RobustTerm
from .continuous import ContinuousTerm
from .saturation import SaturationTerm
from .sign import SignTerm
from .super_twisting import SuperTwistingTerm

ROBUST_TERMS: dict[str, type[RobustTerm]] = {
    "sign": SignTerm,
    "saturation": SaturationTerm,
    "continuous": ContinuousTerm,
    "super_twisting": SuperTwistingTerm,
}


def register_robust_term(name: str, cls: type[RobustTerm]) -> None:
    """Make ``cls`` usable as ``robust: name`` (replaces an existing entry of that name)."""
    if not (isinstance(cls, type) and issubclass(cls, RobustTerm)):
        raise TypeError(f"register_robust_term({name!r}, ...): expected a RobustTerm subclass, got {cls!r}")
    ROBUST_TERMS[name] = cls


def robust_term_class(name: str, path: str = "robust") -> type[RobustTerm]:
    """Look a robust term up by name.

    Raises:
        UnknownName: not registered, listing the known names.
    """
    try:
        return ROBUST_TERMS[name]
    except (KeyError, TypeError):
        raise UnknownName(path, name, "robust term", sorted(ROBUST_TERMS)) from None


__all__ = [
    "ROBUST_TERMS",
    "ContinuousTerm",
    "RobustTerm",
    "SaturationTerm",
    "SignTerm",
    "SuperTwistingTerm",
    "register_robust_term",
    "robust_term_class",
]

"""The two operations every plug-in registry shares: register a class by name, look one up by name.

Each family keeps its explicit registry dict in its subpackage's ``__init__.py``
(``SURFACES``, ``ROBUST_TERMS``, ``LAWS``, ``TRAJECTORIES``, ...), so every known
name is visible in one place; these helpers only check and report.
"""

from __future__ import annotations

from collections.abc import Mapping

from .exceptions import UnknownName


def register(registry: dict[str, type], name: str, cls: type, base: type, replace: bool = False) -> None:
    """Add ``cls`` to ``registry`` under ``name`` after checking both.

    Raises:
        TypeError: ``name`` is not a non-empty string, or ``cls`` is not a subclass of ``base``.
        ValueError: ``name`` is taken by another class and ``replace`` is false.
    """
    if not isinstance(name, str) or not name.strip():
        raise TypeError(f"registry name must be a non-empty string, got {name!r}")
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise TypeError(f"{cls!r} is not a subclass of {base.__module__}.{base.__qualname__}")
    if name in registry and registry[name] is not cls and not replace:
        raise ValueError(
            f"{name!r} is already registered as {registry[name].__qualname__}; pass replace=True to override"
        )
    registry[name] = cls


def lookup(registry: Mapping[str, type], name: object, path: str, kind: str) -> type:
    """Return ``registry[name]``.

    Raises:
        UnknownName: not registered; the message names ``path`` and lists the known names.
    """
    try:
        return registry[name]  # type: ignore[index]
    except (KeyError, TypeError):
        raise UnknownName(path, name, kind, sorted(registry)) from None

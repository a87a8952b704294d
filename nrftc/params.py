"""Small validators shared by every plug-in that takes parameters from YAML or a dict.

Each validator takes the value, its key path (for the error message) and the
rule, and either returns the value in canonical form or raises
:class:`~nrftc.exceptions.ConfigError` naming the path, the value and the rule.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .exceptions import ConfigError


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)


def as_float(
    value: Any,
    path: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> float:
    """Return ``value`` as a finite float obeying the given bounds.

    Args:
        value: the value to check.
        path: its key path, e.g. ``controllers[0].params.lambda1``.
        gt, ge, lt, le: optional strict / non-strict bounds.

    Raises:
        ConfigError: not a finite number, or out of bounds.
    """
    if not _is_number(value) or not math.isfinite(float(value)):
        raise ConfigError(path, value, "expected a finite number")
    x = float(value)
    if gt is not None and not x > gt:
        raise ConfigError(path, value, f"must be > {gt:g}")
    if ge is not None and not x >= ge:
        raise ConfigError(path, value, f"must be >= {ge:g}")
    if lt is not None and not x < lt:
        raise ConfigError(path, value, f"must be < {lt:g}")
    if le is not None and not x <= le:
        raise ConfigError(path, value, f"must be <= {le:g}")
    return x


def as_int(value: Any, path: str, *, ge: int | None = None, odd: bool = False) -> int:
    """Return ``value`` as an int (``odd``: a positive odd integer, as the paper's exponents)."""
    if isinstance(value, bool) or not (
        isinstance(value, (int, np.integer)) or (_is_number(value) and float(value).is_integer())
    ):
        raise ConfigError(path, value, "expected an integer" + (" (positive and odd)" if odd else ""))
    n = int(value)
    if odd and (n <= 0 or n % 2 == 0):
        raise ConfigError(path, value, "must be a positive odd integer")
    if ge is not None and n < ge:
        raise ConfigError(path, value, f"must be >= {ge}")
    return n


def as_vector(
    value: Any,
    n: int,
    path: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    broadcast: bool = True,
) -> np.ndarray:
    """Return ``value`` as a float array of shape (n,).

    A scalar is broadcast to all ``n`` entries when ``broadcast`` is true (the
    paper writes diagonal gain matrices as one number when all are equal).

    Raises:
        ConfigError: wrong length, non-finite entry, or an entry out of bounds.
    """
    if _is_number(value) and broadcast:
        arr = np.full(n, float(value))
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(path, value, f"expected a number or a list of {n} numbers") from None
        if arr.shape != (n,):
            what = f"a number or a list of {n} numbers" if broadcast else f"a list of {n} numbers"
            raise ConfigError(path, value, f"expected {what} (one per task axis or joint)")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(path, value, "entries must be finite numbers")
    if gt is not None and not np.all(arr > gt):
        raise ConfigError(path, value, f"every entry must be > {gt:g}")
    if ge is not None and not np.all(arr >= ge):
        raise ConfigError(path, value, f"every entry must be >= {ge:g}")
    return arr


def as_choice(value: Any, path: str, choices: list[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise with the valid ones."""
    if value not in choices:
        raise ConfigError(path, value, f"must be one of: {', '.join(map(str, choices))}")
    return value


def take(params: Mapping[str, Any], defaults: Mapping[str, Any], path: str) -> dict[str, Any]:
    """Merge ``params`` over ``defaults``, refusing keys that are not in ``defaults``.

    Args:
        params: user-given parameters (may be None).
        defaults: every valid key with its default value.
        path: key path of ``params`` for messages.

    Returns:
        A new dict with every key of ``defaults``.

    Raises:
        ConfigError: an unknown key (with the closest valid one and the full list).
    """
    from .exceptions import check_keys

    check_keys(params or {}, defaults.keys(), path)
    out = dict(defaults)
    out.update(params or {})
    return out

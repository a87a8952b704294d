"""Compiled kernels (numba) for the per-step hot paths: the control step and the plant step.

The built-in plug-ins write their per-axis math once, as plain Python functions of floats in
the subset numba compiles (see e.g. :func:`nrftc.surfaces.nfts.nfts_axis`); the plain-Python
path calls those functions directly, and the kernels here compile the same functions into one
step. A plug-in without such a function (a user's) runs on the plain-Python path.

Compilation happens once per machine and is cached on disk (numba's ``cache=True``: next to
the module in ``__pycache__``, or numba's user cache when the package folder is read-only);
later processes load the cached machine code. ``NRFTC_JIT=0`` in the environment turns every
kernel off (plain Python everywhere), for debugging or a platform numba does not support.

numba is imported only here and only when a kernel is first needed, so ``import nrftc`` and
``nrftc --help`` never pay for it.
"""

from __future__ import annotations

import os
from functools import cache
from typing import Any


@cache
def jit_enabled() -> bool:
    """True when the compiled kernels are used: numba imports and ``NRFTC_JIT`` is not ``0``."""
    if os.environ.get("NRFTC_JIT", "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a dependency; this guards a broken install
        return False
    return True


def njit(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit`` with the project's defaults: ``cache=True`` (compiled once, then loaded from disk).

    Only call it from a kernel module, which is imported after :func:`jit_enabled` said yes.
    """
    import numba

    kwargs.setdefault("cache", True)
    return numba.njit(*args, **kwargs)

"""Compiled kernels (numba) for the per-step hot paths: the control step and the plant step.

The built-in plug-ins write their per-axis math once, as plain Python functions of floats in
the subset numba compiles (see e.g. :func:`nrftc.surfaces.nfts.nfts_axis`); the plain-Python
path calls those functions directly, and the kernels here compile the same functions into one
step. A plug-in without such a function (a user's) runs on the plain-Python path.

Compilation happens once per machine and is cached on disk (numba's ``cache=True``: next to
the module in ``__pycache__``, or numba's user cache when the package folder is read-only);
later processes load the cached machine code. numba keys a cache on the kernel module's own file, so a
kernel module calls :func:`drop_stale_cache` with the files whose functions it compiles in (the plug-ins'
``AXIS`` functions): an edit there discards the cache too. ``NRFTC_JIT=0`` in the environment turns every
kernel off (plain Python everywhere), for debugging or a platform numba does not support.

numba is imported only here and only when a kernel is first needed, so ``import nrftc`` and
``nrftc --help`` never pay for it.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable
from functools import cache
from pathlib import Path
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


def warm() -> bool:
    """Compile (or load from the cache) every kernel now; True if the kernels are on.

    A run does this when it builds its first controller. Call it before starting worker processes
    (``nrftc sweep`` does) so that they load the cache instead of each compiling it at once.
    """
    if not jit_enabled():
        return False
    from . import control, plant  # noqa: F401  (compile or load the cached control and plant steps)

    return True


def njit(*args: Any, **kwargs: Any) -> Any:
    """``numba.njit`` with the project's defaults: ``cache=True`` (compiled once, then loaded from disk).

    Only call it from a kernel module, which is imported after :func:`jit_enabled` said yes.
    """
    import numba

    kwargs.setdefault("cache", True)
    return numba.njit(*args, **kwargs)


def drop_stale_cache(module_file: str, sources: Iterable[str]) -> bool:
    """Delete the numba cache of the kernel module ``module_file`` if it or any of ``sources`` changed.

    numba invalidates a cached function when the file that defines it changes, but not when a function
    it compiled in from another file does; this keeps a SHA-256 of all of them beside the cache
    (``__pycache__/<module>.sources.sha256``) and removes the module's ``.nbi``/``.nbc`` files when it
    differs. A read-only package folder is left alone (numba then caches in its user folder, and a
    reinstall that changes the sources also changes the module's own file).

    Args:
        module_file: the kernel module's ``__file__``.
        sources: the source files whose functions the module's kernels compile in.

    Returns:
        True if a stale cache was removed (or there was none and a stamp was written).
    """
    here = Path(module_file)
    digest = hashlib.sha256()
    for src in (str(here), *sorted(set(sources))):
        digest.update(src.encode() + b"\0" + Path(src).read_bytes())
    folder = here.parent / "__pycache__"
    stamp = folder / f"{here.stem}.sources.sha256"
    try:
        if stamp.read_text() == digest.hexdigest():
            return False
    except OSError:
        pass
    try:
        folder.mkdir(exist_ok=True)
        for old in folder.glob(f"{here.stem}.*.nb[ic]"):
            old.unlink()
        stamp.write_text(digest.hexdigest())
    except OSError:  # pragma: no cover - a read-only install
        return False
    return True

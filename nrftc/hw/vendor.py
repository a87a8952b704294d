"""What the robot adapters (:mod:`nrftc.hw.ur`, :mod:`nrftc.hw.franka`) share: a vendor's error on one line, and a
vendor's joint array checked before it reaches the loop."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def one_line(err: BaseException) -> str:
    """The text of a vendor's exception on one line (its own line breaks and runs of blanks as one blank)."""
    return " ".join(str(err).split()) or type(err).__name__


def joint_array(values: Any, what: str, joints: Sequence[str], error: type[Exception]) -> np.ndarray:
    """A vendor's per-joint ``values`` as floats (len(joints),), in the vendor's joint order.

    Args:
        values: what the vendor's call returned (a list, a tuple, an array).
        what: the call or field, for the message (``ur_rtde's getActualQ()``).
        joints: the vendor's joint names, in its order (their number is the size expected).
        error: the exception class to raise.

    Raises:
        error: not numbers, another size, or a value that is not finite (one line naming the joint).
    """
    try:
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise error(f"{what} gave {values!r:.200}, not {len(joints)} numbers") from None
    if arr.shape != (len(joints),):
        raise error(f"{what} gave {values!r:.200}: {arr.size} values, expected {len(joints)} ({', '.join(joints)})")
    if not np.isfinite(arr).all():
        j = int(np.argmax(~np.isfinite(arr)))
        raise error(f"{what} gave a non-finite value for {joints[j]}: {arr.tolist()!r}")
    return arr


def checked_command(
    tau: Any, effort: np.ndarray, names: Sequence[str], error: type[Exception], receiver: str
) -> np.ndarray:
    """The loop's torque command tau as floats (len(names),) [N m], in the model's joint order, before a vendor sees it.

    Args:
        tau: the command; effort: the effort limits (n,) [N m]; names: the model's joint names, for the message;
        error: the exception class to raise; receiver: what it would have reached (``controller``, ``arm``).

    Raises:
        error: another size, a value that is not finite or above its limit (nothing is sent).
    """
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (len(names),):
        raise error(f"refused the torque command {tau.tolist()!r}: {tau.size} values, expected {len(names)}")
    bad = ~np.isfinite(tau) | (np.abs(tau) > effort * (1 + 1e-12))
    if bad.any():
        j = int(np.argmax(bad))
        raise error(f"refused the torque command {tau.tolist()!r} before it reached the {receiver}: joint "
                    f"{names[j]} not finite or above its effort limit {effort[j]:g} N m")  # fmt: skip
    return tau


__all__ = ["checked_command", "joint_array", "one_line"]

"""Base class of the robust (reaching) terms (paper eqs. 17, 26, 27, 29)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np


class RobustTerm(ABC):
    r"""A robust term ``u(s, g)`` per task axis, as an acceleration [m/s^2 or rad/s^2].

    NRFTC applies it as the force ``Fre = Dx u`` (eqs. 17, 26, 27, 29 all carry the
    ``Dx`` factor); with the equivalent control in place, ``sdot = g * u`` where
    ``g = ds/d(xddot)`` from the surface, so ``u`` must oppose ``s``.

    Subclasses set ``name``, ``equation``, ``defaults`` and implement :meth:`validate`
    and :meth:`compute`; a term with internal state overrides :meth:`reset`.

    Args:
        m: task dimension.
        dt: control period [s] (for terms that integrate).
        path: key path of the parameters, for error messages.
        **params: the term's parameters (a subset of ``defaults``).
    """

    name: ClassVar[str] = ""
    equation: ClassVar[str] = ""
    defaults: ClassVar[dict[str, Any]] = {}

    def __init__(self, m: int, dt: float, path: str = "params", **params: Any):
        self.m = int(m)
        self.dt = float(dt)
        merged = dict(self.defaults)
        merged.update(params)
        self.params: dict[str, Any] = self.validate(merged, self.m, path)

    @classmethod
    @abstractmethod
    def validate(cls, params: dict[str, Any], m: int, path: str) -> dict[str, Any]:
        """Check ``params`` and return them in canonical form; raise ParameterError otherwise."""

    @abstractmethod
    def compute(self, s: np.ndarray, g: np.ndarray) -> np.ndarray:
        """Return u (m,) for the sliding variable s (m,) and the gain g = ds/d(xddot) (m,).

        A term with state advances it by one control period per call.
        """

    def reset(self) -> None:
        """Clear internal state (no-op for memoryless terms)."""

    def __repr__(self) -> str:
        shown = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in self.params.items()}
        return f"{type(self).__name__}({shown})"

"""Force compensation ``Ff`` (paper eq. 18): ``bound`` (the paper), ``measured``, ``none``."""

from __future__ import annotations

from typing import Any

import numpy as np

from .exceptions import ConfigError, UnknownName
from .params import as_float, as_vector

#: name -> (description, parameters with defaults)
FORCE_COMPENSATION: dict[str, tuple[str, dict[str, Any]]] = {
    "bound": ("Ff = Kf f_bar, constant (eq. 18, the paper's)", {"Kf": 1.0, "f_bar": None}),
    "measured": ("Ff = Kf f(t) from a sensed force (f_ext passed to compute)", {"Kf": 1.0}),
    "none": ("Ff = 0", {}),
}


class ForceCompensation:
    """The term ``Ff`` added to the task force.

    Args:
        kind: ``"bound"``, ``"measured"`` or ``"none"``.
        m: task dimension.
        Kf: human input force gain (dimensionless, >= 0; paper: 1).
        f_bar: bound on the human force (m,) [N], >= 0, required for ``bound``
            (paper: [5.6, 5.6] for |f| <= 5.5).
        path: key path for messages.
    """

    def __init__(self, kind: str, m: int, Kf: Any = 1.0, f_bar: Any = None, path: str = "params"):
        if kind not in FORCE_COMPENSATION:
            raise UnknownName("force_compensation", kind, "force compensation", sorted(FORCE_COMPENSATION))
        self.kind = kind
        self.m = m
        self.Kf = as_float(Kf, f"{path}.Kf", ge=0)
        self.f_bar = None
        self._constant = np.zeros(m)
        if kind == "bound":
            if f_bar is None:
                raise ConfigError(f"{path}.f_bar", None, "force_compensation 'bound' needs f_bar, the bound on |f| [N]")
            self.f_bar = as_vector(f_bar, m, f"{path}.f_bar", ge=0)
            self._constant = self.Kf * self.f_bar  # eq. (18)

    def value(self, f_ext: np.ndarray | None) -> np.ndarray | None:
        """Return Ff (m,) [N], or None when it is zero.

        Raises:
            ValueError: ``measured`` without a sensed force.
        """
        if self.kind == "bound":
            return self._constant
        if self.kind == "measured":
            if f_ext is None:
                raise ValueError("force_compensation 'measured' needs f_ext, the sensed human force (m,) [N]")
            return self.Kf * np.asarray(f_ext, dtype=float)
        return None

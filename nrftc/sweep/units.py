"""Units and names of sweep metrics and axes: what figure labels and threshold checks read.

A metric's unit is declared once here (:data:`METRIC_UNITS`); a per-axis metric has one unit for
a translational task axis and one for a rotational one (named ``r...``). An axis's unit comes from
the sweep file's ``unit:`` or, for the keys known here, :data:`AXIS_UNITS`. ``"1"`` is
dimensionless by declaration.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

#: units of the axis keys the figures know (an axis's ``unit:`` overrides; ``urdf.mass.LINK`` as ``urdf.mass``)
AXIS_UNITS = {
    "urdf.mass": "kg",
    "robot.model_error.mass_scale": "1",
    "robot.model_error.payload_mass": "kg",
    "human_force.amplitude": "N",
    "sim.T": "s",
    "sim.dt": "s",
    "sim.control_dt": "s",
    "seed": "1",
}

#: each metric's unit: a per-axis metric's ``(translational axis, rotational axis)`` units, a scalar's one unit;
#: "1" is dimensionless by declaration (a fraction, a count of steps)
METRIC_UNITS: dict[str, tuple[str, str] | str] = {
    "rms": ("m", "rad"),
    "mean_abs": ("m", "rad"),
    "rms_after": ("m", "rad"),
    "max_abs_after": ("m", "rad"),
    "settling_time": ("s", "s"),
    "chattering_tv": ("N/s", "N m/s"),
    "chattering_hf": ("1", "1"),
    "chattering_ap": ("(m/s^2)^2", "(rad/s^2)^2"),
    "max_abs_tau": "N m",
    "duration": "s",
    "effort.rms": "N m",
    "torque_saturated_steps": "1",
    "regularized_steps": "1",
    "sigma_min": "J's units",
    "joint_limit_violations": "1",
    "orientation_error_max_after": "rad",
    "position_error_max_after": "m",
}
#: metrics that count steps (an upper bound of 0 is meaningful: "never")
COUNT_METRICS = ("torque_saturated_steps", "regularized_steps", "joint_limit_violations")
#: metrics that are fractions, in [0, 1]
FRACTION_METRICS = ("chattering_hf",)
#: the human-readable name of each metric (figure labels)
METRIC_LABELS = {
    "rms": "RMS e",
    "mean_abs": "mean |e|",
    "rms_after": "RMS e after",
    "max_abs_after": "max |e| after",
    "settling_time": "settling time",
    "chattering_tv": "chattering TV of Fx",
    "chattering_hf": "HF fraction of Fx",
    "chattering_ap": "averaged power of ds/dt",
    "max_abs_tau": "max |tau|",
    "duration": "run duration",
    "effort.rms": "RMS torque",
    "torque_saturated_steps": "saturated steps",
    "regularized_steps": "regularized steps",
    "sigma_min": "min singular value of J",
    "joint_limit_violations": "steps over joint limits",
    "orientation_error_max_after": "max orientation error after",
    "position_error_max_after": "max position error after",
}


def metric_unit(metric: str, task_axes: Sequence[str]) -> str:
    """The unit of a metric column or of a per-axis metric's worst axis (``max_abs_after`` over ``task_axes``).

    A rotational task axis is named ``r...``; a worst axis over translational and rotational axes
    mixes m and rad (``m or rad``). ``"1"``: dimensionless by declaration.
    """
    base, _, ax = metric.partition(".")
    unit = METRIC_UNITS.get(metric, METRIC_UNITS.get(base, ""))
    if not isinstance(unit, tuple):
        return unit
    if ax:
        return unit[1] if ax.startswith("r") else unit[0]
    kinds = {unit[1] if a.startswith("r") else unit[0] for a in task_axes} or {unit[0]}
    return " or ".join(sorted(kinds, key=lambda u: u != unit[0]))


def geometric(values: tuple[Any, ...]) -> bool:
    """True for 3 or more positive numbers closer to a geometric than to an arithmetic progression."""
    nums = sorted(float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool))
    if len(nums) < 3 or len(nums) != len(values) or nums[0] <= 0:
        return False
    pairs = list(itertools.pairwise(nums))
    lin = [b - a for a, b in pairs]
    logs = [math.log(b / a) for a, b in pairs]

    def spread(xs: list[float]) -> float:
        m = sum(xs) / len(xs)
        return (max(xs) - min(xs)) / m if m > 0 else math.inf

    return spread(logs) < spread(lin)


__all__ = [
    "AXIS_UNITS",
    "COUNT_METRICS",
    "FRACTION_METRICS",
    "METRIC_LABELS",
    "METRIC_UNITS",
    "geometric",
    "metric_unit",
]

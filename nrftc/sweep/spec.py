"""Sweep files: read, validate and describe a sweep before any point is built.

A sweep file (YAML, the same safe loader as experiment configs)::

    name: paper_mass_gain
    base: ../paper_table2.yaml          # relative to the sweep file; or an inline config under `config:`
    set: {sim.T: 6}                     # overrides applied to every point (the syntax of `run --set`)
    controllers: [NRFTC, LSMC]          # optional subset, by name
    axes:                               # each axis: a key path and its values
      - {key: robot.model_error.mass_scale, values: [0.5, 1.0, 2.0]}
      - {key: "controllers[NRFTC].params.k2", logspace: [0, 2, 9], unit: "m/s^3"}
    mode: grid                          # grid | random | latin (with `samples:`)
    samples: 32                         # random / latin only
    repeats: 1                          # Monte Carlo repeats; per-point seeds derived from `seed:`
    seed: 0
    success: {max_abs_after: 1.0e-3}    # per-metric thresholds that define "works"

Axis values: ``values: [...]``, ``linspace: [a, b, n]``, ``logspace: [a, b, n]`` (10^a .. 10^b),
``range: [start, stop, step]`` (stop excluded); for ``random``/``latin`` also the continuous
``uniform: [lo, hi]`` and ``loguniform: [lo, hi]``. A key path is any config key path (as for
``nrftc run --set``), with controllers addressed by index or by name (``controllers[NRFTC]``),
or the sweep-only ``urdf.mass`` / ``urdf.mass.LINK`` (see :mod:`nrftc.sweep.urdf_variants`).
An axis's ``unit:`` labels it in the figures (known keys have one: :data:`~nrftc.sweep.units.AXIS_UNITS`;
an axis without one is a warning before the run).

A success threshold that no run can meet (an upper bound below 0: every metric is >= 0; a fraction
above 1; min above max; a metric the task does not have) is an error; ``metric: 0`` on a measured
error is a warning (only an exact zero meets it).

Every error is one line naming the sweep file, the key path, the bad value and what is valid.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..exceptions import ConfigError, NrftcError, suggestion
from .units import AXIS_UNITS, COUNT_METRICS, FRACTION_METRICS, METRIC_LABELS, METRIC_UNITS, geometric, metric_unit

SWEEP_KEYS = (
    "name",
    "description",
    "base",
    "config",
    "set",
    "controllers",
    "axes",
    "mode",
    "samples",
    "repeats",
    "seed",
    "success",
)
MODES = ("grid", "random", "latin")
#: points (axis combinations x repeats) above which a sweep needs ``--yes`` / ``yes=True``
POINT_LIMIT = 5000
#: metrics with one value per task axis (column ``<metric>.<axis>``)
PER_AXIS_METRICS = (
    "rms",
    "mean_abs",
    "rms_after",
    "max_abs_after",
    "settling_time",
    "chattering_tv",
    "chattering_hf",
    "chattering_ap",
)
#: metrics with one value per run (column name as here)
SCALAR_METRICS = (
    "duration",
    "effort.rms",
    "torque_saturated_steps",
    "regularized_steps",
    "sigma_min",
    "joint_limit_violations",
    "orientation_error_max_after",
    "position_error_max_after",
    "max_abs_tau",
)


class SweepError(ConfigError):
    """A bad value in a sweep file (key path, value and what is valid, in one line)."""


class SweepPointError(SweepError):
    """A point (or the ``set`` overrides) whose config does not validate; wraps the config's own error.

    Attributes:
        where: which point (or ``set``), with its axis values.
        cause: the underlying error.
    """

    def __init__(self, where: str, cause: Exception, source: str = ""):
        self.where = where
        self.cause = cause
        super().__init__(where, getattr(cause, "value", None), str(cause), source)
        Exception.__init__(self, f"{source}: {where}: {cause}" if source else f"{where}: {cause}")


class TooManyPoints(SweepError):
    """A sweep with more points than :data:`POINT_LIMIT` and no ``--yes``."""


class SchedulerUnreachable(NrftcError, ConnectionError):
    """A Dask scheduler address that does not answer (or is malformed)."""


@dataclass(frozen=True)
class Axis:
    """One sweep axis.

    Attributes:
        key: the key path as written (``controllers[NRFTC].params.k2``); also the column name
            unless ``name`` is given.
        column: the results-table column of this axis.
        values: the discrete values (grid, or sampled from in random/latin mode); empty for a
            continuous axis.
        low, high: bounds of a continuous axis (``uniform``/``loguniform``).
        log: a continuous axis sampled uniformly in log10.
        unit: the axis's unit (the axis's ``unit:``, else from :data:`AXIS_UNITS`; "" unknown, "1" dimensionless).
        scale: ``log`` for values spaced evenly in log10 (``logspace``, ``loguniform``, or ``values`` in a
            geometric progression), else ``linear``: how figures draw the axis.
    """

    key: str
    column: str
    values: tuple[Any, ...] = ()
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    unit: str = ""
    scale: str = "linear"

    @property
    def continuous(self) -> bool:
        """True for a ``uniform``/``loguniform`` axis."""
        return not self.values


@dataclass
class SweepSpec:
    """A validated sweep file (see the module docstring).

    Attributes:
        name: sweep name (default: the file stem).
        source: the sweep file ("" for a dict).
        base_config: the base experiment config (a dict, before ``set``).
        base_source: the base config's file (or the sweep file for an inline ``config:``).
        base_dir: the folder relative paths of the base config resolve against.
        set: overrides for every point, ``key.path=value`` strings (controller names allowed).
        controllers: the subset of controllers to run, by name (None: all).
        axes: the axes.
        mode: ``grid``, ``random`` or ``latin``.
        samples: number of axis combinations in random/latin mode.
        repeats: Monte Carlo repeats of each combination.
        seed: the sweep seed (per-point seeds derive from it).
        success: metric -> ``{"max": x}`` / ``{"min": x}`` thresholds.
        description: free text.
        raw: the sweep file as read.
    """

    name: str
    source: str
    base_config: dict
    base_source: str
    base_dir: Path
    set: list[str]
    controllers: list[str] | None
    axes: list[Axis]
    mode: str
    samples: int
    repeats: int
    seed: int
    success: dict[str, dict[str, float]]
    description: str = ""
    raw: dict = field(default_factory=dict)

    @property
    def n_combinations(self) -> int:
        """Axis combinations (grid size, or ``samples``)."""
        if self.mode == "grid":
            return math.prod(len(a.values) for a in self.axes) if self.axes else 1
        return self.samples

    @property
    def n_points(self) -> int:
        """Points: combinations x repeats."""
        return self.n_combinations * self.repeats


def _err(path: str, value: Any, expected: str, source: str) -> SweepError:
    return SweepError(path, value, expected, source)


def _int(value: Any, path: str, source: str, ge: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < ge:
        raise _err(path, value, f"expected an integer >= {ge}", source)
    return int(value)


def _num(value: Any, path: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise _err(path, value, "expected a finite number", source)
    return float(value)


def _scalar(value: Any, path: str, source: str) -> Any:
    """A value an axis may take: a finite number, a string, a bool, or a list/mapping of them."""
    if isinstance(value, float) and not math.isfinite(value):
        raise _err(path, value, "axis values must be finite", source)
    if value is None:
        raise _err(path, value, "axis values must not be null", source)
    return value


def _form_values(val: Any, p: str, source: str) -> tuple[tuple[Any, ...], float, float, bool]:
    if not isinstance(val, list) or not val:
        raise _err(p, val, "expected a non-empty list of values", source)
    return tuple(_scalar(v, f"{p}[{i}]", source) for i, v in enumerate(val)), 0.0, 0.0, False


def _form_range(val: Any, p: str, source: str) -> tuple[tuple[Any, ...], float, float, bool]:
    if not isinstance(val, list) or len(val) != 3:
        raise _err(p, val, "expected [start, stop, step]", source)
    a, b, step = (_num(v, p, source) for v in val)
    if step == 0 or (b - a) / step <= 0:
        raise _err(p, val, "the range is empty (stop is excluded; step must point from start to stop)", source)
    n = math.ceil((b - a) / step - 1e-12)
    ints = all(isinstance(v, int) and not isinstance(v, bool) for v in val)
    out = [int(val[0]) + k * int(val[2]) for k in range(n)] if ints else [a + k * step for k in range(n)]
    return tuple(out), 0.0, 0.0, False


def _spaced(log: bool) -> Callable[[Any, str, str], tuple[tuple[Any, ...], float, float, bool]]:
    """``linspace`` (``log`` false) or ``logspace``: ``[start, stop, count]`` evenly spaced (in log10)."""

    def parse(val: Any, p: str, source: str) -> tuple[tuple[Any, ...], float, float, bool]:
        import numpy as np

        if not isinstance(val, list) or len(val) != 3:
            raise _err(p, val, "expected [start, stop, count]", source)
        a, b = _num(val[0], p, source), _num(val[1], p, source)
        grid = np.linspace(a, b, _int(val[2], p + "[2]", source, ge=1))
        return tuple(float(v) for v in (10.0**grid if log else grid)), 0.0, 0.0, False

    return parse


def _bounds(log: bool) -> Callable[[Any, str, str], tuple[tuple[Any, ...], float, float, bool]]:
    """``uniform`` (``log`` false) or ``loguniform``: ``[low, high]``, sampled by mode random or latin."""

    def parse(val: Any, p: str, source: str) -> tuple[tuple[Any, ...], float, float, bool]:
        if not isinstance(val, list) or len(val) != 2:
            raise _err(p, val, "expected [low, high]", source)
        lo, hi = (_num(v, p, source) for v in val)
        if not hi > lo:
            raise _err(p, val, "expected low < high", source)
        if log and lo <= 0:
            raise _err(p, val, "loguniform bounds must be > 0", source)
        return (), lo, hi, log

    return parse


@dataclass(frozen=True)
class AxisForm:
    """One way to give an axis's values (a key of an axis mapping).

    Attributes:
        parse: ``parse(value, path, source) -> (values, low, high, log)``: a discrete form returns its
            values (and 0, 0, False), a continuous one ``()`` and its bounds and whether they are sampled in log.
        continuous: true for a form sampled by mode random or latin (no values of its own).
    """

    parse: Callable[[Any, str, str], tuple[tuple[Any, ...], float, float, bool]]
    continuous: bool = False


#: every form of an axis's values, in the order messages list them (a new form is one entry here)
AXIS_FORMS: dict[str, AxisForm] = {
    "values": AxisForm(_form_values),
    "linspace": AxisForm(_spaced(log=False)),
    "logspace": AxisForm(_spaced(log=True)),
    "range": AxisForm(_form_range),
    "uniform": AxisForm(_bounds(log=False), continuous=True),
    "loguniform": AxisForm(_bounds(log=True), continuous=True),
}
DISCRETE_FORMS = tuple(k for k, f in AXIS_FORMS.items() if not f.continuous)
CONTINUOUS_FORMS = tuple(k for k, f in AXIS_FORMS.items() if f.continuous)
#: the keys of an axis mapping
AXIS_KEYS = ("key", "name", *AXIS_FORMS, "unit")


def _axis_values(spec: dict, path: str, source: str, mode: str) -> tuple[tuple[Any, ...], float, float, bool]:
    forms = [k for k in AXIS_FORMS if k in spec]
    if not forms:
        raise _err(
            path,
            {k: v for k, v in spec.items() if k != "key"} or None,
            f"an axis needs its values: one of {', '.join(DISCRETE_FORMS)} (or {', '.join(CONTINUOUS_FORMS)} "
            "with mode random/latin)",
            source,
        )
    if len(forms) > 1:
        raise _err(f"{path}.{forms[1]}", spec[forms[1]], f"give one of {', '.join(forms)}, not several", source)
    form = forms[0]
    if AXIS_FORMS[form].continuous and mode == "grid":
        raise _err(
            f"{path}.{form}",
            spec[form],
            "a continuous axis needs mode random or latin; for a grid use linspace/logspace",
            source,
        )
    return AXIS_FORMS[form].parse(spec[form], f"{path}.{form}", source)


def format_override(key: str, value: Any) -> str:
    """``key=value`` with the value written so that the YAML resolver reads it back exactly (floats by repr)."""
    return f"{key}={json.dumps(value)}"


def _parse_set(value: Any, source: str) -> list[str]:
    if value is None:
        return []
    if isinstance(value, Mapping):
        return [format_override(str(k), v) for k, v in value.items()]
    if isinstance(value, list) and all(isinstance(v, str) and "=" in v for v in value):
        return list(value)
    raise _err("set", value, "expected a mapping key.path: value (or a list of 'key.path=value' strings)", source)


def _parse_success(value: Any, source: str) -> dict[str, dict[str, float]]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise _err("success", value, "expected a mapping metric: threshold, e.g. {max_abs_after: 1.0e-3}", source)
    out: dict[str, dict[str, float]] = {}
    known = list(PER_AXIS_METRICS) + list(SCALAR_METRICS)
    for k, v in value.items():
        p = f"success.{k}"
        base = str(k).split(".")[0]
        if str(k) not in SCALAR_METRICS and base not in PER_AXIS_METRICS:
            raise _err(p, v, f"unknown metric{suggestion(str(k), known)}; metrics: {', '.join(known)}", source)
        if isinstance(v, Mapping):
            bad = [b for b in v if b not in ("min", "max")]
            if bad or not v:
                raise _err(p, v, "expected a number (upper bound) or {max: x} / {min: x}", source)
            out[str(k)] = {b: _num(x, f"{p}.{b}", source) for b, x in v.items()}
        else:
            out[str(k)] = {"max": _num(v, p, source)}
        _check_reachable(str(k), out[str(k)], v, p, source)
    return out


def _check_reachable(metric: str, bounds: dict[str, float], raw: Any, path: str, source: str) -> None:
    """Refuse a threshold that no run can meet: every metric is >= 0, a fraction <= 1, min above max."""
    base = metric.split(".")[0] if metric not in SCALAR_METRICS else metric
    unit = METRIC_UNITS.get(metric) or METRIC_UNITS.get(base, "")
    shown = f" [{unit[0] if isinstance(unit, tuple) else unit}]" if unit and unit != ("1", "1") and unit != "1" else ""
    hi, lo = bounds.get("max"), bounds.get("min")
    if hi is not None and hi < 0:
        raise _err(
            path, raw, f"nothing can meet it: {metric} is >= 0{shown}, so `<= {hi:g}` fails at every point", source
        )
    if lo is not None and base in FRACTION_METRICS and lo > 1:
        raise _err(path, raw, f"nothing can meet it: {metric} is a fraction in [0, 1], so `>= {lo:g}` fails", source)
    if hi is not None and lo is not None and lo > hi:
        raise _err(path, raw, f"nothing can meet it: min {lo:g} is above max {hi:g}", source)


def success_warnings(spec: SweepSpec, prep: Any) -> list[str]:
    """One-line warnings given before any work: thresholds hardly any run can meet, axes without a unit.

    ``metric: 0`` on a measured error or time (only an exact zero meets it; a count of steps may
    well be 0); ``duration: {min: x}`` beyond the base's ``sim.T`` (a run lasts at most T).
    """
    out: list[str] = []
    where = f"{spec.source}: " if spec.source else ""
    for metric, bounds in spec.success.items():
        base = metric.split(".")[0] if metric not in SCALAR_METRICS else metric
        if bounds.get("max") == 0 and base not in COUNT_METRICS:
            out.append(
                f"warning: {where}success.{metric}: <= 0 is met only by an exact zero; almost every point will fail"
            )
        T = getattr(prep, "base_T", None)
        if metric == "duration" and T is not None and bounds.get("min", -1.0) > T:
            out.append(f"warning: {where}success.duration: >= {bounds['min']:g} s is longer than sim.T = {T:g} s")
    for i, a in enumerate(spec.axes):
        if not a.unit:
            out.append(
                f'warning: {where}axes[{i}].unit: no unit known for {a.key}; give one ("1" if dimensionless) '
                "so that the figures label it"
            )
    return out


def parse_sweep(data: Mapping, source: str = "", base_dir: str | os.PathLike | None = None) -> SweepSpec:
    """Validate a parsed sweep file (nothing is built: see :func:`nrftc.sweep.points.expand`).

    Args:
        data: the parsed YAML mapping.
        source: the sweep file (named in errors; its folder resolves ``base:``).
        base_dir: folder for relative paths when ``source`` is empty (default: the working folder).

    Returns:
        The :class:`SweepSpec`.

    Raises:
        SweepError: the first fault, one line with its key path.
    """
    from ..config import load_yaml

    if not isinstance(data, Mapping):
        raise _err("<top>", data, "a sweep file is a mapping (name, base, axes, ...)", source)
    for key in data:
        if key not in SWEEP_KEYS:
            raise _err(
                str(key),
                data[key],
                f"unknown key{suggestion(str(key), list(SWEEP_KEYS))}; valid: {', '.join(SWEEP_KEYS)}",
                source,
            )
    here = Path(source).resolve().parent if source else Path(base_dir or Path.cwd()).resolve()
    name = data.get("name") or (Path(source).stem if source else "sweep")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise _err("name", name, "letters, digits, '_', '.', '-' only (it names the output folder)", source)
    if ("base" in data) == ("config" in data):
        raise _err("base", data.get("base"), "give exactly one of base: (a config file) or config: (inline)", source)
    if "base" in data:
        b = data["base"]
        if not isinstance(b, str) or not b:
            raise _err("base", b, "expected a config file path, relative to the sweep file", source)
        bpath = (here / b).expanduser().resolve()
        if not bpath.is_file():
            raise _err("base", b, f"no such config file ({bpath})", source)
        base_cfg = load_yaml(bpath)
        base_source, bdir = str(bpath), bpath.resolve().parent
    else:
        if not isinstance(data["config"], Mapping):
            raise _err("config", data["config"], "expected an inline experiment config (a mapping)", source)
        base_cfg, base_source, bdir = dict(data["config"]), source, here
    mode = data.get("mode", "grid")
    if mode not in MODES:
        raise _err("mode", mode, f"expected one of {', '.join(MODES)}{suggestion(str(mode), list(MODES))}", source)
    samples = data.get("samples")
    if mode == "grid":
        if samples is not None:
            raise _err("samples", samples, "samples goes with mode random or latin (a grid takes every value)", source)
        samples = 0
    else:
        if samples is None:
            raise _err("samples", None, f"mode {mode} needs samples: (the number of axis combinations)", source)
        samples = _int(samples, "samples", source, ge=1)
    axes_spec = data.get("axes")
    if axes_spec is None:
        axes_spec = []
    if not isinstance(axes_spec, list):
        raise _err("axes", axes_spec, "expected a list of {key: ..., values: ...}", source)
    if mode != "grid" and not axes_spec:
        raise _err("axes", axes_spec, f"mode {mode} needs at least one axis", source)
    axes: list[Axis] = []
    columns: list[str] = []
    for i, ax in enumerate(axes_spec):
        p = f"axes[{i}]"
        if not isinstance(ax, Mapping):
            raise _err(p, ax, "expected a mapping {key: ..., values: ...}", source)
        for k in ax:
            if k not in AXIS_KEYS:
                raise _err(
                    f"{p}.{k}",
                    ax[k],
                    f"unknown key{suggestion(str(k), list(AXIS_KEYS))}; valid: {', '.join(AXIS_KEYS)}",
                    source,
                )
        key = ax.get("key")
        if not isinstance(key, str) or not key.strip() or "=" in key:
            raise _err(
                f"{p}.key", key, "expected a config key path, e.g. sim.T or controllers[NRFTC].params.k2", source
            )
        column = ax.get("name") or key.strip()
        if not isinstance(column, str):
            raise _err(f"{p}.name", column, "expected a column name", source)
        if column in columns:
            raise _err(f"{p}.key", key, f"two axes with the same column {column!r}: give one a name:", source)
        columns.append(column)
        values, lo, hi, log = _axis_values(dict(ax), p, source, mode)
        unit = ax.get("unit")
        if unit is not None and not isinstance(unit, str):
            raise _err(f"{p}.unit", unit, 'expected a unit as text, e.g. kg, N, m/s^3 ("1": dimensionless)', source)
        k = key.strip()
        unit = unit if unit is not None else AXIS_UNITS.get("urdf.mass" if k.startswith("urdf.mass") else k, "")
        scale = "log" if ("logspace" in ax or log or ("values" in ax and geometric(values))) else "linear"
        axes.append(Axis(key=k, column=column, values=values, low=lo, high=hi, log=log, unit=unit, scale=scale))
    ctrls = data.get("controllers")
    if ctrls is not None and (not isinstance(ctrls, list) or not ctrls or not all(isinstance(c, str) for c in ctrls)):
        raise _err("controllers", ctrls, "expected a non-empty list of controller names", source)
    desc = data.get("description") or ""
    spec = SweepSpec(
        name=name,
        source=source,
        base_config=dict(base_cfg),
        base_source=base_source,
        base_dir=bdir,
        set=_parse_set(data.get("set"), source),
        controllers=list(ctrls) if ctrls else None,
        axes=axes,
        mode=str(mode),
        samples=int(samples),
        repeats=_int(data.get("repeats", 1), "repeats", source, ge=1),
        seed=_int(data.get("seed", 0), "seed", source, ge=0),
        success=_parse_success(data.get("success"), source),
        description=str(desc),
        raw=dict(data),
    )
    return spec


def load_sweep(path: str | os.PathLike) -> SweepSpec:
    """Read and validate a sweep file (see the module docstring).

    Raises:
        ConfigFileError: missing file or YAML syntax error; SweepError: a bad value.
    """
    from ..config import load_yaml

    p = Path(path)
    return parse_sweep(load_yaml(p), source=str(p))


def check_point_limit(spec: SweepSpec, yes: bool) -> None:
    """Refuse a sweep over :data:`POINT_LIMIT` points unless ``yes``.

    Raises:
        TooManyPoints: too many points and not ``yes``.
    """
    n = spec.n_points
    if n > POINT_LIMIT and not yes:
        raise TooManyPoints(
            "axes",
            f"{n} points",
            f"more than the limit of {POINT_LIMIT} points; pass --yes (run_sweep(..., yes=True)) to run them",
            spec.source,
        )


__all__ = [
    "METRIC_LABELS",
    "METRIC_UNITS",
    "MODES",
    "PER_AXIS_METRICS",
    "POINT_LIMIT",
    "SCALAR_METRICS",
    "Axis",
    "SchedulerUnreachable",
    "SweepError",
    "SweepPointError",
    "SweepSpec",
    "TooManyPoints",
    "check_point_limit",
    "load_sweep",
    "metric_unit",
    "parse_sweep",
    "success_warnings",
]

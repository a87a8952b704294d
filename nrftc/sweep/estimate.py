"""What a sweep will cost before it runs: its wall time (from a calibrated per-step cost) and its memory.

**Time.** :func:`calibrate` measures, once per process and sweep base (after the kernels are
compiled or loaded: :func:`nrftc.simulation.jit.warm`), what one point costs on one core: the build of
its experiment [s], and per selected controller a fixed cost [s] and a cost per control step [s]
(two probe runs of the first point of 100 and 2,000 steps, the faster of two tries each: the slope
is the per-step cost, the intercept the fixed one). A point of ``n`` control steps then costs
``build + sum_c (fixed_c + n * step_c)``. :func:`worker_start_seconds` measures, once per process,
what a fresh Python process takes to import what a worker imports and load the kernels.

:class:`Estimate` turns them into a wall time, the one statement both ``nrftc sweep --dry-run``
and the run print (:meth:`Estimate.describe`)::

    wall = before + points * per_point / (parallel * share) + finish

with ``parallel = min(workers, cores, points)`` each on a share of a core (:func:`core_share`: the
machine's other load); ``before``: everything before the first point (the process's start, loading
and validating the sweep and, overlapping them, the workers' start: a LocalCluster's start is
:data:`STARTS_PER_ROUND` fresh-interpreter starts per round of ``cores`` workers); ``finish``:
closing the cluster, merging the table and drawing the report (:data:`STARTS_TO_FINISH` more). The
run measures its own start. Checked against the shipped sweeps' wall times within a factor 2
(``python tools/bench_sweep_estimate.py``; the figures are in ``docs/sweeps.md``).

**Memory.** :func:`memory_estimate` counts what a run holds at its peak: the merged results table
(three copies while :func:`nrftc.sweep.results.merge` reads, deduplicates and writes it) and, in
random/latin mode, the drawn axis values. :func:`check_memory` refuses a run over what is
available (as ``nrftc run`` refuses logs that would not fit).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from .points import Point, Prepared, config_hash
from .spec import PER_AXIS_METRICS, SCALAR_METRICS, SweepError, SweepSpec

#: control steps of the two probe runs of :func:`calibrate`
PROBE_STEPS = (100, 2000)
#: a LocalCluster's start, in fresh-interpreter starts per round of workers started together: a nanny and its
#: worker start one after the other, beside the scheduler and the validating client (measured on the shipped
#: sweeps: 1.7 on an idle machine, 2.9 with the cores shared four ways; docs/sweeps.md), and its stop with the
#: table's merge and the report
STARTS_PER_ROUND, STARTS_TO_FINISH = 2.5, 1.0

_CALIBRATIONS: dict[str, Calibration] = {}
_WORKER_START: list[float] = []


@dataclass(frozen=True)
class Calibration:
    """The measured cost of one point of a sweep on one core, in CPU seconds (what other load does not change).

    Attributes:
        build: building the point's experiment [s].
        fixed: per selected controller, the fixed cost of its run [s] (setup, metrics' constant part).
        step: per selected controller, the cost of one control step [s] (the plant's substeps included).
        took: the calibration's own wall time [s] (a run in a new process pays it again).
        share: the share of a core this process got while calibrating (its CPU time over its wall
            time, at most 1): less when other processes keep the cores busy.
    """

    build: float
    fixed: tuple[float, ...]
    step: tuple[float, ...]
    took: float = 0.0
    share: float = 1.0

    def point_seconds(self, steps: float) -> float:
        """Cost [s] on one core of one point of ``steps`` control steps (every controller)."""
        return self.build + sum(f + steps * s for f, s in zip(self.fixed, self.step))


@dataclass(frozen=True)
class Estimate:
    """The expected wall time of a sweep (see the module docstring).

    Attributes:
        points: points to run.
        per_point: mean cost of one point on one core [s].
        workers: worker processes (a running scheduler's, or the local ones).
        cores: cores the workers share (``workers`` for a running scheduler).
        before: from the process's start to the first point [s]: loading, validating the points,
            starting the workers (measured by the run; the dry run predicts the workers' start).
        finish: closing the workers, merging the table, drawing the report [s].
        local: the workers are a LocalCluster this process starts.
        speed: the share of a core each worker gets (1: a core each; less when other processes keep
            the cores busy: :func:`core_share`).
        load: the machine's 1-minute load average when estimated (None: unknown or a remote cluster).
    """

    points: int
    per_point: float
    workers: int
    cores: int
    before: float
    finish: float
    local: bool = True
    speed: float = 1.0
    load: float | None = None

    @property
    def one_core(self) -> float:
        """The points' cost on one core [s]."""
        return self.points * self.per_point

    @property
    def parallel(self) -> int:
        """Points that run at the same time."""
        return max(1, min(self.workers, self.cores, max(self.points, 1)))

    @property
    def wall(self) -> float:
        """Expected wall time of the whole command, from the process's start to the report [s]."""
        return self.before + self.one_core / (self.parallel * self.speed) + self.finish

    def describe(self) -> str:
        """The one-line statement of the estimate (the same for ``--dry-run`` and the run)."""
        where = f"{self.workers} local workers" if self.local else f"the scheduler's {self.workers} workers"
        if not self.points:
            return "nothing to run"
        return (
            f"estimated {_secs(self.wall)} in all on {where}: {_secs(self.before)} to load, validate and start, "
            f"{self.points} points x {self.per_point:.3g} s = {_secs(self.one_core)} on one core "
            f"({self.parallel} at a time{self._share()}), {_secs(self.finish)} to stop and write the report"
        )

    def _share(self) -> str:
        if self.speed >= 0.995 or self.load is None:
            return ""
        return f", each on about {self.speed:.2g} of a core: load {self.load:.1f} on {self.cores} cores"


def core_share(parallel: int, cores: int, load: float | None, measured: float = 1.0) -> float:
    """The share of a core each of ``parallel`` busy workers gets beside the machine's other load.

    The other runnable processes are counted two ways and the larger count is taken: ``load - 1``
    (the 1-minute load average counts this process, busy while it estimates) and, from the share
    ``measured`` that this process alone got while calibrating, ``cores / measured - 1``. The
    ``parallel`` workers then share the ``cores`` with them.
    """
    others = max(0.0, load - 1.0) if load is not None else 0.0
    if 0.0 < measured < 0.98:
        others = max(others, cores / measured - 1.0)
    return min(1.0, cores / (others + parallel))


def load_average() -> float | None:
    """The machine's 1-minute load average (None where unknown)."""
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return None


def process_age() -> float:
    """Seconds since this process started (0 if unknown)."""
    try:
        import psutil  # type: ignore[import-untyped]

        return max(0.0, time.time() - psutil.Process().create_time())
    except Exception:  # psutil missing or refused: the estimate then leaves the process's start out
        return 0.0


def _secs(x: float) -> str:
    if x < 100:
        return f"{x:.0f} s" if x >= 9.5 else f"{x:.1f} s"
    if x < 3600 * 2:
        return f"{x:.0f} s ({x / 60:.0f} min)"
    if x < 86400 * 3:
        return f"{x:.0f} s ({x / 3600:.1f} h)"
    return f"{x:.3g} s ({x / 86400:.3g} days)"


def _timed(prep: Prepared, cfg: dict, steps: int, cdt: float) -> tuple[float, list[float]]:
    """``(build [s], per-controller run [s])`` of ``cfg`` cut to ``steps`` control steps, in CPU time."""
    from ..experiment.config import build_experiment
    from ..experiment.run import run_controller

    sim = dict(cfg.get("sim") or {})
    cut = dict(cfg, sim={**sim, "T": steps * cdt})
    t0 = time.process_time()
    exp = build_experiment(cut, source=prep.spec.base_source, base_dir=prep.spec.base_dir, models=prep.models)
    ctrls = exp.build_controllers()
    build = time.process_time() - t0
    runs = []
    for c in ctrls:
        t1 = time.process_time()
        run_controller(exp, c)
        runs.append(time.process_time() - t1)
    return build, runs


def _key(prep: Prepared) -> str:
    s = prep.spec
    return config_hash({"base": s.base_source, "config": s.base_config, "set": s.set, "selected": prep.selected})


def calibrate(prep: Prepared, point: Point) -> Calibration:
    """The cost of one point of this sweep on one core, measured on ``point`` once per process and sweep base.

    Args:
        prep: the prepared sweep.
        point: a resolved point (:func:`~nrftc.sweep.points.resolve_points` filled its config).

    Returns:
        The :class:`Calibration` (cached: a second call for the same sweep base measures nothing).
    """
    from ..experiment.config import build_experiment
    from ..simulation.jit import warm

    key = _key(prep)
    hit = _CALIBRATIONS.get(key)
    if hit is not None:
        return hit
    warm()
    t_start, cpu_start = time.perf_counter(), time.process_time()
    cfg = json.loads(json.dumps(point.config))
    t0 = time.process_time()
    exp = build_experiment(cfg, source=prep.spec.base_source, base_dir=prep.spec.base_dir, models=prep.models)
    exp.build_controllers()
    build = time.process_time() - t0
    cdt = float(exp.sim.control_dt)
    n_max = max(1, int(exp.sim.n_control))
    _timed(prep, cfg, min(10, n_max), cdt)  # warm-up: whatever the first run of a process loads
    n1, n2 = (min(n, n_max) for n in PROBE_STEPS)
    probes = {}
    for n in sorted({n1, n2}):
        tries = [_timed(prep, cfg, n, cdt) for _ in range(2)]
        build = min([build] + [b for b, _ in tries])
        probes[n] = [min(r[i] for _, r in tries) for i in range(len(tries[0][1]))]
    if n2 > n1:
        step = tuple(max(b - a, 0.0) / (n2 - n1) for a, b in zip(probes[n1], probes[n2]))
        fixed = tuple(max(a - n1 * s, 0.0) for a, s in zip(probes[n1], step))
    else:  # a point shorter than the first probe: its cost is measured whole
        step = tuple(r / n1 for r in probes[n1])
        fixed = tuple(0.0 for _ in probes[n1])
    took = time.perf_counter() - t_start
    share = min(1.0, (time.process_time() - cpu_start) / took) if took > 0 else 1.0
    cal = Calibration(build, fixed, step, took, share)
    _CALIBRATIONS[key] = cal
    return cal


def worker_start_seconds() -> float:
    """Wall time [s] of a fresh Python process that imports what a sweep worker imports and loads the kernels.

    Measured once per process (a subprocess).
    """
    if _WORKER_START:
        return _WORKER_START[0]
    from .cluster import WORKER_ENV

    code = (
        "import distributed, nrftc.sweep.worker, nrftc.experiment.config, nrftc.experiment.run; "
        "import nrftc.simulation.jit as k; k.warm()"
    )
    t0 = time.perf_counter()
    try:
        subprocess.run(
            [sys.executable, "-c", code],
            env={**os.environ, **WORKER_ENV},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            timeout=300,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        pass
    _WORKER_START.append(time.perf_counter() - t0)
    return _WORKER_START[0]


def start_and_stop(workers: int, startup: float | None = None) -> tuple[float, float]:
    """``(start, finish)`` [s] of ``workers`` local workers: the start predicted from
    :func:`worker_start_seconds` (or ``startup``, measured), the finish from the start (module docstring)."""
    rounds = math.ceil(workers / (os.cpu_count() or 1))
    t = worker_start_seconds() if startup is None else startup / (STARTS_PER_ROUND * rounds)
    return STARTS_PER_ROUND * rounds * t, STARTS_TO_FINISH * t


def estimate(
    cal: Calibration,
    steps: float,
    points: int,
    workers: int,
    *,
    before: float,
    finish: float,
    local: bool = True,
) -> Estimate:
    """The :class:`Estimate` of ``points`` points of ``steps`` control steps each (a mean) on ``workers``.

    Args:
        cal: the calibration.
        steps: mean control steps of a point.
        points: points to run.
        workers: worker processes.
        before: from the process's start to the first point [s] (see :class:`Estimate`).
        finish: stopping the workers and writing the report [s] (:func:`start_and_stop`).
        local: a LocalCluster started by this process (else a running scheduler's workers).
    """
    if not local:
        return Estimate(points, cal.point_seconds(steps), workers, workers, before, finish, local=False)
    cores = os.cpu_count() or 1
    load = load_average()
    parallel = max(1, min(workers, cores, max(points, 1)))
    speed = core_share(parallel, cores, load, cal.share)
    return Estimate(points, cal.point_seconds(steps), workers, cores, before, finish, True, speed, load)


@dataclass(frozen=True)
class MemoryNeed:
    """What a sweep run holds at its peak [bytes] (see :func:`memory_estimate`).

    Attributes:
        table: the merged results table, three copies.
        draws: the random/latin axis values.
        rows: rows of the table (points x controllers).
    """

    table: int
    draws: int
    rows: int
    detail: dict[str, Any] = field(default_factory=dict)

    @property
    def total(self) -> int:
        """Both [bytes]."""
        return self.table + self.draws


#: bytes of a row's text cells: hash, controller, status, reason, overrides (JSON), worker
ROW_TEXT_BYTES = 400


def memory_estimate(spec: SweepSpec, n_controllers: int, n_task_axes: int) -> MemoryNeed:
    """What a run of ``spec`` holds at its peak (see the module docstring).

    Args:
        spec: the sweep.
        n_controllers: selected controllers.
        n_task_axes: task axes (each per-axis metric is one column per axis).
    """
    numeric = 6 + len(spec.axes) + len(PER_AXIS_METRICS) * n_task_axes + len(SCALAR_METRICS) + 2
    rows = spec.n_points * n_controllers
    table = 3 * rows * (8 * numeric + ROW_TEXT_BYTES)
    draws = 0 if spec.mode == "grid" else spec.samples * len(spec.axes) * 56  # a float, its list slot, the draw
    return MemoryNeed(table, draws, rows, {"columns": numeric})


def check_memory(spec: SweepSpec, need: MemoryNeed, available: int | None) -> str | None:
    """The one-line reason a run would not fit in ``available`` bytes (None if it fits or nothing is known)."""
    if available is None or need.total <= available:
        return None
    gib = 1 << 30
    return (
        f"a run would need about {need.total / gib:.3g} GiB (the results table of {need.rows} rows"
        f"{', the drawn axis values' if need.draws else ''}), more than the {available / gib:.1f} GiB of memory "
        "available; split the sweep or give fewer points"
    )


def refuse_if_too_big(spec: SweepSpec, n_controllers: int, n_task_axes: int) -> MemoryNeed:
    """Refuse a run that would not fit in the memory available now (before any work).

    Raises:
        SweepError: the estimate exceeds the available memory (Linux ``MemAvailable``).
    """
    from ..core.io import available_memory_bytes

    need = memory_estimate(spec, n_controllers, n_task_axes)
    why = check_memory(spec, need, available_memory_bytes())
    if why:
        raise SweepError("axes", f"{spec.n_points} points", why, spec.source)
    return need


__all__ = [
    "Calibration",
    "Estimate",
    "MemoryNeed",
    "calibrate",
    "check_memory",
    "core_share",
    "estimate",
    "load_average",
    "memory_estimate",
    "process_age",
    "refuse_if_too_big",
    "start_and_stop",
    "worker_start_seconds",
]

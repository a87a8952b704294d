"""``nrftc.run_sweep``: validate every point, run them on Dask, keep every finished point on disk.

By default an embedded ``LocalCluster`` (one process per core, one thread each, BLAS threads
pinned to 1) runs the points; ``scheduler="tcp://HOST:PORT"`` uses a running cluster and starts
nothing locally. Short points are batched so that a task lasts about ``batch_seconds``. A task
whose worker dies is rerun by Dask; the client writes each task's rows once, and the merge keeps
one row per (config hash, controller), so every point appears exactly once.

The sweep folder (``out_dir``, default ``runs/sweeps/<name>``) receives ``sweep.yaml`` (the sweep
as resolved: base file, axes values, point count), ``run.json`` (the manifest: status
``running`` -> ``complete`` / ``failed`` / ``interrupted``, written atomically), ``results.parquet``
(see :mod:`nrftc.sweep.results`), ``report.md`` and ``figures/`` (see :mod:`nrftc.sweep.report`).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .._io import atomic_write_text
from ..exceptions import NrftcError
from ..kernels import warm
from . import results as res
from .points import Point, Prepared, expand, prepare, resolve_points
from .spec import SchedulerUnreachable, SweepSpec, check_point_limit, load_sweep, parse_sweep
from .worker import point_payload, run_batch

WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
CONNECT_TIMEOUT = 5.0  # [s] for --scheduler


class SweepDirExists(NrftcError, FileExistsError):
    """The sweep folder holds results and neither ``resume`` nor ``force`` was given."""


class _Terminated(BaseException):
    """SIGTERM during a sweep (handled like Ctrl-C: keep what finished)."""


@dataclass
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        out_dir: the sweep folder (None for a dry run).
        status: ``complete``, ``failed``, ``interrupted`` or ``dry-run``.
        n_points: points in the sweep; n_skipped: already in the table (``resume``);
        n_run: points run now; n_failed: points with a controller not ``ok``.
        estimate: estimated run time of the points to run, on one core [s].
        results: path of ``results.parquet`` (None if nothing ran).
        points: the points (with hashes).
        messages: task errors (a point that could not run at all).
    """

    out_dir: Path | None
    status: str
    n_points: int
    n_skipped: int = 0
    n_run: int = 0
    n_failed: int = 0
    estimate: float = 0.0
    results: Path | None = None
    points: list[Point] = field(default_factory=list)
    messages: list[str] = field(default_factory=list)


def _now() -> str:
    return _dt.datetime.now().astimezone().isoformat(timespec="seconds")


def _job(prep: Prepared) -> dict[str, Any]:
    return {
        "base_source": prep.spec.base_source,
        "base_dir": str(prep.spec.base_dir),
        "selected": list(prep.selected),
        "task_axes": list(prep.task_axes),
        "success": prep.spec.success,
    }


def _meta(prep: Prepared) -> dict[str, Any]:
    s = prep.spec
    return {
        "name": s.name,
        "mode": s.mode,
        "axes": [
            {"key": a.key, "column": a.column, "values": list(a.values), "low": a.low, "high": a.high, "log": a.log}
            for a in s.axes
        ],
        "controllers": list(prep.selected),
        "task_axes": list(prep.task_axes),
        "success": s.success,
        "repeats": s.repeats,
        "seed": s.seed,
        "base": s.base_source,
    }


def probe_seconds(prep: Prepared, point: Point, steps: tuple[int, int] = (10, 60)) -> float:
    """Estimated wall time [s] of one point (all its controllers) from two short probe runs.

    The first selected controller runs ``steps[0]`` and ``steps[1]`` control steps; the time per
    step is the difference, the fixed cost the rest (a line through both), extrapolated to ``sim.T``.
    """
    from ..config import build_experiment
    from ..experiment import run_controller
    from .worker import robot_cache

    base = json.loads(json.dumps(point.config))
    sim0 = dict(base.get("sim") or {})
    cdt = float(sim0.get("control_dt") or sim0.get("dt") or 1e-3)
    T = float(sim0.get("T") or 10.0)
    times = []
    with robot_cache():
        for n in steps:
            cfg = dict(base, sim={**sim0, "T": min(T, n * cdt)})
            t0 = time.perf_counter()
            exp = build_experiment(cfg, source=prep.spec.base_source, base_dir=prep.spec.base_dir)
            run_controller(exp, exp.build_controllers()[0])
            times.append(time.perf_counter() - t0)
    n0, n1 = (min(T / cdt, n) for n in steps)
    per_step = max(times[1] - times[0], 0.0) / max(n1 - n0, 1.0)
    fixed = max(times[0] - per_step * n0, 0.0)
    return (fixed + per_step * T / cdt) * len(prep.selected)


def _write_manifest(path: Path, manifest: dict[str, Any]) -> None:
    atomic_write_text(path, json.dumps(manifest, indent=2, default=str) + "\n")


def _write_sweep_yaml(path: Path, prep: Prepared, n: int) -> None:
    import yaml

    s = prep.spec
    doc = {
        "name": s.name,
        "description": s.description,
        "source": s.source,
        "base": s.base_source,
        "set": s.set,
        "controllers": prep.selected,
        "axes": [
            {
                "key": a.key,
                "name": a.column,
                **(
                    {"values": list(a.values)}
                    if a.values
                    else {("loguniform" if a.log else "uniform"): [a.low, a.high]}
                ),
            }
            for a in s.axes
        ],
        "mode": s.mode,
        **({"samples": s.samples} if s.mode != "grid" else {}),
        "repeats": s.repeats,
        "seed": s.seed,
        "success": s.success,
        "points": n,
    }
    atomic_write_text(path, yaml.safe_dump(doc, sort_keys=False))


def connect(scheduler: str | None, workers: int | None, quiet: bool = True):
    """``(client, cluster)``: a Client of the given scheduler, or of a new LocalCluster (cluster is then not None).

    Raises:
        SchedulerUnreachable: the scheduler does not answer within :data:`CONNECT_TIMEOUT`.
    """
    import logging

    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        addr = scheduler if "://" in scheduler else f"tcp://{scheduler}"
        log = logging.getLogger("distributed")
        old = log.level
        log.setLevel(logging.CRITICAL)
        try:
            with dask.config.set({"distributed.comm.timeouts.connect": f"{CONNECT_TIMEOUT}s"}):
                client = Client(addr, timeout=f"{CONNECT_TIMEOUT}s", set_as_default=False)
        except (OSError, ValueError, TypeError) as err:
            raise SchedulerUnreachable(
                f"--scheduler {scheduler}: no Dask scheduler answers there within {CONNECT_TIMEOUT:g} s "
                f"({type(err).__name__}); start one with `dask scheduler` or drop --scheduler to run locally"
            ) from err
        finally:
            log.setLevel(old)
        return client, None
    n = workers or os.cpu_count() or 1
    warm()  # compile the control kernel once here, so the workers load it from the cache
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        env=dict(WORKER_ENV),
        silence_logs=logging.ERROR if quiet else logging.WARNING,
    )
    return Client(cluster, set_as_default=False), cluster


def _batches(todo: list[Point], per_point: float, n_workers: int, batch_seconds: float) -> list[list[Point]]:
    by_time = max(1, int(batch_seconds / max(per_point, 1e-6)))
    by_spread = max(1, math.ceil(len(todo) / (4 * max(1, n_workers))))
    size = min(by_time, by_spread)
    return [todo[i : i + size] for i in range(0, len(todo), size)]


def _prepare_dir(out: Path, resume: bool, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise SweepDirExists(f"{out}: exists and is not a folder")
    has = out.is_dir() and ((out / res.RESULTS).is_file() or (out / res.SHARDS).is_dir())
    if has and not resume and not force:
        raise SweepDirExists(f"{out}: holds sweep results; use --resume to finish them or --force to start over")
    if force and not resume and out.is_dir():
        for name in (res.RESULTS, res.SHARDS, "figures", "report.md", "run.json"):
            p = out / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
    out.mkdir(parents=True, exist_ok=True)


def run_sweep(
    sweep: str | os.PathLike | Mapping | SweepSpec,
    out_dir: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    dry_run: bool = False,
    force: bool = False,
    yes: bool = False,
    progress: bool | None = None,
    report: bool = True,
    batch_seconds: float = 2.0,
    echo: Callable[[str], None] | None = None,
) -> SweepResult:
    """Run a sweep (see the module docstring and :mod:`nrftc.sweep.spec` for the file).

    Args:
        sweep: a sweep file, its parsed mapping, or a :class:`~nrftc.sweep.spec.SweepSpec`.
        out_dir: the sweep folder (default ``runs/sweeps/<name>``).
        workers: local worker processes (default: one per core); ignored with ``scheduler``.
        scheduler: address of a running Dask scheduler (``tcp://HOST:PORT``).
        resume: skip the points whose config hash is already in the folder's table.
        dry_run: validate every point and estimate the time; run nothing, write nothing.
        force: start over in a folder that holds results.
        yes: allow more than :data:`~nrftc.sweep.spec.POINT_LIMIT` points.
        progress: a progress bar (default: when stderr is a terminal).
        report: write ``report.md`` and ``figures/`` at the end.
        batch_seconds: target run time of one Dask task [s].
        echo: callable for one-line messages (default: none).

    Returns:
        :class:`SweepResult`.

    Raises:
        SweepError / ConfigError: a bad sweep or point, before anything runs.
        SchedulerUnreachable: ``scheduler`` does not answer.
        SweepDirExists: the folder has results and neither ``resume`` nor ``force``.
    """
    say = echo or (lambda msg: None)
    if isinstance(sweep, SweepSpec):
        spec = sweep
    elif isinstance(sweep, Mapping):
        spec = parse_sweep(sweep)
    else:
        spec = load_sweep(sweep)
    check_point_limit(spec, yes)
    out = Path(out_dir) if out_dir is not None else Path("runs") / "sweeps" / spec.name
    # a scheduler is connected first (fail fast, before any work); a local cluster starts in the background
    # while the points are validated (its workers import nrftc meanwhile)
    remote = None if dry_run else _Starter(scheduler, workers)
    try:
        return _run(spec, out, remote, workers, scheduler, resume, dry_run, force, progress, report, batch_seconds, say)
    except BaseException:
        if remote is not None:
            remote.discard()
        raise


def _warm_worker() -> bool:
    """Import what a point needs and load the compiled kernels (once on each worker, while the client validates)."""
    from .. import config, experiment  # noqa: F401
    from . import worker  # noqa: F401

    warm()  # the parent compiled them before starting the workers: this loads the cache
    return True


class _Starter:
    """The Dask client: connected now (``scheduler``), or a LocalCluster started in a background thread."""

    def __init__(self, scheduler: str | None, workers: int | None):
        import threading

        self._value: tuple[Any, Any] | None = None
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None
        if scheduler:
            self._value = connect(scheduler, None)
        else:
            self._thread = threading.Thread(target=self._start, args=(workers,), daemon=True)
            self._thread.start()

    def _start(self, workers: int | None) -> None:
        try:
            client, cluster = connect(None, workers)
            self._value = (client, cluster)
            client.run(_warm_worker)
        except BaseException as err:  # handed to the main thread by get()
            self._error = err

    def get(self) -> tuple[Any, Any]:
        """``(client, cluster)``; waits for the local cluster; re-raises its start error."""
        if self._thread is not None:
            self._thread.join()
        if self._error is not None and self._value is None:
            raise self._error
        assert self._value is not None
        return self._value

    def discard(self) -> None:
        """Close whatever was started (waits for a start under way)."""
        if self._thread is not None:
            self._thread.join()
        if self._value is not None:
            _shutdown(*self._value)
            self._value = None


def _run(spec, out, remote, workers, scheduler, resume, dry_run, force, progress, report, batch_seconds, say):
    tmp_variants = None
    if dry_run:
        tmp_variants = tempfile.mkdtemp(prefix="nrftc-sweep-")
        variant_dir = Path(tmp_variants)
    else:
        _prepare_dir(out, resume, force)
        variant_dir = out / "urdf"
    try:
        prep = prepare(spec, variant_dir)
        points = expand(prep)
        resolve_points(prep, points, reachability=200 if dry_run else 0)
        done = res.done_hashes(out) if resume and not dry_run else set()
        todo = [p for p in points if p.hash not in done]
        per_point = probe_seconds(prep, todo[0]) if todo else 0.0
        estimate = per_point * len(todo)
    finally:
        if tmp_variants:
            shutil.rmtree(tmp_variants, ignore_errors=True)
    if dry_run:
        return SweepResult(None, "dry-run", len(points), len(points) - len(todo), estimate=estimate, points=points)
    return _execute(
        prep, points, todo, out, per_point, estimate, workers, scheduler, remote, progress, report, batch_seconds, say
    )


def _execute(
    prep, points, todo, out, per_point, estimate, workers, scheduler, remote, progress, report, batch_seconds, say
):
    from distributed import as_completed

    _write_sweep_yaml(out / "sweep.yaml", prep, len(points))
    manifest: dict[str, Any] = {
        "kind": "sweep",
        "name": prep.spec.name,
        "status": "running",
        "started": _now(),
        "finished": None,
        "sweep_file": prep.spec.source,
        "base": prep.spec.base_source,
        "points": len(points),
        "skipped": len(points) - len(todo),
        "done": 0,
        "failed_points": 0,
        "scheduler": scheduler or "local",
        "workers": None,
        "estimate_s": estimate,
        "argv": sys.argv,
    }
    mpath = out / "run.json"
    _write_manifest(mpath, manifest)
    result = SweepResult(out, "running", len(points), len(points) - len(todo), estimate=estimate, points=points)
    client = None
    bar = None
    old_term = None
    if progress is None:
        progress = sys.stderr.isatty()
    try:
        if threading_main():

            def _on_term(signum, frame):
                raise _Terminated()

            old_term = signal.signal(signal.SIGTERM, _on_term)
        if todo:
            say(f"{len(todo)} points to run ({result.n_skipped} already done), about {estimate:.0f} s on one core")
            client = remote.get()[0]
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
            manifest["workers"] = n_workers
            job = _job(prep)
            batches = _batches(todo, per_point, n_workers, batch_seconds)
            futures = [
                client.submit(run_batch, job, [point_payload(p) for p in b], pure=False, retries=1) for b in batches
            ]
            sizes = {f.key: len(b) for f, b in zip(futures, batches)}
            if progress:
                from tqdm import tqdm

                bar = tqdm(total=len(todo), unit="pt", desc=prep.spec.name)
            for fut in as_completed(futures, loop=client.loop):
                try:
                    rows = fut.result()
                except Exception as err:  # a task Dask gave up on (e.g. its workers kept dying)
                    result.messages.append(f"{sizes[fut.key]} points not run: {type(err).__name__}: {err}")
                    continue
                res.write_shard(out, rows)
                failed = len({r["point_id"] for r in rows if r["status"] != "ok"})
                result.n_run += sizes[fut.key]
                result.n_failed += failed
                manifest["done"], manifest["failed_points"] = result.n_run, result.n_failed
                _write_manifest(mpath, manifest)
                if bar is not None:
                    bar.update(sizes[fut.key])
                    bar.set_postfix(failed=result.n_failed)
        result.status = "failed" if result.messages else "complete"
    except (KeyboardInterrupt, _Terminated):
        result.status = "interrupted"
    except BaseException:
        result.status = "failed"
        raise
    finally:
        if bar is not None:
            bar.close()
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
        remote.discard()  # the client and the local cluster, if any
        result.results = res.merge(out, _meta(prep))
        manifest.update(status=result.status, finished=_now(), errors=result.messages)
        _write_manifest(mpath, manifest)
    if report and result.results is not None:
        from .report import render_report

        render_report(out)
    return result


def threading_main() -> bool:
    """True in the main thread (where signal handlers can be set)."""
    import threading

    return threading.current_thread() is threading.main_thread()


def _shutdown(client, cluster) -> None:
    """Close the client, then the local cluster; Dask's log noise of a closing cluster is silenced."""
    import contextlib
    import logging

    log = logging.getLogger("distributed")
    old = log.level
    log.setLevel(logging.CRITICAL)
    try:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=10)
    finally:
        log.setLevel(old)

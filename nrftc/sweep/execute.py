"""``nrftc.run_sweep``: validate the points, run them on Dask batch by batch, keep every finished point on disk.

By default an embedded ``LocalCluster`` (one process per core, one thread each, BLAS threads
pinned to 1) runs the points; ``scheduler="tcp://HOST:PORT"`` uses a running cluster and starts
nothing locally. Short points are batched so that a task lasts about ``batch_seconds``. A task
whose worker dies is rerun by Dask; the client writes each task's rows once, and the merge keeps
one row per (config hash, controller), so every point appears exactly once.

Points are never all in memory at once beyond :data:`~nrftc.sweep.spec.POINT_LIMIT`: a sweep of
at most that many points is validated whole before anything runs; a larger one (``yes``) has
:data:`VALIDATE_SAMPLE` points spread over it validated first, then each batch is built,
validated and submitted as the workers take them (at most a few batches per worker in flight).
Before any work the memory a run holds and the disk it writes are estimated and checked
(:mod:`nrftc.sweep.estimate`): a run that would not fit is refused (exit code 2).

The sweep folder (``out_dir``, default ``runs/sweeps/<name>``) receives ``run.json`` (the
manifest of :mod:`nrftc.output.manifest`, as ``nrftc run`` writes it: status ``running`` ->
``complete`` / ``failed`` / ``interrupted``, every file listed before it is written, plus the
sweep's counts), ``sweep.yaml`` (the sweep as resolved: base file, axes values, point count),
``results.parquet`` (see :mod:`nrftc.sweep.results`), ``report.md`` and ``figures/`` (see
:mod:`nrftc.sweep.report`). A folder that cannot be created or written is an
:class:`~nrftc.core.exceptions.OutputError` (``cannot write: ...``, exit code 2) before any work.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.exceptions import NrftcError, OutputError, Terminated, clear_stop, quiet_lost_stops, request_stop
from ..core.io import available_memory_bytes, os_cause
from ..output.manifest import RunManifest
from . import results as res
from .cluster import CONNECT_TIMEOUT, WORKER_ENV, Starter, connect, shutdown, threading_main
from .estimate import Estimate, calibrate, check_memory, estimate, memory_estimate, process_age, start_and_stop
from .points import Point, Prepared, expand, iter_points, prepare, resolve_points, sample_ids
from .spec import POINT_LIMIT, SweepError, SweepSpec, check_point_limit, load_sweep, parse_sweep
from .worker import point_payload, run_batch

#: points validated before a sweep larger than POINT_LIMIT runs (spread evenly, first and last included)
VALIDATE_SAMPLE = 200
#: batches per worker submitted ahead of the results
IN_FLIGHT_PER_WORKER = 4

__all__ = ["CONNECT_TIMEOUT", "WORKER_ENV", "SweepDirExists", "SweepResult", "connect", "probe_seconds", "run_sweep"]


class SweepDirExists(NrftcError, FileExistsError):
    """The sweep folder holds results and neither ``resume`` nor ``force`` was given."""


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
        points: the points (with hashes): all of them up to :data:`~nrftc.sweep.spec.POINT_LIMIT`
            points, else the :data:`VALIDATE_SAMPLE` validated before the run.
        messages: task errors (a point that could not run at all).
        wall: the wall-time estimate (:class:`~nrftc.sweep.estimate.Estimate`; None if nothing runs).
        n_checked: points validated before the run (all, or the sample of a large sweep).
        stopped_by: the signal that interrupted the run (``signal.SIGINT``, ``SIGTERM``, ...), else 0.
        memory: bytes a run holds at its peak (the estimate checked before work).
        warnings: one-line warnings given before the work (also passed to ``echo``).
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
    wall: Estimate | None = None
    n_checked: int = 0
    stopped_by: int = 0
    memory: int = 0
    warnings: list[str] = field(default_factory=list)


def _job(prep: Prepared) -> dict[str, Any]:
    from ..experiment.config.plugins import loaded_sources

    return {
        "plugins": loaded_sources(),  # every plug-in file this process ran: each worker loads their text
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
            {
                "key": a.key,
                "column": a.column,
                "values": list(a.values),
                "low": a.low,
                "high": a.high,
                "log": a.log,
                "unit": a.unit,
                "scale": a.scale,
            }
            for a in s.axes
        ],
        "controllers": list(prep.selected),
        "task_axes": list(prep.task_axes),
        "success": s.success,
        "repeats": s.repeats,
        "seed": s.seed,
        "base": s.base_source,
    }


def _sweep_yaml(prep: Prepared, n: int) -> str:
    """The text of ``sweep.yaml``: the sweep as resolved (base file, ``set``, controllers, every axis's values)."""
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
                **({"unit": a.unit} if a.unit else {}),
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
    return yaml.safe_dump(doc, sort_keys=False)


def _prepare_dir(out: Path, resume: bool, force: bool) -> None:
    """Create (or clean, with ``force``) the sweep folder before any work.

    Raises:
        SweepDirExists: a file in the way, or results there and neither ``resume`` nor ``force``.
        OutputError: (exit code 2) the folder cannot be created or cleaned (read-only, ``/proc``, a name too long).
    """
    try:
        _prepare_dir_unchecked(out, resume, force)
    except OSError as err:
        if isinstance(err, NrftcError):  # SweepDirExists, OutputError: already ours
            raise
        raise OutputError(err.filename or out, os_cause(err)) from err


def _prepare_dir_unchecked(out: Path, resume: bool, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise SweepDirExists(f"{out}: exists and is not a folder")
    has = out.is_dir() and ((out / res.RESULTS).is_file() or (out / res.SHARDS).is_dir())
    if has and not resume and not force:
        raise SweepDirExists(f"{out}: holds sweep results; use --resume to finish them or --force to start over")
    if force and not resume and out.is_dir():
        for name in (res.RESULTS, res.SHARDS, "figures", "report.md", "run.json", ".run.json.reserve"):
            p = out / name
            if p.is_dir():
                shutil.rmtree(p)
            elif p.exists():
                p.unlink()
    out.mkdir(parents=True, exist_ok=True)


def probe_seconds(prep: Prepared, point: Point, steps: tuple[int, int] = (100, 2000)) -> float:
    """Estimated cost [s] on one core of one resolved point (all its controllers).

    From :func:`nrftc.sweep.estimate.calibrate` (measured once per process and sweep base, with
    probe runs of :data:`~nrftc.sweep.estimate.PROBE_STEPS` steps; ``steps`` is kept for callers
    of the earlier signature and not used).
    """
    del steps
    n = point.steps or _steps_of(prep, point)
    return calibrate(prep, point).point_seconds(n)


def _steps_of(prep: Prepared, point: Point) -> int:
    from ..experiment.config import build_experiment

    exp = build_experiment(point.config, source=prep.spec.base_source, base_dir=prep.spec.base_dir, models=prep.models)
    return int(exp.sim.n_control)


def _batches(todo: list[Point], per_point: float, n_workers: int, batch_seconds: float) -> list[list[Point]]:
    size = _batch_size(len(todo), per_point, n_workers, batch_seconds)
    return [todo[i : i + size] for i in range(0, len(todo), size)]


def _batch_size(n_todo: int, per_point: float, n_workers: int, batch_seconds: float) -> int:
    """Points per task: about ``batch_seconds`` of work, and at least 4 tasks per worker."""
    by_time = max(1, int(batch_seconds / max(per_point, 1e-6)))
    by_spread = max(1, math.ceil(n_todo / (4 * max(1, n_workers))))
    return min(by_time, by_spread)


def _load(sweep: str | os.PathLike | Mapping | SweepSpec) -> SweepSpec:
    if isinstance(sweep, SweepSpec):
        return sweep
    if isinstance(sweep, Mapping):
        return parse_sweep(sweep)
    return load_sweep(sweep)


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
        dry_run: count the points, validate them (a sample of a large sweep), estimate the time and
            memory; run nothing, write nothing.
        force: start over in a folder that holds results.
        yes: allow more than :data:`~nrftc.sweep.spec.POINT_LIMIT` points.
        progress: a progress bar (default: when stderr is a terminal).
        report: write ``report.md`` and ``figures/`` at the end.
        batch_seconds: target run time of one Dask task [s].
        echo: callable for one-line messages (default: none).

    Returns:
        :class:`SweepResult`; an interrupted run returns with status ``interrupted`` and
        ``stopped_by`` the signal.

    Raises:
        SweepError / ConfigError: a bad sweep or point, a success threshold nothing can meet, a run
            that would not fit in memory, before anything runs.
        OutputError: the folder cannot be created or written, or too little free disk (exit code 2).
        SchedulerUnreachable: ``scheduler`` does not answer.
        SweepDirExists: the folder has results and neither ``resume`` nor ``force``.
    """
    say = echo or (lambda msg: None)
    spec = _load(sweep)
    check_point_limit(spec, yes)
    out = Path(out_dir) if out_dir is not None else Path("runs") / "sweeps" / spec.name
    # a scheduler is connected first (fail fast, before any work); a local cluster starts in the background
    # while the points are validated (its workers import nrftc meanwhile)
    existed = dry_run or out.exists()
    if not dry_run:  # an unwritable folder is found before any worker starts
        _prepare_dir(out, resume, force)
    remote = None if dry_run else Starter(scheduler, workers)
    try:
        args = (workers, scheduler, resume, dry_run, force, progress, report, batch_seconds, say)
        return _run(spec, out, remote, *args)
    except BaseException:
        if remote is not None:
            remote.discard()
        if not existed:  # refused before any work (a bad point, too little memory): leave no empty folder
            with contextlib.suppress(OSError):
                out.rmdir()
        raise


def _check_memory(spec: SweepSpec, prep: Prepared, dry_run: bool) -> tuple[int, list[str]]:
    """The memory estimate [bytes], checked: refused in a run, a warning in a dry run.

    Raises:
        SweepError: a run (or, in a dry run, the random draws alone) would not fit in memory.
    """
    need = memory_estimate(spec, len(prep.selected), len(prep.task_axes))
    avail = available_memory_bytes()
    why = check_memory(spec, need, avail)
    warnings: list[str] = []
    if why and (not dry_run or (avail is not None and need.draws > avail)):
        raise SweepError("axes", f"{spec.n_points} points", why, spec.source)
    if why:
        warnings.append(f"warning: {why}: the run would be refused")
    return need.total, warnings


def _check_disk(out: Path, table_bytes: int) -> None:
    """Check the folder's free disk for the table and the figures (exit code 2 on failure)."""
    from ..output.rundir import check_output_space

    check_output_space(out, table_bytes + (9 << 20))


def _run(spec, out, remote, workers, scheduler, resume, dry_run, force, progress, report, batch_seconds, say):
    from .spec import success_warnings

    age, entered, timing = process_age(), time.monotonic(), {"reachability": 0.0}
    tmp_variants = tempfile.mkdtemp(prefix="nrftc-sweep-") if dry_run else None
    variant_dir = Path(tmp_variants) if tmp_variants else out / "urdf"
    try:
        prep = prepare(spec, variant_dir)
        memory, more = _check_memory(spec, prep, dry_run)
        warnings = success_warnings(prep.spec, prep) + more
        if not dry_run:
            _check_disk(out, memory // 3)
        n = spec.n_points
        points: list[Point] | None = expand(prep) if n <= POINT_LIMIT else None
        checked = points if points is not None else list(iter_points(prep, sample_ids(n, VALIDATE_SAMPLE)))
        resolve_points(prep, checked, reachability=200 if dry_run else 0, timing=timing)
        for line in warnings:  # once the points are valid: a bad sweep gives its one error line alone
            say(line)
        done = res.done_hashes(out) if resume and not dry_run else set()
        steps = sum(p.steps for p in checked) / max(1, len(checked))
        todo = None if points is None else [p for p in points if p.hash not in done]
        n_todo = len(todo) if todo is not None else max(0, n - len(done))
        result = SweepResult(
            None if dry_run else out,
            "dry-run" if dry_run else "running",
            n,
            n - n_todo if dry_run else 0,
            points=checked,
            n_checked=len(checked),
            memory=memory,
            warnings=warnings,
        )
        if dry_run:  # what the run will do before its first point: this much, less the reachability checks
            work = time.monotonic() - entered - timing["reachability"]
            cal = calibrate(prep, checked[0])
            n_workers = 1 if scheduler else (workers or os.cpu_count() or 1)
            start, finish = (0.0, 0.0) if scheduler or not n_todo else start_and_stop(n_workers)
            before = age + max(work, start) + cal.took
            result.wall = estimate(cal, steps, n_todo, n_workers, before=before, finish=finish, local=not scheduler)
            result.estimate = result.wall.one_core
            return result
    finally:
        if tmp_variants:
            shutil.rmtree(tmp_variants, ignore_errors=True)
    args = (workers, scheduler, remote, progress, report, batch_seconds, say)
    return _execute(prep, result, todo, done, steps, out, *args)


def _stream(prep: Prepared, todo: list[Point] | None, done: set[str], size: int, result: SweepResult):
    """Batches of resolved points not yet done: from the list, or built and validated batch by batch."""
    if todo is not None:
        for i in range(0, len(todo), size):
            yield todo[i : i + size]
        return
    batch: list[Point] = []
    for p in iter_points(prep):
        batch.append(p)
        if len(batch) == size:
            yield from _resolved(prep, batch, done, result)
            batch = []
    if batch:
        yield from _resolved(prep, batch, done, result)


def _resolved(prep: Prepared, batch: list[Point], done: set[str], result: SweepResult) -> Iterator[list[Point]]:
    resolve_points(prep, batch)
    keep = [p for p in batch if p.hash not in done]
    result.n_skipped += len(batch) - len(keep)
    if keep:
        yield keep


def _start_manifest(prep: Prepared, out: Path, result: SweepResult, scheduler: str | None) -> RunManifest:
    """``run.json`` through :mod:`nrftc.output.manifest` (status ``running``), then ``sweep.yaml``; exit code 2 on
    failure."""
    text = _sweep_yaml(prep, result.n_points)
    man = RunManifest.start(out, prep.spec.name, text)
    man.data.update(
        kind="sweep",
        sweep_file=prep.spec.source,
        base=prep.spec.base_source,
        points=result.n_points,
        skipped=result.n_skipped,
        done=0,
        failed_points=0,
        scheduler=scheduler or "local",
        workers=None,
        estimate_s=None,
        argv=list(sys.argv),
        errors=[],
        controllers={c: {"ok": 0, "failed": 0, "diverged": 0} for c in prep.selected},
    )
    man.write(during_run=False)
    from ..output.rundir import write_text

    write_text(out / "sweep.yaml", text, man, during_run=False)
    return man


def _execute(prep, result, todo, done, steps, out, workers, scheduler, remote, progress, report, batch_seconds, say):
    from distributed import as_completed

    man = _start_manifest(prep, out, result, scheduler)
    if todo is not None:
        result.n_skipped = result.n_points - len(todo)
        man.data["skipped"] = result.n_skipped
    n_todo = len(todo) if todo is not None else max(0, result.n_points - len(done))
    bar = None
    old_handlers: dict[int, Any] = {}
    stop: list[int] = []  # the signal received, kept: its exception may land where Python ignores it (a __del__)
    status, why, failure = "failed", "", None
    if progress is None:
        progress = sys.stderr.isatty()
    quiet = contextlib.ExitStack()
    try:
        if threading_main():
            quiet.enter_context(quiet_lost_stops())  # a signal landing in a __del__ is re-raised, not printed
            for wanted in (signal.SIGINT, signal.SIGTERM):
                old_handlers[wanted] = signal.signal(wanted, lambda signum, frame: _on_signal(signum, stop))
        if n_todo or todo is None:  # a streamed sweep learns what is done as it builds each batch
            client = remote.get()[0]
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
            cal = calibrate(prep, result.points[0])  # on an idle machine: the workers wait for their first task
            finish = 0.0 if scheduler else start_and_stop(n_workers, remote.startup or 0.0)[1]
            wall = estimate(cal, steps, n_todo, n_workers, before=process_age(), finish=finish, local=not scheduler)
            result.wall, result.estimate = wall, wall.one_core
            man.data.update(workers=n_workers, estimate_s=round(wall.wall, 3))
            man.write()
            say(f"{n_todo} points to run ({result.n_skipped} already done); {wall.describe()}")
            size = _batch_size(n_todo, wall.per_point, n_workers, batch_seconds)
            bar = _bar(progress, n_todo, prep.spec.name)
            _run_batches(client, as_completed, prep, _stream(prep, todo, done, size, result), n_workers, result, man,
                         out, bar, stop)  # fmt: skip
        _raise_pending(stop)
        status = "failed" if result.messages else "complete"
        why = "; ".join(result.messages[:3])
    except KeyboardInterrupt:
        status, why, result.stopped_by = "interrupted", "stopped by SIGINT", int(signal.SIGINT)
    except Terminated as err:
        status, why, result.stopped_by = "interrupted", str(err), err.signum
    except BaseException as err:
        status, why, failure = "failed", f"{type(err).__name__}: {err}", err
        raise
    finally:
        if bar is not None:
            bar.close()
        for signum, handler in old_handlers.items():
            signal.signal(signum, handler)
        if stop:
            clear_stop()  # the sweep's own record (its status says interrupted)
        quiet.close()
        remote.discard()  # the client and the local cluster, if any
        result.status = status
        with _finishing(man, failure):
            man.will_write(out / res.RESULTS)
            result.results = res.merge(out, _meta(prep))
            man.data.update(done=result.n_run, failed_points=result.n_failed, skipped=result.n_skipped)
            man.data["errors"] = list(result.messages)
            if failure is not None:
                man.finish("failed", why)
    if report and result.results is not None:
        from .report import render_report

        with _finishing(man, None):
            man.will_write(out / "report.md")
            render_report(out)
            man.wrote(sorted((out / "figures").glob("*.png")))
    man.finish(status, why)
    return result


@contextlib.contextmanager
def _finishing(man: RunManifest, failure: BaseException | None):
    """Mark the manifest ``failed`` if the block raises (and no earlier failure is being raised)."""
    try:
        yield
    except BaseException as err:
        if failure is None:
            with contextlib.suppress(OSError):
                man.finish("failed", f"{type(err).__name__}: {err}")
        raise


def _bar(progress: bool, total: int, name: str):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="pt", desc=name)


def _on_signal(signum: int, stop: list[int]) -> None:
    """SIGINT / SIGTERM during the run: remember it (here, and for :func:`~nrftc.core.exceptions.quiet_lost_stops`),
    then raise (KeyboardInterrupt, or Terminated)."""
    stop.append(signum)
    request_stop(signum, signal.Signals(signum).name)
    _raise_pending(stop)


def _raise_pending(stop: list[int]) -> None:
    """Raise the signal received, if any (again, if its first exception was swallowed)."""
    if not stop:
        return
    if stop[0] == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(stop[0], signal.Signals(stop[0]).name)


def _run_batches(client, as_completed, prep, batches, n_workers, result, man, out, bar, stop=()) -> None:
    """Submit the batches a few per worker ahead; write each finished one as a shard and count it."""
    job = _job(prep)
    ahead = IN_FLIGHT_PER_WORKER * n_workers
    sizes: dict[str, int] = {}
    queue = as_completed([], loop=client.loop)

    def submit() -> bool:
        batch = next(batches, None)
        if batch is None:
            return False
        fut = client.submit(run_batch, job, [point_payload(p) for p in batch], pure=False, retries=1)
        sizes[fut.key] = len(batch)
        queue.add(fut)
        return True

    for _ in range(ahead):
        if not submit():
            break
    counts = man.data["controllers"]
    for fut in queue:
        n = sizes.pop(fut.key)
        try:
            rows = fut.result()
        except Exception as err:  # a task Dask gave up on (e.g. its workers kept dying)
            result.messages.append(f"{n} points not run: {type(err).__name__}: {err}")
        else:
            res.write_shard(out, rows)
            result.n_run += n
            result.n_failed += len({r["point_id"] for r in rows if r["status"] != "ok"})
            for r in rows:
                c = counts.setdefault(r["controller"], {"ok": 0, "failed": 0, "diverged": 0})
                c[r["status"]] = c.get(r["status"], 0) + 1
            man.data.update(done=result.n_run, failed_points=result.n_failed, skipped=result.n_skipped)
            man.write()
            if bar is not None:
                bar.update(n)
                bar.set_postfix(failed=result.n_failed)
        _raise_pending(list(stop))
        submit()


def _shutdown(client, cluster) -> None:
    """Close the client, then the local cluster (see :func:`nrftc.sweep.cluster.shutdown`)."""
    shutdown(client, cluster)

"""The study loop of :func:`nrftc.tune.run_tune`: the output folder, ask a batch, run it on Dask, tell, repeat.

See :mod:`nrftc.tune.study` for what the loop guarantees (resume, determinism, a killed worker).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.exceptions import ConfigError, IncompleteRunError, Terminated
from ..output.manifest import MANIFEST, RunManifest, pid_alive, read_manifest
from ..sweep import results as res
from ..sweep.cluster import Starter
from ..sweep.points import config_hash
from ..sweep.worker import run_batch
from .objective import failed_trial, param_violations, score, trial_outcome
from .spec import TuneError, TuneSpec, check_budget, load_tune, parse_tune
from .study import (
    JOURNAL,
    Setup,
    TuneDirExists,
    TuneFailed,
    TuneResult,
    distributions,
    make_sampler,
    prepare,
    start_params,
    trial_config,
)


@dataclass
class Folder:
    """The output folder of a tune and its manifest.

    Attributes:
        path: the folder (absolute); manifest: its ``run.json``; resumed: an existing study is continued.
    """

    path: Path
    manifest: RunManifest
    resumed: bool


def open_folder(spec: TuneSpec, out: Path, resume: bool, force: bool, fingerprint: str) -> Folder:
    """Create (or, with ``resume``, reopen) the output folder and write its ``running`` manifest.

    Raises:
        TuneDirExists: a study is there and neither ``resume`` nor ``force``; ``resume`` without a study,
            or with the study of a different tune file.
        RunDirExists / OutputError: the folder cannot be used (see :func:`nrftc.output.rundir.make_run_dir`).
        IncompleteRunError: another live process is running this study.
    """
    import yaml

    from ..output.rundir import make_run_dir

    out = out.expanduser().resolve()
    if resume:
        data = read_manifest(out) if out.is_dir() else None
        if data is None or not (out / JOURNAL).is_file():
            raise TuneDirExists(f"{out}: no tuning study to resume (no {JOURNAL} and {MANIFEST}); drop --resume")
        if data.get("fingerprint") != fingerprint:
            raise TuneDirExists(
                f"{out}: holds the study of another tune file (or of this one before an edit); --resume continues only "
                "the same tune (the trial budget may change): use --force to start over or another --out"
            )
        if data.get("status") == "running" and pid_alive(data.get("pid")):
            raise IncompleteRunError(out, "running", f"another nrftc process (pid {data['pid']}) runs this study")
        data.update(status="running", pid=os.getpid(), message="", finished=None)
        man = RunManifest(out, data)
        man.write(during_run=False)
        return Folder(out, man, True)
    if (out / JOURNAL).is_file() and not force:
        raise TuneDirExists(f"{out}: holds a tuning study; use --resume to continue it or --force to start over")
    run = make_run_dir(spec.name, out, str(out.parent), force)
    man = RunManifest.start(run, spec.name, yaml.safe_dump(spec.raw, sort_keys=False))
    man.data.update(kind="tune", fingerprint=fingerprint, tune_file=spec.source, base=spec.base_source)
    from ..output.rundir import write_text

    write_text(run / "tune.yaml", yaml.safe_dump(_resolved_tune(spec), sort_keys=False), man, during_run=False)
    man.will_write(run / JOURNAL)
    return Folder(run, man, False)


def _resolved_tune(spec: TuneSpec) -> dict[str, Any]:
    return {
        "name": spec.name,
        "source": spec.source,
        "base": spec.base_source,
        "set": spec.set + [f"{k}={v}" for k, v in spec.set_urdf.items()],
        "controller": spec.controller,
        "params": {
            p.name: {"low": p.low, "high": p.high, "log": p.log, "int": p.integer, "step": p.step} for p in spec.params
        },
        "scenarios": [
            {"name": s.name, "set": list(s.overrides) + [f"{k}={v}" for k, v in s.urdf_edits]} for s in spec.scenarios
        ],
        "objective": spec.objective.to_dict(),
        "constraints": [c.text for c in spec.constraints],
        "sampler": spec.sampler,
        "trials": spec.trials,
        "batch": spec.batch,
        "seed": spec.seed,
        "start": spec.start,
    }


def _one_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}"


def _payloads(setup: Setup, number: int, params: dict[str, Any]) -> list[dict[str, Any]]:
    """One sweep-worker payload per scenario of trial ``number`` (configs built, so an invalid one raises)."""
    from ..experiment.config import build_experiment

    spec = setup.spec
    out = []
    for j, s in enumerate(spec.scenarios):
        cfg = trial_config(setup, s.name, params)
        exp = build_experiment(cfg, source=spec.base_source, base_dir=spec.base_dir, models=setup.models)
        ov = [*setup.scenario_ov[s.name], *_param_ov(setup, params)]  # `nrftc run BASE --set ...` reruns it
        out.append(
            {
                "id": number * len(spec.scenarios) + j,
                "combo": number,
                "repeat": 0,
                "seed": exp.seed,
                "values": {"trial": number, "scenario": s.name, **params},
                "config": cfg,
                "hash": config_hash(exp.resolved),
                "overrides": json.dumps(ov),
            }
        )
    return out


def _param_ov(setup: Setup, params: dict[str, Any]) -> list[str]:
    from .objective import param_overrides

    return param_overrides(setup.index, params)


def _describe(params: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items())


def _open_study(setup: Setup, out: Path) -> Any:
    """The Optuna study in ``out``'s journal: created (its start trials enqueued) or resumed.

    A trial in flight when an earlier run was killed is marked failed (a resume asks new ones).
    """
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    from optuna.trial import TrialState

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    spec = setup.spec
    storage = JournalStorage(JournalFileBackend(str(out / JOURNAL)))
    directions: list[Any] = ["minimize", "minimize"] if spec.pareto else ["minimize"]
    study = optuna.create_study(
        storage=storage,
        study_name=spec.name,
        directions=directions,
        load_if_exists=True,
        sampler=make_sampler(spec, spec.seed),
    )
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):  # in flight when a run was killed
        study.tell(t.number, state=TrialState.FAIL)
    if not study.trials:
        for kind, params in start_params(setup):
            study.enqueue_trial(params, user_attrs={"start": kind})
    return study


def _count(result: TuneResult, setup: Setup, study: Any, pick: str | None) -> None:
    """Fill ``result``'s trial counts and its chosen trial from the study."""
    from optuna.trial import TrialState

    from .outputs import chosen_trial

    states = [t.state for t in study.trials]
    result.n_trials = sum(s in (TrialState.COMPLETE, TrialState.PRUNED) for s in states)
    result.n_pruned = sum(s == TrialState.PRUNED for s in states)
    result.n_failed = sum(s == TrialState.FAIL for s in states)
    best = chosen_trial(setup, study, pick)
    if best is not None:
        result.best, result.best_params, result.best_value = best.number, dict(best.params), list(best.values)


def drive(
    setup: Setup,
    folder: Folder,
    remote: Any,
    target: int,
    pick: str | None,
    say: Callable[[str], None],
    scheduler: str | None,
) -> TuneResult:
    """Run the study to ``target`` finished trials (see :mod:`nrftc.tune.study`); write the outputs at the end."""
    from optuna.trial import TrialState

    from .outputs import write_outputs

    spec = setup.spec
    out, man = folder.path, folder.manifest
    man.wrote(sorted((out / "urdf").glob("*.urdf")) if (out / "urdf").is_dir() else [])
    study = _open_study(setup, out)
    result = TuneResult(out, "running")
    dists = distributions(spec)
    L = setup.theory.L if setup.theory is not None else math.nan
    man.data.update(
        trials_target=target, scheduler=scheduler or "local", theory=setup.theory.describe() if setup.theory else None
    )
    man.write()

    def finished() -> int:
        return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED)))

    in_flight: list[Any] = []
    client = None
    t_start = time.perf_counter()
    error: BaseException | None = None
    try:
        while (n_done := finished()) < target:
            k = min(spec.batch, target - n_done)
            study.sampler = make_sampler(spec, _batch_seed(spec.seed, len(study.trials)))
            in_flight = [study.ask(dists) for _ in range(k)]
            work: dict[int, tuple[Any, dict[str, Any], list[dict[str, Any]]]] = {}
            for tr in in_flight:
                params = dict(tr.params)
                broken = param_violations(spec, params, L)
                reason = "; ".join(f"{c} broken (by {v:.4g})" for c, v in broken.items())
                if not reason:
                    try:
                        work[tr.number] = (tr, params, _payloads(setup, tr.number, params))
                    except ConfigError as err:
                        reason = _one_line(err)
                if reason:
                    tr.set_user_attr("reason", reason)
                    study.tell(tr, state=TrialState.PRUNED)
                    result.n_run += 1
                    say(f"trial {tr.number} [{finished()}/{target}] {_describe(params)}: pruned ({reason})")
            futures = {}
            if work:
                if client is None:
                    client = remote.get()[0]
                for num, (_, _, pls) in work.items():
                    futures[num] = [client.submit(run_batch, setup.job, [p], pure=False, retries=2) for p in pls]
            for num in sorted(work):
                tr, params, _ = work[num]
                rows: list[dict[str, Any]] = []
                try:
                    for f in futures[num]:
                        rows.extend(f.result())
                except Exception as err:  # a task Dask gave up on (its workers kept dying): the trial fails
                    result.messages.append(f"trial {num}: {_one_line(err)}")
                    study.tell(tr, state=TrialState.FAIL)
                    continue
                _tell(study, setup, tr, params, rows, out, man)
                result.n_run += 1
                best = _best_line(study, spec)
                shown = trial_outcome(study.trials[num])
                say(
                    f"trial {num} [{finished()}/{target}] {_describe(params)}: {shown}{best} "
                    f"({time.perf_counter() - t_start:.0f} s)"
                )
            in_flight = []
            if futures and all(t.state == TrialState.FAIL for t in study.trials[-k:]):
                raise TuneFailed("every trial of a batch failed on the cluster: " + "; ".join(result.messages[-k:]))
        result.status = "complete"
    except (KeyboardInterrupt, Terminated) as err:
        result.status, error = "interrupted", err
    except BaseException as err:
        result.status, error = "failed", err
    finally:
        for tr in in_flight:  # asked but not told: they do not count (resume asks new ones)
            if study.trials[tr.number].state == TrialState.RUNNING:
                study.tell(tr, state=TrialState.FAIL)
        if remote is not None:
            remote.discard()
    result.files = write_outputs(setup, study, out, man, pick)
    _count(result, setup, study, pick)
    man.data.update(trials_finished=result.n_trials, best_trial=result.best, errors=result.messages)
    message = "" if error is None else _one_line(error)
    man.finish(result.status, message)
    if error is not None:
        raise error
    return result


def _batch_seed(seed: int, n: int) -> int:
    from .study import _batch_seed as bs

    return bs(seed, n)


def _tell(study, setup: Setup, tr, params: dict[str, Any], rows: list[dict[str, Any]], out: Path, man) -> None:
    """Score a trial from its rows, write its rows as a shard (recorded in the manifest), tell Optuna."""
    spec = setup.spec
    by = {r["scenario"]: r for r in rows}
    sc = score(spec, by, setup.task_axes, setup.effort)
    start = tr.user_attrs.get("start", "")
    for r in rows:
        r.update(objective=sc.values[0], objective_raw=sc.raw[0], feasible=sc.feasible, start=start)
        if spec.pareto:
            r.update(objective_chattering=sc.values[1], objective_chattering_raw=sc.raw[1])
        r["scenario_value"] = sc.per_scenario[r["scenario"]]["value"]
    shard = res.write_shard(out, rows)
    if shard is not None:
        man.wrote([shard])
    tr.set_user_attr("raw", sc.raw)
    tr.set_user_attr("failures", sc.failures)
    tr.set_user_attr("feasible", sc.feasible)
    violation = float(sum(min(v, 1e12) for v in sc.violations.values()))  # <= 0: feasible
    if spec.sampler in ("tpe", "nsga2"):  # the samplers that use constraints (CMA-ES would warn)
        tr.set_constraint("violation", violation)
    tr.set_user_attr("violations", {k: min(v, 1e12) for k, v in sc.violations.items()})
    tr.set_user_attr(
        "per_scenario",
        {
            k: {"tracking": v["tracking"], "chattering": v["chattering"], "status": v["status"]}
            for k, v in sc.per_scenario.items()
        },
    )
    study.tell(tr, sc.values if spec.pareto else sc.values[0])


def _best_line(study, spec: TuneSpec) -> str:
    if spec.pareto:
        return f"; Pareto front: {len(study.best_trials)} trials"
    try:
        b = study.best_trial
    except ValueError:
        return ""
    if failed_trial(b):  # the best told value is a penalty: no trial has finished every scenario yet
        return "; best so far: none (every trial failed)"
    return f"; best so far: trial {b.number} ({b.value:.4g})"


def _fingerprint(spec: TuneSpec) -> str:
    """Hash of what defines the study (everything but the trial budget)."""
    raw = {k: v for k, v in spec.raw.items() if k not in ("trials", "description")}
    return config_hash({"raw": raw, "base": spec.base_config})


def run_tune(
    tune: str | os.PathLike | Mapping | TuneSpec,
    out_dir: str | os.PathLike | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    force: bool = False,
    trials: int | None = None,
    seed: int | None = None,
    yes: bool = False,
    pick: str | None = None,
    echo: Callable[[str], None] | None = None,
) -> TuneResult:
    """Run (or continue) a tuning study (see the module docstring and :mod:`nrftc.tune.spec` for the file).

    Args:
        tune: a tune file, its parsed mapping, or a :class:`~nrftc.tune.spec.TuneSpec`.
        out_dir: the output folder (default ``runs/tune/<name>``).
        workers: local worker processes (default: one per core); ignored with ``scheduler``.
        scheduler: address of a running Dask scheduler (``tcp://HOST:PORT``).
        resume: continue the study in ``out_dir`` (finished trials are kept, not rerun).
        force: start over in a folder that holds a previous tune (only the files its manifest lists go).
        trials: finished trials to reach (default: the file's ``trials``).
        seed: the sampler seed (default: the file's ``seed``).
        yes: allow a budget over :data:`~nrftc.tune.spec.RUN_LIMIT` runs.
        pick: pareto only: ``knee`` or a trial number for ``best.yaml`` (default: the file's ``objective.pick``).
        echo: callable for one line per finished trial and other messages (default: none).

    Returns:
        :class:`TuneResult`.

    Raises:
        TuneError / ConfigError: a bad tune file, before any trial. SchedulerUnreachable: ``scheduler``
        does not answer. TuneDirExists: the folder holds a study and neither ``resume`` nor ``force``.
        KeyboardInterrupt / Terminated: after the study, table and report are saved (status ``interrupted``).
    """
    import dataclasses

    say = echo or (lambda msg: None)
    if isinstance(tune, TuneSpec):
        spec = tune
    elif isinstance(tune, Mapping):
        spec = parse_tune(tune)
    else:
        spec = load_tune(tune)
    if seed is not None:
        if seed < 0:
            raise TuneError("--seed", seed, "expected an integer >= 0", spec.source)
        spec = dataclasses.replace(spec, seed=int(seed))
    target = spec.trials if trials is None else int(trials)
    if target < 1:
        raise TuneError("--trials", trials, "expected at least 1", spec.source)
    check_budget(spec, target, yes)
    if pick is not None and pick != "knee" and not pick.isdigit():
        raise TuneError("--pick", pick, "expected knee or a trial number", spec.source)
    out = Path(out_dir) if out_dir is not None else Path("runs") / "tune" / spec.name
    import shutil
    import tempfile

    tmp = Path(tempfile.mkdtemp(prefix="nrftc-tune-"))
    try:  # everything is validated before the output folder is touched
        setup = prepare(spec, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    remote = Starter(scheduler, workers) if scheduler else None  # a scheduler answers before the folder is made
    try:
        folder = open_folder(spec, out, resume, force, _fingerprint(spec))
        try:
            if spec.set_urdf or any(s.urdf_edits for s in spec.scenarios):  # the URDF copies, now in the folder
                setup = prepare(spec, folder.path / "urdf", theory=setup.theory)
            if remote is None:
                remote = Starter(None, workers)  # the local cluster starts in the background
        except BaseException as err:
            folder.manifest.finish("failed", _one_line(err))
            raise
        return drive(setup, folder, remote, target, pick, say, scheduler)
    finally:
        if remote is not None:
            remote.discard()


__all__ = ["Folder", "drive", "open_folder", "run_tune"]

"""What a tune writes: ``trials.parquet``, ``best.yaml``, ``report.md``, ``figures/`` (and ``pareto.csv``).

* ``trials.parquet``: one row per finished trial and scenario: ``trial`` (Optuna's number),
  ``scenario``, the tuned params, the sweep table's columns (:func:`nrftc.sweep.worker.run_point`),
  ``objective`` (the value told to Optuna), ``objective_raw`` (without the constraint penalty),
  ``feasible``, ``scenario_value``, ``start`` (``theory``/``base`` for the enqueued first trials).
  Rows of trials that did not finish (in flight when a run stopped) are dropped; a row appears once.
* ``best.yaml``: the base experiment with the ``set`` overrides and the chosen trial's params, only the
  tuned controller, written as resolved (absolute URDF path): ``nrftc run best.yaml`` runs it as is.
  Single objective: the best feasible trial; ``pareto``: the knee of the front (the point nearest to
  the front's ideal corner, both objectives scaled to [0, 1] over the front) or ``--pick N``.
* ``report.md``: the chosen trial, the theory start, the scenario table of the chosen trial against
  the start trials, the Pareto front (pareto), the objective's history, and the figures
  (objective per trial with the best-so-far curve; the two main params coloured by the objective;
  the Pareto front).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any

from ..core.io import atomic_path, md_text, to_builtin
from ..experiment.scorecard import TOLERANCE
from ..output.rundir import write_text, writing
from ..sweep import results as res
from .objective import failed_trial
from .study import Setup, trial_config

TRIALS = "trials.parquet"
META_KEY = b"nrftc.tune"


def merge_trials(out: Path, keep: set[int], meta: dict[str, Any]) -> Path | None:
    """Fold ``trials.parquet`` and the shards into ``trials.parquet``: rows of the ``keep`` trials, one per
    (trial, scenario), in trial order; then remove the shards. None if there are no rows."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = []
    if (out / TRIALS).is_file():
        tables.append(pq.read_table(out / TRIALS).replace_schema_metadata(None))
    shards = sorted((out / res.SHARDS).glob("part-*.parquet"))
    part = res.read_table(out)  # the shards (there is no results.parquet in a tune folder)
    if part is not None:
        tables.append(part)
    if not tables:
        return None
    t = pa.concat_tables(tables, promote_options="permissive")
    trial, scen = t.column("trial").to_pylist(), t.column("scenario").to_pylist()
    seen: set[tuple[int, str]] = set()
    idx = []
    for i, key in enumerate(zip(trial, scen)):
        if key[0] in keep and key not in seen:
            seen.add(key)
            idx.append(i)
    idx.sort(key=lambda i: (trial[i], t.column("point_id")[i].as_py()))
    t = t.take(pa.array(idx, type=pa.int64())).replace_schema_metadata({META_KEY: json.dumps(meta).encode()})
    with writing(out / TRIALS), atomic_path(out / TRIALS, suffix=".parquet") as tmp:
        pq.write_table(t, tmp)
    for s in shards:
        s.unlink(missing_ok=True)
    if (out / res.SHARDS).is_dir() and not any((out / res.SHARDS).iterdir()):
        (out / res.SHARDS).rmdir()
    return out / TRIALS


def knee(points: list[tuple[int, float, float]]) -> int | None:
    """The trial number of the knee of a 2-objective front ``[(number, f1, f2), ...]`` (both minimised).

    Each objective is scaled to [0, 1] over the front; the knee is the point nearest to (0, 0).
    """
    if not points:
        return None
    f1 = [p[1] for p in points]
    f2 = [p[2] for p in points]

    def scale(v, lo, hi):
        return 0.0 if hi <= lo else (v - lo) / (hi - lo)

    best = min(points, key=lambda p: (math.hypot(scale(p[1], min(f1), max(f1)), scale(p[2], min(f2), max(f2))), p[0]))
    return best[0]


def chosen_trial(setup: Setup, study, pick: str | None):
    """The trial ``best.yaml`` takes (see the module docstring); None if no trial completed with every scenario
    finished (a failed trial's objective is the penalty: it is never chosen)."""
    from optuna.trial import TrialState

    done = [t for t in study.trials if t.state == TrialState.COMPLETE and not failed_trial(t)]
    if not done:
        return None
    pick = pick or setup.spec.objective.pick
    if pick != "knee":
        n = int(pick)
        hit = [t for t in done if t.number == n]
        if not hit:
            from .spec import TuneError

            raise TuneError("--pick", pick, f"trial {n} is not a completed trial of the study", setup.spec.source)
        return hit[0]
    if setup.spec.pareto:
        front = [t for t in study.best_trials if t.state == TrialState.COMPLETE]
        k = knee([(t.number, t.values[0], t.values[1]) for t in front])
        return next(t for t in done if t.number == k)
    return min(done, key=lambda t: (t.value, t.number))


def best_config(setup: Setup, params: dict[str, Any]) -> dict:
    """The resolved experiment of ``params`` on the base (with ``set``), ready for ``nrftc run`` as is."""
    from ..experiment.config import build_experiment

    spec = setup.spec
    raw = trial_config(setup, None, params)
    exp = build_experiment(raw, source=spec.base_source, base_dir=spec.base_dir, models=setup.models)
    resolved = to_builtin(exp.resolved)
    urdf = resolved.get("robot", {}).get("urdf")
    if isinstance(urdf, str):
        cand = (Path(spec.base_dir) / urdf).expanduser()
        if cand.is_file():
            resolved["robot"]["urdf"] = str(cand.resolve())
    resolved["name"] = f"{spec.name}_best"
    return resolved


def _objective_unit(setup: Setup) -> str:
    """The objective's unit: its tracking metric's, plus the chattering term's when it is weighted in."""
    from ..sweep.units import metric_unit

    obj = setup.spec.objective
    unit = metric_unit(obj.metric, setup.task_axes) or "1"
    return unit if not obj.chattering else f"{unit} + {obj.chattering:g} x {obj.chattering_metric}"


def _fig_history(study, setup: Setup, path: Path) -> None:
    from optuna.trial import TrialState

    from ..output.plots import pyplot, save_figure

    plt = pyplot()
    every = [t for t in study.trials if t.state == TrialState.COMPLETE]
    done = [t for t in every if not failed_trial(t)]
    fig, ax = plt.subplots(figsize=(7, 4))
    xs = [t.number for t in done]
    ys = [t.values[0] for t in done]
    ax.scatter(xs, ys, s=16, label="trial (objective)")
    best, curve = math.inf, []
    for y in ys:
        best = min(best, y)
        curve.append(best)
    if not setup.spec.pareto and done:
        ax.step(xs, curve, where="post", color="C3", label="best so far")
    if done:
        ax.set_yscale("log")
    _mark_failed(ax, every)
    if every:  # every trial's number in view, the failed ones' too (drawn in axes coordinates)
        from matplotlib.ticker import MaxNLocator

        numbers = [t.number for t in every]
        ax.set_xlim(min(numbers) - 0.5, max(numbers) + 0.5)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("trial [1]")
    ax.set_ylabel(f"objective: {setup.spec.objective.type} {setup.spec.objective.metric} [{_objective_unit(setup)}]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def _mark_failed(ax: Any, trials: list[Any]) -> None:
    """Draw each failed trial (a scenario did not finish) as a red x at the top edge, at its trial number; the
    legend entry names the reasons (diverged, singular, ...): its objective is the penalty, not a value."""
    from matplotlib.transforms import blended_transform_factory

    bad = [t for t in trials if failed_trial(t)]
    if not bad:
        return
    kinds = sorted({r.split(":")[0] for t in bad for r in t.user_attrs["failures"].values()})
    top = blended_transform_factory(ax.transData, ax.transAxes)
    ax.scatter([t.number for t in bad], [0.97] * len(bad), transform=top, marker="x", s=40, c="red",
               clip_on=False, label=f"failed: {', '.join(kinds)} (no objective)")  # fmt: skip


def _fig_scatter(study, setup: Setup, path: Path) -> None:
    from optuna.trial import TrialState

    from ..output.plots import pyplot, save_figure

    plt = pyplot()
    a, b = setup.spec.params[0], setup.spec.params[1]
    every = [t for t in study.trials if t.state == TrialState.COMPLETE]
    done = [t for t in every if not failed_trial(t)]
    fig, ax = plt.subplots(figsize=(6, 5))
    vals = [math.log10(max(t.values[0], 1e-12)) for t in done]
    sc = ax.scatter([t.params[a.name] for t in done], [t.params[b.name] for t in done], c=vals, cmap="viridis_r", s=22)
    fig.colorbar(sc, ax=ax, label=f"log10 objective [log10 {_objective_unit(setup)}]")
    bad = [t for t in every if failed_trial(t)]
    if bad:  # no objective to colour: a failed trial is a red x where it was sampled
        kinds = sorted({r.split(":")[0] for t in bad for r in t.user_attrs["failures"].values()})
        ax.scatter([t.params[a.name] for t in bad], [t.params[b.name] for t in bad], marker="x", s=40, c="red",
                   label=f"failed: {', '.join(kinds)}")  # fmt: skip
    ch = chosen_trial(setup, study, None)
    if ch is not None:
        ax.scatter([ch.params[a.name]], [ch.params[b.name]], marker="*", s=200, c="red", label=f"chosen: {ch.number}")
    if ch is not None or bad:
        ax.legend()
    ax.set_xscale("log" if a.log else "linear")
    ax.set_yscale("log" if b.log else "linear")
    ax.set_xlabel(f"{a.name} [{setup.units.get(a.name) or 'no unit declared'}]")
    ax.set_ylabel(f"{b.name} [{setup.units.get(b.name) or 'no unit declared'}]")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def _fig_pareto(study, setup: Setup, path: Path) -> None:
    from optuna.trial import TrialState

    from ..output.plots import pyplot, save_figure

    plt = pyplot()
    every = [t for t in study.trials if t.state == TrialState.COMPLETE]
    done = [t for t in every if not failed_trial(t)]
    front = sorted((t for t in study.best_trials if not failed_trial(t)), key=lambda t: t.values[0])
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.scatter([t.values[0] for t in done], [t.values[1] for t in done], s=14, c="0.6", label="trials")
    ax.plot([t.values[0] for t in front], [t.values[1] for t in front], "o-", c="C3", label="Pareto front")
    if done:
        ax.set_xscale("log")
        ax.set_yscale("log")
    bad = [t for t in every if failed_trial(t)]
    if bad:
        note = f"{len(bad)} failed trial(s) not drawn (no objective): see report.md"
        ax.text(0.02, 0.97, note, transform=ax.transAxes, va="top", color="red")
    from ..sweep.units import metric_unit

    obj = setup.spec.objective
    ax.set_xlabel(f"tracking: worst {obj.metric} over scenarios [{metric_unit(obj.metric, setup.task_axes) or '1'}]")
    chat = metric_unit(obj.chattering_metric, setup.task_axes) or "1"
    ax.set_ylabel(f"chattering: worst {obj.chattering_metric} over scenarios [{chat}]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def _scenario_table(setup: Setup, study, chosen, rows: dict[tuple[int, str], dict[str, Any]]) -> list[str]:
    """Per scenario: the start trials' and the chosen trial's tracking, chattering and scorecard success."""
    refs = [(t.user_attrs.get("start"), t) for t in study.trials if t.user_attrs.get("start") and t.values]
    cols = [*(f"{k} (trial {t.number})" for k, t in refs), f"chosen (trial {chosen.number})"]
    trials = [t for _, t in refs] + [chosen]
    obj = setup.spec.objective
    lines = [
        f"Per scenario: {obj.metric} (max over the task axes) / {obj.chattering_metric}; 'ok' = the scorecard's "
        f"success (finished and RMS after the transient <= {TOLERANCE:g} on every axis).",
        "",
        "| scenario | " + " | ".join(cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    for s in setup.spec.scenarios:
        cells = []
        for t in trials:
            r = rows.get((t.number, s.name))
            p = t.user_attrs.get("per_scenario", {}).get(s.name)
            if r is None or p is None:
                cells.append("-")
                continue
            if r.get("status") != "ok":  # no value: the penalty is not a measurement
                cells.append(f"FAIL ({md_text(str(r.get('status')))})")
                continue
            rms = max(float(r.get(f"rms_after.{a}", math.nan)) for a in setup.task_axes)
            ok = "ok" if rms <= TOLERANCE else "FAIL"
            cells.append(f"{p['tracking']:.3g} / {p['chattering']:.3g} {ok}")
        lines.append(f"| {md_text(s.name)} | " + " | ".join(cells) + " |")
    score = []
    for t in trials:
        n = 0
        for s in setup.spec.scenarios:
            r = rows.get((t.number, s.name))
            if r is not None and r.get("status") == "ok":
                n += max(float(r.get(f"rms_after.{a}", math.nan)) for a in setup.task_axes) <= TOLERANCE
        score.append(f"{n} / {len(setup.spec.scenarios)}")
    lines.append("| **scorecard** | " + " | ".join(score) + " |")
    return lines


def _write_pareto(setup: Setup, study, out: Path, man) -> list[str]:
    """Write ``pareto.csv`` (the front, tracking ascending) and return its ``report.md`` section."""
    spec = setup.spec
    front = sorted(study.best_trials, key=lambda t: t.values[0])
    text = io.StringIO(newline="")
    w = csv.writer(text)
    w.writerow(["trial", *[p.name for p in spec.params], "tracking", "chattering"])
    for t in front:
        w.writerow([t.number, *[t.params[p.name] for p in spec.params], *t.values])
    write_text(out / "pareto.csv", text.getvalue(), man)
    lines = [
        "## Pareto front (tracking vs chattering)",
        "",
        "| trial | params | tracking | chattering |",
        "|---|---|---|---|",
    ]
    lines += [f"| {t.number} | {_params(t.params)} | {t.values[0]:.4g} | {t.values[1]:.4g} |" for t in front]
    return [*lines, ""]


def write_outputs(setup: Setup, study, out: Path, man, pick: str | None) -> list[Path]:
    """Merge the table, write ``best.yaml``, ``report.md`` and the figures (each recorded in the manifest first)."""
    import yaml
    from optuna.trial import TrialState

    spec = setup.spec
    keep = {t.number for t in study.trials if t.state == TrialState.COMPLETE}
    meta = {
        "name": spec.name,
        "controller": spec.controller,
        "params": [p.name for p in spec.params],
        "scenarios": [s.name for s in spec.scenarios],
        "objective": spec.objective.to_dict(),
        "task_axes": list(setup.task_axes),
    }
    man.will_write(out / TRIALS)
    table = merge_trials(out, keep, meta)
    man.data["files"] = [f for f in man.data["files"] if not f.startswith(f"{res.SHARDS}/")]  # folded into the table
    files: list[Path] = [table] if table else []
    by = {(int(r["trial"]), str(r["scenario"])): r for r in (res.load_results(table)[0] if table else [])}
    chosen = chosen_trial(setup, study, pick)
    lines = [f"# Tune: {md_text(spec.name)}", ""]
    if spec.description:
        lines += [md_text(spec.description), ""]
    states = [t.state for t in study.trials]
    n_c, n_p, n_f = (sum(s == x for s in states) for x in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL))
    n_bad = sum(failed_trial(t) for t in study.trials if t.state == TrialState.COMPLETE)
    searched = ", ".join(f"{p.name} [{setup.units.get(p.name) or '-'}]" for p in spec.params)
    lines += [
        f"Controller {md_text(spec.controller)} of `{md_text(os.path.basename(spec.base_source))}`; sampler "
        f"{spec.sampler}, seed {spec.seed}, batches of {spec.batch}; {len(spec.scenarios)} scenarios; objective "
        f"{spec.objective.type} of {spec.objective.metric}"
        + (
            f" + {spec.objective.chattering:g} x {spec.objective.chattering_metric}"
            if spec.objective.chattering
            else ""
        )
        + (f"; constraints: {', '.join(c.text for c in spec.constraints)}" if spec.constraints else "")
        + ".",
        "",
        f"Trials: {n_c} complete ({n_bad} failed: a scenario's run did not finish, reasons in the history), "
        f"{n_p} pruned, {n_f} lost (in flight when a run stopped; not counted).",
        "",
        "Parameters searched, in the units their law declares for its surface (as in `nrftc list`, `config.yaml` and "
        "the figures): " + md_text(searched) + ".",
        "",
    ]
    if setup.theory is not None:
        lines += [f"Theory start (Levant's super-twisting rule): {setup.theory.describe()}.", ""]
    if chosen is not None:
        cfg = best_config(setup, dict(chosen.params))
        head = (
            f"# nrftc tune {spec.name}: trial {chosen.number}, {_params(chosen.params)}, objective "
            f"{', '.join(f'{v:.6g}' for v in chosen.values)}\n"
        )
        files.append(write_text(out / "best.yaml", head + yaml.safe_dump(cfg, sort_keys=False), man))
        feas = "" if chosen.user_attrs.get("feasible", True) else " (INFEASIBLE: no trial met every constraint)"
        lines += [
            "## Chosen trial",
            "",
            f"Trial {chosen.number}: {_params(chosen.params)}; objective "
            f"{', '.join(f'{v:.4g}' for v in chosen.values)}{feas}. `best.yaml` holds it: `nrftc run best.yaml`.",
            "",
            *_scenario_table(setup, study, chosen, by),
            "",
        ]
    if spec.pareto:
        lines += _write_pareto(setup, study, out, man)
        files.append(out / "pareto.csv")
    figs = out / "figures"
    figs.mkdir(exist_ok=True)
    plots = [("objective.png", lambda p: _fig_history(study, setup, p))]
    if len(spec.params) >= 2:
        plots.append(("params.png", lambda p: _fig_scatter(study, setup, p)))
    if spec.pareto:
        plots.append(("pareto.png", lambda p: _fig_pareto(study, setup, p)))
    if n_c:
        for name, draw in plots:
            man.will_write(figs / name)
            draw(figs / name)
            files.append(figs / name)
            lines += [f"![{name}](figures/{name})", ""]
    lines += ["## History", "", "| trial | state | params | objective | note |", "|---|---|---|---|---|"]
    for t in study.trials:
        v = ", ".join(f"{x:.4g}" for x in t.values) if t.values else "-"
        if failed_trial(t):
            v = f"failed ({v}: penalty)"
        note = t.user_attrs.get("start") or t.user_attrs.get("reason") or ""
        for scen, why in (t.user_attrs.get("failures") or {}).items():
            note = (note + "; " if note else "") + f"{scen}: {why}"
        if t.user_attrs.get("violations"):
            note = (note + "; " if note else "") + "broken: " + ", ".join(t.user_attrs["violations"])
        lines.append(f"| {t.number} | {t.state.name.lower()} | {_params(t.params)} | {v} | {md_text(note)} |")
    files.append(write_text(out / "report.md", "\n".join(lines) + "\n", man))
    return files


def _params(params: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in params.items())


__all__ = ["TRIALS", "best_config", "chosen_trial", "knee", "merge_trials", "write_outputs"]

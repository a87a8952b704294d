"""Config -> runs -> results on disk: ``nrftc.run_experiment("configs/paper_table2.yaml")``.

A run directory (default ``runs/<name>-<timestamp>/``, never overwritten unless
``force``) receives, each file written atomically:

* ``run.json``: the manifest (:mod:`nrftc.output.manifest`), written first (``running``) and last
  (``complete``, ``failed`` or ``interrupted``), listing every file before it is written;
* ``config.yaml``: the resolved config (defaults filled in);
* ``<controller>.npz``: one log per controller (see :class:`~nrftc.simulation.loop.SimulationLog`);
* ``figures/*.png``: the analogues of the paper's Figs. 2-8 (see :mod:`nrftc.output.plots`);
* ``report.md``: the tables, and a "Figures" section linking every figure written;
* ``playback.html``: a self-contained MeshCat replay (see :mod:`nrftc.playback`);
* ``metrics.json``: per controller (see :mod:`nrftc.output.metrics`), written last, then the
  manifest's final status.

Before anything is simulated the folder is created, its free space checked against a rough
estimate of what the run writes and the manifest written: a failure there is an
:class:`~nrftc.core.exceptions.OutputError` with exit code 2; a write that fails later is one
with exit code 1, and leaves no half-written file (every write is atomic).

A controller whose run stops early (a singular law, divergence) keeps its log up
to that point and its metrics say why; the other controllers still run.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..control.laws.compose import units_comment
from ..core.exceptions import OutputError
from ..core.io import to_builtin
from ..output.manifest import RunManifest, run_status, stop_status
from ..output.metrics import compute_metrics
from ..output.report import format_report
from ..output.rundir import (
    RunDirExists,
    check_output_space,
    make_run_dir,
    path_exists,
    save_log,
    write_text,
    writing,
)
from ..simulation.loop import SimulationLog
from .checks import configured_events
from .config import apply_overrides, build_experiment, load_experiment
from .scenario import Experiment


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` produced.

    Attributes:
        run_dir: the run directory.
        metrics: controller name -> metrics dict (``metrics[name]["rms"]`` per task axis).
        logs: controller name -> :class:`~nrftc.simulation.loop.SimulationLog`.
        failures: one message per controller whose run stopped early.
        experiment: the validated :class:`~nrftc.experiment.config.Experiment`.
        files: the files written.
    """

    run_dir: Path
    metrics: dict[str, dict]
    logs: dict[str, SimulationLog]
    failures: list[str]
    experiment: Experiment
    files: list[Path] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True if every controller ran to the end."""
        return not self.failures

    @property
    def status(self) -> str:
        """The run's final manifest status: ``complete``, or ``partial`` when a controller stopped early."""
        return run_status({name: str(log.status) for name, log in self.logs.items()})


def output_bytes(exp: Experiment, html: bool, figures: bool) -> int:
    """A rough upper estimate [bytes] of what a run writes: the logs uncompressed, the figures, the replay."""
    from .config.loader import log_nbytes

    n = exp.sim.n_control + 1
    per_log = log_nbytes(n, exp.robot.task.m, exp.plant_model.nq, exp.plant_model.nv)
    total = per_log * len(exp.controller_specs) + (1 << 20)  # + config, report, metrics, manifest
    if figures:
        total += 8 << 20
    if html:  # MeshCat's viewer script and meshes (a few MiB) + the animation's key frames
        frames = exp.sim.T * exp.output["fps"] * len(exp.controller_specs)
        total += (8 << 20) + int(frames * 64 * (exp.plant_model.njoints + 4))
    return int(total)


def run_controller(exp: Experiment, ctrl: Any, *, progress: bool = False) -> tuple[SimulationLog, dict]:
    """Simulate one controller of an experiment and compute its metrics (what ``nrftc run`` does per controller).

    Args:
        exp: the validated experiment.
        ctrl: one controller from ``exp.build_controllers()``.
        progress: show a progress bar.

    Returns:
        ``(log, metrics)``: the :class:`~nrftc.simulation.loop.SimulationLog` and the metrics dict of
        :func:`nrftc.output.metrics.compute_metrics`, plus ``wall_time`` [s].
    """
    log = exp.simulate(ctrl, progress=progress)
    mt = log_metrics(exp, log)
    mt["wall_time"] = log.wall_time
    return log, mt


def log_metrics(exp: Experiment, log: SimulationLog) -> dict:
    """The metrics of one controller's log with the experiment's output settings (``nrftc run``'s and ``nrftc hw
    run``'s): :func:`nrftc.output.metrics.compute_metrics` on the task axes, the transient, the robot's joint limits."""
    robot = exp.robot
    return compute_metrics(
        log,
        task_axes=robot.task.axes,
        transient=exp.output["transient"],
        settling_tol=exp.output["settling_tol"],
        chattering_cutoff=exp.output["chattering_cutoff"],
        q_lower=robot.q_lower,
        q_upper=robot.q_upper,
        joint_names=robot.joint_names,
    )


def run_experiment(
    config: str | os.PathLike | Mapping | Experiment,
    out_dir: str | os.PathLike | None = None,
    *,
    overrides: Sequence[str] = (),
    html: bool | None = None,
    figures: bool | None = None,
    force: bool = False,
    progress: bool | None = None,
    echo=None,
    label: str | None = None,
) -> ExperimentResult:
    """Run every controller of an experiment and write the results (see the module docstring).

    Args:
        config: a YAML path, a config dict, or a built :class:`~nrftc.experiment.config.Experiment`.
        out_dir: the run directory (default ``<output.dir>/<name>-<timestamp>``).
        overrides: ``key.path=value`` strings applied before validation.
        html: write ``playback.html`` (default: the config's ``output.html``).
        figures: write ``figures/`` (default: the config's ``output.figures``).
        force: reuse a non-empty run directory.
        progress: progress bars (default: when stderr is a terminal).
        echo: callable for one-line progress messages (default: none).
        label: a line that marks the run in ``run.json`` (key ``label``) and at the top of ``report.md``
            (``nrftc run --run-anyway``: why the chain cannot do the task).

    Returns:
        :class:`ExperimentResult`; ``result.ok`` is False if a run stopped early.

    Raises:
        ConfigError and other :class:`~nrftc.core.exceptions.NrftcError`: bad input, before any run.
    """
    if isinstance(config, Experiment):
        exp = config
    elif isinstance(config, Mapping):
        exp = build_experiment(apply_overrides(dict(config), overrides))
    else:
        exp = load_experiment(config, overrides)
    say = echo or (lambda msg: None)
    if progress is None:
        progress = sys.stderr.isatty()
    want_figures = bool(figures if figures is not None else exp.output["figures"])
    want_html = bool(html if html is not None else exp.output["html"])
    import yaml

    cfg_text = yaml.safe_dump(to_builtin(exp.resolved), sort_keys=False)
    cfg_text += units_comment(exp.controller_specs, exp.robot.task.m, exp.sim.control_dt)
    # before any simulation: the folder, its free space and a first write (the manifest) -> exit 2 on failure
    existed = out_dir is not None and path_exists(Path(out_dir))
    run_dir = make_run_dir(exp.name, out_dir, exp.output["dir"], force)
    try:
        check_output_space(run_dir, output_bytes(exp, want_html, want_figures))
        manifest = RunManifest.start(run_dir, exp.name, cfg_text)
        if label:
            manifest.data["label"] = label
            manifest.write(during_run=False)
    except OutputError:
        if not existed:
            with contextlib.suppress(OSError):
                run_dir.rmdir()  # only if empty: nothing of this run is left behind
        raise
    try:
        result = _run(exp, run_dir, manifest, cfg_text, want_figures, want_html, progress, say)
    except BaseException as err:
        status, why = stop_status(err)
        with contextlib.suppress(OSError):  # a full disk may refuse even this: the manifest then says running
            manifest.finish(status, why)
        raise
    manifest.finish(result.status, "; ".join(result.failures))
    result.files.append(manifest.path)
    return result


def _run(
    exp: Experiment,
    run_dir: Path,
    manifest: RunManifest,
    cfg_text: str,
    want_figures: bool,
    want_html: bool,
    progress: bool,
    say,
) -> ExperimentResult:
    """Simulate every controller and write the run's files, each recorded in the manifest first."""
    files: list[Path] = []
    cfg_path = run_dir / "config.yaml"
    files.append(write_text(cfg_path, cfg_text, manifest))
    logs: dict[str, SimulationLog] = {}
    metrics: dict[str, dict] = {}
    failures: list[str] = []
    robot = exp.robot
    for ctrl in exp.build_controllers():
        _stage(progress, f"simulating {ctrl.name} ({exp.sim.T:g} s)")
        log, mt = run_controller(exp, ctrl, progress=progress)
        logs[ctrl.name] = log
        files.append(save_log(log, run_dir, ctrl.name, manifest))
        metrics[ctrl.name] = mt
        if log.status != "ok":
            failures.append(log.message)
            say(f"{ctrl.name}: FAILED: {log.message}")
        else:
            say(summary_line(exp, ctrl.name, mt))
    drawable = {k: v for k, v in logs.items() if len(v.t) >= 2}
    figures = write_run_figures(exp, drawable, run_dir, manifest, progress) if want_figures else []
    files += figures
    rpath = run_dir / "report.md"
    links = [f.relative_to(run_dir) for f in figures]
    files.append(write_text(rpath, format_report(exp, metrics, failures, manifest.data.get("label"), figures=links),
                            manifest))  # fmt: skip
    if want_html and drawable:
        from ..playback import export_html

        hp = run_dir / "playback.html"
        tick = _stage(progress, "writing playback.html")
        with writing(hp, manifest):
            from ..simulation.engines.scene import scene_geoms

            scene = scene_geoms(exp.resolved.get("scene"))
            export_html(robot, drawable, hp, fps=exp.output["fps"], scene=scene)
        tick()
        files.append(hp)
    mpath = run_dir / "metrics.json"  # last but the manifest: a run with metrics.json wrote everything else
    files.append(write_text(mpath, json.dumps(to_builtin(metrics), indent=2) + "\n", manifest))
    return ExperimentResult(run_dir=run_dir, metrics=metrics, logs=logs, failures=failures, experiment=exp, files=files)


def write_run_figures(
    exp: Experiment, logs: Mapping[str, SimulationLog], run_dir: Path, manifest: RunManifest, progress: bool = False
) -> list[Path]:
    """Write a run's ``figures/`` from its logs (``nrftc run`` and ``nrftc hw run`` alike), each file recorded.

    Args:
        exp: the experiment (task axes, ``output.transient``, the human force's onset, ``output.paper_figures``).
        logs: controller name -> log with at least two samples (a stopped run is drawn up to its stop).
        run_dir: the run directory (the figures go to ``run_dir/figures``).
        manifest: the run's manifest.
        progress: print the stage on stderr.

    Returns:
        The written files (none if no log can be drawn).
    """
    drawable = {k: v for k, v in logs.items() if len(v.t) >= 2}
    if not drawable:
        return []
    from ..output.plots import write_figures

    t_on = next((t for key, _, t in configured_events(exp.resolved) if key == "human_force.t_on"), None)
    fig_dir = run_dir / "figures"
    tick = _stage(progress, "writing figures/")
    with writing(fig_dir, manifest, record=False):  # a folder: its files are recorded once written
        written = write_figures(
            drawable,
            exp.robot.task.axes,
            fig_dir,
            transient=exp.output["transient"],
            t_force_on=t_on,
            paper_figures=exp.output.get("paper_figures") or (),
        )
    tick()
    manifest.wrote(written)
    return written


def _axis_values(axes: Sequence[str], values: Sequence[float], fmt: str = ".3g") -> str:
    """``x=0.0122 m, y=0.00221 m``: one value per task axis with its unit."""
    return ", ".join(f"{a}={v:{fmt}} {'rad' if a.startswith('r') else 'm'}" for a, v in zip(axes, values))


def summary_line(exp: Experiment, name: str, mt: dict) -> str:
    """The one-line summary ``nrftc run`` prints for a controller that ran to the end.

    Its window is the one the metrics used (``after_from``, ``after_whole_run``;
    :func:`nrftc.output.metrics.after_window`),
    so a run shorter than the transient says "over the whole run", never a window that does not exist.
    """
    from ..output.metrics import after_label

    axes = exp.robot.task.axes
    window = after_label(float(mt["transient"]), bool(mt["after_whole_run"]), float(mt["duration"]))
    return (
        f"{name}: ok in {mt['wall_time']:.2f} s; RMS {_axis_values(axes, mt['rms'])}; max |e| {window}: "
        f"{_axis_values(axes, mt['max_abs_after'])}"
    )


def _stage(on: bool, what: str):
    """Print a stage line on stderr (when ``on``: a terminal, not --quiet); return a callable that prints its time."""
    import time

    if not on:
        return lambda: None
    print(f"nrftc: {what} ...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    return lambda: print(f"nrftc: {what}: done in {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)


__all__ = [
    "ExperimentResult",
    "RunDirExists",
    "format_report",
    "log_metrics",
    "run_controller",
    "run_experiment",
    "summary_line",
    "write_run_figures",
]

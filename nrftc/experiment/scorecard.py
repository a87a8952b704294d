"""A robustness scorecard for one config: every controller on the nominal plant and under a fixed set of
perturbations, each alone (``nrftc run CONFIG --scorecard``).

The perturbations are data (:func:`perturbations`: a list of named override sets, as ``--set`` would
apply them), so that a sweep can run the same definitions in parallel:

==============  =========================================================================================
name            overrides
==============  =========================================================================================
nominal         none
mass -20 %      ``robot.model_error.mass_scale: 0.8`` (the controller's model 20 % lighter than the plant)
mass +20 %      ``robot.model_error.mass_scale: 1.2`` (20 % heavier)
payload         ``plant.payload: {mass: 1.0}`` (1 kg unmodelled at the end effector)
noise           ``plant.sensing: {q_std: 1.0e-4, v_std: 5.0e-3}`` [rad, rad/s]
delay 1         ``plant.delay.sensing_delay: 1`` (one control period)
delay 3         ``plant.delay.sensing_delay: 3``
lag             ``plant.actuator: {time_constant: 0.005}`` [s]
friction        ``plant.friction: {viscous: 0.5, coulomb: 0.5}`` [N m s/rad, N m]
push            ``plant.push: {force: [20, 20, 0], t_on: 3.0, duration: 0.1}`` [N, s, s]
engine          ``plant.engine: mujoco`` (the same case on MuJoCo; only when the ``mujoco`` extra is installed)
==============  =========================================================================================

A case *succeeds* when the run finishes and the RMS of every task axis's true error after the
config's transient (``output.transient``) is within :data:`TOLERANCE` [m or rad]. The score of a
controller is its number of successes over the number of cases. The push acts at t = 3 s: in a
config shorter than that it does nothing (the table says so).
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..output.metrics import after_label, compute_metrics
from ..output.report import axes_unit, tv_unit
from ..output.rundir import write_text
from .config import apply_overrides, build_experiment, load_yaml

#: success tolerance on the RMS of each task axis's error after the transient [m or rad]
TOLERANCE = 1e-3


@dataclass(frozen=True)
class Perturbation:
    """One case of the scorecard.

    Attributes:
        name: a short label; description: what it does, in words;
        overrides: key path -> value (applied like ``--set key.path=value``).
    """

    name: str
    description: str
    overrides: Mapping[str, Any] = field(default_factory=dict)

    def override_strings(self) -> list[str]:
        """The overrides as ``key.path=value`` strings (values written as JSON, which YAML reads)."""
        return [f"{k}={json.dumps(v)}" for k, v in self.overrides.items()]


def perturbations() -> list[Perturbation]:
    """The fixed scorecard cases, nominal first (see the module docstring)."""
    return [
        Perturbation("nominal", "the config as given"),
        Perturbation("mass -20 %", "controller's masses 20 % low", {"robot.model_error.mass_scale": 0.8}),
        Perturbation("mass +20 %", "controller's masses 20 % high", {"robot.model_error.mass_scale": 1.2}),
        Perturbation("payload", "1 kg unmodelled at the end effector", {"plant.payload": {"mass": 1.0}}),
        Perturbation(
            "noise", "q noise 1e-4 rad, v noise 5e-3 rad/s", {"plant.sensing": {"q_std": 1.0e-4, "v_std": 5.0e-3}}
        ),
        Perturbation("delay 1", "sensing delay 1 control period", {"plant.delay.sensing_delay": 1}),
        Perturbation("delay 3", "sensing delay 3 control periods", {"plant.delay.sensing_delay": 3}),
        Perturbation("lag", "5 ms first-order torque lag", {"plant.actuator": {"time_constant": 0.005}}),
        Perturbation(
            "friction", "viscous 0.5 N m s/rad, Coulomb 0.5 N m", {"plant.friction": {"viscous": 0.5, "coulomb": 0.5}}
        ),
        Perturbation(
            "push",
            "20 N x + 20 N y on the end effector for 0.1 s at t = 3 s",
            {"plant.push": {"force": [20.0, 20.0, 0.0], "t_on": 3.0, "duration": 0.1}},
        ),
        *_engine_cases(),
    ]


def _engine_cases() -> list[Perturbation]:
    """The ``engine`` case (the plant on MuJoCo) when ``mujoco`` is installed, else none."""
    import importlib.util

    if importlib.util.find_spec("mujoco") is None:
        return []
    return [Perturbation("engine", "the same case on MuJoCo (plant.engine: mujoco)", {"plant.engine": "mujoco"})]


@dataclass
class Scorecard:
    """What :func:`run_scorecard` produced.

    Attributes:
        name: the config's name; tolerance: the success tolerance [m or rad]; transient: [s].
        cases: the perturbations run; controllers: the controller names, in config order.
        rows: one dict per (case, controller): ``case``, ``controller``, ``status``, ``success``,
            ``rms_after`` and ``max_abs_after`` (max over the task axes) [m or rad], ``chattering_tv``
            (mean over the axes) [N/s], ``chattering_ap`` (mean over the axes, of s), ``s_amplitude`` (max).
        score: controller -> successes / cases.
        files: the files written.
        unit: the unit of every task axis's error (``m`` or ``rad``), ``m or rad`` for a task mixing both.
        tv_unit: the unit of Fx's total variation per second (``N/s``, ``N m/s``, or both).
    """

    name: str
    tolerance: float
    transient: float
    cases: list[Perturbation]
    controllers: list[str]
    rows: list[dict[str, Any]]
    score: dict[str, float]
    files: list[Path] = field(default_factory=list)
    unit: str = "m or rad"
    tv_unit: str = "N/s or N m/s"

    def table(self) -> str:
        """The scorecard as Markdown: one row per case and controller, then the scores; every column with its unit."""
        u = self.unit
        lines = [
            f"Success: the run finishes and the RMS of every task axis's error for t >= {self.transient:g} s (over "
            f"the whole run when it ends before) is <= {self.tolerance:g} {u}.",
            "",
            f"| case | controller | success | RMS e after, worst axis [{u}] | max abs e after [{u}] | "
            f"TV(Fx) per s, mean over axes [{self.tv_unit}] | AP(s), mean over axes [(unit of s)^2/s^2] | "
            "s amplitude, max over axes [unit of s] |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in self.rows:
            if r["status"] != "ok" and "rms_after" not in r:
                lines.append(f"| {r['case']} | {r['controller']} | no ({r['status']}) | - | - | - | - | - |")
                continue
            ok = "yes" if r["success"] else ("no" if r["status"] == "ok" else f"no ({r['status']})")
            lines.append(
                f"| {r['case']} | {r['controller']} | {ok} | {r['rms_after']:.3g} | {r['max_abs_after']:.3g} | "
                f"{r['chattering_tv']:.4g} | {r['chattering_ap']:.3g} | {r['s_amplitude']:.3g} |"
            )
        lines += ["", "| controller | score (successes / cases) |", "|---|---|"]
        n = len(self.cases)
        for c in self.controllers:
            lines.append(f"| {c} | {round(self.score[c] * n)} / {n} |")
        lines += [
            "",
            "The unit of s is the surface's: m (rad on a rotational axis) for `nfts` and `nts` (NRFTC, NTSMC), m/s "
            "(rad/s) for `fts`, `linear`, LSMC (`s = edot + ...`) and OSC (no surface: its filtered error "
            "`edot + (Kd/2) e`); each surface's `S_UNIT`; AP is the mean square of ds/dt (`nrftc/output/metrics.py`).",
        ]
        return "\n".join(lines) + "\n"


def _row(case: str, controller: str, mt: dict[str, Any], tol: float) -> dict[str, Any]:
    row: dict[str, Any] = {"case": case, "controller": controller, "status": mt["status"]}
    if "rms_after" not in mt:
        row["success"] = False
        return row
    rms = float(max(mt["rms_after"]))
    row.update(
        success=bool(mt["status"] == "ok" and rms <= tol),
        rms_after=rms,
        max_abs_after=float(max(mt["max_abs_after"])),
        chattering_tv=float(np.mean(mt["chattering_tv"])),
        chattering_ap=float(np.mean(mt["chattering_ap"])),
        s_amplitude=float(max(mt["s_amplitude"])),
    )
    return row


def _verdict(row: dict[str, Any], mt: dict[str, Any], tol: float, unit: str) -> str:
    """One case's console verdict: success or failure, and why, in words and with units."""
    if mt["status"] != "ok":
        return f"fail: stopped early ({mt['status']}{': ' + mt['message'] if mt.get('message') else ''})"
    if "rms_after" not in row:
        return "fail: too few samples for the metrics"
    rms, window = row["rms_after"], after_label(float(mt["transient"]), bool(mt["after_whole_run"]))
    if row["success"]:
        return f"success (RMS e {window}, worst axis: {rms:.3g} {unit} <= {tol:g} {unit})"
    return f"fail (RMS e {window}, worst axis: {rms:.3g} {unit} > {tol:g} {unit})"


def _write_card(card: Scorecard, run: Path, manifest: Any, T: float) -> tuple[Path, Path]:
    """Write ``scorecard.md`` and ``scorecard.json`` into ``run`` (each announced to the manifest first).

    ``T``: the run's length [s] (a push starting at or after it is said to be nominal).
    """
    md, js = run / "scorecard.md", run / "scorecard.json"
    cases = card.cases
    late = [c.name for c in cases if "plant.push" in c.overrides and c.overrides["plant.push"]["t_on"] >= T]
    note = f"\nThe push starts after the run ends (T = {T:g} s): case 'push' is nominal here.\n" if late else ""
    write_text(md, f"# Scorecard: {card.name}\n\n" + card.table() + note, manifest)
    payload = {
        "name": card.name,
        "tolerance": card.tolerance,
        "transient": card.transient,
        "cases": [{"name": c.name, "description": c.description, "overrides": dict(c.overrides)} for c in cases],
        "rows": card.rows,
        "score": card.score,
    }
    write_text(js, json.dumps(payload, indent=2) + "\n", manifest)
    return md, js


def run_scorecard(
    config: str | os.PathLike | Mapping,
    out_dir: str | os.PathLike | None = None,
    *,
    overrides: Sequence[str] = (),
    cases: Sequence[Perturbation] | None = None,
    tolerance: float = TOLERANCE,
    force: bool = False,
    echo: Callable[[str], None] | None = None,
) -> Scorecard:
    """Run every controller of ``config`` under every case (sequentially) and write the table.

    Args:
        config: a YAML path or a config dict.
        out_dir: the folder for ``scorecard.md`` and ``scorecard.json`` (default
            ``<output.dir>/<name>-scorecard-<timestamp>``).
        overrides: ``key.path=value`` strings applied before each case's own.
        cases: the perturbations (default :func:`perturbations`).
        tolerance: the success tolerance [m or rad] > 0.
        force: reuse a non-empty ``out_dir``.
        echo: callable for one line per case (default: none).

    Raises:
        ConfigError and the other :class:`~nrftc.core.exceptions.NrftcError`: a bad config or case, before any run.
    """
    import yaml

    from ..output.manifest import RunManifest, stop_status
    from ..output.rundir import make_run_dir

    say = echo or (lambda msg: None)
    if isinstance(config, Mapping):
        raw, source, base = dict(config), "", Path.cwd()
    else:
        path = Path(config)
        raw, source, base = load_yaml(path), str(path), path.resolve().parent
        if not raw.get("name"):
            raw["name"] = path.stem
    raw = apply_overrides(raw, overrides)
    cases = list(perturbations() if cases is None else cases)
    exps = [(c, build_experiment(apply_overrides(raw, c.override_strings()), source, base)) for c in cases]
    first = exps[0][1]
    rows: list[dict[str, Any]] = []
    names = [n for n, _ in first.controller_specs]
    if out_dir is None:
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        out_dir = Path(first.output["dir"]) / f"{first.name}-scorecard-{stamp}"
    # the folder and its manifest before any run (exit 2 if unwritable), so that started/finished are true
    run = make_run_dir(first.name, out_dir, first.output["dir"], force)
    manifest = RunManifest.start(run, first.name, yaml.safe_dump(raw, sort_keys=False))  # so --force can replace it
    unit = axes_unit(first.robot.task.axes) or "m or rad"
    try:
        for case, exp in exps:
            out = exp.output
            for ctrl in exp.build_controllers():
                log = exp.simulate(ctrl)
                mt = compute_metrics(
                    log,
                    task_axes=exp.robot.task.axes,
                    transient=out["transient"],
                    settling_tol=out["settling_tol"],
                    chattering_cutoff=out["chattering_cutoff"],
                )
                row = _row(case.name, ctrl.name, mt, tolerance)
                rows.append(row)
                manifest.controller_done(f"{ctrl.name} [{case.name}]", str(mt["status"]))
                say(f"[{case.name}] {ctrl.name}: {_verdict(row, mt, tolerance, unit)}")
        score = {c: sum(r["success"] for r in rows if r["controller"] == c) / len(cases) for c in names}
        card = Scorecard(
            first.name, tolerance, first.output["transient"], cases, names, rows, score, unit=unit,
            tv_unit=tv_unit(first.robot.task.axes),
        )  # fmt: skip
        md, js = _write_card(card, run, manifest, first.sim.T)
    except BaseException as err:
        status, why = stop_status(err)
        with contextlib.suppress(OSError):
            manifest.finish(status, why)
        raise
    manifest.finish("complete")
    card.files = [md, js, manifest.path]
    return card


__all__ = ["TOLERANCE", "Perturbation", "Scorecard", "perturbations", "run_scorecard"]

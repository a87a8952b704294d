r"""``nrftc hw run``: an experiment's controllers on a robot through the real-time loop, into a run directory.

The run directory is the one ``nrftc run`` writes (its writers: :mod:`nrftc.experiment.run`,
:mod:`nrftc.output.manifest`,
:mod:`nrftc.output.report`, :mod:`nrftc.playback`): ``run.json``, ``config.yaml`` (``sim.T`` is the loop's
duration), one ``<controller>.npz`` per controller run (the :class:`~nrftc.simulation.log.SimulationLog` layout: ``q``,
``v`` as measured, ``tau`` the command written, ``tau_cmd`` the law's torque before the safety filter,
``tau_applied`` what the robot reports it applied), ``metrics.json`` (the tracking metrics plus a ``loop``
section per controller: :meth:`~nrftc.hw.timing.CycleStats.summary`), ``report.md`` (with a "Real-time loop"
table and a "Figures" section linking them), ``figures/`` (``nrftc run``'s, drawn from the loop's logs) and
``playback.html``.

The controllers run one after the other, each from the experiment's start (a hello resets the loopback plant);
``controller`` picks one. A loop that safe-stops ends the run: no later controller runs, ``run.json`` says
``failed`` with the reason (exit 1). SIGINT or SIGTERM safe-stop the loop, the files are written and
``run.json`` says ``interrupted`` (exit 130 or 143).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import select
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import ConfigError, Terminated
from ..core.io import md_text
from .loop import LoopResult, LoopRunner, LoopSettings
from .robots import RobotPlugin
from .safety import SafetyFilter, SafetyLimits
from .timing import realtime

Echo = Callable[[str], None]


@dataclasses.dataclass
class HwRunResult:
    """What :func:`hw_run` produced.

    Attributes:
        run_dir: the run directory; status: the manifest's final status; message: why (failed, interrupted).
        metrics: controller name -> metrics (with ``loop``); files: the files written.
    """

    run_dir: Path
    status: str
    message: str
    metrics: dict[str, dict]
    files: list[Path]


def start_plant(config: str, overrides: Sequence[str], plant_args: Sequence[str] = (), timeout: float = 60.0):
    """Start ``nrftc serve-plant CONFIG --port 0`` as a child process (its own session: a terminal's Ctrl-C
    reaches only the loop); return ``(process, (host, port))`` once it says where it listens.

    Raises:
        RuntimeError: the process ended or said nothing within ``timeout`` [s].
    """
    cmd = [sys.executable, "-m", "nrftc", "serve-plant", str(config), "--port", "0", *plant_args]
    for o in overrides:
        cmd += ["--set", o]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, start_new_session=True)
    end = time.monotonic() + timeout
    assert proc.stdout is not None
    while time.monotonic() < end:
        ready, _, _ = select.select([proc.stdout], [], [], 0.2)
        if ready:
            line = proc.stdout.readline()
            if "listening on" in line:
                host, _, port = line.strip().rpartition(" ")[2].rpartition(":")
                return proc, (host, int(port))
            if not line and proc.poll() is not None:
                break
        elif proc.poll() is not None:
            break
    stop_plant(proc)
    raise RuntimeError(f"the plant process (`{' '.join(cmd[2:])}`) did not start (exit code {proc.returncode})")


def stop_plant(proc: subprocess.Popen | None) -> None:
    """SIGTERM the plant process, then SIGKILL after 5 s; never raises."""
    if proc is None or proc.poll() is not None:
        return
    with contextlib.suppress(OSError):
        proc.terminate()
    try:
        proc.wait(5.0)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(OSError):
            proc.kill()
        proc.wait()
    if proc.stdout is not None:
        proc.stdout.close()


def run_one(exp: Any, ctrl: Any, address: tuple[str, int] | None, duration: float, limits: SafetyLimits,
            settings: LoopSettings, timeout: float = 0.01, rt: bool = False,
            say: Echo | None = None, robot: RobotPlugin | None = None,
            robot_ip: str | None = None) -> tuple[Any, LoopResult]:  # fmt: skip
    """One controller through the loop on a robot; return ``(SimulationLog, LoopResult)``.

    Args:
        exp: the experiment; ctrl: one of ``exp.build_controllers()``; duration: the run's length [s].
        address: the loopback plant's (host, port) (a robot plug-in that needs one), else None.
        limits, settings: the safety filter's and the loop's; timeout: the silence that stops the loop [s].
        rt: SCHED_FIFO during the loop (:func:`~nrftc.hw.timing.realtime`); say: a one-line message once connected.
        robot: the :class:`~nrftc.hw.robots.RobotPlugin` (None: the loopback plant); robot_ip: the arm's address for a
            robot on the network (``--robot-ip``), else None.
    """
    from .robots import LoopbackPlugin, RobotContext

    plugin = robot if robot is not None else LoopbackPlugin()
    rb, sim = exp.robot, exp.sim
    n = round(duration / sim.control_dt) + 1
    ts = np.arange(n) * sim.control_dt
    table = exp.reference_samples(ts)
    ctx = RobotContext(exp, n, ctrl.name, address, timeout, robot_ip)
    port = plugin.open(ctx)
    rec = plugin.recorder(ctx, port)
    effort = rb.effort_limit if sim.torque_limits is None else np.minimum(rb.effort_limit, sim.torque_limits)
    safety = SafetyFilter(effort, rb.q_lower, rb.q_upper, rb.velocity_limit, sim.control_dt, limits)
    _warm(exp, ctrl, table)
    runner = LoopRunner(port, ctrl, safety, table, rec, settings)
    wall0 = time.perf_counter()
    with realtime(rt) as what:
        if what and say is not None:
            say(f"{ctrl.name}: {what}")
        result = runner.run(None if say is None else lambda st: say(f"{ctrl.name}: connected, the loop is running"))
    wall = time.perf_counter() - wall0
    if what:
        result.extra["realtime"] = what
    status = "ok" if result.status == "ok" else "stopped"
    log = rec.finish(
        result.rows, table, exp.Kf, controller=ctrl.name, status=status, message=result.reason, wall=wall,
        **plugin.log_flags(port),
    )  # fmt: skip
    return log, result


def _warm(exp: Any, ctrl: Any, table: Any) -> None:
    """One compute before the loop (compiles or loads the kernels), then a reset: the loop's first cycle is hot."""
    import pinocchio as pin

    xd = table.xd[0] if table.R is None else pin.SE3(table.R[0], table.p[0])
    ctrl.compute(0.0, exp.q0, exp.v0, xd, table.xd_dot[0], table.xd_ddot[0], f_ext=np.zeros(exp.robot.task.m))
    ctrl.reset()


def loop_section(result: LoopResult, sim_metrics: dict | None, mt: dict) -> dict[str, Any]:
    """The ``loop`` section of a controller's metrics: the timing statistics, the stop, the simulated run's
    ``rms_after`` and the ratio (loop / simulated) per axis when the simulation ran."""
    out = dict(result.stats)
    out["status"], out["reason"] = result.status, result.reason
    out.update(result.extra)
    if sim_metrics is not None and "rms_after" in mt:
        out["sim_rms_after"] = list(sim_metrics["rms_after"])
        out["rms_after_ratio"] = [
            float(x / s) if s > 0 else None for x, s in zip(mt["rms_after"], sim_metrics["rms_after"])
        ]
    return out


def loop_report(metrics: dict[str, dict], load: str) -> str:
    """The report's "Real-time loop" section (markdown) from the ``loop`` sections of ``metrics``."""
    lines = [
        "",
        "## Real-time loop",
        "",
        f"Machine load at the start (`uptime`): {load}.",
        "",
        "| controller | status | cycles [-] | missed deadlines [-] | missed share [-] | longest miss run [-] | "
        "compute p50 / p99 / p99.9 / max [us] | period error p50 / p99 / p99.9 / max [us] | plant late / lost / "
        "dropped [-] | rejected by the plant / ignored by the loop [-] | RMS after / simulated [-] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, mt in metrics.items():
        lp = mt.get("loop")
        if not lp:
            continue

        def pct(d: dict) -> str:
            return " / ".join(f"{d[k]:.1f}" for k in ("p50", "p99", "p99.9", "max"))

        ratio = ", ".join("-" if r is None else f"{r:.3g}" for r in lp.get("rms_after_ratio", [])) or "-"
        plant = f"{lp.get('plant_late_commands', '-')} / {lp.get('plant_lost_commands', '-')} / " + str(
            lp.get("plant_dropped", "-")
        )
        rejected, ignored = wire_faults(lp)
        lines.append(
            f"| {md_text(name)} | {lp['status']} | {lp['cycles']} | {lp['missed_deadlines']} | "
            f"{lp['missed_fraction']:.4f} | {lp['longest_miss_run']} | {pct(lp['compute_us'])} | "
            f"{pct(lp['period_error_us'])} | {plant} | {rejected} / {ignored} | {ratio} |"
        )
    lines += [
        "",
        "Missed deadlines: cycles whose command was written more than a period after their state arrived, plus the "
        "plant's samples the loop never saw (missed share: over cycles + those). Period error: |interval between "
        "consecutive states - period|. Plant late / lost / dropped: commands after their tick, never received, dropped "
        "by the fault injector. Rejected by the plant: datagrams it refused (another sender, no session nonce, "
        "replayed, future, non-finite, malformed; `plant_rejected_*` in metrics.json); ignored by the loop: states "
        "of another size, header or session (`states_ignored_*`) and states whose seq repeated or went back "
        "(`seq_repeats`, `seq_restarts`). Torque-saturated steps (above) count the safety filter's clamp and rate "
        "limit (docs/hardware.md).",
    ]
    stops = [f"- {md_text(name)}: {md_text(mt['loop']['reason'])}" for name, mt in metrics.items()
             if mt.get("loop", {}).get("reason")]  # fmt: skip
    if stops:
        lines += ["", "Safe stops:", "", *stops]
    return "\n".join(lines) + "\n"


def wire_faults(loop: dict[str, Any]) -> tuple[str, str]:
    """The datagrams the plant rejected and the states the loop ignored or refused (repeats, restarts), from a
    ``loop`` section: two counts as text, ``-`` where the robot counts none (not a loopback plant)."""
    rejected = [v for k, v in loop.items() if k.startswith("plant_rejected_")]
    ignored = [v for k, v in loop.items() if k.startswith("states_ignored_")]
    seq = loop.get("seq_repeats", 0) + loop.get("seq_restarts", 0)
    return (str(sum(rejected)) if rejected else "-"), str(sum(ignored) + seq)


def machine_load() -> str:
    """The 1, 5, 15 min load averages and the core count, as one line."""
    try:
        one, five, fifteen = os.getloadavg()
    except OSError:
        return "unknown"
    return f"load average {one:.2f}, {five:.2f}, {fifteen:.2f} on {os.cpu_count()} cores"


def pick_controllers(exp: Any, name: str | None) -> list[Any]:
    """The controllers to run: every one in config order, or the one named ``name``.

    Raises:
        ConfigError: no controller of that name (the message lists the names).
    """
    ctrls = exp.build_controllers()
    if name is None:
        return ctrls
    chosen = [c for c in ctrls if c.name == name]
    if not chosen:
        raise ConfigError("--controller", name, f"one of the config's controllers {[c.name for c in ctrls]}")
    return chosen


def write_files(exp, run_dir, manifest, cfg_text, logs, metrics, failures, outputs, load) -> list[Path]:
    """The run's files after the loops, each recorded in the manifest first (``nrftc run``'s writers).

    ``outputs`` is ``(html, figures)``: each None for the config's ``output.html`` / ``output.figures``.
    """
    from ..experiment.run import write_run_figures
    from ..output.report import format_report
    from ..output.rundir import write_text, writing

    html, figures = outputs
    html = html is not False
    want_figures = bool(figures if figures is not None else exp.output["figures"])
    files: list[Path] = write_run_figures(exp, logs, run_dir, manifest) if want_figures else []
    links = [f.relative_to(run_dir) for f in files]
    rpath = run_dir / "report.md"
    files.append(write_text(rpath, format_report(exp, metrics, failures, figures=links) + loop_report(metrics, load),
                            manifest))  # fmt: skip
    drawable = {k: v for k, v in logs.items() if len(v.t) >= 2}
    if html and drawable:
        from ..playback import export_html

        hp = run_dir / "playback.html"
        with writing(hp, manifest):
            export_html(exp.robot, drawable, hp, fps=exp.output["fps"])
        files.append(hp)
    from ..core.io import to_builtin

    mpath = run_dir / "metrics.json"
    files.append(write_text(mpath, json.dumps(to_builtin(metrics), indent=2) + "\n", manifest))
    return files


def hw_run(
    config: str | os.PathLike,
    *,
    controller: str | None = None,
    duration: float | None = None,
    connect: tuple[str, int] | None = None,
    out_dir: str | os.PathLike | None = None,
    overrides: Sequence[str] = (),
    force: bool = False,
    html: bool | None = None,
    figures: bool | None = None,
    limits: SafetyLimits | None = None,
    settings: LoopSettings | None = None,
    plant_args: Sequence[str] = (),
    compare_sim: bool = True,
    timeout: float = 0.01,
    realtime: bool = False,
    echo: Echo | None = None,
    backend: str = "loopback",
    robot_ip: str | None = None,
) -> HwRunResult:
    """Run an experiment's controllers through the real-time loop on a robot; write the run directory.

    Args:
        config: the experiment YAML; controller: the one to run (None: every one, in order).
        duration: the loop's length per controller [s] (None: the config's ``sim.T``).
        connect: a running ``serve-plant``'s (host, port) (None: start one with ``plant_args``).
        out_dir, overrides, force, html, figures: as :func:`nrftc.run_experiment`'s (the figures are ``nrftc run``'s,
            drawn from the loop's logs, and linked in ``report.md``).
        limits, settings: the safety filter's and the loop's; timeout: the silence that safe-stops [s].
        realtime: SCHED_FIFO for the loop (only while it runs) and the plant process started (``--realtime``).
        compare_sim: also simulate each controller for the same duration and put its ``rms_after`` (and the ratio)
            in the ``loop`` section.
        echo: one-line progress messages (default: none).
        backend: the robot, a name of :data:`~nrftc.hw.robots.ROBOTS` (``loopback``, ``sim``, ``ur``, ``franka``, or
            one a plug-in file registered).
        robot_ip: the arm controller's address (an IPv4/IPv6 literal or a host name), for a robot on the network
            (:attr:`~nrftc.hw.robots.RobotPlugin.needs_address`: required there, refused elsewhere).

    Returns:
        :class:`HwRunResult`. A signal (SIGINT, SIGTERM) is raised again after the files are written.

    Raises:
        ConfigError: ``backend`` names no robot (the message lists them), a controller name that is not there, a
            missing, refused or malformed ``robot_ip``, or the robot's own refusal
            (:meth:`~nrftc.hw.robots.RobotPlugin.preflight`: its vendor package missing, a model that is not that
            arm): all before any file is written.
    """
    from ..core.io import to_builtin
    from ..experiment.config import load_experiment
    from ..output.manifest import RunManifest, stop_status
    from ..output.rundir import make_run_dir
    from .robots import ROBOTS, parse_robot_ip

    if backend not in ROBOTS:
        raise ConfigError("--backend", backend, f"one of the robots {sorted(ROBOTS)}")
    robot = ROBOTS[backend]()
    if robot.needs_address and robot_ip is None:
        raise ConfigError("--backend", backend, "needs --robot-ip ADDR, the arm controller's address")
    if robot_ip is not None and not robot.needs_address:
        raise ConfigError("--robot-ip", robot_ip, f"--backend {backend} takes no address (only a robot on the "
                          f"network does: {sorted(k for k in ROBOTS if ROBOTS[k].needs_address)})")  # fmt: skip
    robot_ip = None if robot_ip is None else parse_robot_ip(robot_ip)
    if connect is not None and not robot.needs_plant:
        raise ConfigError("--connect", f"{connect[0]}:{connect[1]}", f"a robot that is a serve-plant process "
                          f"(--backend loopback), not --backend {backend}")  # fmt: skip
    say = echo or (lambda msg: None)
    ov = list(overrides) + ([] if duration is None else [f"sim.T={duration!r}"])
    exp = load_experiment(config, ov)
    duration = float(exp.sim.T)
    ctrls = pick_controllers(exp, controller)
    robot.preflight(exp, robot_ip)
    limits, settings = limits or SafetyLimits(), settings or LoopSettings()
    import yaml

    cfg_text = yaml.safe_dump(to_builtin(exp.resolved), sort_keys=False)
    run_dir = make_run_dir(exp.name, out_dir, exp.output["dir"], force)
    manifest = RunManifest.start(run_dir, exp.name, cfg_text)
    load = machine_load()
    proc = None
    try:
        if connect is None and robot.needs_plant:
            proc, connect = start_plant(str(config), ov, [*plant_args, *(["--realtime"] if realtime else [])])
            say(f"plant process {proc.pid} on {connect[0]}:{connect[1]}")
        status, why, metrics, files, interrupt = _loops(
            exp, ctrls, connect, duration, limits, settings, timeout, realtime, compare_sim, run_dir, manifest,
            cfg_text, (html, figures), load, say, robot, robot_ip,
        )  # fmt: skip
    except BaseException as err:
        status, why = stop_status(err)
        with contextlib.suppress(OSError):
            manifest.finish(status, why)
        raise
    finally:
        stop_plant(proc)
    manifest.finish(status, why)
    files.append(manifest.path)
    if interrupt is not None:
        raise interrupt
    return HwRunResult(run_dir, status, why, metrics, files)


def _loops(exp, ctrls, address, duration, limits, settings, timeout, rt, compare_sim, run_dir, manifest, cfg_text,
           outputs, load, say, robot,
           robot_ip=None) -> tuple[str, str, dict, list[Path], BaseException | None]:  # fmt: skip
    """Every controller's loop (each log written as it ends), then the other files; the final status and why."""
    from ..experiment.run import log_metrics
    from ..output.manifest import stop_status
    from ..output.rundir import save_log, write_text

    files: list[Path] = [write_text(run_dir / "config.yaml", cfg_text, manifest)]
    logs, metrics, failures = {}, {}, []
    status, why = "complete", ""
    interrupt: BaseException | None = None
    sims = {c.name: c for c in exp.build_controllers()} if compare_sim else {}
    for ctrl in ctrls:
        say(f"{ctrl.name}: running the loop for {duration:g} s")
        try:
            log, res = run_one(exp, ctrl, address, duration, limits, settings, timeout, rt, say, robot, robot_ip)
        except (KeyboardInterrupt, Terminated) as err:  # before the loop started: nothing commanded, no log
            (status, why), interrupt = stop_status(err), err
            break
        logs[ctrl.name] = log
        files.append(save_log(log, run_dir, ctrl.name, manifest))
        mt = log_metrics(exp, log) if len(log.t) else {"status": log.status}
        mt["wall_time"] = log.wall_time
        sim_mt = log_metrics(exp, exp.simulate(sims[ctrl.name])) if ctrl.name in sims and len(log.t) else None
        mt["loop"] = loop_section(res, sim_mt, mt)
        metrics[ctrl.name] = mt
        say(_summary(ctrl.name, mt, list(exp.robot.task.axes)))
        if res.interrupt is not None:
            status, why, interrupt = "interrupted", res.reason, res.interrupt
            break
        if res.status != "ok":
            status, why = "failed", f"{ctrl.name}: safe stop: {res.reason}"
            failures.append(why)
            break
    files += write_files(exp, run_dir, manifest, cfg_text, logs, metrics, failures, outputs, load)
    return status, why, metrics, files, interrupt


def _summary(name: str, mt: dict, axes: Sequence[str]) -> str:
    """One line per controller: the stop or the tracking per task axis (with units, and loop / simulated), the
    missed deadlines, the p99 period error and compute time."""
    from ..output.report import axis_unit

    lp = mt["loop"]
    head = f"{name}: {lp['status']}" + (f" ({lp['reason']})" if lp["reason"] else "")
    track = ""
    if "rms_after" in mt:
        track = "; RMS after the transient " + ", ".join(
            f"{a}={v:.3g} {axis_unit(a)}" for a, v in zip(axes, mt["rms_after"], strict=True)
        )
        if "rms_after_ratio" in lp:
            ratios = ", ".join(
                f"{a}=" + ("-" if r is None else f"{r:.3g}") for a, r in zip(axes, lp["rms_after_ratio"], strict=True)
            )
            track += f" (loop / simulated: {ratios})"
    rejected, ignored = wire_faults(lp)
    wire = "" if rejected in ("-", "0") else f"; {rejected} datagrams rejected by the plant"
    wire += "" if ignored == "0" else f"; {ignored} states ignored by the loop"
    return (
        f"{head}{track}; {lp['missed_deadlines']} of {lp['ticks']} deadlines missed; period error p99 "
        f"{lp['period_error_us']['p99']:.1f} us; compute p99 {lp['compute_us']['p99']:.1f} us{wire}"
    )


__all__ = ["HwRunResult", "hw_run", "loop_report", "loop_section", "run_one", "start_plant", "stop_plant"]

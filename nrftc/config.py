"""YAML experiment schema: load (safe loader), override, validate everything before any run.

A config has these sections (all key names as in the paper and the docs)::

    name: paper_table2                  # optional (default: the file name)
    seed: 0                             # seeds every random model
    robot:     {urdf, ee_frame, task, gravity, locked_joints, package_dirs,
                sigma_threshold, damping, model_error: {mass_scale, payload_mass, payload_com}}
    trajectory: {type: circle, ...params, orientation: {...}}   # orientation: rotational tasks
    start:     {q0 | x0, v0, q_seed, elbow, elbow_joint}
    human_force: {type: sinusoid, Kf, ...params}
    disturbance: {type: paper, ...params}
    sim:       {T, dt, control_dt, integrator, torque_limits, v_max}
    controllers: [{name, law, surface, robust, force_compensation, params: {...}, null_space}]
    output:    {dir, figures, html, transient, settling_tol, chattering_cutoff, fps}

Every error names the key path (``controllers[1].params.gamma``), the bad value
and what is valid; unknown keys are refused with the closest valid one, so a
misspelled key never falls back to a default silently.
"""

from __future__ import annotations

import copy
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import ConfigError, ConfigFileError, check_keys
from .params import as_choice, as_float, as_int, as_vector

TOP_KEYS = (
    "name",
    "description",
    "seed",
    "robot",
    "trajectory",
    "start",
    "human_force",
    "disturbance",
    "sim",
    "controllers",
    "output",
)
ROBOT_KEYS = (
    "urdf",
    "ee_frame",
    "task",
    "gravity",
    "locked_joints",
    "package_dirs",
    "sigma_threshold",
    "damping",
    "model_error",
)
MODEL_ERROR_KEYS = ("mass_scale", "payload_mass", "payload_com")
START_KEYS = ("q0", "x0", "v0", "q_seed", "elbow", "elbow_joint")
SIM_KEYS = ("T", "dt", "control_dt", "integrator", "torque_limits", "v_max")
OUTPUT_KEYS = ("dir", "figures", "html", "transient", "settling_tol", "chattering_cutoff", "fps")
OUTPUT_DEFAULTS: dict[str, Any] = {
    "dir": "runs",
    "figures": True,
    "html": True,
    "transient": 2.0,
    "settling_tol": 1e-3,
    "chattering_cutoff": 50.0,
    "fps": 30,
}


def _safe_loader():
    """PyYAML's SafeLoader, also reading YAML 1.2 floats such as ``1e-3`` (YAML 1.1 needs ``1.0e-3``)."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
        list("-+0123456789"),
    )
    return Loader


def safe_load(text: str):
    """Parse YAML text with the safe loader of :func:`_safe_loader`."""
    import yaml

    return yaml.load(text, Loader=_safe_loader())


def load_yaml(path: str | os.PathLike) -> dict:
    """Read a YAML file with the safe loader.

    Raises:
        ConfigError: missing file, YAML syntax error (with line and column), or not a mapping.
    """
    import yaml

    p = Path(path)
    if not p.is_file():
        raise ConfigFileError(str(p), "no such config file")
    try:
        with p.open("r", encoding="utf-8") as fh:
            data = yaml.load(fh, Loader=_safe_loader())
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigFileError(str(p), f"YAML syntax error{where}: {problem}") from err
    except UnicodeDecodeError as err:
        raise ConfigFileError(str(p), "not a UTF-8 text file") from err
    if not isinstance(data, dict):
        raise ConfigFileError(str(p), "a config must be a mapping of sections (robot, trajectory, controllers, ...)")
    return data


_SEG = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _split_path(key: str) -> list[str | int]:
    parts: list[str | int] = []
    pos = 0
    key = key.strip()
    while pos < len(key):
        if key[pos] == ".":
            pos += 1
            continue
        m = _SEG.match(key, pos)
        if not m:
            raise ConfigError("--set", key, "expected key.path=value, e.g. sim.T=2 or controllers[0].params.k1=5")
        parts.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    if not parts:
        raise ConfigError("--set", key, "empty key path")
    return parts


def apply_overrides(config: dict, overrides: Sequence[str]) -> dict:
    """Apply ``key.path=value`` overrides (value parsed as YAML) to a copy of ``config``.

    ``controllers[1].params.gamma=9`` and ``sim.T=2`` are valid; intermediate mappings
    are created, list indices must exist.

    Raises:
        ConfigError: a malformed override or a bad index.
    """
    import yaml

    out = copy.deepcopy(config)
    for item in overrides:
        if "=" not in item:
            raise ConfigError("--set", item, "expected key.path=value")
        key, raw = item.split("=", 1)
        parts = _split_path(key)
        try:
            value = safe_load(raw) if raw.strip() else None
        except yaml.YAMLError:
            value = raw
        node: Any = out
        for i, part in enumerate(parts[:-1]):
            nxt = parts[i + 1]
            if isinstance(part, int):
                if not isinstance(node, list) or part >= len(node):
                    raise ConfigError(key, raw, f"index [{part}] does not exist")
                node = node[part]
            else:
                if not isinstance(node, dict):
                    raise ConfigError(key, raw, f"{part!r} is not inside a mapping")
                if part not in node or node[part] is None:
                    node[part] = [] if isinstance(nxt, int) else {}
                node = node[part]
        last = parts[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise ConfigError(key, raw, f"index [{last}] does not exist")
            node[last] = value
        else:
            if not isinstance(node, dict):
                raise ConfigError(key, raw, f"{last!r} is not inside a mapping")
            node[last] = value
    return out


@dataclass
class Experiment:
    """A validated experiment: every object built, ready to run.

    Attributes:
        name: experiment name.
        raw: the config as given (after overrides).
        resolved: the config with defaults filled in (written as ``config.yaml``).
        source: the config file ("" for a dict).
        robot: the controller's :class:`~nrftc.robot.Robot`.
        plant_model: the plant's ``pin.Model`` (differs from ``robot.model`` under model error).
        trajectory: position trajectory (3-D world); orientation: orientation profile or None.
        human_force, disturbance: scenario models (None for ``none``); Kf: plant force gain.
        q0, v0: start state.
        sim: :class:`~nrftc.simulation.SimSettings`.
        controller_specs: list of (name, spec) pairs, validated.
        output: output settings (see OUTPUT_DEFAULTS).
        seed: the experiment seed.
    """

    name: str
    raw: dict
    resolved: dict
    source: str
    robot: Any
    plant_model: pin.Model
    trajectory: Any
    orientation: Any
    human_force: Any
    disturbance: Any
    Kf: float
    q0: np.ndarray
    v0: np.ndarray
    sim: Any
    controller_specs: list[tuple[str, dict]]
    output: dict
    seed: int

    def build_controllers(self) -> list:
        """Fresh controllers (new state), in config order."""
        from .controller import build_controller

        return [
            build_controller(self.robot, spec, self.sim.control_dt, path=f"controllers[{i}]", q_start=self.q0)
            for i, (_, spec) in enumerate(self.controller_specs)
        ]

    def reference(self, t: float):
        """Desired ``(xd, xd_dot, xd_ddot)`` in task coordinates at t [s]."""
        task = self.robot.task
        p, pd, pdd = self.trajectory.sample(t)
        self._last = (t, p)
        if not task.rotational:
            rows = task.index
            return p[rows], pd[rows], pdd[rows]
        R, w, wd = self.orientation.sample(t)
        vel = np.concatenate([pd, w])[task.rows]
        acc = np.concatenate([pdd, wd])[task.rows]
        return pin.SE3(R, p), vel, acc

    def desired_position(self, t: float) -> np.ndarray:
        """Desired end-effector world position (3,) [m] at t (reuses the last :meth:`reference` sample)."""
        last = getattr(self, "_last", None)
        if last is not None and last[0] == t:
            return last[1]
        return self.trajectory.sample(t)[0]

    def simulate(self, controller, *, progress: bool = False):
        """Run one controller (from :meth:`build_controllers`) on a fresh plant; return its SimulationLog."""
        from .simulation import simulate

        return simulate(
            controller,
            self.make_plant(),
            self.reference,
            self.q0,
            self.v0,
            self.sim,
            progress=progress,
            desired_position=None if self.robot.task.rotational else self.desired_position,
        )

    def make_plant(self):
        """A fresh :class:`~nrftc.simulation.Plant` with the scenario models."""
        from .robot import frame_id
        from .simulation import Plant

        fid = frame_id(self.plant_model, self.robot.ee_frame)
        return Plant(self.plant_model, fid, self.robot.task.index, self.human_force, self.disturbance, self.Kf)


def _resolve_urdf(value: Any, base_dir: Path, path: str) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(path, value, "expected a URDF file path or a shipped robot name (see `nrftc list`)")
    cand = (base_dir / value).expanduser()
    if cand.is_file():
        return str(cand.resolve())
    if Path(value).expanduser().is_file():
        return str(Path(value).expanduser().resolve())
    return value


def _apply_model_error(robot, spec: Mapping | None, path: str) -> tuple[pin.Model, dict]:
    """Return the plant model; the controller's robot model is perturbed in place.

    ``mass_scale`` (a number, or link name -> number) scales the *controller's* link
    masses and inertias relative to the plant (the URDF); ``payload_mass`` [kg] at
    ``payload_com`` (3,) [m, in the end-effector frame] is carried by the *plant* and
    unknown to the controller.
    """
    plant = robot.model.copy()
    spec = check_keys(spec or {}, MODEL_ERROR_KEYS, path)
    resolved: dict[str, Any] = {}
    scale = spec.get("mass_scale", 1.0)
    model = robot.model
    if isinstance(scale, Mapping):
        names = [model.frames[i].name for i in range(len(model.frames)) if model.frames[i].type == pin.FrameType.BODY]
        scales = {}
        for link, val in scale.items():
            if link not in names:
                from .exceptions import _suggest

                raise ConfigError(
                    f"{path}.mass_scale.{link}",
                    val,
                    f"not a link of the model{_suggest(str(link), names)}; links: {', '.join(names)}",
                )
            scales[link] = as_float(val, f"{path}.mass_scale.{link}", gt=0)
        from .urdf_loader import link_inertias

        own = link_inertias(robot._loaded.xml)
        for link, s in scales.items():
            fr = model.frames[model.getFrameId(link, pin.FrameType.BODY)]
            inert = own.get(link)
            if inert is None or inert.mass == 0.0:
                raise ConfigError(f"{path}.mass_scale.{link}", s, "this link has no mass to scale")
            # add (s - 1) x the link's own inertia, expressed in its joint's frame; the dynamic
            # parameters (m, m c, I) are linear in the inertia, so this may subtract (s < 1)
            j = fr.parentJoint
            params = model.inertias[j].toDynamicParameters() + (s - 1.0) * fr.placement.act(inert).toDynamicParameters()
            model.inertias[j] = pin.Inertia.FromDynamicParameters(params)
        resolved["mass_scale"] = scales
    else:
        s = as_float(scale, f"{path}.mass_scale", gt=0)
        if s != 1.0:
            for i in range(1, model.njoints):
                I = model.inertias[i]
                model.inertias[i] = pin.Inertia(I.mass * s, I.lever, I.inertia * s)
        resolved["mass_scale"] = s
    pm = as_float(spec.get("payload_mass", 0.0), f"{path}.payload_mass", ge=0)
    pc = as_vector(spec.get("payload_com", [0.0, 0.0, 0.0]), 3, f"{path}.payload_com", broadcast=False)
    if pm > 0:
        from .robot import frame_id

        fid = frame_id(plant, robot.ee_frame)
        fr = plant.frames[fid]
        plant.inertias[fr.parentJoint] = plant.inertias[fr.parentJoint] + fr.placement.act(
            pin.Inertia(pm, pc, np.eye(3) * 1e-6 * max(pm, 1e-9))
        )
    resolved["payload_mass"] = pm
    resolved["payload_com"] = pc.tolist()
    return plant, resolved


def _torque_limits(value: Any, robot, path: str) -> np.ndarray | None:
    if value is None or value is False:
        return None
    if value == "urdf":
        lim = robot.effort_limit
        if not np.all(np.isfinite(lim)):
            missing = [n for n, e in zip(robot.joint_names, lim) if not np.isfinite(e)]
            raise ConfigError(path, value, f"the URDF gives no effort limit for: {', '.join(missing)}")
        return lim.copy()
    return as_vector(value, robot.nv, path, gt=0)


def _start_state(spec: Mapping, robot, path: str) -> tuple[np.ndarray, np.ndarray, dict]:
    from .robot import IKError

    spec = check_keys(spec or {}, START_KEYS, path)
    resolved: dict[str, Any] = {}
    if "q0" in spec and "x0" in spec:
        raise ConfigError(f"{path}.x0", spec["x0"], "give either q0 or x0, not both")
    elbow = spec.get("elbow")
    if elbow is not None:
        if elbow in ("positive", "+", 1, "up"):
            elbow_sign = 1
        elif elbow in ("negative", "-", -1, "down"):
            elbow_sign = -1
        else:
            raise ConfigError(f"{path}.elbow", elbow, "must be positive or negative (the sign of elbow_joint)")
        resolved["elbow"] = "positive" if elbow_sign > 0 else "negative"
    else:
        elbow_sign = None
    if "x0" in spec:
        x0 = spec["x0"]
        if robot.task.rotational:
            check_keys(x0, ("position", "rpy"), f"{path}.x0", required=("position", "rpy"))
            pos = as_vector(x0["position"], 3, f"{path}.x0.position", broadcast=False)
            rpy = as_vector(x0["rpy"], 3, f"{path}.x0.rpy", broadcast=False)
            target = pin.SE3(pin.rpy.rpyToMatrix(*rpy), pos)
        else:
            target = as_vector(x0, robot.task.m, f"{path}.x0", broadcast=False)
        seed = spec.get("q_seed")
        if seed is not None:
            seed = as_vector(seed, robot.nq, f"{path}.q_seed", broadcast=False)
        ej = spec.get("elbow_joint")
        try:
            q0 = robot.ik(target, seed, elbow=elbow_sign, elbow_joint=ej)
        except IKError as err:
            raise ConfigError(f"{path}.x0", x0, str(err)) from None
        resolved["q0"] = q0.tolist()  # the IK solution for x0, so that the resolved config reruns exactly
    else:
        q0 = spec.get("q0")
        q0 = robot.neutral() if q0 is None else as_vector(q0, robot.nq, f"{path}.q0", broadcast=False)
        resolved["q0"] = q0.tolist()
    v0 = as_vector(spec.get("v0", 0.0), robot.nv, f"{path}.v0")
    resolved["v0"] = v0.tolist()
    return q0, v0, resolved


def _spec_or_none(value: Any) -> Any:
    return {"type": "none"} if value is None else value


def build_experiment(config: Mapping, source: str = "", base_dir: str | os.PathLike | None = None) -> Experiment:
    """Validate a config dict and build every object it names (nothing is simulated).

    Args:
        config: the parsed config.
        source: the file it came from (named in errors).
        base_dir: folder that relative paths are resolved against (the config's folder).

    Raises:
        ConfigError (and the other :class:`~nrftc.exceptions.NrftcError` types): the first fault,
        with its key path and ``source``.
    """
    try:
        return _build(config, source, Path(base_dir) if base_dir else Path.cwd())
    except ConfigError as err:
        if err.source or not source:
            raise
        raise err.with_source(source) from None


def _build(config: Mapping, source: str, base_dir: Path) -> Experiment:
    from .controller import build_controller
    from .disturbances import make_disturbance
    from .human_forces import make_human_force
    from .robot import load_robot
    from .simulation import INTEGRATORS, SimSettings
    from .trajectories import make_orientation, make_trajectory

    check_keys(config, TOP_KEYS, "", required=("robot", "trajectory", "controllers"))
    name = config.get("name") or (Path(source).stem if source else "experiment")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise ConfigError("name", name, "letters, digits, '_', '.', '-' only (it names the run folder)")
    seed = as_int(config.get("seed", 0), "seed", ge=0)
    resolved: dict[str, Any] = {"name": name, "seed": seed}
    if config.get("description") is not None:
        resolved["description"] = str(config["description"])

    # robot
    rspec = check_keys(config["robot"], ROBOT_KEYS, "robot", required=("urdf",))
    urdf = _resolve_urdf(rspec["urdf"], base_dir, "robot.urdf")
    gravity = rspec.get("gravity")
    if gravity is not None:
        gravity = as_vector(gravity, 3, "robot.gravity", broadcast=False)
    locked = rspec.get("locked_joints")
    if locked is not None and not isinstance(locked, (list, dict)):
        raise ConfigError("robot.locked_joints", locked, "expected a list of joint names or a mapping name: value")
    pkg = rspec.get("package_dirs")
    if pkg is not None:
        if not isinstance(pkg, list) or not all(isinstance(d, str) for d in pkg):
            raise ConfigError("robot.package_dirs", pkg, "expected a list of folder paths")
        pkg = [str((base_dir / d).resolve()) for d in pkg]
    task = rspec.get("task", "position")
    from .exceptions import TaskError

    try:
        from .task_dynamics import parse_task

        parse_task(task)
    except TaskError as err:
        raise ConfigError("robot.task", task, str(err)) from None
    thr = as_float(rspec.get("sigma_threshold", 1e-2), "robot.sigma_threshold", ge=0)
    damp = as_float(rspec.get("damping", 0.1), "robot.damping", gt=0)
    ee = rspec.get("ee_frame")
    if ee is not None and not isinstance(ee, str):
        raise ConfigError("robot.ee_frame", ee, "expected a frame name")
    from .exceptions import FrameNotFound, JointNotFound, RobotNotFound, URDFError

    try:
        robot = load_robot(
            urdf,
            ee_frame=ee,
            task=task,
            gravity=gravity,
            locked_joints=locked,
            package_dirs=pkg,
            sigma_threshold=thr,
            damping=damp,
        )
    except FrameNotFound as err:
        raise ConfigError("robot.ee_frame", ee, err.message) from None
    except JointNotFound as err:
        raise ConfigError("robot.locked_joints", locked, err.message) from None
    except (RobotNotFound, URDFError) as err:
        raise ConfigError("robot.urdf", rspec["urdf"], str(err)) from None
    except TaskError as err:
        raise ConfigError("robot.task", task, str(err)) from None
    plant_model, me = _apply_model_error(robot, rspec.get("model_error"), "robot.model_error")
    resolved["robot"] = {
        "urdf": urdf,
        "ee_frame": robot.ee_frame,
        "task": list(robot.task.axes) if robot.task.name == "custom" else robot.task.name,
        "gravity": robot.gravity.tolist(),
        "locked_joints": robot.locked,
        "sigma_threshold": thr,
        "damping": damp,
        "model_error": me,
    }
    if pkg:
        resolved["robot"]["package_dirs"] = rspec["package_dirs"]

    # sim
    sspec = check_keys(config.get("sim") or {}, SIM_KEYS, "sim")
    T = as_float(sspec.get("T", 10.0), "sim.T", gt=0)
    dt = as_float(sspec.get("dt", 1e-3), "sim.dt", gt=0)
    cdt = as_float(sspec.get("control_dt", dt), "sim.control_dt", gt=0)
    ratio = cdt / dt
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ConfigError("sim.control_dt", sspec.get("control_dt"), f"must be an integer multiple of sim.dt = {dt:g}")
    if T / cdt > 5e7:
        raise ConfigError("sim.T", T, "more than 5e7 control steps: shorten T or raise control_dt")
    integ = as_choice(sspec.get("integrator", "rk4"), "sim.integrator", list(INTEGRATORS))
    limits = _torque_limits(sspec.get("torque_limits"), robot, "sim.torque_limits")
    vmax = as_float(sspec.get("v_max", 1e3), "sim.v_max", gt=0)
    sim = SimSettings(T=T, dt=dt, control_dt=cdt, integrator=integ, torque_limits=limits, v_max=vmax)
    resolved["sim"] = {
        "T": T,
        "dt": dt,
        "control_dt": cdt,
        "integrator": integ,
        "torque_limits": None if limits is None else limits.tolist(),
        "v_max": vmax,
    }

    # start
    q0, v0, rstart = _start_state(config.get("start") or {}, robot, "start")
    resolved["start"] = rstart

    # trajectory
    tspec = config["trajectory"]
    if isinstance(tspec, Mapping) and "orientation" in tspec and not robot.task.rotational:
        raise ConfigError(
            "trajectory.orientation",
            tspec["orientation"],
            f"task {list(robot.task.axes)} has no rotational axis: remove the orientation",
        )
    trajectory = make_trajectory(tspec, "trajectory", base_dir=str(base_dir))
    orientation = None
    if robot.task.rotational:
        ospec = tspec.get("orientation", "constant") if isinstance(tspec, Mapping) else "constant"
        orientation = make_orientation(ospec, "trajectory.orientation", start_rotation=robot.placement(q0).rotation)
    resolved["trajectory"] = copy.deepcopy(dict(tspec)) if isinstance(tspec, Mapping) else tspec

    # human force and disturbance
    hspec = _spec_or_none(config.get("human_force"))
    Kf = 1.0
    if isinstance(hspec, Mapping) and "Kf" in hspec:
        hspec = dict(hspec)
        Kf = as_float(hspec.pop("Kf"), "human_force.Kf", ge=0)
    human = make_human_force(hspec, list(robot.task.axes), "human_force")
    if type(human).__name__ == "NoForce":
        human = None
    dspec = _spec_or_none(config.get("disturbance"))
    dist = make_disturbance(dspec, robot.nv, "disturbance", seed=seed)
    if type(dist).__name__ == "NoDisturbance":
        dist = None
    resolved["human_force"] = {**(dict(hspec) if isinstance(hspec, Mapping) else {"type": hspec}), "Kf": Kf}
    resolved["disturbance"] = dict(dspec) if isinstance(dspec, Mapping) else {"type": dspec}

    # controllers
    cspecs = config["controllers"]
    if not isinstance(cspecs, list) or not cspecs:
        raise ConfigError("controllers", cspecs, "expected a non-empty list of controller specs")
    names: list[str] = []
    out_specs: list[tuple[str, dict]] = []
    resolved_ctrls = []
    for i, cs in enumerate(cspecs):
        p = f"controllers[{i}]"
        if not isinstance(cs, Mapping):
            raise ConfigError(p, cs, "expected a mapping with at least 'law'")
        ctrl = build_controller(robot, cs, cdt, path=p, q_start=q0)
        if not re.fullmatch(r"[A-Za-z0-9_.+-]+", ctrl.name):
            raise ConfigError(f"{p}.name", ctrl.name, "letters, digits, '_', '.', '+', '-' only (it names files)")
        if ctrl.name in names:
            raise ConfigError(f"{p}.name", ctrl.name, f"controller names must be unique; taken: {', '.join(names)}")
        names.append(ctrl.name)
        out_specs.append((ctrl.name, dict(cs)))
        resolved_ctrls.append(ctrl.spec)
    resolved["controllers"] = resolved_ctrls

    # output
    ospec = check_keys(config.get("output") or {}, OUTPUT_KEYS, "output")
    out = dict(OUTPUT_DEFAULTS)
    out.update(ospec)
    if not isinstance(out["dir"], str):
        raise ConfigError("output.dir", out["dir"], "expected a folder path")
    for key in ("figures", "html"):
        if not isinstance(out[key], bool):
            raise ConfigError(f"output.{key}", out[key], "expected true or false")
    out["transient"] = as_float(out["transient"], "output.transient", ge=0)
    out["settling_tol"] = as_float(out["settling_tol"], "output.settling_tol", gt=0)
    out["chattering_cutoff"] = as_float(out["chattering_cutoff"], "output.chattering_cutoff", gt=0)
    out["fps"] = as_int(out["fps"], "output.fps", ge=1)
    resolved["output"] = out
    return Experiment(
        name=name,
        raw=dict(config),
        resolved=resolved,
        source=source,
        robot=robot,
        plant_model=plant_model,
        trajectory=trajectory,
        orientation=orientation,
        human_force=human,
        disturbance=dist,
        Kf=Kf,
        q0=q0,
        v0=v0,
        sim=sim,
        controller_specs=out_specs,
        output=out,
        seed=seed,
    )


def load_experiment(path: str | os.PathLike, overrides: Sequence[str] = ()) -> Experiment:
    """Load a YAML config file, apply ``--set`` overrides, validate and build it."""
    p = Path(path)
    raw = load_yaml(p)
    try:
        raw = apply_overrides(raw, overrides)
    except ConfigError as err:
        raise err.with_source(str(p)) from None
    return build_experiment(raw, source=str(p), base_dir=p.resolve().parent)

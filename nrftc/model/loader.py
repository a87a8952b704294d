"""Turn a robot description (URDF, xacro, MJCF, or a robot shipped by example-robot-data) into Pinocchio models.

The controlled arm is one chain of the file's tree (:mod:`nrftc.model.chain`): the moving joints from a base
link to a tip frame. Every other joint is locked (Pinocchio's reduced model) at a posture: the one the
user names, else the SRDF's reference posture where the file has an SRDF, else neutral.

Pinocchio does not guard against bad files, so this module checks for itself, but never more strictly
than Pinocchio about the file's structure (where Pinocchio builds the model, nrftc runs):

* the file exists, is at most 16 MiB of well-formed XML without any DOCTYPE/ENTITY declaration
  (refused, never expanded: no entity-expansion bombs), with a ``<robot>`` (or MJCF ``<mujoco>``) root;
* every joint of a known type, its parent and child links defined, one tree with one root, no zero axis;
* inertias judged where they matter (:mod:`nrftc.model.inertia`): a link whose inertia enters the chain's
  dynamics is repaired (``robot.inertia: repair``, the default), refused (``strict``) or kept
  (``as_is``); the others are noted, never refused;
* the chain's joint-space inertia matrix positive definite (a moving joint that carries no mass is named);
* visual meshes resolved (``package://`` through ``package_dirs``, relative paths against the file's
  folder); a missing mesh is a warning and that visual is dropped, never a crash.

The result is a :class:`LoadedModel`: the reduced ``pin.Model``, its visual ``pin.GeometryModel``, and
what was chosen (the chain, the locks and their posture, the inertia findings) for the user's notes.
"""

from __future__ import annotations

import os
import threading
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..core.exceptions import JointNotFound, RobotNotFound, URDFError
from .chain import Chain, gripper_joints, select_chain
from .description import SRDF, check_structure, expand_xacro, file_format, find_srdf, read_robot_xml, read_srdf
from .inertia import MODES, Finding
from .locking import (
    build_model,
    check_mass_matrix,
    inertia_tensor,
    judge_inertias,
    locked_value,
    posture_configuration,
    reduce_model,
)
from .meshes import (
    MeshWarning,
    drop_meshes,
    first_message,
    resolve_visual_meshes,
    unreadable_meshes,
    visual_geometry,
)
from .mjcf import load_mjcf
from .xacro.expand import enclosing_package, package_folders


@dataclass(frozen=True)
class ShippedRobot:
    """A fixed-base arm shipped by example-robot-data.

    Attributes:
        name: short name accepted by :func:`load_robot` (e.g. ``"ur5"``).
        urdf: path of the URDF relative to example-robot-data's ``robots/`` folder.
        ee_frame: the default end-effector frame.
        locked_joints: joints locked by default (gripper fingers).
        description: one line for ``nrftc list``.
    """

    name: str
    urdf: str
    ee_frame: str
    locked_joints: tuple[str, ...] = ()
    description: str = ""


#: Every fixed-base arm of example-robot-data that nrftc knows by name.
SHIPPED_ROBOTS: dict[str, ShippedRobot] = {
    r.name: r
    for r in [
        ShippedRobot("ur3", "ur_description/urdf/ur3_robot.urdf", "tool0", (), "Universal Robots UR3, 6 DOF"),
        ShippedRobot("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", (), "Universal Robots UR5, 6 DOF"),
        ShippedRobot("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0", (), "Universal Robots UR10, 6 DOF"),
        ShippedRobot(
            "panda",
            "panda_description/urdf/panda.urdf",
            "panda_hand_tcp",
            ("panda_finger_joint1", "panda_finger_joint2"),
            "Franka Emika Panda, 7 DOF (fingers locked)",
        ),
        ShippedRobot(
            "kinova",
            "kinova_description/robots/kinova.urdf",
            "j2s6s200_end_effector",
            (),
            "Kinova Jaco2, 6 DOF",
        ),
        ShippedRobot(
            "z1",
            "z1_description/urdf/z1.urdf",
            "gripperStator",
            ("jointGripper",),
            "Unitree Z1, 6 DOF (gripper locked)",
        ),
        ShippedRobot("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef", (), "UFactory xArm7, 7 DOF"),
        ShippedRobot(
            "so101",
            "so_arm_description/urdf/so101.urdf",
            "gripper_frame_link",
            ("gripper",),
            "SO-101, 5 DOF (gripper locked)",
        ),
        ShippedRobot(
            "double_pendulum",
            "double_pendulum_description/urdf/double_pendulum.urdf",
            "link2",
            (),
            "double pendulum, 2 DOF",
        ),
        ShippedRobot("asr_twodof", "asr_twodof_description/urdf/TwoDofs.urdf", "Tip", (), "ASR planar arm, 2 DOF"),
        ShippedRobot(
            "finger_edu",
            "finger_edu_description/robots/finger_edu.urdf",
            "finger_tip_link",
            (),
            "finger, 3 DOF",
        ),
    ]
}


@lru_cache(maxsize=1)
def example_robot_data_share() -> Path | None:
    """Return the ``share`` folder holding ``example-robot-data/robots`` (None if not installed).

    The PyPI wheel installs under the cmeel prefix
    (``site-packages/cmeel.prefix/share/example-robot-data``); a ROS or conda
    install may set ``ROS_PACKAGE_PATH``/``CONDA_PREFIX`` instead.
    """
    candidates: list[Path] = []
    try:
        from importlib.metadata import PackageNotFoundError, distribution

        try:
            dist = distribution("example-robot-data")
            candidates.append(Path(str(dist.locate_file("cmeel.prefix/share"))))
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    for var in ("CONDA_PREFIX",):
        if os.environ.get(var):
            candidates.append(Path(os.environ[var]) / "share")
    for c in candidates:
        if (c / "example-robot-data" / "robots").is_dir():
            return c
    return None


def resolve_urdf(urdf: str | os.PathLike) -> tuple[Path, ShippedRobot | None]:
    """Find the URDF file for a path or a shipped robot name.

    Args:
        urdf: a file path, a path inside example-robot-data's ``robots/`` folder
            (``talos_data/robots/talos_reduced.urdf``), or a name of :data:`SHIPPED_ROBOTS`.

    Returns:
        The absolute file path and the shipped-robot entry (None for a path).

    Raises:
        RobotNotFound: neither an existing file nor a known shipped robot.
        URDFError: a shipped robot whose files are not installed.
    """
    p = Path(urdf).expanduser()
    if p.is_file():
        return p.resolve(), None
    name = str(urdf)
    if name in SHIPPED_ROBOTS:
        share = example_robot_data_share()
        entry = SHIPPED_ROBOTS[name]
        if share is None:
            raise URDFError(name, "example-robot-data is not installed (pip install example-robot-data)")
        f = share / "example-robot-data" / "robots" / entry.urdf
        if not f.is_file():
            raise URDFError(name, f"example-robot-data has no file {entry.urdf}")
        return f, entry
    if p.suffix.lower() in (".urdf", ".xml", ".xacro", ".mjcf", ".srdf") or os.sep in name or p.exists():
        if p.is_dir():
            raise URDFError(name, "is a folder, not a URDF file")
        if p.exists():
            raise URDFError(name, "not a regular file: a URDF must be a regular file")
        share = example_robot_data_share()
        shipped_file = share / "example-robot-data" / "robots" / name if share and not p.is_absolute() else None
        if shipped_file is not None and shipped_file.is_file():  # a path inside example-robot-data's robots/
            return shipped_file.resolve(), None
        raise URDFError(name, "no such file (nor in example-robot-data's robots/ folder)")
    raise RobotNotFound(name, sorted(SHIPPED_ROBOTS))


@dataclass
class LoadedModel:
    """What :func:`load_models` builds from a robot description.

    Attributes:
        model: the kinematic/dynamic ``pin.Model`` of the controlled chain (every other joint locked).
        visual_model: the visual ``pin.GeometryModel`` with absolute mesh paths.
        path: the description file.
        name: the robot's name (``<robot name=...>``, or the shipped name).
        shipped: the shipped-robot entry, if loaded by name.
        missing_meshes: mesh filenames that were not found (their visuals dropped).
        locked: every locked joint and the position it was locked at [rad or m] (continuous joints: angle).
        xml: the URDF text given to Pinocchio (absolute mesh paths, inertias as repaired; "" for MJCF).
        chain: the controlled chain (base, tip, joints, tip candidates).
        off_chain: the joints locked because they are off the chain (or above its base), in file order.
        posture: where the locked joints' positions come from, in words (``neutral``,
            ``SRDF posture 'half_sitting' (talos.srdf)``, ...).
        srdf: the SRDF read, if any.
        inertia: the inertia findings (:class:`nrftc.model.inertia.Finding`), on and off the chain.
        format: the description format (``urdf``, ``xacro`` or ``mjcf``).
        full_model: the model before locking (every joint of the file).
        links: each link's own inertia in its link frame (see :func:`link_inertias`).
        requested: the joints locked because they were asked for (``locked_joints``, or a shipped robot's
            list), on or off the chain; a rerun names these, the rest follow from the chain.
        xacro_given: the xacro arguments given (``--xacro-arg``), name -> value ({} for other formats).
        xacro_args: every xacro argument of the expansion, given or the file's default, name -> value.
        xacro_env: whether ``$(env)``/``$(optenv)`` were allowed to read the environment.
        package_dirs: the package folders given (``--package-path``), absolute.
            list, or a coupled joint on the chain), on or off the chain; a rerun names these, the rest follow
            from the chain.
        gripper: the moving joints beyond the chain's last joint (the hand's fingers) and the coupled joints,
            all locked, in file order.
        coupled: the joints that follow others (URDF ``<mimic>``; MJCF ``<equality><joint>``, finger tendons).
        effort: MJCF: joint -> (effort limit [N m or N] or None when unknown, where it comes from), read from
            the actuators (:func:`nrftc.model.mjcf.effort_limits`); empty for URDF (its ``<limit effort>``).
    """

    model: pin.Model
    visual_model: pin.GeometryModel
    path: Path
    name: str
    shipped: ShippedRobot | None = None
    missing_meshes: list[str] = field(default_factory=list)
    locked: dict[str, float] = field(default_factory=dict)
    xml: str = ""
    chain: Chain | None = None
    off_chain: tuple[str, ...] = ()
    posture: str = "neutral"
    srdf: SRDF | None = None
    inertia: list[Finding] = field(default_factory=list)
    format: str = "urdf"
    full_model: pin.Model | None = None
    links: dict[str, pin.Inertia] = field(default_factory=dict)
    requested: tuple[str, ...] = ()
    xacro_given: dict[str, str] = field(default_factory=dict)
    xacro_args: dict[str, str] = field(default_factory=dict)
    xacro_env: bool = False
    package_dirs: tuple[str, ...] = ()
    gripper: tuple[str, ...] = ()
    coupled: tuple[str, ...] = ()
    effort: dict[str, tuple[float | None, str]] = field(default_factory=dict)

    def copy(self) -> LoadedModel:
        """A copy whose edited parts are its own: model, visual model, missing meshes, locks, link inertias.

        Model error edits a model in place; a copy lets a cache hand the same load to many experiments.
        The parts nothing edits (the full model, chain, SRDF, findings, shipped entry) are shared.
        """
        return replace(
            self,
            model=self.model.copy(),
            visual_model=self.visual_model.copy(),
            missing_meshes=list(self.missing_meshes),
            locked=dict(self.locked),
            links={name: inertia.copy() for name, inertia in self.links.items()},
        )


def link_inertias(xml: str) -> dict[str, pin.Inertia]:
    """Each link's spatial inertia in its own link frame, from the URDF's ``<inertial>`` blocks.

    Pinocchio merges link inertias into their joints' bodies; this recovers them per link
    (for per-link model error). Links without ``<inertial>`` are left out.
    """
    out: dict[str, pin.Inertia] = {}
    for link in ET.fromstring(xml).findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        name = link.get("name")
        if mass_el is None or name is None:  # refused by validation; a hand-made xml may lack them
            continue
        mass = float(mass_el.get("value", "0"))
        origin = inertial.find("origin")
        xyz = [float(x) for x in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
        rpy = [float(x) for x in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
        tensor = inertia_tensor(inertial.find("inertia"))
        R = pin.rpy.rpyToMatrix(*rpy)
        # inertia about the COM in the link frame: rotate the URDF's COM-frame tensor (set field by field:
        # pin.Inertia's constructor refuses a non-physical tensor that `robot.inertia: as_is` keeps)
        inert = pin.Inertia.Zero()
        inert.mass, inert.lever, inert.inertia = mass, np.array(xyz), R @ tensor @ R.T
        out[name] = inert
    return out


def load_models(
    urdf: str | os.PathLike,
    locked_joints: dict[str, float] | list[str] | tuple[str, ...] | None = None,
    package_dirs: Sequence[str | os.PathLike] | None = None,
    *,
    base: str | None = None,
    tip: str | None = None,
    posture: str | dict[str, float] | None = None,
    srdf: str | os.PathLike | None = None,
    inertia: str = "repair",
    xacro_args: Mapping[str, str] | None = None,
    xacro_env: bool = False,
) -> LoadedModel:
    """Read a robot description and build the Pinocchio model of its controlled chain.

    Args:
        urdf: a URDF, xacro or MJCF file path, or the name of a shipped robot (:data:`SHIPPED_ROBOTS`).
        locked_joints: joints of the chain to lock too (names, or name -> position [rad or m]); ``None``
            takes a shipped robot's default (its fingers). The joints off the chain are always locked.
        package_dirs: folders that ``package://`` URIs are resolved against, besides example-robot-data's.
        base: the chain's base link (default: the root link).
        tip: the chain's tip frame, i.e. the end-effector frame (default: a shipped robot's, else
            chosen by :mod:`nrftc.model.chain`'s rule).
        posture: the locked joints' positions: an SRDF posture name, or joint -> position [rad or m]
            (the rest from the SRDF's reference posture, else neutral).
        srdf: the SRDF file (default: one found beside the robot file, see :mod:`nrftc.model.description`).
        inertia: ``repair``, ``strict`` or ``as_is`` (:mod:`nrftc.model.inertia`).
        xacro_args: a xacro file's ``$(arg NAME)`` values, name -> value (``--xacro-arg NAME:=VALUE``).
        xacro_env: let a xacro file's ``$(env)``/``$(optenv)`` read the environment (refused otherwise).

    Returns:
        A :class:`LoadedModel`.

    Raises:
        URDFError: a missing, malformed or non-physical file, or no chain to control (one line each).
        RobotNotFound: not a file and not a shipped robot name.
        FrameNotFound, JointNotFound: a base, tip or joint that the model does not have.
    """
    if inertia not in MODES:
        raise URDFError(str(urdf), f"inertia mode {inertia!r}: valid: {', '.join(MODES)}")
    desc = _read_description(urdf, package_dirs, xacro_args, xacro_env)
    path, shipped, fmt, full, root, links, visual, missing, expansion, info = desc
    if full.nv == 0:
        raise URDFError(path, "the file has no moving joint (only fixed joints, or none): nothing to control")
    tip_kind = "named"
    if tip is None and shipped is not None:
        tip, tip_kind = shipped.ee_frame, "shipped"
    coupled = {n for n in info["coupled"] if full.existJointName(n)}
    chain = select_chain(full, base, tip, source=str(path), tip_kind=tip_kind, never=coupled)

    srdf_info = _srdf_for(path, srdf)
    if locked_joints is None:
        locked_joints = list(shipped.locked_joints) if shipped else []
    requested = _normalize_locked(locked_joints, full, path)
    for n in chain.joints:  # a coupled (mimic) joint is never controlled, even on a named chain
        if n in coupled:
            requested.setdefault(n, None)
    controlled = [n for n in chain.joints if n not in requested]
    if not controlled:
        raise URDFError(path, f"every joint of the chain to {chain.tip!r} is locked: nothing left to control")
    off_chain = tuple(n for n in full.names[1:] if n not in chain.joints)
    lock_names = list(off_chain) + [n for n in chain.joints if n in requested]
    q_ref, posture_text = posture_configuration(full, posture, srdf_info, requested, path)

    findings = judge_inertias(full, root, links, set(controlled), inertia, path)
    full, visual, missing, links, xml = _after_inertia(full, root, links, visual, missing, findings, path)
    locked = {n: locked_value(full, n, q_ref) for n in lock_names}
    model, visual = reduce_model(full, visual, lock_names, q_ref, root, path)
    name = shipped.name if shipped else ((root.get("name") if root is not None else None) or path.stem)
    check_mass_matrix(model, path)
    return LoadedModel(
        model,
        visual,
        path,
        name,
        shipped,
        missing,
        locked,
        xml,
        chain,
        off_chain,
        posture_text,
        srdf_info,
        findings,
        fmt,
        full,
        links,
        tuple(requested),
        dict(expansion.given) if expansion else {},
        dict(expansion.args) if expansion else {},
        xacro_env,
        tuple(str(Path(d).expanduser().resolve()) for d in package_dirs or []),
        gripper_joints(full, chain, coupled),
        tuple(n for n in full.names[1:] if n in coupled),
        dict(info["effort"]),
    )


def _after_inertia(
    full: pin.Model,
    root: ET.Element | None,
    links: dict[str, pin.Inertia],
    visual: pin.GeometryModel | None,
    missing: list[str],
    findings: Sequence[Any],
    path: Path,
) -> tuple[pin.Model, pin.GeometryModel, list[str], dict[str, pin.Inertia], str]:
    """A URDF's model rebuilt when an inertia was repaired, its visual model built, its link inertias read
    again: ``(full model, visual model, missing meshes, links, URDF text)``; an MJCF's as they are (text "")."""
    xml = ""
    if root is not None:
        xml = ET.tostring(root, encoding="unicode")
        if any(f.action == "repaired" for f in findings):
            full = build_model(xml, path)
        visual, missing = _visual(full, root, xml, path, missing)
        links = link_inertias(xml)
    assert visual is not None
    return full, visual, missing, links, xml


def _srdf_for(path: Path, srdf: str | os.PathLike | None) -> SRDF | None:
    """The SRDF named, else the one beside the robot file (one that cannot be read is left out, warned)."""
    if srdf is not None:
        return read_srdf(Path(srdf).expanduser())
    if (found := find_srdf(path)) is not None:
        try:
            return read_srdf(found)
        except URDFError as err:
            warnings.warn(f"{found}: SRDF left out: {err.fault}", UserWarning, stacklevel=3)
    return None


class ModelCache:
    """Loaded robot models kept for reuse within a process: each description is parsed once per load arguments.

    :meth:`load` takes :func:`load_models`' arguments and returns a :meth:`LoadedModel.copy` of the first load
    with those arguments, so every caller can edit its models (model error) without touching the cached ones.
    An entry is keyed by the file's path and its modification time and size: an edited file is parsed again.
    Thread-safe (a ``dask worker`` runs several threads): one lock, held while a description is parsed, so
    two threads asking for the same robot parse it once. Pass its :meth:`load` as ``loader`` to
    :func:`nrftc.model.robot.load_robot`, or the cache as ``models`` to
    :func:`nrftc.experiment.config.build_experiment`.

    Args:
        loader: the function that parses (default :func:`load_models`; a test may count its calls).
        max_entries: entries kept; the cache is emptied when a new one would exceed it.

    Attributes:
        parses: how many loads parsed a description (misses); every other :meth:`load` was a hit.
    """

    def __init__(self, loader: Callable[..., LoadedModel] | None = None, max_entries: int = 64) -> None:
        self._loader = loader if loader is not None else load_models
        self._max = max_entries
        self._entries: dict[tuple, LoadedModel] = {}
        self._lock = threading.Lock()
        self.parses = 0

    def load(
        self,
        urdf: str | os.PathLike,
        locked_joints: dict[str, float] | list[str] | tuple[str, ...] | None = None,
        package_dirs: Sequence[str | os.PathLike] | None = None,
        **chain: Any,
    ) -> LoadedModel:
        """:func:`load_models` ``(urdf, locked_joints, package_dirs, **chain)``, parsed once: a copy of the cached load.

        Raises:
            what :func:`load_models` raises (a failed load is not cached).
        """
        path = str(urdf)
        try:
            st = os.stat(path)
            stamp: tuple = (st.st_mtime_ns, st.st_size)
        except OSError:  # a shipped robot's name
            stamp = ()
        key = (path, stamp, repr(locked_joints), repr(package_dirs), repr(sorted(chain.items())))
        with self._lock:
            hit = self._entries.get(key)
            if hit is None:
                hit = self._loader(urdf, locked_joints=locked_joints, package_dirs=package_dirs, **chain)
                self.parses += 1
                if len(self._entries) >= self._max:
                    self._entries.clear()
                self._entries[key] = hit
            return hit.copy()

    def clear(self) -> None:
        """Forget every entry (the parse count stays)."""
        with self._lock:
            self._entries.clear()


def _read_description(
    urdf: str | os.PathLike,
    package_dirs: Sequence[str | os.PathLike] | None,
    xacro_args: Mapping[str, str] | None = None,
    xacro_env: bool = False,
):
    """Read and check a description file: ``(path, shipped, format, full model, URDF root or None, links,
    visual model or None (URDF: built later), missing meshes, xacro expansion or None, info: ``effort``
    (MJCF actuator limits) and ``coupled`` (mimic or coupled joints))``."""
    path, shipped = resolve_urdf(urdf)
    fmt = file_format(path)
    if xacro_args and fmt != "xacro":
        raise URDFError(path, f"xacro arguments given ({', '.join(xacro_args)}) but the file is {fmt}, not xacro")
    dirs = package_folders([Path(d) for d in package_dirs or []])
    own = enclosing_package(path)
    if own is not None:
        dirs.append(own[1])
    share = example_robot_data_share()
    if share is not None:
        dirs.append(share)
    dirs.append(path.parent)
    if fmt == "mjcf":
        full, visual, links, missing, info = load_mjcf(path, dirs)
        return path, shipped, fmt, full, None, links, visual, missing, None, info
    expansion = expand_xacro(path, xacro_args, package_dirs, xacro_env) if fmt == "xacro" else None
    root = read_robot_xml(path, expansion.xml if expansion else None)
    check_structure(root, path)
    dropped = resolve_visual_meshes(root, path, dirs)
    for fname, why in dropped:
        warnings.warn(f"{path}: mesh {fname!r} {why}; its visual is left out", MeshWarning, stacklevel=3)
    missing = [fname for fname, _ in dropped]
    xml = ET.tostring(root, encoding="unicode")
    info = {"effort": {}, "coupled": mimic_joints(root)}
    return path, shipped, fmt, build_model(xml, path), root, link_inertias(xml), None, missing, expansion, info


def read_tree(
    urdf: str | os.PathLike,
    package_dirs: Sequence[str | os.PathLike] | None = None,
    xacro_args: Mapping[str, str] | None = None,
    xacro_env: bool = False,
) -> tuple[pin.Model, dict[str, pin.Inertia]]:
    """The whole tree of a robot file, nothing locked, and each link's own inertia (``nrftc inspect``).

    Args:
        urdf: as :func:`load_models` takes it; package_dirs, xacro_args, xacro_env: likewise.

    Raises:
        URDFError, RobotNotFound: a file that cannot be read or built.
    """
    _, _, _, full, _, links, _, _, _, _ = _read_description(urdf, package_dirs, xacro_args, xacro_env)
    return full, links


def _visual(
    model: pin.Model, root: ET.Element, xml: str, path: Path, missing: list[str]
) -> tuple[pin.GeometryModel, list[str]]:
    """The visual geometry; a mesh the loader cannot read is dropped with a warning, as a missing one."""
    try:
        return visual_geometry(model, xml, root), missing
    except (RuntimeError, ValueError) as err:
        bad = unreadable_meshes(root)
        if not bad:
            raise URDFError(path, f"Pinocchio could not build the visual model: {first_message(err)}") from err
        for fname, why in drop_meshes(root, bad):
            warnings.warn(f"{path}: mesh {fname!r} {why}; its visual is left out", MeshWarning, stacklevel=3)
            missing = [*missing, fname]
        xml2 = ET.tostring(root, encoding="unicode")
        try:
            return visual_geometry(model, xml2, root), missing
        except (RuntimeError, ValueError) as err2:
            raise URDFError(path, f"Pinocchio could not build the visual model: {first_message(err2)}") from err2


def mimic_joints(root: ET.Element) -> set[str]:
    """The URDF joints with a ``<mimic>`` element (they follow another joint: never controlled)."""
    return {str(j.get("name")) for j in root.findall("joint") if j.find("mimic") is not None}


def _normalize_locked(locked_joints, model: pin.Model, path: Path) -> dict[str, float | None]:
    if isinstance(locked_joints, dict):
        items = list(locked_joints.items())
    else:
        items = [(n, None) for n in locked_joints]
    names = [n for n in model.names[1:]]
    out: dict[str, float | None] = {}
    for name, value in items:
        if not model.existJointName(str(name)):
            raise JointNotFound(str(name), names, source=str(path))
        out[str(name)] = None if value is None else float(value)
    return out

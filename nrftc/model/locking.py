"""Locking the joints off the controlled chain: their posture, the inertias that matter, the reduced model.

:mod:`nrftc.model.loader` reads the file and picks the chain (:mod:`nrftc.model.chain`); this module does the rest:
the configuration the locked joints take (:func:`posture_configuration`), which link inertias enter the
chain's dynamics and what to do with a non-physical one (:func:`judge_inertias`, rules in
:mod:`nrftc.model.inertia`), Pinocchio's reduced model (:func:`reduce_model`) and the check that the chain's
joint-space inertia is positive definite (:func:`check_mass_matrix`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..core.exceptions import JointNotFound, URDFError
from .description import SRDF
from .inertia import Finding, judge, repair
from .meshes import first_message, visual_geometry


def build_model(xml: str, path: Path) -> pin.Model:
    """Pinocchio's model of a URDF text.

    Raises:
        URDFError: Pinocchio refuses it (its first message line, naming ``path``).
    """
    try:
        return pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError) as err:
        raise URDFError(path, f"Pinocchio could not build the model: {first_message(err)}") from err


def inertia_tensor(inertia: ET.Element | None) -> np.ndarray:
    """The 3x3 tensor of an ``<inertia ixx= ... />`` element (zeros where absent).

    Raises:
        ValueError: with the name of the entry that is not a number.
    """
    vals = {}
    for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz"):
        try:
            vals[k] = float(inertia.get(k, "0")) if inertia is not None else 0.0
        except ValueError:
            raise ValueError(k) from None
    return np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )


def link_inertials(root: ET.Element, path: Path) -> dict[str, tuple[ET.Element, float, np.ndarray]]:
    """Each link's ``<inertial>``: link -> (its <inertia> element, mass [kg], tensor (3, 3) [kg m^2]).

    Raises:
        URDFError: an ``<inertial>`` without ``<mass>``, or an entry that is not a number.
    """
    out = {}
    for link in root.findall("link"):
        name = str(link.get("name"))
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el = inertial.find("mass")
        if mass_el is None:
            raise URDFError(path, f"link {name!r}: <inertial> without <mass>")
        try:
            m = float(mass_el.get("value", "nan"))
        except ValueError as err:
            raise URDFError(path, f"link {name!r}: mass {mass_el.get('value')!r} is not a number") from err
        el: ET.Element | None = inertial.find("inertia")
        try:
            tensor = inertia_tensor(el)
        except ValueError as err:
            raise URDFError(path, f"link {name!r}: inertia {err} is not a number") from err
        if el is None:
            el = ET.SubElement(inertial, "inertia")
        out[name] = (el, m, tensor)
    return out


def posture_configuration(
    model: pin.Model,
    posture: str | dict[str, float] | None,
    srdf: SRDF | None,
    requested: dict[str, float | None],
    path: Path,
) -> tuple[np.ndarray, str]:
    """The configuration (nq,) the locked joints take, and where it comes from, in words."""
    q = pin.neutral(model)
    values: dict[str, float] = {}
    text = "neutral"
    named = posture if isinstance(posture, str) else None
    if named is not None:
        if srdf is None:
            raise URDFError(path, f"posture {named!r} names an SRDF posture, but no SRDF was found (give --srdf FILE)")
        if named not in srdf.postures:
            raise URDFError(srdf.path, f"no posture {named!r}; postures: {', '.join(srdf.postures) or 'none'}")
    elif srdf is not None:
        named = srdf.default_posture()
    if named is not None and srdf is not None:
        # joints locked by name keep their documented neutral position; the posture sets the others
        values.update({k: v for k, v in srdf.postures[named].items() if k not in requested})
        text = f"SRDF posture {named!r} ({srdf.path.name})"
    if isinstance(posture, dict):
        values.update({str(k): float(v) for k, v in posture.items()})
        text = "the given posture" + (f" over {text}" if text != "neutral" else "")
    values.update({k: v for k, v in requested.items() if v is not None})
    for name, value in values.items():
        if not model.existJointName(name):
            if name in requested or (isinstance(posture, dict) and name in posture):
                raise JointNotFound(name, list(model.names[1:]), source=str(path))
            continue  # an SRDF joint this file does not have (SRDFs cover several variants)
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            q[joint.idx_q] = value
        elif joint.nq == 2 and joint.nv == 1:  # continuous: (cos, sin)
            q[joint.idx_q : joint.idx_q + 2] = (math.cos(value), math.sin(value))
    return q, text


def locked_value(model: pin.Model, name: str, q: np.ndarray) -> float:
    """The position joint ``name`` has in q (nq,): [rad or m], a continuous joint's as an angle [rad]."""
    joint = model.joints[model.getJointId(name)]
    if joint.nq == 2 and joint.nv == 1:
        return float(math.atan2(q[joint.idx_q + 1], q[joint.idx_q]))
    return float(q[joint.idx_q]) if joint.nq == 1 else 0.0


def judge_inertias(
    model: pin.Model,
    root: ET.Element | None,
    links: dict[str, pin.Inertia],
    controlled: set[str],
    mode: str,
    path: Path,
) -> list[Finding]:
    """Judge every link's inertia; repair (in ``root``/``links``) or refuse the ones on the chain, per ``mode``."""
    moving = {f.name for f in model.frames if f.type == pin.FrameType.BODY and _moves(model, f.parentJoint, controlled)}
    entries: dict[str, tuple[float, np.ndarray, ET.Element | None]] = {}
    if root is not None:
        for name, (el, m, tensor) in link_inertials(root, path).items():
            entries[name] = (m, tensor, el)
    else:
        for name, I in links.items():
            entries[name] = (float(I.mass), np.array(I.inertia), None)
    out = []
    for name, (m, tensor, elem) in entries.items():
        found = judge(name, m, tensor)
        if found is None:
            continue
        on = name in moving
        if not on or mode == "as_is":
            out.append(replace(found, on_chain=on, action="noted"))
            continue
        if mode == "strict" or not found.repairable:
            hint = "; robot.inertia: repair fixes it" if found.repairable else ""
            raise URDFError(path, f"link {name!r} (on the controlled chain): inertia {found.fault}{hint}")
        fixed, change, rel = repair(m, tensor)
        if elem is not None:
            for key, (r, c) in {
                "ixx": (0, 0),
                "iyy": (1, 1),
                "izz": (2, 2),
                "ixy": (0, 1),
                "ixz": (0, 2),
                "iyz": (1, 2),
            }.items():
                elem.set(key, repr(float(fixed[r, c])))
        else:
            I = links[name]
            links[name] = pin.Inertia(I.mass, I.lever, fixed)
            jid = next(f.parentJoint for f in model.frames if f.name == name and f.type == pin.FrameType.BODY)
            model.inertias[jid] = links[name]
        out.append(replace(found, on_chain=True, action="repaired", change=change, relative=rel))
    return out


def _moves(model: pin.Model, joint: int, controlled: set[str]) -> bool:
    """Whether a body on ``joint`` moves with a controlled joint (some joint on its path is controlled)."""
    while joint > 0:
        if model.names[joint] in controlled:
            return True
        joint = model.parents[joint]
    return False


def reduce_model(
    full: pin.Model,
    visual: pin.GeometryModel,
    lock_names: list[str],
    q_ref: np.ndarray,
    root: ET.Element | None,
    path: Path,
) -> tuple[pin.Model, pin.GeometryModel]:
    """Pinocchio's reduced model with ``lock_names`` locked at ``q_ref``."""
    if not lock_names:
        return full, visual
    ids = [full.getJointId(n) for n in lock_names]
    try:
        model, (reduced_visual,) = pin.buildReducedModel(full, [visual], ids, q_ref)
        return model, reduced_visual
    except (RuntimeError, ValueError) as err:
        if root is None:
            raise URDFError(path, f"cannot lock {', '.join(lock_names)}: {first_message(err)}") from err
    # Pinocchio cannot reduce a joint that shares its name with a link (so100's `gripper`): fix the locked
    # joints in the XML, each joint's motion at q_ref folded into its origin
    fix_in_xml(root, full, lock_names, q_ref)
    xml = ET.tostring(root, encoding="unicode")
    model = build_model(xml, path)
    return model, visual_geometry(model, xml, root)


def fix_in_xml(root: ET.Element, model: pin.Model, names: list[str], q: np.ndarray) -> None:
    """Make the named joints ``fixed`` in the URDF, their motion at ``q`` folded into their origins."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)

    def placement(link: str) -> pin.SE3:
        return data.oMf[model.getFrameId(link, pin.FrameType.BODY)]

    wanted = set(names)
    for j in root.findall("joint"):
        if j.get("name") not in wanted:
            continue
        parent, child = j.find("parent"), j.find("child")
        assert parent is not None and child is not None  # checked by check_structure
        M = placement(str(parent.get("link"))).actInv(placement(str(child.get("link"))))
        origin = j.find("origin")
        if origin is None:
            origin = ET.SubElement(j, "origin")
        origin.set("xyz", " ".join(repr(float(x)) for x in M.translation))
        origin.set("rpy", " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(M.rotation)))
        j.set("type", "fixed")
        for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
            for el in j.findall(tag):
                j.remove(el)


def check_mass_matrix(model: pin.Model, path: Path) -> None:
    """Refuse a chain whose joint-space inertia is singular, naming the joints that carry no mass."""
    data = model.createData()
    q0 = pin.neutral(model)
    for q in (q0, pin.integrate(model, q0, np.full(model.nv, 0.3))):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        scale = max(1.0, float(np.abs(M).max()))
        if model.nv and np.linalg.eigvalsh(M)[0] <= 1e-12 * scale:
            idx = [i for i in range(model.nv) if M[i, i] <= 1e-12 * scale]
            names = [n for n in model.names[1:] if any(model.joints[model.getJointId(n)].idx_v == i for i in idx)]
            which = ", ".join(names) if names else ", ".join(model.names[1:])
            raise URDFError(
                path,
                f"the chain's joint-space inertia matrix is singular: joint(s) {which} move no mass "
                "(give the links beyond them an <inertial>, or lock them)",
            )

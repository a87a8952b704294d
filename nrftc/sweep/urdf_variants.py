"""The sweep-only axes ``urdf.mass`` and ``urdf.mass.LINK``: the *arm's* link masses.

``robot.model_error.mass_scale`` scales the controller's model against the plant (a model
error). To vary the arm itself (plant and controller model alike, e.g. "links of 1 to 10 kg"),
a sweep axis ``urdf.mass`` [kg] sets the mass of every link that has one, and
``urdf.mass.LINK`` [kg] that of one link, in a copy of the base URDF: each rotational inertia
is scaled by the same factor (a uniform body keeps its shape), the centre of mass stays. The
copy is written as ``<stem>-<hash of its text>.urdf`` into the sweep's ``urdf/`` folder and the
point's config points ``robot.urdf`` at it, so the point reruns with ``nrftc run BASE --set
robot.urdf=FILE``. Relative mesh file names are made absolute. A remote Dask cluster must see
that folder at the same path (a shared file system), as it must see the base URDF.
"""

from __future__ import annotations

import hashlib
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

from ..core.exceptions import ConfigError, suggestion

PREFIX = "urdf.mass"
INERTIA_ATTRS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def is_urdf_key(key: str) -> bool:
    """True for ``urdf.mass`` and ``urdf.mass.LINK`` (a sweep-only key)."""
    return key == PREFIX or key.startswith(PREFIX + ".")


def massive_links(urdf: str | os.PathLike) -> dict[str, float]:
    """Link name -> mass [kg] for every link of the file with a positive ``<mass>``."""
    root = ET.parse(str(urdf)).getroot()
    out: dict[str, float] = {}
    for link in root.iter("link"):
        m = link.find("inertial/mass")
        if m is not None and float(m.get("value", "0")) > 0:
            out[str(link.get("name"))] = float(m.get("value", "0"))
    return out


def write_variant(urdf: str | os.PathLike, masses: Mapping[str, float], out_dir: str | os.PathLike) -> Path:
    """Write a copy of ``urdf`` with the given link masses (inertias scaled alike).

    Args:
        urdf: the base URDF file.
        masses: link name -> new mass [kg] (> 0); links must have a mass in the file.
        out_dir: folder for the copy (created).

    Returns:
        The copy's path, ``<out_dir>/<stem>-<12 hex of its text>.urdf`` (the same text, the same file).

    Raises:
        ConfigError: a link that is not in the file or has no mass, or a mass <= 0.
    """
    src = Path(urdf)
    tree = ET.parse(str(src))
    root = tree.getroot()
    links = {str(link.get("name")): link for link in root.iter("link")}
    for name, mass in masses.items():
        key = f"{PREFIX}.{name}"
        link = links.get(name)
        node = link.find("inertial/mass") if link is not None else None
        if node is None or float(node.get("value", "0")) <= 0:
            known = list(massive_links(src))
            hint = suggestion(name, known)
            raise ConfigError(key, mass, f"not a link with a mass in {src.name}{hint}; links: {', '.join(known)}")
        if not float(mass) > 0:
            raise ConfigError(key, mass, "a link mass must be > 0 [kg]")
        old = float(node.get("value", "0"))
        factor = float(mass) / old
        node.set("value", repr(float(mass)))
        inertia = link.find("inertial/inertia") if link is not None else None
        if inertia is not None:
            for attr in INERTIA_ATTRS:
                if inertia.get(attr) is not None:
                    inertia.set(attr, repr(float(inertia.get(attr, "0")) * factor))
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename", "")
        if fn and "://" not in fn and not os.path.isabs(fn):
            mesh.set("filename", str((src.parent / fn).resolve()))
    text = ET.tostring(root, encoding="unicode")
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{src.stem}-{digest}.urdf"
    if not path.is_file():
        from ..output.rundir import write_text

        write_text(path, '<?xml version="1.0"?>\n' + text + "\n")
    return path.resolve()


def masses_for(urdf: str | os.PathLike, edits: Mapping[str, float]) -> dict[str, float]:
    """Expand ``{"urdf.mass": m, "urdf.mass.link2": m2}`` into link name -> mass [kg].

    ``urdf.mass`` applies to every link with a mass; a per-link key wins over it.
    """
    out: dict[str, float] = {}
    if PREFIX in edits:
        for name in massive_links(urdf):
            out[name] = float(edits[PREFIX])
    for key, val in edits.items():
        if key != PREFIX:
            out[key[len(PREFIX) + 1 :]] = float(val)
    return out

"""Visual meshes of a URDF: where a mesh file may come from, which files are opened, what is dropped.

A mesh is used only if it resolves (``package://`` URIs through the package folders, relative paths against
the URDF's folder, symbolic links followed) to a regular file inside one of :func:`mesh_roots`, has a type
of :data:`MESH_TYPES` and is at most :data:`MAX_MESH_BYTES`; a mesh that the mesh loader cannot read is
found by :func:`unreadable_meshes`. A mesh naming an existing file outside those folders refuses the whole
file (:class:`~nrftc.core.exceptions.URDFError`: a robot file pointing at ``/etc/passwd`` is hostile or
misconfigured); every other unusable visual mesh is dropped with a :class:`MeshWarning` that says why,
and the rest of the model loads.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import URDFError


class MeshWarning(UserWarning):
    """A visual mesh that was not found, or was refused (outside the allowed folders, not a mesh type, too
    large); the visual was dropped."""


MESH_TYPES = (".stl", ".dae", ".obj", ".ply")
"""Mesh file types that are opened (case-insensitive); a visual with any other file is dropped."""

MAX_MESH_BYTES = 64 << 20
"""Largest mesh file opened [bytes] (64 MiB); a larger one is dropped with a warning."""


OUTSIDE = "resolves outside the URDF's folder and the package folders"
"""Why a mesh that exists outside the allowed folders is refused (the whole file, not just the visual)."""


def _inside(p: Path, roots: list[Path]) -> bool:
    return any(p == r or p.is_relative_to(r) for r in roots)


def mesh_roots(urdf: Path, package_dirs: list[Path]) -> list[Path]:
    """The folders a URDF's meshes may come from: the package folders, the URDF's folder and, when that
    folder is named ``urdf`` (the ROS package layout ``pkg/urdf/x.urdf`` + ``pkg/meshes/``), its parent."""
    here = urdf.parent.resolve()
    roots = [d.resolve() for d in package_dirs] + [here]
    if here.name == "urdf":
        roots.append(here.parent)
    return roots


def resolve_mesh(filename: str, urdf_dir: Path, package_dirs: list[Path], roots: list[Path]) -> tuple[Path | None, str]:
    """Resolve a mesh filename to a file inside ``roots``: ``(path, "")`` or ``(None, why not)``.

    ``package://`` URIs resolve against each package folder (or the folder named as the package);
    relative paths against the URDF's folder; ``..`` may not lead outside every root, and symbolic
    links are followed before the check.
    """
    cands: list[Path] = []
    if filename.startswith("package://"):
        rel = filename[len("package://") :]
        for d in package_dirs:
            cands.append(d / rel)
            # ROS convention: package://<pkg>/<path> with <pkg> a folder under d or d itself
            pkg, _, rest = rel.partition("/")
            if d.name == pkg:
                cands.append(d / rest)
    else:
        if filename.startswith("file://"):
            filename = filename[len("file://") :]
        p = Path(filename)
        cands.append(p if p.is_absolute() else urdf_dir / p)
    outside = False
    for cand in cands:
        real = cand.resolve()
        if not _inside(real, roots):
            outside = outside or real.exists()
            continue
        if real.is_file():
            if real.suffix.lower() not in MESH_TYPES:
                return (
                    None,
                    f"type {real.suffix or '(none)'!r} is not a mesh type nrftc opens ({', '.join(MESH_TYPES)})",
                )
            if real.stat().st_size > MAX_MESH_BYTES:
                return None, f"larger than {MAX_MESH_BYTES >> 20} MiB"
            return real, ""
    if outside:
        return None, f"{OUTSIDE} (give its package with --package-path, robot.package_dirs in a config)"
    return None, "not found"


def resolve_visual_meshes(root: ET.Element, path: Path, package_dirs: list[Path]) -> list[tuple[str, str]]:
    """Rewrite mesh filenames to absolute paths; drop visuals whose mesh cannot be used.

    Collision elements are removed: nrftc builds only the visual model.

    Returns:
        ``(filename, why)`` for each dropped mesh.

    Raises:
        URDFError: a mesh file that exists outside :func:`mesh_roots` (``/etc/passwd``, ``../../x``,
            ``file:///...``): the file is refused, naming the mesh, and nothing outside is opened.
    """
    dropped: list[tuple[str, str]] = []
    roots = mesh_roots(path, package_dirs)
    for link in root.findall("link"):
        for col in link.findall("collision"):
            link.remove(col)
        for vis in link.findall("visual"):
            mesh = vis.find("geometry/mesh")
            if mesh is None:
                continue
            fname = mesh.get("filename", "")
            found, why = resolve_mesh(fname, path.parent, package_dirs, roots)
            if why.startswith(OUTSIDE):
                raise URDFError(path, f"mesh {fname!r} {why}: refused")
            if found is None:
                dropped.append((fname, why))
                link.remove(vis)
            else:
                mesh.set("filename", str(found))
    return dropped


def first_message(err: BaseException) -> str:
    """The line of a Pinocchio/coal error that says what happened (their first lines name C++ files)."""
    lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
    for ln in lines:
        if ln.startswith("message:"):
            return ln[len("message:") :].strip()
    return lines[0] if lines else type(err).__name__


#: the most distinct mesh files the shared mesh loader keeps before it starts afresh (a bound on its memory)
MESH_CACHE_FILES = 2000

_cache: dict[str, Any] = {}


def mesh_loader(root: ET.Element | None = None) -> Any:
    """The process's shared ``coal.CachedMeshLoader`` (a mesh file is read once per process, again when its
    modification time changes), for the mesh files ``root`` names; a fresh one once it has seen more than
    :data:`MESH_CACHE_FILES` files.

    Loading a robot builds its visual model several times (the full model, a repaired or reduced one, the
    default experiment's checks); reading every mesh each time took most of a ``nrftc run --urdf``'s start.
    """
    import coal

    files = _cache.setdefault("files", set())
    names = {m.get("filename", "") for m in root.iter("mesh")} if root is not None else set()
    if "loader" not in _cache or len(files | names) > MESH_CACHE_FILES:
        _cache["loader"] = coal.CachedMeshLoader()
        files.clear()
    files |= names
    return _cache["loader"]


def visual_geometry(model: Any, xml: str, root: ET.Element | None = None) -> Any:
    """The visual ``pin.GeometryModel`` of the URDF text ``xml`` (mesh paths absolute) for ``model``, its meshes
    read through :func:`mesh_loader` (``root``: the parsed ``xml``, for the cache's bound; parsed here if None).

    Raises:
        RuntimeError, ValueError: from Pinocchio or coal (a mesh it cannot read).
    """
    import pinocchio as pin

    if root is None:
        root = ET.fromstring(xml)
    return pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.VISUAL, mesh_loader=mesh_loader(root))


def unreadable_meshes(root: ET.Element) -> dict[str, str]:
    """Mesh files (absolute, as rewritten by :func:`_resolve_visual_meshes`) the mesh loader cannot read."""
    import coal

    loader = coal.MeshLoader()
    bad: dict[str, str] = {}
    for mesh in root.iter("mesh"):
        fname = mesh.get("filename", "")
        if fname in bad:
            continue
        try:
            loader.load(fname, np.ones(3))
        except (RuntimeError, ValueError) as err:
            bad[fname] = f"cannot be read by the mesh loader ({first_message(err)})"
    return bad


def drop_meshes(root: ET.Element, bad: dict[str, str]) -> list[tuple[str, str]]:
    """Remove the visuals whose mesh file is a key of ``bad``; return ``(filename, why)`` for each removed."""
    dropped = []
    for link in root.findall("link"):
        for vis in link.findall("visual"):
            mesh = vis.find("geometry/mesh")
            if mesh is not None and mesh.get("filename", "") in bad:
                fname = mesh.get("filename", "")
                dropped.append((fname, bad[fname]))
                link.remove(vis)
    return dropped

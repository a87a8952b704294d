"""URDF loader: shipped robots, mesh resolution, locked joints, and one test per bad input."""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import nrftc
from nrftc.core.exceptions import FrameNotFound, JointNotFound, RobotNotFound, URDFError
from nrftc.model.loader import SHIPPED_ROBOTS, MeshWarning, load_models

from .conftest import TWO_LINK

GOOD = TWO_LINK.read_text()


def write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", sorted(SHIPPED_ROBOTS))
def test_every_shipped_robot_loads(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)  # all shipped meshes resolve
        robot = nrftc.load_robot(name, task=["x"])
    assert robot.nv >= 2
    assert robot.ee_frame == SHIPPED_ROBOTS[name].ee_frame
    assert len(robot.visual_model.geometryObjects) > 0
    for g in robot.visual_model.geometryObjects:
        if g.meshPath:
            assert (
                Path(g.meshPath).is_file()
                or g.meshPath.startswith("BOX")
                or not g.meshPath.endswith((".dae", ".stl", ".obj"))
            )


def test_panda_fingers_locked_by_default():
    robot = nrftc.load_robot("panda", task="pose")
    assert robot.nv == 7
    assert set(robot.locked) == {"panda_finger_joint1", "panda_finger_joint2"}
    # the fingers are off the chain to the hand: `locked_joints=[]` does not move them, a finger tip does
    unlocked = nrftc.load_robot("panda", task="pose", locked_joints=[])
    assert unlocked.nv == 7 and unlocked.locked == {"panda_finger_joint1": 0.001, "panda_finger_joint2": 0.0}
    finger = nrftc.load_robot("panda", ee_frame="panda_leftfinger", task="position", locked_joints=[])
    assert finger.joint_names == [f"panda_joint{i}" for i in range(1, 8)] + ["panda_finger_joint1"]


def test_lock_joint_at_value():
    robot = nrftc.load_robot(TWO_LINK, ee_frame="ee", task=["x"], locked_joints={"joint2": 0.5})
    assert robot.nv == 1 and robot.locked == {"joint2": 0.5}
    x = robot.task_coordinates(np.array([0.0]))
    np.testing.assert_allclose(x, [0.5 + 0.5 * np.cos(0.5)], atol=1e-12)


def test_relative_and_package_mesh_paths(tmp_path):
    share = nrftc.model.loader.example_robot_data_share()
    mesh = share / "example-robot-data/robots/ur_description/meshes/ur5/visual/base.dae"
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "base.dae").write_bytes(mesh.read_bytes())
    text = GOOD.replace(
        '<geometry><box size="0.12 0.12 0.04"/></geometry>',
        '<geometry><mesh filename="meshes/base.dae"/></geometry>',
    ).replace(
        '<geometry><sphere radius="0.025"/></geometry>',
        '<geometry><mesh filename="package://example-robot-data/robots/ur_description/meshes/ur5/visual/base.dae"/>'
        "</geometry>",
    )
    p = write(tmp_path, text)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MeshWarning)
        loaded = load_models(p)
    paths = [g.meshPath for g in loaded.visual_model.geometryObjects]
    assert str((tmp_path / "meshes" / "base.dae").resolve()) in paths
    assert str(mesh.resolve()) in paths


# ----------------------------------------------------------------- bad input


def test_missing_file():
    with pytest.raises(URDFError, match=r"nope\.urdf: no such file"):
        nrftc.load_robot("nope.urdf", ee_frame="ee")


def test_unknown_robot_name_lists_shipped():
    with pytest.raises(RobotNotFound, match=r"ur6.*did you mean 'ur[35]'.*shipped robots: .*panda"):
        nrftc.load_robot("ur6")


def test_malformed_xml(tmp_path):
    p = write(tmp_path, GOOD.replace("</robot>", ""))
    with pytest.raises(URDFError, match=r"arm\.urdf: malformed XML: .*line"):
        nrftc.load_robot(p, ee_frame="ee")


def test_not_a_robot(tmp_path):
    p = write(tmp_path, "<model name='x'/>")
    with pytest.raises(URDFError, match=r"root element is <model>"):
        nrftc.load_robot(p, ee_frame="ee")


def test_no_joints(tmp_path):
    p = write(tmp_path, '<robot name="r"><link name="a"/></robot>')
    with pytest.raises(URDFError, match=r"arm\.urdf: the file has no moving joint"):
        nrftc.load_robot(p, ee_frame="a")


def test_only_fixed_joints(tmp_path):
    text = re.sub(r'type="revolute"', 'type="fixed"', GOOD)
    p = write(tmp_path, text)
    with pytest.raises(URDFError, match=r"arm\.urdf: the file has no moving joint \(only fixed joints"):
        nrftc.load_robot(p, ee_frame="ee")


def test_dangling_joint(tmp_path):
    p = write(tmp_path, GOOD.replace('<child link="link2"/>', '<child link="link9"/>'))
    with pytest.raises(URDFError, match=r"joint 'joint2' names child link 'link9', which is not defined"):
        nrftc.load_robot(p, ee_frame="ee")


def test_unknown_ee_frame_suggests_closest():
    with pytest.raises(FrameNotFound, match=r"unknown frame 'ee_link'.*did you mean 'ee'.*frames: .*link2"):
        nrftc.load_robot(TWO_LINK, ee_frame="ee_link")


def test_unknown_joint_to_lock():
    with pytest.raises(JointNotFound, match=r"unknown joint 'joint3'.*did you mean 'joint[12]'.*joints: joint1"):
        nrftc.load_robot(TWO_LINK, ee_frame="ee", locked_joints=["joint3"])


@pytest.mark.parametrize(
    ("old", "new", "fault", "repairable"),
    [
        ('<mass value="10.0"/>', '<mass value="-1.0"/>', r"non-physical mass -1 kg", False),
        ('<mass value="10.0"/>', '<mass value="nan"/>', r"mass and inertia must be finite", False),
        ('<mass value="10.0"/>', '<mass value="0"/>', r"mass 0 kg with a non-zero inertia", True),
        ('ixx="0.002"', 'ixx="-0.5"', r"not positive semi-definite", True),
        (
            'ixx="0.002" ixy="0" ixz="0" iyy="0.20833333333333334"',
            'ixx="0.002" ixy="0" ixz="0" iyy="0.01"',
            r"violates the triangle inequality",
            True,
        ),
    ],
)
def test_non_physical_inertia_on_the_chain(tmp_path, old, new, fault, repairable):
    """strict refuses every fault on the chain; repair (the default) fixes the repairable ones and reports them."""
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(URDFError, match=rf"link 'link1' \(on the controlled chain\): inertia {fault}"):
        nrftc.load_robot(p, ee_frame="ee", inertia="strict")
    if not repairable:
        with pytest.raises(URDFError, match=rf"link 'link1' \(on the controlled chain\): inertia {fault}"):
            nrftc.load_robot(p, ee_frame="ee")
        return
    robot = nrftc.load_robot(p, ee_frame="ee", task="xy")
    (finding,) = robot.inertia_findings
    assert finding.link == "link1" and finding.on_chain and finding.action == "repaired"
    assert re.search(fault, finding.describe()) and "repaired" in finding.describe()
    I = robot.link_inertias()["link1"].inertia
    eig = np.linalg.eigvalsh(I)
    assert eig[0] >= -1e-15 and eig[0] + eig[1] >= eig[2] - 1e-12  # physical after the repair
    as_is = nrftc.load_robot(p, ee_frame="ee", inertia="as_is", task="xy") if new != '<mass value="0"/>' else None
    if as_is is not None:
        assert as_is.inertia_findings[0].action == "noted"


def test_missing_mesh_warns_and_loads(tmp_path):
    text = GOOD.replace(
        '<geometry><box size="0.12 0.12 0.04"/></geometry>',
        '<geometry><mesh filename="package://nowhere/base.stl"/></geometry>',
    )
    p = write(tmp_path, text)
    with pytest.warns(MeshWarning, match=r"mesh 'package://nowhere/base.stl' not found"):
        robot = nrftc.load_robot(p, ee_frame="ee", task="xy")
    assert robot.missing_meshes == ["package://nowhere/base.stl"]
    assert len(robot.visual_model.geometryObjects) == 5  # the base visual dropped, the rest kept


@pytest.mark.parametrize("jtype", ["floating", "planar"])
def test_floating_or_planar_joint_on_the_chain_is_refused_and_a_base_below_it_runs(tmp_path, jtype):
    p = write(
        tmp_path,
        GOOD.replace('<joint name="joint1" type="revolute">', f'<joint name="joint1" type="{jtype}">'),
    )
    with pytest.raises(URDFError, match=r"joint 'joint1' on the chain to 'ee' has \d degrees of freedom.*--base LINK"):
        nrftc.load_robot(p, ee_frame="ee")
    robot = nrftc.load_robot(p, ee_frame="ee", base="link1", task=["x"])
    assert robot.joint_names == ["joint2"] and robot.off_chain == ("joint1",)


def test_unknown_joint_type(tmp_path):
    p = write(tmp_path, GOOD.replace('name="joint1" type="revolute"', 'name="joint1" type="hinge"'))
    with pytest.raises(URDFError, match=r"joint 'joint1' has type 'hinge'"):
        nrftc.load_robot(p, ee_frame="ee")


def test_entity_expansion_refused(tmp_path):
    bomb = (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;">]>\n'
        + GOOD.split("?>", 1)[1].replace('name="two_link_planar"', 'name="&b;"')
    )
    p = write(tmp_path, bomb)
    with pytest.raises(URDFError, match=r"DOCTYPE/ENTITY declarations are refused"):
        nrftc.load_robot(p, ee_frame="ee")


def test_two_roots(tmp_path):
    p = write(tmp_path, GOOD.replace("</robot>", '<link name="orphan"/></robot>'))
    with pytest.raises(URDFError, match=r"expected one root link, found 2"):
        nrftc.load_robot(p, ee_frame="ee")


def test_massless_moving_joint_refused(tmp_path):
    # a chain whose only moving joint carries no mass has a singular inertia matrix
    text = """<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""
    with pytest.raises(URDFError, match=r"joint-space inertia matrix is singular"):
        nrftc.load_robot(write(tmp_path, text), ee_frame="b")


def test_gravity_and_task_checked():
    with pytest.raises(nrftc.core.exceptions.TaskError, match="gravity"):
        nrftc.load_robot(TWO_LINK, ee_frame="ee", task="xy", gravity=(0, 1))
    with pytest.raises(nrftc.core.exceptions.TaskError, match="has 6 axes but the arm has only 2 joints"):
        nrftc.load_robot(TWO_LINK, ee_frame="ee", task="pose")


def _with_mesh(tmp_path, filename: str) -> Path:
    text = GOOD.replace(
        '<geometry><box size="0.12 0.12 0.04"/></geometry>', f'<geometry><mesh filename="{filename}"/></geometry>'
    )
    return write(tmp_path, text)


def _stl(path: Path) -> Path:
    """A one-triangle ASCII STL."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex 0 0.1 0\n"
        "endloop\nendfacet\nendsolid t\n"
    )
    return path


@pytest.mark.parametrize(
    "filename,why",
    [
        ("package://pkg/../../elsewhere/x.stl", "resolves outside the URDF's folder and the package folders"),
        ("../elsewhere/x.stl", "resolves outside the URDF's folder and the package folders"),
        ("/etc/passwd", "resolves outside the URDF's folder and the package folders"),
        ("file:///etc/hostname", "resolves outside the URDF's folder and the package folders"),
    ],
)
def test_mesh_outside_the_urdf_tree_is_refused_not_opened(tmp_path, filename, why):
    robot_dir = tmp_path / "robot"
    _stl(tmp_path / "elsewhere" / "x.stl")  # exists, but outside robot/
    (robot_dir / "pkg").mkdir(parents=True)
    p = _with_mesh(robot_dir, filename)
    with pytest.raises(URDFError, match=re.escape(f"mesh {filename!r} {why}")) as err:
        nrftc.load_robot(p, ee_frame="ee", task="xy", package_dirs=[robot_dir / "pkg"])
    assert "\n" not in str(err.value) and "--package-path" in str(err.value)


def test_mesh_inside_the_tree_and_ros_layout_load(tmp_path):
    pkg = tmp_path / "my_arm"
    _stl(pkg / "meshes" / "base.stl")
    urdf_dir = pkg / "urdf"
    urdf_dir.mkdir(parents=True)
    for fname in ("../meshes/base.stl", "package://my_arm/meshes/base.stl"):
        p = _with_mesh(urdf_dir, fname)
        with warnings.catch_warnings():
            warnings.simplefilter("error", MeshWarning)
            robot = nrftc.load_robot(p, ee_frame="ee", task="xy", package_dirs=[pkg])
        paths = [g.meshPath for g in robot.visual_model.geometryObjects]
        assert str((pkg / "meshes" / "base.stl").resolve()) in paths


def test_mesh_of_unknown_type_is_dropped(tmp_path):
    (tmp_path / "secret.txt").write_text("not a mesh")
    p = _with_mesh(tmp_path, "secret.txt")
    with pytest.warns(MeshWarning, match=r"type '.txt' is not a mesh type nrftc opens"):
        robot = nrftc.load_robot(p, ee_frame="ee", task="xy")
    assert robot.missing_meshes == ["secret.txt"]


@pytest.mark.parametrize("target", ["/dev/zero", "fifo"])
def test_urdf_that_is_not_a_regular_file_is_refused(tmp_path, target):
    if target == "fifo":
        target = str(tmp_path / "arm.urdf")
        os.mkfifo(target)
    with pytest.raises(URDFError, match="not a regular file"):
        nrftc.load_robot(target)


def test_unreadable_mesh_is_dropped_with_a_message_a_person_can_act_on(tmp_path):
    (tmp_path / "bad.stl").write_bytes(b"\x00garbage" * 10)
    p = _with_mesh(tmp_path, "bad.stl")
    with pytest.warns(MeshWarning, match=r"bad.stl' cannot be read by the mesh loader \(Could not load resource"):
        robot = nrftc.load_robot(p, ee_frame="ee", task="xy")
    assert len(robot.missing_meshes) == 1 and robot.missing_meshes[0].endswith("bad.stl")
    assert len(robot.visual_model.geometryObjects) == 5


def test_a_mesh_is_read_once_per_process_and_again_when_its_file_changes(tmp_path, monkeypatch):
    """The shared mesh loader (loading a robot builds its visual model several times): a second load with the
    file's bytes changed but its modification time kept gets the cached mesh; a newer file is read again."""
    from nrftc.model import meshes

    monkeypatch.setattr(meshes, "_cache", {})
    stl = _stl(tmp_path / "meshes" / "tri.stl")
    p = write(tmp_path, GOOD.replace('<geometry><box size="0.12 0.12 0.04"/></geometry>',
                                     '<geometry><mesh filename="meshes/tri.stl"/></geometry>'))  # fmt: skip

    def vertices() -> int:
        geom = load_models(p).visual_model.geometryObjects
        return int(next(g for g in geom if g.meshPath.endswith("tri.stl")).geometry.num_vertices)

    assert vertices() == 3
    stamp = stl.stat().st_mtime_ns
    quad = "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 0.1 0\nvertex 0.1 0.1 0\nendloop\nendfacet\n"
    stl.write_text(stl.read_text().replace("endsolid t", quad + "endsolid t"))
    os.utime(stl, ns=(stamp, stamp))
    assert vertices() == 3  # the same file as far as the cache can tell: not read again
    os.utime(stl, ns=(stamp + 2_000_000_000, stamp + 2_000_000_000))
    assert vertices() == 4  # a newer file: read again (4 distinct vertices)
    stamp += 2_000_000_000
    stl.write_text(stl.read_text().replace(quad, ""))
    os.utime(stl, ns=(stamp, stamp))
    assert vertices() == 4  # cached
    monkeypatch.setattr(meshes, "MESH_CACHE_FILES", 0)  # past the bound: a fresh loader reads every file
    assert vertices() == 3

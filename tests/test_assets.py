"""The committed URDFs and meshes: generated, up to date, and kinematically equal to the core."""

from __future__ import annotations

import importlib.util
import math
import re
import sys
import xml.etree.ElementTree as ET
from functools import partial
from pathlib import Path

import mujoco
import numpy as np
import pybullet
import pytest
import trimesh
import yourdfpy

from kinematics.conventions import M_PER_MM
from kinematics.coupled_finger import CoupledFingerParams, forward_kinematics
from kinematics.export import COUPLED_FINGER_SERVO, DENSITY_KG_PER_M3

REPO = Path(__file__).resolve().parent.parent


def _load_build_assets():
    path = REPO / "assets" / "build_assets.py"
    spec = importlib.util.spec_from_file_location("build_assets", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["build_assets"] = module
    spec.loader.exec_module(module)
    return module


build_assets = _load_build_assets()
SETS = {"table_i": CoupledFingerParams(), "table_ii": CoupledFingerParams.table_ii()}


def _load(set_name: str) -> yourdfpy.URDF:
    path = build_assets.coupled_finger_urdf_path(set_name)
    return yourdfpy.URDF.load(
        str(path),
        build_scene_graph=True,
        load_meshes=True,
        filename_handler=partial(yourdfpy.filename_handler_magic, dir=str(path.parent)),
    )


def test_committed_assets_equal_what_the_generator_writes(tmp_path: Path) -> None:
    build_assets.write_all(tmp_path)
    assert build_assets.differing_files(tmp_path, REPO / "assets") == []
    assert build_assets.main(["--check"]) == 0


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_urdf_fingertip_is_where_forward_kinematics_puts_it(set_name: str) -> None:
    params = SETS[set_name]
    urdf = _load(set_name)
    # The mimic joint carries q3 = kq q2: only q0, q1, q2 are actuated in the URDF.
    assert [j for j in urdf.actuated_joint_names] == ["q0", "q1", "q2"]
    rng = np.random.default_rng(7)
    low, high = np.asarray(params.lower_limits), np.asarray(params.upper_limits)
    for _ in range(50):
        q = rng.uniform(low, high)
        q[3] = params.kq * q[2]
        urdf.update_cfg(q[:3])
        np.testing.assert_allclose(urdf.cfg, q[:3], atol=0.0)
        tip_m = urdf.get_transform("fingertip", "base_link")[:3, 3]
        np.testing.assert_allclose(tip_m / M_PER_MM, forward_kinematics(q, params), atol=1e-9)
        q3_urdf = urdf.joint_map["q3"]
        assert q3_urdf.mimic.joint == "q2"
        assert q3_urdf.mimic.multiplier == pytest.approx(params.kq, abs=0.0)


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_urdf_limits_are_the_parameter_limits(set_name: str) -> None:
    params = SETS[set_name]
    urdf = _load(set_name)
    for index, name in enumerate(("q0", "q1", "q2", "q3")):
        joint = urdf.joint_map[name]
        assert joint.limit.lower == pytest.approx(params.lower_limits[index], abs=1e-12)
        assert joint.limit.upper == pytest.approx(params.upper_limits[index], abs=1e-12)


def test_every_committed_mesh_is_a_closed_solid() -> None:
    """Every STL under assets/, as committed (read back from the file), is watertight, with
    consistent winding and positive volume: its mass properties are those of a solid."""
    files = sorted((REPO / "assets").rglob("*.stl"))
    assert len(files) == 2 * 5
    for path in files:
        mesh = trimesh.load(path, force="mesh")
        assert mesh.is_watertight, path
        assert mesh.is_winding_consistent, path
        assert mesh.volume > 0.0, path
        # metres: nothing in this finger is larger than 0.2 m
        assert np.all(np.abs(mesh.bounds) < 0.2), path.name


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_meshes_are_the_links_solids(set_name: str) -> None:
    mesh_dir = build_assets.coupled_finger_urdf_path(set_name).parent / "meshes"
    assert {f.stem for f in mesh_dir.glob("*.stl")} == set(build_assets.LINKS)
    for name, mesh in build_assets.coupled_finger_meshes(SETS[set_name]).items():
        assert mesh.is_watertight, name


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_each_phalanx_mesh_spans_its_link_from_joint_to_joint(set_name: str) -> None:
    """A link's mesh (in its own frame) runs from its joint (x = 0) to the next (x = length)."""
    params = SETS[set_name]
    mesh_dir = build_assets.coupled_finger_urdf_path(set_name).parent / "meshes"
    dims = build_assets.DrawingDimensions()
    for name, length, radius in (
        ("proximal", params.l2, dims.phalanx_radius),
        ("intermediate", params.l3, dims.intermediate_radius),
        ("distal", params.l4, dims.tip_radius),
    ):
        bounds = trimesh.load(mesh_dir / f"{name}.stl", force="mesh").bounds / M_PER_MM
        np.testing.assert_allclose(bounds[:, 0], [-radius, length + radius], atol=1e-3)


# --------------------------------------------------------------------------------------------
# What a simulator needs: inertials, collisions, names, limits; loading in MuJoCo and pybullet
# --------------------------------------------------------------------------------------------


def _capsule_mass_properties(radius: float, length: float) -> tuple[float, float, float]:
    """(mass kg, moment about the axis, moment about a transverse axis through the centre),
    kg m^2, of a solid capsule (cylinder of ``length`` plus two hemispheres, metres) of the
    project's density: the closed forms, independent of any mesh."""
    rho = DENSITY_KG_PER_M3
    m_cyl = rho * math.pi * radius**2 * length
    m_hemi = rho * 2.0 / 3.0 * math.pi * radius**3
    axial = m_cyl * radius**2 / 2.0 + 2.0 * (2.0 / 5.0) * m_hemi * radius**2
    # hemisphere: centroid 3r/8 from its flat face; moment about its own centroid 83/320 m r^2
    offset = length / 2.0 + 3.0 * radius / 8.0
    transverse = m_cyl * (length**2 / 12.0 + radius**2 / 4.0) + 2.0 * m_hemi * (
        83.0 / 320.0 * radius**2 + offset**2
    )
    return m_cyl + 2.0 * m_hemi, axial, transverse


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_inertials_are_the_solids_of_the_material(set_name: str) -> None:
    """URDF inertials: positive definite, triangle inequality, and equal to the closed-form
    capsule and cylinder of the drawing sizes within the tessellation error (24 facets around:
    the inscribed 24-gon has 1.14 % less area than the circle and ~2.3 % less polar moment, and
    an inscribed mesh is always lighter); the rotator's equal to the committed hull mesh's."""
    params, dims = SETS[set_name], build_assets.DrawingDimensions()
    urdf = _load(set_name)
    for link in build_assets.LINKS:
        inertial = urdf.link_map[link].inertial
        moments = np.linalg.eigvalsh(inertial.inertia)
        assert inertial.mass > 0.0 and np.all(moments > 0.0), link
        assert moments[0] + moments[1] >= moments[2] * (1 - 1e-12), link
    for name, length, radius in (
        ("proximal", params.l2, dims.phalanx_radius),
        ("intermediate", params.l3, dims.intermediate_radius),
        ("distal", params.l4, dims.tip_radius),
    ):
        inertial = urdf.link_map[name].inertial
        mass, axial, transverse = _capsule_mass_properties(radius * M_PER_MM, length * M_PER_MM)
        assert inertial.mass == pytest.approx(mass, rel=0.015) and inertial.mass < mass, name
        np.testing.assert_allclose(
            inertial.origin[:3, 3], [length * M_PER_MM / 2.0, 0, 0], atol=1e-9
        )
        np.testing.assert_allclose(
            np.diag(inertial.inertia), [axial, transverse, transverse], rtol=0.03
        )
    base = urdf.link_map["base_link"].inertial
    volume = math.pi * (dims.base_radius * M_PER_MM) ** 2 * dims.base_height * M_PER_MM
    assert base.mass == pytest.approx(DENSITY_KG_PER_M3 * volume, rel=0.01)
    hull = trimesh.load(
        build_assets.coupled_finger_urdf_path(set_name).parent / "meshes" / "rotator.stl",
        force="mesh",
    )
    rotator = urdf.link_map["rotator"].inertial
    # (the STL stores single-precision vertices: 1e-6 relative)
    assert rotator.mass == pytest.approx(DENSITY_KG_PER_M3 * hull.volume, rel=1e-6)
    np.testing.assert_allclose(rotator.origin[:3, 3], hull.center_mass, atol=1e-9)


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_names_limits_and_collisions(set_name: str) -> None:
    params, dims = SETS[set_name], build_assets.DrawingDimensions()
    urdf = _load(set_name)
    links = [link.name for link in urdf.robot.links]
    joints = [joint.name for joint in urdf.robot.joints]
    assert len(set(links)) == len(links) and len(set(joints)) == len(joints)
    assert not set(links) & set(joints)  # no joint named like a link (Gazebo needs that)
    for name in ("q0", "q1", "q2", "q3"):
        limit = urdf.joint_map[name].limit
        assert limit.effort == COUPLED_FINGER_SERVO.stall_torque == 4.1
        assert limit.velocity == pytest.approx(46.0 * 2.0 * math.pi / 60.0, abs=0.0)
    # Every solid link collides; a phalanx as its capsule: a cylinder from its joint to the
    # next, and a sphere of the same radius at each end.
    for link in build_assets.LINKS:
        assert urdf.link_map[link].collisions, link
    for name, length, radius in (
        ("proximal", params.l2, dims.phalanx_radius),
        ("intermediate", params.l3, dims.intermediate_radius),
        ("distal", params.l4, dims.tip_radius),
    ):
        cylinder, start, end = urdf.link_map[name].collisions
        assert cylinder.geometry.cylinder.radius == pytest.approx(radius * M_PER_MM, abs=1e-15)
        assert cylinder.geometry.cylinder.length == pytest.approx(length * M_PER_MM, abs=1e-15)
        axis = cylinder.origin[:3, :3] @ [0.0, 0.0, 1.0]  # a URDF cylinder runs along its z
        np.testing.assert_allclose(np.abs(axis), [1.0, 0.0, 0.0], atol=1e-15)
        np.testing.assert_allclose(cylinder.origin[:3, 3], [length * M_PER_MM / 2, 0, 0])
        for sphere, x in ((start, 0.0), (end, length * M_PER_MM)):
            assert sphere.geometry.sphere.radius == pytest.approx(radius * M_PER_MM, abs=1e-15)
            np.testing.assert_allclose(sphere.origin[:3, 3], [x, 0.0, 0.0], atol=1e-15)


def test_mesh_paths_resolve_through_the_ros_package() -> None:
    """package://coupled_finger/<set>/meshes/<link>.stl: the package is assets/coupled_finger
    (package.xml names it so) and every path points at a committed file."""
    package = REPO / "assets" / "coupled_finger"
    root = ET.parse(package / "package.xml").getroot()
    assert root.findtext("name") == package.name == "coupled_finger"
    assert (package / "CMakeLists.txt").is_file()
    for set_name in SETS:
        text = build_assets.coupled_finger_urdf_path(set_name).read_text()
        uris = re.findall(r'filename="([^"]+)"', text)
        assert len(uris) == 6  # five visual meshes, the rotator's collision mesh
        for uri in uris:
            assert uri.startswith("package://coupled_finger/"), uri
            assert (package / uri.removeprefix("package://coupled_finger/")).is_file(), uri


def test_yourdfpy_loads_every_mesh_as_the_app_does() -> None:
    """The app draws these URDFs through yourdfpy (app.coupled_scene.load_coupled_urdf):
    each of the five meshes is found and loaded, none silently dropped."""
    from app.coupled_scene import load_coupled_urdf

    for set_name in SETS:
        urdf = load_coupled_urdf(set_name)
        assert len(urdf.scene.geometry) == 5, set_name
        for geometry in urdf.scene.geometry.values():
            assert geometry.is_watertight


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_mujoco_loads_the_urdf_as_committed(set_name: str) -> None:
    """from_xml_path on the committed file: the fingertip kept (fusestatic off), the five visual
    meshes kept (discardvisual off, meshdir), masses from the inertials; the fingertip body is
    where forward_kinematics puts it at random poses (q3 set to kq q2)."""
    params = SETS[set_name]
    path = build_assets.coupled_finger_urdf_path(set_name)
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    bodies = [model.body(b).name for b in range(model.nbody)]
    assert bodies == ["world", "base_link", "rotator", "proximal", "intermediate", "distal",
                      "fingertip"]  # fmt: skip
    assert model.nmesh == 5
    mesh_geoms = [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert len(mesh_geoms) == 6  # five visual, one collision (the rotator's hull)
    urdf = _load(set_name)
    for link in build_assets.LINKS[1:]:
        assert model.body(link).mass[0] == pytest.approx(urdf.link_map[link].inertial.mass)
    np.testing.assert_allclose(model.jnt_actfrcrange, [[-4.1, 4.1]] * 4)
    # MuJoCo 4 turns <mimic> into a joint equality q3 = kq q2; MuJoCo 3 ignores it.
    if int(mujoco.__version__.split(".")[0]) >= 4:
        assert model.neq == 1
        np.testing.assert_allclose(model.eq_data[0, :2], [0.0, params.kq], atol=1e-15)
    else:
        assert model.neq == 0
    rng = np.random.default_rng(5)
    for _ in range(50):
        q = rng.uniform(params.lower_limits, params.upper_limits)
        q[3] = params.kq * q[2]
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        tip_mm = data.body("fingertip").xpos / M_PER_MM
        np.testing.assert_allclose(tip_mm, forward_kinematics(q, params), atol=1e-9)


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_pybullet_loads_the_urdf_as_committed(set_name: str) -> None:
    """loadURDF on the committed file (package:// resolved by pybullet's search of the URDF's
    parent folders): the meshes, masses and collision shapes, and the fingertip link where
    forward_kinematics puts it (pybullet ignores <mimic>: q3 set to kq q2 by hand)."""
    params = SETS[set_name]
    path = build_assets.coupled_finger_urdf_path(set_name)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        robot = pybullet.loadURDF(
            str(path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )  # fmt: skip
        count = pybullet.getNumJoints(robot, physicsClientId=client)
        info = [pybullet.getJointInfo(robot, j, physicsClientId=client) for j in range(count)]
        names = {i[1].decode(): i[0] for i in info}
        children = [i[12].decode() for i in info]
        assert children == ["rotator", "proximal", "intermediate", "distal", "fingertip"]
        visuals = pybullet.getVisualShapeData(robot, physicsClientId=client)
        files = [Path(v[4].decode()) for v in visuals]
        assert len(files) == 5 and all(f.is_file() for f in files)
        urdf = _load(set_name)
        for index, link in enumerate(children):
            mass = pybullet.getDynamicsInfo(robot, index, physicsClientId=client)[0]
            expected = urdf.link_map[link].inertial.mass
            assert mass == pytest.approx(expected, rel=1e-12, abs=0.0), link
            shapes = pybullet.getCollisionShapeData(robot, index, physicsClientId=client)
            assert len(shapes) == (0 if link == "fingertip" else 1 if link == "rotator" else 3)
        rng = np.random.default_rng(9)
        tip = children.index("fingertip")
        for _ in range(50):
            q = rng.uniform(params.lower_limits, params.upper_limits)
            q[3] = params.kq * q[2]
            for k, name in enumerate(("q0", "q1", "q2", "q3")):
                pybullet.resetJointState(robot, names[name], q[k], physicsClientId=client)
            state = pybullet.getLinkState(
                robot, tip, computeForwardKinematics=True, physicsClientId=client
            )
            tip_mm = np.array(state[4]) / M_PER_MM
            # pybullet keeps link transforms in single precision: ~1e-5 mm here.
            np.testing.assert_allclose(tip_mm, forward_kinematics(q, params), atol=1e-4)
    finally:
        pybullet.disconnect(client)

"""The committed URDFs and meshes: generated, up to date, and kinematically equal to the core."""

from __future__ import annotations

import importlib.util
import sys
from functools import partial
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yourdfpy

from kinematics.conventions import M_PER_MM
from kinematics.coupled_finger import CoupledFingerParams, forward_kinematics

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


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_meshes_are_closed_solids_of_drawing_size(set_name: str) -> None:
    mesh_dir = build_assets.coupled_finger_urdf_path(set_name).parent / "meshes"
    files = sorted(mesh_dir.glob("*.stl"))
    assert {f.stem for f in files} == {"base_link", "rotator", "proximal", "intermediate", "distal"}
    # Closed solids as generated (an STL reload merges the coincident vertices where two parts
    # of one link meet, which trimesh then counts as non-manifold; the files equal the
    # generator's output, see the up-to-date test).
    for name, mesh in build_assets.coupled_finger_meshes(SETS[set_name]).items():
        assert mesh.is_watertight, name
    for path in files:
        mesh = trimesh.load(path, force="mesh")
        # metres: nothing in this finger is larger than 0.2 m
        assert np.all(np.abs(mesh.bounds) < 0.2), path.name


@pytest.mark.parametrize("set_name", sorted(SETS))
def test_each_phalanx_mesh_spans_its_link_from_joint_to_joint(set_name: str) -> None:
    """A link's mesh (in its own frame) runs from its joint (x = 0) to the next (x = length)."""
    params = SETS[set_name]
    mesh_dir = build_assets.coupled_finger_urdf_path(set_name).parent / "meshes"
    dims = build_assets.DrawingDimensions()
    for name, length, radius in (
        ("proximal", params.l2, dims.phalanx_radius),
        ("intermediate", params.l3, dims.phalanx_radius * 0.9),
        ("distal", params.l4, dims.tip_radius),
    ):
        bounds = trimesh.load(mesh_dir / f"{name}.stl", force="mesh").bounds / M_PER_MM
        np.testing.assert_allclose(bounds[:, 0], [-radius, length + radius], atol=1e-3)

"""Generate the coupled finger's URDF package (URDFs, meshes, package.xml) from its parameters.

Run from the repository root::

    python assets/build_assets.py          # rewrites assets/coupled_finger/
    python assets/build_assets.py --check  # exit 1 if the committed files differ from the generator

Every length comes from :class:`kinematics.coupled_finger.CoupledFingerParams` (Table I of
Escorcia-Hernandez et al., or the set that reproduces their Table II): nothing is typed twice.
The URDF is in metres (URDF convention), converted once with
:data:`kinematics.conventions.M_PER_MM`. See ``assets/README.md`` for the provenance of every
number: the drawing-only sizes (:class:`kinematics.export.CoupledFingerDrawing`), the material
(:data:`kinematics.export.DENSITY_KG_PER_M3`) and the motor the joint limits come from
(:data:`kinematics.export.COUPLED_FINGER_SERVO`).

Kinematic structure (matches ``kinematics.coupled_finger.forward_kinematics`` exactly)::

    base_link --q0 (revolute, +z)--> rotator --q1 (revolute, -y, at j1 = (l1h, 0, l1v))-->
      proximal --q2 (revolute, -y, at (l2, 0, 0))--> intermediate --q3 (revolute, -y, at
      (l3, 0, 0), mimic q2 x kq)--> distal --distal_to_fingertip (fixed, (l4, 0, 0))--> fingertip

Joint names are not link names (Gazebo's preserveFixedJoint needs that). There is no massless
link between two solids: SDFormat's URDF converter drops a massless link with everything
below it (an earlier ``j1_offset`` frame link did that), so the offset j1 is q1's origin.

A rotation about -y by q turns the link's +x towards +z, which is the sense of q1, q2, q3 in
the forward kinematics (q1 measured from the horizontal towards +z).

The folder ``assets/coupled_finger/`` is a ROS package named ``coupled_finger`` (package.xml,
CMakeLists.txt); the meshes are referenced as ``package://coupled_finger/<set>/meshes/<link>.stl``,
which RViz and Gazebo resolve through the package, pybullet and yourdfpy by searching the
URDF's parent folders, and MuJoCo through the ``<mujoco><compiler strippath meshdir/>`` block.
"""

from __future__ import annotations

import argparse
import filecmp
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import trimesh

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:  # allow `python assets/build_assets.py` without installing
    sys.path.insert(0, str(REPO))

from app.hand_meshes import segment_capsule  # noqa: E402
from kinematics.conventions import M_PER_MM  # noqa: E402
from kinematics.coupled_finger import CoupledFingerParams  # noqa: E402
from kinematics.export import (  # noqa: E402
    COUPLED_FINGER_SERVO,
    DENSITY_KG_PER_M3,
    MATERIAL,
    CoupledFingerDrawing,
)

ASSETS = REPO / "assets"
PACKAGE = "coupled_finger"
PACKAGE_DIR = ASSETS / PACKAGE

#: The parameter sets shipped as URDFs, by folder name under ``assets/coupled_finger/``.
PARAMETER_SETS: dict[str, CoupledFingerParams] = {
    "table_i": CoupledFingerParams(),
    "table_ii": CoupledFingerParams.table_ii(),
}

#: The drawing sizes (mm), defined once in :class:`kinematics.export.CoupledFingerDrawing`.
DrawingDimensions = CoupledFingerDrawing

#: Links with geometry, in URDF order.
LINKS = ("base_link", "rotator", "proximal", "intermediate", "distal")

LINK_COLOURS: dict[str, tuple[float, float, float, float]] = {
    "base_link": (0.35, 0.37, 0.40, 1.0),
    "rotator": (0.55, 0.57, 0.60, 1.0),
    "proximal": (0.20, 0.45, 0.80, 1.0),
    "intermediate": (0.25, 0.60, 0.85, 1.0),
    "distal": (0.35, 0.75, 0.90, 1.0),
}

#: Facets around a capsule (the app's helper's ``count``).
CAPSULE_COUNT = 24


def _segment_capsule(start: np.ndarray, end: np.ndarray, radius: float) -> trimesh.Trimesh:
    """A capsule (mm) from ``start`` to ``end``, both (3,) mm (the app's mesh helper)."""
    return segment_capsule(start, end, radius, count=CAPSULE_COUNT)


def _phalanges(params: CoupledFingerParams, dims: CoupledFingerDrawing):
    """(link, length mm, radius mm) of the three phalanges: each a capsule along its +x."""
    return (
        ("proximal", params.l2, dims.phalanx_radius),
        ("intermediate", params.l3, dims.intermediate_radius),
        ("distal", params.l4, dims.tip_radius),
    )


def coupled_finger_meshes(
    params: CoupledFingerParams, dims: CoupledFingerDrawing | None = None
) -> dict[str, trimesh.Trimesh]:
    """One watertight mesh per link, each in its own link frame, in metres.

    The phalanges are capsules; the base a disc; the rotator, which carries the offset from j0
    to j1 (a vertical post, then a horizontal arm), is the convex hull of those two capsules:
    one closed solid (the two capsules overlap, so their plain concatenation is not watertight),
    and the shape a simulator collides with anyway for a mesh.

    Returns:
        ``{link name: trimesh.Trimesh}`` for base_link, rotator, proximal, intermediate, distal.
    """
    dims = CoupledFingerDrawing() if dims is None else dims
    origin = np.zeros(3)
    base = trimesh.creation.cylinder(radius=dims.base_radius, height=dims.base_height)
    base.apply_translation([0.0, 0.0, -dims.base_height / 2.0])
    top = np.array([0.0, 0.0, params.l1v])
    parts = [_segment_capsule(origin, top, dims.phalanx_radius)]
    if params.l1h > 0.0:
        parts.append(
            _segment_capsule(top, np.array([params.l1h, 0.0, params.l1v]), dims.phalanx_radius)
        )
    rotator = trimesh.util.concatenate([p for p in parts if p is not None]).convex_hull
    meshes = {"base_link": base, "rotator": rotator}
    for name, length, radius in _phalanges(params, dims):
        meshes[name] = _segment_capsule(origin, np.array([length, 0.0, 0.0]), radius)
    for mesh in meshes.values():
        mesh.apply_scale(M_PER_MM)
    return meshes


def _m(value_mm: float) -> str:
    """A length in mm written as metres with enough digits to round-trip."""
    return repr(float(value_mm) * M_PER_MM)


def _num(value: float) -> str:
    value = float(value)
    return "0" if value == 0.0 else repr(value)


def _limit(name: str, limits: tuple[float, float]) -> str:
    effort = COUPLED_FINGER_SERVO.stall_torque
    velocity = COUPLED_FINGER_SERVO.no_load_speed
    return (
        f'    <limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="{effort!r}" '
        f'velocity="{velocity!r}"/>'
        f"  <!-- {name}: [{math.degrees(limits[0]):g}, {math.degrees(limits[1]):g}] deg -->"
    )


def _inertial(mesh: trimesh.Trimesh) -> list[str]:
    """The ``<inertial>`` of a watertight mesh (m) of density DENSITY_KG_PER_M3: mass (kg),
    centre of mass and inertia tensor about it (kg m^2) in the link frame (trimesh)."""
    solid = mesh.copy()
    solid.density = DENSITY_KG_PER_M3
    # Entries at rounding level (a symmetric solid's zero products of inertia come out as
    # ~1e-23 kg m^2) are written as 0: below 1e-12 m for the centre, 1e-9 of the largest moment.
    com = np.where(np.abs(solid.center_mass) < 1e-12, 0.0, solid.center_mass)
    inertia = solid.moment_inertia
    inertia = np.where(np.abs(inertia) < 1e-9 * np.abs(inertia).max(), 0.0, inertia)
    return [
        "    <inertial>",
        f'      <origin xyz="{_num(com[0])} {_num(com[1])} {_num(com[2])}" rpy="0 0 0"/>',
        f'      <mass value="{_num(solid.mass)}"/>',
        f'      <inertia ixx="{_num(inertia[0, 0])}" ixy="{_num(inertia[0, 1])}" '
        f'ixz="{_num(inertia[0, 2])}" iyy="{_num(inertia[1, 1])}" iyz="{_num(inertia[1, 2])}" '
        f'izz="{_num(inertia[2, 2])}"/>',
        "    </inertial>",
    ]


def _collision(
    name: str, params: CoupledFingerParams, dims: CoupledFingerDrawing, set_name: str
) -> list[str]:
    """Collision geometry in the link frame: primitives where the link is one (a phalanx's
    capsule as URDF has no capsule: its cylinder and its two end spheres, which make exactly the
    capsule; the base's cylinder), the mesh otherwise (the rotator's hull)."""

    count = iter(range(3))

    def block(geometry: str, xyz: str = "0 0 0", rpy: str = "0 0 0") -> list[str]:
        return [
            f'    <collision name="{name}_collision_{next(count)}">',
            f'      <origin xyz="{xyz}" rpy="{rpy}"/>',
            f"      <geometry>{geometry}</geometry>",
            "    </collision>",
        ]

    if name == "base_link":
        return block(
            f'<cylinder radius="{_m(dims.base_radius)}" length="{_m(dims.base_height)}"/>',
            xyz=f"0 0 {_m(-dims.base_height / 2.0)}",
        )
    if name == "rotator":
        return block(f'<mesh filename="{_mesh_uri(set_name, name)}"/>')
    length, radius = {n: (ln, r) for n, ln, r in _phalanges(params, dims)}[name]
    return (
        block(
            f'<cylinder radius="{_m(radius)}" length="{_m(length)}"/>',
            xyz=f"{_m(length / 2.0)} 0 0",
            rpy=f"0 {math.pi / 2.0!r} 0",
        )
        + block(f'<sphere radius="{_m(radius)}"/>')
        + block(f'<sphere radius="{_m(radius)}"/>', xyz=f"{_m(length)} 0 0")
    )


def _mesh_uri(set_name: str, link: str) -> str:
    """``package://coupled_finger/<set>/meshes/<link>.stl``."""
    return f"package://{PACKAGE}/{set_name}/meshes/{link}.stl"


def coupled_finger_urdf(
    params: CoupledFingerParams,
    robot_name: str,
    set_name: str = "table_i",
    meshes: dict[str, trimesh.Trimesh] | None = None,
) -> str:
    """The URDF text (metres, radians) for ``params``; meshes are
    ``package://coupled_finger/<set_name>/meshes/<link>.stl``; inertials from ``meshes``
    (default: :func:`coupled_finger_meshes`)."""
    dims = CoupledFingerDrawing()
    meshes = coupled_finger_meshes(params, dims) if meshes is None else meshes

    def link(name: str) -> str:
        r, g, b, a = LINK_COLOURS[name]
        lines = [f'  <link name="{name}">', *_inertial(meshes[name])]
        lines += [
            f'    <visual name="{name}_visual">',
            f'      <geometry><mesh filename="{_mesh_uri(set_name, name)}"/></geometry>',
            f'      <material name="{name}_colour"><color rgba="{r} {g} {b} {a}"/></material>',
            "    </visual>",
            *_collision(name, params, dims, set_name),
            "  </link>",
        ]
        return "\n".join(lines)

    minus_y = '    <axis xyz="0 -1 0"/>'
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by assets/build_assets.py from kinematics.coupled_finger."
        "CoupledFingerParams; do not edit by hand. Lengths in metres, masses in kg "
        f"({MATERIAL}, {DENSITY_KG_PER_M3:g} kg/m^3); joint effort and velocity: "
        f"{COUPLED_FINGER_SERVO.name}. -->",
        f'<robot name="{robot_name}">',
        "  <!-- MuJoCo: keep the massless fingertip frame as a body, keep the",
        "       visual meshes, find the meshes beside this file (package:// stripped). MuJoCo 3.x",
        "       ignores <mimic> (4.x makes it a joint equality): set q3 = kq q2 yourself there,",
        "       or use python -m kinematics.export coupled-mjcf. -->",
        "  <mujoco>",
        '    <compiler meshdir="meshes/" strippath="true" fusestatic="false" '
        'discardvisual="false"/>',
        "  </mujoco>",
        link("base_link"),
        link("rotator"),
        link("proximal"),
        link("intermediate"),
        link("distal"),
        _frame_link("fingertip"),
        '  <joint name="q0" type="revolute">',
        '    <parent link="base_link"/>',
        '    <child link="rotator"/>',
        '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '    <axis xyz="0 0 1"/>',
        _limit("q0", params.q0_limits),
        "  </joint>",
        '  <joint name="q1" type="revolute">',
        '    <parent link="rotator"/>',
        '    <child link="proximal"/>',
        f'    <origin xyz="{_m(params.l1h)} 0 {_m(params.l1v)}" rpy="0 0 0"/>',
        minus_y,
        _limit("q1", params.q1_limits),
        "  </joint>",
        '  <joint name="q2" type="revolute">',
        '    <parent link="proximal"/>',
        '    <child link="intermediate"/>',
        f'    <origin xyz="{_m(params.l2)} 0 0" rpy="0 0 0"/>',
        minus_y,
        _limit("q2", params.q2_limits),
        "  </joint>",
        '  <joint name="q3" type="revolute">',
        '    <parent link="intermediate"/>',
        '    <child link="distal"/>',
        f'    <origin xyz="{_m(params.l3)} 0 0" rpy="0 0 0"/>',
        minus_y,
        _limit("q3", params.q3_limits),
        f'    <mimic joint="q2" multiplier="{params.kq!r}" offset="0"/>'
        "  <!-- q3 = kq q2, the mechanical coupling -->",
        "  </joint>",
        '  <joint name="distal_to_fingertip" type="fixed">',
        '    <parent link="distal"/>',
        '    <child link="fingertip"/>',
        f'    <origin xyz="{_m(params.l4)} 0 0" rpy="0 0 0"/>',
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(lines)


def _frame_link(name: str) -> str:
    """A link that is only a frame: an explicit zero inertial (pybullet gives a link without
    <inertial> a mass of 1 kg; MuJoCo keeps a massless body welded to its parent)."""
    return (
        f'  <link name="{name}">  <!-- a frame: no solid, no mass -->\n'
        "    <inertial>\n"
        '      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        '      <mass value="0"/>\n'
        '      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>\n'
        "    </inertial>\n"
        "  </link>"
    )


PACKAGE_XML = f"""<?xml version="1.0"?>
<!-- Generated by assets/build_assets.py; do not edit by hand. -->
<package format="3">
  <name>{PACKAGE}</name>
  <version>0.1.0</version>
  <description>URDFs and meshes of the Escorcia-Hernandez coupled 3R finger (fingerviz): Table I
    (table_i/) and the set that reproduces Table II (table_ii/).</description>
  <maintainer email="fingerviz@example.invalid">fingerviz</maintainer>
  <license>MIT</license>
  <buildtool_depend condition="$ROS_VERSION == 1">catkin</buildtool_depend>
  <buildtool_depend condition="$ROS_VERSION == 2">ament_cmake</buildtool_depend>
  <export>
    <build_type condition="$ROS_VERSION == 1">catkin</build_type>
    <build_type condition="$ROS_VERSION == 2">ament_cmake</build_type>
  </export>
</package>
"""

CMAKELISTS = f"""# Generated by assets/build_assets.py; do not edit by hand.
# A description-only package: installs the URDFs and meshes under share/{PACKAGE}.
cmake_minimum_required(VERSION 3.8)
project({PACKAGE} NONE)
if("$ENV{{ROS_VERSION}}" STREQUAL "1")
  find_package(catkin REQUIRED)
  catkin_package()
  install(DIRECTORY table_i table_ii DESTINATION ${{CATKIN_PACKAGE_SHARE_DESTINATION}})
else()
  find_package(ament_cmake REQUIRED)
  install(DIRECTORY table_i table_ii DESTINATION share/${{PROJECT_NAME}})
  ament_package()
endif()
"""


def write_coupled_finger(
    params: CoupledFingerParams, out_dir: Path, robot_name: str, set_name: str | None = None
) -> Path:
    """Write ``<out_dir>/coupled_finger.urdf`` and ``<out_dir>/meshes/*.stl``; return the URDF.

    ``set_name`` (the folder under the package, default ``out_dir.name``) goes into the
    ``package://`` mesh paths.
    """
    set_name = out_dir.name if set_name is None else set_name
    mesh_dir = out_dir / "meshes"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    meshes = coupled_finger_meshes(params)
    for name, mesh in meshes.items():
        (mesh_dir / f"{name}.stl").write_bytes(trimesh.exchange.stl.export_stl(mesh))
    urdf_path = out_dir / "coupled_finger.urdf"
    urdf_path.write_text(coupled_finger_urdf(params, robot_name, set_name, meshes))
    return urdf_path


def coupled_finger_urdf_path(set_name: str = "table_i") -> Path:
    """Path of the committed URDF for one of :data:`PARAMETER_SETS`."""
    if set_name not in PARAMETER_SETS:
        raise ValueError(f"set_name must be one of {sorted(PARAMETER_SETS)}; got {set_name!r}")
    return PACKAGE_DIR / set_name / "coupled_finger.urdf"


def write_all(root: Path) -> list[Path]:
    """Write the package under ``root/coupled_finger/``; return the URDF paths."""
    package = root / PACKAGE
    package.mkdir(parents=True, exist_ok=True)
    (package / "package.xml").write_text(PACKAGE_XML)
    (package / "CMakeLists.txt").write_text(CMAKELISTS)
    return [
        write_coupled_finger(params, package / name, f"coupled_finger_{name}", name)
        for name, params in PARAMETER_SETS.items()
    ]


def differing_files(root_a: Path, root_b: Path) -> list[str]:
    """Relative paths under ``coupled_finger/`` that differ between two asset trees (either
    side's files: a file missing from one side differs)."""
    differing = set()
    for root, other in ((root_a, root_b), (root_b, root_a)):
        for path in sorted((root / PACKAGE).rglob("*")):
            if path.is_dir():
                continue
            relative = path.relative_to(root)
            twin = other / relative
            if not twin.exists() or not filecmp.cmp(path, twin, shallow=False):
                differing.add(str(relative))
    return sorted(differing)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    args = parser.parse_args(argv)
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            write_all(Path(tmp))
            stale = differing_files(Path(tmp), ASSETS)
        if stale:
            print("stale assets (run python assets/build_assets.py):", *stale, sep="\n  ")
            return 1
        print("assets are up to date")
        return 0
    for path in write_all(ASSETS):
        print(f"wrote {path.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

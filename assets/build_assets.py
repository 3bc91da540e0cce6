"""Generate the coupled finger's URDF and meshes from its parameters (trimesh).

Run from the repository root::

    python assets/build_assets.py          # rewrites assets/coupled_finger/{table_i,table_ii}/
    python assets/build_assets.py --check  # exit 1 if the committed files differ from the generator

Every length comes from :class:`kinematics.coupled_finger.CoupledFingerParams` (Table I of
Escorcia-Hernandez et al., or the set that reproduces their Table II): nothing is typed twice.
The URDF is in metres (URDF convention), converted once with
:data:`kinematics.conventions.M_PER_MM`. See ``assets/README.md`` for the provenance of every
number and the drawing-only dimensions (link radii, base size) that no paper gives.

Kinematic structure (matches ``kinematics.coupled_finger.forward_kinematics`` exactly)::

    base_link --q0 (revolute, +z)--> rotator --fixed (l1h, 0, l1v)--> j1_offset
      --q1 (revolute, -y)--> proximal --(l2, 0, 0)-- q2 (revolute, -y) --> intermediate
      --(l3, 0, 0)-- q3 (revolute, -y, mimic q2 x kq) --> distal --fixed (l4, 0, 0)--> fingertip

A rotation about -y by q turns the link's +x towards +z, which is the sense of q1, q2, q3 in
the forward kinematics (q1 measured from the horizontal towards +z).
"""

from __future__ import annotations

import argparse
import filecmp
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:  # allow `python assets/build_assets.py` without installing
    sys.path.insert(0, str(REPO))

from app.hand_meshes import segment_capsule  # noqa: E402
from kinematics.conventions import M_PER_MM  # noqa: E402
from kinematics.coupled_finger import CoupledFingerParams  # noqa: E402

ASSETS = REPO / "assets"

#: The parameter sets shipped as URDFs, by folder name under ``assets/coupled_finger/``.
PARAMETER_SETS: dict[str, CoupledFingerParams] = {
    "table_i": CoupledFingerParams(),
    "table_ii": CoupledFingerParams.table_ii(),
}


@dataclass(frozen=True)
class DrawingDimensions:
    """Sizes used only for drawing (mm); no paper gives them, they change no kinematics."""

    phalanx_radius: float = 6.0
    base_radius: float = 14.0
    base_height: float = 8.0
    joint_radius: float = 7.0
    tip_radius: float = 5.0


LINK_COLOURS: dict[str, tuple[float, float, float, float]] = {
    "base_link": (0.35, 0.37, 0.40, 1.0),
    "rotator": (0.55, 0.57, 0.60, 1.0),
    "proximal": (0.20, 0.45, 0.80, 1.0),
    "intermediate": (0.25, 0.60, 0.85, 1.0),
    "distal": (0.35, 0.75, 0.90, 1.0),
}


def _segment_capsule(start: np.ndarray, end: np.ndarray, radius: float) -> trimesh.Trimesh:
    """A capsule (mm) from ``start`` to ``end``, both (3,) mm (the app's mesh helper)."""
    return segment_capsule(start, end, radius, count=24)


def coupled_finger_meshes(
    params: CoupledFingerParams, dims: DrawingDimensions = DrawingDimensions()
) -> dict[str, trimesh.Trimesh]:
    """One mesh per link, each in its own link frame, in metres.

    Returns:
        ``{link name: trimesh.Trimesh}`` for base_link, rotator, proximal, intermediate, distal.
    """
    origin = np.zeros(3)
    base = trimesh.creation.cylinder(radius=dims.base_radius, height=dims.base_height)
    base.apply_translation([0.0, 0.0, -dims.base_height / 2.0])
    # The rotator carries the offset from j0 to j1: a vertical post then a horizontal arm.
    j1 = np.array([params.l1h, 0.0, params.l1v])
    rotator = trimesh.util.concatenate(
        [
            _segment_capsule(origin, np.array([0.0, 0.0, params.l1v]), dims.phalanx_radius),
            _segment_capsule(np.array([0.0, 0.0, params.l1v]), j1, dims.phalanx_radius),
        ]
    )
    meshes = {
        "base_link": base,
        "rotator": rotator,
        "proximal": _segment_capsule(origin, np.array([params.l2, 0, 0.0]), dims.phalanx_radius),
        "intermediate": _segment_capsule(
            origin, np.array([params.l3, 0, 0.0]), dims.phalanx_radius * 0.9
        ),
        "distal": _segment_capsule(origin, np.array([params.l4, 0, 0.0]), dims.tip_radius),
    }
    for mesh in meshes.values():
        mesh.apply_scale(M_PER_MM)
    return meshes


def _m(value_mm: float) -> str:
    """A length in mm written as metres with enough digits to round-trip."""
    return repr(float(value_mm) * M_PER_MM)


def _limit(name: str, limits: tuple[float, float]) -> str:
    return (
        f'    <limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="1.0" velocity="3.0"/>'
        f"  <!-- {name}: [{math.degrees(limits[0]):g}, {math.degrees(limits[1]):g}] deg -->"
    )


def coupled_finger_urdf(params: CoupledFingerParams, robot_name: str) -> str:
    """The URDF text (metres, radians) for ``params``; meshes are ``meshes/<link>.stl``."""

    def link(name: str) -> str:
        r, g, b, a = LINK_COLOURS[name]
        return (
            f'  <link name="{name}">\n'
            f"    <visual>\n"
            f'      <geometry><mesh filename="meshes/{name}.stl"/></geometry>\n'
            f'      <material name="{name}_colour"><color rgba="{r} {g} {b} {a}"/></material>\n'
            f"    </visual>\n"
            f"  </link>"
        )

    minus_y = '    <axis xyz="0 -1 0"/>'
    lines = [
        '<?xml version="1.0"?>',
        "<!-- Generated by assets/build_assets.py from kinematics.coupled_finger."
        "CoupledFingerParams; do not edit by hand. Lengths in metres. -->",
        f'<robot name="{robot_name}">',
        link("base_link"),
        link("rotator"),
        '  <link name="j1_offset"/>',
        link("proximal"),
        link("intermediate"),
        link("distal"),
        '  <link name="fingertip"/>',
        '  <joint name="q0" type="revolute">',
        '    <parent link="base_link"/>',
        '    <child link="rotator"/>',
        '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '    <axis xyz="0 0 1"/>',
        _limit("q0", params.q0_limits),
        "  </joint>",
        '  <joint name="j1_offset" type="fixed">',
        '    <parent link="rotator"/>',
        '    <child link="j1_offset"/>',
        f'    <origin xyz="{_m(params.l1h)} 0 {_m(params.l1v)}" rpy="0 0 0"/>',
        "  </joint>",
        '  <joint name="q1" type="revolute">',
        '    <parent link="j1_offset"/>',
        '    <child link="proximal"/>',
        '    <origin xyz="0 0 0" rpy="0 0 0"/>',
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
        '  <joint name="fingertip" type="fixed">',
        '    <parent link="distal"/>',
        '    <child link="fingertip"/>',
        f'    <origin xyz="{_m(params.l4)} 0 0" rpy="0 0 0"/>',
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(lines)


def write_coupled_finger(params: CoupledFingerParams, out_dir: Path, robot_name: str) -> Path:
    """Write ``<out_dir>/coupled_finger.urdf`` and ``<out_dir>/meshes/*.stl``; return the URDF."""
    mesh_dir = out_dir / "meshes"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    for name, mesh in coupled_finger_meshes(params).items():
        (mesh_dir / f"{name}.stl").write_bytes(trimesh.exchange.stl.export_stl(mesh))
    urdf_path = out_dir / "coupled_finger.urdf"
    urdf_path.write_text(coupled_finger_urdf(params, robot_name))
    return urdf_path


def coupled_finger_urdf_path(set_name: str = "table_i") -> Path:
    """Path of the committed URDF for one of :data:`PARAMETER_SETS`."""
    if set_name not in PARAMETER_SETS:
        raise ValueError(f"set_name must be one of {sorted(PARAMETER_SETS)}; got {set_name!r}")
    return ASSETS / "coupled_finger" / set_name / "coupled_finger.urdf"


def write_all(root: Path) -> list[Path]:
    """Write every parameter set under ``root/coupled_finger/``; return the URDF paths."""
    return [
        write_coupled_finger(params, root / "coupled_finger" / name, f"coupled_finger_{name}")
        for name, params in PARAMETER_SETS.items()
    ]


def differing_files(root_a: Path, root_b: Path) -> list[str]:
    """Relative paths under ``coupled_finger/`` whose bytes differ between two asset trees."""
    differing = []
    for path_a in sorted((root_a / "coupled_finger").rglob("*")):
        if path_a.is_dir():
            continue
        relative = path_a.relative_to(root_a)
        path_b = root_b / relative
        if not path_b.exists() or not filecmp.cmp(path_a, path_b, shallow=False):
            differing.append(str(relative))
    return differing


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

"""Meshes of the spatial finger's rigid links and of the palm, generated with trimesh.

One mesh per rigid link of :data:`kinematics.spherical_finger.LINK_NAMES`, in that link's own
frame (the frame :func:`kinematics.spherical_finger.finger_geometry` returns for it), so a pose
change only moves the link's scene node; a design change regenerates the vertices. Link
outlines follow the named points each link carries (capsules between them); the sizes below are
drawing-only (no paper gives them) and change no kinematics. Vertices are in mm here; the scene
converts them to metres in one place (:mod:`app.units`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from kinematics.spherical_finger import LINK_NAMES, POINT_NAMES, FingerGeometry

#: Which force f_i (0-based) each phalanx link carries: S1 on crank 1, S2 on crank 2 (the two
#: alpha-links of the spherical mechanism), S3 on the intermediate, S4 on the distal phalanx.
FORCE_LINKS: dict[str, int] = {"crank_1": 0, "crank_2": 1, "intermediate": 2, "distal": 3}

#: Links that make up the transmission (five-bar, RSSR, actuator): drawn thin, toggled together.
TRANSMISSION_LINKS: tuple[str, ...] = (
    "lever",
    "five_bar_coupler",
    "rocker",
    "rssr_rod",
    "actuator_cylinder",
    "actuator_rod",
)


@dataclass(frozen=True)
class LinkDrawing:
    """Drawing sizes (mm): no paper gives them; they change no kinematics."""

    phalanx_radius: float = 4.5
    crank_radius: float = 4.0
    structure_radius: float = 3.0
    transmission_radius: float = 1.3
    actuator_radius: float = 2.4
    hub_radius: float = 3.5
    patch_radius: float = 4.2


#: The segments (point, point, radius field) drawn for each link; hubs are spheres at points.
LINK_SEGMENTS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "palm": (("P11", "P1", "structure_radius"),),
    "proximal": (("O2", "O5", "structure_radius"),),
    "crank_1": (("O2", "O3", "crank_radius"),),
    "crank_2": (("O5", "O4", "crank_radius"),),
    "coupler": (("O3", "O4", "structure_radius"),),
    "intermediate": (("O6", "O7", "phalanx_radius"),),
    "distal": (("O7", "tip", "phalanx_radius"), ("O7", "P8", "transmission_radius")),
    "cross_1": (),
    "cross_6": (),
    "lever": (("P2", "P3", "transmission_radius"), ("P2", "P9", "transmission_radius")),
    "five_bar_coupler": (("P3", "P4", "transmission_radius"),),
    "rocker": (("P5", "P4", "transmission_radius"), ("P5", "P7", "transmission_radius")),
    "rssr_rod": (("P7", "P8", "transmission_radius"),),
    "actuator_cylinder": (("P11", "P10", "actuator_radius"),),
    "actuator_rod": (("P9", "P10", "transmission_radius"),),
}
LINK_HUBS: dict[str, tuple[str, ...]] = {
    "cross_1": ("P1",),
    "cross_6": ("P6",),
    "proximal": ("P1",),
    "distal": ("tip",),
}


def segment_capsule(
    start: np.ndarray, end: np.ndarray, radius: float, count: int = 12
) -> trimesh.Trimesh | None:
    """A capsule (mm) from ``start`` to ``end`` ((3,) mm each); None for a degenerate segment.

    The one capsule of the project's meshes (the coupled finger's asset generator uses it too).
    """
    vector = end - start
    length = float(np.linalg.norm(vector))
    if length < 1e-6:
        return None
    capsule = trimesh.creation.capsule(height=length, radius=radius, count=[count, count])
    # Make it run from z = 0 to z = height whatever trimesh's own placement (5.x centres it).
    capsule.apply_translation([0.0, 0.0, -radius - float(capsule.bounds[0][2])])
    capsule.apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], vector / length))
    capsule.apply_translation(start)
    return capsule


def _sphere(centre: np.ndarray, radius: float) -> trimesh.Trimesh:
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=radius)
    sphere.apply_translation(centre)
    return sphere


def link_meshes(
    home: FingerGeometry, drawing: LinkDrawing = LinkDrawing()
) -> dict[str, trimesh.Trimesh]:
    """One mesh (mm, in the link's frame) per link that has something to draw.

    Args:
        home: the geometry of one pose (batch shape ()) at which every link frame is valid,
            normally home. Link-local coordinates of a link's points are pose-independent, so
            any assembled pose gives the same meshes.
    """
    if home.points.shape != (len(POINT_NAMES), 3):
        raise ValueError(f"home must be one pose; got points of shape {home.points.shape}")
    points = dict(zip(POINT_NAMES, home.points, strict=True))
    meshes: dict[str, trimesh.Trimesh] = {}
    for index, link in enumerate(LINK_NAMES):
        frame = home.link_frames[index]
        to_local = np.linalg.inv(frame)

        def local(name: str, to_local: np.ndarray = to_local) -> np.ndarray:
            return to_local[:3, :3] @ points[name] + to_local[:3, 3]

        parts = []
        for a, b, size in LINK_SEGMENTS.get(link, ()):
            part = segment_capsule(local(a), local(b), getattr(drawing, size))
            if part is not None:
                parts.append(part)
        for name in LINK_HUBS.get(link, ()):
            parts.append(_sphere(local(name), drawing.hub_radius))
        if parts:
            meshes[link] = trimesh.util.concatenate(parts)
    return meshes


def patch_mesh(drawing: LinkDrawing = LinkDrawing()) -> trimesh.Trimesh:
    """The contact patch drawn at each S_i (mm, centred at the origin)."""
    return _sphere(np.zeros(3), drawing.patch_radius)


def palm_mesh(radius_mm: float, thickness_mm: float) -> trimesh.Trimesh:
    """The palm disc (mm, palm frame): ``radius_mm``, from z = -thickness to z = 0 (the palm
    normal is +z, the fingers stand on it)."""
    disc = trimesh.creation.cylinder(radius=radius_mm, height=thickness_mm, sections=64)
    disc.apply_translation([0.0, 0.0, -thickness_mm / 2.0])
    return disc

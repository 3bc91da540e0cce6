"""Meshes of the spatial finger's rigid links and of the palm, generated with trimesh.

One mesh per rigid link of :data:`kinematics.spherical_finger.LINK_NAMES`, in that link's own
frame (the frame :func:`kinematics.spherical_finger.finger_geometry` returns for it), so a pose
change only moves the link's scene node; a design change regenerates the vertices. Link
outlines are the core's surface model, :data:`kinematics.link_shapes.LINK_CAPSULES` (capsules
between named points, spheres at hubs): what is drawn is what the interference check uses.
Vertices are in mm here; the scene converts them to metres in one place (:mod:`app.units`).
"""

from __future__ import annotations

import numpy as np
import trimesh

from kinematics.link_shapes import CONTACT_LINKS, LINK_CAPSULES
from kinematics.link_shapes import TRANSMISSION_LINKS as _TRANSMISSION_LINKS
from kinematics.spherical_finger import LINK_NAMES, POINT_NAMES, FingerGeometry

#: Which force f_i (0-based) each phalanx link carries: S1 on crank 1, S2 on crank 2 (the two
#: alpha-links of the spherical mechanism), S3 on the intermediate, S4 on the distal phalanx.
FORCE_LINKS: dict[str, int] = {link: k for k, link in enumerate(CONTACT_LINKS)}

#: Links that make up the transmission (five-bar, RSSR, actuator): drawn thin, toggled together.
#: (The core's classification, :data:`kinematics.link_shapes.TRANSMISSION_LINKS`.)
TRANSMISSION_LINKS: tuple[str, ...] = _TRANSMISSION_LINKS

#: Radius of the contact patch drawn at each S_i (mm; a marker, not a body).
PATCH_RADIUS_MM = 4.2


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


def link_meshes(home: FingerGeometry) -> dict[str, trimesh.Trimesh]:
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
        for a, b, radius in LINK_CAPSULES.get(link, ()):
            if a == b:  # a joint hub
                parts.append(_sphere(local(a), radius))
                continue
            part = segment_capsule(local(a), local(b), radius)
            if part is not None:
                parts.append(part)
        if parts:
            meshes[link] = trimesh.util.concatenate(parts)
    return meshes


def patch_mesh(radius_mm: float = PATCH_RADIUS_MM) -> trimesh.Trimesh:
    """The contact patch drawn at each S_i (mm, centred at the origin)."""
    return _sphere(np.zeros(3), radius_mm)


def palm_mesh(radius_mm: float, thickness_mm: float) -> trimesh.Trimesh:
    """The palm disc (mm, palm frame): ``radius_mm``, from z = -thickness to z = 0 (the palm
    normal is +z, the fingers stand on it)."""
    disc = trimesh.creation.cylinder(radius=radius_mm, height=thickness_mm, sections=64)
    disc.apply_translation([0.0, 0.0, -thickness_mm / 2.0])
    return disc

"""Meshes of the spatial finger's rigid links and of the palm, generated with trimesh.

One mesh per rigid link of :data:`kinematics.spherical_finger.LINK_NAMES`, in that link's own
frame (the frame :func:`kinematics.spherical_finger.finger_geometry` returns for it), so a pose
change only moves the link's scene node; a design change regenerates the vertices. Link
outlines are the core's surface model, :data:`kinematics.link_shapes.LINK_CAPSULES` (capsules
between named points, spheres at hubs): what is drawn is what the interference check uses.
Vertices are in mm here; the scene converts them to metres in one place (:mod:`app.units`).
"""

from __future__ import annotations

import math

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

#: Tessellation of the drawn shapes. A software-rendered browser (no GPU) spends much of each
#: frame on the hand's triangles: capsules of 8 segments round and icospheres of one subdivision
#: (80 faces) keep the three fingers near 14,000 triangles (about 36,000 at 12 segments and two
#: subdivisions) and look the same at the sizes drawn (a few mm) with smooth shading. What is
#: drawn is still the core's surface model (the interference check uses the exact capsules).
CAPSULE_SEGMENTS = 8
SPHERE_SUBDIVISIONS = 1


def segment_capsule(
    start: np.ndarray, end: np.ndarray, radius: float, count: int = CAPSULE_SEGMENTS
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
    sphere = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=radius)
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


# -- the spherical mechanism drawn as what it is: arcs on the sphere about C ----------------

#: Radius of the tube that draws each spherical link's arc about C (mm). The chord capsules
#: (:data:`kinematics.link_shapes.LINK_CAPSULES`) stay the links' contact surfaces; the arcs are
#: what the links are: pieces of great circles of the sphere of radius R about C.
ARC_RADIUS_MM = 2.2
#: Radius of the drawn joint axes through C (mm), and of the marker at C.
AXIS_RADIUS_MM = 1.0
C_MARKER_RADIUS_MM = 3.2
#: The joint axes are drawn from C to this multiple of R (through each joint, and a little
#: beyond C on the other side: :data:`AXIS_BEHIND`).
AXIS_EXTENT = 1.3
AXIS_BEHIND = 0.25
#: Each spherical link and the two joints its arc joins (the 4R: ground O2O5 and coupler O3O4 of
#: arc eta, cranks O2O3 and O5O4 of arc alpha).
SPHERICAL_ARCS: dict[str, tuple[str, str]] = {
    "proximal": ("O2", "O5"),
    "crank_1": ("O2", "O3"),
    "crank_2": ("O5", "O4"),
    "coupler": ("O3", "O4"),
}
#: The joint axes through C, each drawn in a link that carries it (C and the joint are fixed
#: in it): O2, O5 in the ground (proximal link), O3, O4 in the coupler.
SPHERICAL_AXES: dict[str, tuple[str, ...]] = {"proximal": ("O2", "O5"), "coupler": ("O3", "O4")}


def great_circle_arc(centre: np.ndarray, start: np.ndarray, end: np.ndarray,
                     samples: int = 16) -> np.ndarray:  # fmt: skip
    """``(samples + 1, 3)`` points of the arc about ``centre`` from ``start`` to ``end`` (the
    shorter way, on the sphere through ``start``; mm)."""
    u = np.asarray(start, dtype=float) - centre
    v = np.asarray(end, dtype=float) - centre
    radius = float(np.linalg.norm(u))
    cosine = float(np.dot(u, v) / (radius * np.linalg.norm(v)))
    angle = math.acos(min(max(cosine, -1.0), 1.0))
    w = v - (np.dot(u, v) / radius**2) * u
    norm = float(np.linalg.norm(w))
    w = w / norm * radius if norm > 1e-12 else np.zeros(3)
    t = np.linspace(0.0, angle, samples + 1)[:, None]
    return centre + np.cos(t) * u + np.sin(t) * w


def tube_mesh(path: np.ndarray, radius: float, sides: int = 8,
              capped: bool = True) -> trimesh.Trimesh:  # fmt: skip
    """A tube of ``radius`` (mm) along the polyline ``path`` ((n, 3), n >= 2), with round
    ends (spheres) when ``capped``."""
    path = np.asarray(path, dtype=float)
    tangents = np.gradient(path, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    reference = np.array([0.0, 0.0, 1.0])
    if abs(float(np.dot(tangents[0], reference))) > 0.9:
        reference = np.array([1.0, 0.0, 0.0])
    normal = np.cross(tangents[0], reference)
    normal /= np.linalg.norm(normal)
    rings = []
    angles = np.linspace(0.0, 2.0 * math.pi, sides, endpoint=False)
    for point, tangent in zip(path, tangents, strict=True):
        normal = normal - np.dot(normal, tangent) * tangent  # parallel transport
        normal /= np.linalg.norm(normal)
        binormal = np.cross(tangent, normal)
        rings.append(
            point + radius * (np.cos(angles)[:, None] * normal + np.sin(angles)[:, None] * binormal)
        )
    vertices = np.concatenate(rings)
    faces = []
    for i in range(len(path) - 1):
        for j in range(sides):
            a, b = i * sides + j, i * sides + (j + 1) % sides
            c, d = a + sides, b + sides
            faces += [(a, b, d), (a, d, c)]
    tube = trimesh.Trimesh(vertices=vertices, faces=np.asarray(faces), process=False)
    if not capped:
        return tube
    return trimesh.util.concatenate([tube, _sphere(path[0], radius), _sphere(path[-1], radius)])


def _link_local(home: FingerGeometry, link: str) -> dict[str, np.ndarray]:
    """The named points of ``home`` in ``link``'s own frame."""
    frame = home.link_frames[LINK_NAMES.index(link)]
    to_local = np.linalg.inv(frame)
    return {
        name: to_local[:3, :3] @ point + to_local[:3, 3]
        for name, point in zip(POINT_NAMES, home.points, strict=True)
    }


def spherical_arc_meshes(home: FingerGeometry) -> dict[str, trimesh.Trimesh]:
    """Per spherical link (:data:`SPHERICAL_ARCS`): the tube of its arc about C, in the link's
    own frame (mm; rigid: C and both joints are fixed in the link)."""
    meshes = {}
    for link, (a, b) in SPHERICAL_ARCS.items():
        local = _link_local(home, link)
        meshes[link] = tube_mesh(great_circle_arc(local["C"], local[a], local[b]), ARC_RADIUS_MM)
    return meshes


def spherical_axis_meshes(home: FingerGeometry) -> dict[str, trimesh.Trimesh]:
    """The joint axes through C (:data:`SPHERICAL_AXES`), each a thin rod from just behind C
    out through its joint to :data:`AXIS_EXTENT` R, in the frame of the link that carries it;
    the ground's mesh also marks C with a ball."""
    meshes = {}
    for link, joints in SPHERICAL_AXES.items():
        local = _link_local(home, link)
        centre = local["C"]
        parts = []
        for joint in joints:
            direction = local[joint] - centre
            start = centre - AXIS_BEHIND * direction
            end = centre + AXIS_EXTENT * direction
            parts.append(segment_capsule(start, end, AXIS_RADIUS_MM, count=6))
        if link == "proximal":
            parts.append(_sphere(centre, C_MARKER_RADIUS_MM))
        meshes[link] = trimesh.util.concatenate([p for p in parts if p is not None])
    return meshes

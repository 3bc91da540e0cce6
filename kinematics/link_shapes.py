"""The surface model of the spatial finger's rigid links: capsules between named points.

Every rigid link of :data:`kinematics.spherical_finger.LINK_NAMES` is modelled as a union of
capsules, each the set of points within a radius (mm) of a segment between two named points of
:data:`kinematics.spherical_finger.POINT_NAMES` (a joint hub is a capsule whose two points are the
same: a sphere). The same table is the drawing of the app (``app/hand_meshes.py`` builds its
meshes from it) and the body of the interference check (:mod:`kinematics.interference`), so what
is drawn is what is checked.

No paper gives these sizes. Hamon et al. (2021) give only the lengths (Table 1) and the CAD
impressions of Figure 4, which the text we hold does not contain (the OCR lost the figure), so
the radii are chosen from the lengths and the layout of the mechanism at home (measured from
:func:`kinematics.spherical_finger.finger_geometry`; the reasons are in ``kinematics/README.md``,
section "Link shapes"):

* phalanges (intermediate O6O7, l2 = 41; distal O7-tip, l3 = 38): radius 4.5 mm, a 9 mm thick
  phalanx, about a quarter of its length, the proportion of a robotic finger of this size; the
  transmission's arms, c1 = c2 = 16 mm from the phalanx's axis (P4 on the rocker, P8 on the
  distal phalanx), stay outside it: the RSSR rod and the five-bar coupler pass 10.2 mm clear of
  the intermediate phalanx at home;
* cranks (O2O3, O5O4, the alpha-links carrying S1, S2): 4.0 mm, a little lighter than the
  phalanges; they stand 2 rho = 30.9 mm apart, either side of the finger plane, 6.9 mm clear of
  the phalanx at home;
* structure (palm bracket P11P1, proximal O2O5, coupler O3O4): 3.0 mm, lighter bars that carry
  no contact force;
* transmission (lever, five-bar coupler, rocker, RSSR rod, the distal lever arm O7P8, actuator
  rod): 1.3 mm rods, the thinnest that still read as bodies in the drawing; the five-bar
  coupler's end P3 stands 2.02 mm above the palm face at home, 0.72 mm clear of it; actuator
  cylinder: 2.4 mm;
* joint hubs (the crosses at P1 and P6, the proximal link's hub at P1): spheres of 3.5 mm.

These are today's drawing sizes of the app, kept (the distal phalanx's tip sphere of 3.5 mm
was dropped: it lay inside the phalanx's own 4.5 mm end cap).

Units: mm. Batch dimensions first.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from kinematics._validation import as_float_array
from kinematics.hand import HandPose
from kinematics.spherical_finger import LINK_NAMES, POINT_NAMES, FingerGeometry

__all__ = [
    "ACTUATOR_RADIUS_MM",
    "CONTACT_LINKS",
    "CRANK_RADIUS_MM",
    "HUB_RADIUS_MM",
    "LINK_CAPSULES",
    "PHALANX_RADIUS_MM",
    "STRUCTURE_RADIUS_MM",
    "TRANSMISSION_LINKS",
    "TRANSMISSION_RADIUS_MM",
    "Capsules",
    "finger_capsules",
    "hand_capsules",
    "segment_distance",
]

#: Radius of the intermediate and distal phalanges (mm).
PHALANX_RADIUS_MM: float = 4.5
#: Radius of the two cranks of the spherical 4R (mm).
CRANK_RADIUS_MM: float = 4.0
#: Radius of the palm bracket, the proximal link (ground of the 4R) and the coupler (mm).
STRUCTURE_RADIUS_MM: float = 3.0
#: Radius of the transmission rods (mm).
TRANSMISSION_RADIUS_MM: float = 1.3
#: Radius of the actuator's cylinder (mm).
ACTUATOR_RADIUS_MM: float = 2.4
#: Radius of a joint hub, a sphere at a joint (mm).
HUB_RADIUS_MM: float = 3.5

#: The links that carry the contact points S1..S4, in the order of the forces f1..f4.
CONTACT_LINKS: tuple[str, ...] = ("crank_1", "crank_2", "intermediate", "distal")
#: The transmission: the five-bar (lever, five-bar coupler, rocker), the RSSR rod and the
#: actuator (cylinder and rod). The other links are the finger's structure.
TRANSMISSION_LINKS: tuple[str, ...] = (
    "lever",
    "five_bar_coupler",
    "rocker",
    "rssr_rod",
    "actuator_cylinder",
    "actuator_rod",
)

#: link -> ((point_a, point_b, radius_mm), ...): the capsules of each link, in the link's points
#: (:data:`kinematics.spherical_finger.LINK_POINTS`, and P1 for the palm: the O1 axis lies on it).
#: A capsule with point_a == point_b is a sphere (a joint hub). A link with no entry has no body
#: (none today: every link of LINK_NAMES has at least one capsule).
LINK_CAPSULES: MappingProxyType[str, tuple[tuple[str, str, float], ...]] = MappingProxyType({
    "palm": (("P11", "P1", STRUCTURE_RADIUS_MM),),
    "proximal": (("O2", "O5", STRUCTURE_RADIUS_MM), ("P1", "P1", HUB_RADIUS_MM)),
    "crank_1": (("O2", "O3", CRANK_RADIUS_MM),),
    "crank_2": (("O5", "O4", CRANK_RADIUS_MM),),
    "coupler": (("O3", "O4", STRUCTURE_RADIUS_MM),),
    "intermediate": (("O6", "O7", PHALANX_RADIUS_MM),),
    "distal": (("O7", "tip", PHALANX_RADIUS_MM), ("O7", "P8", TRANSMISSION_RADIUS_MM)),
    "cross_1": (("P1", "P1", HUB_RADIUS_MM),),
    "cross_6": (("P6", "P6", HUB_RADIUS_MM),),
    "lever": (("P2", "P3", TRANSMISSION_RADIUS_MM), ("P2", "P9", TRANSMISSION_RADIUS_MM)),
    "five_bar_coupler": (("P3", "P4", TRANSMISSION_RADIUS_MM),),
    "rocker": (("P5", "P4", TRANSMISSION_RADIUS_MM), ("P5", "P7", TRANSMISSION_RADIUS_MM)),
    "rssr_rod": (("P7", "P8", TRANSMISSION_RADIUS_MM),),
    "actuator_cylinder": (("P11", "P10", ACTUATOR_RADIUS_MM),),
    "actuator_rod": (("P9", "P10", TRANSMISSION_RADIUS_MM),),
})  # fmt: skip


def _table() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Point indices a, b ``(n,)``, radii ``(n,)`` and link indices ``(n,)`` of the table."""
    a, b, radius, link = [], [], [], []
    for index, name in enumerate(LINK_NAMES):
        for point_a, point_b, r in LINK_CAPSULES.get(name, ()):
            a.append(POINT_NAMES.index(point_a))
            b.append(POINT_NAMES.index(point_b))
            radius.append(r)
            link.append(index)
    return np.array(a), np.array(b), np.array(radius, dtype=float), np.array(link)


_A, _B, _RADIUS, _LINK = _table()


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Capsules:
    """A set of n capsules at a batch of poses (mm).

    Attributes:
        start, end: ``(..., n, 3)`` mm, the segment of each capsule (equal for a sphere).
        radius: ``(n,)`` mm.
        link: ``(n,)`` str, the link of :data:`kinematics.spherical_finger.LINK_NAMES` each
            capsule belongs to.
        link_index: ``(n,)`` int, that link's index in LINK_NAMES.
        finger: ``(n,)`` int, the finger (0, 1, 2) of each capsule; 0 for one finger alone.
    """

    start: np.ndarray
    end: np.ndarray
    radius: np.ndarray
    link: np.ndarray
    link_index: np.ndarray
    finger: np.ndarray

    @property
    def count(self) -> int:
        """n, the number of capsules."""
        return int(self.radius.shape[0])


def finger_capsules(geometry: FingerGeometry) -> Capsules:
    """The capsules of every link of one finger at the poses of ``geometry`` (its frame B).

    Args:
        geometry: :func:`kinematics.spherical_finger.finger_geometry` at poses of batch shape
            ``(...)``.

    Returns:
        :class:`Capsules` with ``start``, ``end`` ``(..., n, 3)`` mm in the finger frame B, in the
        order of :data:`LINK_NAMES` and, within a link, of :data:`LINK_CAPSULES`.

    Raises:
        TypeError: ``geometry`` is not a :class:`FingerGeometry`.
    """
    if not isinstance(geometry, FingerGeometry):
        raise TypeError(f"geometry must be a FingerGeometry; got {type(geometry).__name__}")
    points = np.asarray(geometry.points)
    return Capsules(
        start=_read_only(points[..., _A, :]),
        end=_read_only(points[..., _B, :]),
        radius=_read_only(_RADIUS),
        link=_read_only(np.array([LINK_NAMES[i] for i in _LINK])),
        link_index=_read_only(_LINK),
        finger=_read_only(np.zeros(_LINK.shape, dtype=int)),
    )


def hand_capsules(pose: HandPose) -> Capsules:
    """The capsules of every link of the three fingers at the poses of ``pose`` (palm frame H).

    Args:
        pose: :func:`kinematics.hand.hand_pose` at postures of batch shape ``(...)``.

    Returns:
        :class:`Capsules` with ``start``, ``end`` ``(..., 3 n, 3)`` mm in H: finger 0's capsules
        (in the order of :func:`finger_capsules`), then finger 1's, then finger 2's.

    Raises:
        TypeError: ``pose`` is not a :class:`kinematics.hand.HandPose`.
    """
    if not isinstance(pose, HandPose):
        raise TypeError(f"pose must be a HandPose; got {type(pose).__name__}")
    points = np.asarray(pose.points)  # (..., 3, N, 3)
    fingers = points.shape[-3]
    start = points[..., _A, :].reshape(*points.shape[:-3], fingers * _A.size, 3)
    end = points[..., _B, :].reshape(*points.shape[:-3], fingers * _B.size, 3)
    return Capsules(
        start=_read_only(start),
        end=_read_only(end),
        radius=_read_only(np.tile(_RADIUS, fingers)),
        link=_read_only(np.array([LINK_NAMES[i] for i in _LINK] * fingers)),
        link_index=_read_only(np.tile(_LINK, fingers)),
        finger=_read_only(np.repeat(np.arange(fingers), _LINK.size)),
    )


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def segment_distance(p0: object, p1: object, q0: object, q1: object) -> np.ndarray:
    """Smallest distance between the segments [p0, p1] and [q0, q1], vectorised.

    The closest points p0 + s (p1 - p0), q0 + t (q1 - q0) minimise a convex quadratic over the
    unit square (s, t) in [0, 1]^2; the minimiser is found as in Ericson, *Real-Time Collision
    Detection* (2005), section 5.1.9: the unconstrained s of the two lines, clamped, then t for
    that s, clamped, then s again for a clamped t. Degenerate segments (a point) and parallel
    segments (the line system is singular: |d1 x d2|^2 <= 1e-12 |d1|^2 |d2|^2) take s = 0 first,
    which is exact for them since any s on the overlap is a minimiser.

    Args:
        p0, p1, q0, q1: ``(..., 3)`` float, mm; broadcast against each other.

    Returns:
        ``(...)`` float, mm, >= 0.

    Raises:
        ValueError: an argument is not ``(..., 3)``, holds a NaN/inf, or the shapes do not
            broadcast.
    """
    arrays = [
        as_float_array(name, v, (3,))
        for name, v in zip("p0 p1 q0 q1".split(), (p0, p1, q0, q1), strict=True)
    ]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError as error:
        raise ValueError(
            "p0, p1, q0, q1 must broadcast to one shape (..., 3); got shapes "
            + ", ".join(str(a.shape) for a in arrays)
        ) from error
    a0, a1, b0, b1 = (np.broadcast_to(a, shape) for a in arrays)
    return _segment_distance(a0, a1, b0, b1)


def _segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray):
    """:func:`segment_distance` without the checks (arrays already ``(..., 3)`` float)."""
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    f = _dot(d2, r)
    c = _dot(d1, r)
    b = _dot(d1, d2)
    tiny = np.finfo(float).tiny
    denom = a * e - b * b
    regular = (denom > 1e-12 * a * e) & (a > tiny)
    has_q = e > tiny
    has_p = a > tiny
    with np.errstate(divide="ignore", invalid="ignore"):
        # s of the two lines (0 for a point or parallel lines: any s of the overlap is optimal)
        s = np.where(
            regular, np.clip((b * f - c * e) / np.where(regular, denom, 1.0), 0.0, 1.0), 0.0
        )
        # the best t for that s, clamped; then the best s for that t (exact: Ericson's sequence,
        # and a further exact coordinate step cannot increase the distance).
        t = np.where(has_q, np.clip((b * s + f) / np.where(has_q, e, 1.0), 0.0, 1.0), 0.0)
        s = np.where(has_p, np.clip((t * b - c) / np.where(has_p, a, 1.0), 0.0, 1.0), 0.0)
    gap = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return np.sqrt(_dot(gap, gap))

"""Interference: links of a finger, of different fingers, and the palm that occupy the same space.

The bodies are the capsules of :mod:`kinematics.link_shapes` (the same the app draws). A pose
*interferes* when two checked bodies overlap by more than :data:`INTERFERENCE_TOLERANCE_MM`;
its clearance is the smallest gap between checked bodies (capsule-capsule distance minus both
radii; for the palm, the signed distance of a capsule's segment to the palm disc minus its
radius), negative where they overlap. Which pairs are checked, and why the others are not, is
stated once here (tables below) and in ``kinematics/README.md``, section "Interference":

* within a finger, every pair of links **not** connected by a joint, except
  - links sharing a joint (:data:`FINGER_JOINTS`) or meeting at a point where joints coincide by
    construction (O1 = P1 = P2: palm bracket, proximal link, cross 1, lever; O6 = P5 = P6:
    coupler, intermediate phalanx, cross 6, rocker): they touch by construction;
  - pairs of transmission links (:data:`TRANSMISSION_LINKS`): the five-bar, the RSSR and the
    actuator are planar linkages whose rods the model draws in one plane and a build stacks in
    parallel layers, so their crossings in the model say nothing about the build;
  - the housed links (:data:`HOUSED_LINKS`: lever, actuator cylinder and rod): they run in the
    palm's housing, from the O1 axis on the palm face and from P11 on it, to P9 inside or under
    the palm; where a build routes them is not modelled (Figure 2, which would place P9 and
    P11, is lost; their placement is an assumption of the design), so they are checked against
    nothing;
* between two fingers, every pair of links except the housed ones;
* against the palm (the disc of :class:`kinematics.hand.HandParams`: radius ``palm_radius``,
  ``-palm_thickness <= z <= 0`` in the palm frame H), every link except those mounted on the palm
  face (:data:`PALM_MOUNTED_LINKS`): the palm bracket P11P1 and the proximal link O2O5 lie on it,
  cross 1 sits on the O1 axis, which lies in the face (h = l1/2), and the housed links run
  through it; each touches the face by construction. The cranks pivot on the O1 axis too (at
  O2, O5: :data:`PALM_PIVOTS`): a round link pivoting on the face dips its radius into it by
  construction (the palm is recessed there), so a crank is checked by its centre line beyond one
  radius from its pivot: it interferes when that line enters the palm (theta1 = -100 deg swings
  the finger under the palm, and only the cranks still pierce it).

Units: mm, rad. Batch dimensions first; vectorised over many poses (a user sweeps).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from types import MappingProxyType

import numpy as np

from kinematics._validation import as_float_array
from kinematics.hand import (
    FINGER_COUNT,
    HandParams,
    HandPose,
    _check_finger,
    _constants,
    hand_pose,
)
from kinematics.link_shapes import _A, _B, _RADIUS, LINK_CAPSULES, TRANSMISSION_LINKS
from kinematics.spherical_finger import (
    LINK_NAMES,
    POINT_NAMES,
    SphericalFingerParams,
    finger_geometry,
)
from kinematics.status import Status

__all__ = [
    "CONCURRENT_POINTS",
    "FINGER_JOINTS",
    "HOUSED_LINKS",
    "INTERFERENCE_TOLERANCE_MM",
    "LINK_LABELS",
    "PALM_MOUNTED_LINKS",
    "PALM_PIVOTS",
    "TRANSMISSION_LINKS",
    "CheckedPair",
    "InterferenceResult",
    "InterferingPair",
    "excluded_finger_pairs",
    "finger_interference",
    "hand_interference",
    "pose_interference",
]

#: Two bodies interfere when they overlap by more than this (mm). Touching (a gap within the
#: tolerance either side of 0) is contact, not interference. It lies far above the rounding of
#: the geometry (~1e-13 mm) and of the palm distance (~1e-7 mm), and far below the thinnest body
#: (the 2.6 mm transmission rods).
INTERFERENCE_TOLERANCE_MM: float = 0.01

#: Words for each link in a reason.
LINK_LABELS: Mapping[str, str] = MappingProxyType({
    "palm": "palm bracket",
    "proximal": "proximal link",
    "crank_1": "crank 1",
    "crank_2": "crank 2",
    "coupler": "coupler",
    "intermediate": "intermediate phalanx",
    "distal": "distal phalanx",
    "cross_1": "cross at P1",
    "cross_6": "cross at P6",
    "lever": "lever",
    "five_bar_coupler": "five-bar coupler",
    "rocker": "rocker",
    "rssr_rod": "RSSR rod",
    "actuator_cylinder": "actuator cylinder",
    "actuator_rod": "actuator rod",
})  # fmt: skip

#: (link, link, point): the joints of one finger, each joining two links at a named point.
FINGER_JOINTS: tuple[tuple[str, str, str], ...] = (
    ("palm", "proximal", "O1"),  # theta1
    ("proximal", "crank_1", "O2"),  # theta2
    ("proximal", "crank_2", "O5"),
    ("crank_1", "coupler", "O3"),
    ("crank_2", "coupler", "O4"),
    ("coupler", "intermediate", "O6"),  # theta6
    ("intermediate", "distal", "O7"),  # theta7
    ("proximal", "cross_1", "P1"),  # psi1
    ("cross_1", "lever", "P2"),  # psi2
    ("coupler", "cross_6", "P6"),  # psi6
    ("cross_6", "rocker", "P5"),  # psi5
    ("lever", "five_bar_coupler", "P3"),
    ("five_bar_coupler", "rocker", "P4"),
    ("rocker", "rssr_rod", "P7"),  # ball
    ("rssr_rod", "distal", "P8"),  # ball
    ("lever", "actuator_rod", "P9"),  # ball
    ("actuator_rod", "actuator_cylinder", "P10"),  # the actuated prismatic joint
    ("actuator_cylinder", "palm", "P11"),  # ball
)
#: Joint points that coincide by construction: every link with a joint at one of them touches
#: every other such link there.
CONCURRENT_POINTS: tuple[tuple[str, ...], ...] = (("O1", "P1", "P2"), ("O6", "P5", "P6"))
#: Links in the palm's housing: checked against nothing (see the module docstring).
HOUSED_LINKS: tuple[str, ...] = ("lever", "actuator_cylinder", "actuator_rod")
#: Links mounted on the palm face, not checked against the palm.
PALM_MOUNTED_LINKS: tuple[str, ...] = ("palm", "proximal", "cross_1", *HOUSED_LINKS)
#: Points of the O1 axis, which lies in the palm face: a capsule starting at one (the cranks at
#: O2, O5) pivots on the face and is checked against the palm beyond one radius from it.
PALM_PIVOTS: tuple[str, ...] = ("O1", "O2", "O5", "P1", "P2")
#: golden-section steps of the segment-to-palm distance: the bracket shrinks to 0.618^n of the
#: segment, ~1e-10 for n = 48 (1e-8 mm on a 100 mm link; the distance is 1-Lipschitz).
_PALM_SECTION_STEPS = 48
#: poses evaluated at once (bounds the memory of a sweep: ~1e3 poses x ~800 capsule pairs).
_CHUNK = 512


def _ordered(a: str, b: str) -> tuple[str, str]:
    return (a, b) if LINK_NAMES.index(a) <= LINK_NAMES.index(b) else (b, a)


@lru_cache(maxsize=1)
def _within_finger_rules() -> tuple[Mapping[tuple[str, str], str], tuple[tuple[str, str], ...]]:
    excluded: dict[tuple[str, str], str] = {}
    for a, b, point in FINGER_JOINTS:
        excluded[_ordered(a, b)] = f"joined by the joint at {point}"
    for group in CONCURRENT_POINTS:
        links = sorted({link for a, b, p in FINGER_JOINTS if p in group for link in (a, b)})
        for a, b in itertools.combinations(links, 2):
            excluded.setdefault(
                _ordered(a, b), f"meet where the joints {' = '.join(group)} coincide"
            )
    for a, b in itertools.combinations(LINK_NAMES, 2):
        key = _ordered(a, b)
        if key in excluded:
            continue
        if a in HOUSED_LINKS or b in HOUSED_LINKS:
            excluded[key] = "a housed link (lever or actuator) is checked against nothing"
        elif a in TRANSMISSION_LINKS and b in TRANSMISSION_LINKS:
            excluded[key] = "transmission rods lie in parallel layers of a build"
    checked = tuple(
        _ordered(a, b)
        for a, b in itertools.combinations(LINK_NAMES, 2)
        if _ordered(a, b) not in excluded
    )
    return MappingProxyType(excluded), checked


def excluded_finger_pairs() -> Mapping[tuple[str, str], str]:
    """Pairs of links of one finger that are not checked, and why (in words).

    Keys are ``(link_a, link_b)`` in the order of :data:`LINK_NAMES`.
    """
    return _within_finger_rules()[0]


@dataclass(frozen=True)
class CheckedPair:
    """One checked pair: ``(finger_a, link_a)`` against ``(finger_b, link_b)``, or the palm.

    ``finger_b`` and ``link_b`` are None for the palm.
    """

    finger_a: int
    link_a: str
    finger_b: int | None
    link_b: str | None

    @property
    def with_palm(self) -> bool:
        return self.link_b is None


@dataclass(frozen=True)
class InterferingPair:
    """An interfering pair of one pose: which bodies, by how much (mm), in words."""

    finger_a: int
    link_a: str
    finger_b: int | None
    link_b: str | None
    clearance: float
    description: str

    @property
    def with_palm(self) -> bool:
        return self.link_b is None


def _describe(pair: CheckedPair, clearance: float) -> str:
    first = f"finger {pair.finger_a + 1} {LINK_LABELS[pair.link_a]}"
    depth = f"{-clearance:.3g} mm"
    if pair.with_palm:
        return f"{first} passes through the palm by {depth}"
    if pair.finger_b == pair.finger_a:
        return f"{first} intersects its {LINK_LABELS[pair.link_b]} by {depth}"
    return f"{first} intersects finger {pair.finger_b + 1} {LINK_LABELS[pair.link_b]} by {depth}"


@dataclass(frozen=True)
class _Plan:
    """Capsule index arrays of every checked pair of a set of fingers (design independent)."""

    pairs: tuple[CheckedPair, ...]
    cap_a: np.ndarray  # (M,) capsule indices of the link-link capsule pairs
    cap_b: np.ndarray
    link_starts: np.ndarray  # (P_link,) start of each link pair's run in cap_a
    palm_caps: np.ndarray  # (K,) capsule indices checked against the palm
    palm_starts: np.ndarray  # (P_palm,) start of each (finger, link)'s run in palm_caps
    palm_pivot: np.ndarray  # (K,) bool: the capsule starts at a pivot on the O1 axis
    incidence: np.ndarray  # (P, F, L) bool: the links each pair involves
    pair_fingers: np.ndarray  # (P, 2) int: the fingers of each pair (-1 for the palm)
    link_rows: np.ndarray  # (F L, D) int: the pairs of each link, padded with P (a +inf column)


def _capsule_indices(fingers: tuple[int, ...]) -> dict[tuple[int, str], list[int]]:
    """(finger, link) -> indices of its capsules in :func:`hand_capsules` order (F fingers)."""
    per_finger = sum(len(LINK_CAPSULES[link]) for link in LINK_NAMES)
    out: dict[tuple[int, str], list[int]] = {}
    for slot, finger in enumerate(fingers):
        index = slot * per_finger
        for link in LINK_NAMES:
            count = len(LINK_CAPSULES[link])
            out[(finger, link)] = list(range(index, index + count))
            index += count
    return out


@lru_cache(maxsize=8)
def _plan(fingers: tuple[int, ...], with_palm: bool) -> _Plan:
    _, within = _within_finger_rules()
    caps = _capsule_indices(fingers)
    link_pairs: list[CheckedPair] = []
    for finger in fingers:
        link_pairs += [CheckedPair(finger, a, finger, b) for a, b in within]
    checked = [link for link in LINK_NAMES if link not in HOUSED_LINKS]
    for fa, fb in itertools.combinations(fingers, 2):
        link_pairs += [CheckedPair(fa, a, fb, b) for a in checked for b in checked]
    cap_a, cap_b, starts = [], [], []
    for pair in link_pairs:
        starts.append(len(cap_a))
        for i, j in itertools.product(
            caps[(pair.finger_a, pair.link_a)], caps[(pair.finger_b, pair.link_b)]
        ):
            cap_a.append(i)
            cap_b.append(j)
    palm_pairs: list[CheckedPair] = []
    palm_caps, palm_starts, palm_pivot = [], [], []
    if with_palm:
        for finger in fingers:
            for link in LINK_NAMES:
                if link in PALM_MOUNTED_LINKS:
                    continue
                palm_pairs.append(CheckedPair(finger, link, None, None))
                palm_starts.append(len(palm_caps))
                palm_caps += caps[(finger, link)]
                palm_pivot += [capsule[0] in PALM_PIVOTS for capsule in LINK_CAPSULES[link]]
    pairs = tuple(link_pairs + palm_pairs)
    slot = {finger: k for k, finger in enumerate(fingers)}
    incidence = np.zeros((len(pairs), len(fingers), len(LINK_NAMES)), dtype=bool)
    pair_fingers = np.full((len(pairs), 2), -1, dtype=int)
    for p, pair in enumerate(pairs):
        incidence[p, slot[pair.finger_a], LINK_NAMES.index(pair.link_a)] = True
        pair_fingers[p, 0] = slot[pair.finger_a]
        if not pair.with_palm:
            incidence[p, slot[pair.finger_b], LINK_NAMES.index(pair.link_b)] = True
            pair_fingers[p, 1] = slot[pair.finger_b]
    columns = incidence.reshape(len(pairs), -1).T
    degree = max(1, int(columns.sum(axis=1).max()))
    link_rows = np.full((columns.shape[0], degree), len(pairs), dtype=int)
    for column, row in enumerate(columns):
        hits = np.flatnonzero(row)
        link_rows[column, : hits.size] = hits
    return _Plan(
        pairs=pairs,
        link_rows=link_rows,
        cap_a=np.array(cap_a, dtype=int),
        cap_b=np.array(cap_b, dtype=int),
        link_starts=np.array(starts, dtype=int),
        palm_caps=np.array(palm_caps, dtype=int),
        palm_starts=np.array(palm_starts, dtype=int),
        palm_pivot=np.array(palm_pivot, dtype=bool),
        incidence=incidence,
        pair_fingers=pair_fingers,
    )


@dataclass(frozen=True)
class _SubPlan:
    """The checked pairs of a :class:`_Plan` that involve some of its fingers: the same
    capsule index arrays, restricted, and where those pairs stand in the plan (``index``)."""

    index: np.ndarray  # (P_sub,) positions in the plan's pairs (link pairs first, then palm)
    cap_a: np.ndarray
    cap_b: np.ndarray
    link_starts: np.ndarray
    palm_caps: np.ndarray
    palm_starts: np.ndarray
    palm_pivot: np.ndarray


@lru_cache(maxsize=16)
def _sub_plan(fingers: tuple[int, ...], with_palm: bool, involved: frozenset[int]) -> _SubPlan:
    """The pairs of ``_plan(fingers, with_palm)`` with a finger in ``involved``."""
    plan = _plan(fingers, with_palm)
    link_count = plan.link_starts.size
    link_ends = np.append(plan.link_starts[1:], plan.cap_a.size)
    palm_ends = np.append(plan.palm_starts[1:], plan.palm_caps.size)
    index, cap_a, cap_b, starts = [], [], [], []
    palm_index, palm_caps, palm_starts, palm_pivot = [], [], [], []
    for p, pair in enumerate(plan.pairs):
        if pair.finger_a not in involved and pair.finger_b not in involved:
            continue
        if p < link_count:
            index.append(p)
            starts.append(len(cap_a))
            cap_a += plan.cap_a[plan.link_starts[p] : link_ends[p]].tolist()
            cap_b += plan.cap_b[plan.link_starts[p] : link_ends[p]].tolist()
        else:
            k = p - link_count
            palm_index.append(p)
            palm_starts.append(len(palm_caps))
            palm_caps += plan.palm_caps[plan.palm_starts[k] : palm_ends[k]].tolist()
            palm_pivot += plan.palm_pivot[plan.palm_starts[k] : palm_ends[k]].tolist()
    return _SubPlan(
        index=np.array(index + palm_index, dtype=int),
        cap_a=np.array(cap_a, dtype=int),
        cap_b=np.array(cap_b, dtype=int),
        link_starts=np.array(starts, dtype=int),
        palm_caps=np.array(palm_caps, dtype=int),
        palm_starts=np.array(palm_starts, dtype=int),
        palm_pivot=np.array(palm_pivot, dtype=bool),
    )


@lru_cache(maxsize=8)
def _incidence_matrix(fingers: tuple[int, ...], with_palm: bool) -> np.ndarray:
    """``(P, F L)`` float: the plan's incidence of pairs on links, as a matrix."""
    plan = _plan(fingers, with_palm)
    matrix = plan.incidence.reshape(len(plan.pairs), -1).astype(float)
    matrix.setflags(write=False)
    return matrix


def _palm_signed_distance(p: np.ndarray, radius: float, thickness: float) -> np.ndarray:
    """Signed distance (mm) of points ``(..., 3)`` (palm frame) to the palm disc, < 0 inside."""
    dr = np.hypot(p[..., 0], p[..., 1]) - radius
    dz = np.abs(p[..., 2] + 0.5 * thickness) - 0.5 * thickness
    outside = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
    return outside + np.minimum(np.maximum(dr, dz), 0.0)


def _segment_palm_distance(
    a: np.ndarray, b: np.ndarray, radius: float, thickness: float
) -> np.ndarray:
    """Smallest signed distance (mm) of the segments [a, b] ``(..., 3)`` to the palm disc.

    Where both ends lie within ``radius - thickness / 2`` of the palm's axis (so does the whole
    segment: the distance to an axis is convex), the signed distance of every point of the
    segment is that to the slab, ``|z + t/2| - t/2``, whose minimum along the segment is exact:
    ``-t/2`` where it crosses the mid-plane, else the smaller end value. The same value is
    exact for a segment wholly above the face (below the bottom) whose lowest (highest) end
    lies over the disc. Elsewhere (near the rim) the signed distance to the disc is convex along
    the segment (that of a convex body is a convex function) and a golden-section search over
    the segment finds its minimum (the bracket shrinks to 0.618^48 of the segment; both ends are
    included).
    """
    half = 0.5 * thickness
    za = a[..., 2] + half
    zb = b[..., 2] + half
    slab = np.where(za * zb <= 0.0, -half, np.minimum(np.abs(za), np.abs(zb)) - half)
    rho_a = np.hypot(a[..., 0], a[..., 1])
    rho_b = np.hypot(b[..., 0], b[..., 1])
    rim = np.maximum(rho_a, rho_b) > radius - half
    if not np.any(rim):
        return slab
    # Wholly above the face (or below the bottom): every point's distance is at least its
    # height above it, and equals it over the disc; so where the lowest (highest) end lies over
    # the disc, that end's height is the minimum.
    above = (za >= half) & (zb >= half)
    below = (za <= -half) & (zb <= -half)
    low_end_rho = np.where(za <= zb, rho_a, rho_b)
    high_end_rho = np.where(za >= zb, rho_a, rho_b)
    exact = (above & (low_end_rho <= radius)) | (below & (high_end_rho <= radius))
    hard = rim & ~exact
    out = slab.copy()  # = the end's height above the face (below the bottom) where exact
    if np.any(hard):
        out[hard] = _golden_palm_distance(a[hard], b[hard], radius, thickness)
    return out


def _golden_palm_distance(
    a: np.ndarray, b: np.ndarray, radius: float, thickness: float
) -> np.ndarray:
    """Golden-section minimum of the signed palm distance along segments ``(n, 3)``."""
    d = b - a

    def f(s: np.ndarray) -> np.ndarray:
        return _palm_signed_distance(a + s[..., None] * d, radius, thickness)

    shape = a.shape[:-1]
    inv_phi = (math.sqrt(5.0) - 1.0) / 2.0
    lo = np.zeros(shape)
    hi = np.ones(shape)
    c = hi - inv_phi * (hi - lo)
    e = lo + inv_phi * (hi - lo)
    fc, fe = f(c), f(e)
    for _ in range(_PALM_SECTION_STEPS):
        left = fc <= fe  # the minimum lies in [lo, e]
        hi = np.where(left, e, hi)
        lo = np.where(left, lo, c)
        new = np.where(left, hi - inv_phi * (hi - lo), lo + inv_phi * (hi - lo))
        fnew = f(new)
        c, e, fc, fe = (
            np.where(left, new, e),
            np.where(left, c, new),
            np.where(left, fnew, fe),
            np.where(left, fc, fnew),
        )
    ends = np.minimum(f(np.zeros(shape)), f(np.ones(shape)))
    return np.minimum(np.minimum(fc, fe), ends)


def _pair_distance(start: np.ndarray, end: np.ndarray, i: np.ndarray, j: np.ndarray):
    """Distance (mm) between capsule segments i and j ``(M,)`` of capsules ``(N, n, 3)``.

    :func:`kinematics.link_shapes.segment_distance`'s minimiser (Ericson's clamped sequence)
    on component arrays, with the squared distance expanded in the dot products, for speed over
    many pairs (tested equal to it to 1e-6 mm: the expansion loses ~1e-6 mm near contact to
    cancellation, far below :data:`INTERFERENCE_TOLERANCE_MM`).
    """
    p = [np.ascontiguousarray(start[..., k]) for k in range(3)]  # (N, n) each
    d = [np.ascontiguousarray(end[..., k] - start[..., k]) for k in range(3)]
    length2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    r = [p[k][:, i] - p[k][:, j] for k in range(3)]  # (N, M) each
    di = [d[k][:, i] for k in range(3)]
    dj = [d[k][:, j] for k in range(3)]
    a, e = length2[:, i], length2[:, j]
    b = di[0] * dj[0] + di[1] * dj[1] + di[2] * dj[2]
    c = di[0] * r[0] + di[1] * r[1] + di[2] * r[2]
    f = dj[0] * r[0] + dj[1] * r[1] + dj[2] * r[2]
    rr = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    n = [
        di[1] * dj[2] - di[2] * dj[1],
        di[2] * dj[0] - di[0] * dj[2],
        di[0] * dj[1] - di[1] * dj[0],
    ]
    nn = n[0] * n[0] + n[1] * n[1] + n[2] * n[2]
    # (q0 - p0) x d2 = -r x dj
    w = [
        -(r[1] * dj[2] - r[2] * dj[1]),
        -(r[2] * dj[0] - r[0] * dj[2]),
        -(r[0] * dj[1] - r[1] * dj[0]),
    ]
    tiny = np.finfo(float).tiny
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        s = np.clip((w[0] * n[0] + w[1] * n[1] + w[2] * n[2]) / nn, 0.0, 1.0)
        s[~((nn > 0.0) & (a > tiny) & (e > tiny))] = 0.0
        t = np.clip((b * s + f) / e, 0.0, 1.0)
        t[~(e > tiny)] = 0.0
        s = np.clip((t * b - c) / a, 0.0, 1.0)
        s[~(a > tiny)] = 0.0
    squared = rr + s * (s * a + 2.0 * c) + t * (t * e - 2.0 * f) - 2.0 * s * t * b
    return np.sqrt(np.maximum(squared, 0.0))


def _pair_clearances(
    start: np.ndarray, end: np.ndarray, radius: np.ndarray, plan: _Plan | _SubPlan, palm
) -> np.ndarray:
    """``(N, P)`` clearance of every checked pair (mm), from capsules ``(N, n, 3)``."""
    out = []
    if plan.cap_a.size:
        i, j = plan.cap_a, plan.cap_b
        gap = _pair_distance(start, end, i, j) - (radius[i] + radius[j])
        out.append(np.minimum.reduceat(gap, plan.link_starts, axis=-1))
    if plan.palm_caps.size:
        k = plan.palm_caps
        a, b = start[:, k], end[:, k]
        pivot = plan.palm_pivot  # (K,) True: the capsule starts at a pivot on the palm face
        if np.any(pivot):
            # beyond one radius from the pivot, the centre line (the palm is recessed there)
            length = np.linalg.norm(b - a, axis=-1, keepdims=True)
            trim = np.where(length > 0.0, radius[k][:, None] / np.maximum(length, 1e-300), 0.0)
            trim = np.minimum(trim, 1.0)
            a = np.where(pivot[:, None], a + trim * (b - a), a)
        gap = _segment_palm_distance(a, b, *palm) - np.where(pivot, 0.0, radius[k])
        out.append(np.minimum.reduceat(gap, plan.palm_starts, axis=-1))
    if not out:
        return np.empty((start.shape[0], 0))
    return np.concatenate(out, axis=-1)


@dataclass(frozen=True, eq=False)
class InterferenceResult:
    """Interference of a batch of poses (mm).

    Attributes (batch shape ``(...)``; F = 3 fingers for :func:`hand_interference`; for
    :func:`finger_interference` the finger axis is absent):
        clearance: ``(...)`` mm, the smallest gap over the checked pairs (capsule distance minus
            both radii; against the palm, signed distance minus the radius); negative: overlap.
            NaN where no finger assembles (status says why).
        link_clearance: ``(..., F, L)`` mm, the smallest gap of each link over its checked
            pairs (+inf for a link checked against nothing, NaN where its finger does not
            assemble); L = len(LINK_NAMES).
        colliding_links: ``(..., F, L)`` bool: the link takes part in an interfering pair.
        status: ``(...)`` str: ``interference`` where a pair overlaps by more than
            :data:`INTERFERENCE_TOLERANCE_MM`; the engine's status (cannot_assemble,
            outside_joint_limits) where a finger does not assemble; ``ok`` otherwise.
        finger_status: ``(..., F)`` str: the same per finger (interference where one of its
            links interferes).
        reason: ``(...)`` str: the worst pair in words ("finger 2 distal phalanx intersects
            finger 3 intermediate phalanx by 3.2 mm"); empty when ok.
        pair_clearance: ``(..., P)`` mm, the gap of every checked pair (``checked_pairs``).
        checked_pairs: the P :class:`CheckedPair` in the order of ``pair_clearance``.
        fingers: the finger indices of the F axis.
    """

    clearance: np.ndarray
    link_clearance: np.ndarray
    colliding_links: np.ndarray
    status: np.ndarray
    finger_status: np.ndarray
    reason: np.ndarray
    pair_clearance: np.ndarray
    checked_pairs: tuple[CheckedPair, ...]
    fingers: tuple[int, ...]

    @property
    def ok(self) -> np.ndarray:
        """``(...)`` bool: assembled and no interference."""
        return self.status == Status.OK.value

    @property
    def interferes(self) -> np.ndarray:
        """``(...)`` bool: an interfering pair exists."""
        return self.status == Status.INTERFERENCE.value

    def pairs_at(self, *index: int) -> tuple[InterferingPair, ...]:
        """The interfering pairs of the pose at ``index`` (no index for a single pose), worst
        first."""
        values = np.asarray(self.pair_clearance[index])
        if values.ndim != 1:
            raise ValueError(
                f"index {index} must select one pose of batch shape {self.clearance.shape}"
            )
        hits = np.flatnonzero(values < -INTERFERENCE_TOLERANCE_MM)
        hits = hits[np.argsort(values[hits], kind="stable")]
        return tuple(
            InterferingPair(
                finger_a=p.finger_a, link_a=p.link_a, finger_b=p.finger_b, link_b=p.link_b,
                clearance=float(values[h]), description=_describe(p, float(values[h])),
            )
            for h in hits
            for p in (self.checked_pairs[h],)
        )  # fmt: skip

    @property
    def pairs(self) -> tuple[InterferingPair, ...]:
        """The interfering pairs of a single pose (batch shape ()), worst first."""
        if self.clearance.shape != ():
            raise ValueError(
                "pairs is defined for one pose; this result holds a batch of shape "
                f"{self.clearance.shape}: use pairs_at(index)"
            )
        return self.pairs_at()


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.setflags(write=False)
    return array


_EVALUABLE = (Status.OK.value, Status.SINGULAR.value, Status.NEAR_SINGULAR.value)


def _evaluate(
    start: np.ndarray,
    end: np.ndarray,
    radius: np.ndarray,
    finger_status: np.ndarray,
    finger_reason: np.ndarray,
    fingers: tuple[int, ...],
    palm: tuple[float, float] | None,
    pair: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Everything of :class:`InterferenceResult` for capsules ``(N, n, 3)`` in the palm frame.

    ``finger_status`` / ``finger_reason``: ``(N, F)`` the engine's status of each finger.
    ``pair``: ``(N, P)`` the clearance of every checked pair, if already known (then the
    capsules are not used).
    """
    plan = _plan(fingers, palm is not None)
    n = finger_status.shape[0]
    count = len(plan.pairs)
    if pair is None:
        pair = np.empty((n, count))
        for lo in range(0, n, _CHUNK):
            hi = min(lo + _CHUNK, n)
            pair[lo:hi] = _pair_clearances(start[lo:hi], end[lo:hi], radius, plan, palm)
    assembled = np.isin(finger_status, _EVALUABLE)  # (N, F)
    if np.all(assembled):
        valid = None
        masked = pair
    else:
        a_ok = assembled[:, plan.pair_fingers[:, 0]]
        b_idx = np.where(plan.pair_fingers[:, 1] >= 0, plan.pair_fingers[:, 1], 0)
        b_ok = np.where(plan.pair_fingers[:, 1] >= 0, assembled[:, b_idx], True)
        valid = a_ok & b_ok  # (N, P)
        masked = np.where(valid, pair, np.inf)
        pair = np.where(valid, pair, np.nan)
    hit = masked < -INTERFERENCE_TOLERANCE_MM
    worst = np.argmin(masked, axis=-1)
    clearance = masked[np.arange(n), worst]
    if valid is not None:
        clearance = np.where(np.any(valid, axis=-1), clearance, np.nan)
    f_count, l_count = plan.incidence.shape[1:]
    if np.any(hit):
        colliding = (hit.astype(float) @ _incidence_matrix(fingers, palm is not None)) > 0.0
    else:  # the usual case: no pair interferes (no product of the (P, F L) incidence needed)
        colliding = np.zeros((n, f_count * l_count), dtype=bool)
    padded = np.concatenate([masked, np.full((n, 1), np.inf)], axis=-1)
    link_clear = np.min(padded[:, plan.link_rows], axis=-1).reshape(n, f_count, l_count)
    link_clear = np.where(assembled[:, :, None], link_clear, np.nan)
    colliding = colliding.reshape(n, f_count, l_count)
    f_status = np.where(
        assembled,
        np.where(np.any(colliding, axis=-1), Status.INTERFERENCE.value, Status.OK.value),
        finger_status,
    ).astype("<U20")
    status = np.full(n, Status.OK.value, dtype="<U20")
    reason = np.full(n, "", dtype=object)
    interfering = np.any(hit, axis=-1)
    for k in np.flatnonzero(interfering):
        status[k] = Status.INTERFERENCE.value
        reason[k] = _describe(plan.pairs[worst[k]], float(pair[k, worst[k]]))
    broken = ~assembled
    for k in np.flatnonzero(np.any(broken, axis=-1)):
        slot = int(np.flatnonzero(broken[k])[0])
        status[k] = finger_status[k, slot]
        reason[k] = f"finger {fingers[slot] + 1}: {finger_reason[k, slot]}" + (
            f"; and {reason[k]}" if reason[k] else ""
        )
    return {
        "clearance": clearance,
        "link_clearance": link_clear,
        "colliding_links": colliding,
        "status": status,
        "finger_status": f_status,
        "reason": reason.astype(str),
        "pair_clearance": pair,
        "checked_pairs": plan.pairs,
    }


def _finish(values: dict, batch: tuple[int, ...], fingers: tuple[int, ...], squeeze: bool):
    def shaped(key: str, tail: int) -> np.ndarray:
        array = values[key]
        out = array.reshape(*batch, *array.shape[1:]) if tail else array.reshape(batch)
        if squeeze and key in ("link_clearance", "colliding_links", "finger_status"):
            out = out[..., 0, :] if key != "finger_status" else out[..., 0]
        return _read_only(out)

    return InterferenceResult(
        clearance=shaped("clearance", 0),
        link_clearance=shaped("link_clearance", 2),
        colliding_links=shaped("colliding_links", 2),
        status=shaped("status", 0),
        finger_status=shaped("finger_status", 1),
        reason=shaped("reason", 0),
        pair_clearance=shaped("pair_clearance", 1),
        checked_pairs=values["checked_pairs"],
        fingers=fingers,
    )


def _check_hand(hand: object) -> HandParams:
    if hand is None:
        return HandParams()
    if isinstance(hand, SphericalFingerParams):
        return HandParams(finger=hand)
    if not isinstance(hand, HandParams):
        raise TypeError(
            f"params must be a HandParams or a SphericalFingerParams; got {type(hand).__name__}"
        )
    return hand


def pose_interference(
    pose: HandPose,
    hand: HandParams | None = None,
    *,
    previous: InterferenceResult | None = None,
    changed: tuple[int, ...] | None = None,
) -> InterferenceResult:
    """:func:`hand_interference` of an already computed :func:`kinematics.hand.hand_pose`.

    Args:
        pose: the hand at postures of batch shape ``(...)`` (computed with ``hand``).
        hand: the hand (its palm); ``HandParams()`` by default.
        previous: optional, for one posture (batch shape ()): this function's result for the
            same hand at a posture that differs from ``pose`` only in the fingers ``changed``.
            A pair's clearance depends only on the two bodies' places, so the pairs of the
            fingers that did not move (within each, between them, with the palm) keep
            ``previous``' clearances and only those involving a finger of ``changed`` are
            computed (a slider moves one finger: about half the pairs). The result is the
            same as without ``previous``.
        changed: the fingers (0, 1, 2) whose posture differs from ``previous``' (required
            with ``previous``).

    Raises:
        TypeError: ``pose`` is not a :class:`HandPose`, ``previous`` not an
            :class:`InterferenceResult`.
        ValueError: ``previous`` given for a batch of postures, without ``changed``, of
            another shape, or ``changed`` not among 0, 1, 2.
    """
    hand = _check_hand(hand)
    if not isinstance(pose, HandPose):
        raise TypeError(f"pose must be a HandPose; got {type(pose).__name__}")
    points = np.asarray(pose.points)
    batch = points.shape[:-3]
    flat = points.reshape(-1, FINGER_COUNT, len(POINT_NAMES), 3)
    start, end, radius = _capsule_arrays(flat)
    fingers = tuple(range(FINGER_COUNT))
    palm = (hand.palm_radius, hand.palm_thickness)
    pair = None
    if previous is not None:
        pair = _pair_update(previous, changed, batch, fingers, start, end, radius, palm)
    elif changed is not None:
        raise ValueError("changed is given only with previous (the result it differs from)")
    values = _evaluate(
        start, end, radius,
        np.asarray(pose.status).reshape(-1, FINGER_COUNT),
        np.asarray(pose.reason).reshape(-1, FINGER_COUNT),
        fingers, palm, pair,
    )  # fmt: skip
    return _finish(values, batch, fingers, squeeze=False)


def _pair_update(previous, changed, batch, fingers, start, end, radius, palm) -> np.ndarray:
    """``(1, P)``: ``previous``' pair clearances, those of pairs with a ``changed`` finger
    computed again from the capsules (:func:`pose_interference`)."""
    if not isinstance(previous, InterferenceResult):
        raise TypeError(f"previous must be an InterferenceResult; got {type(previous).__name__}")
    plan = _plan(fingers, True)
    if (
        batch != ()
        or previous.fingers != fingers
        or previous.pair_clearance.shape != (len(plan.pairs),)
    ):
        raise ValueError(
            "previous must be the result of one posture of the three fingers, and the pose "
            f"one posture; got a pose of batch shape {batch} and previous of pair clearances "
            f"{previous.pair_clearance.shape}"
        )
    if changed is None:
        raise ValueError("changed (the fingers that moved since previous) is required")
    moved = frozenset(int(f) for f in changed)
    if not moved <= set(fingers):
        raise ValueError(f"changed must be some of {fingers}; got {changed!r}")
    pair = np.array(previous.pair_clearance, dtype=float).reshape(1, -1)
    if moved:
        sub = _sub_plan(fingers, True, moved)
        pair[:, sub.index] = _pair_clearances(start, end, radius, sub, palm)
    return pair


def _capsule_arrays(points: np.ndarray):
    """Capsule ends ``(N, F n, 3)`` and radii ``(F n,)`` from points ``(N, F, 25, 3)``."""
    n, f = points.shape[:2]
    start = points[:, :, _A, :].reshape(n, f * _A.size, 3)
    end = points[:, :, _B, :].reshape(n, f * _B.size, 3)
    return start, end, np.tile(_RADIUS, f)


def hand_interference(q: object, hand: HandParams | None = None) -> InterferenceResult:
    """Interference of the three fingers with each other, within each finger and with the palm.

    Args:
        q: ``(..., 3, 4)`` float, rad: per finger (theta1, theta2, theta6, theta7).
        hand: the hand; ``HandParams()`` by default.

    Returns:
        :class:`InterferenceResult` of batch shape ``q.shape[:-2]``, F = 3 fingers.

    Raises:
        ValueError: ``q`` has the wrong shape or a NaN/inf entry.
        TypeError: ``hand`` is not a :class:`HandParams`.
    """
    hand = _check_hand(hand)
    q = as_float_array("q", q, (FINGER_COUNT, 4))
    return pose_interference(hand_pose(q, hand), hand)


def finger_interference(
    q: object, params: HandParams | SphericalFingerParams | None = None, *, finger: int = 0
) -> InterferenceResult:
    """Interference of one finger with itself and with the palm (the other fingers absent).

    Args:
        q: ``(..., 4)`` float, rad: (theta1, theta2, theta6, theta7).
        params: the hand whose palm the finger stands on (a :class:`SphericalFingerParams` means
            ``HandParams(finger=params)``: the default placement); ``HandParams()`` by default.
        finger: 0, 1 or 2: where on the palm it stands (the palm's edge is the only
            difference).

    Returns:
        :class:`InterferenceResult` of batch shape ``q.shape[:-1]``; ``link_clearance`` and
        ``colliding_links`` are ``(..., L)``, ``finger_status`` ``(...)``.

    Raises:
        ValueError: ``q`` has the wrong shape or a NaN/inf entry; ``finger`` not 0-2.
        TypeError: ``params`` of the wrong type.
    """
    hand = _check_hand(params)
    finger = _check_finger(finger)
    q = as_float_array("q", q, (4,))
    return _finger_interference_of(finger_geometry(q, hand.finger), hand, finger)


def _finger_interference_of(geometry, hand: HandParams, finger: int) -> InterferenceResult:
    """:func:`finger_interference` from the finger's already computed
    :class:`kinematics.spherical_finger.FingerGeometry` (frame B, batch shape ``(...)``)."""
    batch = np.shape(geometry.d0)
    consts = _constants(hand)
    rotation, origin = consts.rotations[finger], consts.origins[finger]
    points = np.asarray(geometry.points).reshape(-1, len(POINT_NAMES), 3) @ rotation.T + origin
    start, end, radius = _capsule_arrays(points[:, None])  # (N, 25, 3) in H
    values = _evaluate(
        start, end, radius,
        np.asarray(geometry.status).reshape(-1, 1),
        np.asarray(geometry.reason).reshape(-1, 1),
        (finger,), (hand.palm_radius, hand.palm_thickness),
    )  # fmt: skip
    return _finish(values, batch, (finger,), squeeze=True)

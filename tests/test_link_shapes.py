"""Tests of kinematics.link_shapes: the capsule table, the capsules of a pose, segment distance."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

REPO = str(Path(__file__).resolve().parent.parent)
if REPO not in sys.path:
    sys.path.insert(0, REPO)

from kinematics.hand import HandParams, base_frames, grasp_configuration, hand_pose  # noqa: E402
from kinematics.link_shapes import (  # noqa: E402
    CONTACT_LINKS,
    LINK_CAPSULES,
    TRANSMISSION_LINKS,
    Capsules,
    finger_capsules,
    hand_capsules,
    segment_distance,
)
from kinematics.spherical_finger import (  # noqa: E402
    LINK_NAMES,
    LINK_POINTS,
    POINT_NAMES,
    finger_geometry,
    home_configuration,
)

HAND = HandParams()
HOME = home_configuration(HAND.finger)
SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def brute_distance(p0, p1, q0, q1, samples: int = 801) -> float:
    """min |p(s) - q(t)| over a dense grid of (s, t): an upper bound on the true minimum."""
    s = np.linspace(0.0, 1.0, samples)[:, None]
    p = np.asarray(p0) + s * (np.asarray(p1) - np.asarray(p0))
    q = np.asarray(q0) + s * (np.asarray(q1) - np.asarray(q0))
    best = math.inf
    for block in np.array_split(np.arange(samples), 8):
        d = np.linalg.norm(p[block, None, :] - q[None, :, :], axis=-1)
        best = min(best, float(d.min()))
    return best


def point_segment(x, a, b) -> float:
    """Distance of a point to a segment by projection (an independent formula)."""
    x, a, b = (np.asarray(v, dtype=float) for v in (x, a, b))
    d = b - a
    denominator = float(d @ d)
    t = 0.0 if denominator == 0.0 else float(np.clip((x - a) @ d / denominator, 0.0, 1.0))
    return float(np.linalg.norm(a + t * d - x))


# --------------------------------------------------------------------------------------------
# segment_distance
# --------------------------------------------------------------------------------------------


def test_closed_form_cases() -> None:
    # parallel, side by side, overlapping: the offset
    assert segment_distance([0, 0, 0], [10, 0, 0], [2, 3, 0], [7, 3, 0]) == pytest.approx(3.0)
    # parallel, not overlapping along their direction: end to end
    assert segment_distance([0, 0, 0], [1, 0, 0], [4, 4, 0], [9, 4, 0]) == pytest.approx(5.0)
    # collinear with a gap
    assert segment_distance([0, 0, 0], [1, 0, 0], [3.5, 0, 0], [5, 0, 0]) == pytest.approx(2.5)
    # skew, perpendicular, crossing over each other at height 2
    assert segment_distance([-1, 0, 0], [1, 0, 0], [0, -1, 2], [0, 1, 2]) == pytest.approx(2.0)
    # intersecting
    assert segment_distance([-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0]) == 0.0
    # a point and a segment; two points
    assert segment_distance([0, 5, 0], [0, 5, 0], [-1, 0, 0], [1, 0, 0]) == pytest.approx(5.0)
    assert segment_distance([1, 2, 3], [1, 2, 3], [4, 6, 3], [4, 6, 3]) == pytest.approx(5.0)
    # the closest point of the lines lies outside both segments
    assert segment_distance([0, 0, 0], [1, 0, 0], [3, -1, 1], [3, 1, 1]) == pytest.approx(
        math.hypot(2.0, 1.0)
    )


def test_random_segments_match_dense_sampling() -> None:
    rng = np.random.default_rng(5)
    for _ in range(60):
        p0, p1, q0, q1 = rng.normal(scale=20.0, size=(4, 3))
        exact = float(segment_distance(p0, p1, q0, q1))
        brute = brute_distance(p0, p1, q0, q1)
        # sampling can only overestimate, by at most half a grid step on each segment
        step = (np.linalg.norm(p1 - p0) + np.linalg.norm(q1 - q0)) / 800
        assert exact <= brute + 1e-9
        assert brute - exact <= step


def test_vectorised_and_broadcast() -> None:
    rng = np.random.default_rng(9)
    p0, p1, q0, q1 = rng.normal(size=(4, 5, 7, 3))
    batched = segment_distance(p0, p1, q0, q1)
    assert batched.shape == (5, 7)
    for index in np.ndindex(5, 7):
        assert batched[index] == pytest.approx(
            float(segment_distance(p0[index], p1[index], q0[index], q1[index])), abs=1e-12
        )
    # one segment against many
    many = segment_distance(p0[0, 0], p1[0, 0], q0, q1)
    assert many.shape == (5, 7)
    assert many[2, 3] == pytest.approx(
        float(segment_distance(p0[0, 0], p1[0, 0], q0[2, 3], q1[2, 3]))
    )


coordinate = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coordinate, coordinate, coordinate).map(np.array)


@SETTINGS
@given(point, point, point, point)
def test_properties(p0, p1, q0, q1) -> None:
    d = float(segment_distance(p0, p1, q0, q1))
    assert d >= 0.0
    # symmetric under swapping the segments and reversing either
    assert float(segment_distance(q0, q1, p0, p1)) == pytest.approx(d, abs=1e-9)
    assert float(segment_distance(p1, p0, q1, q0)) == pytest.approx(d, abs=1e-9)
    # no larger than any endpoint-to-segment distance, and at least the distance of the lines'
    # convex hulls (here: no smaller than the dense sampling minus its step)
    for x, a, b in ((p0, q0, q1), (p1, q0, q1), (q0, p0, p1), (q1, p0, p1)):
        assert d <= point_segment(x, a, b) + 1e-9
    brute = brute_distance(p0, p1, q0, q1, samples=201)
    step = (np.linalg.norm(p1 - p0) + np.linalg.norm(q1 - q0)) / 200
    assert d <= brute + 1e-9 and brute - d <= step + 1e-9
    # invariant under a rigid motion
    rotation = np.array([[0.0, -1.0, 0.0], [0.6, 0.0, -0.8], [0.8, 0.0, 0.6]])
    shift = np.array([3.0, -7.0, 11.0])
    moved = segment_distance(*(rotation @ v + shift for v in (p0, p1, q0, q1)))
    assert float(moved) == pytest.approx(d, abs=1e-7)


@SETTINGS
@given(point, point, st.floats(0.0, 30.0), st.floats(-2.0, 2.0), st.floats(0.01, 3.0))
def test_parallel_and_collinear_segments(p0, offset, gap, shift, scale) -> None:
    """Exactly parallel segments (the singular case of the line system) match sampling."""
    direction = np.array([1.0, 2.0, -2.0]) / 3.0
    p1 = p0 + 20.0 * direction
    side = np.cross(direction, offset if np.linalg.norm(np.cross(direction, offset)) > 1e-6
                    else np.array([0.0, 0.0, 1.0]))  # fmt: skip
    side = side / np.linalg.norm(side) * gap
    q0 = p0 + side + shift * 20.0 * direction
    q1 = q0 + scale * 20.0 * direction * (1 if shift >= 0 else -1)
    d = float(segment_distance(p0, p1, q0, q1))
    brute = brute_distance(p0, p1, q0, q1, samples=401)
    assert d <= brute + 1e-9
    assert brute - d <= (20.0 + 20.0 * scale) / 400 + 1e-9


def test_nearly_parallel_segments_are_exact() -> None:
    """Angles down to 1e-9 rad: the distance still matches the geometry to 1e-9 mm."""
    for angle in (1e-3, 1e-6, 1e-9, 0.0):
        p0, p1 = np.array([0.0, 0.0, 0.0]), np.array([100.0, 0.0, 0.0])
        q0 = np.array([20.0, 5.0, 0.0])
        q1 = q0 + 50.0 * np.array([math.cos(angle), math.sin(angle), 0.0])
        # the closest point is q0's foot on p (the lines diverge with q): distance 5
        assert float(segment_distance(p0, p1, q0, q1)) == pytest.approx(5.0, abs=1e-9)


def test_segment_distance_input_errors() -> None:
    good = np.zeros(3)
    with pytest.raises(ValueError, match=r"p0 must have shape \(\.\.\., 3\)"):
        segment_distance(np.zeros(2), good, good, good)
    with pytest.raises(ValueError, match="q1 must be finite"):
        segment_distance(good, good, good, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="broadcast"):
        segment_distance(np.zeros((2, 3)), np.zeros((3, 3)), good, good)
    with pytest.raises(TypeError, match="numbers"):
        segment_distance("abc", good, good, good)


# --------------------------------------------------------------------------------------------
# The capsule table and the capsules of a pose
# --------------------------------------------------------------------------------------------


def test_table_covers_every_link_with_its_own_points() -> None:
    assert set(LINK_CAPSULES) == set(LINK_NAMES)
    assert CONTACT_LINKS == ("crank_1", "crank_2", "intermediate", "distal")
    assert set(TRANSMISSION_LINKS) < set(LINK_NAMES)
    for link, capsules in LINK_CAPSULES.items():
        assert capsules, link
        for a, b, radius in capsules:
            assert a in POINT_NAMES and b in POINT_NAMES
            assert 0.0 < radius < 10.0
            # the palm bracket ends at P1 on the O1 axis, the axis the palm carries
            carried = set(LINK_POINTS[link]) | ({"P1"} if link == "palm" else set())
            assert {a, b} <= carried, (link, a, b)
    # each contact link carries its contact point S_i inside one of its capsules
    geometry = finger_geometry(HOME, HAND.finger)
    points = dict(zip(POINT_NAMES, geometry.points, strict=True))
    for k, link in enumerate(CONTACT_LINKS):
        distances = [
            point_segment(points[f"S{k + 1}"], points[a], points[b])
            for a, b, _ in LINK_CAPSULES[link]
        ]
        assert min(distances) < 1e-9, link


def test_capsules_move_rigidly_with_their_links() -> None:
    """In its link's frame every capsule is the same at every pose: it belongs to that link.

    Except the actuator's: P10, where its cylinder and rod meet, is the moving midpoint of the
    prismatic joint (its length changes with d0).
    """
    rng = np.random.default_rng(2)
    q = HOME + rng.uniform(-0.4, 0.4, size=(20, 4))
    geometry = finger_geometry(q, HAND.finger)
    assert np.all(geometry.ok)
    capsules = finger_capsules(geometry)
    rigid = ~np.isin(capsules.link, ["actuator_cylinder", "actuator_rod"])
    frames = geometry.link_frames[:, capsules.link_index[rigid]]  # (20, n, 4, 4)
    inverse = np.linalg.inv(frames)

    def local(x: np.ndarray) -> np.ndarray:
        return np.einsum("pnij,pnj->pni", inverse[..., :3, :3], x) + inverse[..., :3, 3]

    for ends in (capsules.start[:, rigid], capsules.end[:, rigid]):
        local_ends = local(ends)
        assert np.max(np.abs(local_ends - local_ends[0])) < 1e-9
    # and the actuator's capsules do follow P9, P10, P11 at each pose
    k = list(capsules.link).index("actuator_rod")
    assert np.allclose(capsules.start[:, k], geometry.point("P9"))
    assert np.allclose(capsules.end[:, k], geometry.point("P10"))


def test_finger_capsules_of_a_batch() -> None:
    q = np.broadcast_to(HOME, (2, 3, 4)).copy()
    q[1, 2, 2] += 0.5
    geometry = finger_geometry(q, HAND.finger)
    capsules = finger_capsules(geometry)
    n = sum(len(v) for v in LINK_CAPSULES.values())
    assert isinstance(capsules, Capsules) and capsules.count == n
    assert capsules.start.shape == capsules.end.shape == (2, 3, n, 3)
    assert capsules.radius.shape == capsules.link.shape == capsules.finger.shape == (n,)
    assert np.all(capsules.finger == 0)
    names = [LINK_NAMES[i] for i in capsules.link_index]
    assert list(capsules.link) == names
    # the intermediate phalanx runs from O6 to O7 at every pose of the batch
    k = names.index("intermediate")
    assert np.allclose(capsules.start[..., k, :], geometry.point("O6"))
    assert np.allclose(capsules.end[..., k, :], geometry.point("O7"))
    with pytest.raises(ValueError):
        capsules.start[0, 0, 0, 0] = 1.0  # read-only
    with pytest.raises(TypeError, match="FingerGeometry"):
        finger_capsules(q)


def test_hand_capsules_are_the_finger_capsules_placed_on_the_palm() -> None:
    q = grasp_configuration("spherical", HAND)
    pose = hand_pose(q, HAND)
    capsules = hand_capsules(pose)
    n = sum(len(v) for v in LINK_CAPSULES.values())
    assert capsules.start.shape == (3 * n, 3)
    assert list(capsules.finger) == [0] * n + [1] * n + [2] * n
    for finger, frame in enumerate(base_frames(HAND)):
        alone = finger_capsules(finger_geometry(q[finger], HAND.finger))
        placed = alone.start @ frame[:3, :3].T + frame[:3, 3]
        assert np.allclose(capsules.start[finger * n : (finger + 1) * n], placed, atol=1e-12)
        assert np.array_equal(capsules.radius[finger * n : (finger + 1) * n], alone.radius)
    with pytest.raises(TypeError, match="HandPose"):
        hand_capsules(q)


def test_the_documented_sizes_fit_the_mechanism_at_home() -> None:
    """The reasons given for the radii (kinematics/README.md, 'Link shapes'), measured."""
    design = HAND.finger
    geometry = finger_geometry(HOME, design)
    p = dict(zip(POINT_NAMES, geometry.points, strict=True))
    phalanx = LINK_CAPSULES["intermediate"][0][2]
    rod_radius = LINK_CAPSULES["rssr_rod"][0][2]
    crank = LINK_CAPSULES["crank_1"][0][2]
    # the RSSR rod and the five-bar coupler end at the transmission's arms, c2 and c1 from the
    # intermediate phalanx's axis: the phalanx (radius 4.5) leaves them 10.2 mm clear
    rod = float(segment_distance(p["P7"], p["P8"], p["O6"], p["O7"]))
    coupler = float(segment_distance(p["P3"], p["P4"], p["O6"], p["O7"]))
    assert rod == pytest.approx(design.c2, abs=1e-9)
    assert coupler == pytest.approx(design.c1, abs=1e-9)
    assert rod - phalanx - rod_radius == pytest.approx(10.2, abs=1e-9)
    # the cranks stand 2 rho = 30.9 mm apart, either side of the finger plane: 6.9 mm clear of
    # the phalanx
    cranks_apart = float(np.linalg.norm(p["O2"] - p["O5"]))
    assert cranks_apart == pytest.approx(30.88, abs=0.01)
    assert cranks_apart / 2.0 - crank - phalanx == pytest.approx(6.94, abs=0.01)
    # the five-bar coupler starts at P3, 2.02 mm above the palm face: 0.72 mm clear of it
    height = hand_pose(np.tile(HOME, (3, 1)), HAND).points[0, POINT_NAMES.index("P3"), 2]
    assert height == pytest.approx(2.02, abs=0.005)
    assert height - rod_radius == pytest.approx(0.72, abs=0.005)

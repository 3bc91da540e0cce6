"""Tests of kinematics.interference: which pairs are checked, the clearances, the issue's cases.

Clearances are checked against an independent brute force (dense sampling of every capsule's
segment, and of the palm's signed distance written out case by case here); the issue's cases
(issue 10: theta1 = -100 deg through the palm, theta6 = 315 deg folding into it, fingers passing
through each other at theta6 about 194-213 deg) are built from the joint angles the issue names.
"""

from __future__ import annotations

import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = str(Path(__file__).resolve().parent.parent)
if REPO not in sys.path:
    sys.path.insert(0, REPO)

from kinematics.hand import (  # noqa: E402
    GRASP_NAMES,
    HandParams,
    grasp_configuration,
    hand_pose,
    solve_fingertip_ik,
)
from kinematics.interference import (  # noqa: E402
    CONCURRENT_POINTS,
    FINGER_JOINTS,
    HOUSED_LINKS,
    INTERFERENCE_TOLERANCE_MM,
    PALM_MOUNTED_LINKS,
    PALM_PIVOTS,
    excluded_finger_pairs,
    finger_interference,
    hand_interference,
    pose_interference,
)
from kinematics.link_shapes import LINK_CAPSULES, hand_capsules  # noqa: E402
from kinematics.spherical_finger import (  # noqa: E402
    LINK_NAMES,
    POINT_NAMES,
    finger_geometry,
    home_configuration,
)
from kinematics.status import Status  # noqa: E402

DEG = math.pi / 180.0
HAND = HandParams()
HOME = home_configuration(HAND.finger)
LIMITS = HAND.joint_limits


def all_fingers(**deg: float) -> np.ndarray:
    """(3, 4): every finger at home but for the joints given in degrees (absolute)."""
    q = np.tile(HOME, (3, 1))
    for k, name in enumerate(("theta1", "theta2", "theta6", "theta7")):
        if name in deg:
            q[:, k] = deg[name] * DEG
    return q


# --------------------------------------------------------------------------------------------
# An independent brute force
# --------------------------------------------------------------------------------------------


def sampled(a: np.ndarray, b: np.ndarray, count: int) -> np.ndarray:
    return a + np.linspace(0.0, 1.0, count)[:, None] * (b - a)


def palm_sdf(points: np.ndarray, radius: float, thickness: float) -> np.ndarray:
    """Signed distance to the solid disc, case by case (inside, beside, above/below, corner)."""
    rho = np.hypot(points[:, 0], points[:, 1])
    z = points[:, 2]
    out = np.empty(len(points))
    for i, (r, h) in enumerate(zip(rho, z, strict=True)):
        within = r <= radius
        between = -thickness <= h <= 0.0
        if within and between:
            out[i] = -min(radius - r, -h, h + thickness)
        elif within:
            out[i] = h if h > 0.0 else -thickness - h
        elif between:
            out[i] = r - radius
        else:
            dz = h if h > 0.0 else -thickness - h
            out[i] = math.hypot(r - radius, dz)
    return out


def brute_clearances(q: np.ndarray, result, count: int = 101) -> tuple[np.ndarray, np.ndarray]:
    """(clearance, bound) of every checked pair of one hand posture by dense sampling; the
    sampling overestimates each by at most ``bound``."""
    capsules = hand_capsules(hand_pose(q, HAND))
    by_link: dict[tuple[int, str], list[int]] = {}
    for c, (finger, link) in enumerate(zip(capsules.finger, capsules.link, strict=True)):
        by_link.setdefault((int(finger), str(link)), []).append(c)
    values, bounds = [], []
    for pair in result.checked_pairs:
        best, bound = math.inf, 0.0
        for i in by_link[(pair.finger_a, pair.link_a)]:
            a, b = capsules.start[i], capsules.end[i]
            if pair.with_palm:
                pivot = LINK_CAPSULES[pair.link_a][0][0] in PALM_PIVOTS
                r = capsules.radius[i]
                if pivot:  # documented: beyond one radius from the pivot, the centre line
                    a = a + min(1.0, r / np.linalg.norm(b - a)) * (b - a)
                points = sampled(a, b, 20 * count)
                value = float(palm_sdf(points, HAND.palm_radius, HAND.palm_thickness).min())
                best = min(best, value - (0.0 if pivot else r))
                bound = max(bound, float(np.linalg.norm(b - a)) / (20 * count))
                continue
            for j in by_link[(pair.finger_b, pair.link_b)]:
                pa = sampled(a, b, count)
                pb = sampled(capsules.start[j], capsules.end[j], count)
                d = float(np.min(np.linalg.norm(pa[:, None] - pb[None], axis=-1)))
                best = min(best, d - capsules.radius[i] - capsules.radius[j])
                step = np.linalg.norm(b - a) + np.linalg.norm(capsules.end[j] - capsules.start[j])
                bound = max(bound, float(step) / (2 * (count - 1)))
        values.append(best)
        bounds.append(bound)
    return np.array(values), np.array(bounds)


# --------------------------------------------------------------------------------------------
# Which pairs are checked
# --------------------------------------------------------------------------------------------


def test_checked_and_excluded_pairs_partition_the_finger() -> None:
    result = finger_interference(HOME, HAND)
    within = {(p.link_a, p.link_b) for p in result.checked_pairs if not p.with_palm}
    excluded = excluded_finger_pairs()
    every = {
        tuple(sorted((a, b), key=LINK_NAMES.index))
        for a, b in itertools.combinations(LINK_NAMES, 2)
    }
    assert within | set(excluded) == every and not within & set(excluded)
    # every joint and every concurrent pivot is excluded, with its reason
    for a, b, point in FINGER_JOINTS:
        assert point in excluded[tuple(sorted((a, b), key=LINK_NAMES.index))]
    # housed links are checked against nothing; palm-mounted ones not against the palm
    for pair in result.checked_pairs:
        assert pair.link_a not in HOUSED_LINKS and pair.link_b not in HOUSED_LINKS
        if pair.with_palm:
            assert pair.link_a not in PALM_MOUNTED_LINKS
    palm_links = {p.link_a for p in result.checked_pairs if p.with_palm}
    assert palm_links == set(LINK_NAMES) - set(PALM_MOUNTED_LINKS)
    assert {"crank_1", "crank_2", "coupler", "intermediate", "distal"} <= palm_links


def test_excluded_joint_pairs_touch_by_construction() -> None:
    """Links sharing a joint, or meeting where joints coincide, overlap at every pose: checking
    them would flag every pose (so the exclusion hides nothing that could be avoided)."""
    rng = np.random.default_rng(4)
    q = np.vstack([HOME, HOME + rng.uniform(-0.5, 0.5, size=(5, 4))])
    geometry = finger_geometry(q, HAND.finger)
    assert np.all(geometry.ok)
    points = [dict(zip(POINT_NAMES, p, strict=True)) for p in geometry.points]
    joined = {tuple(sorted((a, b), key=LINK_NAMES.index)) for a, b, _ in FINGER_JOINTS}
    for group in CONCURRENT_POINTS:
        links = {x for a, b, p in FINGER_JOINTS if p in group for x in (a, b)}
        joined |= {
            tuple(sorted(pair, key=LINK_NAMES.index)) for pair in itertools.combinations(links, 2)
        }
    for a, b in joined:
        for p in points:
            gap = min(
                float(np.min(np.linalg.norm(
                    sampled(p[ca], p[cb], 51)[:, None] - sampled(p[da], p[db], 51)[None], axis=-1
                ))) - ra - rb
                for ca, cb, ra in LINK_CAPSULES[a]
                for da, db, rb in LINK_CAPSULES[b]
            )  # fmt: skip
            assert gap < 0.0, (a, b, gap)


# --------------------------------------------------------------------------------------------
# Clearances against the brute force
# --------------------------------------------------------------------------------------------


def test_pair_clearances_match_dense_sampling() -> None:
    rng = np.random.default_rng(12)
    postures = [grasp_configuration("spherical", HAND), all_fingers(theta6=205.0)]
    while len(postures) < 5:
        q = np.tile(HOME, (3, 1)) + rng.uniform(-0.7, 0.7, size=(3, 4))
        q[:, 0] = HOME[0] + rng.uniform(-0.3, 1.2, size=3)
        if np.all(hand_pose(q, HAND).ok):
            postures.append(q)
    for q in postures:
        result = hand_interference(q, HAND)
        brute, bound = brute_clearances(q, result)
        exact = np.asarray(result.pair_clearance)
        assert np.all(exact <= brute + 1e-6)
        assert np.all(brute - exact <= bound + 1e-6)
        assert float(result.clearance) == pytest.approx(float(exact.min()))


def test_vectorised_equals_one_pose_at_a_time() -> None:
    rng = np.random.default_rng(8)
    q = np.tile(HOME, (2, 3, 3, 1)) + rng.uniform(-0.6, 0.6, size=(2, 3, 3, 4))
    batch = hand_interference(q, HAND)
    assert batch.clearance.shape == batch.status.shape == batch.reason.shape == (2, 3)
    assert batch.colliding_links.shape == batch.link_clearance.shape == (2, 3, 3, len(LINK_NAMES))
    assert batch.finger_status.shape == (2, 3, 3)
    for index in np.ndindex(2, 3):
        single = hand_interference(q[index], HAND)
        assert np.array_equal(single.pair_clearance, batch.pair_clearance[index], equal_nan=True)
        assert single.status == batch.status[index] and single.reason == batch.reason[index]
        assert np.array_equal(single.colliding_links, batch.colliding_links[index])
        assert single.pairs == batch.pairs_at(*index)
    assert pose_interference(hand_pose(q, HAND), HAND).reason.tolist() == batch.reason.tolist()


def test_finger_alone_equals_its_pairs_in_the_hand() -> None:
    q = all_fingers(theta6=300.0)
    q[1, 2] = 200.0 * DEG
    hand = hand_interference(q, HAND)
    for finger in range(3):
        alone = finger_interference(q[finger], HAND, finger=finger)
        index = {p: k for k, p in enumerate(hand.checked_pairs)}
        for k, pair in enumerate(alone.checked_pairs):
            assert pair.finger_a == finger and pair.finger_b in (finger, None)
            assert alone.pair_clearance[k] == pytest.approx(hand.pair_clearance[index[pair]])


def test_links_reported_and_coloured_agree() -> None:
    result = hand_interference(all_fingers(theta6=315.0), HAND)
    pairs = result.pairs
    assert pairs and all(p.clearance < -INTERFERENCE_TOLERANCE_MM for p in pairs)
    assert [p.clearance for p in pairs] == sorted(p.clearance for p in pairs)
    marked = np.zeros_like(result.colliding_links)
    for p in pairs:
        marked[p.finger_a, LINK_NAMES.index(p.link_a)] = True
        if not p.with_palm:
            marked[p.finger_b, LINK_NAMES.index(p.link_b)] = True
    assert np.array_equal(marked, result.colliding_links)
    assert pairs[0].description == str(result.reason)
    assert float(result.clearance) == pytest.approx(pairs[0].clearance)
    # per-link clearance: the worst pair of each link
    for p in pairs:
        assert result.link_clearance[p.finger_a, LINK_NAMES.index(p.link_a)] <= p.clearance


# --------------------------------------------------------------------------------------------
# Free poses and the issue's cases
# --------------------------------------------------------------------------------------------


def test_home_and_the_presets_are_free() -> None:
    for name in GRASP_NAMES:
        result = hand_interference(grasp_configuration(name, HAND), HAND)
        assert result.status == Status.OK.value and result.reason == "", (name, result.reason)
        assert not np.any(result.colliding_links)
        assert float(result.clearance) > 0.5  # the tightest: the five-bar coupler over the palm
        assert list(result.finger_status) == ["ok"] * 3
    alone = finger_interference(HOME, HAND)
    assert alone.ok and alone.finger_status == "ok" and alone.colliding_links.shape == (15,)


def test_issue_theta1_minus_100_deg_passes_through_the_palm() -> None:
    q = HOME.copy()
    q[0] = -100.0 * DEG
    assert not LIMITS[0, 0] <= q[0] <= LIMITS[0, 1]  # outside theta1's stops
    result = finger_interference(q, HAND)
    assert result.status == Status.INTERFERENCE.value
    worst = result.pairs[0]
    assert worst.with_palm and worst.link_a in ("crank_1", "crank_2")
    # the finger is swung under the palm: each crank runs from the O1 axis on the face to below
    # the palm's bottom, inside its disc, so its centre line crosses the whole thickness: the
    # depth is half the thickness
    pose = hand_pose(np.tile(q, (3, 1)), HAND)
    o3 = pose.points[0, POINT_NAMES.index("O3")]
    assert o3[2] < -HAND.palm_thickness and math.hypot(*o3[:2]) < HAND.palm_radius
    assert worst.clearance == pytest.approx(-HAND.palm_thickness / 2.0, abs=1e-6)
    assert "finger 1 crank 1 passes through the palm by 10 mm" == str(result.reason)
    hand = hand_interference(np.tile(q, (3, 1)), HAND)
    assert list(hand.finger_status) == ["interference"] * 3


def test_issue_theta6_315_deg_folds_the_finger_into_the_palm() -> None:
    q = HOME.copy()
    q[2] = 315.0 * DEG
    assert q[2] > LIMITS[2, 1]  # outside theta6's stops
    result = finger_interference(q, HAND)
    assert result.status == Status.INTERFERENCE.value
    worst = result.pairs[0]
    assert worst.with_palm and worst.link_a == "distal"
    # the folded distal phalanx points down through the palm: its centre line crosses the
    # palm's mid-plane, so it is inside by half the thickness plus its radius
    tip = hand_pose(np.tile(q, (3, 1)), HAND).fingertips[0]
    assert tip[2] < -HAND.palm_thickness / 2.0
    assert worst.clearance == pytest.approx(-HAND.palm_thickness / 2.0 - 4.5, abs=1e-6)
    assert str(result.reason) == "finger 1 distal phalanx passes through the palm by 14.5 mm"
    # it also folds into its own finger: the distal phalanx through the proximal link
    links = {(p.link_a, p.link_b) for p in result.pairs}
    assert ("proximal", "distal") in links


def test_issue_fingers_pass_through_each_other_near_theta6_200_deg() -> None:
    """All three fingers at the same theta6: fingers 2 and 3 (facing each other at 60 deg)
    meet with their distal phalanges from theta6 about 190-195 deg on."""
    theta6 = np.arange(150.0, 226.0, 1.0)
    q = np.stack([all_fingers(theta6=t) for t in theta6])
    result = hand_interference(q, HAND)
    flagged = theta6[result.status == Status.INTERFERENCE.value]
    assert flagged.size and np.all(np.diff(flagged) == 1.0)  # one band, to the upper stop
    onset = float(flagged[0])
    assert 185.0 <= onset <= 200.0  # the issue saw it from about 194 deg
    at_200 = hand_interference(all_fingers(theta6=200.0), HAND)
    worst = at_200.pairs[0]
    assert (worst.finger_a, worst.link_a, worst.finger_b, worst.link_b) == (
        1,
        "distal",
        2,
        "distal",
    )
    assert str(at_200.reason).startswith("finger 2 distal phalanx intersects finger 3 distal")
    assert 200.0 * DEG <= LIMITS[2, 1]  # inside theta6's stops: only the check flags it
    # the contact itself (clearance within the tolerance) is not interference
    lo, hi = (onset - 1.0) * DEG, onset * DEG
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        clear = float(hand_interference(all_fingers(theta6=mid / DEG), HAND).clearance)
        lo, hi = (mid, hi) if clear > 0.0 else (lo, mid)
    touching = hand_interference(all_fingers(theta6=lo / DEG), HAND)
    assert abs(float(touching.clearance)) < 1e-6 and touching.status == Status.OK.value


def test_finger_2_tip_on_finger_3_distal_axis() -> None:
    """Built from geometry: finger 2's fingertip placed on finger 3's distal axis (its contact
    point S4) overlaps finger 3's distal phalanx by both radii."""
    posture = np.tile(HOME, (3, 1))
    posture[2, 2] = HOME[2] + 55.0 * DEG
    s4 = hand_pose(posture, HAND).contact_points[2, 3]
    solved = solve_fingertip_ik(s4, HAND, finger=1, avoid_interference=False)
    assert solved.ok, solved.reason
    posture[1] = solved.q
    result = hand_interference(posture, HAND)
    pair = next(p for p in result.pairs if {p.finger_a, p.finger_b} == {1, 2})
    assert {(pair.finger_a, pair.link_a), (pair.finger_b, pair.link_b)} == {
        (1, "distal"),
        (2, "distal"),
    }
    assert pair.clearance == pytest.approx(-2.0 * 4.5, abs=1e-6)
    assert pair.description == "finger 2 distal phalanx intersects finger 3 distal phalanx by 9 mm"


def test_a_pose_that_does_not_assemble_reports_the_engine() -> None:
    q = HOME.copy()
    q[1] = 0.3  # beyond the 4R's change point
    alone = finger_interference(q, HAND)
    assert alone.status == Status.OUTSIDE_JOINT_LIMITS.value
    assert math.isnan(float(alone.clearance)) and not np.any(alone.colliding_links)
    assert str(alone.reason).startswith("finger 1: ")
    hand_q = all_fingers(theta6=200.0)
    hand_q[0, 1] = 0.3
    hand = hand_interference(hand_q, HAND)
    assert hand.status == Status.OUTSIDE_JOINT_LIMITS.value
    assert "finger 2 distal phalanx intersects finger 3" in str(hand.reason)  # still checked
    assert list(hand.finger_status) == ["outside_joint_limits", "interference", "interference"]
    assert np.all(np.isnan(hand.link_clearance[0]))
    assert np.isfinite(float(hand.clearance))


def test_input_errors() -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 3, 4\)"):
        hand_interference(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="finite"):
        hand_interference(np.full((3, 4), np.nan))
    with pytest.raises(ValueError, match=r"\(\.\.\., 4\)"):
        finger_interference(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        finger_interference([0.0, np.inf, 0.0, 0.0])
    with pytest.raises(ValueError, match="0, 1 or 2"):
        finger_interference(HOME, finger=3)
    with pytest.raises(TypeError, match="HandParams"):
        hand_interference(np.tile(HOME, (3, 1)), hand="default")
    with pytest.raises(TypeError, match="HandPose"):
        pose_interference(np.tile(HOME, (3, 1)))
    batch = hand_interference(np.tile(HOME, (2, 3, 1)))
    with pytest.raises(ValueError, match="pairs_at"):
        batch.pairs  # noqa: B018
    # a design given as a finger means that finger on the default palm
    assert finger_interference(HOME, HAND.finger).status == "ok"


def test_segment_to_palm_distance_matches_sampling_everywhere() -> None:
    """Random segments around the whole palm (over it, beside its rim, through it, below it)
    against the case-by-case signed distance sampled densely along each segment."""
    from kinematics.interference import _segment_palm_distance

    rng = np.random.default_rng(30)
    radius, thickness = HAND.palm_radius, HAND.palm_thickness
    centres = np.column_stack([
        rng.uniform(-120.0, 120.0, size=(400, 2)), rng.uniform(-45.0, 25.0, size=400)
    ])  # fmt: skip
    a = centres + rng.normal(scale=25.0, size=(400, 3))
    b = centres + rng.normal(scale=25.0, size=(400, 3))
    b[:20] = a[:20]  # points
    exact = _segment_palm_distance(a, b, radius, thickness)
    for k in range(400):
        samples = palm_sdf(sampled(a[k], b[k], 4001), radius, thickness)
        step = float(np.linalg.norm(b[k] - a[k])) / 4000
        assert exact[k] <= samples.min() + 1e-7
        assert samples.min() - exact[k] <= step + 1e-7

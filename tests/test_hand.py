"""Tests of kinematics.hand: placement, grasp presets, hand pose and the fingertip IK."""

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

from kinematics import hand  # noqa: E402
from kinematics import paper_equations as pe  # noqa: E402
from kinematics.hand import (  # noqa: E402
    GRASP_NAMES,
    GRASP_PRESETS,
    HandParams,
    base_frames,
    finger_centres,
    grasp_configuration,
    hand_pose,
    solve_fingertip_ik,
)
from kinematics.interference import finger_interference, hand_interference  # noqa: E402
from kinematics.spherical_finger import (  # noqa: E402
    LINK_NAMES,
    POINT_NAMES,
    SphericalFingerParams,
    finger_geometry,
    home_configuration,
)
from kinematics.spherical_finger_model import finger_model  # noqa: E402
from kinematics.status import Status  # noqa: E402

DEG = math.pi / 180.0
PARAMS = HandParams()
LIMITS = PARAMS.joint_limits
HOME = home_configuration(PARAMS.finger)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
#: the round-trip requirement (mm): the IK's own ok tolerance (IK_TIP_TOLERANCE_MM = 1e-9) with
#: room for the independent recomputation through hand_pose; achieved <= 2.5e-13 mm.
ROUND_TRIP_MM = 2e-9


def hand_at(finger: int, x: np.ndarray) -> np.ndarray:
    """(3, 4) hand posture: every finger at home, ``finger`` at (theta1 home, *x)."""
    q = np.tile(HOME, (3, 1))
    q[finger, 1:] = x
    return q


def fingertip(finger: int, x: np.ndarray, params: HandParams = PARAMS) -> np.ndarray:
    return hand_pose(hand_at(finger, x), params).fingertips[finger]


def within_limits(q: np.ndarray, params: HandParams = PARAMS) -> bool:
    limits = params.joint_limits
    return bool(np.all(q >= limits[:, 0] - 1e-15) and np.all(q <= limits[:, 1] + 1e-15))


# --------------------------------------------------------------------------------------------
# The IK's fingertip model against the engine
# --------------------------------------------------------------------------------------------


def test_fingertip_model_matches_the_engine() -> None:
    rng = np.random.default_rng(7)
    x = rng.uniform(LIMITS[1:, 0], LIMITS[1:, 1], size=(500, 3))
    design = PARAMS.finger
    k = finger_model(design)
    geometry = finger_geometry(np.column_stack([np.full(500, HOME[0]), x]), design)
    assert np.all(geometry.ok)
    assert np.max(np.abs(hand._tip(x, design, k) - geometry.fingertip)) < 1e-12  # 5.7e-14
    p6, _, y_c, _ = hand._coupler(x[:, 0], design, k)
    coupler = geometry.link_frames[:, LINK_NAMES.index("coupler")]
    assert np.max(np.abs(y_c - coupler[:, :3, 1])) < 1e-13  # 2e-15
    assert np.max(np.abs(p6 - geometry.points[:, POINT_NAMES.index("P6")])) < 1e-13  # 7e-15
    # the finger plane (normal y_c) passes through C and holds the phalanges
    for name in ("P6", "O7", "tip", "S3", "S4"):
        offset = np.sum(geometry.points[:, POINT_NAMES.index(name)] * y_c, axis=-1)
        assert np.max(np.abs(offset)) < 1e-11, name


def test_fingertip_jacobian_matches_central_differences() -> None:
    design = PARAMS.finger
    k = finger_model(design)
    x = np.array([-95.0, 160.0, 120.0]) * DEG
    _, jac = hand._tip_and_jacobian(x, design, k)
    h = 1e-6
    numeric = np.column_stack(
        [
            (hand._tip(x + h * e, design, k) - hand._tip(x - h * e, design, k)) / (2 * h)
            for e in np.eye(3)
        ]
    )
    assert np.allclose(jac, numeric, rtol=0, atol=1e-6)


# --------------------------------------------------------------------------------------------
# Fingertip IK: round trips
# --------------------------------------------------------------------------------------------


def joint_value(low: float, high: float) -> st.SearchStrategy[float]:
    return st.one_of(st.floats(low, high, allow_nan=False), st.sampled_from([low, high]))


poses = st.tuples(
    st.sampled_from([0, 1, 2]),
    joint_value(*LIMITS[1]),
    joint_value(*LIMITS[2]),
    joint_value(*LIMITS[3]),
)


def free(finger: int, x: np.ndarray, params: HandParams = PARAMS) -> bool:
    """The finger alone at (theta1 home, *x) is free of interference (with itself, the palm)."""
    q = np.array([home_configuration(params.finger)[0], *x])
    return bool(finger_interference(q, params, finger=finger).ok)


@SETTINGS
@given(poses)
def test_round_trip_in_the_palm_frame(case: tuple[int, float, float, float]) -> None:
    """The kinematic solution (interference not checked) of any pose within the limits."""
    finger, *x = case
    target = fingertip(finger, np.array(x))
    result = solve_fingertip_ik(target, PARAMS, finger=finger, avoid_interference=False)
    assert result.ok, result.reason
    assert result.status == Status.OK.value and result.reason == ""
    assert result.tip_error <= ROUND_TRIP_MM
    assert result.q.shape == (4,) and result.q[0] == HOME[0]
    assert within_limits(result.q)
    reached = hand_pose(hand_at(finger, result.q[1:])).fingertips[finger]
    assert np.linalg.norm(reached - target) <= ROUND_TRIP_MM
    assert np.linalg.norm(result.tip - target) <= ROUND_TRIP_MM


@settings(max_examples=25, deadline=None)
@given(poses)
def test_round_trip_in_the_finger_frame(case: tuple[int, float, float, float]) -> None:
    finger, *x = case
    q = np.array([HOME[0], *x])
    target = finger_geometry(q, PARAMS.finger).fingertip
    result = solve_fingertip_ik(
        target, PARAMS, finger=finger, frame="finger", avoid_interference=False
    )
    assert result.ok, result.reason
    assert np.linalg.norm(finger_geometry(result.q, PARAMS.finger).fingertip - target) <= 1e-6


@SETTINGS
@given(poses)
def test_round_trip_of_free_poses_with_the_interference_check(
    case: tuple[int, float, float, float],
) -> None:
    """A pose free of interference is found again with the check on; its solution is free."""
    finger, *x = case
    x = np.array(x)
    target = fingertip(finger, x)
    result = solve_fingertip_ik(target, PARAMS, finger=finger)
    assert within_limits(result.q) and np.all(np.isfinite(result.q))
    assert bool(finger_interference(result.q, PARAMS, finger=finger).ok) or not result.ok
    if free(finger, x):
        assert result.ok, result.reason
        assert result.tip_error <= ROUND_TRIP_MM
    else:  # an interfering pose: a free solution (other elbow) or the interference status
        assert result.ok or result.status == Status.INTERFERENCE.value, result.reason


def test_round_trip_at_the_presets_and_the_straight_finger() -> None:
    for name in GRASP_NAMES:
        q = grasp_configuration(name)
        tips = hand_pose(q).fingertips
        for finger in range(3):
            result = solve_fingertip_ik(tips[finger], finger=finger)
            assert result.ok, (name, finger, result.reason)
            assert np.allclose(result.q, q[finger], atol=1e-6)


def test_a_dragged_target_stays_on_its_branch_when_both_elbows_are_allowed() -> None:
    wide = HandParams(theta7_flexion=(-45.0 * DEG, 90.0 * DEG))
    up = np.array([-100.0 * DEG, 170.0 * DEG, 130.0 * DEG])
    target = fingertip(0, up, wide)
    # the same tip with the other elbow: phi7 -> -phi7 about the line P6 -> tip
    first = solve_fingertip_ik(target, wide, finger=0, initial=np.array([HOME[0], *up]))
    assert first.ok and np.allclose(first.q[1:], up, atol=1e-9)
    other_elbow = first.q.copy()
    phi = other_elbow[3] - (math.pi - wide.finger.delta7)
    l2, l3 = wide.finger.l2, wide.finger.l3
    other_elbow[2] += 2.0 * math.atan2(l3 * math.sin(phi), l2 + l3 * math.cos(phi))
    other_elbow[3] -= 2.0 * phi
    second = solve_fingertip_ik(target, wide, finger=0, initial=other_elbow)
    assert second.ok
    assert np.allclose(second.q, other_elbow, atol=1e-9)
    assert not np.allclose(second.q, first.q, atol=1e-3)
    # a small drag keeps the branch
    moved = solve_fingertip_ik(
        target + np.array([0.5, -0.3, 0.2]), wide, finger=0, initial=second.q
    )
    assert moved.ok and np.max(np.abs(moved.q - second.q)) < 5.0 * DEG
    assert moved.q[3] < math.pi - wide.finger.delta7  # still the elbow with phi7 < 0


# --------------------------------------------------------------------------------------------
# Fingertip IK: unreachable targets
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def workspace_samples() -> dict[int, np.ndarray]:
    """Fingertips (palm frame) over a 24^3 grid of the joint-limit box, per finger."""
    axes = [np.linspace(lo, hi, 24) for lo, hi in LIMITS[1:]]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    q = np.tile(HOME, (len(grid), 3, 1))
    for finger in range(3):
        q[:, finger, 1:] = grid
    tips = hand_pose(q).fingertips
    return {finger: tips[:, finger] for finger in range(3)}


@pytest.fixture(scope="module")
def free_samples(workspace_samples: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
    """The fingertips of ``workspace_samples`` whose pose is free of interference."""
    axes = [np.linspace(lo, hi, 24) for lo, hi in LIMITS[1:]]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    q = np.column_stack([np.full(len(grid), HOME[0]), grid])
    out = {}
    for finger in range(3):
        ok = np.asarray(finger_interference(q, PARAMS, finger=finger).ok)
        out[finger] = workspace_samples[finger][ok]
    return out


UNREACHABLE = [
    (0, [0.0, 0.0, 500.0]),  # far above the palm
    (0, [0.0, 0.0, -50.0]),  # below the palm face
    (0, [-100.0, 0.0, 100.0]),  # behind finger 1 (would need hyperextension)
    (0, [-30.0, 0.0, 100.0]),  # on the straight finger's line, too close to bend to
    (1, [0.0, 0.0, 30.0]),  # at the palm centre
    (2, [200.0, -200.0, 60.0]),  # far to the side
    (1, [-90.0, 90.0, 60.0]),  # beyond the reach of theta2's plane turn
]


@pytest.mark.parametrize(("finger", "target"), UNREACHABLE)
def test_unreachable_targets_return_the_nearest_assembled_pose(
    finger: int, target: list[float], workspace_samples: dict[int, np.ndarray]
) -> None:
    """Without the interference check: the nearest pose of the whole box."""
    result = solve_fingertip_ik(target, PARAMS, finger=finger, avoid_interference=False)
    assert not result.ok
    assert result.status == Status.UNREACHABLE.value
    assert "cannot reach" in result.reason and "nearest" in result.reason
    assert np.all(np.isfinite(result.q)) and within_limits(result.q)
    reached = finger_geometry(result.q, PARAMS.finger)
    assert str(reached.status) in (Status.OK.value, Status.NEAR_SINGULAR.value)  # assembles
    tip = hand_pose(hand_at(finger, result.q[1:])).fingertips[finger]
    assert np.allclose(tip, result.tip, atol=1e-9)
    assert result.tip_error == pytest.approx(np.linalg.norm(tip - target), abs=1e-9)
    # nearest: no sampled reachable fingertip is closer
    nearest_sample = np.min(np.linalg.norm(workspace_samples[finger] - target, axis=-1))
    assert result.tip_error <= nearest_sample + 1e-9
    assert nearest_sample - result.tip_error < 2.0  # and the sampling is not far off


@pytest.mark.parametrize(("finger", "target"), UNREACHABLE)
def test_unreachable_targets_return_a_nearest_free_pose(
    finger: int, target: list[float], free_samples: dict[int, np.ndarray]
) -> None:
    """With the check: the nearest pose free of interference found, no farther than the
    nearest free sample of the box (the search is local: checked against 13 824 samples)."""
    result = solve_fingertip_ik(target, PARAMS, finger=finger)
    assert result.status == Status.UNREACHABLE.value, result.reason
    assert np.all(np.isfinite(result.q)) and within_limits(result.q)
    assert bool(finger_interference(result.q, PARAMS, finger=finger).ok)
    nearest_free = np.min(np.linalg.norm(free_samples[finger] - target, axis=-1))
    assert result.tip_error <= nearest_free + 1e-9


def test_random_targets_are_solved_or_get_the_nearest_pose(
    workspace_samples: dict[int, np.ndarray],
) -> None:
    rng = np.random.default_rng(11)
    statuses = set()
    for _ in range(40):
        finger = int(rng.integers(3))
        # a reachable fingertip moved by up to 15 mm in a random direction: in or out of reach
        reachable = fingertip(finger, rng.uniform(LIMITS[1:, 0], LIMITS[1:, 1]))
        direction = rng.normal(size=3)
        target = reachable + rng.uniform(0.0, 15.0) * direction / np.linalg.norm(direction)
        result = solve_fingertip_ik(target, finger=finger, avoid_interference=False)
        statuses.add(result.status)
        assert result.status in (Status.OK.value, Status.UNREACHABLE.value), result.reason
        assert within_limits(result.q) and bool(finger_geometry(result.q, PARAMS.finger).ok)
        nearest_sample = np.min(np.linalg.norm(workspace_samples[finger] - target, axis=-1))
        assert result.tip_error <= nearest_sample + 1e-9
    assert statuses == {Status.OK.value, Status.UNREACHABLE.value}


def test_just_beyond_the_straight_finger() -> None:
    tip = hand_pose(np.tile(HOME, (3, 1))).fingertips[0]
    result = solve_fingertip_ik(tip + np.array([0.0, 0.0, 1.0]), finger=0)
    assert result.status == Status.UNREACHABLE.value
    assert result.tip_error == pytest.approx(1.0, abs=1e-12)  # achieved 0
    # theta2 turns the straight finger about its own axis here: the nearest pose is flat in it
    assert np.allclose(result.q, HOME, rtol=0, atol=1e-8)  # achieved 1.1e-10 (theta2)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"target": [1.0, 2.0]}, ValueError, r"shape \(\.\.\., 3\)"),
        ({"target": [[1.0, 2.0, 3.0]]}, ValueError, r"shape \(3,\)"),
        ({"target": [1.0, np.nan, 3.0]}, ValueError, "finite"),
        ({"target": [1.0, 2.0, np.inf]}, ValueError, "finite"),
        ({"target": "abc"}, TypeError, "numbers"),
        ({"finger": 3}, ValueError, "0, 1 or 2"),
        ({"finger": -1}, ValueError, "0, 1 or 2"),
        ({"finger": 1.0}, TypeError, "int"),
        ({"finger": True}, TypeError, "int"),
        ({"frame": "world"}, ValueError, "frame"),
        ({"initial": [0.0, 1.0, 2.0]}, ValueError, "initial"),
        ({"initial": [0.0, 1.0, 2.0, np.nan]}, ValueError, "finite"),
        ({"params": SphericalFingerParams()}, TypeError, "HandParams"),
    ],
)
def test_ik_input_errors(kwargs: dict, error: type, match: str) -> None:
    call = {"target": [0.0, 0.0, 100.0], "params": PARAMS, **kwargs}
    with pytest.raises(error, match=match):
        solve_fingertip_ik(call.pop("target"), call.pop("params"), **call)


# --------------------------------------------------------------------------------------------
# Grasp presets
# --------------------------------------------------------------------------------------------


def test_presets_move_theta2_only() -> None:
    assert set(GRASP_PRESETS) == set(GRASP_NAMES) == {"neutral", "cylindrical", "spherical"}
    for name in GRASP_NAMES:
        q = grasp_configuration(name)
        assert q.shape == (3, 4)
        assert np.array_equal(q[:, [0, 2, 3]], np.tile(HOME[[0, 2, 3]], (3, 1)))
        assert np.all(hand_pose(q).ok)
        assert all(within_limits(row) for row in q)
    assert np.array_equal(grasp_configuration("neutral"), np.tile(HOME, (3, 1)))
    # finger 1 keeps its neutral line I1G1 in every grasp (section 2.2)
    for name in GRASP_NAMES:
        assert grasp_configuration(name)[0, 1] == HOME[1]


def _plane_root(condition, low: float, high: float) -> float:
    """theta2 in (low, high) where condition(theta2) changes sign, by bisection (60 halvings)."""
    f_low = condition(low)
    assert f_low * condition(high) < 0.0
    for _ in range(60):
        mid = 0.5 * (low + high)
        if condition(mid) * f_low > 0.0:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


def _plane_normal_in_palm(finger: int, theta2: float) -> np.ndarray:
    """Finger plane normal (the coupler's y axis, O3 -> O4) in the palm frame: the engine's
    geometry turned by the finger's yaw, R_z(yaw_i) (the documented placement)."""
    q = HOME.copy()
    q[1] = theta2
    y_c = finger_geometry(q, PARAMS.finger).frame("coupler")[:3, 1]
    c, s = math.cos(PARAMS.yaws[finger]), math.sin(PARAMS.yaws[finger])
    return np.array([c * y_c[0] - s * y_c[1], s * y_c[0] + c * y_c[1], y_c[2]])


def test_preset_values_of_the_default_hand() -> None:
    """The presets' theta2 against a second method: bisection on the engine's own plane normal
    (the hand module solves them with its fingertip model and Newton). The printed decimals are a
    regression of the default hand."""
    cyl = grasp_configuration("cylindrical")[:, 1]
    sph = grasp_configuration("spherical")[:, 1]
    home = HOME[1]
    g = np.array([*PARAMS.grasp_centre, PARAMS.centre_height])
    centres = [np.array([*c, PARAMS.centre_height]) for c in PARAMS.centres]
    for finger in (1, 2):
        bracket = (home - 40 * DEG, home) if cyl[finger] < home else (home, home + 40 * DEG)
        root = _plane_root(lambda t, f=finger: _plane_normal_in_palm(f, t)[0], *bracket)
        assert cyl[finger] == pytest.approx(root, abs=1e-12)
        bracket = (home - 40 * DEG, home) if sph[finger] < home else (home, home + 40 * DEG)
        root = _plane_root(
            lambda t, f=finger: _plane_normal_in_palm(f, t) @ (g - centres[f]), *bracket
        )
        assert sph[finger] == pytest.approx(root, abs=1e-12)
    cyl, sph = cyl / DEG, sph / DEG
    assert np.allclose(cyl, [-109.4824, -130.4853, -85.3958], atol=1e-4)  # regression
    assert np.allclose(sph, [-109.4824, -85.3958, -130.4853], atol=1e-4)  # regression
    # the two grasps turn fingers 2 and 3 by -+30 deg: finger 2's cylindrical turn is finger 3's
    # spherical one (identical fingers at mirrored yaws)
    assert cyl[1] == pytest.approx(sph[2], abs=1e-12) and cyl[2] == pytest.approx(sph[1], abs=1e-12)
    turns = {name: hand_pose(grasp_configuration(name)).plane_turns / DEG for name in GRASP_NAMES}
    assert np.allclose(turns["neutral"], 0.0, atol=1e-12)
    assert np.allclose(turns["cylindrical"], [0.0, -30.0, 30.0], atol=1e-9)
    assert np.allclose(turns["spherical"], [0.0, 30.0, -30.0], atol=1e-9)


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two lines (unsigned directions), deg."""
    return math.degrees(math.acos(min(1.0, abs(float(a @ b)))))


def test_cylindrical_finger_planes_are_parallel_and_face_finger_1() -> None:
    pose = hand_pose(grasp_configuration("cylindrical"))
    normals = pose.plane_normals
    # exact: every plane contains the opposition direction x (parallel top-view lines)
    assert np.max(np.abs(normals[:, 0])) < 1e-12
    # the normals themselves are parallel within the planes' tilt (1.27 deg each)
    for i in range(3):
        for j in range(i + 1, 3):
            assert angle_between(normals[i], normals[j]) < 2.6
    # finger 1 closes towards +x, fingers 2 and 3 towards -x, side by side
    closing = pose.contact_directions[:, 3]  # n4, the distal contact normal
    assert closing[0, 0] > 0.99 and closing[1, 0] < -0.99 and closing[2, 0] < -0.99
    centres = finger_centres()
    assert centres[1, 1] > 0.0 > centres[2, 1]


def test_spherical_finger_planes_meet_at_the_grasp_centre() -> None:
    params = PARAMS
    pose = hand_pose(grasp_configuration("spherical"))
    centres = finger_centres()
    centre = np.array([*params.grasp_centre, params.centre_height])
    normals = pose.plane_normals
    # exact: every finger plane passes through the grasp centre
    offsets = np.sum(normals * (centre - centres), axis=-1)
    assert np.max(np.abs(offsets)) < 1e-9
    # and near the vertical axis through it, up to the fingertips' height
    top = float(np.max(pose.fingertips[:, 2]))
    for z in np.linspace(0.0, top, 12):
        axis_point = np.array([*params.grasp_centre, z])
        assert np.max(np.abs(np.sum(normals * (axis_point - centres), axis=-1))) < 2.5
    # each finger closes towards the centre; their top-view closing lines are 120 deg apart
    closing = pose.contact_directions[:, 3]
    assert np.all(np.sum(closing * (centre - centres), axis=-1) > 0.0)
    flat = closing[:, :2] / np.linalg.norm(closing[:, :2], axis=-1, keepdims=True)
    for i in range(3):
        for j in range(i + 1, 3):
            assert math.degrees(math.acos(float(flat[i] @ flat[j]))) == pytest.approx(120, abs=0.5)


def test_neutral_lies_between_the_two_grasps() -> None:
    """At home the finger planes of 2 and 3 are 30 deg from both the cylindrical and the
    spherical orientation (top view): fingers 2, 3 face halfway between -x and O."""
    pose = hand_pose(grasp_configuration("neutral"))
    centres = finger_centres()
    for i in (1, 2):
        facing = pose.contact_directions[i, 3, :2]
        to_centre = -centres[i, :2] / np.linalg.norm(centres[i, :2])
        assert math.degrees(math.acos(float(facing @ to_centre))) == pytest.approx(30.0, abs=1e-9)
        assert math.degrees(math.acos(float(-facing[0]))) == pytest.approx(30.0, abs=1e-9)


def test_presets_follow_the_placement() -> None:
    # a different opposition direction and grasp centre change the solved theta2
    params = HandParams(grasp_centre=(5.0, 0.0), opposition_angle=2.0 * DEG)
    cyl = hand_pose(grasp_configuration("cylindrical", params), params)
    direction = np.array([math.cos(2.0 * DEG), math.sin(2.0 * DEG), 0.0])
    assert np.max(np.abs(cyl.plane_normals @ direction)) < 1e-12
    sph = hand_pose(grasp_configuration("spherical", params), params)
    centre = np.array([5.0, 0.0, params.centre_height])
    offsets = np.sum(sph.plane_normals * (centre - finger_centres(params)), axis=-1)
    assert np.max(np.abs(offsets)) < 1e-9


def test_grasp_configuration_errors_and_copies() -> None:
    with pytest.raises(ValueError, match="neutral"):
        grasp_configuration("pinch")
    q = grasp_configuration("spherical")
    q[:] = 0.0
    assert not np.array_equal(grasp_configuration("spherical"), q)


# --------------------------------------------------------------------------------------------
# Placement and validation
# --------------------------------------------------------------------------------------------


def test_default_placement() -> None:
    centres = finger_centres()
    assert np.allclose(
        centres[:, :2], [[-60.0, 0.0], [30.0, 30.0 * math.sqrt(3)], [30.0, -30.0 * math.sqrt(3)]]
    )
    assert np.allclose(centres[:, 2], PARAMS.finger.l1 / 2.0)
    assert np.allclose(np.array(PARAMS.yaws) / DEG, [0.0, -150.0, 150.0])
    # theta1 from Eq 1's home to 60 deg of flexion; theta6, theta7 from their home values (Eqs 3,
    # 4; theta6 in this project's sense, +135.968 deg) to a right angle of flexion
    theta1 = pe.eq01_as_printed(PARAMS.finger.alpha, PARAMS.finger.eta)
    theta6 = -pe.eq03_as_printed(PARAMS.finger.alpha, PARAMS.finger.eta)
    theta7 = pe.eq04_as_printed(PARAMS.finger.delta7)
    expected = [[theta1, theta1 + math.pi / 3], [-160 * DEG, -40 * DEG],
                [theta6, theta6 + math.pi / 2], [theta7, theta7 + math.pi / 2]]  # fmt: skip
    np.testing.assert_allclose(LIMITS, expected, rtol=0, atol=1e-12)
    frames = base_frames()
    assert np.allclose(frames[:, :3, 3], centres)
    assert np.allclose(frames[:, 2, :3], [0.0, 0.0, 1.0])  # rotations about the palm normal only
    # at home every O1 axis, P11, O2 and O5 lie on the palm face z = 0; C is G_i
    pose = hand_pose(np.tile(HOME, (3, 1)))
    for name in ("O1", "P11", "O2", "O5"):
        assert np.allclose(pose.points[:, POINT_NAMES.index(name), 2], 0.0, atol=1e-9), name
    assert np.allclose(pose.points[:, POINT_NAMES.index("C")], centres, atol=1e-12)


def shifted(centres, index, value):
    out = list(centres)
    out[index] = value
    return tuple(out)


C0 = PARAMS.centres


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"centres": shifted(C0, 1, (np.nan, 0.0))}, ValueError, "finite"),
        ({"centres": shifted(C0, 2, (30.0, np.inf))}, ValueError, "finite"),
        ({"centres": C0[:2]}, ValueError, "3 pairs"),
        ({"centres": shifted(C0, 1, (1.0, 2.0, 3.0))}, ValueError, "pair"),
        ({"centres": 5.0}, TypeError, "pairs"),
        ({"centres": shifted(C0, 2, C0[1])}, ValueError, "distinct"),
        ({"centres": shifted(C0, 2, (30.0, 20.0))}, ValueError, "sphere radius"),
        ({"centres": shifted(C0, 0, (-95.0, 0.0))}, ValueError, "on the palm"),
        ({"yaws": (0.0, np.nan, 1.0)}, ValueError, "finite"),
        ({"yaws": (0.0, 1.0)}, ValueError, "3 angles"),
        ({"grasp_centre": (0.0, np.inf)}, ValueError, "finite"),
        ({"opposition_angle": np.nan}, ValueError, "finite"),
        ({"palm_radius": 0.0}, ValueError, "> 0"),
        ({"palm_thickness": -1.0}, ValueError, "> 0"),
        ({"theta2_range": (-170 * DEG, -120 * DEG)}, ValueError, "contain the home theta2"),
        ({"theta2_range": (-170 * DEG, 0.1)}, ValueError, "working mode"),
        ({"theta2_range": (-10 * DEG, -170 * DEG)}, ValueError, "ordered"),
        ({"theta6_flexion": (0.1, 1.0)}, ValueError, "contain 0"),
        ({"theta7_flexion": (-4.0, 3.0)}, ValueError, "less than a turn"),
        (
            {"theta6_flexion": (-30 * DEG, 90 * DEG), "theta7_flexion": (-130 * DEG, 90 * DEG)},
            ValueError,
            "where the finger assembles",
        ),
        ({"finger": "Table 1"}, TypeError, "SphericalFingerParams"),
        # finger 2 turned to face away from the grasp centre
        ({"yaws": (0.0, 30.0 * DEG, 150.0 * DEG)}, ValueError, "faces away"),
        # no theta2 in a narrow range turns finger 3's plane through the grasp centre
        ({"theta2_range": (-115 * DEG, -100 * DEG)}, ValueError, "no theta2"),
    ],
)
def test_placement_validation(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        HandParams(**kwargs)


def test_valid_variations_are_accepted_and_normalised() -> None:
    params = HandParams(
        centres=[[-60, 0], [30, 52], [30, -52]], yaws=[0, 2 * math.pi - 150 * DEG, 150 * DEG]
    )
    assert params.centres == ((-60.0, 0.0), (30.0, 52.0), (30.0, -52.0))
    assert params.yaws[1] == pytest.approx(-150 * DEG)
    hash(params)  # frozen and hashable (cached derived data)
    edited = HandParams(finger=SphericalFingerParams.table_1(alpha=80 * DEG))
    assert np.all(hand_pose(grasp_configuration("spherical", edited), edited).ok)


# --------------------------------------------------------------------------------------------
# Hand pose
# --------------------------------------------------------------------------------------------


def test_hand_pose_vectorised_equals_a_per_finger_loop() -> None:
    rng = np.random.default_rng(3)
    q = np.empty((4, 2, 3, 4))
    q[..., 0] = rng.uniform(30 * DEG, 60 * DEG, size=(4, 2, 3))
    q[..., 1:] = rng.uniform(LIMITS[1:, 0], LIMITS[1:, 1], size=(4, 2, 3, 3))
    q[1, 0, 2, 1] = 0.3  # beyond the 4R's change point: finger 3 of that posture is not ok
    pose = hand_pose(q)
    assert pose.link_frames.shape == (4, 2, 3, len(LINK_NAMES), 4, 4)
    assert pose.points.shape == (4, 2, 3, len(POINT_NAMES), 3)
    assert pose.contact_points.shape == pose.contact_directions.shape == (4, 2, 3, 4, 3)
    assert pose.fingertips.shape == pose.plane_normals.shape == (4, 2, 3, 3)
    assert pose.status.shape == pose.reason.shape == pose.plane_turns.shape == (4, 2, 3)
    frames = base_frames()
    for index in np.ndindex(4, 2):
        for finger in range(3):
            geometry = finger_geometry(q[index][finger], PARAMS.finger)
            transform = frames[finger]
            rot, origin = transform[:3, :3], transform[:3, 3]
            assert np.allclose(
                pose.points[index][finger], geometry.points @ rot.T + origin, atol=1e-12
            )
            assert np.allclose(
                pose.link_frames[index][finger], transform @ geometry.link_frames, atol=1e-12
            )
            assert np.allclose(pose.fingertips[index][finger], rot @ geometry.fingertip + origin)
            assert np.allclose(
                pose.contact_directions[index][finger], geometry.contact_directions @ rot.T
            )
            assert str(pose.status[index][finger]) == str(geometry.status)
        single = hand_pose(q[index])
        assert np.allclose(single.points, pose.points[index], atol=1e-12)
    assert not pose.ok[1, 0, 2] and np.sum(~pose.ok) == 1
    assert pose.reason[1, 0, 2] != ""


def test_hand_pose_input_errors() -> None:
    with pytest.raises(ValueError, match=r"\(\.\.\., 3, 4\)"):
        hand_pose(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="finite"):
        hand_pose(np.full((3, 4), np.nan))
    with pytest.raises(TypeError, match="HandParams"):
        hand_pose(np.tile(HOME, (3, 1)), params=PARAMS.finger)


# --------------------------------------------------------------------------------------------
# Joint stops and interference (issue 10)
# --------------------------------------------------------------------------------------------


def other_elbow(q: np.ndarray, params: HandParams) -> np.ndarray:
    """The same fingertip with the other elbow: phi7 -> -phi7 about the line P6 -> tip."""
    out = q.copy()
    phi = out[3] - (math.pi - params.finger.delta7)
    l2, l3 = params.finger.l2, params.finger.l3
    out[2] += 2.0 * math.atan2(l3 * math.sin(phi), l2 + l3 * math.cos(phi))
    out[3] -= 2.0 * phi
    return out


def test_every_joint_has_documented_stops_and_the_box_assembles() -> None:
    assert np.allclose(np.degrees(PARAMS.theta1_flexion), [0.0, 60.0])
    assert LIMITS[0, 0] == pytest.approx(HOME[0]) and LIMITS[0, 1] > LIMITS[0, 0]
    assert np.all(LIMITS[:, 0] <= HOME) and np.all(HOME <= LIMITS[:, 1])
    # the whole box assembles (validation checks a grid; here a finer random sample)
    rng = np.random.default_rng(21)
    q = rng.uniform(LIMITS[:, 0], LIMITS[:, 1], size=(4000, 4))
    g = finger_geometry(q, PARAMS.finger)
    assert np.all(g.ok | (g.status == Status.NEAR_SINGULAR.value))  # near singular assembles
    # theta1's stops are validated like the others
    with pytest.raises(ValueError, match=r"theta1_flexion.*contain 0"):
        HandParams(theta1_flexion=(0.1, 1.0))
    with pytest.raises(ValueError, match="theta1_flexion"):
        HandParams(theta1_flexion=(1.0, 0.5))


def test_the_issue_poses_lie_outside_the_stops_and_the_straight_finger_is_free() -> None:
    """theta1 = -100 deg and theta6 = 315 deg are beyond the stops; over theta2's range the
    straight finger is free of interference, and just beyond it is not."""
    assert not LIMITS[0, 0] <= -100.0 * DEG <= LIMITS[0, 1]
    assert not LIMITS[2, 0] <= 315.0 * DEG <= LIMITS[2, 1]
    theta2 = np.linspace(*LIMITS[1], 121)
    q = np.tile(HOME, (len(theta2), 1))
    q[:, 1] = theta2
    assert np.all(finger_interference(q, PARAMS).ok)
    for beyond in (-172.0, -25.0):  # the cranks meet the intermediate phalanx or each other
        q = HOME.copy()
        q[1] = beyond * DEG
        assert finger_interference(q, PARAMS).status == Status.INTERFERENCE.value
    # theta1 closing to its stop: the straight finger alone stays free of the palm
    theta1 = np.linspace(*LIMITS[0], 61)
    q = np.tile(HOME, (len(theta1), 1))
    q[:, 0] = theta1
    assert np.all(finger_interference(q, PARAMS).ok)


def test_the_presets_are_free_of_interference() -> None:
    for name in GRASP_NAMES:
        result = hand_interference(grasp_configuration(name, PARAMS), PARAMS)
        assert result.ok, (name, result.reason)


def test_ik_keeps_theta1_within_its_stops() -> None:
    q = HOME + np.array([20.0, -10.0, 30.0, 20.0]) * DEG
    target = hand_pose(np.tile(q, (3, 1))).fingertips[0]
    result = solve_fingertip_ik(target, PARAMS, finger=0, initial=q)
    assert result.ok, result.reason
    assert result.q[0] == pytest.approx(q[0]) and np.allclose(result.q, q, atol=1e-7)
    clipped = solve_fingertip_ik(target, PARAMS, finger=0, initial=HOME - [100 * DEG, 0, 0, 0])
    assert clipped.q[0] == LIMITS[0, 0]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from([0, 1, 2]),
    st.tuples(*(st.floats(-150.0, 150.0) for _ in range(2)), st.floats(-40.0, 200.0)),
    st.floats(0.0, 60.0),
)
def test_ik_respects_the_stops_and_interference_for_any_target(
    finger: int, target: tuple[float, float, float], theta1_deg: float
) -> None:
    initial = HOME.copy()
    initial[0] += theta1_deg * DEG
    result = solve_fingertip_ik(np.array(target), PARAMS, finger=finger, initial=initial)
    assert np.all(np.isfinite(result.q)) and within_limits(result.q)
    assert result.q[0] == pytest.approx(initial[0])
    reached = finger_geometry(result.q, PARAMS.finger)
    assert str(reached.status) in (Status.OK.value, Status.NEAR_SINGULAR.value)  # assembles
    assert result.status in (Status.OK.value, Status.UNREACHABLE.value, Status.INTERFERENCE.value)
    free_pose = bool(finger_interference(result.q, PARAMS, finger=finger).ok)
    if result.status != Status.INTERFERENCE.value:
        assert free_pose, result.reason  # ok and unreachable poses are free of interference
    if result.ok:
        assert result.tip_error <= 1e-9


def test_an_interfering_solution_is_rejected_for_a_free_one() -> None:
    """Finger 2 can reach its target with either elbow; finger 3's fingertip sits on finger
    2's O7 joint of the first elbow, so only the other elbow is free."""
    wide = HandParams(theta7_flexion=(-45.0 * DEG, 90.0 * DEG))
    elbow_a = HOME + np.array([0.0, -5.6, 8.2, 44.2]) * DEG
    elbow_b = other_elbow(elbow_a, wide)
    posture = np.tile(HOME, (3, 1))
    posture[1] = elbow_a
    pose = hand_pose(posture, wide)
    target = pose.fingertips[1]
    blocker = solve_fingertip_ik(
        pose.points[1, POINT_NAMES.index("O7")], wide, finger=2, avoid_interference=False
    )
    assert blocker.ok
    posture[2] = blocker.q
    assert hand_interference(posture, wide).finger_status[1] == Status.INTERFERENCE.value
    result = solve_fingertip_ik(target, wide, finger=1, initial=elbow_a, posture=posture)
    assert result.ok, result.reason
    assert np.allclose(result.q, elbow_b, atol=1e-7)
    solved = posture.copy()
    solved[1] = result.q
    assert hand_interference(solved, wide).finger_status[1] == Status.OK.value
    # without the other fingers, the elbow nearest `initial` is kept
    alone = solve_fingertip_ik(target, wide, finger=1, initial=elbow_a)
    assert alone.ok and np.allclose(alone.q, elbow_a, atol=1e-7)


def test_a_target_reached_only_with_interference_gets_the_nearest_free_pose() -> None:
    """All fingers at theta6 = 205 deg: fingers 2 and 3 overlap. Finger 2 asked for its own
    fingertip there, with finger 3 standing in the way, cannot reach it free."""
    posture = np.tile(HOME, (3, 1))
    posture[:, 2] = 205.0 * DEG
    target = hand_pose(posture, PARAMS).fingertips[1]
    result = solve_fingertip_ik(target, PARAMS, finger=1, initial=posture[1], posture=posture)
    assert result.status == Status.INTERFERENCE.value and not result.ok
    assert "only with interference (finger 2 distal phalanx intersects finger 3" in result.reason
    assert "nearest pose free of interference" in result.reason
    solved = posture.copy()
    solved[1] = result.q
    assert hand_interference(solved, PARAMS).finger_status[1] == Status.OK.value
    assert within_limits(result.q) and 0.0 < result.tip_error < 30.0
    # the free pose is no farther than any free one of a grid around the solution
    grid = np.stack(
        np.meshgrid(*(np.linspace(-0.3, 0.3, 9) for _ in range(3)), indexing="ij"), axis=-1
    ).reshape(-1, 3)
    trial = np.tile(posture, (len(grid), 1, 1))
    trial[:, 1, 1:] = np.clip(posture[1, 1:] + grid, LIMITS[1:, 0], LIMITS[1:, 1])
    free_trials = hand_interference(trial, PARAMS).finger_status[:, 1] == Status.OK.value
    tips = hand_pose(trial, PARAMS).fingertips[:, 1]
    nearest = np.min(np.linalg.norm(tips[free_trials] - target, axis=-1))
    assert result.tip_error <= nearest + 1e-9
    # alone (no posture), the finger reaches it
    assert solve_fingertip_ik(target, PARAMS, finger=1, initial=posture[1]).ok


def test_ik_posture_errors() -> None:
    with pytest.raises(ValueError, match="posture"):
        solve_fingertip_ik([0.0, 0.0, 100.0], PARAMS, posture=np.zeros((2, 4)))
    with pytest.raises(ValueError, match="finite"):
        solve_fingertip_ik([0.0, 0.0, 100.0], PARAMS, posture=np.full((3, 4), np.nan))

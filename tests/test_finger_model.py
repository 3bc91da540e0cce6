"""The spatial finger's model object, its loops one by one, the actuator placement and the
near-singular status (issue 7).

Expected values are the paper's printed chain evaluated by hand in the issue (d0 = 106.16 mm,
|dd0/dtheta1| = 26.28 mm/rad, psi2 = -130.99 deg, the straight lever's 3.05 deg from dead
centre), closures recomputed from the points, central differences through public functions, or
the classical planar formula of the distal pair; none is read back from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinematics import spherical_finger_loops as loops
from kinematics import spherical_finger_params as sfp
from kinematics.spherical_finger import (
    LEVER_ANGLE_PRINTED_HOME,
    POINT_NAMES,
    SphericalFingerParams,
    actuator_length,
    actuator_torques,
    contact_forces,
    contact_jacobian,
    finger_geometry,
    finger_model,
    home_configuration,
    lever_angle_for_printed_home,
    printed_home_actuator,
    stability_map,
)
from kinematics.status import Status

P = SphericalFingerParams()
HOME = home_configuration(P)
DEG = math.pi / 180.0
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _poses(n: int, seed: int, spread: float = 0.5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return HOME + rng.uniform(-spread, spread, (n, 4))


def _angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    cos = np.sum(u * v, axis=-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1))
    return np.arccos(np.clip(cos, -1.0, 1.0))


def _central(function, q: np.ndarray, joint: int, step: float = 1e-6) -> np.ndarray:
    dq = np.zeros(4)
    dq[joint] = step
    return (function(q + dq) - function(q - dq)) / (2.0 * step)


# ------------------------------------------------------------------ one function per loop
def _chain(q: np.ndarray, params: SphericalFingerParams = P) -> loops.Chain:
    model = finger_model(params)
    return model._chain(q[..., 0], q[..., 1], q[..., 2], q[..., 3], loops.NUMPY)


def _vec(v: loops.Vec) -> np.ndarray:
    return loops.as_array(v)


def test_the_spherical_four_bar_closes_on_its_own() -> None:
    """Arcs O2O3 = O4O5 = alpha, O3O4 = O2O5 = eta on the sphere, P6 the coupler's midpoint."""
    k = finger_model(P).constants
    theta2 = np.linspace(-math.pi + 0.05, -0.05, 200)
    four = loops.spherical_four_bar(theta2, k, loops.NUMPY)
    u2, u5 = np.array(k.u2), np.array(k.u5)
    u3, u4 = _vec(four.u3), _vec(four.u4)
    np.testing.assert_allclose(np.linalg.norm(u3, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(u4, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(u3 @ u2, math.cos(P.alpha), atol=1e-14)
    np.testing.assert_allclose(u4 @ u5, math.cos(P.alpha), atol=1e-14)
    np.testing.assert_allclose(np.sum(u3 * u4, axis=-1), math.cos(P.eta), atol=1e-14)
    np.testing.assert_allclose(_vec(four.p6), 0.5 * (_vec(four.o3) + _vec(four.o4)), atol=1e-13)
    # The parallelogram (working) mode: O4 on the other side of the plane (C, O3, O5) than O2.
    n35 = np.cross(u3, u5)
    assert np.all(np.sum(u4 * n35, axis=-1) * (n35 @ u2) < 0.0)


def test_the_phalanges_close_on_their_own() -> None:
    q = _poses(300, seed=1)
    chain = _chain(q)
    p6, o7, p8 = _vec(chain.four_bar.p6), _vec(chain.fingers.o7), _vec(chain.fingers.p8)
    tip = _vec(chain.fingers.tip)
    np.testing.assert_allclose(np.linalg.norm(o7 - p6, axis=-1), P.l2, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(tip - o7, axis=-1), P.l3, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p8 - o7, axis=-1), P.c2, atol=1e-12)
    # delta7 is the angle at O7 between the distal phalanx and O7 -> P8 (Table 1: 90 deg).
    np.testing.assert_allclose(_angle(tip - o7, p8 - o7), P.delta7, atol=1e-12)
    # theta7 is the angle between O7 -> O6 and O7 -> P8 (the text below Eq 4), for the dorsal P8
    # and theta7 in (0, pi): the joint values here keep it there.
    np.testing.assert_allclose(_angle(p6 - o7, p8 - o7), q[:, 3], atol=1e-12)


def test_the_rssr_closes_on_its_own() -> None:
    q = _poses(300, seed=2)
    chain = _chain(q)
    g = finger_geometry(q)
    ok = g.ok | (g.status == Status.NEAR_SINGULAR.value)
    p6, p7, p8 = _vec(chain.four_bar.p6), _vec(chain.rocker.p7), _vec(chain.fingers.p8)
    v = _vec(chain.plane.v)
    np.testing.assert_allclose(np.linalg.norm(p7 - p6, axis=-1)[ok], P.a2, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p8 - p7, axis=-1)[ok], P.b2, atol=1e-11)
    np.testing.assert_allclose(np.sum(p7 * v, axis=-1)[ok], 0.0, atol=1e-12)  # in the plane
    np.testing.assert_allclose(
        np.linalg.norm(_vec(chain.rocker.p4) - p6, axis=-1)[ok], P.c1, atol=1e-12
    )


def test_the_five_bar_and_the_actuator_close_on_their_own() -> None:
    q = _poses(300, seed=3)
    chain = _chain(q)
    g = finger_geometry(q)
    ok = g.ok | (g.status == Status.NEAR_SINGULAR.value)
    p1 = np.array(finger_model(P).constants.p1)
    p3, p4, p9 = _vec(chain.lever.p3), _vec(chain.rocker.p4), _vec(chain.lever.p9)
    np.testing.assert_allclose(np.linalg.norm(p3 - p1, axis=-1)[ok], P.a1, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p4 - p3, axis=-1)[ok], P.b1, atol=1e-11)
    np.testing.assert_allclose(np.linalg.norm(p9 - p1, axis=-1), P.a0, atol=1e-12)
    np.testing.assert_allclose(_angle(p3 - p1, p9 - p1), P.lever_angle, atol=1e-12)
    p11 = _vec(chain.p11_f)
    np.testing.assert_allclose(np.linalg.norm(p11 - p1, axis=-1), P.c0, atol=1e-12)
    np.testing.assert_allclose(chain.d0, np.linalg.norm(p9 - p11, axis=-1), atol=1e-12)


def test_the_theta1_theta2_part_is_the_chain_s() -> None:
    q = _poses(50, seed=4)
    k = finger_model(P).constants
    part = loops.theta1_theta2_part(q[:, 0], q[:, 1], P, k, loops.NUMPY)
    chain = _chain(q)
    for a, b in ((part.s1, chain.s1), (part.s2, chain.s2), (part.p11_f, chain.p11_f)):
        np.testing.assert_array_equal(_vec(a), _vec(b))


# ---------------------------------------------------------- the model, built once per design
def test_a_design_is_put_together_once(monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    original = sfp.assemble_at_home

    def counting(*args, **kwargs):
        calls.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(sfp, "assemble_at_home", counting)
    design = SphericalFingerParams(a2=38.25)  # a design no other test builds
    assert len(calls) == 1  # validated (and put together) when it is made
    q = _poses(5, seed=5)
    finger_geometry(q, design)
    for pose in q:
        contact_forces(pose, design)
        actuator_length(pose, design)
    stability_map(np.linspace(-2.5, -1.0, 5), np.linspace(2.0, 3.0, 4), design)
    assert len(calls) == 1
    assert finger_model(design) is finger_model(design)


def test_one_pose_and_a_batch_give_the_same_forces() -> None:
    """The scalar path (Python numbers) and the batch path (numpy) of the same construction."""
    q = _poses(150, seed=6, spread=0.8)
    batch = contact_forces(q, f10=2.0)
    for i, pose in enumerate(q):
        one = contact_forces(pose, f10=2.0)
        assert str(one.status) == str(batch.status[i])
        np.testing.assert_allclose(one.jacobian, batch.jacobian[i], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(one.d0_gradient, batch.d0_gradient[i], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(one.f, batch.f[i], rtol=1e-10, atol=1e-12)
        for name in ("actuator_dead_centre", "five_bar", "rssr"):
            assert float(getattr(one.transmission, name)) == pytest.approx(
                float(getattr(batch.transmission, name)[i]), abs=1e-12
            )


@SETTINGS
@given(
    st.tuples(
        st.floats(-0.5, 0.5), st.floats(-0.8, 0.8), st.floats(-0.9, 0.9), st.floats(-0.9, 0.9)
    )
)
def test_one_pose_jacobian_and_gradient_match_central_differences(offset) -> None:
    q = HOME + np.array(offset)
    r = contact_forces(q)
    if str(r.status) not in (Status.OK.value, Status.NEAR_SINGULAR.value):
        return
    g0 = finger_geometry(q)
    for j in range(4):
        dd0 = _central(lambda x: actuator_length(x), q, j)
        assert float(r.d0_gradient[j]) == pytest.approx(float(dd0), abs=1e-6)
        ds = _central(lambda x: finger_geometry(x).contact_points, q, j)
        expected = np.sum(g0.contact_directions * ds, axis=-1)
        np.testing.assert_allclose(r.jacobian[:, j], expected, atol=1e-6)


# ----------------------------------------------------------------- the actuator placement
def test_the_printed_chain_at_its_printed_home() -> None:
    """The issue's hand evaluation of Eqs 29-31, 42, 50-51 and loop 4 (psi1 = 180 deg, psi6 =
    -180 deg, theta6 = -135.968 deg as Eq 3 prints)."""
    printed = printed_home_actuator(P)
    assert math.degrees(printed["psi2"]) == pytest.approx(-130.99, abs=5e-3)
    assert printed["d0"] == pytest.approx(106.16, abs=5e-3)
    assert printed["dd0_dtheta1"] == pytest.approx(26.28, abs=5e-3)


def test_the_default_placement_reproduces_the_printed_home_actuator() -> None:
    printed = printed_home_actuator(P)
    assert lever_angle_for_printed_home(P) == pytest.approx(LEVER_ANGLE_PRINTED_HOME, abs=1e-12)
    assert P.lever_angle == LEVER_ANGLE_PRINTED_HOME
    assert float(actuator_length(HOME)) == pytest.approx(printed["d0"], abs=1e-9)
    slope = float(_central(actuator_length, HOME, 0))
    assert slope == pytest.approx(-26.28, abs=5e-3)  # pulling (shortening d0) closes theta1
    # The mirror placement about O1 P11 has the same d0 and the opposite slope.
    g = finger_geometry(HOME)
    p1, p3, p9, p11 = (g.point(n) for n in ("P1", "P3", "P9", "P11"))
    axis = p11 - p1
    axis /= np.linalg.norm(axis)
    mirrored = 2.0 * np.dot(p9 - p1, axis) * axis - (p9 - p1)
    assert np.linalg.norm(p1 + mirrored - p11) == pytest.approx(printed["d0"], abs=1e-9)
    # Figure 2's lever read this way is a bell crank: P9 stands 98.03 deg from P3 about P2, and
    # hangs below the O1 axis (into the palm, away from the finger).
    assert math.degrees(float(_angle(p3 - p1, p9 - p1))) == pytest.approx(98.03, abs=5e-3)
    assert p9[2] - p1[2] < -90.0


def test_dead_centre_angles_of_the_issue() -> None:
    """Home sits 3.05 deg from dead centre with the straight lever (angle P9-O1-P11 = 176.95
    deg) and 85.02 deg with the default (the printed d0 = 106.16 mm: 94.98 deg)."""
    for params, expected in ((P, 85.02), (SphericalFingerParams.straight_lever(), 3.05)):
        g = finger_geometry(HOME, params)
        u9, u11 = g.point("P9") - g.point("O1"), g.point("P11") - g.point("O1")
        at_o1 = math.degrees(float(_angle(u9, u11)))
        assert min(at_o1, 180.0 - at_o1) == pytest.approx(expected, abs=5e-3)
        r = contact_forces(HOME, params)
        assert math.degrees(float(r.transmission.actuator_dead_centre)) == pytest.approx(
            expected, abs=5e-3
        )
    assert str(contact_forces(HOME).status) == Status.OK.value
    straight = contact_forces(HOME, SphericalFingerParams.straight_lever())
    assert str(straight.status) == Status.NEAR_SINGULAR.value
    assert "dead centre" in str(straight.reason)
    assert np.all(straight.f == 0.0)  # a status, not a number


# ------------------------------------------------------------------ near-singular poses
#: A direction from home (theta2 and theta7 together) along which the RSSR stops closing.
_TO_THE_RSSR_EDGE = np.array([0.0, -1.2298, 0.0, -1.4661]) / np.hypot(1.2298, 1.4661)


def _rssr_edge() -> float:
    """Distance (rad) from home along :data:`_TO_THE_RSSR_EDGE` where the RSSR stops closing,
    by bisection on the geometry's status."""
    inside, outside = 0.0, float(np.hypot(1.2298, 1.4661))  # the example point of the search
    assert "RSSR loop" in str(finger_geometry(HOME + outside * _TO_THE_RSSR_EDGE).reason)
    for _ in range(200):
        mid = 0.5 * (inside + outside)
        if str(finger_geometry(HOME + mid * _TO_THE_RSSR_EDGE).status) == (
            Status.CANNOT_ASSEMBLE.value
        ):
            outside = mid
        else:
            inside = mid
    return inside


@pytest.mark.parametrize("distance", [1e-6, 1e-10, 1e-14])
def test_approaching_the_rssr_assembly_edge_is_not_ok(distance: float) -> None:
    q = HOME + (_rssr_edge() - distance) * _TO_THE_RSSR_EDGE
    r = contact_forces(q)
    assert str(r.status) in (Status.NEAR_SINGULAR.value, Status.SINGULAR.value)
    assert "RSSR" in str(r.reason)
    assert np.all(r.f == 0.0)
    # The forces the status withholds really blow up: solve J^T f = tau from the public J, tau.
    raw = np.linalg.solve(contact_jacobian(q).T, actuator_torques(q))
    assert np.max(np.abs(raw)) > 100.0


def test_transmission_angles_from_the_points() -> None:
    """The five-bar's angle (planar) as the angle between the rod and the crank lines, folded
    to [0, 90] deg, recomputed from the public points."""
    q = _poses(200, seed=7)
    g = finger_geometry(q)
    p = {n: g.point(n) for n in ("P1", "P3", "P4", "P6")}

    def line_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        angle = _angle(a, b)
        return np.minimum(angle, math.pi - angle)

    at_p3 = line_angle(p["P3"] - p["P1"], p["P4"] - p["P3"])
    at_p4 = line_angle(p["P4"] - p["P6"], p["P3"] - p["P4"])
    np.testing.assert_allclose(g.transmission.five_bar, np.minimum(at_p3, at_p4), atol=1e-9)


@SETTINGS
@given(
    st.tuples(
        st.floats(-1.0, 1.0),
        st.floats(-math.pi + 1e-3, -1e-3),
        st.floats(-2.5, 2.5),
        st.floats(-2.5, 2.5),
    )
)
def test_no_pose_reported_ok_has_forces_above_1000_per_newton(offset) -> None:
    q = np.array([HOME[0] + offset[0], offset[1], HOME[2] + offset[2], HOME[3] + offset[3]])
    r = contact_forces(q, f10=3.0)
    raw = np.linalg.solve(contact_jacobian(q).T, actuator_torques(q, f10=3.0))
    if bool(r.ok):
        assert np.max(np.abs(raw)) <= 1000.0 * 3.0
        np.testing.assert_allclose(r.f, raw, rtol=1e-9, atol=1e-12)


# ----------------------------------------------- the structural reason (issue 7, part 5)
@pytest.mark.parametrize("mode", ["open", "crossed"])
@pytest.mark.parametrize("side", ["dorsal", "palmar"])
def test_the_distal_ratio_leaves_no_stable_pose_on_the_figure_11_slice(mode, side) -> None:
    """rho = (dpsi5/dtheta7)/(dpsi5/dtheta6) from central differences of the public psi5; on the
    slice rho never enters (0, k4/(k4 + l2)) = (0, 0.317): >= 0.5227 for the open RSSR,
    <= -0.2584 for the crossed one, whichever side of the distal phalanx P8 is on."""
    params = SphericalFingerParams(rssr_assembly=mode, p8_side=side)
    home = home_configuration(params)
    t2 = np.linspace(-math.pi + 0.05, -0.05, 41)
    t6 = np.linspace(home[2] - math.pi / 2, home[2] + math.pi / 2, 41)
    q = np.stack(np.broadcast_arrays(home[0], t2[:, None], t6[None, :], home[3]), axis=-1)

    def psi5(x):
        return finger_geometry(x, params).passive_angles["psi5"]

    rho = _central(psi5, q, 3) / _central(psi5, q, 2)
    bound = params.k4 / (params.k4 + params.l2)
    g = finger_geometry(q, params)
    closes = g.ok | (g.status == Status.NEAR_SINGULAR.value)
    assert closes.mean() > 0.99
    assert not np.any(((rho > 0.0) & (rho < bound))[closes])
    if mode == "open":
        assert rho[closes].min() == pytest.approx(0.5227, abs=5e-4)
    else:
        assert rho[closes].max() == pytest.approx(-0.2584, abs=5e-4)
    assert not np.any(stability_map(t2, t6, params).stable)


def test_f3_f4_share_a_sign_exactly_when_rho_lies_in_its_band() -> None:
    """Jacobian rows 3-4 and tau_6, tau_7 = -f10 dd0/dpsi5 dpsi5/dtheta_j give
    f3 f4 = rho tau6^2 (k4 - rho J43) / (k3 k4^2): same sign iff 0 < rho < k4 / J43."""
    rng = np.random.default_rng(8)
    q = HOME + rng.uniform(-0.6, 0.6, (300, 4))
    r = contact_forces(q)
    ok = r.ok
    g = finger_geometry(q)

    def psi5(x):
        return finger_geometry(x).passive_angles["psi5"]

    rho = _central(psi5, q, 3) / _central(psi5, q, 2)
    j43 = P.k4 - P.l2 * np.cos(P.delta7 + q[:, 3])  # Eq 8
    predicted = (rho > 0.0) & (rho < P.k4 / j43)
    same = r.f[:, 2] * r.f[:, 3] > 0.0
    assert ok.sum() > 250 and g.ok.sum() > 250
    np.testing.assert_array_equal(same[ok], predicted[ok])


# -------------------------------------------------------------------- design fields
def test_p8_side_puts_p8_on_either_side_of_the_distal_phalanx() -> None:
    for side, sign in (("dorsal", -1.0), ("palmar", 1.0)):
        params = SphericalFingerParams(p8_side=side)
        g = finger_geometry(HOME, params)
        n4 = g.contact_directions[3]
        assert np.sign(np.dot(g.point("P8") - g.point("O7"), n4)) == sign
    with pytest.raises(ValueError, match="p8_side must be one of"):
        SphericalFingerParams(p8_side="left")


# ------------------------------------------------------------ points and their Jacobians
NAMES = ("C", "O2", "O3", "O4", "O5", "O6", "O7", "tip", "S1", "S3", "P8", "P9", "P10", "P11")


@pytest.mark.parametrize("seed", [9, 10])
def test_point_motion_matches_the_geometry_and_central_differences(seed: int) -> None:
    q = _poses(4, seed=seed)
    model = finger_model(P)
    for pose in q:
        motion = model.point_motion(pose, NAMES)
        g = finger_geometry(pose)
        for i, name in enumerate(NAMES):
            np.testing.assert_allclose(motion.points[i], g.point(name), atol=1e-12)
            for j in range(4):
                fd = _central(lambda x, name=name: finger_geometry(x).point(name), pose, j)
                np.testing.assert_allclose(motion.jacobians[i, :, j], fd, atol=1e-6)
        assert float(motion.d0) == pytest.approx(float(actuator_length(pose)), abs=1e-12)
        np.testing.assert_allclose(motion.d0_gradient, -actuator_torques(pose), atol=1e-12)
    batch = model.point_motion(q, NAMES)
    for i, pose in enumerate(q):
        one = model.point_motion(pose, NAMES)
        np.testing.assert_allclose(batch.points[i], one.points, atol=1e-12)
        np.testing.assert_allclose(batch.jacobians[i], one.jacobians, atol=1e-10)
        assert str(batch.status[i]) == str(one.status)
    with pytest.raises(ValueError, match="names must be among"):
        model.point_motion(HOME, ("Q9",))


@pytest.mark.parametrize(
    "params",
    [P, SphericalFingerParams(p8_side="palmar"), SphericalFingerParams(rssr_assembly="crossed"),
     SphericalFingerParams(rocker_angle=0.4, lever_angle=1.2)],
)  # fmt: skip
def test_the_lean_point_jacobians_are_point_motion_s(params) -> None:
    """point_jacobians (one complex evaluation, theta6 and theta7 columns by differentiating the
    RSSR and five-bar closures implicitly) gives point_motion's points and Jacobians (three
    complex-step evaluations) over random poses and designs, in frame B and in a palm frame;
    the assembly status is the geometry's where an exact rule decides it."""
    model = finger_model(params)
    rng = np.random.default_rng(5)
    frame = np.eye(4)
    frame[:3, :3] = _rotation_about([0.3, -0.5, 0.8], 1.1)
    frame[:3, 3] = (10.0, -20.0, 5.0)
    checked = 0
    for pose in model.home + rng.uniform(-0.6, 0.6, (60, 4)):
        full = model.point_motion(pose)
        lean = model.point_jacobians(pose)
        status = str(full.status)
        if status in ("ok", "near_singular"):
            assert lean.status == "ok"
        else:
            assert lean.status == status
        if status in ("cannot_assemble", "outside_joint_limits"):
            continue
        checked += 1
        scale = float(np.abs(full.jacobians).max())
        np.testing.assert_allclose(lean.points, full.points, atol=1e-12)
        np.testing.assert_allclose(lean.jacobians, full.jacobians, atol=1e-13 * scale)
        placed = model.point_jacobians(pose, ("O7", "P9", "P11", "C"), frame=frame)
        rot, origin = frame[:3, :3], frame[:3, 3]
        for i, name in enumerate(placed.names):
            k = POINT_NAMES.index(name)
            np.testing.assert_allclose(placed.points[i], rot @ full.points[k] + origin, atol=1e-12)
            np.testing.assert_allclose(placed.jacobians[i], rot @ full.jacobians[k], atol=1e-12)
    assert checked > 40
    with pytest.raises(ValueError, match="names must be among"):
        model.point_jacobians(HOME, ("Q9",))
    with pytest.raises(ValueError, match="q must"):
        model.point_jacobians(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="finite"):
        model.point_jacobians([0.0, math.nan, 0.0, 0.0])


def _rotation_about(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * k @ k


def test_the_coupler_rate_and_its_derivative_are_the_coupler_frame_s_motion() -> None:
    """w from point_jacobians: the coupler frame of finger_geometry turns as dR/dtheta2 =
    [w]x R (central differences); its rate coupler_acceleration: central differences of w."""
    model = finger_model(P)
    rng = np.random.default_rng(8)
    for pose in HOME + rng.uniform(-0.5, 0.5, (8, 4)):
        w = model.point_jacobians(pose, ("O7",)).coupler_rate
        d_frame = _central(lambda x: finger_geometry(x).frame("coupler")[:3, :3], pose, 1)
        rot = finger_geometry(pose).frame("coupler")[:3, :3]
        skew = d_frame @ rot.T
        np.testing.assert_allclose(skew, -skew.T, atol=1e-8)
        np.testing.assert_allclose([skew[2, 1], skew[0, 2], skew[1, 0]], w, atol=1e-8)
        # frame F is B at home theta1: the rate of w there, by differences of w itself
        at_home = pose.copy()
        at_home[0] = HOME[0]
        numeric = _central(
            lambda x: model.point_jacobians(x, ("O7",)).coupler_rate, at_home, 1, step=1e-4
        )
        np.testing.assert_allclose(model.coupler_acceleration(pose[1]), numeric, atol=1e-7)


def test_small_batches_pose_by_pose_equal_the_vectorised_path() -> None:
    """Up to SMALL_BATCH poses are evaluated pose by pose in Python numbers: every field of
    finger_geometry and contact_forces equals the numpy path's (a larger batch) to rounding,
    for poses that assemble, that are singular or near singular, and that do not assemble."""
    from kinematics.spherical_finger_model import SMALL_BATCH

    rng = np.random.default_rng(12)
    q = HOME + rng.uniform(-1.6, 1.6, (3 * SMALL_BATCH, 4))
    big = finger_geometry(q)
    assert len(set(np.asarray(big.status).tolist())) >= 3  # several statuses are exercised
    forces_big = contact_forces(q, f10=1.7)
    for part in (q[:1], q[1:4], q[4 : 4 + SMALL_BATCH], q[5]):
        rows = slice(0, 1) if part.ndim == 1 else None
        g = finger_geometry(part)
        c = contact_forces(part, f10=1.7)
        index = [int(np.flatnonzero((q == row).all(axis=1))[0]) for row in np.atleast_2d(part)]
        if rows is not None:
            index = index[0]
        for name in ("points", "contact_points", "contact_directions", "link_frames",
                     "fingertip", "d0", "max_residual"):  # fmt: skip
            np.testing.assert_allclose(getattr(g, name), getattr(big, name)[index], atol=1e-12)
        for group, values in big.loop_residuals.items():
            np.testing.assert_allclose(g.loop_residuals[group], values[index], atol=1e-12)
        for table in ("passive_angles", "margins"):
            for key, values in getattr(big, table).items():
                np.testing.assert_allclose(getattr(g, table)[key], values[index], atol=1e-12)
        for key in ("actuator_dead_centre", "five_bar", "rssr"):
            np.testing.assert_allclose(
                getattr(g.transmission, key), getattr(big.transmission, key)[index], atol=1e-12
            )
        np.testing.assert_array_equal(g.status, big.status[index])
        np.testing.assert_array_equal(g.reason, big.reason[index])
        assert g.points.shape == (*part.shape[:-1], len(POINT_NAMES), 3)
        np.testing.assert_array_equal(c.status, forces_big.status[index])
        for name in ("f", "jacobian", "tau", "d0", "d0_gradient"):
            np.testing.assert_allclose(getattr(c, name), getattr(forces_big, name)[index],
                                       rtol=1e-9, atol=1e-9)  # fmt: skip
        assert not g.points.flags.writeable and not g.link_frames.flags.writeable


def test_the_caller_s_arrays_stay_writable() -> None:
    """Results are read-only, but never by freezing the caller's own arrays."""
    q = np.array(HOME)
    t2, t6 = np.linspace(-2.5, -1.0, 3), np.linspace(2.0, 3.0, 3)
    finger_geometry(q)
    contact_forces(q)
    finger_model(P).point_motion(q, ("O7",))
    stability_map(t2, t6)
    assert q.flags.writeable and t2.flags.writeable and t6.flags.writeable

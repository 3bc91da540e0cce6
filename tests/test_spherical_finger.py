"""Tests of kinematics.spherical_finger (the Hamon spatial finger, route (b): the point model).

Every expected number below comes from the closed forms of ``../shared/papers/READING-NOTES.md``
(section B) or from an independent computation in this file (central differences, the classical
planar formulas, geometric instant centres); none is read back from the code under test.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = str(Path(__file__).resolve().parent.parent)
if REPO not in sys.path:
    sys.path.insert(0, REPO)

from kinematics import spherical_finger as sf  # noqa: E402
from kinematics.spherical_finger import (  # noqa: E402
    LINK_NAMES,
    POINT_NAMES,
    SphericalFingerParams,
    actuator_length,
    actuator_torques,
    assembly_range,
    contact_forces,
    contact_jacobian,
    finger_geometry,
    home_angles,
    home_configuration,
    spherical_4r,
    stability_map,
    transmission_matrix,
)
from kinematics.status import Status  # noqa: E402

P = SphericalFingerParams()
HOME = home_configuration(P)
#: the actuator placement of the printed loop-4 length (lever_angle = pi), pinned where a test
#: evaluates that formula: the default placement is a design choice that may change.
P_PI = SphericalFingerParams(lever_angle=math.pi)
DEG = math.pi / 180.0
ALPHA, ETA = 85.0 * DEG, 40.0 * DEG


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    return math.acos(float(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v))))


def _central_difference(function, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """d function / d q_j by central differences; returns (..., 4) stacked on the last axis."""
    columns = []
    for j in range(4):
        qp, qm = np.array(q, dtype=float), np.array(q, dtype=float)
        qp[..., j] += step
        qm[..., j] -= step
        columns.append((function(qp) - function(qm)) / (2.0 * step))
    return np.stack(columns, axis=-1)


def _richardson(function, q: np.ndarray, step: float = 1e-5) -> np.ndarray:
    """Central differences at step and step/2, Richardson-extrapolated (error O(step^4)).

    For the actuator length, plain central differences lose accuracy where d0 curves sharply
    (measured: relative error up to 9e-7 at h = 1e-6 over 2e4 poses); this reaches 1e-7.
    """
    coarse = _central_difference(function, q, step)
    fine = _central_difference(function, q, step / 2.0)
    return (4.0 * fine - coarse) / 3.0


def _random_ok_poses(count: int, seed: int = 7) -> np.ndarray:
    """Poses across the assembling range (theta2 in (-pi, 0), wide theta6/theta7), ok only."""
    rng = np.random.default_rng(seed)
    q = np.empty((4 * count, 4))
    q[:, 0] = HOME[0] + rng.uniform(-1.0, 1.0, 4 * count)
    q[:, 1] = rng.uniform(-math.pi + 0.02, -0.02, 4 * count)
    q[:, 2] = HOME[2] + rng.uniform(-2.0, 2.0, 4 * count)
    q[:, 3] = HOME[3] + rng.uniform(-2.0, 2.0, 4 * count)
    ok = contact_forces(q).ok
    assert ok.mean() > 0.5, "most random poses should assemble"
    return q[ok][:count]


# --------------------------------------------------------------------------------------------
# Home configuration: the closed forms of the notes
# --------------------------------------------------------------------------------------------


def test_home_angles_match_the_decimals_of_the_notes() -> None:
    """The notes' home values (3 decimals). (The notes' closed forms are the code's own
    formulas, so comparing with them would prove nothing: the printed Eqs 1, 2, 3, 6 below and
    the geometry in test_home_geometry_matches_the_notes are the independent checks.)"""
    h = home_angles(P)
    for name, degrees in (
        ("theta1", 45.968),
        ("theta2", -109.482),
        ("theta6", 135.968),
        ("theta7", 90.0),
        ("m1", 27.639),
        ("theta3", 70.518),
    ):
        assert math.degrees(h[name]) == pytest.approx(degrees, abs=6e-4), name
    np.testing.assert_allclose(HOME, [h["theta1"], h["theta2"], h["theta6"], h["theta7"]])


def test_home_angles_equal_the_printed_equations_1_2_6() -> None:
    a, e = ALPHA, ETA
    eq1 = 0.5 * math.acos((-(math.sin(e / 2) ** 2) + math.cos(a)) / math.cos(e / 2) ** 2)
    t = math.tan(a / 2) * math.tan(e / 2)
    eq2 = -2.0 * math.atan(math.sqrt((-t - 1.0) / (t - 1.0)))
    eq3 = -0.5 * math.acos((2 * math.cos(a) + math.cos(e) - 1) / (math.cos(e) + 1)) - math.pi / 2
    eq6 = 0.5 * math.acos((math.cos(e) - math.sin(a / 2) ** 2) / math.cos(a / 2) ** 2)
    h = home_angles(P)
    assert h["theta1"] == pytest.approx(eq1, abs=1e-12)  # achieved ~1e-16
    assert h["theta2"] == pytest.approx(eq2, abs=1e-12)
    assert h["theta6"] == pytest.approx(-eq3, abs=1e-12)  # reading A's sense (kinematics/README)
    assert h["m1"] == pytest.approx(eq6, abs=1e-12)


def test_home_geometry_matches_the_notes() -> None:
    g = finger_geometry(HOME)
    assert str(g.status) == "ok"
    pt = {name: g.point(name) for name in POINT_NAMES}
    # The notes' sphere radius R = 45.146 mm and z1 = 42.423 mm (Eq 40), from the geometry.
    for joint in ("O2", "O3", "O4", "O5"):
        assert np.linalg.norm(pt[joint] - pt["C"]) == pytest.approx(45.146, abs=5e-4)
    z1 = P.l1 * math.cos(ETA / 2) / (2 * math.sin(ALPHA / 2))  # Eq (40)
    assert z1 == pytest.approx(42.423, abs=5e-4)
    assert np.linalg.norm(pt["P1"] - pt["C"]) == pytest.approx(z1, abs=1e-12)
    assert np.linalg.norm(pt["P6"] - pt["C"]) == pytest.approx(z1, abs=1e-12)
    assert np.linalg.norm(pt["P1"] - pt["P6"]) == pytest.approx(P.l1, abs=1e-12)
    # theta1 is the angle between P2->C and P2->P11 (text of section 2.1).
    assert _angle(pt["C"] - pt["P2"], pt["P11"] - pt["P2"]) == pytest.approx(HOME[0], abs=1e-12)
    # theta6 (magnitude): between P6->C (the coupler's axis towards C) and O6->O7.
    assert _angle(pt["C"] - pt["P6"], pt["O7"] - pt["O6"]) == pytest.approx(HOME[2], abs=1e-12)
    # The spherical rectangle: arcs alpha, eta, alpha, eta and interior angles -theta2.
    for a, b, arc in (
        ("O2", "O3", ALPHA),
        ("O3", "O4", ETA),
        ("O4", "O5", ALPHA),
        ("O5", "O2", ETA),
    ):
        assert _angle(pt[a], pt[b]) == pytest.approx(arc, abs=1e-12)
    # m1: angle between n1 and the plane (O2, C, O3); n1 parallel to n3 at home.
    normal = np.cross(pt["O2"], pt["O3"])
    n = g.contact_directions
    assert math.asin(abs(np.dot(n[0], normal)) / np.linalg.norm(normal)) == pytest.approx(
        home_angles(P)["m1"], abs=1e-12
    )
    np.testing.assert_allclose(n, np.tile(n[2], (4, 1)), atol=1e-12)
    # Straight finger in the plane y = 0 along +z, closing towards +x.
    for name in ("O6", "O7", "S3", "S4", "tip", "P3", "P4", "P7", "P8", "P9", "P11"):
        assert pt[name][1] == pytest.approx(0.0, abs=1e-12), name
    np.testing.assert_allclose(n[2], [1.0, 0.0, 0.0], atol=1e-12)
    direction = (pt["tip"] - pt["P1"]) / np.linalg.norm(pt["tip"] - pt["P1"])
    np.testing.assert_allclose(direction, [0.0, 0.0, 1.0], atol=1e-12)
    assert g.passive_angles["theta3"] == pytest.approx(70.518 * DEG, abs=1e-5)


def test_spherical_4r_theta3_at_home() -> None:
    r = spherical_4r(HOME[1], ALPHA, ETA)
    assert float(r.theta3) == pytest.approx(math.pi + HOME[1], abs=1e-12)
    assert str(r.status) == "ok"


# --------------------------------------------------------------------------------------------
# Symmetry facts and planar four-bar ratios at home
# --------------------------------------------------------------------------------------------


def _passive(q: np.ndarray, name: str) -> np.ndarray:
    return finger_geometry(q).passive_angles[name]


def test_symmetry_facts_at_home() -> None:
    r = spherical_4r(HOME[1], ALPHA, ETA)
    assert abs(float(r.dtheta5_dtheta2)) == pytest.approx(1.0, abs=1e-12)  # Eq 9's rho-ratio
    assert abs(float(r.dtheta3_dtheta2)) == pytest.approx(1.0, abs=1e-12)  # Eq 10's rho-ratio
    d = _central_difference(lambda q: _passive(q, "v1"), HOME, 1e-5)
    assert d[1] == pytest.approx(0.0, abs=1e-9)  # dv1/dtheta2 = 0
    d = _central_difference(lambda q: _passive(q, "psi1"), HOME, 1e-5)
    assert abs(d[1]) == pytest.approx(math.cos(ETA / 2), abs=1e-8)
    # Eq (22), psi1 = -psi6, is a sign convention: with both crosses' angles measured
    # right-handed about the axis pointing to C (P1->C, P6->C), the symmetry gives psi6 = psi1
    # at every theta2 (i.e. -psi1 when psi6 is measured about C->P6).
    q = np.tile(HOME, (9, 1))
    q[:, 1] = np.linspace(-3.0, -0.1, 9)
    g = finger_geometry(q)
    np.testing.assert_allclose(g.passive_angles["psi6"], g.passive_angles["psi1"], atol=1e-12)
    # By the mirror symmetry, the actuator does no work on theta2 at home and f1 = f2.
    result = contact_forces(HOME)
    assert result.tau[1] == pytest.approx(0.0, abs=1e-12)
    assert result.f[0] == pytest.approx(result.f[1], rel=1e-12)


def test_planar_four_bar_ratios_at_home() -> None:
    """Gamma5/Theta6 = 1, Gamma2/Gamma5 = 0.3208, |Gamma5/Theta7| = 0.5227 (Eqs 30, 35, 44)."""
    d5 = _central_difference(lambda q: _passive(q, "psi5"), HOME, 1e-5)
    d2 = _central_difference(lambda q: _passive(q, "psi2"), HOME, 1e-5)
    assert abs(d5[2]) == pytest.approx(1.0, abs=1e-8)
    assert abs(d2[2] / d5[2]) == pytest.approx(0.3208, abs=5e-5)
    assert abs(d5[3]) == pytest.approx(0.5227, abs=5e-5)
    # And the same ratios in the actuator torques (virtual work).
    tau = actuator_torques(HOME)
    assert tau[3] / tau[2] == pytest.approx(d5[3] / d5[2], rel=1e-7)


# --------------------------------------------------------------------------------------------
# Loops, Jacobian, virtual work
# --------------------------------------------------------------------------------------------


def test_loops_close_at_random_poses() -> None:
    q = _random_ok_poses(300)
    g = finger_geometry(q)
    assert np.all(g.ok)
    assert float(np.max(g.max_residual)) < 1e-11  # achieved 2.7e-13
    assert set(g.loop_residuals) == {
        "sphere",
        "spherical_4r",
        "five_bar",
        "rssr",
        "phalanges",
        "actuator",
        "joints",
    }


def test_jacobian_matches_central_differences() -> None:
    q = _random_ok_poses(60)
    jac = contact_jacobian(q)
    normals = finger_geometry(q).contact_directions
    ds = _central_difference(lambda x: finger_geometry(x).contact_points, q)  # (n, 4, 3, 4)
    fd = np.einsum("nic,nicj->nij", normals, ds)
    # achieved 2e-8 here (4.7e-8 over 2e4 poses of the whole range), |J| up to 150 mm
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-6)


def test_actuator_gradient_matches_central_differences() -> None:
    q = _random_ok_poses(60)
    tau = actuator_torques(q, f10=2.5)
    fd = _richardson(lambda x: actuator_length(x), q)
    # relative to the pose's largest torque: achieved <= 1e-7 (2e4 poses, both placements)
    scale = 1.0 + np.abs(tau).max(axis=-1, keepdims=True)
    assert np.max(np.abs(tau + 2.5 * fd) / scale) < 2e-6
    # d0 itself is |P9 P11| of the geometry.
    g = finger_geometry(q)
    np.testing.assert_allclose(
        actuator_length(q), np.linalg.norm(g.point("P9") - g.point("P11"), axis=-1), atol=1e-12
    )


def test_actuator_length_equals_the_printed_loop_4_formula() -> None:
    """The printed loop-4 length holds at every pose for the straight lever (P9 opposite P3),
    with psi1 measured from 0 at home (``SphericalFingerParams.straight_lever``)."""
    straight = SphericalFingerParams.straight_lever()
    q = _random_ok_poses(40)
    g = finger_geometry(q, straight)
    psi1, psi2 = g.passive_angles["psi1"], g.passive_angles["psi2"]
    a0, c0, th1 = P.a0, P.c0, q[:, 0]
    printed = np.sqrt(
        a0**2
        + 2 * a0 * c0 * (np.sin(psi2) * np.sin(th1) * np.cos(psi1) + np.cos(psi2) * np.cos(th1))
        + c0**2
    )
    np.testing.assert_allclose(actuator_length(q, straight), printed, rtol=0, atol=1e-12)


def test_jacobian_zero_pattern() -> None:
    q = _random_ok_poses(100)
    jac = contact_jacobian(q)
    assert np.all(jac[:, 0:2, 2:4] == 0.0)  # S1, S2 independent of theta6, theta7
    assert np.all(jac[:, 2, 3] == 0.0)  # S3 independent of theta7


def test_contact_forces_do_the_actuators_virtual_work() -> None:
    """For a random virtual motion dq, the work of the contact forces, sum_i f_i n_i . dS_i, equals
    the actuator's, -f10 d(d0), with dS_i and d(d0) from central differences of the public
    geometry and actuator length (independent of the J and tau the solve used)."""
    q = _random_ok_poses(100)
    result = contact_forces(q, f10=3.0)
    assert np.all(result.ok)
    rng = np.random.default_rng(12)
    dq = rng.normal(size=q.shape)
    dq /= np.linalg.norm(dq, axis=-1, keepdims=True)
    h = 1e-5

    def along(function):
        return (function(q + h * dq) - function(q - h * dq)) / (2 * h)

    ds = along(lambda x: finger_geometry(x).contact_points)  # (n, 4, 3)
    n = finger_geometry(q).contact_directions
    contact_work = np.einsum("ni,nic,nic->n", result.f, n, ds)
    actuator_work = -3.0 * along(actuator_length)
    scale = 1.0 + np.abs(result.f).max(axis=-1) * np.abs(result.jacobian).max(axis=(-1, -2))
    assert np.max(np.abs(contact_work - actuator_work) / scale) < 1e-7  # achieved <= 2.7e-9


def test_constant_rows_of_the_jacobian() -> None:
    """Eq (8) and the first line of Eq (9): Theta6/f3 = k3, Theta7/f4 = k4,
    Theta6/f4 = k4 - l2 cos(delta7 + theta7), Theta2/f1 = k1 sin(m1) cos(alpha/2)."""
    q = _random_ok_poses(50)
    jac = contact_jacobian(q)
    m1 = home_angles(P)["m1"]
    np.testing.assert_allclose(jac[:, 2, 2], P.k3, atol=1e-12)
    np.testing.assert_allclose(jac[:, 3, 3], P.k4, atol=1e-12)
    np.testing.assert_allclose(jac[:, 3, 2], P.k4 - P.l2 * np.cos(P.delta7 + q[:, 3]), atol=1e-10)
    np.testing.assert_allclose(jac[:, 0, 1], P.k1 * math.sin(m1) * math.cos(ALPHA / 2), atol=1e-10)


def test_transmission_matrix_equals_the_ratios_of_the_actuator_length() -> None:
    """T's first row, -1/g1 and -g_j/g1 with g = grad d0 (Eq 52 corrected), against g from
    central differences of the public actuator length; T^-T [f10, 0, 0, 0] is then the
    finite-difference virtual-work torque -f10 g."""
    q = _random_ok_poses(50)
    t = transmission_matrix(q)
    np.testing.assert_array_equal(t[:, 1:, :], np.broadcast_to(np.eye(4)[1:], (len(q), 3, 4)))
    g = _richardson(lambda x: actuator_length(x), q)
    expected = np.concatenate([-1.0 / g[:, :1], -g[:, 1:] / g[:, :1]], axis=1)
    np.testing.assert_allclose(t[:, 0], expected, rtol=1e-5, atol=1e-9)  # achieved <= 1.3e-6
    tau = np.linalg.solve(np.swapaxes(t, -1, -2), np.array([2.0, 0, 0, 0]))
    scale = 1.0 + np.abs(g).max(axis=-1, keepdims=True)
    assert np.max(np.abs(tau + 2.0 * g) / scale) < 2e-6


def test_positive_f10_pulls_and_closes_at_home() -> None:
    """d0 shrinks as theta1 closes (pulling closes the proximal joint), at the rate of the
    paper's printed F10/Theta1 evaluated at its printed home pose (26.28 mm/rad)."""
    grad = -actuator_torques(HOME)
    assert grad[0] < 0.0
    printed = sf.printed_home_actuator(P)["dd0_dtheta1"]
    assert printed == pytest.approx(26.28, abs=5e-3)  # the chain as printed, to its precision
    assert grad[0] == pytest.approx(-printed, abs=5e-3)
    step = np.array([1e-6, 0.0, 0.0, 0.0])
    fd = (actuator_length(HOME + step) - actuator_length(HOME - step)) / 2e-6
    assert grad[0] == pytest.approx(float(fd), abs=1e-6)

    # With lever_angle = pi the slope is the printed loop-4 F10/Theta1 with the model's angles.
    angles = finger_geometry(HOME, P_PI).passive_angles
    psi1, psi2, th1 = float(angles["psi1"]), float(angles["psi2"]), HOME[0]
    d0 = float(actuator_length(HOME, P_PI))
    printed = (
        P.a0
        * P.c0
        * (math.sin(psi2) * math.cos(psi1) * math.cos(th1) - math.sin(th1) * math.cos(psi2))
        / d0
    )
    assert -actuator_torques(HOME, P_PI)[0] == pytest.approx(printed, abs=1e-12)


def test_forces_at_home() -> None:
    """At home f1 = f2 (mirror symmetry) and f4/f3 is the planar two-phalanx value
    R k3 / (k4 - R (k4 + l2)), R = (dpsi5/dtheta7)/(dpsi5/dtheta6) from central differences of
    the geometry (the notes' planar formulas, straight distal joint): independent of the actuator
    placement. R = 0.5227 > k4/(k4 + l2), so f3 and f4 have opposite signs: home is not a stable
    grasp for Table 1."""
    r = contact_forces(HOME)
    assert r.f[0] == pytest.approx(r.f[1], rel=1e-12)
    d5 = _central_difference(lambda q: _passive(q, "psi5"), HOME, 1e-5)
    ratio = d5[3] / d5[2]
    expected = ratio * P.k3 / (P.k4 - ratio * (P.k4 + P.l2))
    assert r.f[3] / r.f[2] == pytest.approx(expected, rel=1e-10)  # achieved 4e-12
    assert ratio > P.k4 / (P.k4 + P.l2)
    assert r.f[2] * r.f[3] < 0.0


# --------------------------------------------------------------------------------------------
# Planar limit: theta2 frozen at home, f1 and f2 merged into one proximal force
# --------------------------------------------------------------------------------------------


def _line_intersection(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Intersection of the lines (a, b) and (c, d) in the plane y = 0 (x, z coordinates)."""
    a2, b2, c2, d2 = (v[[0, 2]] for v in (a, b, c, d))
    matrix = np.column_stack([b2 - a2, c2 - d2])
    s, _ = np.linalg.solve(matrix, c2 - a2)
    return a2 + s * (b2 - a2)


def _signed_h(o_i: np.ndarray, o_next: np.ndarray, x: np.ndarray) -> float:
    """Signed distance from O_{i+1} along O_i -> O_{i+1} to the point x (plane y = 0)."""
    axis = (o_next - o_i)[[0, 2]]
    return float(np.dot(x - o_next[[0, 2]], axis / np.linalg.norm(axis)))


@pytest.mark.parametrize("seed", range(8))
def test_planar_limit_equals_the_classical_formulas(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = HOME + np.array(
        [rng.uniform(-0.5, 0.5), 0.0, rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6)]
    )
    g = finger_geometry(q)
    pt = {name: g.point(name) for name in POINT_NAMES}
    for name in ("O6", "O7", "P3", "P4", "P7", "P8", "S3", "S4"):
        assert abs(pt[name][1]) < 1e-12  # planar
    l1 = float(np.linalg.norm(pt["O6"] - pt["O1"]))
    l2 = float(np.linalg.norm(pt["O7"] - pt["O6"]))
    # Contact distances along each phalanx, from the geometry.
    axis1 = (pt["O6"] - pt["O1"]) / l1
    k1 = float(np.dot(0.5 * (pt["S1"] + pt["S2"]) - pt["O1"], axis1))
    k2 = float(np.linalg.norm(pt["S3"] - pt["O6"]))
    k3 = float(np.linalg.norm(pt["S4"] - pt["O7"]))
    th2, th3 = q[2] - HOME[2], q[3] - HOME[3]
    # Instant centres: coupler line of each four-bar meets the phalanx line.
    x1 = _line_intersection(pt["P3"], pt["P4"], pt["O1"], pt["O6"])
    x2 = _line_intersection(pt["P7"], pt["P8"], pt["O6"], pt["O7"])
    h1, h2 = _signed_h(pt["O1"], pt["O6"], x1), _signed_h(pt["O6"], pt["O7"], x2)
    r1, r2 = h1 / (h1 + l1), h2 / (h2 + l2)
    # The classical formulas (notes, "Planar limit").
    result = contact_forces(q)
    t_a = result.tau[0]
    jac3 = np.array(
        [
            [k1, 0, 0],
            [k2 + l1 * math.cos(th2), k2, 0],
            [k3 + l2 * math.cos(th3) + l1 * math.cos(th2 + th3), k3 + l2 * math.cos(th3), k3],
        ]
    )
    sub = result.jacobian[np.ix_([0, 2, 3], [0, 2, 3])]
    np.testing.assert_allclose(sub, jac3, rtol=0, atol=1e-12)  # achieved 3e-14
    np.testing.assert_allclose(
        result.tau[[0, 2, 3]], t_a * np.array([1.0, r1, r1 * r2]), rtol=1e-11
    )
    f3 = t_a * r1 * r2 / k3
    f2 = t_a * r1 * (k3 - r2 * (k3 + l2 * math.cos(th3))) / (k2 * k3)
    f1 = (
        t_a
        - (k2 + l1 * math.cos(th2)) * f2
        - (k3 + l2 * math.cos(th3) + l1 * math.cos(th2 + th3)) * f3
    ) / k1
    assert str(result.status) == "ok"
    np.testing.assert_allclose(
        [result.f[0] + result.f[1], result.f[2], result.f[3]], [f1, f2, f3], rtol=1e-11, atol=1e-14
    )


# --------------------------------------------------------------------------------------------
# Singular and infeasible poses: status, never NaN
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("theta2", [0.0, 1e-9, -1e-9, -math.pi, -math.pi + 1e-9, math.pi])
def test_four_bar_change_points_are_singular(theta2: float) -> None:
    q = HOME.copy()
    q[1] = theta2
    r = contact_forces(q)
    assert str(r.status) == Status.SINGULAR.value
    assert "mode-change" in str(r.reason)
    assert np.all(np.isfinite(r.f)) and np.all(r.f == 0.0)
    g = finger_geometry(q)
    assert str(g.status) == Status.SINGULAR.value
    assert np.all(np.isfinite(g.points))


def test_theta2_beyond_a_change_point_is_outside_the_joint_limits() -> None:
    q = HOME.copy()
    q[1] = 0.7
    r = contact_forces(q)
    assert str(r.status) == Status.OUTSIDE_JOINT_LIMITS.value
    assert "(-pi, 0)" in str(r.reason)
    assert np.all(r.f == 0.0)


def test_singular_jacobian_is_reported() -> None:
    """k1 = k2 = 0 puts S1, S2 on the O2, O5 axes: no moment about theta2, J singular."""
    params = SphericalFingerParams(k1=0.0, k2=0.0)
    r = contact_forces(home_configuration(params), params)
    assert str(r.status) == Status.SINGULAR.value
    assert "cond(J)" in str(r.reason)
    assert not np.any(np.isnan(r.f))


def test_near_singular_jacobian_condition_grows() -> None:
    q = np.tile(HOME, (3, 1))
    conds = [
        float(contact_forces(q[0], SphericalFingerParams(k1=k, k2=k)).condition)
        for k in (1e-2, 1e-5, 1e-8)
    ]
    assert conds[0] < conds[1] < conds[2]
    assert (
        conds[2] > sf.CONDITION_LIMIT
        or str(contact_forces(q[0], SphericalFingerParams(k1=1e-8, k2=1e-8)).status) == "singular"
    )


def test_pose_that_cannot_assemble_returns_a_status() -> None:
    params = SphericalFingerParams(b2=70.0)  # |b2 - a2| = 32 mm > |P5 P8| when P8 folds back
    q = home_configuration(params).copy()
    q[3] -= math.pi / 2  # P8 folds towards O6: |P5 P8| = l2 - c2 = 25 mm < 32 mm
    g = finger_geometry(q, params)
    assert str(g.status) == Status.CANNOT_ASSEMBLE.value
    assert "RSSR" in str(g.reason)
    assert np.all(np.isfinite(g.points))
    r = contact_forces(q, params)
    assert str(r.status) == Status.CANNOT_ASSEMBLE.value
    assert np.all(r.f == 0.0)


def test_no_nan_with_ok_status_over_a_wide_grid() -> None:
    t2 = np.linspace(-3.5, 0.5, 41)
    t6 = np.linspace(-3.0, 6.0, 41)
    for params in (P, SphericalFingerParams(b2=70.0)):
        m = stability_map(t2, t6, params)
        assert np.all(np.isfinite(m.forces))
        assert np.all(m.forces[~m.ok] == 0.0)
        assert set(np.unique(m.status)) <= {s.value for s in Status}


# --------------------------------------------------------------------------------------------
# Stability map, assembly range
# --------------------------------------------------------------------------------------------


def test_stability_map_equals_pointwise_contact_forces() -> None:
    t2 = np.linspace(-3.0, -0.2, 7)
    t6 = HOME[2] + np.linspace(-1.0, 1.0, 5)
    m = stability_map(t2, t6, f10=2.0)
    assert m.forces.shape == (7, 5, 4) and m.status.shape == (7, 5)
    q = np.stack(np.broadcast_arrays(HOME[0], t2[:, None], t6[None, :], HOME[3]), axis=-1)
    r = contact_forces(q, f10=2.0)
    np.testing.assert_allclose(m.forces, r.f, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(m.status, r.status)
    assert m.theta1 == HOME[0] and m.theta7 == HOME[3]
    np.testing.assert_array_equal(m.stable, r.stable)


def test_assembly_range() -> None:
    ar = assembly_range(P)
    low, high = ar.theta2
    assert -math.pi < low < -math.pi + 1e-5 and -1e-5 < high < 0.0
    for name in ("theta1", "theta2", "theta6", "theta7"):
        low, high = getattr(ar, name)
        assert low < HOME[("theta1", "theta2", "theta6", "theta7").index(name)] < high
    # Every pose inside the theta2 range (others at home) is ok; a design with a long RSSR rod
    # has a bounded theta7 range whose ends are the edge of assembly.
    q = np.tile(HOME, (50, 1))
    q[:, 1] = np.linspace(ar.theta2[0] + 1e-6, ar.theta2[1] - 1e-6, 50)
    assert np.all(contact_forces(q).ok)
    params = SphericalFingerParams(b2=70.0)
    ar70 = assembly_range(params)
    assert "theta7" not in ar70.full_turn
    home70 = home_configuration(params)
    for end, inward in ((ar70.theta7[0], 1e-7), (ar70.theta7[1], -1e-7)):
        inside, outside = home70.copy(), home70.copy()
        inside[3], outside[3] = end + inward, end - inward
        assert bool(finger_geometry(inside, params).ok)
        assert not bool(finger_geometry(outside, params).ok)


# --------------------------------------------------------------------------------------------
# Inputs and parameters
# --------------------------------------------------------------------------------------------


def test_shapes_and_frames() -> None:
    q = np.tile(HOME, (2, 3, 1))
    g = finger_geometry(q)
    assert g.points.shape == (2, 3, len(POINT_NAMES), 3)
    assert g.link_frames.shape == (2, 3, len(LINK_NAMES), 4, 4)
    assert g.contact_points.shape == g.contact_directions.shape == (2, 3, 4, 3)
    assert g.fingertip.shape == (2, 3, 3) and g.status.shape == (2, 3)
    rotations = g.link_frames[..., :3, :3]
    eye = np.broadcast_to(np.eye(3), rotations.shape)
    np.testing.assert_allclose(np.swapaxes(rotations, -1, -2) @ rotations, eye, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(rotations), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(g.contact_directions, axis=-1), 1.0, atol=1e-12)
    assert contact_jacobian(q).shape == (2, 3, 4, 4)
    assert actuator_torques(q).shape == (2, 3, 4)
    assert actuator_length(q).shape == (2, 3)
    assert contact_forces(q).f.shape == (2, 3, 4)
    # Frame axes follow their links (random poses): the phalanx z-axes run along the phalanges,
    # crank 1's x-axis along C -> O2, the lever's y-axis is the five-bar normal (O1 axis at home).
    gr = finger_geometry(_random_ok_poses(10, seed=5))
    np.testing.assert_allclose(
        gr.frame("intermediate")[:, :3, 2],
        (gr.point("O7") - gr.point("O6")) / P.l2,
        atol=1e-12,
    )
    np.testing.assert_allclose(
        gr.frame("distal")[:, :3, 2], (gr.point("tip") - gr.point("O7")) / P.l3, atol=1e-12
    )
    radius = P.l1 / (2 * math.sin(ALPHA / 2))
    np.testing.assert_allclose(
        gr.frame("crank_1")[:, :3, 0], (gr.point("O2") - gr.point("C")) / radius, atol=1e-12
    )
    np.testing.assert_allclose(gr.frame("rocker")[:, :3, 3], gr.point("P5"), atol=1e-12)
    np.testing.assert_allclose(g.frame("lever")[0, 0, :3, 1], [0.0, 1.0, 0.0], atol=1e-12)
    # Frames carry their points: each link's frame origin is one of its points.
    assert g.frame("distal")[0, 0, :3, 3] == pytest.approx(g.point("O7")[0, 0])
    with pytest.raises(ValueError, match="name"):
        g.point("P12")


@pytest.mark.parametrize(
    "bad, match",
    [
        ([0.1, 0.2, 0.3], r"q must have shape \(\.\.\., 4\)"),
        ([0.1, float("nan"), 0.3, 0.4], "q must be finite"),
        ([0.1, 0.2, float("inf"), 0.4], "q must be finite"),
    ],
)
def test_bad_q_raises_naming_it(bad, match) -> None:
    for function in (
        finger_geometry,
        contact_jacobian,
        actuator_length,
        actuator_torques,
        contact_forces,
        transmission_matrix,
    ):
        with pytest.raises(ValueError, match=match):
            function(bad)


def test_bad_f10_and_grids_raise() -> None:
    with pytest.raises(ValueError, match="f10"):
        contact_forces(HOME, f10=float("nan"))
    with pytest.raises(ValueError, match="theta2s"):
        stability_map(np.zeros((2, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="theta6s"):
        stability_map(np.zeros(2), [0.0, float("nan")])
    with pytest.raises(TypeError, match="params"):
        contact_forces(HOME, params="table 1")


@pytest.mark.parametrize(
    "changes, match",
    [
        ({"alpha": 120 * DEG, "eta": 60 * DEG}, r"alpha \+ eta must be < pi"),
        ({"alpha": 100 * DEG, "eta": 85 * DEG}, r"alpha \+ eta must be < pi"),
        ({"l1": -61.0}, "l1 must be > 0"),
        ({"b2": 0.0}, "b2 must be > 0"),
        ({"a0": float("nan")}, "a0 must be finite"),
        ({"k3": 50.0}, "k3 must lie in"),
        ({"alpha": 0.0}, "alpha must lie in"),
        ({"b1": 5.0}, r"five-bar loop .* cannot be assembled at home.*\|b1 - a1\|"),
        ({"b2": 5.0}, r"RSSR loop .* cannot be assembled at home.*\|b2 - a2\|"),
        ({"rssr_assembly": "mirrored"}, "rssr_assembly must be one of"),
    ],
)
def test_bad_parameters_raise_naming_the_parameter_and_rule(changes, match) -> None:
    with pytest.raises(ValueError, match=match):
        SphericalFingerParams(**changes)


def test_table_1_defaults() -> None:
    assert (P.l1, P.l2, P.l3, P.a0, P.a1, P.b1, P.c0, P.c1) == (61, 41, 38, 100, 38, 58, 28, 16)
    assert (P.k1, P.k2, P.k3, P.k4) == (30.5, 30.5, 20.5, 19.0)
    assert P.alpha == pytest.approx(ALPHA) and P.eta == pytest.approx(ETA)
    assert SphericalFingerParams.table_1(l2=50.0).k3 == 25.0
    with pytest.raises(ValueError, match="unknown"):
        SphericalFingerParams.table_1(l9=1.0)


# --------------------------------------------------------------------------------------------
# The Figure 11 slice (the printed equations' evidence is in tests/test_errata.py)
# --------------------------------------------------------------------------------------------


def test_figure_11_slice_has_no_stable_pose() -> None:
    """The finding the README reports: with theta1, theta7 at home, f3 and f4 never share a
    sign, so no pose of Figure 11's slice is stable; f1 changes sign close to home."""
    t2 = np.linspace(-math.pi + 0.01, -0.01, 81)
    t6 = np.linspace(HOME[2] - math.pi / 2, HOME[2] + math.pi / 2, 81)
    m = stability_map(t2, t6)
    assert m.ok.mean() > 0.9  # the rest is near singular (a transmission angle below 2 deg)
    assert not np.any(m.stable)
    assert np.all(m.forces[..., 2][m.ok] * m.forces[..., 3][m.ok] < 0.0)
    q = np.tile(HOME, (2, 1))
    q[:, 1] = HOME[1] + np.array([-0.05, 0.05])
    assert np.all(contact_forces(q).f[:, 0] > 0.0)  # the default lever: f1 > 0 about home


def test_f1_changes_sign_1_92_deg_below_home_with_the_straight_lever() -> None:
    """Issue 7's figure: with the straight lever f1 = 0 on theta6 = home at theta2 = -1.9443
    rad, 1.92 deg below home (the earlier README said 1.2 deg)."""
    straight = SphericalFingerParams.straight_lever()
    q = np.tile(HOME, (2, 1))
    q[:, 1] = [-1.9444, -1.9442]
    # The straight lever's home is near singular (3.05 deg from the actuator's dead centre), so
    # contact_forces withholds f there; solve J^T f = tau from the public J and tau instead.
    assert np.all(contact_forces(q, straight).status == Status.NEAR_SINGULAR.value)
    jac, tau = contact_jacobian(q, straight), actuator_torques(q, straight)
    f1 = np.linalg.solve(np.swapaxes(jac, -1, -2), tau[..., None])[:, 0, 0]
    assert f1[0] < 0.0 < f1[1]


# --------------------------------------------------------------------------------------------
# The figure command
# --------------------------------------------------------------------------------------------

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_figure_command_writes_a_png(tmp_path: Path) -> None:
    import subprocess

    out = tmp_path / "fig11.png"
    completed = subprocess.run(
        [sys.executable, "-m", "kinematics.figures", "fig11", "--out", str(out), "--n", "15"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert completed.returncode == 0, completed.stderr
    assert out.read_bytes()[:8] == PNG_SIGNATURE


@pytest.mark.parametrize(
    "args",
    [
        ["forces"],
        ["stable"],
        ["fig11", "--force", "3"],
        ["fig11", "--theta7", "2.8", "--theta2", "-3", "-0.2"],
    ],
)
def test_figure_variants_write_pngs(tmp_path: Path, args: list[str]) -> None:
    from kinematics.figures import main

    out = tmp_path / "sub" / "figure.png"
    assert main([*args, "--out", str(out), "--n", "9"]) == 0
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_singular_transmission_is_reported() -> None:
    """P9 placed on the ray P11 -> P1 beyond O1 (lever_angle chosen so): d0 = a0 + c0 is at its
    maximum, d(d0)/dq = 0, T cannot be inverted and the actuator exerts no torque."""
    g = finger_geometry(HOME)
    e3 = (g.point("P3") - g.point("P2")) / P.a1
    params = SphericalFingerParams(lever_angle=-math.atan2(e3[2], e3[0]))
    home = home_configuration(params)
    assert float(actuator_length(home, params)) == pytest.approx(P.a0 + P.c0, abs=1e-9)
    r = contact_forces(home, params)
    assert str(r.status) == Status.SINGULAR.value
    assert "transmission matrix T" in str(r.reason)
    assert np.all(r.f == 0.0)
    np.testing.assert_array_equal(transmission_matrix(home, params)[0], 0.0)


def test_actuator_through_its_pivot_is_reported_not_nan() -> None:
    """a0 = c0: at one theta1, P9 lands on P11 (d0 = 0) and d(d0)/dtheta1 is undefined."""
    params = SphericalFingerParams(a0=28.0, c0=28.0)
    home = home_configuration(params)
    g = finger_geometry(home, params)
    u9, u11 = g.point("P9") - g.point("P1"), g.point("P11") - g.point("P1")
    # The proximal link turns by +delta about +y; P9 (on it) meets the palm point P11 when
    # R_y(delta) u9 = u11, i.e. delta = atan2 of (u9 x u11) . y over u9 . u11.
    delta = math.atan2(np.cross(u9, u11)[1], np.dot(u9, u11))
    q = home.copy()
    q[0] += delta
    assert float(actuator_length(q, params)) < 1e-9
    r = contact_forces(q, params)
    assert str(r.status) == Status.SINGULAR.value
    assert not np.any(np.isnan(r.f)) and np.all(r.f == 0.0)
    assert not np.any(np.isnan(r.tau))


def test_theta1_is_the_angle_between_p2c_and_p2p11() -> None:
    q = _random_ok_poses(20, seed=11)
    g = finger_geometry(q)
    for i in range(len(q)):
        c, p2, p11 = g.point("C")[i], g.point("P2")[i], g.point("P11")[i]
        assert _angle(c - p2, p11 - p2) == pytest.approx(abs(_wrap_pi(q[i, 0])), abs=1e-9)
    # Increasing theta1 moves the fingertip towards +x (closing) at home.
    tip = finger_geometry(HOME + np.array([[0.0, 0, 0, 0], [1e-3, 0, 0, 0]])).fingertip
    assert tip[1, 0] > tip[0, 0]


def _wrap_pi(angle: float) -> float:
    return math.atan2(math.sin(angle), math.cos(angle))

"""Property-based tests (hypothesis) of the spatial finger: loops close, 4R residuals, J, f."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

REPO = str(Path(__file__).resolve().parent.parent)
if REPO not in sys.path:
    sys.path.insert(0, REPO)

from kinematics.spherical_4r import eq13_theta3_as_printed, spherical_4r  # noqa: E402
from kinematics.spherical_finger import (  # noqa: E402
    SphericalFingerParams,
    actuator_length,
    contact_forces,
    finger_geometry,
    home_configuration,
)
from kinematics.status import Status  # noqa: E402

P = SphericalFingerParams()
HOME = home_configuration(P)
SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _rotation(axis: str, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def poses() -> st.SearchStrategy[np.ndarray]:
    """Poses across the assembling range: theta2 in (-pi, 0), theta6/theta7 over +-2.5 rad."""
    return st.tuples(
        st.floats(HOME[0] - 1.0, HOME[0] + 1.0),
        st.floats(-math.pi + 1e-4, -1e-4),
        st.floats(HOME[2] - 2.5, HOME[2] + 2.5),
        st.floats(HOME[3] - 2.5, HOME[3] + 2.5),
    ).map(np.array)


@SETTINGS
@given(poses())
def test_every_loop_closes(q: np.ndarray) -> None:
    g = finger_geometry(q)
    assert np.all(np.isfinite(g.points)) and np.all(np.isfinite(g.link_frames))
    if str(g.status) in {Status.OK.value, Status.NEAR_SINGULAR.value}:  # the loops close
        assert float(g.max_residual) < 1e-11, g.loop_residuals  # achieved <= 3.6e-13 (2e4 poses)
    else:
        assert str(g.status) in {Status.CANNOT_ASSEMBLE.value, Status.SINGULAR.value}
        assert str(g.reason)


@SETTINGS
@given(st.floats(-math.pi, math.pi))
def test_spherical_4r_closes_on_both_modes(theta2: float) -> None:
    alpha, eta = P.alpha, P.eta
    r = spherical_4r(theta2, alpha, eta)
    u2, u3, u4, u5 = r.directions
    for u in (u3, u4):
        assert abs(np.linalg.norm(u) - 1.0) < 1e-12
    assert abs(np.dot(u4, u5) - math.cos(alpha)) < 1e-12
    assert abs(np.dot(u4, u3) - math.cos(eta)) < 1e-12
    assert abs(np.dot(u3, u2) - math.cos(alpha)) < 1e-12
    # theta3 reproduces u4 through the chain of Eq (11); the other mode closes too.
    z = np.array([0.0, 0.0, 1.0])
    for theta3 in (float(r.theta3), float(r.theta3_other)):
        w = (
            -_rotation("z", float(r.theta2))
            @ _rotation("x", alpha)
            @ _rotation("z", theta3)
            @ (_rotation("x", eta) @ z)
        )
        assert abs(np.dot(w, u5) - math.cos(alpha)) < 1e-12
        assert abs(np.dot(w, u3) - math.cos(eta)) < 1e-12
    w = -_rotation("z", float(r.theta2)) @ _rotation("x", alpha) @ _rotation("z", float(r.theta3))
    np.testing.assert_allclose(w @ _rotation("x", eta) @ z, u4, atol=1e-12)
    if str(r.status) == "ok":
        # velocity ratios against central differences (steps h and h/2: their difference bounds
        # the truncation error, which grows without bound next to a change point)
        for name, exact in (("theta3", r.dtheta3_dtheta2), ("theta5", r.dtheta5_dtheta2)):
            fd = [_rate(name, theta2, h) for h in (1e-6, 5e-7)]
            bound = 1e-8 * (1.0 + abs(float(exact))) + 4.0 * abs(fd[0] - fd[1])
            assert abs(fd[1] - float(exact)) < bound  # achieved 2.8e-10 relative (2e4 values)


def _rate(name: str, theta2: float, h: float) -> float:
    """d(theta3 or theta5)/dtheta2 of spherical_4r by a central difference of step h."""
    plus = getattr(spherical_4r(theta2 + h, P.alpha, P.eta), name)
    minus = getattr(spherical_4r(theta2 - h, P.alpha, P.eta), name)
    return float(np.angle(np.exp(1j * (plus - minus)))) / (2 * h)


@SETTINGS
@given(st.floats(-math.pi + 1e-3, -1e-3))
def test_eq13_selected_root_is_theta3_on_the_working_mode(theta2: float) -> None:
    """The notes' finding: Eq (13)'s selected root equals theta3 on the parallelogram mode."""
    selected, _ = eq13_theta3_as_printed(theta2, P.alpha, P.eta)
    theta3 = spherical_4r(theta2, P.alpha, P.eta).theta3
    assert abs(np.angle(np.exp(1j * (selected - theta3)))) < 1e-11  # achieved 9.4e-13


@SETTINGS
@given(poses())
def test_jacobian_structure_and_virtual_work(q: np.ndarray) -> None:
    r = contact_forces(q, f10=1.7)
    assert np.all(np.isfinite(r.f)) and np.all(np.isfinite(r.jacobian))
    jac = r.jacobian
    assert np.all(jac[0:2, 2:4] == 0.0) and jac[2, 3] == 0.0
    if not bool(r.ok):
        assert np.all(r.f == 0.0) and str(r.reason)
        return
    # J and tau against central differences of the public geometry and actuator length, and the
    # forces against the virtual work of the same finite differences (not against the solve).
    normals = finger_geometry(q).contact_directions
    scale = 1.0 + np.abs(r.tau).max()
    for j in range(4):
        steps = {h: _differences(q, j, h) for h in (1e-5, 5e-6)}
        if any(d is None for d in steps.values()):
            continue
        ds, dd0 = steps[5e-6]
        # J: plain central difference, achieved <= 4.7e-8 mm (2e4 poses)
        np.testing.assert_allclose(np.sum(normals * ds, axis=-1), jac[:, j], rtol=0, atol=1e-6)
        # tau: Richardson-extrapolated; the h/2 vs h gap bounds the error next to a dead point
        richardson = (4.0 * dd0 - steps[1e-5][1]) / 3.0
        bound = 2e-6 * scale + 1.7 * 4.0 * abs(richardson - dd0)  # N mm
        assert abs(-1.7 * richardson - r.tau[j]) < bound  # achieved <= 1e-7 relative
        # virtual work along q_j: sum_i f_i n_i . dS_i = -f10 d(d0)
        contact_work = float(r.f @ np.sum(normals * ds, axis=-1))
        assert abs(contact_work + 1.7 * richardson) < bound + 1e-6 * np.abs(r.f).sum()


def _differences(q: np.ndarray, j: int, h: float):
    """(dS_i/dq_j (4, 3), d(d0)/dq_j) by central differences, or None if a side is not ok."""
    qp, qm = q.copy(), q.copy()
    qp[j] += h
    qm[j] -= h
    gp, gm = finger_geometry(qp), finger_geometry(qm)
    if not (bool(gp.ok) and bool(gm.ok)):
        return None
    ds = (gp.contact_points - gm.contact_points) / (2 * h)
    return ds, float(actuator_length(qp) - actuator_length(qm)) / (2 * h)

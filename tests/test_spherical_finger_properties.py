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
    contact_jacobian,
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
        assert float(g.max_residual) < 1e-9, g.loop_residuals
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
        # velocity ratios against central differences
        h = 1e-6
        plus, minus = spherical_4r(theta2 + h, alpha, eta), spherical_4r(theta2 - h, alpha, eta)
        d3 = np.angle(np.exp(1j * (plus.theta3 - minus.theta3))) / (2 * h)
        d5 = np.angle(np.exp(1j * (plus.theta5 - minus.theta5))) / (2 * h)
        scale = 1.0 + abs(float(r.dtheta3_dtheta2))
        assert abs(d3 - float(r.dtheta3_dtheta2)) < 1e-6 * scale
        assert abs(d5 - float(r.dtheta5_dtheta2)) < 1e-6 * (1.0 + abs(float(r.dtheta5_dtheta2)))


@SETTINGS
@given(st.floats(-math.pi + 1e-3, -1e-3))
def test_eq13_selected_root_is_theta3_on_the_working_mode(theta2: float) -> None:
    """The notes' finding: Eq (13)'s selected root equals theta3 on the parallelogram mode."""
    selected, _ = eq13_theta3_as_printed(theta2, P.alpha, P.eta)
    theta3 = spherical_4r(theta2, P.alpha, P.eta).theta3
    assert abs(np.angle(np.exp(1j * (selected - theta3)))) < 1e-9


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
    np.testing.assert_allclose(jac.T @ r.f, r.tau, atol=1e-9 * (1.0 + np.abs(r.tau).max()))
    # J against central differences of the solved geometry.
    h = 1e-6
    normals = finger_geometry(q).contact_directions
    for j in range(4):
        qp, qm = q.copy(), q.copy()
        qp[j] += h
        qm[j] -= h
        gp, gm = finger_geometry(qp), finger_geometry(qm)
        if not (bool(gp.ok) and bool(gm.ok)):
            continue
        ds = (gp.contact_points - gm.contact_points) / (2 * h)
        np.testing.assert_allclose(
            np.sum(normals * ds, axis=-1), jac[:, j], atol=1e-6 * (1.0 + np.abs(jac).max())
        )
        fd = (actuator_length(qp) - actuator_length(qm)) / (2 * h)
        assert abs(-1.7 * fd - r.tau[j]) < 1e-6 * (1.0 + abs(r.tau[j]))
    np.testing.assert_allclose(contact_jacobian(q), jac)

"""Property-based tests (hypothesis) of kinematics.coupled_finger's inverse kinematics."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

# The repository root on sys.path, so that `pytest tests/...` works without installing the
# package (pyproject.toml's pytest options set no pythonpath).
REPO = str(Path(__file__).resolve().parent.parent)
if REPO not in sys.path:
    sys.path.insert(0, REPO)

from kinematics.coupled_finger import (  # noqa: E402
    CoupledFingerParams,
    coupled_joint_vector,
    forward_kinematics,
    solve_ik,
    solve_ik_paper,
)
from kinematics.status import Status  # noqa: E402

PARAMETER_SETS = [CoupledFingerParams(), CoupledFingerParams.table_ii()]
STATUSES = {Status.OK.value, Status.UNREACHABLE.value, Status.OUTSIDE_JOINT_LIMITS.value}
SETTINGS = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: Bound on the squared-distance error of a target computed by FK and re-solved (mm^2): d^2 is
#: known to ~2 d |dp| with |dp| ~ 1e-13 mm; 1e-10 leaves a margin of ~4.
D2_ERROR_MM2 = 1e-10


def joint_value(low: float, high: float) -> st.SearchStrategy[float]:
    """Uniform-ish floats in [low, high], with the limits themselves drawn often."""
    return st.one_of(
        st.floats(low, high, allow_nan=False, allow_infinity=False),
        st.sampled_from([low, high]),
    )


@st.composite
def poses_within_limits(draw: st.DrawFn) -> tuple[CoupledFingerParams, np.ndarray]:
    """(params, q012 rad) with q0, q1, q2 within the limits; nearly straight fingers often."""
    params = draw(st.sampled_from(PARAMETER_SETS))
    q0 = draw(joint_value(*params.q0_limits))
    q1 = draw(joint_value(*params.q1_limits))
    low, high = params.q2_range
    q2 = draw(
        st.one_of(
            joint_value(low, high),
            st.floats(0.0, 1e-5),
            st.sampled_from([0.0, 5e-324, 1e-300, 1e-16, 1e-12, 1e-9, 1e-7]),
        )
    )
    return params, np.array([q0, q1, q2])


def q2_tolerance(q2: float, params: CoupledFingerParams) -> float:
    """Conditioning of q2: near 0 the reach falls like c q2^2 (c = dh/dq2(0)^2), so a d^2 error
    E gives |dq2| ~ E / (2 c q2), at most sqrt(E / c) at q2 = 0; elsewhere it is tiny."""
    c = params._fold_constants[5] ** 2
    return min(math.sqrt(D2_ERROR_MM2 / c), D2_ERROR_MM2 / (2.0 * c * max(q2, 1e-300))) + 1e-11


@SETTINGS
@given(poses_within_limits())
def test_round_trip_within_limits(case: tuple[CoupledFingerParams, np.ndarray]) -> None:
    params, q012 = case
    q = coupled_joint_vector(q012, params)
    target = forward_kinematics(q, params)
    result = solve_ik(target, params)
    assert bool(result.ok), str(result.reason)
    assert str(result.status) == "ok"
    assert float(result.tip_error) <= 1e-9
    assert np.linalg.norm(forward_kinematics(result.q, params) - target) <= 1e-9
    assert result.q[3] == params.kq * result.q[2]  # exactly
    assert np.all(result.q >= params.lower_limits) and np.all(result.q <= params.upper_limits)
    tolerance = q2_tolerance(q012[2], params)
    assert abs(result.q[2] - q[2]) <= tolerance
    assert abs(result.q[1] - q[1]) <= tolerance + 1e-11  # dq1 ~ d(atan2(B, A))/dq2 dq2 <= dq2
    r = math.hypot(target[0], target[1])
    if r > 1e-6:  # q0 is ill-conditioned near the q0 axis (and irrelevant on it)
        assert abs(result.q[0] - q[0]) <= 1e-12 * (1.0 + 132.0 / r)


@SETTINGS
@given(st.lists(poses_within_limits(), min_size=1, max_size=8))
def test_batch_agrees_with_scalar(cases: list[tuple[CoupledFingerParams, np.ndarray]]) -> None:
    params = cases[0][0]
    q012 = np.array([q for p, q in cases if p is params])
    targets = forward_kinematics(coupled_joint_vector(q012, params), params)
    targets = np.vstack([targets, targets * 1.7])  # add some infeasible ones
    batch = solve_ik(targets, params)
    for index, target in enumerate(targets):
        one = solve_ik(target, params)
        assert str(one.status) == batch.status[index]
        assert str(one.reason) == batch.reason[index]
        assert float(one.tip_error) <= 1e-9 or bool(one.ok) is False
        # math vs numpy round differently by an ulp; q2 (and q1, q3) amplify it near q2 = 0
        tolerance = max(1e-9, q2_tolerance(min(one.q[2], batch.q[index, 2]), params))
        assert np.allclose(one.q, batch.q[index], rtol=0, atol=tolerance)


coordinates = st.floats(-250.0, 250.0, allow_nan=False, allow_infinity=False)


@SETTINGS
@given(
    st.sampled_from(PARAMETER_SETS),
    st.tuples(coordinates, coordinates, coordinates),
    st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1)),
)
def test_any_target_gets_a_valid_answer(
    params: CoupledFingerParams,
    target: tuple[float, float, float],
    fractions: tuple[float, float, float],
) -> None:
    """Anywhere: never raises; q finite, within limits, coupled; an ok answer reaches the target,
    any other is no farther than a random pose within limits."""
    target = np.array(target)
    result = solve_ik(target, params)
    status = str(result.status)
    assert status in STATUSES
    q = result.q
    assert np.all(np.isfinite(q))
    assert np.all(q >= params.lower_limits) and np.all(q <= params.upper_limits)
    assert q[3] == params.kq * q[2]
    error = float(np.linalg.norm(forward_kinematics(q, params) - target))
    assert float(result.tip_error) == pytest.approx(error, rel=1e-12, abs=1e-15)
    if bool(result.ok):
        assert status == "ok" and error <= 1e-9
    else:
        assert status != "ok" and "nearest reachable pose" in str(result.reason)
        assert error > 1e-12  # an infeasible target is really not reached
        low, high = params.lower_limits[:3], params.upper_limits[:3]
        other = coupled_joint_vector(low + np.array(fractions) * (high - low), params)
        assert error <= np.linalg.norm(forward_kinematics(other, params) - target) + 1e-9


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(poses_within_limits())
def test_paper_method_invariants(case: tuple[CoupledFingerParams, np.ndarray]) -> None:
    """The paper's iterate reaches the target with its uncoupled q3 (Eq 19 read backwards), so
    Eq 26's epsilon is the tip error of the coupled pose; q is always finite within limits."""
    params, q012 = case
    assume(q012[2] > 1e-3)  # nearly straight fingers take the full 1000 iterations: see unit tests
    target = forward_kinematics(coupled_joint_vector(q012, params), params)
    result = solve_ik_paper(target, params)
    assert str(result.status) in STATUSES | {Status.NOT_CONVERGED.value}
    q = result.q
    assert np.all(np.isfinite(q))
    assert np.all(q >= params.lower_limits) and np.all(q <= params.upper_limits)
    q_paper = result.q_paper
    assert np.all(np.isfinite(q_paper))  # a reachable target always has real iterates
    assert np.linalg.norm(forward_kinematics(q_paper, params) - target) <= 1e-9
    coupled = coupled_joint_vector(q_paper[:3], params)
    epsilon = np.linalg.norm(forward_kinematics(coupled, params) - target)
    assert abs(float(result.epsilon) - epsilon) <= 1e-9
    assert float(result.phi) == float(result.phi_init) + (int(result.iterations) - 1) * 0.01 or (
        abs(float(result.phi) - float(result.phi_init) - (int(result.iterations) - 1) * 0.01)
        <= 1e-9
    )
    if bool(result.ok):
        np.testing.assert_array_equal(q, coupled)
        assert abs(float(result.tip_error) - epsilon) <= 1e-9
        assert q_paper[3] >= params.kq * q_paper[2]  # Eq 14 met
    else:
        assert float(result.tip_error) <= 1e-9  # reachable: the nearest pose is exact

"""Tests of kinematics.coupled_finger: the paper's Table II, parameters, FK, both IKs, errors.

Property-based tests (hypothesis) are in ``test_coupled_finger_properties.py``.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

# The repository root on sys.path, so that `pytest tests/...` works without installing the
# package (pyproject.toml's pytest options set no pythonpath; see the report to the lead).
REPO = str(Path(__file__).resolve().parent.parent)
if REPO not in sys.path:
    sys.path.insert(0, REPO)

from kinematics import coupled_finger as cf  # noqa: E402
from kinematics.coupled_finger import (  # noqa: E402
    CoupledFingerParams,
    CoupledIKResult,
    PaperIKResult,
    coupled_joint_vector,
    forward_kinematics,
    joint_positions,
    nearest_reachable_pose,
    sample_workspace,
    solve_ik,
    solve_ik_paper,
)
from kinematics.status import Status  # noqa: E402

TABLE_I = CoupledFingerParams()
TABLE_II = CoupledFingerParams.table_ii()
D = math.radians

# Table II as printed: target (mm), phi_init, q0, q1, q2, q3, phi (deg), N, time (ms), eps (mm).
# Decimal places as printed matter: the table truncates (does not round) its values.
TABLE_II_ROWS = [
    ((-8.0, 0.0, 106.0), "97.93", 0.0, "56.84791", "62.8957", "42.3640", "162.1076", 113, "3.4",
     "0.227"),
    ((-62.0, 0.0, 107.0), "125.40", 0.0, "99.9838", "37.8921", "25.9202", "163.7961", 68, "2.0",
     "0.344"),
    ((-81.7, 0.0, 16.0), "177.85", 0.0, "132.6782", "69.9494", "46.8452", "249.4720", 126, "3.8",
     "0.111"),
    ((-24.1, 0.0, 67.4), "118.03", 0.0, "62.3796", "90.9328", "60.97", "212.2912", 169, "5.1",
     "0.186"),
]  # fmt: skip
TABLE_II_TARGETS = np.array([row[0] for row in TABLE_II_ROWS])


def decimals(printed: str) -> int:
    return len(printed.split(".")[1])


def truncated(value: float, printed: str) -> bool:
    """``value`` truncated (towards -inf) to the printed number of decimals equals ``printed``."""
    scale = 10 ** decimals(printed)
    return math.floor(value * scale) == round(float(printed) * scale)


@pytest.fixture(scope="module")
def table_ii_result() -> PaperIKResult:
    return solve_ik_paper(TABLE_II_TARGETS, TABLE_II)


# --------------------------------------------------------------------------------------------
# Table II
# --------------------------------------------------------------------------------------------


def test_table_ii_iteration_counts_are_reproduced_exactly(table_ii_result: PaperIKResult) -> None:
    assert table_ii_result.iterations.tolist() == [row[7] for row in TABLE_II_ROWS]


@pytest.mark.parametrize("row", range(4))
def test_table_ii_joint_values_within_1e_3_deg(table_ii_result: PaperIKResult, row: int) -> None:
    q = np.degrees(table_ii_result.q_paper[row])
    printed = TABLE_II_ROWS[row]
    assert q[0] == pytest.approx(printed[2], abs=1e-12)
    assert q[1] == pytest.approx(float(printed[3]), abs=1e-3)
    assert q[2] == pytest.approx(float(printed[4]), abs=1e-3)
    # Row 4's q3 is printed with two decimals only (60.97 for 60.9788): 1e-2 is its resolution.
    q3_tolerance = 1e-2 if row == 3 else 1e-3
    assert q[3] == pytest.approx(float(printed[5]), abs=q3_tolerance)
    assert table_ii_result.epsilon[row] == pytest.approx(float(printed[9]), abs=2e-3)


@pytest.mark.parametrize("row", range(4))
def test_table_ii_prints_truncated_values(table_ii_result: PaperIKResult, row: int) -> None:
    """Every printed phi_init, q1, q2, q3 and epsilon is our value truncated to its decimals.

    This is stricter than any tolerance: e.g. row 1's q1 = 56.8479177 prints as 56.84791,
    row 2's epsilon = 0.34496 as 0.344, row 4's q3 = 60.9788 as 60.97.
    """
    printed = TABLE_II_ROWS[row]
    result = table_ii_result
    assert truncated(math.degrees(result.phi_init[row]), printed[1])
    for joint in (1, 2, 3):
        assert truncated(math.degrees(result.q_paper[row, joint]), printed[2 + joint])
    assert truncated(float(result.epsilon[row]), printed[9])


def test_table_ii_phi_column_and_the_row_4_typo(table_ii_result: PaperIKResult) -> None:
    phi = np.degrees(table_ii_result.phi)
    printed = np.array([float(row[6]) for row in TABLE_II_ROWS])
    # Rows 1-3 agree to 1e-3 deg (not to the last printed digit: 1.4e-4, 1.6e-4, 9.6e-4 off).
    assert np.all(np.abs(phi[:3] - printed[:3]) < 1e-3)
    # Row 4 prints 212.2912: the true phi is 214.2913, a one-digit typo (2 for 4) ...
    assert abs(phi[3] - printed[3]) > 1.99
    assert phi[3] == pytest.approx(printed[3] + 2.0, abs=2e-4)
    # ... confirmed by phi = q1 + q2 + q3 (Eq 3 with the iterated q3) and by the iteration count.
    assert math.radians(phi[3]) == pytest.approx(float(np.sum(table_ii_result.q_paper[3, 1:])))
    expected = table_ii_result.phi_init + (table_ii_result.iterations - 1) * 0.01
    np.testing.assert_allclose(table_ii_result.phi, expected, rtol=0, atol=1e-12)


def test_table_ii_time_column_is_iterations_times_30_us() -> None:
    for row in TABLE_II_ROWS:
        assert f"{row[7] * 30e-3:.1f}" == row[8]


def test_table_ii_statuses(table_ii_result: PaperIKResult) -> None:
    """Rows 1-3 are within the limits; row 4 is not (q2 = 90.93 > 90), though its numbers are."""
    assert table_ii_result.status.tolist() == ["ok", "ok", "ok", "outside_joint_limits"]
    assert table_ii_result.ok.tolist() == [True, True, True, False]
    assert "q2 = 90.9 deg is outside [0, 90] deg" in str(table_ii_result.reason[3])
    q = table_ii_result.q
    assert np.all(np.isfinite(q))
    assert np.all(q >= TABLE_II.lower_limits) and np.all(q <= TABLE_II.upper_limits)
    # Rows 1-3: q is the coupled pose of the paper's answer and its tip error is epsilon.
    np.testing.assert_array_equal(q[:3, :3], table_ii_result.q_paper[:3, :3])
    np.testing.assert_array_equal(q[:3, 3], TABLE_II.kq * q[:3, 2])
    np.testing.assert_allclose(table_ii_result.tip_error[:3], table_ii_result.epsilon[:3])
    # Row 4: q is the nearest reachable pose, at the q2 = 90 deg limit.
    assert q[3, 2] == pytest.approx(D(90.0), abs=1e-12)
    exact = solve_ik(TABLE_II_TARGETS[3], TABLE_II)
    assert float(table_ii_result.tip_error[3]) == pytest.approx(float(exact.tip_error), abs=1e-9)


def test_table_ii_epsilon_is_the_tip_error_of_the_coupled_pose(
    table_ii_result: PaperIKResult,
) -> None:
    """FK(q_paper) = target (the iterate reaches it with the uncoupled q3), so Eq 26's epsilon
    is exactly the tip error of the realisable pose (q0, q1, q2, kq q2)."""
    q_paper = table_ii_result.q_paper
    np.testing.assert_allclose(forward_kinematics(q_paper, TABLE_II), TABLE_II_TARGETS, atol=1e-12)
    coupled = coupled_joint_vector(q_paper[:, :3], TABLE_II)
    miss = np.linalg.norm(forward_kinematics(coupled, TABLE_II) - TABLE_II_TARGETS, axis=-1)
    np.testing.assert_allclose(table_ii_result.epsilon, miss, atol=1e-12)


def test_table_i_l4_28_misses_every_target_by_2_mm_along_the_distal_link() -> None:
    """The published joint values with Table I (l4 = 28) miss every target by 2.000 mm, along the
    distal link; with l4 = 30 they hit it (to the printed precision). Table II used l4 = 30."""
    for row in TABLE_II_ROWS:
        q = np.array([D(row[2]), D(float(row[3])), D(float(row[4])), D(float(row[5]))])
        target = np.array(row[0])
        miss = forward_kinematics(q, TABLE_I) - target
        distal = np.array([math.cos(q[1] + q[2] + q[3]), 0.0, math.sin(q[1] + q[2] + q[3])])
        # Row 4's q3 has two decimals only (up to 0.01 deg x 28 mm = 0.005 mm).
        tolerance = 5e-3 if row[5] == "60.97" else 3e-4
        assert np.linalg.norm(miss) == pytest.approx(2.000, abs=tolerance)
        assert miss @ distal == pytest.approx(-2.000, abs=tolerance)
        assert np.linalg.norm(np.cross(miss, distal)) < tolerance
        assert np.linalg.norm(forward_kinematics(q, TABLE_II) - target) < tolerance


def test_table_i_does_not_reproduce_the_iteration_counts() -> None:
    counts = solve_ik_paper(TABLE_II_TARGETS, TABLE_I).iterations.tolist()
    assert counts == [113, 65, 127, 173]  # the table prints 113 / 68 / 126 / 169


def test_exact_solution_agrees_with_the_paper_within_its_step_bound(
    table_ii_result: PaperIKResult,
) -> None:
    """The paper stops at the first phi_N with q3 >= kq q2, so the exact phi* (where q3 = kq q2)
    lies in (phi_{N-1}, phi_N]; the paper's q_i(phi) equals the exact q_i at phi*, hence
    |q_i(phi_N) - q_i*| <= max |dq_i/dphi| * dphi over that step (mean value theorem)."""
    relaxed = dataclasses.replace(TABLE_II, q2_limits=(0.0, D(100.0)), q3_limits=(0.0, D(70.0)))
    exact = solve_ik(TABLE_II_TARGETS, relaxed)
    assert exact.ok.all()
    dphi = 0.01
    for row in range(4):
        q0, q1, q2, _ = exact.q[row]
        phi_star = q1 + q2 + relaxed.kq * q2
        phi_n = float(table_ii_result.phi[row])
        assert phi_n - dphi < phi_star <= phi_n
        samples = np.linspace(phi_n - dphi, phi_n, 201)
        path = np.array(
            [cf._paper_iterate(*TABLE_II_TARGETS[row], q0, phi, TABLE_II) for phi in samples]
        )
        slope = np.max(np.abs(np.diff(path, axis=0)), axis=0) / (samples[1] - samples[0])
        bound = 1.05 * slope * dphi
        deviation = np.abs(table_ii_result.q_paper[row, 1:3] - exact.q[row, 1:3])
        assert np.all(deviation <= bound[:2]), (row, deviation, bound)
        # and the exact tip error is at rounding level while the paper's is epsilon
        assert float(exact.tip_error[row]) < 1e-12


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


def test_default_params_are_table_i() -> None:
    p = CoupledFingerParams()
    assert (p.l1h, p.l1v, p.l2, p.l3, p.l4, p.kq) == (5.0, 12.75, 62.0, 37.0, 28.0, 2.0 / 3.0)
    assert np.degrees(p.q0_limits) == pytest.approx([-60.0, 60.0])
    assert np.degrees(p.q1_limits) == pytest.approx([45.0, 135.0])
    assert np.degrees(p.q2_limits) == pytest.approx([0.0, 90.0])
    assert np.degrees(p.q3_limits) == pytest.approx([0.0, 60.0])
    assert CoupledFingerParams.table_ii() == dataclasses.replace(p, l4=30.0)
    assert p.max_reach == 127.0
    assert hash(p) == hash(CoupledFingerParams())


def test_effective_q2_range_respects_the_q3_limits_in_floating_point() -> None:
    assert TABLE_I.q2_range == pytest.approx((0.0, D(90.0)), abs=1e-15)
    for high in (0.5, 0.3, 1.0 / 3.0, 0.1):
        params = CoupledFingerParams(q3_limits=(0.0, high), q2_limits=(0.0, D(100.0)))
        top = params.q2_range[1]
        assert params.kq * top <= high and top == pytest.approx(high / params.kq, rel=1e-15)
    params = CoupledFingerParams(q3_limits=(0.2, 0.5))
    assert params.kq * params.q2_range[0] >= 0.2


def test_min_reach_is_the_folded_distance() -> None:
    fold = TABLE_I.q2_domain_max
    q = np.array([0.0, 0.7, fold, TABLE_I.kq * fold])
    tip = forward_kinematics(q, TABLE_I)
    j1 = np.array([TABLE_I.l1h, 0.0, TABLE_I.l1v])
    assert np.linalg.norm(tip - j1) == pytest.approx(TABLE_I.min_reach, rel=1e-12)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"l2": 0.0}, r"CoupledFingerParams\.l2 must be > 0"),
        ({"l3": -1.0}, r"CoupledFingerParams\.l3 must be > 0"),
        ({"l4": math.nan}, r"CoupledFingerParams\.l4 must be finite"),
        ({"l4": math.inf}, r"CoupledFingerParams\.l4 must be finite"),
        ({"l1h": -1.0}, r"CoupledFingerParams\.l1h must be >= 0"),
        ({"l1v": -0.5}, r"CoupledFingerParams\.l1v must be >= 0"),
        ({"kq": 0.0}, r"CoupledFingerParams\.kq must lie in \(0, 1\]"),
        ({"kq": 1.5}, r"CoupledFingerParams\.kq must lie in \(0, 1\]"),
        ({"q0_limits": (1.0, 0.0)}, r"CoupledFingerParams\.q0_limits must be ordered"),
        ({"q0_limits": (-4.0, 0.0)}, r"CoupledFingerParams\.q0_limits\[0\] must lie in \(-3"),
        ({"q0_limits": (-math.pi, 0.0)}, r"CoupledFingerParams\.q0_limits\[0\] must lie in"),
        ({"q1_limits": (0.0, 4.0)}, r"CoupledFingerParams\.q1_limits\[1\] must lie in"),
        ({"q1_limits": (0.0, math.nan)}, r"CoupledFingerParams\.q1_limits\[1\] must be finite"),
        ({"q1_limits": (0.0,)}, r"CoupledFingerParams\.q1_limits must be a pair"),
        ({"q2_limits": (-0.1, 1.0)}, r"CoupledFingerParams\.q2_limits must lie within \[0, pi"),
        ({"q2_limits": (0.0, 2.0)}, r"CoupledFingerParams\.q2_limits must lie within \[0, pi"),
        ({"q3_limits": (1.2, 1.3)}, r"CoupledFingerParams\.q3_limits / kq must overlap"),
        ({"q3_limits": (0.5, 0.2)}, r"CoupledFingerParams\.q3_limits must be ordered"),
    ],
)
def test_invalid_params_raise_value_error_naming_field_and_rule(
    changes: dict[str, object], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        CoupledFingerParams(**changes)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "changes", [{"l2": "long"}, {"kq": None}, {"q0_limits": None}, {"q1_limits": ("a", 1.0)}]
)
def test_non_numeric_params_raise_type_error(changes: dict[str, object]) -> None:
    with pytest.raises(TypeError, match="CoupledFingerParams"):
        CoupledFingerParams(**changes)  # type: ignore[arg-type]


def test_q2_limits_up_to_the_unique_root_domain_are_accepted() -> None:
    below = math.nextafter(math.pi / (1.0 + 2.0 / 3.0), 0.0)
    params = CoupledFingerParams(q2_limits=(0.0, below), q3_limits=(0.0, 2.0))
    assert params.q2_range[1] == below
    with pytest.raises(ValueError, match="q2_limits"):
        CoupledFingerParams(q2_limits=(0.0, math.pi / (1.0 + 2.0 / 3.0)))


def test_params_are_frozen_and_normalised() -> None:
    params = CoupledFingerParams(l2=62, q1_limits=[D(45.0), D(135.0)])  # type: ignore[arg-type]
    assert isinstance(params.l2, float) and isinstance(params.q1_limits, tuple)
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.l2 = 1.0  # type: ignore[misc]


# --------------------------------------------------------------------------------------------
# Forward kinematics
# --------------------------------------------------------------------------------------------


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def rot_about_minus_y(angle: float) -> np.ndarray:
    """Rotation about -y: turns +x towards +z (the sense of q1, q2, q3)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0, -s, 0], [0, 1, 0, 0], [s, 0, c, 0], [0, 0, 0, 1.0]])


def translate(x: float, y: float, z: float) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = (x, y, z)
    return out


def chain_of_transforms(q: np.ndarray, params: CoupledFingerParams) -> list[np.ndarray]:
    """Independent FK: the URDF-like chain of homogeneous transforms; joint origins j0..tip."""
    frames = [rot_z(q[0])]
    frames.append(frames[-1] @ translate(params.l1h, 0, params.l1v) @ rot_about_minus_y(q[1]))
    frames.append(frames[-1] @ translate(params.l2, 0, 0) @ rot_about_minus_y(q[2]))
    frames.append(frames[-1] @ translate(params.l3, 0, 0) @ rot_about_minus_y(q[3]))
    frames.append(frames[-1] @ translate(params.l4, 0, 0))
    return [frame[:3, 3] for frame in frames]


def test_forward_kinematics_matches_a_chain_of_homogeneous_transforms() -> None:
    rng = np.random.default_rng(3)
    for params in (TABLE_I, TABLE_II):
        q = rng.uniform(-3.0, 3.0, size=(50, 4))
        tips = forward_kinematics(q, params)
        joints = joint_positions(q, params)
        for row in range(q.shape[0]):
            expected = np.array(chain_of_transforms(q[row], params))
            np.testing.assert_allclose(joints[row], expected, atol=1e-12)
            np.testing.assert_allclose(tips[row], expected[-1], atol=1e-12)


def test_forward_kinematics_known_poses() -> None:
    # straight and horizontal at q0 = 0: tip on +x at l1h + l2 + l3 + l4, height l1v
    np.testing.assert_allclose(forward_kinematics([0, 0, 0, 0], TABLE_I), [132.0, 0, 12.75])
    # straight up
    np.testing.assert_allclose(
        forward_kinematics([0.3, D(90), 0, 0], TABLE_I),
        [5.0 * math.cos(0.3), 5.0 * math.sin(0.3), 12.75 + 127.0],
        atol=1e-12,
    )
    # the paper's Eq 19 (x line corrected to l3): p3 + (l1h + l4 cos phi)(cos q0, sin q0), ...
    q0, q1, q2, q3 = 0.4, 1.1, 0.7, 0.5
    phi = q1 + q2 + q3
    planar = TABLE_I.l2 * math.cos(q1) + TABLE_I.l3 * math.cos(q1 + q2)
    expected = [
        math.cos(q0) * planar + (TABLE_I.l1h + TABLE_I.l4 * math.cos(phi)) * math.cos(q0),
        math.sin(q0) * planar + (TABLE_I.l1h + TABLE_I.l4 * math.cos(phi)) * math.sin(q0),
        TABLE_I.l2 * math.sin(q1) + TABLE_I.l3 * math.sin(q1 + q2)
        + TABLE_I.l1v + TABLE_I.l4 * math.sin(phi),
    ]  # fmt: skip
    np.testing.assert_allclose(forward_kinematics([q0, q1, q2, q3], TABLE_I), expected, atol=1e-12)


def test_joint_positions_link_lengths_and_base() -> None:
    q = coupled_joint_vector(np.array([[0.2, 1.0, 0.6], [-0.9, 2.0, 1.4]]), TABLE_I)
    joints = joint_positions(q, TABLE_I)
    assert joints.shape == (2, 5, 3)
    np.testing.assert_array_equal(joints[:, 0], 0.0)
    lengths = np.linalg.norm(np.diff(joints, axis=1), axis=-1)
    offset = math.hypot(TABLE_I.l1h, TABLE_I.l1v)
    np.testing.assert_allclose(lengths, [[offset, 62.0, 37.0, 28.0]] * 2, atol=1e-12)
    # j1 lies at height l1v on the q0 axis' circle of radius l1h
    np.testing.assert_allclose(joints[:, 1, 2], TABLE_I.l1v)
    np.testing.assert_allclose(np.hypot(joints[:, 1, 0], joints[:, 1, 1]), TABLE_I.l1h)


def test_coupled_joint_vector_applies_the_coupling() -> None:
    q = coupled_joint_vector([[0.1, 0.2, 0.9]], TABLE_I)
    assert q.shape == (1, 4)
    assert q[0, 3] == TABLE_I.kq * 0.9
    assert coupled_joint_vector([0.1, 0.2, 0.9], TABLE_I).shape == (4,)


def test_fk_shapes() -> None:
    assert forward_kinematics(np.zeros(4)).shape == (3,)
    assert forward_kinematics(np.zeros((2, 3, 4))).shape == (2, 3, 3)
    assert joint_positions(np.zeros((2, 3, 4))).shape == (2, 3, 5, 3)
    assert forward_kinematics(np.zeros((0, 4))).shape == (0, 3)


# --------------------------------------------------------------------------------------------
# Bad inputs: a caller's mistake raises
# --------------------------------------------------------------------------------------------

BAD_TARGETS = [
    ([math.nan, 0.0, 50.0], ValueError, "finite"),
    ([0.0, math.inf, 50.0], ValueError, "finite"),
    ([[1.0, 2.0, 3.0], [0.0, -math.inf, 1.0]], ValueError, r"entry \(1, 1\)"),
    ([1.0, 2.0], ValueError, r"shape \(\.\.\., 3\)"),
    (np.zeros((3, 2)), ValueError, r"shape \(\.\.\., 3\)"),
    (np.zeros(4), ValueError, r"shape \(\.\.\., 3\)"),
    (5.0, ValueError, r"shape \(\.\.\., 3\)"),
    ("abc", TypeError, "array of numbers"),
    (["a", "b", "c"], TypeError, "array of numbers"),
    (None, ValueError, "shape"),
]


@pytest.mark.parametrize(("target", "error", "message"), BAD_TARGETS)
@pytest.mark.parametrize("solver", [solve_ik, solve_ik_paper, nearest_reachable_pose])
def test_bad_targets_raise(target: object, error: type, message: str, solver: object) -> None:
    with pytest.raises(error, match=message):
        solver(target, TABLE_I)  # type: ignore[operator]


@pytest.mark.parametrize("function", [forward_kinematics, joint_positions])
def test_bad_joint_vectors_raise(function: object) -> None:
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        function(np.zeros(3), TABLE_I)  # type: ignore[operator]
    with pytest.raises(ValueError, match="q must be finite"):
        function([0.0, math.nan, 0.0, 0.0], TABLE_I)  # type: ignore[operator]
    with pytest.raises(TypeError, match="params must be a CoupledFingerParams"):
        function(np.zeros(4), {"l2": 62.0})  # type: ignore[operator]


def test_bad_solver_options_raise() -> None:
    target = TABLE_II_TARGETS[0]
    with pytest.raises(ValueError, match="dphi must be > 0"):
        solve_ik_paper(target, TABLE_II, dphi=0.0)
    with pytest.raises(ValueError, match="dphi must be finite"):
        solve_ik_paper(target, TABLE_II, dphi=math.nan)
    with pytest.raises(ValueError, match="max_iterations must be >= 1"):
        solve_ik_paper(target, TABLE_II, max_iterations=0)
    with pytest.raises(TypeError, match="max_iterations must be an int"):
        solve_ik_paper(target, TABLE_II, max_iterations=10.5)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="params must be a CoupledFingerParams"):
        solve_ik(target, None)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="n must be an int"):
        sample_workspace(TABLE_I, n=2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n must be >= 1"):
        sample_workspace(TABLE_I, n=0)


# --------------------------------------------------------------------------------------------
# Exact solver: shapes, scalar path, feasible targets
# --------------------------------------------------------------------------------------------


def result_fields(result: CoupledIKResult) -> dict[str, np.ndarray]:
    return {f.name: getattr(result, f.name) for f in dataclasses.fields(result)}


@pytest.mark.parametrize("solver", [solve_ik, solve_ik_paper])
@pytest.mark.parametrize("batch", [(), (5,), (2, 3), (0,)])
def test_batch_shapes_are_preserved(solver: object, batch: tuple[int, ...]) -> None:
    rng = np.random.default_rng(11)
    targets = rng.uniform([-120, -120, -60], [120, 120, 150], size=(*batch, 3))
    result = solver(targets, TABLE_I)  # type: ignore[operator]
    for name, value in result_fields(result).items():
        trailing = {"target": (3,), "q": (4,), "q_paper": (4,)}.get(name, ())
        assert value.shape == (*batch, *trailing), name
        assert not value.flags.writeable, name
    assert result.ok.dtype == bool and result.iterations.dtype.kind == "i"
    assert result.status.dtype.kind == "U" and result.reason.dtype.kind == "U"
    assert np.all(np.isfinite(result.q))


def test_scalar_results_are_zero_dimensional() -> None:
    result = solve_ik(TABLE_II_TARGETS[0], TABLE_I)
    assert result.ok.shape == () and bool(result.ok) is True
    assert str(result.status) == "ok" and result.status == Status.OK
    assert result.q.shape == (4,)
    assert float(result.tip_error) < 1e-12
    assert int(result.iterations) >= 1
    paper = solve_ik_paper(TABLE_II_TARGETS[0], TABLE_II)
    assert int(paper.iterations) == 113 and str(paper.status) == "ok"
    assert float(paper.epsilon) == pytest.approx(0.227, abs=1e-3)


def mixed_targets(n: int, seed: int) -> np.ndarray:
    """Reachable, outside-limit and unreachable targets, plus straight and limit poses."""
    rng = np.random.default_rng(seed)
    lower, upper = TABLE_I.lower_limits[:3], TABLE_I.upper_limits[:3]
    inside = forward_kinematics(
        coupled_joint_vector(rng.uniform(lower, upper, size=(n, 3)), TABLE_I), TABLE_I
    )
    corners = np.array(np.meshgrid(*zip(lower, upper, strict=True))).reshape(3, -1).T
    straight = np.column_stack([rng.uniform(-1, 1, 8), rng.uniform(0.8, 2.3, 8), np.zeros(8)])
    straight[:, 2] = [0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3, 3e-3, 1e-2]
    special = forward_kinematics(
        coupled_joint_vector(np.vstack([corners, straight]), TABLE_I), TABLE_I
    )
    anywhere = rng.uniform([-200, -200, -150], [200, 200, 200], size=(n, 3))
    return np.vstack([inside, special, anywhere])


def test_scalar_path_agrees_with_the_vectorised_path() -> None:
    targets = mixed_targets(150, seed=21)
    batch = solve_ik(targets, TABLE_I)
    assert 0 < np.sum(batch.ok) < len(targets)
    for index, target in enumerate(targets):
        one = solve_ik(target, TABLE_I)
        assert str(one.status) == batch.status[index]
        assert bool(one.ok) == batch.ok[index]
        assert str(one.reason) == batch.reason[index]
        # math and numpy may round an ulp apart; near q2 = 0 that moves q2 by up to ~1e-7 rad
        # (the reach falls like q2^2) while the tip stays put
        nearly_straight = min(one.q[2], batch.q[index, 2]) < 1e-6
        atol = 2e-7 if nearly_straight else 1e-9
        np.testing.assert_allclose(one.q, batch.q[index], rtol=0, atol=atol)
        assert float(one.tip_error) == pytest.approx(float(batch.tip_error[index]), abs=1e-9)


def test_reachable_targets_round_trip_to_machine_precision() -> None:
    targets = mixed_targets(2000, seed=5)[: 2000 + 16]
    result = solve_ik(targets, TABLE_I)
    assert result.ok.all() and (result.status == "ok").all()
    assert np.max(result.tip_error) < 1e-12
    np.testing.assert_allclose(forward_kinematics(result.q, TABLE_I), targets, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(result.q[:, 3], TABLE_I.kq * result.q[:, 2])
    assert np.all(result.q >= TABLE_I.lower_limits) and np.all(result.q <= TABLE_I.upper_limits)
    assert np.all(result.reason == "")
    assert result.iterations.max() <= 6


def test_newton_converges_for_nearly_straight_fingers() -> None:
    """Where dD/dq2 -> 0 (q2 -> 0) the cancellation-free form keeps the root simple."""
    for q2 in [0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-4, 1e-2]:
        q = coupled_joint_vector([0.3, 1.2, q2], TABLE_I)
        target = forward_kinematics(q, TABLE_I)
        result = solve_ik(target, TABLE_I)
        assert bool(result.ok), q2
        assert float(result.tip_error) < 1e-12
        # q2 is ill-conditioned at 0 (the tip moves by ~q2^2): |dq2| <~ sqrt(eps L^2 / c) / c
        assert abs(result.q[2] - q2) < 1e-7
        assert int(result.iterations) <= 6


def test_the_opposite_azimuth_is_used_when_q0_limits_allow_it() -> None:
    """Nearly straight towards azimuth 150 deg: the folded q0 = -30 deg would need a negative r
    farther than the reach, so only the opposite azimuth (allowed by wide q0 limits) works."""
    wide = CoupledFingerParams(q0_limits=(D(-179.0), D(179.0)))
    q = coupled_joint_vector([D(150.0), D(45.0), D(0.1)], wide)
    target = forward_kinematics(q, wide)
    result = solve_ik(target, wide)
    assert bool(result.ok) and float(result.tip_error) < 1e-12
    np.testing.assert_allclose(result.q, q, atol=1e-9)
    batch = solve_ik(target[None], wide)
    assert bool(batch.ok[0]) and np.allclose(batch.q[0], q, atol=1e-9)
    # with the default limits the same target is behind the base
    assert str(solve_ik(target, TABLE_I).status) == "outside_joint_limits"


# --------------------------------------------------------------------------------------------
# Infeasible targets: never raise; status, reason, nearest reachable pose
# --------------------------------------------------------------------------------------------

BEHIND = forward_kinematics(coupled_joint_vector([D(80.0), D(80.0), D(40.0)], TABLE_I), TABLE_I)
OVER = forward_kinematics(coupled_joint_vector([0.0, D(150.0), D(20.0)], TABLE_I), TABLE_I)
INFEASIBLE = {
    "too far": ((300.0, 0.0, 0.0), "unreachable", "the finger reaches at most 127.0 mm"),
    "too close": ((5.0, 0.0, 20.0), "unreachable", "folds no closer than 41.8 mm"),
    "at j1": ((5.0, 0.0, 12.75), "unreachable", "folds no closer than"),
    "on the axis": ((0.0, 0.0, 0.0), "unreachable", "folds no closer than"),
    "behind the base": (tuple(BEHIND), "outside_joint_limits", "q0 = 80.0 deg is outside"),
    "below the base": ((60.0, 0.0, -40.0), "outside_joint_limits", "q1 = "),
    "too bent": ((-24.1, 0.0, 67.4), "outside_joint_limits", "q2 = 91.3 deg is outside [0, 90]"),
    "over the top": (tuple(OVER), "outside_joint_limits", "q1 = 150.0 deg is outside [45, 135]"),
}  # fmt: skip


@pytest.fixture(scope="module")
def brute_force_tips() -> np.ndarray:
    """Tips of a dense grid over the joint box (q0 x q1 x q2: 1 x 0.5 x 0.5 deg)."""
    lower, upper = TABLE_I.lower_limits[:3], TABLE_I.upper_limits[:3]
    axes = [np.linspace(lo, hi, n) for lo, hi, n in zip(lower, upper, (121, 181, 181), strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return forward_kinematics(coupled_joint_vector(grid, TABLE_I), TABLE_I)


#: Largest distance from any point of the joint box to the nearest grid point's tip: half a grid
#: step per joint times that joint's largest lever arm (|r| <= 132, 127, l3 + (1 + kq) l4 mm).
GRID_GAP_MM = D(0.5) * 132.0 + D(0.25) * 127.0 + D(0.25) * (37.0 + 28.0 * 5.0 / 3.0)


def assert_is_nearest_pose(
    q: np.ndarray, distance: float, target: np.ndarray, tips: np.ndarray
) -> None:
    assert np.all(np.isfinite(q))
    assert np.all(q >= TABLE_I.lower_limits) and np.all(q <= TABLE_I.upper_limits)
    assert q[3] == TABLE_I.kq * q[2]
    assert distance == pytest.approx(np.linalg.norm(forward_kinematics(q, TABLE_I) - target))
    brute = float(np.min(np.linalg.norm(tips - target, axis=-1)))
    assert distance <= brute + 1e-9  # no grid pose is nearer
    assert distance >= brute - GRID_GAP_MM  # and it is a real pose (not better than possible)
    # locally optimal too: a fine grid around q is no nearer
    steps = np.linspace(-D(0.5), D(0.5), 11)
    local = np.stack(np.meshgrid(steps, steps, steps, indexing="ij"), axis=-1).reshape(-1, 3)
    around = np.clip(q[:3] + local, TABLE_I.lower_limits[:3], TABLE_I.upper_limits[:3])
    near = forward_kinematics(coupled_joint_vector(around, TABLE_I), TABLE_I)
    assert distance <= np.min(np.linalg.norm(near - target, axis=-1)) + 1e-9


@pytest.mark.parametrize("case", sorted(INFEASIBLE))
def test_infeasible_targets(case: str, brute_force_tips: np.ndarray) -> None:
    target, status, reason = INFEASIBLE[case]
    target = np.array(target)
    result = solve_ik(target, TABLE_I)
    assert str(result.status) == status
    assert not bool(result.ok)
    assert reason in str(result.reason), str(result.reason)
    assert "showing the nearest reachable pose" in str(result.reason)
    assert_is_nearest_pose(result.q, float(result.tip_error), target, brute_force_tips)
    q, distance = nearest_reachable_pose(target, TABLE_I)
    np.testing.assert_array_equal(q, result.q)
    assert float(distance) == float(result.tip_error)


def test_random_infeasible_targets_get_the_nearest_pose(brute_force_tips: np.ndarray) -> None:
    rng = np.random.default_rng(8)
    targets = rng.uniform([-220, -220, -160], [220, 220, 220], size=(60, 3))
    outside = forward_kinematics(
        coupled_joint_vector(rng.uniform([-1.7, 0.2, 0.0], [1.7, 2.9, 1.85], (60, 3)), TABLE_I),
        TABLE_I,
    )
    targets = np.vstack([targets, outside])
    result = solve_ik(targets, TABLE_I)
    assert np.sum(~result.ok) > 60
    for index in np.flatnonzero(~result.ok):
        assert result.status[index] in ("unreachable", "outside_joint_limits")
        assert "nearest reachable pose" in result.reason[index]
        assert_is_nearest_pose(
            result.q[index], float(result.tip_error[index]), targets[index], brute_force_tips
        )


def test_nearest_reachable_pose_of_reachable_targets_is_exact() -> None:
    targets = mixed_targets(50, seed=2)[:50].reshape(5, 10, 3)
    q, distance = nearest_reachable_pose(targets, TABLE_I)
    assert q.shape == (5, 10, 4) and distance.shape == (5, 10)
    assert np.max(distance) < 1e-12


# --------------------------------------------------------------------------------------------
# The paper's method: its failures are measurable
# --------------------------------------------------------------------------------------------


def test_paper_method_never_stops_for_a_nearly_straight_finger() -> None:
    target = forward_kinematics(coupled_joint_vector([0.0, D(70.0), D(0.05)], TABLE_I), TABLE_I)
    result = solve_ik_paper(target, TABLE_I)
    assert str(result.status) == "not_converged" and not bool(result.ok)
    assert int(result.iterations) == 1000
    assert "was not met in 1000 iterations" in str(result.reason)
    assert np.all(np.isfinite(result.q)) and float(result.tip_error) < 1e-9  # nearest = exact
    assert np.all(np.isfinite(result.q_paper))  # the last iterate is reported


def test_paper_method_max_iterations_and_iteration_convention() -> None:
    target = TABLE_II_TARGETS[0]
    short = solve_ik_paper(target, TABLE_II, max_iterations=112)
    assert str(short.status) == "not_converged" and int(short.iterations) == 112
    last = cf._paper_iterate(*target, 0.0, float(short.phi_init) + 111 * 0.01, TABLE_II)
    np.testing.assert_allclose(short.q_paper[1:], last, atol=1e-12)
    assert float(short.phi) == pytest.approx(float(short.phi_init) + 111 * 0.01, abs=1e-12)
    enough = solve_ik_paper(target, TABLE_II, max_iterations=113)
    assert str(enough.status) == "ok" and int(enough.iterations) == 113
    # a target met at phi_init stops at N = 1
    q = coupled_joint_vector([0.0, D(80.0), D(30.0)], TABLE_II)
    phi_exact = q[1] + q[2] + q[3]
    start = cf._paper_phi_init(*forward_kinematics(q, TABLE_II), 0.0, TABLE_II)
    assert start < phi_exact  # Eq 16's premise: phi_init is below the true phi


def test_paper_method_false_branch_is_reported() -> None:
    """A target below j1 behind the finger: Eq 24 puts phi_init near -180 deg, but the true
    phi = q1 + (1 + kq) q2 = 271.7 deg, so at phi = -88.3 deg (the true phi - 360) the iterate
    has the right q1, q2 and q3 off by -360 deg: Eq 14 is not met. The method steps on until
    beta = atan2(z3, s) (Eq 21) crosses its branch cut: q1 drops by 360 deg, q3 = phi - q1 - q2
    jumps by +360 deg and Eq 14 is met at once, on a false branch (unwrapped, as in the paper)."""
    q = coupled_joint_vector([0.0, D(130.0), D(85.0)], TABLE_I)
    target = forward_kinematics(q, TABLE_I)
    result = solve_ik_paper(target, TABLE_I)
    assert float(result.phi_init) < D(-178.0)
    at_true_phi = cf._paper_iterate(*target, 0.0, q[1] + q[2] + q[3] - 2 * math.pi, TABLE_I)
    np.testing.assert_allclose(at_true_phi, [q[1], q[2], q[3] - 2 * math.pi], atol=1e-9)
    q1_paper, q3_paper = result.q_paper[1], result.q_paper[3]
    assert q1_paper < -math.pi and q3_paper >= TABLE_I.kq * result.q_paper[2]
    assert str(result.status) == "outside_joint_limits" and not bool(result.ok)
    assert "false branch" in str(result.reason) and "q1 = -188.1 deg" in str(result.reason)
    assert float(result.epsilon) > 50.0
    assert np.all(np.isfinite(result.q)) and float(result.tip_error) < 1e-9
    assert bool(solve_ik(target, TABLE_I).ok)


def test_paper_method_full_turn_for_a_nearly_straight_finger() -> None:
    """Nearly straight (q2 = 0.25 deg): Eq 14 is missed on the first pass, phi goes a full turn
    and q3 = phi - q1 - q2 comes back 360 deg higher, which meets Eq 14. The coupled pose is
    within the limits, so the status is ok; the reason says what happened."""
    target = forward_kinematics(
        coupled_joint_vector([D(52.21), D(118.43), D(0.25)], TABLE_I), TABLE_I
    )
    result = solve_ik_paper(target, TABLE_I)
    assert int(result.iterations) > 2 * math.pi / 0.01
    assert result.q_paper[3] > math.pi
    assert str(result.status) == "ok"
    assert "full turn" in str(result.reason)
    assert float(result.epsilon) < 1.0


def test_paper_method_steps_over_phi_without_a_real_elbow() -> None:
    """Eq 18 gives |cos q2| > 1 where the wrist is out of the 2-link's reach; a literal coding
    computes NaN there, the stop test is false and the method steps on. Here the first
    iterations have no real elbow, later ones do, and the method stops on a real iterate."""
    params = TABLE_I
    j1 = np.array([params.l1h, 0.0, params.l1v])
    target = j1 + 48.0 * np.array([math.cos(D(110.0)), 0.0, math.sin(D(110.0))])
    start = cf._paper_phi_init(*target, 0.0, params)
    assert cf._paper_iterate(*target, 0.0, start, params) is None
    result = solve_ik_paper(target, params)
    assert int(result.iterations) > 1
    assert np.all(np.isfinite(result.q_paper)) and np.isfinite(float(result.epsilon))
    np.testing.assert_allclose(forward_kinematics(result.q_paper, params), target, atol=1e-9)
    assert str(result.status) == "outside_joint_limits"  # this fold needs q2 > 90 deg
    assert np.all(np.isfinite(result.q))


def test_paper_method_without_any_real_elbow_reports_no_value() -> None:
    result = solve_ik_paper(np.array([300.0, 0.0, 0.0]), TABLE_I, max_iterations=50)
    assert str(result.status) == "not_converged"
    assert "no real elbow" in str(result.reason)
    assert np.all(np.isnan(result.q_paper[1:])) and math.isnan(float(result.epsilon))
    assert np.all(np.isfinite(result.q))
    assert float(result.tip_error) == pytest.approx(float(solve_ik([300.0, 0, 0]).tip_error))


# --------------------------------------------------------------------------------------------
# Workspace sampling
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("params", [TABLE_I, TABLE_II])
def test_sample_workspace_points_are_reachable(params: CoupledFingerParams) -> None:
    points = sample_workspace(params, n=3000, seed=4)
    assert points.shape == (3000, 3)
    result = solve_ik(points, params)
    assert result.ok.all() and np.max(result.tip_error) < 1e-12
    np.testing.assert_array_equal(points, sample_workspace(params, n=3000, seed=4))
    assert not np.array_equal(points, sample_workspace(params, n=3000, seed=5))

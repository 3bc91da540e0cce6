"""The simulation exports: the coupled finger and the closed-loop hand as MJCF, run in MuJoCo.

Every expected value comes from the project's public functions (``forward_kinematics``,
``hand_pose``, ``grasp_configuration``, ``actuator_length``, ``actuator_torques``), never from
the exporter: MuJoCo's forward kinematics of the exported tree, its equality residuals between
independently placed sites, and its dynamics are compared with them.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pybullet
import pytest
import yourdfpy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinematics.conventions import M_PER_MM
from kinematics.coupled_finger import CoupledFingerParams, forward_kinematics
from kinematics.export import (
    COUPLED_FINGER_SERVO,
    CUT_JOINTS,
    DENSITY_KG_PER_M3,
    NAMED_JOINTS,
    TREE_JOINTS,
    HandModelSettings,
    coupled_finger_mjcf,
    hand_mjcf,
    main,
)
from kinematics.hand import GRASP_NAMES, HandParams, grasp_configuration, hand_pose
from kinematics.spherical_finger import (
    LINK_NAMES,
    LINK_POINTS,
    POINT_NAMES,
    actuator_length,
    actuator_torques,
    home_configuration,
)

REPO = Path(__file__).resolve().parent.parent
HAND = HandParams()
HOME = home_configuration(HAND.finger)
ANGLES = ("theta1", "theta2", "theta6", "theta7")


def _compile(xml: str) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


def _equality_rows(data: mujoco.MjData) -> np.ndarray:
    return data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY


def _site_gaps(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """(neq,) m: the distance between the two sites of every connect, recomputed."""
    gaps = []
    for e in range(model.neq):
        assert model.eq_type[e] == mujoco.mjtEq.mjEQ_CONNECT
        assert model.eq_objtype[e] == mujoco.mjtObj.mjOBJ_SITE
        a, b = model.eq_obj1id[e], model.eq_obj2id[e]
        gaps.append(np.linalg.norm(data.site_xpos[a] - data.site_xpos[b]))
    return np.array(gaps)


def _angles(data: mujoco.MjData) -> np.ndarray:
    """(3, 4) rad: each finger's (theta1, theta2, theta6, theta7) as MuJoCo has them."""
    return np.array([[data.joint(f"finger{i}_{a}").qpos[0] for a in ANGLES] for i in (1, 2, 3)])


def _d0_mm(data: mujoco.MjData) -> np.ndarray:
    return np.array([data.joint(f"finger{i}_d0").qpos[0] for i in (1, 2, 3)]) / M_PER_MM


def _site_mm(data: mujoco.MjData, name: str) -> np.ndarray:
    return data.site(name).xpos / M_PER_MM


def _check_pose(model, data, q: np.ndarray) -> dict[str, float]:
    """Compare MuJoCo's state with hand_pose(q); return the largest deviations (m, rad)."""
    mujoco.mj_forward(model, data)
    pose = hand_pose(q, HAND)
    assert np.all(pose.ok)
    p9 = pose.points[:, POINT_NAMES.index("P9")]
    p11 = pose.points[:, POINT_NAMES.index("P11")]
    contacts = [("S1", 0), ("S2", 1), ("S3", 2), ("S4", 3)]
    return {
        "equality": float(np.abs(data.efc_pos[_equality_rows(data)]).max()),
        "sites": float(_site_gaps(model, data).max()),
        "tips": max(
            float(np.abs(_site_mm(data, f"finger{i + 1}_tip") - pose.fingertips[i]).max())
            for i in range(3)
        )
        * M_PER_MM,
        "contacts": max(
            float(np.abs(_site_mm(data, f"finger{i + 1}_{s}") - pose.contact_points[i, k]).max())
            for i in range(3)
            for s, k in contacts
        )
        * M_PER_MM,
        "angles": float(np.abs(_angles(data) - q).max()),
        "d0": float(np.abs(_d0_mm(data) - np.linalg.norm(p9 - p11, axis=-1)).max()) * M_PER_MM,
    }


# --------------------------------------------------------------------------------------------
# The coupled finger's MJCF
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("params", [CoupledFingerParams(), CoupledFingerParams.table_ii()])
def test_coupled_finger_mjcf_matches_forward_kinematics_and_couples_q3(params) -> None:
    model, data = _compile(coupled_finger_mjcf(params))
    assert [model.joint(j).name for j in range(model.njnt)] == ["q0", "q1", "q2", "q3"]
    # The coupling is a joint equality q3 = 0 + kq q2 (MuJoCo's polycoef).
    assert model.neq == 1 and model.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    assert model.joint(model.eq_obj1id[0]).name == "q3"
    assert model.joint(model.eq_obj2id[0]).name == "q2"
    np.testing.assert_allclose(model.eq_data[0, :5], [0.0, params.kq, 0.0, 0.0, 0.0], atol=0.0)
    rng = np.random.default_rng(11)
    for _ in range(50):
        q = rng.uniform(params.lower_limits, params.upper_limits)
        q[3] = params.kq * q[2]
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        tip_mm = data.site("fingertip").xpos / M_PER_MM
        np.testing.assert_allclose(tip_mm, forward_kinematics(q, params), atol=1e-9)
        # q3 = kq q2 satisfied: the equality's residual is zero at such a pose.
        assert np.abs(data.efc_pos[_equality_rows(data)]).max() < 1e-15
    limits = [params.q0_limits, params.q1_limits, params.q2_limits, params.q3_limits]
    np.testing.assert_allclose(model.jnt_range, limits, atol=0.0)
    torque = COUPLED_FINGER_SERVO.stall_torque
    np.testing.assert_allclose(model.actuator_ctrlrange, [[-torque, torque]] * 3)


def test_coupled_finger_mjcf_coupling_holds_while_it_moves() -> None:
    """Simulated under gravity from q2 = 0.6 rad, q3 follows kq q2 (the equality is active)."""
    params = CoupledFingerParams()
    model, data = _compile(coupled_finger_mjcf(params))
    data.qpos[:] = [0.3, 1.2, 0.6, params.kq * 0.6]
    for _ in range(500):
        mujoco.mj_step(model, data)
    q2, q3 = data.qpos[2], data.qpos[3]
    assert abs(data.qpos[2] - 0.6) > 1e-3  # it moved
    assert abs(q3 - params.kq * q2) < 1e-3, (q2, q3)


def test_coupled_finger_mjcf_masses_are_the_capsules_of_the_material() -> None:
    """MuJoCo's mass of the proximal phalanx = density x capsule volume (pi r^2 L + 4/3 pi r^3)."""
    params = CoupledFingerParams()
    model, _ = _compile(coupled_finger_mjcf(params))
    r, length = 6.0 * M_PER_MM, params.l2 * M_PER_MM
    volume = math.pi * r * r * length + 4.0 / 3.0 * math.pi * r**3
    assert model.body("proximal").mass[0] == pytest.approx(DENSITY_KG_PER_M3 * volume, rel=1e-9)


# --------------------------------------------------------------------------------------------
# The hand's MJCF: structure
# --------------------------------------------------------------------------------------------


def test_tree_and_cuts_are_the_mechanisms_joints() -> None:
    """The tree reaches every link once, parents first; tree + cuts = the 18 joints; every joint
    sits at a point both its links carry (LINK_POINTS), except the two the table does not list:
    C on the coupler (every axis of the spherical 4R passes through C) and P1 on the palm (the
    palm carries the O1 axis through P1)."""
    children = [j.child for j in TREE_JOINTS]
    assert sorted(children) == sorted(n for n in LINK_NAMES if n != "palm")
    seen = {"palm"}
    for joint in TREE_JOINTS:
        assert joint.parent in seen, joint
        seen.add(joint.child)
    assert len(TREE_JOINTS) + len(CUT_JOINTS) == 18
    assert len(LINK_NAMES) - 1 == len(TREE_JOINTS)  # a spanning tree: one joint per non-root
    unlisted = {("coupler", "C"), ("palm", "P1")}
    for joint in TREE_JOINTS:
        for link in (joint.child, joint.parent):
            assert joint.point in LINK_POINTS[link] or (link, joint.point) in unlisted, joint
    for cut in CUT_JOINTS:
        for point in cut.points:
            if point in POINT_NAMES:
                for link in (cut.link1, cut.link2):
                    assert point in LINK_POINTS[link] or (link, point) in unlisted, cut
    kinds = sorted(j.kind for j in TREE_JOINTS) + sorted(c.kind for c in CUT_JOINTS)
    assert kinds.count("hinge") + kinds.count("revolute") == 13  # O1..O7, P1..P6, P3, P4
    assert kinds.count("ball") == 4  # P7, P8, P9, P11
    assert kinds.count("slide") == 1  # P10


def test_hand_mjcf_compiles_with_the_mechanisms_mobility() -> None:
    model, data = _compile(hand_mjcf())
    model.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    mujoco.mj_forward(model, data)
    names = {model.body(b).name for b in range(model.nbody)}
    assert names == {"world", "palm"} | {f"finger{i}_{n}" for i in (1, 2, 3) for n in LINK_NAMES}
    joints = [model.joint(j).name for j in range(model.njnt)]
    assert len(joints) == len(set(joints)) == 3 * len(TREE_JOINTS)
    for i in (1, 2, 3):
        for site in ("tip", "S1", "S2", "S3", "S4"):
            assert model.site(f"finger{i}_{site}").id >= 0
    assert model.neq == 3 * 6 and model.nu == 3
    # Mobility = nv - rank of the equality Jacobian: per finger the four q plus the idle spins
    # of the RSSR rod and of the actuator about their own axes.
    jacobian = data.efc_J.reshape(data.nefc, model.nv)[_equality_rows(data)]
    rank = np.linalg.matrix_rank(jacobian, tol=1e-9)
    assert model.nv - rank == 3 * (4 + 2)
    # Every moving body has mass (from the material's density).
    for i in (1, 2, 3):
        for link in LINK_NAMES[1:]:
            assert model.body(f"finger{i}_{link}").mass[0] > 0.0, link


def test_hand_mjcf_names_joints_as_documented() -> None:
    model, _ = _compile(hand_mjcf(actuator="force"))
    for i in (1, 2, 3):
        for name in NAMED_JOINTS:
            assert model.joint(f"finger{i}_{name}").type == mujoco.mjtJoint.mjJNT_HINGE
        assert model.joint(f"finger{i}_d0").type == mujoco.mjtJoint.mjJNT_SLIDE
        for ball in ("P7", "P11"):
            assert model.joint(f"finger{i}_{ball}").type == mujoco.mjtJoint.mjJNT_BALL
        assert model.actuator(f"finger{i}_f10").gear[0] == -1.0
    limits = HAND.joint_limits
    for index, name in ((1, "theta2"), (2, "theta6"), (3, "theta7")):
        joint = model.joint(f"finger2_{name}")
        np.testing.assert_allclose(model.jnt_range[joint.id], limits[index], atol=0.0)
    theta1 = model.joint("finger2_theta1")
    np.testing.assert_allclose(model.jnt_range[theta1.id], HOME[0] + np.radians([-90, 90]))


# --------------------------------------------------------------------------------------------
# qpos0 and the keyframes equal the project's solved poses
# --------------------------------------------------------------------------------------------


def test_home_export_is_the_home_pose_to_rounding() -> None:
    model, data = _compile(hand_mjcf())
    deviations = _check_pose(model, data, np.tile(HOME, (3, 1)))
    assert deviations["equality"] < 1e-12 and deviations["sites"] < 1e-12, deviations
    assert deviations["tips"] < 1e-12 and deviations["contacts"] < 1e-12, deviations
    assert deviations["angles"] < 1e-12 and deviations["d0"] < 1e-12, deviations


def _random_q(rng: np.random.Generator) -> np.ndarray:
    """A hand pose with theta2, theta6, theta7 within HandParams.joint_limits and theta1 (which
    HandParams fixes at home for the IK only) within home +- 30 deg."""
    limits = HAND.joint_limits
    q = rng.uniform(limits[:, 0], limits[:, 1], size=(3, 4))
    q[:, 0] = HOME[0] + rng.uniform(-math.radians(30), math.radians(30), size=3)
    return q


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1))
def test_equalities_hold_at_qpos0_and_tips_match_for_random_poses(seed: int) -> None:
    q = _random_q(np.random.default_rng(seed))
    assert np.all(hand_pose(q, HAND).ok)
    model, data = _compile(hand_mjcf(HAND, q))
    deviations = _check_pose(model, data, q)
    assert deviations["equality"] < 1e-9 and deviations["sites"] < 1e-9, deviations
    assert deviations["tips"] < 1e-9 and deviations["contacts"] < 1e-9, deviations
    assert deviations["angles"] < 1e-12 and deviations["d0"] < 1e-12, deviations
    # The keyframes of a model exported elsewhere still hold the presets: the joint refs are
    # pose-independent (named joints read q, passive hinges their turn from home).
    for key in ("home", "cylindrical"):
        mujoco.mj_resetDataKeyframe(model, data, model.key(key).id)
        target = np.tile(HOME, (3, 1)) if key == "home" else grasp_configuration(key, HAND)
        deviations = _check_pose(model, data, target)
        assert deviations["sites"] < 1e-9 and deviations["tips"] < 1e-9, (key, deviations)


@pytest.mark.parametrize("key", ["home", *GRASP_NAMES])
def test_keyframes_are_the_grasp_presets(key: str) -> None:
    model, data = _compile(hand_mjcf())
    mujoco.mj_resetDataKeyframe(model, data, model.key(key).id)
    target = np.tile(HOME, (3, 1)) if key == "home" else grasp_configuration(key, HAND)
    deviations = _check_pose(model, data, target)
    assert deviations["equality"] < 1e-9 and deviations["sites"] < 1e-9, deviations
    assert deviations["tips"] < 1e-9 and deviations["contacts"] < 1e-9, deviations
    assert deviations["angles"] < 1e-12 and deviations["d0"] < 1e-12, deviations


def test_bad_requests_raise_with_the_rule() -> None:
    with pytest.raises(ValueError, match="shape"):
        hand_mjcf(q=np.zeros((2, 4)))
    q = np.tile(HOME, (3, 1))
    q[1, 2] = HOME[2] - 0.5
    with pytest.raises(ValueError, match=r"q\[1, 2\].*joint_limits"):
        hand_mjcf(q=q)
    q = np.tile(HOME, (3, 1))
    q[2, 0] = HOME[0] + 2.0
    with pytest.raises(ValueError, match=r"q\[2, 0\].*theta1_flexion"):
        hand_mjcf(q=q)
    q = np.tile(HOME, (3, 1))
    q[0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        hand_mjcf(q=q)
    with pytest.raises(ValueError, match="actuator"):
        hand_mjcf(actuator="tendon")
    with pytest.raises(TypeError, match="HandParams"):
        hand_mjcf(hand="default")
    with pytest.raises(ValueError, match="equality_timeconst"):
        HandModelSettings(equality_timeconst=1e-4)


# --------------------------------------------------------------------------------------------
# A short simulation: the actuator pulls, the loops stay closed, the finger closes as the
# quasi-static model says
# --------------------------------------------------------------------------------------------


def _newton(residual, x0: np.ndarray, steps: int = 30, h: float = 1e-6) -> np.ndarray:
    """Newton's method with a central-difference Jacobian (a second, independent solver)."""
    x = np.array(x0, dtype=float)
    for _ in range(steps):
        r = residual(x)
        jac = np.column_stack(
            [(residual(x + h * e) - residual(x - h * e)) / (2 * h) for e in np.eye(x.size)]
        )
        dx = np.linalg.solve(jac, -r)
        x = x + dx
        if np.abs(dx).max() < 1e-13:
            break
    return x


def _gradient_d0(q: np.ndarray) -> np.ndarray:
    """d(d0)/dq, mm/rad (tau = -f10 grad d0, so grad d0 = -tau at f10 = 1 N)."""
    return -actuator_torques(q, HAND.finger, f10=1.0)


def _quasi_static_at_d0(stiffness: np.ndarray, rest: np.ndarray, d0: float) -> np.ndarray:
    """The pose minimising the spring energy with d0(q) = d0: K (q - rest) = lambda grad d0."""

    def residual(x: np.ndarray) -> np.ndarray:
        q, lam = x[:4], x[4]
        return np.concatenate(
            [stiffness * (q - rest) - lam * _gradient_d0(q), [actuator_length(q, HAND.finger) - d0]]
        )

    return _newton(residual, np.concatenate([rest, [0.0]]))[:4]


def _simulate(model, data, control, ramp: float = 0.3, longest: float = 10.0) -> dict:
    """Run with ``control`` ramped in over ``ramp`` s until the hand is at rest (every joint
    speed below 1e-5 per s) or ``longest`` s; gravity off (the quasi-static model neglects it).
    Returns the largest loop residual met (m), the time taken and the final state."""
    model.opt.gravity[:] = 0.0
    worst = 0.0
    while data.time < longest:
        data.ctrl[:] = control * min(data.time / ramp, 1.0)
        mujoco.mj_step(model, data)
        worst = max(worst, float(np.abs(data.efc_pos[_equality_rows(data)]).max()))
        if data.time > ramp and np.abs(data.qvel).max() < 1e-5:
            break
    mujoco.mj_forward(model, data)
    return {
        "worst": worst,
        "final": float(np.abs(data.efc_pos[_equality_rows(data)]).max()),
        "speed": float(np.abs(data.qvel).max()),
        "time": float(data.time),
        "q": _angles(data),
        "d0": _d0_mm(data),
    }


def _stroke_mm() -> float:
    """A small pull for this design: the shortening of d0 that turns theta1 by 0.1 rad to first
    order at home (2.63 mm for Table 1, where d(d0)/dtheta1 = -26.28 mm/rad)."""
    return 0.1 * abs(_gradient_d0(HOME)[0])


def test_pulling_closes_every_joint_as_the_quasi_static_model_does() -> None:
    """Springs on all four joints (10 N mm/rad), the position servo shortens d0 by a small
    stroke. MuJoCo's rest pose must be the project's quasi-static equilibrium at the same d0,
    found by an independent Newton solve on ``actuator_length`` and ``actuator_torques``."""
    stiffness = np.array([10.0, 10.0, 10.0, 10.0])
    model, data = _compile(hand_mjcf(settings=HandModelSettings(spring_stiffness=tuple(stiffness))))
    stroke = _stroke_mm()
    run = _simulate(model, data, control=stroke * M_PER_MM)
    print(
        f"\nloop residuals while pulling: max {run['worst']:.3g} m, at rest {run['final']:.3g} m "
        f"(at rest after {run['time']:.2f} s)"
    )
    assert run["worst"] < 1e-5 and run["final"] < 1e-6, run
    assert run["speed"] < 1e-5, run  # at rest
    d0_home = actuator_length(HOME, HAND.finger)
    for i in range(3):
        q = run["q"][i]
        # The loops are closed: the actuator length of MuJoCo's pose is MuJoCo's slide.
        assert abs(actuator_length(q, HAND.finger) - run["d0"][i]) < 1e-3
        # d0 shortened by the stroke, less the servo's lag (its force / its gain).
        assert 0.9 * stroke < d0_home - actuator_length(q, HAND.finger) <= stroke
        expected = _quasi_static_at_d0(stiffness, HOME, actuator_length(q, HAND.finger))
        closing = expected - HOME
        # The quasi-static closing: theta1, theta6, theta7 flex (positive closes,
        # kinematics/README.md); theta2 does not move at home (tau2 = 0 by symmetry).
        assert np.all(closing[[0, 2, 3]] > 1e-3), closing
        assert abs(closing[1]) < 1e-9, closing
        # MuJoCo closes in the same sense, by the same amounts.
        moved = q - HOME
        assert np.all(np.sign(moved[[0, 2, 3]]) == 1.0), moved
        np.testing.assert_allclose(moved, closing, rtol=0.0, atol=2e-4 * np.abs(closing).max())
        print(
            f"finger {i + 1}: MuJoCo dq = {np.degrees(moved).round(4)} deg, quasi-static "
            f"{np.degrees(closing).round(4)} deg"
        )
        # KKT stationarity at MuJoCo's pose: K (q - rest) parallel to grad d0.
        force = stiffness * moved
        gradient = _gradient_d0(q)
        lam = force @ gradient / (gradient @ gradient)
        assert np.linalg.norm(force - lam * gradient) < 1e-4 * np.linalg.norm(force)
        assert lam < 0.0  # the actuator pulls (shortens d0): f10 = -lambda > 0
        # MuJoCo's fingertip is where the project puts it for MuJoCo's q (loops closed).
        pose = hand_pose(np.where(np.arange(3)[:, None] == i, q, HOME), HAND)
        tip = _site_mm(data, f"finger{i + 1}_tip")
        assert np.abs(tip - pose.fingertips[i]).max() < 1e-3


def _hessian_d0(q: np.ndarray, h: float = 1e-5) -> np.ndarray:
    """(4, 4) mm/rad^2, by central differences of the gradient."""
    return np.column_stack(
        [(_gradient_d0(q + h * e) - _gradient_d0(q - h * e)) / (2 * h) for e in np.eye(4)]
    )


def test_the_force_actuator_pulls_with_f10() -> None:
    """A pull f10 > 0 with springs on all four joints: MuJoCo rests where K (q - rest) = tau =
    -f10 grad d0 (the core's actuator torques). f10 is small enough that the pull's geometric
    stiffness f10 d2(d0)/dtheta1^2 is at most half the spring's (near a maximum of d0 over
    theta1 a stronger pull would snap the finger shut) and turns theta1 by at most 0.04 rad to
    first order: 0.0152 N for Table 1 with the default actuator placement."""
    stiffness = np.array([10.0, 10.0, 10.0, 10.0])
    gradient, hessian = _gradient_d0(HOME), _hessian_d0(HOME)
    f10 = min(0.04 * stiffness[0] / abs(gradient[0]), 0.5 * stiffness[0] / abs(hessian[0, 0]))
    model, data = _compile(
        hand_mjcf(actuator="force", settings=HandModelSettings(spring_stiffness=tuple(stiffness)))
    )
    run = _simulate(model, data, control=f10)
    print(
        f"\nloop residuals, force actuator (f10 = {f10:.3f} N): max {run['worst']:.3g} m, at rest "
        f"{run['final']:.3g} m"
    )
    assert run["worst"] < 1e-5 and run["final"] < 1e-6 and run["speed"] < 1e-5, run

    def residual(q: np.ndarray) -> np.ndarray:
        return stiffness * (q - HOME) - actuator_torques(q, HAND.finger, f10=f10)

    expected = _newton(residual, HOME)
    # a stable equilibrium (the potential's Hessian K + f10 H(d0) is positive definite) that
    # closes theta1, theta6 and theta7
    assert np.all(np.linalg.eigvalsh(np.diag(stiffness) + f10 * _hessian_d0(expected)) > 0.0)
    assert np.all(expected[[0, 2, 3]] - HOME[[0, 2, 3]] > 1e-3), expected - HOME
    for i in range(3):
        moved, closing = run["q"][i] - HOME, expected - HOME
        # MuJoCo's loop closures are soft (residual ~3e-7 m at rest): measured 5.6e-4 of the
        # motion with the default actuator placement (4.6e-5 with the straight lever).
        np.testing.assert_allclose(moved, closing, rtol=0.0, atol=1e-3 * np.abs(closing).max())


def test_the_free_finger_closes_about_theta1_only_with_the_default_springs() -> None:
    """Default springs: none on theta1 (the actuator drives it), 10 N mm/rad elsewhere. The
    quasi-static free closing then turns theta1 alone (K (q - rest) = lambda grad d0 with
    k1 = 0 forces lambda = 0); MuJoCo does the same."""
    model, data = _compile(hand_mjcf())
    run = _simulate(model, data, control=_stroke_mm() * M_PER_MM)
    assert run["worst"] < 1e-5, run
    moved = run["q"] - HOME
    assert np.all(moved[:, 0] > 0.05), moved
    assert np.abs(moved[:, 1:]).max() < 1e-4, moved


# --------------------------------------------------------------------------------------------
# The command line
# --------------------------------------------------------------------------------------------


def test_cli_writes_files_that_compile(tmp_path: Path) -> None:
    hand = tmp_path / "hand.xml"
    assert main(["mjcf", "--out", str(hand), "--preset", "spherical"]) == 0
    model = mujoco.MjModel.from_xml_path(str(hand))
    data = mujoco.MjData(model)
    deviations = _check_pose(model, data, grasp_configuration("spherical", HAND))
    assert deviations["sites"] < 1e-9 and deviations["tips"] < 1e-9
    coupled = tmp_path / "finger.xml"
    assert main(["coupled-mjcf", "--set", "table_ii", "--out", str(coupled)]) == 0
    assert mujoco.MjModel.from_xml_path(str(coupled)).nq == 4
    out = subprocess.run(
        [sys.executable, "-m", "kinematics.export", "--help"],
        capture_output=True, text=True, check=True, cwd=REPO,
    )  # fmt: skip
    for command in ("mjcf", "coupled-mjcf", "urdf"):
        assert command in out.stdout


def test_cli_copies_the_urdf_package_and_the_copy_loads(tmp_path: Path) -> None:
    assert main(["urdf", "--out", str(tmp_path), "--absolute-paths"]) == 0
    package = tmp_path / "coupled_finger"
    assert (package / "package.xml").is_file()
    for set_name, params in (
        ("table_i", CoupledFingerParams()),
        ("table_ii", CoupledFingerParams.table_ii()),
    ):
        urdf = package / set_name / "coupled_finger.urdf"
        text = urdf.read_text()
        assert "package://coupled_finger/" not in text
        assert text.count(package.resolve().as_uri()) == 6  # 5 visual meshes, 1 collision
        model = mujoco.MjModel.from_xml_path(str(urdf))
        assert model.nmesh == 5
        data = mujoco.MjData(model)
        q = (params.lower_limits + params.upper_limits) / 2.0
        q[3] = params.kq * q[2]
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        np.testing.assert_allclose(
            data.body("fingertip").xpos / M_PER_MM, forward_kinematics(q, params), atol=1e-9
        )
        # yourdfpy (the app's loader) and pybullet find the meshes of the copy too.
        assert len(yourdfpy.URDF.load(str(urdf)).scene.geometry) == 5
        client = pybullet.connect(pybullet.DIRECT)
        try:
            robot = pybullet.loadURDF(str(urdf), useFixedBase=True, physicsClientId=client)
            files = [
                Path(v[4].decode())
                for v in pybullet.getVisualShapeData(robot, physicsClientId=client)
            ]
            assert len(files) == 5 and all(f.is_file() and package in f.parents for f in files)
        finally:
            pybullet.disconnect(client)

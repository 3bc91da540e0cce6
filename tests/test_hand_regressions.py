"""Regressions of the hand's fingertip IK found by property tests."""

from __future__ import annotations

import math

import numpy as np

from kinematics.hand import HandParams
from kinematics.hand_ik import solve_fingertip_ik
from kinematics.spherical_finger import finger_geometry, home_configuration


def test_a_straight_joint_on_its_limit_is_reached() -> None:
    """theta6 at its lower limit (home) and theta7 straight: the 2R's acos near 1 comes back
    ~5e-8 rad outside the limit; it was rejected and the target called unreachable (0.04 mm).

    The pose's theta2 (-23.7 deg) lies beyond the theta2 stops of issue 10 (-160, -40 deg), where
    the straight finger's crank meets its intermediate phalanx: the regression keeps the earlier
    theta2 range and checks the kinematic solution (interference not checked)."""
    hand = HandParams(theta2_range=(math.radians(-170.0), math.radians(-10.0)))
    home = home_configuration(hand.finger)
    q = np.array([home[0], -0.4140625, home[2], home[3]])
    target = finger_geometry(q, hand.finger).fingertip
    result = solve_fingertip_ik(target, hand, finger=0, frame="finger", avoid_interference=False)
    assert result.ok, result.reason
    assert result.tip_error < 1e-9

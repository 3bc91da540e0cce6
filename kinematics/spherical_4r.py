"""The spherical four-bar (4R) at the base of the Hamon finger, in closed form.

Geometry (Hamon et al. 2021, section 2.1): four revolute axes through the sphere centre C, joint
points O2, O3, O4, O5 on a sphere, arcs O2O3 = O4O5 = alpha (the two *cranks*, or alpha-links) and
O3O4 = O5O2 = eta (the *coupler* and the *ground* link). Opposite sides are equal, so the linkage is
a spherical isogram with two assembly modes:

* the **parallelogram** (working) mode: the quadrilateral is symmetric under the half-turn about
  the axis through the midpoint of its diagonal O3O5, so ``u4 = 2 (u2 . m) m - u2`` with
  ``m = (u3 + u5) / |u3 + u5|``. This closed form is smooth for every theta2 (no branch switch);
* the **anti-parallelogram** mode: the other intersection of the two circles that carry O4,
  i.e. the mirror image of ``u4`` in the plane (C, O3, O5).

The two modes meet at the change points theta2 = 0 and theta2 = +-pi, where all four joints lie on
one great circle; there the result's status is :data:`Status.SINGULAR`.

Frame (the paper's R2, origin C, written once here and used by :mod:`kinematics.spherical_finger`):
``z`` points from O2 towards C, the ground link O2O5 lies in the (y, z) plane with O5 on the +y
side, ``x = y x z``. Unit vectors from C to the joints, with ``c = cos``, ``s = sin``::

    u2 = (0, 0, -1)
    u5 = (0, s eta, -c eta)                        = -Rx(eta) z
    u3 = (-s th2 s alpha, c th2 s alpha, -c alpha)  = -Rz(th2) Rx(alpha) z
    u4 = -Rz(th2) Rx(alpha) Rz(th3) Rx(eta) z      (defines theta3, as in Eq 11)

so theta2 is the right-handed rotation of crank 1 about R2's z (= O2 -> C) from the ground plane,
as in the paper's chain (Eq 11), and theta3 the rotation of the coupler about O3 relative to
crank 1. theta5 is defined as the mirror image of theta2 in the finger's symmetry plane: the
right-handed rotation of crank 2 about C -> O5, measured from the ground plane (C, O5, O2) to the
plane (C, O5, O4), so that theta5 = theta2 at the symmetric (home) pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics._validation import as_float_array, require_in_range
from kinematics.status import Status

#: |z| below this (z = sine of the angle between O4 and the great circle through O3 and O5) counts
#: as a mode-change point: the two assembly modes are closer than about 1e-6 rad. Near theta2 = 0
#: z ~ 0.9 |theta2| for Table 1, so the band is |theta2| < ~1.1e-6 rad (and likewise near +-pi).
MODE_CHANGE_TOLERANCE: float = 1.0e-6


def _validate_angles(alpha: float, eta: float) -> tuple[float, float]:
    require_in_range(
        "alpha", alpha, 0.0, np.pi, low_inclusive=False, high_inclusive=False, unit="rad"
    )
    require_in_range("eta", eta, 0.0, np.pi, low_inclusive=False, high_inclusive=False, unit="rad")
    if not float(alpha) + float(eta) < np.pi:
        raise ValueError(
            f"alpha + eta must be < pi rad (180 deg) for the spherical rectangle of the home pose "
            f"to exist; got alpha + eta = {float(alpha) + float(eta)!r} rad"
        )
    return float(alpha), float(eta)


def ground_directions(eta: float) -> tuple[np.ndarray, np.ndarray]:
    """u2 and u5 (unit vectors C -> O2, C -> O5) in frame R2; shapes (3,), (3,)."""
    return np.array([0.0, 0.0, -1.0]), np.array([0.0, np.sin(eta), -np.cos(eta)])


def crank1_direction(theta2: np.ndarray, alpha: float) -> np.ndarray:
    """u3 = C -> O3 (unit) in frame R2, (..., 3), for theta2 (...,) rad (Eq 11's first turns)."""
    s2, c2 = np.sin(theta2), np.cos(theta2)
    sa, ca = np.sin(alpha), np.cos(alpha)
    return np.stack([-s2 * sa, c2 * sa, np.full_like(s2, -ca)], axis=-1)


def parallelogram_u4(u2: np.ndarray, u3: np.ndarray, u5: np.ndarray) -> np.ndarray:
    """O4's unit direction on the parallelogram mode: the half-turn of u2 about m ∝ u3 + u5.

    Works for any frame and broadcasts over (..., 3); purely algebraic (no sqrt, no branch), so it
    is exact under complex-step differentiation. Degenerate only if u3 = -u5.
    """
    s = u3 + u5
    g = np.sum(u3 * u5, axis=-1)
    return (np.sum(u2 * s, axis=-1) / (1.0 + g))[..., None] * s - u2


@dataclass(frozen=True)
class Spherical4RResult:
    """Closed-form solution of the spherical 4R for a batch of input angles theta2.

    Attributes (``...`` is the batch shape of ``theta2``; angles in rad):
        theta2: (...,) the input, wrapped to (-pi, pi].
        theta3, theta5: (...,) coupler angle at O3 (chain of Eq 11) and crank-2 angle at O5 on the
            parallelogram (working) mode.
        theta3_other, theta5_other: (...,) the same on the anti-parallelogram mode.
        dtheta3_dtheta2, dtheta5_dtheta2: (...,) velocity ratios on the working mode (Eqs 10, 9).
        directions: (..., 4, 3) unit vectors C -> O2, O3, O4, O5 in frame R2 (working mode).
        mode_margin: (...,) |z|, the sine of the angle between O4 and the great circle (O3, O5);
            0 at a change point.
        status: (...,) str, ``Status.OK`` or ``Status.SINGULAR`` (change point).
        reason: (...,) str, empty when ok.
    """

    theta2: np.ndarray
    theta3: np.ndarray
    theta5: np.ndarray
    theta3_other: np.ndarray
    theta5_other: np.ndarray
    dtheta3_dtheta2: np.ndarray
    dtheta5_dtheta2: np.ndarray
    directions: np.ndarray
    mode_margin: np.ndarray
    status: np.ndarray
    reason: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """(...,) bool: True where the status is ok."""
        return self.status == Status.OK.value


def _theta3_from_u4(theta2: np.ndarray, alpha: float, u4: np.ndarray) -> np.ndarray:
    """theta3 such that u4 = -Rz(theta2) Rx(alpha) Rz(theta3) Rx(eta) z (frame R2)."""
    s2, c2 = np.sin(theta2), np.cos(theta2)
    sa, ca = np.sin(alpha), np.cos(alpha)
    # g = (Rz(theta2) Rx(alpha))^T u4 = (-s3 s_eta, c3 s_eta, -c_eta)
    gx = c2 * u4[..., 0] + s2 * u4[..., 1]
    gy = ca * (-s2 * u4[..., 0] + c2 * u4[..., 1]) + sa * u4[..., 2]
    return np.arctan2(-gx, gy)


def _theta5_from_u4(eta: float, u4: np.ndarray) -> np.ndarray:
    """theta5: right-handed angle about C -> O5 from the plane (C, O5, O2) to (C, O5, O4)."""
    u2, u5 = ground_directions(eta)
    w2 = u2 - np.dot(u2, u5) * u5  # towards O2, perpendicular to the axis
    w2 = w2 / np.linalg.norm(w2)
    w4 = u4 - np.sum(u4 * u5, axis=-1)[..., None] * u5
    sin_part = np.sum(np.cross(w2, w4) * u5, axis=-1)
    cos_part = np.sum(w4 * w2, axis=-1)
    return np.arctan2(sin_part, cos_part)


def spherical_4r(theta2: object, alpha: float, eta: float) -> Spherical4RResult:
    """Solve the spherical isogram for theta3 and theta5 on both assembly modes.

    Implements the input-output relation behind Eqs (9), (10), (13) and (19) in closed form, by
    the half-turn symmetry of the parallelogram mode (see the module docstring) rather than by
    Eq (13) as printed: Eq (13) is McCarthy and Soh's equation with alpha and eta exchanged
    relative to the chain of Eq (11); its selected root happens to equal theta3 on the working
    mode, but its other root is not the anti-parallelogram solution (tests show both facts).

    The velocity ratios agree in magnitude with Eqs (9)-(10) (``Theta2/Theta5`` and
    ``Theta2/Theta3`` of the paper are torque ratios equal to these angular-velocity ratios); they
    are obtained here by differentiating the closure u4 . u5 = cos(alpha), u4 . u3 = cos(eta)
    implicitly. Their signs differ: dtheta3/dtheta2 = dtheta5/dtheta2 = -1 at home, where the
    printed Eqs 9-10 give +1 (theta5 is measured the other way round here, and Eq 10's printed
    sign is wrong: route (a)'s errata in ``kinematics/README.md``).

    Args:
        theta2: (...,) float, rad. Any real value; wrapped to (-pi, pi].
        alpha: crank arc, rad, in (0, pi). eta: coupler/ground arc, rad, in (0, pi);
            alpha + eta < pi.

    Returns:
        :class:`Spherical4RResult`. Never raises for a theta2 value: change points give
        ``Status.SINGULAR`` with finite numbers.

    Raises:
        ValueError: non-finite theta2, or alpha/eta outside their ranges.
    """
    alpha, eta = _validate_angles(alpha, eta)
    th2 = as_float_array("theta2", theta2, ())
    th2 = np.angle(np.exp(1j * th2))  # wrap to (-pi, pi]
    u2, u5 = ground_directions(eta)
    u3 = crank1_direction(th2, alpha)
    u4 = parallelogram_u4(u2, u3, u5)
    n35 = np.cross(u3, u5)
    n35 = n35 / np.linalg.norm(n35, axis=-1, keepdims=True)
    z = np.sum(u4 * n35, axis=-1)
    u4_other = u4 - 2.0 * z[..., None] * n35

    theta3 = _theta3_from_u4(th2, alpha, u4)
    theta5 = _theta5_from_u4(eta, u4)
    theta3_other = _theta3_from_u4(th2, alpha, u4_other)
    theta5_other = _theta5_from_u4(eta, u4_other)

    # Velocity of u4 for unit theta2-rate: u3' = e_z x u3 (rotation about R2's z).
    ez = np.array([0.0, 0.0, 1.0])
    du3 = np.cross(ez, u3)
    # u4 moves on the circle about u5: u4' = w5 * (u5 x u4); keep u4 . u3 = cos eta:
    # (u5 x u4) . u3 * w5 + u4 . du3 = 0.
    t5 = np.cross(u5, u4)
    denominator = np.sum(t5 * u3, axis=-1)
    safe = np.where(np.abs(denominator) > 1e-300, denominator, 1.0)
    w5 = -np.sum(u4 * du3, axis=-1) / safe
    # theta3 rate: coupler angular velocity relative to crank 1 about C -> O3 direction...
    # theta3 is measured about the axis O3 -> C of the crank-1 frame, i.e. about -u3.
    # Absolute coupler angular velocity: w_c = e_z * 1 + (-u3) * dtheta3; it must move u4 as
    # w5 * u5 x u4 does: (w_c x u4) = w5 (u5 x u4). Project on (u3 x u4), which is orthogonal to u3:
    du4 = w5[..., None] * t5
    c34 = np.cross(u3, u4)
    # (e_z x u4 - dth3 u3 x u4) . c34 = du4 . c34
    c34_sq = np.sum(c34 * c34, axis=-1)
    dtheta3 = (np.sum(np.cross(ez, u4) * c34, axis=-1) - np.sum(du4 * c34, axis=-1)) / c34_sq
    # theta5 is right-handed about +u5 (C -> O5): dtheta5/dtheta2 = w5.
    dtheta5 = w5

    margin = np.abs(z)
    singular = margin < MODE_CHANGE_TOLERANCE
    status = np.where(singular, Status.SINGULAR.value, Status.OK.value).astype("<U16")
    reason = np.where(
        singular,
        "spherical 4R at a mode-change point (theta2 = 0 or +-pi): the parallelogram and "
        "anti-parallelogram modes meet",
        "",
    )
    directions = np.stack(np.broadcast_arrays(u2, u3, u4, u5), axis=-2)
    return Spherical4RResult(
        theta2=th2,
        theta3=theta3,
        theta5=theta5,
        theta3_other=theta3_other,
        theta5_other=theta5_other,
        dtheta3_dtheta2=dtheta3,
        dtheta5_dtheta2=dtheta5,
        directions=directions,
        mode_margin=margin,
        status=status,
        reason=reason,
    )


def eq13_theta3_as_printed(theta2: object, alpha: float, eta: float) -> tuple[np.ndarray, ...]:
    """Eq (13) exactly as printed: ``(selected, other)`` roots for theta3, rad, shapes (...,).

    Kept for comparison only (it is *not* used by the model): the selected root is
    ``-atan2(B, A) + acos(C / sqrt(A^2 + B^2))`` for 0 < theta2 < pi and the ``- acos`` root
    otherwise, with the printed A, B, C. The acos argument is clipped to [-1, 1].
    """
    alpha, eta = _validate_angles(alpha, eta)
    th2 = as_float_array("theta2", theta2, ())
    sa, ca, se, ce = np.sin(alpha), np.cos(alpha), np.sin(eta), np.cos(eta)
    a = sa**2 * ce * np.cos(th2) - sa * se * ca
    b = sa**2 * np.sin(th2)
    c = (sa * ce - se * ca * np.cos(th2)) * sa
    base = -np.arctan2(b, a)
    spread = np.arccos(np.clip(c / np.hypot(a, b), -1.0, 1.0))
    positive = (th2 > 0) & (th2 < np.pi)
    selected = np.where(positive, base + spread, base - spread)
    other = np.where(positive, base - spread, base + spread)
    return selected, other

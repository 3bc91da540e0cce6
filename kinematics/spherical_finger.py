"""The Hamon spatial finger: 3D geometry and the stability core (J, T, f) — the app's route (b).

Hamon, Chablat and Plestan (2021), "A new robotic hand based on the design of fingers with spatial
motions". Units: mm, rad, N. Joint vector ``q = (theta1, theta2, theta6, theta7)``, as in the
paper. Batch dimensions come first: ``q`` is ``(..., 4)`` everywhere.

Frame convention (stated once; ``kinematics/README.md`` draws it)::

    base frame B, fixed to the palm; origin at the sphere centre C *at home*.
    y  along the O1 axis (the chord O2 -> O5 of the ground eta-link); the finger plane at home
       is y = 0.
    z  from P1 (the O1 joint) towards P6 along the straight finger at home: the finger points
       along +z at home.
    x  = y cross z: the side the finger closes towards. The contact forces n_i (finger on the
       object) all point along +x at home.
    C = (0, 0, 0), P1 = O1 = (z1 cos theta1h, 0, -z1 sin theta1h),
    P6 = O6 = (z1 cos theta1h, 0, +z1 sin theta1h) at home (theta1h = 45.968 deg).

Joint angles (positive = the finger closes, as the paper says below Eq 4):

* ``theta1``: the proximal link (carrying C, the spherical 4R's ground and P1) turns about the O1
  axis (+y through P1) by ``theta1 - theta1_home``, right-handed; theta1 is the angle between
  P2->C and P2->P11 (P11 on the palm), as in the text.
* ``theta2``: crank 1 (O2O3) turns right-handed about R2's z axis (= O2->C), measured from the
  ground plane (C, O2, O5): the paper's chain of Eq (11). Home is -109.482 deg (Eq 2, printed
  sign). The working (parallelogram) mode spans the open interval (-pi, 0); 0 and -pi are the
  4R's mode-change points.
* ``theta6``: the intermediate phalanx turns about the coupler's O3->O4 axis, Rot_y(theta6) of
  Eq (11); home +135.968 deg (Eq 3's sign corrected, see :func:`home_configuration`).
* ``theta7``: the distal phalanx about the parallel O7 axis; home pi - delta7 = 90 deg (Eq 4).
  theta7 is the angle between O7->O6 and O7->P8, so the distal phalanx turns by
  theta7 + delta7 - pi relative to the intermediate one (Eqs 12 and 15 print Rot_y(theta7):
  corrected, or the finger would be bent 90 deg at home and Eq 8 would fail).

The model (route (b) of issue 3, :mod:`kinematics.spatial_point_model`) builds every named point
by vector geometry and solves every loop closure in closed form on the assembly mode fixed at home
(no printed ratio of the paper enters it). J and the actuator torques are the exact derivatives
of the solved closures, obtained by complex-step differentiation (error ~1e-16 relative), and the
contact forces follow from virtual work::

    J[i, j] = n_i . dS_i/dq_j,   tau_j = -f10 d(d0)/dq_j,   J^T f = tau   (Eqs 5, 7, 52 corrected)

A positive ``f10`` **pulls**: it shortens the actuator P9P11 (length d0), which closes the finger
at home (d(d0)/dtheta1 = -1.163 mm/rad there, so tau1 > 0).

Error channels (``kinematics/README.md``): a caller's mistake (wrong shape, NaN, a bad design)
raises ``ValueError`` naming the value; a pose that cannot be assembled, is singular or lies
beyond a mode-change point returns a ``status`` and ``reason`` with finite numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kinematics import spatial_point_model as _model
from kinematics._validation import as_finite_scalar, as_float_array
from kinematics.spatial_point_model import (
    DEAD_POINT_TOLERANCE,
    LINK_NAMES,
    LINK_POINTS,
    PLANE_TOLERANCE,
    POINT_NAMES,
)
from kinematics.spherical_4r import (
    MODE_CHANGE_TOLERANCE,
    Spherical4RResult,
    eq13_theta3_as_printed,
    spherical_4r,
)
from kinematics.spherical_finger_params import (
    SphericalFingerParams,
    derive_constants,
    home_angles,
    home_configuration,
)
from kinematics.status import Status

__all__ = [
    "ACTUATOR_TOLERANCE",
    "CONDITION_LIMIT",
    "DEAD_POINT_TOLERANCE",
    "LINK_NAMES",
    "LINK_POINTS",
    "MODE_CHANGE_TOLERANCE",
    "PLANE_TOLERANCE",
    "POINT_NAMES",
    "TRANSMISSION_TOLERANCE",
    "AssemblyRange",
    "ContactForces",
    "FingerGeometry",
    "Spherical4RResult",
    "SphericalFingerParams",
    "StabilityMap",
    "actuator_length",
    "actuator_torques",
    "assembly_range",
    "contact_forces",
    "contact_jacobian",
    "eq13_theta3_as_printed",
    "finger_geometry",
    "home_angles",
    "home_configuration",
    "spherical_4r",
    "stability_map",
    "transmission_matrix",
]

#: cond(J) (2-norm; J is in mm throughout, so the number is unit-free) above which a pose counts
#: as singular: the contact forces then carry a relative error above ~1e-8 and grow without bound.
CONDITION_LIMIT: float = 1.0e8
#: |d(d0)/dtheta1| (mm/rad) below which the paper's T (Eq 52, corrected) cannot be inverted.
TRANSMISSION_TOLERANCE: float = 1.0e-9
#: d0 (mm) below which the actuator's direction P11 -> P9 is undefined (pose singular).
ACTUATOR_TOLERANCE: float = 1.0e-9
#: complex-step size (rad): the derivative error is O(h^2) ~ 1e-60, i.e. exact in float64.
_COMPLEX_STEP: float = 1.0e-30
_DEFAULT = SphericalFingerParams()

_REASONS = {
    "mode": "spherical 4R at a mode-change point (theta2 = 0 or -pi): the parallelogram and "
    "anti-parallelogram modes meet, the 4R gains an instantaneous degree of freedom",
    "beyond": "theta2 lies beyond a 4R mode-change point (0 or -pi) as seen from home; the "
    "working (parallelogram) mode spans theta2 in (-pi, 0)",
    "rssr": "the RSSR loop (P5, P7, P8, O7) cannot close: |P5 P8| is outside [|a2 - b2|, a2 + b2]",
    "five_bar": "the five-bar loop (P2, P3, P4, P5) cannot close: |P2 P4| is outside "
    "[|a1 - b1|, a1 + b1]",
    "rssr_dead": "the RSSR loop (P5, P7, P8, O7) is at a dead point (its two assembly modes meet)",
    "five_bar_dead": "the five-bar loop (P2, P3, P4, P5) is at a dead point (its two assembly "
    "modes meet)",
    "plane": "P1, C and P6 are aligned: the five-bar plane (C, P1, P6) is undefined",
    "J": "the contact Jacobian J is singular (cond(J) > CONDITION_LIMIT = 1e8)",
    "T": "the transmission matrix T is singular: d(d0)/dtheta1 = 0 (|.| < 1e-9 mm/rad)",
    "finite": "J or the actuator torques are not finite at this pose",
    "actuator": "the actuator has (nearly) zero length, P9 on P11: its line of action is "
    "undefined (d0 < 1e-9 mm)",
}


def _check_params(params: object) -> SphericalFingerParams:
    if not isinstance(params, SphericalFingerParams):
        raise TypeError(f"params must be a SphericalFingerParams; got {type(params).__name__}")
    return params


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.setflags(write=False)
    return array


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angle wrapped to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _geometry_status(
    theta2: np.ndarray, margins: dict[str, np.ndarray], discriminants: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """(status, reason) string arrays from the loop margins; first failing rule wins."""
    shape = np.broadcast_shapes(
        np.shape(theta2), *(np.shape(v) for v in margins.values()),
        *(np.shape(v) for v in discriminants.values()),
    )  # fmt: skip
    wrapped = np.broadcast_to(_wrap(np.asarray(theta2, dtype=float)), shape)
    rules = [
        (margins["mode"] < MODE_CHANGE_TOLERANCE, Status.SINGULAR, "mode"),
        (wrapped > 0.0, Status.OUTSIDE_JOINT_LIMITS, "beyond"),
        (discriminants["rssr"] < 0.0, Status.CANNOT_ASSEMBLE, "rssr"),
        (discriminants["five_bar"] < 0.0, Status.CANNOT_ASSEMBLE, "five_bar"),
        (margins["rssr"] < DEAD_POINT_TOLERANCE, Status.SINGULAR, "rssr_dead"),
        (margins["five_bar"] < DEAD_POINT_TOLERANCE, Status.SINGULAR, "five_bar_dead"),
        (margins["plane"] < PLANE_TOLERANCE, Status.SINGULAR, "plane"),
    ]
    return _apply_rules(shape, rules)


def _apply_rules(shape, rules, status=None, reason=None):
    if status is None:
        status = np.full(shape, Status.OK.value, dtype="<U20")
        reason = np.full(shape, "", dtype=object)
    if not any(np.any(mask) for mask, _, _ in rules):
        return status, np.asarray(reason).astype(str)
    decided = status != Status.OK.value
    for mask, code, key in rules:
        if not np.any(mask):
            continue
        hit = np.broadcast_to(mask, shape) & ~decided
        if np.any(hit):
            status = np.where(hit, code.value, status)
            reason = np.where(hit, _REASONS[key], reason)
            decided = decided | hit
    return status, reason.astype(str)


def _split_q(q: object) -> tuple[np.ndarray, np.ndarray]:
    q = as_float_array("q", q, (4,))
    return q, np.moveaxis(q, -1, 0)


# --------------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FingerGeometry:
    """Every named point, contact and link frame of the finger at a batch of poses.

    Attributes (batch shape ``(...)`` is that of ``q[..., 0]``; mm and rad; frame B, see the
    module docstring):
        q: ``(..., 4)`` the poses (theta1, theta2, theta6, theta7).
        points: ``(..., N, 3)`` the named points in the order of :data:`POINT_NAMES`
            (N = 25: C, O1..O7, P1..P11, S1..S4, V1, tip; O1 = P1 = P2, O6 = P5 = P6, V1 = C).
        contact_points: ``(..., 4, 3)`` S1..S4.
        contact_directions: ``(..., 4, 3)`` unit n1..n4, the direction of the force the finger
            applies on the object at S_i (+x at home).
        link_frames: ``(..., L, 4, 4)`` one homogeneous frame per rigid link, in the order of
            :data:`LINK_NAMES` (the points each link carries: :data:`LINK_POINTS`).
        fingertip: ``(..., 3)`` the distal phalanx's end (l3 from O7).
        d0: ``(...)`` actuator length |P9 P11|, mm (loop 4).
        passive_angles: dict of ``(...)`` arrays, rad: theta3, theta5 (4R), psi1, psi6 (the
            crosses at P1 and P6 about C->P1, C->P6), v1 (angle P1 C P6, Eq 20), psi2 (lever
            P2->P3 from P2->C, five-bar), psi5 (rocker P5->P7 from P5->C, RSSR).
        loop_residuals: dict of ``(...)`` arrays, mm: the largest violation of each closure
            recomputed from the points (keys: sphere, spherical_4r, five_bar, rssr, phalanges,
            actuator, joints); ~1e-13 where the pose assembles.
        max_residual: ``(...)`` the largest of them.
        margins: dict of ``(...)`` distances to a branch event (unit-free): mode (4R), plane,
            rssr, five_bar (relative separation of the two roots of the closure).
        status: ``(...)`` str (``Status`` values): ok, singular, outside_joint_limits,
            cannot_assemble.
        reason: ``(...)`` str, empty when ok.

    Where a loop cannot close, the points are still finite (the closure's discriminant is
    clamped to zero) but meaningless: check ``ok``.
    """

    q: np.ndarray
    points: np.ndarray
    contact_points: np.ndarray
    contact_directions: np.ndarray
    link_frames: np.ndarray
    fingertip: np.ndarray
    d0: np.ndarray
    passive_angles: dict[str, np.ndarray]
    loop_residuals: dict[str, np.ndarray]
    max_residual: np.ndarray
    margins: dict[str, np.ndarray]
    status: np.ndarray
    reason: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """``(...)`` bool: the pose assembles and is regular."""
        return self.status == Status.OK.value

    def point(self, name: str) -> np.ndarray:
        """``(..., 3)`` the named point (one of :data:`POINT_NAMES`)."""
        if name not in POINT_NAMES:
            raise ValueError(f"name must be one of {POINT_NAMES}; got {name!r}")
        return self.points[..., POINT_NAMES.index(name), :]

    def frame(self, link: str) -> np.ndarray:
        """``(..., 4, 4)`` the frame of ``link`` (one of :data:`LINK_NAMES`)."""
        if link not in LINK_NAMES:
            raise ValueError(f"link must be one of {LINK_NAMES}; got {link!r}")
        return self.link_frames[..., LINK_NAMES.index(link), :, :]


def _residuals(pts: np.ndarray, frames: np.ndarray, d0: np.ndarray, params, k) -> dict:
    """Largest closure violation per loop, mm, recomputed from the named points."""
    p = {name: pts[..., i, :] for i, name in enumerate(POINT_NAMES)}
    proximal = frames[..., LINK_NAMES.index("proximal"), :3, :]
    y_c = frames[..., LINK_NAMES.index("coupler"), :3, 1]
    v = frames[..., LINK_NAMES.index("lever"), :3, 1]  # five-bar plane normal

    def dist(a: str, b: str) -> np.ndarray:
        return np.linalg.norm(p[a] - p[b], axis=-1)

    def worst(*values: np.ndarray) -> np.ndarray:
        return np.max(np.abs(np.stack(np.broadcast_arrays(*values), axis=-1)), axis=-1)

    def plane_offset(name: str, origin: str, normal: np.ndarray) -> np.ndarray:
        return np.sum((p[name] - p[origin]) * normal, axis=-1)

    radius, rho = k.radius, k.half_eta_chord
    sphere = worst(*(dist(n, "C") - radius for n in ("O2", "O3", "O4", "O5")))
    spherical = worst(
        dist("O2", "O3") - params.l1, dist("O4", "O5") - params.l1,
        dist("O3", "O4") - 2.0 * rho, dist("O2", "O5") - 2.0 * rho,
        dist("P6", "O3") - dist("P6", "O4"),
    )  # fmt: skip
    five_bar = worst(
        dist("P2", "P3") - params.a1, dist("P3", "P4") - params.b1,
        dist("P5", "P4") - params.c1, dist("P1", "P2"),
        plane_offset("P3", "C", v), plane_offset("P4", "C", v),
        plane_offset("P1", "C", v), plane_offset("P6", "C", v),
    )  # fmt: skip
    rssr = worst(
        dist("P5", "P7") - params.a2, dist("P7", "P8") - params.b2,
        dist("O7", "P8") - params.c2, plane_offset("P7", "C", v),
        plane_offset("P8", "O6", y_c),
    )  # fmt: skip
    phalanges = worst(
        dist("O6", "O7") - params.l2, dist("O7", "tip") - params.l3,
        plane_offset("O7", "O6", y_c), plane_offset("tip", "O6", y_c),
        dist("O6", "P5"), dist("O6", "P6"),
    )  # fmt: skip
    # O1 axis: +y of the proximal frame through P1; P11 and P9 distances from O1.
    o1_axis = proximal[..., :, 1]
    actuator = worst(
        dist("O1", "P9") - params.a0, dist("O1", "P11") - params.c0, dist("P9", "P11") - d0,
        plane_offset("P11", "O1", o1_axis), plane_offset("C", "O1", o1_axis),
    )  # fmt: skip
    joints = worst(
        np.sum((p["O5"] - p["O2"]) * o1_axis, axis=-1) - 2.0 * rho,  # O1 axis along O2O5
        dist("P1", "O1"), np.linalg.norm(0.5 * (p["O2"] + p["O5"]) - p["P1"], axis=-1),
        np.linalg.norm(0.5 * (p["O3"] + p["O4"]) - p["P6"], axis=-1),
    )  # fmt: skip
    return {
        "sphere": sphere, "spherical_4r": spherical, "five_bar": five_bar, "rssr": rssr,
        "phalanges": phalanges, "actuator": actuator, "joints": joints,
    }  # fmt: skip


def finger_geometry(q: object, params: SphericalFingerParams = _DEFAULT) -> FingerGeometry:
    """Solve every loop of the finger at ``q`` and return all points, contacts and frames.

    The spherical 4R is solved on its parallelogram mode by the half-turn construction (the
    corrected form of Eqs 13 and 19, see :func:`spherical_4r`), P6 and the five-bar plane by
    vector geometry (replacing Eqs 20-21: Eq 20's P6y has cos^2(eta) where cos(eta) is right, and
    Eq 21's sign test mirrors psi1 near home), the RSSR (loop 2) and the five-bar (loop 3) as
    circle-sphere intersections on the root chosen at home, and d0 = |P9 P11| (loop 4). Every
    closure is re-checked from the points (``loop_residuals``).

    Args:
        q: ``(..., 4)`` float, rad: (theta1, theta2, theta6, theta7).
        params: the design.

    Returns:
        :class:`FingerGeometry`; never raises for a finite pose.

    Raises:
        ValueError: ``q`` has the wrong shape or a NaN/inf entry.
    """
    params = _check_params(params)
    q, (th1, th2, th6, th7) = _split_q(q)
    k = derive_constants(params)
    chain = _model._evaluate(th1, th2, th6, th7, params, k, full=True)
    shape = q.shape[:-1]
    points = np.broadcast_to(chain.points, (*shape, len(POINT_NAMES), 3))
    frames = np.broadcast_to(chain.frames, (*shape, len(LINK_NAMES), 4, 4))
    d0 = np.broadcast_to(chain.d0, shape)
    residuals = _residuals(points, frames, d0, params, k)
    max_residual = np.max(np.stack(list(residuals.values()), axis=-1), axis=-1)
    margins = {name: np.broadcast_to(v, shape) for name, v in chain.margins.items()}
    status, reason = _geometry_status(th2, margins, chain.discriminants)
    angles = {name: _read_only(np.broadcast_to(v, shape)) for name, v in chain.angles.items()}
    return FingerGeometry(
        q=_read_only(q),
        points=_read_only(points),
        contact_points=_read_only(chain.s_points),
        contact_directions=_read_only(chain.normals),
        link_frames=_read_only(frames),
        fingertip=_read_only(points[..., POINT_NAMES.index("tip"), :]),
        d0=_read_only(d0),
        passive_angles=angles,
        loop_residuals={n: _read_only(v) for n, v in residuals.items()},
        max_residual=_read_only(max_residual),
        margins={n: _read_only(v) for n, v in margins.items()},
        status=_read_only(np.broadcast_to(status, shape)),
        reason=_read_only(np.broadcast_to(reason, shape)),
    )


# --------------------------------------------------------------------------------------------
# Kinetostatics (virtual work on the point model)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Derivatives:
    """Real values and exact first derivatives at a batch of poses (internal)."""

    jacobian: np.ndarray  # (..., 4, 4)
    d0: np.ndarray  # (...)
    d0_gradient: np.ndarray  # (..., 4) mm/rad
    status: np.ndarray  # (...)
    reason: np.ndarray  # (...)


def _derivatives(th1, th2, th6, th7, params: SphericalFingerParams) -> _Derivatives:
    """J and grad d0 at broadcastable real joint angles (rad), with the geometry status.

    Complex-step differentiation of the solved point model
    (:func:`kinematics.spatial_point_model.kinetostatics`): exact to rounding.
    """
    k = derive_constants(params)
    kin = _model.kinetostatics(th1, th2, th6, th7, params, k, step=_COMPLEX_STEP)
    status, reason = _geometry_status(th2, kin.margins, kin.discriminants)
    shape = kin.jacobian.shape[:-2]
    return _Derivatives(
        jacobian=kin.jacobian,
        d0=kin.d0,
        d0_gradient=kin.d0_gradient,
        status=np.broadcast_to(status, shape),
        reason=np.broadcast_to(reason, shape),
    )


def contact_jacobian(q: object, params: SphericalFingerParams = _DEFAULT) -> np.ndarray:
    """J with ``J[..., i, j] = n_i . dS_i/dq_j``, mm (Eq 7, corrected).

    Row i is contact S_i (S1, S2 on the cranks, S3 on the intermediate, S4 on the distal
    phalanx), column j the joint q_j. J_ij is the torque at joint j per unit force f_i, so
    ``J^T f = tau``. Eq (7) as printed has row 3 = [Theta1/f1, Theta2/f1, Theta6/f1, 0]; it must
    read [Theta1/f3, Theta2/f3, Theta6/f3, 0]. The zero pattern (J[0:2, 2:4] = 0, J[2, 3] = 0)
    follows from the structure: S1, S2 do not move with theta6, theta7, nor S3 with theta7.
    Computed by complex-step differentiation of the solved point model (exact to rounding).

    Args:
        q: ``(..., 4)`` float, rad.  params: the design.

    Returns:
        ``(..., 4, 4)`` float, mm. Finite everywhere; meaningless where
        ``finger_geometry(q).ok`` is False.

    Raises:
        ValueError: wrong shape or non-finite ``q``.
    """
    params = _check_params(params)
    _, (th1, th2, th6, th7) = _split_q(q)
    return _read_only(_derivatives(th1, th2, th6, th7, params).jacobian)


def actuator_length(q: object, params: SphericalFingerParams = _DEFAULT) -> np.ndarray:
    """d0 = |P9 P11|, mm, ``(...)`` (loop 4).

    Equals the printed loop-4 formula d0^2 = a0^2 + 2 a0 c0 (sin psi2 sin theta1 cos psi1 +
    cos psi2 cos theta1) + c0^2 for the default ``lever_angle = pi`` (P9 on the ray opposite P3;
    a test checks it). A positive f10 pulls, i.e. shortens d0.

    Raises:
        ValueError: wrong shape or non-finite ``q``.
    """
    params = _check_params(params)
    _, (th1, th2, th6, th7) = _split_q(q)
    chain = _model._evaluate(th1, th2, th6, th7, params, derive_constants(params))
    return _read_only(np.real(chain.d0))


def actuator_torques(
    q: object, params: SphericalFingerParams = _DEFAULT, f10: float = 1.0
) -> np.ndarray:
    """Joint torques produced by the actuator, ``tau_j = -f10 d(d0)/dq_j``, N mm, ``(..., 4)``.

    Virtual work with the return springs neglected (section 3.3): a tension ``f10`` > 0 (N) pulls
    P9 towards P11 (shortens d0) and does work ``-f10 delta d0``. This replaces ``T^{-T} t`` of
    Eqs (5), (52): the printed T has a garbled first row and, as laid out, gives the virtual-work
    torques only if |d(d0)/dtheta1| = 1 (see :func:`transmission_matrix` for the corrected T).

    Raises:
        ValueError: wrong shape or non-finite ``q`` or ``f10``.
    """
    params = _check_params(params)
    f10 = as_finite_scalar("f10", f10)
    _, (th1, th2, th6, th7) = _split_q(q)
    grad = _derivatives(th1, th2, th6, th7, params).d0_gradient
    return _read_only(-f10 * grad)


def transmission_matrix(q: object, params: SphericalFingerParams = _DEFAULT) -> np.ndarray:
    """T of Eq (52), corrected so that ``T^{-T} [f10, 0, 0, 0] = tau`` (virtual work).

    With g = grad d0 (mm/rad): ``T = [[-1/g1, -g2/g1, -g6/g1, -g7/g1], e2, e3, e4]``, i.e. the
    paper's layout (identity below the first row) with first row ``T[0, 0] = -1 / g1`` (printed:
    -F10/Theta1) and ``T[0, j] = -tau_j / tau_1`` (printed: the chained ratios of loops 1-4, one
    of them garbled). Undefined where d(d0)/dtheta1 = 0; there the entries are set to 0 (use
    :func:`actuator_torques`, which is always defined, and see ``ContactForces.status``).

    Returns:
        ``(..., 4, 4)``: first row in 1/mm (column 0) and dimensionless (columns 1-3).
    """
    params = _check_params(params)
    _, (th1, th2, th6, th7) = _split_q(q)
    grad = _derivatives(th1, th2, th6, th7, params).d0_gradient
    return _read_only(_transmission(grad))


def _transmission(grad: np.ndarray) -> np.ndarray:
    g1 = grad[..., 0]
    regular = np.abs(g1) >= TRANSMISSION_TOLERANCE
    safe = np.where(regular, g1, 1.0)
    t = np.broadcast_to(np.eye(4), (*grad.shape[:-1], 4, 4)).copy()
    first = np.concatenate([(-1.0 / safe)[..., None], -grad[..., 1:] / safe[..., None]], axis=-1)
    t[..., 0, :] = np.where(regular[..., None], first, 0.0)
    return t


@dataclass(frozen=True, eq=False)
class ContactForces:
    """Contact forces of the finger on the object at a batch of poses (Eq 5, corrected).

    Attributes (batch shape ``(...)``):
        q: ``(..., 4)`` rad.   f10: actuator tension, N (positive pulls).
        f: ``(..., 4)`` N, f1..f4 along n1..n4 (positive pushes on the object). The pose is a
            stable grasp when all four are > 0. Set to 0 where the status is not ok (never NaN).
        jacobian: ``(..., 4, 4)`` mm, J of :func:`contact_jacobian`.
        tau: ``(..., 4)`` N mm, actuator joint torques (:func:`actuator_torques`).
        d0: ``(...)`` mm.   d0_gradient: ``(..., 4)`` mm/rad.
        condition: ``(...)`` cond(J) (2-norm); the pose is singular above
            :data:`CONDITION_LIMIT`.
        status: ``(...)`` str: ok, singular (4R change point, dead point of a loop, J or T
            singular, d0 ~ 0), outside_joint_limits (theta2 beyond a 4R change point),
            cannot_assemble.
        reason: ``(...)`` str, empty when ok.

    For one pose (``q`` of shape (4,)), ``f`` is (4,) and status/reason are 0-d arrays
    (``str(result.status)``, ``bool(result.ok)``).
    """

    q: np.ndarray
    f10: float
    f: np.ndarray
    jacobian: np.ndarray
    tau: np.ndarray
    d0: np.ndarray
    d0_gradient: np.ndarray
    condition: np.ndarray
    status: np.ndarray
    reason: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """``(...)`` bool."""
        return self.status == Status.OK.value

    @property
    def stable(self) -> np.ndarray:
        """``(...)`` bool: ok and every f_i > 0."""
        return self.ok & np.all(self.f > 0.0, axis=-1)


def _forces(der: _Derivatives, f10: float) -> tuple[np.ndarray, ...]:
    """(f, tau, condition, status, reason) from the derivatives (vectorised)."""
    finite = np.all(np.isfinite(der.jacobian), axis=(-2, -1)) & np.all(
        np.isfinite(der.d0_gradient), axis=-1
    )
    jac = np.where(finite[..., None, None], der.jacobian, np.eye(4))
    grad = np.where(finite[..., None], der.d0_gradient, 1.0)
    tau = np.where(finite[..., None], -f10 * der.d0_gradient, 0.0)
    singular_values = np.linalg.svd(jac, compute_uv=False)
    smallest = singular_values[..., -1]
    condition = np.where(
        smallest > 0.0, singular_values[..., 0] / np.where(smallest > 0, smallest, 1.0), np.inf
    )
    status, reason = _apply_rules(
        jac.shape[:-2],
        [(~finite, Status.SINGULAR, "finite"),
         (~(der.d0 >= ACTUATOR_TOLERANCE), Status.SINGULAR, "actuator"),
         (~(condition <= CONDITION_LIMIT), Status.SINGULAR, "J"),
         (np.abs(grad[..., 0]) < TRANSMISSION_TOLERANCE, Status.SINGULAR, "T")],
        status=np.array(der.status), reason=np.array(der.reason, dtype=object),
    )  # fmt: skip
    ok = status == Status.OK.value
    eye = np.eye(4)
    safe_t = np.where(ok[..., None, None], np.swapaxes(jac, -1, -2), eye)
    f = np.linalg.solve(safe_t, np.where(ok[..., None], tau, 0.0)[..., None])[..., 0]
    f = np.where(ok[..., None], f, 0.0)
    return f, tau, condition, status, reason


def contact_forces(
    q: object, params: SphericalFingerParams = _DEFAULT, f10: float = 1.0
) -> ContactForces:
    """Contact forces ``f = J^{-T} T^{-T} t`` with t = [f10, 0, 0, 0] (Eq 5), by virtual work.

    Solves ``J^T f = tau`` with J of :func:`contact_jacobian` and tau of
    :func:`actuator_torques` (``tau = T^{-T} t`` for the corrected T of
    :func:`transmission_matrix`; f is computed from tau, which stays defined where T is not).
    f is linear in f10, so the stability (signs) does not depend on it.

    Args:
        q: ``(..., 4)`` float, rad.  params: the design.  f10: actuator tension, N (> 0 pulls).

    Returns:
        :class:`ContactForces`; ``f`` is 0 (not NaN) where the status is not ok.

    Raises:
        ValueError: wrong shape or non-finite ``q`` or ``f10``.
    """
    params = _check_params(params)
    f10 = as_finite_scalar("f10", f10)
    q, (th1, th2, th6, th7) = _split_q(q)
    der = _derivatives(th1, th2, th6, th7, params)
    f, tau, condition, status, reason = _forces(der, f10)
    return ContactForces(
        q=_read_only(q), f10=f10, f=_read_only(f), jacobian=_read_only(der.jacobian),
        tau=_read_only(tau), d0=_read_only(der.d0), d0_gradient=_read_only(der.d0_gradient),
        condition=_read_only(condition), status=_read_only(status), reason=_read_only(reason),
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class StabilityMap:
    """Contact forces over a theta2 x theta6 grid with theta1, theta7 fixed (Figure 11).

    Attributes:
        theta2s: ``(n2,)`` rad.  theta6s: ``(n6,)`` rad.  theta1, theta7: the fixed angles, rad.
        f10: N.
        forces: ``(n2, n6, 4)`` N, f1..f4 (0 where not ok).
        status: ``(n2, n6)`` str (``Status`` values).  ok: ``(n2, n6)`` bool.
        stable: ``(n2, n6)`` bool: ok and all f_i > 0.
        condition: ``(n2, n6)`` cond(J).
    """

    theta2s: np.ndarray
    theta6s: np.ndarray
    theta1: float
    theta7: float
    f10: float
    forces: np.ndarray
    status: np.ndarray
    ok: np.ndarray
    stable: np.ndarray
    condition: np.ndarray


def stability_map(
    theta2s: object,
    theta6s: object,
    params: SphericalFingerParams = _DEFAULT,
    f10: float = 1.0,
    *,
    theta1: float | None = None,
    theta7: float | None = None,
) -> StabilityMap:
    """f over the grid theta2s x theta6s, theta1 and theta7 at home unless given (Figure 11).

    Vectorised: one complex-step evaluation of the point model over the whole grid (the 4R part
    only over theta2s), one batched SVD and one batched solve.

    Args:
        theta2s: ``(n2,)`` rad.  theta6s: ``(n6,)`` rad.  params: the design.  f10: N.
        theta1, theta7: rad; default: the home values (Eqs 1, 4).

    Raises:
        ValueError: a grid that is not 1-D or has a non-finite entry; non-finite f10/theta1/theta7.
    """
    params = _check_params(params)
    f10 = as_finite_scalar("f10", f10)
    t2 = as_float_array("theta2s", theta2s, ())
    t6 = as_float_array("theta6s", theta6s, ())
    for name, grid in (("theta2s", t2), ("theta6s", t6)):
        if grid.ndim != 1:
            raise ValueError(f"{name} must be 1-D; got shape {grid.shape}")
    home = home_configuration(params)
    th1 = home[0] if theta1 is None else as_finite_scalar("theta1", theta1)
    th7 = home[3] if theta7 is None else as_finite_scalar("theta7", theta7)
    der = _derivatives(np.array(th1), t2[:, None], t6[None, :], np.array(th7), params)
    f, _, condition, status, _ = _forces(der, f10)
    ok = status == Status.OK.value
    return StabilityMap(
        theta2s=_read_only(t2), theta6s=_read_only(t6), theta1=float(th1), theta7=float(th7),
        f10=f10, forces=_read_only(f), status=_read_only(status), ok=_read_only(ok),
        stable=_read_only(ok & np.all(f > 0.0, axis=-1)), condition=_read_only(condition),
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Assembly ranges (slider limits)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AssemblyRange:
    """Intervals (rad) of each joint, the others at home, over which the finger assembles.

    Each is ``(low, high)``, the connected interval around the home value where the pose is ok
    (open at the ends: the end points are a change point, a dead point or the edge of
    assembly, located to ~1e-12 rad). A joint that assembles over a whole turn gets
    ``(home - pi, home + pi)`` and is listed in ``full_turn``.
    """

    theta1: tuple[float, float]
    theta2: tuple[float, float]
    theta6: tuple[float, float]
    theta7: tuple[float, float]
    full_turn: tuple[str, ...]


def _ok_along(params: SphericalFingerParams, joint: int, values: np.ndarray) -> np.ndarray:
    q = np.broadcast_to(home_configuration(params), (*values.shape, 4)).copy()
    q[..., joint] = values
    _, (th1, th2, th6, th7) = _split_q(q)
    chain = _model._evaluate(th1, th2, th6, th7, params, derive_constants(params))
    status, _ = _geometry_status(th2, chain.margins, chain.discriminants)
    return status == Status.OK.value


@lru_cache(maxsize=32)
def assembly_range(params: SphericalFingerParams = _DEFAULT, samples: int = 2001) -> AssemblyRange:
    """The interval of theta1, theta2, theta6 and theta7 (others at home) where the finger
    assembles from home, for slider ranges.

    Sampled on ``samples`` points per turn (two turns around home, so that an interval that
    crosses home +- pi is found whole), then each end refined by bisection (60 halvings).
    theta2 never leaves (-pi, 0) (the 4R's change points). theta1 enters no closure (only d0).
    Cached per design (~0.2 s for Table 1). Each range holds with the other joints at home; it
    does not bound the joint set where the loops close jointly (see ``StabilityMap.status``).
    """
    params = _check_params(params)
    home = home_configuration(params)
    names = ("theta1", "theta2", "theta6", "theta7")
    ranges: dict[str, tuple[float, float]] = {}
    full: list[str] = []
    for joint, name in enumerate(names):
        if joint == 1:  # theta2: the working mode lies in (-pi, 0)
            grid = np.linspace(-math.pi, 0.0, samples)
        else:  # two turns around home, so that an interval crossing home +- pi is found whole
            grid = float(home[joint]) + np.linspace(-2.0 * math.pi, 2.0 * math.pi, 2 * samples)
        ok = _ok_along(params, joint, grid)
        i0 = int(np.argmin(np.abs(grid - home[joint])))
        lo = i0
        while lo > 0 and ok[lo - 1]:
            lo -= 1
        hi = i0
        while hi < grid.size - 1 and ok[hi + 1]:
            hi += 1
        if joint != 1 and grid[hi] - grid[lo] >= 2.0 * math.pi:
            full.append(name)
            ranges[name] = (float(home[joint] - math.pi), float(home[joint] + math.pi))
            continue

        def refine(inside: float, outside: float, joint: int = joint) -> float:
            for _ in range(60):
                mid = 0.5 * (inside + outside)
                if _ok_along(params, joint, np.array([mid]))[0]:
                    inside = mid
                else:
                    outside = mid
            return inside

        low = refine(grid[lo], grid[lo - 1]) if lo > 0 else float(grid[0])
        high = refine(grid[hi], grid[hi + 1]) if hi < grid.size - 1 else float(grid[-1])
        ranges[name] = (float(low), float(high))
    return AssemblyRange(**ranges, full_turn=tuple(full))

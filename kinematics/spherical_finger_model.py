"""The Hamon finger as a model built once per design, evaluated at many poses (route (b)).

As pinocchio separates a constant ``Model`` from the per-evaluation ``Data``, a
:class:`FingerModel` holds what a design fixes once and for all: its derived constants (sphere
radius, the ground of the spherical 4R, P1, P11, the crank-normal directions), the assembly modes
of the RSSR and of the five-bar chosen at home, and the home pose. :func:`finger_model` builds it
(cached per design); its methods evaluate poses and never re-derive the design. The module-level
functions of :mod:`kinematics.spherical_finger` are thin conveniences over these methods.

The loops are closed by :mod:`kinematics.spherical_finger_loops`, one function per loop of the
paper. J and the actuator torques are their exact derivatives, by complex-step differentiation
(step 1e-30 rad: the truncation error is ~1e-60, i.e. the derivatives are exact in float64):

    J[i, j] = n_i . dS_i/dq_j,   tau_j = -f10 d(d0)/dq_j,   J^T f = tau   (Eqs 5, 7, 52 corrected)

Two evaluation paths share that one construction: a vectorised one (numpy arrays, any batch
shape; maps and sweeps) and a scalar one for a single pose (plain Python numbers, about 10 times
less overhead than numpy for one pose; the grasp closing evaluates the finger thousands of times).
A test checks that both give the same numbers.

Units mm, rad, N; frames and signs as in :mod:`kinematics.spherical_finger` and
``kinematics/README.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np

from kinematics import spherical_finger_loops as loops
from kinematics._validation import as_finite_scalar, as_float_array
from kinematics.spherical_4r import MODE_CHANGE_TOLERANCE, _theta3_from_u4
from kinematics.spherical_finger_loops import (
    DEAD_POINT_TOLERANCE,
    NUMPY,
    NUMPY_COMPLEX,
    PYTHON,
    PYTHON_COMPLEX,
    Chain,
    Vec,
    cross,
    dot,
    evaluate_chain,
    root_margin,
    sub,
)
from kinematics.spherical_finger_params import (
    SphericalFingerParams,
    home_assembly,
    home_configuration,
)
from kinematics.status import Status

#: sin(angle P1 C P6) below this: the five-bar plane (C, P1, P6) is undefined.
PLANE_TOLERANCE: float = 1.0e-9
#: cond(J) (2-norm; J is in mm throughout, so the number is unit-free) above which a pose counts
#: as singular: the contact forces then carry a relative error above ~1e-8 and grow without bound.
CONDITION_LIMIT: float = 1.0e8
#: |d(d0)/dtheta1| (mm/rad) below which the paper's T (Eq 52, corrected) cannot be inverted.
TRANSMISSION_TOLERANCE: float = 1.0e-9
#: d0 (mm) below which the actuator's direction P11 -> P9 is undefined (pose singular).
ACTUATOR_TOLERANCE: float = 1.0e-9
#: Near-singular transmission (status ``near_singular``): the largest contact force per newton of
#: actuator force above this bound. The forces of a pose are amplified without bound as a loop
#: approaches a dead point; beyond 100 N per N, a 1 % error in a length moves the forces by more
#: than the actuator force itself. At home the forces are 0.33 N per N or less (Table 1).
FORCE_AMPLIFICATION_LIMIT: float = 100.0
#: ... the smallest transmission angle of the five-bar or the RSSR below this (rad, 2 deg): the
#: angle between a coupler rod and the path of the crank point it drives (90 deg is perfect, 0 a
#: dead point, where the loop's velocity ratios blow up).
TRANSMISSION_ANGLE_LIMIT: float = math.radians(2.0)
#: ... the actuator within this angle of its dead centre (rad, 5 deg): the angle at O1 between
#: O1 P9 and O1 P11 (seen along the O1 axis) is within this of 0 or 180 deg. At the dead centre
#: the actuator exerts no torque and every force changes sign (T of Eq 52 is singular there);
#: the angle is also how far theta1 may turn before that happens, so within 5 deg a small error
#: of pose or placement reverses the stability verdict (the forces are below 9 % of what the
#: same pull gives at right angles). The straight lever's home, 3.05 deg away, is flagged.
ACTUATOR_DEAD_CENTRE_LIMIT: float = math.radians(5.0)
#: complex-step size (rad).
COMPLEX_STEP: float = 1.0e-30

#: every named point, in the order of :attr:`FingerGeometry.points` (O1 = P1 = P2; O6 = P6 = P5;
#: V1 = C).
POINT_NAMES: tuple[str, ...] = (
    "C", "O1", "O2", "O3", "O4", "O5", "O6", "O7",
    "P1", "P2", "P3", "P4", "P5", "P6", "P7", "P8", "P9", "P10", "P11",
    "S1", "S2", "S3", "S4", "V1", "tip",
)  # fmt: skip

#: rigid links with a frame, and the named points each carries (documented in the README).
LINK_POINTS: dict[str, tuple[str, ...]] = {
    "palm": ("P11",),  # and the O1 axis through P1
    "proximal": ("C", "O1", "P1", "O2", "O5", "V1"),
    "crank_1": ("C", "O2", "O3", "S1"),
    "crank_2": ("C", "O5", "O4", "S2"),
    "coupler": ("O3", "O4", "P6", "O6"),
    "intermediate": ("O6", "O7", "S3"),
    "distal": ("O7", "P8", "S4", "tip"),
    "cross_1": ("P1", "P2"),
    "cross_6": ("P6", "P5"),
    "lever": ("P2", "P3", "P9"),
    "five_bar_coupler": ("P3", "P4"),
    "rocker": ("P5", "P4", "P7"),
    "rssr_rod": ("P7", "P8"),
    "actuator_cylinder": ("P11", "P10"),
    "actuator_rod": ("P9", "P10"),
}
LINK_NAMES: tuple[str, ...] = tuple(LINK_POINTS)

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
    "dead_centre": "near singular: the actuator is within 5 deg of its dead centre (O1, P9 and "
    "P11 nearly aligned): it exerts almost no torque and every force changes sign close by",
    "five_bar_angle": "near singular: the five-bar's transmission angle is below 2 deg (a rod "
    "nearly aligned with its crank): the forces are not reliable",
    "rssr_angle": "near singular: the RSSR's transmission angle is below 2 deg (a rod nearly "
    "aligned with its crank): the forces are not reliable",
    "amplification": "near singular: a contact force exceeds 100 N per N of actuator force "
    "(close to a dead point of a loop): the forces are not reliable",
}


def _read_only(array: Any) -> np.ndarray:
    """A read-only array of ``array`` (copied only when it is a view or not an array)."""
    if not (isinstance(array, np.ndarray) and array.flags.owndata):
        array = np.array(array)
    array.setflags(write=False)
    return array


def _wrap(angle: Any) -> Any:
    """Angle wrapped to (-pi, pi]."""
    if isinstance(angle, float):
        return math.pi - math.fmod(math.pi - angle, 2.0 * math.pi) % (2.0 * math.pi)
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _apply_rules(shape: tuple[int, ...], rules, status=None, reason=None):
    """(status, reason) string arrays: the first rule whose mask holds decides a pose; poses
    already decided (status not ok) keep their status. ``rules`` = [(mask, Status, key)]."""
    if shape == ():  # one pose: plain Python (numpy's per-call overhead would dominate)
        current = Status.OK.value if status is None else np.asarray(status).item()
        text = "" if reason is None else np.asarray(reason).item()
        if current == Status.OK.value:
            for mask, code, key in rules:
                if bool(mask):
                    current, text = code.value, _REASONS[key]
                    break
        return np.array(current, dtype="<U20"), np.array(text, dtype=object)
    if status is None:
        status = np.full(shape, Status.OK.value, dtype="<U20")
        reason = np.full(shape, "", dtype=object)
    decided = status != Status.OK.value
    for mask, code, key in rules:
        if not np.any(mask):
            continue
        hit = np.broadcast_to(mask, shape) & ~decided
        if np.any(hit):
            status = np.where(hit, code.value, status)
            reason = np.where(hit, _REASONS[key], reason)
            decided = decided | hit
    return status, np.asarray(reason, dtype=object)


def _split_q(q: object) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """``q`` validated, as a copy (the results keep it read-only: never the caller's array)."""
    q = np.array(as_float_array("q", q, (4,)))
    return q, (q[..., 0], q[..., 1], q[..., 2], q[..., 3])


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FingerGeometry:
    """Every named point, contact and link frame of the finger at a batch of poses.

    Attributes (batch shape ``(...)`` is that of ``q[..., 0]``; mm and rad; frame B, see
    :mod:`kinematics.spherical_finger`):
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
            crosses at P1 and P6 about C->P1, C->P6), v1 (pi - angle P1 C P6, Eq 20), psi2 (lever
            P2->P3 from P2->C, five-bar), psi5 (rocker P5->P7 from P5->C, RSSR).
        transmission: :class:`Transmission` (dead centre and transmission angles).
        loop_residuals: dict of ``(...)`` arrays, mm: the largest violation of each closure
            recomputed from the points (keys: sphere, spherical_4r, five_bar, rssr, phalanges,
            actuator, joints); ~1e-13 where the pose assembles.
        max_residual: ``(...)`` the largest of them.
        margins: dict of ``(...)`` distances to a branch event (unit-free): mode (4R), plane,
            rssr, five_bar (relative separation of the two roots of the closure).
        status: ``(...)`` str (``Status`` values): ok, singular, near_singular,
            outside_joint_limits, cannot_assemble.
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
    transmission: Transmission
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


@dataclass(frozen=True, eq=False)
class Transmission:
    """How well the actuator and the linkages transmit force, at a batch of poses (rad, (...)).

    Attributes:
        actuator_dead_centre: the angle at O1 between O1 -> P9 and O1 -> P11 seen along the O1
            axis, folded to [0, pi/2]: 0 at the actuator's dead centre (O1, P9, P11 aligned, no
            torque on theta1), pi/2 at its best. (Home, Table 1: 85.02 deg; with the straight
            lever: 3.05 deg.)
        five_bar: the smaller transmission angle of the five-bar, at P3 (rod P3P4 against the
            path of P3 about P2) and at P4 (about P5), in [0, pi/2]: 0 at a dead point.
        rssr: the same for the RSSR, at P7 (about the P5 axis) and at P8 (about the O7 axis).
    """

    actuator_dead_centre: np.ndarray
    five_bar: np.ndarray
    rssr: np.ndarray


@dataclass(frozen=True, eq=False)
class ContactForces:
    """Contact forces of the finger on the object at a batch of poses (Eq 5, corrected).

    Attributes (batch shape ``(...)``):
        q: ``(..., 4)`` rad.   f10: actuator tension, N (positive pulls).
        f: ``(..., 4)`` N, f1..f4 along n1..n4 (positive pushes on the object). The pose is a
            stable grasp when all four are > 0. Set to 0 where the status is not ok (never NaN,
            never a number that the status calls unreliable).
        jacobian: ``(..., 4, 4)`` mm, J of :func:`contact_jacobian`.
        tau: ``(..., 4)`` N mm, actuator joint torques (:func:`actuator_torques`).
        d0: ``(...)`` mm.   d0_gradient: ``(..., 4)`` mm/rad.
        condition: ``(...)`` cond(J) (2-norm); the pose is singular above
            :data:`CONDITION_LIMIT`.
        amplification: ``(...)`` max_i |f_i| / |f10| of the solved forces (before they are
            zeroed), or inf where J^T f = tau cannot be solved.
        transmission: :class:`Transmission` at the poses.
        status: ``(...)`` str: ok, singular (4R change point, dead point of a loop, J or T
            singular, d0 ~ 0), near_singular (actuator within 5 deg of its dead centre, a
            transmission angle below 2 deg, or an amplification above 100),
            outside_joint_limits (theta2 beyond a 4R change point), cannot_assemble.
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
    amplification: np.ndarray
    transmission: Transmission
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


@dataclass(frozen=True, eq=False)
class PointMotion:
    """Named points and their exact Jacobians at one pose or a batch (frame B, mm, rad).

    Attributes (``...`` = the batch shape of ``q[..., 0]``):
        q: ``(..., 4)``.  names: the points, in order.
        points: ``(..., n, 3)`` mm.
        jacobians: ``(..., n, 3, 4)`` mm/rad, d point / d q_j (columns theta1, theta2, theta6,
            theta7): the theta1 column is the turn about the O1 axis, e_y x (x - P1) (0 for the
            palm point P11), the others complex-step derivatives of the closed loops.
        d0: ``(...)`` mm.  d0_gradient: ``(..., 4)`` mm/rad.
        status, reason: ``(...)`` the geometry's status (the rules of :class:`FingerGeometry`).
    """

    q: np.ndarray
    names: tuple[str, ...]
    points: np.ndarray
    jacobians: np.ndarray
    d0: np.ndarray
    d0_gradient: np.ndarray
    status: np.ndarray
    reason: np.ndarray

    def point(self, name: str) -> np.ndarray:
        """``(..., 3)`` the named point."""
        return self.points[..., self.names.index(name), :]

    def jacobian(self, name: str) -> np.ndarray:
        """``(..., 3, 4)`` its Jacobian."""
        return self.jacobians[..., self.names.index(name), :, :]


def _named_in_f(chain: Chain, k: loops.FingerConstants, name: str) -> Vec | None:
    """The named point of a chain, in frame F (None for the palm-fixed P11, given in B)."""
    zero = (0.0, 0.0, 0.0)
    table = {
        "C": zero, "V1": zero, "O1": k.p1, "P1": k.p1, "P2": k.p1,
        "O2": loops.scale(k.radius, k.u2), "O5": loops.scale(k.radius, k.u5),
        "O3": chain.four_bar.o3, "O4": chain.four_bar.o4,
        "O6": chain.four_bar.p6, "P5": chain.four_bar.p6, "P6": chain.four_bar.p6,
        "O7": chain.fingers.o7, "tip": chain.fingers.tip, "P8": chain.fingers.p8,
        "S1": chain.s1, "S2": chain.s2, "S3": chain.fingers.s3, "S4": chain.fingers.s4,
        "P7": chain.rocker.p7, "P4": chain.rocker.p4, "P3": chain.lever.p3, "P9": chain.lever.p9,
    }  # fmt: skip
    return table.get(name)


# --------------------------------------------------------------------------------------------
# The model
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Kinetostatics:
    """J, d0, grad d0, the transmission and the status of the geometry's exact singularities at
    a batch of poses (internal; the near-singular rules are applied with the forces)."""

    jacobian: np.ndarray  # (..., 4, 4)
    d0: np.ndarray  # (...)
    d0_gradient: np.ndarray  # (..., 4)
    transmission: Transmission
    status: np.ndarray
    reason: np.ndarray


@dataclass(frozen=True, eq=False)
class FingerModel:
    """A design turned into a model once: constants, assembly modes, home (build with
    :func:`finger_model`). Methods evaluate poses ``q (..., 4)`` (rad) of this design.

    Attributes:
        params: the design.
        constants: :class:`kinematics.spherical_finger_loops.FingerConstants` (frame F = B at
            home: y along the O1 axis, z from P1 to P6, C at the origin).
        sigma_rssr, sigma_five_bar: the roots (+-1) of the two closures on the design's
            assembly modes, picked at home.
        home: ``(4,)`` rad, Eqs 1-4 (theta6's sign corrected).
    """

    params: SphericalFingerParams
    constants: loops.FingerConstants
    sigma_rssr: float
    sigma_five_bar: float
    home: np.ndarray

    # -- derived constants as arrays (frame F), for callers that build on the model ---------
    @property
    def radius(self) -> float:
        """R = l1 / (2 sin(alpha/2)), mm: the sphere of the spherical mechanism."""
        return self.constants.radius

    @property
    def z1(self) -> float:
        """|C P1| = |C P6| = R cos(eta/2), mm (Eq 40)."""
        return self.constants.z1

    @property
    def half_eta_chord(self) -> float:
        """R sin(eta/2), mm: half the chord of an eta-link."""
        return self.constants.half_eta_chord

    @property
    def p1(self) -> np.ndarray:
        """``(3,)`` P1 = O1 = P2, mm."""
        return np.array(self.constants.p1)

    @property
    def u2(self) -> np.ndarray:
        return np.array(self.constants.u2)

    @property
    def u5(self) -> np.ndarray:
        return np.array(self.constants.u5)

    @property
    def r2_in_f(self) -> np.ndarray:
        """``(3, 3)`` columns: the paper's frame R2 (x2, y2, z2 = O2 -> C) in frame F."""
        k = self.constants
        return np.column_stack([k.x2, k.y2, k.z2])

    # -- evaluation --------------------------------------------------------------------------
    def _chain(self, th1, th2, th6, th7, m, shared=None) -> Chain:
        return evaluate_chain(
            th1, th2, th6, th7, self.params, self.constants, self.sigma_rssr,
            self.sigma_five_bar, m, shared=shared,
        )  # fmt: skip

    def geometry(self, q: object) -> FingerGeometry:
        """Every point, contact and link frame at ``q (..., 4)``; see :class:`FingerGeometry`.

        Never raises for a finite pose; ``ValueError`` for a wrong shape or a NaN/inf entry.
        """
        q, (th1, th2, th6, th7) = _split_q(q)
        if q.size <= 4 * SMALL_BATCH:
            return _geometry_small(self, q)
        return _geometry(self, q, th1, th2, th6, th7)

    def pose_status(self, q: object) -> tuple[np.ndarray, np.ndarray]:
        """(status, reason) of the geometry at ``q (..., 4)`` without building every point
        (the rules of :class:`FingerGeometry`'s status)."""
        _, (th1, th2, th6, th7) = _split_q(q)
        shape = np.shape(th1)
        chain = self._chain(th1, th2, th6, th7, NUMPY)
        margins, discriminants = _margins(chain, np.real)
        transmission = _transmission(chain, self.constants, NUMPY)
        bc = {n: np.broadcast_to(a, shape) for n, a in margins.items()}
        bd = {n: np.broadcast_to(a, shape) for n, a in discriminants.items()}
        bt = tuple(np.broadcast_to(a, shape) for a in transmission)
        return _apply_rules(
            shape, _geometry_rules(np.broadcast_to(th2, shape), bc, bd) + _near_singular_rules(bt)
        )

    def actuator_length(self, q: object) -> np.ndarray:
        """d0 = |P9 P11|, mm, ``(...)`` (loop 4)."""
        _, (th1, th2, th6, th7) = _split_q(q)
        chain = self._chain(th1, th2, th6, th7, NUMPY)
        return _read_only(np.broadcast_to(chain.d0, np.shape(th1)))

    def kinetostatics(self, q: object) -> _Kinetostatics:
        """J, d0 and grad d0 (exact, complex step) with the geometry status (internal)."""
        _, (th1, th2, th6, th7) = _split_q(q)
        return _kinetostatics(self, th1, th2, th6, th7)

    def point_motion(self, q: object, names: tuple[str, ...] = POINT_NAMES) -> PointMotion:
        """Positions and exact Jacobians of named points, with d0 and its gradient, at ``q``
        (``(4,)``: the fast one-pose path of sequential solvers; or ``(..., 4)``).

        Raises:
            ValueError: a bad ``q``, or a name not in :data:`POINT_NAMES`.
        """
        names = tuple(names)
        unknown = [n for n in names if n not in POINT_NAMES]
        if unknown:
            raise ValueError(f"names must be among {POINT_NAMES}; got {unknown}")
        q, (th1, th2, th6, th7) = _split_q(q)
        return _point_motion(self, q, th1, th2, th6, th7, names)

    def point_jacobians(
        self, q: object, names: tuple[str, ...] = POINT_NAMES, *, frame: object = None
    ) -> PointJacobians:
        """Positions and exact Jacobians of named points at one pose ``q (4,)``: the lean path
        of sequential solvers (the grasp closing evaluates thousands of poses), the numbers of
        :meth:`point_motion` for one pose without d0's gradient, the near-singular rules and
        the reasons, plus the coupler's angular velocity; see :class:`PointJacobians`.

        Args:
            q: ``(4,)`` rad.   names: points of :data:`POINT_NAMES`.
            frame: None (frame B) or a ``(4, 4)`` rigid transform T_XB: the results in frame X
                (e.g. the palm frame H of :func:`kinematics.hand.base_frames`).

        Raises:
            ValueError: ``q`` is not one finite pose (4,), a name not in :data:`POINT_NAMES`,
                or ``frame`` is not (4, 4).
        """
        names = tuple(names)
        if not all(n in _MOTION_KIND for n in names):
            unknown = [n for n in names if n not in _MOTION_KIND]
            raise ValueError(f"names must be among {POINT_NAMES}; got {unknown}")
        if not (isinstance(q, np.ndarray) and q.shape == (4,) and q.dtype == np.float64):
            q = as_float_array("q", q, (4,))
            if q.shape != (4,):
                raise ValueError(f"q must be one pose (4,) rad; got shape {q.shape}")
        t1, t2, t6, t7 = q.tolist()
        if not math.isfinite(t1 + t2 + t6 + t7):
            as_float_array("q", q, (4,))  # raises, naming the entry
        rotation = origin = None
        if frame is not None:
            frame = np.asarray(frame, dtype=float)
            if frame.shape != (4, 4):
                raise ValueError(f"frame must be a (4, 4) transform; got shape {frame.shape}")
            rotation, origin = frame[:3, :3], frame[:3, 3]
        return _point_jacobians_one(self, t1, t2, t6, t7, names, rotation, origin)

    def coupler_acceleration(self, theta2: float) -> np.ndarray:
        """``(3,)`` rad/rad^2: d w / d theta2, the change per unit theta2 of the coupler's
        angular velocity w per unit theta2 (:attr:`PointJacobians.coupler_rate`), in frame F
        (= B at home theta1; turn it by theta1 - home about the O1 axis for frame B). The 4R
        is driven by theta2 alone, so this is the second derivative of its motion: central
        differences (+-1e-5 rad) of w, each exact (complex step of the 4R's closure), accurate
        to ~1e-10."""
        t2 = as_finite_scalar("theta2", theta2)
        plus = _coupler_rate_f(self.constants, t2 + _COUPLER_STEP)
        minus = _coupler_rate_f(self.constants, t2 - _COUPLER_STEP)
        inv = 0.5 / _COUPLER_STEP
        return np.array([(a - b) * inv for a, b in zip(plus, minus, strict=True)])

    def contact_forces(self, q: object, f10: float = 1.0) -> ContactForces:
        """Contact forces ``f = J^{-T} T^{-T} t`` with t = [f10, 0, 0, 0] (Eq 5), by virtual
        work; see :func:`kinematics.spherical_finger.contact_forces`."""
        f10 = as_finite_scalar("f10", f10)
        q, (th1, th2, th6, th7) = _split_q(q)
        if q.ndim > 1 and q.size <= 4 * SMALL_BATCH:
            return _forces_small(self, q, f10)
        der = _kinetostatics(self, th1, th2, th6, th7)
        return _forces(q, der, f10)

    def stability_map(
        self,
        theta2s: object,
        theta6s: object,
        f10: float = 1.0,
        *,
        theta1: float | None = None,
        theta7: float | None = None,
    ) -> StabilityMap:
        """f over the grid theta2s x theta6s (theta1, theta7 at home unless given): Figure 11.

        One vectorised evaluation over the grid (the 4R only over theta2s)."""
        f10 = as_finite_scalar("f10", f10)
        t2 = np.array(as_float_array("theta2s", theta2s, ()))  # copies: kept read-only below
        t6 = np.array(as_float_array("theta6s", theta6s, ()))
        for name, grid in (("theta2s", t2), ("theta6s", t6)):
            if grid.ndim != 1:
                raise ValueError(f"{name} must be 1-D; got shape {grid.shape}")
        th1 = self.home[0] if theta1 is None else as_finite_scalar("theta1", theta1)
        th7 = self.home[3] if theta7 is None else as_finite_scalar("theta7", theta7)
        der = _kinetostatics(self, np.array(th1), t2[:, None], t6[None, :], np.array(th7))
        shape = (t2.size, t6.size)
        q = np.stack(
            np.broadcast_arrays(np.array(th1), t2[:, None], t6[None, :], np.array(th7)), axis=-1
        )
        forces = _forces(q.reshape(*shape, 4), der, f10)
        return StabilityMap(
            theta2s=_read_only(t2), theta6s=_read_only(t6), theta1=float(th1),
            theta7=float(th7), f10=f10, forces=forces.f, status=forces.status, ok=forces.ok,
            stable=_read_only(forces.stable), condition=forces.condition,
        )  # fmt: skip


@lru_cache(maxsize=256)
def finger_model(params: SphericalFingerParams) -> FingerModel:
    """The model of a design (built once, cached per design).

    Raises:
        TypeError: ``params`` is not a :class:`SphericalFingerParams`.
    """
    if not isinstance(params, SphericalFingerParams):
        raise TypeError(f"params must be a SphericalFingerParams; got {type(params).__name__}")
    assembly = home_assembly(params)
    return FingerModel(
        params=params, constants=assembly.constants, sigma_rssr=assembly.sigma_rssr,
        sigma_five_bar=assembly.sigma_five_bar, home=_read_only(home_configuration(params)),
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Geometry (vectorised, real)
# --------------------------------------------------------------------------------------------


def _transmission(chain: Chain, k: loops.FingerConstants, m) -> tuple[Any, Any, Any]:
    """(dead centre, five-bar angle, RSSR angle), rad, of a real chain (frame F)."""
    four, fingers, plane, rocker, lever = (
        chain.four_bar, chain.fingers, chain.plane, chain.rocker, chain.lever,
    )  # fmt: skip

    def angle(axis: Vec, pivot: Vec, point: Vec, other: Vec) -> Any:
        """Transmission angle at ``point`` (on a crank about ``axis`` through ``pivot``) of the
        rod ``point -> other``: atan2(|rod . path|, |rod x path|), in [0, pi/2]."""
        path = cross(axis, sub(point, pivot))
        rod = sub(other, point)
        c = cross(rod, path)
        return m.atan2(abs(dot(rod, path)), m.sqrt(dot(c, c)))

    def smaller(a: Any, b: Any) -> Any:
        return np.minimum(a, b) if m is NUMPY else min(a, b)

    v = plane.v
    five = smaller(angle(v, k.p1, lever.p3, rocker.p4), angle(v, four.p6, rocker.p4, lever.p3))
    rssr = smaller(
        angle(v, four.p6, rocker.p7, fingers.p8),
        angle(four.y_c, fingers.o7, fingers.p8, rocker.p7),
    )
    a, b = sub(lever.p9, k.p1), sub(chain.p11_f, k.p1)  # seen along the O1 axis (+y in F)
    dead = m.atan2(abs(a[2] * b[0] - a[0] * b[2]), abs(a[0] * b[0] + a[2] * b[2]))
    return dead, five, rssr


def _geometry_rules(th2, margins: dict, discriminants: dict) -> list:
    """The status rules of the geometry, first failing rule wins (see ``_REASONS``)."""
    return [
        (margins["mode"] < MODE_CHANGE_TOLERANCE, Status.SINGULAR, "mode"),
        (_wrap(th2) > 0.0, Status.OUTSIDE_JOINT_LIMITS, "beyond"),
        (discriminants["rssr"] < 0.0, Status.CANNOT_ASSEMBLE, "rssr"),
        (discriminants["five_bar"] < 0.0, Status.CANNOT_ASSEMBLE, "five_bar"),
        (margins["rssr"] < DEAD_POINT_TOLERANCE, Status.SINGULAR, "rssr_dead"),
        (margins["five_bar"] < DEAD_POINT_TOLERANCE, Status.SINGULAR, "five_bar_dead"),
        (margins["plane"] < PLANE_TOLERANCE, Status.SINGULAR, "plane"),
    ]


def _near_singular_rules(transmission) -> list:
    """Rules of a regular pose whose transmission is close to singular (after every rule of an
    exact singularity, so that a pose exactly at one is called singular)."""
    dead, five, rssr = transmission
    return [
        (dead < ACTUATOR_DEAD_CENTRE_LIMIT, Status.NEAR_SINGULAR, "dead_centre"),
        (five < TRANSMISSION_ANGLE_LIMIT, Status.NEAR_SINGULAR, "five_bar_angle"),
        (rssr < TRANSMISSION_ANGLE_LIMIT, Status.NEAR_SINGULAR, "rssr_angle"),
    ]


def _margins(chain: Chain, re: Callable[[Any], Any]) -> tuple[dict, dict]:
    four, plane, rocker, lever = chain.four_bar, chain.plane, chain.rocker, chain.lever
    margins = {
        "mode": abs(re(four.mode_margin)),
        "plane": re(plane.plane_margin),
        "rssr": root_margin(re(rocker.discriminant), re(rocker.r2)),
        "five_bar": root_margin(re(lever.discriminant), re(lever.r2)),
    }
    discriminants = {"rssr": re(rocker.discriminant), "five_bar": re(lever.discriminant)}
    return margins, discriminants


def _frame(x, y, z, origin) -> np.ndarray:
    """4x4 homogeneous frames (..., 4, 4) from axis columns and origin (all (..., 3))."""
    x, y, z, origin = np.broadcast_arrays(x, y, z, origin)
    top = np.stack([x, y, z, origin], axis=-1)
    bottom = np.zeros((*top.shape[:-2], 1, 4))
    bottom[..., 0, 3] = 1.0
    return np.concatenate([top, bottom], axis=-2)


def _unit_array(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


#: The points of :data:`POINT_NAMES` that move with the proximal frame F, in the order of the
#: vectors :func:`_geometry` stacks (P10 and P11 follow from P9 and the palm).
_MOVING_POINTS: tuple[str, ...] = (
    "C", "O1", "O2", "O3", "O4", "O5", "O6", "O7", "P3", "P4", "P7", "P8", "P9", "S1", "S2", "S3",
    "S4", "tip",
)  # fmt: skip
_ALIASES = {"P1": "O1", "P2": "O1", "P5": "O6", "P6": "O6", "V1": "C"}
#: per name of POINT_NAMES, its row in the stacked points (P10, P11 appended last)
_POINT_ROWS = np.array(
    [(*_MOVING_POINTS, "P10", "P11").index(_ALIASES.get(name, name)) for name in POINT_NAMES]
)
#: the links whose frame axes come from the chain (frame F), their origin points
_AXIS_LINKS: tuple[str, ...] = (
    "proximal", "crank_1", "crank_2", "coupler", "intermediate", "distal", "cross_1", "cross_6",
    "lever", "five_bar_coupler", "rocker", "rssr_rod",
)  # fmt: skip
_AXIS_LINK_ROWS = np.array([LINK_NAMES.index(n) for n in _AXIS_LINKS])
_LINK_ORIGINS = np.array(
    [
        POINT_NAMES.index(o)
        for o in ("C", "C", "C", "P6", "O6", "O7", "P1", "P6", "P2", "P3", "P5", "P7")
    ]
)
_CONTACT_ROWS = np.array([POINT_NAMES.index(n) for n in ("S1", "S2", "S3", "S4")])


def _stack_vectors(vecs: list[Vec], shape: tuple[int, ...]) -> np.ndarray:
    """``(*shape, n, 3)`` from n component tuples (numbers or arrays broadcastable to shape)."""
    out = np.empty((*shape, len(vecs), 3))
    for i, vec in enumerate(vecs):
        out[..., i, 0] = vec[0]
        out[..., i, 1] = vec[1]
        out[..., i, 2] = vec[2]
    return out


def _link_axes(k, chain, m) -> tuple:
    """The link frames' axes in frame F, in the order of ``_AXIS_LINKS``: each an (x, y, z)
    triple of vectors (numpy arrays for ``m = NUMPY``, Python floats for ``m = PYTHON``)."""
    four, fingers, plane, rocker, lever = (
        chain.four_bar, chain.fingers, chain.plane, chain.rocker, chain.lever,
    )  # fmt: skip
    v = plane.v
    rod = loops.unit(sub(fingers.p8, rocker.p7), m)
    rod_y = loops.unit(sub(v, loops.scale(dot(v, rod), rod)), m)
    coupler5 = loops.unit(sub(rocker.p4, lever.p3), m)
    ex, ey, ez = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    return (
        (ex, ey, ez),
        loops.crank_frame(k.u2, four.u3, k.alpha),
        loops.crank_frame(k.u5, four.u4, k.alpha),
        (four.x_c, four.y_c, four.z_c),
        (fingers.n_int, four.y_c, fingers.e_int),
        (fingers.n_d, four.y_c, fingers.e_d),
        (cross(v, k.c_hat1), v, k.c_hat1),
        (cross(v, four.z_c), v, four.z_c),
        (lever.e3, v, cross(lever.e3, v)),
        (coupler5, v, cross(coupler5, v)),
        (rocker.e7, v, cross(rocker.e7, v)),
        (rod, rod_y, cross(rod, rod_y)),
    )


def _geometry(model: FingerModel, q, th1, th2, th6, th7) -> FingerGeometry:
    p, k = model.params, model.constants
    shape = q.shape[:-1]
    chain = model._chain(th1, th2, th6, th7, NUMPY)
    four, fingers, plane, rocker, lever = (
        chain.four_bar, chain.fingers, chain.plane, chain.rocker, chain.lever,
    )  # fmt: skip

    # Every vector of frame F the geometry needs, stacked once: the moving points, the contact
    # normals and the link frames' axes; then turned to B in one product (by theta1 - home
    # about the O1 axis, +y through P1).
    v = plane.v
    axes = _link_axes(k, chain, NUMPY)
    ey = (0.0, 1.0, 0.0)
    n1, n2 = loops.crank_normals(four, k)
    p1 = k.p1
    moving = {
        "C": (0.0, 0.0, 0.0), "O1": p1, "O2": loops.scale(k.radius, k.u2), "O3": four.o3,
        "O4": four.o4, "O5": loops.scale(k.radius, k.u5), "O6": four.p6, "O7": fingers.o7,
        "P3": lever.p3, "P4": rocker.p4, "P7": rocker.p7, "P8": fingers.p8, "P9": lever.p9,
        "S1": chain.s1, "S2": chain.s2, "S3": fingers.s3, "S4": fingers.s4, "tip": fingers.tip,
    }  # fmt: skip
    count = len(_MOVING_POINTS)
    vecs = [sub(moving[name], p1) for name in _MOVING_POINTS]
    vecs += [n1, n2, fingers.n_int, fingers.n_d]
    vecs += [axis for triad in axes for axis in triad]
    stacked = _stack_vectors(vecs, shape)  # (..., m, 3) in F (points relative to P1)
    delta = np.asarray(th1 - k.theta1_home)[..., None]
    cd, sd = np.cos(delta), np.sin(delta)
    x, z = stacked[..., 0], stacked[..., 2]
    turned = np.empty_like(stacked)
    turned[..., 0] = cd * x + sd * z
    turned[..., 1] = stacked[..., 1]
    turned[..., 2] = -sd * x + cd * z
    turned[..., :count, :] += np.array(p1)

    p11_b = np.broadcast_to(np.array(k.p11), (*shape, 3))
    p9_b = turned[..., _MOVING_POINTS.index("P9"), :]
    extra = np.stack(np.broadcast_arrays(0.5 * (p9_b + p11_b), p11_b), axis=-2)
    all_points = np.concatenate([turned[..., :count, :], extra], axis=-2)
    points = all_points[..., _POINT_ROWS, :]
    normals = turned[..., count : count + 4, :]
    contact_points = points[..., _CONTACT_ROWS, :]

    # Link frames: axes as columns (turned to B), origins from the base-frame points.
    frames = np.zeros((*shape, len(LINK_NAMES), 4, 4))
    frames[..., 3, 3] = 1.0
    link_axes = turned[..., count + 4 :, :].reshape(*shape, len(_AXIS_LINKS), 3, 3)
    frames[..., _AXIS_LINK_ROWS, :3, :3] = np.swapaxes(link_axes, -1, -2)
    frames[..., _AXIS_LINK_ROWS, :3, 3:] = points[..., _LINK_ORIGINS, :, None]
    frames[..., LINK_NAMES.index("palm"), :3, :3] = np.eye(3)
    act = p9_b - p11_b
    act = act / np.sqrt(np.sum(act * act, axis=-1, keepdims=True))
    act_y = np.array([0.0, 1.0, 0.0]) - act[..., 1:2] * act
    act_y = act_y / np.sqrt(np.sum(act_y * act_y, axis=-1, keepdims=True))
    ax, ay, az = act[..., 0], act[..., 1], act[..., 2]
    bx, by, bz = act_y[..., 0], act_y[..., 1], act_y[..., 2]
    act_z = np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)
    for name, sign, origin in (("actuator_cylinder", 1.0, p11_b), ("actuator_rod", -1.0, p9_b)):
        frame = frames[..., LINK_NAMES.index(name), :, :]
        frame[..., :3, 0] = sign * act
        frame[..., :3, 1] = act_y
        frame[..., :3, 2] = sign * act_z
        frame[..., :3, 3] = origin

    u4_r2 = loops.as_array(
        (dot(four.u4, k.x2), dot(four.u4, k.y2), dot(four.u4, k.z2)), np.shape(th2)
    )
    c_hat6 = four.z_c
    normal = cross(four.p6, k.p1)
    angles = {
        "theta3": _theta3_from_u4(np.asarray(th2), p.alpha, u4_r2),
        "theta5": _theta5(p.eta, u4_r2),
        "psi1": np.arctan2(dot(cross(ey, v), k.c_hat1), dot(ey, v)),
        "psi6": np.arctan2(dot(cross(four.y_c, v), c_hat6), dot(four.y_c, v)),
        "v1": np.pi - np.arctan2(np.sqrt(dot(normal, normal)), dot(k.p1, four.p6)),
        "psi2": np.arctan2(dot(lever.e3, plane.w1), dot(lever.e3, k.c_hat1)),
        "psi5": np.arctan2(dot(rocker.e7, plane.w6), dot(rocker.e7, c_hat6)),
    }
    angles = {n: _read_only(np.broadcast_to(a, shape)) for n, a in angles.items()}

    margins, discriminants = _margins(chain, np.real)
    margins = {n: np.broadcast_to(a, shape) for n, a in margins.items()}
    discriminants = {n: np.broadcast_to(a, shape) for n, a in discriminants.items()}
    dead, five, rssr = (np.broadcast_to(a, shape) for a in _transmission(chain, k, NUMPY))
    status, reason = _apply_rules(
        shape, _geometry_rules(np.broadcast_to(th2, shape), margins, discriminants)
        + _near_singular_rules((dead, five, rssr)),
    )  # fmt: skip
    d0 = np.broadcast_to(chain.d0, shape)
    residuals = _residuals(points, frames, d0, p, k)
    max_residual = np.max(np.stack(list(residuals.values()), axis=-1), axis=-1)
    return FingerGeometry(
        q=_read_only(q), points=_read_only(points), contact_points=_read_only(contact_points),
        contact_directions=_read_only(normals), link_frames=_read_only(frames),
        fingertip=_read_only(points[..., POINT_NAMES.index("tip"), :]), d0=_read_only(d0),
        passive_angles=angles,
        transmission=Transmission(_read_only(dead), _read_only(five), _read_only(rssr)),
        loop_residuals={n: _read_only(v) for n, v in residuals.items()},
        max_residual=_read_only(max_residual),
        margins={n: _read_only(v) for n, v in margins.items()},
        status=_read_only(status), reason=_read_only(np.asarray(reason).astype(str)),
    )  # fmt: skip


def _theta5(eta: float, u4: np.ndarray) -> np.ndarray:
    """theta5 (:func:`kinematics.spherical_4r._theta5_from_u4`) with the ground's directions
    u2 = (0, 0, -1), u5 = (0, sin eta, -cos eta) of frame R2 written out."""
    s, c = math.sin(eta), math.cos(eta)
    # w2: u2 without its u5 component, unit; w4 likewise for u4
    w2 = np.array([0.0, -c * s, -1.0 + c * c])
    w2 = w2 / math.sqrt(float(w2 @ w2))
    along = s * u4[..., 1] - c * u4[..., 2]
    w4y = u4[..., 1] - along * s
    w4z = u4[..., 2] + along * c
    w4x = u4[..., 0]
    # (w2 x w4) . u5 and w4 . w2
    cy = w2[2] * w4x
    cz = -w2[1] * w4x
    return np.arctan2(cy * s - cz * c, w4y * w2[1] + w4z * w2[2])


#: The closures :func:`_residuals` re-checks, per loop: distances |a b| - length (a length
#: names a design field, R the sphere's radius, 2rho the eta-chord, d0 the actuator length, 0 a
#: coincidence) and plane offsets (a - origin) . normal (v the five-bar plane's normal, y the
#: coupler's axis y_c, o1 the O1 axis).
_RESIDUAL_DISTANCES: tuple[tuple[str, str, str, object], ...] = (
    ("sphere", "O2", "C", "R"), ("sphere", "O3", "C", "R"), ("sphere", "O4", "C", "R"),
    ("sphere", "O5", "C", "R"),
    ("spherical_4r", "O2", "O3", "l1"), ("spherical_4r", "O4", "O5", "l1"),
    ("spherical_4r", "O3", "O4", "2rho"), ("spherical_4r", "O2", "O5", "2rho"),
    ("five_bar", "P2", "P3", "a1"), ("five_bar", "P3", "P4", "b1"),
    ("five_bar", "P5", "P4", "c1"), ("five_bar", "P1", "P2", 0),
    ("rssr", "P5", "P7", "a2"), ("rssr", "P7", "P8", "b2"), ("rssr", "O7", "P8", "c2"),
    ("phalanges", "O6", "O7", "l2"), ("phalanges", "O7", "tip", "l3"),
    ("phalanges", "O6", "P5", 0), ("phalanges", "O6", "P6", 0),
    ("actuator", "O1", "P9", "a0"), ("actuator", "O1", "P11", "c0"),
    ("actuator", "P9", "P11", "d0"),
    ("joints", "P1", "O1", 0),
)  # fmt: skip
_RESIDUAL_PLANES: tuple[tuple[str, str, str, str], ...] = (
    ("five_bar", "P3", "C", "v"), ("five_bar", "P4", "C", "v"), ("five_bar", "P1", "C", "v"),
    ("five_bar", "P6", "C", "v"), ("rssr", "P7", "C", "v"), ("rssr", "P8", "O6", "y"),
    ("phalanges", "O7", "O6", "y"), ("phalanges", "tip", "O6", "y"),
    ("actuator", "P11", "O1", "o1"), ("actuator", "C", "O1", "o1"),
    ("joints", "O5", "O2", "o1"),  # minus 2 rho: O2 and O5 on the O1 axis, 2 rho apart
)  # fmt: skip
_RESIDUAL_GROUPS = ("sphere", "spherical_4r", "five_bar", "rssr", "phalanges", "actuator", "joints")
#: |P6 O3| = |P6 O4| (spherical 4R) and the midpoints (O2 + O5)/2 = P1, (O3 + O4)/2 = P6
#: (joints) are appended to the distances as extra columns
_EXTRA_PAIRS = (("P6", "O3"), ("P6", "O4"))


def _index(names) -> np.ndarray:
    return np.array([POINT_NAMES.index(n) for n in names])


_RD_A = _index([a for _, a, _, _ in _RESIDUAL_DISTANCES] + [a for a, _ in _EXTRA_PAIRS])
_RD_B = _index([b for _, _, b, _ in _RESIDUAL_DISTANCES] + [b for _, b in _EXTRA_PAIRS])
_RP_A = _index([a for _, a, _, _ in _RESIDUAL_PLANES])
_RP_O = _index([o for _, _, o, _ in _RESIDUAL_PLANES])
_RP_NORMAL = np.array([("v", "y", "o1").index(n) for *_rest, n in _RESIDUAL_PLANES])
_MID_A = _index(("O2", "O3"))
_MID_B = _index(("O5", "O4"))
_MID_AT = _index(("P1", "P6"))


def _group_order() -> tuple[np.ndarray, np.ndarray]:
    """Columns of :func:`_residuals`'s terms (distances, plane offsets, |P6 O3| - |P6 O4|, the
    two midpoints) sorted by loop, and where each loop starts (for ``np.maximum.reduceat``)."""
    groups = [r[0] for r in _RESIDUAL_DISTANCES] + [r[0] for r in _RESIDUAL_PLANES]
    groups += ["spherical_4r", "joints", "joints"]
    order = sorted(range(len(groups)), key=lambda i: _RESIDUAL_GROUPS.index(groups[i]))
    ordered = [groups[i] for i in order]
    return np.array(order), np.array([ordered.index(g) for g in _RESIDUAL_GROUPS])


_RESIDUAL_ORDER, _RESIDUAL_STARTS = _group_order()


def _residuals(pts: np.ndarray, frames: np.ndarray, d0: np.ndarray, params, k) -> dict:
    """Largest closure violation per loop, mm, recomputed from the named points (the table
    above: every distance, plane offset and midpoint in one product each)."""
    rho = k.half_eta_chord
    named = {"R": k.radius, "2rho": 2.0 * rho, 0: 0.0, "d0": 0.0}
    expected = [named[n] if n in named else getattr(params, n) for *_r, n in _RESIDUAL_DISTANCES]
    n = len(_RESIDUAL_DISTANCES)
    diff = pts[..., _RD_A, :] - pts[..., _RD_B, :]
    dist = np.sqrt(np.sum(diff * diff, axis=-1))
    normals = frames[..., :3, 1][..., _RESIDUAL_NORMAL_LINKS, :]  # v, y_c, the O1 axis
    offsets = np.sum((pts[..., _RP_A, :] - pts[..., _RP_O, :]) * normals[..., _RP_NORMAL, :], -1)
    mid = 0.5 * (pts[..., _MID_A, :] + pts[..., _MID_B, :]) - pts[..., _MID_AT, :]
    terms = np.concatenate(
        [dist[..., :n] - np.array(expected), offsets,
         (dist[..., n] - dist[..., n + 1])[..., None], np.sqrt(np.sum(mid * mid, axis=-1))],
        axis=-1,
    )  # fmt: skip
    terms[..., _D0_COLUMN] -= d0
    terms[..., n + len(_RESIDUAL_PLANES) - 1] -= 2.0 * rho  # (O5 - O2) . e_O1 = 2 rho
    worst = np.maximum.reduceat(np.abs(terms[..., _RESIDUAL_ORDER]), _RESIDUAL_STARTS, axis=-1)
    return {group: worst[..., i] for i, group in enumerate(_RESIDUAL_GROUPS)}


_D0_COLUMN = [r[3] for r in _RESIDUAL_DISTANCES].index("d0")
_RESIDUAL_NORMAL_LINKS = np.array([LINK_NAMES.index(n) for n in ("lever", "coupler", "proximal")])


#: Batches of at most this many poses are evaluated pose by pose in Python numbers (the
#: app's three fingers, a solver's one pose): numpy's per-call overhead would dominate there.
#: The two paths give the same numbers to rounding (tested).
SMALL_BATCH: int = 8


def _geometry_one(model: FingerModel, t1: float, t2: float, t6: float, t7: float):
    """Every output of :func:`_geometry` at one pose, in Python numbers: (a flat list of the
    floats in the order :func:`_geometry_small` reads them, status, reason). The same
    construction as :func:`_geometry`, vector by vector."""
    p, k = model.params, model.constants
    m = PYTHON
    chain = model._chain(t1, t2, t6, t7, m)
    four, fingers, plane, rocker, lever = (
        chain.four_bar, chain.fingers, chain.plane, chain.rocker, chain.lever,
    )  # fmt: skip
    v = plane.v
    axes = _link_axes(k, chain, m)
    ey = (0.0, 1.0, 0.0)
    n1, n2 = loops.crank_normals(four, k)
    px, py, pz = k.p1
    delta = t1 - k.theta1_home
    cd, sd = math.cos(delta), math.sin(delta)
    named = {}
    for name, (x, y, z) in zip(_MOVING_POINTS, (
        (0.0, 0.0, 0.0), k.p1, loops.scale(k.radius, k.u2), four.o3, four.o4,
        loops.scale(k.radius, k.u5), four.p6, fingers.o7, lever.p3, rocker.p4, rocker.p7,
        fingers.p8, lever.p9, chain.s1, chain.s2, fingers.s3, fingers.s4, fingers.tip,
    ), strict=True):  # fmt: skip
        rx, ry, rz = x - px, y - py, z - pz
        named[name] = (cd * rx + sd * rz + px, ry + py, -sd * rx + cd * rz + pz)
    p9, p11 = named["P9"], k.p11
    named["P10"] = (0.5 * (p9[0] + p11[0]), 0.5 * (p9[1] + p11[1]), 0.5 * (p9[2] + p11[2]))
    named["P11"] = p11
    points = [named[name] for name in _POINT_SOURCES]
    out = [c for point in points for c in point]
    for x, y, z in (n1, n2, fingers.n_int, fingers.n_d):
        out += (cd * x + sd * z, y, -sd * x + cd * z)

    frames: list = [None] * len(LINK_NAMES)
    for row, triad, origin in zip(_AXIS_LINK_ROWS_LIST, axes, _LINK_ORIGINS_LIST, strict=True):
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = triad
        o = points[origin]
        frames[row] = (
            cd * ax + sd * az, cd * bx + sd * bz, cd * cx + sd * cz, o[0],
            ay, by, cy, o[1],
            -sd * ax + cd * az, -sd * bx + cd * bz, -sd * cx + cd * cz, o[2],
        )  # fmt: skip
    frames[_PALM_ROW] = (1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0)
    act = loops.unit(sub(p9, p11), m)
    act_y = loops.unit((-act[1] * act[0], 1.0 - act[1] * act[1], -act[1] * act[2]), m)
    act_z = cross(act, act_y)
    for row, sign, o in ((_CYLINDER_ROW, 1.0, p11), (_ROD_ROW, -1.0, p9)):
        frames[row] = tuple(
            c for i in range(3) for c in (sign * act[i], act_y[i], sign * act_z[i], o[i])
        )
    for frame in frames:
        out += frame
        out += (0.0, 0.0, 0.0, 1.0)

    u4 = four.u4
    ux, uy, uz = dot(u4, k.x2), dot(u4, k.y2), dot(u4, k.z2)
    s2, c2 = math.sin(t2), math.cos(t2)
    sa, ca = math.sin(p.alpha), math.cos(p.alpha)
    c_hat6 = four.z_c
    normal = cross(four.p6, k.p1)
    atan2 = math.atan2
    margins, discriminants = _margins(chain, _real_part)
    transmission = _transmission(chain, k, m)
    out += (
        chain.d0,
        atan2(-(c2 * ux + s2 * uy), ca * (-s2 * ux + c2 * uy) + sa * uz),  # theta3
        _theta5_one(p.eta, ux, uy, uz),
        atan2(dot(cross(ey, v), k.c_hat1), dot(ey, v)),  # psi1
        atan2(dot(cross(four.y_c, v), c_hat6), dot(four.y_c, v)),  # psi6
        math.pi - atan2(math.sqrt(dot(normal, normal)), dot(k.p1, four.p6)),  # v1
        atan2(dot(lever.e3, plane.w1), dot(lever.e3, k.c_hat1)),  # psi2
        atan2(dot(rocker.e7, plane.w6), dot(rocker.e7, c_hat6)),  # psi5
        *(margins[n] for n in _MARGIN_NAMES), *transmission,
        *_residuals_one(points, frames, chain.d0, p, k),
    )  # fmt: skip
    status, reason = _apply_rules(
        (), _geometry_rules(t2, margins, discriminants) + _near_singular_rules(transmission)
    )
    return out, status.item(), reason.item()


_ANGLE_NAMES = ("theta3", "theta5", "psi1", "psi6", "v1", "psi2", "psi5")
_MARGIN_NAMES = ("mode", "plane", "rssr", "five_bar")
_POINT_SOURCES = tuple(_ALIASES.get(name, name) for name in POINT_NAMES)
_AXIS_LINK_ROWS_LIST = _AXIS_LINK_ROWS.tolist()
_LINK_ORIGINS_LIST = _LINK_ORIGINS.tolist()
_PALM_ROW = LINK_NAMES.index("palm")
_CYLINDER_ROW = LINK_NAMES.index("actuator_cylinder")
_ROD_ROW = LINK_NAMES.index("actuator_rod")


def _theta5_one(eta: float, ux: float, uy: float, uz: float) -> float:
    """:func:`_theta5` at one pose, in Python numbers."""
    s, c = math.sin(eta), math.cos(eta)
    w2y, w2z = -c * s, -1.0 + c * c
    norm = math.sqrt(w2y * w2y + w2z * w2z)
    w2y, w2z = w2y / norm, w2z / norm
    along = s * uy - c * uz
    w4y, w4z = uy - along * s, uz + along * c
    return math.atan2(w2z * ux * s + w2y * ux * c, w4y * w2y + w4z * w2z)


def _residuals_one(points: list, frames: list, d0: float, params, k) -> list[float]:
    """:func:`_residuals` at one pose, in Python numbers (the same table; ``frames`` rows of
    12 numbers, the 3 x 4 top of each frame): the largest violation per loop, in the order of
    :data:`_RESIDUAL_GROUPS`."""
    rho = k.half_eta_chord
    named = {"R": k.radius, "2rho": 2.0 * rho, 0: 0.0, "d0": d0}
    sqrt = math.sqrt

    def dist(a: int, b: int) -> float:
        pa, pb = points[a], points[b]
        x, y, z = pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]
        return sqrt(x * x + y * y + z * z)

    normals = [(frames[link][1], frames[link][5], frames[link][9]) for link in _NORMAL_LINKS]
    terms: dict[str, list[float]] = {group: [] for group in _RESIDUAL_GROUPS}
    for group, a, b, length in _RD_LIST:
        value = named[length] if length in named else getattr(params, length)
        terms[group].append(abs(dist(a, b) - value))
    for group, a, o, n, shift in _RP_LIST:
        pa, po, nv = points[a], points[o], normals[n]
        offset = (pa[0] - po[0]) * nv[0] + (pa[1] - po[1]) * nv[1] + (pa[2] - po[2]) * nv[2]
        terms[group].append(abs(offset - shift * rho))
    a3, b3, a4, b4 = _P6_PAIRS
    terms["spherical_4r"].append(abs(dist(a3, b3) - dist(a4, b4)))
    for a, b, at in _MID_LIST:
        pa, pb, pt = points[a], points[b], points[at]
        x, y, z = (0.5 * (pa[i] + pb[i]) - pt[i] for i in range(3))
        terms["joints"].append(sqrt(x * x + y * y + z * z))
    return [max(terms[group]) for group in _RESIDUAL_GROUPS]


_RD_LIST = [
    (r[0], int(a), int(b), r[3]) for r, a, b in zip(_RESIDUAL_DISTANCES, _RD_A, _RD_B, strict=False)
]
#: plane offsets at one pose: (loop, point, origin, normal, multiple of rho to subtract)
_RP_LIST = [
    (r[0], int(a), int(o), int(n), 2.0 if r == ("joints", "O5", "O2", "o1") else 0.0)
    for r, a, o, n in zip(_RESIDUAL_PLANES, _RP_A, _RP_O, _RP_NORMAL, strict=True)
]
_P6_PAIRS = tuple(int(x) for x in (_RD_A[-2], _RD_B[-2], _RD_A[-1], _RD_B[-1]))
_MID_LIST = [tuple(int(x) for x in t) for t in zip(_MID_A, _MID_B, _MID_AT, strict=True)]
_NORMAL_LINKS = _RESIDUAL_NORMAL_LINKS.tolist()


def _geometry_small(model: FingerModel, q: np.ndarray) -> FingerGeometry:
    """:func:`_geometry` for a small batch, pose by pose in Python numbers."""
    shape = q.shape[:-1]
    ones = [_geometry_one(model, *row) for row in q.reshape(-1, 4).tolist()]
    flat = np.array([one[0] for one in ones]).T.copy()  # (floats, poses): each field a view
    flat.setflags(write=False)  # the fields are read-only views of it
    n_points, n_links = len(POINT_NAMES), len(LINK_NAMES)
    offset = 0

    def take(count: int, tail: tuple[int, ...] = ()) -> np.ndarray:
        nonlocal offset
        block = flat[offset : offset + count]
        offset += count
        if count == 1:
            return block[0].reshape(shape)
        return np.moveaxis(block, 0, -1).reshape((*shape, *tail))

    points = take(3 * n_points, (n_points, 3))
    normals = take(12, (4, 3))
    frames = take(16 * n_links, (n_links, 4, 4))
    d0 = take(1)
    angles = {name: take(1) for name in _ANGLE_NAMES}
    margins = {name: take(1) for name in _MARGIN_NAMES}
    transmission = Transmission(take(1), take(1), take(1))
    residuals = {name: take(1) for name in _RESIDUAL_GROUPS}
    status = np.array([one[1] for one in ones], dtype="<U20").reshape(shape)
    reason = np.array([one[2] for one in ones], dtype=object).reshape(shape)
    return FingerGeometry(
        q=_read_only(q), points=_read_only(points),
        contact_points=_read_only(points[..., _CONTACT_ROWS, :]),
        contact_directions=_read_only(normals),
        link_frames=_read_only(frames),
        fingertip=_read_only(points[..., POINT_NAMES.index("tip"), :]),
        d0=d0, passive_angles=angles, transmission=transmission, loop_residuals=residuals,
        max_residual=_read_only(np.max(np.stack(list(residuals.values()), axis=-1), axis=-1)),
        margins=margins, status=_read_only(status), reason=_read_only(reason.astype(str)),
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Kinetostatics (complex step on the closed loops)
# --------------------------------------------------------------------------------------------


def _contacts(chain: Chain) -> tuple[Vec, Vec, Vec, Vec]:
    return chain.s1, chain.s2, chain.fingers.s3, chain.fingers.s4


def _kinetostatics(model: FingerModel, th1, th2, th6, th7) -> _Kinetostatics:
    """J and grad d0 at broadcastable real joint angles (rad), exact (complex step).

    J and d0 are invariant under the rigid turn about O1 that maps F to B, so everything is
    computed in F; the theta1 column is analytic, dS_i/dtheta1 = e_y x (S_i - P1) and
    dd0/dtheta1 = (P9 - P11) . (e_y x (P9 - P1)) / d0; the theta2, theta6, theta7 columns are the
    imaginary parts of perturbed evaluations: for one pose, three evaluations with Python complex
    numbers (the last two reuse the theta2-only loops of a real one); for a batch, one numpy
    evaluation with a trailing axis of three perturbations, each loop on the smallest batch it
    depends on.
    """
    k = model.constants
    if np.ndim(th1) == np.ndim(th2) == np.ndim(th6) == np.ndim(th7) == 0:
        t2 = float(th2)
        chains = _perturbed_chains_one(model, float(th1), t2, float(th6), float(th7))
        real = _real_parts(chains[0], _real_part)
        rows, grad = _jacobian_rows(
            real, k, _imaginary_over_step, [_contacts(c) for c in chains],
            [c.d0 for c in chains],
        )  # fmt: skip
        margins, discriminants = _margins(chains[0], _real_part)
        transmission = Transmission(*(np.float64(a) for a in _transmission(real, k, PYTHON)))
        status, reason = _apply_rules((), _geometry_rules(t2, margins, discriminants))
        return _Kinetostatics(
            np.array(rows), np.array(real.d0), np.array(grad), transmission, status, reason
        )
    chain = _perturbed_chain_batch(model, th1, th2, th6, th7)
    real = _real_parts(chain, _batch_real)
    rows, grad = _jacobian_rows(real, k, _batch_imaginary, [_contacts(chain)] * 3, [chain.d0] * 3)
    shape = np.broadcast_shapes(np.shape(th1), np.shape(th2), np.shape(th6), np.shape(th7))
    jacobian = np.stack(
        [np.stack([np.broadcast_to(e, shape) for e in row], axis=-1) for row in rows], axis=-2
    )
    gradient = np.stack([np.broadcast_to(g, shape) for g in grad], axis=-1)
    margins, discriminants = _margins(chain, _batch_real)
    margins = {n: np.broadcast_to(a, shape) for n, a in margins.items()}
    discriminants = {n: np.broadcast_to(a, shape) for n, a in discriminants.items()}
    transmission = tuple(np.broadcast_to(a, shape) for a in _transmission(real, k, NUMPY))
    status, reason = _apply_rules(
        shape, _geometry_rules(np.broadcast_to(th2, shape), margins, discriminants)
    )
    return _Kinetostatics(
        jacobian, np.broadcast_to(real.d0, shape), gradient, Transmission(*transmission), status,
        reason,
    )  # fmt: skip


def _real_part(x: complex) -> float:
    return x.real


def _imaginary_over_step(_j: int, x: complex) -> float:
    return x.imag * _INVERSE_STEP


_INVERSE_STEP = 1.0 / COMPLEX_STEP


def _perturbed_chains_one(model: FingerModel, t1: float, t2: float, t6: float, t7: float):
    """Three evaluations with Python complex numbers, theta2, theta6, theta7 perturbed by i h
    in turn (the last two reuse the theta1/theta2-only loops, evaluated once in real numbers)."""
    k, h = model.constants, COMPLEX_STEP
    shared = loops.theta1_theta2_part(t1, t2, model.params, k, PYTHON)
    return (
        model._chain(t1, t2 + 1j * h, t6, t7, PYTHON_COMPLEX),
        model._chain(t1, t2, t6 + 1j * h, t7, PYTHON_COMPLEX, shared),
        model._chain(t1, t2, t6, t7 + 1j * h, PYTHON_COMPLEX, shared),
    )


def _perturbed_chain_batch(model: FingerModel, th1, th2, th6, th7) -> Chain:
    """One numpy evaluation with a trailing axis of three perturbations (theta2, theta6,
    theta7), each loop on the smallest batch it depends on."""
    pert = 1j * COMPLEX_STEP * np.eye(3)
    return model._chain(
        np.asarray(th1, dtype=float)[..., None], np.asarray(th2, dtype=float)[..., None]
        + pert[0], np.asarray(th6, dtype=float)[..., None] + pert[1],
        np.asarray(th7, dtype=float)[..., None] + pert[2], NUMPY_COMPLEX,
    )  # fmt: skip


def _batch_real(x: Any) -> Any:
    return np.real(x[..., 0]) if np.ndim(x) else np.real(x)


def _batch_imaginary(j: int, x: Any) -> Any:
    return np.imag(x[..., j]) * _INVERSE_STEP if np.ndim(x) else 0.0


def _point_motion_one(model: FingerModel, q, names) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Points (n, 3) and Jacobians (n, 3, 4) at one pose, in Python numbers (the fast path)."""
    k = model.constants
    t1, t2, t6, t7 = (float(x) for x in q)
    chains = _perturbed_chains_one(model, t1, t2, t6, t7)
    delta = t1 - k.theta1_home
    cd, sd = math.cos(delta), math.sin(delta)
    p1x, _, p1z = k.p1
    inv = _INVERSE_STEP
    points, jacobians = [], []
    for name in names:
        if name == "P11":
            points.append(k.p11)
            jacobians.append(((0.0,) * 4,) * 3)
            continue
        source = "P9" if name == "P10" else name
        vecs = [_named_in_f(chain, k, source) for chain in chains]
        x, y, z = (c.real for c in vecs[0])
        rx, rz = x - p1x, z - p1z
        bx, bz = cd * rx + sd * rz, -sd * rx + cd * rz  # relative to P1, in B
        turn1 = (bz, 0.0, -bx)  # column theta1: e_y x (x - P1)
        cols = []
        for vec in vecs:
            dx, dy, dz = (c.imag * inv for c in vec)
            cols.append((cd * dx + sd * dz, dy, -sd * dx + cd * dz))
        jac = tuple((turn1[i], cols[0][i], cols[1][i], cols[2][i]) for i in range(3))
        point = (bx + p1x, y, bz + p1z)
        if name == "P10":
            point = tuple(0.5 * (a + b) for a, b in zip(point, k.p11, strict=True))
            jac = tuple(tuple(0.5 * v for v in row) for row in jac)
        points.append(point)
        jacobians.append(jac)
    return np.array(points), np.array(jacobians), chains


def _point_motion_batch(model: FingerModel, chains, shape, th1, names):
    """Points (..., n, 3) and Jacobians (..., n, 3, 4) of a batch (numpy)."""
    k = model.constants
    re, im = _batch_real, _batch_imaginary
    delta = np.asarray(th1, dtype=float) - k.theta1_home
    cd, sd = np.cos(delta), np.sin(delta)
    p1 = np.array(k.p1)

    def turn(v: np.ndarray) -> np.ndarray:  # R_y(delta) applied to (..., 3)
        x, y, z = v[..., 0], v[..., 1], v[..., 2]
        return np.stack(np.broadcast_arrays(cd * x + sd * z, y, -sd * x + cd * z), axis=-1)

    points, jacobians = [], []
    for name in names:
        if name in ("P11", "P10"):
            fixed = np.broadcast_to(np.array(k.p11), (*shape, 3))
            if name == "P11":
                points.append(fixed)
                jacobians.append(np.zeros((*shape, 3, 4)))
                continue
        source = "P9" if name == "P10" else name
        value = _named_in_f(chains[0], k, source)
        real = np.stack(np.broadcast_arrays(*(np.asarray(re(c), dtype=float) for c in value)), -1)
        columns = []
        for j in range(3):
            vec = _named_in_f(chains[j], k, source)
            columns.append(np.stack(np.broadcast_arrays(*(np.asarray(im(j, c)) for c in vec)), -1))
        base = turn(np.broadcast_to(real, (*shape, 3)) - p1) + p1
        rotated = [turn(np.broadcast_to(c, (*shape, 3))) for c in columns]
        col1 = np.stack(np.broadcast_arrays(base[..., 2] - p1[2], 0.0 * base[..., 1],
                                            -(base[..., 0] - p1[0])), -1)  # fmt: skip
        jac = np.stack([col1, *rotated], axis=-1)
        if name == "P10":
            base, jac = 0.5 * (base + fixed), 0.5 * jac
        points.append(base)
        jacobians.append(jac)
    return np.stack(points, axis=-2), np.stack(jacobians, axis=-3)


def _point_motion(model: FingerModel, q, th1, th2, th6, th7, names) -> PointMotion:
    k = model.constants
    shape = q.shape[:-1]
    one = shape == ()
    if one:
        point_array, jacobian_array, chains = _point_motion_one(model, q, names)
        re, im = _real_part, _imaginary_over_step
    else:
        chains = (_perturbed_chain_batch(model, th1, th2, th6, th7),) * 3
        re, im = _batch_real, _batch_imaginary
        point_array, jacobian_array = _point_motion_batch(model, chains, shape, th1, names)
    real = _real_parts(chains[0], re)
    _, grad = _jacobian_rows(real, k, im, [_contacts(c) for c in chains], [c.d0 for c in chains])
    margins, discriminants = _margins(chains[0], re)
    transmission = _transmission(real, k, PYTHON if one else NUMPY)
    if not one:
        margins = {n: np.broadcast_to(a, shape) for n, a in margins.items()}
        discriminants = {n: np.broadcast_to(a, shape) for n, a in discriminants.items()}
        transmission = tuple(np.broadcast_to(a, shape) for a in transmission)
    status, reason = _apply_rules(
        shape,
        _geometry_rules(float(th2) if one else np.broadcast_to(th2, shape), margins,
                        discriminants) + _near_singular_rules(transmission),
    )  # fmt: skip
    gradient = np.stack([np.broadcast_to(g, shape) for g in grad], axis=-1)
    return PointMotion(
        q=_read_only(q), names=names, points=_read_only(point_array),
        jacobians=_read_only(jacobian_array),
        d0=_read_only(np.broadcast_to(real.d0, shape)), d0_gradient=_read_only(gradient),
        status=_read_only(status), reason=_read_only(np.asarray(reason).astype(str)),
    )  # fmt: skip


def _jacobian_rows(real: Chain, k: loops.FingerConstants, im, contacts, d0s):
    """Rows of J and grad d0 from a real chain and the perturbed contacts and d0 (``im(j, x)``:
    the derivative carried by ``x`` of perturbation j = theta2, theta6, theta7)."""
    n1, n2 = loops.crank_normals(real.four_bar, k)
    normals = (n1, n2, real.fingers.n_int, real.fingers.n_d)
    p1 = k.p1
    rows = []
    for i, (n, s_real) in enumerate(zip(normals, _contacts(real), strict=True)):
        rel = sub(s_real, p1)
        row = [n[0] * rel[2] - n[2] * rel[0]]  # n . (e_y x (S - P1))
        for j in range(3):
            s = contacts[j][i]
            row.append(n[0] * im(j, s[0]) + n[1] * im(j, s[1]) + n[2] * im(j, s[2]))
        rows.append(row)
    diff = sub(real.lever.p9, real.p11_f)
    rel9 = sub(real.lever.p9, p1)
    grad = [(diff[0] * rel9[2] - diff[2] * rel9[0]) / real.d0]
    grad += [im(j, d0s[j]) for j in range(3)]
    return rows, grad


def _real_parts(chain: Chain, re) -> Chain:
    """The real parts (values at q) of the chain pieces that J, grad d0 and the transmission
    angles read, from a batch evaluation with a trailing perturbation axis."""

    def vec(v: Vec) -> Vec:
        return (re(v[0]), re(v[1]), re(v[2]))

    four, fingers, plane, rocker, lever = (
        chain.four_bar, chain.fingers, chain.plane, chain.rocker, chain.lever,
    )  # fmt: skip
    return Chain(
        four_bar=loops.SphericalFourBar(
            None, None, vec(four.u3), vec(four.u4), vec(four.p6), None, vec(four.y_c), None, None
        ),
        fingers=loops.Phalanges(
            None, vec(fingers.n_int), None, vec(fingers.n_d), vec(fingers.o7), vec(fingers.p8),
            vec(fingers.s3), vec(fingers.s4), None,
        ),
        plane=loops.FiveBarPlane(vec(plane.v), None, None, None),
        rocker=loops.Rssr(None, vec(rocker.p7), vec(rocker.p4), None, None),
        lever=loops.FiveBar(None, vec(lever.p3), vec(lever.p9), None, None),
        s1=vec(chain.s1), s2=vec(chain.s2), p11_f=vec(chain.p11_f), d0=re(chain.d0),
    )  # fmt: skip


def _force_rules(finite, d0, condition, g1, transmission: Transmission, amplification) -> list:
    """The status rules of the forces (after the geometry's): exact singularities first."""
    return [
        (np.logical_not(finite), Status.SINGULAR, "finite"),
        (np.logical_not(d0 >= ACTUATOR_TOLERANCE), Status.SINGULAR, "actuator"),
        (np.logical_not(condition <= CONDITION_LIMIT), Status.SINGULAR, "J"),
        (np.abs(g1) < TRANSMISSION_TOLERANCE, Status.SINGULAR, "T"),
        *_near_singular_rules(
            (transmission.actuator_dead_centre, transmission.five_bar, transmission.rssr)
        ),
        (amplification > FORCE_AMPLIFICATION_LIMIT, Status.NEAR_SINGULAR, "amplification"),
    ]


def _forces(q: np.ndarray, der: _Kinetostatics, f10: float) -> ContactForces:
    """Solve J^T f = tau at every pose, with the status of the forces."""
    shape = der.jacobian.shape[:-2]
    scale = abs(f10) if f10 != 0.0 else 1.0
    if shape == ():  # one pose: the same steps with as few numpy calls as possible
        jac, grad = der.jacobian, der.d0_gradient
        finite = bool(np.isfinite(jac).all() and np.isfinite(grad).all())
        if not finite:
            jac, grad = np.eye(4), np.ones(4)
        tau = -f10 * grad if finite else np.zeros(4)
        singular_values = np.linalg.svd(jac, compute_uv=False)
        smallest = float(singular_values[-1])
        condition = float(singular_values[0]) / smallest if smallest > 0.0 else math.inf
        solvable = finite and condition <= CONDITION_LIMIT
        f = np.linalg.solve(jac.T, tau) if solvable else np.zeros(4)
        amplification = float(np.abs(f).max()) / scale if solvable else math.inf
        status, reason = _apply_rules(
            (), _force_rules(finite, float(der.d0), condition, float(grad[0]), der.transmission,
                             amplification), status=der.status, reason=der.reason,
        )  # fmt: skip
        if status.item() != Status.OK.value:
            f = np.zeros(4)
    else:
        finite = np.all(np.isfinite(der.jacobian), axis=(-2, -1)) & np.all(
            np.isfinite(der.d0_gradient), axis=-1
        )
        jac = np.where(finite[..., None, None], der.jacobian, np.eye(4))
        grad = np.where(finite[..., None], der.d0_gradient, 1.0)
        tau = np.where(finite[..., None], -f10 * der.d0_gradient, 0.0)
        singular_values = np.linalg.svd(jac, compute_uv=False)
        smallest = singular_values[..., -1]
        condition = np.where(
            smallest > 0.0, singular_values[..., 0] / np.where(smallest > 0, smallest, 1.0),
            np.inf,
        )  # fmt: skip
        solvable = finite & (condition <= CONDITION_LIMIT)
        safe_t = np.where(solvable[..., None, None], np.swapaxes(jac, -1, -2), np.eye(4))
        f = np.linalg.solve(safe_t, np.where(solvable[..., None], tau, 0.0)[..., None])[..., 0]
        amplification = np.where(solvable, np.max(np.abs(f), axis=-1) / scale, np.inf)
        status, reason = _apply_rules(
            shape, _force_rules(finite, der.d0, condition, grad[..., 0], der.transmission,
                                amplification), status=der.status, reason=der.reason,
        )  # fmt: skip
        f = np.where((status == Status.OK.value)[..., None], f, 0.0)
    return ContactForces(
        q=_read_only(q), f10=f10, f=_read_only(f), jacobian=_read_only(der.jacobian),
        tau=_read_only(tau), d0=_read_only(der.d0), d0_gradient=_read_only(der.d0_gradient),
        condition=_read_only(condition), amplification=_read_only(amplification),
        transmission=der.transmission, status=_read_only(status),
        reason=_read_only(np.asarray(reason).astype(str)),
    )  # fmt: skip


def _forces_small(model: FingerModel, q: np.ndarray, f10: float) -> ContactForces:
    """:func:`_forces` for a small batch: the one-pose path pose by pose, stacked."""
    shape = q.shape[:-1]
    ones = []
    for row in q.reshape(-1, 4):
        t1, t2, t6, t7 = row.tolist()
        ones.append(_forces(row, _kinetostatics(model, t1, t2, t6, t7), f10))

    def stack(get) -> np.ndarray:
        values = [get(one) for one in ones]
        return _read_only(np.array(values).reshape(shape + np.shape(values[0])))

    return ContactForces(
        q=_read_only(q), f10=f10, f=stack(lambda c: c.f), jacobian=stack(lambda c: c.jacobian),
        tau=stack(lambda c: c.tau), d0=stack(lambda c: c.d0),
        d0_gradient=stack(lambda c: c.d0_gradient), condition=stack(lambda c: c.condition),
        amplification=stack(lambda c: c.amplification),
        transmission=Transmission(
            stack(lambda c: c.transmission.actuator_dead_centre),
            stack(lambda c: c.transmission.five_bar), stack(lambda c: c.transmission.rssr),
        ),
        status=stack(lambda c: c.status), reason=stack(lambda c: c.reason),
    )  # fmt: skip


def transmission_matrix_from_gradient(grad: np.ndarray) -> np.ndarray:
    """T of Eq (52), corrected, from g = grad d0 ``(..., 4)`` mm/rad: ``(..., 4, 4)``.

    ``T = [[-1/g1, -g2/g1, -g6/g1, -g7/g1], e2, e3, e4]`` so that ``T^{-T} [f10, 0, 0, 0]`` is
    the virtual-work torque -f10 g; set to 0 where |g1| < :data:`TRANSMISSION_TOLERANCE`.
    """
    g1 = grad[..., 0]
    regular = np.abs(g1) >= TRANSMISSION_TOLERANCE
    safe = np.where(regular, g1, 1.0)
    t = np.broadcast_to(np.eye(4), (*grad.shape[:-1], 4, 4)).copy()
    first = np.concatenate([(-1.0 / safe)[..., None], -grad[..., 1:] / safe[..., None]], axis=-1)
    t[..., 0, :] = np.where(regular[..., None], first, 0.0)
    return t


__all__ = [
    "ACTUATOR_DEAD_CENTRE_LIMIT",
    "ACTUATOR_TOLERANCE",
    "COMPLEX_STEP",
    "CONDITION_LIMIT",
    "DEAD_POINT_TOLERANCE",
    "FORCE_AMPLIFICATION_LIMIT",
    "LINK_NAMES",
    "LINK_POINTS",
    "MODE_CHANGE_TOLERANCE",
    "PLANE_TOLERANCE",
    "POINT_NAMES",
    "TRANSMISSION_ANGLE_LIMIT",
    "TRANSMISSION_TOLERANCE",
    "ContactForces",
    "FingerGeometry",
    "FingerModel",
    "PointJacobians",
    "PointMotion",
    "StabilityMap",
    "Transmission",
    "finger_model",
    "lever_angle_for_printed_home",
    "transmission_matrix_from_gradient",
]


def lever_angle_for_printed_home(params: SphericalFingerParams | None = None) -> float:
    """The lever angle (rad) at which the model's home d0 is the printed chain's home d0.

    With ``params``' geometry (its own ``lever_angle`` is ignored), P9 = P1 + a0 e9 with
    e9 = cos(l) e3 + sin(l) (e3 x v) at home (e3 = P1 -> P3, v the five-bar normal), so
    d0^2 = a0^2 + c0^2 - 2 a0 c0 (A cos l + B sin l) with A = e3 . u11, B = (e3 x v) . u11 and
    u11 = P1 -> P11 (unit): two placements give the printed d0
    (:func:`kinematics.spherical_finger_params.printed_home_actuator`), mirror images about the
    line O1 P11. The one returned is where a pulling actuator closes the finger
    (d(d0)/dtheta1 < 0), this project's sign convention; the other gives the same |f| with every
    sign reversed (a pushing actuator).

    Raises:
        ValueError: the printed d0 cannot be reached with this design's a0, c0.
    """
    from dataclasses import replace

    from kinematics.spherical_finger_params import printed_home_actuator

    p = SphericalFingerParams() if params is None else params
    target = printed_home_actuator(p)["d0"]
    model = finger_model(p)
    home = model.home
    chain = model._chain(*(float(x) for x in home), PYTHON)
    k = model.constants
    e3 = chain.lever.e3
    u11 = loops.unit(sub(chain.p11_f, k.p1), PYTHON)
    a = dot(e3, u11)
    b = dot(cross(e3, chain.plane.v), u11)
    rhs = (p.a0**2 + p.c0**2 - target**2) / (2.0 * p.a0 * p.c0)
    if not a * a + b * b >= rhs * rhs:
        raise ValueError(
            f"the printed home d0 = {target:.6g} mm cannot be reached with a0 = {p.a0}, c0 = {p.c0}"
        )
    for sigma in (1.0, -1.0):
        cos_l, sin_l, _, _ = loops.solve_closure(a, b, rhs, sigma, PYTHON)
        angle = math.atan2(sin_l, cos_l)
        candidate = finger_model(replace(p, lever_angle=angle))
        grad = candidate.kinetostatics(candidate.home).d0_gradient
        if grad[0] < 0.0:
            return angle
    raise ValueError("no placement of P9 gives the printed d0 with a pulling, closing actuator")


# --------------------------------------------------------------------------------------------
# The lean one-pose path: points and Jacobians only (sequential solvers)
# --------------------------------------------------------------------------------------------


class PointJacobians(NamedTuple):
    """Named points and their exact Jacobians at one pose (mm, rad), in frame B or the frame the
    caller gives: the lean path of :meth:`FingerModel.point_jacobians` (no d0 gradient, no
    near-singular rules, no reasons).

    Attributes:
        names: the points, in order.
        points: ``(n, 3)`` mm.
        jacobians: ``(n, 3, 4)`` mm/rad, d point / d q_j (the columns of
            :class:`PointMotion`'s, to rounding).
        coupler_rate: ``(3,)`` rad/rad: the angular velocity of the spherical 4R's coupler (and
            of everything that rides on it: the phalanges) per unit theta2.
        status: the geometry's status at an exact event (a :class:`Status` value: ok, singular,
            outside_joint_limits or cannot_assemble; the rules of :class:`FingerGeometry` before
            its near-singular ones, which this path does not evaluate).
    """

    names: tuple[str, ...]
    points: np.ndarray
    jacobians: np.ndarray
    coupler_rate: np.ndarray
    status: str


#: How each named point moves with theta6 and theta7 (frame F; theta2 by complex step): fixed on
#: the proximal link, on the coupler, on the intermediate phalanx (hinge O6 along y_c), on the
#: distal phalanx (hinges O6 and O7), on the rocker (turns about the five-bar normal through P5
#: as the RSSR closes), on the lever (about the normal through P2 as the five-bar closes), P10
#: (the actuator's midpoint) and the palm point P11.
_MOTION_KIND: dict[str, str] = {
    **dict.fromkeys(("C", "V1", "O1", "P1", "P2", "O2", "O5"), "proximal"),
    **dict.fromkeys(("O3", "O4", "O6", "P5", "P6", "S1", "S2"), "coupler"),
    **dict.fromkeys(("O7", "S3"), "intermediate"),
    **dict.fromkeys(("tip", "P8", "S4"), "distal"),
    **dict.fromkeys(("P7", "P4"), "rocker"),
    **dict.fromkeys(("P3", "P9"), "lever"),
    "P10": "actuator",
    "P11": "palm",
}
#: the moving named points of a chain, frame F (the proximal ones and P11 are handled apart)
_IN_F: dict[str, Callable[[Chain], Vec]] = {
    "O3": lambda ch: ch.four_bar.o3, "O4": lambda ch: ch.four_bar.o4,
    "O6": lambda ch: ch.four_bar.p6, "P5": lambda ch: ch.four_bar.p6,
    "P6": lambda ch: ch.four_bar.p6, "O7": lambda ch: ch.fingers.o7,
    "tip": lambda ch: ch.fingers.tip, "P8": lambda ch: ch.fingers.p8, "S1": lambda ch: ch.s1,
    "S2": lambda ch: ch.s2, "S3": lambda ch: ch.fingers.s3, "S4": lambda ch: ch.fingers.s4,
    "P7": lambda ch: ch.rocker.p7, "P4": lambda ch: ch.rocker.p4, "P3": lambda ch: ch.lever.p3,
    "P9": lambda ch: ch.lever.p9, "P10": lambda ch: ch.lever.p9,
}  # fmt: skip


def _point_jacobians_one(model: FingerModel, t1: float, t2: float, t6: float, t7: float,
                         names: tuple[str, ...], rotation: np.ndarray | None = None,
                         origin: np.ndarray | None = None) -> PointJacobians:  # fmt: skip
    """The lean one-pose evaluation (frame ``rotation B + origin``; B when None).

    One chain in Python complex numbers with theta2 perturbed by i h: its real part is the
    pose, its imaginary part the theta2 columns. The theta6 and theta7 columns by
    differentiating the two closures implicitly: theta6 and theta7 turn the phalanges about the
    coupler's axis y_c (through O6, and O7), which moves P8; the RSSR then turns the rigid rocker
    about the five-bar normal v through P5 at the rate s fixed by (P7 - P8) . (dP7 - dP8) = 0
    with dP7 = s v x (P7 - P5), and the five-bar turns the lever about v through P2 at the rate
    s' of (P3 - P4) . (dP3 - dP4) = 0 (the same numbers as the complex step of
    :meth:`FingerModel.point_motion`, to rounding; a test compares them). theta1 turns the
    whole finger about the O1 axis: its column is e_y x (x - P1) in B. Everything is gathered
    in frame F in Python numbers, then turned to the output frame by one numpy product.
    """
    k = model.constants
    inv = _INVERSE_STEP
    ch = model._chain(t1, t2 + 1j * COMPLEX_STEP, t6, t7, PYTHON_COMPLEX)
    four, fingers, plane, rocker, lever = ch.four_bar, ch.fingers, ch.plane, ch.rocker, ch.lever
    yx, yy, yz = four.y_c[0].real, four.y_c[1].real, four.y_c[2].real
    vx, vy, vz = plane.v[0].real, plane.v[1].real, plane.v[2].real
    p6x, p6y, p6z = four.p6[0].real, four.p6[1].real, four.p6[2].real
    o7x, o7y, o7z = fingers.o7[0].real, fingers.o7[1].real, fingers.o7[2].real
    p1x, p1y, p1z = k.p1

    def rate(rx, ry, rz, tx, ty, tz, mx, my, mz) -> float:  # s with r . (s t - m) = 0
        den = rx * tx + ry * ty + rz * tz
        num = rx * mx + ry * my + rz * mz
        return num / den if den != 0.0 else (math.copysign(math.inf, num) if num else 0.0)

    # dP8 / d(theta6, theta7): y_c x (P8 - O6), y_c x (P8 - O7)
    x, y, z = fingers.p8[0].real, fingers.p8[1].real, fingers.p8[2].real
    a, b, c = x - p6x, y - p6y, z - p6z
    m6 = (yy * c - yz * b, yz * a - yx * c, yx * b - yy * a)
    a, b, c = x - o7x, y - o7y, z - o7z
    m7 = (yy * c - yz * b, yz * a - yx * c, yx * b - yy * a)
    # the rocker's rates: rod P8 -> P7, tangent v x (P7 - P5)
    px, py, pz = rocker.p7[0].real, rocker.p7[1].real, rocker.p7[2].real
    rx, ry, rz = px - x, py - y, pz - z
    a, b, c = px - p6x, py - p6y, pz - p6z
    tx, ty, tz = vy * c - vz * b, vz * a - vx * c, vx * b - vy * a
    s6 = rate(rx, ry, rz, tx, ty, tz, *m6)
    s7 = rate(rx, ry, rz, tx, ty, tz, *m7)
    # P4 moves by s v x (P4 - P5); the lever's rates: rod P4 -> P3, tangent v x (P3 - P2)
    x, y, z = rocker.p4[0].real, rocker.p4[1].real, rocker.p4[2].real
    a, b, c = x - p6x, y - p6y, z - p6z
    ux, uy, uz = vy * c - vz * b, vz * a - vx * c, vx * b - vy * a
    px, py, pz = lever.p3[0].real, lever.p3[1].real, lever.p3[2].real
    rx, ry, rz = px - x, py - y, pz - z
    a, b, c = px - p1x, py - p1y, pz - p1z
    tx, ty, tz = vy * c - vz * b, vz * a - vx * c, vx * b - vy * a
    l6 = rate(rx, ry, rz, tx, ty, tz, s6 * ux, s6 * uy, s6 * uz)
    l7 = rate(rx, ry, rz, tx, ty, tz, s7 * ux, s7 * uy, s7 * uz)

    # rows per name, frame F: the point relative to P1, its theta1 column e_y x (x - P1) (the
    # turn about the O1 axis commutes with it), its theta2, theta6, theta7 columns
    rows: list[tuple[float, ...]] = []
    for name in names:
        kind = _MOTION_KIND[name]
        if kind == "proximal":
            if name in ("C", "V1"):
                rows.append((-p1x, -p1y, -p1z, -p1z, 0.0, p1x) + (0.0,) * 9)
            elif name in ("O2", "O5"):
                u = k.u2 if name == "O2" else k.u5
                a, b, c = k.radius * u[0] - p1x, k.radius * u[1] - p1y, k.radius * u[2] - p1z
                rows.append((a, b, c, c, 0.0, -a) + (0.0,) * 9)
            else:
                rows.append((0.0,) * 15)
            continue
        if kind == "palm":
            rows.append((0.0,) * 15)  # replaced below (fixed on the palm)
            continue
        vec = _IN_F[name](ch)
        x, y, z = vec[0].real, vec[1].real, vec[2].real
        d2 = (vec[0].imag * inv, vec[1].imag * inv, vec[2].imag * inv)
        if kind == "coupler":
            cols = (0.0,) * 6
        elif kind == "intermediate" or kind == "distal":
            a, b, c = x - p6x, y - p6y, z - p6z
            cols = (yy * c - yz * b, yz * a - yx * c, yx * b - yy * a)
            if kind == "distal":
                a, b, c = x - o7x, y - o7y, z - o7z
                cols += (yy * c - yz * b, yz * a - yx * c, yx * b - yy * a)
            else:
                cols += (0.0, 0.0, 0.0)
        else:  # rocker (about P5), lever (about P2; P10 from P9)
            if kind == "rocker":
                a, b, c, r6, r7 = x - p6x, y - p6y, z - p6z, s6, s7
            else:
                a, b, c, r6, r7 = x - p1x, y - p1y, z - p1z, l6, l7
            tx, ty, tz = vy * c - vz * b, vz * a - vx * c, vx * b - vy * a
            cols = (r6 * tx, r6 * ty, r6 * tz, r7 * tx, r7 * ty, r7 * tz)
        a, b, c = x - p1x, y - p1y, z - p1z
        rows.append((a, b, c, c, 0.0, -a, *d2, *cols))
    rows.append((*_frame_rate(four), *(0.0,) * 12))  # the coupler's angular velocity

    # to the output frame: x_out = M (x_F - P1) + M0 P1 + o, with M = R R_y(theta1 - home)
    delta = t1 - k.theta1_home
    cd, sd = math.cos(delta), math.sin(delta)
    turn_t = np.array(((cd, 0.0, -sd), (0.0, 1.0, 0.0), (sd, 0.0, cd)))  # R_y(delta)^T
    rotation_t, o1, p11_out = _placement(model, rotation, origin)
    out = np.array(rows).reshape(-1, 5, 3) @ (turn_t if rotation_t is None else turn_t @ rotation_t)
    n = len(names)
    points = out[:n, 0] + o1
    jacobians = out[:n, 1:].transpose(0, 2, 1).copy()
    for i, name in enumerate(names):
        if name == "P11":
            points[i] = p11_out
            jacobians[i] = 0.0
        elif name == "P10":
            points[i] = 0.5 * (points[i] + p11_out)
            jacobians[i] *= 0.5
    return PointJacobians(names, points, jacobians, out[n, 0], _status_one(t2, ch))


_PLACEMENTS: dict = {}


def _placement(model: FingerModel, rotation, origin) -> tuple:
    """(R^T contiguous or None, O1 and P11 in the output frame) for a model and an output frame
    ``x = R x_B + origin`` (cached: a sequential solver asks for the same frame every time)."""
    key = (id(model), None if rotation is None else (rotation.tobytes(), origin.tobytes()))
    cached = _PLACEMENTS.get(key)
    if cached is None or cached[0] is not model:
        k = model.constants
        p1, p11 = np.array(k.p1), np.array(k.p11)
        if rotation is None:
            cached = (model, None, p1, p11)
        else:
            r = np.array(rotation, dtype=float)
            o = np.array(origin, dtype=float)
            cached = (model, np.ascontiguousarray(r.T), r @ p1 + o, r @ p11 + o)
        if len(_PLACEMENTS) >= 64:
            _PLACEMENTS.pop(next(iter(_PLACEMENTS)))
        _PLACEMENTS[key] = cached
    return cached[1:]


def _status_one(t2: float, chain: Chain) -> str:
    """The geometry's exact rules (:func:`_geometry_rules`, first failing rule wins) at one
    pose, on the real parts of a chain."""
    four, plane, rocker, lever = chain.four_bar, chain.plane, chain.rocker, chain.lever
    rssr_disc, five_disc = rocker.discriminant.real, lever.discriminant.real
    if abs(four.mode_margin.real) < MODE_CHANGE_TOLERANCE:
        return Status.SINGULAR.value
    if _wrap(float(t2)) > 0.0:
        return Status.OUTSIDE_JOINT_LIMITS.value
    if rssr_disc < 0.0 or five_disc < 0.0:
        return Status.CANNOT_ASSEMBLE.value
    if (
        root_margin(rssr_disc, rocker.r2.real) < DEAD_POINT_TOLERANCE
        or root_margin(five_disc, lever.r2.real) < DEAD_POINT_TOLERANCE
        or plane.plane_margin.real < PLANE_TOLERANCE
    ):
        return Status.SINGULAR.value
    return Status.OK.value


#: the theta2 step (rad) of :meth:`FingerModel.coupler_acceleration`'s central differences.
_COUPLER_STEP: float = 1.0e-5


def _coupler_rate_f(k: loops.FingerConstants, theta2: float) -> tuple[float, float, float]:
    """w (frame F) at theta2: the spherical 4R's coupler frame by complex step,
    w = 1/2 sum_i e_i x de_i/dtheta2."""
    return _frame_rate(loops.spherical_four_bar(theta2 + 1j * COMPLEX_STEP, k, PYTHON_COMPLEX))


def _frame_rate(four: loops.SphericalFourBar) -> tuple[float, float, float]:
    """The coupler's angular velocity per unit theta2 from a 4R closed at theta2 + i h (frame
    F): w = 1/2 sum_i e_i x de_i over its frame's axes (exact for a rigid frame)."""
    inv = _INVERSE_STEP
    wx = wy = wz = 0.0
    for axis in (four.x_c, four.y_c, four.z_c):
        ex, ey, ez = axis[0].real, axis[1].real, axis[2].real
        dx, dy, dz = axis[0].imag * inv, axis[1].imag * inv, axis[2].imag * inv
        wx += ey * dz - ez * dy
        wy += ez * dx - ex * dz
        wz += ex * dy - ey * dx
    return (0.5 * wx, 0.5 * wy, 0.5 * wz)

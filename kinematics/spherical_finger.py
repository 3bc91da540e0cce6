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
  Eq (11); home +135.968 deg (Eq 3 prints -135.968 deg, the other sense: a convention
  difference, see :func:`home_configuration`).
* ``theta7``: the distal phalanx about the parallel O7 axis; home pi - delta7 = 90 deg (Eq 4).
  theta7 is the angle between O7->O6 and O7->P8, so the distal phalanx turns by
  theta7 + delta7 - pi relative to the intermediate one (Eqs 12 and 15 print Rot_y(theta7):
  corrected, or the finger would be bent 90 deg at home and Eq 8 would fail).

The model (route (b), :mod:`kinematics.spherical_finger_model`, built once per design by
:func:`finger_model`) closes every loop of the paper in closed form, one function per loop
(:mod:`kinematics.spherical_finger_loops`), on the assembly mode fixed at home (no printed ratio of
the paper enters it). J and the actuator torques are the exact derivatives
of the solved closures, obtained by complex-step differentiation (error ~1e-16 relative), and the
contact forces follow from virtual work::

    J[i, j] = n_i . dS_i/dq_j,   tau_j = -f10 d(d0)/dq_j,   J^T f = tau   (Eqs 5, 7, 52 corrected)

A positive ``f10`` **pulls**: it shortens the actuator P9P11 (length d0), which closes the finger
at home (d(d0)/dtheta1 = -26.28 mm/rad there with the default actuator placement, so tau1 > 0).

Error channels (``kinematics/README.md``): a caller's mistake (wrong shape, NaN, a bad design)
raises ``ValueError`` naming the value; a pose that cannot be assembled, is singular or lies
beyond a mode-change point returns a ``status`` and ``reason`` with finite numbers; a pose so near a
singularity that its forces are not reliable is ``near_singular`` (its forces are not given).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kinematics._validation import as_finite_scalar
from kinematics.spherical_4r import (
    MODE_CHANGE_TOLERANCE,
    Spherical4RResult,
    eq13_theta3_as_printed,
    spherical_4r,
)
from kinematics.spherical_finger_model import (
    ACTUATOR_DEAD_CENTRE_LIMIT,
    ACTUATOR_TOLERANCE,
    CONDITION_LIMIT,
    DEAD_POINT_TOLERANCE,
    FORCE_AMPLIFICATION_LIMIT,
    LINK_NAMES,
    LINK_POINTS,
    PLANE_TOLERANCE,
    POINT_NAMES,
    TRANSMISSION_ANGLE_LIMIT,
    TRANSMISSION_TOLERANCE,
    ContactForces,
    FingerGeometry,
    FingerModel,
    StabilityMap,
    Transmission,
    finger_model,
    lever_angle_for_printed_home,
    transmission_matrix_from_gradient,
)
from kinematics.spherical_finger_params import (
    LEVER_ANGLE_PRINTED_HOME,
    LEVER_ANGLE_STRAIGHT,
    SphericalFingerParams,
    home_angles,
    home_configuration,
    printed_home_actuator,
)
from kinematics.status import Status

__all__ = [
    "ACTUATOR_DEAD_CENTRE_LIMIT",
    "ACTUATOR_TOLERANCE",
    "CONDITION_LIMIT",
    "DEAD_POINT_TOLERANCE",
    "FORCE_AMPLIFICATION_LIMIT",
    "LEVER_ANGLE_PRINTED_HOME",
    "LEVER_ANGLE_STRAIGHT",
    "LINK_NAMES",
    "LINK_POINTS",
    "MODE_CHANGE_TOLERANCE",
    "PLANE_TOLERANCE",
    "POINT_NAMES",
    "TRANSMISSION_ANGLE_LIMIT",
    "TRANSMISSION_TOLERANCE",
    "AssemblyRange",
    "ContactForces",
    "FingerGeometry",
    "FingerModel",
    "Spherical4RResult",
    "SphericalFingerParams",
    "StabilityMap",
    "Transmission",
    "actuator_length",
    "actuator_torques",
    "assembly_range",
    "contact_forces",
    "contact_jacobian",
    "eq13_theta3_as_printed",
    "finger_geometry",
    "finger_model",
    "home_angles",
    "home_configuration",
    "lever_angle_for_printed_home",
    "printed_home_actuator",
    "spherical_4r",
    "stability_map",
    "transmission_matrix",
]

_DEFAULT = SphericalFingerParams()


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
    return finger_model(params).geometry(q)


def contact_jacobian(q: object, params: SphericalFingerParams = _DEFAULT) -> np.ndarray:
    """J with ``J[..., i, j] = n_i . dS_i/dq_j``, mm (Eq 7, corrected).

    Row i is contact S_i (S1, S2 on the cranks, S3 on the intermediate, S4 on the distal
    phalanx), column j the joint q_j. J_ij is the torque at joint j per unit force f_i, so
    ``J^T f = tau``. Eq (7) as printed has row 3 = [Theta1/f1, Theta2/f1, Theta6/f1, 0]; it must
    read [Theta1/f3, Theta2/f3, Theta6/f3, 0]. The zero pattern (J[0:2, 2:4] = 0, J[2, 3] = 0)
    follows from the structure: S1, S2 do not move with theta6, theta7, nor S3 with theta7.
    Computed by complex-step differentiation of the solved loops (exact to rounding).

    Args:
        q: ``(..., 4)`` float, rad.  params: the design.

    Returns:
        ``(..., 4, 4)`` float, mm. Finite everywhere; meaningless where
        ``finger_geometry(q).ok`` is False.

    Raises:
        ValueError: wrong shape or non-finite ``q``.
    """
    return _read_only(finger_model(params).kinetostatics(q).jacobian)


def actuator_length(q: object, params: SphericalFingerParams = _DEFAULT) -> np.ndarray:
    """d0 = |P9 P11|, mm, ``(...)`` (loop 4). A positive f10 pulls, i.e. shortens d0.

    The printed loop-4 formula d0^2 = a0^2 + 2 a0 c0 (sin psi2 sin theta1 cos psi1 + cos psi2
    cos theta1) + c0^2, evaluated at the printed home pose, gives the default placement's home
    value 106.16 mm (:func:`printed_home_actuator`); it holds at every pose only for the straight
    lever (``LEVER_ANGLE_STRAIGHT``) with psi1 measured from 0 at home (``kinematics/README.md``).

    Raises:
        ValueError: wrong shape or non-finite ``q``.
    """
    return finger_model(params).actuator_length(q)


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
    f10 = as_finite_scalar("f10", f10)
    return _read_only(-f10 * finger_model(params).kinetostatics(q).d0_gradient)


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
    grad = finger_model(params).kinetostatics(q).d0_gradient
    return _read_only(transmission_matrix_from_gradient(grad))


def contact_forces(
    q: object, params: SphericalFingerParams = _DEFAULT, f10: float = 1.0
) -> ContactForces:
    """Contact forces ``f = J^{-T} T^{-T} t`` with t = [f10, 0, 0, 0] (Eq 5), by virtual work.

    Solves ``J^T f = tau`` with J of :func:`contact_jacobian` and tau of
    :func:`actuator_torques` (``tau = T^{-T} t`` for the corrected T of
    :func:`transmission_matrix`; f is computed from tau, which stays defined where T is not).
    f is linear in f10, so the stability (signs) does not depend on it. A pose whose
    transmission is near singular (``near_singular``: the actuator within 5 deg of its dead
    centre, a five-bar or RSSR transmission angle below 2 deg, or a force above 100 N per N of
    f10) has its forces withheld like any other pose that is not ok.

    Args:
        q: ``(..., 4)`` float, rad.  params: the design.  f10: actuator tension, N (> 0 pulls).

    Returns:
        :class:`ContactForces`; ``f`` is 0 (not NaN) where the status is not ok.

    Raises:
        ValueError: wrong shape or non-finite ``q`` or ``f10``.
    """
    return finger_model(params).contact_forces(q, f10)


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

    Vectorised: one complex-step evaluation of the loops over the whole grid (the 4R part
    only over theta2s), one batched SVD and one batched solve.

    Args:
        theta2s: ``(n2,)`` rad.  theta6s: ``(n6,)`` rad.  params: the design.  f10: N.
        theta1, theta7: rad; default: the home values (Eqs 1, 4).

    Raises:
        ValueError: a grid that is not 1-D or has a non-finite entry; non-finite f10/theta1/theta7.
    """
    return finger_model(params).stability_map(theta2s, theta6s, f10, theta1=theta1, theta7=theta7)


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.setflags(write=False)
    return array


# --------------------------------------------------------------------------------------------
# Assembly ranges (slider limits)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class AssemblyRange:
    """Intervals (rad) of each joint, the others at home, over which the finger assembles.

    Each is ``(low, high)``, the connected interval around the home value where the pose is ok
    (open at the ends: the end points are a change point, a dead point, a near-singular edge or
    the edge of assembly, located to ~1e-12 rad). A joint that assembles over a whole turn gets
    ``(home - pi, home + pi)`` and is listed in ``full_turn``.
    """

    theta1: tuple[float, float]
    theta2: tuple[float, float]
    theta6: tuple[float, float]
    theta7: tuple[float, float]
    full_turn: tuple[str, ...]


def _ok_along(model: FingerModel, joint: int, values: np.ndarray) -> np.ndarray:
    q = np.broadcast_to(model.home, (*values.shape, 4)).copy()
    q[..., joint] = values
    status, _ = model.pose_status(q)
    return status == Status.OK.value


@lru_cache(maxsize=32)
def assembly_range(params: SphericalFingerParams = _DEFAULT, samples: int = 2001) -> AssemblyRange:
    """The interval of theta1, theta2, theta6 and theta7 (others at home) where the finger
    assembles from home, for slider ranges.

    Sampled on ``samples`` points per turn (two turns around home, so that an interval that
    crosses home +- pi is found whole), then each end refined by bisection (60 halvings).
    theta2 never leaves (-pi, 0) (the 4R's change points). Cached per design. Each range holds
    with the other joints at home; it does not bound the joint set where the loops close jointly
    (see ``StabilityMap.status``).
    """
    model = finger_model(params)
    home = model.home
    names = ("theta1", "theta2", "theta6", "theta7")
    ranges: dict[str, tuple[float, float]] = {}
    full: list[str] = []
    for joint, name in enumerate(names):
        if joint == 1:  # theta2: the working mode lies in (-pi, 0)
            grid = np.linspace(-math.pi, 0.0, samples)
        else:  # two turns around home, so that an interval crossing home +- pi is found whole
            grid = float(home[joint]) + np.linspace(-2.0 * math.pi, 2.0 * math.pi, 2 * samples)
        ok = _ok_along(model, joint, grid)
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
                if _ok_along(model, joint, np.array([mid]))[0]:
                    inside = mid
                else:
                    outside = mid
            return inside

        low = refine(grid[lo], grid[lo - 1]) if lo > 0 else float(grid[0])
        high = refine(grid[hi], grid[hi + 1]) if hi < grid.size - 1 else float(grid[-1])
        ranges[name] = (float(low), float(high))
    return AssemblyRange(**ranges, full_turn=tuple(full))

"""Fingertip inverse kinematics of one finger of the hand, within its joint stops and free of
interference.

:func:`solve_fingertip_ik` puts the fingertip of finger i of a :class:`kinematics.hand.HandParams`
hand at a target, over (theta2, theta6, theta7) with theta1 held (``initial``'s, else home),
within :attr:`kinematics.hand.HandParams.joint_limits`: seeds from the structure (the plane
through C containing the target fixes theta2, a planar 2R then gives theta6, theta7), then a
box-constrained damped least squares (Levenberg-Marquardt) on the fingertip with its exact
Jacobian (complex step); solutions that interfere (:mod:`kinematics.interference`: the finger
with itself, the palm and, given a posture, the other fingers) are rejected, the nearest pose
free of interference is searched where none is left, and the pose and its tip are finally
checked on :func:`kinematics.spherical_finger.finger_geometry`. The method and its tests are in
``kinematics/README.md`` (the hand, "Fingertip inverse kinematics").

It sits above :mod:`kinematics.hand` (the placement, the presets and the fingertip model it
uses) and :mod:`kinematics.interference` (which is built on the hand), so that no two core
modules import each other. Units: mm, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kinematics._validation import as_float_array
from kinematics.hand import (
    FINGER_COUNT,
    HandParams,
    _check_finger,
    _check_params,
    _constants,
    _coupler,
    _HandConstants,
    _plane_roots,
    _read_only,
    _tip,
    _tip_and_jacobian,
)
from kinematics.interference import finger_interference, hand_interference
from kinematics.spherical_finger import finger_geometry, home_configuration
from kinematics.spherical_finger_model import finger_model
from kinematics.status import Status

__all__ = ["IK_TIP_TOLERANCE_MM", "FingertipIKResult", "solve_fingertip_ik"]

_DEG = math.pi / 180.0

#: The IK is ok when the fingertip is within this distance of the target (mm). The engine and the
#: IK's fingertip model agree to ~1e-13 mm; the solver reaches ~1e-13 mm on reachable targets.
IK_TIP_TOLERANCE_MM: float = 1.0e-9
#: Levenberg-Marquardt iterations allowed to polish one pose, and its damping bounds.
_LM_POLISH_ITERATIONS = 20
_LM_LAMBDA_START = 1.0e-6
_LM_LAMBDA_MAX = 1.0e6
#: |J^T r| on the free variables below this fraction of |J| |r|: stationary (the residual is
#: orthogonal to every direction the fingertip can still move in).
_LM_GRADIENT_TOLERANCE = 1.0e-10
#: An accepted LM step shorter than this (rad) while the cost stalls counts as stationary.
_LM_STEP_TOLERANCE = 1.0e-13
#: Relative cost decrease below which an accepted LM step counts as a stall.
_LM_STALL = 1.0e-14
#: Finer theta2 grids (nodes, count) around the best node when searching the nearest pose: each
#: divides the spacing by (nodes - 1) / 2; table spacing 0.5 deg -> ~4e-6 deg after three.
_NEAREST_ZOOM_NODES = 41
_NEAREST_ZOOMS = 3
#: A 2R inverse solution this far (rad) outside a limit is rounding: it is clipped onto it (and
#: then polished). acos near 1 (a straight joint) loses half the digits: a pose exactly on the
#: straight limit comes back up to ~5e-8 rad outside it, so the slack must exceed sqrt(eps).
_LIMIT_SLACK = 1.0e-6


# --------------------------------------------------------------------------------------------
# Fingertip inverse kinematics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FingertipIKResult:
    """Result of :func:`solve_fingertip_ik` for one finger and one target.

    Attributes:
        finger: 0, 1 or 2.   frame: "palm" or "finger", the frame of ``target`` and ``tip``.
        target: ``(3,)`` mm, the requested fingertip position.
        q: ``(4,)`` rad, (theta1 held, theta2, theta6, theta7): finite, within
            :attr:`HandParams.joint_limits` and assembled; for a target that cannot be reached,
            the nearest reachable pose found (free of interference where one was found).
        tip: ``(3,)`` mm, the fingertip at ``q`` (from
            :func:`kinematics.spherical_finger.finger_geometry`).
        ok: the target is reached free of interference: status ok.
        status: ``Status`` value: ok, unreachable, interference (reached only with interference),
            not_converged (or, should the final check find it, the pose's own singular /
            cannot_assemble status).
        reason: why not ok, in words (empty when ok).
        tip_error: mm, ``|tip - target|``.
        iterations: damped least-squares iterations used (over every seed tried).
    """

    finger: int
    frame: str
    target: np.ndarray
    q: np.ndarray
    tip: np.ndarray
    ok: bool
    status: str
    reason: str
    tip_error: float
    iterations: int


@dataclass
class _Run:
    x: np.ndarray
    error: float
    iterations: int
    stationary: bool


def _lm(
    x0: np.ndarray,
    target: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    finger,
    k,
    max_iterations: int,
) -> _Run:
    """Box-constrained Levenberg-Marquardt on |tip(x) - target|^2 (x = theta2, theta6, theta7).

    Variables on a bound whose gradient pushes outwards are held there (active set); the free
    ones take a damped Gauss-Newton step (exact Jacobian), clipped into the box. Only steps that
    lower the cost are taken. Stops when the tip is within a tenth of
    :data:`IK_TIP_TOLERANCE_MM`, when no step lowers the cost (stationary), or after
    ``max_iterations``.
    """
    x = np.clip(x0, lo, hi)
    tip, jac = _tip_and_jacobian(x, finger, k)
    residual = tip - target
    cost = float(residual @ residual)
    lam = _LM_LAMBDA_START
    for iteration in range(1, max_iterations + 1):
        if math.sqrt(cost) <= 0.1 * IK_TIP_TOLERANCE_MM:
            return _Run(x, math.sqrt(cost), iteration - 1, True)
        grad = jac.T @ residual
        free = ~(((x <= lo) & (grad > 0.0)) | ((x >= hi) & (grad < 0.0)))
        if not np.any(free):
            return _Run(x, math.sqrt(cost), iteration - 1, True)
        jf = jac[:, free]
        if np.linalg.norm(grad[free]) <= _LM_GRADIENT_TOLERANCE * np.linalg.norm(jf) * math.sqrt(
            cost
        ):
            return _Run(x, math.sqrt(cost), iteration - 1, True)  # first-order stationary
        normal = jf.T @ jf
        scale = np.diag(np.diag(normal)) + 1e-12 * np.eye(normal.shape[0])
        accepted = False
        while lam <= _LM_LAMBDA_MAX:
            step = -np.linalg.solve(normal + lam * scale, grad[free])
            trial = x.copy()
            trial[free] += step
            trial = np.clip(trial, lo, hi)
            t_tip, t_jac = _tip_and_jacobian(trial, finger, k)
            t_res = t_tip - target
            t_cost = float(t_res @ t_res)
            if t_cost < cost:
                moved = float(np.max(np.abs(trial - x)))
                stalled = cost - t_cost <= _LM_STALL * cost
                x, jac, residual, cost = trial, t_jac, t_res, t_cost
                lam = max(lam * 0.1, 1e-15)
                accepted = True
                if stalled or moved <= _LM_STEP_TOLERANCE:
                    return _Run(x, math.sqrt(cost), iteration, True)
                break
            lam *= 10.0
        if not accepted:
            return _Run(x, math.sqrt(cost), iteration, True)
    return _Run(x, math.sqrt(cost), max_iterations, False)


def _in_plane(th2: np.ndarray, p_b: np.ndarray, finger, k) -> tuple[np.ndarray, ...]:
    """The target relative to P6 in the finger plane's axes at theta2 ``(n,)``: X (along x_c),
    Z (along z_c), Y (out of the plane, along y_c), each ``(n,)`` mm."""
    p6, x_c, y_c, z_c = _coupler(th2, finger, k)
    rel = p_b - p6
    return (np.sum(rel * x_c, axis=-1), np.sum(rel * z_c, axis=-1), np.sum(rel * y_c, axis=-1))


def _planar_tip(a6: np.ndarray, phi: np.ndarray, finger) -> tuple[np.ndarray, np.ndarray]:
    """In-plane fingertip (X, Z) relative to P6: the planar 2R (l2, l3) of Eqs (11)-(12)."""
    return (
        finger.l2 * np.sin(a6) + finger.l3 * np.sin(a6 + phi),
        finger.l2 * np.cos(a6) + finger.l3 * np.cos(a6 + phi),
    )


def _wrap_array(angle: np.ndarray) -> np.ndarray:
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _two_r_inverse(big_x: np.ndarray, big_z: np.ndarray, finger, a_lim, f_lim):
    """Both elbow solutions (a6, phi) of the planar 2R for in-plane points ``(n,)``, and
    whether each lies within the limits: arrays ``(n, 2)``. phi = theta7 - (pi - delta7)."""
    l2, l3 = finger.l2, finger.l3
    cos_phi = (big_x**2 + big_z**2 - l2**2 - l3**2) / (2.0 * l2 * l3)
    real = np.abs(cos_phi) <= 1.0 + 1e-12
    phi0 = np.arccos(np.clip(cos_phi, -1.0, 1.0))
    phi = np.stack([phi0, -phi0], axis=-1)
    a6 = np.arctan2(big_x, big_z)[..., None] - np.arctan2(l3 * np.sin(phi), l2 + l3 * np.cos(phi))
    a6 = _into_window(a6, a_lim)
    phi = _into_window(phi, f_lim)
    tol = _LIMIT_SLACK
    inside = (
        real[..., None]
        & (a6 >= a_lim[0] - tol)
        & (a6 <= a_lim[1] + tol)
        & (phi >= f_lim[0] - tol)
        & (phi <= f_lim[1] + tol)
    )
    return np.clip(a6, *a_lim), np.clip(phi, *f_lim), inside


def _into_window(angle: np.ndarray, window) -> np.ndarray:
    """angle + 2 pi n nearest to the centre of ``window`` (inside it when possible)."""
    centre = 0.5 * (window[0] + window[1])
    return centre + _wrap_array(angle - centre)


def _nearest_planar(big_x: np.ndarray, big_z: np.ndarray, finger, a_lim, f_lim):
    """The point of the planar 2R's workspace within the limits nearest to (X, Z) ``(n,)``.

    Returns (a6, phi, distance) ``(n,)``. Inside the workspace the distance is 0 (the inverse
    solution); outside, the nearest point lies on the image of a box edge or of a singular line
    (phi = 0 or pi inside the phi limits): circle arcs whose nearest points are closed-form.
    """
    l2, l3 = finger.l2, finger.l3
    cand_a, cand_f = [], []
    a_mid = 0.5 * (a_lim[0] + a_lim[1])
    f_mid = 0.5 * (f_lim[0] + f_lim[1])
    for a_edge in a_lim:  # theta6 on a limit: arc about O7-centre l2 u(a), radius l3
        bx, bz = big_x - l2 * np.sin(a_edge), big_z - l2 * np.cos(a_edge)
        beta = np.arctan2(bx, bz)
        phi = np.clip(f_mid + _wrap_array(beta - a_edge - f_mid), *f_lim)
        cand_a.append(np.full_like(big_x, a_edge))
        cand_f.append(phi)
    phis = list(f_lim) + [v for v in (0.0, math.pi, -math.pi) if f_lim[0] < v < f_lim[1]]
    beta = np.arctan2(big_x, big_z)
    for phi_edge in phis:  # phi on a limit (or singular): arc about P6
        gamma = math.atan2(l3 * math.sin(phi_edge), l2 + l3 * math.cos(phi_edge))
        a6 = np.clip(a_mid + _wrap_array(beta - gamma - a_mid), *a_lim)
        cand_a.append(a6)
        cand_f.append(np.full_like(big_x, phi_edge))
    inv_a, inv_f, _ = _two_r_inverse(big_x, big_z, finger, a_lim, f_lim)
    cand_a += [inv_a[..., 0], inv_a[..., 1]]
    cand_f += [inv_f[..., 0], inv_f[..., 1]]
    a6 = np.stack(cand_a, axis=-1)
    phi = np.stack(cand_f, axis=-1)
    tx, tz = _planar_tip(a6, phi, finger)
    dist = np.hypot(tx - big_x[..., None], tz - big_z[..., None])
    best = np.argmin(dist, axis=-1)
    pick = np.take_along_axis
    return (
        pick(a6, best[..., None], -1)[..., 0],
        pick(phi, best[..., None], -1)[..., 0],
        pick(dist, best[..., None], -1)[..., 0],
    )


def _nearest_pose(p_b: np.ndarray, params: HandParams, consts: _HandConstants) -> np.ndarray:
    """(theta2, theta6, theta7) within the limits whose fingertip is nearest to p_b.

    The distance is the hypotenuse of the target's offset from the finger plane and its
    in-plane distance to the planar workspace (:func:`_nearest_planar`), minimised over theta2
    on the table, then on successively finer grids around the best node.
    """
    finger = params.finger
    k = finger_model(finger)
    limits = consts.limits
    a_lim = (float(limits[2, 0]), float(limits[2, 1]))
    shift = math.pi - finger.delta7
    f_lim = (float(limits[3, 0]) - shift, float(limits[3, 1]) - shift)
    th2 = consts.theta2_table
    low, high = float(limits[1, 0]), float(limits[1, 1])
    for _ in range(_NEAREST_ZOOMS + 1):
        big_x, big_z, big_y = _in_plane(th2, p_b, finger, k)
        a6, phi, dist = _nearest_planar(big_x, big_z, finger, a_lim, f_lim)
        total = np.hypot(dist, big_y)
        i = int(np.argmin(total))
        best = np.array([th2[i], a6[i], phi[i] + shift])
        left, right = th2[max(i - 1, 0)], th2[min(i + 1, len(th2) - 1)]
        th2 = np.linspace(max(left, low), min(right, high), _NEAREST_ZOOM_NODES)
    return best


def _exact_solutions(p_b: np.ndarray, params: HandParams, consts: _HandConstants) -> list:
    """Every (theta2, theta6, theta7) within the limits that reaches p_b (plane root + 2R)."""
    finger = params.finger
    k = finger_model(finger)
    limits = consts.limits
    a_lim = (float(limits[2, 0]), float(limits[2, 1]))
    shift = math.pi - finger.delta7
    f_lim = (float(limits[3, 0]) - shift, float(limits[3, 1]) - shift)
    roots = _plane_roots(p_b, finger, consts)
    if not roots:
        return []
    big_x, big_z, _ = _in_plane(np.array(roots), p_b, finger, k)
    a6, phi, inside = _two_r_inverse(big_x, big_z, finger, a_lim, f_lim)
    found = []
    for r, root in enumerate(roots):
        for b in range(2):
            if inside[r, b]:
                found.append(np.array([root, a6[r, b], phi[r, b] + shift]))
    return found


def _deg_pair(limits: np.ndarray) -> str:
    return f"[{limits[0] / _DEG:.4g}, {limits[1] / _DEG:.4g}] deg"


def solve_fingertip_ik(
    target: object,
    params: HandParams | None = None,
    *,
    finger: int = 0,
    initial: object = None,
    frame: str = "palm",
    posture: object = None,
    avoid_interference: bool = True,
) -> FingertipIKResult:
    """Joint angles of one finger that put its fingertip at ``target``, free of interference.

    Solves for (theta2, theta6, theta7) within :attr:`HandParams.joint_limits`, theta1 held (at
    ``initial``'s theta1, clipped to its stops, else at home), using the structure of the
    finger: theta1 turns the finger rigidly about the O1 axis, so the target is turned back to
    theta1 home; there the fingertip lies in the finger plane, which passes through C with the
    O6 axis as normal and turns with theta2 only, and within that plane the phalanges are a
    planar 2R (l2, l3) from P6. So

    1. theta2: every root in the range of y_c(theta2) . (target - C) = 0 (the plane that
       contains the target; tabulated sign changes, then Newton with a complex-step derivative);
    2. theta6, theta7: the 2R's inverse in that plane, both elbows, kept if within the limits;
    3. each solution is polished by a box-constrained damped least squares (Levenberg-Marquardt)
       on the fingertip with its exact Jacobian (complex step);
    4. with ``avoid_interference``, every solution is checked by
       :func:`kinematics.interference.finger_interference` (the finger with itself and the palm)
       or, given ``posture``, :func:`kinematics.interference.hand_interference` with the other
       fingers where ``posture`` holds them; a solution that interferes is rejected;
    5. among the solutions left, the one nearest ``initial`` (else home) in joint space;
    6. if none reaches the target, the nearest pose within the limits: the distance (offset
       from the plane, and in-plane distance to the 2R's bounded workspace, in closed form) is
       minimised over theta2 on a table and finer grids, then polished by the same damped least
       squares;
    7. if every pose found interferes, the nearest pose free of interference: seeds from a
       table of the box and from the last free pose on the way from ``initial`` (else home),
       then a damped least squares whose steps are kept only where the finger stays free.

    The pose and its fingertip are finally checked on
    :func:`kinematics.spherical_finger.finger_geometry` (the engine), which gives ``tip_error``.

    Args:
        target: ``(3,)`` float, mm: the fingertip position, in the palm frame H
            (``frame="palm"``) or in finger i's base frame B_i (``frame="finger"``).
        params: the hand.
        finger: 0, 1 or 2 (the paper's fingers 1, 2, 3).
        initial: optional ``(4,)`` float, rad: its theta1 is kept (clipped to the stops);
            where several poses reach the target (both elbows, or several planes), the one
            nearest to ``initial`` in joint space is returned (pass the previous solution while
            dragging).
        frame: "palm" or "finger".
        posture: optional ``(3, 4)`` float, rad: the hand's posture; the other fingers stand
            there and the solution must not interfere with them (row ``finger`` is ignored).
            Without it the finger is checked alone (with itself and the palm).
        avoid_interference: False skips steps 4 and 7 (the kinematic solution only).

    Returns:
        :class:`FingertipIKResult`. ``ok``: the target is reached free of interference.
        ``unreachable``: no pose within the limits reaches it; ``q`` is the nearest pose (free
        of interference where one was found), ``tip_error`` its distance. ``interference``:
        poses within the limits reach it, but each interferes; ``q`` is the nearest pose free of
        interference found (``reason`` gives its distance and the pair that blocks), or, when
        none is found, the interfering solution (``reason`` names the pair).

    Raises:
        ValueError: ``target`` not of shape (3,) or not finite; ``initial`` not of shape (4,) or
            not finite; ``posture`` not of shape (3, 4) or not finite; ``finger`` not 0, 1, 2;
            ``frame`` unknown.
        TypeError: ``params`` not a :class:`HandParams`; ``finger`` not an int.
    """
    params = HandParams() if params is None else _check_params(params)
    finger = _check_finger(finger)
    if frame not in ("palm", "finger"):
        raise ValueError(f"frame must be 'palm' or 'finger'; got {frame!r}")
    point = as_float_array("target", target, (3,))
    if point.shape != (3,):
        raise ValueError(
            f"target must have shape (3,) (one fingertip position); got shape {point.shape}"
        )
    consts = _constants(params)
    design = params.finger
    home = home_configuration(design)
    reference = home[1:]
    theta1 = float(home[0])
    if initial is not None:
        start = as_float_array("initial", initial, (4,))
        if start.shape != (4,):
            raise ValueError(
                f"initial must have shape (4,) (theta1, theta2, theta6, theta7); "
                f"got shape {start.shape}"
            )
        reference = start[1:]
        theta1 = float(np.clip(start[0], *consts.limits[0]))
    if posture is not None:
        hand_q = as_float_array("posture", posture, (FINGER_COUNT, 4))
        if hand_q.shape != (FINGER_COUNT, 4):
            raise ValueError(
                f"posture must have shape (3, 4) (one hand posture); got shape {hand_q.shape}"
            )
        posture = hand_q
    k = finger_model(design)
    rotation, origin = consts.rotations[finger], consts.origins[finger]
    p_b = rotation.T @ (point - origin) if frame == "palm" else point.copy()
    # theta1 turns the finger about the O1 axis (+y through P1): solve at theta1 home
    turn = _rot_y(theta1 - float(home[0]))
    p_h = k.p1 + turn.T @ (p_b - k.p1)
    lo, hi = consts.limits[1:, 0], consts.limits[1:, 1]
    checker = _InterferenceCheck(params, finger, theta1, posture) if avoid_interference else None

    total = 0
    runs = []
    for seed in _exact_solutions(p_h, params, consts):
        run = _lm(seed, p_h, lo, hi, design, k, _LM_POLISH_ITERATIONS)
        total += run.iterations
        runs.append(run)
    if not runs:
        run = _lm(_nearest_pose(p_h, params, consts), p_h, lo, hi, design, k, _LM_POLISH_ITERATIONS)
        total += run.iterations
        runs = [run]
        exact = False
    else:
        exact = True
    reached = [run for run in runs if run.error <= IK_TIP_TOLERANCE_MM]
    candidates = reached if reached else [min(runs, key=lambda run: run.error)]
    blocking = ""
    free_found = True
    if checker is not None:
        verdict = checker(np.array([run.x for run in candidates]))
        free = [run for run, hit in zip(candidates, verdict.hits, strict=True) if not hit]
        if free:
            candidates = free
        else:
            blocking = verdict.reason(0)
            start_x = reference if initial is not None else home[1:]
            found = _nearest_free_pose(
                p_h, np.clip(start_x, lo, hi), [run.x for run in candidates], params, consts,
                checker,
            )  # fmt: skip
            if found is None:
                free_found = False
            else:
                total += found.iterations
                candidates = [found]
    best = min(candidates, key=lambda run: float(np.sum((run.x - reference) ** 2)))

    q = np.concatenate([[theta1], best.x])
    geometry = finger_geometry(q, design)
    tip_b = np.array(geometry.fingertip)
    error = float(np.linalg.norm(tip_b - p_b))
    limits_text = (
        f"theta1 at {theta1 / _DEG:.4g} deg, theta2 in {_deg_pair(consts.limits[1])}, theta6 "
        f"in {_deg_pair(consts.limits[2])}, theta7 in {_deg_pair(consts.limits[3])}"
    )
    # A near-singular pose is reached all the same (only its forces are unreliable).
    if str(geometry.status) not in (Status.OK.value, Status.NEAR_SINGULAR.value):
        status, reason = str(geometry.status), str(geometry.reason)
    elif blocking and reached:
        status = Status.INTERFERENCE.value
        if free_found:
            reason = (
                f"finger {finger + 1} reaches the target only with interference ({blocking}); "
                f"q is the nearest pose free of interference found, {error:.4g} mm from the "
                "target"
            )
        else:
            reason = (
                f"finger {finger + 1} reaches the target only with interference ({blocking}) "
                "and no pose free of interference was found near it; q is that pose"
            )
    elif error <= IK_TIP_TOLERANCE_MM:
        status, reason = Status.OK.value, ""
    elif exact and not blocking:
        status = Status.NOT_CONVERGED.value
        reason = (
            f"the target lies in the finger's reach, but the damped least squares stopped "
            f"{error:.4g} mm from it after {total} iterations"
        )
    else:
        active = [
            name
            for name, value, low, high in zip(
                ("theta2", "theta6", "theta7"), best.x, lo, hi, strict=True
            )
            if value <= low or value >= high
        ]
        bound = (" (" + ", ".join(active) + " on a limit)") if active else ""
        if not blocking:
            status = Status.UNREACHABLE.value
            reason = (
                f"finger {finger + 1} cannot reach the target within its joint limits "
                f"({limits_text}): the nearest fingertip position is {error:.4g} mm away{bound}; "
                "q is that nearest pose"
            )
        elif free_found:
            status = Status.UNREACHABLE.value
            reason = (
                f"finger {finger + 1} cannot reach the target within its joint limits "
                f"({limits_text}), and its nearest pose interferes ({blocking}): q is the "
                f"nearest pose free of interference found, {error:.4g} mm from the target{bound}"
            )
        else:
            status = Status.INTERFERENCE.value
            reason = (
                f"finger {finger + 1} cannot reach the target within its joint limits, and its "
                f"nearest pose interferes ({blocking}); no pose free of interference was found "
                "near it; q is that pose"
            )
    tip = rotation @ tip_b + origin if frame == "palm" else tip_b
    return FingertipIKResult(
        finger=finger, frame=frame, target=_read_only(point), q=_read_only(q),
        tip=_read_only(tip), ok=status == Status.OK.value, status=status, reason=reason,
        tip_error=error, iterations=total,
    )  # fmt: skip


def _rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class _Verdict:
    hits: np.ndarray  # (M,) bool: the pose interferes
    result: object  # the InterferenceResult of the batch
    finger: int

    def reason(self, m: int) -> str:
        """The worst pair of pose m that involves the solved finger, in words."""
        mine = [p for p in self.result.pairs_at(m) if self.finger in (p.finger_a, p.finger_b)]
        return mine[0].description if mine else str(self.result.reason[m])


class _InterferenceCheck:
    """Interference of the solved finger at (theta1, x) for a batch of x = (theta2, theta6,
    theta7) ``(M, 3)``: with itself and the palm, and with the other fingers of ``posture``."""

    def __init__(self, params: HandParams, finger: int, theta1: float, posture) -> None:
        self.params, self.finger, self.theta1, self.posture = params, finger, theta1, posture

    def __call__(self, x: np.ndarray) -> _Verdict:
        q = np.column_stack([np.full(len(x), self.theta1), x])
        if self.posture is None:
            result = finger_interference(q, self.params, finger=self.finger)
            status = np.asarray(result.finger_status)
        else:
            hand_q = np.repeat(self.posture[None], len(x), axis=0)
            hand_q[:, self.finger] = q
            result = hand_interference(hand_q, self.params)
            status = np.asarray(result.finger_status)[:, self.finger]
        return _Verdict(hits=status == Status.INTERFERENCE.value, result=result, finger=self.finger)


#: The nearest free pose: table poses nearest the target tried as seeds, points on the way from
#: the start to each interfering solution, and damped least-squares iterations with trial steps
#: (damping factors x step fractions) kept only where the finger is free.
_FREE_TABLE_NODES = 11
_FREE_TABLE_SEEDS = 12
_FREE_PATH_POINTS = 16
_FREE_ITERATIONS = 12
_FREE_STARTS = 2
_FREE_DAMPING = (1e-6, 1e-2, 1.0)
_FREE_FRACTIONS = (1.0, 0.5, 0.25, 0.0625)
#: the pattern's first step and the step (rad) below which a start stops
_FREE_PATTERN_STEP = 0.05
_FREE_PATTERN_MIN = 2e-4


@lru_cache(maxsize=32)
def _free_table(params: HandParams) -> tuple[np.ndarray, np.ndarray]:
    """A grid of the (theta2, theta6, theta7) box ``(G, 3)`` and its fingertips at theta1
    home ``(G, 3)`` in B (the seeds of the nearest free pose)."""
    limits = _constants(params).limits
    axes = [np.linspace(lo, hi, _FREE_TABLE_NODES) for lo, hi in limits[1:]]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    tips = _tip(grid, params.finger, finger_model(params.finger))
    return _read_only(grid), _read_only(tips)


def _nearest_free_pose(
    p_h: np.ndarray,
    start: np.ndarray,
    solutions: list[np.ndarray],
    params: HandParams,
    consts: _HandConstants,
    checker: _InterferenceCheck,
) -> _Run | None:
    """The pose free of interference (within the limits) whose fingertip is nearest ``p_h``.

    Seeds: the table poses whose fingertips are nearest, and the points on the way from
    ``start`` to each (interfering) solution, refined where the way first interferes. From the
    best few free seeds, a descent on the fingertip distance whose trial steps (damped
    Gauss-Newton steps and a pattern of single-joint and steepest-descent steps, halved when
    none helps) are kept only where the finger stays free; it slides along the boundary of the
    free set. A local search, not a proof: None if no seed is free.
    """
    design = params.finger
    k = finger_model(design)
    lo, hi = consts.limits[1:, 0], consts.limits[1:, 1]
    grid, tips = _free_table(params)
    order = np.argsort(np.linalg.norm(tips - p_h, axis=-1))[:_FREE_TABLE_SEEDS]
    fractions = np.linspace(0.0, 1.0, _FREE_PATH_POINTS + 1)
    paths = [start + fractions[:, None] * (x - start) for x in solutions]
    seeds = np.concatenate([grid[order], *paths], axis=0)
    verdict = checker(seeds)
    hits = verdict.hits
    # refine each path between its last free point before the first interfering one and that
    # point: the boundary of the free set on the way to the solution
    table = len(order)
    finer = []
    for n, path in enumerate(paths):
        path_hits = hits[table + n * len(fractions) : table + (n + 1) * len(fractions)]
        if path_hits[0] or not np.any(path_hits):
            continue
        first = int(np.argmax(path_hits))
        finer.append(path[first - 1] + fractions[:, None] * (path[first] - path[first - 1]))
    if finer:
        more = np.concatenate(finer, axis=0)
        seeds = np.concatenate([seeds, more], axis=0)
        hits = np.concatenate([hits, checker(more).hits])
    free = seeds[~hits]
    if free.size == 0:
        return None
    errors = np.linalg.norm(_tip(free, design, k) - p_h, axis=-1)
    # a few of the best free seeds, far enough apart to be different starts
    chosen: list[np.ndarray] = []
    for index in np.argsort(errors):
        if all(np.max(np.abs(free[index] - c)) > 0.05 for c in chosen):
            chosen.append(free[index])
        if len(chosen) == _FREE_STARTS:
            break
    xs = np.array(chosen)
    costs = np.sum((_tip(xs, design, k) - p_h) ** 2, axis=-1)
    steps = np.full(len(xs), _FREE_PATTERN_STEP)
    iterations = 0
    for _ in range(_FREE_ITERATIONS):
        active = (steps >= _FREE_PATTERN_MIN) & (costs > (0.1 * IK_TIP_TOLERANCE_MM) ** 2)
        if not np.any(active):
            break
        iterations += 1
        trials, owner = [], []
        for n in np.flatnonzero(active):
            x = xs[n]
            tip, jac = _tip_and_jacobian(x, design, k)
            grad = jac.T @ (tip - p_h)
            normal = jac.T @ jac
            scale = np.diag(np.diag(normal)) + 1e-12 * np.eye(3)
            moves = [
                f * -np.linalg.solve(normal + lam * scale, grad)
                for lam in _FREE_DAMPING
                for f in _FREE_FRACTIONS
            ]
            # a pattern: each joint alone, and the steepest descent, by the current step
            moves += [sign * steps[n] * axis for axis in np.eye(3) for sign in (1.0, -1.0)]
            norm = float(np.linalg.norm(grad))
            if norm > 0.0:
                moves.append(-steps[n] * grad / norm)
            trials += [np.clip(x + m, lo, hi) for m in moves]
            owner += [n] * len(moves)
        trials = np.array(trials)
        owner = np.array(owner)
        t_cost = np.sum((_tip(trials, design, k) - p_h) ** 2, axis=-1)
        better = t_cost < costs[owner] * (1.0 - 1e-12)
        ok = np.zeros(len(trials), dtype=bool)
        if np.any(better):
            ok[better] = ~checker(trials[better]).hits
        for n in np.flatnonzero(active):
            mine = ok & (owner == n)
            if np.any(mine):
                index = int(np.argmin(np.where(mine, t_cost, np.inf)))
                xs[n], costs[n] = trials[index], t_cost[index]
            else:
                steps[n] *= 0.5
    best = int(np.argmin(costs))
    x, cost = xs[best], float(costs[best])
    return _Run(x, math.sqrt(cost), iterations, True)

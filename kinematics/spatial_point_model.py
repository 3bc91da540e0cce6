"""Route (b): the full 3D point model of the Hamon finger, every loop closed in closed form.

This module is the engine behind :mod:`kinematics.spherical_finger`; its functions are internal
(the public API and the frame conventions are documented there and in
``kinematics/README.md``). It builds every named point from q = (theta1, theta2,
theta6, theta7) by vector geometry only — no printed ratio of the paper is used — and it is
written so that every operation is analytic: evaluated at complex q + i h e_j it returns, in the
imaginary part, h times the exact derivative (complex-step differentiation). J and the actuator
torques are obtained that way, to machine precision.

Construction, in the proximal frame F (the frame of the link that turns about O1; F equals the
finger base frame B at home, and B-coordinates are F-coordinates turned by theta1 - theta1_home
about the O1 axis):

1. Spherical 4R: u3 = R2 Rz(theta2) Rx(alpha) (0, 0, -1); u4 by the half-turn construction of the
   parallelogram mode (:func:`kinematics.spherical_4r.parallelogram_u4`).
2. Coupler frame at P6 = (O3 + O4)/2: y along O3 -> O4 (the O6 axis), z along P6 -> C.
3. Phalanges: intermediate = coupler frame turned by theta6 about y (Eq 11); distal = that turned
   by theta7 - (pi - delta7) about the O7 axis (parallel to O6's).
4. Five-bar plane = plane (C, P1, P6) with unit normal V (the P2 and P5 axes, and V1).
5. RSSR (P5, P7, P8, O7): P7 on the circle of radius a2 about the P5 axis, |P7 - P8| = b2.
6. Five-bar (P2, P3, P4, P5): P3 on the circle of radius a1 about the P2 axis, |P3 - P4| = b1.
7. Actuator: P9 on the psi2 link, P11 on the palm, d0 = |P9 - P11|.

Each closure ``A cos(x) + B sin(x) = K`` is solved for (cos x, sin x) algebraically on a fixed root
chosen once at home (the design's assembly mode), so the solution is the continuous continuation
of the home assembly as long as no dead point (two roots meeting) is crossed; dead points give
``Status.SINGULAR`` and an empty discriminant ``Status.CANNOT_ASSEMBLE``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.spherical_4r import (
    MODE_CHANGE_TOLERANCE,
    _theta3_from_u4,
    _theta5_from_u4,
    crank1_direction,
    parallelogram_u4,
)
from kinematics.spherical_finger_params import (
    SphericalFingerParams,
    _Constants,
    home_angles,
)
from kinematics.status import Status

#: s / r below this (s = sqrt(r^2 - K^2), the separation of the two roots of a loop closure,
#: relative to r = |(A, B)|) counts as a dead point of the RSSR or of the five-bar: the two
#: assembly modes are within ~1e-6 rad of each other and the loop's velocity ratios blow up.
DEAD_POINT_TOLERANCE: float = 1.0e-6
#: sin(angle P1 C P6) below this: the five-bar plane (C, P1, P6) is undefined.
PLANE_TOLERANCE: float = 1.0e-9

_EX = np.array([1.0, 0.0, 0.0])
_EY = np.array([0.0, 1.0, 0.0])
_EZ = np.array([0.0, 0.0, 1.0])

#: every named point, in the order of :attr:`Chain.points` (O1 = P1 = P2; O6 = P6 = P5; V1 = C).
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


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) . (..., 3) -> (...,), without complex conjugation (complex-step safe)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3) x (..., 3) -> (..., 3), broadcasting."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    out[..., 0] = ay * bz - az * by
    out[..., 1] = az * bx - ax * bz
    out[..., 2] = ax * by - ay * bx
    return out


def _scale(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.asarray(s)[..., None] * v


def _solve_closure(a, b, k, sigma):
    """(cos x, sin x) with a cos x + b sin x = k on root ``sigma``; and the discriminant.

    Returns (cos, sin, disc, r2), disc = a^2 + b^2 - k^2 (>= 0 when the loop closes). Where disc < 0
    (real part) it is clamped to 0 for real input, so the values there are finite but meaningless
    (the caller flags them).
    """
    r2 = a * a + b * b
    disc = r2 - k * k
    if np.iscomplexobj(disc):
        root = np.sqrt(disc)
    else:
        root = np.sqrt(np.maximum(disc, 0.0))
    cos_x = (a * k - sigma * b * root) / r2
    sin_x = (b * k + sigma * a * root) / r2
    return cos_x, sin_x, disc, r2


def _root_margin(disc: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """sqrt(disc / r2) (real parts): the relative separation of a closure's two roots, in
    [0, 1]; 0 where the loop cannot close (disc < 0) or is degenerate (r2 = 0). Where an earlier
    loop failed, the complex inputs are meaningless; the margin is still finite."""
    disc, r2 = np.real(disc), np.real(r2)
    return np.sqrt(np.clip(disc, 0.0, None) / np.where(r2 > 0.0, r2, np.inf))


@dataclass
class Chain:
    """Everything one evaluation produces (internal; arrays broadcast to the batch shape).

    Points are in the base frame B (mm). ``real`` parts are the geometry; for complex input
    the imaginary parts carry h * derivative.
    """

    s_points: np.ndarray  # (..., 4, 3) S1..S4
    p9: np.ndarray  # (..., 3)
    d0: np.ndarray  # (...,)
    normals: np.ndarray  # (..., 4, 3) n1..n4, unit (real part for complex input)
    points: np.ndarray | None  # (..., len(POINT_NAMES), 3) (full evaluations only)
    frames: np.ndarray | None  # (..., len(LINK_NAMES), 4, 4)
    angles: dict[str, np.ndarray] | None  # theta3, theta5, psi1, psi2, psi5, psi6, v1 (rad)
    margins: dict[str, np.ndarray]  # mode, plane, rssr, five_bar (real)
    discriminants: dict[str, np.ndarray]  # rssr, five_bar (real)


def derive_constants(params: SphericalFingerParams) -> _Constants:
    """Pose-independent data of a design, checking that every loop closes at home.

    Raises:
        ValueError: a loop cannot be assembled at home (naming the loop and the rule), or home is
            a dead point of a loop, or P9 coincides with P11.
    """
    alpha, eta = params.alpha, params.eta
    radius = params.l1 / (2.0 * np.sin(alpha / 2.0))
    rho = radius * np.sin(eta / 2.0)
    z1 = radius * np.cos(eta / 2.0)
    h = home_angles(params)
    home = np.array([h["theta1"], h["theta2"], h["theta6"], h["theta7"]])
    th1h = h["theta1"]
    p1 = np.array([z1 * np.cos(th1h), 0.0, -z1 * np.sin(th1h)])
    o2 = p1 - rho * _EY
    o5 = p1 + rho * _EY
    u2, u5 = o2 / radius, o5 / radius
    c_hat1 = -p1 / z1
    x2 = np.cross(_EY, c_hat1)
    x2 = x2 / np.linalg.norm(x2)
    z2 = -u2
    y2 = np.cross(z2, x2)
    r2_in_f = np.column_stack([x2, y2, z2])
    # P11 on the palm: at angle theta1_home from P1 -> C about the O1 axis, on the palm side
    # that makes theta1 grow as the finger closes (u11 = Ry(-theta1_home) c_hat1).
    c, s = np.cos(-th1h), np.sin(-th1h)
    u11 = np.array([c * c_hat1[0] + s * c_hat1[2], 0.0, -s * c_hat1[0] + c * c_hat1[2]])
    p11 = p1 + params.c0 * u11

    provisional = _Constants(
        radius=radius, z1=z1, half_eta_chord=rho, home=home, p1=p1, u2=u2, u5=u5,
        r2_in_f=r2_in_f, c_hat1=c_hat1, n1_local=_EX, n2_local=_EX, p11=p11,
        sigma_rssr=1.0, sigma_five_bar=1.0,
    )  # fmt: skip
    th = [np.array(v) for v in home]

    def pick_root(chains: dict, line: tuple[str, str], ends: tuple[str, str], open_: bool):
        """The root sigma whose assembly has both ``ends`` on the same side of ``line`` (in the
        finger plane at home, normal +y) when ``open_``, on opposite sides otherwise."""

        def side(p: dict, name: str) -> float:
            direction = p[line[1]] - p[line[0]]
            return float(_dot(_cross(direction, p[name] - p[line[0]]), _EY))

        chosen = None
        for sg, chain in chains.items():
            p = dict(zip(POINT_NAMES, chain.points, strict=True))
            same = side(p, ends[0]) * side(p, ends[1]) > 0
            if same == open_:
                chosen = sg
        return chosen

    # RSSR at home: choose the root by the assembly mode.
    chains = {
        sg: _evaluate(*th, params, _with_sigmas(provisional, sg, 1.0), full=True)
        for sg in (1.0, -1.0)
    }
    probe = chains[1.0]
    pts = dict(zip(POINT_NAMES, probe.points, strict=True))
    disc_rssr = float(probe.discriminants["rssr"])
    if disc_rssr < 0.0:
        reach = float(np.linalg.norm(pts["P8"] - pts["P5"]))
        raise ValueError(
            "the RSSR loop (P5, P7, P8, O7) cannot be assembled at home with "
            f"l2={params.l2}, a2={params.a2}, b2={params.b2}, c2={params.c2}, "
            f"delta7={params.delta7}: the rule |b2 - a2| <= |P5 P8| <= a2 + b2 fails "
            f"(|P5 P8| = {reach:.6g} mm)"
        )
    if float(probe.margins["rssr"]) < 1e3 * DEAD_POINT_TOLERANCE:
        raise ValueError(
            "the RSSR loop (P5, P7, P8, O7) is at a dead point at home "
            "(its two assembly modes coincide); change a2, b2, c2, l2 or delta7"
        )
    sigma_rssr = pick_root(chains, ("O6", "O7"), ("P7", "P8"), params.rssr_assembly == "open")
    if sigma_rssr is None:  # P8 or P7 on the phalanx line: the mode is ambiguous
        raise ValueError("rssr_assembly is ambiguous at home: P7 or P8 lies on the line O6O7")

    chains = {
        sg: _evaluate(*th, params, _with_sigmas(provisional, sigma_rssr, sg), full=True)
        for sg in (1.0, -1.0)
    }
    probe = chains[1.0]
    pts = dict(zip(POINT_NAMES, probe.points, strict=True))
    if float(probe.discriminants["five_bar"]) < 0.0:
        reach = float(np.linalg.norm(pts["P4"] - pts["P1"]))
        raise ValueError(
            "the five-bar loop (P2, P3, P4, P5) cannot be assembled at home with "
            f"l1={params.l1}, a1={params.a1}, b1={params.b1}, c1={params.c1}: the rule "
            f"|b1 - a1| <= |P2 P4| <= a1 + b1 fails (|P2 P4| = {reach:.6g} mm)"
        )
    if float(probe.margins["five_bar"]) < 1e3 * DEAD_POINT_TOLERANCE:
        raise ValueError(
            "the five-bar loop (P2, P3, P4, P5) is at a dead point at home "
            "(its two assembly modes coincide); change a1, b1, c1 or l1"
        )
    sigma_five_bar = pick_root(
        chains, ("P1", "P6"), ("P3", "P4"), params.five_bar_assembly == "open"
    )
    if sigma_five_bar is None:
        raise ValueError("five_bar_assembly is ambiguous at home: P3 or P4 lies on the line P1P6")

    final = _with_sigmas(provisional, sigma_rssr, sigma_five_bar)
    chain = _evaluate(*th, params, final, full=True)
    if not float(chain.d0) > 1e-9:
        raise ValueError(
            f"the actuator cannot be assembled at home: P9 coincides with P11 (a0={params.a0}, "
            f"c0={params.c0}, lever_angle={params.lever_angle}); rule: d0 > 0"
        )
    # n1, n2: body-fixed on the cranks, parallel to n3 at home (the text's definition of m1, m2).
    n3_home = chain.normals[2]
    u3h = chain.points[POINT_NAMES.index("O3")] / radius
    u4h = chain.points[POINT_NAMES.index("O4")] / radius
    frame1 = _crank_frame(u2, u3h, alpha)
    frame2 = _crank_frame(u5, u4h, alpha)
    return _Constants(
        radius=radius, z1=z1, half_eta_chord=rho, home=home, p1=p1, u2=u2, u5=u5,
        r2_in_f=r2_in_f, c_hat1=c_hat1, n1_local=frame1.T @ n3_home,
        n2_local=frame2.T @ n3_home, p11=p11, sigma_rssr=sigma_rssr,
        sigma_five_bar=sigma_five_bar,
    )  # fmt: skip


def _with_sigmas(k: _Constants, sigma_rssr: float, sigma_five_bar: float) -> _Constants:
    return _Constants(**{**k.__dict__, "sigma_rssr": sigma_rssr, "sigma_five_bar": sigma_five_bar})


def _crank_frame(axis: np.ndarray, tip: np.ndarray, alpha: float) -> np.ndarray:
    """(..., 3, 3) body frame of a crank: columns axis (C -> O2 or O5), p (towards O3 / O4), x."""
    p = (tip - np.cos(alpha) * axis) / np.sin(alpha)
    axis_b = np.broadcast_to(axis, p.shape)
    return np.stack([axis_b, p, _cross(axis_b, p)], axis=-1)


def _frame(x: np.ndarray, y: np.ndarray, z: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """4x4 homogeneous frames (..., 4, 4) from axis columns and origin (all (..., 3))."""
    x, y, z, origin = np.broadcast_arrays(x, y, z, origin)
    top = np.stack([x, y, z, origin], axis=-1)  # (..., 3, 4)
    bottom = np.zeros((*top.shape[:-2], 1, 4))
    bottom[..., 0, 3] = 1.0
    return np.concatenate([top, bottom], axis=-2)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.sqrt(_dot(v, v))[..., None]


def _evaluate(
    th1: np.ndarray,
    th2: np.ndarray,
    th6: np.ndarray,
    th7: np.ndarray,
    params: SphericalFingerParams,
    k: _Constants,
    *,
    full: bool = False,
) -> Chain:
    """Evaluate the point model at broadcastable joint angles (real or complex), rad.

    ``full`` adds every named point, the link frames, the passive angles and the residual
    inputs (real evaluations only). Without it only S1..S4, P9, d0, the contact normals (real
    parts) and the loop margins are returned: the lean path used for the complex-step
    derivatives.
    """
    p = params
    real = not any(np.asarray(t).dtype.kind == "c" for t in (th1, th2, th6, th7))
    alpha, eta = p.alpha, p.eta
    radius, z1, rho = k.radius, k.z1, k.half_eta_chord

    # 1. spherical 4R (frame F). u3 from the paper's chain, u4 by the half-turn construction.
    u3 = crank1_direction(th2, alpha) @ k.r2_in_f.T
    u4 = parallelogram_u4(k.u2, u3, k.u5)
    o2 = radius * k.u2
    o5 = radius * k.u5
    o3 = radius * u3
    o4 = radius * u4

    # 2. coupler frame at P6.
    p6 = 0.5 * (o3 + o4)
    y_c = (o4 - o3) / (2.0 * rho)
    z_c = -p6 / z1
    x_c = _cross(y_c, z_c)

    # 3. phalanges (Eq 11: Rot_y(theta6) in the coupler frame; Eq 12 with the delta7 offset).
    c6, s6 = np.cos(th6), np.sin(th6)
    e_int = _scale(s6, x_c) + _scale(c6, z_c)
    n_int = _scale(c6, x_c) - _scale(s6, z_c)
    phi7 = th7 - (np.pi - p.delta7)
    c7, s7 = np.cos(phi7), np.sin(phi7)
    e_d = _scale(c7, e_int) + _scale(s7, n_int)
    n_d = _scale(c7, n_int) - _scale(s7, e_int)
    o7 = p6 + p.l2 * e_int
    p8 = o7 + p.c2 * (np.cos(p.delta7) * e_d - np.sin(p.delta7) * n_d)
    s3 = p6 + p.k3 * e_int + p.q3 * y_c
    s4 = o7 + p.k4 * e_d + p.q4 * y_c
    s1 = o2 + (p.k1 / p.l1) * (o3 - o2)
    s2 = o5 + (p.k2 / p.l1) * (o4 - o5)

    # 4. five-bar plane (C, P1, P6); V oriented as +y at home.
    p1 = k.p1
    normal = _cross(p6, p1)
    normal_sq = _dot(normal, normal)
    v = normal / np.sqrt(normal_sq)[..., None]
    c_hat1 = k.c_hat1
    w1 = _cross(c_hat1, v)
    c_hat6 = z_c
    w6 = _cross(c_hat6, v)

    # 5. RSSR: P7 = P6 + a2 (cos psi5 c_hat6 + sin psi5 w6), |P7 - P8| = b2.
    dd = p6 - p8
    cos5, sin5, disc_rssr, r2_rssr = _solve_closure(
        2.0 * p.a2 * _dot(dd, c_hat6), 2.0 * p.a2 * _dot(dd, w6),
        p.b2**2 - p.a2**2 - _dot(dd, dd), k.sigma_rssr,
    )  # fmt: skip
    e7 = _scale(cos5, c_hat6) + _scale(sin5, w6)
    cb, sb = np.cos(p.rocker_angle), np.sin(p.rocker_angle)
    e4 = cb * e7 + sb * _cross(e7, v)
    p7 = p6 + p.a2 * e7
    p4 = p6 + p.c1 * e4

    # 6. five-bar: P3 = P1 + a1 (cos psi2 c_hat1 + sin psi2 w1), |P3 - P4| = b1.
    dd = p1 - p4
    cos2, sin2, disc_fb, r2_fb = _solve_closure(
        2.0 * p.a1 * _dot(dd, c_hat1), 2.0 * p.a1 * _dot(dd, w1),
        p.b1**2 - p.a1**2 - _dot(dd, dd), k.sigma_five_bar,
    )  # fmt: skip
    e3 = _scale(cos2, c_hat1) + _scale(sin2, w1)
    cl, sl = np.cos(p.lever_angle), np.sin(p.lever_angle)
    e9 = cl * e3 + sl * _cross(e3, v)
    p3 = p1 + p.a1 * e3
    p9 = p1 + p.a0 * e9

    # 7. to the base frame: turn by delta = theta1 - theta1_home about the O1 axis (+y through P1).
    delta = th1 - k.home[0]
    cd, sd = np.cos(delta), np.sin(delta)

    batch = np.broadcast_shapes(np.shape(th1), np.shape(th2), np.shape(th6), np.shape(th7))
    cd = np.broadcast_to(cd, batch)
    sd = np.broadcast_to(sd, batch)

    def to_base(points: np.ndarray) -> np.ndarray:
        """F -> B for points (..., [n,] 3) whose leading axes are the full batch shape."""
        rel = points - p1
        extra = rel.ndim - 1 - cd.ndim
        c = cd.reshape(cd.shape + (1,) * extra)
        s = sd.reshape(sd.shape + (1,) * extra)
        x = c * rel[..., 0] + s * rel[..., 2]
        z = -s * rel[..., 0] + c * rel[..., 2]
        return np.stack(np.broadcast_arrays(x, rel[..., 1], z), axis=-1) + p1

    def rotate(vec: np.ndarray) -> np.ndarray:
        return to_base(vec + p1) - p1

    s_points = to_base(np.stack(np.broadcast_arrays(s1, s2, s3, s4), axis=-2))
    p9_b = to_base(p9)
    diff = p9_b - k.p11
    d0 = np.sqrt(_dot(diff, diff))

    # margins and discriminants (real parts).
    u35 = _cross(u3, k.u5)
    mode_margin = np.abs(np.real(_dot(u4, u35) / np.sqrt(_dot(u35, u35))))
    plane_margin = np.real(np.sqrt(normal_sq)) / z1**2
    margins = {
        "mode": mode_margin,
        "plane": plane_margin,
        "rssr": _root_margin(disc_rssr, r2_rssr),
        "five_bar": _root_margin(disc_fb, r2_fb),
    }
    discriminants = {"rssr": np.real(disc_rssr), "five_bar": np.real(disc_fb)}

    # Contact normals: real parts (for complex-step input, the real part is the value at q).
    frame1 = _crank_frame(k.u2, u3, alpha)
    frame2 = _crank_frame(k.u5, u4, alpha)
    n1 = frame1 @ k.n1_local
    n2 = frame2 @ k.n2_local
    normals = np.real(rotate(np.stack(np.broadcast_arrays(n1, n2, n_int, n_d), axis=-2)))

    points = frames = angles = None
    if full:
        if not real:
            raise ValueError("full evaluation is for real joint angles only")
        tip = o7 + p.l3 * e_d
        p10 = 0.5 * (p9 + rotate_back(k.p11, cd, sd, p1))
        zero = np.zeros(3)
        shape = np.broadcast_shapes(np.shape(th1), np.shape(th2), np.shape(th6), np.shape(th7))
        named_f = {
            "C": zero, "O1": p1, "O2": o2, "O3": o3, "O4": o4, "O5": o5, "O6": p6, "O7": o7,
            "P1": p1, "P2": p1, "P3": p3, "P4": p4, "P5": p6, "P6": p6, "P7": p7, "P8": p8,
            "P9": p9, "P10": p10, "P11": rotate_back(k.p11, cd, sd, p1),
            "S1": s1, "S2": s2, "S3": s3, "S4": s4, "V1": zero, "tip": tip,
        }  # fmt: skip
        stacked = np.stack([np.broadcast_to(named_f[n], (*shape, 3)) for n in POINT_NAMES], axis=-2)
        points = to_base(stacked)

        # Frames: axes in F, rotated to B. Origins from the base-frame points.
        pb = dict(zip(POINT_NAMES, np.moveaxis(points, -2, 0), strict=True))
        frame1 = _crank_frame(k.u2, u3, alpha)
        frame2 = _crank_frame(k.u5, u4, alpha)
        rod = _unit(p8 - p7)
        rod_y = _unit(v - _scale(_dot(v, rod), rod))
        act = _unit(pb["P9"] - pb["P11"])
        act_y = _unit(_EY - _scale(_dot(_EY, act), act))
        axes_f = {
            "proximal": (_EX, _EY, _EZ),
            "crank_1": (frame1[..., 0], frame1[..., 1], frame1[..., 2]),
            "crank_2": (frame2[..., 0], frame2[..., 1], frame2[..., 2]),
            "coupler": (x_c, y_c, z_c),
            "intermediate": (n_int, y_c, e_int),
            "distal": (n_d, y_c, e_d),
            "cross_1": (_cross(v, c_hat1), v, c_hat1),
            "cross_6": (_cross(v, c_hat6), v, c_hat6),
            "lever": (e3, v, _cross(e3, v)),
            "five_bar_coupler": (_unit(p4 - p3), v, _cross(_unit(p4 - p3), v)),
            "rocker": (e7, v, _cross(e7, v)),
            "rssr_rod": (rod, rod_y, _cross(rod, rod_y)),
        }
        origins = {
            "proximal": "C", "crank_1": "C", "crank_2": "C", "coupler": "P6",
            "intermediate": "O6", "distal": "O7", "cross_1": "P1", "cross_6": "P6",
            "lever": "P2", "five_bar_coupler": "P3", "rocker": "P5", "rssr_rod": "P7",
        }  # fmt: skip
        # All F-frame axes rotated to B in one call: (..., 12 links, 3 axes, 3).
        f_links = [name for name in LINK_NAMES if name in axes_f]
        stacked_axes = np.stack(
            [np.broadcast_to(a, (*shape, 3)) for name in f_links for a in axes_f[name]], axis=-2
        )
        rotated = rotate(stacked_axes).reshape((*shape, len(f_links), 3, 3))
        frames = np.zeros((*shape, len(LINK_NAMES), 4, 4))
        frames[..., 3, 3] = 1.0
        for index, name in enumerate(LINK_NAMES):
            if name == "palm":
                frames[..., index, :3, :3] = np.eye(3)
            elif name == "actuator_cylinder":
                frames[..., index, :, :] = _frame(act, act_y, _cross(act, act_y), pb["P11"])
            elif name == "actuator_rod":
                frames[..., index, :, :] = _frame(-act, act_y, _cross(-act, act_y), pb["P9"])
            else:
                k_link = f_links.index(name)
                frames[..., index, :3, :3] = np.swapaxes(rotated[..., k_link, :, :], -1, -2)
                frames[..., index, :3, 3] = pb[origins[name]]

        u4_r2 = u4 @ k.r2_in_f
        angles = {
            "theta3": _theta3_from_u4(np.broadcast_to(th2, u4_r2.shape[:-1]), alpha, u4_r2),
            "theta5": _theta5_from_u4(eta, u4_r2),
            "psi1": np.arctan2(_dot(_cross(_EY, v), c_hat1), _dot(_EY, v)),
            "psi6": np.arctan2(_dot(_cross(y_c, v), c_hat6), _dot(y_c, v)),
            "v1": np.pi - np.arctan2(np.sqrt(normal_sq), _dot(p1, p6)),
            "psi2": np.arctan2(sin2, cos2),
            "psi5": np.arctan2(sin5, cos5),
        }
    return Chain(
        s_points=s_points, p9=p9_b, d0=d0, normals=normals, points=points, frames=frames,
        angles=angles, margins=margins, discriminants=discriminants,
    )  # fmt: skip


@dataclass
class Kinetostatics:
    """Contact Jacobian and actuator-length gradient at a batch of poses (internal).

    Attributes (``...`` = the broadcast batch shape of the joint angles):
        jacobian: (..., 4, 4) mm, J[i, j] = n_i . dS_i/dq_j.
        d0: (...,) mm.   d0_gradient: (..., 4) mm/rad.
        margins, discriminants: as in :class:`Chain`, each (...,).
    """

    jacobian: np.ndarray
    d0: np.ndarray
    d0_gradient: np.ndarray
    margins: dict[str, np.ndarray]
    discriminants: dict[str, np.ndarray]


def kinetostatics(
    th1: np.ndarray,
    th2: np.ndarray,
    th6: np.ndarray,
    th7: np.ndarray,
    params: SphericalFingerParams,
    k: _Constants,
    step: float = 1.0e-30,
) -> Kinetostatics:
    """J and grad d0 at broadcastable real joint angles (rad), by complex step, in frame F.

    The same construction as :func:`_evaluate` (steps 1-7), with two shortcuts that change no
    result: (i) J and d0 are invariant under the rigid turn about O1 that maps F to B, so
    everything is computed in the proximal frame F; the theta1 column is analytic,
    dS_i/dtheta1 = e_y x (S_i - P1) and dd0/dtheta1 = (P9 - P11) . (e_y x (P9 - P1)) / d0 (the
    palm point P11 turns by -(theta1 - theta1_home) in F); (ii) one complex evaluation with a
    trailing axis of 3 perturbations (theta2, theta6, theta7) gives the other columns, with each
    sub-result computed on the smallest batch it depends on (the 4R on theta2 only). The
    contact normals and margins are taken from the real parts. A test checks this against
    central differences of :func:`_evaluate` in frame B.
    """
    p = params
    alpha = p.alpha
    radius, z1, rho = k.radius, k.z1, k.half_eta_chord
    pert = 1j * step * np.eye(3)
    t2 = np.asarray(th2, dtype=float)[..., None] + pert[0]
    t6 = np.asarray(th6, dtype=float)[..., None] + pert[1]
    t7 = np.asarray(th7, dtype=float)[..., None] + pert[2]

    # 1-2. spherical 4R and coupler frame: batch of theta2 only, (..., 3) perturbations.
    u3 = crank1_direction(t2, alpha) @ k.r2_in_f.T
    u4 = parallelogram_u4(k.u2, u3, k.u5)
    o2, o5 = radius * k.u2, radius * k.u5
    o3, o4 = radius * u3, radius * u4
    s1 = o2 + (p.k1 / p.l1) * (o3 - o2)
    s2 = o5 + (p.k2 / p.l1) * (o4 - o5)
    p6 = 0.5 * (o3 + o4)
    y_c = (o4 - o3) / (2.0 * rho)
    z_c = -p6 / z1
    x_c = _cross(y_c, z_c)

    # 3. phalanges.
    c6, s6 = np.cos(t6)[..., None], np.sin(t6)[..., None]
    e_int = s6 * x_c + c6 * z_c
    n_int = c6 * x_c - s6 * z_c
    phi7 = t7 - (np.pi - p.delta7)
    c7, s7 = np.cos(phi7)[..., None], np.sin(phi7)[..., None]
    e_d = c7 * e_int + s7 * n_int
    n_d = c7 * n_int - s7 * e_int
    o7 = p6 + p.l2 * e_int
    p8 = o7 + p.c2 * (np.cos(p.delta7) * e_d - np.sin(p.delta7) * n_d)
    s3 = p6 + p.k3 * e_int + p.q3 * y_c
    s4 = o7 + p.k4 * e_d + p.q4 * y_c

    # 4. five-bar plane.
    p1 = k.p1
    normal = _cross(p6, p1)
    normal_sq = _dot(normal, normal)
    v = normal / np.sqrt(normal_sq)[..., None]
    w1 = _cross(k.c_hat1, v)
    w6 = _cross(z_c, v)

    # 5. RSSR.
    dd = p6 - p8
    cos5, sin5, disc_rssr, r2_rssr = _solve_closure(
        2.0 * p.a2 * _dot(dd, z_c), 2.0 * p.a2 * _dot(dd, w6),
        p.b2**2 - p.a2**2 - _dot(dd, dd), k.sigma_rssr,
    )  # fmt: skip
    e7 = cos5[..., None] * z_c + sin5[..., None] * w6
    cb, sb = np.cos(p.rocker_angle), np.sin(p.rocker_angle)
    p4 = p6 + p.c1 * (cb * e7 + sb * _cross(e7, v))

    # 6. five-bar.
    dd = p1 - p4
    cos2, sin2, disc_fb, r2_fb = _solve_closure(
        2.0 * p.a1 * _dot(dd, k.c_hat1), 2.0 * p.a1 * _dot(dd, w1),
        p.b1**2 - p.a1**2 - _dot(dd, dd), k.sigma_five_bar,
    )  # fmt: skip
    e3 = cos2[..., None] * k.c_hat1 + sin2[..., None] * w1
    cl, sl = np.cos(p.lever_angle), np.sin(p.lever_angle)
    p9 = p1 + p.a0 * (cl * e3 + sl * _cross(e3, v))

    # 7. actuator, in F: P11 turned back by delta = theta1 - theta1_home about the O1 axis.
    delta = np.asarray(th1, dtype=float) - k.home[0]
    p11 = rotate_back(k.p11, np.cos(delta), np.sin(delta), p1)
    diff = p9 - p11[..., None, :]
    d0c = np.sqrt(_dot(diff, diff))
    d0 = np.real(d0c[..., 0])
    rel9 = np.real(p9[..., 0, :]) - p1
    tangent9 = np.stack([rel9[..., 2], np.zeros_like(rel9[..., 0]), -rel9[..., 0]], axis=-1)
    grad = np.concatenate(
        [(_dot(np.real(diff[..., 0, :]), tangent9) / d0)[..., None], d0c.imag / step], axis=-1
    )

    # Real parts (perturbation 0) for normals and margins.
    u3r, u4r = np.real(u3[..., 0, :]), np.real(u4[..., 0, :])
    n1 = _crank_frame(k.u2, u3r, alpha) @ k.n1_local
    n2 = _crank_frame(k.u5, u4r, alpha) @ k.n2_local
    normals = (n1, n2, np.real(n_int[..., 0, :]), np.real(n_d[..., 0, :]))
    columns = []
    for n_i, s_i in zip(normals, (s1, s2, s3, s4), strict=True):
        rel = np.real(s_i[..., 0, :]) - p1
        # e_y x rel = (rel_z, 0, -rel_x)
        col1 = n_i[..., 0] * rel[..., 2] - n_i[..., 2] * rel[..., 0]
        rest = _dot(n_i[..., None, :], s_i.imag) / step  # (..., 3)
        lead = np.broadcast_shapes(col1.shape, rest.shape[:-1])
        columns.append(
            np.concatenate(
                [np.broadcast_to(col1, lead)[..., None], np.broadcast_to(rest, (*lead, 3))],
                axis=-1,
            )
        )
    jacobian = np.stack(np.broadcast_arrays(*columns), axis=-2)

    u35 = _cross(u3r, k.u5)
    margins = {
        "mode": np.abs(_dot(u4r, u35) / np.sqrt(_dot(u35, u35))),
        "plane": np.sqrt(np.real(normal_sq[..., 0])) / z1**2,
        "rssr": _root_margin(disc_rssr[..., 0], r2_rssr[..., 0]),
        "five_bar": _root_margin(disc_fb[..., 0], r2_fb[..., 0]),
    }
    discriminants = {"rssr": np.real(disc_rssr[..., 0]), "five_bar": np.real(disc_fb[..., 0])}
    shape = jacobian.shape[:-2]
    return Kinetostatics(
        jacobian=jacobian, d0=np.broadcast_to(d0, shape),
        d0_gradient=np.broadcast_to(grad, (*shape, 4)),
        margins={n: np.broadcast_to(m, shape) for n, m in margins.items()},
        discriminants={n: np.broadcast_to(m, shape) for n, m in discriminants.items()},
    )  # fmt: skip


def rotate_back(p_base: np.ndarray, cd: np.ndarray, sd: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """A palm-fixed point (base frame) expressed in the proximal frame F: turn by -delta."""
    rel = p_base - p1
    x = cd * rel[0] - sd * rel[2]
    z = sd * rel[0] + cd * rel[2]
    return np.stack(np.broadcast_arrays(x, np.full_like(x, rel[1]), z), axis=-1) + p1


__all__ = [
    "DEAD_POINT_TOLERANCE",
    "LINK_NAMES",
    "LINK_POINTS",
    "MODE_CHANGE_TOLERANCE",
    "PLANE_TOLERANCE",
    "POINT_NAMES",
    "Status",
]

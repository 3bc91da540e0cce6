"""The Hamon finger's closed loops, one function per loop of the paper (route (b)).

Hamon, Chablat and Plestan (2021) split the finger's actuation into a spherical four-bar and four
loops (section 3.2): the virtual two-dof mechanism (Loop 1, joints O2, O3, P6, V1, P1), the RSSR
(Loop 2, P5, P6, O6, O7 with the ball joints P7, P8), the planar five-bar (Loop 3, P2, P3, P4, P5,
V1) and the actuating loop (Loop 4, P9, P10, P11 about O1). Each function below closes one of them
by vector geometry, on the assembly mode the design fixes at home, in the proximal frame F (the
frame of the link that turns about O1; F = the finger base frame B at home, see
``kinematics/README.md``). No printed ratio of the paper is used: the velocity ratios of the
paper (Eqs 9-52) are the derivatives of these closures, which
:mod:`kinematics.spherical_finger_model` takes by complex-step differentiation.

Every function is written for two kinds of numbers, so that one construction serves both a sweep
and a single pose:

* numpy arrays (real or complex, any broadcastable batch shape): the vectorised path of maps and
  batches;
* plain Python numbers (``float`` or ``complex``): the fast path of one pose, where numpy's
  per-call overhead would dominate.

A 3-vector is therefore a tuple ``(x, y, z)`` of components (each an array or a number), never a
``(..., 3)`` array, and the elementary functions come from a namespace ``m`` (:data:`NUMPY`,
:data:`NUMPY_COMPLEX`, :data:`PYTHON`, :data:`PYTHON_COMPLEX`). Everything is analytic (no branch
on a value, no ``abs``), so evaluated at q + i h e_j it carries h times the exact derivative in
its imaginary part.

Each closure ``a cos x + b sin x = k`` is solved on a fixed root ``sigma`` chosen once at home (the
design's assembly mode), so the solution is the continuation of the home assembly for as long as no
dead point (two roots meeting) is crossed. Its discriminant ``a^2 + b^2 - k^2`` and ``a^2 + b^2``
are returned so that the caller can tell a dead point (discriminant ~ 0) and an impossible
closure (< 0) apart; for real input a negative discriminant is clamped to 0 (finite, meaningless
values, flagged by the caller).
"""

from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, NamedTuple

import numpy as np

#: Elementary functions for each kind of number (``clamp`` keeps a real discriminant >= 0).
NUMPY = SimpleNamespace(
    sqrt=np.sqrt, cos=np.cos, sin=np.sin, atan2=np.arctan2, clamp=lambda x: np.maximum(x, 0.0),
    complex=False,
)  # fmt: skip
NUMPY_COMPLEX = SimpleNamespace(
    sqrt=np.sqrt, cos=np.cos, sin=np.sin, atan2=None, clamp=lambda x: x, complex=True
)
PYTHON = SimpleNamespace(
    sqrt=math.sqrt, cos=math.cos, sin=math.sin, atan2=math.atan2,
    clamp=lambda x: x if x > 0.0 else 0.0, complex=False,
)  # fmt: skip
PYTHON_COMPLEX = SimpleNamespace(
    sqrt=cmath.sqrt, cos=cmath.cos, sin=cmath.sin, atan2=None, clamp=lambda x: x, complex=True
)

Vec = tuple[Any, Any, Any]


# ----------------------------------------------------------------------------- vector helpers
def dot(a: Vec, b: Vec) -> Any:
    """a . b (no complex conjugation: complex-step safe)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: Vec, b: Vec) -> Vec:
    """a x b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(s: Any, a: Vec) -> Vec:
    return (s * a[0], s * a[1], s * a[2])


def combine(s: Any, a: Vec, t: Any, b: Vec) -> Vec:
    """s a + t b."""
    return (s * a[0] + t * b[0], s * a[1] + t * b[1], s * a[2] + t * b[2])


def along(origin: Vec, s: Any, direction: Vec) -> Vec:
    """origin + s direction."""
    return (
        origin[0] + s * direction[0],
        origin[1] + s * direction[1],
        origin[2] + s * direction[2],
    )


def unit(a: Vec, m: SimpleNamespace) -> Vec:
    return scale(1.0 / m.sqrt(dot(a, a)), a)


def as_vec(array: np.ndarray) -> Vec:
    """(..., 3) array -> component tuple (views, no copy)."""
    return (array[..., 0], array[..., 1], array[..., 2])


def as_array(vec: Vec, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """Component tuple -> (..., 3) array (broadcast to ``shape`` + (3,) when given)."""
    if shape is None:
        shape = np.broadcast_shapes(*(np.shape(c) for c in vec))
    out = np.empty((*shape, 3), dtype=np.result_type(*vec))
    out[..., 0], out[..., 1], out[..., 2] = vec
    return out


def solve_closure(a: Any, b: Any, k: Any, sigma: float, m: SimpleNamespace) -> tuple[Any, ...]:
    """(cos x, sin x, discriminant, a^2 + b^2) with ``a cos x + b sin x = k`` on root ``sigma``.

    The two roots are ``x = atan2(b, a) +- acos(k / sqrt(a^2 + b^2))``; written algebraically,
    ``cos x = (a k - sigma b s) / r2`` and ``sin x = (b k + sigma a s) / r2`` with
    ``s = sqrt(r2 - k^2)``, ``r2 = a^2 + b^2``: no angle is formed, so nothing branches.
    """
    r2 = a * a + b * b
    disc = r2 - k * k
    root = m.sqrt(m.clamp(disc))
    return (a * k - sigma * b * root) / r2, (b * k + sigma * a * root) / r2, disc, r2


def turn_in_plane(e: Vec, normal: Vec, angle: float) -> Vec:
    """``e`` turned by the constant ``angle`` (rad) about the unit ``normal`` (e . normal = 0):
    cos(angle) e + sin(angle) (e x normal)."""
    if angle == 0.0:
        return e
    c, s = math.cos(angle), math.sin(angle)
    (ex, ey, ez), (nx, ny, nz) = e, normal
    return (c * ex + s * (ey * nz - ez * ny), c * ey + s * (ez * nx - ex * nz),
            c * ez + s * (ex * ny - ey * nx))  # fmt: skip


# ------------------------------------------------------------------------------- the loops
@dataclass(frozen=True)
class FingerConstants:
    """What the loops need of a design, derived once (lengths mm, unit vectors in frame F).

    Built by :func:`kinematics.spherical_finger_model.finger_model`; documented there.
    """

    alpha: float
    radius: float  # R = l1 / (2 sin(alpha/2))
    z1: float  # |C P1| = |C P6| = R cos(eta/2) (Eq 40)
    half_eta_chord: float  # R sin(eta/2) = |P1 O2| = |P6 O3|
    p1: Vec  # P1 = O1 = P2
    u2: Vec  # C -> O2, unit
    u5: Vec  # C -> O5, unit
    x2: Vec  # R2's axes in F: x2, y2, z2 (z2 = O2 -> C)
    y2: Vec
    z2: Vec
    c_hat1: Vec  # P1 -> C, unit
    n1_local: Vec  # n1 in the crank-1 body frame (u2, p, u2 x p)
    n2_local: Vec  # n2 in the crank-2 body frame (u5, p, u5 x p)
    p11: Vec  # P11 in the base frame B (palm-fixed)
    theta1_home: float


class SphericalFourBar(NamedTuple):
    """The spherical 4R (O2, O3, O4, O5) and the coupler frame at P6 (frame F)."""

    o3: Vec
    o4: Vec
    u3: Vec  # C -> O3, unit
    u4: Vec  # C -> O4, unit
    p6: Vec  # chord midpoint of the coupler O3O4 (= O6 = P5)
    x_c: Vec  # coupler frame: y_c along O3 -> O4 (the O6 axis), z_c = P6 -> C, x_c = y_c x z_c
    y_c: Vec
    z_c: Vec
    mode_margin: Any  # |u4 . unit(u3 x u5)|: 0 at a mode-change point (real part)


def spherical_four_bar(theta2: Any, k: FingerConstants, m: SimpleNamespace) -> SphericalFourBar:
    """Close the spherical 4R for the crank angle theta2 (rad) on its parallelogram mode.

    Replaces Eq (13) (printed with alpha and eta exchanged; see the errata): u3 is the paper's
    chain of Eq (11), u3 = Rz(theta2) Rx(alpha) (0, 0, -1) in R2, and u4 is the half-turn image of
    u2 about the bisector of O3O5, ``u4 = 2 (u2 . b) b - u2``, b = unit(u3 + u5): the working mode,
    smooth for every theta2 (no root to choose). The closure is |O3 O4| = |O2 O5| (arc eta) and
    |O4 O5| = |O2 O3| (arc alpha). P6 = (O3 + O4)/2 replaces Eq (20) (printed P6y has cos^2 eta).
    """
    sa, ca = math.sin(k.alpha), math.cos(k.alpha)
    s2, c2 = m.sin(theta2), m.cos(theta2)
    a, b = -s2 * sa, c2 * sa
    (x0, x1, x2), (y0, y1, y2), (z0, z1, z2) = k.x2, k.y2, k.z2
    u3 = (a * x0 + b * y0 - ca * z0, a * x1 + b * y1 - ca * z1, a * x2 + b * y2 - ca * z2)
    (g0, g1, g2), (h0, h1, h2) = k.u2, k.u5
    s0, s1, s2_ = u3[0] + h0, u3[1] + h1, u3[2] + h2
    factor = (g0 * s0 + g1 * s1 + g2 * s2_) / (1.0 + u3[0] * h0 + u3[1] * h1 + u3[2] * h2)
    u4 = (factor * s0 - g0, factor * s1 - g1, factor * s2_ - g2)
    radius = k.radius
    o3 = (radius * u3[0], radius * u3[1], radius * u3[2])
    o4 = (radius * u4[0], radius * u4[1], radius * u4[2])
    p6 = (0.5 * (o3[0] + o4[0]), 0.5 * (o3[1] + o4[1]), 0.5 * (o3[2] + o4[2]))
    inv = 1.0 / (2.0 * k.half_eta_chord)
    y_c = (inv * (o4[0] - o3[0]), inv * (o4[1] - o3[1]), inv * (o4[2] - o3[2]))
    inv = -1.0 / k.z1
    z_c = (inv * p6[0], inv * p6[1], inv * p6[2])
    x_c = cross(y_c, z_c)
    n35 = cross(u3, k.u5)
    margin = dot(u4, n35) / m.sqrt(dot(n35, n35))
    return SphericalFourBar(o3, o4, u3, u4, p6, x_c, y_c, z_c, margin)


class Phalanges(NamedTuple):
    """The intermediate (O6O7) and distal (O7 -> tip) phalanges, their contacts and P8."""

    e_int: Vec  # O6 -> O7, unit
    n_int: Vec  # n3, the intermediate contact normal (finger on object)
    e_d: Vec  # O7 -> tip, unit
    n_d: Vec  # n4
    o7: Vec
    p8: Vec
    s3: Vec
    s4: Vec
    tip: Vec


def phalanges(
    theta6: Any, theta7: Any, four_bar: SphericalFourBar, params: Any, m: SimpleNamespace
) -> Phalanges:
    """The phalanges for theta6, theta7 (rad) on the coupler frame (Eqs 11, 12, 14, 15).

    Eq (11): the intermediate phalanx is the coupler frame turned by Rot_y(theta6) (about O3 ->
    O4). Eqs (12), (15) print Rot_y(theta7) for the distal phalanx; implemented as
    Rot_y(theta7 + delta7 - pi) (theta7 is the angle between O7 -> O6 and O7 -> P8, Eq 4, so the
    finger is straight at theta7 = pi - delta7). P8 lies at c2 from O7 at delta7 from the distal
    axis, on the side ``params.p8_side`` names ("dorsal": away from the contact normal n4).
    S3, S4 at k3, k4 along the phalanges and q3, q4 along the joint axis (Trans_y of Eqs 11-12).
    """
    # Written out component by component: this is the hot path of the one-pose evaluation.
    p = params
    (xx, xy, xz), (zx, zy, zz) = four_bar.x_c, four_bar.z_c
    c6, s6 = m.cos(theta6), m.sin(theta6)
    e_int = (s6 * xx + c6 * zx, s6 * xy + c6 * zy, s6 * xz + c6 * zz)
    n_int = (c6 * xx - s6 * zx, c6 * xy - s6 * zy, c6 * xz - s6 * zz)
    phi7 = theta7 - (math.pi - p.delta7)
    c7, s7 = m.cos(phi7), m.sin(phi7)
    (ex, ey, ez), (nx, ny, nz) = e_int, n_int
    e_d = (c7 * ex + s7 * nx, c7 * ey + s7 * ny, c7 * ez + s7 * nz)
    n_d = (c7 * nx - s7 * ex, c7 * ny - s7 * ey, c7 * nz - s7 * ez)
    (px, py, pz), (yx, yy, yz) = four_bar.p6, four_bar.y_c
    l2, k3, q3, k4, q4, l3 = p.l2, p.k3, p.q3, p.k4, p.q4, p.l3
    o7 = (px + l2 * ex, py + l2 * ey, pz + l2 * ez)
    side = 1.0 if p.p8_side == "dorsal" else -1.0
    ca, sa = p.c2 * math.cos(p.delta7), -side * p.c2 * math.sin(p.delta7)
    (dx, dy, dz), (mx, my, mz), (ox, oy, oz) = e_d, n_d, o7
    p8 = (ox + ca * dx + sa * mx, oy + ca * dy + sa * my, oz + ca * dz + sa * mz)
    s3 = (px + k3 * ex + q3 * yx, py + k3 * ey + q3 * yy, pz + k3 * ez + q3 * yz)
    s4 = (ox + k4 * dx + q4 * yx, oy + k4 * dy + q4 * yy, oz + k4 * dz + q4 * yz)
    tip = (ox + l3 * dx, oy + l3 * dy, oz + l3 * dz)
    return Phalanges(e_int, n_int, e_d, n_d, o7, p8, s3, s4, tip)


class FiveBarPlane(NamedTuple):
    """Loop 1, the virtual mechanism: the plane (C, P1, P6) of the five-bar and its normal."""

    v: Vec  # unit normal, P6 x P1 direction (+y at home): the P2 and P5 axes, and V1
    w1: Vec  # (P1 -> C) x v: in-plane direction at P1, normal to P1 -> C
    w6: Vec  # (P6 -> C) x v
    plane_margin: Any  # |P6 x P1| / z1^2 = sin(angle P1 C P6): 0 when the plane is undefined


def five_bar_plane(four_bar: SphericalFourBar, k: FingerConstants, m: SimpleNamespace):
    """Loop 1 (Eqs 20-28): the plane of the five-bar, through C, P1 and P6.

    The virtual link V1 at C is normal to this plane; psi1 and psi6 (Eqs 21-22) are the turns of
    its normal about P1 -> C and P6 -> C, v1 (Eq 20) the supplement of the angle P1 C P6. Built
    by vector geometry (the printed Eq 21 picks its branch by the sign of P6y, wrong on a band
    next to home; Eqs 23-25 are derivatives and come from complex step here).
    """
    normal = cross(four_bar.p6, k.p1)
    size = m.sqrt(dot(normal, normal))
    v = scale(1.0 / size, normal)
    return FiveBarPlane(v, cross(k.c_hat1, v), cross(four_bar.z_c, v), size / k.z1**2)


def crank_circle(
    pivot: Vec,
    u: Vec,
    w: Vec,
    partner: Vec,
    arm: float,
    rod: float,
    sigma: float,
    m: SimpleNamespace,
) -> tuple[Vec, Any, Any]:
    """Close a crank and a rod: the crank point X = pivot + arm (cos x u + sin x w) (u, w
    orthonormal in the crank's plane) with |X - partner| = rod, on root ``sigma``.

    With d = pivot - partner: A cos x + B sin x = K, A = 2 arm d . u, B = 2 arm d . w,
    K = rod^2 - arm^2 - |d|^2 (:func:`solve_closure`). Returns (unit crank direction, the
    closure's discriminant, A^2 + B^2). Written out component by component: it runs twice per
    evaluation (the RSSR and the five-bar), the hot path of a one-pose evaluation.
    """
    (cx, cy, cz), (wx, wy, wz) = u, w
    dx, dy, dz = pivot[0] - partner[0], pivot[1] - partner[1], pivot[2] - partner[2]
    cos_x, sin_x, disc, r2 = solve_closure(
        2.0 * arm * (dx * cx + dy * cy + dz * cz), 2.0 * arm * (dx * wx + dy * wy + dz * wz),
        rod**2 - arm**2 - (dx * dx + dy * dy + dz * dz), sigma, m,
    )  # fmt: skip
    return (cos_x * cx + sin_x * wx, cos_x * cy + sin_x * wy, cos_x * cz + sin_x * wz), disc, r2


class Rssr(NamedTuple):
    """Loop 2, the RSSR (P5, P7, P8, O7): the rocker at P5 = P6 carrying P7 and P4."""

    e7: Vec  # P5 -> P7, unit (in the five-bar plane)
    p7: Vec
    p4: Vec
    discriminant: Any  # of the closure (< 0: cannot close; ~ 0: dead point)
    r2: Any


def rssr(
    four_bar: SphericalFourBar,
    plane: FiveBarPlane,
    fingers: Phalanges,
    params: Any,
    sigma: float,
    m: SimpleNamespace,
) -> Rssr:
    """Loop 2 (Eqs 29-39): close |P7 P8| = b2 with P7 on the rocker circle about the P5 axis.

    P7 = P6 + a2 (cos psi5 c6 + sin psi5 w6) with c6 = P6 -> C in the five-bar plane, so the
    closure reads A cos psi5 + B sin psi5 = K with A = 2 a2 (P6 - P8) . c6, B = 2 a2 (P6 - P8)
    . w6, K = b2^2 - a2^2 - |P6 - P8|^2; root ``sigma`` is the design's RSSR mode. The rocker is
    one rigid link: P4 at c1 from P5, at ``rocker_angle`` from P5 -> P7. Eq (31) solves the same
    closure in the coordinates of Eq (29) (its -acos root is this project's open RSSR in the
    paper's senses; see the errata).
    """
    p = params
    e7, disc, r2 = crank_circle(
        four_bar.p6, four_bar.z_c, plane.w6, fingers.p8, p.a2, p.b2, sigma, m
    )
    e4 = turn_in_plane(e7, plane.v, p.rocker_angle)
    return Rssr(e7, along(four_bar.p6, p.a2, e7), along(four_bar.p6, p.c1, e4), disc, r2)


class FiveBar(NamedTuple):
    """Loop 3, the planar five-bar (P2, P3, P4, P5): the lever at P2 = P1 carrying P3 and P9."""

    e3: Vec  # P2 -> P3, unit
    p3: Vec
    p9: Vec
    discriminant: Any
    r2: Any


def five_bar(
    plane: FiveBarPlane,
    rocker: Rssr,
    k: FingerConstants,
    params: Any,
    sigma: float,
    m: SimpleNamespace,
) -> FiveBar:
    """Loop 3 (Eqs 40-51): close |P3 P4| = b1 with P3 on the lever circle about the P2 axis.

    P3 = P1 + a1 (cos psi2 c1 + sin psi2 w1), c1 = P1 -> C: A cos psi2 + B sin psi2 = K with
    A = 2 a1 (P1 - P4) . c1, B = 2 a1 (P1 - P4) . w1, K = b1^2 - a1^2 - |P1 - P4|^2 on the
    design's root ``sigma``. The lever is one rigid link: P9 at a0 from P2, at ``lever_angle``
    from P2 -> P3 (a bell crank; see the README for the placement). Eqs (43), (51) solve the same
    closure in the five-bar's own angles (Eq 51 prints l1 where |P2 P5| = l1', Eq 41, is meant).
    """
    p = params
    e3, disc, r2 = crank_circle(k.p1, k.c_hat1, plane.w1, rocker.p4, p.a1, p.b1, sigma, m)
    e9 = turn_in_plane(e3, plane.v, p.lever_angle)
    return FiveBar(e3, along(k.p1, p.a1, e3), along(k.p1, p.a0, e9), disc, r2)


def palm_point_in_f(k: FingerConstants, theta1: Any, m: SimpleNamespace) -> Vec:
    """P11 (fixed to the palm) in the proximal frame F at theta1: turned by -(theta1 - home)
    about the O1 axis (+y through P1)."""
    delta = theta1 - k.theta1_home
    cd, sd = m.cos(delta), m.sin(delta)
    rx, ry, rz = sub(k.p11, k.p1)
    return (cd * rx - sd * rz + k.p1[0], ry + k.p1[1], sd * rx + cd * rz + k.p1[2])


def actuator_length(five: FiveBar, p11_f: Vec, m: SimpleNamespace) -> Any:
    """Loop 4: d0 = |P9 P11|, mm (the printed d0 of loop 4 evaluates the same distance from
    (theta1, psi1, psi2) in the paper's senses, at home; see the README)."""
    diff = sub(five.p9, p11_f)
    return m.sqrt(dot(diff, diff))


def crank_contacts(four_bar: SphericalFourBar, k: FingerConstants, params: Any) -> tuple[Vec, Vec]:
    """S1, S2 at k1, k2 from O2, O5 along the chords O2O3, O5O4 (Eq 9's reading of the contacts;
    Eq 19 puts them along the bisector instead, see the errata)."""
    o2 = scale(k.radius, k.u2)
    o5 = scale(k.radius, k.u5)
    t1, t2 = params.k1 / params.l1, params.k2 / params.l1
    return combine(1.0 - t1, o2, t1, four_bar.o3), combine(1.0 - t2, o5, t2, four_bar.o4)


def crank_frame(axis: Vec, tip: Vec, alpha: float) -> tuple[Vec, Vec, Vec]:
    """Body frame of a crank: (axis, p, axis x p), p the unit in-plane direction towards O3 / O4."""
    p = scale(1.0 / math.sin(alpha), sub(tip, scale(math.cos(alpha), axis)))
    return axis, p, cross(axis, p)


def crank_normals(four_bar: SphericalFourBar, k: FingerConstants) -> tuple[Vec, Vec]:
    """n1, n2: body-fixed on the cranks, at the angle m1 = -m2 of Eq (6) to the crank planes and
    parallel to n3 at home (the text below Eq 6)."""
    out = []
    for axis, tip, local in ((k.u2, four_bar.u3, k.n1_local), (k.u5, four_bar.u4, k.n2_local)):
        a, p, c = crank_frame(axis, tip, k.alpha)
        out.append(tuple(local[0] * a[i] + local[1] * p[i] + local[2] * c[i] for i in range(3)))
    return out[0], out[1]


def to_base(point: Vec, k: FingerConstants, theta1: Any, m: SimpleNamespace) -> Vec:
    """A point of frame F in the base frame B: turned by theta1 - home about the O1 axis."""
    delta = theta1 - k.theta1_home
    cd, sd = m.cos(delta), m.sin(delta)
    rx, ry, rz = sub(point, k.p1)
    return (cd * rx + sd * rz + k.p1[0], ry + k.p1[1], -sd * rx + cd * rz + k.p1[2])


def direction_to_base(vec: Vec, k: FingerConstants, theta1: Any, m: SimpleNamespace) -> Vec:
    """A direction of frame F in the base frame B."""
    delta = theta1 - k.theta1_home
    cd, sd = m.cos(delta), m.sin(delta)
    return (cd * vec[0] + sd * vec[2], vec[1], -sd * vec[0] + cd * vec[2])


# ------------------------------------------------------------------------ the whole chain
class Chain(NamedTuple):
    """One evaluation of every loop at a batch of poses (frame F unless said; see the loops)."""

    four_bar: SphericalFourBar
    fingers: Phalanges
    plane: FiveBarPlane
    rocker: Rssr
    lever: FiveBar
    s1: Vec
    s2: Vec
    p11_f: Vec  # the palm point P11 seen from the proximal frame
    d0: Any


def evaluate_chain(
    theta1: Any,
    theta2: Any,
    theta6: Any,
    theta7: Any,
    params: Any,
    k: FingerConstants,
    sigma_rssr: float,
    sigma_five_bar: float,
    m: SimpleNamespace,
    *,
    shared: Chain | None = None,
) -> Chain:
    """Close every loop, in the order the motion flows: the spherical 4R (theta2), the coupler
    and the phalanges (theta6, theta7), Loop 1 (the five-bar plane), Loop 2 (RSSR), Loop 3
    (five-bar), Loop 4 (actuator, theta1). Broadcasts over the joint angles' shapes.

    ``shared`` is an earlier evaluation at the same theta1 and theta2: its 4R, five-bar plane,
    crank contacts and palm point (which depend on those two angles alone) are reused, so that
    perturbing theta6 or theta7 re-closes only the rest.
    """
    if shared is None:
        four_bar = spherical_four_bar(theta2, k, m)
        plane = five_bar_plane(four_bar, k, m)
        s1, s2 = crank_contacts(four_bar, k, params)
        p11_f = palm_point_in_f(k, theta1, m)
    else:
        four_bar, plane, s1, s2, p11_f = (
            shared.four_bar, shared.plane, shared.s1, shared.s2, shared.p11_f,
        )  # fmt: skip
    fingers = phalanges(theta6, theta7, four_bar, params, m)
    rocker = rssr(four_bar, plane, fingers, params, sigma_rssr, m)
    lever = five_bar(plane, rocker, k, params, sigma_five_bar, m)
    return Chain(four_bar, fingers, plane, rocker, lever, s1, s2, p11_f,
                 actuator_length(lever, p11_f, m))  # fmt: skip


def theta1_theta2_part(
    theta1: Any, theta2: Any, params: Any, k: FingerConstants, m: SimpleNamespace
) -> Chain:
    """The loops that depend on theta1 and theta2 alone (the 4R, the five-bar plane, the crank
    contacts, the palm point), as a partial :class:`Chain` to pass as ``shared`` to
    :func:`evaluate_chain` (its other fields are None)."""
    four_bar = spherical_four_bar(theta2, k, m)
    s1, s2 = crank_contacts(four_bar, k, params)
    return Chain(four_bar, None, five_bar_plane(four_bar, k, m), None, None, s1, s2,
                 palm_point_in_f(k, theta1, m), None)  # fmt: skip


#: s / r below this (s = sqrt(r^2 - K^2), the separation of the two roots of a loop closure,
#: relative to r = |(A, B)|) counts as a dead point of the RSSR or of the five-bar: the two
#: assembly modes are within ~1e-6 rad of each other and the loop's velocity ratios blow up.
DEAD_POINT_TOLERANCE: float = 1.0e-6


def root_margin(disc: Any, r2: Any) -> Any:
    """sqrt(disc / r2) of the real parts: the relative separation of a closure's two roots, in
    [0, 1]; 0 where the loop cannot close (disc < 0) or is degenerate (r2 = 0)."""
    if isinstance(disc, (float, complex)) and isinstance(r2, (float, complex)):  # one pose
        d, r = disc.real, r2.real
        return math.sqrt(d / r) if d > 0.0 and r > 0.0 else 0.0
    disc, r2 = np.real(disc), np.real(r2)
    return np.sqrt(np.clip(disc, 0.0, None) / np.where(r2 > 0.0, r2, np.inf))


@dataclass(frozen=True)
class HomeAssembly:
    """A design put together at home: its constants and the roots of its two closures."""

    constants: FingerConstants
    sigma_rssr: float
    sigma_five_bar: float


def assemble_at_home(params: Any, home: tuple[float, float, float, float]) -> HomeAssembly:
    """Derive a design's constants and pick the assembly modes of the RSSR and the five-bar.

    ``home`` is the home pose (theta1, theta2, theta6, theta7) of Eqs 1-4. The frame F (= B at
    home) has y along the O1 axis (O2 -> O5), z from P1 to P6, C at the origin. The RSSR's root is
    the one with P7 and P8 on the same side of the intermediate phalanx O6O7 at home
    (``rssr_assembly = "open"``) or on opposite sides ("crossed"); the five-bar's the one with P3
    and P4 on the same side of P1P6 (open) or not. P11 lies on the palm at c0 from O1, at
    theta1_home from P1 -> C about the O1 axis, on the side that makes theta1 grow as the finger
    closes (the text: theta1 is the angle between P2C and P2P11).

    Raises:
        ValueError: a loop cannot be assembled at home or is at a dead point there (naming the
            loop, the lengths and the rule), the mode is ambiguous, or P9 falls on P11.
    """
    p = params
    alpha, eta = p.alpha, p.eta
    radius = p.l1 / (2.0 * math.sin(alpha / 2.0))
    rho = radius * math.sin(eta / 2.0)
    z1 = radius * math.cos(eta / 2.0)
    th1h = float(home[0])
    p1 = (z1 * math.cos(th1h), 0.0, -z1 * math.sin(th1h))
    u2 = ((p1[0]) / radius, -rho / radius, p1[2] / radius)
    u5 = ((p1[0]) / radius, rho / radius, p1[2] / radius)
    c_hat1 = (-p1[0] / z1, 0.0, -p1[2] / z1)
    x2 = unit(cross((0.0, 1.0, 0.0), c_hat1), PYTHON)
    z2 = scale(-1.0, u2)
    y2 = cross(z2, x2)
    c, s = math.cos(-th1h), math.sin(-th1h)
    u11 = (c * c_hat1[0] + s * c_hat1[2], 0.0, -s * c_hat1[0] + c * c_hat1[2])
    p11 = along(p1, p.c0, u11)
    ex = (1.0, 0.0, 0.0)
    k = FingerConstants(alpha, radius, z1, rho, p1, u2, u5, x2, y2, z2, c_hat1, ex, ex, p11, th1h)
    ey = (0.0, 1.0, 0.0)

    def side(line0: Vec, line1: Vec, point: Vec) -> float:
        return float(dot(cross(sub(line1, line0), sub(point, line0)), ey))

    def evaluate(sigma_rssr: float, sigma_five_bar: float) -> Chain:
        return evaluate_chain(*home, p, k, sigma_rssr, sigma_five_bar, PYTHON)

    def pick(chains: dict[float, Chain], line, ends, open_: bool) -> float | None:
        chosen = None
        for sigma, chain in chains.items():
            a, b = line(chain)
            e0, e1 = ends(chain)
            if (side(a, b, e0) * side(a, b, e1) > 0.0) == open_:
                chosen = sigma
        return chosen

    chains = {sg: evaluate(sg, 1.0) for sg in (1.0, -1.0)}
    probe = chains[1.0]
    if probe.rocker.discriminant < 0.0:
        reach = math.sqrt(dot(sub(probe.fingers.p8, probe.four_bar.p6),
                              sub(probe.fingers.p8, probe.four_bar.p6)))  # fmt: skip
        raise ValueError(
            "the RSSR loop (P5, P7, P8, O7) cannot be assembled at home with "
            f"l2={p.l2}, a2={p.a2}, b2={p.b2}, c2={p.c2}, delta7={p.delta7}: the rule "
            f"|b2 - a2| <= |P5 P8| <= a2 + b2 fails (|P5 P8| = {reach:.6g} mm)"
        )
    if float(root_margin(probe.rocker.discriminant, probe.rocker.r2)) < 1e3 * DEAD_POINT_TOLERANCE:
        raise ValueError(
            "the RSSR loop (P5, P7, P8, O7) is at a dead point at home "
            "(its two assembly modes coincide); change a2, b2, c2, l2 or delta7"
        )
    sigma_rssr = pick(
        chains,
        lambda ch: (ch.four_bar.p6, ch.fingers.o7),
        lambda ch: (ch.rocker.p7, ch.fingers.p8),
        p.rssr_assembly == "open",
    )
    if sigma_rssr is None:
        raise ValueError("rssr_assembly is ambiguous at home: P7 or P8 lies on the line O6O7")

    chains = {sg: evaluate(sigma_rssr, sg) for sg in (1.0, -1.0)}
    probe = chains[1.0]
    if probe.lever.discriminant < 0.0:
        reach = math.sqrt(dot(sub(probe.rocker.p4, p1), sub(probe.rocker.p4, p1)))
        raise ValueError(
            "the five-bar loop (P2, P3, P4, P5) cannot be assembled at home with "
            f"l1={p.l1}, a1={p.a1}, b1={p.b1}, c1={p.c1}: the rule "
            f"|b1 - a1| <= |P2 P4| <= a1 + b1 fails (|P2 P4| = {reach:.6g} mm)"
        )
    if float(root_margin(probe.lever.discriminant, probe.lever.r2)) < 1e3 * DEAD_POINT_TOLERANCE:
        raise ValueError(
            "the five-bar loop (P2, P3, P4, P5) is at a dead point at home "
            "(its two assembly modes coincide); change a1, b1, c1 or l1"
        )
    sigma_five_bar = pick(
        chains, lambda ch: (p1, ch.four_bar.p6), lambda ch: (ch.lever.p3, ch.rocker.p4),
        p.five_bar_assembly == "open",
    )  # fmt: skip
    if sigma_five_bar is None:
        raise ValueError("five_bar_assembly is ambiguous at home: P3 or P4 lies on the line P1P6")

    chain = evaluate(sigma_rssr, sigma_five_bar)
    if not chain.d0 > 1e-9:
        raise ValueError(
            f"the actuator cannot be assembled at home: P9 coincides with P11 (a0={p.a0}, "
            f"c0={p.c0}, lever_angle={p.lever_angle}); rule: d0 > 0"
        )
    # n1, n2: body-fixed on the cranks, parallel to n3 at home (the text's definition of m1, m2).
    n3 = chain.fingers.n_int
    locals_ = []
    for axis, tip in ((u2, chain.four_bar.u3), (u5, chain.four_bar.u4)):
        frame = crank_frame(axis, tip, alpha)
        locals_.append(tuple(float(dot(n3, column)) for column in frame))
    k = FingerConstants(alpha, radius, z1, rho, p1, u2, u5, x2, y2, z2, c_hat1, locals_[0],
                        locals_[1], p11, th1h)  # fmt: skip
    return HomeAssembly(k, sigma_rssr, sigma_five_bar)


__all__ = [
    "DEAD_POINT_TOLERANCE",
    "NUMPY",
    "NUMPY_COMPLEX",
    "PYTHON",
    "PYTHON_COMPLEX",
    "Chain",
    "FingerConstants",
    "FiveBar",
    "FiveBarPlane",
    "HomeAssembly",
    "Phalanges",
    "Rssr",
    "SphericalFourBar",
    "actuator_length",
    "assemble_at_home",
    "crank_circle",
    "crank_contacts",
    "crank_normals",
    "evaluate_chain",
    "five_bar",
    "five_bar_plane",
    "palm_point_in_f",
    "phalanges",
    "root_margin",
    "rssr",
    "spherical_four_bar",
    "theta1_theta2_part",
    "to_base",
]

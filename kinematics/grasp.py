"""Grasp an object: the Hamon fingers close on it quasi-statically, contact by contact.

The analysis of Ciocarlie and Allen's design tool for underactuated hands (GraspIt!, 2009), for
the Hamon hand's closed-loop spatial fingers (``kinematics/README.md``, section "Grasp:
quasi-static closing", gives every equation and every choice):

* **Objects** (:class:`Sphere`, :class:`Cylinder`, :class:`Box`, :class:`MeshObject`), fixed in
  the palm frame H of :mod:`kinematics.hand` during the closing. ``obj.signed_distance(points)``
  (mm, negative inside).
* **Contact-carrying links**: the two spherical alpha-links (cranks: their capsule along the
  chords O2O3 and O5O4), the intermediate phalanx (O6O7) and the distal phalanx (O7-tip), i.e.
  :data:`kinematics.link_shapes.CONTACT_LINKS`, with the capsule radii of
  :data:`kinematics.link_shapes.LINK_CAPSULES` (the surfaces the app draws). The signed distance
  of link k to the object is ``g_k(q) = min_s phi(A_k + s (B_k - A_k)) - r_k``: phi the object's
  signed distance, [A_k, B_k] the capsule's segment, r_k its radius.
* **Return springs** (:class:`Springs`): torsional, one per joint of q = (theta1, theta2, theta6,
  theta7), ``U = 1/2 sum_j k_j (q_j - rest_j)^2``.
* **Closing** (:func:`close_finger`): the actuator shortens d0 step by step; each step is the
  pose that minimises U subject to d0(q) = d0_step, g_k(q) >= 0 and the joint stops. Its KKT
  multipliers are the actuator force F (N, positive pulls) and the contact forces f_k (N)::

      F grad d0 + grad U = sum_k f_k grad g_k + tau_stops,  f_k >= 0,  f_k g_k = 0,

  the paper's J^T f = tau (Eq 5) generalised to contacts where they really are, with springs.
  The closing stops when F reaches f10 (the motor stalls; the final state is solved with
  F = f10 exactly), at the end of the stroke, or where the joint stops block it.
* **Hand** (:func:`close_hand`): the three fingers close on the same object, each with its own
  actuator; the net wrench of their contact forces on the object and the Ferrari-Canny epsilon
  with Coulomb friction (linearised cones of :data:`CONE_EDGES` edges).

Everything is in the palm frame H, mm, rad, N. Solver: a warm-started active-set Newton method
on the KKT system (exact first derivatives from
:meth:`kinematics.spherical_finger_model.FingerModel.point_motion`, the sites' second
derivatives in closed form, d0's by differences of its exact gradient), with scipy's SLSQP as
fallback. Every loaded step is checked to be a minimum (the reduced curvature of the Lagrangian
at the step's pose, d0's part by complex step of the closed chain); a saddle is left along its
direction of negative curvature.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from kinematics import _small_linalg as _linalg
from kinematics._validation import as_finite_scalar, as_float_array
from kinematics.hand import (
    FINGER_COUNT,
    GRASP_NAMES,
    HandParams,
    base_frames,
    grasp_configuration,
    hand_pose,
)
from kinematics.interference import (
    INTERFERENCE_TOLERANCE_MM,
    _finger_interference_of,
    pose_interference,
)
from kinematics.link_shapes import CONTACT_LINKS, LINK_CAPSULES
from kinematics.spherical_finger import POINT_NAMES, finger_geometry
from kinematics.spherical_finger_loops import PYTHON_COMPLEX, evaluate_chain
from kinematics.spherical_finger_model import finger_model
from kinematics.status import Status

__all__ = [
    "CONE_EDGES",
    "CONTACT_LINKS",
    "DEFAULT_MU",
    "DEFAULT_STIFFNESS",
    "GRASP_CASES",
    "SITE_NAMES",
    "Box",
    "Closing",
    "ClosingCancelled",
    "ContactEquilibrium",
    "Cylinder",
    "GraspCase",
    "HandGrasp",
    "MeshObject",
    "Sphere",
    "Springs",
    "close_finger",
    "close_hand",
    "contact_equilibrium",
    "ferrari_canny_epsilon",
    "grasp_case",
    "link_distances",
    "net_wrench",
]

#: Return springs' default stiffness, N mm/rad, on (theta1, theta2, theta6, theta7): none on
#: theta1 (the actuator drives it), 10 N mm/rad on the others (as ``kinematics.export``'s
#: ``HandModelSettings``): no paper gives them; with f10 = 1 N they let a phalanx wrap an object
#: by some tens of degrees before the motor stalls.
DEFAULT_STIFFNESS: tuple[float, float, float, float] = (0.0, 10.0, 10.0, 10.0)
#: Coulomb friction coefficient of the grasp quality (the closing itself is frictionless).
DEFAULT_MU: float = 0.5
#: Edges of each linearised friction cone in the Ferrari-Canny epsilon.
CONE_EDGES: int = 8
#: The contact sites of a link's segment [A, B]: its two end caps and the interior point nearest
#: the object (where that lies strictly inside the segment). A point contact is one site; a link
#: lying flat on a face (a line contact) carries two (its ends).
SITE_NAMES: tuple[str, str, str] = ("start", "end", "interior")

_LINK_COUNT = len(CONTACT_LINKS)
_SITES = 3


# --------------------------------------------------------------------------------------------
# Objects
# --------------------------------------------------------------------------------------------


def _vector3(name: str, value: object) -> np.ndarray:
    array = as_float_array(name, value, (3,))
    if array.shape != (3,):
        raise ValueError(f"{name} must be one point (3,) in mm; got shape {array.shape}")
    return array


def _positive(name: str, value: object) -> float:
    number = as_finite_scalar(name, value)
    if not number > 0.0:
        raise ValueError(f"{name} must be > 0 mm; got {number!r}")
    return number


def _normalise_rows(v: np.ndarray, fallback: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit rows of v ``(..., 3)`` and their norms; rows of zero length take ``fallback``."""
    norm = np.sqrt((v * v).sum(axis=-1))
    if norm.size and float(norm.min()) > 1e-300:
        return v / norm[..., None], norm
    safe = norm > 1e-300
    unit = np.where(safe[..., None], v / np.where(safe, norm, 1.0)[..., None], fallback)
    return unit, norm


def _cross3(u, v) -> np.ndarray:
    """u x v of two 3-vectors (sequences or arrays), without numpy.cross's per-call overhead."""
    u0, u1, u2 = float(u[0]), float(u[1]), float(u[2])
    v0, v1, v2 = float(v[0]), float(v[1]), float(v[2])
    return np.array([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0])


_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


class _Object:
    """Common interface of the objects (private methods used by the closing).

    ``_points(p (n, 3))`` -> (phi (n,), closest (n, 3), normal (n, 3)): signed distance, the
    object's surface point nearest p, and the outward unit normal there (= grad phi);
    ``_segments(a, b (n, 3))`` -> (s (n,), phi (n,), closest, normal): the minimiser s in [0, 1]
    of phi along each segment, phi there, and the object's nearest point and normal there.
    """

    def signed_distance(self, points: object) -> np.ndarray:
        """Signed distance of ``points`` ``(..., 3)`` mm (palm frame) to the object's surface,
        ``(...)`` mm: positive outside, negative inside."""
        p = as_float_array("points", points, (3,))
        phi, _, _ = self._points(p.reshape(-1, 3))
        return phi.reshape(p.shape[:-1])

    def _phi_hessian(self, p: np.ndarray) -> np.ndarray:
        """``(n, 3, 3)`` the Hessian of phi at points ``(n, 3)`` outside the object (central
        differences of the exact normal, step 1e-5 mm; the sphere and the box override it with
        the closed form)."""
        h = 1e-5
        offsets = np.concatenate([np.eye(3), -np.eye(3)]) * h
        query = (p[:, None, :] + offsets[None, :, :]).reshape(-1, 3)
        _, _, normal = self._points(query)
        normal = normal.reshape(p.shape[0], 6, 3)
        hess = (normal[:, :3, :] - normal[:, 3:, :]) / (2 * h)  # [n, j, i] = d n_i / d x_j
        hess = np.swapaxes(hess, 1, 2)
        return 0.5 * (hess + np.swapaxes(hess, 1, 2))

    def _phi_hessian_at(self, x: np.ndarray) -> np.ndarray:
        """``(3, 3)`` the Hessian of phi at one point ``(3,)`` (:meth:`_phi_hessian`)."""
        return self._phi_hessian(x[None, :])[0]

    # subclasses implement:
    def _points(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def _minimisers(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _segments(self, a: np.ndarray, b: np.ndarray):
        s = self._minimisers(a, b)
        phi, closest, normal = self._points(a + s[:, None] * (b - a))
        return s, phi, closest, normal

    @property
    def reference_point(self) -> np.ndarray:
        """``(3,)`` mm: the point moments are taken about (the centre; a mesh's centroid)."""
        raise NotImplementedError

    @property
    def characteristic_length(self) -> float:
        """mm: the largest distance from the reference point to the object's surface (the
        torque scale of the Ferrari-Canny epsilon, as GraspIt!'s "max radius")."""
        raise NotImplementedError

    def _lowest_point(self) -> float:
        """The smallest z (mm, palm frame) of the object."""
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class Sphere(_Object):
    """A ball in the palm frame H.

    Attributes:
        centre: ``(3,)`` mm.   radius: mm, > 0.

    phi(p) = |p - c| - R; its minimum along a segment is at the segment's point nearest c
    (exact).

    Raises:
        ValueError: a non-finite entry, a wrong shape, radius <= 0.
    """

    centre: Any
    radius: float

    def __post_init__(self) -> None:
        c = _vector3("Sphere.centre", self.centre)
        c.setflags(write=False)
        object.__setattr__(self, "centre", c)
        object.__setattr__(self, "radius", _positive("Sphere.radius", self.radius))

    def _points(self, p: np.ndarray):
        d = p - self.centre
        unit, dist = _normalise_rows(d, np.array([0.0, 0.0, 1.0]))
        return dist - self.radius, self.centre + self.radius * unit, unit

    def _phi_hessian(self, p: np.ndarray) -> np.ndarray:
        """(I - m m^T) / |p - c|: the curvature of the distance to the centre."""
        unit, dist = _normalise_rows(p - self.centre, np.array([0.0, 0.0, 1.0]))
        eye = np.eye(3)[None, :, :]
        return (eye - unit[:, :, None] * unit[:, None, :]) / np.maximum(dist, 1e-12)[:, None, None]

    def _phi_hessian_at(self, x: np.ndarray) -> np.ndarray:
        d = x - self.centre
        dist = math.sqrt(float(d @ d))
        if dist <= 1e-300:
            return self._phi_hessian(x[None, :])[0]
        u = d / dist
        return (_EYE3 - np.outer(u, u)) / max(dist, 1e-12)

    def _minimisers(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = b - a
        dd = (d * d).sum(axis=1)
        s = ((self.centre - a) * d).sum(axis=1) / np.where(dd > 0.0, dd, 1.0)
        return np.minimum(np.maximum(np.where(dd > 0.0, s, 0.0), 0.0), 1.0)

    @property
    def reference_point(self) -> np.ndarray:
        return self.centre

    @property
    def characteristic_length(self) -> float:
        return self.radius

    def _lowest_point(self) -> float:
        return float(self.centre[2] - self.radius)


@dataclass(frozen=True, eq=False)
class Cylinder(_Object):
    """A solid circular cylinder with flat ends in the palm frame H.

    Attributes:
        centre: ``(3,)`` mm, the midpoint of its axis.   axis: ``(3,)``, its direction
        (normalised here).   radius: mm, > 0.   half_length: mm, > 0 (the ends lie at
        centre +- half_length axis).

    phi(p) in the cylinder's coordinates (rho from the axis, z along it):
    ``|(max(rho - R, 0), max(|z| - h, 0))| + min(max(rho - R, |z| - h), 0)``. Along a segment it
    is convex (phi of a convex body); its minimum is found in closed form where it lies on the
    side (the segment's closest approach to the axis), else by a safeguarded Newton iteration on
    its monotone derivative (bisection bracket, to 1e-15 of the segment).

    Raises:
        ValueError: a non-finite entry, a wrong shape, a zero axis, radius or half_length <= 0.
    """

    centre: Any
    axis: Any
    radius: float
    half_length: float

    def __post_init__(self) -> None:
        c = _vector3("Cylinder.centre", self.centre)
        a = _vector3("Cylinder.axis", self.axis)
        norm = float(np.linalg.norm(a))
        if not norm > 1e-12:
            raise ValueError(f"Cylinder.axis must be a non-zero direction; got {a.tolist()}")
        a = a / norm
        for v in (c, a):
            v.setflags(write=False)
        object.__setattr__(self, "centre", c)
        object.__setattr__(self, "axis", a)
        object.__setattr__(self, "radius", _positive("Cylinder.radius", self.radius))
        object.__setattr__(self, "half_length", _positive("Cylinder.half_length", self.half_length))
        # a unit vector perpendicular to the axis (the radial direction of points on the axis)
        helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        perp = np.cross(a, helper)
        object.__setattr__(self, "_perp", perp / np.linalg.norm(perp))

    def _local(self, p: np.ndarray):
        rel = p - self.centre
        z = rel @ self.axis
        radial = rel - z[:, None] * self.axis
        unit, rho = _normalise_rows(radial, self._perp)
        return z, rho, unit

    def _points(self, p: np.ndarray):
        z, rho, u = self._local(p)
        R, h, a = self.radius, self.half_length, self.axis
        dr, dz = rho - R, np.abs(z) - h
        sz = np.where(z >= 0.0, 1.0, -1.0)
        outside = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
        phi = outside + np.minimum(np.maximum(dr, dz), 0.0)
        # nearest surface point: the side, a cap or the rim
        zc = np.clip(z, -h, h)
        rc = np.minimum(rho, R)
        side = (dr > 0.0) | ((dr <= 0.0) & (dz <= 0.0) & (dr >= dz))
        cap_z = np.where(side, zc, sz * h)
        cap_r = np.where(side, R, rc)
        closest = self.centre + cap_z[:, None] * a + cap_r[:, None] * u
        inside = phi < 0.0
        direction = np.where(inside[:, None], closest - p, p - closest)
        fallback = np.where(side[:, None], u, sz[:, None] * a)
        normal, length = _normalise_rows(direction, fallback)
        normal = np.where((length > 1e-12)[:, None], normal, fallback)
        return phi, closest, normal

    def _phi_and_slope(self, a: np.ndarray, d: np.ndarray, s: np.ndarray):
        p = a + s[:, None] * d
        phi, _, normal = self._points(p)
        return phi, np.einsum("ij,ij->i", normal, d)

    def _minimisers(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = b - a
        ax = self.axis
        # closed form on the side: the segment's closest approach to the axis line
        rel = a - self.centre
        d_perp = d - (d @ ax)[:, None] * ax
        r_perp = rel - (rel @ ax)[:, None] * ax
        dd = np.einsum("ij,ij->i", d_perp, d_perp)
        s0 = np.clip(
            np.where(
                dd > 1e-300, -np.einsum("ij,ij->i", r_perp, d_perp) / np.where(dd > 0, dd, 1), 0.0
            ),
            0.0,
            1.0,
        )
        z0 = (rel @ ax) + s0 * (d @ ax)
        rho0 = np.linalg.norm(r_perp + s0[:, None] * d_perp, axis=1)
        on_side = (np.abs(z0) <= self.half_length) & (rho0 > self.radius) & (dd > 1e-300)
        s = s0.copy()
        hard = ~on_side
        if np.any(hard):
            s[hard] = self._convex_minimiser(a[hard], d[hard])
        return s

    def _convex_minimiser(self, a: np.ndarray, d: np.ndarray) -> np.ndarray:
        """argmin over [0, 1] of the convex phi(a + s d) ``(n,)``: the root of its non-decreasing
        slope, bracketed, by regula falsi with the Illinois modification and a bisection every
        third step (so the bracket at least halves every three steps); to a slope of 1e-13 |d|
        or a bracket of 1e-15."""
        n = a.shape[0]
        _, slope0 = self._phi_and_slope(a, d, np.zeros(n))
        _, slope1 = self._phi_and_slope(a, d, np.ones(n))
        s = np.where(slope0 >= 0.0, 0.0, 1.0)
        idx = np.flatnonzero((slope0 < 0.0) & (slope1 > 0.0))
        if idx.size == 0:
            return s
        aa, dd = a[idx], d[idx]
        lo, hi = np.zeros(idx.size), np.ones(idx.size)
        glo, ghi = slope0[idx], slope1[idx]
        tol = 1e-13 * np.linalg.norm(dd, axis=1)
        result = np.full(idx.size, np.nan)
        last = np.zeros(idx.size)
        for step in range(_CONVEX_ITERATIONS):
            open_ = np.isnan(result) & (hi - lo > 1e-15)
            if not np.any(open_):
                break
            trial = lo - glo * (hi - lo) / (ghi - glo)
            if step % 3 == 2:
                trial = 0.5 * (lo + hi)
            trial = np.clip(trial, lo, hi)
            _, gt = self._phi_and_slope(aa, dd, trial)
            hit = open_ & (np.abs(gt) <= tol)
            result = np.where(hit, trial, result)
            left = open_ & ~hit & (gt < 0.0)
            right = open_ & ~hit & (gt > 0.0)
            ghi = np.where(left & (last < 0.0), 0.5 * ghi, ghi)  # Illinois
            glo = np.where(right & (last > 0.0), 0.5 * glo, glo)
            lo, glo = np.where(left, trial, lo), np.where(left, gt, glo)
            hi, ghi = np.where(right, trial, hi), np.where(right, gt, ghi)
            last = np.where(open_, gt, last)
        s[idx] = np.where(np.isnan(result), 0.5 * (lo + hi), result)
        return s

    @property
    def reference_point(self) -> np.ndarray:
        return self.centre

    @property
    def characteristic_length(self) -> float:
        return math.hypot(self.radius, self.half_length)

    def _lowest_point(self) -> float:
        az = float(self.axis[2])
        return float(
            self.centre[2]
            - abs(az) * self.half_length
            - self.radius * math.sqrt(max(0.0, 1 - az * az))
        )


_CONVEX_ITERATIONS = 80
_PAIRS = np.triu_indices(6, 1)


def _rotation_matrix(name: str, value: object) -> np.ndarray:
    r = as_float_array(name, value, (3, 3))
    if r.shape != (3, 3):
        raise ValueError(f"{name} must be one rotation matrix (3, 3); got shape {r.shape}")
    error = float(np.abs(r.T @ r - np.eye(3)).max())
    if error > 1e-9 or np.linalg.det(r) <= 0.0:
        raise ValueError(
            f"{name} must be a rotation (orthonormal, det +1); got R^T R - I up to {error:.3g} "
            f"and det {np.linalg.det(r):.6g}"
        )
    return r


@dataclass(frozen=True, eq=False)
class Box(_Object):
    """A rectangular box in the palm frame H.

    Attributes:
        centre: ``(3,)`` mm.   half_extents: ``(3,)`` mm, each > 0, along the box's own axes.
        rotation: ``(3, 3)``, the box's axes as columns in H (identity: aligned with H).

    phi in the box's coordinates x (|x_i| <= e_i inside): ``|max(|x| - e, 0)| + min(max_i(|x_i|
    - e_i), 0)``. Its minimum along a segment is exact: outside, the squared distance
    ``sum_i max(|x_i(s)| - e_i, 0)^2`` is a convex piecewise quadratic of s whose derivative is
    linear between the breakpoints |x_i(s)| = e_i; inside, phi is the largest of six affine
    functions of s, minimised at an end or where two of them cross.

    Raises:
        ValueError: a non-finite entry, a wrong shape, a half extent <= 0, a rotation that is not
            orthonormal with det +1.
    """

    centre: Any
    half_extents: Any
    rotation: Any = None

    def __post_init__(self) -> None:
        c = _vector3("Box.centre", self.centre)
        e = _vector3("Box.half_extents", self.half_extents)
        for i, v in enumerate(e):
            if not v > 0.0:
                raise ValueError(f"Box.half_extents[{i}] must be > 0 mm; got {v!r}")
        r = np.eye(3) if self.rotation is None else _rotation_matrix("Box.rotation", self.rotation)
        for v in (c, e, r):
            v.setflags(write=False)
        object.__setattr__(self, "centre", c)
        object.__setattr__(self, "half_extents", e)
        object.__setattr__(self, "rotation", r)

    def _points(self, p: np.ndarray):
        x = (p - self.centre) @ self.rotation
        e = self.half_extents
        excess = np.abs(x) - e
        outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
        worst = np.argmax(excess, axis=1)
        largest = excess[np.arange(x.shape[0]), worst]
        phi = outside + np.minimum(largest, 0.0)
        inside = phi < 0.0
        clamped = np.clip(x, -e, e)
        face = np.zeros_like(x)
        face[np.arange(x.shape[0]), worst] = np.where(
            x[np.arange(x.shape[0]), worst] >= 0, 1.0, -1.0
        )
        projected = x.copy()
        rows = np.arange(x.shape[0])
        projected[rows, worst] = face[rows, worst] * e[worst]
        closest_local = np.where(inside[:, None], projected, clamped)
        direction = np.where(inside[:, None], face, x - clamped)
        normal_local, length = _normalise_rows(direction, face)
        normal_local = np.where((length > 1e-12)[:, None], normal_local, face)
        closest = self.centre + closest_local @ self.rotation.T
        return phi, closest, normal_local @ self.rotation.T

    def _phi_hessian(self, p: np.ndarray) -> np.ndarray:
        """Outside: (P - m m^T) / phi, P the projector on the box axes where the point lies
        beyond a face (0 over a face, an edge's line, a corner's point); inside: 0."""
        x = (p - self.centre) @ self.rotation
        excess = np.abs(x) - self.half_extents
        beyond = (excess > 0.0).astype(float)
        outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
        m_local = np.maximum(excess, 0.0) * np.sign(x) / np.maximum(outside, 1e-300)[:, None]
        local = beyond[:, :, None] * np.eye(3)[None] - m_local[:, :, None] * m_local[:, None, :]
        local = np.where(
            (outside > 1e-12)[:, None, None], local / np.maximum(outside, 1e-12)[:, None, None], 0.0
        )
        r = self.rotation
        return np.einsum("ij,njk,lk->nil", r, local, r)

    def _minimisers(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        r, e = self.rotation, self.half_extents
        x0 = (a - self.centre) @ r
        dx = (b - a) @ r
        n = x0.shape[0]
        rows = np.arange(n)
        # outside: the convex piecewise-quadratic squared distance D(s), breakpoints |x_i| = e_i
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(dx != 0.0, 1.0 / np.where(dx != 0.0, dx, 1.0), 0.0)
        bp = np.concatenate([(e - x0) * inv, (-e - x0) * inv], axis=1)
        knots = np.empty((n, 8))
        knots[:, 0], knots[:, 1] = 0.0, 1.0
        knots[:, 2:] = np.clip(bp, 0.0, 1.0)
        knots.sort(axis=1)
        xs = x0[:, None, :] + knots[:, :, None] * dx[:, None, :]  # (n, 8, 3)
        exc = np.maximum(np.abs(xs) - e, 0.0) * np.sign(xs)
        slope = 2.0 * np.einsum("nkj,nj->nk", exc, dx)  # D'(knot), non-decreasing
        nonneg = slope >= 0.0
        first = np.argmax(nonneg, axis=1)
        none = ~nonneg[:, -1]
        k_hi = np.where(none, 7, first)
        k_lo = np.maximum(k_hi - 1, 0)
        s_hi, s_lo = knots[rows, k_hi], knots[rows, k_lo]
        g_hi, g_lo = slope[rows, k_hi], slope[rows, k_lo]
        gap = g_hi - g_lo
        interp = np.where(
            gap > 0.0, s_lo - g_lo * (s_hi - s_lo) / np.where(gap > 0, gap, 1.0), s_hi
        )
        s = np.where(none, 1.0, np.where(first == 0, 0.0, np.clip(interp, s_lo, s_hi)))
        x_s = x0 + s[:, None] * dx
        excess = np.maximum(np.abs(x_s) - e, 0.0)
        # a segment lying flat on a face (its distance the same to _FLAT_MM over an interval):
        # the minimiser is the end of the interval farthest from the segment's own ends (the
        # face's edge where a flat contact from an end cap ends; see _contact_sites)
        d_min = np.sqrt(np.einsum("ij,ij->i", excess, excess))
        d_knots = np.sqrt(np.einsum("nkj,nkj->nk", exc, exc))
        flat = d_knots <= (d_min + _FLAT_MM)[:, None]
        central = np.where(flat, np.minimum(knots, 1.0 - knots), -1.0)
        best = np.argmax(central, axis=1)
        better = central[rows, best] > np.minimum(s, 1.0 - s)
        if np.any(better):
            s = np.where(better, knots[rows, best], s)
            x_s = x0 + s[:, None] * dx
            excess = np.maximum(np.abs(x_s) - e, 0.0)
        # D(s) = 0 (to rounding): the segment reaches the box; its deepest point is inside
        touching = np.einsum("ij,ij->i", excess, excess) <= (1e-12 * (1.0 + e.max())) ** 2
        if np.any(touching):
            s[touching] = self._deepest(x0[touching], dx[touching])
        return s

    def _deepest(self, x0: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """argmin over [0, 1] of phi inside the box: the largest of the six affine functions
        +-x_i(s) - e_i, minimised at an end or where two of them cross (box coordinates)."""
        e = self.half_extents
        n = x0.shape[0]
        slopes = np.concatenate([dx, -dx], axis=1)  # (n, 6)
        offsets = np.concatenate([x0 - e, -x0 - e], axis=1)
        i, j = _PAIRS
        ds = slopes[:, i] - slopes[:, j]
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = np.where(np.abs(ds) > 1e-300, (offsets[:, j] - offsets[:, i]) / ds, 0.0)
        cand = np.concatenate([np.zeros((n, 1)), np.ones((n, 1)), np.clip(cross, 0.0, 1.0)], 1)
        values = np.max(offsets[:, None, :] + cand[:, :, None] * slopes[:, None, :], axis=2)
        return cand[np.arange(n), np.argmin(values, axis=1)]

    @property
    def reference_point(self) -> np.ndarray:
        return self.centre

    @property
    def characteristic_length(self) -> float:
        return float(np.linalg.norm(self.half_extents))

    def _lowest_point(self) -> float:
        return float(self.centre[2] - np.abs(self.rotation[2, :]) @ self.half_extents)


def _closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray):
    """Closest points ``(n, m, 3)`` of triangles (a, b, c) ``(m, 3)`` to points ``(n, 3)``
    (Ericson, Real-Time Collision Detection, 5.1.5: the Voronoi regions of the vertices, edges
    and face, vectorised)."""
    ab, ac = b - a, c - a
    ap = p[:, None, :] - a[None]
    bp = p[:, None, :] - b[None]
    cp = p[:, None, :] - c[None]
    d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
    d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
    d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_face = np.where(denom != 0, vb / denom, 0.0)
        w_face = np.where(denom != 0, vc / denom, 0.0)
        t_ab = np.where(d1 - d3 != 0, d1 / (d1 - d3), 0.0)
        t_ac = np.where(d2 - d6 != 0, d2 / (d2 - d6), 0.0)
        t_bc = np.where((d4 - d3) + (d5 - d6) != 0, (d4 - d3) / ((d4 - d3) + (d5 - d6)), 0.0)
    v = v_face.copy()
    w = w_face.copy()
    region_bc = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
    v = np.where(region_bc, 1.0 - t_bc, v)
    w = np.where(region_bc, t_bc, w)
    region_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    v = np.where(region_ac, 0.0, v)
    w = np.where(region_ac, t_ac, w)
    region_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    v = np.where(region_ab, t_ab, v)
    w = np.where(region_ab, 0.0, w)
    region_c = (d6 >= 0) & (d5 <= d6)
    v = np.where(region_c, 0.0, v)
    w = np.where(region_c, 1.0, w)
    region_b = (d3 >= 0) & (d4 <= d3)
    v = np.where(region_b, 1.0, v)
    w = np.where(region_b, 0.0, w)
    region_a = (d1 <= 0) & (d2 <= 0)
    v = np.where(region_a, 0.0, v)
    w = np.where(region_a, 0.0, w)
    return a[None] + v[..., None] * ab[None] + w[..., None] * ac[None]


def _segment_pairs(p0, d1, q0, d2):
    """Closest parameters (s, t) in [0, 1]^2 of segments p0 + s d1 and q0 + t d2 (broadcast),
    Ericson 5.1.9 (degenerate or parallel: s = 0 first)."""
    r = p0 - q0
    a = (d1 * d1).sum(-1)
    e = (d2 * d2).sum(-1)
    f = (d2 * r).sum(-1)
    c = (d1 * r).sum(-1)
    b = (d1 * d2).sum(-1)
    denom = a * e - b * b
    regular = (denom > 1e-12 * a * e) & (a > 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(regular, np.clip((b * f - c * e) / np.where(regular, denom, 1.0), 0, 1), 0.0)
        t = np.where(e > 1e-300, np.clip((b * s + f) / np.where(e > 1e-300, e, 1.0), 0, 1), 0.0)
        s = np.where(a > 1e-300, np.clip((t * b - c) / np.where(a > 1e-300, a, 1.0), 0, 1), 0.0)
    return s, t


@dataclass(frozen=True, eq=False, init=False)
class MeshObject(_Object):
    """A closed triangle mesh (STL, OBJ, PLY) in the palm frame H, mm.

    ``MeshObject(mesh)`` takes a ``trimesh.Trimesh`` (anything with ``vertices (n, 3)`` and
    ``faces (m, 3)``) or a ``(vertices, faces)`` pair, in mm; ``scale`` multiplies the
    vertices; ``centre`` (mm) moves the mesh's centroid there, ``rotation`` (3, 3) turns it
    about its centroid first. :meth:`from_file` reads a file (trimesh, imported only there).

    The mesh must be watertight and consistently oriented (every edge shared by exactly two
    faces, traversed once each way); an inward-facing mesh (negative volume) is flipped.

    phi: the distance to the nearest triangle (Ericson's closest point on a triangle),
    negative inside (the generalised winding number of the mesh at the point > 1/2). Along a
    segment the object is not convex: the segment's point nearest the mesh is exact (the
    smallest distance over every triangle of its ends to the triangle and of the segment to
    the triangle's edges, zero where it crosses a triangle); where the segment enters the
    mesh, its deepest point is found on 65 samples refined by golden section (a documented
    approximation: the closing keeps the links outside). Faceted: a contact that slides over
    an edge of the mesh moves its normal abruptly.

    Attributes:
        vertices: ``(n, 3)`` mm.   faces: ``(m, 3)`` int.

    Raises:
        ValueError: non-finite vertices, faces out of range, a degenerate face, a mesh that is
            not watertight (or not consistently oriented), a non-positive scale.
    """

    vertices: np.ndarray
    faces: np.ndarray

    def __init__(self, mesh: object, *, scale: float = 1.0, centre: object = None,
                 rotation: object = None) -> None:  # fmt: skip
        if isinstance(mesh, (tuple, list)) and len(mesh) == 2:
            vertices, faces = mesh
        elif hasattr(mesh, "vertices") and hasattr(mesh, "faces"):
            vertices, faces = mesh.vertices, mesh.faces
        else:
            raise TypeError(
                "mesh must be a trimesh.Trimesh (vertices, faces) or a (vertices, faces) pair; "
                f"got {type(mesh).__name__}"
            )
        v = as_float_array("MeshObject.vertices", vertices, (3,)).reshape(-1, 3)
        scale = _positive("MeshObject scale", scale)
        try:
            f = np.asarray(faces)
        except (TypeError, ValueError) as error:
            raise TypeError(
                f"MeshObject.faces must be an integer array (m, 3); got {faces!r}"
            ) from error
        if (
            f.ndim != 2
            or f.shape[1] != 3
            or f.shape[0] < 4
            or not np.issubdtype(f.dtype, np.integer)
        ):
            raise ValueError(
                f"MeshObject.faces must be an integer array (m, 3) with m >= 4; got shape "
                f"{f.shape} of {f.dtype}"
            )
        if f.min() < 0 or f.max() >= v.shape[0]:
            raise ValueError(
                f"MeshObject.faces must index the {v.shape[0]} vertices; got indices from "
                f"{int(f.min())} to {int(f.max())}"
            )
        v = v * scale
        f = f.astype(np.int64)
        area2 = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
        if np.any(area2 <= 1e-12 * max(1.0, float(np.abs(v).max())) ** 2):
            raise ValueError(
                f"MeshObject: face {int(np.argmin(area2))} is degenerate (zero area): every face "
                "must be a proper triangle"
            )
        directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        undirected = np.sort(directed, axis=1)
        _, counts = np.unique(undirected, axis=0, return_counts=True)
        if np.any(counts != 2):
            raise ValueError(
                f"MeshObject: the mesh is not watertight: {int(np.sum(counts != 2))} edges do "
                "not belong to exactly two faces (a closed surface needs every edge on exactly "
                "two faces)"
            )
        _, dcounts = np.unique(directed, axis=0, return_counts=True)
        if np.any(dcounts != 1):
            raise ValueError(
                "MeshObject: the faces are not consistently oriented (an edge is traversed "
                "twice the same way): a closed surface needs every edge once each way"
            )
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        det = np.einsum("ij,ij->i", a, np.cross(b, c))
        volume = float(det.sum()) / 6.0
        if volume < 0.0:
            f = f[:, ::-1].copy()
            volume = -volume
            det = -det
            a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        if not volume > 0.0:
            raise ValueError("MeshObject: the mesh encloses no volume")
        centroid = (det[:, None] * (a + b + c)).sum(axis=0) / (24.0 * volume)
        if rotation is not None:
            r = _rotation_matrix("rotation", rotation)
            v = (v - centroid) @ r.T + centroid
        if centre is not None:
            shift = _vector3("centre", centre) - centroid
            v = v + shift
            centroid = centroid + shift
        v.setflags(write=False)
        f.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "_centroid", centroid)
        object.__setattr__(self, "_tri", (v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]))
        tri_centre = (v[f[:, 0]] + v[f[:, 1]] + v[f[:, 2]]) / 3.0
        tri_radius = np.max(
            np.stack([np.linalg.norm(v[f[:, k]] - tri_centre, axis=1) for k in range(3)]), axis=0
        )
        object.__setattr__(self, "_bounds", (tri_centre, tri_radius))
        object.__setattr__(self, "_edges", np.unique(undirected, axis=0))

    @classmethod
    def from_file(cls, path: str | Path, *, scale: float = 1.0, centre: object = None,
                  rotation: object = None) -> MeshObject:  # fmt: skip
        """Read an STL, OBJ or PLY file (units: mm, or as ``scale`` says) with trimesh.

        Raises:
            ValueError: the file holds no mesh, or one that is not watertight (the message of
                :class:`MeshObject`).
            FileNotFoundError: no such file.
        """
        import trimesh  # the core needs trimesh only to read files

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no mesh file at {path}")
        try:
            mesh = trimesh.load(str(path), force="mesh", process=True)
        except Exception as error:  # trimesh raises many types for an unreadable file
            raise ValueError(f"{path.name}: not a readable mesh ({error})") from error
        if not hasattr(mesh, "faces") or len(mesh.faces) == 0:
            raise ValueError(f"{path.name}: the file holds no triangle mesh")
        return cls(mesh, scale=scale, centre=centre, rotation=rotation)

    def _candidates(self, distance_to_centres: np.ndarray) -> np.ndarray:
        """Triangles that may hold the nearest point (broad phase on bounding spheres)."""
        _, radius = self._bounds
        upper = np.min(distance_to_centres + radius)
        return np.flatnonzero(distance_to_centres - radius <= upper)

    def _unsigned(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance and nearest point on the mesh of points ``(n, 3)``."""
        centres, _ = self._bounds
        a, b, c = self._tri
        dist = np.empty(p.shape[0])
        closest = np.empty_like(p)
        for i, point in enumerate(p):
            keep = self._candidates(np.linalg.norm(centres - point, axis=1))
            near = _closest_on_triangles(point[None], a[keep], b[keep], c[keep])[0]
            d = np.linalg.norm(near - point, axis=1)
            k = int(np.argmin(d))
            dist[i], closest[i] = d[k], near[k]
        return dist, closest

    def _winding(self, p: np.ndarray) -> np.ndarray:
        """Generalised winding numbers ``(n,)`` (Van Oosterom-Strackee solid angles / 4 pi),
        in chunks of points (memory n x m)."""
        chunk = max(1, 200_000 // max(1, self.faces.shape[0]))
        if p.shape[0] > chunk:
            return np.concatenate(
                [self._winding(p[i : i + chunk]) for i in range(0, p.shape[0], chunk)]
            )
        a, b, c = self._tri
        ra = a[None] - p[:, None, :]
        rb = b[None] - p[:, None, :]
        rc = c[None] - p[:, None, :]
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (ra, rb, rc))
        triple = np.einsum("nmi,nmi->nm", ra, np.cross(rb, rc))
        denom = (
            la * lb * lc
            + np.einsum("nmi,nmi->nm", ra, rb) * lc
            + np.einsum("nmi,nmi->nm", rb, rc) * la
            + np.einsum("nmi,nmi->nm", rc, ra) * lb
        )
        return np.arctan2(triple, denom).sum(axis=1) / (2.0 * np.pi)

    def _points(self, p: np.ndarray):
        dist, closest = self._unsigned(p)
        inside = self._winding(p) > 0.5
        phi = np.where(inside, -dist, dist)
        direction = np.where(inside[:, None], closest - p, p - closest)
        normal, length = _normalise_rows(direction, np.array([0.0, 0.0, 1.0]))
        if np.any(length <= 1e-12):  # on the surface: the face normal
            a, b, c = self._tri
            for i in np.flatnonzero(length <= 1e-12):
                near = _closest_on_triangles(p[i : i + 1], a, b, c)[0]
                k = int(np.argmin(np.linalg.norm(near - p[i], axis=1)))
                face = np.cross(b[k] - a[k], c[k] - a[k])
                normal[i] = face / np.linalg.norm(face)
        return phi, closest, normal

    def _minimisers(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        ta, tb, tc = self._tri
        centres, _ = self._bounds
        out = np.zeros(a.shape[0])
        for i in range(a.shape[0]):
            p0, d = a[i], b[i] - a[i]
            s_c, _ = _segment_pairs(p0[None], d[None], centres[:, None, :][:, 0], np.zeros((1, 3)))
            near_c = p0 + s_c[:, None] * d
            keep = self._candidates(np.linalg.norm(near_c - centres, axis=1))
            A, B, C = ta[keep], tb[keep], tc[keep]
            best_d, best_s = math.inf, 0.0
            for s_end in (0.0, 1.0):  # the ends against the triangles
                point = p0 + s_end * d
                near = _closest_on_triangles(point[None], A, B, C)[0]
                dist = float(np.min(np.linalg.norm(near - point, axis=1)))
                if dist < best_d:
                    best_d, best_s = dist, s_end
            for e0, e1 in ((A, B), (B, C), (C, A)):  # the segment against the edges
                s, t = _segment_pairs(p0[None], d[None], e0, e1 - e0)
                gap = np.linalg.norm(p0 + s[:, None] * d - (e0 + t[:, None] * (e1 - e0)), axis=1)
                k = int(np.argmin(gap))
                if gap[k] < best_d:
                    best_d, best_s = float(gap[k]), float(s[k])
            crossing = self._crossing(p0, d, A, B, C)
            ends_inside = self._winding(np.stack([p0, p0 + d])) > 0.5
            if crossing is None and not ends_inside.any():
                out[i] = best_s
            else:
                out[i] = self._deepest(p0, d)
        return out

    @staticmethod
    def _crossing(p0, d, a, b, c):
        """The parameter where the segment crosses a triangle (Moller-Trumbore), or None."""
        e1, e2 = b - a, c - a
        h = np.cross(d, e2)
        det = (e1 * h).sum(axis=1)
        ok = np.abs(det) > 1e-14
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        sv = p0 - a
        u = inv * (sv * h).sum(axis=1)
        qv = np.cross(sv, e1)
        v = inv * (qv * d).sum(axis=1)
        t = inv * (qv * e2).sum(axis=1)
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)
        return float(t[hit].min()) if np.any(hit) else None

    def _deepest(self, p0: np.ndarray, d: np.ndarray) -> float:
        samples = np.linspace(0.0, 1.0, 65)
        phi, _, _ = self._points(p0 + samples[:, None] * d)
        k = int(np.argmin(phi))
        lo, hi = samples[max(k - 1, 0)], samples[min(k + 1, 64)]
        inv_phi = (math.sqrt(5.0) - 1.0) / 2.0
        x1, x2 = hi - inv_phi * (hi - lo), lo + inv_phi * (hi - lo)
        f1, f2 = (float(self._points((p0 + x * d)[None])[0][0]) for x in (x1, x2))
        for _ in range(30):
            if f1 <= f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - inv_phi * (hi - lo)
                f1 = float(self._points((p0 + x1 * d)[None])[0][0])
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + inv_phi * (hi - lo)
                f2 = float(self._points((p0 + x2 * d)[None])[0][0])
        best = min(((float(phi[k]), samples[k]), (f1, x1), (f2, x2)))
        return float(best[1])

    @property
    def reference_point(self) -> np.ndarray:
        return self._centroid

    @property
    def characteristic_length(self) -> float:
        return float(np.max(np.linalg.norm(self.vertices - self._centroid, axis=1)))

    def _lowest_point(self) -> float:
        return float(self.vertices[:, 2].min())


# --------------------------------------------------------------------------------------------
# Return springs
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Springs:
    """Torsional return springs, one per joint of q = (theta1, theta2, theta6, theta7).

    ``U(q) = 1/2 sum_j k_j (q_j - rest_j)^2`` (N mm), ``grad U = K (q - rest)`` (N mm/rad).

    Attributes:
        stiffness: ``(k1, k2, k6, k7)`` N mm/rad, each finite and >= 0. Default
            :data:`DEFAULT_STIFFNESS` = (0, 10, 10, 10): none on theta1, which the actuator
            drives (so the free finger closes about theta1 alone, with no actuator force).
        rest: ``(4,)`` rad, the pose where the springs are relaxed, or None: the pose the closing
            starts from (:func:`close_finger` resolves it; ``Closing.springs`` holds the result).

    Raises:
        ValueError: a wrong length, a non-finite entry, a negative stiffness.
    """

    stiffness: tuple[float, float, float, float] = DEFAULT_STIFFNESS
    rest: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        k = as_float_array("Springs.stiffness", self.stiffness, (4,))
        if k.shape != (4,):
            raise ValueError(f"Springs.stiffness must hold 4 values (N mm/rad); got {k.shape}")
        for j, v in enumerate(k):
            if v < 0.0:
                raise ValueError(f"Springs.stiffness[{j}] must be >= 0 N mm/rad; got {v!r}")
        object.__setattr__(self, "stiffness", tuple(float(v) for v in k))
        if self.rest is not None:
            r = as_float_array("Springs.rest", self.rest, (4,))
            if r.shape != (4,):
                raise ValueError(f"Springs.rest must hold 4 angles (rad); got shape {r.shape}")
            object.__setattr__(self, "rest", tuple(float(v) for v in r))

    def with_rest(self, rest: object) -> Springs:
        """The same springs relaxed at ``rest`` ``(4,)`` rad."""
        return Springs(self.stiffness, tuple(np.asarray(rest, dtype=float).tolist()))

    def _rest(self) -> np.ndarray:
        if self.rest is None:
            raise ValueError(
                "Springs.rest is None (the pose the closing starts from): give a rest pose "
                "(Springs(stiffness, rest) or springs.with_rest(q)), or use Closing.springs"
            )
        return np.array(self.rest)

    def energy(self, q: object) -> np.ndarray:
        """U at ``q`` ``(..., 4)`` rad: ``(...)`` N mm.

        Raises:
            ValueError: a bad ``q``; ``rest`` is None.
        """
        q = as_float_array("q", q, (4,))
        dq = q - self._rest()
        return 0.5 * np.einsum("...j,j,...j->...", dq, np.array(self.stiffness), dq)

    def torques(self, q: object) -> np.ndarray:
        """grad U = K (q - rest) at ``q`` ``(..., 4)``: ``(..., 4)`` N mm/rad (the torques the
        springs need from the joints to hold q; they act as -grad U)."""
        q = as_float_array("q", q, (4,))
        return np.array(self.stiffness) * (q - self._rest())


# --------------------------------------------------------------------------------------------
# One finger on the hand: the fast evaluation of a pose (kinematics + contact sites)
# --------------------------------------------------------------------------------------------


def _contact_capsules() -> tuple[tuple[str, str, float], ...]:
    """The capsule of each contact-carrying link that carries its contact point: the link's
    thickest capsule (the cranks' chords O2O3, O5O4; the phalanges O6O7 and O7-tip)."""
    return tuple(max(LINK_CAPSULES[link], key=lambda c: c[2]) for link in CONTACT_LINKS)


_CAPSULES = _contact_capsules()
#: The points the closing reads from the model: the capsules' ends, P9 and P11 (for d0).
_NAMES: tuple[str, ...] = tuple(
    dict.fromkeys([n for c in _CAPSULES for n in c[:2]] + ["P9", "C", "P11"])
)  # P11 last: the points before it turn with theta1 (a slice, not an index array)
_SEG_A = np.array([_NAMES.index(c[0]) for c in _CAPSULES])
_SEG_B = np.array([_NAMES.index(c[1]) for c in _CAPSULES])
_RADII = np.array([c[2] for c in _CAPSULES])
_END_POINTS = np.array(sorted(set(_SEG_A.tolist()) | set(_SEG_B.tolist())))
_N_ENDS = _END_POINTS.size
assert np.array_equal(_END_POINTS, np.arange(_N_ENDS))  # the segments' ends come first
_P9, _P11 = _NAMES.index("P9"), _NAMES.index("P11")
_C, _O3, _O4, _O6, _O7, _TIP = (_NAMES.index(n) for n in ("C", "O3", "O4", "O6", "O7", "tip"))
#: the named points that ride on the spherical 4R's coupler (theta2 turns them about C): the
#: cranks' far ends O3, O4 and the phalanges; O2, O5 (and C) are fixed on the proximal link.
_ON_COUPLER = np.array([_O3, _O4, _O6, _O7, _TIP])
_ON_COUPLER_SET = frozenset(_ON_COUPLER.tolist())
#: the phalanges' start points, on the hinge of their own joint (theta6 at O6, theta7 at O7):
#: the terms of that joint vanish there, so a phalanx's point Hessians are linear along it.
_HINGE_SET = frozenset((_O6, _O7))
assert _P11 == len(_NAMES) - 1
_MOVING = slice(0, _P11)
#: sites in order (link 0 start, end, interior, link 1 start, ...): point index of the ends
_SITE_LINK = np.repeat(np.arange(_LINK_COUNT), _SITES)
_SITE_KIND = np.tile(np.arange(_SITES), _LINK_COUNT)
_ROT_CACHE = 8
#: row of each site in the query of :func:`_contact_sites` (ends, then the interior points)
_SITE_QUERY = np.array(
    [
        [int(np.searchsorted(_END_POINTS, _SEG_A[k])), int(np.searchsorted(_END_POINTS, _SEG_B[k])),
         _END_POINTS.size + k][kind]
        for k, kind in zip(_SITE_LINK, _SITE_KIND, strict=True)
    ]
)  # fmt: skip
#: templates of :func:`_contact_sites`: each site's segment parameter (ends 0 and 1) and
#: validity (the interior sites' are filled per pose)
_SITE_S = np.tile(np.array([0.0, 1.0, 0.0]), _LINK_COUNT)
_SITE_VALID = np.ones(_LINK_COUNT * _SITES, dtype=bool)
_SITE_RADII = _RADII[_SITE_LINK]
#: The phalanges' caps at the knuckle O7 are one sphere (same centre and radius): the distal
#: phalanx's start site duplicates the intermediate's end site, so only the latter is ever a
#: constraint (a contact at O7 is the intermediate's; two equal constraints would make the KKT
#: system singular).
_SHARED_CAP = 3 * CONTACT_LINKS.index("distal") + 0
#: An interior site that ties with an end (to _TIE_MM) stays a site while it lies at least
#: _TIE_MARGIN of the segment from both ends: the link lies flat on a face narrower than itself,
#: from that end to the face's edge, a line contact whose two ends are the end cap and the
#: interior point (strictly lower would make the interior site vanish at the line contact's own
#: solution, where the two are equal to rounding).
_TIE_MM = 1e-9
#: A box: a segment whose distance to a face varies by less than this (mm) over an interval lies
#: flat on it (:meth:`Box._minimisers`).
_FLAT_MM = 1e-9
_TIE_MARGIN = 0.02
assert (
    _CAPSULES[CONTACT_LINKS.index("distal")][0] == _CAPSULES[CONTACT_LINKS.index("intermediate")][1]
)
assert (
    _CAPSULES[CONTACT_LINKS.index("distal")][2] == _CAPSULES[CONTACT_LINKS.index("intermediate")][2]
)


@dataclass(eq=False)
class _Evaluation:
    """One pose of one finger in the palm frame H (internal)."""

    q: np.ndarray  # (4,)
    points: np.ndarray  # (n, 3) the _NAMES points in H
    jacobians: np.ndarray  # (n, 3, 4)
    d0: float
    grad_d0: np.ndarray  # (4,)
    status: str
    coupler_rate: np.ndarray | None = None  # (3,) w in H: the coupler's turn per unit theta2
    # contact sites (12 = 4 links x 3), filled when an object is given
    g: np.ndarray | None = None  # (12,) signed distance of the site's cap to the object, mm
    valid: np.ndarray | None = None  # (12,) bool: the interior site exists
    s: np.ndarray | None = None  # (12,) segment parameter of the site
    grad_g: np.ndarray | None = None  # (12, 4) mm/rad
    object_points: np.ndarray | None = None  # (12, 3) the object's point nearest the site
    normals: np.ndarray | None = None  # (12, 3) unit, force direction on the object (-grad phi)
    frame: Any = None  # the _FingerFrame (for the structural second derivatives)
    obj: Any = None
    _site_hessians: dict = field(default_factory=dict)
    _rates: tuple | None = None
    _d0_exact: np.ndarray | None = None

    def coupler_rates(self) -> tuple[np.ndarray, np.ndarray]:
        """(w, dw/dtheta2) in H: the coupler's angular velocity per unit theta2 and its rate
        (:meth:`FingerModel.coupler_acceleration`, cached per theta2 by the frame)."""
        if self._rates is None:
            fr = self.frame
            w_dot = fr.coupler_acceleration(float(self.q[1]))
            self._rates = (self.coupler_rate, fr._turn(float(self.q[0]) - fr._theta1_home) @ w_dot)
        return self._rates

    def point_hessian_along(
        self, i: int, m: np.ndarray, point: np.ndarray | None = None, jac: np.ndarray | None = None
    ) -> np.ndarray:
        """``(4, 4)`` the second derivatives of the named point i contracted with the vector m
        (``m . d2 x_i / dq dq``, what a site's Hessian needs), exact from the mechanism's
        structure (the coupler's angular acceleration to ~1e-10): theta1 turns everything
        rigidly about the O1 axis e1; theta2 turns the 4R's coupler (and what rides on it) about
        C with angular velocity w(theta2); theta6 and theta7 are hinges on the coupler along
        a = O3 -> O4 (through O6 and O7). In a few dot products: ``m . (u x v) = v . (m x u)``
        and ``u x (u x v) = u (u . v) - v`` for a unit u.

        ``point`` (3,) and ``jac`` (3, 4): a point carried by the same bodies as point i (on
        the segment from a point whose terms vanish there, O6 or O7, to i): every term is
        linear in the point and its Jacobian, so this is the segment's interpolation of the
        ends' values in one call."""
        p, fr = self.points, self.frame
        x = p[i] if point is None else point
        jx = self.jacobians[i] if jac is None else jac
        m0, m1, m2 = float(m[0]), float(m[1]), float(m[2])
        h = np.zeros((4, 4))
        if i in _ON_COUPLER_SET:
            w, w_dot = self.coupler_rates()
            r = x - p[_C]
            wr = _cross3(w, r)
            h[1, 1] = float(m @ (_cross3(w_dot, r) + _cross3(w, wr)))
            mixed = _cross3((m0, m1, m2), w) @ jx[:, 2:]  # m . (w x J_6), m . (w x J_7)
            h[1, 2:] = mixed
            h[2:, 1] = mixed
            if i == _O7 or i == _TIP:
                a = p[_O4] - p[_O3]
                a = a / math.sqrt(float(a @ a))
                ma = float(m @ a)
                v = x - p[_O6]
                h[2, 2] = ma * float(a @ v) - float(m @ v)
                if i == _TIP:
                    v = x - p[_O7]
                    h[2, 3] = h[3, 2] = h[3, 3] = ma * float(a @ v) - float(m @ v)
        if i != _P11:
            e = fr._axis
            v = x - fr._o1
            h[0, 0] = float(m @ e) * float(e @ v) - float(m @ v)
            turned = _cross3((m0, m1, m2), e) @ jx[:, 1:]  # m . (e1 x J_j)
            h[0, 1:] = turned
            h[1:, 0] = turned
        return h

    def site_hessian(self, i: int) -> np.ndarray:
        """``(4, 4)`` Hessian of site i's g: at an end, ``J^T Phi J + sum_k m_k H(x_k)``
        (Phi: the object's Hessian of phi at x, m = grad phi); inside the segment, with the
        minimiser s moving (``G(q, s) = phi(A + s (B - A))``):
        ``G_qq - G_qs G_qs^T / G_ss``."""
        if i in self._site_hessians:
            return self._site_hessians[i]
        link, kind = divmod(i, _SITES)
        ia, ib = _SEG_A[link], _SEG_B[link]
        s = float(self.s[i])
        m = -self.normals[i]
        x = (1.0 - s) * self.points[ia] + s * self.points[ib]
        jx = (1.0 - s) * self.jacobians[ia] + s * self.jacobians[ib]
        phi_h = self.obj._phi_hessian_at(x)
        h = jx.T @ (phi_h @ jx)
        if 0.0 < s < 1.0 and ia in _HINGE_SET:  # a phalanx: one call at x (linear in it)
            h = h + self.point_hessian_along(ib, m, x, jx)
        else:
            if s < 1.0:
                h = h + (1.0 - s) * self.point_hessian_along(ia, m)
            if s > 0.0:
                h = h + s * self.point_hessian_along(ib, m)
        if kind == 2:
            d = self.points[ib] - self.points[ia]
            g_ss = float(d @ phi_h @ d)
            if g_ss > 1e-12:
                g_qs = jx.T @ (phi_h @ d) + (self.jacobians[ib] - self.jacobians[ia]).T @ m
                h = h - np.outer(g_qs, g_qs) / g_ss
        h = 0.5 * (h + h.T)
        self._site_hessians[i] = h
        return h

    def link_distances(self) -> np.ndarray:
        g = np.where(self.valid, self.g, np.inf).reshape(_LINK_COUNT, _SITES)
        return g.min(axis=1)


class _FingerFrame:
    """A finger of a hand with its placement, stops and a cached exact evaluation.

    theta1 turns the whole finger rigidly about the O1 axis (+y of B through P1), so a pose that
    differs from an evaluated one only in theta1 is that evaluation turned about O1 (points,
    and the Jacobian columns of theta2, theta6, theta7; the theta1 column is e_y x (x - P1)):
    the same numbers as :meth:`FingerModel.point_motion` to rounding, at a fraction of its cost.
    """

    def __init__(self, hand: HandParams, finger: int) -> None:
        self.hand = hand
        self.finger = finger
        self.model = finger_model(hand.finger)
        frame = base_frames(hand)[finger]
        self.rotation = frame[:3, :3].copy()
        self.origin = frame[:3, 3].copy()
        self.p1 = self.model.p1.copy()  # frame B, at every theta1 (on the O1 axis)
        axis = self.rotation[:, 1]  # the O1 axis (+y of B) in H
        self._o1 = self.rotation @ self.p1 + self.origin
        self._axis_outer = np.outer(axis, axis)
        self._axis_skew = np.array(
            [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
        )
        self.limits = hand.joint_limits
        self._axis = axis
        self._theta1_home = float(self.model.home[0])
        self._w_dots: dict[float, np.ndarray] = {}  # theta2 -> dw/dtheta2 at home theta1
        self._frame = frame.copy()  # T_HB
        self._cache: dict[tuple[float, float, float], tuple] = {}
        self.evaluations = 0  # model evaluations (point_jacobians calls, for the benchmark)

    def kinematics(self, q: np.ndarray) -> _Evaluation:
        key = (float(q[1]), float(q[2]), float(q[3]))
        base = self._cache.get(key)
        if base is None:
            motion = self.model.point_jacobians(q, _NAMES, frame=self._frame)
            self.evaluations += 1
            base = (float(q[0]), motion.points, motion.jacobians, motion.status,
                    motion.coupler_rate)  # fmt: skip
            if len(self._cache) >= _ROT_CACHE:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = base
        theta1, points, jac, status, rate = base
        delta = float(q[0]) - theta1
        if delta != 0.0:
            c, s = math.cos(delta), math.sin(delta)
            turn = self._axis_outer * (1.0 - c) + c * np.eye(3) + s * self._axis_skew  # Rodrigues
            points = points.copy()
            jac = jac.copy()
            rel = (points[_MOVING] - self._o1) @ turn.T
            points[_MOVING] = rel + self._o1
            jac[_MOVING, :, 1:] = np.matmul(turn, jac[_MOVING, :, 1:])
            jac[_MOVING, :, 0] = rel @ self._axis_skew.T  # a x (x - O1)
            rate = turn @ rate
        diff = points[_P9] - points[_P11]
        d0 = math.sqrt(float(diff @ diff))
        grad = (diff / d0) @ jac[_P9]
        ev = _Evaluation(np.array(q, dtype=float), points, jac, d0, grad, status)
        ev.coupler_rate = rate
        return ev

    def evaluate(self, q: np.ndarray, obj: _Object | None) -> _Evaluation:
        ev = self.kinematics(q)
        ev.frame = self
        if obj is not None:
            ev.obj = obj
            _contact_sites(ev, obj)
        return ev

    def _turn(self, angle: float) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        return self._axis_outer * (1.0 - c) + c * np.eye(3) + s * self._axis_skew

    def coupler_acceleration(self, theta2: float) -> np.ndarray:
        """dw/dtheta2 (3,) in H at home theta1 (cached per theta2)."""
        w_dot = self._w_dots.get(theta2)
        if w_dot is None:
            w_dot = self.rotation @ self.model.coupler_acceleration(theta2)
            if len(self._w_dots) >= 64:
                self._w_dots.pop(next(iter(self._w_dots)))
            self._w_dots[theta2] = w_dot
        return w_dot


def _d0_hessian_exact(ev: _Evaluation, frame: _FingerFrame) -> np.ndarray:
    """The part of d0's Hessian known in closed form at an evaluation (d0 = |P9 - P11|):
    ``J9^T (I - u u^T) J9 / d0`` plus the theta1 rows of ``u . d2 P9``, theta1 turning P9 about
    the O1 axis e1 (``d2 P9 / dtheta1 dq_j = e1 x J9_j``, ``e1 x (e1 x (P9 - O1))``). The rest,
    ``u . d2 P9 / dq_i dq_j`` over theta2, theta6, theta7 (the transmission's curvature), comes
    from differences (:meth:`_Problem._hessians`)."""
    cached = ev._d0_exact
    if cached is not None:
        return cached
    j9 = ev.jacobians[_P9]
    u = (ev.points[_P9] - ev.points[_P11]) / ev.d0
    ju = u @ j9
    h = (j9.T @ j9 - np.outer(ju, ju)) / ev.d0
    se = frame._axis_skew
    row = u @ (se @ j9)  # u . (e1 x J9_j)
    row[0] = u @ (se @ se @ (ev.points[_P9] - frame._o1))
    h[0, :] += row
    h[:, 0] += row
    h[0, 0] -= row[0]
    ev._d0_exact = h
    return h


def _d0_curvatures(
    frame: _FingerFrame, q: np.ndarray, basis: np.ndarray, d0: float | None = None
) -> np.ndarray:
    """``(m, m)`` ``basis^T H(d0) basis``: the second derivatives of the actuator length d0(q)
    (loop 4 of the closed chain, every joint) along the columns of ``basis (4, m)`` (unit),
    at the pose itself, with no cache.

    Complex step of a second derivative f2 along a direction z (f4: the fourth). Exact (``d0``
    None; Lai and Crassidis 2008): with w = exp(i pi / 4) (w^2 = i, w^4 = -1),
    ``f(x + h w z) + f(x - h w z) = 2 f + i h^2 f2 - h^4 f4 / 12 + ...``, so
    ``f2 = Im(f(x + h w z) + f(x - h w z)) / h^2``, with no subtractive cancellation and a
    truncation of O(h^4) (h = 1e-3: within ~1e-9 mm/rad^2 of differences of the exact
    gradient, tested). The reading (``d0`` = d0(q) given): one evaluation per direction,
    ``f(x + i h z) = f + i h f1 - h^2 f2 / 2 + h^4 f4 / 24 - ...``, so
    ``f2 = 2 (f - Re f(x + i h z)) / h^2``, whose subtraction loses ~1e-6 mm/rad^2 at
    h = 3e-4 (the largest error over 300 random poses within the stops: 1.8e-6; tested within
    1e-4). The chain is complex-analytic (its loops' closures in complex numbers, as the
    model's complex-step Jacobians use). The mixed terms by polarisation,
    ``z_a^T H z_b = (f2(z_a + z_b) - f2(z_a) - f2(z_b)) / 2``: m (m + 1) / 2 directions (3 for
    the usual two-dimensional tangent space, d0 and one contact), two evaluations each for the
    exact value, one for the reading."""
    model = frame.model
    params, k = model.params, model.constants
    sr, sf = model.sigma_rssr, model.sigma_five_bar
    t1, t2, t6, t7 = (float(x) for x in q)

    def at(d: complex, z: np.ndarray) -> complex:
        z1, z2, z6, z7 = (float(x) for x in z)
        return evaluate_chain(t1 + d * z1, t2 + d * z2, t6 + d * z6, t7 + d * z7, params, k,
                              sr, sf, PYTHON_COMPLEX).d0  # fmt: skip

    if d0 is None:
        h = _D0_CURVATURE_STEP
        step = h * _EIGHTH_ROOT

        def second(z: np.ndarray) -> float:
            return (at(step, z).imag + at(-step, z).imag) / (h * h)

    else:
        h = _D0_READING_STEP

        def second(z: np.ndarray) -> float:
            return 2.0 * (d0 - at(1j * h, z).real) / (h * h)

    m = basis.shape[1]
    out = np.zeros((m, m))
    for a in range(m):
        out[a, a] = second(basis[:, a])
    for a in range(m):
        for b in range(a + 1, m):
            mixed = 0.5 * (second(basis[:, a] + basis[:, b]) - out[a, a] - out[b, b])
            out[a, b] = out[b, a] = mixed
    return out


def _contact_sites(ev: _Evaluation, obj: _Object) -> None:
    """Fill the 12 contact sites of an evaluation (4 links x (start, end, interior)).

    Site value g = phi(x) - r (x: the site's point on the segment, r: the capsule radius), the
    signed distance of the capsule's cap there to the object; for the interior site, x is the
    segment's point where phi is smallest (valid only strictly inside the segment and below
    both ends). Gradient (envelope theorem: the minimiser s is held fixed, the first-order change
    of phi(x(s*)) with s vanishes at an interior minimiser):
    ``grad g = grad phi(x) . ((1 - s) J_A + s J_B)``.
    """
    pts, jac = ev.points, ev.jacobians
    a, b = pts[_SEG_A], pts[_SEG_B]
    s_i = obj._minimisers(a, b)
    # the query: the segments' end points (the named points 0.._N_ENDS - 1), then the interior
    # points; a site's value, nearest point and normal are its query row's
    query = np.empty((_N_ENDS + _LINK_COUNT, 3))
    query[:_N_ENDS] = pts[:_N_ENDS]
    query[_N_ENDS:] = a + s_i[:, None] * (b - a)
    phi_q, closest_q, normal_q = obj._points(query)
    j_a = jac[_SEG_A]
    j_q = np.empty((_N_ENDS + _LINK_COUNT, 3, 4))
    j_q[:_N_ENDS] = jac[:_N_ENDS]
    j_q[_N_ENDS:] = j_a + s_i[:, None, None] * (jac[_SEG_B] - j_a)
    grad_q = np.matmul(normal_q[:, None, :], j_q)[:, 0, :]
    s = _SITE_S.copy()
    s[2::3] = s_i
    phi_inside = phi_q[_N_ENDS:]
    lowest_end = np.minimum(phi_q[_SEG_A], phi_q[_SEG_B])
    valid = _SITE_VALID.copy()
    valid[2::3] = ((s_i > 0.0) & (s_i < 1.0) & (phi_inside < lowest_end - 1e-12)) | (
        (s_i >= _TIE_MARGIN) & (s_i <= 1.0 - _TIE_MARGIN) & (phi_inside <= lowest_end + _TIE_MM)
    )  # a flat contact from an end to a point inside (a face narrower than the link): a tie
    ev.g = phi_q[_SITE_QUERY] - _SITE_RADII
    ev.valid = valid
    ev.s = s
    ev.grad_g = grad_q[_SITE_QUERY]
    ev.object_points = closest_q[_SITE_QUERY]
    ev.normals = -normal_q[_SITE_QUERY]


# --------------------------------------------------------------------------------------------
# The quasi-static solve: active-set Newton on the KKT system (SLSQP as fallback)
# --------------------------------------------------------------------------------------------

_DISPLACEMENT, _FORCE = "displacement", "force"
#: Newton iterations per solve, and active-set changes, before the solve gives up (fallback).
_NEWTON_ITERATIONS = 40
_STALLED_ITERATIONS = 4
_ACTIVE_SET_CHANGES = 16
#: An inactive site or stop violated by more than this (mm, rad) enters the active set.
_FEASIBILITY_MM = 1e-9
#: A contact force or stop torque below -this (N, N mm) leaves the active set; above it and
#: below 0 it is rounding at a contact that is just made or just lost, and set to 0.
_MULTIPLIER_TOLERANCE = 1e-9
#: Convergence of a step: constraint residual (mm, rad) and stationarity residual relative to
#: the size of the terms it balances; the final state is solved tighter.
_STEP_TOLERANCE = 1e-5
_FINAL_TOLERANCE = 1e-11
#: a tightly solved state (the final one) forms its Hessian anew once the residual falls by less
#: than this factor per Newton step (a chord converges linearly; 0.3 for the steps).
_FINAL_RATE = 0.05
#: every solved step meets its constraints (d0 = d0_step, g = 0 at its contacts, the stops)
#: to this (mm, rad); the final state to _FINAL_TOLERANCE.
_CONSTRAINT_MM = 1e-7
#: forward-difference step (rad) of the exact gradients that gives the Hessians, and the joint
#: distance (rad) over which a Hessian is reused.
_FD_STEP = 1e-6
_HESSIAN_REUSE = 0.5
#: the joint distance (rad) from the pose a step's Lagrangian Hessian was formed at within which
#: the next step's first Newton step uses it (a chord across steps; the constraints and the
#: residual are always those of the pose itself, so only the rate of convergence depends on it).
_CHORD_REACH = 0.05
#: the longest Newton step (rad, infinity norm).
_TRUST = 0.25
#: the first move (rad) from a saddle along its direction of negative curvature.
_ESCAPE = 0.02
#: the step (rad, along a unit direction) of d0's second derivatives by complex step in the
#: stability check (:func:`_d0_curvatures`; truncation O(h^4), rounding ~1e-12 mm/rad^2).
_D0_CURVATURE_STEP = 1e-3
#: the root of unity of that complex step, exp(i pi / 4).
_EIGHTH_ROOT = complex(math.sqrt(0.5), math.sqrt(0.5))
#: the step (rad) of the one-evaluation reading of those second derivatives (the real part of
#: a complex step; error ~1e-6 mm/rad^2, rounding), and the margin (N mm/rad^2 per N of
#: actuator force, 500 times the largest error measured) below which the reading of the reduced
#: curvature is replaced by the exact value: every reading that decides, a loss of stability or
#: a curvature within the margin of 0, is exact.
_D0_READING_STEP = 3e-4
_READING_MARGIN = 1e-3
#: states (same active set) through which the next step's pose is extrapolated (cubic).
_EXTRAPOLATION_POINTS = 4


_UNASSEMBLED = (Status.CANNOT_ASSEMBLE.value, Status.OUTSIDE_JOINT_LIMITS.value)


def _least_squares(rows: np.ndarray, b: np.ndarray) -> np.ndarray:
    """nu minimising |b - rows^T nu| (the multipliers that best balance b)."""
    if rows.shape[0] == 0:
        return np.zeros(0)
    gram = rows @ rows.T
    if rows.shape[0] == 1:
        if gram[0, 0] > 0.0:
            return (rows @ b) / gram[0, 0]
        return np.linalg.lstsq(rows.T, b, rcond=None)[0]
    try:
        return _linalg.solve(gram, rows @ b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(rows.T, b, rcond=None)[0]


def _min_norm(rows: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The smallest dq with ``rows dq = c`` (rows of full rank; least squares otherwise)."""
    try:
        return rows.T @ _linalg.solve(rows @ rows.T, c)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(rows, c, rcond=None)[0]


def _scale(b: np.ndarray, rows: np.ndarray, nu: np.ndarray) -> float:
    """The size of the terms the stationarity balances (N mm): |b| and |nu_i grad c_i|."""
    size = float(np.abs(b).max())
    if nu.size:
        size = max(size, float((np.abs(rows) * np.abs(nu)[:, None]).max()))
    return max(size, 1e-12)


@dataclass(eq=False)
class _State:
    """A solved pose (internal): the KKT point of one step or of the final force balance."""

    q: np.ndarray
    ev: _Evaluation
    sites: tuple[int, ...]
    limits: tuple[int, ...]  # 2 j + side (0: lower stop, 1: upper stop)
    site_forces: np.ndarray  # (12,) N
    limit_torques: np.ndarray  # (4,) N mm, the stops' torque on the joints
    force: float  # actuator force F, N
    residual: float  # relative stationarity residual
    multipliers: dict
    hessian: np.ndarray | None = None  # the Lagrangian's Hessian the solve last used
    hessian_q: np.ndarray | None = None  # the pose it was formed at


class _Problem:
    """One finger closing on one object: the energy, the constraints and their solve."""

    def __init__(self, frame: _FingerFrame, obj: _Object | None, springs: Springs, f10: float):
        self.frame = frame
        self.obj = obj
        self.k = np.array(springs.stiffness)
        self.rest = np.array(springs.rest)
        self.f10 = f10
        self.limits = frame.limits
        self._hessian: tuple | None = None
        self._k_diag = np.diag(self.k)
        self._stop_sign = np.array([1.0, -1.0])  # lower stop: q - q_lo; upper: q_hi - q
        self.hessian_refreshes = 0

    def evaluate(self, q: np.ndarray) -> _Evaluation:
        return self.frame.evaluate(q, self.obj)

    # -- constraint rows ---------------------------------------------------------------------
    def _rows(self, ev: _Evaluation, sites, limits, mode, target):
        ids: list = []
        rows: list = []
        values: list = []
        if mode == _DISPLACEMENT:
            ids.append("d0")
            rows.append(ev.grad_d0)
            values.append(ev.d0 - target)
        for i in sites:
            ids.append(i)
            rows.append(ev.grad_g[i])
            values.append(ev.g[i])
        for code in limits:
            j, side = divmod(code, 2)
            row = np.zeros(4)
            row[j] = 1.0 if side == 0 else -1.0
            ids.append(("limit", code))
            rows.append(row)
            values.append(row[j] * (ev.q[j] - self.limits[j, side]))
        return ids, np.array(rows).reshape(-1, 4), np.array(values)

    def _hessians(self, q: np.ndarray, ev: _Evaluation) -> None:
        """The Hessian of d0 at q by forward differences of its exact gradient (the theta1
        column costs no model evaluation: a turn about O1); kept as the remainder beyond its
        exact part (:func:`_d0_hessian_exact`), which varies slowly with the pose."""
        hd0 = np.zeros((4, 4))
        for j in range(1, 4):
            qj = q.copy()
            qj[j] += _FD_STEP
            evj = self.frame.kinematics(qj)
            hd0[:, j] = (evj.grad_d0 - ev.grad_d0) / _FD_STEP
        exact = _d0_hessian_exact(ev, self.frame)
        hd0[:, 0] = exact[:, 0]  # theta1's column is exact: a turn about O1
        hd0 = 0.5 * (hd0 + hd0.T)
        self._hessian = (q.copy(), hd0 - exact, None)
        self.hessian_refreshes += 1

    def _springs_and_sites(self, ev, ids, nu, mode) -> tuple[np.ndarray, float]:
        """The Lagrangian's Hessian ``(4, 4)`` without d0's part, K - sum_i nu_i H(c_i) (the
        sites' Hessians exact, :meth:`_Evaluation.site_hessian`), and d0's weight in it
        (f10 under force control, less the d0 constraint's multiplier)."""
        h = self._k_diag.copy()
        weight_d0 = self.f10 if mode == _FORCE else 0.0
        for i, v in zip(ids, nu, strict=True):
            if i == "d0":
                weight_d0 -= v
            elif not isinstance(i, tuple) and v != 0.0:
                h = h - v * ev.site_hessian(i)
        return h, weight_d0

    def _lagrangian_hessian(self, q, ev, ids, nu, mode, force: bool = False) -> np.ndarray:
        """K + f10 H(d0) (force mode) - sum_i nu_i H(c_i): the sites' Hessians exact
        (:meth:`_Evaluation.site_hessian`), d0's exact part at ``ev`` plus the remainder from
        differences of its exact gradient (kept along the path, refreshed beyond a joint
        distance or where Newton slows down)."""
        h, weight_d0 = self._springs_and_sites(ev, ids, nu, mode)
        if weight_d0 != 0.0:
            if (
                force
                or self._hessian is None
                or np.abs(self._hessian[0] - q).max() > _HESSIAN_REUSE
            ):
                self._hessians(q, ev)
            h = h + weight_d0 * (_d0_hessian_exact(ev, self.frame) + self._hessian[1])
        return h

    # -- the Newton solve ----------------------------------------------------------------------
    def solve(self, q, sites, limits, mode, target, tol, chord=None) -> _State | None:
        """The KKT point of one step (``mode`` displacement: d0 = target, F unknown) or of the
        force balance (``mode`` force: F = f10), from ``q`` with an active-set guess; None where
        the Newton iteration fails (the caller then tries another start or SLSQP).

        Newton-Lagrange steps on ``grad U (+ f10 grad d0) = sum_i nu_i grad c_i, c_i = 0`` over
        the active constraints (d0, the touching sites, the stops at their bounds); a violated
        inactive constraint enters the set, a constraint whose multiplier turns negative
        leaves it (at convergence). Converged: constraints within ``min(tol, 1e-7)`` mm (rad)
        and the stationarity residual within ``tol`` of the size of the terms it balances, with
        the multipliers re-solved by least squares at the final pose. ``chord`` (a
        previous state of the same active set) lends its Lagrangian Hessian to the first
        Newton step (formed anew as soon as the iteration slows down)."""
        q = np.array(q, dtype=float)
        sites, limits = list(sites), list(limits)
        changes = 0
        previous, best, stalled = math.inf, math.inf, 0
        refreshed_here = False
        c_tol = min(tol, _CONSTRAINT_MM)
        nu_kkt: np.ndarray | None = None
        h, h_ids, h_q = None, None, None
        if chord is not None and chord.hessian is not None:
            head = ["d0"] if mode == _DISPLACEMENT else []
            if head + list(chord.sites) + [("limit", c) for c in chord.limits] == head + sites + [
                ("limit", c) for c in limits
            ]:
                h, h_q = chord.hessian, chord.hessian_q
                h_ids = head + sites + [("limit", c) for c in limits]
        ev = self.evaluate(q)
        for _ in range(_NEWTON_ITERATIONS):
            if ev.status in _UNASSEMBLED:
                return None
            if ev.valid is not None:  # an interior site that vanished hands over to its end
                for pos, i in enumerate(sites):
                    if not ev.valid[i]:
                        link = i // _SITES
                        sites[pos] = 3 * link + (0 if ev.g[3 * link] <= ev.g[3 * link + 1] else 1)
                        nu_kkt = None
                if len(set(sites)) != len(sites):
                    sites = list(dict.fromkeys(sites))
            added = self._most_violated(ev, sites, limits)
            if added is not None:
                if (
                    changes >= _ACTIVE_SET_CHANGES
                    or len(sites) + len(limits) + (mode == _DISPLACEMENT) >= 4
                ):
                    return None
                changes += 1
                if isinstance(added, int):
                    sites.append(added)
                else:
                    limits.append(added[1])
                previous, best, stalled, nu_kkt = math.inf, math.inf, 0, None
                continue
            ids, rows, c = self._rows(ev, sites, limits, mode, target)
            b = self.k * (q - self.rest)
            if mode == _FORCE:
                b = b + self.f10 * ev.grad_d0
            nu = nu_kkt if nu_kkt is not None else _least_squares(rows, b)
            r = b - rows.T @ nu
            scale = _scale(b, rows, nu)
            c_max = float(np.abs(c).max()) if c.size else 0.0
            r_max = float(np.abs(r).max())
            if c_max <= c_tol and r_max <= 10.0 * tol * scale:
                nu = _least_squares(rows, b)  # the best multipliers at this pose
                r = b - rows.T @ nu
                scale = _scale(b, rows, nu)
                r_max = float(np.abs(r).max())
                if r_max <= tol * scale:
                    dropped = self._most_negative(
                        ids, nu, max(_MULTIPLIER_TOLERANCE, 10 * tol * scale)
                    )
                    if dropped is None:
                        state = self._state(q, ev, sites, limits, ids, nu, r_max / scale)
                        if h_ids == ids:
                            state.hessian, state.hessian_q = h, h_q
                        return state
                    if changes >= _ACTIVE_SET_CHANGES:
                        return None
                    changes += 1
                    if isinstance(dropped, tuple):
                        limits.remove(dropped[1])
                    else:
                        sites.remove(dropped)
                    previous, best, stalled, nu_kkt = math.inf, math.inf, 0, None
                    continue
            residual = max(c_max, r_max / scale)
            # give up where the iteration stops converging (an active set with no solution)
            if residual < 0.5 * best:
                best, stalled = residual, 0
            else:
                stalled += 1
                if stalled >= _STALLED_ITERATIONS:
                    return None
            # the Lagrangian's Hessian is formed once per active set and kept while Newton
            # converges fast (a chord method: the pose moves little within a step); anew when
            # the iteration slows down, with d0's differences refreshed once if they are old
            slow = residual > (0.3 if tol >= _STEP_TOLERANCE else _FINAL_RATE) * previous
            previous = residual
            if h_ids != ids or slow:
                stale = (
                    slow
                    and not refreshed_here
                    and self._hessian is not None
                    and np.abs(self._hessian[0] - q).max() > 1e-3
                )
                h = self._lagrangian_hessian(q, ev, ids, nu, mode, force=stale)
                refreshed_here = refreshed_here or stale
                h_ids, h_q = list(ids), q
            m = len(ids)
            kkt = np.zeros((4 + m, 4 + m))
            kkt[:4, :4] = h
            kkt[:4, 4:] = -rows.T
            kkt[4:, :4] = rows
            try:
                sol = _linalg.solve(kkt, np.concatenate([-b, -c]))
            except np.linalg.LinAlgError:
                return None
            dq = sol[:4]
            if not np.all(np.isfinite(sol)):
                return None
            nu_kkt = sol[4:]
            step = float(np.abs(dq).max())
            if step > _TRUST:
                dq = dq * (_TRUST / step)
                nu_kkt = None
            q = q + dq
            ev = self.evaluate(q)
        return None

    def _most_violated(self, ev: _Evaluation, sites, limits):
        worst, which = -_FEASIBILITY_MM, None
        if ev.g is not None:
            g = np.where(ev.valid, ev.g, np.inf)
            g[list(sites)] = np.inf
            g[_SHARED_CAP] = np.inf  # the intermediate's own cap at O7 stands for it
            i = int(np.argmin(g))
            if g[i] < worst:
                worst, which = float(g[i]), i
        # the stops' gaps in code order 2 j + side (0: q_j - lower, 1: upper - q_j)
        gaps = (self._stop_sign * (ev.q[:, None] - self.limits)).ravel()
        if limits:
            gaps[list(limits)] = np.inf
        code = int(np.argmin(gaps))
        if gaps[code] < worst:
            which = ("limit", code)
        return which

    @staticmethod
    def _most_negative(ids, nu, tolerance):
        worst, which = -tolerance, None
        for i, v in zip(ids, nu, strict=True):
            if i == "d0":
                continue
            if v < worst:
                worst, which = float(v), i
        return which

    def _state(self, q, ev, sites, limits, ids, nu, residual) -> _State:
        site_forces = np.zeros(_LINK_COUNT * _SITES)
        limit_torques = np.zeros(4)
        multipliers = {}
        force = self.f10
        for i, v in zip(ids, nu, strict=True):
            multipliers[i] = float(v)
            if i == "d0":
                force = -float(v)
            elif isinstance(i, tuple):
                j, side = divmod(i[1], 2)
                limit_torques[j] = max(float(v), 0.0) * (1.0 if side == 0 else -1.0)
            else:
                site_forces[i] = max(float(v), 0.0)
        # q may sit on a stop to rounding: clip onto it (within the feasibility tolerance)
        q = np.minimum(np.maximum(q, self.limits[:, 0]), self.limits[:, 1])
        return _State(q=q, ev=ev, sites=tuple(sorted(sites)), limits=tuple(sorted(limits)),
                      site_forces=site_forces, limit_torques=limit_torques, force=force,
                      residual=residual, multipliers=multipliers)  # fmt: skip

    def tangent(self, state: _State) -> tuple[np.ndarray, dict]:
        """d q / d(d0) and d nu / d(d0) of the step solution at ``state`` (displacement mode):
        the KKT system differentiated with respect to the target d0."""
        ids, rows, _ = self._rows(state.ev, state.sites, state.limits, _DISPLACEMENT, state.ev.d0)
        nu = np.array([state.multipliers.get(i, -state.force if i == "d0" else 0.0) for i in ids])
        h = state.hessian
        if h is None:
            h = self._lagrangian_hessian(state.q, state.ev, ids, nu, _DISPLACEMENT)
        m = len(ids)
        kkt = np.zeros((4 + m, 4 + m))
        kkt[:4, :4] = h
        kkt[:4, 4:] = -rows.T
        kkt[4:, :4] = rows
        rhs = np.zeros(4 + m)
        rhs[4] = 1.0  # d(d0 - target)/d target = -1 moves to the right-hand side
        try:
            sol = _linalg.solve(kkt, rhs)
        except np.linalg.LinAlgError:
            return np.zeros(4), {}
        if not np.all(np.isfinite(sol)):
            return np.zeros(4), {}
        return sol[:4], dict(zip(ids, sol[4:], strict=True))

    def energy(self, state: _State, mode: str) -> float:
        """The function each solve minimises: U (displacement) or U + f10 d0 (force)."""
        u = 0.5 * float(self.k @ (state.q - self.rest) ** 2)
        return u + (self.f10 * state.ev.d0 if mode == _FORCE else 0.0)

    def _tangent_hessian(
        self, ev, ids, nu, mode, basis, exact: bool = True
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """The Lagrangian's Hessian ``(4, 4)`` at the evaluation ``ev``, its reduction
        ``(m, m)`` on the tangent space spanned by ``basis (4, m)`` (orthonormal), and d0's
        weight w = F in it (f10 under force control). The reduction is taken at ``ev`` with
        nothing kept from other poses: the springs' K, the sites' Hessians in closed form
        (:meth:`_Evaluation.site_hessian`), d0's along the basis by complex step
        (:func:`_d0_curvatures`: exact, or the one-evaluation reading, within ~1e-6 |w|). The
        full Hessian takes d0's closed-form part and the kept remainder from differences (never
        refreshed here), corrected on the tangent space to that reduction."""
        h, weight_d0 = self._springs_and_sites(ev, ids, nu, mode)
        if weight_d0 == 0.0:
            return h, basis.T @ h @ basis, 0.0
        known = _d0_hessian_exact(ev, self.frame)
        if self._hessian is not None:
            known = known + self._hessian[1]
        h = h + weight_d0 * known
        d0_part = _d0_curvatures(self.frame, ev.q, basis, None if exact else ev.d0)
        correction = weight_d0 * (d0_part - basis.T @ known @ basis)
        h = h + basis @ correction @ basis.T
        return h, basis.T @ h @ basis, weight_d0

    def curvature(self, state: _State, mode: str):
        """Smallest eigenvalue (N mm/rad^2) of the Lagrangian's Hessian on the tangent space of
        the constraints that carry a load (d0 and the sites and stops with a multiplier), and
        its eigenvector (4,) in joint space: negative at a saddle, where the step's pose is not
        a minimum. (inf, None) where the constraints fix the pose.

        Taken at the state itself, with nothing cached or borrowed from the solve (whose
        Hessian may be a chord from an earlier pose, and d0's difference part older still):
        ``Z^T (K - sum_i nu_i H(g_i)) Z + w Z^T H(d0) Z``, Z an orthonormal basis of the
        tangent space, the sites' Hessians in closed form at the state's evaluation
        (:meth:`_Evaluation.site_hessian`), d0's along Z by complex step
        (:func:`_d0_curvatures`), w = F (f10 under force control): first its one-evaluation
        reading (error ~1e-6 |w|), then, wherever that is below ``_READING_MARGIN |w|``
        (near or below 0), the exact value, so that every value that decides is exact."""
        target = state.ev.d0
        ids, rows, _ = self._rows(state.ev, state.sites, state.limits, mode, target)
        nu = np.array([state.multipliers.get(i, 0.0) for i in ids])
        keep = [n for n, (i, v) in enumerate(zip(ids, nu, strict=True))
                if i == "d0" or v > _MULTIPLIER_TOLERANCE]  # fmt: skip
        rows = rows[keep]
        if rows.shape[0] >= 4:
            return math.inf, None
        basis = _linalg.null_space(rows)
        if basis.shape[1] == 0:
            return math.inf, None
        h, reduced, weight_d0 = self._tangent_hessian(state.ev, ids, nu, mode, basis, False)
        values, vectors = _linalg.eigh(0.5 * (reduced + reduced.T))
        if values[0] < _READING_MARGIN * abs(weight_d0):  # near or below 0: exact
            h, reduced, _ = self._tangent_hessian(state.ev, ids, nu, mode, basis, True)
            values, vectors = _linalg.eigh(0.5 * (reduced + reduced.T))
        # the Hessian at the state, right on its tangent space: the next step's chord
        state.hessian, state.hessian_q = h, state.ev.q
        direction = basis @ vectors[:, 0]
        direction = direction * (1.0 if direction[np.argmax(np.abs(direction))] > 0 else -1.0)
        return float(values[0]), direction

    def settle(self, state: _State, mode: str, target: float, tol: float) -> _State:
        """The state itself if it is a minimum; else the minimum reached by descending from it
        along its direction of negative curvature (a symmetric state takes the branch whose
        largest joint change is positive): the finger leaves an unstable equilibrium."""
        scale = float(np.abs(self.k).max()) + 1e-9
        if mode == _DISPLACEMENT and all(
            abs(v) <= _MULTIPLIER_TOLERANCE for v in state.multipliers.values()
        ):
            return state  # no load on a curved constraint: the Hessian is K >= 0, a minimum
        value, direction = self.curvature(state, mode)  # exact at the state: no cache
        if direction is None or value >= -1e-6 * scale:
            return state
        base = self.energy(state, mode)
        for sign in (1.0, -1.0):
            start = state.q + sign * _ESCAPE * direction
            moved = self.descend(start, state.sites, state.limits, mode, target, tol)
            if moved is None:
                moved = self.fallback(start, mode, target, tol)
            if moved is not None and self.energy(moved, mode) < base - 1e-12 * (1 + abs(base)):
                return moved
        return state

    def descend(self, q, sites, limits, mode, target, tol) -> _State | None:
        """A minimum near ``q`` by Newton steps whose reduced Hessian is made positive definite
        (negative curvature turned into positive, so every step descends on the constraint
        set), then polished by :meth:`solve`; None if it does not settle in a minimum."""
        q = np.array(q, dtype=float)
        sites, limits = list(sites), list(limits)
        scale_k = float(np.abs(self.k).max()) + 1e-9
        ev = self.evaluate(q)
        for _ in range(_NEWTON_ITERATIONS):
            for pos, i in enumerate(sites):
                if ev.valid is not None and not ev.valid[i]:
                    link = i // _SITES
                    sites[pos] = 3 * link + (0 if ev.g[3 * link] <= ev.g[3 * link + 1] else 1)
            sites = list(dict.fromkeys(sites))
            added = self._most_violated(ev, sites, limits)
            if added is not None:
                if isinstance(added, int):
                    sites.append(added)
                else:
                    limits.append(added[1])
                continue
            ids, rows, c = self._rows(ev, sites, limits, mode, target)
            b = self.k * (q - self.rest) + (self.f10 * ev.grad_d0 if mode == _FORCE else 0.0)
            nu = _least_squares(rows, b)
            r = b - rows.T @ nu if len(ids) else b
            basis = _linalg.null_space(rows)
            # exact on the tangent space (the kept differences of d0 may come from far along
            # the path, and miss the negative curvature the descent must follow)
            h, reduced, _ = self._tangent_hessian(ev, ids, nu, mode, basis, False)
            values, vectors = _linalg.eigh(0.5 * (reduced + reduced.T))
            scale = max(float(np.abs(b).max()), 1e-12)
            if (np.all(values > 0.0) and float(np.abs(c).max() if len(c) else 0.0) < 1e-4
                    and float(np.abs(r).max()) < 1e-3 * scale):  # fmt: skip
                state = self.solve(q, sites, limits, mode, target, tol)
                if state is not None:
                    value, _ = self.curvature(state, mode)
                    if value > 0.0:
                        return state
                return None
            modified = np.maximum(np.abs(values), 0.1 * scale_k)
            dq_c = -_min_norm(rows, c) if len(ids) else np.zeros(4)
            grad = basis.T @ (r + h @ dq_c)
            dz = -(vectors @ ((vectors.T @ grad) / modified))
            dq = dq_c + basis @ dz
            step = float(np.abs(dq).max())
            if step > _TRUST:
                dq = dq * (_TRUST / step)
            q = q + dq
            ev = self.evaluate(q)
        return None

    # -- SLSQP fallback -------------------------------------------------------------------------
    def fallback(self, q0, mode, target, tol) -> _State | None:
        """scipy's SLSQP on the same problem from ``q0``, then the Newton polish from its
        solution with the active set it finds; None where both fail."""
        from scipy.optimize import minimize

        memo: dict[bytes, _Evaluation] = {}

        def at(x: np.ndarray) -> _Evaluation:
            key = np.asarray(x, dtype=float).tobytes()
            if key not in memo:
                memo[key] = self.evaluate(np.asarray(x, dtype=float))
            return memo[key]

        def fun(x):
            value = 0.5 * float(self.k @ (x - self.rest) ** 2)
            return value + (self.f10 * at(x).d0 if mode == _FORCE else 0.0)

        def jac(x):
            grad = self.k * (x - self.rest)
            return grad + (self.f10 * at(x).grad_d0 if mode == _FORCE else 0.0)

        constraints = []
        if mode == _DISPLACEMENT:
            constraints.append({"type": "eq", "fun": lambda x: np.array([at(x).d0 - target]),
                                "jac": lambda x: at(x).grad_d0[None, :]})  # fmt: skip
        if self.obj is not None:

            def gaps(x):
                return at(x).link_distances()

            def gap_jac(x):
                ev = at(x)
                g = np.where(ev.valid, ev.g, np.inf).reshape(_LINK_COUNT, _SITES)
                best = 3 * np.arange(_LINK_COUNT) + np.argmin(g, axis=1)
                return ev.grad_g[best]

            constraints.append({"type": "ineq", "fun": gaps, "jac": gap_jac})
        bounds = [tuple(row) for row in self.limits]
        x0 = np.minimum(
            np.maximum(np.asarray(q0, dtype=float), self.limits[:, 0]), self.limits[:, 1]
        )
        try:
            result = minimize(
                fun, x0, jac=jac, method="SLSQP", bounds=bounds, constraints=constraints,
                options={"maxiter": 300, "ftol": 1e-14},
            )  # fmt: skip
        except (ValueError, np.linalg.LinAlgError):
            return None
        x = np.minimum(np.maximum(result.x, self.limits[:, 0]), self.limits[:, 1])
        ev = self.evaluate(x)
        if mode == _DISPLACEMENT and abs(ev.d0 - target) > 1e-4:
            return None  # SLSQP could not reach the step: infeasible
        if ev.g is not None and float(np.min(np.where(ev.valid, ev.g, np.inf))) < -1e-4:
            return None
        sites = []
        if ev.g is not None:
            for link in range(_LINK_COUNT):
                cand = [3 * link + kind for kind in range(_SITES)
                        if ev.valid[3 * link + kind] and ev.g[3 * link + kind] <= 1e-6
                        and 3 * link + kind != _SHARED_CAP]  # fmt: skip
                sites += cand
        limits = [2 * j + side for j in range(4) for side in (0, 1)
                  if abs(x[j] - self.limits[j, side]) <= 1e-9]  # fmt: skip
        self._hessian = None  # the descent may have moved far: Hessians anew
        for attempt in (sites, [s for s in sites if s % 3 != 2], []):
            state = self.solve(x, attempt, limits, mode, target, tol)
            if state is not None:
                return state
        return None


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------

#: Why a closing stopped (``Closing.stop``).
STOP_REASONS: Mapping[str, str] = MappingProxyType({
    "stall": "the actuator force reached f10: the motor stalls",
    "stroke_end": "the actuator reached the end of its stroke (every joint at its closing stop)",
    "joint_limit": "the joint stops (with the contacts) block the finger: no pose within the "
    "stops shortens the actuator further",
    "blocked": "the contacts block the finger: no pose shortens the actuator further",
    "not_converged": "a step could not be solved",
})  # fmt: skip


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Closing:
    """One finger closing on an object (or freely), in the palm frame H (mm, rad, N).

    Rows are the states of the closing: row 0 the start (the equilibrium at the start's actuator
    length), one row per step of the actuator, and **row -1 the final state**: the equilibrium
    with the actuator force exactly f10 (where the motor stalls), or, if the stroke or the
    stops end the closing first, the equilibrium with f10 at that pose (the stops take the
    rest). n rows in all (at most steps + 2).

    Attributes:
        q: ``(n, 4)`` rad.   d0: ``(n,)`` mm, the actuator length.
        actuator_force: ``(n,)`` N, F (positive pulls): the multiplier of d0(q) = d0_step.
        distances: ``(n, 4)`` mm, signed distance of each contact-carrying link
            (:data:`CONTACT_LINKS`, the order of f1..f4) to the object (inf without object).
        forces: ``(n, 4)`` N, f_k >= 0: the total normal force of link k on the object (0 off
            contact).
        in_contact: ``(n, 4)`` bool: the link touches the object (one of its sites is active).
        contact_points: ``(n, 4, 3)`` mm: where the link touches the object (its centre of
            pressure on the object's surface); off contact, the object's point nearest the
            link (zeros without object).
        contact_normals: ``(n, 4, 3)`` unit: the direction of the link's force on the object
            (into the object); off contact, that of the nearest point.
        limit_torques: ``(n, 4)`` N mm: the torque of the joint stops on each joint (positive
            closes; nonzero only at a stop): the equilibrium is
            ``F grad d0 + grad U = sum_k f_k grad g_k + limit_torques``.
        site_forces: ``(n, 4, 3)`` N: each link's force per site (:data:`SITE_NAMES`: the two
            ends of its segment and its interior point nearest the object); a point contact is
            one site, a link flat on a face carries two.   site_active: ``(n, 4, 3)`` bool: the
            site touches (its constraint g = 0 is active; its force may be 0 where the contact
            is just made).
        site_points, site_normals: ``(n, 4, 3, 3)``: the object's point and the force direction
            of each site.   site_parameters: ``(n, 4, 3)``: where along the segment A_k B_k
            (0 at A, 1 at B) each site lies.
        residual: ``(n,)``: the KKT stationarity residual relative to the size of the terms.
        order: the links (names of :data:`CONTACT_LINKS`) in the order they first touched.
        ejections: ``((link, row), ...)``: a contact lost while the actuator pulls, with the row
            where it is first lost.
        stop: a key of :data:`STOP_REASONS`.   status, reason: ``ok`` (reason says how it
            ended), ``unreachable`` (an object no link ever touched: out of the finger's
            reach; the rows are the free closing), ``not_converged`` (a step failed; the rows
            end at the last solved state), ``interference`` (the final pose puts a link that
            carries no contact into the object, or the finger into itself or the palm).
        finger, f10, steps, springs (with its rest resolved), start ``(4,)``, obj: the inputs.
    """

    q: np.ndarray
    d0: np.ndarray
    actuator_force: np.ndarray
    distances: np.ndarray
    forces: np.ndarray
    in_contact: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    limit_torques: np.ndarray
    site_forces: np.ndarray
    site_active: np.ndarray
    site_points: np.ndarray
    site_normals: np.ndarray
    site_parameters: np.ndarray
    residual: np.ndarray
    order: tuple[str, ...]
    ejections: tuple[tuple[str, int], ...]
    stop: str
    status: Status
    reason: str
    finger: int
    f10: float
    steps: int
    springs: Springs
    start: np.ndarray
    obj: Any = field(repr=False)

    @property
    def ok(self) -> bool:
        return self.status == Status.OK

    def __len__(self) -> int:
        return int(self.q.shape[0])


# --------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------


def _check_hand(hand: object) -> HandParams:
    if hand is None:
        return HandParams()
    if not isinstance(hand, HandParams):
        raise TypeError(f"hand must be a HandParams or None; got {type(hand).__name__}")
    return hand


def _check_finger(finger: object) -> int:
    if isinstance(finger, bool) or not isinstance(finger, (int, np.integer)):
        raise TypeError(f"finger must be an int 0, 1 or 2; got {finger!r}")
    if not 0 <= int(finger) < FINGER_COUNT:
        raise ValueError(f"finger must be 0, 1 or 2 (the paper's fingers 1, 2, 3); got {finger!r}")
    return int(finger)


def _check_object(obj: object, allow_none: bool = True) -> _Object | None:
    if obj is None and allow_none:
        return None
    if not isinstance(obj, _Object):
        raise TypeError(
            f"obj must be a Sphere, Cylinder, Box or MeshObject{' or None' * allow_none}; got "
            f"{type(obj).__name__}"
        )
    return obj


def _check_f10(f10: object) -> float:
    value = as_finite_scalar("f10", f10)
    if not value > 0.0:
        raise ValueError(f"f10 must be > 0 N (the actuator pulls); got {value!r}")
    return value


def _check_steps(steps: object) -> int:
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)):
        raise TypeError(f"steps must be an int >= 1; got {steps!r}")
    if steps < 1:
        raise ValueError(f"steps must be >= 1; got {steps!r}")
    return int(steps)


def _start_pose(start: object, hand: HandParams, finger: int) -> np.ndarray:
    """(4,) rad: a preset name's row, or a pose within the joint stops."""
    if start is None:
        start = "neutral"
    if isinstance(start, str):
        if start not in GRASP_NAMES:
            raise ValueError(f"start must be a pose (4,) or one of {GRASP_NAMES}; got {start!r}")
        return grasp_configuration(start, hand)[finger]
    q = as_float_array("start", start, (4,))
    if q.shape != (4,):
        raise ValueError(f"start must be one pose (4,) rad or a preset name; got shape {q.shape}")
    _check_within_stops("start", q, hand.joint_limits)
    return q.copy()


def _check_within_stops(name: str, q: np.ndarray, limits: np.ndarray) -> None:
    names = ("theta1", "theta2", "theta6", "theta7")
    for j in range(4):
        low, high = limits[j]
        if not low - 1e-9 <= q[j] <= high + 1e-9:
            raise ValueError(
                f"{name}[{j}] ({names[j]}) = {q[j]!r} rad must lie within the joint stops "
                f"[{low!r}, {high!r}] rad (HandParams.joint_limits)"
            )


def _check_springs(springs: object, start: np.ndarray) -> Springs:
    if springs is None:
        springs = Springs()
    if not isinstance(springs, Springs):
        raise TypeError(f"springs must be a Springs or None; got {type(springs).__name__}")
    return springs if springs.rest is not None else springs.with_rest(start)


def _palm_clearance(obj: _Object, hand: HandParams) -> float:
    """Signed distance (mm) between the object and the palm (the solid disc of radius
    palm_radius, -palm_thickness <= z <= 0): > 0 clear, < 0 they intersect.

    Exact for a sphere; for a cylinder or a box (convex bodies) the smallest phi over the palm,
    a convex minimisation (SLSQP) from the palm's point nearest the object's centre; for a mesh,
    the smallest of its vertices' distances to the palm, and a negative value where one of its
    edges crosses the palm's top face within the disc. Only computed when the object reaches
    below the palm's face (z < 0); else its height above it.
    """
    lowest = obj._lowest_point()
    if lowest >= 0.0:
        return lowest
    radius, thickness = hand.palm_radius, hand.palm_thickness

    def palm_phi(p: np.ndarray) -> np.ndarray:
        dr = np.hypot(p[..., 0], p[..., 1]) - radius
        dz = np.abs(p[..., 2] + 0.5 * thickness) - 0.5 * thickness
        return np.hypot(np.maximum(dr, 0), np.maximum(dz, 0)) + np.minimum(np.maximum(dr, dz), 0)

    if isinstance(obj, Sphere):
        return float(palm_phi(obj.centre)) - obj.radius
    if isinstance(obj, MeshObject):
        verts = obj.vertices
        value = float(palm_phi(verts).min())
        e0, e1 = verts[obj._edges[:, 0]], verts[obj._edges[:, 1]]
        z0, z1 = e0[:, 2], e1[:, 2]
        crossing = z0 * z1 < 0.0
        if np.any(crossing):
            t = z0[crossing] / (z0[crossing] - z1[crossing])
            hit = e0[crossing] + t[:, None] * (e1[crossing] - e0[crossing])
            if np.any(np.hypot(hit[:, 0], hit[:, 1]) < radius):
                value = min(value, -1e-3)
        return value
    from scipy.optimize import minimize

    c = obj.reference_point
    rho = math.hypot(c[0], c[1])
    scale = min(1.0, (radius - 1e-6) / rho) if rho > 0 else 1.0
    x0 = np.array([c[0] * scale, c[1] * scale, min(0.0, max(-thickness, float(c[2])))])
    constraints = [{"type": "ineq", "fun": lambda x: np.array([radius**2 - x[0] ** 2 - x[1] ** 2]),
                    "jac": lambda x: np.array([[-2 * x[0], -2 * x[1], 0.0]])}]  # fmt: skip

    def fun(x):
        return float(obj._points(x[None, :])[0][0])

    def jac(x):
        return obj._points(x[None, :])[2][0]

    result = minimize(
        fun, x0, jac=jac, method="SLSQP", bounds=[(None, None)] * 2 + [(-thickness, 0)],
        constraints=constraints, options={"maxiter": 200, "ftol": 1e-12},
    )  # fmt: skip
    return min(float(fun(result.x)), float(fun(x0)))


def _check_clear(obj: _Object, hand: HandParams, fingers: Sequence[int], q: np.ndarray) -> None:
    """ValueError if the object intersects the palm or any link of the fingers at ``q``
    ``(F, 4)`` (every capsule of :data:`kinematics.link_shapes.LINK_CAPSULES`)."""
    palm = _palm_clearance(obj, hand)
    if palm < -1e-6:
        raise ValueError(
            f"the object intersects the palm (by {-palm:.4g} mm): an object must lie clear of "
            f"the palm (the disc of radius {hand.palm_radius:g} mm, {hand.palm_thickness:g} mm "
            "thick, below z = 0)"
        )
    frames = base_frames(hand)
    geometry = finger_geometry(q, hand.finger)
    for row, finger in enumerate(fingers):
        points = np.asarray(geometry.points[row]) @ frames[finger, :3, :3].T + frames[finger, :3, 3]
        gaps = _capsule_gaps(points, obj)
        worst = int(np.argmin(gaps))
        if gaps[worst] < -1e-6:
            link = _ALL_CAPSULES[worst][0].replace("_", " ")
            raise ValueError(
                f"the object intersects finger {finger + 1}'s {link} at the start pose (by "
                f"{-gaps[worst]:.4g} mm): an object must lie clear of the fingers where the "
                "closing starts"
            )


#: every capsule of every link: (link, index of point a, index of point b, radius)
_ALL_CAPSULES = tuple(
    (link, POINT_NAMES.index(a), POINT_NAMES.index(b), r)
    for link, capsules in LINK_CAPSULES.items()
    for a, b, r in capsules
)
_ALL_A = np.array([c[1] for c in _ALL_CAPSULES])
_ALL_B = np.array([c[2] for c in _ALL_CAPSULES])
_ALL_R = np.array([c[3] for c in _ALL_CAPSULES])


def _capsule_gaps(points: np.ndarray, obj: _Object) -> np.ndarray:
    """``(n,)`` mm: the distance of each of a finger's capsules (points ``(25, 3)`` in the palm
    frame) to the object."""
    _, phi, _, _ = obj._segments(points[_ALL_A], points[_ALL_B])
    return phi - _ALL_R


# --------------------------------------------------------------------------------------------
# The closing
# --------------------------------------------------------------------------------------------


def _closed_length(frame: _FingerFrame, start: np.ndarray) -> float:
    """d0 with theta1, theta6, theta7 at their stops (the smallest of the 8 corners), theta2 at
    the start: the end of the actuator's stroke."""
    lim = frame.limits
    corners = np.array([[t1, start[1], t6, t7] for t1 in lim[0] for t6 in lim[2] for t7 in lim[3]])
    return float(np.min(frame.model.actuator_length(corners)))


def _first_state(problem: _Problem, start: np.ndarray) -> _State | None:
    d0 = problem.evaluate(start).d0
    state = problem.solve(start, [], [], _DISPLACEMENT, d0, _STEP_TOLERANCE)
    return (
        state if state is not None else problem.fallback(start, _DISPLACEMENT, d0, _STEP_TOLERANCE)
    )


def _guess(problem: _Problem, states: list[_State], target: float) -> np.ndarray:
    """The next step's starting pose: extrapolated through the last states with the same
    active set (cubic in d0), else along the tangent of the last."""
    previous = states[-1]
    same = 1
    while (
        same < min(len(states), _EXTRAPOLATION_POINTS)
        and states[-same - 1].sites == previous.sites
        and states[-same - 1].limits == previous.limits
    ):
        same += 1
    if same >= 3:
        # the last states share the active set: polynomial extrapolation in d0 (Lagrange,
        # written as the last q plus differences so that joints that did not move stay equal)
        pts = states[-same:]
        xs = [s.ev.d0 for s in pts]
        guess = previous.q.copy()
        for i, si in enumerate(pts[:-1]):
            weight = 1.0
            for j, xj in enumerate(xs):
                if j != i:
                    weight *= (target - xj) / (xs[i] - xj)
            guess = guess + weight * (si.q - previous.q)
    else:
        tangent, _ = problem.tangent(previous)
        guess = previous.q + tangent * (target - previous.ev.d0)
        if len(states) >= 2:
            last = float(np.abs(states[-1].q - states[-2].q).max())
            if float(np.abs(guess - previous.q).max()) > max(5.0 * last, 0.05):
                guess = previous.q  # a tangent from a poor Hessian: start where we are
    return guess


def _step(problem: _Problem, states: list[_State], target: float) -> _State | None:
    previous = states[-1]
    guess = _guess(problem, states, target)
    chord = None
    if (
        previous.hessian_q is not None
        and float(np.abs(guess - previous.hessian_q).max()) <= _CHORD_REACH
    ):
        chord = previous  # its Hessian serves the first Newton step of this one
    state = problem.solve(guess, previous.sites, previous.limits, _DISPLACEMENT, target,
                          _STEP_TOLERANCE, chord)  # fmt: skip
    if state is None and chord is not None:  # the borrowed Hessian led astray: one of its own
        state = problem.solve(guess, previous.sites, previous.limits, _DISPLACEMENT, target,
                              _STEP_TOLERANCE)  # fmt: skip
    if state is None:  # the active set changes: start from none, constraints enter as violated
        state = problem.solve(guess, (), (), _DISPLACEMENT, target, _STEP_TOLERANCE)
    if state is None:
        state = problem.fallback(previous.q, _DISPLACEMENT, target, _STEP_TOLERANCE)
    return state


#: An interior contact whose point moves along its link by more than this share of the link
#: between two steps has jumped (:func:`_contact_jump`).
_JUMP = 0.25


def _contact_jump(problem: _Problem, states: list[_State], target: float) -> str | None:
    """Why a step that could not be solved failed, where the cause is the model's: a link in
    contact at an interior point whose nearest point to the object jumps along the link towards
    the step (the link rolls over a flat face narrower than itself, from one edge of the face to
    the other). Between the two the link lies flat on the face, a line contact between two
    points inside the link, which the sites (the link's two end caps and one interior point)
    cannot carry, so no pose of the step is an equilibrium of the model. None otherwise."""
    previous = states[-1]
    if problem.obj is None:
        return None
    ev = problem.evaluate(_guess(problem, states, target))
    for link in range(_LINK_COUNT):
        i = 3 * link + 2
        if i not in previous.sites or not ev.valid[i]:
            continue
        s_before, s_after = float(previous.ev.s[i]), float(ev.s[i])
        if abs(s_after - s_before) > _JUMP and ev.g[i] < -_FEASIBILITY_MM:
            name = CONTACT_LINKS[link].replace("_", " ")
            return (
                f"the {name}'s contact jumps along it from s = {s_before:.2f} to {s_after:.2f} "
                "of its length: the link rolls over a flat face narrower than itself, and a line "
                "contact between two points inside a link is not modelled"
            )
    return None


def _final_at_stall(problem: _Problem, before: _State, after: _State) -> _State | None:
    """The equilibrium with F = f10 between two steps with F(before) < f10 <= F(after): the
    force balance by Newton from the interpolated state; where that leaves the interval (or
    fails), a root find on F(d0) over the steps' displacement solves (Illinois), then the force
    balance from its root."""
    f10 = problem.f10
    w = (f10 - before.force) / (after.force - before.force)
    guess = before.q + w * (after.q - before.q)
    span = before.ev.d0 - after.ev.d0
    for sites, limits in ((after.sites, after.limits), (before.sites, before.limits)):
        state = problem.solve(guess, sites, limits, _FORCE, math.nan, _FINAL_TOLERANCE)
        if (
            state is not None
            and after.ev.d0 - 0.5 * span <= state.ev.d0 <= before.ev.d0 + 0.5 * span
        ):
            return state
    lo, hi = before, after  # F(lo) < f10 <= F(hi); d0(lo) > d0(hi)
    flo, fhi = lo.force - f10, hi.force - f10
    side = 0
    best = hi
    for _ in range(60):
        target = lo.ev.d0 - flo * (hi.ev.d0 - lo.ev.d0) / (fhi - flo)
        near = lo if abs(target - lo.ev.d0) < abs(target - hi.ev.d0) else hi
        state = problem.solve(near.q, near.sites, near.limits, _DISPLACEMENT, target,
                              _FINAL_TOLERANCE)  # fmt: skip
        if state is None:
            state = problem.fallback(near.q, _DISPLACEMENT, target, _FINAL_TOLERANCE)
        if state is None:
            break
        best = state
        value = state.force - f10
        if abs(value) <= 1e-13 * f10 or abs(hi.ev.d0 - lo.ev.d0) < 1e-13:
            break
        if value < 0.0:
            lo, flo = state, value
            fhi = 0.5 * fhi if side == -1 else fhi
            side = -1
        else:
            hi, fhi = state, value
            flo = 0.5 * flo if side == 1 else flo
            side = 1
    state = problem.solve(best.q, best.sites, best.limits, _FORCE, math.nan, _FINAL_TOLERANCE)
    if state is not None:
        return state
    # F(d0) jumps across f10 (a snap-through: the path folds and the finger snaps to another
    # branch). Under force control the finger settles where F = f10 on the branch it snaps to,
    # else back on the one it left: the force balance from either side of the jump.
    for side_state in (hi, lo):
        state = problem.solve(side_state.q, side_state.sites, side_state.limits, _FORCE,
                              math.nan, _FINAL_TOLERANCE)  # fmt: skip
        if state is None:
            state = problem.fallback(side_state.q, _FORCE, math.nan, _FINAL_TOLERANCE)
        if state is not None:
            return state
    return None


def _final_at_end(problem: _Problem, last: _State) -> _State | None:
    """The equilibrium with F = f10 from the last step (the stroke or the stops ended the
    closing with F < f10): the force balance, the stops taking what the object does not."""
    state = problem.solve(last.q, last.sites, last.limits, _FORCE, math.nan, _FINAL_TOLERANCE)
    if state is None:
        state = problem.fallback(last.q, _FORCE, math.nan, _FINAL_TOLERANCE)
    return state


class ClosingCancelled(Exception):
    """Raised by :func:`close_finger` and :func:`close_hand` when their ``cancel`` is set: the
    closing stopped before its end and has no result (a cancel already set when the call
    starts lets only the input checks run)."""


class _Hooks:
    """A closing's optional ``progress(done, total)`` and ``cancel`` (a ``threading.Event``,
    anything with ``is_set``, or a callable returning True to stop)."""

    def __init__(self, progress: object, cancel: object, total: int) -> None:
        if progress is not None and not callable(progress):
            raise TypeError(f"progress must be a callable (done, total) or None; got {progress!r}")
        if cancel is None:
            self._stop: Callable[[], bool] = lambda: False
        elif isinstance(cancel, threading.Event) or hasattr(cancel, "is_set"):
            self._stop = cancel.is_set  # type: ignore[union-attr]
        elif callable(cancel):
            self._stop = lambda: bool(cancel())
        else:
            raise TypeError(
                "cancel must be a threading.Event, a callable returning bool, or None; got "
                f"{cancel!r}"
            )
        self._progress = progress
        self.total = total

    def check(self) -> None:
        if self._stop():
            raise ClosingCancelled("the closing was cancelled")

    def tell(self, done: int) -> None:
        """Report ``done`` of ``total`` units, then stop here if cancelled."""
        if self._progress is not None:
            self._progress(min(done, self.total), self.total)
        self.check()


def _run_closing(frame, obj, springs, f10, steps, start, alone: bool = True,
                 hooks: _Hooks | None = None, offset: int = 0) -> Closing:  # fmt: skip
    """One finger's closing; ``hooks`` (progress and cancel) are told ``offset + step`` after
    each step and checked before it (a hand's fingers run one after another)."""
    hooks = _Hooks(None, None, 1) if hooks is None else hooks
    problem = _Problem(frame, obj, springs, f10)
    hooks.check()
    first = _first_state(problem, start)
    if first is None:  # cannot happen for a start within the stops; reported, not raised
        return _closing_result([], None, "not_converged", Status.NOT_CONVERGED,
                               "the start pose could not be solved", frame, obj, springs, f10,
                               steps, start)  # fmt: skip
    states = [first]
    d_start = first.ev.d0
    d_end = _closed_length(frame, start)
    stop = "stroke_end"
    final = None
    failure = ""
    for step in range(1, steps + 1):
        hooks.tell(offset + step - 1)
        if d_end >= d_start:
            break
        target = d_start - step * (d_start - d_end) / steps
        state = _step(problem, states, target)
        if state is None:
            jump = _contact_jump(problem, states, target)
            if jump is not None:
                failure = f"step {step} could not be solved: {jump}"
                stop = "not_converged"
                break
            stop = "joint_limit" if states[-1].limits else "blocked"
            break
        state = problem.settle(state, _DISPLACEMENT, target, _STEP_TOLERANCE)
        if state.force >= f10:
            stop = "stall"
            final = _final_at_stall(problem, states[-1], state)
            if final is None:
                stop = "not_converged"
            break
        states.append(state)
    hooks.tell(offset + steps)
    if stop not in ("stall", "not_converged"):
        final = _final_at_end(problem, states[-1])
    status, reason = Status.OK, ""
    if failure:
        status = Status.NOT_CONVERGED
        reason = f"finger {frame.finger + 1}: {failure}; the rows end at the last solved step"
    elif final is None:
        status, stop = Status.NOT_CONVERGED, "not_converged"
        reason = (
            f"finger {frame.finger + 1}: the final force balance (F = {f10:g} N) could not be "
            "solved; the rows end at the last solved step"
        )
    return _closing_result(states, final, stop, status, reason, frame, obj, springs, f10, steps,
                           start, alone)  # fmt: skip


def _per_link(rows: list[_State]) -> dict:
    """Per row and link (arrays ``(n, 4, ...)``): the forces, contacts, distances and centres
    of pressure of the closing's states."""
    n = len(rows)
    f_sites = np.array([st.site_forces for st in rows]).reshape(n, _LINK_COUNT, _SITES)
    forces = f_sites.sum(axis=2)
    active = np.zeros((n, _LINK_COUNT * _SITES), dtype=bool)
    for r, st in enumerate(rows):
        active[r, list(st.sites)] = True
    active = active.reshape(n, _LINK_COUNT, _SITES)
    out = {"forces": forces, "in_contact": active.any(axis=2), "site_forces": f_sites,
           "site_active": active}  # fmt: skip
    if rows[0].ev.g is None:
        out.update(
            distances=np.full((n, _LINK_COUNT), np.inf), points=np.zeros((n, _LINK_COUNT, 3)),
            normals=np.zeros((n, _LINK_COUNT, 3)),
            site_points=np.zeros((n, _LINK_COUNT, _SITES, 3)),
            site_normals=np.zeros((n, _LINK_COUNT, _SITES, 3)),
            site_parameters=np.tile(np.array([0.0, 1.0, np.nan]), (n, _LINK_COUNT, 1)),
        )  # fmt: skip
        return out
    valid = np.array([st.ev.valid for st in rows]).reshape(n, _LINK_COUNT, _SITES)
    g = np.where(valid, np.array([st.ev.g for st in rows]).reshape(n, _LINK_COUNT, _SITES), np.inf)
    sp = np.array([st.ev.object_points for st in rows]).reshape(n, _LINK_COUNT, _SITES, 3)
    sn = np.array([st.ev.normals for st in rows]).reshape(n, _LINK_COUNT, _SITES, 3)
    # a loaded link: the centre of pressure of its sites and the direction of their resultant;
    # else its first active site, or (off contact) its nearest one
    loaded = forces > 0.0
    weights = f_sites / np.where(loaded, forces, 1.0)[:, :, None]
    pressure = np.einsum("nks,nksd->nkd", weights, sp)
    resultant = np.einsum("nks,nksd->nkd", f_sites, sn)
    length = np.sqrt((resultant * resultant).sum(axis=2))
    resultant = resultant / np.where(loaded, length, 1.0)[:, :, None]
    pick = np.where(active.any(axis=2), np.argmax(active, axis=2), np.argmin(g, axis=2))
    r_idx, k_idx = np.meshgrid(np.arange(n), np.arange(_LINK_COUNT), indexing="ij")
    points = np.where(loaded[:, :, None], pressure, sp[r_idx, k_idx, pick])
    normals = np.where(loaded[:, :, None], resultant, sn[r_idx, k_idx, pick])
    params = np.array([st.ev.s for st in rows]).reshape(n, _LINK_COUNT, _SITES)
    params[:, :, 2] = np.where(valid[:, :, 2], params[:, :, 2], np.nan)
    out.update(distances=g.min(axis=2), points=points, normals=normals, site_points=sp,
               site_normals=sn, site_parameters=params)  # fmt: skip
    return out


def _closing_result(
    states, final, stop, status, reason, frame, obj, springs, f10, steps, start, alone=True
):
    rows = list(states) + ([final] if final is not None else [])
    links = _per_link(rows) if rows else {}

    def stack(key, shape):
        if not rows:
            return _read_only(np.zeros((0, *shape)))
        return _read_only(links[key].reshape(len(rows), *shape))

    q = _read_only(np.array([s.q for s in rows]).reshape(len(rows), 4))
    in_contact = stack("in_contact", (_LINK_COUNT,))
    distances = stack("distances", (_LINK_COUNT,))
    force = _read_only(np.array([s.force for s in rows]))
    # the order of first contact: by row, ties by where between the rows the gap closed
    first_row = {}
    for k in range(_LINK_COUNT):
        hits = np.flatnonzero(in_contact[:, k])
        if hits.size:
            r = int(hits[0])
            frac = 0.0
            if r > 0 and np.isfinite(distances[r - 1, k]):
                frac = -float(distances[r - 1, k])  # the larger the gap before, the later
            first_row[k] = (r, frac)
    order = tuple(CONTACT_LINKS[k] for k in sorted(first_row, key=lambda k: first_row[k]))
    ejections = []
    for r in range(1, len(rows)):
        for k in range(_LINK_COUNT):
            if in_contact[r - 1, k] and not in_contact[r, k] and force[r] > 0.0:
                ejections.append((CONTACT_LINKS[k], r))
    name = f"finger {frame.finger + 1}"
    if status == Status.OK:
        if obj is not None and not order:
            status = Status.UNREACHABLE
            reason = (
                f"{name} never touches the object: it lies out of the finger's reach; the "
                f"closing is the free one ({STOP_REASONS[stop]})"
            )
        else:
            parts = [STOP_REASONS[stop]]
            if order:
                parts.append("contacts in the order " + ", ".join(order))
            if ejections:
                parts.append("ejected: " + ", ".join(f"{link} at row {r}" for link, r in ejections))
            reason = f"{name}: " + "; ".join(parts)
            interference = _final_interference(rows[-1], frame, obj, alone)
            if interference:
                status, reason = Status.INTERFERENCE, f"{name}: {interference}; " + reason
    return Closing(
        q=q, d0=_read_only(np.array([s.ev.d0 for s in rows])), actuator_force=force,
        distances=distances, forces=stack("forces", (_LINK_COUNT,)), in_contact=in_contact,
        contact_points=stack("points", (_LINK_COUNT, 3)),
        contact_normals=stack("normals", (_LINK_COUNT, 3)),
        limit_torques=_read_only(np.array([s.limit_torques for s in rows]).reshape(-1, 4)),
        site_forces=stack("site_forces", (_LINK_COUNT, _SITES)),
        site_active=stack("site_active", (_LINK_COUNT, _SITES)),
        site_points=stack("site_points", (_LINK_COUNT, _SITES, 3)),
        site_normals=stack("site_normals", (_LINK_COUNT, _SITES, 3)),
        site_parameters=stack("site_parameters", (_LINK_COUNT, _SITES)),
        residual=_read_only(np.array([s.residual for s in rows])), order=order,
        ejections=tuple(ejections), stop=stop, status=status, reason=reason,
        finger=frame.finger, f10=f10, steps=steps, springs=springs,
        start=_read_only(start), obj=obj,
    )  # fmt: skip


def _final_interference(state: _State, frame: _FingerFrame, obj, alone: bool = True) -> str:
    """Words for what makes the final pose impossible, or "": a link that carries no contact
    inside the object, or the finger in itself or the palm."""
    hand = frame.hand
    geometry = finger_geometry(state.q, hand.finger)
    if alone:  # in a hand, the hand's check covers the finger with itself and the palm
        result = _finger_interference_of(geometry, hand, frame.finger)
        if result.interferes:
            return str(result.reason)
    if obj is None:
        return ""
    points = np.asarray(geometry.points) @ frame.rotation.T + frame.origin
    gaps = _capsule_gaps(points, obj)
    for n, (link, *_rest) in enumerate(_ALL_CAPSULES):
        if link not in CONTACT_LINKS and gaps[n] < -INTERFERENCE_TOLERANCE_MM:
            return f"its {link.replace('_', ' ')} passes into the object by {-gaps[n]:.3g} mm"
    return ""


def close_finger(
    obj: object,
    finger: int = 0,
    hand: HandParams | None = None,
    springs: Springs | None = None,
    f10: float = 1.0,
    steps: int = 100,
    start: object = None,
    *,
    progress: Callable[[int, int], Any] | None = None,
    cancel: Any = None,
) -> Closing:
    """One finger closes on a fixed object, quasi-statically, with its actuator.

    The actuator shortens d0 in ``steps`` equal steps from the start's d0 to the end of its
    stroke (d0 with theta1, theta6, theta7 at their closing stops); at each step the finger takes
    the pose minimising the spring energy subject to d0(q) = d0_step, g_k(q) >= 0 (the four
    contact-carrying links clear of the object) and the joint stops. The closing stops where the
    actuator force reaches ``f10`` (the last row is then the equilibrium with F = f10 exactly),
    at the end of the stroke, or where the stops block the finger (then the last row is the
    equilibrium with F = f10 at that pose). Equations: ``kinematics/README.md``, "Grasp:
    quasi-static closing".

    Args:
        obj: a :class:`Sphere`, :class:`Cylinder`, :class:`Box`, :class:`MeshObject` in the palm
            frame, or None (the free closing: what the springs alone do).
        finger: 0, 1, 2.   hand: the hand (``HandParams()``).
        springs: :class:`Springs` (default stiffness; rest None = the start).
        f10: N, > 0: the force at which the motor stalls.   steps: >= 1.
        start: ``(4,)`` rad within the joint stops, or a preset name of
            :data:`kinematics.hand.GRASP_NAMES`; None = "neutral" (home).
        progress: called as ``progress(done, total)`` in this thread once the inputs are
            checked (done = 0) and after every step, total = ``steps + 1`` (the last unit is the
            final force balance; a closing that stalls early jumps to it).
        cancel: a ``threading.Event`` or a callable returning True to stop; checked once the
            inputs are checked and after every step. When set the call raises
            :class:`ClosingCancelled` (an event already set runs only the input checks).

    Returns:
        :class:`Closing`. An object out of reach is not an error: status ``unreachable``.

    Raises:
        ValueError: non-finite or out-of-range inputs; an object that intersects the palm or
            the finger at the start pose (message names the link and the depth).
        TypeError: arguments of the wrong type.
        ClosingCancelled: ``cancel`` was set.
    """
    hand = _check_hand(hand)
    finger = _check_finger(finger)
    obj = _check_object(obj)
    f10 = _check_f10(f10)
    steps = _check_steps(steps)
    q0 = _start_pose(start, hand, finger)
    springs = _check_springs(springs, q0)
    hooks = _Hooks(progress, cancel, steps + 1)
    if obj is not None:
        _check_clear(obj, hand, [finger], q0[None, :])
    hooks.tell(0)
    closing = _run_closing(_FingerFrame(hand, finger), obj, springs, f10, steps, q0, True, hooks)
    hooks.tell(steps + 1)
    return closing


# --------------------------------------------------------------------------------------------
# The hand: net wrench and grasp quality
# --------------------------------------------------------------------------------------------


def net_wrench(points: object, normals: object, forces: object, centre: object) -> np.ndarray:
    """The wrench of contact forces on an object: ``(6,)`` = (force N, moment N mm about
    ``centre``).

    ``F = sum_k f_k n_k``, ``M = sum_k (p_k - centre) x f_k n_k``.

    Args:
        points: ``(m, 3)`` mm.   normals: ``(m, 3)`` unit, the direction of each force on the
        object.   forces: ``(m,)`` N.   centre: ``(3,)`` mm.
    """
    p = as_float_array("points", points, (3,)).reshape(-1, 3)
    n = as_float_array("normals", normals, (3,)).reshape(-1, 3)
    f = as_float_array("forces", forces, ()).reshape(-1)
    c = _vector3("centre", centre)
    if not (p.shape[0] == n.shape[0] == f.shape[0]):
        raise ValueError(
            f"points, normals and forces must describe the same m contacts; got {p.shape[0]}, "
            f"{n.shape[0]}, {f.shape[0]}"
        )
    force = (f[:, None] * n).sum(axis=0)
    moment = np.cross(p - c, f[:, None] * n).sum(axis=0)
    return np.concatenate([force, moment])


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.where(
        np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]])
    )
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, np.cross(n, t1)


def ferrari_canny_epsilon(
    points: object,
    normals: object,
    centre: object,
    mu: float = DEFAULT_MU,
    *,
    edges: int = CONE_EDGES,
    length: float,
) -> float:
    """Ferrari-Canny grasp quality epsilon (the L1 metric of GraspIt!).

    Each contact's Coulomb cone (friction ``mu``) is linearised by ``edges`` forces of unit
    normal component, ``f_kj = n_k + mu (cos(2 pi j/E) t1_k + sin(2 pi j/E) t2_k)``; each gives
    the primitive wrench ``w_kj = (f_kj, (p_k - centre) x f_kj / length)`` (torques divided by a
    characteristic length, so that force and torque are comparable: 1 N at ``length`` mm counts
    as 1). epsilon is the radius of the largest ball about the origin inside the convex hull of
    all w_kj (scipy's ConvexHull, Qhull): the smallest distance from the origin to a facet. A
    grasp that is not force-closure (the origin not strictly inside the hull, or a hull that is
    not 6-dimensional) has epsilon = 0.

    Args:
        points: ``(m, 3)`` mm, the contacts.   normals: ``(m, 3)`` unit, into the object.
        centre: ``(3,)`` mm.   mu: >= 0.   edges: >= 3.   length: mm, > 0.

    Returns:
        epsilon >= 0 (unit-free: N per N of total normal force).
    """
    p = as_float_array("points", points, (3,)).reshape(-1, 3)
    n = as_float_array("normals", normals, (3,)).reshape(-1, 3)
    if p.shape[0] != n.shape[0]:
        raise ValueError(
            f"points and normals must have the same length; got {p.shape[0]}, {n.shape[0]}"
        )
    c = _vector3("centre", centre)
    mu = as_finite_scalar("mu", mu)
    if mu < 0.0:
        raise ValueError(f"mu must be >= 0; got {mu!r}")
    if isinstance(edges, bool) or not isinstance(edges, (int, np.integer)) or edges < 3:
        raise ValueError(f"edges must be an int >= 3; got {edges!r}")
    length = _positive("length", length)
    if p.shape[0] == 0:
        return 0.0
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    t1, t2 = _tangent_basis(n)
    angles = 2.0 * np.pi * np.arange(edges) / edges
    cone = (n[:, None, :] + mu * (np.cos(angles)[None, :, None] * t1[:, None, :]
                                  + np.sin(angles)[None, :, None] * t2[:, None, :]))  # fmt: skip
    cone = cone.reshape(-1, 3)
    arms = np.repeat(p - c, edges, axis=0)
    wrenches = np.concatenate([cone, np.cross(arms, cone) / length], axis=1)
    wrenches = np.unique(np.round(wrenches, 12), axis=0)
    if wrenches.shape[0] < 7 or np.linalg.matrix_rank(wrenches - wrenches.mean(axis=0), 1e-9) < 6:
        return 0.0
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(wrenches)
    except QhullError:
        return 0.0
    offsets = hull.equations[:, -1]  # unit outward normals: n . x + offset <= 0 inside
    distance = float(np.min(-offsets))
    return max(distance, 0.0) if distance > 1e-12 else 0.0


@dataclass(frozen=True, eq=False)
class HandGrasp:
    """The three fingers closed on one object (palm frame H; mm, N).

    Attributes:
        fingers: the three :class:`Closing` (finger 0, 1, 2), each with its own actuator.
        net_wrench: ``(6,)``: the force (N) and the moment (N mm, about the object's reference
            point) of all the contact forces on the object at the final states: what the
            support must take (the object is held in place during the closing).
        contact_points, contact_normals: ``(m, 3)``: the contacts of the final states (every
            active site of every finger), the normals into the object.   contact_forces:
            ``(m,)`` N.   contact_fingers, contact_links: ``(m,)`` which finger and link.
        epsilon: the Ferrari-Canny quality of those contacts with friction ``mu``
            (:func:`ferrari_canny_epsilon`, :data:`CONE_EDGES` edges, torques divided by the
            object's characteristic length); 0 when the grasp is not force-closure.
        held: epsilon > 0 and the closing is physically valid (status ok).
        mu, cone_edges, torque_length (mm).
        postures: ``(T, 3, 4)``: the hand frame by frame, T = the longest closing; a finger
            that has stopped keeps its final pose.
        interference_frame: the first frame where the fingers interfere with each other, one
            finger with itself or the palm (:mod:`kinematics.interference`), or -1.
        status, reason: ``ok``; ``unreachable`` (no finger touches the object); ``interference``
            (the fingers' final postures interfere, or a finger's final pose is impossible);
            ``not_converged`` (a finger's closing failed).
    """

    fingers: tuple[Closing, Closing, Closing]
    net_wrench: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    contact_forces: np.ndarray
    contact_fingers: np.ndarray
    contact_links: np.ndarray
    epsilon: float
    held: bool
    mu: float
    cone_edges: int
    torque_length: float
    postures: np.ndarray
    interference_frame: int
    status: Status
    reason: str


def _hand_start(start: object, hand: HandParams) -> np.ndarray:
    if start is None:
        start = "neutral"
    if isinstance(start, str):
        if start not in GRASP_NAMES:
            raise ValueError(
                f"start must be a posture (3, 4) or one of {GRASP_NAMES}; got {start!r}"
            )
        return grasp_configuration(start, hand)
    q = as_float_array("start", start, (FINGER_COUNT, 4))
    if q.shape != (FINGER_COUNT, 4):
        raise ValueError(f"start must be one posture (3, 4) rad or a preset name; got {q.shape}")
    for i in range(FINGER_COUNT):
        _check_within_stops(f"start[{i}]", q[i], hand.joint_limits)
    return q.copy()


def close_hand(
    obj: object,
    hand: HandParams | None = None,
    springs: Springs | None = None,
    f10: float = 1.0,
    mu: float = DEFAULT_MU,
    steps: int = 100,
    start: object = None,
    *,
    progress: Callable[[int, int], Any] | None = None,
    cancel: Any = None,
) -> HandGrasp:
    """The three fingers close on the same fixed object, each with its own actuator.

    Each finger closes as :func:`close_finger` (the object held in place; the fingers do not
    meet each other in the model, the interference check says where they would). Then the net
    wrench of all the final contact forces on the object and the Ferrari-Canny epsilon with
    Coulomb friction ``mu`` of the final contacts.

    Args:
        obj: a :class:`Sphere`, :class:`Cylinder`, :class:`Box` or :class:`MeshObject`.
        hand: ``HandParams()`` by default.   springs: :class:`Springs` for every finger (rest
            None: each finger's start).   f10: N.   mu: >= 0.   steps: >= 1.
        start: ``(3, 4)`` rad, or a preset name of :data:`kinematics.hand.GRASP_NAMES`; None =
            "neutral".
        progress: ``progress(done, total)`` as in :func:`close_finger`, over the three
            closings one after another and the hand's measures: total = ``3 (steps + 1) + 1``.
        cancel: as in :func:`close_finger` (checked between the steps of every finger).

    Returns:
        :class:`HandGrasp`.

    Raises:
        ValueError: bad inputs; an object that intersects the palm or a finger at the start.
        TypeError: arguments of the wrong type.
        ClosingCancelled: ``cancel`` was set.
    """
    hand = _check_hand(hand)
    obj = _check_object(obj, allow_none=False)
    f10 = _check_f10(f10)
    mu = as_finite_scalar("mu", mu)
    if mu < 0.0:
        raise ValueError(f"mu must be >= 0 (Coulomb friction); got {mu!r}")
    steps = _check_steps(steps)
    q0 = _hand_start(start, hand)
    if springs is not None and not isinstance(springs, Springs):
        raise TypeError(f"springs must be a Springs or None; got {type(springs).__name__}")
    hooks = _Hooks(progress, cancel, FINGER_COUNT * (steps + 1) + 1)
    _check_clear(obj, hand, range(FINGER_COUNT), q0)
    hooks.tell(0)
    closings = []
    for i in range(FINGER_COUNT):
        frame, finger_springs = _FingerFrame(hand, i), _check_springs(springs, q0[i])
        closings.append(_run_closing(frame, obj, finger_springs, f10, steps, q0[i], False, hooks,
                                     i * (steps + 1)))  # fmt: skip
    fingers = tuple(closings)
    hooks.tell(FINGER_COUNT * (steps + 1))
    result = _hand_result(fingers, obj, hand, mu)
    hooks.tell(hooks.total)
    return result


def _hand_result(fingers, obj, hand, mu) -> HandGrasp:
    points, normals, forces, which, links = [], [], [], [], []
    for i, closing in enumerate(fingers):
        final = -1
        for k in range(_LINK_COUNT):
            if not closing.in_contact[final, k]:
                continue
            for site in range(_SITES):
                f = float(closing.site_forces[final, k, site])
                if closing.site_active[final, k, site]:
                    points.append(closing.site_points[final, k, site])
                    normals.append(closing.site_normals[final, k, site])
                    forces.append(f)
                    which.append(i)
                    links.append(CONTACT_LINKS[k])
    points = np.array(points).reshape(-1, 3)
    normals = np.array(normals).reshape(-1, 3)
    forces = np.array(forces)
    centre = obj.reference_point
    wrench = net_wrench(points, normals, forces, centre)
    length = obj.characteristic_length
    epsilon = ferrari_canny_epsilon(points, normals, centre, mu, edges=CONE_EDGES, length=length)
    T = max(len(c) for c in fingers)
    postures = np.stack([np.stack([c.q[min(t, len(c) - 1)] for c in fingers]) for t in range(T)])
    check = pose_interference(hand_pose(postures, hand), hand)
    bad = np.flatnonzero(np.asarray(check.interferes))
    frame = int(bad[0]) if bad.size else -1
    final_interferes = bool(np.asarray(check.interferes)[-1])
    statuses = [c.status for c in fingers]
    if Status.NOT_CONVERGED in statuses:
        status = Status.NOT_CONVERGED
        reason = "; ".join(c.reason for c in fingers if c.status == Status.NOT_CONVERGED)
    elif final_interferes or Status.INTERFERENCE in statuses:
        status = Status.INTERFERENCE
        parts = [c.reason for c in fingers if c.status == Status.INTERFERENCE]
        if final_interferes:
            parts.insert(0, f"the final posture interferes: {check.reason[T - 1]}")
        reason = "; ".join(parts)
    elif all(s == Status.UNREACHABLE for s in statuses):
        status = Status.UNREACHABLE
        reason = "no finger touches the object: it lies out of the hand's reach"
    else:
        status = Status.OK
        reason = ""
    held = bool(epsilon > 0.0 and status == Status.OK)
    summary = (
        f"epsilon = {epsilon:.4g} with mu = {mu:g} ({'held' if held else 'not held'}); net "
        f"wrench on the object {np.round(wrench[:3], 4).tolist()} N, "
        f"{np.round(wrench[3:], 3).tolist()} N mm"
    )
    if frame >= 0:
        summary += f"; the fingers interfere from frame {frame} ({check.reason[frame]})"
    reason = summary if not reason else reason + "; " + summary
    return HandGrasp(
        fingers=fingers, net_wrench=_read_only(wrench), contact_points=_read_only(points),
        contact_normals=_read_only(normals), contact_forces=_read_only(forces),
        contact_fingers=_read_only(np.array(which, dtype=int)),
        contact_links=_read_only(np.array(links, dtype=str)), epsilon=epsilon, held=held, mu=mu,
        cone_edges=CONE_EDGES, torque_length=length, postures=_read_only(postures),
        interference_frame=frame, status=status, reason=reason,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Public one-pose functions: link distances, the force solve
# --------------------------------------------------------------------------------------------


def link_distances(
    q: object, obj: object, finger: int = 0, hand: HandParams | None = None
) -> np.ndarray:
    """Signed distance of each contact-carrying link of a finger to the object, mm.

    ``g_k(q) = min_s phi(A_k + s (B_k - A_k)) - r_k`` for the links of :data:`CONTACT_LINKS`
    (crank 1: O2O3, crank 2: O5O4, intermediate: O6O7, distal: O7-tip; radii of
    :data:`kinematics.link_shapes.LINK_CAPSULES`): the distance between the link's capsule and
    the object (negative: they overlap, by about that depth). Evaluated from
    :func:`kinematics.spherical_finger.finger_geometry` (independently of the closing's own
    evaluation path), vectorised over poses.

    Args:
        q: ``(..., 4)`` rad.   obj: a :class:`Sphere`, :class:`Cylinder`, :class:`Box`,
        :class:`MeshObject` (palm frame).   finger: 0, 1, 2.   hand: ``HandParams()``.

    Returns:
        ``(..., 4)`` mm, in the order of f1..f4.
    """
    hand = _check_hand(hand)
    finger = _check_finger(finger)
    obj = _check_object(obj, allow_none=False)
    q = as_float_array("q", q, (4,))
    frame = base_frames(hand)[finger]
    geometry = finger_geometry(q.reshape(-1, 4), hand.finger)
    points = np.asarray(geometry.points) @ frame[:3, :3].T + frame[:3, 3]  # (N, 25, 3)
    ia = [POINT_NAMES.index(c[0]) for c in _CAPSULES]
    ib = [POINT_NAMES.index(c[1]) for c in _CAPSULES]
    a = points[:, ia, :].reshape(-1, 3)
    b = points[:, ib, :].reshape(-1, 3)
    _, phi, _, _ = obj._segments(a, b)
    gaps = phi.reshape(-1, _LINK_COUNT) - _RADII
    return gaps.reshape(*q.shape[:-1], _LINK_COUNT)


@dataclass(frozen=True, eq=False)
class ContactEquilibrium:
    """The contact forces that balance the actuator and the springs at one pose.

    Attributes:
        forces: ``(m,)`` N, along the given normals (positive pushes on the object).
        residual: ``(4,)`` N mm, ``F grad d0 + grad U - sum_k f_k grad g_k`` (0 where the
            contacts can balance the pose: four independent contacts always can).
        relative_residual: ``|residual| / `` the size of the terms.
        gradients: ``(m, 4)`` mm/rad, grad g_k = -n_k . J(x_k).
    """

    forces: np.ndarray
    residual: np.ndarray
    relative_residual: float
    gradients: np.ndarray


def contact_equilibrium(
    q: object,
    links: Sequence[str],
    points: object,
    normals: object,
    finger: int = 0,
    hand: HandParams | None = None,
    springs: Springs | None = None,
    f10: float = 1.0,
) -> ContactEquilibrium:
    """The force solve of the closing at one pose, for contacts given by the caller.

    Solves ``f10 grad d0 + grad U = sum_k f_k grad g_k`` for f (least squares; exact for four
    independent contacts), with ``grad g_k = -n_k . J(x_k)``: x_k the projection of the contact
    point onto its link's axis (the capsule's segment; a force along n through a point of the
    capsule's surface acts on the same line) and J its exact Jacobian
    (:meth:`FingerModel.point_motion`); n_k the force direction on the object. With the four
    contacts S1..S4 and their normals n1..n4 of :func:`kinematics.hand.hand_pose` and no springs
    this is the paper's J^T f = tau (Eq 5): the forces of
    :func:`kinematics.spherical_finger.contact_forces`.

    Args:
        q: ``(4,)`` rad.   links: ``m`` names of :data:`CONTACT_LINKS`.
        points: ``(m, 3)`` mm, palm frame, on (or within the radius of) each link's axis.
        normals: ``(m, 3)``, the direction of each force on the object (normalised here).
        finger, hand: which finger of which hand.   springs: :class:`Springs` (rest None: no
        spring torque at q, i.e. rest = q).   f10: N.

    Raises:
        ValueError: a bad shape or value; a point farther from its link's axis than the
            capsule's radius (+ 1e-6 mm).
    """
    hand = _check_hand(hand)
    finger = _check_finger(finger)
    q = as_float_array("q", q, (4,))
    if q.shape != (4,):
        raise ValueError(f"q must be one pose (4,) rad; got shape {q.shape}")
    f10 = as_finite_scalar("f10", f10)
    links = list(links)
    for name in links:
        if name not in CONTACT_LINKS:
            raise ValueError(f"links must be names of {CONTACT_LINKS}; got {name!r}")
    p = as_float_array("points", points, (3,)).reshape(-1, 3)
    n = as_float_array("normals", normals, (3,)).reshape(-1, 3)
    if not (p.shape[0] == n.shape[0] == len(links)):
        raise ValueError(
            f"links, points and normals must describe the same m contacts; got {len(links)}, "
            f"{p.shape[0]}, {n.shape[0]}"
        )
    norms = np.linalg.norm(n, axis=1)
    if np.any(norms <= 0.0):
        raise ValueError(f"normals must be non-zero; normal {int(np.argmin(norms))} is zero")
    n = n / norms[:, None]
    springs = _check_springs(springs, q)
    frame = _FingerFrame(hand, finger)
    ev = frame.kinematics(q)
    gradients = np.zeros((len(links), 4))
    for row, (name, point, normal) in enumerate(zip(links, p, n, strict=True)):
        k = CONTACT_LINKS.index(name)
        a, b = ev.points[_SEG_A[k]], ev.points[_SEG_B[k]]
        d = b - a
        s = float(np.clip((point - a) @ d / (d @ d), 0.0, 1.0))
        offset = float(np.linalg.norm(point - (a + s * d)))
        if offset > _RADII[k] + 1e-6:
            raise ValueError(
                f"points[{row}] lies {offset:.6g} mm from the {name} link's axis, more than its "
                f"capsule's radius {_RADII[k]:g} mm: a contact must be on the link"
            )
        jac = (1.0 - s) * ev.jacobians[_SEG_A[k]] + s * ev.jacobians[_SEG_B[k]]
        gradients[row] = -normal @ jac
    rhs = f10 * ev.grad_d0 + springs.torques(q)
    forces = _least_squares(gradients, rhs) if len(links) else np.zeros(0)
    residual = rhs - gradients.T @ forces
    scale = _scale(rhs, gradients, forces)
    return ContactEquilibrium(
        forces=_read_only(forces), residual=_read_only(residual),
        relative_residual=float(np.abs(residual).max() / scale), gradients=_read_only(gradients),
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Grasp cases the app offers (chosen by analysis: kinematics/README.md, "Grasp cases")
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GraspCase:
    """An object, the hand's pre-shape and the actuator force of one documented grasp.

    Attributes:
        name: "cylinder", "sphere" or "ejection".   obj: the object (palm frame).
        start: the grasp preset the fingers close from (:data:`kinematics.hand.GRASP_NAMES`).
        f10: N, the stall force of each finger's actuator.
        description: what happens, in words (the numbers are in the README).
        order: per finger, the links in the order they first touch (the documented result).
        ejections: per finger, the links ejected (contact lost while the actuator pulls).
        held: whether the grasp holds (Ferrari-Canny epsilon > 0 with mu = 0.5).
    """

    name: str
    obj: Any
    start: str
    f10: float
    description: str
    order: tuple[tuple[str, ...], ...]
    ejections: tuple[tuple[str, ...], ...]
    held: bool

    def close(self, **overrides: Any) -> HandGrasp:
        """:func:`close_hand` on this case (keyword arguments override its settings)."""
        settings = {"start": self.start, "f10": self.f10, **overrides}
        return close_hand(self.obj, **settings)


#: The documented cases: each chosen from a scan of placements (README, "Grasp cases") as one
#: whose outcome is clear and free of interference between the fingers at every frame.
GRASP_CASES: Mapping[str, GraspCase] = MappingProxyType({
    "cylinder": GraspCase(
        name="cylinder",
        obj=Cylinder(centre=(-17.0, 0.0, 95.0), axis=(0.0, 1.0, 0.0), radius=7.0, half_length=70.0),
        start="cylindrical",
        f10=1.0,
        description=(
            "A 14 mm rod lying across the palm (along y) in the slot between finger 1 and "
            "fingers 2, 3, at the height of the intermediate phalanges: finger 1 presses it "
            "with its intermediate phalanx, fingers 2 and 3 wrap it with their intermediate "
            "and then their distal phalanges; held."
        ),
        order=(("intermediate",), ("intermediate", "distal"), ("intermediate", "distal")),
        ejections=((), (), ()),
        held=True,
    ),
    "sphere": GraspCase(
        name="sphere",
        obj=Sphere(centre=(0.0, 0.0, 70.0), radius=19.0),
        start="spherical",
        f10=0.2,
        description=(
            "A 38 mm ball on the palm's axis, where the three finger planes of the spherical "
            "preset meet: each finger touches it with its intermediate phalanx; fingers 2 and 3 "
            "turn their planes (the spherical mechanism yields to the frictionless contact) "
            "until a crank touches too; held. With f10 above 0.25 N fingers 2 and 3 wrap "
            "further and their distal phalanges cross above the ball (interference)."
        ),
        order=(("intermediate",), ("intermediate", "crank_2"), ("intermediate", "crank_1")),
        ejections=((), (), ()),
        held=True,
    ),
    "ejection": GraspCase(
        name="ejection",
        obj=Cylinder(
            centre=(-17.0, 0.0, 100.0), axis=(0.0, 1.0, 0.0), radius=7.0, half_length=70.0
        ),
        start="cylindrical",
        f10=1.0,
        description=(
            "The rod 5 mm higher, level with the joints O7: finger 1 touches it with its "
            "intermediate phalanx, then its distal phalanx closes on the rod and pushes the "
            "intermediate one off it while the actuator pulls (the paper's f3 < 0: the "
            "intermediate phalanx is ejected); fingers 2 and 3 hold it with their distal "
            "phalanges."
        ),
        order=(("intermediate", "distal"), ("distal",), ("distal",)),
        ejections=(("intermediate",), (), ()),
        held=True,
    ),
})  # fmt: skip


def grasp_case(name: str) -> GraspCase:
    """One of :data:`GRASP_CASES` by name.

    Raises:
        ValueError: an unknown name.
    """
    if name not in GRASP_CASES:
        raise ValueError(f"name must be one of {tuple(GRASP_CASES)}; got {name!r}")
    return GRASP_CASES[name]

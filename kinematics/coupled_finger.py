"""The TraceBot coupled finger of Escorcia-Hernandez et al.: FK, exact IK and the paper's IK.

A base rotation ``q0`` about the vertical axis, then a planar 3R chain (proximal, intermediate and
distal phalanges, joints ``q1``, ``q2``, ``q3``) whose distal joint is coupled to the intermediate
one, ``q3 = kq q2``. Section IV of the paper, Tables I and II. Frame, sign conventions and every
deviation from the printed paper: ``kinematics/README.md`` (section "Coupled finger").

Frame (mm, rad)::

    origin  on the q0 axis at the base;  z  along the q0 axis (up);
    x       in the finger plane at q0 = 0, in the direction of the l1h offset.
    j1 = (l1h cos q0, l1h sin q0, l1v) is the q1 axis; q1 is measured from the horizontal
    towards +z, q2 and q3 are relative flexions in the same sense (q2, q3 >= 0 curl the finger
    over the top, towards -x at q0 = 0).

Forward kinematics (the 3D form of the paper's Eq 1, i.e. Eq 19 read backwards, corrected)::

    r  = l1h + l2 cos q1 + l3 cos(q1+q2) + l4 cos(q1+q2+q3)        (signed distance from the axis)
    px = r cos q0,   py = r sin q0
    pz = l1v + l2 sin q1 + l3 sin(q1+q2) + l4 sin(q1+q2+q3)

Two inverse kinematics:

* :func:`solve_ik`, exact: the 3D form of Eq 2 is one equation in ``q2`` with a unique root on
  ``[0, pi/(1+kq))``; a safeguarded Newton iteration solves it to machine precision.
* :func:`solve_ik_paper`, the paper's iterative method (Eqs 14, 16-25), coded faithfully
  (including its false stops), as the reference it is.

Both return a result with a ``status`` (:class:`kinematics.status.Status`) and a ``reason``; for
a target that cannot be reached they return the nearest reachable pose, never NaN in ``q``.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from kinematics._validation import (
    as_finite_scalar,
    as_float_array,
    require_in_range,
    require_positive,
)
from kinematics.status import Status

__all__ = [
    "CoupledFingerParams",
    "CoupledIKResult",
    "PaperIKResult",
    "coupled_joint_vector",
    "forward_kinematics",
    "joint_positions",
    "nearest_reachable_pose",
    "sample_workspace",
    "solve_ik",
    "solve_ik_paper",
]

_TAU = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi

#: A computed joint angle this close (rad) outside a limit is rounding, not infeasibility: it is
#: clipped onto the limit (moving the tip by at most ~1.3e-10 mm for these lengths).
ANGLE_TOLERANCE_RAD = 1e-12
#: A target this close (mm) beyond the reach annulus is rounding: it is solved on the boundary.
REACH_TOLERANCE_MM = 1e-10
#: A target this close (mm) to the q0 axis has no meaningful azimuth: q0 = 0 (clipped to limits).
ON_AXIS_TOLERANCE_MM = 1e-10
#: A q1 this close (rad) outside its limit is retried with q1 on the limit and q2 refitted
#: (nearly straight fingers, where q2's conditioning moves q1 by up to ~1e-8 rad).
_Q1_REFIT_RAD = 1e-6

#: Newton iterations allowed for the exact root (it needs 2-3 from the interpolated start;
#: bisection keeps it safe).
_MAX_NEWTON_ITERATIONS = 60
#: Nodes of the table of h(q2) whose linear interpolation starts Newton (error ~1e-5 rad).
_FOLD_TABLE_NODES = 257
#: Newton stops once a step is below this fraction of q2 (the next error is ~step^2, i.e. nil).
_NEWTON_RELATIVE_STEP = 1e-9
#: Grid over the effective q2 range for the nearest-pose search, and golden-section iterations.
_NEAREST_GRID_POINTS = 181
_NEAREST_LOCAL_MINIMA = 2
_GOLDEN_ITERATIONS = 40
_INV_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

_STATUS_DTYPE = "<U20"  # fits every Status value ("outside_joint_limits" is the longest)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------


def _limits_pair(name: str, value: object) -> tuple[float, float]:
    """``value`` as an ordered pair of finite floats within (-pi, pi], or ``ValueError``."""
    try:
        pair = tuple(value)  # type: ignore[arg-type]
    except TypeError as error:
        raise TypeError(
            f"CoupledFingerParams.{name} must be a pair (low, high) in rad; got {value!r}"
        ) from error
    if len(pair) != 2:
        raise ValueError(
            f"CoupledFingerParams.{name} must be a pair (low, high) in rad; got {value!r}"
        )
    low = as_finite_scalar(f"CoupledFingerParams.{name}[0]", pair[0])
    high = as_finite_scalar(f"CoupledFingerParams.{name}[1]", pair[1])
    if not low <= high:
        raise ValueError(
            f"CoupledFingerParams.{name} must be ordered, low <= high; got ({low!r}, {high!r}) rad"
        )
    for index, bound in ((0, low), (1, high)):
        require_in_range(
            f"CoupledFingerParams.{name}[{index}]",
            bound,
            -math.pi,
            math.pi,
            low_inclusive=False,
            unit="rad",
        )
    return (low, high)


@dataclass(frozen=True)
class CoupledFingerParams:
    """Design of the coupled finger: lengths (mm), coupling ratio, joint limits (rad).

    ``CoupledFingerParams()`` is Table I of the paper with the limits of its Section V.
    :meth:`table_ii` is the set (``l4 = 30`` mm) that reproduces the paper's Table II.

    Attributes:
        l1h: horizontal offset from the q0 axis to the q1 axis (j0 -> j1), mm, >= 0.
        l1v: vertical offset from the base to the q1 axis, mm, >= 0.
        l2, l3, l4: proximal, intermediate, distal phalanx lengths, mm, > 0.
        kq: coupling ratio, q3 = kq q2, 0 < kq <= 1.
        q0_limits .. q3_limits: (low, high) rad, ordered, within (-pi, pi]; q2_limits within
            [0, pi/(1+kq)), where the exact solver's root is unique; q3_limits / kq must
            overlap q2_limits (see :attr:`q2_range`).

    Raises:
        ValueError: a field breaks its rule (the message names the field and the rule).
        TypeError: a field is not a number (or a pair of numbers).
    """

    l1h: float = 5.0
    l1v: float = 12.75
    l2: float = 62.0
    l3: float = 37.0
    l4: float = 28.0
    kq: float = 2.0 / 3.0
    q0_limits: tuple[float, float] = (math.radians(-60.0), math.radians(60.0))
    q1_limits: tuple[float, float] = (math.radians(45.0), math.radians(135.0))
    q2_limits: tuple[float, float] = (0.0, math.radians(90.0))
    q3_limits: tuple[float, float] = (0.0, math.radians(60.0))

    def __post_init__(self) -> None:
        for name in ("l1h", "l1v"):
            value = as_finite_scalar(f"CoupledFingerParams.{name}", getattr(self, name))
            if value < 0.0:
                raise ValueError(
                    f"CoupledFingerParams.{name} must be >= 0 mm (the frame puts x along the "
                    f"l1h offset and z up to j1); got {value!r}"
                )
            object.__setattr__(self, name, value)
        for name in ("l2", "l3", "l4"):
            require_positive(f"CoupledFingerParams.{name}", getattr(self, name))
            object.__setattr__(self, name, float(getattr(self, name)))
        require_in_range("CoupledFingerParams.kq", self.kq, 0.0, 1.0, low_inclusive=False)
        object.__setattr__(self, "kq", float(self.kq))
        for name in ("q0_limits", "q1_limits", "q2_limits", "q3_limits"):
            object.__setattr__(self, name, _limits_pair(name, getattr(self, name)))
        domain = self.q2_domain_max
        low, high = self.q2_limits
        if not (low >= 0.0 and high < domain):
            raise ValueError(
                "CoupledFingerParams.q2_limits must lie within [0, pi/(1+kq)) = "
                f"[0, {math.degrees(domain):.4g}) deg, where the exact solver's root is unique; "
                f"got ({math.degrees(low):.6g}, {math.degrees(high):.6g}) deg"
            )
        q3_low, q3_high = self.q3_limits
        if max(low, q3_low / self.kq) > min(high, q3_high / self.kq):
            raise ValueError(
                "CoupledFingerParams.q3_limits / kq must overlap q2_limits (q3 = kq q2); got "
                f"q2_limits = ({math.degrees(low):.6g}, {math.degrees(high):.6g}) deg, "
                f"q3_limits / kq = ({math.degrees(q3_low / self.kq):.6g}, "
                f"{math.degrees(q3_high / self.kq):.6g}) deg"
            )

    @classmethod
    def table_ii(cls) -> CoupledFingerParams:
        """The parameter set that reproduces the paper's Table II: Table I with ``l4 = 30`` mm.

        With Table I's ``l4 = 28`` mm the published joint values miss every Table II target by
        2.000 mm along the distal link; with 30 mm the paper's method reproduces every row
        (see ``tests/test_coupled_finger.py``).
        """
        return cls(l4=30.0)

    @property
    def q2_domain_max(self) -> float:
        """``pi / (1 + kq)``, rad: on ``[0, q2_domain_max]`` the reach is strictly monotonic."""
        return math.pi / (1.0 + self.kq)

    @cached_property
    def q2_range(self) -> tuple[float, float]:
        """Effective q2 range, rad: ``q2_limits`` intersected with ``q3_limits / kq``.

        The bounds are nudged by at most one ulp so that ``kq * q2`` lies within ``q3_limits``
        in floating point for every q2 in the range.
        """
        low = max(self.q2_limits[0], self.q3_limits[0] / self.kq)
        high = min(self.q2_limits[1], self.q3_limits[1] / self.kq)
        while self.kq * low < self.q3_limits[0]:
            low = math.nextafter(low, math.inf)
        while self.kq * high > self.q3_limits[1]:
            high = math.nextafter(high, -math.inf)
        return (low, high)

    @property
    def lower_limits(self) -> np.ndarray:
        """``(4,)`` rad: lower limits of (q0, q1, q2, q3), q2's being the effective one."""
        return np.array([self.q0_limits[0], self.q1_limits[0], self.q2_range[0], self.q3_limits[0]])

    @property
    def upper_limits(self) -> np.ndarray:
        """``(4,)`` rad: upper limits of (q0, q1, q2, q3), q2's being the effective one."""
        return np.array([self.q0_limits[1], self.q1_limits[1], self.q2_range[1], self.q3_limits[1]])

    @property
    def max_reach(self) -> float:
        """Largest distance of the tip from the q1 axis, ``l2 + l3 + l4``, mm (q2 = 0)."""
        return self.l2 + self.l3 + self.l4

    @cached_property
    def min_reach(self) -> float:
        """Smallest tip distance from the q1 axis over ``0 <= q2 <= pi/(1+kq)``, mm."""
        h = _fold_measure_scalar(self.q2_domain_max, self)[0]
        total = self.max_reach
        return math.sqrt(max(total * total - h * h, 0.0))

    @cached_property
    def _scalar_limits(self) -> tuple[tuple[float, float], ...]:
        """``(q0_limits, q1_limits, q2_range)`` rad, for the scalar solver's fast path."""
        return (self.q0_limits, self.q1_limits, self.q2_range)

    @cached_property
    def _fold_constants(self) -> tuple[float, float, float, float, float, float]:
        """``(l2 l3, l2 l4, l3 l4, 1 + kq, kq, dh/dq2 at 0)`` for :func:`_fold_measure_scalar`."""
        k = 1.0 + self.kq
        a = self.l2 * self.l3
        b = self.l2 * self.l4
        c = self.l3 * self.l4
        return (a, b, c, k, self.kq, math.sqrt(a + b * k * k + c * self.kq**2))

    @cached_property
    def _fold_table(self) -> tuple[np.ndarray, np.ndarray, list[float], list[float]]:
        """Nodes ``q2 (rad), h(q2) (mm)`` on ``[0, pi/(1+kq)]``: Newton's start by interpolation."""
        q2 = np.linspace(0.0, self.q2_domain_max, _FOLD_TABLE_NODES)
        fold = np.array([_fold_measure_scalar(value, self)[0] for value in q2])
        return q2, fold, q2.tolist(), fold.tolist()


_DEFAULT_PARAMS = CoupledFingerParams()


def _check_params(params: object) -> CoupledFingerParams:
    if not isinstance(params, CoupledFingerParams):
        raise TypeError(f"params must be a CoupledFingerParams; got {type(params).__name__}")
    return params


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


def _frozen(array: np.ndarray) -> np.ndarray:
    """A read-only copy of ``array`` (results never alias the caller's arrays)."""
    return _read_only(np.array(array))


def _read_only(array: np.ndarray) -> np.ndarray:
    """``array`` itself, made read-only (for arrays this module just created)."""
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class CoupledIKResult:
    """Result of an inverse kinematics call; batch shape ``(...)`` is the target's.

    Attributes:
        target: ``(..., 3)`` float, mm: the requested tip positions.
        q: ``(..., 4)`` float, rad: (q0, q1, q2, q3) with q3 = kq q2, within every limit and
            finite. Where the target cannot be reached, the nearest reachable pose.
        ok: ``(...)`` bool: the target is reached within the limits.
        status: ``(...)`` str (``Status`` values): ok / unreachable / outside_joint_limits /
            not_converged.
        reason: ``(...)`` str: why not ok, in words (empty when the exact solver succeeded).
        tip_error: ``(...)`` float, mm: ``|forward_kinematics(q) - target|``.
        iterations: ``(...)`` int: iterations of the method (Newton steps for the exact root).

    For a single target (shape ``(3,)``) every field is a 0-d array, so ``bool(result.ok)``
    and ``str(result.status)`` work.
    """

    target: np.ndarray
    q: np.ndarray
    ok: np.ndarray
    status: np.ndarray
    reason: np.ndarray
    tip_error: np.ndarray
    iterations: np.ndarray


@dataclass(frozen=True, eq=False)
class PaperIKResult(CoupledIKResult):
    """Result of :func:`solve_ik_paper`: the fields of :class:`CoupledIKResult`, plus the paper's.

    ``q`` is the realisable coupled pose (q0, q1, q2, kq q2) when the method stopped within the
    limits (status ok); otherwise the nearest reachable pose. ``iterations`` is the paper's N
    (phi_init counts as iteration 1).

    Attributes:
        q_paper: ``(..., 4)`` float, rad: (q0, q1, q2, q3) as the paper reports them: q3 is the
            iterated value (Eq 13), not kq q2; q1 and q3 are not wrapped (the paper does not).
            When the stop test was never met, the last iterate that had a real elbow (Eq 18);
            NaN in q1..q3 only if no iterate had one (the method produced no value).
        phi_init: ``(...)`` float, rad: Eq 24.
        phi: ``(...)`` float, rad: the distal orientation of the last iterate.
        epsilon: ``(...)`` float, mm: Eq 26, ``|FKM(q_paper) - FKM(q0, q1, q2, kq q2)|``.
    """

    q_paper: np.ndarray
    phi_init: np.ndarray
    phi: np.ndarray
    epsilon: np.ndarray


# --------------------------------------------------------------------------------------------
# Forward kinematics
# --------------------------------------------------------------------------------------------


def coupled_joint_vector(q012: object, params: CoupledFingerParams = _DEFAULT_PARAMS) -> np.ndarray:
    """The full joint vector of the coupled finger (Eq 3: q3 = kq q2).

    Args:
        q012: ``(..., 3)`` float, rad: (q0, q1, q2).
        params: the design (only ``kq`` is used).

    Returns:
        ``(..., 4)`` float, rad: (q0, q1, q2, kq q2).
    """
    params = _check_params(params)
    q012 = as_float_array("q012", q012, (3,))
    return np.concatenate([q012, params.kq * q012[..., 2:3]], axis=-1)


def forward_kinematics(q: object, params: CoupledFingerParams = _DEFAULT_PARAMS) -> np.ndarray:
    """Fingertip position (Eq 19 read as the forward model, with its x-line typo corrected).

    Eq 19 as printed has ``l2 cos(q1 + q2)`` on the x line; it must be ``l3 cos(q1 + q2)`` as on
    the y and z lines (the intermediate phalanx is l3). ``q3`` is taken as given, so this also
    evaluates the paper's uncoupled iterates (``FKM(q0, q1, q2, q3)`` of Eq 26).

    Args:
        q: ``(..., 4)`` float, rad: (q0, q1, q2, q3).
        params: the design.

    Returns:
        ``(..., 3)`` float, mm: the tip in the base frame.
    """
    params = _check_params(params)
    q = as_float_array("q", q, (4,))
    a1 = q[..., 1]
    a2 = a1 + q[..., 2]
    a3 = a2 + q[..., 3]
    r = params.l1h + params.l2 * np.cos(a1) + params.l3 * np.cos(a2) + params.l4 * np.cos(a3)
    z = params.l1v + params.l2 * np.sin(a1) + params.l3 * np.sin(a2) + params.l4 * np.sin(a3)
    return np.stack([r * np.cos(q[..., 0]), r * np.sin(q[..., 0]), z], axis=-1)


def joint_positions(q: object, params: CoupledFingerParams = _DEFAULT_PARAMS) -> np.ndarray:
    """Positions of the joints and the tip, for drawing (same model as :func:`forward_kinematics`).

    Args:
        q: ``(..., 4)`` float, rad: (q0, q1, q2, q3).
        params: the design.

    Returns:
        ``(..., 5, 3)`` float, mm: j0 (base, the origin), j1 (q1 axis), j2 (q2 axis),
        j3 (q3 axis), fingertip.
    """
    params = _check_params(params)
    q = as_float_array("q", q, (4,))
    q0 = q[..., 0]
    angles = np.cumsum(q[..., 1:], axis=-1)  # (..., 3): absolute link angles
    lengths = np.array([params.l2, params.l3, params.l4])
    radial = params.l1h + np.cumsum(lengths * np.cos(angles), axis=-1)  # (..., 3)
    height = params.l1v + np.cumsum(lengths * np.sin(angles), axis=-1)
    radial = np.concatenate([np.zeros_like(q0)[..., None], np.full_like(q0, params.l1h)[..., None],
                             radial], axis=-1)  # fmt: skip
    height = np.concatenate([np.zeros_like(q0)[..., None], np.full_like(q0, params.l1v)[..., None],
                             height], axis=-1)  # fmt: skip
    cos0 = np.cos(q0)[..., None]
    sin0 = np.sin(q0)[..., None]
    return np.stack([radial * cos0, radial * sin0, height], axis=-1)


# --------------------------------------------------------------------------------------------
# The exact solver: one monotonic equation in q2
# --------------------------------------------------------------------------------------------
#
# Eq 2 (3D form): with d the distance from the q1 axis to the target in the finger plane,
#     D(q2) = l2^2 + l3^2 + l4^2 + 2 l2 l3 cos q2 + 2 l2 l4 cos((1+kq) q2) + 2 l3 l4 cos(kq q2)
#           = d^2.
# Written as  L^2 - D(q2) = 4 [l2 l3 s(q2)^2 + l2 l4 s((1+kq) q2)^2 + l3 l4 s(kq q2)^2],
# s(x) = sin(x/2), L = l2 + l3 + l4, and solved for the "fold measure"
#     h(q2) = sqrt(L^2 - D(q2)) = sqrt((L - d)(L + d))   (both sides free of cancellation).
# h grows like c q2 near q2 = 0 (c = dh/dq2 at 0, in CoupledFingerParams._fold_constants), so
# the root stays simple where D's derivative vanishes (nearly straight fingers), and h is strictly
# increasing on [0, pi/(1+kq)].


def _fold_measure_scalar(q2: float, params: CoupledFingerParams) -> tuple[float, float]:
    """``(h(q2), dh/dq2)`` in mm and mm/rad (see the comment above); scalar, ``math``."""
    a, b, c, k, kq, straight_slope = params._fold_constants
    s1 = math.sin(0.5 * q2)
    s2 = math.sin(0.5 * k * q2)
    s3 = math.sin(0.5 * kq * q2)
    g = 4.0 * (a * s1 * s1 + b * s2 * s2 + c * s3 * s3)
    dg = 2.0 * (a * math.sin(q2) + b * k * math.sin(k * q2) + c * kq * math.sin(kq * q2))
    h = math.sqrt(g)
    slope = dg / (2.0 * h) if h > 0.0 else straight_slope
    return h, slope


def _fold_measure(q2: np.ndarray, params: CoupledFingerParams) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`_fold_measure_scalar`; ``q2 (n,) > 0``."""
    a, b, c, k, kq, _ = params._fold_constants
    s1 = np.sin(0.5 * q2)
    s2 = np.sin(0.5 * k * q2)
    s3 = np.sin(0.5 * kq * q2)
    g = 4.0 * (a * s1 * s1 + b * s2 * s2 + c * s3 * s3)
    dg = 2.0 * (a * np.sin(q2) + b * k * np.sin(k * q2) + c * kq * np.sin(kq * q2))
    h = np.sqrt(g)
    return h, dg / (2.0 * h)


def _solve_q2_scalar(fold: float, params: CoupledFingerParams) -> tuple[float, int]:
    """Root of ``h(q2) = fold`` on ``[0, pi/(1+kq)]`` (Eq 2, 3D form); safeguarded Newton.

    ``fold`` must lie in ``[0, h(pi/(1+kq))]``. Returns ``(q2 rad, iterations)``.
    """
    if fold <= 0.0:
        return 0.0, 0
    low, high = 0.0, params.q2_domain_max
    _, _, nodes_q2, nodes_fold = params._fold_table
    right = min(max(bisect.bisect_right(nodes_fold, fold), 1), len(nodes_fold) - 1)
    q_left, h_left = nodes_q2[right - 1], nodes_fold[right - 1]
    q2 = q_left + (fold - h_left) * (nodes_q2[right] - q_left) / (nodes_fold[right] - h_left)
    q2 = min(max(q2, 0.0), high)
    for iteration in range(1, _MAX_NEWTON_ITERATIONS + 1):
        h, slope = _fold_measure_scalar(q2, params)
        residual = h - fold
        if residual == 0.0:
            return q2, iteration
        if residual > 0.0:
            high = q2
        else:
            low = q2
        candidate = q2 - residual / slope
        if not low < candidate < high:  # Newton left the bracket: bisect instead
            candidate = 0.5 * (low + high)
        step = abs(candidate - q2)
        q2 = candidate
        if step <= _NEWTON_RELATIVE_STEP * q2 or high - low <= 4e-16 * high:
            return q2, iteration
    return q2, _MAX_NEWTON_ITERATIONS


def _solve_q2(fold: np.ndarray, params: CoupledFingerParams) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`_solve_q2_scalar`: ``fold (n,)`` mm -> ``q2 (n,)`` rad, iterations."""
    nodes_q2, nodes_fold, _, _ = params._fold_table
    q2 = np.where(fold > 0.0, np.interp(fold, nodes_fold, nodes_q2), 0.0)
    low = np.zeros_like(q2)
    high = np.full_like(q2, params.q2_domain_max)
    iterations = np.zeros(q2.shape, dtype=np.int64)
    active = np.flatnonzero(fold > 0.0)
    for _ in range(_MAX_NEWTON_ITERATIONS):
        if active.size == 0:
            break
        q = q2[active]
        h, slope = _fold_measure(q, params)
        residual = h - fold[active]
        lo = np.where(residual < 0.0, q, low[active])
        hi = np.where(residual > 0.0, q, high[active])
        candidate = q - residual / slope
        outside = ~((candidate > lo) & (candidate < hi))
        candidate = np.where(outside, 0.5 * (lo + hi), candidate)
        exact = residual == 0.0
        candidate = np.where(exact, q, candidate)
        done = (
            exact
            | (np.abs(candidate - q) <= _NEWTON_RELATIVE_STEP * candidate)
            | (hi - lo <= 4e-16 * hi)
        )
        q2[active] = candidate
        low[active] = lo
        high[active] = hi
        iterations[active] += 1
        active = active[~done]
    return q2, iterations


def _wrap_scalar(angle: float) -> float:
    """``angle`` wrapped into (-pi, pi]."""
    wrapped = math.remainder(angle, _TAU)
    return wrapped + _TAU if wrapped <= -math.pi else wrapped


def _wrap(angle: np.ndarray) -> np.ndarray:
    """``angle`` wrapped into (-pi, pi] (vectorised)."""
    wrapped = np.remainder(angle + math.pi, _TAU) - math.pi
    return np.where(wrapped <= -math.pi, wrapped + _TAU, wrapped)


def _fold_azimuth_scalar(px: float, py: float, params: CoupledFingerParams) -> tuple[float, float]:
    """``(q0, r)``: the target's azimuth folded into (-pi/2, pi/2] with a signed r (cf. Eq 17)."""
    rho = math.hypot(px, py)
    if rho <= ON_AXIS_TOLERANCE_MM:
        return min(max(0.0, params.q0_limits[0]), params.q0_limits[1]), rho
    azimuth = math.atan2(py, px)
    if azimuth > _HALF_PI:
        return azimuth - math.pi, -rho
    if azimuth <= -_HALF_PI:
        return azimuth + math.pi, -rho
    return azimuth, rho


def _fold_azimuth(
    px: np.ndarray, py: np.ndarray, params: CoupledFingerParams
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`_fold_azimuth_scalar`."""
    rho = np.hypot(px, py)
    azimuth = np.arctan2(py, px)
    back = (azimuth > _HALF_PI) | (azimuth <= -_HALF_PI)
    q0 = np.where(azimuth > _HALF_PI, azimuth - math.pi, azimuth)
    q0 = np.where(azimuth <= -_HALF_PI, azimuth + math.pi, q0)
    r = np.where(back, -rho, rho)
    on_axis = rho <= ON_AXIS_TOLERANCE_MM
    q0 = np.where(on_axis, min(max(0.0, params.q0_limits[0]), params.q0_limits[1]), q0)
    r = np.where(on_axis, rho, r)
    return q0, r


def _elbow_frame_scalar(q2: float, params: CoupledFingerParams) -> tuple[float, float]:
    """``(A, B)`` mm: the tip relative to j1 in the frame of the proximal phalanx, q3 = kq q2."""
    k = 1.0 + params.kq
    return (
        params.l2 + params.l3 * math.cos(q2) + params.l4 * math.cos(k * q2),
        params.l3 * math.sin(q2) + params.l4 * math.sin(k * q2),
    )


def _elbow_frame(q2: np.ndarray, params: CoupledFingerParams) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`_elbow_frame_scalar`."""
    k = 1.0 + params.kq
    return (
        params.l2 + params.l3 * np.cos(q2) + params.l4 * np.cos(k * q2),
        params.l3 * np.sin(q2) + params.l4 * np.sin(k * q2),
    )


def _snap(
    value: float, low: float, high: float, tolerance: float = ANGLE_TOLERANCE_RAD
) -> float | None:
    """``value`` clipped to [low, high] if within ``tolerance`` of it, else None."""
    if value < low:
        return low if value >= low - tolerance else None
    if value > high:
        return high if value <= high + tolerance else None
    return value


def _q0_tolerance(r: float) -> float:
    """How far (rad) q0 may be snapped onto a limit: the tip then moves by |r| dq0, so accept
    ``ANGLE_TOLERANCE_RAD`` or a tip displacement of ``REACH_TOLERANCE_MM``, whichever is
    larger (near the q0 axis the azimuth is ill-conditioned, but it hardly moves the tip)."""
    return max(ANGLE_TOLERANCE_RAD, REACH_TOLERANCE_MM / abs(r)) if r else math.inf


def _deg(angle: float) -> str:
    return f"{math.degrees(angle):.1f}"


def _deg_range(limits: tuple[float, float]) -> str:
    return f"[{math.degrees(limits[0]):.4g}, {math.degrees(limits[1]):.4g}] deg"


def _mm(distance: float) -> str:
    return f"{distance:.1f} mm" if distance >= 0.1 else f"{distance:.2g} mm"


def _limit_violations(q0: float, q1: float, q2: float, params: CoupledFingerParams) -> list[str]:
    """Human-readable list of the joint limits (q0, q1, q2, q3 = kq q2) a pose breaks."""
    found = []
    for name, value, limits in (
        ("q0", q0, params.q0_limits),
        ("q1", q1, params.q1_limits),
        ("q2", q2, params.q2_limits),
    ):
        if not limits[0] <= value <= limits[1]:
            found.append(f"{name} = {_deg(value)} deg is outside {_deg_range(limits)}")
    q3 = params.kq * q2
    if not params.q3_limits[0] <= q3 <= params.q3_limits[1]:
        found.append(f"q3 = kq q2 = {_deg(q3)} deg is outside {_deg_range(params.q3_limits)}")
    return found


# A solved in-plane candidate: (q0, q1, q2, iterations, ok, status, reason); reason lacks the
# "showing the nearest reachable pose" tail, added once the nearest pose is known.
_Candidate = tuple[float, float, float, int, bool, str, str]


def _solve_candidate_scalar(
    px: float, py: float, pz: float, q0: float, r: float, params: CoupledFingerParams
) -> _Candidate:
    """Exact in-plane solution for one target with q0 (rad) and signed r (mm) chosen."""
    u = r - params.l1h
    w = pz - params.l1v
    d = math.hypot(u, w)
    total = params.max_reach
    if params.min_reach <= d <= total:  # fast path: reachable, and within limits in most uses
        fold_sq = (total - d) * (total + d)
        q2, iterations = _solve_q2_scalar(math.sqrt(fold_sq) if fold_sq > 0.0 else 0.0, params)
        a, b = _elbow_frame_scalar(q2, params)
        q1 = _wrap_scalar(math.atan2(w, u) - math.atan2(b, a))
        (q0_low, q0_high), (q1_low, q1_high), (q2_low, q2_high) = params._scalar_limits
        if q0_low <= q0 <= q0_high and q1_low <= q1 <= q1_high and q2_low <= q2 <= q2_high:
            return (q0, q1, q2, iterations, True, Status.OK.value, "")
    if d > total + REACH_TOLERANCE_MM:
        return (q0, 0.0, 0.0, 0, False, Status.UNREACHABLE.value,
                f"target is {d:.1f} mm from the q1 axis; the finger reaches at most "
                f"{total:.1f} mm")  # fmt: skip
    if d < params.min_reach - REACH_TOLERANCE_MM:
        return (q0, 0.0, 0.0, 0, False, Status.UNREACHABLE.value,
                f"target is {d:.1f} mm from the q1 axis; the coupled finger folds no closer "
                f"than {params.min_reach:.1f} mm")  # fmt: skip
    fold_sq = (total - d) * (total + d)
    fold = math.sqrt(fold_sq) if fold_sq > 0.0 else 0.0
    q2, iterations = _solve_q2_scalar(fold, params)
    a, b = _elbow_frame_scalar(q2, params)
    q1 = _wrap_scalar(math.atan2(w, u) - math.atan2(b, a))
    snapped = (
        _snap(q0, *params.q0_limits, _q0_tolerance(r)),
        _snap(q1, *params.q1_limits),
        _snap(q2, *params.q2_range),
    )
    if snapped[0] is not None and snapped[1] is None:
        refit = _refit_on_q1_limit(u, w, q1, q2, params)
        if refit is not None:
            snapped = (snapped[0], *refit)
    if None in snapped:
        reason = "; ".join(_limit_violations(q0, q1, q2, params))
        return (q0, q1, q2, iterations, False, Status.OUTSIDE_JOINT_LIMITS.value, reason)
    q0, q1, q2 = snapped  # type: ignore[misc]
    return (q0, q1, q2, iterations, True, Status.OK.value, "")


def _refit_on_q1_limit(
    u: float, w: float, q1: float, q2: float, params: CoupledFingerParams
) -> tuple[float, float] | None:
    """(q1 on its limit, q2 refitted) if that reaches the in-plane target (u, w) (mm) within
    ``REACH_TOLERANCE_MM``; else None.

    Near a straight finger q2 is ill-conditioned (the reach falls like q2^2): a target built
    from a pose with q1 on its limit can come back with q1 off by up to ~1e-8 rad, with q2
    compensating. Snapping q1 alone would move the tip by d dq1; instead q1 is fixed on the
    limit and q2 refitted by Gauss-Newton on the in-plane miss (projected on q2's range).
    """
    low, high = params.q1_limits
    if not low - _Q1_REFIT_RAD <= q1 <= high + _Q1_REFIT_RAD:
        return None
    q1 = low if q1 < low else high
    q2_low, q2_high = params.q2_range
    k = 1.0 + params.kq
    cos1, sin1 = math.cos(q1), math.sin(q1)
    target_a = u * cos1 + w * sin1  # the target in the proximal phalanx's frame
    target_b = -u * sin1 + w * cos1
    for _ in range(8):
        a, b = _elbow_frame_scalar(q2, params)
        da = -params.l3 * math.sin(q2) - params.l4 * k * math.sin(k * q2)
        db = params.l3 * math.cos(q2) + params.l4 * k * math.cos(k * q2)
        step = ((a - target_a) * da + (b - target_b) * db) / (da * da + db * db)
        q2 = min(max(q2 - step, q2_low), q2_high)
        if abs(step) <= 1e-16:
            break
    a, b = _elbow_frame_scalar(q2, params)
    if math.hypot(a - target_a, b - target_b) <= REACH_TOLERANCE_MM:
        return q1, q2
    return None


def _candidates_scalar(
    px: float, py: float, pz: float, params: CoupledFingerParams
) -> list[_Candidate]:
    """Exact solutions for the folded azimuth and, if that fails, for the opposite one.

    The opposite azimuth (q0 + pi with -r) reaches the same point from the other side of the q0
    axis: it can be the solution when q0's limits span more than 180 deg, and it decides
    whether a target is unreachable or only outside the limits (e.g. behind the base).
    """
    q0, r = _fold_azimuth_scalar(px, py, params)
    first = _solve_candidate_scalar(px, py, pz, q0, r, params)
    if first[4] or abs(r) <= ON_AXIS_TOLERANCE_MM:
        return [first]
    return [first, _solve_candidate_scalar(px, py, pz, _wrap_scalar(q0 + math.pi), -r, params)]


def _pick_candidate(candidates: list[_Candidate], params: CoupledFingerParams) -> _Candidate:
    """The ok candidate if any; else a reachable one (preferring q0 within limits); else the
    folded azimuth's (unreachable from either side)."""
    for candidate in candidates:
        if candidate[4]:
            return candidate
    reachable = [c for c in candidates if c[5] != Status.UNREACHABLE.value]
    for candidate in reachable:
        if params.q0_limits[0] <= candidate[0] <= params.q0_limits[1]:
            return candidate
    return reachable[0] if reachable else candidates[0]


def _fk_scalar(
    q0: float, q1: float, q2: float, q3: float, params: CoupledFingerParams
) -> tuple[float, float, float]:
    """Scalar :func:`forward_kinematics` with ``math``: the tip (mm)."""
    a2 = q1 + q2
    a3 = a2 + q3
    r = params.l1h + params.l2 * math.cos(q1) + params.l3 * math.cos(a2) + params.l4 * math.cos(a3)
    z = params.l1v + params.l2 * math.sin(q1) + params.l3 * math.sin(a2) + params.l4 * math.sin(a3)
    return (r * math.cos(q0), r * math.sin(q0), z)


def _solve_ik_one(target: np.ndarray, params: CoupledFingerParams) -> CoupledIKResult:
    """Scalar fast path of :func:`solve_ik` (``math`` only unless the target is infeasible)."""
    px, py, pz = target.tolist()
    q0, r = _fold_azimuth_scalar(px, py, params)
    candidate = _solve_candidate_scalar(px, py, pz, q0, r, params)
    if not candidate[4]:
        candidate = _pick_candidate(_candidates_scalar(px, py, pz, params), params)
    q0, q1, q2, iterations, ok, status, reason = candidate
    if ok:
        q3 = params.kq * q2
        q = np.array([q0, q1, q2, q3])
        tip_error = math.dist(_fk_scalar(q0, q1, q2, q3, params), (px, py, pz))
    else:
        nearest, distance = _nearest_flat(target[None, :], params)
        q = nearest[0]
        tip_error = float(distance[0])
        reason = f"{reason}; showing the nearest reachable pose, {_mm(tip_error)} away"
    return CoupledIKResult(
        target=_frozen(target),
        q=_read_only(q),
        ok=_read_only(np.array(ok)),
        status=_read_only(np.array(status, dtype=_STATUS_DTYPE)),
        reason=_read_only(np.array(reason)),
        tip_error=_read_only(np.array(tip_error)),
        iterations=_read_only(np.array(iterations, dtype=np.int64)),
    )


def _solve_flat(points: np.ndarray, params: CoupledFingerParams) -> dict[str, np.ndarray]:
    """Vectorised exact solution of ``points (n, 3)``; infeasible rows keep placeholders."""
    px, py, pz = points[:, 0], points[:, 1], points[:, 2]
    q0, r = _fold_azimuth(px, py, params)
    u = r - params.l1h
    w = pz - params.l1v
    d = np.hypot(u, w)
    total = params.max_reach
    too_far = d > total + REACH_TOLERANCE_MM
    too_close = d < params.min_reach - REACH_TOLERANCE_MM
    reachable = ~(too_far | too_close)
    fold = np.sqrt(np.maximum((total - d) * (total + d), 0.0))
    fold = np.where(reachable, fold, 0.0)
    q2, iterations = _solve_q2(fold, params)
    a, b = _elbow_frame(q2, params)
    q1 = _wrap(np.arctan2(w, u) - np.arctan2(b, a))
    with np.errstate(divide="ignore"):
        q0_tolerance = np.maximum(ANGLE_TOLERANCE_RAD, REACH_TOLERANCE_MM / np.abs(r))
    snapped = []
    ok = reachable.copy()
    for value, (low, high), tolerance in (
        (q0, params.q0_limits, q0_tolerance),
        (q1, params.q1_limits, ANGLE_TOLERANCE_RAD),
        (q2, params.q2_range, ANGLE_TOLERANCE_RAD),
    ):
        within = (value >= low - tolerance) & (value <= high + tolerance)
        ok &= within
        snapped.append(np.where(within, np.clip(value, low, high), value))
    q0, q1, q2 = snapped
    return {"q0": q0, "q1": q1, "q2": q2, "iterations": iterations, "ok": ok}


def _solve_ik_batch(target: np.ndarray, params: CoupledFingerParams) -> CoupledIKResult:
    """Vectorised :func:`solve_ik` over ``target (..., 3)``."""
    batch_shape = target.shape[:-1]
    points = target.reshape(-1, 3)
    n = points.shape[0]
    solved = _solve_flat(points, params)
    q = np.empty((n, 4))
    q[:, 0] = solved["q0"]
    q[:, 1] = solved["q1"]
    q[:, 2] = solved["q2"]
    q[:, 3] = params.kq * solved["q2"]
    ok = solved["ok"]
    iterations = solved["iterations"]
    status = np.full(n, Status.OK.value, dtype=_STATUS_DTYPE)
    reason = np.full(n, "", dtype=object)
    failed = np.flatnonzero(~ok)
    if failed.size:
        # Infeasible targets are rare in use: redo them one by one for their reasons (and the
        # opposite-azimuth candidate, possible when q0's limits span more than 180 deg).
        nearest, distance = _nearest_flat(points[failed], params)
        for row, index in enumerate(failed):
            px, py, pz = (float(v) for v in points[index])
            q0, q1, q2, its, cand_ok, cand_status, cand_reason = _pick_candidate(
                _candidates_scalar(px, py, pz, params), params
            )
            iterations[index] = its
            if cand_ok:
                ok[index] = True
                q[index] = (q0, q1, q2, params.kq * q2)
                continue
            q[index] = nearest[row]
            status[index] = cand_status
            reason[index] = (
                f"{cand_reason}; showing the nearest reachable pose, {_mm(distance[row])} away"
            )
    tip_error = np.linalg.norm(forward_kinematics(q, params) - points, axis=-1)
    return CoupledIKResult(
        target=_frozen(target),
        q=_frozen(q.reshape(*batch_shape, 4)),
        ok=_frozen(ok.reshape(batch_shape)),
        status=_frozen(status.reshape(batch_shape)),
        reason=_frozen(reason.astype(str).reshape(batch_shape)),
        tip_error=_frozen(tip_error.reshape(batch_shape)),
        iterations=_frozen(iterations.reshape(batch_shape)),
    )


def solve_ik(p: object, params: CoupledFingerParams = _DEFAULT_PARAMS) -> CoupledIKResult:
    """Exact inverse kinematics of the coupled finger, to machine precision.

    The paper's Eq 2 in 3D form (READING-NOTES A): q0 is the target's azimuth folded into
    (-pi/2, pi/2] with a signed in-plane distance r (as Eq 17 does); with u = r - l1h and
    w = pz - l1v, squaring and adding the in-plane FK gives one equation in q2,

        l2^2 + l3^2 + l4^2 + 2 l2 l3 cos q2 + 2 l2 l4 cos((1+kq) q2) + 2 l3 l4 cos(kq q2)
            = u^2 + w^2,

    strictly decreasing on (0, pi/(1+kq)), so its root there is unique. It is solved for the
    cancellation-free form h(q2) = sqrt((L - d)(L + d)) (L = l2 + l3 + l4, d^2 = u^2 + w^2)
    by Newton's method kept inside a bisection bracket; h ~ c q2 near 0, so nearly straight
    fingers converge as fast as bent ones. Then q1 = atan2(w, u) - atan2(B, A), with (A, B) the
    tip in the proximal phalanx's frame, and q3 = kq q2 (Eq 3). When the folded azimuth fails,
    the opposite one (q0 + pi, -r) is tried too: it succeeds when q0's limits span more than
    180 deg, and it makes a target behind the base "outside_joint_limits", not "unreachable".

    A single target (shape ``(3,)``) takes a scalar ``math`` path (fast for interactive use); a
    batch is vectorised. Both give the same answer (tested).

    Args:
        p: ``(..., 3)`` float, mm: target tip positions.
        params: the design.

    Returns:
        :class:`CoupledIKResult` with batch shape ``(...)``. Unreachable targets (farther than
        ``max_reach`` or closer than ``min_reach`` to the q1 axis) and targets needing a joint
        outside its limits get that status, a reason and the nearest reachable pose in ``q``.

    Raises:
        ValueError: ``p`` has the wrong shape or a NaN/inf entry.
        TypeError: ``p`` is not numeric, or ``params`` is not a :class:`CoupledFingerParams`.
    """
    params = _check_params(params)
    target = as_float_array("p", p, (3,))
    if target.ndim == 1:
        return _solve_ik_one(target, params)
    return _solve_ik_batch(target, params)


# --------------------------------------------------------------------------------------------
# Nearest reachable pose
# --------------------------------------------------------------------------------------------


def _circular_clip(angle: np.ndarray, low: float, high: float) -> np.ndarray:
    """The point of [low, high] angularly nearest to ``angle`` (any real), rad."""
    relative = np.remainder(angle - low, _TAU)  # [0, 2 pi)
    width = high - low
    inside = relative <= width
    past_high = relative - width
    before_low = _TAU - relative
    nearest_bound = np.where(past_high <= before_low, high, low)
    return np.where(inside, np.minimum(low + relative, high), nearest_bound)


@functools.lru_cache(maxsize=32)
def _q2_grid(params: CoupledFingerParams) -> np.ndarray:
    low, high = params.q2_range
    grid = np.linspace(low, high, _NEAREST_GRID_POINTS)
    grid[-1] = high
    return grid


def _in_plane_distance_sq(
    q2: np.ndarray, target_u: np.ndarray, target_w: np.ndarray, params: CoupledFingerParams
) -> tuple[np.ndarray, np.ndarray]:
    """For each q2, the best q1 within limits and the squared in-plane miss (mm^2).

    For a fixed q2 the tip circles j1 at radius sqrt(D(q2)) at angle q1 + atan2(B, A); the q1
    within limits nearest (angularly) to atan2(w, u) - atan2(B, A) minimises the miss.
    """
    a, b = _elbow_frame(q2, params)
    q1 = _circular_clip(np.arctan2(target_w, target_u) - np.arctan2(b, a), *params.q1_limits)
    cos1 = np.cos(q1)
    sin1 = np.sin(q1)
    du = a * cos1 - b * sin1 - target_u
    dw = a * sin1 + b * cos1 - target_w
    return q1, du * du + dw * dw


def _nearest_flat(points: np.ndarray, params: CoupledFingerParams) -> tuple[np.ndarray, np.ndarray]:
    """Nearest pose within all limits to each of ``points (n, 3)``: ``q (n, 4)``, distance ``(n,)``.

    q0 is eliminated analytically: for a given in-plane tip at signed distance r, the best q0
    within limits is the one angularly nearest to the target's azimuth (r > 0) or to the
    azimuth + pi (r < 0), so only those two q0 candidates matter. For each, q1 is eliminated
    analytically too (see :func:`_in_plane_distance_sq`), leaving a 1D problem in q2 over its
    effective range: a grid of ``_NEAREST_GRID_POINTS`` values, then golden-section refinement
    of the best ``_NEAREST_LOCAL_MINIMA`` local minima of the grid.
    """
    n = points.shape[0]
    px, py, pz = points[:, 0:1], points[:, 1:2], points[:, 2:3]
    azimuth = np.arctan2(py, px)
    q0 = np.concatenate(
        [
            _circular_clip(azimuth, *params.q0_limits),
            _circular_clip(azimuth + math.pi, *params.q0_limits),
        ],
        axis=1,
    )  # (n, 2)
    cos0 = np.cos(q0)
    sin0 = np.sin(q0)
    target_u = (px * cos0 + py * sin0 - params.l1h)[..., None]  # (n, 2, 1)
    target_w = np.broadcast_to(pz - params.l1v, (n, 2))[..., None]
    off_plane_sq = ((py * cos0 - px * sin0) ** 2)[..., None]

    grid = _q2_grid(params)
    _, grid_sq = _in_plane_distance_sq(grid, target_u, target_w, params)  # (n, 2, G)
    count = grid.size
    left = np.concatenate([np.full((n, 2, 1), np.inf), grid_sq[..., :-1]], axis=-1)
    right = np.concatenate([grid_sq[..., 1:], np.full((n, 2, 1), np.inf)], axis=-1)
    local = (grid_sq <= left) & (grid_sq <= right)
    ranked = np.where(local, grid_sq, np.inf)
    keep = min(_NEAREST_LOCAL_MINIMA, count)
    best = np.argsort(ranked, axis=-1)[..., :keep]  # (n, 2, K)
    low = grid[np.maximum(best - 1, 0)]
    high = grid[np.minimum(best + 1, count - 1)]

    tu = target_u  # broadcasts over K
    tw = target_w
    inner_low = high - _INV_GOLDEN * (high - low)
    inner_high = low + _INV_GOLDEN * (high - low)
    f_low = _in_plane_distance_sq(inner_low, tu, tw, params)[1]
    f_high = _in_plane_distance_sq(inner_high, tu, tw, params)[1]
    for _ in range(_GOLDEN_ITERATIONS):
        keep_left = f_low < f_high
        high = np.where(keep_left, inner_high, high)
        low = np.where(keep_left, low, inner_low)
        new_point = np.where(
            keep_left, high - _INV_GOLDEN * (high - low), low + _INV_GOLDEN * (high - low)
        )
        f_new = _in_plane_distance_sq(new_point, tu, tw, params)[1]
        inner_high, inner_low = (
            np.where(keep_left, inner_low, new_point),
            np.where(keep_left, new_point, inner_high),
        )
        f_high, f_low = np.where(keep_left, f_low, f_new), np.where(keep_left, f_new, f_high)
    refined = 0.5 * (low + high)
    _, refined_sq = _in_plane_distance_sq(refined, tu, tw, params)

    # Candidates: every refined minimum and the best grid point, per q0 candidate.
    grid_best = np.argmin(grid_sq, axis=-1)  # (n, 2)
    q2_all = np.concatenate([refined, grid[grid_best][..., None]], axis=-1)  # (n, 2, K+1)
    sq_all = np.concatenate(
        [refined_sq, np.take_along_axis(grid_sq, grid_best[..., None], axis=-1)], axis=-1
    )
    sq_all = sq_all + off_plane_sq
    flat = sq_all.reshape(n, -1)
    choice = np.argmin(flat, axis=-1)
    q2 = q2_all.reshape(n, -1)[np.arange(n), choice]
    q0_chosen = q0[np.arange(n), choice // (keep + 1)]
    chosen_u = target_u[np.arange(n), choice // (keep + 1), 0]
    chosen_w = target_w[np.arange(n), choice // (keep + 1), 0]
    q1, _ = _in_plane_distance_sq(q2, chosen_u, chosen_w, params)
    q = np.stack([q0_chosen, q1, q2, params.kq * q2], axis=-1)
    distance = np.linalg.norm(forward_kinematics(q, params) - points, axis=-1)
    return q, distance


def nearest_reachable_pose(
    p: object, params: CoupledFingerParams = _DEFAULT_PARAMS
) -> tuple[np.ndarray, np.ndarray]:
    """The pose within every joint limit whose tip is nearest to ``p``.

    Where :func:`solve_ik` reaches the target, its exact pose (distance at rounding level).
    Otherwise q0 and q1 are eliminated analytically and the remaining 1D problem in q2 is
    searched on a grid and refined by golden section (see ``_nearest_flat``); tested against
    a brute-force grid over the whole joint box.

    Args:
        p: ``(..., 3)`` float, mm: target tip positions.
        params: the design.

    Returns:
        ``q (..., 4)`` float, rad (q3 = kq q2, finite, within limits) and
        ``distance (...)`` float, mm: ``|forward_kinematics(q) - p|``.

    Raises:
        ValueError / TypeError: as :func:`solve_ik`.
    """
    params = _check_params(params)
    target = as_float_array("p", p, (3,))
    result = solve_ik(target, params)
    return np.array(result.q), np.array(result.tip_error)


# --------------------------------------------------------------------------------------------
# The paper's iterative method (Eqs 14, 16-25), faithful
# --------------------------------------------------------------------------------------------


def _paper_q0(px: float, py: float) -> float:
    """Eq 17: the self-rotation joint q0 (rad), literally as printed."""
    if px >= 0.0:
        return math.atan2(py, px)
    return math.atan2(-px, py) - _HALF_PI


def _paper_phi_init(
    px: float, py: float, pz: float, q0: float, params: CoupledFingerParams
) -> float:
    """Eqs 24-25: phi_init (rad), the root's sign by the rule of Eq 23 (+ if p'x > 0, else -)."""
    ppx = px - params.l1h * math.cos(q0)
    ppy = py - params.l1h * math.sin(q0)
    ppz = pz - params.l1v
    radial = math.sqrt(ppx * ppx + ppy * ppy)
    return math.atan2(ppz, radial if ppx > 0.0 else -radial)


def _paper_iterate(
    px: float, py: float, pz: float, q0: float, phi: float, params: CoupledFingerParams
) -> tuple[float, float, float] | None:
    """One iteration at distal orientation ``phi``: (q1, q2, q3) rad, or None (|cos q2| > 1).

    Eq 19 (corrected: l3 on the x line; the wrist p3 = target minus the distal link), Eq 18
    (cos q2), Eq 8 with sin q2 >= 0, Eq 9 (q2), Eqs 22-23 (signed s), Eq 21 (beta), Eq 20
    (alpha), Eq 12 (q1 = beta - alpha), Eq 13 (q3 = phi - q1 - q2). q1, q3 are not wrapped.
    """
    reach = params.l1h + params.l4 * math.cos(phi)
    x3 = px - reach * math.cos(q0)
    y3 = py - reach * math.sin(q0)
    z3 = pz - params.l1v - params.l4 * math.sin(phi)
    cos_q2 = (x3 * x3 + y3 * y3 + z3 * z3 - params.l2**2 - params.l3**2) / (
        2.0 * params.l2 * params.l3
    )
    if not -1.0 <= cos_q2 <= 1.0:
        return None
    sin_q2 = math.sqrt(1.0 - cos_q2 * cos_q2)
    q2 = math.atan2(sin_q2, cos_q2)
    s = math.sqrt(x3 * x3 + y3 * y3)
    if not x3 > 0.0:
        s = -s
    beta = math.atan2(z3, s)
    alpha = math.atan2(params.l3 * sin_q2, params.l2 + params.l3 * cos_q2)
    q1 = beta - alpha
    return q1, q2, phi - q1 - q2


def _paper_one(
    px: float, py: float, pz: float, params: CoupledFingerParams, dphi: float, max_iterations: int
) -> tuple[bool, int, float, float, float, tuple[float, float, float] | None]:
    """The paper's loop for one target: (stop test met, N, phi_init, phi, q0, (q1, q2, q3))."""
    q0 = _paper_q0(px, py)
    phi_init = _paper_phi_init(px, py, pz, q0, params)
    phi = phi_init
    last_real = None
    for iteration in range(1, max_iterations + 1):
        if iteration > 1:
            phi += dphi
        joints = _paper_iterate(px, py, pz, q0, phi, params)
        if joints is None:
            continue  # no real elbow: a literal coding gets NaN, the stop test is false
        last_real = joints
        if joints[2] >= params.kq * joints[1]:  # Eq 14
            return True, iteration, phi_init, phi, q0, joints
    return False, max_iterations, phi_init, phi, q0, last_real


def _unwrapped_note(q1: float, q3: float, epsilon: float) -> str:
    """Why the paper's unwrapped q1 or q3 (rad) left (-pi, pi], or "" if neither did."""
    if not -math.pi < q1 <= math.pi:
        return (
            f"q1 = {_deg(q1)} deg is outside (-180, 180]: an atan2 branch cut in Eq 21 (beta "
            f"jumps by 360 deg) met the stop test on a false branch; epsilon = {_mm(epsilon)}"
        )
    if not -math.pi < q3 <= math.pi:
        return (
            f"q3 = {_deg(q3)} deg is outside (-180, 180]: the stop test was met only after phi "
            f"went a full turn; epsilon = {_mm(epsilon)}"
        )
    return ""


def solve_ik_paper(
    p: object,
    params: CoupledFingerParams = _DEFAULT_PARAMS,
    dphi: float = 0.01,
    max_iterations: int = 1000,
) -> PaperIKResult:
    """The paper's iterative inverse kinematics (Section IV, Eqs 14 and 16-25), faithfully.

    q0 by Eq 17; p' by Eq 25; phi_init by Eq 24 with the negative root when p'x <= 0 (the sign
    rule of Eq 23). Iteration k = 1, 2, ... at phi_k = phi_init + (k - 1) dphi: the wrist by
    Eq 19 (corrected: the printed x line has l2 where l3 is meant), cos q2 by Eq 18,
    sin q2 >= 0 (Eq 8), q2 by Eq 9, s by Eqs 22-23, beta by Eq 21, alpha by Eq 20,
    q1 = beta - alpha (Eq 12), q3 = phi - q1 - q2 (Eq 13); stop at the first k with
    q3 >= kq q2 (Eq 14). N = k counts phi_init as iteration 1 (this reproduces Table II's
    counts). q1 and q3 are not wrapped, as in the paper: an atan2 branch cut in Eq 21 can then
    meet the stop test on a false branch; that is measured, not hidden.

    Where Eq 18 gives |cos q2| > 1 (no real elbow for that phi), a literal coding computes NaN,
    for which the stop test is false, so the method steps on; this implementation does exactly
    that without creating the NaN. After ``max_iterations`` iterations it stops with
    ``not_converged``.

    Status ok only when the stop test was met and the coupled pose (q0, q1, q2, kq q2) lies
    within every limit (as reported: unwrapped); otherwise outside_joint_limits (stop test met)
    or not_converged, with ``q`` the nearest reachable pose. Targets are looped over in Python
    (this is the reference, not the fast path).

    Args:
        p: ``(..., 3)`` float, mm: target tip positions.
        params: the design (:meth:`CoupledFingerParams.table_ii` reproduces Table II).
        dphi: step of phi, rad, > 0 (the paper uses 0.01).
        max_iterations: iterations allowed, >= 1.

    Returns:
        :class:`PaperIKResult` with batch shape ``(...)``.

    Raises:
        ValueError: bad shape or non-finite ``p``; ``dphi`` not > 0; ``max_iterations`` < 1.
        TypeError: non-numeric ``p``, non-integer ``max_iterations``, wrong ``params`` type.
    """
    params = _check_params(params)
    target = as_float_array("p", p, (3,))
    require_positive("dphi", dphi)
    dphi = float(dphi)
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)):
        raise TypeError(f"max_iterations must be an int; got {max_iterations!r}")
    if max_iterations < 1:
        raise ValueError(f"max_iterations must be >= 1; got {max_iterations!r}")
    max_iterations = int(max_iterations)

    batch_shape = target.shape[:-1]
    points = target.reshape(-1, 3)
    n = points.shape[0]
    q = np.empty((n, 4))
    q_paper = np.full((n, 4), np.nan)
    phi_init = np.empty(n)
    phi = np.empty(n)
    epsilon = np.full(n, np.nan)
    ok = np.zeros(n, dtype=bool)
    status = np.empty(n, dtype=_STATUS_DTYPE)
    reason = np.empty(n, dtype=object)
    iterations = np.empty(n, dtype=np.int64)
    failed: list[int] = []
    for index in range(n):
        px, py, pz = (float(v) for v in points[index])
        met, count, start, last_phi, q0, joints = _paper_one(
            px, py, pz, params, dphi, max_iterations
        )
        phi_init[index] = start
        phi[index] = last_phi
        iterations[index] = count
        q_paper[index, 0] = q0
        if joints is not None:
            q1, q2, q3 = joints
            q_paper[index, 1:] = joints
            epsilon[index] = math.dist(
                _fk_scalar(q0, q1, q2, q3, params), _fk_scalar(q0, q1, q2, params.kq * q2, params)
            )  # Eq 26
        if met:
            q1, q2, q3 = joints  # type: ignore[misc]
            violations = _limit_violations(q0, q1, q2, params)
            note = _unwrapped_note(q1, q3, float(epsilon[index]))
            if not violations:
                ok[index] = True
                status[index] = Status.OK.value
                q[index] = (q0, q1, q2, params.kq * q2)
                reason[index] = (
                    f"stop test q3 >= kq q2 (Eq 14) met after {count} iterations; "
                    f"epsilon = {epsilon[index]:.3f} mm" + (f"; {note}" if note else "")
                )
                continue
            status[index] = Status.OUTSIDE_JOINT_LIMITS.value
            reason[index] = (
                f"stop test met after {count} iterations, but "
                + "; ".join(violations)
                + (f" ({note})" if note else "")
            )
        else:
            status[index] = Status.NOT_CONVERGED.value
            reason[index] = (
                f"the stop test q3 >= kq q2 (Eq 14) was not met in {max_iterations} iterations "
                f"(phi from {_deg(start)} to {_deg(last_phi)} deg)"
                + (
                    ""
                    if joints is not None
                    else "; Eq 18 had no real elbow (|cos q2| > 1) at any iteration"
                )
            )
        failed.append(index)
    if failed:
        nearest = _solve_ik_batch(points[failed], params)  # exact where reachable
        for row, index in enumerate(failed):
            q[index] = nearest.q[row]
            reason[index] = (
                f"{reason[index]}; showing the nearest reachable pose, "
                f"{_mm(float(nearest.tip_error[row]))} away"
            )
    tip_error = np.linalg.norm(forward_kinematics(q, params) - points, axis=-1)
    return PaperIKResult(
        target=_frozen(target),
        q=_frozen(q.reshape(*batch_shape, 4)),
        ok=_frozen(ok.reshape(batch_shape)),
        status=_frozen(status.reshape(batch_shape)),
        reason=_frozen(reason.astype(str).reshape(batch_shape)),
        tip_error=_frozen(tip_error.reshape(batch_shape)),
        iterations=_frozen(iterations.reshape(batch_shape)),
        q_paper=_frozen(q_paper.reshape(*batch_shape, 4)),
        phi_init=_frozen(phi_init.reshape(batch_shape)),
        phi=_frozen(phi.reshape(batch_shape)),
        epsilon=_frozen(epsilon.reshape(batch_shape)),
    )


# --------------------------------------------------------------------------------------------
# Workspace
# --------------------------------------------------------------------------------------------


def sample_workspace(
    params: CoupledFingerParams = _DEFAULT_PARAMS, n: int = 4000, seed: int | None = 0
) -> np.ndarray:
    """Tip positions of random poses within every joint limit, for drawing the workspace.

    Joint values are drawn uniformly in the box q0_limits x q1_limits x q2_range (q3 = kq q2)
    with ``numpy.random.default_rng(seed)`` and mapped through :func:`forward_kinematics`.

    Args:
        params: the design.
        n: number of points, >= 1.
        seed: seed of the generator (``None``: fresh entropy).

    Returns:
        ``(n, 3)`` float, mm.

    Raises:
        ValueError: ``n`` < 1.  TypeError: ``n`` not an int, or a bad ``params``.
    """
    params = _check_params(params)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"n must be an int; got {n!r}")
    if n < 1:
        raise ValueError(f"n must be >= 1; got {n!r}")
    rng = np.random.default_rng(seed)
    q012 = rng.uniform(
        low=[params.q0_limits[0], params.q1_limits[0], params.q2_range[0]],
        high=[params.q0_limits[1], params.q1_limits[1], params.q2_range[1]],
        size=(int(n), 3),
    )
    return forward_kinematics(coupled_joint_vector(q012, params), params)

"""Design explorer for the Hamon spatial finger: measures of a design, sweeps, suggestions.

A *design* is a :class:`kinematics.spherical_finger_params.SphericalFingerParams`; every field can
be swept or searched, the assumption fields included (``lever_angle``, ``rocker_angle``, ``q3``,
``q4``, ``delta7``, ``k1..k4``; the string fields ``rssr_assembly``, ``five_bar_assembly`` and
``p8_side`` as categorical sweep values). Units mm, rad, N, as everywhere in the core.

Measures (larger is better for all but ``distal_ratio``; ``kinematics/README.md``, section
"Design explorer: measures, sweeps, suggestions", has the formulas)::

    stable_share(params, theta1=None, theta7=None, n=41) -> float   share of Figure 11's slice
    home_margin(params, q=None) -> float                            min_i f_i / f10 at q (home)
    distal_ratio(params, q=None) -> DistalRatio                     (rho, bound): Eq 8's band
    grasp_score(params, objects, hand=None, **close) -> float       share of objects held

    design_sweep(params, x_field, x_values, y_field, y_values, measure, ...) -> DesignSweep
    suggest_design(params, fields, measure="home_margin", target=0.05, q=None, ...)
        -> DesignSuggestion

Error channels (``kinematics/README.md``): a caller's mistake (unknown field or measure,
non-finite or empty range, a categorical value that is not one of the field's choices, bad
options) raises ``ValueError`` naming the value and the rule; an *invalid design* met during a
sweep or a search (a ``SphericalFingerParams`` that refuses to be built: its loops cannot close
at home, a contact off its link, ...) is a cell with ``ok`` False and the construction's message
as its reason, never an exception. A measure that is not available at a valid design (the pose
of ``home_margin`` is near singular, say) is likewise ``ok`` False with the reason.

Editing lengths: with ``follow_contacts=True`` (the default of the sweep and the search) a contact
position k_i follows its link in proportion (k1, k2 follow l1; k3 follows l2; k4 follows l3:
k_new = k_old l_new / l_old) unless k_i is itself one of the fields being changed, so that Table
1's mid-link contacts stay at mid-link (``SphericalFingerParams.table_1``'s rule, generalised to
any ratio). The followers are listed among a suggestion's changes. ``follow_contacts=False``
keeps every k_i in millimetres (``dataclasses.replace``).

Only :func:`suggest_design` uses scipy (``scipy.optimize``, imported when it runs).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from kinematics._validation import as_finite_scalar, as_float_array
from kinematics.figures import default_grid
from kinematics.spherical_finger_model import (
    ACTUATOR_DEAD_CENTRE_LIMIT,
    CONDITION_LIMIT,
    FORCE_AMPLIFICATION_LIMIT,
    TRANSMISSION_ANGLE_LIMIT,
    FingerModel,
    finger_model,
)
from kinematics.spherical_finger_params import ASSEMBLY_MODES, P8_SIDES, SphericalFingerParams
from kinematics.status import Status

# --------------------------------------------------------------------------------------------
# Fields
# --------------------------------------------------------------------------------------------

#: the measures :func:`design_sweep` evaluates, by name.
MEASURES: tuple[str, ...] = ("stable_share", "home_margin", "distal_ratio", "grasp_score")
#: the measures :func:`suggest_design` can reach a target of (value >= target). ``distal_ratio``
#: is not one: it has a band, not a direction (0 < rho < bound is implied by a positive
#: ``home_margin``, which is what to ask for).
SUGGEST_MEASURES: tuple[str, ...] = ("stable_share", "home_margin", "grasp_score")

#: the sweep's status when it ran to the end / was stopped by its cancel flag.
SWEEP_OK = Status.OK.value
CANCELLED = "cancelled"

_LENGTHS = ("l1", "l2", "l3", "a0", "a1", "a2", "b1", "b2", "c0", "c1", "c2")
#: contact position -> the link it lies on (k_i in [0, link]).
CONTACT_LINKS: dict[str, str] = {"k1": "l1", "k2": "l1", "k3": "l2", "k4": "l3"}
#: contact offset along the joint axis -> the phalanx it belongs to.
_OFFSET_LINKS = {"q3": "l2", "q4": "l3"}
_ANGLES_OPEN_HALF_TURN = ("delta7", "alpha", "eta")  # each must lie in (0, pi)
_FREE_ANGLES = ("lever_angle", "rocker_angle")
#: the categorical fields and their choices.
CATEGORICAL_FIELDS: dict[str, tuple[str, ...]] = {
    "rssr_assembly": ASSEMBLY_MODES,
    "five_bar_assembly": ASSEMBLY_MODES,
    "p8_side": P8_SIDES,
}
#: field -> kind: "length" (mm, > 0), "contact" (mm, on its link), "offset" (mm, along the joint
#: axis), "angle" (rad), "category" (one of the choices).
FIELD_KINDS: dict[str, str] = {
    **{name: "length" for name in _LENGTHS},
    **{name: "contact" for name in CONTACT_LINKS},
    **{name: "offset" for name in _OFFSET_LINKS},
    **{name: "angle" for name in (*_ANGLES_OPEN_HALF_TURN, *_FREE_ANGLES)},
    **{name: "category" for name in CATEGORICAL_FIELDS},
}
#: the relative half-width of the default search range of a field with a non-zero value.
RELATIVE_RANGE = 0.5
#: where a field's value is 0 (q3, q4, rocker_angle by default, or a k_i at the end of its link)
#: a relative change means nothing: the range is +- this reference, which is also the scale of
#: its change (documented in the README's table).
_ZERO_REFERENCE = {"rocker_angle": math.pi / 4.0, "lever_angle": math.pi / 4.0}
#: keep an open-interval angle this far (rad) inside (0, pi) in a default range.
_ANGLE_EDGE = 1.0e-3


def _check_params(params: object) -> SphericalFingerParams:
    if not isinstance(params, SphericalFingerParams):
        raise TypeError(f"params must be a SphericalFingerParams; got {type(params).__name__}")
    return params


def _check_field(name: object, *, numeric: bool = False, what: str = "field") -> str:
    if not isinstance(name, str) or name not in FIELD_KINDS:
        raise ValueError(
            f"{what} must be a field of SphericalFingerParams, one of {tuple(FIELD_KINDS)}; "
            f"got {name!r}"
        )
    if numeric and FIELD_KINDS[name] == "category":
        raise ValueError(
            f"{what} {name!r} is categorical (one of {CATEGORICAL_FIELDS[name]}): it can be "
            "swept (design_sweep with those values) but not searched by suggest_design"
        )
    return name


def _zero_reference(params: SphericalFingerParams, name: str) -> float:
    """The scale of a change of a field whose value is 0 (mm or rad)."""
    if name in CONTACT_LINKS:
        return 0.5 * getattr(params, CONTACT_LINKS[name])
    if name in _OFFSET_LINKS:
        return 0.5 * getattr(params, _OFFSET_LINKS[name])
    return _ZERO_REFERENCE.get(name, 1.0)


def field_scale(params: SphericalFingerParams, name: str) -> float:
    """The scale of a change of ``name`` (mm or rad): the field's value, or where it is 0 the
    reference of :func:`field_range`. A suggestion's distance is the Euclidean norm of the
    changes divided by their scales (the relative changes)."""
    _check_params(params)
    _check_field(name, numeric=True)
    value = float(getattr(params, name))
    return abs(value) if abs(value) > 1e-12 else _zero_reference(params, name)


def field_range(params: SphericalFingerParams, name: str) -> tuple[float, float]:
    """The default search range of ``name`` around ``params``' value (mm or rad).

    * lengths l1..c2: value +- 50 % (> 0);
    * contacts k1..k4: value +- 50 %, within [0, the link's length] (a k_i at 0: [0, link/2]);
    * offsets q3, q4: value +- 50 %, or +- half the phalanx (l2/2, l3/2) where the value is 0;
    * delta7, alpha, eta: value +- 50 %, within (0, pi) (1e-3 rad kept from each end);
    * lever_angle, rocker_angle: value +- 50 %, or +- pi/4 (45 deg) where the value is 0.

    The bounds are where the search looks; whether a design inside them is valid (its loops
    close at home, alpha + eta < pi, ...) is decided by ``SphericalFingerParams`` itself.
    """
    _check_params(params)
    _check_field(name, numeric=True)
    value = float(getattr(params, name))
    half = RELATIVE_RANGE * abs(value) if abs(value) > 1e-12 else _zero_reference(params, name)
    low, high = value - half, value + half
    kind = FIELD_KINDS[name]
    if kind == "contact":
        link = float(getattr(params, CONTACT_LINKS[name]))
        low, high = max(low, 0.0), min(high, link)
        if abs(value) <= 1e-12:
            low, high = 0.0, 0.5 * link
    elif name in _ANGLES_OPEN_HALF_TURN:
        low, high = max(low, _ANGLE_EDGE), min(high, math.pi - _ANGLE_EDGE)
    return (float(low), float(high))


def design_with(
    params: SphericalFingerParams, changes: Mapping[str, Any], *, follow_contacts: bool = True
) -> SphericalFingerParams:
    """``params`` with ``changes`` applied and validated (a new ``SphericalFingerParams``).

    With ``follow_contacts`` a contact k_i whose link (l1 for k1, k2; l2 for k3; l3 for k4) is
    changed and which is not itself in ``changes`` keeps its ratio to the link.

    Raises:
        ValueError: an unknown field, or the design is invalid (the construction's message).
    """
    _check_params(params)
    values = dict(changes)
    for name in values:
        _check_field(name)
    if follow_contacts:
        for contact, link in CONTACT_LINKS.items():
            if contact not in values and link in values:
                old = float(getattr(params, link))
                values[contact] = float(getattr(params, contact)) * float(values[link]) / old
    return replace(params, **values)


def _changed_fields(old: SphericalFingerParams, new: SphericalFingerParams) -> dict:
    return {
        f.name: (getattr(old, f.name), getattr(new, f.name))
        for f in fields(SphericalFingerParams)
        if getattr(old, f.name) != getattr(new, f.name)
    }


# --------------------------------------------------------------------------------------------
# Measures
# --------------------------------------------------------------------------------------------


def _default_q(model: FingerModel, q: object) -> np.ndarray:
    return np.array(model.home) if q is None else as_float_array("q", q, (4,))


def stable_share(
    params: SphericalFingerParams,
    theta1: float | None = None,
    theta7: float | None = None,
    n: int = 41,
) -> float:
    """Share of Figure 11's theta2 x theta6 slice where every f_i > 0 (a stable grasp).

    The slice is :func:`kinematics.figures.default_grid` (theta2 over (-pi, 0) less 0.01 rad at
    each end, theta6 over the design's home +- pi/2; n x n points) at theta1, theta7 (rad,
    absolute; default: the design's home, Eqs 1 and 4); the share is
    count(ok and f1..f4 > 0) / n^2 of ``stability_map`` (poses that are not ok, i.e. singular,
    near singular or not assembling, count as unstable). In [0, 1].

    Raises:
        ValueError: n < 2 or not an integer; non-finite theta1/theta7.
    """
    _check_params(params)
    n = _check_n(n)
    model = finger_model(params)
    theta2s, theta6s = default_grid(params, n)
    smap = model.stability_map(theta2s, theta6s, theta1=theta1, theta7=theta7)
    return float(np.count_nonzero(smap.stable)) / float(n * n)


def _check_n(n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or int(n) < 2:
        raise ValueError(f"n (grid points per axis) must be an integer >= 2; got {n!r}")
    return int(n)


def _home_margin(params: SphericalFingerParams, q: object) -> tuple[Any, Any, Any, Any]:
    """(margin, forces, status, reason) at q: min_i f_i / f10 (f10 = 1 N), 0 where not ok."""
    model = finger_model(params)
    forces = model.contact_forces(_default_q(model, q), 1.0)
    margin = np.where(forces.ok, np.min(forces.f, axis=-1), 0.0)
    return margin, forces.f, forces.status, forces.reason


def home_margin(params: SphericalFingerParams, q: object = None) -> float | np.ndarray:
    """min_i f_i / f10 at ``q`` (``(4,)`` or ``(..., 4)`` rad; default the design's home).

    f = J^{-T} tau of ``contact_forces`` (Eq 5, corrected; f is linear in f10, so the ratio does
    not depend on it). > 0: every phalanx pushes on the object (stable); < 0: at least one would
    let go. Where the pose is not ok (singular, near singular, not assembling) the forces are
    withheld and the margin is 0.0 (not stable; :func:`evaluate_design` says why).
    """
    _check_params(params)
    margin = _home_margin(params, q)[0]
    return float(margin) if np.ndim(margin) == 0 else margin


@dataclass(frozen=True, eq=False)
class DistalRatio:
    """The distal four-bar's ratio and the band where f3 and f4 share a sign (shapes ``(...)``).

    Unpacks as ``rho, bound = distal_ratio(params)``.

    Attributes:
        rho: (dpsi5/dtheta7) / (dpsi5/dtheta6), psi5 the rocker angle (unit-free); 0 where not
            defined.
        bound: k4 / J43 (inf where J43 = 0).
        j43: J43 = k4 - l2 cos(delta7 + theta7), mm (Eq 8).
        same_sign: rho (k4 - rho J43) > 0, i.e. f3 f4 > 0 wherever tau6 != 0; for J43 > 0 (every
            theta7 with l2 cos(delta7 + theta7) < k4, home among them) this is 0 < rho < bound.
        status, reason: the geometry's (``ok`` or ``near_singular``: rho is defined; otherwise
            the loops do not close or sit at an exact singularity and rho is 0).
    """

    rho: Any
    bound: Any
    j43: Any
    same_sign: Any
    status: Any
    reason: Any

    def __iter__(self):
        yield self.rho
        yield self.bound

    @property
    def defined(self) -> Any:
        """Where rho is defined (status ok or near_singular)."""
        return np.isin(self.status, (Status.OK.value, Status.NEAR_SINGULAR.value))


def distal_ratio(params: SphericalFingerParams, q: object = None) -> DistalRatio:
    """rho = (dpsi5/dtheta7)/(dpsi5/dtheta6) and its bound k4/J43 at ``q`` (default home).

    Why it decides (``kinematics/README.md``, "Figure 11 ... which region is stable"): theta6
    and theta7 reach the actuator only through the rocker angle psi5, so tau7 = rho tau6; J's
    columns 6 and 7 hold only S3 and S4 (J33 = k3, J34 = 0, J43 = k4 - l2 cos(delta7 + theta7)
    by Eq 8, J44 = k4), hence

        f4 = rho tau6 / k4,   f3 = tau6 (k4 - rho J43) / (k3 k4),
        f3 f4 = rho (k4 - rho J43) tau6^2 / (k3 k4^2),

    and f3 f4 > 0 iff 0 < rho < k4 / J43 (for J43 > 0; at the home theta7 = pi - delta7 the
    bound is k4 / (k4 + l2) = 0.317 for Table 1, whose rho at home is 0.5227).

    rho is computed from the motion of P7 on the rocker (P5 fixed by theta2): dP7/dtheta_j =
    (dpsi5/dtheta_j) v x (P5 -> P7) for j = 6, 7, so rho = (J7 . J6) / (J6 . J6) with J6, J7 the
    exact (complex-step) columns of :meth:`FingerModel.point_motion`. Vectorised over q.
    """
    _check_params(params)
    model = finger_model(params)
    q = _default_q(model, q)
    motion = model.point_motion(q, ("P7",))
    jac = motion.jacobians[..., 0, :, :]  # (..., 3, 4)
    j6, j7 = jac[..., :, 2], jac[..., :, 3]
    norm6 = np.sum(j6 * j6, axis=-1)
    status = np.asarray(motion.status).astype(object)
    reason = np.asarray(motion.reason).astype(object)
    defined = np.isin(status, (Status.OK.value, Status.NEAR_SINGULAR.value))
    flat = defined & ~(norm6 > 1e-300)
    if np.any(flat):
        status = np.where(flat, Status.SINGULAR.value, status)
        reason = np.where(flat, "dpsi5/dtheta6 = 0: the rocker does not follow theta6", reason)
        defined = defined & ~flat
    rho = np.where(defined, np.sum(j6 * j7, axis=-1) / np.where(defined, norm6, 1.0), 0.0)
    p = params
    j43 = p.k4 - p.l2 * np.cos(p.delta7 + q[..., 3])
    with np.errstate(divide="ignore"):
        bound = np.where(j43 != 0.0, p.k4 / np.where(j43 != 0.0, j43, 1.0), np.inf)
    same = defined & (rho * (p.k4 - rho * j43) > 0.0)
    if np.ndim(rho) == 0:
        return DistalRatio(
            float(rho), float(bound), float(j43), bool(same), str(status), str(reason)
        )
    return DistalRatio(
        rho, bound, j43, same, np.asarray(status, dtype=str), np.asarray(reason, dtype=str)
    )


def _grasp_cases(objects: object) -> list[tuple[Any, dict[str, Any]]]:
    """(object, close_hand options of that object) for every item: an object, a pair
    (object, start) with start a preset name or a (3, 4) posture, a mapping
    {"object": obj, **close_hand options}, or a ``kinematics.grasp.GraspCase`` (its object,
    start and f10)."""
    if isinstance(objects, (str, bytes)) or not isinstance(objects, Sequence):
        raise ValueError(f"objects must be a sequence of objects to grasp; got {objects!r}")
    cases = []
    for i, item in enumerate(objects):
        if isinstance(item, Mapping):
            if "object" not in item:
                raise ValueError(f"objects[{i}] is a mapping without an 'object' key: {item!r}")
            cases.append((item["object"], {k: v for k, v in item.items() if k != "object"}))
        elif hasattr(item, "obj") and hasattr(item, "start") and hasattr(item, "f10"):
            cases.append((item.obj, {"start": item.start, "f10": item.f10}))
        elif isinstance(item, tuple) and len(item) == 2:
            cases.append((item[0], {"start": item[1]}))
        else:
            cases.append((item, {}))
    if not cases:
        raise ValueError("objects must hold at least one object to grasp; got none")
    return cases


def grasp_score(
    params: SphericalFingerParams,
    objects: Sequence[Any],
    hand: Any = None,
    **close_options: Any,
) -> float:
    """Share of ``objects`` the hand holds: ``kinematics.grasp.close_hand(obj, hand).held``
    (the Ferrari-Canny epsilon > 0 after the three fingers closed on it, and the closing
    physically valid) with every finger of the hand built to ``params``.

    Args:
        params: the finger design.
        objects: >= 1 items, each a ``kinematics.grasp`` object, a pair ``(object, start)``
            (start: a preset name of ``kinematics.hand.GRASP_NAMES`` or a (3, 4) posture, rad),
            a mapping ``{"object": obj, **close_hand options}``, or a
            ``kinematics.grasp.GraspCase`` (e.g. ``GRASP_CASES.values()``: object, start, f10).
        hand: a ``kinematics.hand.HandParams`` whose placement and stops are used (default
            ``HandParams()``); its ``finger`` is replaced by ``params``.
        close_options: passed to every ``close_hand`` call (springs, f10, mu, steps, start);
            an item's own options take precedence.

    Raises:
        ValueError: no objects; the hand does not accept this finger (its joint box does not
            assemble, ...); ``close_hand``'s own errors (an object that intersects the palm or
            the fingers' start pose).
    """
    _check_params(params)
    cases = _grasp_cases(objects)
    from kinematics import grasp  # lazy: the grasp closing is a module of its own (issue 8)
    from kinematics.hand import HandParams

    base = HandParams() if hand is None else hand
    if not isinstance(base, HandParams):
        raise TypeError(f"hand must be a HandParams or None; got {type(base).__name__}")
    fitted = replace(base, finger=params)
    held = [
        bool(grasp.close_hand(obj, hand=fitted, **{**close_options, **own}).held)
        for obj, own in cases
    ]
    return float(sum(held)) / float(len(held))


# --------------------------------------------------------------------------------------------
# One design, one measure
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DesignMeasure:
    """A measure at one design: ``value`` (0.0 where not ok), ``ok``, ``reason`` ("" when ok);
    for ``distal_ratio`` also ``bound`` (k4 / J43), else None."""

    measure: str
    value: float
    ok: bool
    reason: str
    bound: float | None = None


_OPTIONS = {
    "stable_share": ("theta1", "theta7", "n"),
    "home_margin": ("q",),
    "distal_ratio": ("q",),
    "grasp_score": ("objects", "hand", "springs", "f10", "mu", "steps", "start"),
}


def _check_measure(measure: object, allowed: Sequence[str] = MEASURES) -> str:
    if not isinstance(measure, str) or measure not in allowed:
        raise ValueError(f"measure must be one of {tuple(allowed)}; got {measure!r}")
    return measure


def _check_options(measure: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a measure's options once (so that a bad option raises instead of filling a
    sweep with invalid cells)."""
    unknown = sorted(set(options) - set(_OPTIONS[measure]))
    if unknown:
        raise ValueError(
            f"unknown option(s) {unknown} for measure {measure!r}; it takes {_OPTIONS[measure]}"
        )
    checked = dict(options)
    if measure == "stable_share":
        checked["n"] = _check_n(options.get("n", 41))
        for name in ("theta1", "theta7"):
            if options.get(name) is not None:
                checked[name] = as_finite_scalar(name, options[name])
    elif measure in ("home_margin", "distal_ratio"):
        if options.get("q") is not None:
            checked["q"] = as_float_array("q", options["q"], (4,))
            if checked["q"].shape != (4,):
                raise ValueError(f"q must have shape (4,); got {checked['q'].shape}")
    elif measure == "grasp_score":
        if "objects" not in options:
            raise ValueError("measure 'grasp_score' needs objects=[...] (at least one object)")
        _grasp_cases(options["objects"])
        checked["objects"] = tuple(options["objects"])
    return checked


def _evaluate(params: SphericalFingerParams, measure: str, options: Mapping[str, Any]):
    """DesignMeasure of a valid design (options already checked)."""
    if measure == "stable_share":
        value = stable_share(
            params, options.get("theta1"), options.get("theta7"), options.get("n", 41)
        )
        return DesignMeasure(measure, value, True, "")
    if measure == "home_margin":
        margin, _, status, reason = _home_margin(params, options.get("q"))
        if str(status) != Status.OK.value:
            where = "home" if options.get("q") is None else "q"
            return DesignMeasure(measure, 0.0, False, f"the pose ({where}) is {status}: {reason}")
        return DesignMeasure(measure, float(margin), True, "")
    if measure == "distal_ratio":
        r = distal_ratio(params, options.get("q"))
        if r.status not in (Status.OK.value, Status.NEAR_SINGULAR.value):
            return DesignMeasure(measure, 0.0, False, f"rho is not defined: {r.reason}", r.bound)
        return DesignMeasure(measure, r.rho, True, "", r.bound)
    close = {k: v for k, v in options.items() if k not in ("objects", "hand")}
    try:
        value = grasp_score(params, options["objects"], options.get("hand"), **close)
    except ValueError as error:
        return DesignMeasure(measure, 0.0, False, f"the grasp cannot be evaluated: {error}")
    return DesignMeasure(measure, value, True, "")


def evaluate_design(
    params: SphericalFingerParams, measure: str = "stable_share", **options: Any
) -> DesignMeasure:
    """One measure of one design, with the reason where it is not available.

    Options: stable_share: theta1, theta7, n; home_margin, distal_ratio: q; grasp_score:
    objects (required), hand, springs, f10, mu, steps.
    """
    _check_params(params)
    measure = _check_measure(measure)
    return _evaluate(params, measure, _check_options(measure, options))


# --------------------------------------------------------------------------------------------
# Sweeps
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DesignSweep:
    """A measure over a grid of designs: two fields of ``params`` swept, the others kept.

    Attributes:
        params: the design swept around.  measure: its name.  options: the measure's options.
        x_field, x_values ``(nx,)``; y_field, y_values ``(ny,)``: the fields and their values
            (float arrays, or str arrays for a categorical field).
        values: ``(ny, nx)`` float, the measure (0.0 where not ok).  ok: ``(ny, nx)`` bool:
            False where the design is invalid, where the measure is not available, and where
            the cell was not evaluated (cancelled).  reasons: ``(ny, nx)`` str ("" where ok).
        bound: ``(ny, nx)`` float, k4 / J43 of each cell for ``distal_ratio`` (else None).
        follow_contacts: whether the k_i followed their links.
        done, total: cells evaluated, cells of the grid.
        status: "ok" or "cancelled".  reason: "" or how far it got.
    """

    params: SphericalFingerParams
    measure: str
    options: dict[str, Any]
    x_field: str
    x_values: np.ndarray
    y_field: str
    y_values: np.ndarray
    values: np.ndarray
    ok: np.ndarray
    reasons: np.ndarray
    bound: np.ndarray | None
    follow_contacts: bool
    done: int
    total: int
    status: str
    reason: str

    @property
    def cancelled(self) -> bool:
        return self.status == CANCELLED

    def design(self, iy: int, ix: int) -> SphericalFingerParams:
        """The design of cell (iy, ix). Raises ``ValueError`` where it is invalid."""
        return design_with(
            self.params,
            {self.x_field: _native(self.x_values[ix]), self.y_field: _native(self.y_values[iy])},
            follow_contacts=self.follow_contacts,
        )

    def best(self) -> tuple[int, int] | None:
        """(iy, ix) of the best ok cell (largest value; for ``distal_ratio`` the one deepest
        inside its band, min(rho, bound - rho) / bound largest), or None if no cell is ok."""
        if not np.any(self.ok):
            return None
        score = np.array(self.values, dtype=float)
        if self.measure == "distal_ratio" and self.bound is not None:
            with np.errstate(invalid="ignore", divide="ignore"):
                score = np.minimum(score, self.bound - score) / np.abs(self.bound)
            score = np.where(np.isfinite(score), score, -np.inf)
        score = np.where(self.ok, score, -np.inf)
        iy, ix = np.unravel_index(int(np.argmax(score)), score.shape)
        return int(iy), int(ix)


def _native(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def _sweep_values(name: str, values: object, axis: str) -> np.ndarray:
    """The values of a swept field as a 1-D array; raises on a caller's mistake."""
    if FIELD_KINDS[name] == "category":
        raw = list(values) if not isinstance(values, str) else [values]
        choices = CATEGORICAL_FIELDS[name]
        for i, v in enumerate(raw):
            if v not in choices:
                raise ValueError(f"{axis}[{i}] = {v!r}: {name} must be one of {choices}")
        array = np.array(raw, dtype=str)
    else:
        try:
            array = np.asarray(values, dtype=float)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{axis} for {name} must be numbers; got {values!r}") from error
        if array.ndim != 1:
            raise ValueError(f"{axis} must be 1-D; got shape {array.shape}")
        bad = np.flatnonzero(~np.isfinite(array))
        if bad.size:
            raise ValueError(f"{axis} must be finite; entry {int(bad[0])} is {array[bad[0]]!r}")
    if array.size == 0:
        raise ValueError(f"{axis} must hold at least one value for {name}; got none")
    array.setflags(write=False)
    return array


def _cancel_check(cancel: object) -> Callable[[], bool]:
    if cancel is None:
        return lambda: False
    if isinstance(cancel, threading.Event) or hasattr(cancel, "is_set"):
        return cancel.is_set  # type: ignore[union-attr]
    if callable(cancel):
        return lambda: bool(cancel())
    raise TypeError(
        f"cancel must be a threading.Event, a callable returning bool, or None; got {cancel!r}"
    )


def _check_progress(progress: object) -> Callable[[int, int], Any] | None:
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable (done, total) or None; got {progress!r}")
    return progress  # type: ignore[return-value]


def design_sweep(
    params: SphericalFingerParams,
    x_field: str,
    x_values: object,
    y_field: str,
    y_values: object,
    measure: str = "stable_share",
    *,
    progress: Callable[[int, int], Any] | None = None,
    cancel: Any = None,
    follow_contacts: bool = True,
    **options: Any,
) -> DesignSweep:
    """Evaluate ``measure`` on the designs ``params`` with (x_field, y_field) set to every pair
    of ``x_values`` x ``y_values``: ``values[iy, ix]``.

    Each cell's design is built once (``SphericalFingerParams`` validation, then one
    ``finger_model``) and its measure evaluated once: for ``stable_share`` one vectorised
    ``stability_map`` of the n x n slice, for ``home_margin`` one ``contact_forces`` call. The
    design loop is Python (designs differ in their constants). An invalid design is a cell with
    ``ok`` False and the construction's message as its reason.

    Args:
        params: the design swept around.  x_field, y_field: two different fields (any field of
            ``SphericalFingerParams``; a categorical one takes its choices as values).
        x_values, y_values: 1-D, finite (or the field's choices).
        measure: one of :data:`MEASURES`.
        progress: called as ``progress(done, total)`` after every cell (in this thread).
        cancel: a ``threading.Event`` or a callable returning True to stop; checked between
            cells. A cancelled sweep returns what it has, status "cancelled", the cells not
            evaluated ``ok`` False.
        follow_contacts: k_i follow their links (module docstring).
        options: the measure's (:func:`evaluate_design`).

    Raises:
        ValueError: unknown field or measure, the same field twice, empty or non-finite values,
            an unknown categorical value, bad options.  TypeError: params, progress or cancel of
            the wrong type.
    """
    _check_params(params)
    x_field = _check_field(x_field, what="x_field")
    y_field = _check_field(y_field, what="y_field")
    if x_field == y_field:
        raise ValueError(f"x_field and y_field must differ; both are {x_field!r}")
    xs = _sweep_values(x_field, x_values, "x_values")
    ys = _sweep_values(y_field, y_values, "y_values")
    measure = _check_measure(measure)
    checked = _check_options(measure, options)
    progress = _check_progress(progress)
    stop = _cancel_check(cancel)

    shape = (ys.size, xs.size)
    total = ys.size * xs.size
    values = np.zeros(shape)
    ok = np.zeros(shape, dtype=bool)
    reasons = np.full(shape, "not evaluated: the sweep was cancelled", dtype=object)
    bound = np.zeros(shape) if measure == "distal_ratio" else None
    done = 0
    status, why = SWEEP_OK, ""
    for iy in range(ys.size):
        for ix in range(xs.size):
            if stop():
                status = CANCELLED
                why = f"cancelled after {done} of {total} cells"
                break
            changes = {x_field: _native(xs[ix]), y_field: _native(ys[iy])}
            try:
                design = design_with(params, changes, follow_contacts=follow_contacts)
            except ValueError as error:
                reasons[iy, ix] = f"invalid design: {error}"
            else:
                result = _evaluate(design, measure, checked)
                values[iy, ix], ok[iy, ix], reasons[iy, ix] = result.value, result.ok, result.reason
                if bound is not None and result.bound is not None:
                    bound[iy, ix] = result.bound
            done += 1
            if progress is not None:
                progress(done, total)
        if status == CANCELLED:
            break
    for array in (values, ok, *(() if bound is None else (bound,))):
        array.setflags(write=False)
    reason_array = np.asarray(reasons, dtype=str)
    reason_array.setflags(write=False)
    return DesignSweep(
        params=params, measure=measure, options=checked, x_field=x_field, x_values=xs,
        y_field=y_field, y_values=ys, values=values, ok=ok, reasons=reason_array, bound=bound,
        follow_contacts=follow_contacts, done=done, total=total, status=status, reason=why,
    )  # fmt: skip


# --------------------------------------------------------------------------------------------
# Suggestions
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DesignSuggestion:
    """The valid design nearest to ``base`` (smallest relative change of ``fields``) whose
    ``measure`` reaches ``target``.

    Attributes:
        params: the suggested design; where no design reaches the target (status
            "unreachable"), the best design found (largest measure), or ``base`` if none was
            valid.
        base: the design the search started from.
        changes: ``{field: (old, new)}`` for every field that differs from ``base``: the named
            fields and the contacts that followed their links (``follow_contacts``).
        value: the measure at ``params``.  target, measure, fields: the request.
        ranges: ``{field: (low, high)}`` the box searched (mm or rad).
        distance: sqrt(sum_i ((new_i - old_i) / scale_i)^2) over ``fields`` (scale: the old
            value, or the reference of :func:`field_range` where it is 0): the relative change.
        evaluations: designs evaluated.
        status: "ok" (found), "unreachable" (no design found in the box reaches the target),
            "cancelled".  reason: a sentence.
    """

    params: SphericalFingerParams
    base: SphericalFingerParams
    changes: dict[str, tuple[Any, Any]]
    value: float
    target: float
    measure: str
    fields: tuple[str, ...]
    ranges: dict[str, tuple[float, float]]
    distance: float
    evaluations: int
    status: str
    reason: str

    @property
    def ok(self) -> bool:
        return self.status == Status.OK.value


class _Cancelled(Exception):
    pass


@dataclass(frozen=True, eq=False)
class _Point:
    u: np.ndarray  # (d,) relative change of the fields
    value: float  # the measure (-inf where the design is invalid or the measure unavailable)
    feasible: bool  # valid, measure ok, value >= target
    constraint: np.ndarray  # (m,) smooth constraint values (>= 0 feasible) for SLSQP
    design: SphericalFingerParams | None
    reason: str


#: scan budget (designs) per measure: the coarse grid has floor(budget ** (1/d)) points per axis
#: (2 to 21). A stability map costs ~16 ms, a home pose ~0.5 ms, a grasp closing seconds.
#: home_margin's constraints for SLSQP (:meth:`_Search._home_point`).
_HOME_CONSTRAINTS = 11
_SCAN_BUDGET = {"home_margin": 729, "stable_share": 64, "grasp_score": 8}


class _Search:
    """Evaluations of the measure over the relative changes u of the named fields (cached)."""

    def __init__(self, base, names, measure, target, options, follow, stop, progress, total):
        self.base, self.names, self.measure = base, names, measure
        self.target, self.options, self.follow = target, options, follow
        self.stop, self.progress, self.total = stop, progress, total
        self.x0 = np.array([float(getattr(base, n)) for n in names])
        self.scale = np.array([field_scale(base, n) for n in names])
        self.cache: dict[tuple[float, ...], _Point] = {}
        self.count = 0
        #: SLSQP's margin on the target, so that its converged point passes the exact check.
        self.margin = 1e-9 + 1e-7 * abs(target)

    def x(self, u: np.ndarray) -> np.ndarray:
        return self.x0 + np.asarray(u, dtype=float) * self.scale

    def point(self, u: object) -> _Point:
        u = np.asarray(u, dtype=float).copy()
        key = tuple(u.tolist())
        if key in self.cache:
            return self.cache[key]
        if self.stop():
            raise _Cancelled
        self.count += 1
        if self.progress is not None:
            self.progress(min(self.count, self.total - 1), self.total)
        x = self.x(u)
        changes = {n: float(v) for n, v in zip(self.names, x, strict=True)}
        infeasible = -1.0 - abs(self.target)
        size = _HOME_CONSTRAINTS if self.measure == "home_margin" else 1
        try:
            design = design_with(self.base, changes, follow_contacts=self.follow)
        except ValueError as error:
            point = _Point(u, -math.inf, False, np.full(size, infeasible), None, str(error))
        else:
            if self.measure == "home_margin":
                point = self._home_point(u, design, infeasible)
            else:
                result = _evaluate(design, self.measure, self.options)
                value = result.value if result.ok else -math.inf
                constraint = np.array([value - self.target if result.ok else infeasible])
                point = _Point(u, value, result.ok and value >= self.target, constraint, design,
                               result.reason)  # fmt: skip
        self.cache[key] = point
        return point

    def feasible(self, u: object) -> bool:
        return self.point(u).feasible

    def _home_point(self, u: np.ndarray, design: SphericalFingerParams, infeasible: float):
        """home_margin's point. Its smooth constraints (>= 0 where feasible): f_i - target
        (4), the actuator's angle from dead centre - 5 deg, the five-bar's and the RSSR's
        transmission angles - 2 deg, 1 - |f_i| / (100 f10) (4): the near-singular rules of
        ``contact_forces`` as functions, so that SLSQP sees the edge of the ok set as a smooth
        constraint instead of a jump. At a near-singular pose f is solved from the J and tau
        that ``contact_forces`` returns (the forces it withholds); where the pose is singular or
        does not assemble, every constraint is -1 - |target|."""
        model = finger_model(design)
        forces = model.contact_forces(_default_q(model, self.options.get("q")), 1.0)
        status, reason = str(forces.status), str(forces.reason)
        ok = status == Status.OK.value
        value = float(np.min(forces.f)) if ok else -math.inf
        constraint = np.full(_HOME_CONSTRAINTS, infeasible)
        raw = np.asarray(forces.f, dtype=float)
        if status == Status.NEAR_SINGULAR.value and float(forces.condition) <= CONDITION_LIMIT:
            raw = np.linalg.solve(np.asarray(forces.jacobian).T, np.asarray(forces.tau))
        if ok or status == Status.NEAR_SINGULAR.value:
            t = forces.transmission
            edge = self.margin
            constraint = np.concatenate([
                raw - self.target - self.margin,
                [float(t.actuator_dead_centre) - ACTUATOR_DEAD_CENTRE_LIMIT - edge,
                 float(t.five_bar) - TRANSMISSION_ANGLE_LIMIT - edge,
                 float(t.rssr) - TRANSMISSION_ANGLE_LIMIT - edge],
                1.0 - np.abs(raw) / FORCE_AMPLIFICATION_LIMIT,
            ])  # fmt: skip
        feasible = ok and value >= self.target
        return _Point(u, value, feasible, constraint, design, "" if ok else f"{status}: {reason}")


def _scan_grid(lo: np.ndarray, hi: np.ndarray, per_axis: int, budget: int) -> np.ndarray:
    """The coarse scan of the box: a grid of ``per_axis`` points per axis, or, where that grid
    would exceed 4 x ``budget`` points (many fields), ``budget`` points of a scrambled Sobol
    sequence (seeded: the same every run) rounded up to a power of 2, plus the box's centre."""
    if per_axis**lo.size <= 4 * budget:
        axes = [
            np.linspace(a, b, per_axis) if b > a else np.array([a])
            for a, b in zip(lo, hi, strict=True)
        ]
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.stack([m.ravel() for m in mesh], axis=-1)
    from scipy.stats import qmc  # lazy: only the search needs scipy

    unit = qmc.Sobol(lo.size, scramble=True, seed=0).random_base2(math.ceil(math.log2(budget)))
    return np.vstack([0.5 * (lo + hi), lo + unit * (hi - lo)])


def _boundary_on_segment(search: _Search, inside: np.ndarray, outside: np.ndarray, steps: int):
    """The feasible point nearest ``outside`` on the segment, by bisection (``inside``
    feasible)."""
    a, b = 1.0, 0.0  # fractions of the way from outside to inside: a feasible, b not
    for _ in range(steps):
        mid = 0.5 * (a + b)
        if search.feasible(outside + mid * (inside - outside)):
            a = mid
        else:
            b = mid
    return outside + a * (inside - outside)


def _compass(search: _Search, u: np.ndarray, lo, hi, step: float, budget: int) -> np.ndarray:
    """Compass search on |u| over the feasible set (an infeasible trial is simply rejected):
    for measures that are step functions of the design (shares of a grid or of objects)."""
    d = u.size
    directions = [s * e for e in np.eye(d) for s in (1.0, -1.0)]
    start = search.count
    while step > 1e-4 and search.count - start < budget:
        norm = float(u @ u)
        improved = False
        trials = [*directions]
        if norm > 0.0:
            trials.insert(0, -u / math.sqrt(norm))
        for direction in trials:
            trial = np.clip(u + step * direction, lo, hi)
            if float(trial @ trial) < norm - 1e-15 and search.feasible(trial):
                u, improved = trial, True
                break
        if not improved:
            step *= 0.5
    return u


def _slsqp(search: _Search, start: np.ndarray, lo, hi, maximise: bool = False) -> np.ndarray:
    """SLSQP from ``start``: the nearest point with every constraint >= 0 (or, ``maximise``,
    the point with the largest measure, by the epigraph form max t s.t. measure terms >= t and
    the other constraints, e.g. the near-singular rules of home_margin, >= 0)."""
    from scipy.optimize import minimize  # lazy: only the search needs scipy

    bounds = list(zip(lo, hi, strict=True))
    if maximise:
        terms = 4 if search.measure == "home_margin" else 1  # the f_i - target (or value - target)

        def epigraph(z: np.ndarray) -> np.ndarray:
            c = np.array(search.point(z[:-1]).constraint, dtype=float)
            c[:terms] -= z[-1]
            return c

        c0 = search.point(start).constraint
        z0 = np.append(start, float(np.min(c0[:terms])))
        result = minimize(
            lambda z: -z[-1], z0, jac=lambda z: np.append(np.zeros(z.size - 1), -1.0),
            method="SLSQP", bounds=[*bounds, (None, None)],
            constraints=[{"type": "ineq", "fun": epigraph}],
            options={"maxiter": 60, "ftol": 1e-10},
        )  # fmt: skip
        return np.clip(result.x[:-1], lo, hi)
    result = minimize(
        lambda u: float(u @ u), start, jac=lambda u: 2.0 * u, method="SLSQP", bounds=bounds,
        constraints=[{"type": "ineq", "fun": lambda u: search.point(u).constraint}],
        options={"maxiter": 100, "ftol": 1e-12},
    )  # fmt: skip
    return np.clip(result.x, lo, hi)


def _check_fields(names: object) -> tuple[str, ...]:
    if isinstance(names, str):
        names = (names,)
    try:
        names = tuple(names)  # type: ignore[arg-type]
    except TypeError as error:
        raise ValueError(f"fields must be a sequence of field names; got {names!r}") from error
    if not names:
        raise ValueError("fields must name at least one field of SphericalFingerParams")
    for name in names:
        _check_field(name, numeric=True, what="field")
    if len(set(names)) != len(names):
        raise ValueError(f"fields must be distinct; got {names}")
    return names


def _check_ranges(params, names, ranges) -> dict[str, tuple[float, float]]:
    ranges = {} if ranges is None else dict(ranges)
    unknown = sorted(set(ranges) - set(names))
    if unknown:
        raise ValueError(f"ranges names field(s) {unknown} that are not among fields {names}")
    box = {}
    for name in names:
        if name in ranges:
            try:
                low, high = ranges[name]
            except (TypeError, ValueError) as error:
                raise ValueError(
                    f"ranges[{name!r}] must be a pair (low, high); got {ranges[name]!r}"
                ) from error
            low = as_finite_scalar(f"ranges[{name!r}][0]", low)
            high = as_finite_scalar(f"ranges[{name!r}][1]", high)
            if not low <= high:
                raise ValueError(f"ranges[{name!r}] must have low <= high; got ({low}, {high})")
            box[name] = (low, high)
        else:
            box[name] = field_range(params, name)
    return box


def _describe(changes: Mapping[str, tuple[Any, Any]]) -> str:
    def unit(name: str) -> str:
        return "rad" if FIELD_KINDS[name] == "angle" else "mm"

    return ", ".join(
        f"{name} {old:.4g} -> {new:.4g} {unit(name)}" for name, (old, new) in changes.items()
    )


def suggest_design(
    params: SphericalFingerParams,
    fields: Sequence[str],
    measure: str = "home_margin",
    target: float = 0.05,
    q: object = None,
    *,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    follow_contacts: bool = True,
    scan: int | None = None,
    progress: Callable[[int, int], Any] | None = None,
    cancel: Any = None,
    **options: Any,
) -> DesignSuggestion:
    """The valid design nearest to ``params`` (smallest relative change of ``fields``) whose
    ``measure`` is at least ``target``.

    Method: the changes are searched in relative units u_i = (x_i - x0_i) / scale_i
    (:func:`field_scale`) within the box ``ranges`` (default :func:`field_range`: +- 50 %),
    minimising |u|^2. A coarse grid over the box (``scan`` points per axis; default from a
    budget of 729 designs for home_margin, 64 for stable_share, 8 for grasp_score; where the grid
    would exceed 4 x the budget, i.e. for many fields, a seeded Sobol sample of the budget) gives
    the starts. For ``home_margin`` (smooth: min_i f_i with each f_i smooth in the design) scipy's
    SLSQP solves min |u|^2 s.t. f_i(u) / f10 >= target for i = 1..4, from params itself and from
    the three nearest feasible grid points; a converged point that misses the exact check by
    rounding is pulled onto the feasible side by bisection towards a feasible point. The other
    measures are step functions of the design (shares of a grid or of a set of objects), for
    which gradients mean nothing: bisection along the segment from each of the three nearest
    feasible grid points towards params finds the boundary, then a compass search (steps halved
    down to 1e-4) slides along it towards params. A design that refuses to be built
    (``ValueError``) or whose measure is not available is infeasible. The answer is checked by
    evaluating the measure exactly.

    When no design found reaches the target, the status is "unreachable" and ``params`` is the
    best design found, with its value. (For home_margin, when no grid point reaches the target,
    SLSQP first maximises min_i f_i from the five best grid points; a feasible point it meets
    starts the nearest-point search above.)

    Args:
        params: the design.  fields: names of numeric fields of ``SphericalFingerParams``.
        measure: one of :data:`SUGGEST_MEASURES`.  target: the value to reach.
        q: for home_margin, the pose (``(4,)`` rad; default each design's home).
        ranges: ``{field: (low, high)}`` to override the default box.
        follow_contacts: k_i follow their links (module docstring).
        scan: points per axis of the coarse grid.
        progress: ``progress(done, total)`` as designs are evaluated (total is an estimate).
        cancel: ``threading.Event`` or callable; checked before every evaluation; a cancelled
            search returns the best feasible design so far (else ``params``), status
            "cancelled".
        options: the measure's (:func:`evaluate_design`), e.g. objects=[...] for grasp_score,
            theta7=... for stable_share.

    Raises:
        ValueError: unknown or categorical field, repeated fields, a bad range, a measure not in
            :data:`SUGGEST_MEASURES`, a non-finite target, q for a measure that takes none, bad
            options.
    """
    _check_params(params)
    names = _check_fields(fields)
    measure = _check_measure(measure, SUGGEST_MEASURES)
    target = as_finite_scalar("target", target)
    if q is not None:
        if measure != "home_margin":
            raise ValueError(
                f"q is the pose of home_margin; measure {measure!r} takes none (stable_share "
                "takes theta1=..., theta7=...)"
            )
        options = {**options, "q": q}
    checked = _check_options(measure, options)
    box = _check_ranges(params, names, ranges)
    progress = _check_progress(progress)
    stop = _cancel_check(cancel)
    d = len(names)
    if scan is None:
        per_axis = int(min(21, max(2, math.floor(_SCAN_BUDGET[measure] ** (1.0 / d) + 1e-9))))
    else:
        if isinstance(scan, bool) or not isinstance(scan, (int, np.integer)) or scan < 2:
            raise ValueError(f"scan (grid points per axis) must be an integer >= 2; got {scan!r}")
        per_axis = int(scan)
    budget = _SCAN_BUDGET[measure]
    scan_size = per_axis**d if per_axis**d <= 4 * budget else 2 ** math.ceil(math.log2(budget)) + 1
    total = scan_size + (200 if measure == "home_margin" else 120)
    search = _Search(params, names, measure, target, checked, follow_contacts, stop, progress,
                     total)  # fmt: skip
    lo = (np.array([box[n][0] for n in names]) - search.x0) / search.scale
    hi = (np.array([box[n][1] for n in names]) - search.x0) / search.scale

    def finish(point: _Point | None, status: str, reason: str) -> DesignSuggestion:
        design = params if point is None or point.design is None else point.design
        value = point.value if point is not None and point.design is not None else math.nan
        if not math.isfinite(value):
            value = _evaluate(params, measure, checked).value
        if progress is not None:
            progress(total, total)
        distance = (
            0.0 if point is None or point.design is None else float(math.sqrt(point.u @ point.u))
        )
        return DesignSuggestion(
            params=design, base=params, changes=_changed_fields(params, design), value=value,
            target=target, measure=measure, fields=names, ranges=box, distance=distance,
            evaluations=search.count, status=status, reason=reason,
        )  # fmt: skip

    try:
        origin = search.point(np.zeros(d))
        if origin.feasible:
            return finish(origin, Status.OK.value,
                          f"the design already reaches {measure} = {origin.value:.4g} >= "
                          f"{target:g}: nothing to change")  # fmt: skip
        grid = _scan_grid(lo, hi, per_axis, budget)
        points = [search.point(u) for u in grid]

        def by_distance(candidates) -> list[_Point]:
            return sorted((p for p in candidates if p.feasible), key=lambda p: float(p.u @ p.u))

        def by_value() -> list[_Point]:
            return sorted((p for p in search.cache.values() if math.isfinite(p.value)),
                          key=lambda p: -p.value)  # fmt: skip

        feasible = by_distance(points)
        if measure == "home_margin" and not feasible:
            # no grid point reaches the target: climb from the best five (SLSQP on the
            # epigraph max t s.t. f_i >= t); any feasible point met becomes a start
            for start in [p.u for p in by_value()[:5]]:
                search.point(_slsqp(search, start, lo, hi, maximise=True))
            feasible = by_distance(search.cache.values())
        starts = [p.u for p in feasible[:3]]
        candidates: list[_Point] = list(feasible[:1])
        if measure == "home_margin":
            for start in [np.zeros(d), *starts]:
                u = _slsqp(search, start, lo, hi)
                point = search.point(u)
                if not point.feasible and feasible:
                    point = search.point(_boundary_on_segment(search, feasible[0].u, u, 40))
                if point.feasible:
                    candidates.append(point)
        else:
            for start in starts:
                u = _boundary_on_segment(search, start, np.zeros(d), 12)
                candidates.append(search.point(u))
            if candidates:
                nearest = min(candidates, key=lambda p: float(p.u @ p.u))
                u = _compass(search, nearest.u, lo, hi, 0.05, budget=60)
                candidates.append(search.point(u))
        candidates = by_distance(candidates)
        if candidates:
            chosen = candidates[0]
            # negligible changes (below 1e-4 of a field's scale: solver noise, or a field that
            # does not matter) are put back to params' value if the design still reaches it
            small = np.abs(chosen.u) < 1e-4
            if np.any(small & (chosen.u != 0.0)):
                tidy = search.point(np.where(small, 0.0, chosen.u))
                if tidy.feasible:
                    chosen = tidy
            changes = _changed_fields(params, chosen.design)
            return finish(
                chosen,
                Status.OK.value,
                f"{_describe(changes)} gives {measure} = {chosen.value:.4g} >= "
                f"{target:g} (relative change {math.sqrt(chosen.u @ chosen.u):.3g})",
            )
        # Nothing reaches the target: report the best design found.
        valid = by_value()
        ranges_text = ", ".join(f"{n} in [{a:.4g}, {b:.4g}]" for n, (a, b) in box.items())
        if not valid:
            return finish(None, Status.UNREACHABLE.value,
                          f"no valid design with {ranges_text} was found; {measure} cannot reach "
                          f"{target:g}")  # fmt: skip
        # the best value; among designs within rounding of it, the nearest to params (a field
        # that does not move the measure, e.g. alpha at home, is then left unchanged)
        tie = 1e-9 * max(1.0, abs(valid[0].value))
        best = min((p for p in valid if p.value >= valid[0].value - tie),
                   key=lambda p: float(p.u @ p.u))  # fmt: skip
        return finish(
            best,
            Status.UNREACHABLE.value,
            f"the search found no design with {ranges_text} that reaches {measure} >= "
            f"{target:g}: the best "
            f"found is {best.value:.4g} "
            f"({_describe(_changed_fields(params, best.design)) or 'unchanged'})",
        )
    except _Cancelled:
        done = [p for p in search.cache.values() if p.feasible]
        point = min(done, key=lambda p: float(p.u @ p.u)) if done else None
        return finish(
            point,
            CANCELLED,
            f"cancelled after {search.count} designs; "
            + (
                "the nearest design found so far that reaches the target is returned"
                if point is not None
                else "no design reaching the target found yet"
            ),
        )


def verdict(params: SphericalFingerParams, q: object = None) -> str:
    """One sentence on whether the design holds an object at ``q`` (default home), and why:
    min_i f_i / f10 and, where f3 and f4 disagree, rho against its band (Eq 8)."""
    _check_params(params)
    margin, f, status, reason = _home_margin(params, q)
    where = "home" if q is None else "this pose"
    if str(status) != Status.OK.value:
        return f"No verdict at {where}: the pose is {status} ({reason})."
    r = distal_ratio(params, q)
    forces = ", ".join(f"{x:.3g}" for x in np.asarray(f))
    if float(margin) > 0.0:
        return (
            f"Holds at {where}: every f_i > 0 (f = {forces} N per N of f10; min "
            f"{float(margin):.3g}); rho = {r.rho:.4g} lies in (0, {r.bound:.4g})."
        )
    if not r.same_sign:
        return (
            f"Lets go at {where}: f3 and f4 have opposite signs because the distal four-bar's "
            f"rho = {r.rho:.4g} lies outside (0, {r.bound:.4g}) = (0, k4 / J43) (Eq 8); "
            f"f = {forces} N per N of f10."
        )
    low = int(np.argmin(np.asarray(f))) + 1
    return (
        f"Lets go at {where}: f{low} = {float(np.asarray(f)[low - 1]):.3g} N per N of f10 "
        f"is not positive (f = {forces}); rho = {r.rho:.4g} lies in (0, {r.bound:.4g}), so "
        "f3 and f4 agree."
    )


__all__ = [
    "CANCELLED",
    "CATEGORICAL_FIELDS",
    "CONTACT_LINKS",
    "FIELD_KINDS",
    "MEASURES",
    "SUGGEST_MEASURES",
    "DesignMeasure",
    "DesignSuggestion",
    "DesignSweep",
    "DistalRatio",
    "design_sweep",
    "design_with",
    "distal_ratio",
    "evaluate_design",
    "field_range",
    "field_scale",
    "grasp_score",
    "home_margin",
    "stable_share",
    "suggest_design",
    "verdict",
]

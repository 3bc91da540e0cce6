"""The review state: what every person connected shares (the pose and the design).

GUI callbacks only call the methods here; each validates its input (the core raises on a
caller's mistake and the callback shows the message to the person who made it), recomputes what
depends on it with :mod:`kinematics`, stores a new frozen snapshot and tells the listeners (the
shared scene and every person's panel). Listeners run under the state's lock, so every client
sees the snapshots in order; slow work a listener starts (the stability map) runs on its own
thread and never holds this lock. What each person only looks at (their finger, toggles, the
map's force, a typed target) lives in their :class:`app.session.Session`.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace

import numpy as np

from kinematics.coupled_finger import (
    CoupledFingerParams,
    CoupledIKResult,
    PaperIKResult,
    solve_ik,
    solve_ik_paper,
)
from kinematics.hand import HandParams, grasp_configuration
from kinematics.hand_ik import FingertipIKResult, solve_fingertip_ik
from kinematics.spherical_finger import SphericalFingerParams

from .hand_state import (
    GRASP_CHOICES,
    JOINTS,
    HandInputs,
    HandView,
    _pose_tuple,
    compute_design_data,
    compute_hand_view,
    default_hand_inputs,
)
from .inputs import CONTACT_LINKS, InputRefused

#: The coupled finger's parameter sets offered in the GUI (label -> params).
COUPLED_PARAMETER_SETS: dict[str, CoupledFingerParams] = {
    "table_i": CoupledFingerParams(),
    "table_ii": CoupledFingerParams.table_ii(),
}
COUPLED_PARAMETER_SET_LABELS: dict[str, str] = {
    "table_i": "Table I (l4 = 28 mm)",
    "table_ii": "Table II set (l4 = 30 mm)",
}

#: Table II's first target (mm): a pose in the middle of the workspace.
DEFAULT_COUPLED_TARGET_MM: tuple[float, float, float] = (-8.0, 0.0, 106.0)

SOLVERS = ("exact", "paper")


@dataclass(frozen=True)
class CoupledFingerInputs:
    """What the user chose for the coupled finger (units mm, rad)."""

    parameter_set: str = "table_i"
    target_mm: tuple[float, float, float] = DEFAULT_COUPLED_TARGET_MM
    solver: str = "exact"
    dphi: float = 0.01
    compare: bool = False  # show both solvers' poses (the other one as a ghost)

    def __post_init__(self) -> None:
        if self.parameter_set not in COUPLED_PARAMETER_SETS:
            raise ValueError(
                f"parameter_set must be one of {sorted(COUPLED_PARAMETER_SETS)}; "
                f"got {self.parameter_set!r}"
            )
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}; got {self.solver!r}")
        if not (np.isfinite(self.dphi) and 0.0 < self.dphi <= 0.5):
            raise ValueError(f"dphi must lie in (0, 0.5] rad; got {self.dphi!r}")
        target = np.asarray(self.target_mm, dtype=float)
        if target.shape != (3,) or not np.all(np.isfinite(target)):
            raise ValueError(f"target_mm must be 3 finite numbers (mm); got {self.target_mm!r}")

    @property
    def params(self) -> CoupledFingerParams:
        return COUPLED_PARAMETER_SETS[self.parameter_set]


@dataclass(frozen=True)
class CoupledFingerView:
    """A snapshot: the inputs and what the core computed from them."""

    inputs: CoupledFingerInputs
    exact: CoupledIKResult
    paper: PaperIKResult | None  # computed only when the paper's solver is selected or compared

    @property
    def shown(self) -> CoupledIKResult:
        """The result that drives the finger on screen (the selected solver's)."""
        if self.inputs.solver == "paper" and self.paper is not None:
            return self.paper
        return self.exact

    @property
    def ghost(self) -> CoupledIKResult | None:
        """The other solver's result, drawn as a ghost when comparing (else None)."""
        if not self.inputs.compare or self.paper is None:
            return None
        return self.exact if self.inputs.solver == "paper" else self.paper


def compute_coupled_view(inputs: CoupledFingerInputs) -> CoupledFingerView:
    """Run the core on ``inputs`` (never raises for an unreachable target)."""
    target = np.asarray(inputs.target_mm, dtype=float)
    exact = solve_ik(target, inputs.params)
    paper = (
        solve_ik_paper(target, inputs.params, dphi=inputs.dphi)
        if inputs.solver == "paper" or inputs.compare
        else None
    )
    return CoupledFingerView(inputs=inputs, exact=exact, paper=paper)


#: ``listener(state, part)``: ``part`` is "coupled" or "hand", the part that changed.
Listener = Callable[["ReviewState", str], None]


@dataclass
class ReviewState:
    """The shared, mutable review state (one per server)."""

    coupled: CoupledFingerView = field(
        default_factory=lambda: compute_coupled_view(CoupledFingerInputs())
    )
    hand: HandView = field(default_factory=lambda: compute_hand_view(default_hand_inputs()))
    _listeners: list[Listener] = field(default_factory=list, repr=False)
    _lock: threading.RLock = field(default_factory=threading.RLock, repr=False)

    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(state, part)`` after every change (and not now)."""
        with self._lock:
            self._listeners.append(listener)

    def _notify(self, part: str) -> None:
        for listener in list(self._listeners):
            listener(self, part)

    def set_coupled(self, **changes: object) -> CoupledFingerView:
        """Change some of :class:`CoupledFingerInputs`' fields, recompute, notify.

        Raises:
            ValueError: an invalid input (named in the message); the state is unchanged.
        """
        with self._lock:
            current = self.coupled.inputs
            if "target_mm" in changes:
                changes["target_mm"] = tuple(float(v) for v in changes["target_mm"])  # type: ignore[union-attr]
            inputs = replace(current, **changes)  # type: ignore[arg-type]
            if inputs == current:
                return self.coupled
            self.coupled = compute_coupled_view(inputs)
            self._notify("coupled")
            return self.coupled

    # -- the hand ------------------------------------------------------------------------
    def _set_hand_inputs(self, inputs: HandInputs) -> HandView:
        self.hand = compute_hand_view(inputs, self.hand.design_data)
        self._notify("hand")
        return self.hand

    def set_joint(
        self, joint: str, value_rad: float, fingers: tuple[int, ...] = (0, 1, 2)
    ) -> HandView:
        """Move one joint (theta1, theta2, theta6 or theta7, rad) of one or several fingers.

        One finger: the joint is set to ``value_rad``, which must lie within its stops
        (:attr:`app.hand_state.DesignData.slider_ranges`). Several fingers: ``value_rad`` is
        the new *mean* of their values and every finger moves by the same step, so their
        differences (a grasp preset's spread) are kept; the step is cut where the first finger
        reaches a stop.

        Raises:
            InputRefused: an unknown joint, a non-finite value, or (one finger) a value outside
                the joint's stops; the state is unchanged.
        """
        if joint not in JOINTS:
            raise InputRefused(f"joint must be one of {JOINTS}; got {joint!r}")
        value = float(value_rad)
        if not math.isfinite(value):
            raise InputRefused(f"{joint} must be a finite angle; got {value_rad!r}")
        chosen = sorted({int(f) for f in fingers})
        if not chosen or any(f not in (0, 1, 2) for f in chosen):
            raise InputRefused(f"fingers must be some of 0, 1, 2; got {fingers!r}")
        with self._lock:
            current = self.hand.inputs
            low, high = self.hand.design_data.slider_ranges[joint]
            q = current.q_array.copy()
            column = JOINTS.index(joint)
            if len(chosen) == 1:
                if not low - 1e-9 <= value <= high + 1e-9:
                    raise InputRefused(
                        f"{joint} = {math.degrees(value):.1f}° refused: it must lie within its "
                        f"stops [{math.degrees(low):.1f}°, {math.degrees(high):.1f}°]"
                    )
                q[chosen[0], column] = min(max(value, low), high)
            else:
                values = q[chosen, column]
                step = value - float(np.mean(values))
                step = min(max(step, low - float(values.min())), high - float(values.max()))
                q[chosen, column] = values + step
            if np.array_equal(q, current.q_array):
                return self.hand
            inputs = replace(current, q=_pose_tuple(q), preset="custom")
            return self._set_hand_inputs(inputs)

    def set_pose(self, q: object, preset: str = "custom") -> HandView:
        """Every finger's pose at once, ``(3, 4)`` rad, as given (a scripted or pasted pose).

        Unlike the sliders this does not keep the joints within their stops: a pose past a stop
        is shown flagged (status ``outside_joint_limits``), not refused.

        Raises:
            ValueError: not 3 x 4 finite angles.
        """
        with self._lock:
            current = self.hand.inputs
            inputs = replace(current, q=_pose_tuple(np.asarray(q, dtype=float)), preset=preset)
            if inputs == current:
                return self.hand
            return self._set_hand_inputs(inputs)

    def set_f10(self, f10: float) -> HandView:
        """The actuator force, N (finite, > 0; ValueError otherwise)."""
        with self._lock:
            current = self.hand.inputs
            inputs = replace(current, f10=float(f10))
            if inputs == current:
                return self.hand
            return self._set_hand_inputs(inputs)

    def apply_grasp(self, name: str) -> HandView:
        """A grasp preset (neutral / cylindrical / spherical) turns each finger's plane: its
        theta2 is set per finger (:func:`kinematics.hand.grasp_configuration`); theta1, theta6
        and theta7, how far each finger is closed, are kept."""
        if name not in GRASP_CHOICES:
            raise InputRefused(f"grasp must be one of {GRASP_CHOICES}; got {name!r}")
        with self._lock:
            current = self.hand.inputs
            q = current.q_array.copy()
            q[:, 1] = grasp_configuration(name, current.params)[:, 1]
            inputs = replace(current, q=_pose_tuple(q), preset=name)
            return self._set_hand_inputs(inputs)

    def reset_hand(self) -> HandView:
        """Every finger at its home pose (Eqs 1-4), f10 = 1 N."""
        with self._lock:
            current = self.hand.inputs
            home = self.hand.design_data.home
            inputs = replace(current, q=_pose_tuple(np.tile(home, (3, 1))), preset="home", f10=1.0)
            return self._set_hand_inputs(inputs)

    def set_design(self, design: SphericalFingerParams) -> HandView:
        """A new finger design for all three fingers (built with :func:`redesign`).

        The pose follows: each joint keeps its offset from home (a grasp preset's theta2 is
        solved again for the new design), clipped into the new joint stops.

        Raises:
            ValueError: the hand cannot take this design (e.g. its joint stops do not
                assemble); the state is unchanged.
        """
        if not isinstance(design, SphericalFingerParams):
            raise TypeError(f"design must be a SphericalFingerParams; got {type(design).__name__}")
        with self._lock:
            current = self.hand.inputs
            if design == current.design:
                return self.hand
            params = replace(current.params, finger=design)  # validated by HandParams
            old = self.hand.design_data
            data = compute_design_data(params)
            q = current.q_array - old.home + data.home
            if current.preset in GRASP_CHOICES:
                q[:, 1] = grasp_configuration(current.preset, params)[:, 1]
            for index, joint in enumerate(JOINTS):
                low, high = data.slider_ranges[joint]
                q[:, index] = np.clip(q[:, index], low, high)
            inputs = replace(current, params=params, q=_pose_tuple(q))
            self.hand = compute_hand_view(inputs, data)
            self._notify("hand")
            return self.hand

    def restore(
        self, hand: HandInputs | None = None, coupled: CoupledFingerInputs | None = None
    ) -> None:
        """Put saved inputs back (``fingerviz --resume``, a loaded review): the views are
        recomputed and the listeners told, as for any change. The inputs were validated
        when they were built (their constructors check them).

        Raises:
            TypeError: not a HandInputs / CoupledFingerInputs.
        """
        if hand is not None and not isinstance(hand, HandInputs):
            raise TypeError(f"hand must be a HandInputs; got {type(hand).__name__}")
        if coupled is not None and not isinstance(coupled, CoupledFingerInputs):
            raise TypeError(f"coupled must be a CoupledFingerInputs; got {type(coupled).__name__}")
        with self._lock:
            if coupled is not None and coupled != self.coupled.inputs:
                self.coupled = compute_coupled_view(coupled)
                self._notify("coupled")
            if hand is not None and hand != self.hand.inputs:
                self.hand = compute_hand_view(hand)
                self._notify("hand")

    def solve_target(self, finger: int, target_mm: object) -> FingertipIKResult:
        """Solve finger ``finger``'s (theta2, theta6, theta7) for a fingertip target (palm
        frame, mm) within the joint stops and free of interference with itself, the palm and
        the other fingers where they stand, theta1 held, and move it there (the nearest pose
        found if the target cannot be reached: see the result's status).

        Raises:
            ValueError: a target that is not 3 finite numbers, or a finger not 0, 1, 2.
        """
        if finger not in (0, 1, 2):
            raise InputRefused(f"finger must be 0, 1 or 2; got {finger!r}")
        target = np.asarray(target_mm, dtype=float).reshape(-1)
        with self._lock:
            current = self.hand.inputs
            result = solve_fingertip_ik(
                target,
                current.params,
                finger=finger,
                initial=current.q_array[finger],
                posture=current.q_array,  # free of the other fingers where they stand
            )
            q = current.q_array.copy()
            q[finger] = result.q
            if not np.array_equal(q, current.q_array):
                self._set_hand_inputs(replace(current, q=_pose_tuple(q), preset="custom"))
            return result


def redesign(design: SphericalFingerParams, **changes: float | str) -> SphericalFingerParams:
    """``design`` with some fields changed together (validated by the core).

    Contacts follow their links: a contact distance k_i that is not among ``changes`` keeps its
    relative place along its link (k_i / l) when that link's length changes, so Table 1's
    mid-link contacts stay mid-link; a k_i given in ``changes`` is taken as given (mm from the
    link's start), whatever the length.

    Raises:
        ValueError: an unknown field, or a design the core refuses (the message names the rule).
    """
    names = [f.name for f in fields(SphericalFingerParams)]
    unknown = sorted(set(changes) - set(names))
    if unknown:
        raise ValueError(f"unknown SphericalFingerParams field(s): {unknown}")
    values = {name: getattr(design, name) for name in names}
    values.update(changes)
    for contact, link in CONTACT_LINKS.items():
        if contact in changes or link not in changes:
            continue
        old_length = float(getattr(design, link))
        values[contact] = float(getattr(design, contact)) * float(values[link]) / old_length
    return SphericalFingerParams(**values)  # type: ignore[arg-type]


__all__ = [
    "COUPLED_PARAMETER_SETS",
    "COUPLED_PARAMETER_SET_LABELS",
    "CoupledFingerInputs",
    "CoupledFingerView",
    "HandParams",
    "ReviewState",
    "redesign",
]

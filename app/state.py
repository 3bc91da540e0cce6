"""The review state: what every person connected shares (the pose and the design).

GUI callbacks only call the methods here; each validates its input (the core raises on a
caller's mistake and the callback shows the message to the person who made it), recomputes what
depends on it with :mod:`kinematics`, stores a new frozen snapshot and tells the listeners (the
shared scene and every person's panel). Listeners run under the state's lock, so every client
sees the snapshots in order; slow work a listener starts (the stability map) runs on its own
thread and never holds this lock. What each person only looks at (their finger, toggles, the
map's force, a typed target) lives in their :class:`app.session.Session`.

The contract of every setter (``tests/test_state_fuzz.py`` drives them all with random values):
it either applies its change or raises ValueError (:class:`app.inputs.InputRefused` for what a
person typed) or TypeError (a value of the wrong type: text, a bool or None for a number,
:mod:`app.checks`), and then leaves the state exactly as it was (the same snapshots, no listener
told, nothing recorded for Undo).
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

from . import checks
from .grasp_state import GraspResult, GraspSettings, GraspView, case_settings, check_clear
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
from .history import ReviewHistory, acting, current_actor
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
        """Checks every field (:mod:`app.checks`: TypeError for a wrong type, ValueError for a
        value against its rule) and stores the numbers as Python floats, compare as a bool."""
        checks.choice("parameter_set", self.parameter_set, tuple(COUPLED_PARAMETER_SETS))
        checks.choice("solver", self.solver, SOLVERS)
        dphi = checks.real("dphi", self.dphi)
        if not 0.0 < dphi <= 0.5:
            raise ValueError(f"dphi must lie in (0, 0.5] rad; got {dphi!r}")
        target = checks.reals("target_mm (mm)", self.target_mm, (3,))
        object.__setattr__(self, "dphi", dphi)
        object.__setattr__(self, "target_mm", tuple(float(v) for v in target))
        object.__setattr__(self, "compare", checks.flag("compare", self.compare))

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


#: ``listener(state, part)``: ``part`` is "coupled", "hand" or "grasp", the part that changed.
Listener = Callable[["ReviewState", str], None]


@dataclass(frozen=True)
class ReviewInputs:
    """A snapshot of everything the reviewers share and can change (what a review file holds,
    what Undo puts back): the hand's inputs (design, pose, f10, preset), the coupled
    finger's, and the grasp's settings (object, start preset, f10, mu, steps; None: not part
    of the snapshot, e.g. a review file without them, and :meth:`ReviewState.restore` keeps
    the settings in use)."""

    hand: HandInputs
    coupled: CoupledFingerInputs
    grasp: GraspSettings | None = None


@dataclass
class ReviewState:
    """The shared, mutable review state (one per server)."""

    coupled: CoupledFingerView = field(
        default_factory=lambda: compute_coupled_view(CoupledFingerInputs())
    )
    hand: HandView = field(default_factory=lambda: compute_hand_view(default_hand_inputs()))
    grasp: GraspView = field(default_factory=GraspView)
    _listeners: list[Listener] = field(default_factory=list, repr=False)
    _lock: threading.RLock = field(default_factory=threading.RLock, repr=False)
    #: Who changed what, and Undo (:mod:`app.history`).
    history: ReviewHistory = field(default_factory=ReviewHistory, repr=False)

    def __post_init__(self) -> None:
        self.history.reset(self.inputs())

    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(state, part)`` after every change (and not now)."""
        with self._lock:
            self._listeners.append(listener)

    def _notify(self, part: str) -> None:
        self.history.observe(self.inputs())
        for listener in list(self._listeners):
            listener(self, part)

    # -- snapshots: review files and Undo ------------------------------------------------
    def inputs(self) -> ReviewInputs:
        """What the reviewers share now (a frozen snapshot)."""
        return ReviewInputs(
            hand=self.hand.inputs, coupled=self.coupled.inputs, grasp=self.grasp.settings
        )

    def restore(self, inputs: ReviewInputs) -> None:
        """Put a snapshot back (a loaded review file, Undo): every part that differs is
        recomputed and its listeners told, as one change.

        The grasp settings are put back as they are (their latest closing is dropped, as any
        change of them drops it); a review file's are checked on reading
        (:mod:`app.review`).

        Raises:
            TypeError: not a :class:`ReviewInputs`, or grasp settings that are not
                :class:`GraspSettings`.
            ValueError: the hand cannot take the snapshot's design; the state is unchanged.
        """
        if not isinstance(inputs, ReviewInputs):
            raise TypeError(f"inputs must be a ReviewInputs; got {type(inputs).__name__}")
        if inputs.grasp is not None and not isinstance(inputs.grasp, GraspSettings):
            raise TypeError(f"grasp must be a GraspSettings; got {type(inputs.grasp).__name__}")
        with self._lock:
            parts = []
            hand, coupled, grasp = self.hand, self.coupled, self.grasp
            if inputs.hand != hand.inputs:
                data = hand.design_data if inputs.hand.params == hand.inputs.params else None
                hand = compute_hand_view(inputs.hand, data)
                parts.append("hand")
            if inputs.coupled != coupled.inputs:
                coupled = compute_coupled_view(inputs.coupled)
                parts.append("coupled")
            if inputs.grasp is not None and inputs.grasp != grasp.settings:
                grasp = GraspView(settings=inputs.grasp, result=None)
                parts.append("grasp")
            self.hand, self.coupled, self.grasp = hand, coupled, grasp
            for part in parts:
                self._notify(part)

    def undo(self):
        """Revert the last change of the shared review (whoever made it): its snapshot before
        is put back. Returns the change undone (:class:`app.history.Change`), or None when
        there is nothing to undo."""
        with self._lock:
            change = self.history.pop()
            if change is None:
                return None
            with self.history.replaying():
                self.restore(change.before)
            self.history.undone(change, current_actor().who)
            return change

    def set_coupled(self, **changes: object) -> CoupledFingerView:
        """Change some of :class:`CoupledFingerInputs`' fields, recompute, notify.

        Raises:
            ValueError: an invalid input (named in the message); the state is unchanged.
            TypeError: an unknown field, or a value of the wrong type (e.g. text for a number).
        """
        with self._lock:
            current = self.coupled.inputs
            inputs = replace(current, **changes)  # type: ignore[arg-type]  # validates
            if inputs == current:
                return self.coupled
            self.coupled = compute_coupled_view(inputs)
            self._notify("coupled")
            return self.coupled

    # -- the hand ------------------------------------------------------------------------
    def _set_hand_inputs(self, inputs: HandInputs) -> HandView:
        # from the current view: only the fingers that moved are evaluated again
        self.hand = compute_hand_view(inputs, self.hand.design_data, previous=self.hand)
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
            TypeError: a value that is not a number, fingers that are not whole numbers.
        """
        if not isinstance(joint, str) or joint not in JOINTS:
            raise InputRefused(f"joint must be one of {JOINTS}; got {joint!r}")
        try:
            value = checks.real(str(joint), value_rad)
        except ValueError as error:
            raise InputRefused(f"{joint} must be a finite angle; got {value_rad!r}") from error
        if isinstance(fingers, (str, bytes)) or not isinstance(fingers, (tuple, list, range)):
            raise TypeError(f"fingers must be a tuple of 0, 1, 2; got {fingers!r}")
        chosen = sorted({checks.whole("finger", f) for f in fingers})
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
            ValueError: not 3 x 4 finite angles, or an unknown preset.
            TypeError: entries that are not numbers, a preset that is not a string.
        """
        with self._lock:
            current = self.hand.inputs
            inputs = replace(current, q=q, preset=preset)  # validated by HandInputs
            if inputs == current:
                return self.hand
            return self._set_hand_inputs(inputs)

    def set_f10(self, f10: float) -> HandView:
        """The actuator force, N (finite, > 0; ValueError otherwise, TypeError if it is not a
        number)."""
        with self._lock:
            current = self.hand.inputs
            inputs = replace(current, f10=f10)  # validated by HandInputs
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

    # -- design loads as one step that Undo reverts (the design explorer) ----------------
    def load_design(self, design: SphericalFingerParams, what: str) -> HandView:
        """:meth:`set_design` as one change of the review's history, named by ``what`` in the
        activity line ("loaded the sweep's cell c2 = 12 mm, a2 = 47.5 mm"): the review's Undo
        (:meth:`undo`) reverts it exactly (the design, the pose and the preset before it), as
        it reverts any change. It is attributed to whoever the caller's context names
        (:func:`app.history.acting`).

        Raises:
            ValueError: as :meth:`set_design`; the state is unchanged and nothing is recorded.
        """
        with acting(current_actor().who, "load design", label=f"loaded {what}"):
            return self.set_design(design)

    def solve_target(self, finger: int, target_mm: object) -> FingertipIKResult:
        """Solve finger ``finger``'s (theta2, theta6, theta7) for a fingertip target (palm
        frame, mm) within the joint stops and free of interference with itself, the palm and
        the other fingers where they stand, theta1 held, and move it there (the nearest pose
        found if the target cannot be reached: see the result's status).

        Raises:
            ValueError: a target that is not 3 finite numbers, or a finger not 0, 1, 2.
            TypeError: a finger that is not a whole number, a target that is not numbers.
        """
        finger = checks.whole("finger", finger)
        if finger not in (0, 1, 2):
            raise InputRefused(f"finger must be 0, 1 or 2; got {finger!r}")
        target = checks.reals("the fingertip target (mm)", target_mm, (3,))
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

    # -- the grasp (app/grasp_state.py) ----------------------------------------------------
    def set_grasp(self, settings: GraspSettings) -> GraspView:
        """New grasp settings (object, start, f10, mu, steps) for everyone; the result of the
        old ones is dropped.

        The core checks the object first (outside the lock: a mesh takes a while): it must be
        valid and clear of the palm and of every finger at the start preset.

        Raises:
            ValueError: the core's reason (in mm); the state is unchanged.
        """
        if not isinstance(settings, GraspSettings):
            raise TypeError(f"settings must be a GraspSettings; got {type(settings).__name__}")
        params = self.hand.inputs.params
        check_clear(settings, params)
        with self._lock:
            if self.hand.inputs.params != params:  # the design changed meanwhile
                check_clear(settings, self.hand.inputs.params)
            if settings == self.grasp.settings:
                return self.grasp
            self.grasp = GraspView(settings=settings, result=None)
            self._notify("grasp")
            return self.grasp

    def apply_grasp_case(self, name: str) -> GraspView:
        """A documented grasp case (:data:`kinematics.grasp.GRASP_CASES`): its object, start
        preset and f10."""
        return self.set_grasp(case_settings(name))

    def set_grasp_result(self, result: GraspResult) -> bool:
        """A finished closing enters the state, if it is a closing of the settings and the hand
        in use (else it is stale and dropped: False).

        Raises:
            TypeError: not a :class:`app.grasp_state.GraspResult`.
        """
        if not isinstance(result, GraspResult):
            raise TypeError(f"result must be a GraspResult; got {type(result).__name__}")
        with self._lock:
            if result.settings != self.grasp.settings or result.params != self.hand.inputs.params:
                return False
            self.grasp = GraspView(settings=self.grasp.settings, result=result)
            self._notify("grasp")
            return True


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
    try:
        for contact, link in CONTACT_LINKS.items():
            if contact in changes or link not in changes:
                continue
            old_length = float(getattr(design, link))
            values[contact] = float(getattr(design, contact)) * float(values[link]) / old_length
        return SphericalFingerParams(**values)  # type: ignore[arg-type]
    except (OverflowError, ZeroDivisionError):  # lengths so extreme the loops' arithmetic fails
        raise ValueError(
            "the design cannot be assembled: a length or angle is too large to compute with"
        ) from None


__all__ = [
    "COUPLED_PARAMETER_SETS",
    "COUPLED_PARAMETER_SET_LABELS",
    "CoupledFingerInputs",
    "CoupledFingerView",
    "HandParams",
    "ReviewInputs",
    "ReviewState",
    "redesign",
]

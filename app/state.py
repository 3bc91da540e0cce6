"""The review state: one object holding what every connected browser sees.

GUI callbacks only call the ``set_*`` methods here; each validates its input (the core raises
on a caller's mistake and the callback shows the message), recomputes what depends on it with
:mod:`kinematics`, stores a new frozen snapshot and tells the listeners (the scene and GUI
updaters). Listeners run under the state's lock, so every client sees the snapshots in order.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from kinematics.coupled_finger import (
    CoupledFingerParams,
    CoupledIKResult,
    PaperIKResult,
    solve_ik,
    solve_ik_paper,
)
from kinematics.hand import grasp_configuration
from kinematics.hand_ik import FingertipIKResult, solve_fingertip_ik
from kinematics.spherical_finger import SphericalFingerParams

from .hand_state import (
    GRASP_CHOICES,
    HandInputs,
    HandView,
    _pose_tuple,
    compute_hand_view,
    default_hand_inputs,
)

#: Table 1 fields a design review edits (lengths mm, angles rad).
EDITABLE_DESIGN_FIELDS = (
    "alpha",
    "eta",
    "l1",
    "l2",
    "l3",
    "a0",
    "a1",
    "a2",
    "b1",
    "b2",
    "c0",
    "c1",
    "c2",
)


def redesign(design: SphericalFingerParams, **changes: float) -> SphericalFingerParams:
    """``design`` with Table 1 fields changed, contacts kept at mid-link (validated)."""
    unknown = sorted(set(changes) - set(EDITABLE_DESIGN_FIELDS))
    if unknown:
        raise ValueError(f"editable design fields are {EDITABLE_DESIGN_FIELDS}; got {unknown}")
    values = {name: float(getattr(design, name)) for name in EDITABLE_DESIGN_FIELDS}
    for name, value in changes.items():
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number; got {value!r}")
        values[name] = value
    keep = {
        name: getattr(design, name)
        for name in (
            "q3",
            "q4",
            "delta7",
            "lever_angle",
            "rocker_angle",
            "rssr_assembly",
            "five_bar_assembly",
        )
    }
    return SphericalFingerParams.table_1(**values, **keep)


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
    def _set_hand_inputs(
        self, inputs: HandInputs, target: FingertipIKResult | None = None
    ) -> HandView:
        self.hand = compute_hand_view(inputs, self.hand.design_data, target)
        self._notify("hand")
        return self.hand

    def set_hand(self, **changes: object) -> HandView:
        """Change ``selected``, ``f10`` or ``map_force`` (validated; ValueError if invalid)."""
        allowed = {"selected", "f10", "map_force"}
        unknown = sorted(set(changes) - allowed)
        if unknown:
            raise ValueError(f"set_hand changes only {sorted(allowed)}; got {unknown}")
        with self._lock:
            current = self.hand.inputs
            if "f10" in changes:
                changes["f10"] = float(changes["f10"])  # type: ignore[arg-type]
            if "selected" in changes and changes["selected"] != current.selected:
                changes["target_mm"] = None
            inputs = replace(current, **changes)  # type: ignore[arg-type]
            if inputs == current:
                return self.hand
            return self._set_hand_inputs(inputs)

    def set_joint(self, joint: str, value_rad: float) -> HandView:
        """Set one joint (theta1, theta2, theta6 or theta7, rad) of the selected finger(s)."""
        names = ("theta1", "theta2", "theta6", "theta7")
        if joint not in names:
            raise ValueError(f"joint must be one of {names}; got {joint!r}")
        value = float(value_rad)
        if not math.isfinite(value):
            raise ValueError(f"{joint} must be a finite angle (rad); got {value_rad!r}")
        with self._lock:
            current = self.hand.inputs
            q = current.q_array.copy()
            column = names.index(joint)
            if np.all(q[list(current.selected_indices), column] == value):
                return self.hand
            q[list(current.selected_indices), column] = value
            inputs = replace(current, q=_pose_tuple(q), preset="custom", target_mm=None)
            return self._set_hand_inputs(inputs)

    def apply_grasp(self, name: str) -> HandView:
        """Put the three fingers in a grasp posture (neutral / cylindrical / spherical)."""
        if name not in GRASP_CHOICES:
            raise ValueError(f"grasp must be one of {GRASP_CHOICES}; got {name!r}")
        with self._lock:
            current = self.hand.inputs
            q = grasp_configuration(name, current.params)
            inputs = replace(current, q=_pose_tuple(q), preset=name, target_mm=None)
            return self._set_hand_inputs(inputs)

    def reset_hand(self) -> HandView:
        """Every finger at its home pose (Eqs 1-4), f10 = 1 N, all fingers selected."""
        with self._lock:
            current = self.hand.inputs
            home = self.hand.design_data.home
            inputs = replace(
                current,
                q=_pose_tuple(np.tile(home, (3, 1))),
                preset="home",
                target_mm=None,
                selected="all",
                f10=1.0,
            )
            return self._set_hand_inputs(inputs)

    def set_design(self, **changes: float) -> HandView:
        """Change Table 1 parameters of the finger design (all three fingers share it).

        Lengths keep Table 1's contact placement (k1 = k2 = l1/2, k3 = l2/2, k4 = l3/2). The
        fingers are put back in the current grasp posture of the new design.

        Raises:
            ValueError: an invalid design, naming the parameter and the rule; the state (and
                the design on screen) is unchanged.
        """
        with self._lock:
            current = self.hand.inputs
            design = redesign(current.design, **changes)
            if design == current.design:
                return self.hand
            params = replace(current.params, finger=design)
            preset = current.preset if current.preset in GRASP_CHOICES else "neutral"
            q = grasp_configuration(preset, params)
            inputs = replace(
                current, params=params, q=_pose_tuple(q), preset=preset, target_mm=None
            )
            self.hand = compute_hand_view(inputs)  # new design: new design data
            self._notify("hand")
            return self.hand

    def set_hand_target(self, target_mm: object) -> HandView:
        """Solve the selected finger's (theta2, theta6, theta7) for a fingertip target (palm
        frame, mm), theta1 at home. An unreachable target moves the finger to the nearest pose
        found and says so; a non-finite target raises ValueError."""
        with self._lock:
            current = self.hand.inputs
            if current.selected == "all":
                raise ValueError(
                    "the fingertip target drives one finger: select finger 1, 2 or 3 first"
                )
            target = tuple(float(v) for v in np.asarray(target_mm, dtype=float).reshape(-1))
            finger = current.selected_indices[0]
            result = solve_fingertip_ik(
                np.asarray(target), current.params, finger=finger, initial=current.q_array[finger]
            )
            q = current.q_array.copy()
            q[finger] = result.q
            inputs = replace(current, q=_pose_tuple(q), preset="custom", target_mm=target)
            return self._set_hand_inputs(inputs, result)

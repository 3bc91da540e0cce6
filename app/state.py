"""The review state: one object holding what every connected browser sees.

GUI callbacks only call the ``set_*`` methods here; each validates its input (the core raises
on a caller's mistake and the callback shows the message), recomputes what depends on it with
:mod:`kinematics`, stores a new frozen snapshot and tells the listeners (the scene and GUI
updaters). Listeners run under the state's lock, so every client sees the snapshots in order.
"""

from __future__ import annotations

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
    paper: PaperIKResult | None  # computed only when the paper's solver is selected

    @property
    def shown(self) -> CoupledIKResult:
        """The result that drives the finger on screen (the selected solver's)."""
        if self.inputs.solver == "paper" and self.paper is not None:
            return self.paper
        return self.exact


def compute_coupled_view(inputs: CoupledFingerInputs) -> CoupledFingerView:
    """Run the core on ``inputs`` (never raises for an unreachable target)."""
    target = np.asarray(inputs.target_mm, dtype=float)
    exact = solve_ik(target, inputs.params)
    paper = (
        solve_ik_paper(target, inputs.params, dphi=inputs.dphi)
        if inputs.solver == "paper"
        else None
    )
    return CoupledFingerView(inputs=inputs, exact=exact, paper=paper)


Listener = Callable[["ReviewState"], None]


@dataclass
class ReviewState:
    """The shared, mutable review state (one per server)."""

    coupled: CoupledFingerView = field(
        default_factory=lambda: compute_coupled_view(CoupledFingerInputs())
    )
    _listeners: list[Listener] = field(default_factory=list, repr=False)
    _lock: threading.RLock = field(default_factory=threading.RLock, repr=False)

    def subscribe(self, listener: Listener) -> None:
        """Call ``listener(state)`` after every change (and not now)."""
        with self._lock:
            self._listeners.append(listener)

    def _notify(self) -> None:
        for listener in list(self._listeners):
            listener(self)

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
            self._notify()
            return self.coupled

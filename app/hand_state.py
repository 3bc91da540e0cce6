"""The hand's part of the review state: design, per-finger poses, selection, target, map.

Frozen snapshots, recomputed by the core on every change (no physics here): the GUI changes
:class:`HandInputs` through :class:`app.state.ReviewState`, :func:`compute_hand_view` runs
:mod:`kinematics` on them, the scene shows the :class:`HandView`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from kinematics import hand as hand_model
from kinematics import hand_ik
from kinematics.spherical_finger import (
    AssemblyRange,
    ContactForces,
    FingerGeometry,
    SphericalFingerParams,
    StabilityMap,
    assembly_range,
    contact_forces,
    finger_geometry,
    home_configuration,
    stability_map,
)

FINGER_CHOICES = ("all", "1", "2", "3")
GRASP_CHOICES = tuple(hand_model.GRASP_PRESETS)
#: Grid of the GUI's stability map (the figures command uses a finer one).
MAP_SAMPLES = 121
#: Slider ends are kept this far (rad) inside an open assembly interval (the end is a change or
#: dead point where the model is singular).
RANGE_MARGIN = math.radians(0.5)


def _pose_tuple(q: np.ndarray) -> tuple[tuple[float, float, float, float], ...]:
    return tuple(tuple(float(v) for v in row) for row in np.asarray(q, dtype=float))


@dataclass(frozen=True)
class HandInputs:
    """What the users chose for the hand (mm, rad, N).

    Attributes:
        params: the hand (placement of the three fingers and the finger design).
        q: per finger (theta1, theta2, theta6, theta7), rad.
        selected: "all" or "1".."3": which finger the sliders and the target drive.
        f10: actuator force, N.
        preset: the last grasp preset applied ("custom" once a slider moved).
        target_mm: fingertip target of the selected finger, in the palm frame, mm (None: none
            set since the selection changed).
        map_force: which f_i (1..4) the stability map shows.
    """

    params: hand_model.HandParams
    q: tuple[tuple[float, float, float, float], ...]
    selected: str = "all"
    f10: float = 1.0
    preset: str = "neutral"
    target_mm: tuple[float, float, float] | None = None
    map_force: int = 1

    def __post_init__(self) -> None:
        if self.selected not in FINGER_CHOICES:
            raise ValueError(f"selected must be one of {FINGER_CHOICES}; got {self.selected!r}")
        q = np.asarray(self.q, dtype=float)
        if q.shape != (3, 4) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be 3 x 4 finite angles (rad); got {self.q!r}")
        if not (math.isfinite(self.f10) and self.f10 > 0.0):
            raise ValueError(
                f"f10 must be a finite force > 0 N (the actuator pulls); got {self.f10!r}"
            )
        if self.map_force not in (1, 2, 3, 4):
            raise ValueError(f"map_force must be 1, 2, 3 or 4; got {self.map_force!r}")
        if self.target_mm is not None:
            target = np.asarray(self.target_mm, dtype=float)
            if target.shape != (3,) or not np.all(np.isfinite(target)):
                raise ValueError(f"target_mm must be 3 finite numbers (mm); got {self.target_mm!r}")

    @property
    def design(self) -> SphericalFingerParams:
        return self.params.finger

    @property
    def selected_indices(self) -> tuple[int, ...]:
        return (0, 1, 2) if self.selected == "all" else (int(self.selected) - 1,)

    @property
    def q_array(self) -> np.ndarray:
        return np.asarray(self.q, dtype=float)


@dataclass(frozen=True, eq=False)
class DesignData:
    """What depends on the design only (recomputed when it changes)."""

    design: SphericalFingerParams
    home: np.ndarray  # (4,) rad
    ranges: AssemblyRange
    slider_ranges: dict[str, tuple[float, float]]  # rad, closed, inside the assembly intervals
    stability: StabilityMap


def compute_design_data(design: SphericalFingerParams) -> DesignData:
    home = home_configuration(design)
    ranges = assembly_range(design)
    sliders = {}
    for name in ("theta1", "theta2", "theta6", "theta7"):
        low, high = getattr(ranges, name)
        sliders[name] = (low + RANGE_MARGIN, high - RANGE_MARGIN)
    low2, high2 = sliders["theta2"]
    low6, high6 = sliders["theta6"]
    theta2s = np.linspace(low2, high2, MAP_SAMPLES)
    theta6s = np.linspace(low6, high6, MAP_SAMPLES)
    return DesignData(
        design=design,
        home=home,
        ranges=ranges,
        slider_ranges=sliders,
        stability=stability_map(theta2s, theta6s, design),
    )


@dataclass(frozen=True, eq=False)
class HandView:
    """A snapshot: the inputs and what the core computed from them."""

    inputs: HandInputs
    design_data: DesignData
    geometry: FingerGeometry  # batch (3,)
    forces: ContactForces  # batch (3,)
    target: hand_ik.FingertipIKResult | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)


def compute_hand_view(
    inputs: HandInputs,
    design_data: DesignData | None = None,
    target: hand_ik.FingertipIKResult | None = None,
) -> HandView:
    """Run the core on ``inputs`` (never raises for a pose that cannot be assembled)."""
    if design_data is None or design_data.design != inputs.design:
        design_data = compute_design_data(inputs.design)
    q = inputs.q_array
    return HandView(
        inputs=inputs,
        design_data=design_data,
        geometry=finger_geometry(q, inputs.design),
        forces=contact_forces(q, inputs.design, f10=inputs.f10),
        target=target,
    )


def default_hand_inputs() -> HandInputs:
    params = hand_model.HandParams()
    q = hand_model.grasp_configuration("neutral", params)
    return HandInputs(params=params, q=_pose_tuple(q))


__all__ = [
    "FINGER_CHOICES",
    "GRASP_CHOICES",
    "DesignData",
    "HandInputs",
    "HandView",
    "compute_design_data",
    "compute_hand_view",
    "default_hand_inputs",
]

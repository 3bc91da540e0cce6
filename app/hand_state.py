"""The hand's shared part of the review state: the hand (design, placement), poses, f10.

Frozen snapshots, recomputed by the core on every change (no physics here): the GUI changes
:class:`HandInputs` through :class:`app.state.ReviewState`, :func:`compute_hand_view` runs
:mod:`kinematics` on them, the scene and every person's panel show the :class:`HandView`. What
one person chooses to look at (the finger their sliders drive, the map's force, display toggles,
a typed fingertip target) is theirs (:mod:`app.session`), not part of this state.

Each finger's pose gets one status (:meth:`HandView.finger_status`), the first that applies of:
cannot be assembled; a joint past its stop (``outside_joint_limits``, from
:attr:`kinematics.hand.HandParams.joint_limits`); links that interfere (``interference``, from
:func:`kinematics.interference.pose_interference`, with the worst pair named); then the status of
the contact forces (ok, singular, near singular).

Everything is computed in the palm frame H (:func:`kinematics.hand.hand_pose`: one evaluation of
the three fingers), which the interference check reuses. A change of some fingers' joints (a
slider) recomputes only those fingers' poses and forces, and only the interference pairs that
involve them (:func:`compute_hand_view` given the previous view): the result is the same.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from kinematics import hand as hand_model
from kinematics.hand import HandPose, hand_pose, hand_pose_update
from kinematics.interference import InterferenceResult, pose_interference
from kinematics.spherical_finger import (
    LINK_NAMES,
    AssemblyRange,
    ContactForces,
    SphericalFingerParams,
    assembly_range,
    contact_forces,
    home_configuration,
)

from . import checks

JOINTS = ("theta1", "theta2", "theta6", "theta7")
FINGER_CHOICES = ("all", "1", "2", "3")
GRASP_CHOICES = tuple(hand_model.GRASP_PRESETS)
#: What :attr:`HandInputs.preset` may be: a grasp preset, "custom" (a joint moved) or "home".
PRESETS = ("custom", "home", *GRASP_CHOICES)
#: Slider ends are kept this far (rad) inside an open assembly interval (the end is a change or
#: dead point where the model is singular); used only where the hand gives no joint stop.
RANGE_MARGIN = math.radians(0.5)
#: A joint this far (rad) past its stop is rounding, not a violation.
LIMIT_SLACK = 1e-9


def _pose_tuple(q: np.ndarray) -> tuple[tuple[float, float, float, float], ...]:
    return tuple(tuple(float(v) for v in row) for row in np.asarray(q, dtype=float))


@dataclass(frozen=True)
class HandInputs:
    """What the reviewers share for the hand (mm, rad, N).

    Attributes:
        params: the hand (placement of the three fingers, their design and joint stops).
        q: per finger (theta1, theta2, theta6, theta7), rad.
        f10: actuator force, N.
        preset: the last grasp preset applied ("custom" once a joint moved, "home" after a
            reset).
    """

    params: hand_model.HandParams
    q: tuple[tuple[float, float, float, float], ...]
    f10: float = 1.0
    preset: str = "neutral"

    def __post_init__(self) -> None:
        """Checks every field (:mod:`app.checks`: TypeError for a wrong type, ValueError for a
        value against its rule) and stores q as a tuple of Python floats, f10 as a float."""
        if not isinstance(self.params, hand_model.HandParams):
            raise TypeError(f"params must be a HandParams; got {type(self.params).__name__}")
        q = checks.reals("q (3 x 4 angles, rad)", self.q, (3, 4))
        f10 = checks.real("f10", self.f10)
        if not f10 > 0.0:
            raise ValueError(f"f10 must be a finite force > 0 N (the actuator pulls); got {f10!r}")
        checks.choice("preset", self.preset, PRESETS)
        object.__setattr__(self, "q", _pose_tuple(q))
        object.__setattr__(self, "f10", f10)

    @property
    def design(self) -> SphericalFingerParams:
        return self.params.finger

    @property
    def q_array(self) -> np.ndarray:
        return np.asarray(self.q, dtype=float)


@dataclass(frozen=True, eq=False)
class DesignData:
    """What depends on the hand's design and placement only (recomputed when they change)."""

    params: hand_model.HandParams
    home: np.ndarray  # (4,) rad
    ranges: AssemblyRange
    limits: np.ndarray  # (4, 2) rad: the joint stops the sliders, the IK and the presets keep
    #: rad, closed: the slider range of each joint (its stops; where the hand gives none, i.e.
    #: a zero-width stop, the assembly interval less a margin).
    slider_ranges: dict[str, tuple[float, float]]
    #: per joint: True if the slider range is the hand's joint stop (not an assembly interval)
    stopped: dict[str, bool]

    @property
    def design(self) -> SphericalFingerParams:
        return self.params.finger


def compute_design_data(params: hand_model.HandParams) -> DesignData:
    design = params.finger
    home = home_configuration(design)
    ranges = assembly_range(design)
    limits = np.asarray(params.joint_limits, dtype=float)
    sliders: dict[str, tuple[float, float]] = {}
    stopped: dict[str, bool] = {}
    for index, name in enumerate(JOINTS):
        low, high = (float(v) for v in limits[index])
        if high - low > 1e-12:
            sliders[name] = (low, high)
            stopped[name] = True
        else:  # no stop given (the hand keeps this joint at home): the assembly interval
            low, high = getattr(ranges, name)
            sliders[name] = (low + RANGE_MARGIN, high - RANGE_MARGIN)
            stopped[name] = False
    return DesignData(
        params=params,
        home=home,
        ranges=ranges,
        limits=limits,
        slider_ranges=sliders,
        stopped=stopped,
    )


@dataclass(frozen=True, eq=False)
class HandView:
    """A snapshot: the inputs and what the core computed from them (batch (3,) per finger)."""

    inputs: HandInputs
    design_data: DesignData
    pose: HandPose  # batch (): the three fingers in the palm frame H
    forces: ContactForces  # batch (3,)
    statuses: tuple[str, str, str]  # per finger, see the module docstring
    reasons: tuple[str, str, str]
    #: per finger: names of its links that interfere (empty if none)
    colliding: tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]
    interference: InterferenceResult
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def fingertips(self) -> np.ndarray:
        """(3, 3) mm: the fingertips in the palm frame."""
        return np.asarray(self.pose.fingertips)

    def finger_status(self, finger: int) -> str:
        return self.statuses[finger]

    def forces_shown(self, finger: int) -> bool:
        """The forces of ``finger`` are meaningful numbers (its pose is a valid grasp pose)."""
        return self.statuses[finger] == "ok" and bool(self.forces.ok[finger])


def limit_violations(q: np.ndarray, data: DesignData) -> list[str]:
    """Per finger: "" or a sentence naming the joints past their stops (degrees)."""
    reasons = []
    for row in np.asarray(q, dtype=float).reshape(-1, 4):
        bad = []
        for index, name in enumerate(JOINTS):
            if not data.stopped[name]:
                continue
            low, high = data.limits[index]
            value = float(row[index])
            if value < low - LIMIT_SLACK or value > high + LIMIT_SLACK:
                bad.append(
                    f"{name} = {math.degrees(value):.1f}° is outside its stops "
                    f"[{math.degrees(low):.1f}°, {math.degrees(high):.1f}°]"
                )
        reasons.append("; ".join(bad))
    return reasons


def _interference(result: InterferenceResult) -> list[tuple[str, str, tuple[str, ...]]]:
    """Per finger: (status, reason: its worst interfering pair in words, its colliding links)."""
    statuses = [str(s) for s in np.asarray(result.finger_status).reshape(-1)]
    flags = np.asarray(result.colliding_links).reshape(3, len(LINK_NAMES))
    pairs = result.pairs if statuses.count("interference") else ()
    out = []
    for finger in range(3):
        status = statuses[finger]
        reason = ""
        if status == "interference":
            mine = [p for p in pairs if finger in (p.finger_a, p.finger_b)]
            reason = mine[0].description if mine else str(result.reason)
        names = tuple(name for name, hit in zip(LINK_NAMES, flags[finger], strict=True) if hit)
        out.append((status, reason, names))
    return out


def _merge_rows(previous, new, rows: list[int]):
    """A copy of the batched result ``previous`` (a frozen dataclass of arrays with the finger
    axis first, e.g. :class:`ContactForces` of batch (3,)) whose rows ``rows`` are ``new``'s
    (the same type, batch (len(rows),)); scalars and the rest are ``previous``'."""
    changes = {}
    for item in dataclasses.fields(previous):
        old, fresh = getattr(previous, item.name), getattr(new, item.name)
        if dataclasses.is_dataclass(old):
            changes[item.name] = _merge_rows(old, fresh, rows)
        elif isinstance(old, np.ndarray) and old.ndim >= 1:
            if old.dtype.kind in "US":  # text: rebuilt (a fixed-width copy would cut it)
                text = [str(v) for v in old]
                for row, finger in enumerate(rows):
                    text[finger] = str(fresh[row])
                value = np.array(text)
            else:
                value = np.array(old)
                value[rows] = fresh
            value.setflags(write=False)
            changes[item.name] = value
    return dataclasses.replace(previous, **changes)


def _moved_fingers(inputs: HandInputs, previous: HandView | None) -> list[int] | None:
    """The fingers whose joints differ from ``previous``' when nothing else differs (same
    hand, f10), else None (everything is computed again)."""
    if previous is None:
        return None
    before = previous.inputs
    if before.params is not inputs.params and before.params != inputs.params:
        return None
    if before.f10 != inputs.f10:
        return None
    return [i for i in range(3) if inputs.q[i] != before.q[i]]


def compute_hand_view(
    inputs: HandInputs,
    design_data: DesignData | None = None,
    previous: HandView | None = None,
) -> HandView:
    """Run the core on ``inputs`` (never raises for a pose that cannot be assembled).

    ``previous``: a view this one may start from: where only some fingers' joints differ
    from its inputs (same hand and f10), only those fingers are evaluated (pose, forces) and
    only the interference pairs that involve them; the view is the same as without it."""
    if design_data is None or design_data.params != inputs.params:
        design_data = compute_design_data(inputs.params)
    q = inputs.q_array
    moved = _moved_fingers(inputs, previous)
    if moved is None or previous is None:
        pose = hand_pose(q, inputs.params)
        forces = contact_forces(q, inputs.design, f10=inputs.f10)
        result = pose_interference(pose, inputs.params)
    else:
        pose = hand_pose_update(previous.pose, q, inputs.params, moved)
        forces = previous.forces
        if moved:
            fresh = contact_forces(q[moved], inputs.design, f10=inputs.f10)
            forces = _merge_rows(previous.forces, fresh, moved)
        result = pose_interference(
            pose, inputs.params, previous=previous.interference, changed=tuple(moved)
        )
    interference = _interference(result)
    limits = limit_violations(q, design_data)
    statuses, reasons, colliding = [], [], []
    for finger in range(3):
        names: tuple[str, ...] = ()
        if not bool(pose.ok[finger]):
            status, reason = str(pose.status[finger]), str(pose.reason[finger])
        elif limits[finger]:
            status, reason = "outside_joint_limits", limits[finger]
        elif interference[finger][0] == "interference":
            status, reason, names = interference[finger]
        else:
            status, reason = str(forces.status[finger]), str(forces.reason[finger])
        statuses.append(status)
        reasons.append(reason)
        colliding.append(names)
    return HandView(
        inputs=inputs,
        design_data=design_data,
        pose=pose,
        forces=forces,
        statuses=tuple(statuses),  # type: ignore[arg-type]
        reasons=tuple(reasons),  # type: ignore[arg-type]
        colliding=tuple(colliding),  # type: ignore[arg-type]
        interference=result,
    )


def default_hand_inputs() -> HandInputs:
    params = hand_model.HandParams()
    q = hand_model.grasp_configuration("neutral", params)
    return HandInputs(params=params, q=_pose_tuple(q))


__all__ = [
    "FINGER_CHOICES",
    "GRASP_CHOICES",
    "JOINTS",
    "PRESETS",
    "DesignData",
    "HandInputs",
    "HandView",
    "compute_design_data",
    "compute_hand_view",
    "default_hand_inputs",
    "limit_violations",
]

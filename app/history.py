"""Who changed what in the shared review, and Undo: a history of snapshots of the review's inputs.

Every change to the shared review state (:class:`app.state.ReviewState`) ends in its
``_notify``, which hands the new inputs to :meth:`ReviewHistory.observe`: the history compares
them with the inputs it saw last and records one :class:`Change` (the snapshot *before*, the one
*after*, who made it, with which control, when, and a sentence saying what changed). Undo puts
the last change's *before* snapshot back: it is generic, it knows nothing of sliders or files.

What is undoable: every change of the shared review's inputs, i.e. of
:class:`app.state.ReviewInputs`: the pose of each finger (sliders, the map's sliders, grasp
presets, reset, the fingertip target and its gizmo), f10, the finger design (Apply in the
design editor, a cell or a suggestion loaded by the Design explorer, a review loaded from a
file), the coupled finger's target, solver, parameter set, dphi and comparison, and the grasp
settings (the object, its place and size, the start preset, f10, mu, steps, a grasp case; not
the closing's result, which a change of them drops, nor a person's playback). What is not:
what each person only looks at (their finger choice, display toggles, camera, the map's force,
the tour) and what leaves the review unchanged (saving, exporting). Undo is shared, like
the review: it reverts the last change whoever made it, and the activity line says whose.

Who made a change comes from :func:`acting`, a per-thread context that the app's guarded GUI
callbacks (:func:`app.errors.guarded`) open around every callback with the person's name and the
control; a change made outside any context (a script, a test) is attributed to nobody. A burst
of changes by the same person with the same control (a slider being dragged, a gizmo moved) is
one change: consecutive changes with the same (who, control) less than
:data:`COALESCE_SECONDS` apart are merged, so one Undo reverts the whole drag.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Changes by the same person with the same control closer together than this (s) are one.
COALESCE_SECONDS = 1.5
#: How many changes Undo can walk back.
HISTORY_DEPTH = 100

_JOINT_NAMES = ("θ1", "θ2", "θ6", "θ7")


@dataclass(frozen=True)
class Actor:
    """Who is changing the review (a person's name) and with what (a control, or a label such
    as "loaded review.json" that then replaces the described change in the activity line)."""

    who: str | None = None
    what: str | None = None
    label: str | None = None


_LOCAL = threading.local()


@contextlib.contextmanager
def acting(who: str | None, what: str | None = None, label: str | None = None) -> Iterator[None]:
    """Attribute the review changes made inside the block (this thread) to ``who``."""
    previous = getattr(_LOCAL, "actor", None)
    _LOCAL.actor = Actor(who, what, label)
    try:
        yield
    finally:
        _LOCAL.actor = previous


def current_actor() -> Actor:
    """The innermost :func:`acting` context of this thread (an empty Actor outside any)."""
    return getattr(_LOCAL, "actor", None) or Actor()


@dataclass(frozen=True)
class Change:
    """One change of the shared review: its inputs before and after, and its attribution."""

    before: Any  # app.state.ReviewInputs
    after: Any
    who: str | None
    what: str | None
    label: str | None
    started: float  # time.time() of its first step
    updated: float  # time.time() of its last step (a drag merges several)
    description: str

    def text(self) -> str:
        """One line: "Alice: θ2 of finger 1 −109.5° → −100.0°"."""
        who = self.who or "someone"
        return f"{who}: {self.label or self.description}"


@dataclass(frozen=True)
class Event:
    """What the activity line shows: a change, or an undo of one."""

    kind: str  # "change" or "undo"
    change: Change
    who: str | None  # who made the change, or who undid it
    at: float

    def text(self) -> str:
        clock = time.strftime("%H:%M:%S", time.localtime(self.at))
        if self.kind == "undo":
            whose = self.change.who or "someone"
            what = self.change.label or self.change.description
            return f"{self.who or 'someone'} undid {whose}'s change ({what}) · {clock}"
        return f"{self.change.text()} · {clock}"


Listener = Callable[[Event], None]


@dataclass
class ReviewHistory:
    """The changes of one review state, newest last (at most :data:`HISTORY_DEPTH`)."""

    changes: list[Change] = field(default_factory=list)
    last_event: Event | None = None
    _seen: Any = None  # the inputs at the last observe
    _replaying: bool = False
    _listeners: list[Listener] = field(default_factory=list)
    _clock: Callable[[], float] = time.time

    def reset(self, inputs: Any) -> None:
        """Start from ``inputs`` with no changes (the state's first snapshot)."""
        self._seen = inputs
        self.changes.clear()
        self.last_event = None

    def subscribe(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def _tell(self, event: Event) -> None:
        self.last_event = event
        for listener in list(self._listeners):
            listener(event)

    def observe(self, inputs: Any) -> Change | None:
        """The state's inputs after a notification: record the change since the last one
        (merged into the previous change when it continues it), or nothing if they are equal
        (e.g. the second notification of a change that touched two parts)."""
        before = self._seen
        if before is None or inputs == before:
            self._seen = inputs
            return None
        self._seen = inputs
        if self._replaying:
            return None
        actor = current_actor()
        now = self._clock()
        last = self.changes[-1] if self.changes else None
        if (
            last is not None
            and actor.who is not None
            and (actor.who, actor.what, actor.label) == (last.who, last.what, last.label)
            and actor.label is None
            and now - last.updated < COALESCE_SECONDS
        ):
            change = Change(
                before=last.before, after=inputs, who=last.who, what=last.what, label=None,
                started=last.started, updated=now, description=describe(last.before, inputs),
            )  # fmt: skip
            self.changes[-1] = change
        else:
            change = Change(
                before=before, after=inputs, who=actor.who, what=actor.what, label=actor.label,
                started=now, updated=now, description=describe(before, inputs),
            )  # fmt: skip
            self.changes.append(change)
            del self.changes[:-HISTORY_DEPTH]
        self._tell(Event("change", change, change.who, now))
        return change

    @property
    def can_undo(self) -> bool:
        return bool(self.changes)

    def peek(self) -> Change | None:
        return self.changes[-1] if self.changes else None

    @contextlib.contextmanager
    def replaying(self) -> Iterator[None]:
        """Within the block, observed inputs are not recorded (an undo restoring a snapshot)."""
        self._replaying = True
        try:
            yield
        finally:
            self._replaying = False

    def pop(self) -> Change | None:
        return self.changes.pop() if self.changes else None

    def undone(self, change: Change, who: str | None) -> None:
        """Tell the listeners that ``change`` was undone by ``who``."""
        self._tell(Event("undo", change, who, self._clock()))


# -- what changed, in words ------------------------------------------------------------------


def _deg(value: float) -> str:
    text = f"{math.degrees(value):.1f}"
    if float(text) == 0.0:
        text = text.lstrip("-")
    return text.replace("-", "−") + "°"


def _short(value: float) -> str:
    return f"{round(float(value), 9) + 0.0:.6g}".replace("-", "−")


def _pose_words(before: np.ndarray, after: np.ndarray) -> list[str]:
    moved = np.abs(after - before) > 1e-12  # (3, 4)
    if not moved.any():
        return []
    fingers = [f for f in range(3) if moved[f].any()]
    joints = [j for j in range(4) if moved[:, j].any()]
    if len(fingers) == 1 and len(joints) == 1:
        f, j = fingers[0], joints[0]
        return [f"{_JOINT_NAMES[j]} of finger {f + 1} {_deg(before[f, j])} → {_deg(after[f, j])}"]
    names = ", ".join(_JOINT_NAMES[j] for j in joints)
    which = "all three fingers" if len(fingers) == 3 else (
        "fingers " + " and ".join(str(f + 1) for f in fingers) if len(fingers) > 1
        else f"finger {fingers[0] + 1}"
    )  # fmt: skip
    return [f"{names} of {which}"]


def _design_words(before: Any, after: Any) -> list[str]:
    from .inputs import DESIGN_FIELDS

    words = []
    for design_field in DESIGN_FIELDS:
        old, new = getattr(before, design_field.name), getattr(after, design_field.name)
        if old == new:
            continue
        unit = "" if design_field.choices else (
            "°" if design_field.unit == "deg" else f" {design_field.unit}"
        )  # fmt: skip
        words.append(
            f"{design_field.name} {design_field.format(old)} → {design_field.format(new)}{unit}"
        )
    if len(words) > 3:
        words = [*words[:3], f"{len(words) - 3} more"]
    return ["design: " + ", ".join(words)] if words else ["design"]


def _grasp_words(before: Any, after: Any) -> str:
    """The grasp settings' change (two :class:`app.grasp_state.GraspSettings`) in words."""
    if before is None or after is None:
        return "grasp settings"
    if after.case != before.case and after.case != "custom":
        return f"grasp: the {after.case} case"
    words = []
    if after.object != before.object:
        words.append(after.object.describe())
    if after.start != before.start:
        words.append(f"start {after.start}")
    if after.f10 != before.f10:
        words.append(f"f10 {_short(before.f10)} → {_short(after.f10)} N")
    if after.mu != before.mu:
        words.append(f"μ {_short(before.mu)} → {_short(after.mu)}")
    if after.steps != before.steps:
        words.append(f"{after.steps} steps")
    return "grasp: " + (", ".join(words) if words else "settings")


def describe(before: Any, after: Any) -> str:
    """A few words for the change from ``before`` to ``after`` (two ReviewInputs)."""
    parts: list[str] = []
    hand_a, hand_b = before.hand, after.hand
    if hand_a.params != hand_b.params:
        if hand_a.params.finger != hand_b.params.finger:
            parts += _design_words(hand_a.params.finger, hand_b.params.finger)
        else:
            parts.append("the hand's placement")
    if hand_b.preset != hand_a.preset and hand_b.preset not in ("custom",):
        parts.append("home pose" if hand_b.preset == "home" else f"{hand_b.preset} grasp")
    elif hand_a.params == hand_b.params:
        parts += _pose_words(hand_a.q_array, hand_b.q_array)
    if hand_a.f10 != hand_b.f10:
        parts.append(f"f10 {_short(hand_a.f10)} → {_short(hand_b.f10)} N")
    coupled_a, coupled_b = before.coupled, after.coupled
    if coupled_a != coupled_b:
        words = []
        if coupled_a.target_mm != coupled_b.target_mm:
            target = ", ".join(_short(v) for v in coupled_b.target_mm)
            words.append(f"target ({target}) mm")
        if coupled_a.parameter_set != coupled_b.parameter_set:
            words.append(f"parameters {coupled_b.parameter_set.replace('_', ' ')}")
        if coupled_a.solver != coupled_b.solver:
            words.append(f"solver {coupled_b.solver}")
        if coupled_a.dphi != coupled_b.dphi:
            words.append(f"dphi {_short(coupled_b.dphi)} rad")
        if coupled_a.compare != coupled_b.compare:
            words.append("comparing both solvers" if coupled_b.compare else "one solver")
        parts.append("coupled finger: " + ", ".join(words))
    grasp_a, grasp_b = getattr(before, "grasp", None), getattr(after, "grasp", None)
    if grasp_a != grasp_b:
        parts.append(_grasp_words(grasp_a, grasp_b))
    return "; ".join(parts) if parts else "no visible change"


__all__ = [
    "COALESCE_SECONDS",
    "HISTORY_DEPTH",
    "Actor",
    "Change",
    "Event",
    "ReviewHistory",
    "acting",
    "current_actor",
    "describe",
]

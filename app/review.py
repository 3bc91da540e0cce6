"""Review files: the shared review as a versioned JSON document, validated before it is used.

A review file keeps what a design review decided, to send, archive or open again
(``fingerviz --review FILE``, or *Load review* in the page). :class:`ReviewDocument` is the
frozen, validated content; :meth:`ReviewDocument.to_json` writes it and
:meth:`ReviewDocument.from_json` reads it back, refusing a file that is not one, with the reason
in one line (:class:`ReviewFileError`): the review in use is then kept.

The format (version :data:`VERSION`; core units: mm, rad, N)::

    {
      "format": "fingerviz-review",          # identifies the file
      "version": 2,                          # this layout
      "units": {"length": "mm", "angle": "rad", "force": "N"},
      "saved_by": "fingerviz 0.1.0",         # informational
      "saved_at": "2025-01-31T14:03:12Z",    # informational (UTC)
      "design": {"l1": 61.0, ..., "alpha": 1.4835, ..., "p8_side": "dorsal"},
      "hand": {"pose": [[theta1, theta2, theta6, theta7], x 3 fingers], "f10": 1.0,
               "preset": "neutral"},
      "coupled": {"parameter_set": "table_i", "target_mm": [-8.0, 0.0, 106.0],
                  "solver": "exact", "dphi": 0.01, "compare": false},
      "grasp": {"version": 1, "settings": {          # optional (written by this fingerviz)
        "object": {"kind": "sphere", "centre_mm": [0, 0, 70], "sphere_radius_mm": 19.0,
                   "cylinder_radius_mm": 7.0, "cylinder_half_length_mm": 70.0,
                   "cylinder_axis": "y", "box_half_extents_mm": [12, 12, 12],
                   "mesh": null, "mesh_unit": "mm"},
        "start": "spherical", "f10": 0.2, "mu": 0.5, "steps": 100, "case": "sphere"}}
    }

* ``design``: every field of :class:`kinematics.spherical_finger.SphericalFingerParams` (Table 1
  and the assumptions the paper leaves open), lengths in mm and angles in rad; each within the
  design editor's range (:data:`app.inputs.DESIGN_FIELDS`), then validated by
  ``SphericalFingerParams`` itself (its loops must close at home) and by the hand
  (:class:`kinematics.hand.HandParams`: its joint stops must assemble).
* ``hand.pose``: per finger (theta1, theta2, theta6, theta7) rad, within the joint stops
  (:attr:`kinematics.hand.HandParams.joint_limits` of the hand with that design);
  ``hand.f10`` in (0, 1000] N; ``hand.preset`` the last grasp preset ("neutral",
  "cylindrical", "spherical"), "home" or "custom".
* ``coupled``: the coupled finger's parameter set ("table_i", "table_ii"), target within
  300 mm of its base on each axis, solver ("exact", "paper"), the paper's dphi in (0, 0.5]
  rad, and whether both solvers are compared.
* ``grasp``: the Grasp panel's settings (:class:`app.grasp_state.GraspSettings`), with their
  own layout version (:data:`app.grasp_state.SETTINGS_VERSION`): the object (its ``kind``,
  sphere, cylinder, box or mesh, and every kind's sizes, so switching kind keeps them, as in
  the panel), its centre in the palm frame within 300 mm on each axis, sizes in (0, 300] mm,
  a cylinder's axis x, y or z, the start preset the fingers close from, the stall force f10 in
  (0, 1000] N, the friction mu in [0, 10], the number of steps in [10, 400], and the grasp case
  the settings came from ("custom" once changed); the object must be clear of the palm and of
  every finger at the start preset of this file's hand (the core's check, as the panel's).
  **An uploaded mesh is stored by content**: ``mesh`` is ``{"name", "vertices": [[x, y, z],
  ...] (in its ``mesh_unit``), "faces": [[i, j, k], ...]}``, at most
  :data:`app.grasp_state.MAX_MESH_FACES` triangles (the upload's own limit) and three times as
  many vertices, closed and oriented (:class:`kinematics.grasp.MeshObject` checks it again), so
  a saved review closes on the same object anywhere; such a file stays well under
  :data:`MAX_BYTES` (with 1,936 triangles: 129 kB, measured by ``tests/test_review.py``), and
  a file that would not is refused when saved, never written unreadable. The name is only
  shown. The section is optional: a file without it leaves the grasp settings in use as they
  are. The grasp
  panel's latest closing is a result, not an input: it is not saved (close the hand again).
  The codec is registered (:func:`register_grasp_codec`) at the end of this module;
  without one (a test), a file's grasp section is kept as JSON and not applied.

Every key is checked: a missing or unknown key, a wrong type (a bool is not a number), a
non-finite number (JSON has none, and ``NaN`` / ``Infinity`` tokens are refused), duplicate keys
or a file over :data:`MAX_BYTES` is refused with the key's path and the rule.

Versions: :data:`VERSION` is written. Version 1, the first draft of this format (angles in
degrees: ``design`` angles and ``hand.pose_deg``; no ``preset``, ``coupled.dphi``,
``coupled.compare`` or ``grasp``), is migrated on reading, with a message saying so
(:attr:`ReviewDocument.messages`); a newer version is refused (this fingerviz cannot know its
meaning).

Nothing here touches the file system except :func:`read_review_file` (the command line's
``--review FILE``); an upload is parsed in memory and its name is only ever shown, never used as
a path.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from kinematics.grasp import GRASP_CASES
from kinematics.hand import GRASP_NAMES, HandParams
from kinematics.spherical_finger import SphericalFingerParams

from .coupled_panel import COUPLED_TARGET_RANGE, DPHI_RANGE
from .grasp_panel import F10_RANGE as GRASP_F10_RANGE
from .grasp_panel import MU_RANGE, POSITION_RANGE, SIZE_RANGE
from .grasp_state import (
    AXES,
    MAX_MESH_FACES,
    MESH_UNITS,
    OBJECT_KINDS,
    OBJECT_LABELS,
    SETTINGS_VERSION,
    STEPS_RANGE,
    GraspObjectSpec,
    GraspSettings,
    MeshData,
    check_clear,
)
from .hand_panel import F10_RANGE
from .hand_state import GRASP_CHOICES, JOINTS, HandInputs, _pose_tuple
from .inputs import FIELDS_BY_NAME, translate_core_message
from .state import COUPLED_PARAMETER_SETS, SOLVERS, CoupledFingerInputs, ReviewInputs

FORMAT = "fingerviz-review"
#: The version this fingerviz writes (and the newest it reads).
VERSION = 2
#: The oldest version it reads (and migrates).
OLDEST_VERSION = 1
#: A review file is a few kB; anything larger than this is refused unread (bytes).
MAX_BYTES = 1_048_576
UNITS = {"length": "mm", "angle": "rad", "force": "N"}
PRESETS = ("custom", "home", *GRASP_CHOICES)
#: How far (rad) a joint may stand past its stop and still count as at it (rounding).
LIMIT_SLACK = 1e-9

DESIGN_NAMES = tuple(f.name for f in fields(SphericalFingerParams))
#: The design fields that are angles (rad in version 2, degrees in version 1).
DESIGN_ANGLES = tuple(name for name in DESIGN_NAMES if FIELDS_BY_NAME[name].unit == "deg")
DESIGN_CHOICES = tuple(name for name in DESIGN_NAMES if FIELDS_BY_NAME[name].choices)


class ReviewFileError(ValueError):
    """A file that is not a review this fingerviz can use; the message is one line saying why."""


# -- the grasp section ---------------------------------------------------------------------


@dataclass(frozen=True)
class GraspSection:
    """The optional grasp section: its own version and its settings, as canonical JSON text
    (so the document stays frozen and comparable)."""

    version: int
    settings_json: str

    @property
    def settings(self) -> dict[str, Any]:
        return json.loads(self.settings_json)

    @classmethod
    def of(cls, version: int, settings: Mapping[str, Any]) -> GraspSection:
        return cls(version, _canonical(settings))


@dataclass(frozen=True)
class GraspCodec:
    """How a grasp panel's settings go in and out of a review file.

    Attributes:
        version: the version of the settings' dict layout it writes (and the newest it reads).
        to_dict: settings -> a JSON-compatible dict.
        from_dict: (dict, version) -> settings; raises ValueError naming the bad entry.
        check: (settings, hand) -> None, or ValueError when the file's hand cannot take
            these settings (None: no check).
    """

    version: int
    to_dict: Callable[[Any], dict[str, Any]]
    from_dict: Callable[[dict[str, Any], int], Any]
    check: Callable[[Any, HandParams], None] | None = None


_GRASP_CODEC: GraspCodec | None = None


def register_grasp_codec(codec: GraspCodec | None) -> None:
    """Let review files carry the grasp settings (the grasp panel calls this once)."""
    global _GRASP_CODEC
    _GRASP_CODEC = codec


def grasp_codec() -> GraspCodec | None:
    return _GRASP_CODEC


# -- the document --------------------------------------------------------------------------


@dataclass(frozen=True)
class ReviewDocument:
    """A review: what the reviewers share, validated (see the module docstring for the rules).

    Attributes:
        design: the finger design of the three fingers.
        pose: per finger (theta1, theta2, theta6, theta7), rad, ``(3, 4)`` as tuples.
        f10: the actuator force, N.
        preset: the last grasp preset ("custom" once a joint moved).
        coupled: the coupled finger's inputs.
        grasp: the grasp section, or None.
        messages: what reading the file had to say (a migration); not part of the content.
    """

    design: SphericalFingerParams
    pose: tuple[tuple[float, float, float, float], ...]
    f10: float = 1.0
    preset: str = "custom"
    coupled: CoupledFingerInputs = field(default_factory=CoupledFingerInputs)
    grasp: GraspSection | None = None
    messages: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.design, SphericalFingerParams):
            raise TypeError(
                f"design must be a SphericalFingerParams; got {type(self.design).__name__}"
            )
        pose = np.asarray(self.pose, dtype=float)
        if pose.shape != (3, 4) or not np.all(np.isfinite(pose)):
            raise ValueError(f"pose must be 3 x 4 finite angles (rad); got {self.pose!r}")
        object.__setattr__(self, "pose", _pose_tuple(pose))
        check_pose(pose, hand_for(self.design), "hand.pose")
        object.__setattr__(self, "f10", float(self.f10))
        if not F10_RANGE.contains(self.f10):
            raise ValueError(f"hand.f10 = {self.f10!r} N must lie in {F10_RANGE.describe('N')}")
        if self.preset not in PRESETS:
            raise ValueError(f"hand.preset must be one of {PRESETS}; got {self.preset!r}")
        if not isinstance(self.coupled, CoupledFingerInputs):
            raise TypeError(
                f"coupled must be a CoupledFingerInputs; got {type(self.coupled).__name__}"
            )
        for axis, value in zip("xyz", self.coupled.target_mm, strict=True):
            if not COUPLED_TARGET_RANGE.contains(float(value)):
                raise ValueError(
                    f"coupled.target_mm {axis} = {value!r} mm must lie in "
                    f"{COUPLED_TARGET_RANGE.describe('mm')}"
                )
        if self.grasp is not None and not isinstance(self.grasp, GraspSection):
            raise TypeError(f"grasp must be a GraspSection; got {type(self.grasp).__name__}")

    # -- from and to the state --------------------------------------------------------
    @classmethod
    def from_inputs(cls, inputs: ReviewInputs) -> ReviewDocument:
        """The document of a snapshot of the review state.

        Raises:
            ValueError: the snapshot cannot be saved (a scripted pose past a joint stop).
        """
        hand = inputs.hand
        grasp = None
        codec = grasp_codec()
        if inputs.grasp is not None and codec is not None:
            grasp = GraspSection.of(codec.version, codec.to_dict(inputs.grasp))
        return cls(
            design=hand.design, pose=hand.q, f10=hand.f10, preset=hand.preset,
            coupled=inputs.coupled, grasp=grasp,
        )  # fmt: skip

    def to_inputs(self, base: ReviewInputs) -> ReviewInputs:
        """The snapshot to restore: ``base``'s hand placement with this design, pose, f10,
        preset, coupled finger and (when a grasp panel reads them) grasp settings; without a
        grasp section, or without a grasp panel, ``base``'s grasp settings are kept."""
        params = base.hand.params
        if params.finger != self.design:
            params = hand_for(self.design, params)
        hand = HandInputs(params=params, q=self.pose, f10=self.f10, preset=self.preset)
        grasp = base.grasp
        codec = grasp_codec()
        if self.grasp is not None and codec is not None:
            grasp = codec.from_dict(self.grasp.settings, self.grasp.version)
        return ReviewInputs(hand=hand, coupled=self.coupled, grasp=grasp)

    def summary(self) -> str:
        """A few words for the activity line: the design and the pose."""
        words = f"{design_words(self.design)}, {self.preset} pose, f10 = {self.f10:g} N"
        codec = grasp_codec()
        if self.grasp is not None and codec is not None:
            settings = codec.from_dict(self.grasp.settings, self.grasp.version)
            words += f", grasp on a {OBJECT_LABELS[settings.object.kind]}"
        return words

    # -- JSON --------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        from importlib.metadata import PackageNotFoundError, version

        try:
            saved_by = f"fingerviz {version('fingerviz')}"
        except PackageNotFoundError:
            saved_by = "fingerviz"
        design = {name: _json_value(getattr(self.design, name)) for name in DESIGN_NAMES}
        document: dict[str, Any] = {
            "format": FORMAT,
            "version": VERSION,
            "units": dict(UNITS),
            "saved_by": saved_by,
            "saved_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "design": design,
            "hand": {
                "pose": [list(row) for row in self.pose],
                "f10": self.f10,
                "preset": self.preset,
            },
            "coupled": {
                "parameter_set": self.coupled.parameter_set,
                "target_mm": [float(v) for v in self.coupled.target_mm],
                "solver": self.coupled.solver,
                "dphi": float(self.coupled.dphi),
                "compare": bool(self.coupled.compare),
            },
        }
        if self.grasp is not None:
            document["grasp"] = {"version": self.grasp.version, "settings": self.grasp.settings}
        return document

    def to_json(self) -> str:
        """The file's text (UTF-8 JSON; floats written so that they read back exactly; a list
        of numbers on one line: a pose row, a target, a mesh's vertex or face).

        Raises:
            ValueError: the text would be over :data:`MAX_BYTES` (it could not be read back).
        """
        text = json.dumps(self.to_dict(), indent=2, ensure_ascii=False, allow_nan=False)
        text = _NUMBER_LIST.sub(_one_line, text) + "\n"
        size = len(text.encode("utf-8"))
        if size > MAX_BYTES:
            raise ValueError(
                f"the review would be {size:,} bytes, over the {MAX_BYTES:,} a review file may "
                "have (the uploaded mesh is too large to save)"
            )
        return text

    @classmethod
    def from_json(cls, text: str | bytes) -> ReviewDocument:
        """Read and validate a review file's content.

        Raises:
            ReviewFileError: not a review this fingerviz can use (one line: the key and the
                rule, e.g. ``design.l2: ... must lie in (0, 500] mm``).
        """
        data = parse_json(text)
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: object) -> ReviewDocument:
        """Validate a parsed file (see :meth:`from_json`)."""
        reader = _Reader()
        return reader.document(data)


def design_words(design: SphericalFingerParams) -> str:
    """The design in a few words: "design Table 1", "design Table 1 with l2, k3"."""
    changed = [
        name for name in DESIGN_NAMES
        if getattr(design, name) != getattr(SphericalFingerParams(), name)
    ]  # fmt: skip
    if not changed:
        return "design Table 1"
    return f"design Table 1 with {', '.join(changed[:4])}" + ("…" if len(changed) > 4 else "")


# -- validation helpers ----------------------------------------------------------------------


def hand_for(design: SphericalFingerParams, base: HandParams | None = None) -> HandParams:
    """The hand (placement of ``base``, default :class:`HandParams`) with this finger design."""
    base = HandParams() if base is None else base
    return replace(base, finger=design)


def check_pose(pose: np.ndarray, hand: HandParams, where: str) -> None:
    """ValueError naming the finger and joint of ``pose`` ((3, 4) rad) past a joint stop."""
    limits = np.asarray(hand.joint_limits, dtype=float)
    for finger in range(3):
        for index, joint in enumerate(JOINTS):
            low, high = limits[index]
            if high - low <= 1e-12:  # no stop given: the hand keeps this joint where it is
                continue
            value = float(pose[finger, index])
            if not low - LIMIT_SLACK <= value <= high + LIMIT_SLACK:
                raise ValueError(
                    f"{where}[{finger}] (finger {finger + 1}) {joint} = "
                    f"{math.degrees(value):.2f}° is outside its stops "
                    f"[{math.degrees(low):.2f}°, {math.degrees(high):.2f}°]"
                )


#: An innermost JSON list of numbers as ``json.dumps(indent=2)`` writes it, one per line (JSON
#: numbers hold no brackets or quotes, so no string can match).
_NUMBER_LIST = re.compile(r"\[(\s*-?[0-9][0-9.eE+-]*(?:,\s*-?[0-9][0-9.eE+-]*)*\s*)\]")


def _one_line(match: re.Match[str]) -> str:
    return "[" + ", ".join(part.strip() for part in match.group(1).split(",")) + "]"


def _json_value(value: object) -> object:
    return value if isinstance(value, str) else float(value)  # type: ignore[arg-type]


def _canonical(settings: Mapping[str, Any]) -> str:
    return json.dumps(settings, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _refuse_constant(token: str) -> float:
    raise ValueError(f"{token} is not a number a review file may hold (finite numbers only)")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    result: dict[str, Any] = {}
    for key, value in pairs:
        if key in result:
            raise ValueError(f"the key {key!r} appears twice in one object")
        result[key] = value
    return result


def parse_json(text: str | bytes) -> object:
    """The JSON value of a file's content (bytes UTF-8, at most :data:`MAX_BYTES`).

    Raises:
        ReviewFileError: too large, not UTF-8, not JSON, NaN/Infinity, duplicate keys.
    """
    size = len(text.encode("utf-8")) if isinstance(text, str) else len(text)
    if size > MAX_BYTES:
        raise ReviewFileError(
            f"the file is {size:,} bytes; a review file is at most {MAX_BYTES:,} bytes "
            "(this is not a review file)"
        )
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8-sig")
        except UnicodeDecodeError as error:
            byte = error.object[error.start]
            raise ReviewFileError(
                f"not a review file: not UTF-8 text (byte {error.start} is {byte:#04x})"
            ) from None
    if not text.strip():
        raise ReviewFileError("not a review file: the file is empty")
    try:
        return json.loads(text, parse_constant=_refuse_constant, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as error:
        raise ReviewFileError(
            f"not a review file: not JSON (line {error.lineno}, column {error.colno}: {error.msg})"
        ) from None
    except ValueError as error:
        raise ReviewFileError(f"not a review file: {error}") from None
    except RecursionError:
        raise ReviewFileError("not a review file: its JSON is nested too deeply") from None


class _Reader:
    """Reads a parsed file key by key; every refusal names the key's path."""

    def __init__(self) -> None:
        self.messages: list[str] = []

    # -- primitives ----------------------------------------------------------------------
    @staticmethod
    def fail(path: str, rule: str) -> ReviewFileError:
        return ReviewFileError(f"{path}: {rule}" if path else rule)

    def object(self, value: object, path: str, required: tuple[str, ...],
               optional: tuple[str, ...] = ()) -> dict[str, Any]:  # fmt: skip
        if not isinstance(value, dict):
            raise self.fail(path, f"must be a JSON object; got {_kind(value)}")
        missing = [key for key in required if key not in value]
        if missing:
            raise self.fail(path, f"missing key(s) {', '.join(map(repr, missing))}")
        unknown = sorted(set(value) - set(required) - set(optional))
        if unknown:
            raise self.fail(
                path, f"unknown key(s) {', '.join(map(repr, unknown[:5]))}"
                + (" …" if len(unknown) > 5 else "")
            )  # fmt: skip
        return value

    def number(self, value: object, path: str) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"must be a number; got {_kind(value)}")
        number = float(value)
        if not math.isfinite(number):
            raise self.fail(path, f"must be finite; got {value!r}")
        return number

    def choice(self, value: object, path: str, choices: tuple[str, ...]) -> str:
        if not isinstance(value, str) or value not in choices:
            shown = value if isinstance(value, str) else _kind(value)
            raise self.fail(path, f"must be one of {', '.join(choices)}; got {shown!r}")
        return value

    def boolean(self, value: object, path: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(path, f"must be true or false; got {_kind(value)}")
        return value

    def numbers(self, value: object, path: str, count: int) -> list[float]:
        if not isinstance(value, list) or len(value) != count:
            raise self.fail(path, f"must be a list of {count} numbers; got {_kind(value)}")
        return [self.number(v, f"{path}[{i}]") for i, v in enumerate(value)]

    # -- the document --------------------------------------------------------------------
    def document(self, data: object) -> ReviewDocument:
        if not isinstance(data, dict):
            raise self.fail("", f"not a review file: its JSON is {_kind(data)}, not an object")
        if data.get("format") != FORMAT:
            found = data.get("format")
            raise self.fail(
                "", "not a review file: "
                + (f'its "format" is {found!r}, not {FORMAT!r}' if "format" in data
                   else f'it has no "format": "{FORMAT}" key')
            )  # fmt: skip
        version = data.get("version")
        if isinstance(version, bool) or not isinstance(version, int):
            raise self.fail("version", f"must be a whole number; got {_kind(version)}")
        if version > VERSION:
            raise self.fail(
                "version", f"{version} is newer than this fingerviz reads "
                f"({OLDEST_VERSION} to {VERSION}): open it with a newer fingerviz"
            )  # fmt: skip
        if version < OLDEST_VERSION:
            raise self.fail("version", f"{version} is not a version of the review format")
        if version == 1:
            data = self.migrate_1(data)
        return self.version_2(data)

    def migrate_1(self, data: dict[str, Any]) -> dict[str, Any]:
        """Version 1 (the first draft): angles in degrees, no preset / dphi / compare / grasp."""
        self.object(data, "", ("format", "version", "design", "hand", "coupled"),
                    ("saved_by", "saved_at"))  # fmt: skip
        design = dict(self.object(data["design"], "design", DESIGN_NAMES))
        for name in DESIGN_ANGLES:
            design[name] = math.radians(self.number(design[name], f"design.{name}"))
        hand = self.object(data["hand"], "hand", ("pose_deg", "f10"))
        rows = hand["pose_deg"]
        if not isinstance(rows, list) or len(rows) != 3:
            raise self.fail("hand.pose_deg", f"must be 3 lists of 4 numbers; got {_kind(rows)}")
        pose = [
            [math.radians(v) for v in self.numbers(row, f"hand.pose_deg[{i}]", 4)]
            for i, row in enumerate(rows)
        ]
        coupled = dict(
            self.object(data["coupled"], "coupled", ("parameter_set", "target_mm", "solver"))
        )
        coupled.update(dphi=CoupledFingerInputs.dphi, compare=False)
        self.messages.append(
            "this review file is version 1 (angles in degrees); it was read and migrated to "
            f"version {VERSION}: save it again to keep it in the current format"
        )
        return {
            "format": FORMAT, "version": VERSION, "units": dict(UNITS), "design": design,
            "hand": {"pose": pose, "f10": hand["f10"], "preset": "custom"}, "coupled": coupled,
        }  # fmt: skip

    def version_2(self, data: dict[str, Any]) -> ReviewDocument:
        self.object(data, "", ("format", "version", "units", "design", "hand", "coupled"),
                    ("saved_by", "saved_at", "grasp"))  # fmt: skip
        units = self.object(data["units"], "units", tuple(UNITS))
        for key, unit in UNITS.items():
            if units[key] != unit:
                raise self.fail(f"units.{key}", f"must be {unit!r}; got {units[key]!r}")
        for key in ("saved_by", "saved_at"):
            if key in data and not isinstance(data[key], str):
                raise self.fail(key, f"must be text; got {_kind(data[key])}")
        design = self.design(data["design"])
        hand = hand_for(design)
        raw_hand = self.object(data["hand"], "hand", ("pose", "f10", "preset"))
        rows = raw_hand["pose"]
        if not isinstance(rows, list) or len(rows) != 3:
            raise self.fail("hand.pose", f"must be 3 lists of 4 numbers; got {_kind(rows)}")
        pose = np.array([self.numbers(row, f"hand.pose[{i}]", 4) for i, row in enumerate(rows)])
        try:
            check_pose(pose, hand, "hand.pose")
        except ValueError as error:
            raise ReviewFileError(str(error)) from None
        f10 = self.number(raw_hand["f10"], "hand.f10")
        if not F10_RANGE.contains(f10):
            raise self.fail("hand.f10", f"{f10:g} N must lie in {F10_RANGE.describe('N')}")
        preset = self.choice(raw_hand["preset"], "hand.preset", PRESETS)
        coupled = self.coupled(data["coupled"])
        grasp = self.grasp(data["grasp"], hand) if "grasp" in data else None
        return ReviewDocument(
            design=design, pose=_pose_tuple(pose), f10=f10, preset=preset, coupled=coupled,
            grasp=grasp, messages=tuple(self.messages),
        )  # fmt: skip

    def design(self, raw: object) -> SphericalFingerParams:
        values = self.object(raw, "design", DESIGN_NAMES)
        checked: dict[str, float | str] = {}
        for name in DESIGN_NAMES:
            path = f"design.{name}"
            design_field = FIELDS_BY_NAME[name]
            if design_field.choices:
                checked[name] = self.choice(values[name], path, design_field.choices)
                continue
            value = self.number(values[name], path)
            box = design_field.box
            shown = design_field.to_shown(value)
            if box is not None and not box.contains(float(shown)):
                unit = design_field.unit_text
                given = f"{value!r} rad ({float(shown):.6g}°)" if unit == "°" else f"{value:g} mm"
                why = f" ({box.why})" if box.why else ""
                raise self.fail(path, f"{given} must lie in {box.describe(unit)}{why}")
            checked[name] = value
        try:
            design = SphericalFingerParams(**checked)  # type: ignore[arg-type]
        except (TypeError, ValueError) as error:
            raise self.fail("design", translate_core_message(str(error))) from None
        try:
            hand_for(design)
        except (TypeError, ValueError) as error:
            raise self.fail(
                "design", f"the hand cannot take it: {translate_core_message(str(error))}"
            ) from None
        return design

    def coupled(self, raw: object) -> CoupledFingerInputs:
        values = self.object(
            raw, "coupled", ("parameter_set", "target_mm", "solver", "dphi", "compare")
        )
        parameter_set = self.choice(
            values["parameter_set"], "coupled.parameter_set", tuple(COUPLED_PARAMETER_SETS)
        )
        target = self.numbers(values["target_mm"], "coupled.target_mm", 3)
        for axis, value in zip("xyz", target, strict=True):
            if not COUPLED_TARGET_RANGE.contains(value):
                raise self.fail(
                    "coupled.target_mm", f"{axis} = {value:g} mm must lie in "
                    f"{COUPLED_TARGET_RANGE.describe('mm')} ({COUPLED_TARGET_RANGE.why})"
                )  # fmt: skip
        solver = self.choice(values["solver"], "coupled.solver", SOLVERS)
        dphi = self.number(values["dphi"], "coupled.dphi")
        if not DPHI_RANGE.contains(dphi):
            raise self.fail(
                "coupled.dphi", f"{dphi:g} rad must lie in {DPHI_RANGE.describe('rad')}"
            )
        compare = self.boolean(values["compare"], "coupled.compare")
        return CoupledFingerInputs(
            parameter_set=parameter_set, target_mm=tuple(target), solver=solver, dphi=dphi,
            compare=compare,
        )  # fmt: skip

    def grasp(self, raw: object, hand: HandParams) -> GraspSection:
        values = self.object(raw, "grasp", ("version", "settings"))
        version = values["version"]
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise self.fail("grasp.version", f"must be a whole number >= 1; got {version!r}")
        settings = values["settings"]
        if not isinstance(settings, dict):
            raise self.fail("grasp.settings", f"must be a JSON object; got {_kind(settings)}")
        codec = grasp_codec()
        if codec is None:
            self.messages.append(
                "the file's grasp settings were kept but not applied: this fingerviz has no "
                "grasp panel"
            )
            return GraspSection.of(version, settings)
        if version > codec.version:
            raise self.fail(
                "grasp.version", f"{version} is newer than this fingerviz's grasp panel reads "
                f"(up to {codec.version})"
            )  # fmt: skip
        try:
            decoded = codec.from_dict(settings, version)
        except ReviewFileError:
            raise
        except (TypeError, ValueError, KeyError) as error:
            raise self.fail("grasp.settings", translate_core_message(str(error))) from None
        if codec.check is not None:
            try:
                codec.check(decoded, hand)
            except ValueError as error:
                raise self.fail(
                    "grasp.settings.object", "the hand of this review cannot close on it: "
                    f"{translate_core_message(str(error))}"
                ) from None  # fmt: skip
        return GraspSection.of(version, settings)

    # -- the grasp settings (app.grasp_state.GraspSettings) ----------------------------------
    def grasp_settings(self, raw: dict[str, Any], version: int) -> GraspSettings:
        """The grasp section's settings, every key and type checked (module docstring)."""
        if version != SETTINGS_VERSION:
            raise self.fail(
                "grasp.version", f"{version} is not a layout of the grasp settings this "
                f"fingerviz reads ({SETTINGS_VERSION})"
            )  # fmt: skip
        path = "grasp.settings"
        values = self.object(raw, path, ("object", "start", "f10", "mu", "steps", "case"))
        spec = self.grasp_object(values["object"], f"{path}.object")
        start = self.choice(values["start"], f"{path}.start", GRASP_NAMES)
        f10 = self.in_box(values["f10"], f"{path}.f10", GRASP_F10_RANGE, "N")
        mu = self.in_box(values["mu"], f"{path}.mu", MU_RANGE, "")
        steps = values["steps"]
        low, high = STEPS_RANGE
        if isinstance(steps, bool) or not isinstance(steps, int) or not low <= steps <= high:
            raise self.fail(
                f"{path}.steps", f"must be a whole number in [{low}, {high}]; got {_kind(steps)}"
            )
        case = self.choice(values["case"], f"{path}.case", ("custom", *GRASP_CASES))
        try:
            return GraspSettings(object=spec, start=start, f10=f10, mu=mu, steps=steps,
                                 case=case)  # fmt: skip
        except ValueError as error:
            raise self.fail(path, translate_core_message(str(error))) from None

    def in_box(self, value: object, path: str, box: Any, unit: str) -> float:
        number = self.number(value, path)
        if not box.contains(number):
            shown = f"{number:g} {unit}".strip()
            raise self.fail(path, f"{shown} must lie in {box.describe(unit)} ({box.why})")
        return number

    def grasp_object(self, raw: object, path: str) -> GraspObjectSpec:
        keys = ("kind", "centre_mm", "sphere_radius_mm", "cylinder_radius_mm",
                "cylinder_half_length_mm", "cylinder_axis", "box_half_extents_mm", "mesh",
                "mesh_unit")  # fmt: skip
        values = self.object(raw, path, keys)
        kind = self.choice(values["kind"], f"{path}.kind", OBJECT_KINDS)
        centre = self.numbers(values["centre_mm"], f"{path}.centre_mm", 3)
        for axis, value in zip("xyz", centre, strict=True):
            self.in_box(value, f"{path}.centre_mm {axis}", POSITION_RANGE, "mm")
        sizes = {
            name: self.in_box(values[name], f"{path}.{name}", SIZE_RANGE, "mm")
            for name in ("sphere_radius_mm", "cylinder_radius_mm", "cylinder_half_length_mm")
        }
        half = self.numbers(values["box_half_extents_mm"], f"{path}.box_half_extents_mm", 3)
        for axis, value in zip("xyz", half, strict=True):
            self.in_box(value, f"{path}.box_half_extents_mm {axis}", SIZE_RANGE, "mm")
        axis_name = self.choice(values["cylinder_axis"], f"{path}.cylinder_axis", tuple(AXES))
        unit = self.choice(values["mesh_unit"], f"{path}.mesh_unit", tuple(MESH_UNITS))
        mesh = None if values["mesh"] is None else self.mesh(values["mesh"], f"{path}.mesh")
        if kind == "mesh" and mesh is None:
            raise self.fail(f"{path}.mesh", "the object is a mesh, but the file holds none")
        try:
            spec = GraspObjectSpec(
                kind=kind, centre_mm=tuple(centre), cylinder_axis=axis_name,
                box_half_extents_mm=tuple(half), mesh=mesh, mesh_unit=unit, **sizes,
            )  # fmt: skip
            if kind == "mesh":
                spec.core  # noqa: B018  (the core checks the mesh: closed, oriented)
        except ValueError as error:
            where = f"{path}.mesh" if kind == "mesh" else path
            raise self.fail(where, translate_core_message(str(error))) from None
        return spec

    def mesh(self, raw: object, path: str) -> MeshData:
        values = self.object(raw, path, ("name", "vertices", "faces"))
        name = values["name"]
        if not isinstance(name, str):
            raise self.fail(f"{path}.name", f"must be text; got {_kind(name)}")
        faces = values["faces"]
        if not isinstance(faces, list) or not 1 <= len(faces) <= MAX_MESH_FACES:
            raise self.fail(
                f"{path}.faces", f"must be a list of 1 to {MAX_MESH_FACES} triangles (the "
                f"upload's limit); got {_kind(faces)}"
            )  # fmt: skip
        vertices = values["vertices"]
        most = 3 * MAX_MESH_FACES
        if not isinstance(vertices, list) or not 3 <= len(vertices) <= most:
            raise self.fail(
                f"{path}.vertices", f"must be a list of 3 to {most} points; got {_kind(vertices)}"
            )
        points = [self.numbers(v, f"{path}.vertices[{i}]", 3) for i, v in enumerate(vertices)]
        triangles = []
        for i, face in enumerate(faces):
            if (not isinstance(face, list) or len(face) != 3 or any(
                    isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < len(points)
                    for k in face)):  # fmt: skip
                raise self.fail(
                    f"{path}.faces[{i}]", f"must be 3 vertex indices in [0, {len(points) - 1}]"
                    f"; got {_kind(face)}"
                )  # fmt: skip
            triangles.append(face)
        return MeshData(display_name(name), np.array(points), np.array(triangles))


def _kind(value: object) -> str:
    """A JSON value's kind, for messages: 'text "abc"', 'a list', 'true', 'null'."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    if isinstance(value, str):
        short = value if len(value) <= 40 else value[:37] + "…"
        return f"text {short!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def read_review_file(path: str | Path) -> ReviewDocument:
    """Read a review file from disk (the command line's ``--review FILE``).

    Raises:
        ReviewFileError: the file cannot be read, or is not a review (one line).
    """
    file = Path(path)
    try:
        size = file.stat().st_size
        if size > MAX_BYTES:
            raise ReviewFileError(
                f"{file} is {size:,} bytes; a review file is at most {MAX_BYTES:,} bytes"
            )
        content = file.read_bytes()
    except OSError as error:
        raise ReviewFileError(f"cannot read {file}: {error.strerror or error}") from None
    try:
        return ReviewDocument.from_json(content)
    except ReviewFileError as error:
        raise ReviewFileError(f"{file}: {error}") from None


def display_name(name: str, limit: int = 60) -> str:
    """An uploaded file's name as it may be shown (never used as a path): its last path
    component, printable characters only, at most ``limit`` characters."""
    base = str(name).replace("\\", "/").rsplit("/", 1)[-1]
    clean = "".join(ch for ch in base if ch.isprintable()).strip() or "the uploaded file"
    return clean if len(clean) <= limit else clean[: limit - 1] + "…"


__all__ = [
    "FORMAT",
    "GRASP_CODEC",
    "MAX_BYTES",
    "VERSION",
    "GraspCodec",
    "GraspSection",
    "ReviewDocument",
    "ReviewFileError",
    "apply_review",
    "display_name",
    "parse_json",
    "read_review_file",
    "register_grasp_codec",
]


def _grasp_to_dict(settings: GraspSettings) -> dict[str, Any]:
    data = settings.to_dict()
    data.pop("version")  # the section carries it
    return data


#: The grasp panel's settings in a review file (module docstring, ``grasp``).
GRASP_CODEC = GraspCodec(
    version=SETTINGS_VERSION,
    to_dict=_grasp_to_dict,
    from_dict=lambda data, version: _Reader().grasp_settings(data, version),
    check=lambda settings, hand: check_clear(settings, hand),
)
register_grasp_codec(GRASP_CODEC)


def apply_review(state: Any, document: ReviewDocument, *, who: str | None = None,
                 source: str = "a review file") -> None:  # fmt: skip
    """Make ``document`` the shared review (one undoable change, attributed to ``who``).

    Raises:
        ValueError: the hand cannot take the document's design (then nothing changes).
    """
    from .history import acting

    with state._lock:
        inputs = document.to_inputs(state.inputs())
        with acting(who, "load review", label=f"loaded {source} ({document.summary()})"):
            state.restore(inputs)

"""Typed values at the GUI edge: parse the text of a box, check the box's range, explain a refusal.

Every box a person types a number into is a text box that is read only when the person commits
it (Enter or Apply), never keystroke by keystroke, and parsed here with Python's own number
syntax (so "1e9" is 1e9, not the "19" a browser number box makes of it). A value is refused with
:class:`InputRefused`, whose message says what was refused, in the box's unit, and which rule it
breaks; the caller shows the value in use again. The core (:mod:`kinematics`) speaks millimetres
and radians; :func:`translate_core_message` turns the radian values in its messages into the
degrees the person typed.

The design editor is built from :data:`DESIGN_FIELDS`, one entry per editable field of
:class:`kinematics.spherical_finger.SphericalFingerParams`: adding a field to the editor is one
entry.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from kinematics.spherical_finger_params import ASSEMBLY_MODES, P8_SIDES

from .units import deg, rad


class InputRefused(ValueError):
    """A value a person entered and the app refused; the message is in their units and words."""


def parse_number(text: str, what: str) -> float:
    """The number typed in a box (Python syntax: "41", "-8.5", "1e9", "2.5E-3").

    Args:
        text: what the box holds.
        what: the box's name for the message, e.g. "l2" or "tip x".

    Raises:
        InputRefused: empty, not a number, or not finite ("nan", "inf", "1e999").
    """
    cleaned = str(text).strip().replace("−", "-").replace("\u2009", "").replace(" ", "")
    if not cleaned:
        raise InputRefused(f"{what}: the box is empty")
    try:
        value = float(cleaned)
    except ValueError:
        hint = " (use a point for decimals)" if "," in cleaned else ""
        raise InputRefused(
            f"{what} = {str(text).strip()!r} is not a number{hint}; type e.g. 41.5 or 1e2"
        ) from None
    if not math.isfinite(value):
        raise InputRefused(f"{what} = {cleaned} refused: it must be a finite number")
    return value


@dataclass(frozen=True)
class BoxRange:
    """The range a box accepts (in the box's unit); ``None`` ends are unbounded."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    why: str = ""  # the reason for the range, appended to a refusal

    def describe(self, unit: str) -> str:
        left = "(" if self.low_open else "["
        right = ")" if self.high_open else "]"
        low = "-∞" if self.low is None else f"{self.low:g}"
        high = "∞" if self.high is None else f"{self.high:g}"
        return f"{left}{low}, {high}{right}{_suffix(unit)}"

    def contains(self, value: float) -> bool:
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return not (
            self.high is not None and (value >= self.high if self.high_open else value > self.high)
        )

    def check(self, value: float, what: str, unit: str, shown: str | None = None) -> float:
        """``value`` if inside, else :class:`InputRefused` naming the range (in ``unit``)."""
        if not self.contains(value):
            typed = shown if shown is not None else f"{value:g}"
            suffix = _suffix(unit)
            why = f" ({self.why})" if self.why else ""
            raise InputRefused(
                f"{what} = {typed}{suffix} refused: {what} must lie in {self.describe(unit)}{why}"
            )
        return value


def _suffix(unit: str) -> str:
    """How a unit follows a number: "41 mm", "85°", "3" (no unit)."""
    if not unit:
        return ""
    return unit if unit == "°" else f" {unit}"


def parse_in_range(text: str, what: str, unit: str, box: BoxRange) -> float:
    """:func:`parse_number` then :meth:`BoxRange.check` (the message echoes the typed text)."""
    value = parse_number(text, what)
    return box.check(value, what, unit, shown=str(text).strip())


# -- the design editor's fields ---------------------------------------------------------------

SECTION_TABLE_1 = "Table 1"
SECTION_ASSUMPTIONS = "Assumptions"

_LENGTH = BoxRange(0.0, 500.0, low_open=True, why="a finger part is between 0 and 500 mm")
_CONTACT = BoxRange(0.0, 500.0, why="a distance along its link, 0 to 500 mm")
_OFFSET = BoxRange(-100.0, 100.0, why="an offset along the joint axis within ±100 mm")
_ARC = BoxRange(0.0, 180.0, low_open=True, high_open=True, why="an arc of a sphere")
_TURN = BoxRange(-360.0, 360.0, why="one turn either way")


@dataclass(frozen=True)
class DesignField:
    """One editable field of :class:`SphericalFingerParams` as the GUI shows it.

    ``unit`` is the box's unit: "mm" (core mm), "deg" (core rad) or "" for a choice among
    ``choices`` (a dropdown).
    """

    name: str
    label: str
    unit: str
    section: str
    box: BoxRange | None = None
    choices: tuple[str, ...] = ()
    hint: str = ""

    def to_core(self, shown: float | str) -> float | str:
        if self.choices:
            return str(shown)
        return rad(float(shown)) if self.unit == "deg" else float(shown)

    def to_shown(self, core: float | str) -> float | str:
        if self.choices:
            return str(core)
        return deg(float(core)) if self.unit == "deg" else float(core)

    def format(self, core: float | str) -> str:
        """The core value as the box shows it: 6 significant digits, no trailing zeros."""
        if self.choices:
            return str(core)
        value = round(float(self.to_shown(core)), 9) + 0.0
        return f"{value:.6g}"

    def parse(self, text: str) -> float:
        """The core value (mm or rad) of a typed text; InputRefused with the field's rule."""
        if self.choices:
            raise TypeError(f"{self.name} is a choice, not a number")
        value = parse_number(text, self.name)
        if self.box is not None:
            self.box.check(value, self.name, self.unit_text, shown=str(text).strip())
        return float(self.to_core(value))

    @property
    def unit_text(self) -> str:
        return "°" if self.unit == "deg" else self.unit


DESIGN_FIELDS: tuple[DesignField, ...] = (
    DesignField("alpha", "α crank arc (°)", "deg", SECTION_TABLE_1, _ARC),
    DesignField("eta", "η ground/coupler arc (°)", "deg", SECTION_TABLE_1, _ARC),
    DesignField("l1", "l1 crank chord (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("l2", "l2 intermediate (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("l3", "l3 distal (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("a0", "a0 lever |O1P9| (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("a1", "a1 five-bar crank (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("a2", "a2 RSSR crank (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("b1", "b1 five-bar rod (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("b2", "b2 RSSR rod (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("c0", "c0 palm |O1P11| (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("c1", "c1 rocker arm (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField("c2", "c2 distal arm (mm)", "mm", SECTION_TABLE_1, _LENGTH),
    DesignField(
        "delta7", "δ7 distal arm angle (°)", "deg", SECTION_ASSUMPTIONS, _ARC,
        hint="angle at O7 between the distal phalanx and O7P8",
    ),
    DesignField(
        "lever_angle", "lever angle P3-P2-P9 (°)", "deg", SECTION_ASSUMPTIONS, _TURN,
        hint="on the psi2 link, from ray P2->P3 to ray P2->P9 (180: the printed d0 formula)",
    ),
    DesignField(
        "rocker_angle", "rocker angle P7-P5-P4 (°)", "deg", SECTION_ASSUMPTIONS, _TURN,
        hint="on the rocker, from ray P5->P7 to ray P5->P4",
    ),
    DesignField(
        "rssr_assembly", "RSSR assembly", "", SECTION_ASSUMPTIONS, choices=ASSEMBLY_MODES,
        hint="which of the RSSR loop's two assembly modes the finger is built in",
    ),
    DesignField(
        "five_bar_assembly", "five-bar assembly", "", SECTION_ASSUMPTIONS,
        choices=ASSEMBLY_MODES,
        hint="which of the five-bar loop's two assembly modes the finger is built in",
    ),
    DesignField(
        "p8_side", "P8 side", "", SECTION_ASSUMPTIONS, choices=P8_SIDES,
        hint="which side of the distal phalanx carries the RSSR rod's joint P8 (dorsal: away "
        "from the contact normal n4)",
    ),
    DesignField(
        "k1", "k1 contact S1 from O2 (mm)", "mm", SECTION_ASSUMPTIONS, _CONTACT,
        hint="along the crank chord O2O3; Table 1: l1/2",
    ),
    DesignField(
        "k2", "k2 contact S2 from O5 (mm)", "mm", SECTION_ASSUMPTIONS, _CONTACT,
        hint="along the crank chord O5O4; Table 1: l1/2",
    ),
    DesignField(
        "k3", "k3 contact S3 from O6 (mm)", "mm", SECTION_ASSUMPTIONS, _CONTACT,
        hint="along the intermediate phalanx; Table 1: l2/2",
    ),
    DesignField(
        "k4", "k4 contact S4 from O7 (mm)", "mm", SECTION_ASSUMPTIONS, _CONTACT,
        hint="along the distal phalanx; Table 1: l3/2",
    ),
    DesignField(
        "q3", "q3 S3 offset on the axis (mm)", "mm", SECTION_ASSUMPTIONS, _OFFSET,
        hint="S3's offset along the joint axis (Trans_y of Eq 11); Table 1: 0",
    ),
    DesignField(
        "q4", "q4 S4 offset on the axis (mm)", "mm", SECTION_ASSUMPTIONS, _OFFSET,
        hint="S4's offset along the joint axis (Trans_y of Eq 12); Table 1: 0",
    ),
)  # fmt: skip
FIELDS_BY_NAME: dict[str, DesignField] = {field.name: field for field in DESIGN_FIELDS}

#: Which link length each contact distance k_i runs along.
CONTACT_LINKS: dict[str, str] = {"k1": "l1", "k2": "l1", "k3": "l2", "k4": "l3"}

#: Angles in the core's messages: these names are followed by a value in radians.
_ANGLE_NAMES = (
    "alpha",
    "eta",
    "delta7",
    "lever_angle",
    "rocker_angle",
    "theta1",
    "theta2",
    "theta6",
    "theta7",
    "opposition_angle",
)
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def translate_core_message(message: str) -> str:
    """A core ValueError message with its radians shown in degrees.

    ``alpha = 2.6179938779914944`` becomes ``alpha = 150°``, ``sum = 3.3161 rad`` becomes
    ``sum = 190°``; lengths (mm) are shortened to 6 significant digits; other text is kept.
    """

    def degrees(match: re.Match[str]) -> str:
        return f"{match.group(1)}{_short(math.degrees(float(match.group(2))))}°"

    names = "|".join(_ANGLE_NAMES)
    text = re.sub(rf"\b((?:{names})\s*=\s*)({_NUMBER})(?:\s*rad\b)?", degrees, message)
    text = re.sub(
        rf"(?<![\w.])({_NUMBER}) rad\b(?! \()",
        lambda m: f"{_short(math.degrees(float(m.group(1))))}°",
        text,
    )
    return re.sub(
        rf"\b(\w+\s*=\s*)({_NUMBER})(?=\s*mm\b|[,)]|\s*$)",
        lambda m: f"{m.group(1)}{_short(float(m.group(2)))}",
        text,
    )


def _short(value: float) -> str:
    return f"{round(value, 9) + 0.0:.6g}"


def refusal(what: str, error: Exception) -> InputRefused:
    """An :class:`InputRefused` for a core ValueError: ``what`` was refused, and why (degrees)."""
    if isinstance(error, InputRefused):
        return error
    return InputRefused(f"{what} refused: {translate_core_message(str(error))}")

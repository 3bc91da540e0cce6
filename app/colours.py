"""The stability colours, their legend, and the rule that picks one (no physics here).

A phalanx (and its contact patch) is coloured by the sign of its contact force f_i from
:func:`kinematics.spherical_finger.contact_forces`:

* green: f_i > 0, the phalanx pushes on the object (it holds);
* red: f_i < 0, the object would have to pull the phalanx: it would lose contact (eject);
* amber: |f_i| within :data:`ZERO_FORCE_FRACTION` x |f10| of zero (on the edge);
* grey: the pose is singular or cannot be assembled (no force is defined).
"""

from __future__ import annotations

import numpy as np

RGB = tuple[int, int, int]

COLOUR_PUSHES: RGB = (40, 170, 70)
COLOUR_PULLS: RGB = (215, 45, 45)
COLOUR_NEAR_ZERO: RGB = (245, 180, 20)
COLOUR_UNDEFINED: RGB = (150, 150, 150)
COLOUR_STRUCTURE: RGB = (95, 130, 190)
COLOUR_TRANSMISSION: RGB = (90, 90, 100)
COLOUR_PALM: RGB = (200, 195, 185)

#: |f_i| <= ZERO_FORCE_FRACTION * |f10| counts as "on the edge" (amber). f is linear in f10 and
#: of order 0.01 f10 for Table 1 near home, so the band is about 1 % of a typical force.
ZERO_FORCE_FRACTION: float = 1e-4


def force_colours(f: np.ndarray, ok: bool, f10: float) -> list[RGB]:
    """One colour per contact force.

    Args:
        f: ``(4,)`` N, the contact forces of one finger.
        ok: the pose's status is ok (else every colour is grey).
        f10: N, the actuator force (sets the near-zero band).
    """
    if not ok:
        return [COLOUR_UNDEFINED] * len(f)
    tolerance = ZERO_FORCE_FRACTION * abs(float(f10))
    colours: list[RGB] = []
    for value in np.asarray(f, dtype=float):
        if abs(value) <= tolerance:
            colours.append(COLOUR_NEAR_ZERO)
        elif value > 0.0:
            colours.append(COLOUR_PUSHES)
        else:
            colours.append(COLOUR_PULLS)
    return colours


def sign_word(value: float, ok: bool, f10: float) -> str:
    """'pushes', 'pulls', '≈ 0' or 'undefined', matching :func:`force_colours`."""
    if not ok:
        return "undefined"
    if abs(value) <= ZERO_FORCE_FRACTION * abs(float(f10)):
        return "≈ 0"
    return "pushes (holds)" if value > 0 else "pulls (ejects)"


def _swatch(rgb: RGB, text: str) -> str:
    r, g, b = rgb
    return (
        f'<div style="display:flex;align-items:center;gap:6px;margin:2px 0">'
        f'<span style="display:inline-block;width:14px;height:14px;border-radius:3px;'
        f'background:rgb({r},{g},{b})"></span><span>{text}</span></div>'
    )


LEGEND_HTML = (
    '<div style="font-size:0.85em">'
    + "".join(
        [
            _swatch(
                COLOUR_PUSHES, "f<sub>i</sub> &gt; 0: the phalanx pushes on the object (holds)"
            ),
            _swatch(COLOUR_PULLS, "f<sub>i</sub> &lt; 0: contact would be lost (ejects)"),
            _swatch(
                COLOUR_NEAR_ZERO,
                f"|f<sub>i</sub>| &le; {ZERO_FORCE_FRACTION:g}&middot;|f10|: on the edge",
            ),
            _swatch(COLOUR_UNDEFINED, "singular pose, or cannot be assembled"),
            _swatch(COLOUR_STRUCTURE, "structure (spherical mechanism)"),
            _swatch(COLOUR_TRANSMISSION, "transmission (five-bar, RSSR, actuator)"),
        ]
    )
    + "</div>"
)

"""The stability colours, their legend, the status colours, and the rules that pick one.

No physics here: the forces and statuses come from :mod:`kinematics`. A phalanx (and its
contact patch) is coloured by the sign of its contact force f_i from
:func:`kinematics.spherical_finger.contact_forces`:

* green: f_i > 0, the phalanx pushes on the object (it holds);
* red: f_i < 0, the object would have to pull the phalanx: it would lose contact (eject);
* amber: |f_i| within :data:`ZERO_FORCE_FRACTION` x |f10| of zero (on the edge);

unless the pose itself is not a valid grasp, when the whole finger takes its status colour
(:data:`STATUS_STYLES`, keyed on the status *string*, so a status the core adds later only
needs an entry here):

* grey: singular, or a loop cannot be assembled (no force is defined);
* violet: near singular (the transmission is nearly locked: the forces are not reliable, so
  they are not shown as numbers);
* magenta: interference (links of this finger hit each other, another finger or the palm);
  the colliding links are drawn magenta, the rest of the finger grey;
* brown: a joint is outside its stops (:attr:`kinematics.hand.HandParams.joint_limits`).

The stability map (:mod:`app.stability_image`) uses the same two colours for the sign of f_i
(:func:`force_ramp`) and the same grey where no force is defined, so one legend
(:data:`LEGEND_HTML`) serves the scene and the map.

The grasp's playback (:mod:`app.grasp_scene`) colours each contact-carrying link by its state in
the closing (:data:`app.grasp_state.LINK_STATES`, :data:`GRASP_STATE_COLOURS`) with the same
meanings: green, it touches and pushes on the object; amber, it touches with a force within the
near-zero band (the contact is just made); red, its contact was lost while the actuator pulled
(an ejection: what f_i < 0 predicts, happened); pale sky blue (:data:`COLOUR_FREE`), it does
not touch.
An interfering frame is magenta (the colliding links) and grey (the finger's other contact
links), as a pose. The object is teal and translucent, its contact points near-black.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RGB = tuple[int, int, int]

COLOUR_PUSHES: RGB = (40, 170, 70)
COLOUR_PULLS: RGB = (215, 45, 45)
COLOUR_NEAR_ZERO: RGB = (245, 180, 20)
COLOUR_UNDEFINED: RGB = (150, 150, 150)
COLOUR_NEAR_SINGULAR: RGB = (140, 90, 200)
COLOUR_INTERFERENCE: RGB = (225, 30, 200)
COLOUR_OUTSIDE_LIMITS: RGB = (140, 85, 35)
COLOUR_STRUCTURE: RGB = (95, 130, 190)
COLOUR_TRANSMISSION: RGB = (90, 90, 100)
COLOUR_PALM: RGB = (200, 195, 185)
#: A contact-carrying link that does not touch the object during a closing.
COLOUR_FREE: RGB = (150, 205, 240)
#: The object of the grasp (drawn translucent) and its contact points.
COLOUR_OBJECT: RGB = (30, 165, 175)
COLOUR_CONTACT_POINT: RGB = (25, 25, 30)
#: The spherical mechanism: its links drawn as arcs on the sphere about C, its axes through C.
COLOUR_SPHERICAL: RGB = (120, 60, 170)
#: The pale middle of the map's colour ramp (f_i = 0).
COLOUR_ZERO_PALE: RGB = (245, 240, 215)

#: |f_i| <= ZERO_FORCE_FRACTION * |f10| counts as "on the edge" (amber). f is linear in f10 and
#: of order 0.01 f10 for Table 1 near home, so the band is about 1 % of a typical force.
ZERO_FORCE_FRACTION: float = 1e-4


@dataclass(frozen=True)
class StatusStyle:
    """How the app shows a pose that is not a valid grasp."""

    colour: RGB
    words: str  # a short phrase for the readouts
    shows_forces: bool  # the forces are meaningful numbers at such a pose


#: Status string -> style; "ok" is not here (an ok pose is coloured by its forces).
STATUS_STYLES: dict[str, StatusStyle] = {
    "singular": StatusStyle(COLOUR_UNDEFINED, "singular pose: no force is defined", False),
    "cannot_assemble": StatusStyle(COLOUR_UNDEFINED, "cannot be assembled", False),
    "near_singular": StatusStyle(
        COLOUR_NEAR_SINGULAR,
        "near singular: the transmission is nearly locked, the forces are not reliable",
        False,
    ),
    "interference": StatusStyle(
        COLOUR_INTERFERENCE, "physically impossible: links interfere", False
    ),
    "outside_joint_limits": StatusStyle(
        COLOUR_OUTSIDE_LIMITS, "physically impossible: a joint is past its stop", False
    ),
}
_UNKNOWN_STATUS = StatusStyle(COLOUR_UNDEFINED, "no valid pose", False)


def status_style(status: str) -> StatusStyle | None:
    """The style of a non-ok status (None for "ok"); an unknown status is shown grey."""
    status = str(status)
    if status == "ok":
        return None
    return STATUS_STYLES.get(status, _UNKNOWN_STATUS)


def status_words(status: str) -> str:
    """ "ok" or the status's phrase (e.g. "near singular: ...")."""
    style = status_style(status)
    return "ok" if style is None else style.words


def force_colours(f: np.ndarray, ok: bool, f10: float, status: str | None = None) -> list[RGB]:
    """One colour per contact force.

    Args:
        f: ``(4,)`` N, the contact forces of one finger.
        ok: the forces are defined (the core's ``ok``).
        f10: N, the actuator force (sets the near-zero band).
        status: the pose's status string; a non-ok status gives its colour to all four.
    """
    if status is not None and str(status) != "ok":
        style = status_style(status)
        assert style is not None
        return [style.colour] * len(f)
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


#: The map's tint never drops below this fraction of the full colour away from f = 0, so even a
#: small force shows its sign's hue (the black f = 0 line marks the change itself).
RAMP_MIN_TINT = 0.45


def force_ramp(values: np.ndarray, limit: float) -> np.ndarray:
    """``(..., 3) uint8``: the map colour of each force (N) in ``values``.

    Positive forces are shades of :data:`COLOUR_PUSHES`, negative ones of :data:`COLOUR_PULLS`
    (the scene's colours for the same signs), from a tint of :data:`RAMP_MIN_TINT` next to 0
    to the full colour at ``|f| >= limit`` (square-root scale); non-finite entries (no force
    defined) are :data:`COLOUR_UNDEFINED`.
    """
    values = np.asarray(values, dtype=float)
    if not (np.isfinite(limit) and limit > 0.0):
        raise ValueError(f"limit must be a finite force > 0 N; got {limit!r}")
    finite = np.isfinite(values)
    magnitude = np.clip(np.abs(np.where(finite, values, 0.0)) / limit, 0.0, 1.0)
    tint = np.where(
        magnitude > 0.0, RAMP_MIN_TINT + (1.0 - RAMP_MIN_TINT) * np.sqrt(magnitude), 0.0
    )
    pale = np.array(COLOUR_ZERO_PALE, dtype=float)
    strong = np.where(
        (np.where(finite, values, 0.0) >= 0.0)[..., None],
        np.array(COLOUR_PUSHES, dtype=float),
        np.array(COLOUR_PULLS, dtype=float),
    )
    rgb = pale + tint[..., None] * (strong - pale)
    rgb = np.where(finite[..., None], rgb, np.array(COLOUR_UNDEFINED, dtype=float))
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


#: The colour of each link state of a closing (:data:`app.grasp_state.LINK_STATES`).
GRASP_STATE_COLOURS: dict[str, RGB] = {
    "pushing": COLOUR_PUSHES,
    "touching": COLOUR_NEAR_ZERO,
    "ejected": COLOUR_PULLS,
    "free": COLOUR_FREE,
}
#: Words for each link state (the grasp's table and legend).
GRASP_STATE_WORDS: dict[str, str] = {
    "pushing": "touches and pushes",
    "touching": "touches, force ≈ 0",
    "ejected": "ejected: contact lost while the actuator pulls",
    "free": "not touching",
}


def grasp_state_colour(state: str) -> RGB:
    """The colour of a link in the closing's state ``state`` (an unknown state is grey)."""
    return GRASP_STATE_COLOURS.get(str(state), COLOUR_UNDEFINED)


def css(rgb: RGB) -> str:
    r, g, b = rgb
    return f"rgb({r},{g},{b})"


def _swatch(rgb: RGB, text: str) -> str:
    return (
        f'<div style="display:flex;align-items:center;gap:6px;margin:1px 0">'
        f'<span style="display:inline-block;flex:none;width:12px;height:12px;border-radius:3px;'
        f'background:{css(rgb)}"></span><span>{text}</span></div>'
    )


#: One legend for the scene and the map.
LEGEND_HTML = (
    '<div style="font-size:0.8em;padding:0 0.6em">'
    + "".join(
        [
            _swatch(
                COLOUR_PUSHES,
                "f<sub>i</sub> &gt; 0: pushes on the object (holds); in a closing: touches "
                "and pushes",
            ),
            _swatch(
                COLOUR_PULLS,
                "f<sub>i</sub> &lt; 0: contact would be lost (ejects); in a closing: contact "
                "lost while the actuator pulls (ejected)",
            ),
            _swatch(
                COLOUR_NEAR_ZERO,
                f"|f<sub>i</sub>| &le; {ZERO_FORCE_FRACTION:g}&middot;|f10|: on the edge (in a "
                "closing: touches, no force yet)",
            ),
            _swatch(COLOUR_FREE, "in a closing: the link does not touch the object"),
            _swatch(
                COLOUR_UNDEFINED,
                "no force defined: singular, cannot be assembled, or the rest of an "
                "interfering finger",
            ),
            _swatch(COLOUR_NEAR_SINGULAR, "near singular: forces not reliable"),
            _swatch(COLOUR_INTERFERENCE, "interference: links collide (impossible)"),
            _swatch(COLOUR_OUTSIDE_LIMITS, "a joint past its stop (impossible)"),
            _swatch(COLOUR_STRUCTURE, "structure; the straight chords are the contact surfaces"),
            _swatch(COLOUR_SPHERICAL, "spherical links: arcs about C; the axes through C"),
            _swatch(COLOUR_TRANSMISSION, "transmission (five-bar, RSSR, actuator)"),
            _swatch(COLOUR_OBJECT, "the grasped object (translucent)"),
            _swatch(COLOUR_CONTACT_POINT, "a contact point (its arrow: the link's push)"),
        ]
    )
    + "</div>"
)

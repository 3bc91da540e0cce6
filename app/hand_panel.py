"""One person's GUI for the spatial hand: pose, readout, stability map, grasp, target, design.

Built on a client's own GUI (``client.gui``) by :class:`app.session.Session`: what a person
selects (the finger their sliders drive, the map's force) and types stays theirs, while the pose
and the design they change are the shared review state. Callbacks only change the state (or the
person's view options); :meth:`HandPanel.show` writes a view back to the widgets. Writing a
widget from Python fires its callbacks in viser, so ``show`` raises a per-thread guard that the
callbacks check.

Sliders are live (a drag is a continuous change); every box a person types a number into is a
text box read only when committed (Enter or the form's button) and parsed by
:mod:`app.inputs`. With all three fingers selected each slider shows the *mean* of the three
values and moves every finger by the same step (their differences, e.g. a grasp preset's spread,
are kept); the table shows each finger's own values.
"""

from __future__ import annotations

import html
import threading
from collections import OrderedDict
from typing import TYPE_CHECKING

import numpy as np
import viser

from kinematics.hand import GRASP_PRESETS

from .coalesce import LatestWins
from .colours import LEGEND_HTML, css, sign_word, status_words
from .design_explorer import DesignExplorer
from .design_panel import DesignPanel
from .errors import guarded
from .hand_state import GRASP_CHOICES, JOINTS, HandView
from .inputs import BoxRange, InputRefused, parse_in_range
from .stability_image import MapPicture, MapRequest
from .units import deg, fixed, rad, signed

if TYPE_CHECKING:
    from .session import Session

_SIGN_MARK = {"pushes (holds)": "holds", "pulls (ejects)": "ejects", "≈ 0": "≈ 0"}
JOINT_LABELS = {
    "theta1": "θ1 proximal (°)",
    "theta2": "θ2 spherical (°)",
    "theta6": "θ6 intermediate (°)",
    "theta7": "θ7 distal (°)",
}
#: Slider labels with all three fingers selected (the slider is their mean).
JOINT_LABELS_ALL = {
    "theta1": "θ1 mean of 3 (°)",
    "theta2": "θ2 mean of 3 (°)",
    "theta6": "θ6 mean of 3 (°)",
    "theta7": "θ7 mean of 3 (°)",
}
#: The two sliders over the map's axes.
PICK_LABELS = {"theta6": "→ θ6 across the map (°)", "theta2": "↑ θ2 up the map (°)"}
FINGER_LABELS = {"all": "all three", "1": "finger 1", "2": "finger 2", "3": "finger 3"}
#: What the actuator force box accepts (N).
F10_RANGE = BoxRange(0.0, 1000.0, low_open=True, why="the actuator pulls, at most 1000 N")
#: What the fingertip target boxes accept (mm, palm frame).
TARGET_RANGE = BoxRange(-400.0, 400.0, why="within 400 mm of the palm centre on each axis")

TEACHING_MARKDOWN = """
**What you see.** Each spatial finger is driven by one actuator (the rod between the palm and
the lever). Its first phalanx is a *spherical* four-bar: four links whose joint axes all pass
through one point C (the purple lines and arcs). Turning its crank (**θ2**) tilts the plane in
which the rest of the finger curls, so the finger can close sideways, not only forwards; the
four-bar and RSSR transmission then share the one actuator force among the phalanges.

**The colours** are the stability test of Hamon et al. (2021): the contact forces
f = J⁻ᵀ T⁻ᵀ t at S1..S4 (S1, S2 on the two spherical links, S3 intermediate, S4 distal).
Green: that phalanx pushes on the object. Red: it would have to pull, so it loses contact and
the object is ejected. A grasp is stable only when all four are green. Move θ2 or θ6 and watch
a colour flip; the map shows where, for the θ1 and θ7 of the finger you selected.

**Impossible poses** are not graded: a joint past its stop (brown) or links that collide
(magenta, with the pair named) is not a grasp, and a nearly locked transmission (violet) gives
forces too unreliable to show.
"""


def _finger_title(i: int) -> str:
    return f"finger {i + 1}"


#: Short words for a finger's grasp in the readout table.
_SHORT_STATUS = {
    "singular": "singular",
    "cannot_assemble": "cannot assemble",
    "near_singular": "near singular",
    "interference": "interference",
    "outside_joint_limits": "past a stop",
}


def verdict(view: HandView, finger: int) -> str:
    """A few words: the finger's grasp ("stable", "not stable: f3 ejects"), or its status."""
    status = view.statuses[finger]
    if status != "ok":
        return _SHORT_STATUS.get(status, status.replace("_", " "))
    if not bool(view.forces.ok[finger]):
        return "no force defined"
    f = np.asarray(view.forces.f[finger], dtype=float)
    if np.all(f > 0.0):
        return "stable"
    ejecting = [f"f{k + 1}" for k in range(4) if f[k] < 0.0]
    if not ejecting:
        return "on the edge"
    return f"{', '.join(ejecting)} eject" + ("s" if len(ejecting) == 1 else "")


def status_line(view: HandView, finger: int) -> str:
    """One line for a finger whose pose is not a valid grasp: its status in words and why
    (e.g. the pair of links that interfere); "" for a valid one."""
    status = view.statuses[finger]
    if status == "ok" and bool(view.forces.ok[finger]):
        return ""
    reason = view.reasons[finger] if status != "ok" else str(view.forces.reason[finger])
    words = status_words(status) if status != "ok" else "no force defined"
    return f"<b>{_finger_title(finger)}: {html.escape(words)}</b>" + (
        f" — {html.escape(reason)}" if reason else ""
    )


def force_text(view: HandView, finger: int, k: int, words: bool = True) -> str:
    """f_k of a finger as the readout shows it ("+0.0145 N holds"), or "—" when the pose is not
    a valid grasp (no number is shown for it)."""
    if not view.forces_shown(finger):
        return "—"
    value = float(view.forces.f[finger, k])
    if not words:
        return f"{signed(value, 4)} N"
    mark = _SIGN_MARK.get(sign_word(value, True, view.inputs.f10), "")
    return f"{signed(value, 4)} N {mark}"


def _swatch(rgb) -> str:
    return (
        '<span style="display:inline-block;width:9px;height:9px;border-radius:2px;'
        f'margin-right:4px;background:{css(tuple(rgb))}"></span>'
    )


def readout_html(
    view: HandView, fingers: tuple[int, ...], colours: list[list[tuple[int, int, int]]]
) -> str:
    """The readout: a table of (several fingers) each finger's joints, f1..f4 in N with the
    scene's colour of each contact, and each finger's grasp verdict; then one line per finger
    whose pose is not a valid grasp, saying why."""
    cell = 'style="text-align:right;padding:0 2px;white-space:nowrap"'
    head = "".join(f"<th {cell}>{_finger_title(i)}</th>" for i in fingers)
    rows = [f"<tr><th></th>{head}</tr>"]
    if len(fingers) > 1:
        q = view.inputs.q_array
        for index, joint in enumerate(JOINTS):
            cells = "".join(f"<td {cell}>{fixed(deg(q[i, index]), 1)}°</td>" for i in fingers)
            rows.append(f"<tr><td>θ{joint[-1]}</td>{cells}</tr>")
    for k in range(4):
        cells = "".join(
            f"<td {cell}>{_swatch(colours[i][k]) if colours[i] else ''}"
            f"{force_text(view, i, k, words=len(fingers) == 1)}</td>"
            for i in fingers
        )
        rows.append(f"<tr><td>f{k + 1}</td>{cells}</tr>")
    cells = "".join(f"<td {cell}><b>{verdict(view, i)}</b></td>" for i in fingers)
    rows.append(f"<tr><td>grasp</td>{cells}</tr>")
    lines = [line for line in (status_line(view, i) for i in fingers) if line]
    notes = "".join(f'<div style="margin-top:2px">{line}</div>' for line in lines)
    return (
        '<div class="fv-readout" style="font-size:0.8em;line-height:1.3;padding:0 0.75em">'
        '<table style="width:100%;border-collapse:collapse">'
        + "".join(rows)
        + f"</table>{notes}</div>"
    )


def target_markdown(result) -> str:
    """The fingertip target's outcome: status, tip error, and the reason on its own line."""
    status = str(result.status).replace("_", " ")
    text = f"target: **{status}**, tip error {float(result.tip_error):.3g} mm"
    if int(result.iterations) > 0:
        text += f" after {int(result.iterations)} refining iterations"
    if str(result.reason):
        text += f"  \n_{result.reason}_"
    return text


class _PerView:
    """What every panel showing the same view and fingers shows alike, computed once: the
    sliders' (low, high, value) in degrees and the readout (many pages, one change)."""

    def __init__(self, size: int = 8) -> None:
        self._entries: OrderedDict[tuple[int, tuple[int, ...]], tuple] = OrderedDict()
        self._size = size
        self._lock = threading.Lock()

    def get(self, view: HandView, fingers: tuple[int, ...], colours) -> tuple[dict, str]:
        key = (id(view), fingers)
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None and entry[0] is view:
                return entry[1], entry[2]
        q = view.inputs.q_array[list(fingers)]
        sliders = {}
        for index, joint in enumerate(JOINTS):
            low, high = view.design_data.slider_ranges[joint]
            values = q[:, index]
            mean = float(values.mean())
            low_mean = low + (mean - float(values.min()))
            high_mean = high - (float(values.max()) - mean)
            if low_mean > high_mean:  # a spread wider than the stops: only the mean as it is
                low_mean = high_mean = mean
            low_deg, high_deg = round(deg(low_mean), 1), round(deg(high_mean), 1)
            value = min(max(round(deg(mean), 1), low_deg), high_deg)
            sliders[joint] = (low_deg, high_deg, value, low_mean, high_mean, mean)
        readout = readout_html(view, fingers, colours)
        with self._lock:
            self._entries[key] = (view, sliders, readout)
            while len(self._entries) > self._size:
                self._entries.popitem(last=False)
        return sliders, readout


_PER_VIEW = _PerView()


class HandPanel:
    """The hand's folders in one person's GUI."""

    def __init__(self, session: Session, gui: viser.GuiApi) -> None:
        self.session = session
        self.gui = gui
        self.state = session.app.state
        self._local = threading.local()
        self._shown_marker: str | None = None
        self._shown_picture: MapPicture | None = None
        self._map_lock = threading.Lock()
        self._target_shown: tuple[str, str, str] | None = None
        self._slider_shown: dict[int, tuple] = {}
        #: per slider: the value it had when the app last wrote it, or when this person's
        #: value was last applied; a slider holding another value has this person's newer
        #: value on its way to the state, and a page update (which may carry an older state,
        #: :mod:`app.fanout`) leaves it alone
        self._slider_known: dict[int, float] = {}
        self._readout_shown: str | None = None
        self._form_shown: bool | None = None
        view = self.state.hand
        tell = session.tell
        who = session.who
        restore = self._restore

        def guard(what: str, restore_after: bool = True):
            return guarded(what, tell, restore if restore_after else None, who=who)

        with gui.add_folder("Spatial hand (Hamon et al.)"):
            self.finger = gui.add_dropdown(
                "Finger",
                options=tuple(FINGER_LABELS.values()),
                initial_value=FINGER_LABELS[session.selected],
                hint="which finger your sliders, map and fingertip target drive (yours only)",
            )
            self.sliders: dict[str, viser.GuiSliderHandle] = {}
            for joint in JOINTS:
                low, high = view.design_data.slider_ranges[joint]
                self.sliders[joint] = gui.add_slider(
                    JOINT_LABELS_ALL[joint] if session.selected == "all" else JOINT_LABELS[joint],
                    min=round(deg(low), 1),
                    max=round(deg(high), 1),
                    step=0.1,
                    initial_value=round(deg(low), 1),
                    hint="within the joint's stops; with all three fingers: their mean, moving "
                    "every finger by the same step",
                )
            self.forces = gui.add_html("")
        with gui.add_folder("Stability map (Figure 11)"):
            self.map_marker = gui.add_html("")
            self.map_picture = gui.add_html("")
            self.map_force = gui.add_dropdown(
                "Map of",
                options=("f1", "f2", "f3", "f4"),
                initial_value=f"f{session.map_force}",
                hint="which contact force the map shows (yours only)",
            )
            self.pick = {
                joint: gui.add_slider(label, min=0.0, max=1.0, step=0.1, initial_value=0.0)
                for joint, label in PICK_LABELS.items()
            }
            self.legend = gui.add_html(LEGEND_HTML)
        with gui.add_folder("Grasp and actuator", expand_by_default=False):
            self.grasp = gui.add_button_group("Grasp", options=GRASP_CHOICES)
            self.grasp_note = gui.add_markdown(
                "A grasp turns each finger's plane (θ2); θ1, θ6, θ7 keep how far each finger "
                "is closed.  \n"
                + "  \n".join(f"*{name}*: {preset.rule}" for name, preset in GRASP_PRESETS.items())
            )
            self.reset = gui.add_button("Reset to home", hint="every finger home, f10 = 1 N")
            with gui.add_form("Actuator force") as self.f10_form:
                self.f10 = gui.add_text(
                    "f10 (N)",
                    fixed(view.inputs.f10, 3),
                    hint="0 < f10 <= 1000 N; Enter or Apply",
                )
                self.f10_apply = gui.add_button("Apply f10")
        with gui.add_folder("Fingertip target", expand_by_default=False):
            self.target_hint = gui.add_markdown(
                "Select finger 1, 2 or 3, then drag the gizmo at its fingertip, or type x, y, "
                "z (palm frame, mm, each within ±400) and press Enter or Solve: θ2, θ6, θ7 are "
                "solved within the stops, θ1 stays at home."
            )
            with gui.add_form("Target (mm)") as self.target_form:
                self.target_x = gui.add_text("Tip x (mm)", "")
                self.target_y = gui.add_text("Tip y (mm)", "")
                self.target_z = gui.add_text("Tip z (mm)", "")
                self.target_apply = gui.add_button("Solve for this target")
            self.target_result = gui.add_markdown("")
        self.design = DesignPanel(session, gui)
        self.explorer = DesignExplorer(session, gui)
        with gui.add_folder("How it works", expand_by_default=False):
            gui.add_markdown(TEACHING_MARKDOWN)

        on_finger = guard("the finger choice")(self._on_finger)
        self.finger.on_update(lambda _e: on_finger())
        # A drag sends many updates: each slider applies the newest value only (app.coalesce);
        # the writes of show() (this thread, syncing) are not changes and are skipped first.
        for joint, slider in self.sliders.items():
            handler = LatestWins(guard(f"the {joint} slider")(self._joint_handler(joint, slider)))
            slider.on_update(lambda _e, handler=handler: None if self._syncing else handler())
        for joint, slider in self.pick.items():
            handler = LatestWins(
                guard(f"the map's {joint} slider")(self._joint_handler(joint, slider))
            )
            slider.on_update(lambda _e, handler=handler: None if self._syncing else handler())
        on_f10 = guard("f10")(self._on_f10)
        self.f10_form.on_submit(lambda _e: on_f10())
        self.f10_apply.on_click(lambda _e: on_f10())
        on_grasp = guard("the grasp preset")(self._on_grasp)
        self.grasp.on_click(lambda _e: on_grasp())
        on_reset = guard("reset")(self.state.reset_hand)
        self.reset.on_click(lambda _e: on_reset())
        on_target = guard("the fingertip target")(self._on_target)
        self.target_form.on_submit(lambda _e: on_target())
        self.target_apply.on_click(lambda _e: on_target())
        on_map = guard("the map choice")(self._on_map_force)
        self.map_force.on_update(lambda _e: on_map())
        self.show(view)

    # -- helpers ---------------------------------------------------------------------------
    @property
    def _syncing(self) -> bool:
        return getattr(self._local, "syncing", False)

    @property
    def fingers(self) -> tuple[int, ...]:
        return self.session.fingers

    def _table(self, view: HandView) -> tuple[dict, str]:
        return _PER_VIEW.get(view, self.fingers, self.session.app.hand_scene.colours)

    def slider_range(self, view: HandView, joint: str) -> tuple[float, float]:
        """(low, high) rad of a slider: the joint's stops; with several fingers, the range of
        their mean that keeps every finger within the stops."""
        entry = self._table(view)[0][joint]
        return entry[3], entry[4]

    def slider_value(self, view: HandView, joint: str) -> float:
        """rad: the selected finger's value, or the mean of several."""
        return self._table(view)[0][joint][5]

    # -- callbacks: change the state only ------------------------------------------------
    def _on_finger(self) -> None:
        if self._syncing:
            return
        by_label = {label: key for key, label in FINGER_LABELS.items()}
        self.session.select(by_label[self.finger.value])

    def _joint_handler(self, joint: str, slider: viser.GuiSliderHandle):
        def handler() -> None:
            if self._syncing:
                return
            value = float(slider.value)
            if not (slider.min - 1e-9 <= value <= slider.max + 1e-9):
                # A partial value typed in the slider's own box (e.g. "-1" on the way to
                # "-120"): not a position of the slider; the box clamps it when left.
                return
            try:
                low, high = self.slider_range(self.state.hand, joint)
                target = min(max(rad(value), low), high)
                self.state.set_joint(joint, target, self.fingers)
            finally:  # applied (or refused): page updates show the state in this slider again
                with self.session.render_lock:
                    self._slider_known[id(slider)] = value

        return handler

    def _on_f10(self) -> None:
        try:
            value = parse_in_range(self.f10.value, "f10", "N", F10_RANGE)
        except InputRefused:
            self._show_f10(self.state.hand, force=True)
            raise
        self.state.set_f10(value)
        self._show_f10(self.state.hand, force=True)

    def _on_grasp(self) -> None:
        self.state.apply_grasp(self.grasp.value)

    def _on_target(self) -> None:
        if self.session.selected == "all":
            raise InputRefused(
                "the fingertip target drives one finger: select finger 1, 2 or 3 first"
            )
        boxes = {"tip x": self.target_x, "tip y": self.target_y, "tip z": self.target_z}
        target = []
        try:
            for name, box in boxes.items():
                target.append(parse_in_range(box.value, name, "mm", TARGET_RANGE))
        except InputRefused:
            self._show_target(self.state.hand, force=True)
            raise
        self.session.solve_target(tuple(target))

    def _on_map_force(self) -> None:
        if self._syncing:
            return
        self.session.set_map_force(int(self.map_force.value[1:]))

    def _restore(self) -> None:
        self.show(self.state.hand)

    # -- state -> widgets ----------------------------------------------------------------
    def show(self, view: HandView) -> None:
        """Write ``view`` to this person's widgets."""
        self._local.syncing = True
        try:
            session = self.session
            label = FINGER_LABELS[session.selected]
            if self.finger.value != label:
                self.finger.value = label
            table, content = self._table(view)
            labels = JOINT_LABELS_ALL if session.selected == "all" else JOINT_LABELS
            for joint, slider in self.sliders.items():
                self._show_slider(table[joint], slider, labels[joint])
            for joint, slider in self.pick.items():
                self._show_slider(table[joint], slider, PICK_LABELS[joint])
            if self._readout_shown != content:
                self.forces.content = content
                self._readout_shown = content
            self._show_f10(view)
            self._show_target(view)
            single = session.selected != "all"
            if self._form_shown != single:
                self.target_form.visible = single
                self._form_shown = single
            map_label = f"f{session.map_force}"
            if self.map_force.value != map_label:
                self.map_force.value = map_label
        finally:
            self._local.syncing = False

    def _show_slider(self, entry: tuple, slider: viser.GuiSliderHandle, label: str) -> None:
        low_deg, high_deg, value = entry[:3]
        shown = self._slider_shown.get(id(slider))
        if shown != (label, low_deg, high_deg):
            if slider.label != label:
                slider.label = label
            if (slider.min, slider.max) != (low_deg, high_deg):
                slider.min, slider.max = low_deg, high_deg
                slider.disabled = low_deg >= high_deg
            self._slider_shown[id(slider)] = (label, low_deg, high_deg)
        known = self._slider_known.get(id(slider))
        if known is not None and slider.value != known:
            return  # this person's newer value is being applied: its update will follow
        if abs(slider.value - value) > 0.05:
            slider.value = value
        self._slider_known[id(slider)] = slider.value

    def _show_f10(self, view: HandView, force: bool = False) -> None:
        text = fixed(view.inputs.f10, 3).rstrip("0").rstrip(".")
        if force or self.f10.value == getattr(self, "_f10_shown", None):
            if self.f10.value != text:
                self.f10.value = text
            elif force:  # the person typed something the state refused: write it back
                self.f10.value = text + " "
                self.f10.value = text
        self._f10_shown = text

    def _show_target(self, view: HandView, force: bool = False) -> None:
        """The target boxes show the person's typed target, else the finger's fingertip; a box
        the person is editing is left alone unless ``force``."""
        session = self.session
        if session.selected == "all" and not force and self._target_shown == ("", "", ""):
            if session.target_result is None and not self.target_result.content:
                return
        if session.selected == "all":
            shown = ("", "", "")
        else:
            point = session.target_mm if session.target_mm is not None else session.tip_mm(view)
            shown = tuple(fixed(v, 2) for v in point)
        boxes = (self.target_x, self.target_y, self.target_z)
        previous = self._target_shown or ("", "", "")
        for box, text, before in zip(boxes, shown, previous, strict=True):
            untouched = box.value == before
            if force or untouched:
                if box.value != text:
                    box.value = text
                elif force:
                    box.value = text + " "
                    box.value = text
        self._target_shown = shown  # type: ignore[assignment]
        result = session.target_result
        content = target_markdown(result) if result is not None else ""
        if self.target_result.content != content:
            self.target_result.content = content

    def show_map(
        self,
        picture: MapPicture | None,
        view: HandView,
        busy: MapRequest | None,
        markers: list[tuple[float, float, str]],
    ) -> None:
        """The map: the picture (only when it changed) and the markers (theta2, theta6, label)
        over it; ``busy``: a slice being computed for this person (the old picture stays,
        veiled, until the new one is ready). Called from the GUI thread and from the map's
        worker: one at a time."""
        with self._map_lock:
            if picture is not None and picture is not self._shown_picture:
                self.map_picture.content = picture.html
                self._shown_picture = picture
            shown = self._shown_picture
            if busy is not None and shown is not None and shown.request == busy:
                busy = None  # delivered meanwhile by the worker
            if shown is None:
                text = "computing the map …"
                marker = f'<div style="padding:0 0.6em;font-size:0.85em">{text}</div>'
            else:
                note = busy.slice_text() if busy is not None else None
                marker = shown.marker_html(markers, busy=note)
            if marker != self._shown_marker:
                self.map_marker.content = marker
                self._shown_marker = marker


__all__ = [
    "F10_RANGE",
    "FINGER_LABELS",
    "JOINT_LABELS",
    "TARGET_RANGE",
    "HandPanel",
    "readout_html",
    "target_markdown",
    "verdict",
]

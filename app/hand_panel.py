"""GUI panels for the spatial hand: pose, target, forces, teaching, design and stability map.

Callbacks only change the review state (:class:`app.state.ReviewState`); :meth:`HandPanel.show`
writes a view back to the widgets. Angles are degrees here and radians in the state (the
conversion is :mod:`app.units`). Writing a widget from Python fires its callback in viser, so
``show`` raises a per-thread guard that the callbacks check.
"""

from __future__ import annotations

import threading

import numpy as np
import viser

from .colours import LEGEND_HTML, sign_word
from .errors import guarded
from .hand_state import GRASP_CHOICES, HandView
from .stability_image import StabilityPicture, render_stability_picture
from .state import EDITABLE_DESIGN_FIELDS, ReviewState
from .units import deg, rad

_SIGN_MARK = {
    "pushes (holds)": "(+ holds)",
    "pulls (ejects)": "(− ejects)",
    "≈ 0": "(≈ 0)",
    "undefined": "",
}
JOINTS = ("theta1", "theta2", "theta6", "theta7")
JOINT_LABELS = {
    "theta1": "θ1 proximal (°)",
    "theta2": "θ2 spherical (°)",
    "theta6": "θ6 intermediate (°)",
    "theta7": "θ7 distal (°)",
}
FINGER_LABELS = {"all": "all three", "1": "finger 1", "2": "finger 2", "3": "finger 3"}
DESIGN_LABELS = {
    "alpha": ("α crank arc (°)", "deg"),
    "eta": ("η ground/coupler arc (°)", "deg"),
    "l1": ("l1 crank chord (mm)", "mm"),
    "l2": ("l2 intermediate (mm)", "mm"),
    "l3": ("l3 distal (mm)", "mm"),
    "a0": ("a0 lever |O1P9| (mm)", "mm"),
    "a1": ("a1 five-bar crank (mm)", "mm"),
    "a2": ("a2 RSSR crank (mm)", "mm"),
    "b1": ("b1 five-bar rod (mm)", "mm"),
    "b2": ("b2 RSSR rod (mm)", "mm"),
    "c0": ("c0 palm |O1P11| (mm)", "mm"),
    "c1": ("c1 rocker arm (mm)", "mm"),
    "c2": ("c2 distal arm (mm)", "mm"),
}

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
a colour flip; the map below shows where.
"""


def forces_markdown(view: HandView) -> str:
    """A table of f1..f4 (N) with their signs for the selected finger(s)."""
    inputs = view.inputs
    fingers = inputs.selected_indices
    oks = [bool(view.forces.ok[i]) for i in fingers]
    forces = [np.asarray(view.forces.f[i], dtype=float) for i in fingers]
    header = " | ".join(f"finger {i + 1}" for i in fingers)
    lines = [f"| force | {header} |", "|---|" + "---:|" * len(fingers)]
    for k in range(4):
        cells = []
        for ok, f in zip(oks, forces, strict=True):
            if not ok:
                cells.append("—")
            else:
                cells.append(f"{f[k]:+.4f} N {_SIGN_MARK[sign_word(f[k], ok, inputs.f10)]}")
        lines.append(f"| f{k + 1} | " + " | ".join(cells) + " |")
    verdicts = []
    for i, ok, f in zip(fingers, oks, forces, strict=True):
        if not ok:
            verdicts.append(f"finger {i + 1}: _{view.forces.status[i]}_ ({view.forces.reason[i]})")
        elif np.all(f > 0.0):
            verdicts.append(f"finger {i + 1}: **stable** (all f_i > 0)")
        else:
            verdicts.append(f"finger {i + 1}: not stable")
    lines += ["", "  \n".join(verdicts), ""]
    if view.target is not None:
        result = view.target
        lines += [
            f"target: **{str(result.status).replace('_', ' ')}**, tip error "
            f"{float(result.tip_error):.3g} mm ({int(result.iterations)} iterations)",
        ]
        if str(result.reason):
            lines.append(f"_{result.reason}_")
    return "\n".join(lines)


class HandPanel:
    """The hand's folders in the GUI."""

    def __init__(self, server: viser.ViserServer, state: ReviewState) -> None:
        self.server = server
        self.state = state
        self._local = threading.local()
        self._pictures: dict[tuple[int, int], StabilityPicture] = {}
        self._last_marker: tuple | None = None
        view = state.hand
        gui = server.gui
        restore = self._restore
        with gui.add_folder("Spatial hand (Hamon et al.)"):
            self.finger = gui.add_dropdown(
                "Finger",
                options=tuple(FINGER_LABELS.values()),
                initial_value=FINGER_LABELS[view.inputs.selected],
                hint="which finger the sliders and the fingertip target drive",
            )
            self.sliders: dict[str, viser.GuiSliderHandle] = {}
            for joint in JOINTS:
                low, high = view.design_data.slider_ranges[joint]
                value = float(
                    view.inputs.q_array[view.inputs.selected_indices[0], JOINTS.index(joint)]
                )
                self.sliders[joint] = gui.add_slider(
                    JOINT_LABELS[joint],
                    min=round(deg(low), 1),
                    max=round(deg(high), 1),
                    step=0.1,
                    initial_value=float(np.clip(round(deg(value), 1), deg(low), deg(high))),
                )
            self.f10 = gui.add_number(
                "f10 actuator (N)", view.inputs.f10, min=0.01, max=1000.0, step=0.1
            )
            self.grasp = gui.add_button_group("Grasp", options=GRASP_CHOICES)
            self.reset = gui.add_button("Reset to home")
            self.show_transmission = gui.add_checkbox("Show transmission", True)
            self.show_spherical = gui.add_checkbox("Show spherical axes and arcs", True)
            self.show_arrows = gui.add_checkbox("Show force arrows", True)
            self.show_labels = gui.add_checkbox("Show force labels", False)
            self.forces = gui.add_markdown(forces_markdown(view))
            self.legend = gui.add_html(LEGEND_HTML)
        with gui.add_folder("Fingertip target (selected finger)", expand_by_default=False):
            self.target_hint = gui.add_markdown(
                "Select finger 1, 2 or 3, then drag the gizmo at its fingertip or type x, y, z "
                "(palm frame, mm): θ2, θ6, θ7 are solved for it, θ1 stays at home."
            )
            limits = {"min": -400.0, "max": 400.0, "step": 0.1}
            self.target_x = gui.add_number("Tip x (mm)", 0.0, **limits)
            self.target_y = gui.add_number("Tip y (mm)", 0.0, **limits)
            self.target_z = gui.add_number("Tip z (mm)", 0.0, **limits)
        with gui.add_folder("How it works", expand_by_default=False):
            gui.add_markdown(TEACHING_MARKDOWN)
        with gui.add_folder("Design (Table 1)", expand_by_default=False):
            self.design: dict[str, viser.GuiNumberHandle] = {}
            for name in EDITABLE_DESIGN_FIELDS:
                label, unit = DESIGN_LABELS[name]
                value = getattr(view.inputs.design, name)
                shown = deg(value) if unit == "deg" else value
                self.design[name] = gui.add_number(label, round(shown, 4), step=0.5)
            self.design_note = gui.add_markdown(
                "An invalid design is refused with a message naming the rule; the last valid "
                "design stays on screen."
            )
        with gui.add_folder("Stability map (Figure 11)", expand_by_default=True):
            self.map_force = gui.add_dropdown(
                "Map of",
                options=("f1", "f2", "f3", "f4"),
                initial_value=f"f{view.inputs.map_force}",
            )
            # JPEG: several times faster to encode and decode than PNG for this picture, which
            # is re-sent whenever the pose marker moves.
            self.map_image = gui.add_image(
                self._map_pixels(view), label="θ2 × θ6 (rad)", format="jpeg", jpeg_quality=85
            )
            gui.add_markdown(
                "θ1 and θ7 at home; black line: f = 0; cross: the pose of the selected finger "
                "(finger 1 when all are selected)."
            )

        on_finger = guarded(server, "the finger choice", restore)(self._on_finger)
        self.finger.on_update(lambda _e: on_finger())
        for joint, slider in self.sliders.items():
            handler = guarded(server, f"the {joint} slider", restore)(self._joint_handler(joint))
            slider.on_update(lambda _e, handler=handler: handler())
        on_f10 = guarded(server, "f10", restore)(self._on_f10)
        self.f10.on_update(lambda _e: on_f10())
        on_grasp = guarded(server, "the grasp preset", restore)(self._on_grasp)
        self.grasp.on_click(lambda _e: on_grasp())
        on_reset = guarded(server, "reset", restore)(self.state.reset_hand)
        self.reset.on_click(lambda _e: on_reset())
        on_toggle = guarded(server, "a display toggle")(self._on_toggle)
        for box in (
            self.show_transmission,
            self.show_spherical,
            self.show_arrows,
            self.show_labels,
        ):
            box.on_update(lambda _e: on_toggle())
        on_target = guarded(server, "the fingertip target", restore)(self._on_target)
        for box in (self.target_x, self.target_y, self.target_z):
            box.on_update(lambda _e: on_target())
        on_design = guarded(server, "the design", restore)(self._on_design)
        for name, box in self.design.items():
            box.on_update(lambda _e, name=name: on_design(name))
        on_map = guarded(server, "the map choice", restore)(self._on_map_force)
        self.map_force.on_update(lambda _e: on_map())
        self.toggle_listeners: list = []

    # -- helpers ---------------------------------------------------------------------------
    @property
    def _syncing(self) -> bool:
        return getattr(self._local, "syncing", False)

    def _picture(self, view: HandView) -> StabilityPicture:
        key = (id(view.design_data), view.inputs.map_force)
        picture = self._pictures.get(key)
        if picture is None:
            self._pictures = {
                k: v for k, v in self._pictures.items() if k[0] == id(view.design_data)
            }
            picture = render_stability_picture(
                view.design_data.stability, view.inputs.map_force - 1, view.design_data.home
            )
            self._pictures[key] = picture
        return picture

    def _marker_key(self, view: HandView) -> tuple:
        """What the map image shows: picture and marker pixel (no re-encode if unchanged)."""
        picture = self._picture(view)
        q = view.inputs.q_array[view.inputs.selected_indices[0]]
        return (id(picture), picture.marker_pixel(q[1], q[2]))

    def _map_pixels(self, view: HandView) -> np.ndarray:
        finger = view.inputs.selected_indices[0]
        q = view.inputs.q_array[finger]
        return self._picture(view).with_marker(q[1], q[2])

    def display_toggles(self) -> dict[str, bool]:
        return {
            "show_transmission": bool(self.show_transmission.value),
            "show_spherical": bool(self.show_spherical.value),
            "show_arrows": bool(self.show_arrows.value),
            "show_labels": bool(self.show_labels.value),
        }

    # -- callbacks: change the state only ------------------------------------------------
    def _on_finger(self) -> None:
        if self._syncing:
            return
        by_label = {label: key for key, label in FINGER_LABELS.items()}
        self.state.set_hand(selected=by_label[self.finger.value])

    def _joint_handler(self, joint: str):
        def handler() -> None:
            if self._syncing:
                return
            self.state.set_joint(joint, rad(self.sliders[joint].value))

        return handler

    def _on_f10(self) -> None:
        if self._syncing:
            return
        self.state.set_hand(f10=self.f10.value)

    def _on_grasp(self) -> None:
        self.state.apply_grasp(self.grasp.value)

    def _on_toggle(self) -> None:
        for listener in self.toggle_listeners:
            listener(self.display_toggles())

    def _on_target(self) -> None:
        if self._syncing:
            return
        self.state.set_hand_target((self.target_x.value, self.target_y.value, self.target_z.value))

    def _on_design(self, name: str) -> None:
        if self._syncing:
            return
        unit = DESIGN_LABELS[name][1]
        value = self.design[name].value
        self.state.set_design(**{name: rad(value) if unit == "deg" else float(value)})

    def _on_map_force(self) -> None:
        if self._syncing:
            return
        self.state.set_hand(map_force=int(self.map_force.value[1:]))

    def _restore(self) -> None:
        self.show(self.state.hand)

    # -- state -> widgets ----------------------------------------------------------------
    def show(self, view: HandView, *, tip_mm: np.ndarray | None = None) -> None:
        """Write ``view`` to the widgets; ``tip_mm`` is the selected finger's fingertip (palm
        frame) shown in the target boxes when no target was typed."""
        self._local.syncing = True
        try:
            inputs = view.inputs
            self.finger.value = FINGER_LABELS[inputs.selected]
            finger = inputs.selected_indices[0]
            for joint, slider in self.sliders.items():
                low, high = view.design_data.slider_ranges[joint]
                low_deg, high_deg = round(deg(low), 1), round(deg(high), 1)
                if slider.min != low_deg or slider.max != high_deg:
                    slider.min, slider.max = low_deg, high_deg
                value = deg(inputs.q_array[finger, JOINTS.index(joint)])
                value = float(np.clip(round(value, 1), low_deg, high_deg))
                if abs(slider.value - value) > 0.05:
                    slider.value = value
            if self.f10.value != inputs.f10:
                self.f10.value = inputs.f10
            if inputs.target_mm is not None:
                shown = inputs.target_mm
            elif tip_mm is not None:
                shown = tuple(float(v) for v in tip_mm)
            else:
                shown = None
            if shown is not None:
                boxes = (self.target_x, self.target_y, self.target_z)
                for box, value in zip(boxes, shown, strict=True):
                    value = float(value) if inputs.target_mm is not None else round(value, 3)
                    if box.value != value:
                        box.value = value
            disabled = inputs.selected == "all"
            for box in (self.target_x, self.target_y, self.target_z):
                box.disabled = disabled
            for name, box in self.design.items():
                unit = DESIGN_LABELS[name][1]
                value = getattr(inputs.design, name)
                value = round(deg(value) if unit == "deg" else float(value), 4)
                if abs(box.value - value) > 1e-9:
                    box.value = value
            self.map_force.value = f"f{inputs.map_force}"
            self.forces.content = forces_markdown(view)
            marker_key = self._marker_key(view)
            if marker_key != self._last_marker:
                self.map_image.image = self._map_pixels(view)
                self._last_marker = marker_key
        finally:
            self._local.syncing = False

"""One person's Grasp panel: the object, the closing's settings, Close / Cancel, the playback.

Built on a client's own GUI by :class:`app.session.Session` (its "Grasp" tab). Shared (the review
state, :mod:`app.grasp_state`): the object and the closing's settings, and the latest closing's
result. This person's: the object's gizmo, what they type, their playback (frame, play/pause)
and whether their scene shows it.

* **Object**: sphere, cylinder, box or an uploaded STL/OBJ (:func:`parse_upload`: at most
  :data:`app.grasp_state.MAX_UPLOAD_BYTES`, :data:`app.grasp_state.MAX_MESH_FACES` triangles,
  watertight; parsed in memory, never written to disk), its size and centre typed (staged:
  read on Enter or Apply, :mod:`app.inputs`) or dragged with a gizmo. An object that
  intersects the palm or the fingers at the start preset is refused with the core's reason.
* **Cases**: the documented grasp cases (:data:`kinematics.grasp.GRASP_CASES`) set the object,
  the start preset and f10.
* **Close the hand / Close finger N** ask the app's :class:`app.grasp_service.GraspService`
  (off the GUI thread; the latest request wins; Cancel stops it); every page shows the progress.
* **Playback**: play/pause and a timeline slider over the closing's frames; the frame's links
  are coloured by their contact state, with contact points and force arrows
  (:mod:`app.grasp_scene`); the table shows the frame's forces and the closing's order of
  contacts, ejections, net wrench, epsilon and whether the hand holds the object.
"""

from __future__ import annotations

import html
import io
import logging
import threading
import time
from dataclasses import replace
from pathlib import PurePosixPath
from typing import TYPE_CHECKING

import numpy as np
import viser

from kinematics.grasp import CONTACT_LINKS, GRASP_CASES
from kinematics.hand import GRASP_NAMES

from .colours import LEGEND_HTML, css, grasp_state_colour
from .errors import guarded
from .grasp_scene import GraspPlaybackNodes
from .grasp_service import GraspJob, GraspOutcome
from .grasp_state import (
    MAX_MESH_FACES,
    MAX_UPLOAD_BYTES,
    MESH_SUFFIXES,
    OBJECT_KINDS,
    OBJECT_LABELS,
    STEPS_RANGE,
    GraspResult,
    GraspSettings,
    GraspView,
    MeshData,
    with_object,
)
from .inputs import BoxRange, InputRefused, parse_in_range
from .units import fixed, mm_to_scene, scene_to_mm, signed
from .uploads import UploadRefused, check_upload, limit_upload

if TYPE_CHECKING:
    from .hand_panel import HandPanel
    from .session import Session

LOG = logging.getLogger("fingerviz")

#: Frames per second of the playback.
PLAYBACK_FPS = 10.0
#: What the boxes accept (mm, N).
POSITION_RANGE = BoxRange(-300.0, 300.0, why="within 300 mm of the palm centre on each axis")
SIZE_RANGE = BoxRange(0.0, 300.0, low_open=True, why="a size between 0 and 300 mm")
F10_RANGE = BoxRange(0.0, 1000.0, low_open=True, why="the actuator pulls, at most 1000 N")
MU_RANGE = BoxRange(0.0, 10.0, why="a Coulomb friction coefficient, 0 to 10")
STEPS_BOX = BoxRange(float(STEPS_RANGE[0]), float(STEPS_RANGE[1]), why="whole steps")
#: Short words for how a finger's closing ended (:data:`kinematics.grasp.STOP_REASONS`).
STOP_WORDS = {
    "stall": "stalled at f10",
    "stroke_end": "end of stroke",
    "joint_limit": "at its stops",
    "blocked": "blocked",
    "not_converged": "not converged",
}
LINK_WORDS = {
    "crank_1": "crank 1",
    "crank_2": "crank 2",
    "intermediate": "intermediate",
    "distal": "distal",
}
UNIT_LABELS = {"mm": "mm", "cm": "cm", "m": "m", "in": "inch"}
GRASP_NOTE = (
    "Each finger's actuator closes it on the object (held fixed) until it stalls at f10; "
    "contacts are frictionless, mu only enters the grasp quality ε."
)


def parse_upload(name: str, content: bytes) -> MeshData:
    """The mesh of an uploaded STL or OBJ file, parsed in memory (:mod:`app.uploads`: the name
    is only shown; trimesh reads the bytes, never a path, so an OBJ's ``mtllib`` opens nothing).

    Raises:
        UploadRefused: another file type, a file over :data:`MAX_UPLOAD_BYTES`, an empty one,
            one that holds no triangle mesh, more than :data:`MAX_MESH_FACES` triangles, or a
            mesh that is not closed (the core's :class:`kinematics.grasp.MeshObject` says why).
    """
    import trimesh

    shown = check_upload(name, content, suffixes=MESH_SUFFIXES, max_bytes=MAX_UPLOAD_BYTES,
                         what="an STL or OBJ file")  # fmt: skip
    suffix = PurePosixPath(shown).suffix.lower()
    try:
        mesh = trimesh.load(io.BytesIO(bytes(content)), file_type=suffix[1:], force="mesh",
                            process=True, resolver=None)  # fmt: skip
    except Exception as error:  # trimesh raises many types for an unreadable file
        raise UploadRefused(
            f"{shown} refused: not a readable {suffix[1:].upper()} ({error})"
        ) from None
    faces = getattr(mesh, "faces", None)
    if faces is None or len(faces) == 0:
        raise UploadRefused(f"{shown} refused: the file holds no triangle mesh")
    if len(faces) > MAX_MESH_FACES:
        raise UploadRefused(
            f"{shown} refused: {len(faces)} triangles, more than the {MAX_MESH_FACES} a closing "
            "takes (its time grows with them): simplify the mesh first"
        )
    data = MeshData(shown, np.asarray(mesh.vertices), np.asarray(mesh.faces))
    from kinematics.grasp import MeshObject

    try:
        MeshObject((data.vertices, data.faces))  # watertight, oriented, no degenerate face
    except ValueError as error:
        raise UploadRefused(f"{shown} refused: {str(error).removeprefix('MeshObject: ')}") from None
    return data


def _swatch(rgb) -> str:
    return (
        '<span style="display:inline-block;width:9px;height:9px;border-radius:2px;'
        f'margin-right:3px;background:{css(tuple(rgb))}"></span>'
    )


def _vector(values, decimals: int) -> str:
    return "(" + ", ".join(signed(float(v), decimals) for v in values) + ")"


def table_html(result: GraspResult, frame: int) -> str:
    """The readout of a closing at ``frame``: per finger the actuator force and each link's
    state and force (the scene's colour beside it), how its closing ended, its order of
    contacts and ejections; then the net wrench, epsilon and held (the hand), and why a finger
    or the frame is not valid."""
    frames = result.frames
    t = int(min(max(frame, 0), frames.count - 1))
    cell = 'style="text-align:right;padding:0 2px;white-space:nowrap"'
    head = "".join(f"<th {cell}>finger {i + 1}</th>" for i in range(3))
    rows = [f"<tr><th></th>{head}</tr>"]
    closings = result.closings

    def per_finger(text_of) -> str:
        return "".join(
            f"<td {cell}>{text_of(i) if closings[i] is not None else '—'}</td>" for i in range(3)
        )

    def interferes(i: int) -> bool:
        return frames.finger_status(t, i) == "interference"

    def actuator(i: int) -> str:
        return "—" if interferes(i) else f"{fixed(frames.actuator_force[t, i], 3)} N"

    rows.append(f"<tr><td>F actuator</td>{per_finger(actuator)}</tr>")
    for k, link in enumerate(CONTACT_LINKS):

        def force(i: int, k: int = k) -> str:
            state = str(frames.states[t, i, k])
            if interferes(i):
                return "—"
            value = (
                f"{fixed(frames.forces[t, i, k], 3)} N"
                if bool(frames.in_contact[t, i, k])
                else {"ejected": "ejected", "free": "·"}.get(state, "·")
            )
            return f"{_swatch(grasp_state_colour(state))}{value}"

        rows.append(f"<tr><td>{LINK_WORDS[link]}</td>{per_finger(force)}</tr>")

    def ended(i: int) -> str:
        closing = closings[i]
        return STOP_WORDS.get(closing.stop, closing.stop) if closing.ok else str(closing.status)

    def order(i: int) -> str:
        words = [LINK_WORDS[link] for link in closings[i].order]
        return ", ".join(words) if words else "none"

    def ejections(i: int) -> str:
        found = [f"{LINK_WORDS[link]} (frame {row})" for link, row in closings[i].ejections]
        return ", ".join(found) if found else "none"

    rows.append(f"<tr><td>ended</td>{per_finger(ended)}</tr>")
    rows.append(f"<tr><td>order</td>{per_finger(order)}</tr>")
    rows.append(f"<tr><td>ejections</td>{per_finger(ejections)}</tr>")
    lines = []
    grasp = result.grasp
    if grasp is not None:
        wrench = np.asarray(grasp.net_wrench)
        lines.append(
            f"net wrench on the object: F = {_vector(wrench[:3], 3)} N, "
            f"M = {_vector(wrench[3:], 2)} N·mm about its centre"
        )
        verdict = "held" if grasp.held else "not held"
        lines.append(
            f"ε = {grasp.epsilon:.4g} (μ = {grasp.mu:g}, {grasp.cone_edges} cone edges): "
            f"<b>{verdict}</b>"
        )
        if str(grasp.status) != "ok":
            lines.append(f"<b>{html.escape(str(grasp.status))}</b>: {html.escape(grasp.reason)}")
    else:
        lines.append("one finger: close the hand for the net wrench, ε and held")
        closing = closings[result.fingers[0]]
        if not closing.ok:
            lines.append(
                f"<b>{html.escape(str(closing.status))}</b>: {html.escape(closing.reason)}"
            )
    for i in range(3):
        reason = frames.interference_reason(t, i)
        if reason:
            lines.append(
                f"<b>frame {t}: interference</b> — {html.escape(reason)} (impossible: the "
                "model has no finger-finger contact)"
            )
            break
    notes = "".join(f'<div style="margin-top:2px">{line}</div>' for line in lines)
    title = (
        f"<div><b>frame {t} of {frames.count - 1}</b> · {html.escape(result.title())} "
        f"({result.seconds:.2f} s)</div>"
    )
    return (
        '<div class="fv-grasp-table" style="font-size:0.8em;line-height:1.3;padding:0 0.75em">'
        f'{title}<table style="width:100%;border-collapse:collapse">{"".join(rows)}</table>'
        f"{notes}</div>"
    )


class GraspPanel:
    """The Grasp tab of one person's GUI, and their playback."""

    def __init__(self, session: Session, gui: viser.GuiApi) -> None:
        self.session = session
        self.app = session.app
        self.state = session.app.state
        self.gui = gui
        self._local = threading.local()
        self._draw = threading.RLock()  # one frame drawn at a time (player, slider, state)
        self.nodes: GraspPlaybackNodes | None = None
        self.result: GraspResult | None = None  # the result this person's playback shows
        self.frame = 0
        self.playing = False
        self._player: threading.Thread | None = None
        self.show_closing = True
        self.uploaded: MeshData | None = None
        self._gizmo_refusal: str | None = None
        self._shown: dict[str, str] = {}  # what each box last showed of the state
        self._hand_hidden = False
        #: while this person tours (:meth:`suspend`): whether their playback was playing
        self._suspended: bool | None = None
        view = self.state.grasp
        settings = view.settings
        tell = session.tell
        who = session.who

        def guard(what: str, restore: bool = True):
            return guarded(what, tell, self._restore if restore else None, who=who)

        with gui.add_folder("Grasp an object"):
            gui.add_markdown(GRASP_NOTE)
            self.cases = gui.add_button_group("Case", options=tuple(GRASP_CASES))
            self.close_hand = gui.add_button(
                "Close the hand", hint="the three fingers close on the object (shared result)"
            )
            self.close_finger = gui.add_button_group("Close finger", options=("1", "2", "3"))
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.cancel = gui.add_button("Cancel", visible=False, color="red")
            self.status = gui.add_markdown("")
        with gui.add_folder("Playback (yours only)"):
            self.play = gui.add_button("Play", disabled=True)
            self.timeline = gui.add_slider(
                "Frame", min=0, max=1, step=1, initial_value=0, disabled=True,
                hint="the closing's frames: row 0 the start, the last the final state",
            )  # fmt: skip
            self.show_box = gui.add_checkbox(
                "Show the closing", True,
                hint="your scene shows the closing's hand instead of the posed one",
            )  # fmt: skip
            self.table = gui.add_html("")
        with gui.add_folder("Object"):
            self.kind = gui.add_dropdown(
                "Object",
                options=tuple(OBJECT_LABELS[k] for k in OBJECT_KINDS),
                initial_value=OBJECT_LABELS[settings.object.kind],
            )
            with gui.add_form("Place and size (mm)") as self.object_form:
                self.position = {
                    axis: gui.add_text(f"Centre {axis} (mm)", "") for axis in ("x", "y", "z")
                }
                self.sphere_radius = gui.add_text("Radius (mm)", "")
                self.cylinder_radius = gui.add_text("Cylinder radius (mm)", "")
                self.half_length = gui.add_text("Half length (mm)", "")
                self.axis = gui.add_dropdown("Axis", options=("x", "y", "z"), initial_value="y")
                self.half_extents = {
                    axis: gui.add_text(f"Half extent {axis} (mm)", "") for axis in ("x", "y", "z")
                }
                self.object_apply = gui.add_button("Apply object")
            self.upload = gui.add_upload_button(
                "Upload STL / OBJ", mime_type=".stl,.obj",
                hint=f"a closed mesh, at most {MAX_UPLOAD_BYTES // 2**20} MB and "
                f"{MAX_MESH_FACES} triangles; placed with its centroid at the centre",
            )  # fmt: skip
            self.unit = gui.add_dropdown(
                "Mesh unit", options=tuple(UNIT_LABELS.values()),
                initial_value=UNIT_LABELS[settings.object.mesh_unit],
            )  # fmt: skip
            self.gizmo_box = gui.add_checkbox(
                "Move it with a gizmo", False, hint="a gizmo at the object's centre (yours only)"
            )
            self.object_box = gui.add_checkbox(
                "Show the object", True, hint="in your scene (the object is shared)"
            )
        with gui.add_folder("Closing settings", expand_by_default=False):
            with gui.add_form("Settings") as self.settings_form:
                self.start = gui.add_dropdown(
                    "Start", options=GRASP_NAMES, initial_value=settings.start,
                    hint="the grasp preset the fingers close from",
                )  # fmt: skip
                self.f10 = gui.add_text("f10 stall force (N)", "", hint="the actuator stalls there")
                self.mu = gui.add_text("μ friction", "", hint="enters ε only")
                self.steps = gui.add_text("Steps", "", hint=f"{STEPS_RANGE[0]} to {STEPS_RANGE[1]}")
                self.settings_apply = gui.add_button("Apply settings")
        with gui.add_folder("Legend", expand_by_default=False):
            gui.add_html(LEGEND_HTML)

        self.gizmo = session.scene.add_transform_controls(
            "/grasp/gizmo", scale=0.03, line_width=2.5, disable_rotations=True,
            depth_test=False, position=tuple(mm_to_scene(settings.object.centre_mm)),
            visible=False,
        )  # fmt: skip

        on_case = guard("the grasp case")(self._on_case)
        self.cases.on_click(lambda _e: on_case())
        on_close = guard("close the hand", restore=False)(self.request)
        self.close_hand.on_click(lambda _e: on_close((0, 1, 2)))
        self.close_finger.on_click(lambda _e: on_close((int(self.close_finger.value) - 1,)))
        on_cancel = guard("cancel", restore=False)(self._on_cancel)
        self.cancel.on_click(lambda _e: on_cancel())
        on_play = guard("play", restore=False)(self.toggle_play)
        self.play.on_click(lambda _e: on_play())
        on_frame = guard("the timeline", restore=False)(self._on_timeline)
        self.timeline.on_update(lambda _e: on_frame())
        on_show = guard("show the closing", restore=False)(self._on_show_box)
        self.show_box.on_update(lambda _e: on_show())
        on_kind = guard("the object")(self._on_kind)
        self.kind.on_update(lambda _e: on_kind())
        on_object = guard("the object")(self._on_object)
        self.object_form.on_submit(lambda _e: on_object())
        self.object_apply.on_click(lambda _e: on_object())
        on_upload = guard("the upload")(self._on_upload)
        self.upload.on_upload(lambda _e: on_upload())
        refused = lambda _client, text: self.session.tell("Refused: the upload", text)  # noqa: E731
        limit_upload(gui, self.upload, MAX_UPLOAD_BYTES, refused)
        on_unit = guard("the mesh unit")(self._on_unit)
        self.unit.on_update(lambda _e: on_unit())
        on_gizmo_box = guard("the gizmo", restore=False)(self._on_gizmo_box)
        self.gizmo_box.on_update(lambda _e: on_gizmo_box())
        on_object_box = guard("show the object", restore=False)(self._on_object_box)
        self.object_box.on_update(lambda _e: on_object_box())
        on_settings = guard("the closing settings")(self._on_settings)
        self.settings_form.on_submit(lambda _e: on_settings())
        self.settings_apply.on_click(lambda _e: on_settings())
        on_drag = guard("the object's gizmo", restore=False)(self._on_drag)
        self.gizmo.on_update(on_drag)
        self.show(view)

    # -- helpers ---------------------------------------------------------------------------
    @property
    def _syncing(self) -> bool:
        return getattr(self._local, "syncing", False)

    @property
    def settings(self) -> GraspSettings:
        return self.state.grasp.settings

    def _restore(self) -> None:
        self.show(self.state.grasp, force=True)

    # -- callbacks: change the shared state (or this person's playback) ----------------------
    def _on_case(self) -> None:
        self.state.apply_grasp_case(self.cases.value)

    def request(self, fingers: tuple[int, ...]) -> GraspJob:
        """Close the hand ((0, 1, 2)) or one finger on the shared settings (off this thread)."""
        params = self.state.hand.inputs.params
        return self.app.grasps.request(self.settings, params, fingers, self.session.id)

    def _on_cancel(self) -> None:
        self.app.grasps.cancel()

    def _on_kind(self) -> None:
        if self._syncing:
            return
        kind = {label: key for key, label in OBJECT_LABELS.items()}[self.kind.value]
        changes: dict[str, object] = {"kind": kind}
        if kind == "mesh":
            mesh = self.uploaded or self.settings.object.mesh
            if mesh is None:
                raise InputRefused("upload an STL or OBJ file first: no mesh was uploaded")
            changes["mesh"] = mesh
        self.state.set_grasp(with_object(self.settings, **changes))

    def _on_object(self) -> None:
        spec = self.settings.object
        try:
            centre = tuple(
                parse_in_range(box.value, f"centre {axis}", "mm", POSITION_RANGE)
                for axis, box in self.position.items()
            )
            changes: dict[str, object] = {"centre_mm": centre}
            if spec.kind == "sphere":
                changes["sphere_radius_mm"] = parse_in_range(
                    self.sphere_radius.value, "radius", "mm", SIZE_RANGE
                )
            elif spec.kind == "cylinder":
                changes["cylinder_radius_mm"] = parse_in_range(
                    self.cylinder_radius.value, "cylinder radius", "mm", SIZE_RANGE
                )
                changes["cylinder_half_length_mm"] = parse_in_range(
                    self.half_length.value, "half length", "mm", SIZE_RANGE
                )
                changes["cylinder_axis"] = str(self.axis.value)
            elif spec.kind == "box":
                changes["box_half_extents_mm"] = tuple(
                    parse_in_range(box.value, f"half extent {axis}", "mm", SIZE_RANGE)
                    for axis, box in self.half_extents.items()
                )
        except InputRefused:
            self.show(self.state.grasp, force=True)
            raise
        self.state.set_grasp(with_object(self.settings, **changes))
        self.show(self.state.grasp, force=True)

    def _on_upload(self) -> None:
        uploaded = self.upload.value
        data = parse_upload(uploaded.name, uploaded.content)
        self.uploaded = data
        LOG.info("%s uploaded %s (%d triangles)", self.session.who(), data.name, data.face_count)
        try:
            self.state.set_grasp(with_object(self.settings, kind="mesh", mesh=data))
        except ValueError as error:
            raise InputRefused(
                f"{data.name} is a valid mesh, but it cannot be placed there: {error}; move the "
                "centre or choose another unit, then choose 'uploaded mesh' again"
            ) from None
        self.session.tell("Mesh uploaded", f"{data.name}: {data.face_count} triangles", "info")

    def _on_unit(self) -> None:
        if self._syncing:
            return
        unit = {label: key for key, label in UNIT_LABELS.items()}[self.unit.value]
        self.state.set_grasp(with_object(self.settings, mesh_unit=unit))

    def _on_settings(self) -> None:
        try:
            f10 = parse_in_range(self.f10.value, "f10", "N", F10_RANGE)
            mu = parse_in_range(self.mu.value, "μ", "", MU_RANGE)
            steps = parse_in_range(self.steps.value, "steps", "", STEPS_BOX)
            if not float(steps).is_integer():
                raise InputRefused(f"steps = {self.steps.value.strip()} refused: a whole number")
        except InputRefused:
            self.show(self.state.grasp, force=True)
            raise
        settings = replace(
            self.settings, start=str(self.start.value), f10=f10, mu=mu, steps=int(steps),
            case="custom",
        )  # fmt: skip
        self.state.set_grasp(settings)
        self.show(self.state.grasp, force=True)

    def _on_gizmo_box(self) -> None:
        self.gizmo.visible = bool(self.gizmo_box.value) and not self.suspended

    def _on_object_box(self) -> None:
        """Hide or show the shared object in this person's scene (a client-scoped frame of
        its name shadows it)."""
        shown = bool(self.object_box.value) and not self.suspended
        self.session._shadow("/grasp/object", shown, default=True)

    # -- the tour sets the grasp aside for this person, and puts it back ------------------
    @property
    def suspended(self) -> bool:
        return self._suspended is not None

    def suspend(self) -> None:
        """This person starts the tour (:mod:`app.tour`): their playback pauses where it is,
        its hand, the shared object and the gizmo leave their scene, the posed hand's fingers
        are no longer shadowed (the tour hides the shared hand its own way). The settings,
        the result and the frame are kept for :meth:`resume`."""
        with self._draw:
            if self.suspended:
                return
            was_playing = self.playing
            self.stop_playing()
            self._suspended = was_playing
            with self.session.client.atomic():
                self.on_toggle()
                self._on_object_box()
                self._on_gizmo_box()

    def resume(self) -> None:
        """The tour ended: this person's grasp as it was (the playback at its frame, playing
        again if it was, the object and the gizmo as their boxes say), and the latest shared
        result if it changed meanwhile."""
        with self._draw:
            if not self.suspended:
                return
            was_playing, self._suspended = self._suspended, None
            with self.session.client.atomic():
                self.on_toggle()
                self._on_object_box()
                self._on_gizmo_box()
                if self.result is not None:
                    self.show_frame(self.frame)
            if was_playing:
                self.start_playing()

    def _on_drag(self, event: viser.TransformControlsEvent) -> None:
        """Dragging moves the shared object; a place the core refuses is not taken (the gizmo
        goes back to the object when released, and the person is told why)."""
        centre = tuple(float(v) for v in scene_to_mm(event.target.position))
        if event.phase != "end" or self._gizmo_refusal is None or centre != self._last_drag:
            try:
                self.state.set_grasp(with_object(self.settings, centre_mm=centre))
                self._gizmo_refusal = None
            except ValueError as error:
                self._gizmo_refusal = str(error)
            self._last_drag = centre
        if event.phase == "end" and self._gizmo_refusal is not None:
            reason, self._gizmo_refusal = self._gizmo_refusal, None
            self.gizmo.position = tuple(mm_to_scene(self.settings.object.centre_mm))
            raise InputRefused(
                f"centre ({', '.join(f'{v:.1f}' for v in centre)}) mm refused: {reason}"
            )

    _last_drag: tuple[float, ...] | None = None

    # -- progress and outcome (from the closing's worker, for every page) ---------------------
    def show_progress(self, job: GraspJob, done: int, total: int) -> None:
        if self.session.closed:
            return
        who = "you" if job.requester == self.session.id else f"client {job.requester}"
        with self.session.client.atomic():
            self.progress.value = max(0.0, min(100.0, 100.0 * done / max(total, 1)))
            self.progress.visible = True
            self.cancel.visible = True
            self.status.content = (
                f"closing {job.what()} … {100 * done // max(total, 1)} % (asked by {who})"
            )

    def show_outcome(self, outcome: GraspOutcome, accepted: bool) -> None:
        if self.session.closed:
            return
        job = outcome.job
        mine = job.requester == self.session.id
        if outcome.result is not None and accepted:
            text = (
                f"{job.what()} closed in {outcome.seconds:.2f} s "
                f"({outcome.result.frames.count} frames)"
            )
        elif outcome.result is not None:
            text = "the settings changed while it closed: that closing was dropped"
        elif outcome.cancelled:
            text = f"closing {job.what()} cancelled"
        elif outcome.refusal:
            text = f"closing {job.what()} refused: {outcome.refusal}"
        else:
            text = f"closing {job.what()} failed: {outcome.error}"
        busy = self.app.grasps.current
        with self.session.client.atomic():
            if busy is None:
                self.progress.visible = False
                self.cancel.visible = False
            self.status.content = html.escape(text)
        if mine and (outcome.refusal or outcome.error):
            title = "Refused: close the hand" if outcome.refusal else "Internal error in closing"
            self.session.tell(title, outcome.refusal or outcome.error)

    # -- state -> widgets ----------------------------------------------------------------
    def show(self, view: GraspView, force: bool = False) -> None:
        """Write the shared grasp to this person's widgets and playback."""
        self._local.syncing = True
        try:
            with self.session.client.atomic():
                self._show_boxes(view.settings, force)
                self._show_result(view)
        finally:
            self._local.syncing = False

    def _box(self, box: viser.GuiInputHandle, key: str, text: str, force: bool) -> None:
        """Write ``text`` unless the person is editing the box (it differs from what the state
        last showed there)."""
        before = self._shown.get(key)
        if force or before is None or box.value == before:
            if box.value != text:
                box.value = text
            elif force:  # the person typed something refused: write the value in use back
                box.value = text + " "
                box.value = text
        self._shown[key] = text

    def _show_boxes(self, settings: GraspSettings, force: bool) -> None:
        spec = settings.object
        label = OBJECT_LABELS[spec.kind]
        if self.kind.value != label:
            self.kind.value = label
        for value, (axis, box) in zip(spec.centre_mm, self.position.items(), strict=True):
            self._box(box, f"centre {axis}", _text(value), force)
        self._box(self.sphere_radius, "sphere radius", _text(spec.sphere_radius_mm), force)
        self._box(self.cylinder_radius, "cylinder radius", _text(spec.cylinder_radius_mm), force)
        self._box(self.half_length, "half length", _text(spec.cylinder_half_length_mm), force)
        if self.axis.value != spec.cylinder_axis:
            self.axis.value = spec.cylinder_axis
        for value, (axis, box) in zip(spec.box_half_extents_mm, self.half_extents.items(),
                                      strict=True):  # fmt: skip
            self._box(box, f"half {axis}", _text(value), force)
        visible = [
            (self.sphere_radius, spec.kind == "sphere"),
            (self.cylinder_radius, spec.kind == "cylinder"),
            (self.half_length, spec.kind == "cylinder"),
            (self.axis, spec.kind == "cylinder"),
            *((box, spec.kind == "box") for box in self.half_extents.values()),
            (self.unit, spec.kind == "mesh"),
        ]
        for handle, shown in visible:
            if handle.visible != shown:
                handle.visible = shown
        unit = UNIT_LABELS[spec.mesh_unit]
        if self.unit.value != unit:
            self.unit.value = unit
        if self.start.value != settings.start:
            self.start.value = settings.start
        self._box(self.f10, "f10", _text(settings.f10), force)
        self._box(self.mu, "mu", _text(settings.mu), force)
        self._box(self.steps, "steps", str(settings.steps), force)
        centre_m = mm_to_scene(spec.centre_mm)
        if not np.allclose(self.gizmo.position, centre_m, atol=1e-9):
            self.gizmo.position = tuple(centre_m)

    def _show_result(self, view: GraspView) -> None:
        params = self.state.hand.inputs.params
        result = view.result_for(params)
        if result is None:
            if view.result is not None:
                self.status.content = (
                    "the hand's design changed since the last closing: close it again"
                )
            self._set_result(None)
            return
        if result is not self.result:
            mine = result.requester == str(self.session.id)
            self._set_result(result, frame=0 if mine else result.frames.count - 1)
            if mine:
                self.start_playing()

    def _set_result(self, result: GraspResult | None, frame: int = 0) -> None:
        with self._draw:
            self.stop_playing()
            self.result = result
            if result is None:
                self.table.content = ""
                self.play.disabled = True
                self.timeline.disabled = True
                if self.nodes is not None:
                    self.nodes.set_visible(False)
                self._hide_shared_hand(False)
                return
            last = result.frames.count - 1
            self._local.syncing = True
            try:
                self.timeline.max = max(last, 1)
                self.timeline.disabled = last < 1
            finally:
                self._local.syncing = False
            self.play.disabled = last < 1
            design = result.params.finger
            if self.nodes is not None and self.nodes.design != design:
                self.nodes.remove()
                self.nodes = None
            if self.nodes is None:
                self.nodes = GraspPlaybackNodes(self.session.client, design)
            self.on_toggle()
            self.show_frame(frame)

    def on_toggle(self) -> None:
        """Follow this person's display toggles and their "Show the closing" box (nothing of
        the grasp shows while they tour: :meth:`suspend`)."""
        shown = self.show_closing and self.result is not None and not self.suspended
        if self.nodes is not None:
            self.nodes.set_visible(shown)
            self.nodes.set_transmission_visible(bool(self.session.toggles["show_transmission"]))
        self._hide_shared_hand(shown)

    def _hide_shared_hand(self, hidden: bool) -> None:
        """While the playback is shown the posed hand's fingers are hidden for this person."""
        if hidden == self._hand_hidden:
            return
        for i in range(3):
            self.session._shadow(f"/hand/finger_{i + 1}", not hidden, default=True)
        self._hand_hidden = hidden

    def follow_hand_controls(self, hand_panel: HandPanel) -> None:
        """When this person works the posed hand (its sliders, the map's sliders, the grasp
        presets, reset), their scene shows the posed hand again: their playback is switched
        off (and they are told how to get it back)."""

        def used(_event: object) -> None:
            if hand_panel._syncing or not self.show_closing or self.result is None:
                return
            self.show_box.value = False  # its callback hides the playback
            self.session.tell(
                "Showing the posed hand",
                "the closing's playback is hidden while you pose the hand: tick 'Show the "
                "closing' in the Grasp tab to see it again",
                "info",
            )

        handler = guarded("the posed hand", self.session.tell, who=self.session.who)(used)
        for slider in (*hand_panel.sliders.values(), *hand_panel.pick.values()):
            slider.on_update(handler)
        hand_panel.grasp.on_click(handler)
        hand_panel.reset.on_click(handler)

    def show_hand_changed(self) -> None:
        """The hand changed (e.g. its design): a result of another hand is no longer shown."""
        if self.result is not None and self.result.params != self.state.hand.inputs.params:
            self.show(self.state.grasp)

    # -- playback -------------------------------------------------------------------------
    def show_frame(self, frame: int) -> None:
        """Draw ``frame`` of the result in this person's scene and table."""
        with self._draw:
            result = self.result
            if result is None:
                return
            frame = int(min(max(frame, 0), result.frames.count - 1))
            self.frame = frame
            assert self.nodes is not None
            self.nodes.show(result, frame)
            content = table_html(result, frame)
            if self.table.content != content:
                self.table.content = content
            if int(self.timeline.value) != frame:
                self._local.syncing = True
                try:
                    self.timeline.value = frame
                finally:
                    self._local.syncing = False

    def _on_timeline(self) -> None:
        if self._syncing or self.result is None:
            return
        self.stop_playing()
        self.show_frame(round(float(self.timeline.value)))

    def _on_show_box(self) -> None:
        self.show_closing = bool(self.show_box.value)
        self.on_toggle()

    def toggle_play(self) -> None:
        if self.playing:
            self.stop_playing()
        else:
            self.start_playing()

    def start_playing(self) -> None:
        with self._draw:
            result = self.result
            if result is None or result.frames.count < 2:
                return
            if self.suspended:  # touring: it plays when the tour ends
                self._suspended = True
                return
            if self.frame >= result.frames.count - 1:
                self.show_frame(0)
            self.playing = True
            self.play.label = "Pause"
            player = threading.Thread(
                target=self._play, args=(result,), name="fingerviz-playback", daemon=True
            )
            self._player = player
        player.start()

    def stop_playing(self) -> None:
        with self._draw:
            self.playing = False
            self._player = None
            if self.play.label != "Play":
                self.play.label = "Play"

    def _play(self, result: GraspResult) -> None:
        me = threading.current_thread()
        while True:
            time.sleep(1.0 / PLAYBACK_FPS)
            with self._draw:
                if self._player is not me or self.session.closed or self.result is not result:
                    return
                try:
                    self.show_frame(self.frame + 1)
                except Exception:
                    LOG.error("the playback of %s failed", self.session.who(), exc_info=True)
                    self.stop_playing()
                    return
                if self.frame >= result.frames.count - 1:
                    self.stop_playing()
                    return

    def close(self) -> None:
        self.stop_playing()


def _text(value: float) -> str:
    return f"{round(float(value), 9) + 0.0:.6g}"


__all__ = ["GraspPanel", "UploadRefused", "parse_upload", "table_html"]

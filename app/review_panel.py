"""One person's Review tab and activity line: name, presenter mode, save / load, exports, Undo.

* **Activity line** (:class:`ActivityBar`, above the tabs, on every page): the last change of the
  shared review, who made it and when (:mod:`app.history`), and **Undo**, which reverts it
  (shared: the last change whoever made it; see :mod:`app.history` for what is undoable).
* **People**: the name others see in the activity line and on the follow box; "Present my
  camera" (one presenter at a time) and, when someone else presents, "Follow <name>'s camera"
  (opt-in, yours only; :mod:`app.room`).
* **Save and load**: *Save review* downloads the review as a JSON file (:mod:`app.review`);
  *Load review* uploads one (at most :data:`app.review.MAX_BYTES`; parsed in memory, its name
  only shown, never used as a path): a file that is not a valid review is refused with the
  reason, and the review in use is kept; a valid one replaces the shared review (one undoable
  change).
* **Export for the minutes** (:mod:`app.scene_export`): the scene, a theta2 sweep or a played
  closing as one HTML file that opens offline; the force table and the closing's per-step forces
  as CSV; the stability map as PNG. Exports run on a worker thread with a progress bar and
  Cancel; a new export request cancels the one running (the latest wins); they never hold the
  review state's lock, and the file is sent to this person only.

The closing exported ("Closing" HTML and CSV) is the one the Grasp panel ran: the shared result
in the review state (:attr:`app.state.ReviewState.grasp`, the latest closing of the grasp
settings in use, for the hand in use; :func:`app.closing_frames.grasp_closing`), its links
coloured as the panel colours them, its per-step forces in the CSV. Before anyone has closed
the hand (or after the settings or the design changed), there is no such closing: the export
sends the free closing of the hand from the current pose instead
(:func:`app.closing_frames.free_closing`) and says so.
"""

from __future__ import annotations

import html
import logging
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import viser

from .closing_frames import ClosingFrames, closing_csv, free_closing, grasp_closing
from .errors import guarded
from .history import Event, acting
from .inputs import InputRefused
from .review import (
    MAX_BYTES,
    ReviewDocument,
    ReviewFileError,
    apply_review,
)
from .scene_export import (
    CameraPose,
    ExportCancelled,
    closing_html,
    forces_csv,
    map_png,
    review_filename,
    scene_html,
    sweep_html,
)
from .uploads import check_upload, limit_upload

if TYPE_CHECKING:
    from .session import Session

LOG = logging.getLogger("fingerviz")

#: A change being dragged updates the activity line at most this often (s).
ACTIVITY_THROTTLE_SECONDS = 0.25
#: The longest name a person may set (characters).
NAME_LIMIT = 40
NO_CHANGE_YET = "_No change to the shared review yet._"


def clean_name(text: str) -> str:
    """A person's name as typed: printable, trimmed, at most :data:`NAME_LIMIT` characters.

    Raises:
        InputRefused: empty once cleaned, or too long.
    """
    name = " ".join("".join(ch for ch in str(text) if ch.isprintable()).split())
    if not name:
        raise InputRefused("your name: the box is empty; type the name others should see")
    if len(name) > NAME_LIMIT:
        raise InputRefused(f"your name: at most {NAME_LIMIT} characters; got {len(name)}")
    return name


class ActivityBar:
    """The activity line and Undo, above the tabs of one page."""

    def __init__(self, session: Session, gui: viser.GuiApi) -> None:
        self.session = session
        self._lock = threading.Lock()
        self._pending: Event | None = None
        self._timer: threading.Timer | None = None
        self._shown_started: float | None = None
        self._shown_at = 0.0
        history = session.app.state.history
        last = history.last_event
        self.line = gui.add_markdown(self._text(last))
        self.undo = gui.add_button(
            "Undo last change",
            disabled=not history.can_undo,
            hint="revert the last change to the shared review (pose, design, a design "
            "loaded by the explorer, f10, coupled finger, grasp settings, a loaded review), "
            "whoever made it; view options are not undone",
        )
        on_undo = guarded("Undo", session.tell, who=session.who)(self._on_undo)
        self.undo.on_click(lambda _e: on_undo())

    @staticmethod
    def _text(event: Event | None) -> str:
        if event is None:
            return NO_CHANGE_YET
        return f"**Last change** — {html.escape(event.text(), quote=False)}"

    def _on_undo(self) -> None:
        change = self.session.app.state.undo()
        if change is None:
            self.session.tell("Undo", "There is nothing to undo.", level="info")

    def show(self, event: Event) -> None:
        """Show ``event``. A change still being made (a drag: the same change, extended) is
        shown at most every :data:`ACTIVITY_THROTTLE_SECONDS`, its last step always."""
        with self._lock:
            self._pending = event
            now = time.monotonic()
            continuing = event.kind == "change" and event.change.started == self._shown_started
            if continuing and now - self._shown_at < ACTIVITY_THROTTLE_SECONDS:
                if self._timer is None:
                    self._timer = threading.Timer(ACTIVITY_THROTTLE_SECONDS, self._flush)
                    self._timer.daemon = True
                    self._timer.start()
                return
        self._flush()

    def _flush(self) -> None:
        with self._lock:
            self._timer = None
            event = self._pending
            if event is None or self.session.closed:
                return
            self._shown_started = event.change.started if event.kind == "change" else None
            self._shown_at = time.monotonic()
            content = self._text(event)
            if self.line.content != content:
                self.line.content = content
            disabled = not self.session.app.state.history.can_undo
            if self.undo.disabled != disabled:
                self.undo.disabled = disabled


class ReviewPanel:
    """The Review tab of one person's GUI."""

    def __init__(self, session: Session, gui: viser.GuiApi) -> None:
        self.session = session
        self.gui = gui
        self.following = False
        self._job: threading.Thread | None = None
        self._cancel = threading.Event()
        self._job_lock = threading.Lock()
        self._closing_source: Callable[[], ClosingFrames] | None = None
        tell, who = session.tell, session.who

        with gui.add_folder("People"):
            with gui.add_form("Your name") as self.name_form:
                self.name = gui.add_text(
                    "Your name", session.name, hint="shown to the others in the activity line "
                    f"and on the follow box; at most {NAME_LIMIT} characters; Enter or Set",
                )  # fmt: skip
                self.name_apply = gui.add_button("Set name")
            self.present = gui.add_checkbox(
                "Present my camera",
                False,
                hint="the others may follow your camera (each chooses to); one presenter at a time",
            )
            self.follow = gui.add_checkbox(
                "Follow the presenter's camera",
                False,
                visible=False,
                hint="your camera moves with the presenter's while ticked (yours only)",
            )
        with gui.add_folder("Save and load"):
            self.save = gui.add_button(
                "Save review (JSON)",
                hint="download the shared review: design, every finger's pose, f10, the "
                "coupled finger's target and solver, the grasp's object (an uploaded mesh "
                "too) and closing settings",
            )
            self.load = gui.add_upload_button(
                f"Load review (JSON, at most {MAX_BYTES // 1024} kB)",
                mime_type="application/json,.json",
                hint="replace the shared review with a saved one (validated first; a file that "
                "is not a valid review is refused and the review in use kept); Undo reverts it",
            )
            self.file_message = gui.add_markdown("")
        with gui.add_folder("Export for the minutes", expand_by_default=False):
            gui.add_markdown(
                "One HTML file that opens offline in any browser (drag to orbit; animations "
                "play with a timeline), tables as CSV, the map as PNG."
            )
            self.export_html = gui.add_button_group(
                "HTML", options=("Scene", "θ2 sweep", "Closing")
            )
            self.export_data = gui.add_button_group(
                "Data", options=("Forces CSV", "Closing CSV", "Map PNG")
            )
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.cancel = gui.add_button("Cancel export", visible=False)
            self.export_message = gui.add_markdown("")

        on_name = guarded("your name", tell, self._restore_name, who=who)(self._on_name)
        self.name_form.on_submit(lambda _e: on_name())
        self.name_apply.on_click(lambda _e: on_name())
        on_present = guarded("presenting", tell, who=who)(self._on_present)
        self.present.on_update(lambda _e: on_present())
        on_follow = guarded("following", tell, who=who)(self._on_follow)
        self.follow.on_update(lambda _e: on_follow())
        on_save = guarded("Save review", tell, who=who)(self.save_review)
        self.save.on_click(lambda _e: on_save())
        on_load = guarded("Load review", tell, who=who)(self._on_upload)
        self.load.on_upload(lambda _e: on_load())
        limit_upload(gui, self.load, MAX_BYTES, self._refused_on_the_wire)
        on_html = guarded("the HTML export", tell, who=who)(self._on_export_html)
        self.export_html.on_click(lambda _e: on_html())
        on_data = guarded("the data export", tell, who=who)(self._on_export_data)
        self.export_data.on_click(lambda _e: on_data())
        self.cancel.on_click(lambda _e: self._cancel.set())

    # -- people ----------------------------------------------------------------------------
    def _on_name(self) -> None:
        name = clean_name(self.name.value)
        self.session.set_name(name)
        if self.name.value != name:
            self.name.value = name

    def _restore_name(self) -> None:
        self.name.value = self.session.name + " "
        self.name.value = self.session.name

    def _on_present(self) -> None:
        self.session.app.room.set_presenting(self.session, bool(self.present.value))

    def show_presenting(self, presenting: bool) -> None:
        if self.present.value != presenting:
            self.present.value = presenting

    def _on_follow(self) -> None:
        self.following = bool(self.follow.value) and self.follow.visible
        if self.following:
            presenter = self.session.app.room.presenter
            if presenter is not None:
                self.session.app.room.presenter_moved(presenter)

    def show_follow(self, presenter: Session | None) -> None:
        """Who presents (None: nobody else): the follow box names them, or hides."""
        if presenter is None:
            self.following = False
            if self.follow.value:
                self.follow.value = False
            if self.follow.visible:
                self.follow.visible = False
            return
        label = f"Follow {presenter.name}'s camera"
        if self.follow.label != label:
            self.follow.label = label
        if not self.follow.visible:
            self.follow.visible = True

    # -- the activity line -----------------------------------------------------------------
    def show_activity(self, event: Event) -> None:
        self.session.activity.show(event)

    # -- save and load ---------------------------------------------------------------------
    def review_json(self) -> str:
        """The shared review as a review file's text."""
        try:
            document = ReviewDocument.from_inputs(self.session.app.state.inputs())
        except ValueError as error:
            raise InputRefused(f"the review cannot be saved: {error}") from None
        return document.to_json()

    def save_review(self) -> None:
        text = self.review_json()
        self.session.client.send_file_download(
            review_filename("review", "json"), text.encode("utf-8"), save_immediately=True
        )
        self._say(self.file_message, "Saved: the download has the shared review as it is now.")

    def _on_upload(self) -> None:
        upload = self.load.value
        self.load_review_bytes(upload.name, upload.content)

    def _refused_on_the_wire(self, _client: object, text: str) -> None:
        """An upload over the limit, refused before it was received (:mod:`app.uploads`)."""
        text = f"{text}. The review in use is kept."
        self._say(self.file_message, text)
        self.session.tell("Refused: Load review", text)

    def load_review_bytes(self, name: str, content: bytes) -> ReviewDocument | None:
        """An uploaded review file (parsed in memory; ``name`` only shown): applied if valid,
        refused with the reason otherwise (the review in use is kept)."""
        try:
            shown = check_upload(name, content, suffixes=(".json",), max_bytes=MAX_BYTES,
                                 what="a review file")  # fmt: skip
        except InputRefused as error:
            text = f"{error}. The review in use is kept."
            self._say(self.file_message, text)
            raise InputRefused(text) from None
        try:
            document = ReviewDocument.from_json(content)
            apply_review(self.session.app.state, document, who=self.session.who(),
                         source=shown)  # fmt: skip
        except (ReviewFileError, ValueError) as error:
            text = f"{shown} refused: {error}. The review in use is kept."
            self._say(self.file_message, text)
            raise InputRefused(text) from None
        notes = "".join(f"  \n_{html.escape(m)}_" for m in document.messages)
        self._say(self.file_message, f"Loaded {html.escape(shown)}: {document.summary()}.{notes}")
        self.session.tell(
            "Review loaded", f"{shown}: {document.summary()}." + "".join(
                f" {m}." for m in document.messages
            ), level="ok",
        )  # fmt: skip
        return document

    @staticmethod
    def _say(box: viser.GuiMarkdownHandle, text: str) -> None:
        if box.content != text:
            box.content = text

    # -- exports ---------------------------------------------------------------------------
    def set_closing_source(self, source: Callable[[], ClosingFrames] | None) -> None:
        """Where the "Closing" exports take their closing from (None: the free closing of
        the hand from the current pose)."""
        self._closing_source = source

    def closing(self) -> ClosingFrames:
        """The closing to export: the Grasp panel's (shared) for the hand in use, else the
        free closing from the current pose (its title says which)."""
        if self._closing_source is not None:
            return self._closing_source()
        state = self.session.app.state
        view = state.hand
        result = state.grasp.result_for(view.inputs.params)
        if result is not None:
            return grasp_closing(result)
        try:
            return free_closing(view.inputs.params, view.inputs.q_array, view.inputs.f10)
        except ValueError as error:
            raise InputRefused(f"no closing from this pose: {error}") from None

    def _camera(self) -> CameraPose | None:
        camera = self.session.client.camera
        try:
            return CameraPose.of(camera)
        except (AssertionError, AttributeError):
            return None

    def _on_export_html(self) -> None:
        kind = self.export_html.value
        session = self.session
        app = session.app
        view, coupled = app.state.hand, app.state.coupled
        toggles = dict(session.toggles)
        camera = self._camera()
        fingers = session.fingers
        base = tuple(float(v) for v in app.coupled_scene.base_position_m)
        if kind == "Scene":
            shown = coupled if toggles.get("show_coupled", True) else None

            def work(progress, cancelled):
                return scene_html(view, shown, toggles, camera, coupled_base=base)  # type: ignore[arg-type]

            self.run_export("scene", "html", work)
        elif kind == "θ2 sweep":

            def work(progress, cancelled):
                return sweep_html(view, fingers, toggles, camera, progress=progress,
                                  cancelled=cancelled)  # fmt: skip

            self.run_export("theta2-sweep", "html", work)
        else:

            def work(progress, cancelled):
                progress(0.0, "computing the closing …")
                frames = self.closing()
                return closing_html(view, frames, toggles, camera, progress=progress,
                                    cancelled=cancelled)  # fmt: skip

            self.run_export("closing", "html", work, note=self._closing_note())

    def _on_export_data(self) -> None:
        kind = self.export_data.value
        session = self.session
        view = session.app.state.hand
        if kind == "Forces CSV":
            self._send(review_filename("forces", "csv"), forces_csv(view).encode("utf-8"))
            self._say(self.export_message, "Sent: the force table (CSV).")
        elif kind == "Closing CSV":

            def work(progress, cancelled):
                progress(0.0, "computing the closing …")
                return closing_csv(self.closing().closings)

            self.run_export("closing-steps", "csv", work, note=self._closing_note())
        else:
            picture = session.hand_panel._shown_picture
            if picture is None:
                raise InputRefused("the map is still being computed; try again in a moment")
            markers = session._markers(view, picture)

            def work(progress, cancelled):
                return map_png(picture, markers)

            self.run_export(f"map-f{picture.request.force_index + 1}", "png", work)

    def _send(self, filename: str, content: bytes) -> None:
        self.session.client.send_file_download(filename, content, save_immediately=True)

    def _closing_note(self) -> str:
        """What the Closing exports say about the closing they send."""
        state = self.session.app.state
        if self._closing_source is None and state.grasp.result_for(
            state.hand.inputs.params
        ) is None:  # fmt: skip
            return (
                " It is the free closing from the current pose: no closing of the grasp "
                "settings in use has been run (Grasp tab, Close the hand)."
            )
        return " It is the closing of the Grasp tab."

    def run_export(self, kind: str, extension: str, work, note: str = "") -> threading.Thread:
        """Run ``work(progress, cancelled) -> str | bytes`` on a worker thread (the latest
        request cancels the one running), then send its result as a download (the message
        says so, followed by ``note``)."""
        with self._job_lock:
            self._cancel.set()  # the running export, if any, stops at its next frame
            cancel = threading.Event()
            self._cancel = cancel
            self.progress.value = 0.0
            self.progress.visible = True
            self.cancel.visible = True
            self._say(self.export_message, f"Exporting the {kind.replace('-', ' ')} …")
            who = self.session.who()

            def progress(fraction: float, text: str) -> None:
                if cancel.is_set():
                    return
                self.progress.value = round(100.0 * min(max(fraction, 0.0), 1.0), 1)

            def run() -> None:
                try:
                    with acting(who, f"export {kind}"):
                        result = work(progress, cancel.is_set)
                    if cancel.is_set():
                        raise ExportCancelled()
                    content = result.encode("utf-8") if isinstance(result, str) else result
                    filename = review_filename(kind, extension)
                    self._send(filename, content)
                    message = f"Sent: {filename} ({len(content) / 1024:,.0f} kB).{note}"
                except ExportCancelled:
                    message = "Export cancelled." if cancel is self._cancel else ""
                except InputRefused as error:
                    message = f"Not exported: {error}"
                    self.session.tell(f"Refused: export {kind}", str(error))
                except Exception:
                    LOG.error("the %s export of %s failed", kind, who, exc_info=True)
                    message = "The export failed (logged on the server)."
                    self.session.tell(f"Internal error in export {kind}", message)
                with self._job_lock:
                    if cancel is self._cancel:  # not superseded by a newer request
                        self.progress.visible = False
                        self.cancel.visible = False
                        if message:
                            self._say(self.export_message, message)

            thread = threading.Thread(target=run, name=f"fingerviz-export-{kind}", daemon=True)
            self._job = thread
            thread.start()
            return thread

    def close(self) -> None:
        self._cancel.set()


__all__ = ["ActivityBar", "ReviewPanel", "clean_name"]

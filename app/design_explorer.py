"""One person's Design explorer: sweep two fields of the design, read the map, load a cell, ask
for a fix.

The panel (a folder of the Hand tab) calls :mod:`kinematics.design` and shows what it finds:

* **Verdict**: one sentence (:func:`kinematics.design.verdict`) on whether the design in use
  holds an object at this person's finger pose (home, or the pose of their finger), and why
  (rho against its band when f3 and f4 disagree).
* **Sweep**: two fields (any field of the design, Table 1 and the assumptions; defaults c2 and
  a2, the distal four-bar), their ranges in the user's units (mm, degrees; defaults
  :func:`kinematics.design.field_range`) and a measure. Run computes
  :func:`kinematics.design.design_sweep` on this person's worker thread (never the GUI's,
  never under the review state's lock; a new Run replaces the running one: the latest request
  wins), with a progress bar and Cancel, and draws the heatmap (:mod:`app.design_image`) with
  the current design ringed, the best cell starred and the line where the measure changes sign.
* **A cell** is chosen with two sliders over the map's axes (viser sends no clicks on images),
  or "Best cell". Its design is drawn as a ghost beside the hand (:mod:`app.design_ghost`,
  this person's scene only) at the pose the review would take, in its own colours; "Load
  chosen cell" loads exactly that design (:meth:`kinematics.design.DesignSweep.design`) into
  the shared review, as one change of the review's history that the activity line names
  ("loaded the sweep's cell c2 = 8 mm, a2 = 50 mm") and its *Undo last change* reverts,
  exactly, like any other change (:meth:`app.state.ReviewState.load_design`).
* **Suggest a fix**: :func:`kinematics.design.suggest_design` for this person's finger pose,
  the fields named (default: the two swept), and the target min f_i / f10; the changes are
  named in the user's units, the candidate is drawn as a ghost, "Apply suggestion" loads it.

The sweep, its map, the chosen cell, the suggestion and the ghost are this person's; loading a
design changes the shared review (and the review's one Undo reverts it).
"""

from __future__ import annotations

import logging
import math
import re
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import viser

from kinematics import design as core
from kinematics.design import (
    CATEGORICAL_FIELDS,
    FIELD_KINDS,
    DesignSuggestion,
    design_sweep,
    field_range,
    suggest_design,
)
from kinematics.spherical_finger import SphericalFingerParams

from .design_ghost import GhostHand
from .design_image import (
    MEASURE_LABELS,
    SweepPicture,
    axes_of,
    change_text,
    measure_text,
    render_sweep,
    value_text,
)
from .errors import guarded
from .hand_state import HandView
from .inputs import (
    DESIGN_FIELDS,
    FIELDS_BY_NAME,
    BoxRange,
    InputRefused,
    parse_in_range,
    parse_number,
    translate_core_message,
)
from .state import ReviewState

if TYPE_CHECKING:
    from .session import Session

LOG = logging.getLogger("fingerviz")

#: Grid points per axis a sweep starts with, per measure: a stability map per design costs
#: about 15-35 ms (stable_share), a home pose about 1-2 ms, a hand closing on each object about
#: 1.1 s per object (grasp_score: a coarse grid).
DEFAULT_POINTS = {"stable_share": 15, "home_margin": 31, "distal_ratio": 31, "grasp_score": 3}
#: The most grid points per axis a person may ask for, per measure.
MAX_POINTS = {"stable_share": 41, "home_margin": 61, "distal_ratio": 61, "grasp_score": 9}
#: The objects a grasp_score sweep closes the hand on (issue 8's documented cases).
OBJECT_CHOICES = ("cylinder, sphere, ejection", "cylinder", "sphere", "ejection")
#: What the suggestion's target box accepts (min f_i / f10 at the pose).
TARGET_RANGE = BoxRange(-1.0, 1.0, why="a share of the actuator force f10")
#: Progress is written to the page at most this often (s).
PROGRESS_INTERVAL = 0.15

DEFAULT_X, DEFAULT_Y = "c2", "a2"


def field_option(name: str) -> str:
    """A field as the dropdowns name it: "c2 distal arm (mm)", "alpha: α crank arc (°)"."""
    label = FIELDS_BY_NAME[name].label
    return label if label.split(" ")[0] == name else f"{name}: {label}"


FIELD_OPTIONS: dict[str, str] = {f.name: field_option(f.name) for f in DESIGN_FIELDS}
FIELD_BY_OPTION: dict[str, str] = {label: name for name, label in FIELD_OPTIONS.items()}
MEASURE_BY_LABEL: dict[str, str] = {label: name for name, label in MEASURE_LABELS.items()}

EXPLORER_NOTE = (
    "Sweep two fields of the design over ranges you type (mm, °), for a measure; the map is "
    "yours. Pick a cell with the two sliders under the map (or *Best cell*): it is drawn as a "
    "ghost beside the hand, in its own colours. *Load chosen cell* puts it into the shared "
    "review, as one step that *Undo last change* (above the tabs) reverts."
)
SUGGEST_NOTE = (
    "The nearest design (smallest relative change of the fields you name: names as in the "
    "Design editor, e.g. `c2, a2, b2`) at which every contact force f<sub>i</sub> / f10 at "
    "your finger's pose reaches the target."
)


@dataclass(frozen=True)
class SweepRequest:
    """What a person asked to sweep (core units)."""

    design: SphericalFingerParams
    x_field: str
    x_values: tuple
    y_field: str
    y_values: tuple
    measure: str
    options: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True, eq=False)
class Candidate:
    """A design this person may load: its words, and where it came from."""

    design: SphericalFingerParams | None  # None: the cell's design is invalid
    what: str  # e.g. "the sweep's cell c2 = 12 mm, a2 = 47.5 mm"
    source: str  # "cell" or "suggestion"
    reason: str = ""  # why there is no design (an invalid cell)


class LatestWorker:
    """One worker thread running jobs ``job(cancel: threading.Event)``, the latest of each kind.

    :meth:`submit` replaces a pending job of the same kind and sets the cancel event of a
    running one of that kind: the latest request wins. Jobs of other kinds wait their turn.
    """

    def __init__(self, name: str) -> None:
        self._pending: OrderedDict[str, tuple[Callable[[threading.Event], None], threading.Event]]
        self._pending = OrderedDict()
        self._running: dict[str, threading.Event] = {}
        self._condition = threading.Condition()
        self._stopped = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._started = False  # the thread starts with the first job

    def submit(self, kind: str, job: Callable[[threading.Event], None]) -> threading.Event:
        """Run ``job`` soon; returns its cancel event."""
        cancel = threading.Event()
        with self._condition:
            old = self._pending.pop(kind, None)
            if old is not None:
                old[1].set()
            running = self._running.get(kind)
            if running is not None:
                running.set()
            self._pending[kind] = (job, cancel)
            if not self._started and not self._stopped:
                self._thread.start()
                self._started = True
            self._condition.notify_all()
        return cancel

    def cancel(self, kind: str) -> bool:
        """Tell the pending and the running job of ``kind`` to stop (a pending one still runs,
        to say it was cancelled); True if there was one."""
        with self._condition:
            found = False
            old = self._pending.get(kind)
            if old is not None:
                old[1].set()
                found = True
            running = self._running.get(kind)
            if running is not None:
                running.set()
                found = True
            self._condition.notify_all()
            return found

    def busy(self, kind: str | None = None) -> bool:
        with self._condition:
            if kind is None:
                return bool(self._pending or self._running)
            return kind in self._pending or kind in self._running

    def wait_idle(self, timeout: float = 60.0) -> bool:
        """Block until no job is pending or running (tests)."""
        with self._condition:
            return self._condition.wait_for(
                lambda: not self._pending and not self._running, timeout
            )

    def stop(self) -> None:
        with self._condition:
            self._stopped = True
            for _, cancel in self._pending.values():
                cancel.set()
            for cancel in self._running.values():
                cancel.set()
            self._pending.clear()
            self._condition.notify_all()

    def _run(self) -> None:
        while True:
            with self._condition:
                self._condition.wait_for(lambda: self._stopped or bool(self._pending))
                if self._stopped:
                    return
                kind, (job, cancel) = self._pending.popitem(last=False)
                self._running[kind] = cancel
            try:
                job(cancel)  # a cancelled job returns at once, saying so
            except Exception:
                LOG.error("the design explorer's %s job failed", kind, exc_info=True)
            finally:
                with self._condition:
                    if self._running.get(kind) is cancel:
                        del self._running[kind]
                    self._condition.notify_all()


def _same_design(a: SphericalFingerParams, b: SphericalFingerParams) -> bool:
    """The same design up to rounding of the swept values (1e-9 relative)."""
    for name in FIELD_KINDS:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, str) or isinstance(y, str):
            if x != y:
                return False
        elif not math.isclose(float(x), float(y), rel_tol=1e-9, abs_tol=1e-12):
            return False
    return True


def _differing_fields(a: SphericalFingerParams, b: SphericalFingerParams) -> list[str]:
    return [name for name in FIELD_KINDS if getattr(a, name) != getattr(b, name)]


class DesignExplorer:
    """The Design explorer folder of one person's GUI."""

    def __init__(self, session: Session, gui: viser.GuiApi) -> None:
        self.session = session
        self.gui = gui
        self.state: ReviewState = session.app.state
        self._local = threading.local()
        self._lock = threading.RLock()
        self.picture: SweepPicture | None = None
        self.chosen: tuple[int, int] | None = None
        self.candidate: Candidate | None = None
        self.suggestion: DesignSuggestion | None = None
        self.sweep_seconds: float | None = None
        self.ghost: GhostHand | None = None
        self._framed = False
        self._request: SweepRequest | None = None  # the sweep being computed
        self._marker_shown: str | None = None
        self._verdict_key: tuple | None = None
        self._design_shown: SphericalFingerParams | None = None
        self._box_shown: dict[int, str] = {}  # id(box) -> the text last accepted
        self._suggest_where, self._suggest_seconds = "home", 0.0
        self.sweeps = LatestWorker(f"fingerviz-sweep-{session.id}")
        self.suggestions = LatestWorker(f"fingerviz-suggest-{session.id}")
        self.light = LatestWorker(f"fingerviz-ghost-{session.id}")
        design = self.state.hand.inputs.design
        with gui.add_folder("Design explorer", expand_by_default=False):
            self.verdict = gui.add_markdown("")
            gui.add_markdown(EXPLORER_NOTE)
            with gui.add_form("Sweep two fields") as self.form:
                self.x_field = gui.add_dropdown(
                    "Across (x)", options=tuple(FIELD_OPTIONS.values()),
                    initial_value=FIELD_OPTIONS[DEFAULT_X],
                    hint="the field of the design swept across the map",
                )  # fmt: skip
                self.x_from = gui.add_text("x from", "")
                self.x_to = gui.add_text("x to", "")
                self.x_points = gui.add_text("x points", "")
                self.y_field = gui.add_dropdown(
                    "Up (y)", options=tuple(FIELD_OPTIONS.values()),
                    initial_value=FIELD_OPTIONS[DEFAULT_Y],
                    hint="the field of the design swept up the map",
                )  # fmt: skip
                self.y_from = gui.add_text("y from", "")
                self.y_to = gui.add_text("y to", "")
                self.y_points = gui.add_text("y points", "")
                self.measure = gui.add_dropdown(
                    "Measure", options=tuple(MEASURE_LABELS.values()),
                    initial_value=MEASURE_LABELS["stable_share"],
                    hint="what the map shows for each design (grasp score: the hand closes "
                    "on every object, about 1 s per object and design)",
                )  # fmt: skip
                self.objects = gui.add_dropdown(
                    "Objects", options=OBJECT_CHOICES, initial_value=OBJECT_CHOICES[0],
                    visible=False, hint="issue 8's documented grasps the hand closes on",
                )  # fmt: skip
                self.run = gui.add_button("Run sweep", hint="Enter in a box runs it too")
            self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.status = gui.add_markdown("")
            self.cancel = gui.add_button("Cancel sweep", visible=False, color="red")
            self.marker = gui.add_html("")
            self.picture_html = gui.add_html("")
            self.pick_x = gui.add_slider(
                "→ x", min=0.0, max=1.0, step=1.0, initial_value=0.0, visible=False
            )
            self.pick_y = gui.add_slider(
                "↑ y", min=0.0, max=1.0, step=1.0, initial_value=0.0, visible=False
            )
            self.cell = gui.add_html("")
            self.cell_actions = gui.add_button_group(
                "Cell", options=("Best cell", "Load chosen cell"), visible=False
            )
            self.show_ghost = gui.add_checkbox(
                "Show the candidate as a ghost", True,
                hint="beside the hand, on your screen only",
            )  # fmt: skip
            with gui.add_folder("Suggest a fix", expand_by_default=True):
                gui.add_markdown(SUGGEST_NOTE)
                with gui.add_form("Fields and target") as self.suggest_form:
                    self.fields_box = gui.add_text("Fields to change", f"{DEFAULT_X}, {DEFAULT_Y}")
                    self.target_box = gui.add_text(
                        "Target min f_i / f10", "0.05",
                        hint=f"accepts {TARGET_RANGE.describe('')}",
                    )  # fmt: skip
                    self.suggest_button = gui.add_button("Suggest a fix")
                self.suggest_progress = gui.add_progress_bar(0.0, visible=False, animated=True)
                self.suggest_text = gui.add_markdown("")
                self.suggest_cancel = gui.add_button("Cancel suggestion", visible=False,
                                                     color="red")  # fmt: skip
                self.suggest_apply = gui.add_button(
                    "Apply suggestion", visible=False,
                    hint="loads the suggested design into the shared review (Undo reverts it)",
                )  # fmt: skip
        self._fields_auto = str(self.fields_box.value)
        self._reset_axis("x", design)
        self._reset_axis("y", design)
        self._wire()

    # -- wiring -------------------------------------------------------------------------
    def _wire(self) -> None:
        session = self.session

        def guard(what: str, restore: Callable[[], None] | None = None):
            return guarded(what, session.tell, restore, who=session.who)

        on_run = guard("the design sweep")(self.run_sweep)
        self.form.on_submit(lambda _e: on_run())
        self.run.on_click(lambda _e: on_run())
        on_cancel = guard("cancel")(self.cancel_sweep)
        self.cancel.on_click(lambda _e: on_cancel())
        for axis, dropdown in (("x", self.x_field), ("y", self.y_field)):
            handler = guard(f"the {axis} field")(self._field_handler(axis))
            dropdown.on_update(lambda _e, handler=handler: handler())
        on_measure = guard("the measure")(self._on_measure)
        self.measure.on_update(lambda _e: on_measure())
        on_pick = guard("the map's cell sliders")(self._on_pick)
        self.pick_x.on_update(lambda _e: on_pick())
        self.pick_y.on_update(lambda _e: on_pick())
        on_cell = guard("the chosen cell")(self._on_cell_action)
        self.cell_actions.on_click(lambda _e: on_cell())
        on_ghost = guard("the ghost")(self._on_ghost_toggle)
        self.show_ghost.on_update(lambda _e: on_ghost())
        on_suggest = guard("the suggestion")(self.suggest)
        self.suggest_form.on_submit(lambda _e: on_suggest())
        self.suggest_button.on_click(lambda _e: on_suggest())
        on_apply = guard("the suggestion")(self.apply_suggestion)
        self.suggest_apply.on_click(lambda _e: on_apply())
        on_stop = guard("cancel")(self.cancel_suggestion)
        self.suggest_cancel.on_click(lambda _e: on_stop())

    @property
    def _syncing(self) -> bool:
        return getattr(self._local, "syncing", False)

    def _set(self, handle: Any, value: Any) -> None:
        """Write a widget from Python without its callbacks acting on it."""
        self._local.syncing = True
        try:
            if handle.value != value:
                handle.value = value
        finally:
            self._local.syncing = False

    def _finger(self) -> int:
        return self.session.fingers[0]

    # -- the form: fields, ranges, measure ------------------------------------------------
    def _boxes(self, axis: str) -> tuple[Any, Any, Any, Any]:
        if axis == "x":
            return self.x_field, self.x_from, self.x_to, self.x_points
        return self.y_field, self.y_from, self.y_to, self.y_points

    def _field_of(self, axis: str) -> str:
        return FIELD_BY_OPTION[str(self._boxes(axis)[0].value)]

    @property
    def measure_name(self) -> str:
        return MEASURE_BY_LABEL[str(self.measure.value)]

    def _reset_axis(self, axis: str, design: SphericalFingerParams) -> None:
        """The range boxes of ``axis`` for its field: field_range around ``design`` (user
        units) and the measure's default points; a categorical field sweeps its choices."""
        _, low_box, high_box, points_box = self._boxes(axis)
        name = self._field_of(axis)
        if FIELD_KINDS[name] == "category":
            choices = CATEGORICAL_FIELDS[name]
            texts = (choices[0], choices[-1], str(len(choices)))
            disabled = True
        else:
            spec = FIELDS_BY_NAME[name]
            low, high = field_range(design, name)
            texts = (spec.format(low), spec.format(high), str(DEFAULT_POINTS[self.measure_name]))
            disabled = False
        for box, text in zip((low_box, high_box, points_box), texts, strict=True):
            self._set(box, text)
            box.disabled = disabled
            self._box_shown[id(box)] = text
        unit = "" if FIELD_KINDS[name] == "category" else f" ({FIELDS_BY_NAME[name].unit_text})"
        low_box.label, high_box.label = f"{axis} from{unit}", f"{axis} to{unit}"

    def _field_handler(self, axis: str) -> Callable[[], None]:
        def handler() -> None:
            if self._syncing:
                return
            self._reset_axis(axis, self.state.hand.inputs.design)
            names = [self._field_of(a) for a in ("x", "y")]
            numeric = [n for n in names if FIELD_KINDS[n] != "category"]
            if str(self.fields_box.value) == self._fields_auto:  # not edited: follow the axes
                text = ", ".join(dict.fromkeys(numeric)) or self._fields_auto
                self._set(self.fields_box, text)
                self._fields_auto = text

        return handler

    def _on_measure(self) -> None:
        if self._syncing:
            return
        measure = self.measure_name
        self.objects.visible = measure == "grasp_score"
        for axis in ("x", "y"):
            if FIELD_KINDS[self._field_of(axis)] != "category":
                box = self._boxes(axis)[3]
                text = str(DEFAULT_POINTS[measure])
                self._set(box, text)
                self._box_shown[id(box)] = text

    def _parse_axis(self, axis: str) -> tuple[str, tuple]:
        """(field, core values) of an axis; InputRefused naming the box and the rule."""
        _, low_box, high_box, points_box = self._boxes(axis)
        name = self._field_of(axis)
        if FIELD_KINDS[name] == "category":
            return name, CATEGORICAL_FIELDS[name]
        spec = FIELDS_BY_NAME[name]
        unit = spec.unit_text
        refused: list[tuple[Any, str]] = []
        values: dict[str, float] = {}
        for key, box in (("from", low_box), ("to", high_box)):
            try:
                values[key] = spec.parse(str(box.value))
            except InputRefused as error:
                refused.append((box, f"{axis} {key}: {error}"))
        measure = self.measure_name
        most = MAX_POINTS[measure]
        try:
            count = parse_number(str(points_box.value), f"{axis} points")
            if count != int(count) or not 2 <= count <= most:
                raise InputRefused(
                    f"{axis} points = {str(points_box.value).strip()} refused: it must be a "
                    f"whole number from 2 to {most} for the {measure} measure"
                )
        except InputRefused as error:
            refused.append((points_box, str(error)))
        if not refused and not values["from"] < values["to"]:
            low_text = spec.format(values["from"])
            high_text = spec.format(values["to"])
            space = "" if unit == "°" else " "
            refused.append((
                (low_box, high_box),
                f"{axis} from ({low_text}{space}{unit}) must be below "
                f"{axis} to ({high_text}{space}{unit})",
            ))  # fmt: skip
        if refused:
            for boxes, _ in refused:
                for box in boxes if isinstance(boxes, tuple) else (boxes,):
                    self._write_back(box)
            raise InputRefused("; ".join(text for _, text in refused))
        self._box_shown[id(low_box)] = str(low_box.value).strip()
        self._box_shown[id(high_box)] = str(high_box.value).strip()
        self._box_shown[id(points_box)] = str(points_box.value).strip()
        grid = np.linspace(values["from"], values["to"], int(count))
        return name, tuple(float(v) for v in grid)

    def _write_back(self, box: Any) -> None:
        text = self._box_shown.get(id(box), "")
        if box.value == text:  # the page may still show the refused text
            box.value = text + " "
        box.value = text

    def sweep_request(self) -> SweepRequest:
        """The sweep the form asks for (core units). Raises InputRefused."""
        messages = []
        axes = []
        for axis in ("x", "y"):
            try:
                axes.append(self._parse_axis(axis))
            except InputRefused as error:
                messages.append(str(error))
        if messages:
            raise InputRefused("Nothing run. " + "; ".join(messages))
        (x_field, xs), (y_field, ys) = axes
        if x_field == y_field:
            raise InputRefused(f"Nothing run: x and y are both {x_field}; choose two fields")
        measure = self.measure_name
        options: tuple[tuple[str, Any], ...] = ()
        if measure == "grasp_score":
            from kinematics.grasp import GRASP_CASES

            names = [n.strip() for n in str(self.objects.value).split(",")]
            options = (
                ("objects", tuple(GRASP_CASES[n] for n in names)),
                ("hand", self.state.hand.inputs.params),
            )
        return SweepRequest(
            design=self.state.hand.inputs.design, x_field=x_field, x_values=xs,
            y_field=y_field, y_values=ys, measure=measure, options=options,
        )  # fmt: skip

    # -- the sweep ------------------------------------------------------------------------
    def run_sweep(self) -> None:
        """Parse the form and start the sweep on this person's worker (the latest wins)."""
        try:
            request = self.sweep_request()
        except InputRefused as error:
            self._say(str(error))
            raise
        total = len(request.x_values) * len(request.y_values)
        with self._lock:
            self._request = request
        with self.session.client.atomic():
            self.progress.value = 0.0
            self.progress.visible = True
            self.cancel.visible = True
            self._say(f"Sweeping {total} designs …")
            self._show_marker(note=f"sweeping {total} designs …")
        self.sweeps.submit("sweep", lambda cancel: self._sweep_job(request, cancel))

    def cancel_sweep(self) -> None:
        """Stop the running sweep (what it has computed is shown)."""
        if not self.sweeps.cancel("sweep"):
            self._say("No sweep is running.")

    @property
    def sweeping(self) -> bool:
        return self.sweeps.busy("sweep")

    def _sweep_job(self, request: SweepRequest, cancel: threading.Event) -> None:
        started = time.perf_counter()
        last = [0.0]

        def progress(done: int, total: int) -> None:
            now = time.perf_counter()
            if now - last[0] < PROGRESS_INTERVAL and done < total:
                return
            last[0] = now
            if cancel.is_set() or self._request is not request or self.session.closed:
                return
            elapsed = now - started
            left = elapsed / done * (total - done) if done else math.nan
            eta = f", about {left:.0f} s left" if done and total > done else ""
            with self.session.client.atomic():
                self.progress.value = 100.0 * done / total
                self._say(f"Sweeping: {done} of {total} designs, {elapsed:.1f} s{eta}")

        try:
            sweep = design_sweep(
                request.design, request.x_field, list(request.x_values), request.y_field,
                list(request.y_values), request.measure, progress=progress, cancel=cancel,
                **dict(request.options),
            )  # fmt: skip
        except Exception as error:
            LOG.error("the design sweep of %s failed", self.session.who(), exc_info=True)
            with self._lock:
                if self._request is request and not self.session.closed:
                    self._request = None
                    with self.session.client.atomic():
                        self.progress.visible = False
                        self.cancel.visible = False
                        self._say(f"The sweep failed: {type(error).__name__}: {error} "
                                  "(logged on the server).")  # fmt: skip
                        self._show_marker()
            return
        seconds = time.perf_counter() - started
        with self._lock:
            if self._request is not request or self.session.closed:
                return  # a newer sweep replaced this one
        picture = render_sweep(sweep, seconds)
        with self._lock:
            if self._request is not request:
                return
            self._request = None
            self.picture = picture
            self.sweep_seconds = seconds
            self._deliver(picture)

    def _deliver(self, picture: SweepPicture) -> None:
        sweep = picture.sweep
        design = self.state.hand.inputs.design
        seconds = self.sweep_seconds or 0.0
        if sweep.cancelled:
            words = f"Cancelled after {sweep.done} of {sweep.total} designs ({seconds:.1f} s)."
        else:
            words = f"Done: {sweep.total} designs in {seconds:.1f} s."
        with self.session.client.atomic():
            self.progress.visible = False
            self.cancel.visible = False
            self._say(words)
            self.picture_html.content = picture.html
            self._setup_pickers(picture)
            x, y = getattr(design, sweep.x_field), getattr(design, sweep.y_field)
            if picture.design_position(x, y) is not None:
                chosen = (picture.y_axis.nearest(y), picture.x_axis.nearest(x))
            else:
                chosen = sweep.best() or (0, 0)
            self.cell_actions.visible = True
            self._choose(chosen)

    def _setup_pickers(self, picture: SweepPicture) -> None:
        for slider, axis, arrow in (
            (self.pick_x, picture.x_axis, "→"),
            (self.pick_y, picture.y_axis, "↑"),
        ):
            self._local.syncing = True
            try:
                if axis.categorical:
                    names = ", ".join(f"{i} {v}" for i, v in enumerate(axis.shown))
                    slider.label = f"{arrow} {axis.field} ({names})"
                    low, high, step = 0.0, float(axis.size - 1), 1.0
                else:
                    slider.label = f"{arrow} {axis.title}"
                    shown = np.asarray(axis.shown, dtype=float)
                    low, high = float(shown[0]), float(shown[-1])
                    step = (high - low) / (axis.size - 1)
                slider.min, slider.max, slider.step = low, high, step
                # the box beside the slider shows a cell's value to about 3 digits (the
                # readout below gives it in full)
                digits = math.ceil(-math.log10(step)) + 1 if not axis.categorical else 0
                slider.precision = int(min(max(digits, 0), 4))
                slider.visible = True
            finally:
                self._local.syncing = False

    def _pick_index(self, slider: Any, size: int) -> int:
        low, high = float(slider.min), float(slider.max)
        fraction = (float(slider.value) - low) / (high - low) if high > low else 0.0
        return int(min(max(round(fraction * (size - 1)), 0), size - 1))

    def _on_pick(self) -> None:
        if self._syncing:
            return
        with self._lock:
            picture = self.picture
            if picture is None:
                return
            ny, nx = picture.sweep.values.shape
            chosen = (self._pick_index(self.pick_y, ny), self._pick_index(self.pick_x, nx))
            if chosen != self.chosen:
                self._choose(chosen, move_sliders=False)

    def _choose(self, chosen: tuple[int, int], move_sliders: bool = True) -> None:
        """Choose a cell of the map: its marker, its readout, its design as the candidate."""
        picture = self.picture
        assert picture is not None
        sweep = picture.sweep
        iy, ix = chosen
        self.chosen = chosen
        if move_sliders:
            for slider, axis, index in ((self.pick_x, picture.x_axis, ix),
                                        (self.pick_y, picture.y_axis, iy)):  # fmt: skip
                value = float(index) if axis.categorical else float(axis.shown[index])
                self._set(slider, value)
        name = (
            f"{sweep.x_field} = {picture.x_axis.text(ix)}, "
            f"{sweep.y_field} = {picture.y_axis.text(iy)}"
        )
        try:
            design = sweep.design(iy, ix)
        except ValueError as error:
            candidate = Candidate(None, f"the sweep's cell {name}", "cell",
                                  translate_core_message(str(error)))  # fmt: skip
        else:
            candidate = Candidate(design, f"the sweep's cell {name}", "cell")
        self.candidate = candidate
        self._show_marker()
        self._show_cell(pending=candidate.design is not None)
        self._request_ghost()

    def _show_cell(self, pending: bool = False, sentence: str = "", refused: str = "") -> None:
        """The chosen cell's readout: its values and measure, then (once the ghost job has run)
        the verdict of its design at the pose loading would give."""
        picture, chosen = self.picture, self.chosen
        if picture is None or chosen is None:
            return
        sweep = picture.sweep
        iy, ix = chosen
        name = (
            f"{sweep.x_field} = {picture.x_axis.text(ix)}, "
            f"{sweep.y_field} = {picture.y_axis.text(iy)}"
        )
        ok = bool(sweep.ok[iy, ix])
        measured = measure_text(sweep, iy, ix)
        if not ok:
            measured = "<b>not available</b>: " + _escape(translate_core_message(measured))
        lines = [f"<b>Chosen cell</b>: {name} — {measured}"]
        current = self.state.hand.inputs.design
        own = self.candidate is not None and self.candidate.source == "cell"
        if own and self.candidate.design is not None:
            if _same_design(self.candidate.design, current):
                lines.append("This is the design in use.")
            elif pending:
                lines.append("<i>computing its ghost …</i>")
        x_now, y_now = getattr(current, sweep.x_field), getattr(current, sweep.y_field)
        if picture.design_position(x_now, y_now) is None:
            lines.append(
                f"<i>The design in use ({sweep.x_field} = {value_text(sweep.x_field, x_now)}, "
                f"{sweep.y_field} = {value_text(sweep.y_field, y_now)}) lies outside this "
                "map.</i>"
            )
        others = [n for n in _differing_fields(sweep.params, current)
                  if n not in (sweep.x_field, sweep.y_field)]  # fmt: skip
        if others:
            lines.append(
                "<i>The map was swept around another design (it differs from the one in use in "
                f"{', '.join(others)}); loading a cell also sets those back.</i>"
            )
        if sentence:
            lines.append(f"If loaded: {_escape(sentence)}")
        if refused:
            lines.append(f"<b>Cannot be loaded</b>: {_escape(refused)}")
        content = (
            '<div class="fv-sweep-cell" style="font-size:0.8em;line-height:1.35;'
            'padding:0 0.75em">' + "<br>".join(lines) + "</div>"
        )
        if self.cell.content != content:
            self.cell.content = content

    def _show_marker(self, note: str = "") -> None:
        picture = self.picture
        if picture is None:
            text = f'<div style="padding:0 0.75em;font-size:0.85em">{_escape(note)}</div>'
        else:
            sweep = picture.sweep
            design = self.state.hand.inputs.design
            current = picture.design_position(
                getattr(design, sweep.x_field), getattr(design, sweep.y_field)
            )
            if note == "" and self._request is not None:
                note = "sweeping …"
            text = picture.marker_html(current, self.chosen, note)
        if text != self._marker_shown:
            self.marker.content = text
            self._marker_shown = text

    def _on_cell_action(self) -> None:
        if self.cell_actions.value == "Best cell":
            self.choose_best()
        else:
            self.load_chosen()

    def choose_best(self) -> None:
        with self._lock:
            picture = self.picture
            if picture is None:
                raise InputRefused("run a sweep first")
            best = picture.sweep.best()
            if best is None:
                raise InputRefused("no cell of this map is valid: there is no best cell")
            self._choose(best)

    def load_chosen(self) -> None:
        """Load the chosen cell's design into the shared review (one step Undo reverts)."""
        with self._lock:
            if self.picture is None or self.chosen is None:
                raise InputRefused("run a sweep and choose a cell first")
            if self.candidate is None or self.candidate.source != "cell":
                self._choose(self.chosen, move_sliders=False)  # the cell, not a suggestion
            candidate = self.candidate
        self._load(candidate)

    def _load(self, candidate: Candidate | None) -> None:
        assert candidate is not None
        if candidate.design is None:
            raise InputRefused(f"{candidate.what} is not a valid design: {candidate.reason}")
        if _same_design(candidate.design, self.state.hand.inputs.design):
            self._say(f"{_capital(candidate.what)} is the design in use: nothing to load.")
            return
        try:
            self.state.load_design(candidate.design, candidate.what)
        except ValueError as error:
            text = translate_core_message(str(error))
            raise InputRefused(f"{candidate.what} cannot be loaded: {text}") from None
        self._say(f"Loaded {candidate.what}. *Undo last change* (above the tabs) reverts it.")
        self._request_ghost()

    # -- the ghost and the verdicts (light jobs) --------------------------------------------
    def _on_ghost_toggle(self) -> None:
        if self._syncing:
            return
        self._request_ghost()

    def _request_ghost(self) -> None:
        candidate = self.candidate
        wanted = bool(self.show_ghost.value)
        current = self.state.hand
        if (
            candidate is None
            or candidate.design is None
            or not wanted
            or _same_design(candidate.design, current.inputs.design)
        ):
            self.light.submit("ghost", lambda cancel: self._hide_ghost(cancel, candidate))
            return
        self.light.submit("ghost", lambda cancel: self._ghost_job(candidate, cancel))

    def _hide_ghost(self, cancel: threading.Event, candidate: Candidate | None) -> None:
        if cancel.is_set() or self.session.closed:
            return
        with self._lock:
            if self.ghost is not None:
                self.ghost.hide()
            if candidate is not None and candidate is self.candidate:
                if candidate.source == "cell":
                    self._show_cell()

    def loaded_view(self, design: SphericalFingerParams) -> HandView:
        """The review as it would be with ``design`` loaded (the pose follows it as
        :meth:`app.state.ReviewState.set_design` moves it); raises ValueError as it does."""
        scratch = ReviewState(coupled=self.state.coupled, hand=self.state.hand)
        return scratch.set_design(design)

    def _pose_q(self, view: HandView) -> np.ndarray | None:
        """This person's finger pose, or None where it is the design's home (each design's
        home is then meant, as the sweep's measures are at home)."""
        q = view.inputs.q_array[self._finger()]
        return None if np.allclose(q, view.design_data.home, atol=1e-12, rtol=0) else q

    def _ghost_job(self, candidate: Candidate, cancel: threading.Event) -> None:
        assert candidate.design is not None
        try:
            view = self.loaded_view(candidate.design)
        except ValueError as error:
            refused = translate_core_message(str(error))
            with self._lock:
                if self.session.closed or candidate is not self.candidate:
                    return
                if self.ghost is not None:
                    self.ghost.hide()
                self._show_candidate(candidate, "", f"the hand cannot take it: {refused}")
            return
        sentence = core.verdict(candidate.design, self._pose_q(view))
        if cancel.is_set():
            return
        label = "candidate (not loaded)"
        with self._lock:
            if candidate is not self.candidate or self.session.closed:
                return
            with self.session.client.atomic():
                first = self.ghost is None or not self.ghost.visible
                if self.ghost is None:
                    self.ghost = GhostHand(self.session.scene, view)
                self.ghost.show(view, label)
                if first and not self._framed:
                    self._frame_both(view)
                self._show_candidate(candidate, sentence)

    def _show_candidate(self, candidate: Candidate, sentence: str, refused: str = "") -> None:
        if candidate is not self.candidate:
            return
        if candidate.source == "cell":
            self._show_cell(sentence=sentence, refused=refused)
        else:
            self._show_suggestion(sentence=sentence, refused=refused)

    def _frame_both(self, view: HandView) -> None:
        """Turn this person's camera to see the hand and the ghost (the first time only)."""
        from .session import fit_camera, hand_points_m

        assert self.ghost is not None
        self._framed = True
        fov, aspect, covered = self.session._camera_shape()
        points = np.vstack([hand_points_m(self.state.hand), self.ghost.points_m()])
        direction, up = np.array((0.62, -0.52, 0.58)), np.array((0.0, 0.0, 1.0))
        position, look_at = fit_camera(points, direction, up, fov, aspect, covered_right=covered)
        camera = self.session.client.camera
        camera.up_direction = tuple(up)
        camera.position = tuple(position)
        camera.look_at = tuple(look_at)

    def _verdict_job(self, view: HandView, cancel: threading.Event) -> None:
        q = self._pose_q(view)
        finger = self._finger() + 1
        where = "at home" if q is None else f"at finger {finger}'s pose"
        sentence = core.verdict(view.inputs.design, q)
        if cancel.is_set() or self.session.closed:
            return
        text = f"**Verdict** (the design in use, {where}): {_escape_md(sentence)}"
        if self.verdict.content != text:
            self.verdict.content = text

    # -- suggestions ------------------------------------------------------------------------
    def _parse_fields(self) -> tuple[str, ...]:
        text = str(self.fields_box.value)
        names = [n for n in re.split(r"[,\s;]+", text.strip()) if n]
        if not names:
            raise InputRefused("Fields to change: the box is empty; name fields, e.g. c2, a2, b2")
        bad = [n for n in names if n not in FIELD_KINDS]
        if bad:
            raise InputRefused(
                f"Fields to change: {', '.join(repr(n) for n in bad)} is not a field of the "
                f"design; the fields are {', '.join(FIELD_KINDS)}"
            )
        category = [n for n in names if FIELD_KINDS[n] == "category"]
        if category:
            raise InputRefused(
                f"Fields to change: {', '.join(category)} is a choice, not a number; a "
                "suggestion changes numbers (sweep it instead)"
            )
        if len(set(names)) != len(names):
            raise InputRefused(f"Fields to change: a field is named twice in {text.strip()!r}")
        return tuple(names)

    def suggest(self) -> None:
        """Start suggest_design for this person's finger pose (the latest request wins)."""
        try:
            names = self._parse_fields()
            target = parse_in_range(str(self.target_box.value), "target", "", TARGET_RANGE)
        except InputRefused as error:
            self._say_suggestion(str(error))
            raise
        view = self.state.hand
        q = self._pose_q(view)
        where = "home" if q is None else f"finger {self._finger() + 1}'s pose"
        with self.session.client.atomic():
            self.suggest_progress.value = 0.0
            self.suggest_progress.visible = True
            self.suggest_cancel.visible = True
            self.suggest_apply.visible = False
            self._say_suggestion(f"Searching {', '.join(names)} for f_i / f10 ≥ {target:g} at "
                                 f"{where} …")  # fmt: skip
        design = view.inputs.design
        self.suggestions.submit(
            "suggest", lambda cancel: self._suggest_job(design, names, target, q, where, cancel)
        )

    def _suggest_job(self, design, names, target, q, where, cancel: threading.Event) -> None:
        started = time.perf_counter()
        closed = lambda: self.session.closed  # noqa: E731
        last = [0.0]

        def progress(done: int, total: int) -> None:
            now = time.perf_counter()
            if now - last[0] >= PROGRESS_INTERVAL and not cancel.is_set() and not closed():
                last[0] = now
                self.suggest_progress.value = min(100.0, 100.0 * done / max(total, 1))

        try:
            result = suggest_design(
                design, names, "home_margin", target, q, progress=progress, cancel=cancel
            )
        except Exception as error:
            LOG.error("the suggestion for %s failed", self.session.who(), exc_info=True)
            if not self.session.closed:
                with self.session.client.atomic():
                    self.suggest_progress.visible = False
                    self.suggest_cancel.visible = False
                    self._say_suggestion(f"The search failed: {type(error).__name__}: {error} "
                                         "(logged on the server).")  # fmt: skip
            return
        seconds = time.perf_counter() - started
        if cancel.is_set() and result.status != core.CANCELLED:
            return
        with self._lock:
            if self.session.closed:
                return
            self.suggestion = result
            self._suggest_where = where
            self._suggest_seconds = seconds
            with self.session.client.atomic():
                self.suggest_progress.visible = False
                self.suggest_cancel.visible = False
                self.suggest_apply.visible = result.status == "ok" and bool(result.changes)
                if result.changes and result.status != core.CANCELLED:
                    self.candidate = Candidate(result.params, _suggestion_what(result),
                                               "suggestion")  # fmt: skip
                    self._show_cell()  # its "If loaded" was about the cell's ghost
                    self._show_suggestion(pending=True)
                    self._request_ghost()
                else:
                    self._show_suggestion()

    def _show_suggestion(self, pending: bool = False, sentence: str = "", refused: str = ""):
        result = self.suggestion
        if result is None:
            return
        where, seconds = self._suggest_where, self._suggest_seconds
        changes = "; ".join(change_text(n, old, new) for n, (old, new) in result.changes.items())
        if result.status == "ok" and not result.changes:
            lines = [f"The design in use already reaches min f_i / f10 = {result.value:.3f} ≥ "
                     f"{result.target:g} at {where}: nothing to change."]  # fmt: skip
        elif result.status == "ok":
            lines = [
                f"**Suggested** ({where}): {changes}.",
                f"min f_i / f10 = {result.value:.3f} ≥ {result.target:g} (relative change "
                f"{result.distance:.3f}; {result.evaluations} designs in {seconds:.1f} s).",
            ]
        elif result.status == core.CANCELLED:
            lines = [f"Suggestion cancelled after {result.evaluations} designs."]
        else:
            lines = [
                f"**No design reaches the target** at {where} within the fields' ranges: "
                + _escape_md(translate_core_message(result.reason))
            ]
            if result.changes:
                lines.append(f"The ghost shows the best found: {changes}.")
        if pending:
            lines.append("_computing its ghost …_")
        if sentence:
            lines.append(f"If applied: {_escape_md(sentence)}")
        if refused:
            lines.append(f"**Cannot be applied**: {_escape_md(refused)}")
        self._say_suggestion("  \n".join(lines))

    def cancel_suggestion(self) -> None:
        if not self.suggestions.cancel("suggest"):
            self._say_suggestion("No suggestion is being searched.")

    def apply_suggestion(self) -> None:
        """Load the suggested design into the review (one step Undo reverts)."""
        with self._lock:
            result = self.suggestion
            if result is None or result.status != "ok" or not result.changes:
                raise InputRefused("there is no suggestion to apply: press Suggest a fix first")
            if not _same_design(result.base, self.state.hand.inputs.design):
                raise InputRefused(
                    "the design in use changed since the suggestion was made; press Suggest a "
                    "fix again"
                )
            candidate = Candidate(result.params, _suggestion_what(result), "suggestion")
            self.candidate = candidate
        self._load(candidate)
        self.suggest_apply.visible = False
        self._say_suggestion(
            str(self.suggest_text.content).replace("If applied:", "Applied:")
            + "  \n_Applied to the review; *Undo last change* (above the tabs) reverts it._"
        )

    # -- state -> widgets -------------------------------------------------------------------
    def show(self, view: HandView) -> None:
        """A change of the review: cheap here (called for every change, under the state's
        lock); the verdict and the ghost are recomputed on this person's light worker."""
        if self.session.closed:
            return
        q = view.inputs.q_array[self._finger()]
        key = (view.inputs.design, tuple(q), self._finger())
        if key != self._verdict_key:
            self._verdict_key = key
            self.light.submit("verdict", lambda cancel: self._verdict_job(view, cancel))
        if view.inputs.design is not self._design_shown:
            self._design_shown = view.inputs.design
            if self.picture is not None:
                self._show_marker()
                if self.candidate is not None and self.candidate.source == "cell":
                    self._show_cell()
            self._request_ghost()
        elif self.ghost is not None and self.ghost.visible:
            self._request_ghost()  # the pose moved: the ghost follows

    def _say(self, text: str) -> None:
        if self.status.content != text:
            self.status.content = text

    def _say_suggestion(self, text: str) -> None:
        if self.suggest_text.content != text:
            self.suggest_text.content = text

    def wait_idle(self, timeout: float = 120.0) -> bool:
        """Block until the sweep, the suggestion and the light jobs are done (tests)."""
        deadline = time.monotonic() + timeout
        for worker in (self.sweeps, self.suggestions, self.light, self.light):
            if not worker.wait_idle(max(0.0, deadline - time.monotonic())):
                return False
        return True

    def close(self) -> None:
        for worker in (self.sweeps, self.suggestions, self.light):
            worker.stop()


def _escape(text: str) -> str:
    import html

    return html.escape(text)


def _escape_md(text: str) -> str:
    return text.replace("*", "\\*").replace("_", "\\_")


def _capital(text: str) -> str:
    return text[:1].upper() + text[1:]


def _suggestion_what(result: DesignSuggestion) -> str:
    shown = ", ".join(f"{n} = {value_text(n, new)}" for n, (_, new) in result.changes.items())
    return f"the suggested fix ({shown})"


__all__ = ["DEFAULT_POINTS", "DesignExplorer", "LatestWorker", "SweepRequest", "axes_of"]

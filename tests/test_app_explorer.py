"""The Design explorer panel, in-process: one person's sweep, map, ghost, suggestion and loads.

A connected page (fixture ``page``) is driven through its own widgets, as in
``tests/test_app_hand.py``. Expected values come from the core computed here: designs built
with ``dataclasses.replace`` from the typed ranges, forces from ``contact_forces`` at each
design's home, suggestions from ``suggest_design``; never from numbers the app printed.
"""

from __future__ import annotations

import base64
import io
import math
import re
import threading
import time
from dataclasses import replace

import numpy as np
import pytest
from PIL import Image

from app.colours import COLOUR_PULLS, COLOUR_PUSHES, COLOUR_UNDEFINED, force_colours
from app.design_explorer import DEFAULT_POINTS, LatestWorker
from app.design_ghost import COLOUR_GHOST_BODY, GHOST_OPACITY
from app.design_image import MEASURE_LABELS
from app.hand_meshes import FORCE_LINKS
from kinematics.design import design_with, distal_ratio, field_range, suggest_design
from kinematics.hand import HandParams, grasp_configuration
from kinematics.spherical_finger import (
    SphericalFingerParams,
    contact_forces,
    home_configuration,
)
from kinematics.spherical_finger_params import ASSEMBLY_MODES
from tests.conftest import PageClient
from tests.test_app_hand import assert_colours_follow_the_core, click, press_enter, type_text

P = SphericalFingerParams()
HOME = home_configuration(P)


def explorer_of(session):
    return session.hand_panel.explorer


def set_sweep(explorer, measure: str, x=None, y=None) -> None:
    """Choose the measure, then type each axis's range key by key: ``x = (from, to, points)``
    as texts (the field stays the dropdown's)."""
    explorer.measure.value = MEASURE_LABELS[measure]
    for axis, spec in (("x", x), ("y", y)):
        if spec is None:
            continue
        boxes = explorer._boxes(axis)[1:]
        for box, text in zip(boxes, spec, strict=True):
            type_text(box, text)


def cell_design(x_field: str, x: float, y_field: str, y: float) -> SphericalFingerParams:
    """A cell's design written out again: Table 1 with the two fields replaced (c2, a2 and the
    other fields used here move no contact)."""
    return replace(P, **{x_field: x, y_field: y})


def home_margin_here(design: SphericalFingerParams) -> float:
    forces = contact_forces(home_configuration(design), design)
    return float(np.min(forces.f)) if bool(forces.ok) else math.nan


def png_of(html: str) -> np.ndarray:
    data = re.search(r"base64,([A-Za-z0-9+/=]+)", html).group(1)
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))


def pick(explorer, iy: int, ix: int) -> None:
    """Move the two sliders over the map's axes to cell (iy, ix), as a person drags them."""
    picture = explorer.picture
    for slider, axis, index in ((explorer.pick_x, picture.x_axis, ix),
                                (explorer.pick_y, picture.y_axis, iy)):  # fmt: skip
        slider.value = float(index) if axis.categorical else float(axis.shown[index])


def test_the_panel_opens_on_c2_and_a2_with_the_cores_ranges(page) -> None:
    explorer = explorer_of(page)
    assert explorer._field_of("x") == "c2" and explorer._field_of("y") == "a2"
    for axis, name in (("x", "c2"), ("y", "a2")):
        low, high = field_range(P, name)
        _, low_box, high_box, points = explorer._boxes(axis)
        assert float(low_box.value) == pytest.approx(low) and float(high_box.value) == high
        assert points.value == str(DEFAULT_POINTS["stable_share"])
    explorer.measure.value = MEASURE_LABELS["grasp_score"]
    assert explorer.x_points.value == "3" and explorer.objects.visible  # a coarse grid
    explorer.x_field.value = explorer_of(page).x_field.options[0]  # alpha, an angle (degrees)
    assert explorer._field_of("x") == "alpha"
    low, high = field_range(P, "alpha")
    assert float(explorer.x_from.value) == pytest.approx(math.degrees(low), abs=1e-4)
    assert float(explorer.x_to.value) == pytest.approx(math.degrees(high), abs=1e-4)
    assert explorer.x_from.label == "x from (°)"


def test_the_verdict_says_why_in_one_sentence(page) -> None:
    explorer = explorer_of(page)
    explorer.wait_idle()
    r = distal_ratio(P)
    text = explorer.verdict.content
    assert "at home" in text and f"{r.rho:.4g}" in text and f"{r.bound:.4g}" in text
    assert text.count(". ") <= 1  # one sentence after its heading


def test_a_small_sweep_runs_in_the_worker_reports_progress_and_loads_a_cell(page) -> None:
    app = page.app
    explorer = explorer_of(page)
    seen: list[tuple[str, float]] = []

    class Recorder:
        """Stands in for the progress bar: records what the sweep writes and from where."""

        visible = False
        value = 0.0

        def __setattr__(self, name, value):
            if name == "value":
                seen.append((threading.current_thread().name, float(value)))
            object.__setattr__(self, name, value)

    explorer.progress = Recorder()
    set_sweep(explorer, "home_margin", x=("8", "16", "3"), y=("30", "50", "3"))
    assert explorer.picture is None  # nothing runs while typing
    click(explorer.run)
    assert explorer.wait_idle(60)
    assert explorer.picture is not None and not explorer.picture.sweep.cancelled
    workers = {name for name, _ in seen if name != threading.current_thread().name}
    assert workers and all(name.startswith("fingerviz-sweep") for name in workers)
    assert seen[-1][1] == 100.0 and len(seen) >= 2  # reported, ending at 100 %
    xs, ys = np.linspace(8.0, 16.0, 3), np.linspace(30.0, 50.0, 3)
    sweep = explorer.picture.sweep
    np.testing.assert_array_equal(sweep.x_values, xs)
    np.testing.assert_array_equal(sweep.y_values, ys)
    expected = np.array([[home_margin_here(cell_design("c2", x, "a2", y)) for x in xs]
                         for y in ys])  # fmt: skip
    np.testing.assert_allclose(sweep.values, expected, rtol=1e-12, atol=1e-15)
    assert "9 designs" in explorer.status.content
    # The heatmap's cells have the hue of their sign (green holds, red lets go).
    rgb = png_of(explorer.picture_html.content)[::-1]  # row 0 = the lowest y
    for iy in range(3):
        for ix in range(3):
            r, g, _ = (int(v) for v in rgb[iy, ix])
            assert (g > r) == (expected[iy, ix] > 0.0), (iy, ix, expected[iy, ix], (r, g))
    # Load a cell that holds at home: the review takes exactly that design.
    iy, ix = np.unravel_index(int(np.argmax(expected)), expected.shape)
    assert expected[iy, ix] > 0.0
    pick(explorer, int(iy), int(ix))
    assert explorer.chosen == (iy, ix)
    before = [list(c) for c in app.hand_scene.colours]
    click(explorer.cell_actions, "Load chosen cell")
    want = cell_design("c2", xs[ix], "a2", ys[iy])
    assert app.state.hand.inputs.design == want
    assert want == design_with(P, {"c2": xs[ix], "a2": ys[iy]}) == sweep.design(iy, ix)
    assert_colours_follow_the_core(app)
    after = [list(c) for c in app.hand_scene.colours]
    assert after != before  # f3 no longer pulls: the intermediate phalanx turns green
    assert all(c == COLOUR_PUSHES for c in after[0])
    explorer.wait_idle()
    assert not explorer.ghost.visible  # the candidate is the design in use now


def test_the_ghost_shows_the_candidate_in_its_own_colours_before_loading(page) -> None:
    app = page.app
    explorer = explorer_of(page)
    click(page.hand_panel.grasp, "spherical")  # a pose away from home: the offsets are kept
    set_sweep(explorer, "home_margin", x=("8", "16", "3"), y=("30", "50", "3"))
    click(explorer.run)
    explorer.wait_idle()
    pick(explorer, 2, 0)  # c2 = 8, a2 = 50
    explorer.wait_idle()
    candidate = cell_design("c2", 8.0, "a2", 50.0)
    assert app.state.hand.inputs.design == P  # not loaded
    ghost = explorer.ghost
    assert ghost.visible
    # Its pose: what loading gives (each joint keeps its offset from home; theta2 the preset's).
    hand = replace(HandParams(), finger=candidate)
    q = app.state.hand.inputs.q_array - HOME + home_configuration(candidate)
    q[:, 1] = grasp_configuration("spherical", hand)[:, 1]
    np.testing.assert_allclose(ghost.view.inputs.q_array, q, atol=1e-12)
    for finger in range(3):
        forces = contact_forces(q[finger], candidate)
        want = force_colours(forces.f, bool(forces.ok), 1.0, "ok")
        assert ghost.colours[finger] == want, finger
        nodes = ghost.fingers[finger]
        for link, k in FORCE_LINKS.items():
            assert nodes.colour_of(link) == want[k]
            assert nodes.links[link].opacity == GHOST_OPACITY
        assert nodes.colour_of("lever") == COLOUR_GHOST_BODY  # distinct from the hand's
    # On this person's scene only: the shared scene has no ghost.
    assert ghost.frame in page.scene._handle_from_node_name.values()
    assert "/explorer_ghost" not in page.app.server.scene._handle_from_node_name
    # The cell's readout gives the verdict of the candidate at that pose.
    assert "If loaded" in explorer.cell.content
    explorer.show_ghost.value = False
    explorer.wait_idle()
    assert not ghost.visible


def test_a_sweep_can_be_cancelled_and_the_sliders_answer_meanwhile(page) -> None:
    app = page.app
    explorer = explorer_of(page)
    set_sweep(explorer, "stable_share", x=("8", "24", "15"), y=("19", "57", "15"))
    click(explorer.run)
    deadline = time.monotonic() + 30
    while "Sweeping:" not in explorer.status.content:  # the first cells are done
        assert time.monotonic() < deadline, explorer.status.content
        time.sleep(0.02)
    assert explorer.sweeping
    # The review state's lock is free while the sweep runs.
    assert app.state._lock.acquire(timeout=1.0)
    app.state._lock.release()
    slider = page.hand_panel.sliders["theta2"]
    target = round(slider.value - 7.0, 1)
    started = time.perf_counter()
    slider.value = target
    took = time.perf_counter() - started
    assert app.state.hand.inputs.q_array[:, 1].mean() == pytest.approx(
        math.radians(target), abs=1e-9
    )
    assert explorer.sweeping, "the sweep ended before the slider was tried"
    print(f"theta2 change handled in {1e3 * took:.1f} ms during the sweep")
    click(explorer.cancel)
    assert explorer.wait_idle(30)
    sweep = explorer.picture.sweep
    assert sweep.cancelled and 0 < sweep.done < sweep.total
    assert not sweep.ok.ravel()[sweep.done :].any()
    assert explorer.status.content.startswith("Cancelled after")
    assert "Cancelled" in explorer.picture_html.content
    rgb = png_of(explorer.picture_html.content)[::-1].reshape(-1, 3)
    assert np.all(rgb[sweep.done :] == 255)  # not evaluated: white


def test_the_latest_sweep_wins(page) -> None:
    explorer = explorer_of(page)
    set_sweep(explorer, "stable_share", x=("8", "24", "15"), y=("19", "57", "15"))
    click(explorer.run)
    set_sweep(explorer, "distal_ratio", x=("8", "24", "4"), y=("19", "57", "3"))
    click(explorer.run)
    assert explorer.wait_idle(60)
    sweep = explorer.picture.sweep
    assert sweep.measure == "distal_ratio" and sweep.values.shape == (3, 4)
    assert not sweep.cancelled


def test_latest_worker_runs_the_latest_job_of_each_kind() -> None:
    worker = LatestWorker("test-worker")
    ran: list[str] = []
    gate = threading.Event()

    def slow(cancel: threading.Event) -> None:
        gate.wait(5)
        ran.append("slow" + (" cancelled" if cancel.is_set() else ""))

    try:
        worker.submit("a", slow)
        time.sleep(0.1)
        for name in ("first", "second", "third"):
            worker.submit("a", lambda cancel, name=name: ran.append(name))
        worker.submit("b", lambda cancel: ran.append("other kind"))
        gate.set()
        assert worker.wait_idle(5)
        assert ran == ["slow cancelled", "third", "other kind"]
    finally:
        worker.stop()


def test_invalid_cells_are_marked_with_their_reason(page) -> None:
    app = page.app
    explorer = explorer_of(page)
    explorer.x_field.value = "a2 RSSR crank (mm)"
    explorer.y_field.value = "b2 RSSR rod (mm)"
    set_sweep(explorer, "distal_ratio", x=("5", "40", "3"), y=("40", "58", "2"))
    click(explorer.run)
    explorer.wait_idle()
    sweep = explorer.picture.sweep
    invalid = []
    for iy, b2 in enumerate((40.0, 58.0)):
        for ix, a2 in enumerate((5.0, 22.5, 40.0)):
            try:
                SphericalFingerParams(a2=a2, b2=b2)
            except ValueError as error:
                invalid.append((iy, ix, str(error)))
    assert invalid, "the range was meant to hold designs the core refuses"
    assert {(iy, ix) for iy, ix, _ in invalid} == set(map(tuple, np.argwhere(~sweep.ok)))
    content = explorer.picture_html.content
    assert "invalid design" in content
    rgb = png_of(content)[::-1]
    iy, ix, reason = invalid[0]
    assert tuple(int(v) for v in rgb[iy, ix]) == COLOUR_UNDEFINED
    assert content.count("<title>") == len(invalid)  # each hatched cell names its reason
    pick(explorer, iy, ix)
    assert "not available" in explorer.cell.content
    assert "RSSR" in explorer.cell.content and "RSSR" in reason
    before = app.state.hand
    click(explorer.cell_actions, "Load chosen cell")
    assert app.state.hand is before
    assert "not a valid design" in page.messages[-1][1]


def test_a_categorical_field_sweeps_its_choices(page) -> None:
    explorer = explorer_of(page)
    explorer.x_field.value = "rssr_assembly: RSSR assembly"
    explorer.y_field.value = "c2 distal arm (mm)"
    assert explorer.x_from.disabled and explorer.x_points.value == "2"
    set_sweep(explorer, "home_margin", y=("8", "16", "2"))
    click(explorer.run)
    explorer.wait_idle()
    sweep = explorer.picture.sweep
    assert tuple(sweep.x_values) == ASSEMBLY_MODES
    for iy, c2 in enumerate((8.0, 16.0)):
        for ix, mode in enumerate(ASSEMBLY_MODES):
            try:
                design = replace(P, rssr_assembly=mode, c2=c2)
            except ValueError:
                assert not sweep.ok[iy, ix]
                continue
            forces = contact_forces(home_configuration(design), design)
            if bool(forces.ok):
                assert sweep.values[iy, ix] == pytest.approx(float(np.min(forces.f)), rel=1e-12)
    for mode in ASSEMBLY_MODES:
        assert f">{mode}</div>" in explorer.picture_html.content  # the ticks name the choices


@pytest.mark.parametrize(
    "axis_texts, words",
    [
        (("abc", "24", "3"), "x from: c2 = 'abc' is not a number"),
        (("0", "24", "3"), "x from: c2 = 0 mm refused"),
        (("24", "8", "3"), "x from (24 mm) must be below x to (8 mm)"),
        (("8", "24", "1.5"), "x points = 1.5 refused: it must be a whole number from 2 to"),
        (("8", "24", "500"), "x points = 500 refused"),
        (("8", "nan", "3"), "it must be a finite number"),
    ],
)
def test_a_refused_range_runs_nothing_and_says_why(page, axis_texts, words) -> None:
    explorer = explorer_of(page)
    set_sweep(explorer, "home_margin", x=axis_texts)
    press_enter(explorer.form)
    assert explorer.picture is None and not explorer.sweeping
    assert page.messages and words in page.messages[-1][1], page.messages
    assert words in explorer.status.content
    assert explorer.x_from.value == "8" and explorer.x_to.value == "24"  # the values in use


def test_suggest_a_fix_names_the_changes_and_applies_on_confirmation(page) -> None:
    app = page.app
    explorer = explorer_of(page)
    type_text(explorer.fields_box, "c2, a2, b2")
    type_text(explorer.target_box, "0.05")
    press_enter(explorer.suggest_form)
    assert explorer.wait_idle(60)
    expected = suggest_design(P, ("c2", "a2", "b2"), "home_margin", 0.05)
    assert expected.status == "ok"
    result = explorer.suggestion
    assert result.params == expected.params  # the same search, seeded: the same answer
    text = explorer.suggest_text.content
    for name, (old, new) in expected.changes.items():
        assert f"{name} {old:g} → {round(new, 9):.6g} mm" in text, (name, text)
    assert app.state.hand.inputs.design == P  # nothing applied yet
    # Its ghost, in the candidate's colours at home: every phalanx holds.
    forces = contact_forces(home_configuration(expected.params), expected.params)
    assert np.all(forces.f > 0.0)
    want = force_colours(forces.f, True, 1.0, "ok")
    assert explorer.ghost.visible and explorer.ghost.colours == [want] * 3
    assert "If applied: Holds at home" in text
    assert explorer.suggest_apply.visible
    click(explorer.suggest_apply)
    assert app.state.hand.inputs.design == expected.params
    assert_colours_follow_the_core(app)
    assert all(c == COLOUR_PUSHES for c in app.hand_scene.colours[0])
    # One change of the review, named in the activity line, that the review's Undo reverts.
    line = page.activity.line.content
    assert "loaded the suggested fix (" in line
    assert all(f"{name} = " in line for name in expected.changes), line
    click(page.activity.undo)
    assert app.state.hand.inputs.design == P
    assert app.hand_scene.colours[0][2] == COLOUR_PULLS
    assert "undid client" in page.activity.line.content
    assert "(loaded the suggested fix" in page.activity.line.content


def test_suggest_refuses_unknown_fields_and_a_bad_target(page) -> None:
    explorer = explorer_of(page)
    type_text(explorer.fields_box, "c2, zz")
    press_enter(explorer.suggest_form)
    assert "'zz' is not a field of the design" in page.messages[-1][1]
    type_text(explorer.fields_box, "c2, rssr_assembly")
    press_enter(explorer.suggest_form)
    assert "rssr_assembly is a choice" in page.messages[-1][1]
    type_text(explorer.fields_box, "c2")
    type_text(explorer.target_box, "5")
    press_enter(explorer.suggest_form)
    assert "target = 5 refused" in page.messages[-1][1]
    assert explorer.suggestion is None and not explorer.suggestions.busy()


def test_a_load_is_one_change_the_reviews_undo_reverts_exactly(page) -> None:
    """A design load is one step of the review's one history: the activity line names it,
    Undo puts the hand back exactly as it was (the pose too, not re-derived); after a load and
    an edit, Undo reverts the edit first, then the load."""
    app = page.app
    explorer = explorer_of(page)
    click(page.hand_panel.grasp, "cylindrical")
    page.hand_panel.sliders["theta6"].value = 150.0
    before = app.state.hand.inputs
    changes = len(app.state.history.changes)
    set_sweep(explorer, "home_margin", x=("8", "16", "3"), y=("30", "50", "3"))
    click(explorer.run)
    explorer.wait_idle()
    pick(explorer, 2, 0)
    click(explorer.cell_actions, "Load chosen cell")
    loaded = cell_design("c2", 8.0, "a2", 50.0)
    assert app.state.hand.inputs.design == loaded
    assert len(app.state.history.changes) == changes + 1  # one step
    line = page.activity.line.content
    assert "loaded the sweep's cell c2 = 8 mm, a2 = 50 mm" in line, line
    assert not hasattr(explorer, "undo")  # one Undo: the review's
    click(page.activity.undo)
    after = app.state.hand.inputs
    assert after.design == before.design and after.params == before.params
    assert after.q == before.q and after.preset == before.preset  # exactly, not re-derived
    assert "undid client" in page.activity.line.content
    assert "(loaded the sweep's cell c2 = 8 mm, a2 = 50 mm)" in page.activity.line.content
    # A load followed by an edit in the Design editor: the edit is undone first, then the load.
    pick(explorer, 0, 0)
    click(explorer.cell_actions, "Load chosen cell")
    first_cell = cell_design("c2", 8.0, "a2", 30.0)
    assert app.state.hand.inputs.design == first_cell
    with_load = app.state.hand.inputs
    type_text(page.hand_panel.design.boxes["b2"], "57")
    press_enter(page.hand_panel.design.forms["Table 1"])
    assert app.state.hand.inputs.design.b2 == 57.0
    click(page.activity.undo)
    assert app.state.hand.inputs == with_load
    click(page.activity.undo)
    after = app.state.hand.inputs
    assert after.params == before.params and after.q == before.q
    explorer.wait_idle()  # its ghost is redrawn before the page closes


def test_the_sweep_is_per_person_and_loading_is_shared(running_app) -> None:
    app = running_app
    with PageClient(app.url, count=2):
        first, second = sorted(app.wait_for_sessions(2), key=lambda s: s.id)
        one, other = explorer_of(first), explorer_of(second)
        set_sweep(one, "home_margin", x=("8", "16", "3"), y=("30", "50", "3"))
        click(one.run)
        one.wait_idle()
        pick(one, 2, 0)
        one.wait_idle()
        assert other.picture is None and other.ghost is None
        assert "/explorer_ghost" in first.scene._handle_from_node_name
        assert "/explorer_ghost" not in second.scene._handle_from_node_name
        click(one.cell_actions, "Load chosen cell")
        design = cell_design("c2", 8.0, "a2", 50.0)
        assert app.state.hand.inputs.design == design
        assert second.hand_panel.design.boxes["a2"].value == "50"
        other.wait_idle()
        rho = distal_ratio(design).rho  # the other page's verdict follows the new design
        assert f"rho = {rho:.4g}" in other.verdict.content and rho != distal_ratio(P).rho
        # the load is the review's: every page's activity line names it, with its Undo
        assert "loaded the sweep's cell c2 = 8 mm" in second.activity.line.content
        assert not second.activity.undo.disabled


def test_a_suggestion_can_be_cancelled(page) -> None:
    app = page.app
    explorer = explorer_of(page)
    type_text(explorer.fields_box, "c2, a2, b2")
    press_enter(explorer.suggest_form)
    assert explorer.suggest_cancel.visible
    click(explorer.suggest_cancel)
    assert explorer.wait_idle(60)
    assert explorer.suggestion.status == "cancelled"
    assert explorer.suggest_text.content.startswith("Suggestion cancelled after")
    assert not explorer.suggest_apply.visible and not explorer.suggest_cancel.visible
    assert app.state.hand.inputs.design == P


def test_a_map_that_misses_the_design_in_use_says_so(page) -> None:
    explorer = explorer_of(page)
    set_sweep(explorer, "distal_ratio", x=("20", "24", "3"), y=("30", "50", "3"))
    click(explorer.run)
    explorer.wait_idle()
    assert "fv-sweep-current" not in explorer.marker.content  # no ring: c2 = 16 mm is off it
    assert "c2 = 16 mm, a2 = 38 mm) lies outside this map" in explorer.cell.content
    best = explorer.picture.sweep.best()
    assert explorer.chosen == best  # the map opens on its best cell instead
    set_sweep(explorer, "distal_ratio", x=("8", "24", "3"))
    click(explorer.run)
    explorer.wait_idle()
    # The ring sits where c2 = 16 mm, a2 = 38 mm fall among the cell centres (i + 0.5) / n.
    x = ((16.0 - 8.0) / (24.0 - 8.0) * 2 + 0.5) / 3
    y = 1.0 - ((38.0 - 30.0) / (50.0 - 30.0) * 2 + 0.5) / 3
    assert f'class="fv-sweep-current" data-x="{x:.5f}" data-y="{y:.5f}"' in explorer.marker.content


def test_the_black_line_is_where_the_measure_changes_sign(page) -> None:
    """Every vertex of the drawn line lies on a grid edge where the home margin, interpolated
    linearly between the two cells' values computed here, is 0."""
    explorer = explorer_of(page)
    set_sweep(explorer, "home_margin", x=("8", "24", "7"), y=("19", "57", "7"))
    click(explorer.run)
    explorer.wait_idle()
    xs, ys = np.linspace(8.0, 24.0, 7), np.linspace(19.0, 57.0, 7)
    values = np.array([[home_margin_here(cell_design("c2", x, "a2", y)) for x in xs]
                       for y in ys])  # fmt: skip
    assert np.nanmin(values) < 0.0 < np.nanmax(values)
    path = re.search(r'class="fv-sweep-sign"[^>]*><path d="([^"]+)"', explorer.picture_html.content)
    assert path, "no sign line drawn"
    vertices = [
        tuple(map(float, pair.split(","))) for pair in re.findall(r"[\d.]+,[\d.]+", path.group(1))
    ]
    assert len(vertices) >= 2
    scale = float(np.nanmax(np.abs(values)))
    for x, y in vertices:
        col, row = x - 0.5, (7 - y) - 0.5  # cell indices (row 0 = the lowest a2)
        if abs(col - round(col)) < 2e-3:  # on a vertical grid line: between two rows
            i, j = round(col), int(np.floor(row))
            a, b, t = values[j, i], values[min(j + 1, 6), i], row - j
        else:  # on a horizontal grid line: between two columns
            j, i = round(row), int(np.floor(col))
            a, b, t = values[j, i], values[j, min(i + 1, 6)], col - i
        assert a * b <= 0.0, (x, y, a, b)
        assert abs(a + t * (b - a)) < 5e-3 * scale, (x, y, a, b, t)

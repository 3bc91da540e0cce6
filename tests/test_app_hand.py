"""The hand in the app, in-process: drive one person's controls from Python, check the scene.

A connected page (fixture ``page``: a websocket client, so viser builds that person's session)
is driven through its own widgets. Expected colours and values come from :mod:`kinematics`
computed here, independently of the app's own view; never from numbers the app printed.
"""

from __future__ import annotations

import base64
import io
import logging
import math
import re
import urllib.request

import numpy as np
import pytest
import viser
import viser.transforms as vtf
from PIL import Image

from app.colours import (
    COLOUR_INTERFERENCE,
    COLOUR_NEAR_SINGULAR,
    COLOUR_NEAR_ZERO,
    COLOUR_OUTSIDE_LIMITS,
    COLOUR_PULLS,
    COLOUR_PUSHES,
    COLOUR_UNDEFINED,
    ZERO_FORCE_FRACTION,
    force_colours,
    status_words,
)
from app.hand_meshes import FORCE_LINKS, TRANSMISSION_LINKS
from app.hand_panel import readout_html
from app.hand_state import compute_hand_view
from app.session import fit_camera, hand_points_m
from app.units import mm_to_scene, scene_to_mm
from kinematics.hand import HandParams, base_frames, grasp_configuration
from kinematics.interference import hand_interference
from kinematics.spherical_finger import (
    LINK_NAMES,
    LINK_POINTS,
    POINT_NAMES,
    SphericalFingerParams,
    contact_forces,
    finger_geometry,
    home_configuration,
)
from tests.conftest import PageClient, settle

DESIGN = SphericalFingerParams()
HAND = HandParams()
HOME = home_configuration(DESIGN)


def click(handle, value: str | None = None) -> None:
    """What a click in the page does: the handle's callbacks run with an event."""
    if value is not None:
        handle._impl.value = value
    for callback in list(handle._impl.update_cb):
        callback(viser.GuiEvent(client=None, client_id=None, target=handle))
    settle()


def type_text(box, text: str) -> None:
    """Type ``text`` into a text box key by key, as the page sends it (one value per key)."""
    box.value = ""
    for end in range(1, len(text) + 1):
        box.value = text[:end]
    settle()


def press_enter(form) -> None:
    """Enter in a box of ``form``: the form is submitted (its on_submit callbacks run)."""
    form.submit()
    settle()


def expected_colour(f: float, ok: bool, f10: float = 1.0) -> tuple[int, int, int]:
    if not ok:
        return COLOUR_UNDEFINED
    if abs(f) <= ZERO_FORCE_FRACTION * f10:
        return COLOUR_NEAR_ZERO
    return COLOUR_PUSHES if f > 0 else COLOUR_PULLS


def expected_link_colours(app, finger: int) -> dict[str, tuple[int, int, int]]:
    """The colour each phalanx of ``finger`` must have, from the core computed here: past a
    joint stop brown; interfering: its colliding links magenta, the others grey; else the sign
    of its contact force."""
    inputs = app.state.hand.inputs
    q = inputs.q_array
    limits = inputs.params.joint_limits
    forces = contact_forces(q[finger], inputs.design, f10=inputs.f10)
    past = np.any((q[finger] < limits[:, 0] - 1e-9) | (q[finger] > limits[:, 1] + 1e-9))
    result = hand_interference(q, inputs.params)
    if bool(forces.ok) and past:
        return dict.fromkeys(FORCE_LINKS, COLOUR_OUTSIDE_LIMITS)
    if str(result.finger_status[finger]) == "interference":
        hits = np.asarray(result.colliding_links)[finger]
        return {
            link: COLOUR_INTERFERENCE if hits[LINK_NAMES.index(link)] else COLOUR_UNDEFINED
            for link in FORCE_LINKS
        }
    return {
        link: expected_colour(float(forces.f[k]), bool(forces.ok), inputs.f10)
        for link, k in FORCE_LINKS.items()
    }


def assert_colours_follow_the_core(app, skip: tuple[int, ...] = ()) -> None:
    """Each phalanx link and contact patch has the colour the core's results call for."""
    for finger in range(3):
        if finger in skip:
            continue
        nodes = app.hand_scene.fingers[finger]
        for link, want in expected_link_colours(app, finger).items():
            k = FORCE_LINKS[link]
            assert nodes.colour_of(link) == want, (finger, link)
            assert tuple(nodes.patches[k].color) == want, (finger, k)


def link_world_mm(app, finger: int, link: str) -> np.ndarray:
    """(4, 4) mm: where the scene put a link, in the palm frame."""
    handle = app.hand_scene.fingers[finger].links[link]
    frame = np.eye(4)
    frame[:3, :3] = vtf.SO3(np.asarray(handle.wxyz)).as_matrix()
    frame[:3, 3] = scene_to_mm(handle.position)
    return frame


def choose_finger(session, label: str) -> None:
    session.hand_panel.finger.value = label
    settle()


def test_default_hand_colours_and_links_follow_the_core(page) -> None:
    app = page.app
    inputs = app.state.hand.inputs
    np.testing.assert_allclose(inputs.q_array, grasp_configuration("neutral", HAND), atol=0)
    assert_colours_follow_the_core(app)
    # At home f3 < 0 for Table 1 (see kinematics/README.md): the intermediate phalanx is red.
    assert app.hand_scene.fingers[0].colour_of("intermediate") == COLOUR_PULLS
    # Every link node sits at its frame: the finger's base frame (kinematics.hand.base_frames)
    # times the link's frame in it (finger_geometry), composed here.
    for finger, base in enumerate(base_frames(HAND)):
        geometry = finger_geometry(np.asarray(inputs.q[finger]), DESIGN)
        for index, link in enumerate(LINK_NAMES):
            if link in app.hand_scene.fingers[finger].links:
                np.testing.assert_allclose(
                    link_world_mm(app, finger, link), base @ geometry.link_frames[index],
                    atol=1e-9,
                )  # fmt: skip


def test_link_meshes_and_patches_reach_the_points_they_carry(page) -> None:
    """Meshes are drawn in link frames: at any pose a link's mesh covers its named points, and
    each contact patch (a child of its phalanx) sits on S_i."""
    app = page.app
    q = HOME + np.array([0.0, 0.3, 0.4, 0.3])
    for joint, value in zip(("theta2", "theta6", "theta7"), q[1:], strict=True):
        app.state.set_joint(joint, value, (0,))
    geometry = finger_geometry(q, DESIGN)
    base = base_frames(HAND)[0]
    points = {
        name: base[:3, :3] @ p + base[:3, 3]
        for name, p in zip(POINT_NAMES, geometry.points, strict=True)
    }
    nodes = app.hand_scene.fingers[0]
    for link in ("crank_1", "crank_2", "intermediate", "distal", "lever", "rssr_rod"):
        handle = nodes.links[link]
        frame = link_world_mm(app, 0, link)
        vertices = scene_to_mm(np.asarray(handle.vertices, dtype=float)) @ frame[:3, :3].T
        vertices += frame[:3, 3]
        for name in LINK_POINTS[link]:
            if name in ("C", "V1") or name.startswith("S"):
                continue  # the sphere centre is not drawn; contacts lie inside the capsule
            distance = np.min(np.linalg.norm(vertices - points[name], axis=1))
            assert distance < 8.0, (link, name, distance)
    for link, k in FORCE_LINKS.items():
        frame = link_world_mm(app, 0, link)
        local = scene_to_mm(np.asarray(nodes.patches[k].position))
        contact = base[:3, :3] @ geometry.contact_points[k] + base[:3, 3]
        np.testing.assert_allclose(frame[:3, :3] @ local + frame[:3, 3], contact, atol=1e-6)


def _sign_flip_theta2(finger_q: np.ndarray, force: int) -> tuple[float, float]:
    """Two theta2 values (rad, 0.1 deg apart) on either side of a sign change of f_force."""
    theta2s = np.radians(np.round(np.arange(-169.0, -11.0, 0.1), 1))
    q = np.tile(finger_q, (theta2s.size, 1))
    q[:, 1] = theta2s
    result = contact_forces(q, DESIGN)
    f = np.where(result.ok, result.f[:, force], np.nan)
    sign = np.sign(f)
    flips = np.nonzero(sign[:-1] * sign[1:] < 0)[0]
    assert flips.size, "no sign change of f along theta2"
    i = int(flips[0])
    return float(theta2s[i]), float(theta2s[i + 1])


def test_moving_a_slider_flips_a_colour_where_the_force_changes_sign(page) -> None:
    app = page.app
    choose_finger(page, "finger 2")
    assert page.selected == "2"
    finger_q = np.asarray(app.state.hand.inputs.q[1])
    before, after = _sign_flip_theta2(finger_q, force=0)
    slider = page.hand_panel.sliders["theta2"]
    slider.value = round(math.degrees(before), 1)
    assert_colours_follow_the_core(app)
    colour_before = app.hand_scene.fingers[1].colour_of("crank_1")
    slider.value = round(math.degrees(after), 1)
    assert_colours_follow_the_core(app)
    colour_after = app.hand_scene.fingers[1].colour_of("crank_1")
    assert {colour_before, colour_after} <= {COLOUR_PUSHES, COLOUR_PULLS, COLOUR_NEAR_ZERO}
    assert colour_before != colour_after
    q = app.state.hand.inputs.q_array
    np.testing.assert_allclose(q[1, 1], math.radians(slider.value), atol=1e-12)
    np.testing.assert_allclose(q[0], grasp_configuration("neutral", HAND)[0], atol=0)
    assert app.state.hand.inputs.preset == "custom"
    assert "finger 2" in page.hand_panel.forces.content


def test_all_three_sliders_move_every_finger_by_the_same_step(page) -> None:
    """With all three selected a slider is the mean: the first touch keeps each finger's own
    value (a preset's spread), and the table shows every finger's value."""
    app = page.app
    click(page.hand_panel.grasp, "spherical")
    spread = app.state.hand.inputs.q_array[:, 1].copy()
    np.testing.assert_allclose(spread, grasp_configuration("spherical", HAND)[:, 1], atol=0)
    assert np.ptp(spread) > math.radians(20.0)  # the preset turns the fingers apart
    slider = page.hand_panel.sliders["theta2"]
    assert slider.value == pytest.approx(math.degrees(spread.mean()), abs=0.051)
    assert "mean" in slider.label
    slider.value = round(slider.value + 5.0, 1)
    settle(app)
    moved = app.state.hand.inputs.q_array[:, 1]
    step = moved - spread
    np.testing.assert_allclose(step, step[0], atol=1e-12)  # the same step for every finger
    assert step[0] == pytest.approx(math.radians(slider.value) - spread.mean(), abs=1e-12)
    content = page.hand_panel.forces.content
    for finger in range(3):
        assert f"{math.degrees(moved[finger]):.1f}°" in content
    # The slider's range keeps every finger within its stops.
    low, high = app.state.hand.design_data.slider_ranges["theta2"]
    slider.value = slider.max
    q = app.state.hand.inputs.q_array[:, 1]
    assert q.max() <= high + 1e-9 and q.max() == pytest.approx(high, abs=math.radians(0.06))
    assert np.ptp(q) == pytest.approx(np.ptp(spread), abs=1e-9)
    assert q.min() >= low - 1e-9


@pytest.mark.parametrize("grasp", ["cylindrical", "spherical", "neutral"])
def test_grasp_presets_turn_the_planes_and_keep_the_closing(page, grasp: str) -> None:
    app = page.app
    page.hand_panel.sliders["theta6"].value = 150.0
    page.hand_panel.sliders["theta7"].value = 120.0
    before = app.state.hand.inputs.q_array.copy()
    click(page.hand_panel.grasp, grasp)
    q = app.state.hand.inputs.q_array
    np.testing.assert_allclose(q[:, 1], grasp_configuration(grasp, HAND)[:, 1], atol=0)
    np.testing.assert_allclose(q[:, [0, 2, 3]], before[:, [0, 2, 3]], atol=0)
    assert app.state.hand.inputs.preset == grasp
    assert_colours_follow_the_core(app)


def test_reset_returns_every_finger_home(page) -> None:
    app = page.app
    click(page.hand_panel.grasp, "spherical")
    type_text(page.hand_panel.f10, "5")
    press_enter(page.hand_panel.f10_form)
    assert app.state.hand.inputs.f10 == 5.0
    click(page.hand_panel.reset)
    q = app.state.hand.inputs.q_array
    np.testing.assert_allclose(q, np.tile(HOME, (3, 1)), atol=0)
    assert app.state.hand.inputs.f10 == 1.0


def test_f10_scales_the_forces_not_the_colours(page) -> None:
    app = page.app
    before = np.array(app.state.hand.forces.f)
    colours = [list(c) for c in app.hand_scene.colours]
    type_text(page.hand_panel.f10, "7.5")
    assert app.state.hand.inputs.f10 == 1.0  # nothing happens while typing
    press_enter(page.hand_panel.f10_form)
    np.testing.assert_allclose(np.array(app.state.hand.forces.f), 7.5 * before, rtol=1e-12)
    assert [list(c) for c in app.hand_scene.colours] == colours
    f1 = 7.5 * float(before[0, 0])
    assert f"{f1:+.4f} N" in page.hand_panel.forces.content


@pytest.mark.parametrize(
    "text, words",
    [
        ("5000", "f10 = 5000 N refused: f10 must lie in (0, 1000] N"),
        ("0", "f10 = 0 N refused"),
        ("1e9", "f10 = 1e9 N refused"),
        ("", "the box is empty"),
        ("NaN", "must be a finite number"),
        ("1,5", "is not a number (use a point for decimals)"),
    ],
)
def test_a_refused_f10_is_explained_and_the_value_in_use_shown_again(page, text, words) -> None:
    app = page.app
    before = app.state.hand
    type_text(page.hand_panel.f10, text)
    press_enter(page.hand_panel.f10_form)
    assert app.state.hand is before
    assert page.messages and words in page.messages[-1][1], page.messages
    assert page.hand_panel.f10.value == "1"


def test_typing_a_design_value_key_by_key_applies_it_once_on_enter(page) -> None:
    """Typing "50" into l2 sends "5" then "50": nothing is applied until Enter, then 50 once
    (alone, "5" would be refused: the RSSR cannot assemble)."""
    app = page.app
    design_panel = page.hand_panel.design
    applied = []
    app.state.subscribe(lambda state, part: applied.append(state.hand.inputs.design.l2))
    handle = app.hand_scene.fingers[0].links["intermediate"]
    old_vertices = np.array(handle.vertices)
    type_text(design_panel.boxes["l2"], "50")
    assert app.state.hand.inputs.design.l2 == 41.0 and applied == []
    press_enter(design_panel.forms["Table 1"])
    assert applied == [50.0]
    design = app.state.hand.inputs.design
    assert design.l2 == 50.0 and design.k3 == 25.0  # the contact stays mid-link
    extent = lambda v: float(np.ptp(scene_to_mm(v), axis=0).max())  # noqa: E731
    assert extent(np.array(handle.vertices)) == pytest.approx(extent(old_vertices) + 9.0, abs=1e-3)
    assert_colours_follow_the_core(app)
    assert "Applied: l2 = 50 mm" in design_panel.message.content


def test_design_edits_are_staged_and_applied_together(page) -> None:
    """l2 = 5 alone breaks the RSSR; with a2 and b2 changed together the design assembles
    (checked with the core here), and nothing moves until Apply."""
    app = page.app
    design_panel = page.hand_panel.design
    together = {"l1": 55.0, "l3": 30.0}
    expected = SphericalFingerParams.table_1(**together)
    for name, value in together.items():
        type_text(design_panel.boxes[name], f"{value:g}")
    assert app.state.hand.inputs.design == DESIGN
    click(design_panel.actions, "Apply")
    assert app.state.hand.inputs.design == expected
    # Revert drops edits not applied.
    type_text(design_panel.boxes["l2"], "44")
    click(design_panel.actions, "Revert")
    assert design_panel.boxes["l2"].value == "41"
    assert app.state.hand.inputs.design == expected


def test_contacts_follow_their_links_unless_typed(page) -> None:
    app = page.app
    design_panel = page.hand_panel.design
    type_text(design_panel.boxes["k3"], "10")
    type_text(design_panel.boxes["l2"], "50")
    press_enter(design_panel.forms["Table 1"])
    design = app.state.hand.inputs.design
    assert (design.l2, design.k3) == (50.0, 10.0)  # typed: as typed
    type_text(design_panel.boxes["l2"], "60")
    press_enter(design_panel.forms["Table 1"])
    design = app.state.hand.inputs.design
    assert design.k3 == pytest.approx(10.0 * 60.0 / 50.0, rel=1e-12)  # same place along l2
    assert design_panel.boxes["k3"].value == "12"


@pytest.mark.parametrize(
    "name, text, words",
    [
        ("l3", "1e9", "l3 = 1e9 mm refused: l3 must lie in (0, 500] mm"),
        ("alpha", "180", "alpha = 180° refused: alpha must lie in (0, 180)°"),
        ("l2", "", "l2: the box is empty"),
        ("l2", "NaN", "l2 = NaN refused: it must be a finite number"),
        ("eta", "abc", "eta = 'abc' is not a number"),
    ],
)
def test_a_refused_design_box_shows_the_value_in_use_and_says_why(page, name, text, words):
    app = page.app
    design_panel = page.hand_panel.design
    before = app.state.hand
    type_text(design_panel.boxes[name], text)
    press_enter(design_panel.forms["Table 1"])
    assert app.state.hand is before
    assert page.messages and words in page.messages[-1][1], page.messages
    shown = design_panel.boxes[name].value
    in_use = getattr(DESIGN, name)
    expected = math.degrees(in_use) if name in ("alpha", "eta") else in_use
    assert float(shown) == pytest.approx(expected, abs=1e-6)


def test_a_design_the_core_refuses_is_explained_in_degrees(page, caplog) -> None:
    app = page.app
    design_panel = page.hand_panel.design
    before = app.state.hand
    vertices = np.array(app.hand_scene.fingers[0].links["crank_1"].vertices)
    with pytest.raises(ValueError) as core:  # what the core says, in radians
        SphericalFingerParams.table_1(alpha=math.radians(150.0))
    assert "2.617993877991494" in str(core.value)
    with caplog.at_level(logging.INFO, logger="fingerviz"):
        type_text(design_panel.boxes["alpha"], "150")
        press_enter(design_panel.forms["Table 1"])
    assert app.state.hand is before
    message = page.messages[-1][1]
    assert "alpha = 150°" in message and "sum = 190°" in message, message
    assert "2.61" not in message and "ValueError" not in message
    assert design_panel.boxes["alpha"].value == "85"
    np.testing.assert_array_equal(app.hand_scene.fingers[0].links["crank_1"].vertices, vertices)
    # Logged as one line at WARNING, no traceback.
    records = [r for r in caplog.records if r.name == "fingerviz" and r.levelno >= logging.WARNING]
    assert [r.levelname for r in records] == ["WARNING"]
    assert "\n" not in records[0].getMessage() and records[0].exc_info is None
    # A length that makes a loop impossible is refused the same way, naming the loop.
    type_text(design_panel.boxes["b2"], "200")
    press_enter(design_panel.forms["Table 1"])
    assert app.state.hand is before
    assert "b2 = 200 mm" in page.messages[-1][1] and "RSSR" in page.messages[-1][1]


def test_assumptions_edit_the_open_choices(page) -> None:
    app = page.app
    design_panel = page.hand_panel.design
    expected = SphericalFingerParams(rssr_assembly="crossed", q3=2.0, p8_side="palmar")
    design_panel.boxes["rssr_assembly"].value = "crossed"
    design_panel.boxes["p8_side"].value = "palmar"
    type_text(design_panel.boxes["q3"], "2")
    assert app.state.hand.inputs.design == DESIGN
    press_enter(design_panel.forms["Assumptions"])
    assert app.state.hand.inputs.design == expected
    assert_colours_follow_the_core(app)


def test_the_editor_has_every_field_a_review_edits() -> None:
    """Table 1 and the assumptions the paper leaves open, from one field table; each field of
    the table is a field of the core's design (so adding one is one entry)."""
    from dataclasses import fields

    from app.inputs import DESIGN_FIELDS, SECTION_ASSUMPTIONS, SECTION_TABLE_1

    names = {f.name for f in fields(SphericalFingerParams)}
    sections = {field.name: field.section for field in DESIGN_FIELDS}
    assert set(sections) <= names
    table_1 = {"alpha", "eta", "l1", "l2", "l3", "a0", "a1", "a2", "b1", "b2", "c0", "c1", "c2"}
    assumptions = {"lever_angle", "rocker_angle", "rssr_assembly", "five_bar_assembly",
                   "delta7", "k1", "k2", "k3", "k4", "q3", "q4", "p8_side"}  # fmt: skip
    assert {n for n, s in sections.items() if s == SECTION_TABLE_1} == table_1
    assert {n for n, s in sections.items() if s == SECTION_ASSUMPTIONS} == assumptions


def test_poses_past_a_stop_are_flagged_not_graded(page) -> None:
    app = page.app
    q = app.state.hand.inputs.q_array.copy()
    low6 = HAND.joint_limits[2, 0]
    q[1, 2] = low6 - math.radians(10.0)  # finger 2 hyperextended past its stop
    app.state.set_pose(q)
    view = app.state.hand
    assert view.statuses[1] == "outside_joint_limits" and view.statuses[0] == "ok"
    nodes = app.hand_scene.fingers[1]
    for link in FORCE_LINKS:
        assert nodes.colour_of(link) == COLOUR_OUTSIDE_LIMITS
    choose_finger(page, "finger 2")
    content = page.hand_panel.forces.content
    assert status_words("outside_joint_limits") in content
    assert "theta6 =" in content and "stops" in content
    assert "N holds" not in content and "N ejects" not in content  # no force numbers
    assert_colours_follow_the_core(app)
    # The slider cannot make such a pose: it stays inside the stops.
    slider = page.hand_panel.sliders["theta6"]
    assert slider.min == pytest.approx(round(math.degrees(low6), 1))


def test_status_colours_and_words_are_keyed_on_the_status_string() -> None:
    """A status the core may add later gets its own colour and words; no force numbers."""
    f = np.array([0.1, -0.1, 0.1, 0.1])
    assert force_colours(f, True, 1.0, "near_singular") == [COLOUR_NEAR_SINGULAR] * 4
    assert force_colours(f, True, 1.0, "interference") == [COLOUR_INTERFERENCE] * 4
    assert force_colours(f, True, 1.0, "ok") == [
        COLOUR_PUSHES,
        COLOUR_PULLS,
        COLOUR_PUSHES,
        COLOUR_PUSHES,
    ]
    assert "near singular" in status_words("near_singular")
    import dataclasses

    view = compute_hand_view(_default_inputs())
    near = dataclasses.replace(
        view,
        statuses=("near_singular", *view.statuses[1:]),
        reasons=("the transmission is nearly locked", *view.reasons[1:]),
    )
    html = readout_html(near, (0,), [[COLOUR_NEAR_SINGULAR] * 4, [], []])
    assert "near singular" in html and "nearly locked" in html
    assert re.search(r"[+−]\d\.\d{4} N", html) is None  # no force is shown as a number


def _default_inputs():
    from app.hand_state import default_hand_inputs

    return default_hand_inputs()


def test_unassembled_poses_are_grey_and_finite(page) -> None:
    app = page.app
    q = app.state.hand.inputs.q_array.copy()
    q[2, 1] = 0.0  # the spherical 4R's change point
    app.state.set_pose(q)
    view = app.state.hand
    assert view.statuses[2] != "ok"
    nodes = app.hand_scene.fingers[2]
    for link in FORCE_LINKS:
        assert nodes.colour_of(link) == COLOUR_UNDEFINED
    for handle in nodes.links.values():
        assert np.all(np.isfinite(handle.position)) and np.all(np.isfinite(handle.wxyz))
    assert np.all(np.isfinite(np.asarray(view.forces.f)))


def test_fingertip_target_typed_and_dragged_solves_the_selected_finger(page) -> None:
    app = page.app
    panel = page.hand_panel
    choose_finger(page, "finger 1")
    assert page.gizmo.visible
    q_goal = HOME + np.array([0.0, 0.25, 0.5, 0.4])
    frame = base_frames(HAND)[0]
    tip = frame[:3, :3] @ finger_geometry(q_goal, DESIGN).fingertip + frame[:3, 3]
    for box, value in zip((panel.target_x, panel.target_y, panel.target_z), tip, strict=True):
        type_text(box, f"{value:.6f}")
    press_enter(panel.target_form)
    result = page.target_result
    assert result is not None and result.ok, result
    solved = finger_geometry(app.state.hand.inputs.q_array[0], DESIGN).fingertip
    np.testing.assert_allclose(frame[:3, :3] @ solved + frame[:3, 3], tip, atol=1e-5)
    assert panel.sliders["theta6"].value == pytest.approx(
        math.degrees(app.state.hand.inputs.q_array[0, 2]), abs=0.051
    )
    assert tuple(page.target_marker.color) == (40, 170, 80)
    assert "target: **ok**" in panel.target_result.content
    assert "0 refining" not in panel.target_result.content
    # Drag the gizmo to an unreachable point (far above the palm).
    gizmo = page.gizmo
    gizmo.position = tuple(mm_to_scene([0.0, 0.0, 390.0]))
    for callback in list(gizmo._impl_aux.update_cb):
        callback(
            viser.TransformControlsEvent(client=None, client_id=None, target=gizmo, phase="update")
        )
    assert page.target_result is not None and not page.target_result.ok
    assert np.all(np.isfinite(app.state.hand.inputs.q_array))
    assert tuple(page.target_marker.color) == (235, 120, 20)
    assert page.miss_line.visible
    assert "unreachable" in panel.target_result.content
    # Someone moving that finger makes the target stale: it is dropped.
    app.state.set_joint("theta7", HOME[3] + 0.1, (0,))
    settle(app)
    assert page.target_mm is None and not page.miss_line.visible


def test_an_out_of_range_target_is_refused(page) -> None:
    app = page.app
    panel = page.hand_panel
    choose_finger(page, "finger 2")
    before = app.state.hand
    type_text(panel.target_x, "99999999999999999999")
    press_enter(panel.target_form)
    assert app.state.hand is before
    words = "tip x = 99999999999999999999 mm refused: tip x must lie in [-400, 400] mm"
    assert words in page.messages[-1][1]
    shown = float(panel.target_x.value)
    assert shown == pytest.approx(float(page.tip_mm(app.state.hand)[0]), abs=0.01)


def test_the_target_needs_one_finger_selected(page) -> None:
    assert page.selected == "all"
    assert not page.gizmo.visible
    assert not page.hand_panel.target_form.visible
    with pytest.raises(ValueError, match="select finger 1, 2 or 3"):
        page.solve_target((0.0, 0.0, 100.0))


def test_display_toggles_are_per_person(running_app) -> None:
    app = running_app
    with PageClient(app.url, count=2):
        first, second = app.wait_for_sessions(2)
        first.toggle_boxes["show_transmission"].value = False
        shadow = first._shadows["/hand/finger_1/transmission"]
        assert not shadow.visible
        assert not second._shadows  # the other person's view is unchanged
        assert app.hand_scene.fingers[0].groups["transmission"].visible  # shared: shown
        first.toggle_boxes["show_labels"].value = True
        assert first._shadows["/hand/finger_1/labels"].visible
        assert app.hand_scene.demand["labels"]  # someone shows labels: they are updated
        assert app.hand_scene.fingers[0].labels[2].text.startswith("f3 = -")
        first.toggle_boxes["show_labels"].value = False
        assert not app.hand_scene.demand["labels"]
        first.toggle_boxes["show_transmission"].value = True
        assert "/hand/finger_1/transmission" not in first._shadows
        for link in TRANSMISSION_LINKS:
            assert app.hand_scene.fingers[0].links[link].visible


def test_finger_choice_is_per_person(running_app) -> None:
    app = running_app
    with PageClient(app.url, count=2):
        first, second = app.wait_for_sessions(2)
        choose_finger(first, "finger 3")
        assert first.selected == "3" and second.selected == "all"
        first.hand_panel.sliders["theta6"].value = 160.0
        settle(app)
        q = app.state.hand.inputs.q_array
        assert q[2, 2] == pytest.approx(math.radians(160.0)) and q[0, 2] == HOME[2]
        # The other page shows the mean of the three (the pose is shared).
        assert second.hand_panel.sliders["theta6"].value == pytest.approx(
            round(math.degrees(q[:, 2].mean()), 1)
        )


def test_one_persons_refused_input_is_told_to_them_only(running_app, caplog) -> None:
    app = running_app
    with PageClient(app.url, count=2):
        first, second = app.wait_for_sessions(2)
        told = []
        second.client.add_notification = lambda *a, **k: told.append(a)  # type: ignore
        with caplog.at_level(logging.INFO, logger="fingerviz"):
            type_text(first.hand_panel.design.boxes["l3"], "1e9")
            press_enter(first.hand_panel.design.forms["Table 1"])
        assert first.messages and "l3 = 1e9 mm refused" in first.messages[-1][1]
        assert second.messages == [] and told == []
        warnings = [r for r in caplog.records if r.levelname == "WARNING"]
        assert len(warnings) == 1 and f"client {first.id}" in warnings[0].getMessage()


def _picture_pixel(picture, theta2: float, theta6: float) -> np.ndarray:
    """The RGB of the map's PNG at the grid node nearest (theta2, theta6)."""
    data = re.search(r"base64,([A-Za-z0-9+/=]+)", picture.html).group(1)
    image = np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))
    i = int(np.argmin(np.abs(picture.theta2s - theta2)))
    j = int(np.argmin(np.abs(picture.theta6s - theta6)))
    return image[image.shape[0] - 1 - i, j]  # row 0 is the top: the highest theta2


def test_map_colours_match_the_scene_for_the_same_pose(page) -> None:
    """At a pose the map's colour has the hue of the scene's colour of that contact (green:
    holds, red: ejects), for each force, from the core's sign at that pose."""
    app = page.app
    choose_finger(page, "finger 1")
    app.maps.wait_idle()
    q = app.state.hand.inputs.q_array[0]
    for index in (1, 3):
        page.hand_panel.map_force.value = f"f{index}"
        app.maps.wait_idle()
        page._request_map(app.state.hand)
        picture = page.hand_panel._shown_picture
        assert picture.request.force_index == index - 1
        rng = np.random.default_rng(index)
        checked = 0
        for _ in range(40):
            theta2 = rng.uniform(*picture.request.theta2_range)
            theta6 = rng.uniform(*picture.request.theta6_range)
            i = int(np.argmin(np.abs(picture.theta2s - theta2)))
            j = int(np.argmin(np.abs(picture.theta6s - theta6)))
            node = np.array([q[0], picture.theta2s[i], picture.theta6s[j], q[3]])
            forces = contact_forces(node, DESIGN)
            r, g, b = (int(v) for v in _picture_pixel(picture, node[1], node[2]))
            if not bool(forces.ok):
                assert abs(r - g) < 10 and abs(g - b) < 10  # grey, as in the scene
                continue
            f = float(forces.f[index - 1])
            scene = expected_colour(f, True)
            if scene == COLOUR_PUSHES:
                assert g > r + 20, (node, f, (r, g, b))
            elif scene == COLOUR_PULLS:
                assert r > g + 20, (node, f, (r, g, b))
            checked += 1
        assert checked > 20


def test_the_map_follows_the_finger_and_moving_the_pose_does_not_resend_it(page) -> None:
    app = page.app
    choose_finger(page, "finger 2")
    app.maps.wait_idle()
    page.page.settle()
    panel = page.hand_panel
    picture = panel.map_picture.content
    assert "θ1 = 46.0°, θ7 = 90.0°" in picture
    received = page.page.bytes[0]
    panel.sliders["theta2"].value = -100.0
    page.page.settle()
    assert panel.map_picture.content == picture  # the picture was not sent again
    sent = page.page.bytes[0] - received
    assert sent < 8000, sent  # a few kB: the marker, the readout and the scene
    assert len(panel.map_marker.content) < 2000
    spot = re.search(r'data-x="([\d.]+)" data-y="([\d.]+)"', panel.map_marker.content)
    request = panel._shown_picture.request
    low6, high6 = request.theta6_range
    low2, high2 = request.theta2_range
    q = app.state.hand.inputs.q_array[1]
    assert float(spot.group(1)) == pytest.approx((q[2] - low6) / (high6 - low6), abs=1e-4)
    assert float(spot.group(2)) == pytest.approx((high2 - q[1]) / (high2 - low2), abs=1e-4)
    # theta7 moves the slice: computed off the GUI thread, then shown with its slice named.
    panel.sliders["theta7"].value = 100.0
    assert app.maps.wait_idle()
    page.page.settle()
    assert "θ7 = 100.0°" in panel.map_picture.content
    assert "computing" not in panel.map_marker.content


def test_the_latest_map_request_wins(page) -> None:
    app = page.app
    choose_finger(page, "finger 1")
    app.maps.wait_idle()
    slider = page.hand_panel.sliders["theta1"]
    low, high = slider.min, slider.max
    values = np.round(np.linspace(low + 1.0, high - 1.0, 12), 1)
    for value in values:
        slider.value = float(value)
        assert slider.value == float(value)
    assert app.maps.wait_idle()
    page.page.settle()
    assert f"θ1 = {values[-1]:.1f}°" in page.hand_panel.map_picture.content
    assert app.maps.rendered < 1 + len(values)  # older requests were dropped, not computed


def test_map_choice_redraws_the_picture(page) -> None:
    app = page.app
    app.maps.wait_idle()
    first = page.hand_panel.map_picture.content
    page.hand_panel.map_force.value = "f3"
    assert page.map_force == 3
    app.maps.wait_idle()
    page.page.settle()
    assert page.hand_panel.map_picture.content != first
    assert "f3 (N)" in page.hand_panel.map_picture.content


def test_a_raising_callback_is_reported_and_the_server_keeps_serving(page, caplog) -> None:
    app = page.app

    def broken(*args, **kwargs) -> None:
        raise RuntimeError("boom")

    original = app.state.set_joint
    app.state.set_joint = broken  # type: ignore[method-assign]
    try:
        with caplog.at_level(logging.INFO, logger="fingerviz"):
            page.hand_panel.sliders["theta7"].value = 100.0
    finally:
        app.state.set_joint = original  # type: ignore[method-assign]
    assert page.messages[-1][0].startswith("Internal error")
    assert any(r.levelname == "ERROR" and "boom" in r.getMessage() for r in caplog.records)
    with urllib.request.urlopen(app.url, timeout=5.0) as reply:
        assert reply.status == 200
    page.hand_panel.sliders["theta7"].value = 110.0
    assert app.state.hand.inputs.q_array[0, 3] == pytest.approx(math.radians(110.0))


def test_readouts_have_one_result_per_line_and_no_negative_zero(page) -> None:
    from app.units import fixed, fixed_deg, signed

    assert fixed(-1e-17, 3) == "0.000" and fixed_deg(-1e-12) == "0.0°"
    assert signed(-0.0, 4) == "0.0000" and signed(-0.01182, 4) == "−0.0118"
    choose_finger(page, "finger 1")
    assert "-0.0" not in page.hand_panel.forces.content


def test_the_camera_frames_every_point() -> None:
    """fit_camera puts every point inside the view, and as close as that allows: the widest
    point touches the edge (checked by projecting with the camera it returns)."""
    view = compute_hand_view(_default_inputs())
    points = hand_points_m(view)
    rng = np.random.default_rng(0)
    for _ in range(20):
        direction = rng.normal(size=3)
        direction[2] = abs(direction[2]) + 0.2
        fov, aspect = math.radians(rng.uniform(30, 70)), rng.uniform(0.6, 2.0)
        covered = rng.uniform(0.0, 0.4)
        position, look_at = fit_camera(
            points, direction, np.array([0.0, 0.0, 1.0]), fov, aspect, covered_right=covered
        )
        forward = (look_at - position) / np.linalg.norm(look_at - position)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        relative = points - position
        depth = relative @ forward
        assert np.all(depth > 0)
        x = (relative @ right) / depth / (math.tan(fov / 2) * aspect)  # -1..1 across the view
        y = (relative @ up) / depth / math.tan(fov / 2)
        # Inside the part the panel leaves uncovered, [-1, 1 - 2 covered] across.
        assert x.min() >= -1.0 - 1e-9 and x.max() <= 1.0 - 2.0 * covered + 1e-9
        assert np.abs(y).max() <= 1.0 + 1e-9
        half = 1.0 - covered
        extent = max((x.max() - x.min()) / (2 * half), (y.max() - y.min()) / 2)
        assert extent > 0.85  # the margin is 6 %: the points fill the uncovered view


def test_view_buttons_move_this_persons_camera(page) -> None:
    page.page.settle()
    click(page.views, "Top")
    camera = page.client.camera
    direction = np.asarray(camera.position) - np.asarray(camera.look_at)
    assert direction[2] / np.linalg.norm(direction) > 0.99
    click(page.views, "Coupled")
    points = page.app.coupled_scene.points_m(page.app.state.coupled)
    forward = np.asarray(camera.look_at) - np.asarray(camera.position)
    forward /= np.linalg.norm(forward)
    depth = (points - np.asarray(camera.position)) @ forward
    assert np.all(depth > 0.0)  # the coupled finger is in front of the camera
    sideways = np.linalg.norm(np.cross(points - np.asarray(camera.position), forward), axis=1)
    assert np.all(sideways / depth < math.tan(math.radians(50.0) / 2) * 880 / 800)


def test_interfering_poses_are_flagged_with_the_pair_named(page) -> None:
    """theta6 = 200 deg for all three: fingers 2 and 3 pass through each other (the core says
    so here); they are magenta where they collide, grey elsewhere, never green or red, and the
    readout names the pair."""
    app = page.app
    page.hand_panel.sliders["theta6"].value = 200.0
    settle(app)
    q = app.state.hand.inputs.q_array
    result = hand_interference(q, HAND)
    assert list(result.finger_status) == [app.state.hand.statuses[i] for i in range(3)]
    flagged = [i for i in range(3) if str(result.finger_status[i]) == "interference"]
    assert flagged, "theta6 = 200 deg should make two fingers interfere"
    assert_colours_follow_the_core(app)
    for finger in flagged:
        colours = {app.hand_scene.fingers[finger].colour_of(link) for link in FORCE_LINKS}
        assert COLOUR_PUSHES not in colours and COLOUR_PULLS not in colours
        assert COLOUR_INTERFERENCE in colours
    content = page.hand_panel.forces.content
    assert "interference" in content
    pair = result.pairs[0]
    assert pair.description in content  # e.g. "finger 2 distal phalanx intersects finger 3 ..."
    # Back to a free pose: the colours are the forces' again.
    page.hand_panel.sliders["theta6"].value = 150.0
    assert all(status == "ok" for status in app.state.hand.statuses)
    assert_colours_follow_the_core(app)


def test_sliders_stay_within_the_hands_joint_stops(page) -> None:
    limits = np.degrees(HAND.joint_limits)
    for index, joint in enumerate(("theta1", "theta2", "theta6", "theta7")):
        slider = page.hand_panel.sliders[joint]
        assert slider.min == pytest.approx(round(limits[index, 0], 1))
        assert slider.max == pytest.approx(round(limits[index, 1], 1))
    # A value beyond a stop typed into a slider's box is not applied.
    choose_finger(page, "finger 1")
    before = page.app.state.hand
    page.hand_panel.sliders["theta1"].value = -100.0
    assert page.app.state.hand is before

"""The Grasp panel in-process: one person's controls driven from Python, the worker, the scene.

A connected page (fixture ``page``: a websocket client, so viser builds that person's session)
is driven through its own widgets. Expected colours, forces and refusals come from
:mod:`kinematics` computed here (the core's closing, its interference check, its messages),
never from numbers the app printed.
"""

from __future__ import annotations

import io
import json
import threading

import numpy as np
import pytest
import trimesh
import viser
import viser.transforms as vtf
from viser import UploadedFile

from app.colours import (
    COLOUR_FREE,
    COLOUR_INTERFERENCE,
    COLOUR_NEAR_ZERO,
    COLOUR_OBJECT,
    COLOUR_PULLS,
    COLOUR_PUSHES,
    COLOUR_UNDEFINED,
    LEGEND_HTML,
    ZERO_FORCE_FRACTION,
    css,
)
from app.grasp_panel import parse_upload
from app.grasp_state import (
    MAX_MESH_FACES,
    MAX_UPLOAD_BYTES,
    GraspObjectSpec,
    GraspSettings,
    MeshData,
    case_settings,
    with_object,
)
from app.units import mm_to_scene, scene_to_mm
from kinematics.grasp import GRASP_CASES, Sphere, close_finger, close_hand, grasp_case
from kinematics.hand import HandParams, grasp_configuration
from kinematics.interference import hand_interference
from kinematics.link_shapes import CONTACT_LINKS
from kinematics.spherical_finger import LINK_NAMES
from tests.conftest import PageClient, settle
from tests.test_app_hand import click, press_enter, type_text

HAND = HandParams()


# ------------------------------------------------------------------------------ helpers
def close_and_wait(session, fingers=(0, 1, 2)):
    """Press "Close the hand" (or "Close finger N") as the person does; wait for the worker."""
    panel = session.grasp_panel
    if fingers == (0, 1, 2):
        click(panel.close_hand)
    else:
        click(panel.close_finger, str(fingers[0] + 1))
    assert session.app.grasps.wait_idle(120.0)
    settle(session.app)
    panel.stop_playing()
    return session.app.state.grasp.result


def upload(panel, name: str, content: bytes) -> None:
    """What a finished upload does: the button's value is the file, its callbacks run."""
    panel.upload._impl.value = UploadedFile(name, content)
    for callback in list(panel.upload._impl.update_cb):
        callback(viser.GuiEvent(client=None, client_id=None, target=panel.upload))
    settle()


def drag(gizmo, position_mm, phase: str) -> None:
    gizmo.position = tuple(mm_to_scene(position_mm))
    for callback in list(gizmo._impl_aux.update_cb):
        callback(viser.TransformControlsEvent(client=None, client_id=None, target=gizmo,
                                              phase=phase))  # fmt: skip
    settle()


def stl_bytes(mesh: trimesh.Trimesh) -> bytes:
    return mesh.export(file_type="stl")


def expected_link_colours(closings, params, t: int, start: str):
    """The colour of each contact-carrying link of each finger at frame t, from the core's
    closings (None: a finger at its start) and the core's interference check of that frame's
    posture, by the rule of the legend: interfering -> its colliding links magenta, its other
    contact links grey; in contact -> green (pushes) or amber (force within the near-zero band);
    not in contact -> red if its last loss of contact is one of the closing's ejections, else
    sky blue."""
    starts = grasp_configuration(start, params)
    rows = [None if c is None else min(t, len(c) - 1) for c in closings]
    posture = np.array([starts[i] if c is None else c.q[rows[i]] for i, c in enumerate(closings)])
    check = hand_interference(posture, params)
    colours = {}
    for i, closing in enumerate(closings):
        bad = str(check.finger_status[i]) == "interference"
        hits = np.asarray(check.colliding_links)[i]
        for k, link in enumerate(CONTACT_LINKS):
            if bad:
                colours[i, link] = (
                    COLOUR_INTERFERENCE if hits[LINK_NAMES.index(link)] else COLOUR_UNDEFINED
                )
                continue
            if closing is None:
                colours[i, link] = COLOUR_FREE
                continue
            row = rows[i]
            if closing.in_contact[row, k]:
                tolerance = ZERO_FORCE_FRACTION * closing.f10
                colours[i, link] = (
                    COLOUR_PUSHES if closing.forces[row, k] > tolerance else COLOUR_NEAR_ZERO
                )
                continue
            losses = [
                r for r in range(1, row + 1)
                if closing.in_contact[r - 1, k] and not closing.in_contact[r, k]
            ]  # fmt: skip
            ejected = bool(losses) and (link, losses[-1]) in closing.ejections
            colours[i, link] = COLOUR_PULLS if ejected else COLOUR_FREE
    return colours


def assert_frame_follows_the_core(panel, closings, params, t: int, start: str) -> None:
    panel.show_frame(t)
    expected = expected_link_colours(closings, params, t, start)
    for (i, link), want in expected.items():
        assert panel.nodes.colour_of(i, link) == want, (t, i, link)
    for i, closing in enumerate(closings):
        for k in range(len(CONTACT_LINKS)):
            marker = panel.nodes.markers[i][k]
            touching = closing is not None and bool(closing.in_contact[min(t, len(closing) - 1), k])
            assert marker.visible == touching, (t, i, k)
            if touching:
                row = min(t, len(closing) - 1)
                # viser skips a move within np.allclose of the last position (1e-5 of it, in
                # m): about 1e-3 mm here
                np.testing.assert_allclose(
                    scene_to_mm(marker.position), closing.contact_points[row, k], atol=2e-3
                )


# ------------------------------------------------------------------------------ the settings
def test_the_grasp_settings_go_through_json_and_back() -> None:
    box = trimesh.creation.box(extents=(20.0, 30.0, 10.0))
    mesh = MeshData("box.stl", box.vertices, box.faces)
    variants = [
        case_settings("sphere"),
        case_settings("cylinder"),
        with_object(case_settings("ejection"), kind="box", box_half_extents_mm=(5, 6, 7)),
        GraspSettings(
            object=GraspObjectSpec(kind="mesh", mesh=mesh, mesh_unit="cm", centre_mm=(1, 2, 90)),
            start="neutral",
            f10=2.5,
            mu=0.3,
            steps=50,
        ),
    ]
    for settings in variants:
        again = GraspSettings.from_dict(json.loads(json.dumps(settings.to_dict())))
        assert again == settings
    assert again.object.mesh.digest == mesh.digest
    np.testing.assert_array_equal(again.object.mesh.faces, box.faces)
    # each documented case is its core case
    for name, case in GRASP_CASES.items():
        settings = case_settings(name)
        assert (settings.start, settings.f10, settings.case) == (case.start, case.f10, name)
        probe = np.array([[0.0, 0.0, 60.0], [-17.0, 5.0, 100.0], [10.0, -3.0, 80.0]])
        np.testing.assert_allclose(
            settings.object.core.signed_distance(probe), case.obj.signed_distance(probe)
        )
    with pytest.raises(ValueError, match="unknown grasp setting"):
        GraspSettings.from_dict({"version": 1, "speed": 3})
    with pytest.raises(ValueError, match="version"):
        GraspSettings.from_dict({"version": 99})
    with pytest.raises(ValueError, match="steps must lie in"):
        GraspSettings(steps=5)
    with pytest.raises(ValueError, match="f10 must be > 0"):
        GraspSettings(f10=0.0)
    with pytest.raises(ValueError, match="no mesh was uploaded"):
        GraspObjectSpec(kind="mesh")


def test_the_cases_set_the_object_the_start_and_f10(page) -> None:
    app = page.app
    panel = page.grasp_panel
    for name, case in GRASP_CASES.items():
        click(panel.cases, name)
        settings = app.state.grasp.settings
        assert (settings.start, settings.f10, settings.case) == (case.start, case.f10, name)
        spec = settings.object
        np.testing.assert_allclose(spec.centre_mm, case.obj.centre)
        # the shared scene draws it there, translucent, in the legend's colour
        node = app.grasp_scene.node
        np.testing.assert_allclose(scene_to_mm(node.position), case.obj.centre, atol=1e-9)
        assert tuple(node.color) == COLOUR_OBJECT and node.opacity < 1.0
        assert panel.position["z"].value == f"{case.obj.centre[2]:g}"
        assert panel.start.value == case.start
    assert css(COLOUR_FREE) in LEGEND_HTML and css(COLOUR_OBJECT) in LEGEND_HTML


# ------------------------------------------------------------------------------ the closing
def test_a_closing_runs_in_the_worker_with_progress_and_enters_the_state(page) -> None:
    app = page.app
    panel = page.grasp_panel
    click(panel.cases, "sphere")
    seen: list[tuple[str, bool, int, int]] = []
    original = app.grasp_progress

    def spy(job, done, total):
        free = app.state._lock.acquire(blocking=False)  # the review state's lock is not held
        if free:
            app.state._lock.release()
        seen.append((threading.current_thread().name, free, done, total))
        original(job, done, total)
        seen.append(("panel", panel.progress.visible, int(panel.progress.value), total))

    app.grasp_progress = spy  # type: ignore[method-assign]
    try:
        click(panel.close_hand)
        assert app.state.grasp.result is None  # the click returned before the closing ended
        assert app.grasps.wait_idle(120.0)
    finally:
        app.grasp_progress = original  # type: ignore[method-assign]
    worker = [s for s in seen if s[0] != "panel"]
    assert worker and {name for name, *_ in worker} == {"fingerviz-grasp"}
    assert all(free for _, free, _, _ in worker)
    assert worker[0][2] == 0 and worker[-1][2] == worker[-1][3]  # from 0 to the total
    assert all(visible for name, visible, *_ in seen if name == "panel")
    assert not panel.progress.visible and not panel.cancel.visible  # hidden once done
    result = app.state.grasp.result
    assert result is not None and result.fingers == (0, 1, 2)
    # the closing is the core's on the case
    core = grasp_case("sphere").close()
    for mine, theirs in zip(result.grasp.fingers, core.fingers, strict=True):
        np.testing.assert_array_equal(mine.q, theirs.q)
        np.testing.assert_array_equal(mine.forces, theirs.forces)
    assert result.grasp.epsilon == core.epsilon and result.grasp.held
    assert "closed in" in panel.status.content
    # the requester's page plays it from frame 0; the scene shows the closing, not the posed hand
    assert panel.result is result and panel.playing
    assert panel.nodes.root.visible and not page._shadows["/hand/finger_1"].visible
    panel.stop_playing()


@pytest.mark.parametrize("name", ["sphere", "ejection", "cylinder"])
def test_the_playback_colours_the_links_as_the_closing_says(page, name: str) -> None:
    panel = page.grasp_panel
    click(panel.cases, name)
    result = close_and_wait(page)
    case = grasp_case(name)
    core = case.close()
    closings = core.fingers
    count = max(len(c) for c in closings)
    assert panel.timeline.max == count - 1
    for t in range(count):
        assert_frame_follows_the_core(panel, closings, HAND, t, case.start)
    # the documented outcome, on screen at the final frame
    last = count - 1
    panel.show_frame(last)
    for i, order in enumerate(case.order):
        for link in order:
            if link not in case.ejections[i]:
                assert panel.nodes.colour_of(i, link) == COLOUR_PUSHES, (i, link)
        for link in case.ejections[i]:
            assert panel.nodes.colour_of(i, link) == COLOUR_PULLS, (i, link)
    # the table shows the core's forces, order, ejections, wrench, epsilon and held
    table = panel.table.content
    for closing in closings:
        for k in np.flatnonzero(closing.in_contact[-1]):
            assert f"{closing.forces[-1, k]:.3f} N" in table
    assert f"ε = {core.epsilon:.4g}" in table and "<b>held</b>" in table
    assert f"{core.net_wrench[0]:+.3f}".replace("-", "−") in table
    for closing in closings:
        for link, row in closing.ejections:
            assert f"{link.replace('_', ' ')} (frame {row})" in table
    assert result.frames.count == count


def test_one_finger_closes_alone_and_the_others_stay_at_the_start(page) -> None:
    panel = page.grasp_panel
    click(panel.cases, "ejection")
    result = close_and_wait(page, (0,))
    case = grasp_case("ejection")
    core = close_finger(case.obj, 0, f10=case.f10, start=case.start)
    np.testing.assert_array_equal(result.closings[0].q, core.q)
    assert result.closings[1] is None and result.grasp is None
    closings = (core, None, None)
    for t in range(len(core)):
        assert_frame_follows_the_core(panel, closings, HAND, t, case.start)
    panel.show_frame(len(core) - 1)
    assert panel.nodes.colour_of(0, "intermediate") == COLOUR_PULLS  # the paper's ejection
    assert "close the hand for the net wrench" in panel.table.content


def test_interfering_frames_are_magenta_with_the_pair_named(page) -> None:
    """The sphere case at f10 = 1 N: fingers 2 and 3 wrap further and their distal phalanges
    cross above the ball (README); those frames are flagged as a pose is (issue 10)."""
    app = page.app
    panel = page.grasp_panel
    click(panel.cases, "sphere")
    type_text(panel.f10, "1")
    press_enter(panel.settings_form)
    assert app.state.grasp.settings.f10 == 1.0
    close_and_wait(page)
    core = close_hand(GRASP_CASES["sphere"].obj, f10=1.0, start="spherical")
    assert core.interference_frame > 0
    t = core.interference_frame
    check = hand_interference(core.postures[t], HAND)
    assert_frame_follows_the_core(panel, core.fingers, HAND, t, "spherical")
    flagged = [i for i in range(3) if str(check.finger_status[i]) == "interference"]
    assert flagged
    assert COLOUR_INTERFERENCE in {panel.nodes.colour_of(i, "distal") for i in flagged}
    assert check.pairs[0].description in panel.table.content
    assert "not held" in panel.table.content and "interference" in panel.table.content


def test_cancel_stops_a_closing_and_the_latest_request_wins(running_app) -> None:
    """A slow closing (a 1280-triangle ball) is cancelled from the page at its first progress
    report: it stops at the next step (no result); two pages see the progress. Then a request
    made while another runs replaces it."""
    app = running_app
    with PageClient(app.url, count=2):
        first, second = app.wait_for_sessions(2)
        ball = trimesh.creation.icosphere(subdivisions=3, radius=19.0)
        upload(first.grasp_panel, "ball.stl", stl_bytes(ball))
        assert app.state.grasp.settings.object.kind == "mesh"
        reports: list[tuple[int, int]] = []
        outcomes = []
        shown_on_both = []
        cancelled: list[int] = []
        progress, finished = app.grasp_progress, app.grasp_finished

        def spy_progress(job, done, total):
            progress(job, done, total)
            reports.append((done, total))
            shown_on_both.append((first.grasp_panel.progress.visible,
                                  second.grasp_panel.progress.visible))  # fmt: skip
            if done > 0 and not cancelled:
                cancelled.append(done)
                click(second.grasp_panel.cancel)  # the other person presses Cancel

        def spy_finished(outcome):
            outcomes.append(outcome)
            finished(outcome)

        app.grasp_progress = spy_progress  # type: ignore[method-assign]
        app.grasp_finished = spy_finished  # type: ignore[method-assign]
        app.grasps._listener = app  # the service calls the spies
        click(first.grasp_panel.close_hand)
        assert app.grasps.wait_idle(120.0)
        assert [o.cancelled for o in outcomes] == [True]
        assert app.state.grasp.result is None
        done, total = reports[-1]
        assert done == cancelled[0] < total  # it stopped at the next check: no step after
        assert shown_on_both and all(a and b for a, b in shown_on_both)
        assert "cancelled" in first.grasp_panel.status.content
        assert not first.grasp_panel.progress.visible and not second.grasp_panel.progress.visible
        # the latest request wins: the hand, then at once finger 2 (on the sphere case)
        click(first.grasp_panel.cases, "sphere")
        reports.clear()
        outcomes.clear()
        click(first.grasp_panel.close_hand)
        click(second.grasp_panel.close_finger, "2")
        assert app.grasps.wait_idle(120.0)
        finals = [o for o in outcomes if o.result is not None]
        assert len(finals) == 1 and finals[0].job.fingers == (1,)
        assert all(o.cancelled for o in outcomes if o is not finals[0])
        result = app.state.grasp.result
        assert result is not None and result.fingers == (1,)
        # a change of the settings drops a closing of the old ones
        outcomes.clear()
        click(first.grasp_panel.close_hand)
        click(second.grasp_panel.cases, "cylinder")
        assert app.grasps.wait_idle(120.0)
        assert app.state.grasp.result is None or app.state.grasp.result.settings.case == "cylinder"
        assert all(o.cancelled or o.result is not None for o in outcomes)


def test_each_person_scrubs_their_own_playback(running_app) -> None:
    app = running_app
    with PageClient(app.url, count=2):
        first, second = app.wait_for_sessions(2)
        click(first.grasp_panel.cases, "ejection")
        close_and_wait(first)
        second.grasp_panel.stop_playing()
        a, b = first.grasp_panel, second.grasp_panel
        last = app.state.grasp.result.frames.count - 1
        assert b.frame == last  # the other page shows the outcome
        a.timeline.value = 2  # the first person drags their timeline
        assert a.frame == 2 and b.frame == last
        assert b.timeline.value == last
        # the fingers stand where each one's frame says (the core's pose of that frame)
        result = app.state.grasp.result
        frames = np.asarray(result.frames.pose.link_frames)
        distal = LINK_NAMES.index("distal")
        for panel, t in ((a, 2), (b, last)):
            node = panel.nodes.links[0]["distal"]
            np.testing.assert_allclose(
                scene_to_mm(node.position), frames[t, 0, distal, :3, 3], atol=2e-3
            )
            np.testing.assert_allclose(
                vtf.SO3(np.asarray(node.wxyz)).as_matrix(), frames[t, 0, distal, :3, :3],
                atol=1e-6,
            )  # fmt: skip
        q = result.closings[0].q
        assert np.abs(q[2] - q[-1]).max() > 0.1  # two clearly different postures
        assert a.nodes.colour_of(0, "intermediate") != b.nodes.colour_of(0, "intermediate")
        # play / pause is per person too
        click(a.play)
        assert a.playing and not b.playing
        click(a.play)
        assert not a.playing
        # the person's display toggles apply to their playback hand
        first.set_toggle("show_transmission", False)
        assert not any(g.visible for g in a.nodes.transmission)
        assert all(g.visible for g in b.nodes.transmission)
        # hiding the closing is per person: the posed hand comes back for that person only
        a.show_box.value = False
        assert not a.nodes.root.visible and "/hand/finger_1" not in first._shadows
        assert b.nodes.root.visible and not second._shadows["/hand/finger_1"].visible


def test_posing_the_hand_shows_the_posed_hand_again(page) -> None:
    panel = page.grasp_panel
    click(panel.cases, "sphere")
    close_and_wait(page)
    assert panel.nodes.root.visible
    page.hand_panel.sliders["theta7"].value = 100.0
    assert not panel.show_box.value and not panel.nodes.root.visible
    assert "/hand/finger_1" not in page._shadows
    assert page.messages[-1][0] == "Showing the posed hand"


# ------------------------------------------------------------------------------ the object
def test_typed_placement_is_staged_and_applied_on_enter(page) -> None:
    app = page.app
    panel = page.grasp_panel
    click(panel.cases, "sphere")
    before = app.state.grasp
    type_text(panel.position["z"], "80")
    type_text(panel.sphere_radius, "15")
    assert app.state.grasp is before  # nothing while typing
    press_enter(panel.object_form)
    spec = app.state.grasp.settings.object
    assert spec.centre_mm == (0.0, 0.0, 80.0) and spec.sphere_radius_mm == 15.0
    assert app.state.grasp.settings.case == "custom"
    np.testing.assert_allclose(scene_to_mm(app.grasp_scene.node.position), (0, 0, 80), atol=1e-9)
    np.testing.assert_allclose(scene_to_mm(panel.gizmo.position), (0, 0, 80), atol=1e-9)
    # switching the kind keeps each kind's sizes
    panel.kind.value = "box"
    settle(app)
    assert app.state.grasp.settings.object.kind == "box"
    assert panel.half_extents["x"].visible and not panel.sphere_radius.visible
    panel.kind.value = "sphere"
    assert app.state.grasp.settings.object.sphere_radius_mm == 15.0


@pytest.mark.parametrize(
    "box, text, words",
    [
        ("z", "1e9", "centre z = 1e9 mm refused: centre z must lie in [-300, 300] mm"),
        ("z", "abc", "centre z = 'abc' is not a number"),
        ("z", "", "centre z: the box is empty"),
        ("radius", "-2", "radius = -2 mm refused: radius must lie in (0, 300] mm"),
    ],
)
def test_a_refused_placement_says_why_and_shows_the_value_in_use(page, box, text, words) -> None:
    app = page.app
    panel = page.grasp_panel
    before = app.state.grasp
    target = panel.sphere_radius if box == "radius" else panel.position[box]
    type_text(target, text)
    press_enter(panel.object_form)
    assert app.state.grasp is before
    assert words in page.messages[-1][1], page.messages
    assert target.value == ("19" if box == "radius" else "70")


def test_an_object_in_the_palm_or_a_finger_is_refused_with_the_cores_reason(page) -> None:
    app = page.app
    panel = page.grasp_panel
    before = app.state.grasp
    for centre in ((0.0, 0.0, 10.0), (20.0, 0.0, 60.0)):
        with pytest.raises(ValueError) as core:
            close_hand(Sphere(centre, 19.0), start="spherical", f10=0.2)
        for axis, value in zip("xyz", centre, strict=True):
            type_text(panel.position[axis], f"{value:g}")
        press_enter(panel.object_form)
        assert app.state.grasp is before
        told = page.messages[-1][1]
        assert str(core.value) in told, (told, str(core.value))
        assert " mm" in told
        assert panel.position["z"].value == "70"
    assert "intersects the palm" in page.messages[-2][1]
    assert "intersects finger 2's crank 2" in page.messages[-1][1]
    # a start preset that puts a finger into the object is refused the same way: a small ball
    # clear of the neutral pose (where the fingers stand straight) but not of the spherical one
    panel.start.value = "neutral"
    press_enter(panel.settings_form)
    for axis, value in zip("xyz", (-10.0, -30.0, 60.0), strict=True):
        type_text(panel.position[axis], f"{value:g}")
    type_text(panel.sphere_radius, "8")
    press_enter(panel.object_form)
    assert app.state.grasp.settings.object.centre_mm == (-10.0, -30.0, 60.0)
    with pytest.raises(ValueError) as core:
        close_hand(Sphere((-10.0, -30.0, 60.0), 8.0), start="spherical", f10=0.2)
    panel.start.value = "spherical"
    press_enter(panel.settings_form)
    assert app.state.grasp.settings.start == "neutral"
    assert str(core.value) in page.messages[-1][1]
    assert "finger 3's crank 2" in page.messages[-1][1]
    assert panel.start.value == "neutral"


def test_the_gizmo_moves_the_object_and_a_refused_place_snaps_back(running_app) -> None:
    app = running_app
    with PageClient(app.url, count=2):
        first, second = app.wait_for_sessions(2)
        gizmo = first.grasp_panel.gizmo
        first.grasp_panel.gizmo_box.value = True  # the person ticks "Move it with a gizmo"
        assert gizmo.visible
        drag(gizmo, (0.0, 0.0, 75.0), "start")
        drag(gizmo, (0.0, 0.0, 80.0), "update")
        assert app.state.grasp.settings.object.centre_mm == (0.0, 0.0, 80.0)
        np.testing.assert_allclose(scene_to_mm(second.grasp_panel.gizmo.position), (0, 0, 80))
        assert second.grasp_panel.position["z"].value == "80"  # the other page follows
        count = len(first.messages)
        drag(gizmo, (0.0, 0.0, 10.0), "update")  # into the palm: not taken, nothing said yet
        assert app.state.grasp.settings.object.centre_mm == (0.0, 0.0, 80.0)
        assert len(first.messages) == count
        drag(gizmo, (0.0, 0.0, 10.0), "end")  # released there: told, and the gizmo goes back
        assert "intersects the palm" in first.messages[-1][1]
        np.testing.assert_allclose(scene_to_mm(gizmo.position), (0, 0, 80), atol=1e-9)
        assert second.messages == []
        # the gizmo is this person's (shown when they tick it), and so is hiding the object
        assert not second.grasp_panel.gizmo.visible
        second.grasp_panel.gizmo_box.value = True
        first.grasp_panel.gizmo_box.value = False
        assert second.grasp_panel.gizmo.visible and not gizmo.visible
        first.grasp_panel.object_box.value = False
        assert not first._shadows["/grasp/object"].visible
        assert "/grasp/object" not in second._shadows and app.grasp_scene.node.visible


# ------------------------------------------------------------------------------ uploads
def test_a_valid_stl_becomes_the_object(page) -> None:
    app = page.app
    panel = page.grasp_panel
    box = trimesh.creation.box(extents=(20.0, 20.0, 20.0))  # inside the sphere case's ball
    upload(panel, "cube.STL", stl_bytes(box))
    spec = app.state.grasp.settings.object
    assert spec.kind == "mesh" and spec.mesh.name == "cube.STL"
    assert spec.mesh.face_count == len(box.faces)
    probe = np.array([[0.0, 0.0, 70.0], [0.0, 0.0, 90.0], [12.0, 3.0, 70.0]])
    np.testing.assert_allclose(
        spec.core.signed_distance(probe), [-10.0, 10.0, 2.0], atol=1e-9
    )  # a 20 mm cube centred at the object's centre: its signed distance, by hand
    assert panel.kind.value == "uploaded mesh" and panel.unit.visible
    assert page.messages[-1][0] == "Mesh uploaded"
    # its unit: in cm it is a 200 mm cube, which swallows the fingers: refused, mm kept
    panel.unit.value = "cm"
    assert app.state.grasp.settings.object.mesh_unit == "mm"
    assert "the object intersects finger 1" in page.messages[-1][1]
    assert panel.unit.value == "mm"
    panel.unit.value = "inch"  # 508 mm: refused as well
    assert app.state.grasp.settings.object.mesh_unit == "mm"
    obj = trimesh.creation.icosphere(subdivisions=2, radius=15.0)
    upload(panel, "ball.obj", obj.export(file_type="obj").encode())
    assert app.state.grasp.settings.object.mesh.name == "ball.obj"


def test_a_mesh_that_is_not_closed_is_refused(page) -> None:
    app = page.app
    panel = page.grasp_panel
    before = app.state.grasp
    box = trimesh.creation.box(extents=(20.0, 20.0, 20.0))
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2], process=False)  # one side missing
    upload(panel, "open.stl", stl_bytes(open_box))
    assert app.state.grasp is before
    title, text = page.messages[-1]
    assert title == "Refused: the upload"
    assert "open.stl refused" in text and "not watertight" in text


def test_an_oversize_upload_is_refused(page) -> None:
    app = page.app
    panel = page.grasp_panel
    before = app.state.grasp
    upload(panel, "huge.stl", b"\0" * (MAX_UPLOAD_BYTES + 1))
    assert app.state.grasp is before
    assert "over the 5 MB limit" in page.messages[-1][1]
    many = trimesh.creation.icosphere(subdivisions=4, radius=19.0)  # 5120 triangles
    assert len(many.faces) > MAX_MESH_FACES
    upload(panel, "fine.stl", stl_bytes(many))
    assert app.state.grasp is before
    assert f"more than the {MAX_MESH_FACES}" in page.messages[-1][1]


@pytest.mark.parametrize("name", ["photo.png", "mesh.ply", "noextension"])
def test_an_upload_of_another_type_is_refused(page, name: str) -> None:
    app = page.app
    before = app.state.grasp
    box = trimesh.creation.box(extents=(20.0, 20.0, 20.0))
    upload(page.grasp_panel, name, stl_bytes(box))
    assert app.state.grasp is before
    assert "upload an STL or OBJ file" in page.messages[-1][1]
    with pytest.raises(ValueError, match=r"junk\.stl refused: the file holds no triangle mesh"):
        parse_upload("junk.stl", b"solid nothing here\n" + b"x" * 20)


def test_a_closing_refused_by_the_core_is_told_to_the_person_who_asked(running_app) -> None:
    """The worker's own refusal path: shared settings the core refuses (put into the state
    directly here, past the panel's check, as a hand changed under them could) are refused at
    close time with the core's reason, told to the requester only."""
    app = running_app
    with PageClient(app.url, count=2):
        first, second = app.wait_for_sessions(2)
        click(first.grasp_panel.cases, "sphere")
        settings = app.state.grasp.settings
        # build a settings object that intersects, bypassing the panel's check
        bad = with_object(settings, centre_mm=(0.0, 0.0, 10.0))
        app.state.grasp = type(app.state.grasp)(settings=bad)
        click(first.grasp_panel.close_hand)
        assert app.grasps.wait_idle(60.0)
        assert "intersects the palm" in first.messages[-1][1]
        assert first.messages[-1][0] == "Refused: close the hand"
        assert second.messages == []
        assert "refused" in second.grasp_panel.status.content


def test_a_result_for_another_design_is_not_shown(page) -> None:
    from app.state import redesign

    app = page.app
    panel = page.grasp_panel
    click(panel.cases, "sphere")
    close_and_wait(page)
    assert panel.result is not None
    app.state.set_design(redesign(app.state.hand.inputs.design, l3=36.0))
    settle(app)
    assert panel.result is None and not panel.nodes.root.visible
    assert "design changed" in panel.status.content
    assert "/hand/finger_1" not in page._shadows


def test_the_session_closes_its_playback(page) -> None:
    panel = page.grasp_panel
    click(panel.cases, "sphere")
    close_and_wait(page)
    panel.start_playing()
    assert panel.playing
    page.close()
    assert not panel.playing


def test_parse_upload_reads_in_memory() -> None:
    box = trimesh.creation.box(extents=(10.0, 20.0, 30.0))
    data = parse_upload("/some/dir/box.stl", stl_bytes(box))
    assert data.name == "box.stl" and data.face_count == 12
    volume = trimesh.Trimesh(data.vertices, data.faces).volume
    assert volume == pytest.approx(6000.0)
    buffer = io.BytesIO(stl_bytes(box))
    assert len(buffer.getvalue()) < MAX_UPLOAD_BYTES

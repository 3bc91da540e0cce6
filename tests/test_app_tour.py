"""The guided tour and the spherical drawing, in-process: each step sets its documented scene on
one person's own scene (viser's client-scoped nodes), nobody else's, and leaving restores it.

Numbers the steps quote are checked against :mod:`kinematics` computed here by another route
(central differences, the design's own fields), never against the tour's own output.
"""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest

from app.hand_meshes import (
    ARC_RADIUS_MM,
    SPHERICAL_ARCS,
    spherical_arc_meshes,
    spherical_axis_meshes,
)
from app.tour import EXPLODE_MM, SHARED_HIDDEN, STEPS, animation_views
from app.units import scene_to_mm
from kinematics.hand import HandParams
from kinematics.spherical_finger import (
    LINK_NAMES,
    POINT_NAMES,
    SphericalFingerParams,
    finger_geometry,
    home_configuration,
)
from tests.conftest import PageClient

DESIGN = SphericalFingerParams()
HOME = home_configuration(DESIGN)


def node(session, name: str):
    return session.scene.get_handle_by_name(name)


def assert_scene(session, expected: dict[str, bool]) -> None:
    for name, visible in expected.items():
        handle = node(session, name)
        assert handle is not None, f"{name} is not on the person's scene"
        assert bool(handle.visible) == visible, f"{name}: visible {handle.visible}, not {visible}"


def untouched(session) -> None:
    """Nothing of the tour on this person's scene, and the shared hand not shadowed (but by
    the person's own display toggles)."""
    assert node(session, "/tour") is None
    for name in SHARED_HIDDEN:
        if name in session._shadows:  # a display toggle of theirs
            continue
        assert node(session, name) is None, f"{name} is shadowed for {session.who()}"


def test_every_step_sets_its_scene_for_one_person_and_leaving_restores_it(running_app):
    with PageClient(running_app.url, 2) as pages:
        guide, other = running_app.wait_for_sessions(2)
        guide.set_toggle("show_transmission", False)  # a view option of the guide's own
        guide.select("1")  # the fingertip gizmo shows
        assert guide.gizmo.visible
        camera = guide.client.camera
        before = (camera.position.copy(), camera.look_at.copy())
        shadows_before = sorted(guide._shadows)
        assert shadows_before == [f"/hand/finger_{i}/transmission" for i in (1, 2, 3)]
        other_camera = other.client.camera.position.copy()
        for index, step in enumerate(STEPS):
            guide.tour.go(index)
            assert guide.tour.step is step
            assert_scene(guide, step.scene())
            assert not guide.gizmo.visible  # the tour's scene only
            assert guide.tour.heading.content == (
                f"**Step {index + 1} of {len(STEPS)}: {step.title}**"
            )
            untouched(other)
            np.testing.assert_array_equal(other.client.camera.position, other_camera)
        guide.tour.end()
        untouched(guide)
        assert sorted(guide._shadows) == shadows_before  # the toggles as they were
        assert all(not guide._shadows[name].visible for name in shadows_before)
        assert guide.gizmo.visible
        np.testing.assert_allclose(guide.client.camera.position, before[0], atol=1e-12)
        np.testing.assert_allclose(guide.client.camera.look_at, before[1], atol=1e-12)
        assert guide.tour.start.visible and not guide.tour.leave.visible
        pages.settle()


def test_back_and_next_walk_the_steps(page) -> None:
    from tests.test_review import click

    tour = page.tour
    click(tour.start)
    assert tour.step_index == 0 and tuple(tour.navigate.options) == ("Next",)
    click(tour.navigate, "Next")
    click(tour.navigate, "Next")
    assert tour.step_index == 2 and tuple(tour.navigate.options) == ("Back", "Next")
    click(tour.navigate, "Back")
    assert tour.step_index == 1
    for _ in range(len(STEPS) + 2):
        click(tour.navigate, "Next")
    assert tour.step_index == len(STEPS) - 1 and tuple(tour.navigate.options) == ("Back",)
    click(tour.leave)
    assert not tour.active
    untouched(page)


def test_a_toggle_changed_during_the_tour_applies_when_it_ends(page) -> None:
    page.tour.go(0)
    page.set_toggle("show_arrows", False)
    assert_scene(page, STEPS[0].scene())  # the tour's scene is left as the step wants it
    page.tour.end()
    for i in (1, 2, 3):
        assert not node(page, f"/hand/finger_{i}/arrows").visible


def _link_pose(session, link: str) -> np.ndarray:
    handle = node(session, f"/tour/hand/finger_1/links/{link}")
    return np.concatenate([handle.position, handle.wxyz])


@pytest.mark.parametrize(
    ("key", "link", "joint"),
    [("theta2", "coupler", 1), ("four_bars", "distal", 3), ("ejection", "intermediate", 2),
     ("actuator", "proximal", 0)],
)  # fmt: skip
def test_an_animated_step_plays_on_the_persons_scene(page, key, link, joint) -> None:
    index = [s.key for s in STEPS].index(key)
    page.tour.go(index)
    seen = []
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(seen) < 6:
        pose = _link_pose(page, link)
        if not seen or not np.allclose(pose, seen[-1]):
            seen.append(pose)
        time.sleep(0.05)
    assert len(seen) >= 6, f"{link} did not move during the {key} step"
    views, _ = animation_views(page.app.state.hand.inputs.params, STEPS[index].animation)
    swept = np.array([v.inputs.q_array[0, joint] for v in views])
    assert swept.max() - swept.min() > math.radians(20.0)  # the joint the step is about
    page.tour.end()
    untouched(page)


def test_the_closing_step_draws_the_object_and_the_contacts(page) -> None:
    index = [s.key for s in STEPS].index("closing")
    page.tour.go(index)
    deadline = time.monotonic() + 60
    while node(page, "/tour/step/closing/object") is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert node(page, "/tour/step/closing/object") is not None
    _, frames = animation_views(page.app.state.hand.inputs.params, "cylinder")
    assert frames is not None and frames.in_contact[-1].any()
    # the step's words quote the closing: the planes of fingers 2 and 3 turn
    turn = np.degrees(frames.postures[-1, 1:, 1] - frames.postures[0, 1:, 1])
    deadline = time.monotonic() + 30
    while "turn by" not in page.tour.body.content and time.monotonic() < deadline:
        time.sleep(0.05)
    assert f"{turn[0]:+.1f}°" in page.tour.body.content
    assert abs(turn[0]) > 5.0 and abs(turn[1]) > 5.0  # shape adaptation: the planes turned
    page.tour.end()
    untouched(page)


def test_the_words_quote_the_design_in_use(page) -> None:
    page.app.state.set_design(SphericalFingerParams.table_1(alpha=math.radians(80.0), l2=44.0))
    design = page.app.state.hand.inputs.design
    page.tour.go(0)
    radius = design.l1 / (2.0 * math.sin(design.alpha / 2.0))
    assert f"**{radius:.1f} mm**" in page.tour.body.content
    page.tour.go(1)
    assert "α = 80°" in page.tour.body.content
    page.tour.go(len(STEPS) - 1)
    # rho by central differences of the rocker angle psi5 (another route than the tour's)
    q = home_configuration(design)
    h = 1e-6

    def psi5(dq):
        return float(finger_geometry(q + dq, design).passive_angles["psi5"])

    e6, e7 = np.eye(4)[2] * h, np.eye(4)[3] * h
    rho = (psi5(e7) - psi5(-e7)) / (psi5(e6) - psi5(-e6))
    bound = design.k4 / (design.k4 + design.l2)
    text = page.tour.body.content
    assert f"**{bound:.3f}**" in text
    quoted = float(re.search(r"ρ = \*\*([0-9.]+)\*\*", text).group(1))
    assert quoted == pytest.approx(rho, abs=1e-4)
    page.tour.end()


def test_the_exploded_view_pulls_each_link_away_from_c(page) -> None:
    page.tour.go(1)
    view = page.app.state.hand
    points = dict(zip(POINT_NAMES, finger_geometry(HOME, DESIGN).points, strict=True))
    for link in SPHERICAL_ARCS:
        mesh = node(page, f"/tour/step/exploded/{link}")
        label = node(page, f"/tour/step/exploded/{link}_name")
        assert mesh is not None and mesh.visible and label is not None
        vertices = scene_to_mm(np.asarray(mesh.vertices))
        # the exploded arc: the radius of the sphere about (finger 1's) C, pushed out
        c = view.pose.points[0, POINT_NAMES.index("C")]
        distances = np.linalg.norm(vertices - c, axis=1)
        radius = np.linalg.norm(points["O2"] - points["C"])
        assert distances.max() > radius + 0.5 * EXPLODE_MM
    assert "α = 85°" in node(page, "/tour/step/exploded/crank_1_name").text
    assert "η = 40°" in node(page, "/tour/step/exploded/coupler_name").text
    page.tour.end()


def test_the_spherical_links_are_drawn_as_arcs_about_c() -> None:
    """Every vertex of a spherical link's arc lies within the tube's radius of the sphere of
    radius R about C, in the link's own frame; the arc's ends are its two joints."""
    home = finger_geometry(HOME, DESIGN)
    points = dict(zip(POINT_NAMES, home.points, strict=True))
    radius = np.linalg.norm(points["O2"] - points["C"])
    for link, mesh in spherical_arc_meshes(home).items():
        frame = home.link_frames[LINK_NAMES.index(link)]
        world = (frame[:3, :3] @ mesh.vertices.T).T + frame[:3, 3]
        distance = np.linalg.norm(world - points["C"], axis=1)
        assert np.all(np.abs(distance - radius) <= ARC_RADIUS_MM + 1e-6), link
        a, b = SPHERICAL_ARCS[link]
        for joint in (a, b):  # the tube passes through both joints
            assert np.min(np.linalg.norm(world - points[joint], axis=1)) <= ARC_RADIUS_MM + 1e-6
        # an arc, not the chord: its middle stands off the chord by the sagitta
        chord_mid = 0.5 * (points[a] + points[b])
        half = 0.5 * math.acos(np.dot(points[a] - points["C"], points[b] - points["C"]) / radius**2)
        sagitta = radius * (1.0 - math.cos(half))
        assert np.max(np.linalg.norm(world - chord_mid, axis=1)) >= sagitta
    axes = spherical_axis_meshes(home)
    frame = home.link_frames[LINK_NAMES.index("proximal")]
    world = (frame[:3, :3] @ axes["proximal"].vertices.T).T + frame[:3, 3]
    for joint in ("O2", "O5"):  # each axis runs through C and beyond its joint
        direction = (points[joint] - points["C"]) / radius
        along = (world - points["C"]) @ direction
        off = np.linalg.norm((world - points["C"]) - along[:, None] * direction, axis=1)
        on_axis = off < 1.5
        assert along[on_axis].max() > 1.2 * radius


def test_the_shared_scene_draws_the_arcs_under_the_links(page) -> None:
    for i in (1, 2, 3):
        for link in SPHERICAL_ARCS:
            assert (
                page.app.server.scene.get_handle_by_name(f"/hand/finger_{i}/links/{link}/arc")
                is not None
            )
        for link in ("proximal", "coupler"):
            assert (
                page.app.server.scene.get_handle_by_name(f"/hand/finger_{i}/overlay/axes_{link}")
                is not None
            )


def test_the_axes_follow_their_links_when_the_pose_changes(page) -> None:
    page.app.state.set_joint("theta2", -1.4, (0,))
    view = page.app.state.hand
    frames = view.pose.link_frames[0]
    for link in ("proximal", "coupler"):
        handle = page.app.server.scene.get_handle_by_name(f"/hand/finger_1/overlay/axes_{link}")
        expected = frames[LINK_NAMES.index(link)][:3, 3]
        np.testing.assert_allclose(scene_to_mm(handle.position), expected, atol=1e-9)


def test_the_tour_follows_a_new_design(page) -> None:
    page.tour.go(0)
    page.app.state.set_design(SphericalFingerParams.table_1(l1=66.0))
    page.tour.go(0)
    hand = page.tour.hand
    assert hand._params.finger.l1 == 66.0
    page.tour.end()
    assert HandParams().finger.l1 == 61.0


def test_the_tour_sets_the_grasp_playback_aside_and_leaving_puts_it_back(page) -> None:
    """A person playing a closing in the Grasp tab starts the tour: the playback pauses at
    its frame, its hand, the shared object and the gizmo leave their scene (and the tour's
    own hand is the only one); leaving puts the playback back at that frame, playing again,
    the posed hand's fingers shadowed again, the object shown."""
    from tests.test_app_hand import click

    panel = page.grasp_panel
    click(panel.cases, "ejection")
    click(panel.close_finger, "1")
    assert page.app.grasps.wait_idle(120.0)
    panel.stop_playing()
    result = page.app.state.grasp.result
    assert result is not None and result.frames.count > 6
    click(panel.gizmo_box, True)  # the person moves the object with a gizmo
    panel.show_frame(2)
    panel.start_playing()
    time.sleep(0.25)
    assert panel.playing
    fingers = [f"/hand/finger_{i}" for i in (1, 2, 3)]
    assert all(not page._shadows[name].visible for name in fingers)  # one hand on screen
    page.tour.go(0)
    assert not panel.playing
    paused = panel.frame
    assert not panel.nodes.root.visible and not panel.gizmo.visible
    assert not page._shadows["/grasp/object"].visible  # the shared object left the scene
    assert not any(name in page._shadows for name in fingers)
    page.tour.go(5)  # the closing step plays its own hand and object
    time.sleep(0.5)
    assert panel.frame == paused and not panel.playing and not panel.nodes.root.visible
    page.tour.end()
    assert panel.nodes.root.visible and panel.gizmo.visible
    assert "/grasp/object" not in page._shadows  # shown again, as its box says
    assert all(not page._shadows[name].visible for name in fingers)
    assert panel.playing and panel.frame >= paused
    deadline = time.monotonic() + 5
    while panel.frame == paused and time.monotonic() < deadline:
        time.sleep(0.05)
    assert panel.frame > paused  # it plays on from where it paused
    panel.stop_playing()


def test_the_closing_step_colours_its_links_as_the_grasp_panel_does(page) -> None:
    """The closing step plays the core's closing of the cylinder case (close_hand run here)
    in the Grasp tab's colours: at the final frame a link pushing on the rod is green, one
    that does not touch pale blue."""
    from app.colours import COLOUR_FREE, COLOUR_PUSHES, ZERO_FORCE_FRACTION
    from kinematics.grasp import GRASP_CASES, close_hand

    case = GRASP_CASES["cylinder"]
    core = close_hand(case.obj, HandParams(), f10=case.f10, start=case.start)
    index = [s.key for s in STEPS].index("closing")
    page.tour.go(index)
    _, frames = animation_views(page.app.state.hand.inputs.params, "cylinder")
    last = frames.count - 1
    hand = page.tour.hand
    deadline = time.monotonic() + 60
    while page.tour.frames_played < frames.count + 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    final = frames.colours(last)
    for i, closing in enumerate(core.fingers):
        np.testing.assert_array_equal(frames.postures[len(closing) - 1:, i], closing.q[-1:].repeat(
            frames.count - len(closing) + 1, axis=0))  # fmt: skip
        for k in range(4):
            band = ZERO_FORCE_FRACTION * case.f10  # within it: just touching
            touching = bool(closing.in_contact[-1, k]) and closing.forces[-1, k] > band
            want = COLOUR_PUSHES if touching else COLOUR_FREE
            if bool(closing.in_contact[-1, k]) and not touching:
                continue  # just touching: amber
            assert final[i][k] == want, (i, k, final[i][k])
    assert any(c == COLOUR_PUSHES for row in final for c in row)
    assert hand is not None
    page.tour.end()

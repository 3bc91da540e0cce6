"""The hand in the app, in-process: drive every GUI control from Python, check the scene follows.

Colours are checked against :func:`kinematics.spherical_finger.contact_forces` computed here,
independently of the app's own view.
"""

from __future__ import annotations

import math
import urllib.request

import numpy as np
import pytest
import viser
import viser.transforms as vtf

from app.colours import (
    COLOUR_NEAR_ZERO,
    COLOUR_PULLS,
    COLOUR_PUSHES,
    COLOUR_UNDEFINED,
    ZERO_FORCE_FRACTION,
)
from app.hand_meshes import FORCE_LINKS, TRANSMISSION_LINKS
from app.units import mm_to_scene, scene_to_mm
from kinematics.hand import HandParams, base_frames, grasp_configuration
from kinematics.spherical_finger import (
    LINK_NAMES,
    LINK_POINTS,
    POINT_NAMES,
    SphericalFingerParams,
    contact_forces,
    finger_geometry,
    home_configuration,
)

DESIGN = SphericalFingerParams()
HAND = HandParams()


def click(handle, value: str | None = None) -> None:
    """What a click in the page does: the handle's callbacks run with an event."""
    if value is not None:
        handle._impl.value = value
    for callback in list(handle._impl.update_cb):
        callback(viser.GuiEvent(client=None, client_id=None, target=handle))


def expected_colour(f: float, ok: bool, f10: float = 1.0) -> tuple[int, int, int]:
    if not ok:
        return COLOUR_UNDEFINED
    if abs(f) <= ZERO_FORCE_FRACTION * f10:
        return COLOUR_NEAR_ZERO
    return COLOUR_PUSHES if f > 0 else COLOUR_PULLS


def assert_colours_follow_the_core(app) -> None:
    """Each phalanx link and contact patch has the colour of the sign of its f_i."""
    inputs = app.state.hand.inputs
    for finger in range(3):
        forces = contact_forces(np.asarray(inputs.q[finger]), inputs.design, f10=inputs.f10)
        nodes = app.hand_scene.fingers[finger]
        for link, k in FORCE_LINKS.items():
            want = expected_colour(float(forces.f[k]), bool(forces.ok), inputs.f10)
            assert nodes.colour_of(link) == want, (finger, link, forces.f)
            assert tuple(nodes.patches[k].color) == want, (finger, k)


def link_world_mm(app, finger: int, link: str) -> np.ndarray:
    """(4, 4) mm: where the scene put a link, in the finger's base frame."""
    handle = app.hand_scene.fingers[finger].links[link]
    frame = np.eye(4)
    frame[:3, :3] = vtf.SO3(np.asarray(handle.wxyz)).as_matrix()
    frame[:3, 3] = scene_to_mm(handle.position)
    return frame


def test_default_hand_colours_and_links_follow_the_core(running_app) -> None:
    app = running_app
    inputs = app.state.hand.inputs
    np.testing.assert_allclose(inputs.q_array, grasp_configuration("neutral", HAND), atol=0)
    assert_colours_follow_the_core(app)
    # At home f3 < 0 for Table 1 (see kinematics/README.md): the intermediate phalanx is red.
    assert app.hand_scene.fingers[0].colour_of("intermediate") == COLOUR_PULLS
    # Every link node sits at its frame from finger_geometry, and carries its points there.
    geometry = finger_geometry(np.asarray(inputs.q[0]), DESIGN)
    for index, link in enumerate(LINK_NAMES):
        if link in app.hand_scene.fingers[0].links:
            np.testing.assert_allclose(
                link_world_mm(app, 0, link), geometry.link_frames[index], atol=1e-9
            )
    # Fingers are placed at the documented base frames on the palm.
    for finger, frame in enumerate(base_frames(HAND)):
        node = app.hand_scene.fingers[finger].frame
        np.testing.assert_allclose(scene_to_mm(node.position), frame[:3, 3], atol=1e-9)


def test_link_meshes_reach_the_points_they_carry(running_app) -> None:
    """Meshes are drawn in link frames: at any pose a link's mesh covers its named points."""
    app = running_app
    q = home_configuration(DESIGN) + np.array([0.0, 0.3, 0.4, 0.3])
    app.state.set_hand(selected="1")
    for joint, value in zip(("theta2", "theta6", "theta7"), q[1:], strict=True):
        app.state.set_joint(joint, value)
    geometry = finger_geometry(q, DESIGN)
    points = dict(zip(POINT_NAMES, geometry.points, strict=True))
    for link in ("crank_1", "crank_2", "intermediate", "distal", "lever", "rssr_rod"):
        handle = app.hand_scene.fingers[0].links[link]
        frame = link_world_mm(app, 0, link)
        vertices = scene_to_mm(np.asarray(handle.vertices, dtype=float)) @ frame[:3, :3].T
        vertices += frame[:3, 3]
        for name in LINK_POINTS[link]:
            if name in ("C", "V1"):  # the sphere centre is carried but not drawn
                continue
            if name.startswith("S"):
                continue  # contacts lie mid-link, inside the capsule (no vertex there)
            distance = np.min(np.linalg.norm(vertices - points[name], axis=1))
            assert distance < 8.0, (link, name, distance)


def _sign_flip_theta2(finger_q: np.ndarray, force: int) -> tuple[float, float]:
    """Two theta2 values (rad) on either side of a sign change of f_force (others fixed)."""
    theta2s = np.radians(np.arange(-170.0, -10.0, 0.5))
    q = np.tile(finger_q, (theta2s.size, 1))
    q[:, 1] = theta2s
    result = contact_forces(q, DESIGN)
    f = np.where(result.ok, result.f[:, force], np.nan)
    sign = np.sign(f)
    for i in range(theta2s.size - 1):
        strong = min(abs(f[i]), abs(f[i + 1])) > 10 * ZERO_FORCE_FRACTION
        if sign[i] * sign[i + 1] < 0 and strong:
            return float(theta2s[i]), float(theta2s[i + 1])
    # Take the first flip whatever its size.
    flips = np.nonzero(sign[:-1] * sign[1:] < 0)[0]
    assert flips.size, "no sign change of f along theta2"
    i = int(flips[0])
    return float(theta2s[i]), float(theta2s[i + 1])


def test_moving_a_slider_flips_a_colour_where_the_force_changes_sign(running_app) -> None:
    app = running_app
    app.hand_panel.finger.value = "finger 2"
    assert app.state.hand.inputs.selected == "2"
    finger_q = np.asarray(app.state.hand.inputs.q[1])
    before, after = _sign_flip_theta2(finger_q, force=0)
    slider = app.hand_panel.sliders["theta2"]
    slider.value = round(math.degrees(before), 1)
    assert_colours_follow_the_core(app)
    colour_before = app.hand_scene.fingers[1].colour_of("crank_1")
    slider.value = round(math.degrees(after), 1)
    assert_colours_follow_the_core(app)
    colour_after = app.hand_scene.fingers[1].colour_of("crank_1")
    assert {colour_before, colour_after} == {COLOUR_PUSHES, COLOUR_PULLS}
    # Only finger 2 moved.
    q = app.state.hand.inputs.q_array
    np.testing.assert_allclose(q[1, 1], math.radians(slider.value), atol=1e-12)
    np.testing.assert_allclose(q[0], grasp_configuration("neutral", HAND)[0], atol=0)
    assert app.state.hand.inputs.preset == "custom"
    assert "finger 2" in app.hand_panel.forces.content


def test_sliders_with_all_fingers_move_every_finger(running_app) -> None:
    app = running_app
    app.hand_panel.sliders["theta6"].value = 150.0
    q = app.state.hand.inputs.q_array
    np.testing.assert_allclose(q[:, 2], math.radians(150.0), atol=1e-12)
    assert_colours_follow_the_core(app)
    for finger in range(3):
        geometry = finger_geometry(q[finger], DESIGN)
        np.testing.assert_allclose(
            link_world_mm(app, finger, "distal"), geometry.frame("distal"), atol=1e-9
        )


@pytest.mark.parametrize("grasp", ["cylindrical", "spherical", "neutral"])
def test_grasp_presets_set_the_documented_postures(running_app, grasp: str) -> None:
    app = running_app
    app.hand_panel.sliders["theta7"].value = 120.0  # start from somewhere else
    click(app.hand_panel.grasp, grasp)
    q = app.state.hand.inputs.q_array
    np.testing.assert_allclose(q, grasp_configuration(grasp, HAND), atol=0)
    assert app.state.hand.inputs.preset == grasp
    assert_colours_follow_the_core(app)
    # The sliders show finger 1's pose (all fingers selected).
    slider = app.hand_panel.sliders["theta2"]
    assert slider.value == pytest.approx(math.degrees(q[0, 1]), abs=0.051)


def test_reset_returns_every_finger_home(running_app) -> None:
    app = running_app
    click(app.hand_panel.grasp, "spherical")
    app.hand_panel.f10.value = 5.0
    click(app.hand_panel.reset)
    q = app.state.hand.inputs.q_array
    np.testing.assert_allclose(q, np.tile(home_configuration(DESIGN), (3, 1)), atol=0)
    assert app.state.hand.inputs.f10 == 1.0


def test_f10_scales_the_forces_not_the_colours(running_app) -> None:
    app = running_app
    before = np.array(app.state.hand.forces.f)
    colours = [list(c) for c in app.hand_scene.colours]
    app.hand_panel.f10.value = 7.5
    after = np.array(app.state.hand.forces.f)
    np.testing.assert_allclose(after, 7.5 * before, rtol=1e-12)
    assert [list(c) for c in app.hand_scene.colours] == colours
    f1 = 7.5 * float(before[0, 0])
    assert f"{f1:+.4f} N" in app.hand_panel.forces.content


def test_a_design_change_rebuilds_the_meshes_and_the_map(running_app) -> None:
    app = running_app
    handle = app.hand_scene.fingers[0].links["intermediate"]
    old_vertices = np.array(handle.vertices)
    old_map = app.state.hand.design_data
    old_image = np.array(app.hand_panel.map_image.image)
    app.hand_panel.design["l2"].value = 50.0
    design = app.state.hand.inputs.design
    assert design.l2 == 50.0 and design.k3 == 25.0  # contact stays mid-link (Table 1)
    new_vertices = np.array(handle.vertices)
    extent = lambda v: float(np.ptp(scene_to_mm(v), axis=0).max())  # noqa: E731
    assert extent(new_vertices) == pytest.approx(extent(old_vertices) + 9.0, abs=1e-3)
    assert app.state.hand.design_data is not old_map
    assert not np.array_equal(np.array(app.hand_panel.map_image.image), old_image)
    assert_colours_follow_the_core(app)


def test_an_invalid_design_is_refused_and_the_last_valid_one_stays(running_app) -> None:
    app = running_app
    before = app.state.hand
    vertices = np.array(app.hand_scene.fingers[0].links["crank_1"].vertices)
    notifications: list[str] = []
    import app.errors as errors

    original = errors.notify_all

    def record(server, title, body, **kwargs):
        notifications.append(f"{title}: {body}")
        original(server, title, body, **kwargs)

    errors.notify_all = record
    try:
        app.hand_panel.design["alpha"].value = 150.0  # alpha + eta = 190 deg
    finally:
        errors.notify_all = original
    assert app.state.hand is before
    assert notifications and "alpha + eta must be < pi" in notifications[0]
    assert app.hand_panel.design["alpha"].value == pytest.approx(85.0)  # widget restored
    np.testing.assert_array_equal(app.hand_scene.fingers[0].links["crank_1"].vertices, vertices)
    # A length that makes a loop impossible is refused the same way, naming the loop.
    notifications.clear()
    errors.notify_all = record
    try:
        app.hand_panel.design["b2"].value = 200.0
    finally:
        errors.notify_all = original
    assert app.state.hand is before
    assert notifications and "b2" in notifications[0]


def test_singular_and_unassembled_poses_are_grey_and_finite(running_app) -> None:
    app = running_app
    app.state.set_hand(selected="3")
    app.state.set_joint("theta2", 0.0)  # the spherical 4R's change point
    forces = app.state.hand.forces
    assert str(forces.status[2]) != "ok"
    nodes = app.hand_scene.fingers[2]
    for link in FORCE_LINKS:
        assert nodes.colour_of(link) == COLOUR_UNDEFINED
    for handle in nodes.links.values():
        assert np.all(np.isfinite(handle.position)) and np.all(np.isfinite(handle.wxyz))
    assert np.all(np.isfinite(np.asarray(app.state.hand.forces.f)))
    assert "finger 3" in app.hand_panel.forces.content
    assert str(forces.status[2]) in app.hand_panel.forces.content


def test_fingertip_target_typed_and_dragged_solves_the_selected_finger(running_app) -> None:
    app = running_app
    app.hand_panel.finger.value = "finger 1"
    home = home_configuration(DESIGN)
    q_goal = home + np.array([0.0, 0.25, 0.5, 0.4])
    geometry = finger_geometry(q_goal, DESIGN)
    frame = base_frames(HAND)[0]
    tip = frame[:3, :3] @ geometry.fingertip + frame[:3, 3]
    app.hand_panel.target_x.value = float(tip[0])
    app.hand_panel.target_y.value = float(tip[1])
    app.hand_panel.target_z.value = float(tip[2])
    view = app.state.hand
    assert view.target is not None and view.target.ok, view.target
    solved = finger_geometry(view.inputs.q_array[0], DESIGN).fingertip
    np.testing.assert_allclose(view.inputs.target_mm, tip, atol=1e-12)
    np.testing.assert_allclose(frame[:3, :3] @ solved + frame[:3, 3], tip, atol=1e-6)
    assert app.hand_panel.sliders["theta6"].value == pytest.approx(
        math.degrees(view.inputs.q_array[0, 2]), abs=0.051
    )
    assert tuple(app.hand_scene.target_marker.color) == (40, 170, 80)
    # Drag the gizmo to an unreachable point (far above the palm).
    gizmo = app.hand_scene.gizmo
    gizmo.position = tuple(mm_to_scene([0.0, 0.0, 400.0]))
    for callback in list(gizmo._impl_aux.update_cb):
        callback(
            viser.TransformControlsEvent(client=None, client_id=None, target=gizmo, phase="update")
        )
    view = app.state.hand
    assert view.target is not None and not view.target.ok
    assert np.all(np.isfinite(view.inputs.q_array))
    assert tuple(app.hand_scene.target_marker.color) == (235, 120, 20)
    assert app.hand_scene.miss_line.visible
    assert "unreachable" in app.hand_panel.forces.content


def test_the_target_needs_one_finger_selected(running_app) -> None:
    app = running_app
    assert app.state.hand.inputs.selected == "all"
    assert not app.hand_scene.gizmo.visible
    assert app.hand_panel.target_x.disabled
    with pytest.raises(ValueError, match="select finger 1, 2 or 3"):
        app.state.set_hand_target((0.0, 0.0, 100.0))


def test_display_toggles(running_app) -> None:
    app = running_app
    app.hand_panel.show_transmission.value = False
    for link in TRANSMISSION_LINKS:
        assert not app.hand_scene.fingers[0].links[link].visible
    app.hand_panel.show_labels.value = True
    assert all(label.visible for label in app.hand_scene.fingers[0].labels)
    assert app.hand_scene.fingers[0].labels[2].text.startswith("f3 = -")
    app.hand_panel.show_arrows.value = False
    assert not app.hand_scene.fingers[0].arrows.visible
    app.hand_panel.show_spherical.value = False
    assert not app.hand_scene.fingers[0].spherical.visible


def test_map_choice_redraws_the_picture(running_app) -> None:
    app = running_app
    first = np.array(app.hand_panel.map_image.image)
    app.hand_panel.map_force.value = "f3"
    assert app.state.hand.inputs.map_force == 3
    assert not np.array_equal(np.array(app.hand_panel.map_image.image), first)


def test_a_raising_callback_is_reported_and_the_server_keeps_serving(running_app) -> None:
    app = running_app

    def broken(joint: str, value: float) -> None:
        raise RuntimeError("boom")

    original = app.state.set_joint
    app.state.set_joint = broken  # type: ignore[method-assign]
    try:
        app.hand_panel.sliders["theta7"].value = 100.0  # the callback raises; it is caught
    finally:
        app.state.set_joint = original  # type: ignore[method-assign]
    with urllib.request.urlopen(app.url, timeout=5.0) as reply:
        assert reply.status == 200
    app.hand_panel.sliders["theta7"].value = 110.0
    assert app.state.hand.inputs.q_array[0, 3] == pytest.approx(math.radians(110.0))


def test_coupled_compare_draws_a_ghost_and_steps_table_ii(running_app) -> None:
    from kinematics.coupled_finger import CoupledFingerParams, solve_ik_paper

    app = running_app
    panel = app.coupled_panel
    click(panel.table_ii)
    view = app.state.coupled
    assert view.inputs.target_mm == (-8.0, 0.0, 106.0)
    assert view.inputs.parameter_set == "table_ii" and view.inputs.solver == "paper"
    assert app.coupled_scene.ghost_visible
    paper = solve_ik_paper(np.array([-8.0, 0.0, 106.0]), CoupledFingerParams.table_ii())
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, paper.q[:3], atol=1e-12)
    np.testing.assert_allclose(app.coupled_scene.ghost_urdf.cfg, view.exact.q[:3], atol=1e-12)
    assert "113 iterations" in panel.readout.content and "ghost (exact)" in panel.readout.content
    for expected in (
        (-62.0, 0.0, 107.0),
        (-81.7, 0.0, 16.0),
        (-24.1, 0.0, 67.4),
        (-8.0, 0.0, 106.0),
    ):
        click(panel.table_ii)
        assert app.state.coupled.inputs.target_mm == expected
    panel.dphi.value = 0.02
    assert app.state.coupled.paper is not None and app.state.coupled.inputs.dphi == 0.02
    panel.compare.value = False
    assert not app.coupled_scene.ghost_visible


def test_coupled_workspace_toggle_shows_reachable_points(running_app) -> None:
    from kinematics.coupled_finger import CoupledFingerParams, solve_ik

    app = running_app
    cloud = app.coupled_scene.workspace
    assert not cloud.visible
    app.coupled_panel.show_workspace.value = True
    assert cloud.visible
    points_mm = scene_to_mm(np.asarray(cloud.points, dtype=float))
    assert points_mm.shape[0] > 1000
    # Every drawn point is a fingertip position the exact IK reaches within the limits, to the
    # precision viser draws point clouds with (half floats: ~0.03 mm at 0.1 m), which moves
    # points sampled on a limit slightly outside it.
    result = solve_ik(points_mm[:500], CoupledFingerParams())
    assert np.mean(result.ok) > 0.95
    np.testing.assert_array_less(result.tip_error, 0.1)
    app.coupled_panel.show_workspace.value = False
    assert not cloud.visible

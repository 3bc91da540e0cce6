"""The app in-process: drive the coupled finger's controls from Python, check scene and readout.

The app runs on a free loopback port with one connected page (fixture ``page``, a websocket
client: viser builds that person's panels); no browser is needed here.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import pytest
import viser

from app.coupled_scene import COLOUR_NOT_REACHED, COLOUR_REACHED, mm_to_scene
from app.state import COUPLED_PARAMETER_SET_LABELS, CoupledFingerInputs
from app.units import fixed
from kinematics.coupled_finger import (
    CoupledFingerParams,
    forward_kinematics,
    solve_ik,
    solve_ik_paper,
)
from tests.conftest import free_port, settle


def _urdf_tip_mm(app) -> np.ndarray:
    """Where the drawn URDF puts its fingertip frame, in mm (from yourdfpy's own transforms)."""
    transform = app.coupled_scene.urdf.get_transform("fingertip", "base_link")
    return transform[:3, 3] / 1e-3


def _type(box, text: str) -> None:
    """Key by key, as the page sends a text box's value."""
    box.value = ""
    for end in range(1, len(text) + 1):
        box.value = text[:end]
    settle()


def _type_target(page, target_mm) -> None:
    """What a user does in the panel: type x, y and z, then Enter."""
    panel = page.coupled_panel
    for box, value in zip((panel.target_x, panel.target_y, panel.target_z), target_mm, strict=True):
        _type(box, f"{float(value):g}")
    panel.target_form.submit()
    settle()


def _drag_gizmo(app, position_m) -> None:
    """What viser does when a browser drags the gizmo: move it, then fire its callbacks."""
    gizmo = app.coupled_scene.gizmo
    gizmo.position = tuple(position_m)
    event = viser.TransformControlsEvent(client=None, client_id=None, target=gizmo, phase="update")
    for callback in list(gizmo._impl_aux.update_cb):
        callback(event)
    settle(app)


def test_starts_on_the_default_target_with_the_exact_ik(page) -> None:
    app = page.app
    view = app.state.coupled
    assert view.inputs == CoupledFingerInputs()
    expected = solve_ik(np.array(view.inputs.target_mm), CoupledFingerParams())
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, expected.q[:3], atol=1e-12)
    np.testing.assert_allclose(_urdf_tip_mm(app), view.inputs.target_mm, atol=1e-9)


@pytest.mark.parametrize(
    "target_mm",
    [(-62.0, 0.0, 107.0), (-24.1, 0.0, 67.4), (30.0, 40.0, 100.0), (-20.0, -30.0, 90.0)],
)
def test_typed_target_moves_the_finger_and_the_readout(page, target_mm) -> None:
    app = page.app
    before = app.state.coupled
    panel = page.coupled_panel
    _type(panel.target_x, f"{target_mm[0]:g}")
    assert app.state.coupled is before  # nothing happens while typing
    _type_target(page, target_mm)
    expected = solve_ik(np.array(target_mm), CoupledFingerParams())
    view = app.state.coupled
    assert view.inputs.target_mm == pytest.approx(target_mm)
    assert bool(view.exact.ok) == bool(expected.ok)
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, expected.q[:3], atol=1e-12)
    if bool(expected.ok):
        np.testing.assert_allclose(_urdf_tip_mm(app), target_mm, atol=1e-9)
    readout = page.coupled_panel.readout.content
    for name, angle in zip(("q0", "q1", "q2", "q3"), expected.q, strict=True):
        assert f"{fixed(math.degrees(angle), 3)}°" in readout, (name, readout)
    assert "-0.000" not in readout
    np.testing.assert_allclose(app.coupled_scene.gizmo.position, mm_to_scene(target_mm), atol=1e-12)


def test_dragging_the_gizmo_updates_the_inputs_and_the_finger(page) -> None:
    app = page.app
    target_mm = np.array([-40.0, 10.0, 95.0])
    _drag_gizmo(app, mm_to_scene(target_mm))
    panel = page.coupled_panel
    typed = [float(box.value) for box in (panel.target_x, panel.target_y, panel.target_z)]
    np.testing.assert_allclose(typed, target_mm, atol=1e-3)
    expected = solve_ik(target_mm, CoupledFingerParams())
    assert bool(expected.ok)
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, expected.q[:3], atol=1e-9)
    np.testing.assert_allclose(_urdf_tip_mm(app), target_mm, atol=1e-6)
    assert tuple(app.coupled_scene.marker.color) == COLOUR_REACHED


@pytest.mark.parametrize(
    "target_mm, status",
    [
        ((0.0, 0.0, 290.0), "unreachable"),  # too far
        ((0.0, -80.0, 60.0), "outside_joint_limits"),  # behind the base: q0 = -90 deg
        ((5.0, 0.0, 10.0), "unreachable"),  # too close to the q1 axis
    ],
)
def test_unreachable_target_shows_the_nearest_pose_in_another_colour(
    page, target_mm, status
) -> None:
    app = page.app
    _type_target(page, target_mm)
    result = app.state.coupled.exact
    assert str(result.status) == status
    params = CoupledFingerParams()
    q = np.asarray(result.q)
    assert np.all(np.isfinite(q))
    assert np.all(q >= params.lower_limits - 1e-12) and np.all(q <= params.upper_limits + 1e-12)
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, q[:3], atol=1e-12)
    assert tuple(app.coupled_scene.marker.color) == COLOUR_NOT_REACHED
    assert app.coupled_scene.miss_line.visible
    tip = forward_kinematics(q, params)
    miss = np.asarray(app.coupled_scene.miss_line.points)[0]
    np.testing.assert_allclose(
        miss, np.stack([mm_to_scene(tip), mm_to_scene(target_mm)]), atol=1e-7
    )
    readout = page.coupled_panel.readout.content
    assert status.replace("_", " ") in readout
    assert f"{float(result.tip_error):.3g} mm" in readout
    # Back to a reachable target: the colour and the line go back.
    _type_target(page, (-8.0, 0.0, 106.0))
    assert tuple(app.coupled_scene.marker.color) == COLOUR_REACHED
    assert not app.coupled_scene.miss_line.visible


def test_parameter_set_and_paper_solver(page) -> None:
    app = page.app
    panel = page.coupled_panel
    panel.parameter_set.value = COUPLED_PARAMETER_SET_LABELS["table_ii"]
    panel.solver.value = "paper"
    _type_target(page, (-81.7, 0.0, 16.0))  # Table II, row 3
    view = app.state.coupled
    params = CoupledFingerParams.table_ii()
    assert view.inputs.params == params
    paper = solve_ik_paper(np.array([-81.7, 0.0, 16.0]), params)
    assert int(view.paper.iterations) == int(paper.iterations) == 126
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, paper.q[:3], atol=1e-12)
    assert "126 iterations" in panel.readout.content
    # The drawn URDF is the Table II one: its tip is where this parameter set's FK puts it.
    np.testing.assert_allclose(_urdf_tip_mm(app), forward_kinematics(paper.q, params), atol=1e-9)


@pytest.mark.parametrize(
    "text, words",
    [
        ("nan", "target x = nan refused: it must be a finite number"),
        ("1e308", "target x = 1e308 mm refused: target x must lie in [-300, 300] mm"),
        ("", "target x: the box is empty"),
    ],
)
def test_a_refused_target_is_explained_and_the_value_in_use_shown(page, text, words) -> None:
    app = page.app
    before = app.state.coupled
    panel = page.coupled_panel
    _type(panel.target_x, text)
    panel.target_form.submit()
    assert app.state.coupled is before
    assert words in page.messages[-1][1], page.messages
    assert float(panel.target_x.value) == before.inputs.target_mm[0]  # widget restored
    _type_target(page, (-62.0, 0.0, 107.0))
    assert app.state.coupled.inputs.target_mm == (-62.0, 0.0, 107.0)


def test_the_readout_says_each_result_on_its_own_line(page) -> None:
    click = page.coupled_panel.table_ii
    for callback in list(click._impl.update_cb):
        callback(viser.GuiEvent(client=None, client_id=None, target=click))
    settle(page.app)
    readout = page.coupled_panel.readout.content
    # Markdown joins lines without a hard break: every result line ends with one.
    results = readout.split("\n\n")[-1].split("  \n")
    assert any(line.startswith("tip error") for line in results)
    assert any(line.startswith("ghost (exact)") for line in results)
    assert any(line.startswith("paper's method: 113 iterations") for line in results)


def test_the_ghost_is_a_shell_around_the_finger(page) -> None:
    """The compared solver's pose is drawn inflated (no surface at the finger's own depth)."""
    from app.coupled_scene import GHOST_INFLATE_M

    page.coupled_panel.compare.value = True
    scene = page.app.coupled_scene
    assert scene.ghost_visible
    finger = scene._urdf_models["table_i"].scene.geometry
    ghost = scene._ghost_models["table_i"].scene.geometry
    for name, mesh in finger.items():
        offset = np.linalg.norm(ghost[name].vertices - mesh.vertices, axis=1)
        np.testing.assert_allclose(offset, GHOST_INFLATE_M, rtol=1e-9)


def test_cli_serves_on_loopback_and_warns_for_a_wider_bind() -> None:
    port = free_port()
    process = subprocess.Popen(
        [sys.executable, "-m", "app", "--host", "0.0.0.0", "--port", str(port), "--no-token"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 30.0
        import urllib.request

        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=1.0) as reply:
                    assert reply.status == 200
                    break
            except OSError:
                assert process.poll() is None, process.communicate()
                assert time.monotonic() < deadline, "the app did not serve within 30 s"
                time.sleep(0.2)
        # The page is served as soon as viser starts; the scene is complete once the app
        # prints its serving line.
        first_line = ""
        while "fingerviz serving at" not in first_line:  # viser prints its banner first
            line = process.stdout.readline()
            assert line, "the app exited before printing its serving line"
            first_line = line
    finally:
        process.send_signal(2)  # Ctrl-C
        try:
            out, err = process.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()  # not left running after the test
            process.communicate()
            raise AssertionError("Ctrl-C did not stop the app within 20 s") from None
    assert process.returncode == 0, err
    assert "WARNING: --no-token: serving 0.0.0.0" in err  # the token case: tests/test_gate.py
    assert f":{port}" in first_line + out


def _click(handle) -> None:
    for callback in list(handle._impl.update_cb):
        callback(viser.GuiEvent(client=None, client_id=None, target=handle))
    settle()


def test_coupled_compare_draws_a_ghost_and_steps_table_ii(page) -> None:
    app = page.app
    panel = page.coupled_panel
    _click(panel.table_ii)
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
        _click(panel.table_ii)
        assert app.state.coupled.inputs.target_mm == expected
    _type(panel.dphi, "0.02")
    panel.target_form.submit()
    assert app.state.coupled.paper is not None and app.state.coupled.inputs.dphi == 0.02
    panel.compare.value = False
    assert not app.coupled_scene.ghost_visible


def test_coupled_workspace_toggle_shows_reachable_points_for_this_person(page) -> None:
    page.coupled_panel.show_workspace.value = True
    cloud = page._workspace
    assert cloud is not None and cloud.visible
    points_mm = np.asarray(cloud.points, dtype=float) / 1e-3
    assert points_mm.shape[0] > 1000
    # Every drawn point is a fingertip position the exact IK reaches within the limits, to the
    # precision viser draws point clouds with (half floats: ~0.03 mm at 0.1 m), which moves
    # points sampled on a limit slightly outside it.
    result = solve_ik(points_mm[:500], CoupledFingerParams())
    assert np.mean(result.ok) > 0.95
    np.testing.assert_array_less(result.tip_error, 0.1)
    page.coupled_panel.show_workspace.value = False
    assert not cloud.visible

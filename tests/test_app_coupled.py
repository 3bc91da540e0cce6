"""The app in-process: drive the coupled finger's controls from Python, check scene and readout.

The app runs on a free loopback port (fixture ``running_app``); no browser is needed here.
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
from kinematics.coupled_finger import (
    CoupledFingerParams,
    forward_kinematics,
    solve_ik,
    solve_ik_paper,
)
from tests.conftest import free_port


def _urdf_tip_mm(app) -> np.ndarray:
    """Where the drawn URDF puts its fingertip frame, in mm (from yourdfpy's own transforms)."""
    transform = app.coupled_scene.urdf.get_transform("fingertip", "base_link")
    return transform[:3, 3] / 1e-3


def _type_target(app, target_mm) -> None:
    """What a user does in the panel: type x, y and z (each fires its callback)."""
    panel = app.coupled_panel
    panel.target_x.value = float(target_mm[0])
    panel.target_y.value = float(target_mm[1])
    panel.target_z.value = float(target_mm[2])


def _drag_gizmo(app, position_m) -> None:
    """What viser does when a browser drags the gizmo: move it, then fire its callbacks."""
    gizmo = app.coupled_scene.gizmo
    gizmo.position = tuple(position_m)
    event = viser.TransformControlsEvent(client=None, client_id=None, target=gizmo, phase="update")
    for callback in list(gizmo._impl_aux.update_cb):
        callback(event)


def test_starts_on_the_default_target_with_the_exact_ik(running_app) -> None:
    app = running_app
    view = app.state.coupled
    assert view.inputs == CoupledFingerInputs()
    expected = solve_ik(np.array(view.inputs.target_mm), CoupledFingerParams())
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, expected.q[:3], atol=1e-12)
    np.testing.assert_allclose(_urdf_tip_mm(app), view.inputs.target_mm, atol=1e-9)


@pytest.mark.parametrize(
    "target_mm",
    [(-62.0, 0.0, 107.0), (-24.1, 0.0, 67.4), (30.0, 40.0, 100.0), (-20.0, -30.0, 90.0)],
)
def test_typed_target_moves_the_finger_and_the_readout(running_app, target_mm) -> None:
    app = running_app
    _type_target(app, target_mm)
    expected = solve_ik(np.array(target_mm), CoupledFingerParams())
    view = app.state.coupled
    assert view.inputs.target_mm == pytest.approx(target_mm)
    assert bool(view.exact.ok) == bool(expected.ok)
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, expected.q[:3], atol=1e-12)
    if bool(expected.ok):
        np.testing.assert_allclose(_urdf_tip_mm(app), target_mm, atol=1e-9)
    readout = app.coupled_panel.readout.content
    for name, angle in zip(("q0", "q1", "q2", "q3"), expected.q, strict=True):
        assert f"{math.degrees(angle):8.3f}°" in readout, (name, readout)
    np.testing.assert_allclose(app.coupled_scene.gizmo.position, mm_to_scene(target_mm), atol=1e-12)


def test_dragging_the_gizmo_updates_the_inputs_and_the_finger(running_app) -> None:
    app = running_app
    target_mm = np.array([-40.0, 10.0, 95.0])
    _drag_gizmo(app, mm_to_scene(target_mm))
    panel = app.coupled_panel
    typed = (panel.target_x.value, panel.target_y.value, panel.target_z.value)
    np.testing.assert_allclose(typed, target_mm, atol=1e-3)
    expected = solve_ik(target_mm, CoupledFingerParams())
    assert bool(expected.ok)
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, expected.q[:3], atol=1e-9)
    np.testing.assert_allclose(_urdf_tip_mm(app), target_mm, atol=1e-6)
    assert tuple(app.coupled_scene.marker.color) == COLOUR_REACHED


@pytest.mark.parametrize(
    "target_mm, status",
    [
        ((0.0, 0.0, 400.0), "unreachable"),  # too far
        ((0.0, -80.0, 60.0), "outside_joint_limits"),  # behind the base: q0 = -90 deg
        ((5.0, 0.0, 10.0), "unreachable"),  # too close to the q1 axis
    ],
)
def test_unreachable_target_shows_the_nearest_pose_in_another_colour(
    running_app, target_mm, status
) -> None:
    app = running_app
    _type_target(app, target_mm)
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
    readout = app.coupled_panel.readout.content
    assert status.replace("_", " ") in readout
    assert f"{float(result.tip_error):.3g} mm" in readout
    # Back to a reachable target: the colour and the line go back.
    _type_target(app, (-8.0, 0.0, 106.0))
    assert tuple(app.coupled_scene.marker.color) == COLOUR_REACHED
    assert not app.coupled_scene.miss_line.visible


def test_parameter_set_and_paper_solver(running_app) -> None:
    app = running_app
    panel = app.coupled_panel
    panel.parameter_set.value = COUPLED_PARAMETER_SET_LABELS["table_ii"]
    panel.solver.value = "paper"
    _type_target(app, (-81.7, 0.0, 16.0))  # Table II, row 3
    view = app.state.coupled
    params = CoupledFingerParams.table_ii()
    assert view.inputs.params == params
    paper = solve_ik_paper(np.array([-81.7, 0.0, 16.0]), params)
    assert int(view.paper.iterations) == int(paper.iterations) == 126
    np.testing.assert_allclose(app.coupled_scene.urdf.cfg, paper.q[:3], atol=1e-12)
    assert "126 iterations" in panel.readout.content
    # The drawn URDF is the Table II one: its tip is where this parameter set's FK puts it.
    np.testing.assert_allclose(_urdf_tip_mm(app), forward_kinematics(paper.q, params), atol=1e-9)


def test_a_failing_callback_is_reported_and_the_server_keeps_serving(running_app) -> None:
    app = running_app
    before = app.state.coupled
    # Not a number a user can type: the state refuses it, the guarded callback reports it.
    app.coupled_panel.target_x.value = float("nan")
    assert app.state.coupled is before
    assert app.coupled_panel.target_x.value == before.inputs.target_mm[0]  # widget restored
    _type_target(app, (-62.0, 0.0, 107.0))
    assert app.state.coupled.inputs.target_mm == (-62.0, 0.0, 107.0)


def test_cli_serves_on_loopback_and_warns_for_a_wider_bind() -> None:
    port = free_port()
    process = subprocess.Popen(
        [sys.executable, "-m", "app", "--host", "0.0.0.0", "--port", str(port)],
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
        out, err = process.communicate(timeout=20)
    assert process.returncode == 0, err
    assert "WARNING: binding to 0.0.0.0" in err
    assert f":{port}" in first_line + out

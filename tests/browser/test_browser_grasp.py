"""The Grasp panel in a real browser (headless Chromium + Playwright, SwiftShader WebGL), driven
as a person does: clicking the tab, a case and "Close the hand", typing into the timeline's box,
uploading a file, two pages at once.

A node's colour on screen is the median colour of the pixels that change when it is hidden
(:func:`tests.browser.test_browser_hand.median_colour`). Expected contacts come from
:mod:`kinematics` computed in the test.
"""

from __future__ import annotations

import re
import time

import numpy as np
import trimesh

from kinematics.grasp import grasp_case
from kinematics.link_shapes import CONTACT_LINKS
from tests.browser.pixels import wait_until
from tests.browser.test_browser_hand import median_colour, open_page, slider_box, type_into


def open_grasp_tab(app, browser):
    page = open_page(app, browser)
    page.get_by_role("tab", name="Grasp").click()
    page.get_by_role("button", name="Close the hand").wait_for(timeout=10_000)
    page.wait_for_timeout(300)
    return page


def session_of(app, before: set[int]):
    """The session of the page opened since ``before`` (the ids connected then)."""
    sessions = [s for s in app.session_list() if s.id not in before]
    assert len(sessions) == 1
    return sessions[0]


def is_green(rgb) -> bool:
    r, g, b = rgb
    return g > r + 30 and g > b + 30


def is_sky(rgb) -> bool:  # the "not touching" colour (150, 205, 240), lit
    r, g, b = rgb
    return b > r + 25 and g > r + 15


def test_closing_the_hand_on_the_sphere_case_shows_green_contacts(running_app, browser) -> None:
    app = running_app
    page = open_grasp_tab(app, browser)
    try:
        session = session_of(app, set())
        page.get_by_role("button", name="sphere", exact=True).click()
        wait_until(page, lambda: app.state.grasp.settings.case == "sphere", what="the case")
        clicked = time.perf_counter()
        page.get_by_role("button", name="Close the hand").click()
        page.get_by_text(re.compile(r"the hand closed in [\d.]+ s")).first.wait_for(timeout=60_000)
        shown = time.perf_counter()
        core = grasp_case("sphere").close()
        last = max(len(c) for c in core.fingers) - 1
        page.get_by_text(f"frame {last} of {last}").first.wait_for(timeout=60_000)
        played = time.perf_counter()
        print(f"click -> 'closed in' on the page: {shown - clicked:.2f} s; "
              f"click -> final frame after the playback: {played - clicked:.2f} s; "
              f"closing in the worker {app.state.grasp.result.seconds:.2f} s")  # fmt: skip
        nodes = session.grasp_panel.nodes
        for i, closing in enumerate(core.fingers):
            for k, link in enumerate(CONTACT_LINKS):
                touching = bool(closing.in_contact[-1, k])
                if not touching and link != "distal":
                    continue  # the distal phalanges stand clear: one free link per finger
                rgb = median_colour(page, nodes.links[i][link])
                print(f"finger {i + 1} {link}: touching {touching}, rgb {np.round(rgb)}")
                if touching:
                    assert is_green(rgb), (i, link, rgb)
                else:
                    assert is_sky(rgb), (i, link, rgb)
        assert "held" in page.locator(".fv-grasp-table").first.inner_text()
    finally:
        page.close()


def test_one_pages_playback_scrub_does_not_move_the_others(running_app, browser) -> None:
    app = running_app
    first = open_grasp_tab(app, browser)
    one = session_of(app, set())
    second = open_grasp_tab(app, browser)
    two = session_of(app, {one.id})
    try:
        first.get_by_role("button", name="sphere", exact=True).click()
        wait_until(first, lambda: app.state.grasp.settings.case == "sphere", what="the case")
        first.get_by_role("button", name="Close the hand").click()
        wait_until(first, lambda: app.state.grasp.result is not None, timeout=60, what="result")
        last = app.state.grasp.result.frames.count - 1
        for page in (first, second):  # both end at the final frame
            page.get_by_text(f"frame {last} of {last}").first.wait_for(timeout=60_000)
        link = one.grasp_panel.nodes.links[0]["intermediate"]
        # page 2's final frame, once its drawing has settled (the playback reaches the last
        # frame's text before the last frame's scene is drawn): two samples that agree
        app.flush_pages()
        before = median_colour(second, two.grasp_panel.nodes.links[0]["intermediate"])
        for _ in range(5):
            second.wait_for_timeout(500)
            again = median_colour(second, two.grasp_panel.nodes.links[0]["intermediate"])
            settled = np.abs(again - before).max() < 5
            before = again
            if settled:
                break
        assert is_green(before)
        # the first person types frame 0 into their timeline's box
        type_into(slider_box(first, "Frame"), "0")
        wait_until(first, lambda: one.grasp_panel.frame == 0, what="frame 0 on page 1")
        first.get_by_text(f"frame 0 of {last}").first.wait_for(timeout=20_000)
        at_start = median_colour(first, link)
        print(f"page 1 at frame 0: rgb {np.round(at_start)}; page 2 stays at frame {last}")
        assert is_sky(at_start)  # nothing touches at the start
        second.wait_for_timeout(1000)
        assert two.grasp_panel.frame == last
        assert slider_box(second, "Frame").input_value() == str(last)
        assert second.get_by_text(f"frame {last} of {last}").count() >= 1
        after = median_colour(second, two.grasp_panel.nodes.links[0]["intermediate"])
        # page 2 still draws its final frame (green: the phalanx holds), not page 1's frame 0 (sky):
        # its colour is green and much nearer its own earlier sample than page 1's frame-0 colour
        # (the shading of one colour varies by a few tens of levels as the page redraws)
        assert is_green(after)
        assert np.linalg.norm(after - before) < 0.5 * np.linalg.norm(after - at_start)
    finally:
        first.close()
        second.close()


def test_uploading_meshes_as_a_person_does(running_app, browser, tmp_path) -> None:
    """A closed STL becomes the object; a mesh with a hole is refused with a message."""
    app = running_app
    page = open_grasp_tab(app, browser)
    try:
        cube = trimesh.creation.box(extents=(20.0, 20.0, 20.0))
        good = tmp_path / "cube.stl"
        good.write_bytes(cube.export(file_type="stl"))
        holed = tmp_path / "holed.stl"
        holed.write_bytes(
            trimesh.Trimesh(cube.vertices, cube.faces[:-2], process=False).export(file_type="stl")
        )
        picker = page.locator("input[type=file]").first
        picker.set_input_files(str(good))
        wait_until(page, lambda: app.state.grasp.settings.object.kind == "mesh", timeout=30,
                   what="the uploaded mesh")  # fmt: skip
        assert app.state.grasp.settings.object.mesh.name == "cube.stl"
        page.get_by_text(re.compile("cube.stl: 12 triangles")).first.wait_for(timeout=10_000)
        before = app.state.grasp
        picker.set_input_files(str(holed))
        told = page.locator("[role=alert]").filter(has_text="holed.stl refused")
        told.first.wait_for(timeout=30_000)
        assert "not watertight" in told.first.inner_text()
        assert app.state.grasp is before
    finally:
        page.close()

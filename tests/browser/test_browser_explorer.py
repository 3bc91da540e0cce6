"""The Design explorer in a real browser, driven as a person does: typing the grid key by key,
clicking Run, dragging sliders with the mouse, loading a cell, cancelling a sweep.

Expected values come from :mod:`kinematics` computed in the test; colours on screen are the
median colour of a node's pixels (the node is hidden once from the server and the screenshots
diffed, as in ``test_browser_hand.py``).
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np

from kinematics.spherical_finger import SphericalFingerParams, contact_forces, home_configuration
from tests.browser.pixels import wait_until
from tests.browser.test_browser_hand import (
    labelled_box,
    median_colour,
    open_folder,
    open_page,
    type_keys,
)

P = SphericalFingerParams()


def open_explorer(page) -> None:
    # Fold the hand's two big folders so the explorer's map and sliders fit under them.
    open_folder(page, "Stability map (Figure 11)")
    open_folder(page, "Design explorer")
    page.get_by_role("button", name="Run sweep").wait_for(timeout=10_000)


def choose(page, label: str, option: str) -> None:
    box = page.get_by_role("combobox", name=label)
    box.click()
    page.get_by_role("option", name=option).click()
    wait_until(page, lambda: box.input_value() == option, what=f"{option} chosen")


def slider_row(page, label: str):
    """The panel row of the slider labelled ``label`` (its <label>, not the map's axis title)."""
    name = page.locator("label").filter(has_text=re.compile("^" + re.escape(label) + "$"))
    return name.first.locator("xpath=ancestor::div[2]")


def drag_slider(page, label: str, fraction: float) -> float:
    """Drag the slider of the row labelled ``label`` with the mouse from its thumb to
    ``fraction`` of its track; returns the value the page then shows."""
    row = slider_row(page, label)
    track = row.locator(".mantine-Slider-root").first
    thumb = row.locator("[role=slider]").first
    low, high = (float(thumb.get_attribute(f"aria-value{e}")) for e in ("min", "max"))
    now = (float(thumb.get_attribute("aria-valuenow")) - low) / (high - low)
    track.scroll_into_view_if_needed()  # the panel scrolls: a person scrolls to it first
    page.wait_for_timeout(200)
    box = track.bounding_box()
    y = box["y"] + box["height"] / 2
    x0, x1 = box["x"] + now * box["width"], box["x"] + fraction * box["width"]
    page.mouse.move(x0, y)
    page.mouse.down()
    for step in range(1, 9):  # a person's drag: several moves
        page.mouse.move(x0 + (x1 - x0) * step / 8, y)
        page.wait_for_timeout(40)
    page.mouse.up()
    page.wait_for_timeout(300)
    return float(thumb.get_attribute("aria-valuenow"))


def test_a_3_x_3_sweep_run_by_clicking_loads_a_cell_and_the_hand_turns(running_app, browser):
    app = running_app
    page = open_page(app, browser)
    try:
        open_explorer(page)
        choose(page, "Measure", "home margin: min f_i / f10 at home")
        type_keys(labelled_box(page, "x points"), "3")
        type_keys(labelled_box(page, "y points"), "3")  # Enter runs the sweep too
        explorer = app.session_list()[0].hand_panel.explorer
        page.get_by_role("button", name="Run sweep").click()
        page.get_by_text(re.compile(r"^Done: 9 designs in")).first.wait_for(timeout=60_000)
        page.locator(".fv-sweep-plot").first.wait_for(timeout=10_000)
        assert explorer.picture.sweep.values.shape == (3, 3)
        # The cell that holds best at home, from the core here.
        c2s, a2s = np.linspace(8.0, 24.0, 3), np.linspace(19.0, 57.0, 3)
        margins = np.full((3, 3), -np.inf)
        for iy, a2 in enumerate(a2s):
            for ix, c2 in enumerate(c2s):
                try:
                    design = replace(P, c2=float(c2), a2=float(a2))
                except ValueError:
                    continue
                forces = contact_forces(home_configuration(design), design)
                if bool(forces.ok):
                    margins[iy, ix] = float(np.min(forces.f))
        iy, ix = np.unravel_index(int(np.argmax(margins)), margins.shape)
        assert margins[iy, ix] > 0.0, "no cell of this grid holds at home"
        intermediate = app.hand_scene.fingers[0].links["intermediate"]
        r, g, _ = median_colour(page, intermediate)
        print(f"before: intermediate phalanx rgb ({r:.0f}, {g:.0f})")
        assert r > g + 30, "f3 < 0 at Table 1's home: the intermediate phalanx should be red"
        # Choose the cell with the two sliders over the map's axes (typed into their boxes).
        for label, value in (("→ c2 (mm)", c2s[ix]), ("↑ a2 (mm)", a2s[iy])):
            type_keys(slider_row(page, label).locator("input[inputmode=decimal]"), f"{value:g}")
        wait_until(page, lambda: explorer.chosen == (iy, ix), what="the cell to be chosen")
        page.locator(f'.fv-sweep-chosen[data-iy="{iy}"][data-ix="{ix}"]').wait_for(timeout=10_000)
        wait_until(page, lambda: explorer.ghost is not None and explorer.ghost.visible,
                   what="the ghost")  # fmt: skip
        page.get_by_text("If loaded").first.wait_for(timeout=10_000)
        page.get_by_role("button", name="Load chosen cell").click()
        want = replace(P, c2=float(c2s[ix]), a2=float(a2s[iy]))
        wait_until(page, lambda: app.state.hand.inputs.design == want, what="the load")
        r, g, _ = median_colour(page, intermediate)
        print(f"after loading c2 = {c2s[ix]:g}, a2 = {a2s[iy]:g}: rgb ({r:.0f}, {g:.0f})")
        assert g > r + 30, "the loaded design holds at home: the phalanx should be green"
        page.get_by_text(re.compile(r"^Loaded the sweep's cell")).first.wait_for(timeout=10_000)
    finally:
        page.close()


def test_a_sweep_is_cancelled_and_a_slider_answers_during_it(running_app, browser) -> None:
    app = running_app
    page = open_page(app, browser)
    try:
        open_explorer(page)
        # stable share at its largest grid, 41 x 41 (tens of seconds, however warm the caches
        # of earlier tests are): the sweep is still running when the slider is dragged
        type_keys(labelled_box(page, "x points"), "41")
        type_keys(labelled_box(page, "y points"), "41")
        explorer = app.session_list()[0].hand_panel.explorer
        page.get_by_role("button", name="Run sweep").click()
        page.get_by_text(re.compile(r"^Sweeping: \d+ of 1681 designs")).first.wait_for(
            timeout=30_000
        )
        assert explorer.sweeping
        before = app.state.hand.inputs.q_array[:, 1].mean()
        shown = drag_slider(page, "θ2 mean of 3 (°)", 0.2)
        wait_until(
            page,
            lambda: abs(app.state.hand.inputs.q_array[:, 1].mean() - math.radians(shown)) < 1e-6,
            timeout=10,
            what="theta2 to follow the drag",
        )
        moved = app.state.hand.inputs.q_array[:, 1].mean()
        print(f"theta2 dragged from {math.degrees(before):.1f} to {shown:.1f} deg mid-sweep")
        assert abs(moved - before) > math.radians(5.0)
        assert explorer.sweeping, "the sweep ended before the slider was tried"
        page.get_by_role("button", name="Cancel sweep").click()
        page.get_by_text(re.compile(r"^Cancelled after \d+ of 1681 designs")).first.wait_for(
            timeout=30_000
        )
        sweep = explorer.picture.sweep
        assert sweep.cancelled and sweep.done < sweep.total
        page.locator(".fv-sweep-plot").first.wait_for(timeout=10_000)
    finally:
        page.close()

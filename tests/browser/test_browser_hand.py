"""The hand in a real browser (headless Chromium + Playwright, SwiftShader WebGL).

Pixels are attributed to one scene node by hiding it from the server and diffing screenshots;
the node's colour on screen is the median colour of those pixels.
"""

from __future__ import annotations

import math

import numpy as np

from kinematics.spherical_finger import contact_forces
from tests.browser.pixels import changed_mask, settled_screenshot, wait_until


def open_page(app, browser):
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    console: list[str] = []
    page.on("console", lambda message: console.append(message.text))
    page.goto(app.url)
    wait_until(page, lambda: any("Connected" in line for line in console), what="the websocket")
    page.get_by_text("θ2 spherical (°)", exact=True).wait_for(timeout=20_000)
    page.wait_for_timeout(1500)
    return page


def slider_box(page, label: str):
    """The number box beside a slider (the row of the label ``label``)."""
    row = page.get_by_text(label, exact=True).first.locator("xpath=ancestor::div[2]")
    return row.locator("input[inputmode=decimal]")


def type_into(box, value: str) -> None:
    box.fill(value)
    box.press("Enter")


def node_pixels(page, node) -> tuple[np.ndarray, np.ndarray]:
    """(mask, screenshot): where ``node`` is on screen (it is hidden once, then shown)."""
    shown = settled_screenshot(page)
    node.visible = False
    hidden = settled_screenshot(page)
    node.visible = True
    settled_screenshot(page)
    return changed_mask(shown, hidden), shown


def median_colour(page, node) -> np.ndarray:
    mask, shot = node_pixels(page, node)
    assert mask.sum() > 80, f"the node covers only {mask.sum()} pixels"
    return np.median(shot[mask].astype(float), axis=0)


def flip_of_f1(app) -> tuple[float, float]:
    """theta2 values (deg, one decimal) where finger 1's f1 is clearly > 0 and clearly < 0."""
    inputs = app.state.hand.inputs
    theta2s = np.round(np.arange(-175.0, -5.0, 0.5), 1)
    q = np.tile(np.asarray(inputs.q[0]), (theta2s.size, 1))
    q[:, 1] = np.radians(theta2s)
    result = contact_forces(q, inputs.design)
    f1 = np.where(result.ok, result.f[:, 0], 0.0)
    for i in range(theta2s.size - 1):
        if f1[i] > 0 > f1[i + 1] or f1[i] < 0 < f1[i + 1]:
            j = i  # walk away from the flip until both sides are clearly signed
            lo, hi = j, j + 1
            while lo > 0 and abs(f1[lo]) < 3e-3 and np.sign(f1[lo - 1]) == np.sign(f1[lo]):
                lo -= 1
            while (
                hi < theta2s.size - 1
                and abs(f1[hi]) < 3e-3
                and np.sign(f1[hi + 1]) == np.sign(f1[hi])
            ):
                hi += 1
            if abs(f1[lo]) >= 3e-3 and abs(f1[hi]) >= 3e-3:
                green, red = (lo, hi) if f1[lo] > 0 else (hi, lo)
                return float(theta2s[green]), float(theta2s[red])
    raise AssertionError("no clear sign change of f1 along theta2")


def test_page_shows_the_hand_and_a_slider_turns_a_phalanx_from_green_to_red(
    running_app, browser
) -> None:
    app = running_app
    page = open_page(app, browser)
    try:
        hand_mask, _ = node_pixels(page, app.hand_scene.frame)
        assert hand_mask.sum() > 3000, f"the hand covers only {hand_mask.sum()} pixels"

        # Drive finger 1 only, through the page.
        page.get_by_label("Finger").click()
        page.get_by_role("option", name="finger 1").click()
        wait_until(page, lambda: app.state.hand.inputs.selected == "1", what="finger 1 selected")
        green, red = flip_of_f1(app)
        crank = app.hand_scene.fingers[0].links["crank_1"]

        type_into(slider_box(page, "θ2 spherical (°)"), f"{green:.1f}")
        wait_until(
            page,
            lambda: abs(app.state.hand.inputs.q[0][1] - math.radians(green)) < 1e-9,
            what="theta2 to reach the server",
        )
        assert float(app.state.hand.forces.f[0, 0]) > 0
        r, g, b = median_colour(page, crank)
        print(f"theta2 = {green} deg: f1 > 0, crank 1 on screen rgb = ({r:.0f}, {g:.0f}, {b:.0f})")
        assert g > r + 30, "crank 1 is not green on screen"

        type_into(slider_box(page, "θ2 spherical (°)"), f"{red:.1f}")
        wait_until(
            page,
            lambda: abs(app.state.hand.inputs.q[0][1] - math.radians(red)) < 1e-9,
            what="theta2 to reach the server",
        )
        assert float(app.state.hand.forces.f[0, 0]) < 0
        r, g, b = median_colour(page, crank)
        print(f"theta2 = {red} deg: f1 < 0, crank 1 on screen rgb = ({r:.0f}, {g:.0f}, {b:.0f})")
        assert r > g + 30, "crank 1 is not red on screen"
        assert "ejects" in page.content()
    finally:
        page.close()


def test_two_pages_show_the_same_state(running_app, browser) -> None:
    app = running_app
    first = open_page(app, browser)
    second = open_page(app, browser)
    try:
        hand = app.hand_scene.frame
        before, _ = node_pixels(second, hand)
        type_into(slider_box(first, "θ6 intermediate (°)"), "170")
        wait_until(
            first,
            lambda: abs(app.state.hand.inputs.q[0][2] - math.radians(170.0)) < 1e-9,
            what="theta6 to reach the server",
        )
        # The other page shows the new value in its slider box and redraws the fingers.
        box = slider_box(second, "θ6 intermediate (°)")
        wait_until(second, lambda: box.input_value() == "170", what="the second page's slider")
        after, _ = node_pixels(second, hand)
        overlap = (before & after).sum() / min(before.sum(), after.sum())
        print(f"hand pixels on page 2: {before.sum()} -> {after.sum()}, overlap {overlap:.2f}")
        assert overlap < 0.9, "the second page did not redraw the bent fingers"
    finally:
        first.close()
        second.close()

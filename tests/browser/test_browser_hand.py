"""The hand in a real browser (headless Chromium + Playwright, SwiftShader WebGL), driven as a
person does: typing key by key, pressing Enter, two pages at once.

Pixels are attributed to one scene node by hiding it from the server and diffing screenshots;
the node's colour on screen is the median colour of those pixels. Expected values come from
:mod:`kinematics` computed in the test.
"""

from __future__ import annotations

import math
import re

import numpy as np

from kinematics.interference import hand_interference
from kinematics.spherical_finger import contact_forces
from tests.browser.pixels import changed_mask, screenshot_rgb, settled_screenshot, wait_until

#: How long a person pauses between two keys (ms): slower than viser's 50 ms send window.
KEY_DELAY_MS = 120


def open_page(app, browser):
    page = browser.new_page(viewport={"width": 1280, "height": 805})
    console: list[str] = []
    page.on("console", lambda message: console.append(message.text))
    page.goto(app.url)
    wait_until(page, lambda: any("Connected" in line for line in console), what="the websocket")
    page.get_by_text(re.compile(r"^θ2 ")).first.wait_for(timeout=20_000)
    page.wait_for_timeout(1500)
    return page


def slider_box(page, label: str):
    """The number box beside a slider (the row whose label starts with ``label``)."""
    row = page.get_by_text(re.compile("^" + re.escape(label))).first.locator(
        "xpath=ancestor::div[2]"
    )
    return row.locator("input[inputmode=decimal]")


def labelled_box(page, label: str):
    """The input of the panel row labelled ``label`` (text and number boxes alike)."""
    name = page.locator("label").filter(has_text=re.compile("^" + re.escape(label) + "$"))
    return name.first.locator("xpath=ancestor::div[2]").locator("input").first


def type_into(box, value: str) -> None:
    box.fill(value)
    box.press("Enter")


def type_keys(box, text: str) -> None:
    """Select the box's text, then type ``text`` key by key and press Enter."""
    box.click()
    box.press("Control+a")
    box.press_sequentially(text, delay=KEY_DELAY_MS)
    box.page.wait_for_timeout(KEY_DELAY_MS)
    box.press("Enter")


def open_folder(page, starts_with: str) -> None:
    """Expand the panel folder whose title starts with ``starts_with``."""
    page.get_by_text(re.compile("^" + re.escape(starts_with))).first.click()
    page.wait_for_timeout(400)


def choose_finger(page, app, label: str) -> None:
    box = page.get_by_role("combobox", name="Finger")
    box.click()
    page.get_by_role("option", name=label).click()
    wait_until(page, lambda: box.input_value() == label, what=f"{label} chosen")
    page.wait_for_timeout(500)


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
    """theta2 values (deg, one decimal) where finger 1's f1 is clearly > 0 and clearly < 0,
    within the theta2 stops and free of interference."""
    inputs = app.state.hand.inputs
    low, high = np.degrees(inputs.params.joint_limits[1])
    theta2s = np.round(np.arange(math.ceil(low) + 1.0, math.floor(high) - 1.0, 0.5), 1)
    q = np.tile(np.asarray(inputs.q[0]), (theta2s.size, 1))
    q[:, 1] = np.radians(theta2s)
    result = contact_forces(q, inputs.design)
    f1 = np.where(result.ok, result.f[:, 0], 0.0)
    greens = [t for t, f in zip(theta2s, f1, strict=True) if f > 3e-3]
    reds = [t for t, f in zip(theta2s, f1, strict=True) if f < -3e-3]
    assert greens and reds, "no clear sign change of f1 along theta2"
    green = min(greens, key=lambda t: min(abs(t - r) for r in reds) if reds else 0)
    red = min(reds, key=lambda t: abs(t - green))
    return float(green), float(red)


def clear_theta2s(app, margin_deg: float = 5.0) -> tuple[float, float]:
    """theta2 values (deg) where finger 1's f1 is > 0 and < 0 with the same sign for
    ``margin_deg`` either side (away from the f1 = 0 line the map draws in black), within the
    stops; the pair closest together."""
    inputs = app.state.hand.inputs
    low, high = np.degrees(inputs.params.joint_limits[1])
    theta2s = np.round(np.arange(math.ceil(low) + 1.0, math.floor(high) - 1.0, 0.5), 1)
    q = np.tile(np.asarray(inputs.q[0]), (theta2s.size, 1))
    q[:, 1] = np.radians(theta2s)
    result = contact_forces(q, inputs.design)
    sign = np.where(result.ok, np.sign(result.f[:, 0]), 0.0)
    near = round(margin_deg / 0.5)
    clear = [
        (t, sign[i])
        for i, t in enumerate(theta2s)
        if near <= i < len(theta2s) - near and np.all(sign[i - near : i + near + 1] == sign[i])
    ]
    greens = [t for t, s in clear if s > 0]
    reds = [t for t, s in clear if s < 0]
    assert greens and reds, "no clear green and red theta2 for f1"
    return min(((g, r) for g in greens for r in reds), key=lambda p: abs(p[0] - p[1]))


def test_the_page_is_titled_and_the_hand_fills_the_view(running_app, browser) -> None:
    app = running_app
    page = open_page(app, browser)
    try:
        assert page.title() == "fingerviz"
        mask, _ = node_pixels(page, app.hand_scene.frame)
        rows, cols = np.nonzero(mask)
        height = rows.max() - rows.min()
        width = cols.max() - cols.min()
        print(f"hand on screen: {width} x {height} px of 1280 x 805")
        assert height > 0.6 * 805, f"the hand is only {height} px tall"
    finally:
        page.close()


def test_a_slider_turns_a_phalanx_from_green_to_red(running_app, browser) -> None:
    app = running_app
    page = open_page(app, browser)
    try:
        choose_finger(page, app, "finger 1")
        green, red = flip_of_f1(app)
        crank = app.hand_scene.fingers[0].links["crank_1"]
        type_into(slider_box(page, "θ2"), f"{green:.1f}")
        wait_until(
            page,
            lambda: abs(app.state.hand.inputs.q[0][1] - math.radians(green)) < 1e-9,
            what="theta2 to reach the server",
        )
        r, g, b = median_colour(page, crank)
        print(f"theta2 = {green} deg: f1 > 0, crank 1 rgb = ({r:.0f}, {g:.0f}, {b:.0f})")
        assert g > r + 30, "crank 1 is not green on screen"
        type_into(slider_box(page, "θ2"), f"{red:.1f}")
        wait_until(
            page,
            lambda: abs(app.state.hand.inputs.q[0][1] - math.radians(red)) < 1e-9,
            what="theta2 to reach the server",
        )
        r, g, b = median_colour(page, crank)
        print(f"theta2 = {red} deg: f1 < 0, crank 1 rgb = ({r:.0f}, {g:.0f}, {b:.0f})")
        assert r > g + 30, "crank 1 is not red on screen"
        assert "ejects" in page.content()
    finally:
        page.close()


def test_typing_50_key_by_key_into_l2_applies_50_once(running_app, browser) -> None:
    app = running_app
    applied: list[float] = []
    app.state.subscribe(lambda state, part: applied.append(state.hand.inputs.design.l2))
    page = open_page(app, browser)
    try:
        open_folder(page, "Design")
        box = labelled_box(page, "l2 intermediate (mm)")
        type_keys(box, "50")
        wait_until(page, lambda: bool(applied), timeout=10, what="the design to be applied")
        page.wait_for_timeout(1000)
        print(f"l2 values applied: {applied}")
        assert applied == [50.0]
        assert app.state.hand.inputs.design.l2 == 50.0
        assert app.state.hand.inputs.design.k3 == 25.0
        assert box.input_value() == "50"
    finally:
        page.close()


def test_1e9_is_refused_for_l3_with_a_message_in_mm(running_app, browser) -> None:
    app = running_app
    before = app.state.hand.inputs.design
    page = open_page(app, browser)
    try:
        open_folder(page, "Design")
        box = labelled_box(page, "l3 distal (mm)")
        type_keys(box, "1e9")
        message = page.get_by_text(re.compile(r"l3 = 1e9 mm refused"))
        message.first.wait_for(timeout=10_000)
        assert "(0, 500] mm" in message.first.inner_text()
        assert app.state.hand.inputs.design == before
        wait_until(page, lambda: box.input_value() == "38", what="l3 to show 38 again")
    finally:
        page.close()


def test_an_out_of_range_target_is_refused(running_app, browser) -> None:
    app = running_app
    page = open_page(app, browser)
    try:
        choose_finger(page, app, "finger 1")
        before = app.state.hand.inputs.q
        open_folder(page, "Fingertip target")
        type_keys(labelled_box(page, "Tip x (mm)"), "99999999999999999999")
        page.get_by_text(re.compile(r"tip x = 99999999999999999999 mm refused")).first.wait_for(
            timeout=10_000
        )
        assert app.state.hand.inputs.q == before
        assert "tip error 1e+20" not in page.content()
    finally:
        page.close()


def test_an_interfering_pose_is_flagged_in_its_own_colour(running_app, browser) -> None:
    app = running_app
    page = open_page(app, browser)
    try:
        type_into(slider_box(page, "θ6"), "200")
        wait_until(
            page,
            lambda: abs(app.state.hand.inputs.q[1][2] - math.radians(200.0)) < 1e-6,
            what="theta6 to reach the server",
        )
        q = app.state.hand.inputs.q_array
        result = hand_interference(q, app.state.hand.inputs.params)
        assert str(result.finger_status[1]) == "interference"  # the core says so
        pair = result.pairs[0]
        finger, link = (pair.finger_a, pair.link_a)
        r, g, b = median_colour(page, app.hand_scene.fingers[finger].links[link])
        print(f"{pair.description}: {link} of finger {finger + 1} rgb ({r:.0f}, {g:.0f}, {b:.0f})")
        assert r > g + 80 and b > g + 80, "the colliding link is not magenta on screen"
        page.get_by_text(pair.description).first.wait_for(timeout=10_000)
    finally:
        page.close()


def _map_colour_at_marker(page) -> np.ndarray:
    """The map's colour (median of 3 x 3 px) inside the marker ring, from a screenshot."""
    plot = page.locator(".fv-map-plot").first
    marker = page.locator(".fv-map-marker").first
    marker.wait_for(timeout=10_000)
    box = plot.bounding_box()
    x = box["x"] + float(marker.get_attribute("data-x")) * box["width"]
    y = box["y"] + float(marker.get_attribute("data-y")) * box["height"]
    shot = screenshot_rgb(page)
    row, col = round(y), round(x)
    return np.median(shot[row - 1 : row + 2, col - 1 : col + 2].reshape(-1, 3), axis=0)


def test_the_maps_colour_at_the_pose_matches_the_scene(running_app, browser) -> None:
    app = running_app
    page = open_page(app, browser)
    try:
        choose_finger(page, app, "finger 1")
        # Away from the map's edges (theta6 home is its left edge).
        type_into(slider_box(page, "θ6"), "150")
        wait_until(
            page,
            lambda: abs(app.state.hand.inputs.q[0][2] - math.radians(150.0)) < 1e-9,
            what="theta6 to reach the server",
        )
        green, red = clear_theta2s(app)
        crank = app.hand_scene.fingers[0].links["crank_1"]
        for theta2, want in ((green, "green"), (red, "red")):
            type_into(slider_box(page, "θ2"), f"{theta2:.1f}")
            wait_until(
                page,
                lambda theta2=theta2: (
                    abs(app.state.hand.inputs.q[0][1] - math.radians(theta2)) < 1e-9
                ),
                what="theta2 to reach the server",
            )
            page.locator(".fv-map-busy").wait_for(state="detached", timeout=20_000)
            settled_screenshot(page)
            mr, mg, mb = _map_colour_at_marker(page)
            sr, sg, sb = median_colour(page, crank)
            print(f"theta2 = {theta2}: map ({mr:.0f}, {mg:.0f}, {mb:.0f}), "
                  f"scene ({sr:.0f}, {sg:.0f}, {sb:.0f}), want {want}")  # fmt: skip
            if want == "green":
                assert mg > mr + 20 and sg > sr + 30
            else:
                assert mr > mg + 20 and sr > sg + 30
    finally:
        page.close()


def test_one_pages_refused_input_is_shown_on_that_page_only(running_app, browser) -> None:
    """alpha = 150 deg breaks alpha + eta < 180 deg: the page that typed it is told (in
    degrees), the other page is not."""
    app = running_app
    first = open_page(app, browser)
    second = open_page(app, browser)
    try:
        open_folder(first, "Design")
        type_keys(labelled_box(first, "α crank arc (°)"), "150")
        told = first.locator("[role=alert]").filter(has_text="alpha")
        told.first.wait_for(timeout=10_000)
        second.wait_for_timeout(2000)
        assert second.locator("[role=alert]").filter(has_text="alpha").count() == 0
        text = told.first.inner_text()
        print(f"page 1 was told: {text!r}")
        assert "150°" in text and "2.61" not in text
    finally:
        first.close()
        second.close()


def test_two_pages_share_the_pose_but_not_the_finger_choice(running_app, browser) -> None:
    app = running_app
    first = open_page(app, browser)
    second = open_page(app, browser)
    try:
        hand = app.hand_scene.frame
        before, _ = node_pixels(second, hand)
        choose_finger(first, app, "finger 2")
        type_into(slider_box(first, "θ6"), "170")
        wait_until(
            first,
            lambda: abs(app.state.hand.inputs.q[1][2] - math.radians(170.0)) < 1e-9,
            what="theta6 to reach the server",
        )
        # The other page still drives all three; its slider shows their mean, and it redraws
        # the bent finger.
        assert second.get_by_role("combobox", name="Finger").input_value() == "all three"
        mean = np.degrees(app.state.hand.inputs.q_array[:, 2].mean())
        box = slider_box(second, "θ6")
        wait_until(
            second, lambda: abs(float(box.input_value()) - mean) < 0.06, what="page 2's slider"
        )
        after, _ = node_pixels(second, hand)
        overlap = (before & after).sum() / min(before.sum(), after.sum())
        print(f"hand pixels on page 2: {before.sum()} -> {after.sum()}, overlap {overlap:.2f}")
        assert overlap < 0.95, "the second page did not redraw the bent finger"
    finally:
        first.close()
        second.close()

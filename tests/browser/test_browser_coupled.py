"""The coupled finger in a real browser (headless Chromium + Playwright, SwiftShader WebGL)."""

from __future__ import annotations

import numpy as np

from kinematics.coupled_finger import CoupledFingerParams, solve_ik
from tests.browser.pixels import centroid, changed_mask, settled_screenshot, wait_until
from tests.browser.test_browser_hand import labelled_box


def _finger_pixels(app, page) -> np.ndarray:
    """(H, W) bool: the pixels the finger covers (they change when the finger is hidden)."""
    shown = settled_screenshot(page)
    app.coupled_scene.set_finger_visible(False)
    hidden = settled_screenshot(page)
    app.coupled_scene.set_finger_visible(True)
    settled_screenshot(page)
    return changed_mask(shown, hidden)


def test_page_connects_shows_the_finger_and_follows_a_typed_target(running_app, browser) -> None:
    app = running_app
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    console: list[str] = []
    page.on("console", lambda message: console.append(message.text))
    try:
        page.goto(app.url)
        wait_until(page, lambda: any("Connected" in line for line in console), what="the websocket")
        page.get_by_role("tab", name="Coupled finger").click()
        labelled_box(page, "Target x (mm)").wait_for(timeout=20_000)
        page.wait_for_timeout(1500)
        page.get_by_role("button", name="Coupled").click()  # frame the coupled finger
        page.wait_for_timeout(1500)

        before = _finger_pixels(app, page)
        assert before.sum() > 400, f"the finger covers only {before.sum()} pixels"

        # Type a new target in the page, as a user would (Table II, row 2), then Enter.
        for label, value in (("Target x (mm)", "-62"), ("Target z (mm)", "107")):
            box = labelled_box(page, label)
            box.click()
            box.press("Control+a")
            box.press_sequentially(value, delay=120)
        page.wait_for_timeout(200)
        box.press("Enter")
        wait_until(
            page,
            lambda: app.state.coupled.inputs.target_mm == (-62.0, 0.0, 107.0),
            what="the typed target to reach the server",
        )
        expected = solve_ik(np.array([-62.0, 0.0, 107.0]), CoupledFingerParams())
        # The state changes before its listeners draw it: wait for the drawn finger.
        wait_until(
            page,
            lambda: np.allclose(app.coupled_scene.urdf.cfg, expected.q[:3], atol=1e-12),
            what="the finger to be drawn at the new pose",
        )

        after = _finger_pixels(app, page)
        assert after.sum() > 400
        moved = float(np.linalg.norm(centroid(after) - centroid(before)))
        print(f"finger pixels {before.sum()} -> {after.sum()}, centroid moved {moved:.1f} px")
        assert moved > 8.0, f"the finger's pixels moved by only {moved:.1f} px"
        overlap = (before & after).sum() / min(before.sum(), after.sum())
        assert overlap < 0.9, f"the finger's pixels barely changed (overlap {overlap:.2f})"
        assert "reached" in page.content()
    finally:
        page.close()

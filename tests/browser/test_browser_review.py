"""Review, presenter mode, exports and the tour in a real browser (headless Chromium).

The exported HTML is opened from disk (file://) after the app has stopped, with every request
that is not a file aborted, and must show the hand; a follower's camera, as its own browser
reports it, must follow the presenter's; a tour step must change one page's pixels only.
"""

from __future__ import annotations

import json
import re

import numpy as np

from app.colours import COLOUR_PULLS, COLOUR_PUSHES, COLOUR_SPHERICAL
from tests.browser.pixels import changed_mask, settled_screenshot, wait_until
from tests.browser.test_browser_hand import labelled_box, open_page, type_keys


def open_tab(page, name: str) -> None:
    page.get_by_role("tab", name=name).click()
    page.wait_for_timeout(400)


def colour_pixels(shot: np.ndarray, rgb, tolerance: int = 30) -> int:
    """How many pixels are within ``tolerance`` (per channel) of ``rgb``."""
    return int(np.all(np.abs(shot.astype(int) - np.array(rgb)) <= tolerance, axis=-1).sum())


def _checkbox(page, label: str):
    return page.get_by_role("checkbox", name=re.compile(re.escape(label)))


def test_the_exported_scene_opens_offline_and_shows_the_hand(running_app, browser, tmp_path):
    page = open_page(running_app, browser)
    open_tab(page, "Review")
    page.get_by_text("Export for the minutes").first.click()
    page.wait_for_timeout(400)
    with page.expect_download(timeout=60_000) as download:
        page.get_by_role("button", name="Scene", exact=True).click()
    path = tmp_path / "scene.html"
    download.value.save_as(path)
    page.close()
    running_app.stop()  # no server any more
    viewer = browser.new_page(viewport={"width": 1280, "height": 800})
    blocked: list[str] = []

    def route(request_route) -> None:
        url = request_route.request.url
        if url.startswith(("file:", "data:", "blob:")):
            request_route.continue_()
        else:
            blocked.append(url)
            request_route.abort()

    viewer.route("**/*", route)
    viewer.goto(path.as_uri())
    wait_until(viewer, lambda: viewer.title().startswith("fingerviz review"), what="the title")
    viewer.wait_for_timeout(3000)
    shot = settled_screenshot(viewer)
    assert blocked == [], f"the export asked the network for {blocked}"
    # the hand, in the scene's colours: phalanges green and red, the arcs about C purple
    assert colour_pixels(shot, COLOUR_PUSHES) > 1500
    assert colour_pixels(shot, COLOUR_PULLS) > 500
    assert colour_pixels(shot, COLOUR_SPHERICAL, 25) > 300
    viewer.close()


def _camera_of(session) -> np.ndarray:
    camera = session.client.camera
    return np.concatenate([camera.position, camera.look_at])


def test_the_follower_camera_follows_the_presenter(running_app, browser) -> None:
    presenter_page = open_page(running_app, browser)
    follower_page = open_page(running_app, browser)
    presenter, follower = sorted(running_app.wait_for_sessions(2), key=lambda s: s.id)
    open_tab(presenter_page, "Review")
    type_keys(labelled_box(presenter_page, "Your name"), "Eve")
    wait_until(presenter_page, lambda: presenter.name == "Eve", what="the name")
    _checkbox(presenter_page, "Present my camera").check()
    open_tab(follower_page, "Review")
    follow = _checkbox(follower_page, "Follow Eve's camera")
    follow.wait_for(timeout=20_000)
    reports: list[np.ndarray] = []

    def reported(camera) -> None:  # runs for every camera message the follower's page sends
        reports.append(np.concatenate([camera.position, camera.look_at]))

    follower.client.camera.on_update(reported)
    before_follow = settled_screenshot(follower_page)
    follow.check()
    wait_until(follower_page, lambda: follower.review_panel.following, what="following")
    # the presenter orbits the view with the mouse
    start = _camera_of(presenter)
    presenter_page.mouse.move(400, 420)
    presenter_page.mouse.down()
    presenter_page.mouse.move(560, 360, steps=12)
    presenter_page.mouse.up()
    wait_until(
        presenter_page, lambda: np.linalg.norm(_camera_of(presenter) - start) > 0.02,
        what="the presenter's camera to move",
    )  # fmt: skip
    presenter_page.wait_for_timeout(300)

    def together() -> bool:
        follower_page.wait_for_timeout(50)
        return np.allclose(_camera_of(follower), _camera_of(presenter), atol=2e-3)

    wait_until(presenter_page, together, timeout=20, what="the follower's camera")
    # the follower's own browser moved: its latest camera report (a message from the page,
    # not the server's request) is the presenter's camera, and both pages draw the same view
    wait_until(
        follower_page,
        lambda: reports and np.allclose(reports[-1], _camera_of(presenter), atol=2e-3),
        timeout=20, what="the follower page's camera report",
    )  # fmt: skip
    view = (slice(150, 760), slice(0, 860))  # the 3D view left of the panel, below the toasts
    mine = settled_screenshot(follower_page)[view]
    theirs = settled_screenshot(presenter_page)[view]
    assert changed_mask(mine, theirs, threshold=40).mean() < 0.02
    assert changed_mask(mine, before_follow[view], threshold=40).mean() > 0.02
    # un-ticked, the follower stays where it is when the presenter moves again
    follow.uncheck()
    wait_until(follower_page, lambda: not follower.review_panel.following, what="unfollow")
    kept = _camera_of(follower)
    presenter_page.mouse.move(400, 420)
    presenter_page.mouse.down()
    presenter_page.mouse.move(300, 470, steps=12)
    presenter_page.mouse.up()
    presenter_page.wait_for_timeout(1500)
    assert not np.allclose(_camera_of(presenter), kept, atol=2e-3)
    np.testing.assert_allclose(_camera_of(follower), kept, atol=1e-6)
    presenter_page.close()
    follower_page.close()


def test_save_and_a_refused_load_in_the_browser(running_app, browser, tmp_path) -> None:
    page = open_page(running_app, browser)
    open_tab(page, "Review")
    with page.expect_download(timeout=30_000) as download:
        page.get_by_role("button", name="Save review (JSON)").click()
    saved = tmp_path / "review.json"
    download.value.save_as(saved)
    data = json.loads(saved.read_text())
    assert data["format"] == "fingerviz-review"
    assert data["hand"]["pose"] == [list(q) for q in running_app.state.hand.inputs.q]
    bad = tmp_path / "minutes.json"
    bad.write_text('{"format": "fingerviz-review", "version": 2, "design": {}}')
    before = running_app.state.inputs()
    page.locator("input[type=file]").first.set_input_files(str(bad))
    page.get_by_text(re.compile(r"minutes\.json refused: missing key")).first.wait_for(
        timeout=20_000
    )
    assert running_app.state.inputs() == before
    # a good file: the shared review changes, and the activity line says so on the page
    data["hand"]["f10"] = 3.5
    good = tmp_path / "good.json"
    good.write_text(json.dumps(data))
    page.locator("input[type=file]").first.set_input_files(str(good))
    wait_until(page, lambda: running_app.state.hand.inputs.f10 == 3.5, what="the load")
    page.get_by_text(re.compile(r"loaded good\.json")).first.wait_for(timeout=20_000)
    page.get_by_role("button", name="Undo last change").click()
    wait_until(page, lambda: running_app.state.hand.inputs.f10 == 1.0, what="the undo")
    page.close()


def _palm_changes(app, page) -> int:
    """How many of ``page``'s pixels change when the shared palm is hidden (for everyone)."""
    shown = settled_screenshot(page)
    app.hand_scene.palm.visible = False
    hidden = settled_screenshot(page)
    app.hand_scene.palm.visible = True
    settled_screenshot(page)
    return int(changed_mask(shown, hidden).sum())


def test_a_tour_step_changes_one_page_only(running_app, browser) -> None:
    """While one page tours, the shared palm is not on its screen (hiding it changes none of
    its pixels) but still on the other's; after leaving, it is back on the guide's."""
    guide = open_page(running_app, browser)
    other = open_page(running_app, browser)
    assert _palm_changes(running_app, guide) > 20_000
    open_tab(guide, "Tour")
    guide.get_by_role("button", name="Start the tour").click()
    guide.get_by_text("Step 1 of 8").first.wait_for(timeout=20_000)
    guide.wait_for_timeout(2000)
    during = settled_screenshot(guide)
    assert colour_pixels(during, COLOUR_SPHERICAL, 25) > 300  # the sphere's axes and arcs
    assert _palm_changes(running_app, guide) < 50
    assert _palm_changes(running_app, other) > 20_000
    guide.get_by_role("button", name="Leave the tour").click()
    wait_until(guide, lambda: not guide_session(running_app, 0).tour.active, what="leaving")
    guide.wait_for_timeout(1000)
    assert _palm_changes(running_app, guide) > 20_000
    guide.close()
    other.close()


def guide_session(app, index: int):
    return sorted(app.session_list(), key=lambda s: s.id)[index]

"""Review, presenter mode, exports and the tour in a real browser (headless Chromium).

The exported HTML (the scene, and the closing the Grasp tab ran) is opened from disk (file://)
after the app has stopped, with every request that is not a file aborted, and must show the
hand; a follower's camera, as its own browser reports it, must follow the presenter's; a saved
review uploaded again restores the shared review, the grasp settings included; a tour step
must change one page's pixels only, every step of the tour must draw its scene and words, and
leaving it must put the person's view back as it was.
"""

from __future__ import annotations

import io
import json
import re

import numpy as np
from PIL import Image

from app.colours import COLOUR_PULLS, COLOUR_PUSHES, COLOUR_SPHERICAL
from app.scene_export import FPS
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


def _palm_changes(app, page, tries: int = 1, below: int = 0) -> int:
    """How many of ``page``'s pixels change when the shared palm is hidden (for everyone): the
    fewest over up to ``tries`` measurements, stopping once one is under ``below``. Something
    else may change the page once between two screenshots (a CI run saw 1,659 pixels; not
    reproduced in 3 runs under a two-core CPU burner: 0 each time). The likely cause is viser's
    adaptive pixel ratio, which lowers the canvas resolution once frames are slow and so moves
    every edge by a pixel; a palm that is drawn changes over 20,000 pixels every time."""
    fewest = None
    for _ in range(tries):
        shown = settled_screenshot(page)
        app.hand_scene.palm.visible = False
        hidden = settled_screenshot(page)
        app.hand_scene.palm.visible = True
        settled_screenshot(page)
        changed = int(changed_mask(shown, hidden).sum())
        fewest = changed if fewest is None else min(fewest, changed)
        if fewest < below:
            break
    return fewest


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
    assert _palm_changes(running_app, guide, tries=3, below=50) < 50
    assert _palm_changes(running_app, other) > 20_000
    guide.get_by_role("button", name="Leave the tour").click()
    wait_until(guide, lambda: not guide_session(running_app, 0).tour.active, what="leaving")
    guide.wait_for_timeout(1000)
    assert _palm_changes(running_app, guide) > 20_000
    guide.close()
    other.close()


def guide_session(app, index: int):
    return sorted(app.session_list(), key=lambda s: s.id)[index]


# -- the Grasp panel's closing, a save -> upload round trip, the whole tour ------------------


def _close_the_hand(app, page, case: str = "sphere"):
    """In the Grasp tab, choose a case and press Close the hand; wait for the playback's end."""
    open_tab(page, "Grasp")
    page.get_by_role("button", name=case, exact=True).click()
    wait_until(page, lambda: app.state.grasp.settings.case == case, what="the case")
    page.get_by_role("button", name="Close the hand").click()
    page.get_by_text(re.compile(r"the hand closed in [\d.]+ s")).first.wait_for(timeout=90_000)
    result = app.state.grasp.result
    last = result.frames.count - 1
    page.get_by_text(f"frame {last} of {last}").first.wait_for(timeout=60_000)
    return result


def _offline(browser, path):
    """Open an exported file from disk with every non-file request aborted."""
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
    return viewer, blocked


def test_the_grasp_panels_closing_exports_and_opens_offline(running_app, browser, tmp_path):
    """Close the hand on the sphere case in the Grasp tab, export "Closing" (HTML) and
    "Closing CSV" from the Review tab: the CSV is that closing's per-step forces, and the
    HTML, opened from disk after the app stopped, plays it: the hand in the Grasp tab's
    colours (green links pushing on the ball, pale blue ones not touching)."""
    from app.colours import COLOUR_FREE

    app = running_app
    page = open_page(app, browser)
    result = _close_the_hand(app, page)
    open_tab(page, "Review")
    page.get_by_text("Export for the minutes").first.click()
    page.wait_for_timeout(400)
    with page.expect_download(timeout=60_000) as download:
        page.get_by_role("button", name="Closing CSV", exact=True).click()
    table = tmp_path / "closing.csv"
    download.value.save_as(table)
    rows = [line.split(",") for line in table.read_text().splitlines()[1:]]
    for i, closing in enumerate(result.closings):
        mine = [r for r in rows if r[1] == str(i + 1)]
        assert len(mine) == len(closing.q)
        forces = np.array([[float(v) for v in r[8:12]] for r in mine])
        np.testing.assert_allclose(forces, closing.forces, rtol=1e-5, atol=1e-9)
    page.get_by_text(re.compile("It is the closing of the Grasp tab")).first.wait_for(
        timeout=20_000
    )
    with page.expect_download(timeout=120_000) as download:
        page.get_by_role("button", name="Closing", exact=True).click()
    path = tmp_path / "closing.html"
    download.value.save_as(path)
    page.close()
    app.stop()  # no server any more
    viewer, blocked = _offline(browser, path)
    assert "the hand closed on the sphere" in viewer.title()
    viewer.wait_for_timeout(3000)  # it plays, in a loop
    # the person types a time in the playback bar within the held final state: it pauses there
    held = result.frames.count / FPS + 0.5
    viewer.locator("input[inputmode=decimal]").first.fill(f"{held:.1f}")
    viewer.wait_for_timeout(1500)
    # a software renderer takes tens of seconds per screenshot of this scene
    shot = np.asarray(Image.open(io.BytesIO(viewer.screenshot(timeout=180_000))).convert("RGB"))
    Image.fromarray(shot).save(tmp_path / "closing_offline.png")
    assert blocked == [], f"the export asked the network for {blocked}"
    assert colour_pixels(shot, COLOUR_PUSHES) > 800, colour_pixels(shot, COLOUR_PUSHES)
    assert colour_pixels(shot, COLOUR_FREE, 25) > 800, colour_pixels(shot, COLOUR_FREE, 25)
    viewer.close()


def test_save_then_upload_restores_the_review_with_its_grasp(running_app, browser, tmp_path):
    """Save the review (download), change it in the page, upload the saved file: the shared
    review is the saved one again, the grasp's object and settings included, and the Grasp
    tab shows them."""
    app = running_app
    page = open_page(app, browser)
    open_tab(page, "Grasp")
    page.get_by_role("button", name="cylinder", exact=True).click()
    wait_until(page, lambda: app.state.grasp.settings.case == "cylinder", what="the case")
    open_tab(page, "Hand")
    page.get_by_text("Grasp and actuator").first.click()  # a folder, closed at first
    page.get_by_role("button", name="spherical", exact=True).first.click()
    wait_until(page, lambda: app.state.hand.inputs.preset == "spherical", what="the preset")
    saved_inputs = app.state.inputs()
    open_tab(page, "Review")
    with page.expect_download(timeout=30_000) as download:
        page.get_by_role("button", name="Save review (JSON)").click()
    saved = tmp_path / "review.json"
    download.value.save_as(saved)
    data = json.loads(saved.read_text())
    assert data["grasp"]["settings"]["case"] == "cylinder"
    # the review changes: another case, another preset
    open_tab(page, "Grasp")
    page.get_by_role("button", name="sphere", exact=True).click()
    wait_until(page, lambda: app.state.grasp.settings.case == "sphere", what="the case")
    assert app.state.inputs() != saved_inputs
    open_tab(page, "Review")
    with page.expect_file_chooser(timeout=20_000) as chooser:  # as a person picks the file
        page.get_by_role("button", name=re.compile("^Load review")).click()
    chooser.value.set_files(str(saved))
    wait_until(page, lambda: app.state.inputs() == saved_inputs, what="the load")
    page.get_by_text(re.compile(r"loaded review\.json")).first.wait_for(timeout=20_000)
    open_tab(page, "Grasp")
    radius = labelled_box(page, "Cylinder radius (mm)")
    wait_until(page, lambda: radius.is_visible() and radius.input_value() == "7", what="the box")
    page.close()


def test_every_tour_step_shows_its_hand_and_words_and_leaving_restores_the_review(
    running_app, browser, tmp_path
) -> None:
    """A person who has played a closing in the Grasp tab takes the whole tour with Next: each
    step's heading and words are on the page and its hand is drawn (hiding it changes many
    pixels); leaving puts their view back as it was: the playback's final frame, the camera."""
    from app.tour import STEPS
    from tests.browser.pixels import screenshot_rgb

    app = running_app
    page = open_page(app, browser)
    _close_the_hand(app, page)
    session = guide_session(app, 0)
    assert session.grasp_panel.nodes.root.visible
    view = (slice(150, 760), slice(0, 860))  # the 3D view left of the panel, below the toasts
    before = settled_screenshot(page)
    open_tab(page, "Tour")
    page.get_by_role("button", name="Start the tour").click()
    for index, step in enumerate(STEPS):
        heading = f"Step {index + 1} of {len(STEPS)}: {step.title}"
        page.get_by_text(heading).first.wait_for(timeout=30_000)
        wait_until(
            page, lambda: "computing" not in session.tour.body.content, timeout=60,
            what="the step's words",
        )  # fmt: skip
        words = session.tour.body.content.replace("*", "").split(".")[0][:40]
        page.get_by_text(words).first.wait_for(timeout=20_000)
        page.wait_for_timeout(1500)
        shown = screenshot_rgb(page)
        page.screenshot(path=str(tmp_path / f"tour_step{index + 1}.png"))
        covers = {}
        for what, handle in (
            ("the step", session.tour.root),
            ("its hand", session.tour.hand.frame),
        ):
            handle.visible = False
            page.wait_for_timeout(700)
            hidden = screenshot_rgb(page)
            handle.visible = True
            covers[what] = int(changed_mask(shown[view], hidden[view]).sum())
        print(f"step {index + 1} ({step.key}): {covers}")
        assert covers["the step"] > 8000, (step.key, covers)
        if "links" in step.groups:  # the phalanges are drawn: the hand is on the screen
            assert covers["its hand"] > 8000, (step.key, covers)
        assert not session.grasp_panel.nodes.root.visible  # set aside while touring
        if index < len(STEPS) - 1:
            page.get_by_role("button", name="Next").click()
    page.get_by_role("button", name="Leave the tour").click()
    wait_until(page, lambda: not session.tour.active, what="leaving")
    open_tab(page, "Grasp")
    after = settled_screenshot(page)
    moved = changed_mask(before[view], after[view]).mean()
    print(f"after the tour, {moved:.4f} of the view differs from before it")
    assert moved < 0.01
    assert session.grasp_panel.nodes.root.visible
    page.close()

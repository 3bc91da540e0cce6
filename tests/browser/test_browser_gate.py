"""The access gate in a real browser (headless Chromium): the token URL opens the review."""

from __future__ import annotations

import re

from tests.test_gate import base


def test_a_real_browser_opens_the_token_url(gated_app, browser) -> None:
    """Chromium: the bare URL is refused (401); the token URL loads the page, its websocket is
    admitted through the cookie (the page opens it without the query) and the panel shows."""
    app = gated_app
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    console: list[str] = []
    page.on("console", lambda message: console.append(message.text))
    try:
        response = page.goto(base(app) + "/")
        assert response is not None and response.status == 401
        response = page.goto(app.url)
        assert response is not None and response.status == 200
        page.get_by_text(re.compile(r"^θ2 ")).first.wait_for(timeout=30_000)
        app.wait_for_sessions(1)
        # A reload of the bare address now carries the cookie.
        response = page.goto(base(app) + "/")
        assert response is not None and response.status == 200
        page.get_by_text(re.compile(r"^θ2 ")).first.wait_for(timeout=30_000)
        assert any("Connected" in line for line in console)
    finally:
        page.close()
    # A browser context without the cookie is refused again.
    other = browser.new_context()
    try:
        response = other.new_page().goto(base(app) + "/")
        assert response is not None and response.status == 401
    finally:
        other.close()

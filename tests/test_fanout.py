"""The pages' updates off the change's call (:mod:`app.fanout`, :meth:`FingervizApp._push`).

The renderer is driven with a slow render and a counter standing for the review state: a page
that is behind skips to the newest value, never shows an older value after a newer, loses no
update at the end of a burst, survives an exception; in the app, a closed page is skipped, the
change's call does not wait for the pages, and the state's lock is free while a page renders.
"""

from __future__ import annotations

import logging
import math
import threading
import time

import pytest

from app.fanout import PageFanout
from tests.conftest import PageClient


class Counter:
    """The "review state": a value that only grows."""

    def __init__(self) -> None:
        self.value = 0


def test_a_burst_coalesces_and_the_last_value_is_shown() -> None:
    state = Counter()
    shown: dict[str, list[int]] = {"a": [], "b": []}

    def render(page, parts):
        time.sleep(0.01)  # slower than the changes arrive
        shown[page].append(state.value)

    fanout = PageFanout(render)
    try:
        for value in range(1, 201):
            state.value = value
            fanout.mark(["a", "b"], "hand")
        assert fanout.flush(10.0)
    finally:
        fanout.stop()
    for page, values in shown.items():
        assert values[-1] == 200, (page, values[-5:])  # nothing lost at the end of the burst
        assert values == sorted(values), page  # never an older value after a newer one
        assert len(values) < 100, len(values)  # a page that was behind skipped values
    assert fanout.coalesced > 0


def test_a_mark_during_a_render_renders_again() -> None:
    state = Counter()
    started, release = threading.Event(), threading.Event()
    shown: list[int] = []

    def render(page, parts):
        if not shown and not started.is_set():
            started.set()
            release.wait(5.0)
        shown.append(state.value)

    fanout = PageFanout(render)
    try:
        state.value = 1
        fanout.mark(["a"], "hand")
        assert started.wait(5.0)
        assert fanout.pending()
        assert not fanout.flush(0.05)  # still rendering: flush reports the timeout
        state.value = 2
        fanout.mark(["a"], "hand")
        release.set()
        assert fanout.flush(5.0)
    finally:
        fanout.stop()
    assert len(shown) == 2 and shown[-1] == 2, shown  # rendered again, with the newest


def test_the_parts_are_kept_in_the_order_marked() -> None:
    seen = []
    gate = threading.Event()

    def render(page, parts):
        gate.wait(5.0)
        seen.append(parts)

    fanout = PageFanout(render)
    try:
        fanout.mark(["x"], "warm")  # the thread blocks on it while the next marks pile up
        time.sleep(0.05)
        fanout.mark(["a"], "coupled")
        fanout.mark(["a"], "hand")
        fanout.mark(["a"], "coupled")
        gate.set()
        assert fanout.flush(5.0)
    finally:
        fanout.stop()
    assert seen == [("warm",), ("coupled", "hand")]


def test_an_exception_is_logged_once_and_the_thread_carries_on(caplog) -> None:
    caplog.set_level(logging.ERROR, logger="fingerviz")
    shown = []

    def render(page, parts):
        if page == "bad":
            raise RuntimeError("boom")
        shown.append(page)

    fanout = PageFanout(render)
    try:
        fanout.mark(["bad", "good"], "hand")
        assert fanout.flush(5.0)
        fanout.mark(["good"], "hand")
        assert fanout.flush(5.0)
    finally:
        fanout.stop()
    assert shown == ["good", "good"]
    errors = [r for r in caplog.records if "boom" in r.getMessage()]
    assert len(errors) == 1 and "\n" not in errors[0].getMessage()


def test_forget_drops_a_pending_render_and_stop_ends_the_thread() -> None:
    gate = threading.Event()
    shown = []

    def render(page, parts):
        gate.wait(5.0)
        shown.append(page)

    fanout = PageFanout(render)
    fanout.mark(["first"], "hand")
    time.sleep(0.05)
    fanout.mark(["gone"], "hand")
    fanout.forget("gone")
    gate.set()
    assert fanout.flush(5.0)
    fanout.stop()
    assert shown == ["first"]
    assert not fanout._thread.is_alive()
    fanout.mark(["late"], "hand")  # after stop: ignored, no error
    assert shown == ["first"]


def test_the_change_returns_before_the_pages_and_they_catch_up(running_app) -> None:
    """In the app: while a page's render is held, a setter returns (the state's lock is not
    held by the render); once released, every page shows the newest state, and a closed
    page is skipped."""
    app = running_app
    with PageClient(app.url, count=3):
        first, second, third = app.wait_for_sessions(3)
        app.flush_pages()
        slider = {s: s.hand_panel.sliders["theta2"] for s in (first, second, third)}
        third.closed = True  # as after a disconnect: its panels are not touched any more
        before_third = slider[third].value
        with first.render_lock:  # the page thread blocks on this page
            app.state.set_joint("theta2", app.state.hand.inputs.q_array[0, 1] + 0.1)
            time.sleep(0.1)
            assert app.pages.pending()
            done = threading.Event()

            def change_again() -> None:
                app.state.set_joint("theta2", app.state.hand.inputs.q_array[0, 1] + 0.1)
                done.set()

            threading.Thread(target=change_again, daemon=True).start()
            assert done.wait(5.0), "a setter waited for a page's render"
        assert app.flush_pages(10.0)
        mean_deg = math.degrees(float(app.state.hand.inputs.q_array[:, 1].mean()))
        expected = pytest.approx(round(mean_deg, 1), abs=0.051)
        assert slider[first].value == expected
        assert slider[second].value == expected
        assert slider[third].value == before_third
        third.closed = False

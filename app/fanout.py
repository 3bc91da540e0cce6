"""The pages' updates, off the change's call: one renderer thread, coalesced per page.

A change of the shared review (a slider of one person) must reach every connected page's own
panels (its sliders, readouts, the map's marker, ...): a few milliseconds per page. Done inside
the change's call, fifty pages made every change wait for all fifty. Instead the change's call
updates the shared scene and only *marks* each page dirty for the part that changed ("hand",
"coupled", "grasp"); :class:`PageFanout`'s one thread renders the dirty pages one after the
other, each from the review state's newest snapshot as it reads it then. Hence:

* latest wins: a page that is behind skips the snapshots in between and shows the newest;
* never older after newer: one thread renders a page at a time, under that page's render lock,
  and each render reads the state then (snapshots only ever get newer);
* nothing lost at the end of a burst: a page marked while it is being rendered stays dirty
  and is rendered again;
* a closed page is skipped; an exception of one page's render is logged (one line) and the
  thread carries on; the review state's lock is never held while rendering (before each page
  the thread waits until no change holds it, then lets it go: a change's own call does not
  share the interpreter with the renders).

One thread, not a pool: the renders are Python under the GIL on a machine with few cores, and
one thread keeps a page's renders ordered without further locking. (A pool, or rendering on
viser's event loop, has not been measured against it; ``tests/benchmarks/bench_load.py``
prints what the one thread costs: its "all pages" columns.) :meth:`PageFanout.flush` waits
until every page is up to date (tests, the benchmark, anything that needs the pages settled).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Hashable

LOG = logging.getLogger("fingerviz")

#: ``render(page, parts)``: bring ``page`` up to date for ``parts`` (in the order marked).
Render = Callable[[Hashable, tuple[str, ...]], None]


class PageFanout:
    """``PageFanout(render)``; :meth:`mark` pages dirty, the thread calls ``render`` for them."""

    def __init__(
        self,
        render: Render,
        name: str = "fingerviz-pages",
        wait_turn: Callable[[], None] | None = None,
    ) -> None:
        """``wait_turn()``: called before each page's render, not holding anything; it may
        block until a change under way has finished (the app waits for the review state's
        lock to be free, and releases it at once), so that a change's own call does not
        compete with the pages' renders for the interpreter."""
        self._render = render
        self._wait_turn = wait_turn
        self._cond = threading.Condition()
        self._dirty: dict[Hashable, dict[str, None]] = {}  # page -> parts (ordered sets)
        self._rendering: Hashable | None = None
        self._stopped = False
        #: how many page renders ran, and how many marks were folded into a pending render
        self.renders = 0
        self.coalesced = 0
        #: monotonic time when the last render handed its page's messages over (benchmark)
        self.last_render_end = 0.0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def mark(self, pages: list[Hashable], part: str) -> None:
        """``pages`` need ``part`` shown again (returns at once)."""
        with self._cond:
            if self._stopped:
                return
            for page in pages:
                parts = self._dirty.setdefault(page, {})
                if part in parts:
                    self.coalesced += 1
                parts[part] = None
            self._cond.notify_all()

    def forget(self, page: Hashable) -> None:
        """Drop ``page``'s pending render (it closed)."""
        with self._cond:
            self._dirty.pop(page, None)

    def pending(self) -> bool:
        with self._cond:
            return bool(self._dirty) or self._rendering is not None

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait until no page is dirty or being rendered; False if ``timeout`` s passed first.
        Called from the renderer thread itself it returns at once (it cannot wait for itself)."""
        if threading.current_thread() is self._thread:
            return True
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._dirty or self._rendering is not None:
                left = deadline - time.monotonic()
                if left <= 0.0 or self._stopped:
                    return False
                self._cond.wait(left)
            return True

    def stop(self, timeout: float = 2.0) -> None:
        with self._cond:
            self._stopped = True
            self._dirty.clear()
            self._cond.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._dirty and not self._stopped:
                    self._cond.wait()
                if self._stopped:
                    self._cond.notify_all()
                    return
                self._rendering = True  # flush() waits from the mark on, not only the render
            if self._wait_turn is not None:
                try:
                    self._wait_turn()
                except Exception as error:
                    LOG.error("waiting for a page update's turn failed: %r", error)
            with self._cond:
                if self._stopped or not self._dirty:
                    self._rendering = None
                    self._cond.notify_all()
                    continue
                page = next(iter(self._dirty))
                parts = tuple(self._dirty.pop(page))
                self._rendering = page
            try:
                self._render(page, parts)
            except Exception as error:  # one page's failure must not stop the others'
                LOG.error("updating a page (%s) failed: %r", ", ".join(parts), error)
            finally:
                with self._cond:
                    self._rendering = None
                    self.renders += 1
                    self.last_render_end = time.monotonic()
                    self._cond.notify_all()


__all__ = ["PageFanout"]

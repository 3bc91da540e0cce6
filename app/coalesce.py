"""Latest wins: a burst of events from a live control (a slider being dragged) runs its work
for the newest value only.

viser runs each GUI callback on a thread of its pool as the browser's updates arrive; while a
drag's change is being computed and pushed, more updates of the same slider arrive. Each would
queue behind the review state's lock and push a pose that is already stale, and the page would
lag further and further behind the mouse. :class:`LatestWins` runs the work once at a time; an
event that arrives meanwhile only asks for one more run, which reads the control's value then
(viser stores a widget's newest value before it calls the callbacks). The last value of a burst
is always applied; the ones in between are dropped.
"""

from __future__ import annotations

import threading
from collections.abc import Callable


class LatestWins:
    """``LatestWins(work)()``: run ``work()`` now, or, if a run is under way on another thread,
    once more after it (however many events arrive meanwhile). ``work`` reads the newest value
    itself and should not raise (wrap it in :func:`app.errors.guarded`); if it does, the
    exception reaches the caller of the run that raised and the next event runs again."""

    def __init__(self, work: Callable[[], object]) -> None:
        self._work = work
        self._lock = threading.Lock()
        self._running = False
        self._again = False
        #: how many events were folded into a later run (for tests and the benchmark)
        self.dropped = 0

    def __call__(self) -> None:
        with self._lock:
            if self._running:
                if self._again:
                    self.dropped += 1
                self._again = True
                return
            self._running = True
        try:
            while True:
                self._work()
                with self._lock:
                    if not self._again:
                        self._running = False
                        return
                    self._again = False
        except BaseException:
            with self._lock:
                self._running = False
                self._again = False
            raise


__all__ = ["LatestWins"]

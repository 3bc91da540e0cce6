"""The closing of the hand, off the GUI thread: one worker, the latest request wins, Cancel.

A closing takes 0.1 s (the sphere case) to tens of seconds (a mesh of thousands of triangles),
so a GUI callback never runs it: :meth:`GraspService.request` hands it to the worker thread and
returns at once. A new request cancels the one running (the core checks its cancel flag between
steps, :class:`kinematics.grasp.ClosingCancelled`) and replaces any waiting one; :meth:`cancel`
stops whatever runs. The worker never holds the review state's lock while it computes; its
listener gets the progress (throttled) and the outcome, and puts a finished result into the
state (:meth:`app.state.ReviewState.set_grasp_result`, which drops a stale one).
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field

from kinematics.grasp import ClosingCancelled
from kinematics.hand import HandParams

from .grasp_state import GraspResult, GraspSettings, run_closing
from .inputs import translate_core_message

LOG = logging.getLogger("fingerviz")

#: The progress is told at most this often (s), and always at the start and the end.
PROGRESS_INTERVAL_S = 0.1


@dataclass(frozen=True, eq=False)
class GraspJob:
    """One request: close ``fingers`` ((0, 1, 2) the hand, or one finger) on ``settings`` with
    the hand ``params``, asked by ``requester``."""

    number: int
    settings: GraspSettings
    params: HandParams
    fingers: tuple[int, ...]
    requester: Hashable
    cancel: threading.Event = field(default_factory=threading.Event, repr=False)
    created: float = field(default_factory=time.perf_counter)

    def what(self) -> str:
        return "the hand" if self.fingers == (0, 1, 2) else f"finger {self.fingers[0] + 1}"


@dataclass(frozen=True, eq=False)
class GraspOutcome:
    """How a job ended: a result, a refusal (the core's reason, in the GUI's units), an error
    (a bug, logged), or cancelled."""

    job: GraspJob
    result: GraspResult | None = None
    refusal: str = ""
    error: str = ""
    cancelled: bool = False
    seconds: float = 0.0  # from the request to the end


class GraspListener:
    """What the service tells (both run on the worker thread)."""

    def grasp_progress(self, job: GraspJob, done: int, total: int) -> None: ...

    def grasp_finished(self, outcome: GraspOutcome) -> None: ...


class GraspService:
    """Runs closings on one worker thread; the latest request wins."""

    def __init__(
        self,
        listener: GraspListener | None = None,
        run: Callable[..., GraspResult] = run_closing,
    ) -> None:
        self._listener = listener or GraspListener()
        self._run = run
        self._numbers = itertools.count(1)
        self._condition = threading.Condition()
        self._pending: GraspJob | None = None
        self._running: GraspJob | None = None
        self._delivering = 0
        self._stopped = False
        self.finished = 0  # outcomes delivered (tests)
        self._thread = threading.Thread(target=self._work, name="fingerviz-grasp", daemon=True)
        self._thread.start()

    def request(
        self,
        settings: GraspSettings,
        params: HandParams,
        fingers: tuple[int, ...],
        requester: Hashable,
    ) -> GraspJob:
        """Queue a closing; the one running and any waiting are cancelled (latest wins)."""
        job = GraspJob(next(self._numbers), settings, params, tuple(fingers), requester)
        with self._condition:
            for old in (self._pending, self._running):
                if old is not None:
                    old.cancel.set()
            self._pending = job
            self._condition.notify_all()
        return job

    def cancel(self) -> GraspJob | None:
        """Stop the running and the waiting closing; returns the job that was stopped."""
        with self._condition:
            stopped = None
            for job in (self._pending, self._running):
                if job is not None and not job.cancel.is_set():
                    job.cancel.set()
                    stopped = job
            return stopped

    def cancel_unless(self, settings: GraspSettings, params: HandParams) -> None:
        """Cancel the closings of other settings or another hand (they would be stale)."""
        with self._condition:
            for job in (self._pending, self._running):
                if job is not None and (job.settings != settings or job.params != params):
                    job.cancel.set()

    @property
    def current(self) -> GraspJob | None:
        """The job running or waiting (the newest), if any and not cancelled."""
        with self._condition:
            for job in (self._pending, self._running):
                if job is not None and not job.cancel.is_set():
                    return job
            return None

    def _idle(self) -> bool:
        return self._pending is None and self._running is None and self._delivering == 0

    @property
    def busy(self) -> bool:
        with self._condition:
            return not self._idle()

    def wait_idle(self, timeout: float = 60.0) -> bool:
        """Block until nothing runs, waits or is being delivered (tests)."""
        with self._condition:
            return self._condition.wait_for(self._idle, timeout)

    def stop(self) -> None:
        with self._condition:
            self._stopped = True
            for job in (self._pending, self._running):
                if job is not None:
                    job.cancel.set()
            self._condition.notify_all()
        self._thread.join(5.0)

    # -- the worker -------------------------------------------------------------------------
    def _work(self) -> None:
        while True:
            with self._condition:
                self._condition.wait_for(lambda: self._stopped or self._pending is not None)
                if self._stopped:
                    return
                job, self._pending = self._pending, None
                self._running = job
            outcome = self._execute(job)
            with self._condition:
                self._running = None
                self._delivering += 1
            try:
                self._listener.grasp_finished(outcome)
            except Exception:
                LOG.error("delivering the closing of %s failed", job.what(), exc_info=True)
            with self._condition:
                self._delivering -= 1
                self.finished += 1
                self._condition.notify_all()

    def _execute(self, job: GraspJob) -> GraspOutcome:
        last = [0.0]

        def progress(done: int, total: int) -> None:
            now = time.perf_counter()
            if done in (0, total) or now - last[0] >= PROGRESS_INTERVAL_S:
                last[0] = now
                try:
                    self._listener.grasp_progress(job, done, total)
                except Exception:
                    LOG.error("showing the closing's progress failed", exc_info=True)

        def seconds() -> float:
            return time.perf_counter() - job.created

        if job.cancel.is_set():
            return GraspOutcome(job, cancelled=True, seconds=seconds())
        try:
            result = self._run(job.settings, job.params, job.fingers, progress=progress,
                               cancel=job.cancel, requester=str(job.requester))  # fmt: skip
        except ClosingCancelled:
            return GraspOutcome(job, cancelled=True, seconds=seconds())
        except ValueError as error:  # the core refuses the request (e.g. an intersection)
            text = translate_core_message(str(error))
            return GraspOutcome(job, refusal=text, seconds=seconds())
        except Exception as error:
            LOG.error("closing %s failed", job.what(), exc_info=True)
            return GraspOutcome(
                job, error=f"{type(error).__name__}: {error} (logged on the server)",
                seconds=seconds(),
            )  # fmt: skip
        return GraspOutcome(job, result=result, seconds=seconds())


__all__ = ["GraspJob", "GraspListener", "GraspOutcome", "GraspService"]

"""Latest wins (app/coalesce.py): a burst of events runs the work for the newest value, never
two runs at once, and the last value of a burst is always applied."""

from __future__ import annotations

import threading
import time

import pytest

from app.coalesce import LatestWins


def test_a_burst_during_a_run_gives_one_more_run_with_the_newest_value():
    value = [0]
    applied: list[int] = []
    started = threading.Event()
    release = threading.Event()

    def work() -> None:
        applied.append(value[0])
        if len(applied) == 1:
            started.set()
            release.wait(5)

    coalesced = LatestWins(work)
    first = threading.Thread(target=coalesced)
    first.start()
    assert started.wait(5)
    for v in range(1, 6):  # five events while the first run is under way
        value[0] = v
        coalesced()  # returns at once: folded into the run in progress
    release.set()
    first.join(5)
    assert applied == [0, 5]
    assert coalesced.dropped == 4


def test_runs_never_overlap_and_the_last_value_always_lands():
    value = [0]
    active = [0]
    overlaps = []
    applied: list[int] = []

    def work() -> None:
        active[0] += 1
        overlaps.append(active[0])
        time.sleep(0.002)
        applied.append(value[0])
        active[0] -= 1

    coalesced = LatestWins(work)
    lock = threading.Lock()

    def event(v: int) -> None:
        with lock:
            value[0] = max(value[0], v)
        coalesced()

    threads = [threading.Thread(target=event, args=(v,)) for v in range(1, 41)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(5)
    assert max(overlaps) == 1
    assert applied[-1] == 40
    assert len(applied) < 40  # some events were folded


def test_an_exception_ends_the_run_and_the_next_event_runs_again():
    calls = []

    def work() -> None:
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("boom")

    coalesced = LatestWins(work)
    with pytest.raises(RuntimeError, match="boom"):
        coalesced()
    coalesced()
    assert len(calls) == 2

"""Load on a running app: many websocket pages, some of them changing the review, in a separate
process (so that the pages' decoding does not share the server's interpreter), and the
server-side figures taken in the server's process.

Used by ``tests/benchmarks/bench_load.py`` (50 pages, the soak) and ``tests/test_soak.py`` (the
30-second soak of CI). The server side is measured by :class:`ServerProbe`, in the process that
runs the :class:`app.server.FingervizApp`: the time of every change the review state handles
(the setter's call: validate, recompute with the core, tell every listener, i.e. the shared
scene and each connected person's panels), its resident memory and its scene node count.

The pages (:func:`run_pages`, run as ``python -m tests.loadgen ...`` by :class:`Pages`) are
:class:`tests.wspage.WsPage`s: the driving ones decode what they receive (they need the GUI's
components to move them), the others only count the bytes, as a browser tab receives them.
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import os
import random
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

#: The review state's setters a page's changes go through (the ones a load drives).
TIMED_SETTERS = ("set_joint", "set_f10", "apply_grasp", "reset_hand", "set_coupled")
#: What a soak's pages move: the hand's four sliders (labels as the page shows them with all
#: three fingers selected, the default), the grasp preset buttons and "Reset to home".
SLIDERS = ("θ1 mean of 3 (°)", "θ2 mean of 3 (°)", "θ6 mean of 3 (°)", "θ7 mean of 3 (°)")
GRASP_BUTTONS = "Grasp"
RESET_BUTTON = "Reset to home"


def component(page, label: str, timeout: float = 300.0) -> dict:
    """The GUI component of ``page`` labelled exactly ``label`` (waits for it)."""
    deadline = time.monotonic() + timeout
    while True:
        with page._lock:
            found = page.components.get(label)
        if found is not None:
            return found
        if time.monotonic() > deadline:
            raise AssertionError(f"no GUI component labelled {label!r}")
        time.sleep(0.05)


def rss_mb() -> float:
    """Resident memory of this process, MB (Linux /proc)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def percentiles(seconds: list[float]) -> dict[str, float]:
    """Median and 95th percentile in ms (NaN for no samples) and the count."""
    ms = np.asarray(seconds, dtype=float) * 1e3
    if ms.size == 0:
        return {"median": float("nan"), "p95": float("nan"), "n": 0}
    return {"median": float(np.median(ms)), "p95": float(np.percentile(ms, 95)), "n": int(ms.size)}


class ServerProbe:
    """Times every call of the review state's :data:`TIMED_SETTERS` (wrapping them on the
    instance, which is what the panels call) and counts the scene's nodes.

    Two times per change: the setter's call (validate, recompute, the shared scene's push, and
    marking the pages dirty: what the person's callback waits for), and from the setter's start
    until every page's update has been handed to viser (:meth:`FingervizApp.flush_pages`
    returns, measured by a watcher thread: the pages' work is not hidden)."""

    def __init__(self, app) -> None:
        self.app = app
        self._lock = threading.Lock()
        self.samples: list[tuple[float, float]] = []  # (monotonic end, seconds)
        self.page_samples: list[float] = []  # s from a setter's start until the pages settled
        self._starts: list[float] = []
        self._wake = threading.Event()
        self._stop = False
        self._watcher = threading.Thread(target=self._watch, daemon=True)
        self._watcher.start()
        state = app.state
        for name in TIMED_SETTERS:
            setattr(state, name, self._timed(getattr(state, name)))

    def _timed(self, setter):
        @functools.wraps(setter)
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return setter(*args, **kwargs)
            finally:
                end = time.perf_counter()
                with self._lock:
                    self.samples.append((time.monotonic(), end - start))
                    self._starts.append(start)
                self._wake.set()

        return timed

    def _watch(self) -> None:
        while not self._stop:
            self._wake.wait(0.5)
            self._wake.clear()
            with self._lock:
                starts, self._starts = self._starts, []
            if not starts:
                continue
            self.app.flush_pages(60.0)
            settled = time.perf_counter()
            with self._lock:  # a burst's changes all settle with its last page update
                self.page_samples.extend(settled - start for start in starts)

    def take(self) -> list[float]:
        """The setters' durations (s) recorded since the last take."""
        with self._lock:
            taken = [seconds for _, seconds in self.samples]
            self.samples.clear()
        return taken

    def take_pages(self) -> list[float]:
        """s from each setter's start until every page's update was handed to viser, since
        the last take (waits for the pages to settle first)."""
        self.app.flush_pages(60.0)
        time.sleep(0.05)
        with self._lock:
            taken, self.page_samples = self.page_samples, []
        return taken

    def node_counts(self) -> tuple[int, int]:
        """(nodes of the shared scene, nodes of all the sessions' own scenes)."""
        shared = len(self.app.server.scene._handle_from_node_name)
        own = sum(len(s.client.scene._handle_from_node_name) for s in self.app.session_list())
        return shared, own

    @staticmethod
    def rss_mb() -> float:
        gc.collect()
        return rss_mb()


class Pages:
    """``count`` pages of ``url`` in a child process (:func:`run_pages`); ``drivers`` of them
    change the review. ``result()`` waits for the process and returns its JSON report."""

    def __init__(self, url: str, count: int, drivers: int, mode: str, **options: object) -> None:
        args = [sys.executable, "-m", "tests.loadgen", url, "--count", str(count),
                "--drivers", str(drivers), "--mode", mode]  # fmt: skip
        for key, value in options.items():
            args += [f"--{key.replace('_', '-')}", str(value)]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        self.process = subprocess.Popen(
            args, cwd=ROOT, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )

    def wait_ready(self, timeout: float = 300.0) -> None:
        """Wait for the child's "ready" line (every page connected and its GUI received)."""
        deadline = time.monotonic() + timeout
        assert self.process.stdout is not None
        while time.monotonic() < deadline:
            line = self.process.stdout.readline()
            if not line:
                raise RuntimeError(f"the pages' process ended early ({self.process.wait()})")
            if line.strip() == "ready":
                return
        raise TimeoutError("the pages did not get ready")

    def go(self) -> None:
        """Start the changes (after the server side reset its counters)."""
        assert self.process.stdin is not None
        self.process.stdin.write("go\n")
        self.process.stdin.flush()

    def result(self, timeout: float = 3600.0) -> dict:
        out, _ = self.process.communicate(timeout=timeout)
        if self.process.returncode != 0:
            raise RuntimeError(f"the pages' process failed ({self.process.returncode})")
        return json.loads(out.strip().splitlines()[-1])


def run_sweep(app, probe: ServerProbe, count: int, changes: int, interval: float) -> dict:
    """``count`` pages (one driving the θ2 slider ``changes`` times) against ``app``: the server
    side's handling of each change (ms), the driver's first frame after each (ms) and the bytes
    per change of the driver and of one passive page."""
    pages = Pages(app.url, count, 1, "sweep", changes=changes, interval=interval)
    pages.wait_ready()
    probe.take()  # what connecting did is not a change
    probe.take_pages()
    pages.go()
    report = pages.result()
    server = probe.take()
    pages_settled = probe.take_pages()
    _wait_sessions(app, 0)
    return {
        "count": count,
        "server": percentiles(server),
        "pages": percentiles(pages_settled),
        "reply": percentiles(report["replies"]),
        "driver_bytes": report["driver_bytes"],
        "passive_bytes": report["passive_bytes"],
    }


def _wait_sessions(app, count: int, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while len(app.session_list()) != count and time.monotonic() < deadline:
        time.sleep(0.1)


def run_soak(
    app,
    probe: ServerProbe,
    seconds: float,
    clients: int = 5,
    interval: float = 0.3,
    sample_every: float = 5.0,
    warmup: float = 5.0,
    seed: int = 12,
) -> dict:
    """``clients`` pages each making a random change about every ``interval`` s for
    ``warmup + seconds`` s. Every ``sample_every`` s after the warm-up: the server's resident
    memory (after a garbage collection), its scene node counts (shared, the sessions' own) and
    the handling times of the changes of that window. Returns the samples and the pages'
    report."""
    pages = Pages(app.url, clients, clients, "soak", seconds=warmup + seconds,
                  interval=interval, seed=seed)  # fmt: skip
    pages.wait_ready()
    probe.take()
    pages.go()
    time.sleep(warmup)
    probe.take()
    samples = []
    start = time.monotonic()
    next_at = start

    def sample() -> dict:
        return {
            "t": time.monotonic() - start,
            "rss_mb": probe.rss_mb(),
            "nodes": probe.node_counts(),
            "handling": percentiles(probe.take()),
        }

    while True:
        samples.append(sample())
        if samples[-1]["t"] >= seconds - 1e-6 or pages.process.poll() is not None:
            break
        next_at += sample_every
        time.sleep(max(0.0, min(next_at, start + seconds) - time.monotonic()))
    report = pages.result()
    _wait_sessions(app, 0)
    rss = [sample["rss_mb"] for sample in samples]
    return {
        "samples": samples,
        "sent": report["sent"],
        "rss_growth_mb": rss[-1] - rss[0],
        "rss_max_growth_mb": max(rss) - rss[0],
        "node_counts": sorted({tuple(sample["nodes"]) for sample in samples}),
    }


def _counting_page_class():
    from tests.wspage import WsPage

    class CountingPage(WsPage):
        """A page that only counts what it receives (a browser tab's traffic, undecoded)."""

        def _take(self, frame: bytes) -> None:
            with self._lock:
                self.frames += 1
                self.bytes += len(frame)

    return CountingPage


def _gui_update(uuid: str, value: object) -> bytes:
    import msgspec
    from viser import _messages

    message = _messages.GuiUpdateMessage(uuid=uuid, updates={"value": value})
    return msgspec.msgpack.encode(message.as_serializable_dict())


def _send(page, data: bytes) -> None:
    page._loop.call_soon_threadsafe(page._outbox.put_nowait, data)


def _wait_new_frame(page, frames_before: int, timeout: float = 10.0) -> float | None:
    """Seconds until ``page`` received a frame after ``frames_before`` (None on timeout)."""
    start = time.perf_counter()
    while time.perf_counter() - start < timeout:
        with page._lock:
            if page.frames > frames_before:
                return time.perf_counter() - start
        time.sleep(0.0005)
    return None


def sweep(driver, passive, changes: int, interval: float) -> dict:
    """The driver moves the θ2 slider ``changes`` times, one change every ``interval`` s,
    alternating between two ends of its range so each is a real change; per change: the time to
    the driver's first frame after it, and the bytes the driver and one passive page receive."""
    slider = component(driver, SLIDERS[1])
    low, high = float(slider["props"]["min"]), float(slider["props"]["max"])
    values = np.round(np.linspace(low + 0.2 * (high - low), high - 0.2 * (high - low), changes), 1)
    values[1::2] = values[1::2][::-1]
    replies: list[float] = []
    driver.settle(0.5)
    bytes0 = (driver.bytes, passive.bytes if passive is not None else 0)
    for value in values:
        frames = driver.frames
        started = time.perf_counter()
        _send(driver, _gui_update(slider["uuid"], float(value)))
        reply = _wait_new_frame(driver, frames)
        if reply is not None:
            replies.append(reply)
        time.sleep(max(0.0, interval - (time.perf_counter() - started)))
    driver.settle(0.5)
    if passive is not None:
        passive.settle(0.5)
    return {
        "replies": replies,
        "driver_bytes": (driver.bytes - bytes0[0]) / changes,
        "passive_bytes": None if passive is None else (passive.bytes - bytes0[1]) / changes,
    }


def soak(drivers, seconds: float, interval: float, seed: int) -> dict:
    """Each driver makes a random change every ``interval`` s on average for ``seconds``: one
    of the four sliders to a random value within its range (most changes), a grasp preset, or
    "Reset to home". Returns the count of changes sent."""
    rng = random.Random(seed)
    deadline = time.monotonic() + seconds
    sent = [0] * len(drivers)

    def drive(index: int, page) -> None:
        local = random.Random(rng.random())
        sliders = [component(page, label) for label in SLIDERS]
        grasp = component(page, GRASP_BUTTONS)
        reset = component(page, RESET_BUTTON)
        while time.monotonic() < deadline:
            roll = local.random()
            if roll < 0.85:
                slider = local.choice(sliders)
                low, high = float(slider["props"]["min"]), float(slider["props"]["max"])
                value = round(local.uniform(low, high), 1)
                _send(page, _gui_update(slider["uuid"], value))
            elif roll < 0.97:
                options = list(grasp["props"]["options"])
                _send(page, _gui_update(grasp["uuid"], local.choice(options)))
            else:
                _send(page, _gui_update(reset["uuid"], True))
            sent[index] += 1
            time.sleep(local.uniform(0.5, 1.5) * interval)

    threads = [
        threading.Thread(target=drive, args=(i, page), daemon=True)
        for i, page in enumerate(drivers)
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(seconds + 60)
    for page in drivers:
        page.settle(0.5)
    return {"sent": sent}


def run_pages(argv: list[str] | None = None) -> int:
    """The child process: connect the pages, print "ready", wait for "go", run, print JSON."""
    parser = argparse.ArgumentParser(prog="python -m tests.loadgen")
    parser.add_argument("url")
    parser.add_argument("--count", type=int, default=1)
    parser.add_argument("--drivers", type=int, default=1)
    parser.add_argument("--mode", choices=("sweep", "soak"), default="sweep")
    parser.add_argument("--changes", type=int, default=100)
    parser.add_argument("--interval", type=float, default=0.15)
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--seed", type=int, default=12)
    args = parser.parse_args(argv)
    from tests.wspage import WsPage

    counting = _counting_page_class()
    drivers = [WsPage(args.url) for _ in range(args.drivers)]
    others = [counting(args.url) for _ in range(args.count - args.drivers)]
    for page in [*drivers, *others]:
        page.__enter__()
    try:
        for page in drivers:
            for label in (*SLIDERS, GRASP_BUTTONS, RESET_BUTTON):
                component(page, label)
        for page in [*drivers, *others]:
            page.settle(0.5, timeout=300.0)
        print("ready", flush=True)
        if sys.stdin.readline().strip() != "go":
            return 2
        if args.mode == "sweep":
            report = sweep(drivers[0], others[0] if others else None, args.changes, args.interval)
        else:
            report = soak(drivers, args.seconds, args.interval, args.seed)
        report["bytes"] = [page.bytes for page in [*drivers, *others]]
    finally:
        for page in [*drivers, *others]:
            page.__exit__(None, None, None)
    print(json.dumps(report), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(run_pages())

"""Benchmark of the app: where the time of a slider change goes, and start-up.

Run from the repository root (needs Debian's Chromium at /usr/bin/chromium)::

    python tests/benchmarks/bench_app.py                       # this tree
    python tests/benchmarks/bench_app.py --quick               # fewer repeats
    python tests/benchmarks/bench_app.py --baseline OLD_TREE   # and a previous checkout, same run

Prints, in one run (for this tree and, with ``--baseline``, beside it the same measurements of
another checkout of the project, e.g. ``git worktree add /tmp/old <commit>``, with the ratio;
each phase runs in a fresh process per tree, the trees alternating ``--rounds`` times, and the
samples are pooled):

1. the reference: the core's own work for one change (``finger_geometry`` and
   ``contact_forces`` of the three fingers), median; server figures are also given as a
   multiple of it, which makes them comparable on a loaded machine;
2. server side: the time to handle one theta2 change (the slider's callback: validate,
   recompute with the core, update the shared scene and the page's GUI), median and 95th
   percentile over N changes of one finger with one page connected (a websocket client that
   receives and decodes every message, as a browser tab does); the same for all three fingers,
   and for one finger with 10 pages connected (target: median <= 5 ms for one finger);
3. the bytes one page receives per theta2 change (which moves the stability map's marker);
4. in a real browser (headless Chromium, SwiftShader): from the page's input event of a new
   theta2 (typed in the slider's number box) to the second animation frame after the page
   applied the server's reply, split into input -> reply applied (server, websocket, the page's
   message handling) and reply -> frame (the page's React update and WebGL rendering), median
   over N changes (target: median <= 100 ms); the first part split again at the moment the
   server's slider callbacks get the value (page and server read the same wall clock): the
   page's sending and the websocket in, then the server's work, the websocket out and viser's
   client applying the messages;
5. start-up: ``python -m app`` from process start to its serving line, and from opening the
   page to the first frame that shows the hand (target <= 5 s);
6. the machine's load average around each phase (2 cores shared with others: wall times grow
   with it; the server's CPU time per change, also printed, does not).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

CHROMIUM = os.environ.get("FINGERVIZ_CHROMIUM", "/usr/bin/chromium")
#: The browser tests' flags (tests/browser/conftest.py), repeated so that this script runs in a
#: baseline checkout whose tests may differ.
FLAGS = [
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]

# The page records: its own input event of the change (t0), every DOM mutation after it (the
# reply applied: the readout changes with every theta2), and the second animation frame after
# the first mutation (the frame that shows the change). viser's client reads its websocket in a
# Web Worker, which a page script cannot hook reliably, so the DOM stands for the reply.
INIT_SCRIPT = """
window.__frames = [];
window.__t0 = null;
window.__t0_epoch = null;
document.addEventListener("input", () => {
  if (window.__t0 === null) {
    window.__t0 = performance.now();
    window.__t0_epoch = performance.timeOrigin + window.__t0;  // ms since 1970, as time.time()
  }
}, true);
window.addEventListener("DOMContentLoaded", () => {
  new MutationObserver(() => {
    const t = performance.now();
    requestAnimationFrame(() => requestAnimationFrame((f) => window.__frames.push([t, f])));
  }).observe(document.body, {subtree: true, childList: true, characterData: true});
});
"""
#: [input -> first mutation, first mutation -> its second frame, the input's epoch time] in ms
#: (null if not seen).
SPLIT = """() => {
  if (window.__t0 === null) return null;
  const after = window.__frames.filter(([t, f]) => t >= window.__t0);
  if (after.length === 0) return null;
  const first = Math.min(...after.map(([t, f]) => t));
  return [first - window.__t0, after.find(([t, f]) => t === first)[1] - first, window.__t0_epoch];
}"""
#: The first changes after a page connects are slow (shaders and code paths warming up in the
#: software renderer, and viser's adaptive pixel ratio settling, which resizes the canvas);
#: they are made but not counted.
WARM_UP = 12


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def summary(seconds: list[float]) -> dict:
    ms = np.asarray(seconds, dtype=float) * 1e3
    if ms.size == 0:
        return {"median": float("nan"), "p95": float("nan"), "n": 0}
    return {"median": float(np.median(ms)), "p95": float(np.percentile(ms, 95)), "n": int(ms.size)}


class Pages:
    """``count`` websocket pages (they report a camera, as a browser tab does, and receive
    every message); ``bytes[i]`` counts what page i received."""

    def __init__(self, url: str, count: int) -> None:
        self.url = url.replace("http://", "ws://")
        self.count = count
        self.bytes = [0] * count
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> Pages:
        self._thread.start()
        assert self._ready.wait(30), "the websocket pages did not connect"
        time.sleep(2.0)  # let the initial scene and panels arrive
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(10)

    def settle(self, quiet: float = 0.25) -> None:
        last, since = sum(self.bytes), time.monotonic()
        while time.monotonic() - since < quiet:
            time.sleep(0.02)
            if sum(self.bytes) != last:
                last, since = sum(self.bytes), time.monotonic()

    def _run(self) -> None:
        import msgspec
        import viser
        import websockets
        from viser import _messages

        camera = msgspec.msgpack.encode(
            _messages.ViewerCameraMessage(
                wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.3, -0.3, 0.3), fov=math.radians(50.0),
                near=0.01, far=100.0, image_height=800, image_width=880,
                look_at=(0.0, 0.0, 0.05), up_direction=(0.0, 0.0, 1.0),
            ).as_serializable_dict()
        )  # fmt: skip
        connected = [0]

        async def one(index: int) -> None:
            async with websockets.connect(
                self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
            ) as ws:
                await ws.send(camera)
                connected[0] += 1
                if connected[0] == self.count:
                    self._ready.set()
                while not self._stop.is_set():
                    try:
                        frame = await asyncio.wait_for(ws.recv(), timeout=0.1)
                    except asyncio.TimeoutError:
                        continue
                    self.bytes[index] += len(frame)

        async def main() -> None:
            await asyncio.gather(*(one(i) for i in range(self.count)))

        asyncio.run(main())


def hand_panel(app):
    """The hand panel a slider change goes through: the page's own (a session per page) or,
    in a checkout where the panel is shared, the server's."""
    if hasattr(app, "hand_panel"):
        return app.hand_panel
    deadline = time.monotonic() + 20
    while not app.sessions:
        assert time.monotonic() < deadline, "no session was built for the page"
        time.sleep(0.05)
    return next(iter(app.sessions.values())).hand_panel


def core_floor(n: int) -> list[float]:
    """The core's work for one change: finger_geometry and contact_forces, three fingers."""
    from kinematics.hand import HandParams, grasp_configuration
    from kinematics.spherical_finger import contact_forces, finger_geometry

    params = HandParams()
    q = np.array(grasp_configuration("neutral", params))
    times = []
    for i in range(n + 20):
        q = q.copy()  # the core may mark the array it was given read-only
        q[0, 1] = math.radians(-150.0 + 80.0 * (i % 7) / 7.0)
        start = time.perf_counter()
        finger_geometry(q, params.finger)
        contact_forces(q, params.finger)
        if i >= 20:
            times.append(time.perf_counter() - start)
    return times


def slider_sweep(panel, n: int, finger_label: str, pages: Pages | None = None):
    """Time ``n`` theta2 changes through the slider's own callbacks; bytes per change."""
    panel.finger.value = finger_label
    slider = panel.sliders["theta2"]
    low, high = max(slider.min, -150.0), min(slider.max, -60.0)
    values = np.round(np.linspace(low, high, n), 1)
    values[1::2] = values[1::2][::-1]  # alternate ends: every change is a real change
    times, sent = [], []
    cpu = slider_sweep.cpu = []  # the handling thread's CPU time (insensitive to other load)
    for value in values:
        before = sum(pages.bytes[:1]) if pages is not None else 0
        start, start_cpu = time.perf_counter(), time.thread_time()
        slider.value = float(value)
        times.append(time.perf_counter() - start)
        cpu.append(time.thread_time() - start_cpu)
        if pages is not None and len(sent) < 20:
            pages.settle(0.15)
            sent.append(pages.bytes[0] - before)
    return times, sent


def browser_latency(app, repeats: int) -> list[tuple[float, float, float]]:
    """[input -> reply applied, reply applied -> frame, input -> the server has it] (s) per
    change. The last one compares the page's clock with the server's (both the machine's wall
    clock, ``performance.timeOrigin`` and ``time.time()``): the moment viser hands the slider's
    new value to the callbacks, seen by one more callback of the slider (viser runs each of a
    widget's callbacks on its pool as the update arrives)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.add_init_script(INIT_SCRIPT)
        console: list[str] = []
        page.on("console", lambda message: console.append(message.text))
        page.goto(app.url)
        deadline = time.monotonic() + 30
        while not any("Connected" in line for line in console):
            assert time.monotonic() < deadline, "the page did not connect"
            page.wait_for_timeout(50)
        page.wait_for_timeout(6000)
        # Drive finger 1, as the server-side sweep does.
        page.get_by_role("combobox", name="Finger").click()
        page.get_by_role("option", name="finger 1").click()
        page.wait_for_timeout(1500)
        received: list[float] = []
        hand_panel(app).sliders["theta2"].on_update(lambda _event: received.append(time.time()))
        row = page.get_by_text(re.compile(r"^θ2 ")).first.locator("xpath=ancestor::div[2]")
        box = row.locator("input[inputmode=decimal]")
        splits = []
        values = np.round(np.linspace(-150.0, -70.0, repeats + WARM_UP), 1)
        values[1::2] = values[1::2][::-1]
        for index, value in enumerate(values):
            # viser sends a slider box's value as it changes (fill): no Enter needed (an Enter
            # would send it a second time and count a second round trip).
            page.evaluate("window.__t0 = null; window.__frames = [];")
            received.clear()
            box.fill(f"{value:.1f}")
            page.wait_for_timeout(1500)  # leave the page alone while the reply is drawn
            split = page.evaluate(SPLIT)
            if index >= WARM_UP and split is not None:
                to_server = received[0] - split[2] / 1e3 if received else float("nan")
                splits.append((split[0] / 1e3, split[1] / 1e3, to_server))
        browser.close()
    return splits


def startup(root: Path) -> dict:
    """Seconds from ``python -m app`` to its serving line, and from opening the page to the
    first frame that shows the hand (the browser is started beforehand and not counted)."""
    from io import BytesIO

    from PIL import Image
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        port = free_port()
        start = time.perf_counter()
        process = subprocess.Popen(
            [sys.executable, "-m", "app", "--port", str(port)],
            cwd=root,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            env={**os.environ, "PYTHONPATH": str(root)},
        )
        try:
            while True:
                line = process.stdout.readline()
                assert line, "the app exited"
                if "fingerviz serving at" in line:
                    break
            ready = time.perf_counter() - start
            opened = time.perf_counter()
            page.goto(f"http://127.0.0.1:{port}")
            # The first frame with the fingers: many green (f_i > 0) pixels on the canvas.
            while True:
                shot = Image.open(BytesIO(page.screenshot(type="jpeg", quality=60)))
                image = np.asarray(shot.convert("RGB")).astype(int)
                green = (image[..., 1] > image[..., 0] + 60) & (image[..., 1] > image[..., 2] + 40)
                if green.sum() > 500:
                    break
                assert time.perf_counter() - start < 120, "no frame showed the hand"
            now = time.perf_counter()
        finally:
            process.terminate()
            process.wait(20)
            browser.close()
    return {"ready": ready, "first_frame_after_open": now - opened, "first_frame": now - start}


PHASES = ("server", "browser", "startup")


def measure(root: Path, quick: bool, phase: str) -> dict:
    """Raw samples (seconds) of one phase for the checkout at ``root`` (whose ``app`` is
    imported)."""
    changes = 60 if quick else 150
    repeats = 8 if quick else 15
    if phase == "startup":
        return {key: [value] for key, value in startup(root).items()}
    from app.server import FingervizApp

    results: dict = {}
    app = FingervizApp(port=free_port())
    try:
        if phase == "server":
            results["core_floor"] = core_floor(changes)
            with Pages(app.url, 1) as pages:
                panel = hand_panel(app)
                slider_sweep(panel, 20, "finger 1")  # warm up
                results["server_one"], sent = slider_sweep(panel, changes, "finger 1", pages)
                results["server_one_cpu"] = slider_sweep.cpu
                results["bytes_per_change"] = sent
                results["server_all"] = slider_sweep(panel, changes, "all three")[0]
            with Pages(app.url, 10):
                panel = hand_panel(app)
                results["server_ten"] = slider_sweep(panel, changes, "finger 1")[0]
        else:
            splits = browser_latency(app, repeats)
            results["browser_reply"] = [a for a, _, _ in splits]
            results["browser_render"] = [b for _, b, _ in splits]
            results["browser_total"] = [a + b for a, b, _ in splits]
            results["browser_to_server"] = [c for _, _, c in splits if math.isfinite(c)]
            results["browser_server_to_applied"] = [a - c for a, _, c in splits if math.isfinite(c)]
    finally:
        app.stop()
    return results


def run_phase(tree: Path, phase: str, quick: bool) -> dict:
    """One phase in a fresh process for ``tree`` (both trees are measured the same way)."""
    command = [sys.executable, __file__, "--json", phase, "--root", str(tree)]
    if quick:
        command.append("--quick")
    out = subprocess.run(
        command, cwd=tree, capture_output=True, text=True, check=True,
        env={**os.environ, "PYTHONPATH": str(tree)},
    ).stdout  # fmt: skip
    line = next(line for line in out.splitlines() if line.startswith("RESULTS "))
    return json.loads(line[len("RESULTS ") :])


def load_average() -> float:
    """The machine's 1-minute load average (what else competes for its cores)."""
    return float(os.getloadavg()[0])


def pooled(samples: dict) -> dict:
    """Summaries of pooled raw samples: ms for times, bytes as they are, s for start-up."""
    out: dict = {}
    for key, values in samples.items():
        if key == "bytes_per_change":
            out[key] = float(np.median(values))
        elif key == "load":
            out[key] = {"median": float(np.median(values)), "max": float(np.max(values))}
        elif key in ("ready", "first_frame_after_open", "first_frame"):
            out.setdefault("startup", {})[key] = float(np.median(values))
        else:
            out[key] = summary(values)
    return out


def _cell(value: float | None, unit: str, digits: int = 2) -> str:
    if value is None or not np.isfinite(value):
        return "—"
    return f"{value:.{digits}f} {unit}"


def report(current: dict, baseline: dict | None, baseline_name: str) -> None:
    rows = [
        ("core floor: geometry + forces, 3 fingers", "core_floor", "median", "ms"),
        ("server: one theta2 change, one finger, 1 page", "server_one", "median", "ms"),
        ("  95th percentile", "server_one", "p95", "ms"),
        ("  its CPU time (handling thread), median", "server_one_cpu", "median", "ms"),
        ("server: one change, all three fingers, 1 page", "server_all", "median", "ms"),
        ("server: one change, one finger, 10 pages", "server_ten", "median", "ms"),
        ("bytes a page receives per theta2 change", "bytes_per_change", None, "B"),
        ("browser: input -> reply applied", "browser_reply", "median", "ms"),
        ("  of which: input -> the server has the value", "browser_to_server", "median", "ms"),
        (
            "  and: server has it -> page applied the reply",
            "browser_server_to_applied",
            "median",
            "ms",
        ),
        ("browser: reply applied -> frame drawn", "browser_render", "median", "ms"),
        ("browser: slider -> frame (total)", "browser_total", "median", "ms"),
        ("  95th percentile", "browser_total", "p95", "ms"),
        ("start-up: process -> serving", "startup", "ready", "s"),
        (
            "start-up: page opened -> first frame with hand",
            "startup",
            "first_frame_after_open",
            "s",
        ),
        ("start-up: process -> first frame with hand", "startup", "first_frame", "s"),
        ("machine load (1-min average) during the phases", "load", "median", ""),
        ("  highest", "load", "max", ""),
    ]
    width = max(len(r[0]) for r in rows) + 2
    head = f"{'':{width}}{'this tree':>14}"
    if baseline is not None:
        head += f"{baseline_name:>16}{'ratio':>8}"
    print(head)
    for label, key, field, unit in rows:

        def get(results, key=key, field=field):
            value = results.get(key)
            return value if field is None else (value or {}).get(field)

        now = get(current)
        digits = 0 if unit == "B" else 2
        if key == "load" and now is not None:
            line = f"{label:{width}}{now:>14.2f}"
            if baseline is not None and get(baseline) is not None:
                line += f"{get(baseline):>16.2f}"
            print(line)
            continue
        line = f"{label:{width}}{_cell(now, unit, digits):>14}"
        if baseline is not None:
            before = get(baseline)
            ratio = now / before if before and now is not None and np.isfinite(now) else None
            line += f"{_cell(before, unit, digits):>16}{_cell(ratio, '', 2):>8}"
        print(line)
    floor = current["core_floor"]["median"]
    text = f"server median / core floor: {current['server_one']['median'] / floor:.2f}"
    if baseline is not None:
        base = baseline["server_one"]["median"] / baseline["core_floor"]["median"]
        text += f" (baseline {base:.2f})"
    print(text)
    failures = []
    if current["server_one"]["median"] > 5.0:
        failures.append("server median > 5 ms")
    if not current["browser_total"]["n"]:
        failures.append("no browser measurement")
    elif current["browser_total"]["median"] > 100.0:
        failures.append("browser median > 100 ms")
    if current["startup"]["first_frame_after_open"] > 5.0:
        failures.append("first frame > 5 s after the page opened")
    verdict = "all targets met" if not failures else "; ".join(failures)
    print(f"targets: server <= 5 ms, slider -> frame <= 100 ms, first frame <= 5 s: {verdict}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--baseline", type=Path, help="another checkout, measured in this run")
    parser.add_argument("--rounds", type=int, default=2, help="alternations of the two trees")
    parser.add_argument("--root", type=Path, default=Path(__file__).resolve().parents[2])
    parser.add_argument("--json", choices=PHASES, help="(internal) one phase, as JSON")
    args = parser.parse_args()
    root = args.root.resolve()
    sys.path.insert(0, str(root))
    if args.json:
        print("RESULTS " + json.dumps(measure(root, args.quick, args.json)), flush=True)
        return 0
    trees = {"this tree": root}
    if args.baseline is not None:
        trees["baseline"] = args.baseline.resolve()
    samples: dict[str, dict] = {name: {} for name in trees}
    # Phase by phase, the trees alternate (ABAB): a machine whose load drifts during the run
    # weighs on both alike.
    for phase in PHASES:
        for round_ in range(args.rounds):
            for name, tree in trees.items():
                load = load_average()
                where = f"{name} ({tree}), load {load:.2f}"
                print(f"  {phase}, round {round_ + 1}: {where}", flush=True)
                for key, values in run_phase(tree, phase, args.quick).items():
                    samples[name].setdefault(key, []).extend(values)
                samples[name].setdefault("load", []).extend([load, load_average()])
    current = pooled(samples["this tree"])
    baseline = pooled(samples["baseline"]) if "baseline" in samples else None
    name = args.baseline.name if args.baseline is not None else ""
    report(current, baseline, name)
    return 0


if __name__ == "__main__":
    sys.exit(main())

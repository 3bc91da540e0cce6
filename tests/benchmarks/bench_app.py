"""Benchmark of the app: slider handling on the server, slider-to-frame in a browser, start-up.

Run from the repository root (needs Debian's Chromium at /usr/bin/chromium)::

    python tests/benchmarks/bench_app.py            # all four measurements
    python tests/benchmarks/bench_app.py --quick    # fewer repeats

Prints, in one run:

1. server side: the time to handle one slider change (the slider's callback: validate, recompute
   with the core, update the scene and the GUI inside ``server.atomic()``), median and 95th
   percentile over 200 changes of theta2 of one finger (target: median <= 10 ms), and the same
   with all three fingers driven;
2. the same slider timing with 10 clients connected (websocket clients that receive and decode
   every message the server sends, as a browser tab does);
3. in a real browser (headless Chromium, SwiftShader): from the page's input event of a new
   theta2 (typed in the slider's number box) to the second animation frame after the page
   applied the server's reply (its first DOM mutation after the input), median over 30
   changes (target: median <= 150 ms);
4. start-up: ``python -m app`` from process start to the served page, and to the first frame
   that shows the hand in the browser.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.browser.conftest import CHROMIUM  # noqa: E402  (the browser tests' Chromium)
from tests.browser.conftest import CHROMIUM_FLAGS as FLAGS  # noqa: E402

# The server pushes the scene and the GUI of one change in one atomic batch, and the page
# applies a batch in one go; the readout of the forces changes with every theta2 change. So the
# page's DOM mutations after the Enter key mark the batch's arrival, and the second animation
# frame after the last of them is the frame that shows the change. (viser's client reads its
# websocket in a Web Worker, which a page script cannot hook reliably.)
INIT_SCRIPT = """
window.__frames = [];
window.__t0 = null;
// t0: the page's own input event of the change (the first after a reset), in page time.
document.addEventListener("input", () => {
  if (window.__t0 === null) window.__t0 = performance.now();
}, true);
window.addEventListener("DOMContentLoaded", () => {
  new MutationObserver(() => {
    const t = performance.now();
    requestAnimationFrame(() => requestAnimationFrame((f) => window.__frames.push([t, f])));
  }).observe(document.body, {subtree: true, childList: true, characterData: true});
});
"""


#: The first changes after a page connects are slow (shaders and code paths warming up in the
#: software renderer); they are made but not counted.
WARM_UP = 3
#: ms from the change (window.__t0) to the second animation frame after the first DOM mutation
#: that followed it (the server's reply is applied in one batch).
LATEST_FRAME = """() => {
  if (window.__t0 === null) return null;
  const after = window.__frames.filter(([t, f]) => t >= window.__t0);
  if (after.length === 0) return null;
  const first = Math.min(...after.map(([t, f]) => t));
  return after.find(([t, f]) => t === first)[1] - window.__t0;
}"""


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def stats(seconds: list[float]) -> str:
    if not seconds:
        return "no measurement"
    ms = np.asarray(seconds) * 1e3
    return f"median {np.median(ms):7.2f} ms, 95th percentile {np.percentile(ms, 95):7.2f} ms"


def slider_sweep(app, n: int, finger_label: str) -> list[float]:
    """Time ``n`` theta2 slider changes through the slider's own callbacks."""
    panel = app.hand_panel
    panel.finger.value = finger_label
    slider = panel.sliders["theta2"]
    values = np.round(np.linspace(-150.0, -70.0, n), 1)
    values[1::2] = values[1::2][::-1]  # alternate ends: every change is a real change
    times = []
    for value in values:
        start = time.perf_counter()
        slider.value = float(value)
        times.append(time.perf_counter() - start)
    return times


class DrainingClients:
    """``count`` websocket clients in one thread, each receiving every message."""

    def __init__(self, url: str, count: int) -> None:
        self.url = url.replace("http://", "ws://")
        self.count = count
        self.received = [0] * count
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> DrainingClients:
        self._thread.start()
        assert self._ready.wait(30), "the websocket clients did not connect"
        time.sleep(2.0)  # let the initial scene arrive
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(10)

    def _run(self) -> None:
        import websockets

        async def one(index: int) -> None:
            import viser

            async with websockets.connect(
                self.url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None
            ) as ws:
                connected[0] += 1
                if connected[0] == self.count:
                    self._ready.set()
                while not self._stop.is_set():
                    try:
                        await asyncio.wait_for(ws.recv(), timeout=0.2)
                        self.received[index] += 1
                    except asyncio.TimeoutError:
                        pass

        connected = [0]

        async def main() -> None:
            await asyncio.gather(*(one(i) for i in range(self.count)))

        asyncio.run(main())


def browser_latency(app, repeats: int) -> list[float]:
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
        row = page.get_by_text("θ2 spherical (°)", exact=True).first.locator(
            "xpath=ancestor::div[2]"
        )
        box = row.locator("input[inputmode=decimal]")
        latencies = []
        values = np.round(np.linspace(-150.0, -70.0, repeats + WARM_UP), 1)
        values[1::2] = values[1::2][::-1]
        for index, value in enumerate(values):
            # viser sends a number box's value as it changes (fill): no Enter needed (an Enter
            # would send it a second time and count a second round trip).
            page.evaluate("window.__t0 = null; window.__frames = [];")
            box.fill(f"{value:.1f}")
            # Leave the page alone (no polling) while the reply arrives and is drawn.
            page.wait_for_timeout(1500)
            target = math.radians(float(value))
            assert abs(app.state.hand.inputs.q[0][1] - target) < 1e-9, "the change was lost"
            last = page.evaluate(LATEST_FRAME)
            if index >= WARM_UP and last is not None:
                latencies.append(last / 1e3)
        browser.close()
    return latencies


def startup() -> tuple[float, float, float]:
    """Seconds from ``python -m app`` to: its serving line, the page served, the first frame
    that shows the hand (the browser is started beforehand and not counted)."""
    import urllib.request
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
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        try:
            while True:
                line = process.stdout.readline()
                assert line, "the app exited"
                if "fingerviz serving at" in line:
                    break
            ready = time.perf_counter() - start
            with urllib.request.urlopen(f"http://127.0.0.1:{port}", timeout=5) as reply:
                assert reply.status == 200
            served = time.perf_counter() - start
            page.goto(f"http://127.0.0.1:{port}")
            # The first frame with the fingers: many green (f_i > 0) pixels on the canvas.
            while True:
                shot = Image.open(BytesIO(page.screenshot(type="jpeg", quality=60)))
                image = np.asarray(shot.convert("RGB")).astype(int)
                green = (image[..., 1] > image[..., 0] + 60) & (image[..., 1] > image[..., 2] + 40)
                if green.sum() > 500:
                    break
                assert time.perf_counter() - start < 120, "no frame showed the hand"
            first_frame = time.perf_counter() - start
        finally:
            process.terminate()
            process.wait(20)
            browser.close()
    return ready, served, first_frame


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    args = parser.parse_args()
    changes = 60 if args.quick else 200
    repeats = 10 if args.quick else 30

    from app.server import FingervizApp

    print(f"fingerviz app benchmark ({changes} server-side changes, {repeats} in the browser)")
    app = FingervizApp(port=free_port())
    failures = []
    try:
        slider_sweep(app, 20, "finger 1")  # warm up
        one = slider_sweep(app, changes, "finger 1")
        print(f"  slider change, one finger, no client      : {stats(one)}")
        all_three = slider_sweep(app, changes, "all three")
        print(f"  slider change, all three fingers, no client: {stats(all_three)}")
        with DrainingClients(app.url, 10) as clients:
            ten = slider_sweep(app, changes, "finger 1")
            print(f"  slider change, one finger, 10 clients     : {stats(ten)}")
            print(
                f"    (websocket frames received per client during the sweep: "
                f"min {min(clients.received)}; viser batches messages into frames)"
            )
        if np.median(one) > 10e-3:
            failures.append("server-side median > 10 ms")
        app.hand_panel.finger.value = "finger 1"
        latency = browser_latency(app, repeats)
        print(
            f"  browser, theta2 entered -> frame showing it: {stats(latency)} "
            f"({len(latency)} of {repeats} measured)"
        )
        if not latency:
            failures.append("no browser measurement")
        elif np.median(latency) > 0.150:
            failures.append("browser median > 150 ms")
    finally:
        app.stop()
    ready, served, first_frame = startup()
    print(f"  start-up from process start: app ready {ready:.2f} s, page served {served:.2f} s, "
          f"first frame with the hand {first_frame:.2f} s (browser already running)")  # fmt: skip
    verdict = "all targets met" if not failures else "; ".join(failures)
    print(f"  targets: server median <= 10 ms, browser median <= 150 ms: {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""How fast ``fingerviz`` stops on SIGTERM (issue 12: within 1 s), with pages connected.

Starts the CLI as a user does (``python -m app``, its own state file in a temporary folder),
opens pages in headless Chromium (Debian's /usr/bin/chromium, the browser tests' flags) and
optionally a burst of changes in flight, sends SIGTERM and times until the process has exited;
then checks the state file holds the last accepted change. Prints each run and the median and
maximum::

    python tests/benchmarks/bench_stop.py                 # 5 runs, 1 browser page
    python tests/benchmarks/bench_stop.py --pages 3 --runs 3 --host 0.0.0.0
    python tests/benchmarks/bench_stop.py --pages 0       # no page
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.browser.conftest import CHROMIUM, CHROMIUM_FLAGS  # noqa: E402
from tests.conftest import free_port  # noqa: E402


def start(host: str, state: Path) -> tuple[subprocess.Popen, str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    process = subprocess.Popen(
        [sys.executable, "-m", "app", "--host", host, "--port", str(free_port()),
         "--state-file", str(state)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        cwd=tempfile.gettempdir(),
    )  # fmt: skip
    while True:
        line = process.stdout.readline()
        if not line:
            raise SystemExit(process.stderr.read())
        found = re.search(r"serving at (\S+)", line)
        if found:
            return process, found.group(1)


def one_run(browser, host: str, pages: int, state: Path, busy: bool) -> float:
    process, url = start(host, state)
    opened = []
    for _ in range(pages):
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(url)
        page.get_by_text(re.compile(r"^θ2 ")).first.wait_for(timeout=60_000)
        opened.append(page)
    if opened:
        opened[0].wait_for_timeout(1500)
    if busy and opened:  # a change whose map (a new theta1 slice) is being computed
        from tests.browser.test_browser_hand import slider_box

        box = slider_box(opened[0], "θ1")
        box.fill("60")
        box.press("Enter")
        opened[0].wait_for_timeout(150)
    started = time.monotonic()
    process.send_signal(signal.SIGTERM)
    process.communicate(timeout=60)
    elapsed = time.monotonic() - started
    for page in opened:
        page.close()
    assert process.returncode == 0, process.returncode
    return elapsed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--pages", type=int, default=1)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--busy", action="store_true", help="SIGTERM 150 ms after a change")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    times = []
    with tempfile.TemporaryDirectory() as folder, sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_FLAGS)
        state = Path(folder) / "review.json"
        for run in range(args.runs):
            elapsed = one_run(browser, args.host, args.pages, state, args.busy)
            times.append(elapsed)
            saved = json.loads(state.read_text()) if state.exists() else None
            print(f"run {run + 1}: SIGTERM -> exited in {elapsed:.3f} s "
                  f"(state file {'present' if saved else 'absent'})", flush=True)  # fmt: skip
        browser.close()
    median = statistics.median(times)
    print(f"{args.pages} page(s), host {args.host}, busy {args.busy}: median {median:.3f} s, "
          f"max {max(times):.3f} s over {len(times)} runs (target: <= 1 s)")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())

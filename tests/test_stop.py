"""A stop signal ends the process even when the clean stop hangs (app/__main__.py's watchdog)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

from app.__main__ import STOP_GRACE_SECONDS

# The CLI's signal handling with a clean stop that never ends (a thread that does not stop).
HANGING_STOP = """
import threading, time
import app.__main__ as cli
cli._stop_on_signals()
print("ready", flush=True)
try:
    threading.Event().wait()
except KeyboardInterrupt:
    print("stopping", flush=True)
    time.sleep(120)  # the clean stop hangs
print("the clean stop ended", flush=True)
"""


def test_a_hanging_clean_stop_is_ended_by_the_watchdog() -> None:
    process = subprocess.Popen(
        [sys.executable, "-c", HANGING_STOP], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    assert process.stdout is not None
    assert process.stdout.readline().strip() == "ready"
    sent = time.monotonic()
    process.send_signal(signal.SIGTERM)
    try:
        out, err = process.communicate(timeout=STOP_GRACE_SECONDS + 30)
    except subprocess.TimeoutExpired:
        process.kill()
        raise AssertionError("the process outlived its watchdog") from None
    took = time.monotonic() - sent
    assert process.returncode == 0
    assert "stopping" in out and "the clean stop ended" not in out
    assert "exiting now" in err
    assert took >= STOP_GRACE_SECONDS - 0.1  # the clean stop had its grace first

"""A stop signal ends the process: wherever the kernel delivers it (app/__main__.py's
wait_for_stop), and even when the clean stop hangs (its watchdog)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

from app.__main__ import SIGNAL_POLL_SECONDS, STOP_GRACE_SECONDS

# The CLI's signal handling with a clean stop that never ends (a thread that does not stop).
HANGING_STOP = """
import threading, time
import app.__main__ as cli
cli._stop_on_signals()
print("ready", flush=True)
try:
    cli.wait_for_stop()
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


# The CLI's wait with the stop signal delivered to another thread than the main one, as the kernel
# may (it picks any thread of the process: viser's server threads, the page workers, numpy's).
SIGNAL_ON_A_WORKER = """
import signal, threading, time
import app.__main__ as cli
cli._stop_on_signals()
worker = threading.Thread(target=time.sleep, args=(120,), daemon=True)
worker.start()
sent = []

def send():
    time.sleep(0.3)  # the main thread is in its wait
    sent.append(time.monotonic())
    signal.pthread_kill(worker.ident, signal.SIGINT)  # to the worker thread only

threading.Thread(target=send, daemon=True).start()
try:
    cli.wait_for_stop()
except KeyboardInterrupt:
    print(f"stopping after {time.monotonic() - sent[0]:.3f}", flush=True)
    raise SystemExit(0)
"""


def test_a_stop_signal_delivered_to_another_thread_stops_the_wait() -> None:
    try:
        done = subprocess.run(
            [sys.executable, "-c", SIGNAL_ON_A_WORKER], capture_output=True, text=True,
            timeout=STOP_GRACE_SECONDS + 30,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        raise AssertionError("a SIGINT on a worker thread did not stop the wait") from None
    assert done.returncode == 0, done.stderr
    took = float(done.stdout.split("stopping after ")[1])
    # the handler ran at the main thread's next wake (a blocking wait never ran it)
    assert took < SIGNAL_POLL_SECONDS + 2.0, done.stdout
    assert "exiting now" not in done.stderr

"""Nothing lost (app/persist.py): every accepted change is saved atomically; a process killed
at any moment leaves the previous or the new file, never a broken one; --resume restores it.

Expected states are built here from the setters' arguments, never read from the app's output."""

from __future__ import annotations

import json
import math
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from app.persist import (
    MAX_STATE_BYTES,
    STATE_V1,
    ReviewStore,
    StateFileError,
    atomic_write,
    default_state_path,
)
from app.state import ReviewState, redesign
from tests.conftest import free_port

REPO = Path(__file__).resolve().parent.parent


def test_the_default_path_follows_xdg_state_home(monkeypatch, tmp_path) -> None:
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    assert default_state_path() == tmp_path / "fingerviz" / "review.json"
    monkeypatch.setenv("XDG_STATE_HOME", "relative/ignored")  # the spec: absolute paths only
    assert default_state_path() == Path.home() / ".local" / "state" / "fingerviz" / "review.json"
    monkeypatch.delenv("XDG_STATE_HOME")
    assert default_state_path() == Path.home() / ".local" / "state" / "fingerviz" / "review.json"


def test_atomic_write_replaces_the_file_and_leaves_no_temporary(tmp_path) -> None:
    path = tmp_path / "sub" / "review.json"
    atomic_write(path, b"one")
    atomic_write(path, b"two")
    assert path.read_bytes() == b"two"
    assert sorted(p.name for p in path.parent.iterdir()) == ["review.json"]
    assert (path.stat().st_mode & 0o777) == 0o600  # the review is the user's own


def _changed_state() -> ReviewState:
    state = ReviewState()
    state.set_joint("theta2", float(state.hand.inputs.q_array[1, 1]) + 0.1, (1,))
    state.set_f10(2.5)
    state.set_design(redesign(state.hand.inputs.design, l2=45.0))
    state.set_coupled(target_mm=(-62.0, 0.0, 107.0), solver="paper", compare=True)
    return state


def test_the_format_round_trips_every_input() -> None:
    state = _changed_state()
    data = STATE_V1.encode(STATE_V1.capture(state))
    document = json.loads(data)
    assert document["format"] == "fingerviz-state" and document["version"] == 1
    captured = STATE_V1.decode(data)
    fresh = ReviewState()
    STATE_V1.restore(fresh, captured)
    assert fresh.hand.inputs == state.hand.inputs
    assert fresh.coupled.inputs == state.coupled.inputs
    assert fresh.hand.inputs.design.l2 == 45.0 and fresh.hand.inputs.f10 == 2.5
    np.testing.assert_array_equal(fresh.hand.pose.fingertips, state.hand.pose.fingertips)


def _document() -> dict:
    return json.loads(STATE_V1.encode(STATE_V1.capture(ReviewState())))


def _with(path: tuple, value) -> bytes:
    document = _document()
    target = document
    for key in path[:-1]:
        target = target[key]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return json.dumps(document).encode()


@pytest.mark.parametrize(
    ("data", "words"),
    [
        (b"", "not JSON"),
        (b"{", "not JSON"),
        (b"\xff\xfe", "not JSON"),
        (b"[]", "must be an object"),
        (_with(("format",), "other"), "format must be"),
        (_with(("version",), 2), "version 2"),
        (_with(("hand", "f10"), KeyError), "missing ['f10']"),
        (_with(("hand", "extra"), 1), "unknown ['extra']"),
        (_with(("hand", "f10"), "1"), "must be a number"),
        (_with(("hand", "f10"), True), "must be a number"),
        (_with(("hand", "f10"), -1.0), "f10 must be a finite force > 0"),
        (_with(("hand", "q"), [[0.0] * 4] * 2), "3 rows of 4"),
        (_with(("hand", "preset"), "../../etc"), "not a preset"),
        (_with(("hand", "design", "l1"), 0.0), "invalid review"),
        (_with(("hand", "design", "rssr_assembly"), 3), "must be a string"),
        (_with(("coupled", "solver"), "fast"), "solver must be one of"),
        (_with(("coupled", "compare"), 1), "true or false"),
        (_with(("coupled", "target_mm"), [1.0, 2.0]), "3 numbers"),
        (_document_text := json.dumps(_document()).replace('"f10": 1.0', '"f10": NaN').encode(),
         "only finite numbers"),
        (json.dumps(_document()).replace('"f10": 1.0', '"f10": 1e999').encode(), "finite"),
        (b" " * (MAX_STATE_BYTES + 1), "larger than"),
    ],
)  # fmt: skip
def test_a_broken_or_foreign_file_is_refused_with_the_reason(data: bytes, words: str) -> None:
    with pytest.raises(StateFileError) as refused:
        STATE_V1.decode(data)
    assert words in str(refused.value)


def test_every_accepted_change_is_saved_and_close_writes_the_last(tmp_path) -> None:
    path = tmp_path / "review.json"
    state = ReviewState()
    store = ReviewStore(path, coalesce_s=0.02)
    store.attach(state)
    low, high = state.hand.design_data.slider_ranges["theta2"]
    values = np.linspace(low + 0.01, high - 0.01, 25)
    for value in values:
        state.set_joint("theta2", float(value), (2,))
    store.close()  # a clean stop, straight after the last change
    saved = STATE_V1.decode(path.read_bytes())
    assert saved.hand.q[2][1] == float(values[-1])
    assert 1 <= store.writes < len(values)  # a burst is coalesced, the last one kept


def test_a_refused_change_writes_nothing(tmp_path) -> None:
    path = tmp_path / "review.json"
    state = ReviewState()
    store = ReviewStore(path)
    store.attach(state)
    with pytest.raises(ValueError):
        state.set_f10(-1.0)
    with pytest.raises(ValueError):
        state.set_joint("theta2", math.nan, (0,))
    assert store.flush()
    store.close()
    assert store.writes == 0 and not path.exists()


def test_a_new_review_keeps_the_saved_one_as_previous(tmp_path) -> None:
    path = tmp_path / "review.json"
    old = _changed_state()
    atomic_write(path, STATE_V1.encode(STATE_V1.capture(old)))
    before = path.read_bytes()
    state = ReviewState()
    store = ReviewStore(path)
    store.attach(state)
    state.set_f10(3.0)
    store.close()
    assert store.previous_path.read_bytes() == before
    assert STATE_V1.decode(path.read_bytes()).hand.f10 == 3.0


def test_one_app_saves_to_a_file(tmp_path) -> None:
    path = tmp_path / "review.json"
    first = ReviewStore(path)
    second = ReviewStore(path)
    try:
        assert first.enabled and not second.enabled
    finally:
        first.close()
        second.close()
    third = ReviewStore(path)  # the lock is released on close
    assert third.enabled
    third.close()


def test_a_write_that_fails_is_logged_and_the_review_goes_on(tmp_path, caplog) -> None:
    path = tmp_path / "review.json"
    state = ReviewState()
    store = ReviewStore(path)
    store.attach(state)
    path.mkdir()  # the rename onto it fails (whoever the user is: root too)
    try:
        state.set_f10(2.0)
        assert store.flush()
    finally:
        store.close()
    assert store.last_error is not None and "IsADirectoryError" in store.last_error
    assert state.hand.inputs.f10 == 2.0  # the change stands
    assert any("could not save the review" in r.getMessage() for r in caplog.records)
    assert not list(tmp_path.glob(".review.json.*.tmp"))  # the temporary is removed


WRITER = r"""
import random, sys
from pathlib import Path
sys.path.insert(0, sys.argv[3])
from app.persist import ReviewStore
from app.state import ReviewState
state = ReviewState()
store = ReviewStore(Path(sys.argv[1]), coalesce_s=0.0)
store.attach(state)
rng = random.Random(int(sys.argv[2]))
low, high = state.hand.design_data.slider_ranges["theta2"]
print("ready", flush=True)
while True:
    value = rng.uniform(low, high)
    print(f"set {value!r}", flush=True)
    state.set_joint("theta2", value, (0,))
    store.flush()
    print(f"saved {value!r}", flush=True)
"""


def test_a_process_killed_while_it_writes_never_leaves_a_broken_file(tmp_path) -> None:
    """SIGKILL at random moments of a writer saving a change after another: after each kill
    the file loads and holds the last change reported saved or the one being written."""
    path = tmp_path / "review.json"
    rng = random.Random(12)
    kills, in_flight, loaded = 15, 0, 0
    for round_ in range(kills):
        process = subprocess.Popen(
            [sys.executable, "-c", WRITER, str(path), str(round_), str(REPO)],
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        assert process.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.05, 0.5))
        process.send_signal(signal.SIGKILL)
        out, _ = process.communicate(timeout=30)
        lines = out.splitlines()
        saved = [float(line.split()[1]) for line in lines if line.startswith("saved ")]
        last = max((i for i, line in enumerate(lines) if line.startswith("saved ")), default=-1)
        unsaved = [float(line.split()[1]) for line in lines[last + 1 :] if line.startswith("set ")]
        leftovers = list(tmp_path.glob(".review.json.*.tmp"))
        in_flight += bool(leftovers)
        if not path.exists():
            assert not saved, "a change was reported saved but no file exists"
            continue
        captured = STATE_V1.decode(path.read_bytes())  # never raises: the file is whole
        loaded += 1
        theta2 = captured.hand.q[0][1]
        allowed = unsaved + saved[-1:]
        if not saved and round_ > 0:  # killed before its first write: the last round's file
            allowed.append(theta2)
        assert any(theta2 == v for v in allowed), (theta2, saved[-1:], unsaved)
        ReviewStore(path).close()  # a restart removes the temporary of an interrupted write
        assert not list(tmp_path.glob(".review.json.*.tmp"))
    print(f"{kills} kills: {loaded} files loaded, {in_flight} kills landed during a write")
    assert loaded >= kills - 2


def _cli(state_file: Path, *extra: str) -> tuple[subprocess.Popen, str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "app", "--port", str(free_port()), "--state-file",
         str(state_file), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
    )  # fmt: skip
    lines = []
    while True:
        line = process.stdout.readline()
        assert line, (lines, process.communicate())
        lines.append(line)
        if "fingerviz serving at" in line:
            return process, "".join(lines)


def test_resume_restores_the_review_after_a_crash(tmp_path) -> None:
    """A person moves a slider in the page; the app is killed (SIGKILL); ``--resume`` brings
    the pose back, seen in the page of the restarted app."""
    from tests.wspage import WsPage

    state_file = tmp_path / "review.json"
    process, out = _cli(state_file)
    url = re.search(r"serving at (\S+)", out).group(1)
    target_deg = -75.0
    try:
        with WsPage(url) as page:
            page.move_slider("θ2 mean of 3", target_deg)
            deadline = time.monotonic() + 20
            while not state_file.exists():
                assert time.monotonic() < deadline, "the change was not saved"
                time.sleep(0.05)
    finally:
        process.send_signal(signal.SIGKILL)
        process.communicate(timeout=20)
    saved = STATE_V1.decode(state_file.read_bytes())
    mean = float(np.degrees(np.mean([row[1] for row in saved.hand.q])))
    assert mean == pytest.approx(target_deg, abs=1e-9)

    process, out = _cli(state_file, "--resume")
    try:
        assert "restored the review saved in" in out
        url = re.search(r"serving at (\S+)", out).group(1)
        with WsPage(url) as page:
            uuid = page.component("θ2 mean of 3")["uuid"]
            page.settle()
            assert page.value(uuid) == pytest.approx(target_deg, abs=0.05)
    finally:
        process.send_signal(signal.SIGTERM)
        process.communicate(timeout=20)
    assert process.returncode == 0


def test_resume_refuses_a_broken_file_and_leaves_it(tmp_path) -> None:
    state_file = tmp_path / "review.json"
    state_file.write_text('{"format": "something else"}')
    result = subprocess.run(
        [sys.executable, "-m", "app", "--resume", "--state-file", str(state_file)],
        capture_output=True, text=True, timeout=60, cwd=REPO,
    )  # fmt: skip
    assert result.returncode == 2
    assert "cannot resume" in result.stderr and "missing" in result.stderr
    assert state_file.read_text() == '{"format": "something else"}'


def test_sigterm_writes_the_last_change(tmp_path) -> None:
    """A clean stop (SIGTERM) right after a change: the file holds that change."""
    from tests.wspage import WsPage

    state_file = tmp_path / "review.json"
    process, out = _cli(state_file)
    url = re.search(r"serving at (\S+)", out).group(1)
    try:
        with WsPage(url) as page:
            page.move_slider("θ2 mean of 3", -80.0)
            page.settle(0.2)
            page.move_slider("θ2 mean of 3", -90.0)
            time.sleep(0.3)  # the change is handled; its write may still be pending
    finally:
        process.send_signal(signal.SIGTERM)
        process.communicate(timeout=20)
    assert process.returncode == 0
    saved = STATE_V1.decode(state_file.read_bytes())
    mean = float(np.degrees(np.mean([row[1] for row in saved.hand.q])))
    assert mean == pytest.approx(-90.0, abs=1e-9)

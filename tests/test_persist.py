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
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.grasp_state import GraspSettings, case_settings, with_object
from app.persist import (
    MAX_STATE_BYTES,
    REVIEW_FILE,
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


GRASP = with_object(
    replace(case_settings("cylinder"), start="neutral", mu=0.8, steps=60),
    cylinder_radius_mm=7.5,
)


def _changed_state() -> ReviewState:
    state = ReviewState()
    state.set_joint("theta2", float(state.hand.inputs.q_array[1, 1]) + 0.1, (1,))
    state.set_f10(2.5)
    state.set_design(redesign(state.hand.inputs.design, l2=45.0))
    state.set_coupled(target_mm=(-62.0, 0.0, 107.0), solver="paper", compare=True)
    state.set_grasp(GRASP)
    return state


def test_the_format_round_trips_every_input() -> None:
    state = _changed_state()
    data = REVIEW_FILE.encode(REVIEW_FILE.capture(state))
    document = json.loads(data)
    assert document["format"] == "fingerviz-review" and document["version"] == 2
    captured = REVIEW_FILE.decode(data)
    fresh = ReviewState()
    REVIEW_FILE.restore(fresh, captured)
    assert fresh.hand.inputs == state.hand.inputs
    assert fresh.coupled.inputs == state.coupled.inputs
    assert fresh.grasp.settings == GRASP and isinstance(fresh.grasp.settings, GraspSettings)
    assert fresh.grasp.settings.object.cylinder_radius_mm == 7.5
    assert fresh.inputs() == state.inputs()
    assert fresh.hand.inputs.design.l2 == 45.0 and fresh.hand.inputs.f10 == 2.5
    np.testing.assert_array_equal(fresh.hand.pose.fingertips, state.hand.pose.fingertips)
    assert not fresh.history.can_undo  # a resumed review starts its history there


def test_the_state_file_is_a_review_file() -> None:
    """What the store writes, Load review and --review read (the same document)."""
    from app.review import ReviewDocument

    state = _changed_state()
    data = REVIEW_FILE.encode(REVIEW_FILE.capture(state))
    document = ReviewDocument.from_json(data)
    assert document.to_inputs(ReviewState().inputs()) == state.inputs()


def test_a_state_file_of_the_earlier_format_is_migrated_with_a_message() -> None:
    state = _changed_state()
    old = STATE_V1.encode(STATE_V1.capture(state))
    assert json.loads(old)["format"] == "fingerviz-state"
    captured = REVIEW_FILE.decode(old)
    assert len(captured.messages) == 1 and "earlier format" in captured.messages[0]
    fresh = ReviewState()
    REVIEW_FILE.restore(fresh, captured)
    assert fresh.hand.inputs == state.hand.inputs
    assert fresh.coupled.inputs == state.coupled.inputs
    assert fresh.grasp.settings == ReviewState().grasp.settings  # it held none: kept
    # a broken file of the earlier format is refused, with the earlier reader's reason
    broken = json.loads(old)
    broken["hand"]["f10"] = "1"
    with pytest.raises(StateFileError, match=r"hand\.f10 must be a number"):
        REVIEW_FILE.decode(json.dumps(broken).encode())


def _document() -> dict:
    return json.loads(REVIEW_FILE.encode(REVIEW_FILE.capture(ReviewState())))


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
        (b"", "the file is empty"),
        (b"{", "not JSON"),
        (b"\xff\xfe", "not UTF-8"),
        (b"[]", "not an object"),
        (_with(("format",), "other"), "its \"format\" is 'other'"),
        (_with(("version",), 3), "version: 3 is newer"),
        (_with(("hand", "f10"), KeyError), "hand: missing key(s) 'f10'"),
        (_with(("hand", "extra"), 1), "hand: unknown key(s) 'extra'"),
        (_with(("hand", "f10"), "1"), "hand.f10: must be a number"),
        (_with(("hand", "f10"), True), "hand.f10: must be a number; got true"),
        (_with(("hand", "f10"), -1.0), "hand.f10: -1 N must lie in (0, 1000]"),
        (_with(("hand", "pose"), [[0.0] * 4] * 2), "3 lists of 4"),
        (_with(("hand", "preset"), "../../etc"), "hand.preset: must be one of"),
        (_with(("design", "l1"), 0.0), "design.l1: 0 mm must lie in"),
        (_with(("design", "rssr_assembly"), 3), "design.rssr_assembly: must be one of"),
        (_with(("coupled", "solver"), "fast"), "coupled.solver: must be one of"),
        (_with(("coupled", "compare"), 1), "coupled.compare: must be true or false"),
        (_with(("coupled", "target_mm"), [1.0, 2.0]), "a list of 3 numbers"),
        (_with(("grasp", "settings", "mu"), -0.1), "grasp.settings.mu: -0.1 must lie in"),
        (_with(("grasp", "settings", "object", "sphere_radius_mm"), 60.0),
         "grasp.settings.object: the hand of this review cannot close on it"),
        (json.dumps(_document()).replace('"f10": 1.0', '"f10": NaN').encode(),
         "NaN is not a number"),
        (json.dumps(_document()).replace('"f10": 1.0', '"f10": 1e999').encode(), "finite"),
        (b" " * (MAX_STATE_BYTES + 1), "larger than"),
    ],
)  # fmt: skip
def test_a_broken_or_foreign_file_is_refused_with_the_reason(data: bytes, words: str) -> None:
    with pytest.raises(StateFileError) as refused:
        REVIEW_FILE.decode(data)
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
    saved = REVIEW_FILE.decode(path.read_bytes())
    assert saved.pose[2][1] == float(values[-1])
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
    atomic_write(path, REVIEW_FILE.encode(REVIEW_FILE.capture(old)))
    before = path.read_bytes()
    state = ReviewState()
    store = ReviewStore(path)
    store.attach(state)
    state.set_f10(3.0)
    store.close()
    assert store.previous_path.read_bytes() == before
    assert REVIEW_FILE.decode(path.read_bytes()).f10 == 3.0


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
        captured = REVIEW_FILE.decode(path.read_bytes())  # never raises: the file is whole
        loaded += 1
        theta2 = captured.pose[0][1]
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
    saved = REVIEW_FILE.decode(state_file.read_bytes())
    mean = float(np.degrees(np.mean([row[1] for row in saved.pose])))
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
    assert "cannot resume" in result.stderr and "not a review file" in result.stderr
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
    saved = REVIEW_FILE.decode(state_file.read_bytes())
    mean = float(np.degrees(np.mean([row[1] for row in saved.pose])))
    assert mean == pytest.approx(-90.0, abs=1e-9)


def test_resume_restores_the_grasp_settings_and_tells_of_a_migration(tmp_path, capsys) -> None:
    """What ``fingerviz --resume`` does (open_store, attach_store): a state file in the review
    format brings the grasp settings back; one of the earlier format is migrated, said on the
    console, and the next write is a review file."""
    from types import SimpleNamespace

    from app.__main__ import attach_store, open_store, parse_args

    path = tmp_path / "review.json"
    state = _changed_state()
    atomic_write(path, REVIEW_FILE.encode(REVIEW_FILE.capture(state)))
    store, saved = open_store(parse_args(["--resume", "--state-file", str(path)]))
    resumed = SimpleNamespace(state=ReviewState())
    attach_store(resumed, store, saved)
    store.close()
    assert resumed.state.inputs() == state.inputs() and resumed.state.grasp.settings == GRASP
    assert "restored the review saved in" in capsys.readouterr().out

    atomic_write(path, STATE_V1.encode(STATE_V1.capture(state)))
    store, saved = open_store(parse_args(["--resume", "--state-file", str(path)]))
    resumed = SimpleNamespace(state=ReviewState())
    attach_store(resumed, store, saved)
    assert "earlier format" in capsys.readouterr().out
    assert resumed.state.hand.inputs == state.hand.inputs
    resumed.state.set_f10(4.0)
    store.close()
    assert json.loads(path.read_text())["format"] == "fingerviz-review"
    assert REVIEW_FILE.decode(path.read_bytes()).f10 == 4.0

"""Nothing lost: the review is saved to a per-user state file on every accepted change.

:class:`ReviewStore` listens to the shared :class:`app.state.ReviewState`. Each accepted change
(a setter that changed the state: its listeners run) hands the store a *capture* of the state
(its frozen inputs, taken under the state's lock, which costs nothing); a writer thread encodes
the newest capture and writes it atomically (:func:`atomic_write`: a temporary file in the same
folder, written, fsync'd, renamed over the file, the folder fsync'd), so the file on disk is
always a complete review, the previous one or the new one, whenever the process dies. Changes
that come faster than a write (a slider drag) are coalesced: the writer always writes the
newest; :meth:`ReviewStore.close` (a clean stop: Ctrl-C, SIGTERM) writes the last accepted
change before it returns. ``fingerviz --resume`` restores the file.

The file (:func:`default_state_path`): ``$XDG_STATE_HOME/fingerviz/review.json``, by default
``~/.local/state/fingerviz/review.json`` (``%LOCALAPPDATA%\\fingerviz\\review.json`` on Windows),
or ``--state-file PATH``. A start without ``--resume`` keeps the saved review as
``review.previous.json`` before its first write. One app at a time saves to a file (an
exclusive lock on ``review.json.lock``); a second one started on the same file does not save.

The format (:class:`ReviewSerializer`, :data:`REVIEW_FILE`) is the review file of
:mod:`app.review` (``"format": "fingerviz-review"``, versioned, validated key by key): the state
file is a review file, which *Load review* or ``fingerviz --review`` open too, and ``--resume``
restores everything a review file holds (the design, every finger's pose, f10 and preset, the
coupled finger, the grasp settings with an uploaded mesh). A state file of the earlier minimal
format (:class:`StateV1`, ``"format": "fingerviz-state"``, version 1: the hand and the coupled
finger, no grasp) is migrated on reading, with a message saying so; the next write replaces it
by a review file.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from .state import ReviewState

LOG = logging.getLogger("fingerviz")

#: The largest state or review file read back (bytes): a review is a few kB.
MAX_STATE_BYTES = 1024 * 1024


class StateFileError(ValueError):
    """A state file that cannot be restored (unreadable, not the format, invalid values)."""


def default_state_path() -> Path:
    """The per-user state file: ``$XDG_STATE_HOME/fingerviz/review.json`` (XDG Base Directory
    specification; ``~/.local/state`` when the variable is unset or not absolute), or
    ``%LOCALAPPDATA%\\fingerviz\\review.json`` on Windows."""
    if sys.platform == "win32" and os.environ.get("LOCALAPPDATA"):
        return Path(os.environ["LOCALAPPDATA"]) / "fingerviz" / "review.json"
    base = os.environ.get("XDG_STATE_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".local" / "state"
    return root / "fingerviz" / "review.json"


def _fsync_dir(folder: Path) -> None:
    if os.name != "posix":
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write(path: Path, data: bytes) -> None:
    """Replace ``path`` by ``data`` so that a crash at any moment leaves either the old file
    or the new one, never a part: write a temporary file in the same folder (mode 0600),
    flush and fsync it, rename it over ``path`` (atomic on POSIX and Windows), fsync the
    folder (so the rename itself survives a power cut)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    except BaseException:
        try:
            os.unlink(temporary)
        except OSError:
            pass
        raise
    _fsync_dir(path.parent)


def read_limited(path: Path, limit: int = MAX_STATE_BYTES) -> bytes:
    """The bytes of ``path``; StateFileError if it is larger than ``limit``."""
    with open(path, "rb") as handle:
        data = handle.read(limit + 1)
    if len(data) > limit:
        raise StateFileError(f"{path} is larger than {limit} bytes: not a fingerviz review")
    return data


class ReviewSerializer(Protocol):
    """How the store turns the state into bytes and back.

    ``capture`` runs under the state's lock (keep it cheap: take the frozen snapshots);
    ``encode`` and ``decode`` run off it; ``restore`` puts a decoded capture into a state.
    ``decode`` raises :class:`StateFileError` (a ValueError) for anything it cannot restore.
    """

    name: str

    def capture(self, state: ReviewState) -> Any: ...

    def encode(self, captured: Any) -> bytes: ...

    def decode(self, data: bytes) -> Any: ...

    def restore(self, state: ReviewState, captured: Any) -> None: ...


def _refuse_constant(name: str) -> float:
    raise StateFileError(f"{name} is not a number a review holds (only finite numbers)")


def _finite(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise StateFileError(f"{what} must be a number; got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise StateFileError(f"{what} must be finite; got {value!r}")
    return number


def _exact_keys(mapping: object, keys: set[str], what: str) -> dict:
    if not isinstance(mapping, dict):
        raise StateFileError(f"{what} must be an object; got {type(mapping).__name__}")
    missing, extra = sorted(keys - set(mapping)), sorted(set(mapping) - keys)
    if missing or extra:
        raise StateFileError(f"{what}: missing {missing}, unknown {extra}")
    return mapping


@dataclass(frozen=True)
class StateCapture:
    """What the minimal format holds: the hand's and the coupled finger's inputs."""

    hand: Any  # app.hand_state.HandInputs
    coupled: Any  # app.state.CoupledFingerInputs


class StateV1:
    """The earlier minimal versioned JSON of :class:`app.state.ReviewState`'s inputs (read
    only to migrate it: :data:`REVIEW_FILE` is the format)::

        {"format": "fingerviz-state", "version": 1, "saved_at": "2026-12-15T10:00:00Z",
         "hand": {"design": {<SphericalFingerParams fields>}, "q": [[4 rad] x 3],
                  "f10": N, "preset": str},
         "coupled": {"parameter_set": str, "target_mm": [3], "solver": str, "dphi": rad,
                     "compare": bool}}

    The hand's placement and joint stops are :class:`kinematics.hand.HandParams`' defaults
    (the app changes only the finger design). Decoding checks every key and type, refuses
    NaN and infinities, and lets the core's constructors check the values.
    """

    name = "fingerviz-state"
    version = 1

    def capture(self, state: ReviewState) -> StateCapture:
        return StateCapture(hand=state.hand.inputs, coupled=state.coupled.inputs)

    def encode(self, captured: StateCapture) -> bytes:
        hand, coupled = captured.hand, captured.coupled
        design = {f.name: getattr(hand.design, f.name) for f in fields(hand.design)}
        document = {
            "format": self.name,
            "version": self.version,
            "saved_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "hand": {
                "design": design,
                "q": [list(row) for row in hand.q],
                "f10": hand.f10,
                "preset": hand.preset,
            },
            "coupled": {
                "parameter_set": coupled.parameter_set,
                "target_mm": list(coupled.target_mm),
                "solver": coupled.solver,
                "dphi": coupled.dphi,
                "compare": coupled.compare,
            },
        }
        return (json.dumps(document, indent=1, allow_nan=False) + "\n").encode()

    def decode(self, data: bytes) -> StateCapture:
        from kinematics.hand import HandParams
        from kinematics.spherical_finger import SphericalFingerParams

        from .hand_state import GRASP_CHOICES, HandInputs
        from .state import CoupledFingerInputs

        if len(data) > MAX_STATE_BYTES:
            raise StateFileError(f"larger than {MAX_STATE_BYTES} bytes: not a fingerviz review")
        try:
            document = json.loads(data.decode("utf-8"), parse_constant=_refuse_constant)
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            raise StateFileError(f"not JSON: {error}") from None
        document = _exact_keys(document, {"format", "version", "saved_at", "hand", "coupled"},
                               "the file")  # fmt: skip
        if document["format"] != self.name:
            raise StateFileError(f"format must be {self.name!r}; got {document['format']!r}")
        if document["version"] != self.version:
            raise StateFileError(
                f"version {document['version']!r} is not one this fingerviz reads ({self.version})"
            )
        hand = _exact_keys(document["hand"], {"design", "q", "f10", "preset"}, "hand")
        names = {f.name for f in fields(SphericalFingerParams)}
        design_values = _exact_keys(hand["design"], names, "hand.design")
        values: dict[str, object] = {}
        for field in fields(SphericalFingerParams):
            value = design_values[field.name]
            if field.type in ("str", str):
                if not isinstance(value, str):
                    raise StateFileError(f"hand.design.{field.name} must be a string")
                values[field.name] = value
            else:
                values[field.name] = _finite(value, f"hand.design.{field.name}")
        q = hand["q"]
        if not (isinstance(q, list) and len(q) == 3 and all(
                isinstance(row, list) and len(row) == 4 for row in q)):  # fmt: skip
            raise StateFileError("hand.q must be 3 rows of 4 angles (rad)")
        pose = tuple(tuple(_finite(v, "hand.q") for v in row) for row in q)
        preset = hand["preset"]
        if preset not in (*GRASP_CHOICES, "custom", "home"):
            raise StateFileError(f"hand.preset {preset!r} is not a preset")
        coupled = _exact_keys(
            document["coupled"], {"parameter_set", "target_mm", "solver", "dphi", "compare"},
            "coupled",
        )  # fmt: skip
        target = coupled["target_mm"]
        if not (isinstance(target, list) and len(target) == 3):
            raise StateFileError("coupled.target_mm must be 3 numbers (mm)")
        if not isinstance(coupled["compare"], bool):
            raise StateFileError("coupled.compare must be true or false")
        for key in ("parameter_set", "solver"):
            if not isinstance(coupled[key], str):
                raise StateFileError(f"coupled.{key} must be a string")
        try:
            design = SphericalFingerParams(**values)  # type: ignore[arg-type]
            inputs = HandInputs(
                params=HandParams(finger=design), q=pose,
                f10=_finite(hand["f10"], "hand.f10"), preset=preset,
            )  # fmt: skip
            coupled_inputs = CoupledFingerInputs(
                parameter_set=coupled["parameter_set"],
                target_mm=tuple(_finite(v, "coupled.target_mm") for v in target),  # type: ignore[arg-type]
                solver=coupled["solver"],
                dphi=_finite(coupled["dphi"], "coupled.dphi"),
                compare=coupled["compare"],
            )
        except StateFileError:
            raise
        except (ValueError, TypeError) as error:
            raise StateFileError(f"invalid review: {error}") from None
        return StateCapture(hand=inputs, coupled=coupled_inputs)

    def restore(self, state: ReviewState, captured: StateCapture) -> None:
        from .state import ReviewInputs

        state.restore(ReviewInputs(hand=captured.hand, coupled=captured.coupled))


#: The earlier minimal format, read (and migrated) by :data:`REVIEW_FILE`.
STATE_V1 = StateV1()


class ReviewFileFormat:
    """The state file as a review file (:class:`app.review.ReviewDocument`).

    ``capture`` takes the state's frozen inputs (:meth:`app.state.ReviewState.inputs`: cheap,
    under its lock); ``encode`` writes their review file (off the lock); ``decode`` reads one
    (every key checked, :class:`app.review.ReviewFileError` becomes :class:`StateFileError`),
    or migrates a :class:`StateV1` file (:attr:`app.review.ReviewDocument.messages` says so);
    ``restore`` makes it the review and starts its history there (a resumed review is where
    Undo starts, as a freshly opened one).
    """

    name = "fingerviz-review"

    def prepare(self) -> None:
        """Import :mod:`app.review` (seconds on a cold start: it reads the panels' ranges)."""
        from . import review  # noqa: F401

    def capture(self, state: ReviewState) -> Any:
        return state.inputs()

    def encode(self, captured: Any) -> bytes:
        from .review import ReviewDocument

        return ReviewDocument.from_inputs(captured).to_json().encode("utf-8")

    def decode(self, data: bytes) -> Any:
        from .review import ReviewDocument, ReviewFileError

        if len(data) > MAX_STATE_BYTES:
            raise StateFileError(f"larger than {MAX_STATE_BYTES} bytes: not a fingerviz review")
        if _is_state_v1(data):
            return self._migrate(STATE_V1.decode(data))
        try:
            return ReviewDocument.from_json(data)
        except ReviewFileError as error:
            raise StateFileError(str(error)) from None

    @staticmethod
    def _migrate(old: StateCapture) -> Any:
        from .review import ReviewDocument

        hand = old.hand
        try:
            document = ReviewDocument(
                design=hand.design, pose=hand.q, f10=hand.f10, preset=hand.preset,
                coupled=old.coupled,
            )  # fmt: skip
        except ValueError as error:
            raise StateFileError(
                f"a state file of the earlier format, not restorable: {error}"
            ) from None
        message = (
            'the state file is of the earlier format ("fingerviz-state" version 1: no grasp '
            "settings); it was read and migrated, and is saved as a review file from now on"
        )
        return replace(document, messages=(message,))

    def restore(self, state: ReviewState, captured: Any) -> None:
        with state._lock:
            state.restore(captured.to_inputs(state.inputs()))
            state.history.reset(state.inputs())


def _is_state_v1(data: bytes) -> bool:
    """Whether ``data`` is a :class:`StateV1` file (its "format" key says so)."""
    try:
        document = json.loads(data.decode("utf-8"), parse_constant=_refuse_constant)
    except (UnicodeDecodeError, json.JSONDecodeError, StateFileError, RecursionError):
        return False
    return isinstance(document, dict) and document.get("format") == StateV1.name


#: The state file's format: the review file of :mod:`app.review`.
REVIEW_FILE = ReviewFileFormat()


class ReviewStore:
    """Saves a review state to ``path`` on every accepted change (see the module docstring).

    Args:
        path: the state file.
        serializer: the format (:data:`REVIEW_FILE`).
        coalesce_s: how long the writer waits after a change for more before writing (a slider
            drag is written a few times a second, not once per step); :meth:`close` writes at
            once.
        keep_previous: before the first write, copy an existing file to
            ``<name>.previous.json`` (a start without ``--resume`` must not lose the review
            saved before).
    """

    def __init__(
        self,
        path: Path,
        serializer: ReviewSerializer = REVIEW_FILE,
        *,
        coalesce_s: float = 0.05,
        keep_previous: bool = True,
    ) -> None:
        self.path = Path(path)
        self.serializer = serializer
        self.coalesce_s = coalesce_s
        self.keep_previous = keep_previous
        self.writes = 0  # files written
        self.last_error: str | None = None
        self._pending: Any = None
        self._has_pending = False
        self._writing = False
        self._closed = False
        self._cond = threading.Condition()
        self._lock_handle = None
        self.enabled = self._acquire()
        self._thread = threading.Thread(target=self._run, name="fingerviz-store", daemon=True)
        if self.enabled:
            self._thread.start()

    @property
    def previous_path(self) -> Path:
        return self.path.with_name(self.path.stem + ".previous" + self.path.suffix)

    def _acquire(self) -> bool:
        """One app saves to a file: an exclusive, non-blocking lock beside it (POSIX)."""
        self.path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return True
        handle = open(self.path.with_name(self.path.name + ".lock"), "a+b")
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            LOG.warning(
                "another fingerviz is saving its review to %s: this one will not save "
                "(give it its own --state-file)", self.path,
            )  # fmt: skip
            return False
        self._lock_handle = handle
        for stale in self.path.parent.glob(f".{self.path.name}.*.tmp"):
            try:  # a write that a crash interrupted: the file itself is whole
                stale.unlink()
            except OSError:
                pass
        return True

    # -- reading ----------------------------------------------------------------------------
    def load(self) -> Any | None:
        """The saved capture, or None if there is no file.

        Raises:
            StateFileError: the file cannot be restored (the message says why).
        """
        if not self.path.exists():
            return None
        try:
            data = read_limited(self.path)
        except OSError as error:
            raise StateFileError(f"cannot read {self.path}: {error}") from None
        try:
            return self.serializer.decode(data)
        except StateFileError as error:
            raise StateFileError(f"{self.path}: {error}") from None

    # -- writing ----------------------------------------------------------------------------
    def attach(self, state: ReviewState) -> None:
        """Save ``state`` on every accepted change from now on (the format's modules are
        imported first, so that the first change is written as fast as the next)."""
        prepare = getattr(self.serializer, "prepare", None)
        if prepare is not None:
            prepare()
        state.subscribe(self._changed)

    def save_now(self, state: ReviewState) -> None:
        """Queue the state as it is now (e.g. right after a restore)."""
        with state._lock:
            self._changed(state, "all")

    def _changed(self, state: ReviewState, _part: str) -> None:
        captured = self.serializer.capture(state)  # under the state's lock: cheap
        with self._cond:
            self._pending = captured
            self._has_pending = True
            self._cond.notify_all()

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._has_pending and not self._closed:
                    self._cond.wait()
                if not self._has_pending and self._closed:
                    return
            if not self._closed and self.coalesce_s > 0:
                time.sleep(self.coalesce_s)  # gather a burst of changes into one write
            with self._cond:
                if not self._has_pending:
                    continue
                captured, self._pending, self._has_pending = self._pending, None, False
                self._writing = True
            try:
                self._write(captured)
            finally:
                with self._cond:
                    self._writing = False
                    self._cond.notify_all()

    def _write(self, captured: Any) -> None:
        try:
            data = self.serializer.encode(captured)
            if self.keep_previous and self.writes == 0 and self.path.exists():
                atomic_write(self.previous_path, read_limited(self.path, 64 * MAX_STATE_BYTES))
            atomic_write(self.path, data)
            self.writes += 1
            self.last_error = None
        except Exception as error:  # a full disk must not take the review down
            self.last_error = f"{type(error).__name__}: {error}"
            LOG.error("could not save the review to %s: %s", self.path, self.last_error)

    def flush(self, timeout: float = 5.0) -> bool:
        """Wait until every accepted change so far is on disk; False on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self.enabled and (self._has_pending or self._writing):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
        return True

    def close(self, timeout: float = 2.0) -> None:
        """Write the last accepted change (if not yet written) and stop the writer."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        if self.enabled:
            self._thread.join(timeout)
        if self._lock_handle is not None:
            self._lock_handle.close()
            self._lock_handle = None


__all__ = [
    "MAX_STATE_BYTES",
    "REVIEW_FILE",
    "STATE_V1",
    "ReviewFileFormat",
    "ReviewSerializer",
    "ReviewStore",
    "StateFileError",
    "atomic_write",
    "default_state_path",
]

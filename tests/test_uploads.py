"""Uploads (app/uploads.py, the Grasp panel's mesh, the Review tab's file): each refusal, in
process, and the size limit enforced on the wire before viser buffers an upload.

A refused upload leaves the shared review as it was and tells the person why; no upload name
reaches a filesystem path (checked with a Python audit hook that sees every file the process
opens while a mesh is parsed).
"""

from __future__ import annotations

import contextlib
import struct
import sys
import threading
import time

import msgspec
import numpy as np
import pytest
import trimesh
import viser
from viser import _messages

from app.grasp_panel import parse_upload
from app.grasp_state import MAX_MESH_FACES, MAX_UPLOAD_BYTES
from app.review import MAX_BYTES, ReviewDocument
from app.state import ReviewState
from app.uploads import UploadRefused, check_upload, shown_name, size_words

# -- names --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "shown"),
    [
        ("../../etc/passwd", "passwd"),
        ("/etc/passwd.stl", "passwd.stl"),
        ("..\\..\\windows\\win.ini", "win.ini"),
        ("C:\\reviews\\x.json", "x.json"),
        ("\x1b[31mred.stl\n", "[31mred.stl"),  # no terminal escape reaches a log line
        ("..", "the uploaded file"),
        ("dir/", "the uploaded file"),
        ("", "the uploaded file"),
        ("x" * 500 + ".stl", "x" * 59 + "…"),
    ],
)
def test_an_upload_name_is_only_its_last_printable_component(name, shown) -> None:
    assert shown_name(name) == shown


def test_check_upload_refuses_type_size_and_emptiness() -> None:
    rules = {"suffixes": (".json",), "max_bytes": 100, "what": "a review file"}
    assert check_upload("../a/B.JSON", b"{}", **rules) == "B.JSON"
    with pytest.raises(UploadRefused, match=r"^passwd refused: upload a review file \(\.json\); "
                       "got no extension$"):  # fmt: skip
        check_upload("../../etc/passwd", b"{}", **rules)
    with pytest.raises(UploadRefused, match=r"^r\.txt refused: .*got \.txt$"):
        check_upload("r.txt", b"{}", **rules)
    with pytest.raises(UploadRefused, match=r"101 bytes is over the 100 bytes limit"):
        check_upload("r.json", b"x" * 101, **rules)
    with pytest.raises(UploadRefused, match="the file is empty"):
        check_upload("r.json", b"", **rules)
    with pytest.raises(UploadRefused, match="no file content"):
        check_upload("r.json", None, **rules)  # type: ignore[arg-type]
    assert size_words(5 * 2**20) == "5 MB" and size_words(5 * 2**20 + 1) == "5.0 MB"


# -- meshes -------------------------------------------------------------------------------------


@contextlib.contextmanager
def files_opened():
    """Every path this process opens inside the block (a ``sys.addaudithook`` on "open")."""
    opened: list[str] = []
    _HOOK_TARGETS.append((opened, threading.get_ident()))
    try:
        yield opened
    finally:
        _HOOK_TARGETS.remove((opened, threading.get_ident()))


_HOOK_TARGETS: list[tuple[list[str], int]] = []


def _audit(event: str, args: tuple) -> None:
    if event == "open" and _HOOK_TARGETS:
        for opened, thread in _HOOK_TARGETS:
            if threading.get_ident() == thread:
                opened.append(str(args[0]))


sys.addaudithook(_audit)


def binary_stl(triangles: np.ndarray) -> bytes:
    """A binary STL of ``(n, 3, 3)`` float32 triangles (normals left zero)."""
    out = [b"\0" * 80, struct.pack("<I", len(triangles))]
    for triangle in np.asarray(triangles, dtype=np.float32):
        out.append(struct.pack("<12fH", 0, 0, 0, *triangle.reshape(-1), 0))
    return b"".join(out)


def box_triangles() -> np.ndarray:
    box = trimesh.creation.box(extents=(20.0, 20.0, 20.0))
    return box.vertices[box.faces]


def test_a_mesh_is_read_from_its_bytes_and_its_name_opens_nothing(tmp_path) -> None:
    secret = tmp_path / "secret.mtl"
    secret.write_text("newmtl secret\nKd 1 0 0\n")
    obj = trimesh.creation.box(extents=(10.0, 10.0, 10.0)).export(file_type="obj")
    obj = f"mtllib {secret}\nmtllib ../../etc/passwd\nusemtl secret\n{obj}"
    with files_opened() as opened:
        data = parse_upload("../../etc/passwd.obj", obj.encode())
        stl = parse_upload(str(secret.with_suffix(".stl")), binary_stl(box_triangles()))
    assert data.name == "passwd.obj" and data.face_count == 12
    assert stl.name == "secret.stl" and stl.face_count == 12
    touched = [p for p in opened if "passwd" in p or "secret" in p or str(tmp_path) in p]
    assert touched == [], touched


@pytest.mark.parametrize(
    ("name", "content", "reason"),
    [
        ("junk.stl", b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 8, "refused"),
        ("junk.obj", bytes(range(256)) * 8, "refused"),
        ("junk.stl", b"solid x\nfacet normal 0 0 0\nouter loop\nvertex 1 2\n", "refused"),
        ("empty.obj", b"# nothing\n", "holds no triangle mesh"),
        ("short.stl", b"\0" * 84 + b"\1\2\3", "refused"),  # a header promising no faces
        ("photo.png", binary_stl(box_triangles()), "upload an STL or OBJ file"),
        ("../../etc/passwd", binary_stl(box_triangles()), "got no extension"),
    ],
)
def test_garbage_and_wrong_types_are_refused(name, content, reason) -> None:
    with pytest.raises(UploadRefused, match=reason) as refused:
        parse_upload(name, content)
    assert str(refused.value).startswith(f"{shown_name(name)} refused")


def test_a_mesh_with_non_finite_or_open_geometry_is_refused() -> None:
    triangles = box_triangles()
    bad = triangles.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(UploadRefused, match=r"nan\.stl refused"):
        parse_upload("nan.stl", binary_stl(bad))
    with pytest.raises(UploadRefused, match=r"open\.stl refused: .*watertight"):
        parse_upload("open.stl", binary_stl(triangles[:-1]))
    flipped = triangles.copy()
    flipped[0] = flipped[0][::-1]  # one face turned inside out
    with pytest.raises(UploadRefused, match=r"flipped\.stl refused"):
        parse_upload("flipped.stl", binary_stl(flipped))


def test_the_mesh_limits() -> None:
    with pytest.raises(UploadRefused, match=r"over the 5 MB limit"):
        parse_upload("big.stl", b"\0" * (MAX_UPLOAD_BYTES + 1))
    many = trimesh.creation.icosphere(subdivisions=4, radius=19.0)
    assert len(many.faces) > MAX_MESH_FACES
    with pytest.raises(UploadRefused, match=f"more than the {MAX_MESH_FACES}"):
        parse_upload("many.stl", binary_stl(many.vertices[many.faces]))


# -- in the app: the panels and the wire ----------------------------------------------------


def _upload(button, name: str, content: bytes) -> None:
    button._impl.value = viser.UploadedFile(name, content)
    for callback in list(button._impl.update_cb):
        callback(viser.GuiEvent(client=None, client_id=None, target=button))


def test_a_refused_review_upload_keeps_the_review(page) -> None:
    app = page.app
    app.state.set_f10(2.0)
    before = app.state.inputs()
    good = ReviewDocument.from_inputs(ReviewState().inputs()).to_json().encode()
    for name, content, reason in [
        ("../../etc/passwd", good, "got no extension"),
        ("review.txt", good, "got .txt"),
        ("review.json", b"\xff\xfe garbage", "not UTF-8"),
        ("review.json", b"x" * (MAX_BYTES + 1), "over the 1 MB limit"),
        ("review.json", b"", "the file is empty"),
    ]:
        _upload(page.review_panel.load, name, content)
        assert app.state.inputs() == before, name
        title, text = page.messages[-1]
        assert title == "Refused: Load review" and reason in text, (name, text)
        assert text.startswith(f"{shown_name(name)} refused") and "review in use is kept" in text


def _wait(predicate, what: str, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, what
        time.sleep(0.02)


@pytest.mark.parametrize(("panel", "limit"), [("grasp", MAX_UPLOAD_BYTES), ("review", MAX_BYTES)])
def test_an_oversize_upload_is_refused_before_it_is_received(running_app, panel, limit) -> None:
    """A page announces an upload over the limit: refused at the announcement (nothing is
    buffered, the parts that follow are ignored), the person told; then an upload announced
    small whose parts add up to more is dropped as soon as they do."""
    from tests.wspage import WsPage

    app = running_app
    with WsPage(app.url) as ws:
        (session,) = app.wait_for_sessions(1)
        button = session.grasp_panel.upload if panel == "grasp" else session.review_panel.load
        gui = session.client.gui
        before = app.state.grasp, app.state.inputs()
        uuid = button._impl.uuid

        def send(message) -> None:
            data = msgspec.msgpack.encode(message.as_serializable_dict())
            ws._loop.call_soon_threadsafe(ws._outbox.put_nowait, data)

        send(_messages.FileTransferStartUpload(
            source_component_uuid=uuid, transfer_uuid="big", filename="../../big.stl",
            mime_type="model/stl", part_count=3, size_bytes=limit + 1,
        ))  # fmt: skip
        for index in range(3):
            send(_messages.FileTransferPart(uuid, "big", index, b"\0" * 1000))
        _wait(lambda: len(session.messages) >= 1, "no refusal was told")
        title, text = session.messages[-1]
        assert title in ("Refused: the upload", "Refused: Load review")
        assert text.startswith("big.stl refused:") and "over the" in text
        time.sleep(0.3)
        assert "big" not in gui._current_file_upload_states

        send(_messages.FileTransferStartUpload(
            source_component_uuid=uuid, transfer_uuid="liar", filename="liar.stl",
            mime_type="model/stl", part_count=2, size_bytes=10,
        ))  # fmt: skip
        _wait(lambda: "liar" in gui._current_file_upload_states, "the small upload did not start")
        send(_messages.FileTransferPart(uuid, "liar", 0, b"\0" * 4096))
        _wait(lambda: len(session.messages) >= 2, "the lying upload was not refused")
        assert "more than the 10 bytes it announced" in session.messages[-1][1]
        assert "liar" not in gui._current_file_upload_states
        assert (app.state.grasp, app.state.inputs()) == before


def test_limit_upload_leaves_a_viser_without_the_hook_alone() -> None:
    from app.uploads import limit_upload

    class Button:
        class _impl:
            uuid = "u"

    assert limit_upload(object(), Button(), 10, lambda *_: None) is False

    class Interface:
        def __init__(self) -> None:
            self.handlers = {}

        def register_handler(self, cls, callback) -> None:
            self.handlers.setdefault(cls, []).append(callback)

        def unregister_handler(self, cls, callback) -> None:
            assert cls in self.handlers
            self.handlers[cls].remove(callback)

        def queue_message(self, message) -> None:
            pass

    class Gui:  # viser's names, but only the start handler registered
        def __init__(self) -> None:
            self._websock_interface = Interface()
            self._current_file_upload_states = {}
            self._websock_interface.register_handler(
                _messages.FileTransferStartUpload, self._handle_file_transfer_start
            )

        def _handle_file_transfer_start(self, client_id, message) -> None:
            pass

        def _handle_file_transfer_part(self, client_id, message) -> None:
            pass

    gui = Gui()
    before = {k: list(v) for k, v in gui._websock_interface.handlers.items()}
    assert limit_upload(gui, Button(), 10, lambda *_: None) is False
    assert gui._websock_interface.handlers == before  # put back as it was
    assert not hasattr(gui, "_fingerviz_upload_limits")

"""app/scene_poses.py: set_pose moves a node as viser's own setters do (its state and the
messages a page receives), for shared and client-scoped nodes, and refuses what they refuse."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import viser

from app import scene_poses
from app.scene_poses import set_pose
from tests.conftest import free_port
from tests.wspage import WsPage, decode_frame


class Recorder(WsPage):
    """A page that keeps every pose message it receives: name -> (position, wxyz)."""

    def __init__(self, url: str) -> None:
        super().__init__(url)
        self.poses: dict[str, dict[str, tuple]] = {}

    def _take(self, frame: bytes) -> None:
        for message in decode_frame(frame):
            kind = message.get("type")
            if kind in ("SetPositionMessage", "SetOrientationMessage"):
                key = "position" if kind == "SetPositionMessage" else "wxyz"
                self.poses.setdefault(message["name"], {})[key] = tuple(message[key])
        super()._take(frame)


def wait_for(predicate, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def mesh(scene, name: str):
    return scene.add_mesh_simple(
        name, vertices=np.eye(3, dtype=np.float32), faces=np.array([[0, 1, 2]], dtype=np.uint32)
    )


def test_the_fast_path_is_used_with_this_viser():
    assert scene_poses.FAST, "viser's node state is not as app/scene_poses.py expects"


def test_set_pose_moves_shared_and_client_nodes_as_the_setters_do():
    server = viser.ViserServer(port=free_port(), verbose=False)
    try:
        url = f"http://127.0.0.1:{server.get_port()}"
        with Recorder(url) as first, Recorder(url) as second:
            wait_for(lambda: len(server.get_clients()) == 2)
            shared = mesh(server.scene, "/shared")
            clients = list(server.get_clients().values())
            mine = mesh(clients[0].scene, "/mine")
            angle = 0.3
            wxyz = (math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2))
            set_pose(shared, (0.01, -0.02, 0.03), wxyz)
            set_pose(mine, (0.5, 0.25, 0.125), (0.0, 1.0, 0.0, 0.0))
            np.testing.assert_allclose(shared.position, (0.01, -0.02, 0.03))
            np.testing.assert_allclose(shared.wxyz, wxyz)
            np.testing.assert_allclose(mine.position, (0.5, 0.25, 0.125))
            for page in (first, second):
                wait_for(lambda page=page: "/shared" in page.poses
                         and len(page.poses["/shared"]) == 2)  # fmt: skip
                assert page.poses["/shared"]["position"] == pytest.approx((0.01, -0.02, 0.03))
                assert page.poses["/shared"]["wxyz"] == pytest.approx(wxyz)
            # The client-scoped node's pose reaches one page only.
            wait_for(lambda: "/mine" in first.poses or "/mine" in second.poses)
            time.sleep(0.3)
            assert ("/mine" in first.poses) != ("/mine" in second.poses)
            receiver = first if "/mine" in first.poses else second
            assert receiver.poses["/mine"]["position"] == pytest.approx((0.5, 0.25, 0.125))
    finally:
        server.stop()


def test_set_pose_refuses_a_removed_node_and_a_non_finite_pose():
    server = viser.ViserServer(port=free_port(), verbose=False)
    try:
        node = mesh(server.scene, "/node")
        with pytest.raises(ValueError, match="finite"):
            set_pose(node, (0.0, float("nan"), 0.0), (1.0, 0.0, 0.0, 0.0))
        with pytest.raises(ValueError, match="finite"):
            set_pose(node, (0.0, 0.0, 0.0), (float("inf"), 0.0, 0.0, 0.0))
        np.testing.assert_array_equal(node.position, (0.0, 0.0, 0.0))
        node.remove()
        with pytest.raises(RuntimeError, match="removed"):
            set_pose(node, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))
    finally:
        server.stop()

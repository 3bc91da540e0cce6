"""CI: the wheel, installed as a user installs it, serves the page with the hand.

Builds the wheel and the sdist (``python -m build``) into a temporary directory, installs the
wheel into a fresh virtual environment there (not the checkout's ``.venv``), starts ``fingerviz``
from a directory outside the checkout on a free port (its state file there too), and checks:

* the installed package is the one in the fresh environment, not the checkout;
* ``GET /`` answers 200 with viser's HTML page;
* a websocket page (speaking viser's protocol as a browser tab does) receives the hand: the
  palm and the links of all three fingers among the scene's nodes, each with a mesh;

then stops it with SIGTERM (it must exit 0 within 5 s). Exits non-zero with one line saying
what failed. Run by ``.ci/run``: ``.venv/bin/python .ci/check_wheel.py``.
"""

from __future__ import annotations

import asyncio
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: What the page's scene must hold: the palm and, per finger, its links (app/hand_scene.py).
REQUIRED_PREFIXES = ("/hand/palm", "/hand/finger_1/", "/hand/finger_2/", "/hand/finger_3/")


def fail(message: str) -> None:
    print(f"check_wheel: FAILED: {message}", flush=True)
    sys.exit(1)


def run(args: list[str], **kwargs) -> None:
    print("+", " ".join(str(a) for a in args), flush=True)
    result = subprocess.run(args, capture_output=True, text=True, **kwargs)
    if result.returncode != 0:
        print(result.stdout[-4000:], result.stderr[-4000:], sep="\n")
        fail(f"{args[0]} {args[1] if len(args) > 1 else ''} exited {result.returncode}")


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


async def scene_nodes(url: str, timeout: float) -> dict[str, str]:
    """Node name -> message type of every scene node the page is sent within ``timeout`` s
    (until every :data:`REQUIRED_PREFIXES` has a mesh)."""
    import msgspec
    import viser
    import websockets
    from viser import _messages

    sys.path.insert(0, str(ROOT))
    from tests.wspage import decode_frame

    camera = _messages.ViewerCameraMessage(
        wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.3, -0.3, 0.3), fov=math.radians(50.0),
        near=0.01, far=100.0, image_height=800, image_width=880, look_at=(0.0, 0.0, 0.05),
        up_direction=(0.0, 0.0, 1.0),
    )  # fmt: skip
    nodes: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    async with websockets.connect(
        url.replace("http://", "ws://"), subprotocols=[f"viser-v{viser.__version__}"],
        max_size=None,
    ) as ws:  # fmt: skip
        await ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
        while time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except asyncio.TimeoutError:
                continue
            for message in decode_frame(frame):
                name = message.get("name")
                if isinstance(name, str) and message.get("type", "").endswith("Message"):
                    nodes.setdefault(name, message["type"])
            if all(_has_mesh(nodes, prefix) for prefix in REQUIRED_PREFIXES):
                break
    return nodes


def _has_mesh(nodes: dict[str, str], prefix: str) -> bool:
    return any(name.startswith(prefix) and "Mesh" in kind for name, kind in nodes.items())


def main() -> int:
    work = Path(tempfile.mkdtemp(prefix="fingerviz-wheel-"))
    process = None
    try:
        dist = work / "dist"
        run([sys.executable, "-m", "build", "--outdir", str(dist), str(ROOT)])
        wheels = sorted(dist.glob("fingerviz-*.whl"))
        sdists = sorted(dist.glob("fingerviz-*.tar.gz"))
        if len(wheels) != 1 or len(sdists) != 1:
            fail(f"expected one wheel and one sdist in {dist}; got {sorted(os.listdir(dist))}")
        venv = work / "venv"
        run([sys.executable, "-m", "venv", str(venv)])
        python = venv / "bin" / "python"
        run([str(python), "-m", "pip", "install", "-q", str(wheels[0])])
        elsewhere = work / "elsewhere"
        elsewhere.mkdir()
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
        env["XDG_STATE_HOME"] = str(work / "state")
        where = subprocess.run(
            [str(python), "-c", "import app, assets; print(app.__file__); print(assets.__file__)"],
            capture_output=True, text=True, cwd=elsewhere, env=env,
        )  # fmt: skip
        for line in where.stdout.split():
            if not line.startswith(str(venv)):
                fail(f"the installed package is imported from {line}, not the fresh environment")
        port = free_port()
        started = time.monotonic()
        process = subprocess.Popen(
            [str(venv / "bin" / "fingerviz"), "--port", str(port)], cwd=elsewhere, env=env,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        assert process.stdout is not None
        lines: list[str] = []
        url = None
        while url is None:
            line = process.stdout.readline()
            if not line:
                fail(f"fingerviz exited {process.wait()} before serving: {''.join(lines)[-2000:]}")
            lines.append(line)
            found = re.search(r"fingerviz serving at (\S+)", line)
            url = found.group(1) if found else None
            if time.monotonic() - started > 120:
                fail("fingerviz did not serve within 120 s")
        # Keep reading its output from now on: a child whose pipe is full blocks on a write.
        drain = threading.Thread(target=lambda: lines.extend(process.stdout), daemon=True)
        drain.start()
        print(f"fingerviz (installed wheel) serving at {url} after "
              f"{time.monotonic() - started:.1f} s, from {elsewhere}", flush=True)  # fmt: skip
        with urllib.request.urlopen(url, timeout=30) as response:
            body = response.read().decode("utf-8", "replace")
            if response.status != 200 or "<html" not in body.lower():
                fail(f"GET {url} answered {response.status} without an HTML page")
        print(f"GET {url}: 200, {len(body)} bytes of HTML", flush=True)
        nodes = asyncio.run(scene_nodes(url, timeout=90.0))
        missing = [p for p in REQUIRED_PREFIXES if not _has_mesh(nodes, p)]
        if missing:
            fail(f"the page's scene has no mesh under {missing}; it has {sorted(nodes)[:40]}")
        hand = sorted(n for n in nodes if n.startswith("/hand/"))
        print(f"the page's scene holds the hand: {len(hand)} nodes under /hand "
              f"(e.g. {', '.join(hand[:4])})", flush=True)  # fmt: skip
        process.send_signal(signal.SIGTERM)
        stopped = time.monotonic()
        try:
            code = process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            tail = "".join(lines)[-3000:]
            fail(f"fingerviz did not stop within 5 s of SIGTERM; its last output:\n{tail}")
        if code != 0:
            fail(f"fingerviz exited {code} on SIGTERM")
        print(f"stopped by SIGTERM in {time.monotonic() - stopped:.2f} s; check_wheel: ok")
        process = None
        return 0
    finally:
        if process is not None and process.poll() is None:
            process.kill()
            process.wait()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

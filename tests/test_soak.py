"""The 30-second soak of CI (``tests/benchmarks/bench_load.py --soak 600`` is the long one).

Five websocket pages (in a child process, :mod:`tests.loadgen`) each make a random change of the
shared review about once a second for 30 s after a 5 s warm-up: a slider to a random value, a
grasp preset, or reset to home. The invariants: the server's resident memory grows by less than
50 MB, and the number of scene nodes (the shared scene's and the pages' own) never changes. No
latency is asserted (speed is the benchmark's to print); the changes must have been handled.
"""

from __future__ import annotations

import logging

from tests.conftest import free_port
from tests.loadgen import ServerProbe, run_soak

SOAK_SECONDS = 30.0
RSS_GROWTH_LIMIT_MB = 50.0


def test_a_30_second_soak_keeps_memory_and_scene_bounded(caplog) -> None:
    from app.server import FingervizApp

    caplog.set_level(logging.WARNING, logger="fingerviz")
    app = FingervizApp(port=free_port())
    try:
        probe = ServerProbe(app)
        result = run_soak(app, probe, SOAK_SECONDS, clients=5, interval=1.0, sample_every=5.0)
    finally:
        app.stop()
    samples = result["samples"]
    handled = sum(sample["handling"]["n"] for sample in samples)
    assert sum(result["sent"]) >= 5 * SOAK_SECONDS * 0.5, result["sent"]
    assert handled >= 0.5 * sum(result["sent"]), (handled, result["sent"])
    assert len(result["node_counts"]) == 1, f"the scene's node count changed: {samples}"
    shared, own = result["node_counts"][0]
    assert shared > 50 and own > 0  # the hand and the pages' own nodes were there
    assert result["rss_max_growth_mb"] < RSS_GROWTH_LIMIT_MB, [s["rss_mb"] for s in samples]

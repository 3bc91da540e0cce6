"""Load and soak of the app: many websocket pages on loopback, server-side figures.

Run from the repository root::

    python tests/benchmarks/bench_load.py                    # 1 page, then 50, one driving
    python tests/benchmarks/bench_load.py --clients 20 --changes 60
    python tests/benchmarks/bench_load.py --soak 600         # 10 minutes, five pages

Load (default): the app runs in this process; the pages run in a child process
(:mod:`tests.loadgen`, each a :class:`tests.wspage.WsPage` speaking viser's websocket protocol
as a browser tab does). One page moves the θ2 slider (all three fingers selected, the page's
default) ``--changes`` times, one change every ``--interval`` s (0.5 s by default, so that each
change is handled before the next arrives; with a shorter interval, a drag, the changes queue on
the review state's lock and the figures include that wait); the others only receive. In one
run, first with the driving page alone, then with ``--clients`` pages, it prints:

* the server-side handling of one change (the review state's setter as the panel calls it:
  validate, recompute with the core, tell every listener: the shared scene's update and
  marking every connected page dirty), median and 95th percentile, and the ratio of the 95th
  percentiles (target: at most 2);
* the time from the setter's start until the last page's own panels were updated and handed
  to viser (the pages' updates run on the app's page thread, :mod:`app.fanout`: this is that
  work, not hidden), median and 95th percentile;
* the driving page's first frame after each change (median, p95: it includes the page's own
  polling of its socket, up to 50 ms);
* the bytes per change the driving page receives, and one passive page.

Soak (``--soak SECONDS``): five pages (``--soak-clients``) each make a random change about every
``--soak-interval`` s (a slider to a random value within its range, a grasp preset, or reset to
home). After a 5 s warm-up, every ``--sample`` s: the server's resident memory (after a garbage
collection), its scene node counts (the shared scene, the pages' own scenes) and the handling
times of that window. Prints the table and the verdict: memory growth (target under 50 MB), a
constant node count, the latency percentiles of the first and the last windows.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.conftest import free_port  # noqa: E402
from tests.loadgen import ServerProbe, run_soak, run_sweep  # noqa: E402


def load(args: argparse.Namespace) -> int:
    from app.server import FingervizApp

    app = FingervizApp(port=free_port())
    try:
        probe = ServerProbe(app)
        run_sweep(app, probe, 1, 15, args.interval)  # warm the caches up
        rows = [run_sweep(app, probe, count, args.changes, args.interval)
                for count in (1, args.clients)]  # fmt: skip
    finally:
        app.stop()
    print(f"\nload: {args.changes} θ2 changes (all three fingers), one every {args.interval} s")
    print(f"{'pages':>6} | {'server median':>13} | {'server p95':>10} | "
          f"{'all pages median':>16} | {'all pages p95':>13} | {'reply median':>12} | "
          f"{'reply p95':>9} | {'bytes/change driver':>19} | {'passive':>8}")  # fmt: skip
    for row in rows:
        passive = row["passive_bytes"]
        print(f"{row['count']:>6} | {row['server']['median']:>10.2f} ms | "
              f"{row['server']['p95']:>7.2f} ms | {row['pages']['median']:>13.2f} ms | "
              f"{row['pages']['p95']:>10.2f} ms | {row['reply']['median']:>9.1f} ms | "
              f"{row['reply']['p95']:>6.1f} ms | {row['driver_bytes']:>17,.0f} B | "
              f"{'-' if passive is None else f'{passive:,.0f} B':>8}")  # fmt: skip
    one, many = rows
    ratio = many["server"]["p95"] / one["server"]["p95"]
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print(f"server p95 with {args.clients} pages / with 1: {ratio:.2f} (target <= 2); "
          f"median ratio {many['server']['median'] / one['server']['median']:.2f}; "
          f"n = {one['server']['n']}, {many['server']['n']}")  # fmt: skip
    return 0


def soak(args: argparse.Namespace) -> int:
    from app.server import FingervizApp

    app = FingervizApp(port=free_port())
    try:
        probe = ServerProbe(app)
        result = run_soak(app, probe, args.soak, clients=args.soak_clients,
                          interval=args.soak_interval, sample_every=args.sample)  # fmt: skip
    finally:
        app.stop()
    print(f"\nsoak: {args.soak:g} s, {args.soak_clients} pages, a random change about every "
          f"{args.soak_interval} s each ({sum(result['sent'])} changes sent)")  # fmt: skip
    print(f"{'t (s)':>7} | {'RSS (MB)':>8} | {'nodes shared/own':>16} | {'changes':>7} | "
          f"{'median':>9} | {'p95':>9}")  # fmt: skip
    for s in result["samples"]:
        h = s["handling"]
        median = "-" if math.isnan(h["median"]) else f"{h['median']:.2f} ms"
        p95 = "-" if math.isnan(h["p95"]) else f"{h['p95']:.2f} ms"
        nodes = f"{s['nodes'][0]}/{s['nodes'][1]}"
        print(f"{s['t']:>7.1f} | {s['rss_mb']:>8.1f} | {nodes:>16} | {h['n']:>7} | "
              f"{median:>9} | {p95:>9}")  # fmt: skip
    windows = [s["handling"] for s in result["samples"] if s["handling"]["n"]]
    growth, largest = result["rss_growth_mb"], result["rss_max_growth_mb"]
    print(f"RSS growth {growth:+.1f} MB (largest {largest:+.1f} MB; target < 50 MB); "
          f"node counts seen {result['node_counts']} (target: one)")  # fmt: skip
    if windows:
        first, last = windows[0], windows[-1]
        print(
            f"handling first window median {first['median']:.2f} ms p95 {first['p95']:.2f} ms;"
            f" last window median {last['median']:.2f} ms p95 {last['p95']:.2f} ms"
        )
    ok = result["rss_growth_mb"] < 50.0 and len(result["node_counts"]) == 1
    print("verdict:", "ok" if ok else "FAILED")
    return 0 if ok else 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--changes", type=int, default=100)
    interval_help = (
        "s between changes (0.5: each change is handled before the next arrives; 0.15 or "
        "less, a drag: changes queue on the state's lock)"
    )
    parser.add_argument("--interval", type=float, default=0.5, help=interval_help)
    parser.add_argument("--soak", type=float, default=0.0, help="soak for SECONDS instead")
    parser.add_argument("--soak-clients", type=int, default=5)
    parser.add_argument("--soak-interval", type=float, default=1.0)
    parser.add_argument("--sample", type=float, default=30.0, help="s between soak samples")
    args = parser.parse_args()
    logging.getLogger("fingerviz").setLevel(logging.WARNING)
    return soak(args) if args.soak > 0 else load(args)


if __name__ == "__main__":
    sys.exit(main())

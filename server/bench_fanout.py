"""``courtside bench fanout``: the hub's fan-out time per frame with per-viewer subscription filters.

Runs ``Hub.publish`` in-process for ``--viewers`` viewers on null connections (their transports count
bytes and do nothing else, so the figure is the hub's own CPU cost without the kernel's, the strictest
ratio; timed as this thread's CPU time, so a preemption on a shared machine does not count) in four
set-ups: default subscriptions; ``--viewers`` distinct ``--filter-size``-id filters that each hold every player on court (``filters``: distinct filters, one effective variant); distinct filters
that each hold a random subset of the players on court (``subsets``: up to one variant per viewer, the
worst case); and the ``filters`` through the per-filter copy + serialise (``codec.filter_frame``) the
hub used before grouping by effective variant, as the baseline.
"""

from __future__ import annotations

import argparse
import random
import sys
import time
from types import SimpleNamespace

from perception.argtypes import positive_int
from perception.jsonout import dumps
from server import codec
from server.hub import Client, Hub, Published, Subscription
from server.source import SimulatedSource

__all__ = ["add_arguments", "run", "measure"]


class _NullTransport:
    def __init__(self) -> None:
        self.bytes = 0

    def write(self, data: bytes) -> None:
        self.bytes += len(data)

    def is_closing(self) -> bool:
        return False

    def get_write_buffer_size(self) -> int:
        return 0


def _conn():
    from websockets.protocol import State

    proto = SimpleNamespace(state=State.OPEN, expect_continuation_frame=False, extensions=[])
    return SimpleNamespace(protocol=proto, transport=_NullTransport())


def _filters(n: int, size: int, on_court: list[int], seed: int, subsets: bool) -> list[frozenset[int]]:
    """``n`` distinct ``size``-id filters: each holds every player on court plus other ids (a season roster),
    or with ``subsets`` a random subset of the players on court (each viewer sees a different team)."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        some = set(rng.sample(on_court, rng.randint(1, len(on_court)))) if subsets else set(on_court)
        ids = set(rng.sample(range(1000, 1_000_000), size - len(some))) | some
        out.append(frozenset(ids))
    return out


def measure(viewers: int = 250, filter_size: int = 1000, frames: int = 200, players: int = 10,
            seed: int = 0) -> dict:
    """ms per frame of the three set-ups (see the module docstring), with the filtered / default ratios."""
    src = SimulatedSource(players=players, seconds=frames / 10 + 1, backend="walkers", seed=seed)
    items = []
    for st in src.states():
        f = codec.encode_frame(st.tracks, st.poses)
        items.append(Published(st.frame_id, st.t_capture_us, f, f.SerializeToString()))
        if len(items) == frames:
            break
    on_court = [p.player_id for p in items[0].frame.players]
    filters = _filters(viewers, filter_size, on_court, seed, subsets=False)
    subsets = _filters(viewers, filter_size, on_court, seed, subsets=True)
    out = {"viewers": viewers, "filter_size": filter_size, "frames": len(items), "players": players}
    for name, subs in (("default", [Subscription()] * viewers),
                       ("filters", [Subscription(players=f) for f in filters]),
                       ("subsets", [Subscription(players=f) for f in subsets])):
        hub = Hub(src.info)
        for s in subs:
            c = Client(_conn(), "0", sub=s)
            hub.clients.add(c)
        t0 = time.thread_time()
        for it in items:
            hub.publish(it)
        out[f"{name}_ms"] = round((time.thread_time() - t0) * 1e3 / len(items), 4)
    t0 = time.thread_time()
    for it in items:  # the old per-filter path: a copy and a serialisation per distinct filter
        for f in filters:
            codec.pack_bytes("frame", codec.filter_frame(it.frame, f).SerializeToString())
    out["per_filter_copy_ms"] = round((time.thread_time() - t0) * 1e3 / len(items), 4)
    out["filters_over_default"] = round(out["filters_ms"] / out["default_ms"], 2)
    out["subsets_over_default"] = round(out["subsets_ms"] / out["default_ms"], 2)
    out["per_filter_copy_over_default"] = round(out["per_filter_copy_ms"] / out["default_ms"], 2)
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--viewers", type=positive_int, default=250, help="viewers (default 250)")
    parser.add_argument("--filter-size", type=positive_int, default=1000, help="ids per filter (default 1000)")
    parser.add_argument("--frames", type=positive_int, default=200, help="frames published (default 200)")
    parser.add_argument("--players", type=positive_int, default=10, help="players on court (default 10)")
    parser.add_argument("--repeat", type=positive_int, default=3, help="runs; the median is reported (default 3)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    if args.filter_size < args.players:
        print("courtside: error: --filter-size must be at least --players", file=sys.stderr)
        return 2
    runs = []
    for k in range(args.repeat):
        runs.append(measure(args.viewers, args.filter_size, args.frames, args.players, seed=k))
        r = runs[-1]
        print(f"bench fanout: run {k + 1}/{args.repeat}: default {r['default_ms']} ms, filters {r['filters_ms']} ms, "
              f"subsets {r['subsets_ms']} ms, per-filter copy {r['per_filter_copy_ms']} ms per frame", file=sys.stderr)
    mid = sorted(runs, key=lambda r: r["filters_over_default"])[len(runs) // 2]
    if args.json:
        print(dumps({**mid, "runs": runs}))
    else:
        print(f"{mid['viewers']} viewers, {mid['filter_size']}-id filters: {mid['filters_over_default']}x the default "
              f"fan-out, {mid['subsets_over_default']}x when every viewer sees a different subset "
              f"(the per-filter copy: {mid['per_filter_copy_over_default']}x)")
    return 0

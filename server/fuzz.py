"""Client-message fuzzing: random and mutated messages against a running server.

Seeds are valid client Envelopes (Subscribe, Ping, Seek with varied fields) and server-only ones;
each message is a seed mutated by bit flips, byte insertions / deletions, truncation or splicing, or
plain random bytes, or a text message. Connections the server closes are reopened. ``fuzz`` returns
how many messages were sent and how the connections ended; the server's own
``courtside_client_messages_total`` counts what it received.
"""

from __future__ import annotations

import asyncio
import random

from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

from proto import courtside_pb2 as pb
from server import codec

__all__ = ["seeds", "mutate", "fuzz", "fuzz_server"]


def seeds() -> list[bytes]:
    """Valid (and some server-only) Envelopes to mutate."""
    out = [
        codec.pack(pb.Subscribe()),
        codec.pack(pb.Subscribe(channels=[pb.CHANNEL_FRAMES, pb.CHANNEL_STATS], player_ids=[1, 2, 3],
                                max_rate_hz=5.0, joints_off=True)),
        codec.pack(pb.Subscribe(player_ids=list(range(50)), token="x" * 20)),
        codec.pack(pb.Ping(client_time_us=codec.now_us(), nonce=12345)),
        codec.pack(pb.Seek(time_us=1_700_000_000_000_000, speed=2.0, pause=True, token="t")),
        codec.pack(pb.Frame(frame_id=3)),
        codec.pack(pb.Error(code=pb.ERROR_CODE_INTERNAL, message="x")),
    ]
    return out


def mutate(rng: random.Random, pool: list[bytes]) -> bytes | str:
    """One fuzzed message."""
    r = rng.random()
    if r < 0.05:
        return "text " * rng.randint(0, 20)
    if r < 0.15:
        return rng.randbytes(rng.randint(0, 300))
    b = bytearray(rng.choice(pool))
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(5)
        if op == 0 and b:
            i = rng.randrange(len(b))
            b[i] ^= 1 << rng.randrange(8)
        elif op == 1:
            b.insert(rng.randrange(len(b) + 1), rng.randrange(256))
        elif op == 2 and b:
            del b[rng.randrange(len(b))]
        elif op == 3 and b:
            del b[rng.randrange(len(b)):]
        else:
            b += rng.choice(pool)[: rng.randint(0, 40)]
    return bytes(b)


async def fuzz(url: str, n: int, *, seed: int = 0, connections: int = 4) -> dict:
    """Send ``n`` fuzzed messages over ``connections`` parallel connections (reopened when closed).

    Returns:
        {"sent", "reconnects", "close_codes": {code: count}, "refused"}.
    """
    rng = random.Random(seed)
    pool = seeds()
    per = [n // connections + (1 if i < n % connections else 0) for i in range(connections)]
    stats = {"sent": 0, "reconnects": 0, "close_codes": {}, "refused": 0}

    async def worker(count: int, r: random.Random) -> None:
        ws = None
        left = count
        while left > 0:
            if ws is None:
                try:
                    ws = await connect(url, compression=None, open_timeout=10, max_size=2**22)
                except (OSError, InvalidStatus, asyncio.TimeoutError):
                    stats["refused"] += 1
                    await asyncio.sleep(0.05)
                    continue
            msg = mutate(r, pool)
            try:
                await ws.send(msg)
                stats["sent"] += 1
                left -= 1
                await asyncio.sleep(0)
                if ws.protocol.close_rcvd is not None or ws.protocol.state.name != "OPEN":
                    raise ConnectionClosed(ws.protocol.close_rcvd, None)
            except ConnectionClosed:
                code = ws.protocol.close_rcvd.code if ws.protocol.close_rcvd else -1
                stats["close_codes"][code] = stats["close_codes"].get(code, 0) + 1
                stats["reconnects"] += 1
                try:
                    await ws.close()
                except Exception:  # noqa: BLE001
                    pass
                ws = None
        if ws is not None:
            await ws.close()

    await asyncio.gather(*(worker(c, random.Random(rng.random())) for c in per))
    return stats


async def fuzz_server(n: int, *, connections: int = 4, seed: int = 7, rate_hz: float = 20.0) -> dict:
    """Fuzz an in-process server streaming a simulated game while one well-behaved viewer watches.

    Returns:
        ``fuzz``'s counts plus ``server_received`` (messages the server parsed), ``server_bad`` (bad-message
        closes it counted), ``viewer_frames``, ``viewer_max_gap_s`` (longest wait between two frames of the
        good viewer), ``viewer_rtt_s`` (a Ping after the storm) and ``source_alive``.
    """
    import time

    from server.client import StreamClient
    from server.local import LocalStream
    from server.source import SimulatedSource

    src = SimulatedSource(players=10, seconds=1e6, backend="walkers", rate_hz=rate_hz)
    opts = {"message_rate": 1e6, "message_burst": 1e6, "max_per_address": 10_000}
    async with LocalStream(src, server_options=opts) as s:
        await s.wait_frames(2)
        async with StreamClient(s.url) as good:
            stop = asyncio.Event()
            times: list[float] = []

            async def watch():
                while not stop.is_set():
                    await good.next_frame(timeout=5)
                    times.append(time.monotonic())

            watcher = asyncio.create_task(watch())
            t0 = time.monotonic()
            result = await fuzz(s.url, n, seed=seed, connections=connections)
            result["seconds"] = round(time.monotonic() - t0, 1)
            # watch for at least 1.5 s in all, so a short storm still shows whether frames kept coming
            await asyncio.sleep(max(0.3, 1.5 - (time.monotonic() - t0)))
            stop.set()
            await watcher
            rtt, _ = await good.ping()
        result["server_received"] = int(s.metrics.counter("client_messages_total"))
        result["server_bad"] = int(sum(v for k, v in s.metrics.counters.items()
                                       if k.startswith("bad_client_messages_total")))
        gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
        result.update(viewer_frames=len(times), viewer_max_gap_s=round(max(gaps), 3) if gaps else None,
                      viewer_rtt_s=round(rtt, 4), source_alive=s.runner.alive)
    return result

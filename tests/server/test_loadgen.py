"""The load generator's envelope-head reader agrees with protobuf's parse."""

from __future__ import annotations

from proto import courtside_pb2 as pb
from server import codec
from server.loadgen import envelope_head


def test_envelope_head_matches_protobuf():
    frame = pb.Frame(frame_id=7)
    frame.players.add(player_id=3)
    cases = [codec.pack_bytes("frame", frame.SerializeToString(), sequence=s, capture_time_us=t, send_time_us=u)
             for s, t, u in ((0, 0, 0), (1, 1_766_000_000_000_000, 1_766_000_000_000_123), (2**40, -5, 9))]
    cases.append(codec.pack(pb.Stats(frame_id=3), sequence=9, capture_time_us=11))
    cases.append(codec.pack(pb.Pong(nonce=4), sequence=10))
    for data in cases:
        env = pb.Envelope.FromString(data)
        want = env.sequence, env.capture_time_us, env.send_time_us, env.WhichOneof("payload") == "frame"
        assert envelope_head(data) == want


def test_envelope_head_refuses_what_it_cannot_read():
    assert envelope_head(b"") is None
    assert envelope_head(b"\x08") is None  # a tag without its value
    assert envelope_head(b"\x0d\x00\x00\x00\x00") is None  # field 1 as fixed32: not an Envelope head


def test_polled_probes_measure_every_frame_without_the_event_loop():
    """``probe_poll_s``: probes read in sweeps get the frames, each with the kernel's arrival stamp."""
    import asyncio

    from server.loadgen import run_viewers
    from server.local import LocalStream
    from server.source import SimulatedSource

    async def go():
        async with LocalStream(SimulatedSource(players=4, seconds=1e6, backend="walkers", rate_hz=20)) as s:
            return await asyncio.wait_for(run_viewers(s.url, 4, 2, 1.5, warmup=0.5, ready_line=False, poll_s=0.2,
                                                      probe_poll_s=0.05), 30)

    r = asyncio.run(go())
    assert r["viewers"] == 4 and r["failed"] == 0
    assert r["messages"] >= 2 * 20  # two probes, 1.5 s at 20 Hz (a loaded machine may release fewer)
    assert len(r["arrival_us"]) == len(r["added_us"]) >= 40
    assert all(a <= b for a, b in zip(r["arrival_us"], r["added_us"], strict=True))  # a sweep reads after arrival

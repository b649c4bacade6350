"""Recording: round trip, periodic index, every possible truncation, kill -9 while recording."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from perception.errors import SensorFileError
from server import codec
from server.events import EventDetector
from server.hub import Published
from server.recorder import MAGIC, Recorder, RecordingReader
from server.source import SimulatedSource


def _items(n: int, players: int = 5):
    src = SimulatedSource(players=players, seconds=n / 10, backend="walkers")
    ev = EventDetector()
    for st in src.states():
        frame = codec.encode_frame(st.tracks, st.poses)
        stats = codec.encode_stats({}, st.frame_id) if st.frame_id % 10 == 0 else None
        yield Published(st.frame_id, 1_000_000 + st.t_capture_us, frame, frame.SerializeToString(), stats,
                        ev.step(st.tracks))


def _hello():
    return codec.make_hello(game_id="rec-test", rate_hz=10)


def test_round_trip_with_index(tmp_path):
    path = tmp_path / "game.csrec"
    items = list(_items(120))
    with Recorder(path, _hello(), index_every=50) as rec:
        for it in items:
            rec.write_published(it)
    r = RecordingReader(path)
    assert r.hello.game_id == "rec-test" and r.meta["game_id"] == "rec-test"
    assert len(r) == 120 and r.ignored_bytes == 0
    assert sum(1 for k, _o, _l in r.records if k == 2) == 3  # two periodic indexes and the closing one
    assert [e.t_us for e in r.frames] == [it.t_capture_us for it in items]
    frames = [e for e in r.envelopes() if e.WhichOneof("payload") == "frame"]
    assert [e.frame.frame_id for e in frames] == list(range(120))
    assert frames[7].frame == items[7].frame
    kinds = [e.WhichOneof("payload") for e in r.envelopes(60)]
    assert kinds[0] == "stats" and kinds.count("frame") == 60  # the stats recorded with frame 60 come first
    assert r.frame_index_at(items[33].t_capture_us + 1) == 33 and r.frame_index_at(0) == 0


def test_every_truncation_stays_readable_and_loses_at_most_one_frame(tmp_path):
    path = tmp_path / "full.csrec"
    with Recorder(path, _hello(), index_every=3) as rec:
        for it in _items(7, players=1):
            rec.write_published(it)
    data = path.read_bytes()
    full = RecordingReader(path)
    ends = sorted(off + length for _k, off, length in full.records)  # where complete records end
    cut_path = tmp_path / "cut.csrec"
    header = len(MAGIC) + 4
    for cut in range(ends[0], len(data)):  # from just after the Hello to the end, every byte
        cut_path.write_bytes(data[:cut])
        r = RecordingReader(cut_path)
        complete_frames = sum(1 for e in full.frames if e.offset < cut and _end(full, e.offset) <= cut)
        assert len(r) == complete_frames
        assert r.ignored_bytes == cut - max(e for e in ends if e <= cut)
        r.close()
    for cut in (0, header - 1, header + 3):
        cut_path.write_bytes(data[:cut])
        with pytest.raises(SensorFileError):
            RecordingReader(cut_path)


def _end(reader, record_offset):
    for _k, off, length in reader.records:
        if off - 9 == record_offset:
            return off + length
    raise AssertionError(record_offset)


def _frame_ids(reader: RecordingReader) -> list[int]:
    return [int(env.frame.frame_id) for env in reader.envelopes() if env.WhichOneof("payload") == "frame"]


def test_one_corrupt_record_is_skipped_and_reported(tmp_path):
    path = tmp_path / "c.csrec"
    with Recorder(path, _hello()) as rec:
        for it in _items(10, players=2):
            rec.write_published(it)
    data = bytearray(path.read_bytes())
    fifth = RecordingReader(path).frames[5].offset
    data[fifth + 20] ^= 0xFF  # flip a payload byte: its CRC fails
    path.write_bytes(bytes(data))
    r = RecordingReader(path)
    assert _frame_ids(r) == [0, 1, 2, 3, 4, 6, 7, 8, 9]
    assert [s.offset for s in r.skipped] == [fifth] and "CRC" in r.skipped[0].reason
    assert r.problems()[0].startswith(f"{path}: skipped bytes {fifth}..")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_flipped_block_in_the_middle_loses_only_the_damaged_records(tmp_path, seed):
    import random

    path = tmp_path / "b.csrec"
    with Recorder(path, _hello(), index_every=20) as rec:
        for it in _items(200, players=4):
            rec.write_published(it)
    clean = RecordingReader(path)
    spans = [(e.offset, clean.frames[i + 1].offset if i + 1 < len(clean) else clean.valid_bytes, i)
             for i, e in enumerate(clean.frames)]  # each frame with the stats / events recorded after it
    data = bytearray(path.read_bytes())
    rng = random.Random(seed)
    start = rng.randrange(len(data) // 3, len(data) // 2)
    for k in range(start, start + 300):
        data[k] ^= rng.randrange(1, 256)
    path.write_bytes(bytes(data))
    r = RecordingReader(path)
    damaged = {i for lo, hi, i in spans if lo < start + 300 and hi > start}  # frames whose bytes overlap
    got = _frame_ids(r)
    assert set(range(200)) - set(got) <= damaged  # only the records in the block are lost
    assert len(got) >= 200 - len(damaged) - 1  # a frame record just before the block may be hit by it too
    assert got == sorted(got) and r.skipped
    assert all(s.offset <= start + 300 and s.offset + s.length >= start for s in r.skipped)


def test_damaged_index_is_rebuilt_and_replays_whole(tmp_path):
    path = tmp_path / "i.csrec"
    with Recorder(path, _hello(), index_every=20) as rec:
        for it in _items(100, players=3):
            rec.write_published(it)
    clean = RecordingReader(path)
    index_records = [off for kind, off, _n in clean.records if kind == 2]
    data = bytearray(path.read_bytes())
    # rewrite the second index's first entry to point at no record, with a matching CRC (a "valid" bad index)
    import struct
    import zlib

    off = index_records[1]
    length = struct.unpack_from("<I", data, off - 8)[0]
    struct.pack_into("<qq", data, off + 8, 0, 12345)
    struct.pack_into("<I", data, off - 4, zlib.crc32(bytes(data[off:off + length])))
    path.write_bytes(bytes(data))
    r = RecordingReader(path)
    assert r.index_rebuilt and len(r) == 100 and _frame_ids(r) == list(range(100))
    assert any("rebuilt" in line for line in r.problems())


def test_lost_index_record_is_rebuilt(tmp_path):
    path = tmp_path / "l.csrec"
    with Recorder(path, _hello(), index_every=20) as rec:
        for it in _items(100, players=3):
            rec.write_published(it)
    clean = RecordingReader(path)
    off = [o for kind, o, _n in clean.records if kind == 2][0]
    data = bytearray(path.read_bytes())
    data[off + 3] ^= 0x55  # the first index record fails its CRC and is skipped
    path.write_bytes(bytes(data))
    r = RecordingReader(path)
    assert r.index_rebuilt and _frame_ids(r) == list(range(100)) and len(r.skipped) == 1


def test_repair_writes_a_clean_file(tmp_path):
    path, fixed = tmp_path / "d.csrec", tmp_path / "fixed.csrec"
    with Recorder(path, _hello(), index_every=10) as rec:
        for it in _items(60, players=2):
            rec.write_published(it)
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 64] = bytes(64)
    path.write_bytes(bytes(data) + b"\x01\x02\x03")  # and a partial tail
    r = RecordingReader(path)
    assert r.skipped and r.ignored_bytes == 3
    n = r.repair(fixed)
    again = RecordingReader(fixed)
    assert not again.problems() and len(again) == n == len(r) and _frame_ids(again) == _frame_ids(r)


@pytest.mark.parametrize("kind", ["missing", "directory", "empty"])
def test_unreadable_paths_name_the_file(tmp_path, kind):
    p = tmp_path / "x.csrec"
    if kind == "directory":
        p.mkdir()
    elif kind == "empty":
        p.write_bytes(b"")
    with pytest.raises(SensorFileError) as info:
        RecordingReader(p)
    assert str(p) in str(info.value)


def test_not_a_recording(tmp_path):
    p = tmp_path / "x.csrec"
    p.write_bytes(b"hello world, not a recording at all")
    with pytest.raises(SensorFileError, match="magic"):
        RecordingReader(p)


WRITER = textwrap.dedent("""
    import sys
    from server import codec
    from server.recorder import Recorder
    from server.hub import Published
    from server.source import SimulatedSource
    rec = Recorder(sys.argv[1], codec.make_hello(game_id="kill"), index_every=20)
    for st in SimulatedSource(players=10, seconds=1e6, backend="walkers").states():
        f = codec.encode_frame(st.tracks, st.poses)
        rec.write_published(Published(st.frame_id, st.t_capture_us, f, f.SerializeToString()))
        print(st.frame_id, flush=True)
""")


def test_kill_9_while_recording_loses_at_most_one_frame(tmp_path):
    path = tmp_path / "killed.csrec"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path)], stdout=subprocess.PIPE, text=True)
    announced = -1
    try:
        for line in proc.stdout:
            announced = int(line)
            if announced >= 300:
                break
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(10)
    r = RecordingReader(path)
    ids = [e.frame.frame_id for e in r.envelopes() if e.WhichOneof("payload") == "frame"]
    assert ids == list(range(len(ids)))
    assert len(ids) >= announced + 1  # every announced frame is there (kill -9 keeps what the OS has) ...
    assert len(ids) <= announced + 1 + 256  # ... the writer ran on while we read its output, never less

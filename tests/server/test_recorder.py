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


def test_corrupt_record_stops_the_reader(tmp_path):
    path = tmp_path / "c.csrec"
    with Recorder(path, _hello()) as rec:
        for it in _items(10, players=2):
            rec.write_published(it)
    data = bytearray(path.read_bytes())
    r = RecordingReader(path)
    fifth = r.frames[5].offset
    data[fifth + 20] ^= 0xFF  # flip a payload byte: its CRC fails
    path.write_bytes(bytes(data))
    assert len(RecordingReader(path)) == 5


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

"""The recording format: a length-delimited log of protobuf Envelopes with a periodic index.

Layout (little-endian)::

    file    = MAGIC (8 bytes "CSREC\\x00\\x01\\n") | u32 meta_len | meta (JSON) | record*
    record  = u8 kind | u32 length | u32 crc32(payload) | payload
    kind 1  = one serialised Envelope (Hello first, then Frame / Stats / Event in capture order)
    kind 2  = index: i64 previous_index_offset, then (i64 capture_time_us, i64 record_offset) pairs for
              every Frame record since the previous index (written every ``index_every`` frames)

Every record is written with one ``write`` and flushed to the OS, so a killed process (kill -9) loses at
most the record it was writing; the reader stops at the first short or corrupt record and reports the
bytes it ignored. ``RecordingReader`` walks the record headers (no payload parsing), takes frame times
from the index records and scans only the frames after the last index.
"""

from __future__ import annotations

import json
import mmap
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

from perception.errors import SensorFileError, TruncatedFileError
from proto import courtside_pb2 as pb
from server import codec

__all__ = ["MAGIC", "Recorder", "RecordingReader", "KIND_ENVELOPE", "KIND_INDEX"]

MAGIC = b"CSREC\x00\x01\n"
KIND_ENVELOPE, KIND_INDEX = 1, 2
_HEAD = struct.Struct("<BII")


class Recorder:
    """Append a game to a recording file.

    Args:
        path: the file (created or truncated).
        hello: the game's Hello (recorded first; a replay announces it).
        meta: extra JSON metadata for the header.
        index_every: frames between index records.
        fsync_every: frames between ``os.fsync`` calls (0 = never; the OS still has every record).
    """

    def __init__(self, path: str | Path, hello: pb.Hello, meta: dict | None = None, *, index_every: int = 50,
                 fsync_every: int = 0):
        self.path = Path(path)
        self.index_every, self.fsync_every = index_every, fsync_every
        self._f = open(self.path, "wb", buffering=0)  # noqa: SIM115 - closed in close()
        m = json.dumps({"format": "courtside-recording", "version": 1, "schema_version": codec.SCHEMA_VERSION,
                        "game_id": hello.game_id, **(meta or {})}).encode()
        self._f.write(MAGIC + struct.pack("<I", len(m)) + m)
        self._offset = len(MAGIC) + 4 + len(m)
        self._pending: list[tuple[int, int]] = []
        self._last_index = -1
        self.frames = 0
        self._seq = 0
        self._record(KIND_ENVELOPE, codec.pack(hello, sequence=0))

    def _record(self, kind: int, payload: bytes) -> int:
        offset = self._offset
        self._f.write(_HEAD.pack(kind, len(payload), zlib.crc32(payload)) + payload)  # one write per record
        self._offset += _HEAD.size + len(payload)
        return offset

    def write_envelope(self, data: bytes, capture_time_us: int, is_frame: bool) -> None:
        """Append one serialised Envelope (a Frame when ``is_frame``: it goes into the index)."""
        off = self._record(KIND_ENVELOPE, data)
        if is_frame:
            self._pending.append((capture_time_us, off))
            self.frames += 1
            if len(self._pending) >= self.index_every:
                self._write_index()
            if self.fsync_every and self.frames % self.fsync_every == 0:
                os.fsync(self._f.fileno())

    def write_published(self, item) -> None:
        """Append a ``server.hub.Published`` item: its roster changes, stats and events, then its Frame."""
        t = item.t_capture_us
        if item.roster:
            self._seq += 1
            self.write_envelope(codec.pack(pb.Roster(players=item.roster), sequence=self._seq, capture_time_us=t),
                                t, False)
        if item.stats is not None:
            self._seq += 1
            self.write_envelope(codec.pack(item.stats, sequence=self._seq, capture_time_us=t), t, False)
        for ev in item.events:
            self._seq += 1
            self.write_envelope(codec.pack(ev, sequence=self._seq, capture_time_us=t), t, False)
        self._seq += 1
        self.write_envelope(codec.pack_bytes("frame", item.frame_bytes, sequence=self._seq, capture_time_us=t),
                            t, True)

    def _write_index(self) -> None:
        if not self._pending:
            return
        body = struct.pack("<q", self._last_index) + b"".join(struct.pack("<qq", t, o) for t, o in self._pending)
        self._last_index = self._record(KIND_INDEX, body)
        self._pending = []

    def close(self) -> None:
        """Write the last index and close the file."""
        if self._f.closed:
            return
        self._write_index()
        self._f.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class _Entry:
    t_us: int
    offset: int


class RecordingReader:
    """Random access to a recording.

    Attributes:
        hello: the recorded Hello.
        meta: the header's JSON metadata.
        frames: (capture_time_us, offset) of every Frame record, in order.
        ignored_bytes: bytes at the end that were not a complete record (a crash's partial write).
    Raises:
        SensorFileError: not a recording (names the file); TruncatedFileError when it ends inside the header.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        with open(self.path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size < len(MAGIC) + 4:
                raise TruncatedFileError(self.path, f"{size} bytes is shorter than the recording header")
            self._mm = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        mm = self._mm
        if mm[: len(MAGIC)] != MAGIC:
            raise SensorFileError(self.path, "not a Courtside recording (bad magic)")
        (mlen,) = struct.unpack_from("<I", mm, len(MAGIC))
        start = len(MAGIC) + 4
        if start + mlen > size:
            raise TruncatedFileError(self.path, "the file ends inside its JSON header")
        try:
            self.meta = json.loads(bytes(mm[start:start + mlen]))
        except ValueError as exc:
            raise SensorFileError(self.path, f"bad JSON header: {exc}") from None
        self.records: list[tuple[int, int, int]] = []  # (kind, payload offset, length)
        pos = start + mlen
        while pos + _HEAD.size <= size:
            kind, length, crc = _HEAD.unpack_from(mm, pos)
            body = pos + _HEAD.size
            if kind not in (KIND_ENVELOPE, KIND_INDEX) or body + length > size \
                    or zlib.crc32(mm[body:body + length]) != crc:
                break
            self.records.append((kind, body, length))
            pos = body + length
        self.ignored_bytes = size - pos
        self.valid_bytes = pos
        if not self.records or self.records[0][0] != KIND_ENVELOPE:
            raise SensorFileError(self.path, "no Hello record")
        env = codec.unpack(self._payload(0))
        if env.WhichOneof("payload") != "hello":
            raise SensorFileError(self.path, "the first record is not a Hello")
        self.hello = env.hello
        self.frames = self._frame_table()

    def _payload(self, i: int) -> bytes:
        _kind, off, length = self.records[i]
        return bytes(self._mm[off:off + length])

    def _frame_table(self) -> list[_Entry]:
        """Frame times from index records; frames after the last index are parsed for their time."""
        entries: list[_Entry] = []
        last_index_pos = -1
        for i, (kind, off, length) in enumerate(self.records):
            if kind == KIND_INDEX:
                n = (length - 8) // 16
                for k in range(n):
                    t, o = struct.unpack_from("<qq", self._mm, off + 8 + 16 * k)
                    entries.append(_Entry(t, o))
                last_index_pos = i
        self._record_at = {off - _HEAD.size: i for i, (_k, off, _l) in enumerate(self.records)}
        for i in range(last_index_pos + 1, len(self.records)):
            kind, off, _length = self.records[i]
            if kind != KIND_ENVELOPE or i == 0:
                continue
            env = codec.unpack(self._payload(i))
            if env.WhichOneof("payload") == "frame":
                entries.append(_Entry(env.capture_time_us, off - _HEAD.size))
        return entries

    def __len__(self) -> int:
        return len(self.frames)

    @property
    def start_time_us(self) -> int:
        return self.frames[0].t_us if self.frames else 0

    @property
    def end_time_us(self) -> int:
        return self.frames[-1].t_us if self.frames else 0

    def frame_index_at(self, time_us: int) -> int:
        """Index of the last frame at or before ``time_us`` (0 when before the start)."""
        import bisect

        times = [e.t_us for e in self.frames]
        return max(0, bisect.bisect_right(times, time_us) - 1)

    def envelopes(self, start_frame: int = 0):
        """Yield every Envelope from frame ``start_frame`` on (stats / events recorded with it included)."""
        if not self.frames:
            return
        first_record = self._record_at[self.frames[min(start_frame, len(self.frames) - 1)].offset]
        # back up over the stats / events recorded just before that frame
        i = first_record
        while i > 1 and self.records[i - 1][0] == KIND_ENVELOPE and self._kind_of(i - 1) != "frame":
            i -= 1
        for j in range(i, len(self.records)):
            if self.records[j][0] == KIND_ENVELOPE:
                yield codec.unpack(self._payload(j))

    def _kind_of(self, i: int) -> str | None:
        return codec.unpack(self._payload(i)).WhichOneof("payload")

    def close(self) -> None:
        self._mm.close()

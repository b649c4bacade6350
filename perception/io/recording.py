"""The recording format: a length-delimited log of protobuf Envelopes with a periodic index.

Layout (little-endian)::

    file    = MAGIC (8 bytes "CSREC\\x00\\x01\\n") | u32 meta_len | meta (JSON) | record*
    record  = u8 kind | u32 length | u32 crc32(payload) | payload
    kind 1  = one serialised Envelope (Hello first, then Frame / Stats / Event in capture order)
    kind 2  = index: i64 previous_index_offset, then (i64 capture_time_us, i64 record_offset) pairs for
              every Frame record since the previous index (written every ``index_every`` frames)

Every record is written with one ``write`` and flushed to the OS, so a killed process (kill -9) loses at
most the record it was writing. ``RecordingReader`` walks the record headers (no payload parsing), takes
frame times from the index records and scans only the frames after the last index.

Damage: a record whose kind, length or CRC is wrong is skipped; the reader resynchronises at the next
offset where a whole record with a known kind, a plausible length and a matching CRC32 starts (a false
match needs a 1-in-2^32 CRC coincidence), and reports each skipped range with its byte offset
(``RecordingReader.skipped`` / ``problems()``). A short or corrupt tail with no valid record after it is an
incomplete last record (``ignored_bytes``). An index that does not match the records is ignored and the
frame table rebuilt by parsing every record. ``courtside recording check FILE [--repair OUT]`` reports
and rewrites.
"""

from __future__ import annotations

import json
import mmap
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

from perception.errors import ProtocolError, SensorFileError, TruncatedFileError
from perception.io import wire as codec
from proto import courtside_pb2 as pb

__all__ = ["MAGIC", "Recorder", "RecordingReader", "Skipped", "KIND_ENVELOPE", "KIND_INDEX"]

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
    Raises:
        SensorFileError: the file cannot be created (a missing directory, no permission).
    """

    def __init__(self, path: str | Path, hello: pb.Hello, meta: dict | None = None, *, index_every: int = 50,
                 fsync_every: int = 0):
        self.path = Path(path)
        self.index_every, self.fsync_every = index_every, fsync_every
        if self.path.is_dir():
            raise SensorFileError(self.path, "is a directory; --record needs a file name")
        try:
            self._f = open(self.path, "wb", buffering=0)  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise SensorFileError(self.path, f"cannot create the recording: {exc.strerror or exc}") from None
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


@dataclass(frozen=True)
class Skipped:
    """A byte range of a recording that was not a valid record (damage), skipped by resynchronising."""

    offset: int  # first byte of the range
    length: int  # bytes skipped
    reason: str

    def describe(self, path: str | Path) -> str:
        return f"{path}: skipped bytes {self.offset}..{self.offset + self.length - 1} ({self.length} bytes): " \
               f"{self.reason}"


_MIN_LENGTH = {KIND_ENVELOPE: 2, KIND_INDEX: 8}  # an Envelope has a payload; an index its previous offset


def _valid_at(mm, pos: int, size: int) -> tuple[int, int] | None:
    """(kind, length) when a whole, CRC-correct record starts at ``pos``; else None."""
    if pos + _HEAD.size > size:
        return None
    kind, length, crc = _HEAD.unpack_from(mm, pos)
    body = pos + _HEAD.size
    if kind not in _MIN_LENGTH or length < _MIN_LENGTH[kind] or body + length > size:
        return None
    if kind == KIND_INDEX and (length - 8) % 16:
        return None
    if zlib.crc32(mm[body:body + length]) != crc:
        return None
    return kind, length


def _why_bad(mm, pos: int, size: int) -> str:
    """Why the record at ``pos`` is not valid (for the report)."""
    if pos + _HEAD.size > size:
        return "a partial record header"
    kind, length, _crc = _HEAD.unpack_from(mm, pos)
    if kind not in _MIN_LENGTH:
        return f"unknown record kind {kind}"
    if pos + _HEAD.size + length > size:
        return f"record length {length} runs past the end of the file"
    return "CRC mismatch (damaged record)"


def _resync(mm, pos: int, size: int) -> int | None:
    """The first offset after ``pos`` where a valid record starts (candidates found by their kind byte)."""
    q = pos + 1
    while q + _HEAD.size <= size:
        hits = [h for h in (mm.find(b"\x01", q), mm.find(b"\x02", q)) if h >= 0]
        if not hits:
            return None
        q = min(hits)
        if _valid_at(mm, q, size) is not None:
            return q
        q += 1
    return None


def _open_mmap(path: Path):
    """(mmap, size) of a recording file. Raises: SensorFileError / TruncatedFileError naming the file."""
    if path.is_dir():
        raise SensorFileError(path, "is a directory, not a recording file")
    try:
        f = open(path, "rb")  # noqa: SIM115 - closed below; the mmap outlives it
    except OSError as exc:
        raise SensorFileError(path, f"cannot open: {exc.strerror or exc}") from None
    with f:
        size = os.fstat(f.fileno()).st_size
        if size < len(MAGIC) + 4:
            raise TruncatedFileError(path, f"{size} bytes is shorter than the recording header")
        return mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ), size


class RecordingReader:
    """Random access to a recording, resynchronising past damaged records.

    A record that is not whole and CRC-correct is skipped: the reader looks for the next offset where a
    valid record starts and goes on from there (reported in ``skipped``). An index that does not match
    the records (a lost index record, an entry pointing at no frame, times going backwards) is ignored
    and the frame table rebuilt by parsing every record (``index_rebuilt``).

    Attributes:
        hello: the recorded Hello.
        meta: the header's JSON metadata.
        frames: (capture_time_us, offset) of every Frame record, in order.
        skipped: the damaged byte ranges skipped (``Skipped``), in file order.
        ignored_bytes: bytes at the end that were not a complete record (a crash's partial write).
        index_rebuilt: the frame table came from a scan because the index was damaged or incomplete.
    Raises:
        SensorFileError: not a recording, a directory, missing or unreadable (names the file);
            TruncatedFileError when it ends inside the header.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._mm, size = _open_mmap(self.path)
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
        self._scan(start + mlen, size)
        if not self.records or self.records[0][0] != KIND_ENVELOPE:
            raise SensorFileError(self.path, "no Hello record")
        try:
            env = codec.unpack(self._payload(0))
        except ProtocolError as exc:
            raise SensorFileError(self.path, f"the first record is not an Envelope: {exc}") from None
        if env.WhichOneof("payload") != "hello":
            raise SensorFileError(self.path, "the first record is not a Hello")
        self.hello = env.hello
        self._record_at = {off - _HEAD.size: i for i, (_k, off, _l) in enumerate(self.records)}
        self.index_rebuilt = False
        self.frames = self._frame_table()

    def _scan(self, pos: int, size: int) -> None:
        """Walk the record headers from ``pos``, skipping damaged ranges."""
        mm = self._mm
        self.records: list[tuple[int, int, int]] = []  # (kind, payload offset, length)
        self.skipped: list[Skipped] = []
        while pos + _HEAD.size <= size:
            ok = _valid_at(mm, pos, size)
            if ok is None:
                nxt = _resync(mm, pos, size)
                if nxt is None:
                    break  # nothing valid follows: an incomplete last record
                self.skipped.append(Skipped(pos, nxt - pos, _why_bad(mm, pos, size)))
                pos = nxt
                continue
            kind, length = ok
            self.records.append((kind, pos + _HEAD.size, length))
            pos += _HEAD.size + length
        self.ignored_bytes = size - pos
        self.valid_bytes = pos

    def _payload(self, i: int) -> bytes:
        _kind, off, length = self.records[i]
        return bytes(self._mm[off:off + length])

    def problems(self) -> list[str]:
        """One line per damage found (skipped ranges, rebuilt index, ignored tail); empty when clean."""
        lines = [s.describe(self.path) for s in self.skipped]
        if self.index_rebuilt:
            lines.append(f"{self.path}: the index does not match the records; frame table rebuilt by scanning")
        if self.ignored_bytes:
            lines.append(f"{self.path}: ignored {self.ignored_bytes} bytes of an incomplete last record at byte "
                         f"{self.valid_bytes}")
        return lines

    def _frame_table(self) -> list[_Entry]:
        """Frame times from index records when they match the records; else every record parsed for its time."""
        entries = self._indexed_frames()
        if entries is None:
            self.index_rebuilt = True
            return self._scanned_frames(1)
        return entries

    def _indexed_frames(self) -> list[_Entry] | None:
        """The frame table from the index chain and the frames after the last index; None when inconsistent."""
        entries: list[_Entry] = []
        last_index_pos, prev_off = -1, -1
        for i, (kind, off, length) in enumerate(self.records):
            if kind != KIND_INDEX:
                continue
            (prev,) = struct.unpack_from("<q", self._mm, off)
            if prev != prev_off:  # a lost index record (or one from elsewhere): the chain is broken
                return None
            for k in range((length - 8) // 16):
                t, o = struct.unpack_from("<qq", self._mm, off + 8 + 16 * k)
                j = self._record_at.get(o)
                if j is None or self.records[j][0] != KIND_ENVELOPE or j == 0 \
                        or (entries and (t < entries[-1].t_us or o <= entries[-1].offset)):
                    return None
                entries.append(_Entry(t, o))
            last_index_pos, prev_off = i, off - _HEAD.size
        return entries + self._scanned_frames(last_index_pos + 1)

    def _scanned_frames(self, start: int) -> list[_Entry]:
        """Frames among records ``start``.. by parsing them (unparsable ones are reported and left out)."""
        out: list[_Entry] = []
        for i in range(max(start, 1), len(self.records)):
            kind, off, length = self.records[i]
            if kind != KIND_ENVELOPE:
                continue
            try:
                env = codec.unpack(self._payload(i))
            except ProtocolError as exc:
                self.skipped.append(Skipped(off - _HEAD.size, _HEAD.size + length, f"not an Envelope: {exc}"))
                continue
            if env.WhichOneof("payload") == "frame":
                out.append(_Entry(env.capture_time_us, off - _HEAD.size))
        self.skipped.sort(key=lambda s: s.offset)
        return out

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
                env = self._envelope(j)
                if env is not None:
                    yield env

    def _envelope(self, i: int) -> pb.Envelope | None:
        try:
            return codec.unpack(self._payload(i))
        except ProtocolError:
            return None  # reported by the frame-table scan

    def _kind_of(self, i: int) -> str | None:
        env = self._envelope(i)
        return env.WhichOneof("payload") if env is not None else None

    def repair(self, out: str | Path, index_every: int = 50) -> int:
        """Write the valid records to ``out`` with a fresh index. Returns: the frames written."""
        rec = Recorder(out, self.hello, {k: v for k, v in self.meta.items()
                                         if k not in ("format", "version", "schema_version", "game_id")},
                       index_every=index_every)
        with rec:
            for j in range(1, len(self.records)):
                if self.records[j][0] != KIND_ENVELOPE:
                    continue
                env = self._envelope(j)
                if env is not None:
                    rec.write_envelope(self._payload(j), env.capture_time_us, env.WhichOneof("payload") == "frame")
        return rec.frames

    def close(self) -> None:
        self._mm.close()

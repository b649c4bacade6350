"""PCD (Point Cloud Library) files: read ascii, binary and binary_compressed; write all three.

Header (text lines up to and including ``DATA``)::

    VERSION 0.7
    FIELDS x y z intensity
    SIZE 4 4 4 4          bytes per value
    TYPE F F F F          F float, I signed, U unsigned
    COUNT 1 1 1 1         values per field
    WIDTH n
    HEIGHT 1
    VIEWPOINT 0 0 0 1 0 0 0
    POINTS n
    DATA ascii | binary | binary_compressed

``binary`` is N packed records; ``binary_compressed`` is ``uint32 compressed_size, uint32
uncompressed_size`` then LZF data that decompresses to the fields one after another (column-major).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError, TruncatedFileError
from perception.io.cloud import PointCloud
from perception.io.lzf import LZFError, lzf_compress, lzf_decompress

__all__ = ["PcdHeader", "read_pcd", "read_pcd_header", "write_pcd"]

_VALID_SIZES = {"F": (4, 8), "I": (1, 2, 4, 8), "U": (1, 2, 4, 8)}
_KIND = {"F": "f", "I": "i", "U": "u"}


@dataclass(frozen=True)
class PcdHeader:
    """A parsed PCD header."""

    fields: tuple[str, ...]
    sizes: tuple[int, ...]
    types: tuple[str, ...]  # 'F' | 'I' | 'U'
    counts: tuple[int, ...]
    width: int
    height: int
    viewpoint: tuple[float, ...]
    points: int
    data: str  # 'ascii' | 'binary' | 'binary_compressed'
    data_offset: int  # byte offset of the data section
    version: str = "0.7"

    def dtype(self) -> np.dtype:
        """The packed record dtype (little-endian); repeated names such as '_' are made unique."""
        names, seen = [], {}
        for name in self.fields:
            k = seen.get(name, 0)
            seen[name] = k + 1
            names.append(name if k == 0 else f"{name}_{k}")
        formats = [(f"<{_KIND[t]}{s}", (c,)) if c > 1 else f"<{_KIND[t]}{s}"
                   for t, s, c in zip(self.types, self.sizes, self.counts, strict=True)]
        return np.dtype({"names": names, "formats": formats})


def _header_lines(path: Path, blob: bytes) -> tuple[dict[str, list[str]], str, int]:
    """(key -> values, version, offset of the data) of the header lines up to DATA."""
    pos = 0
    entries: dict[str, list[str]] = {}
    version = "0.7"
    while True:
        end = blob.find(b"\n", pos)
        if end < 0:
            if not entries:
                raise SensorFileError(path, "not a PCD file (no header lines)")
            raise TruncatedFileError(path, "the file ends inside the header (no DATA line)")
        line = blob[pos:end].decode("ascii", errors="replace").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *vals = line.split()
        key = key.upper()
        if key not in ("VERSION", "FIELDS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT",
                       "POINTS", "DATA"):
            raise SensorFileError(path, f"not a PCD file (unknown header line '{line[:40]}')")
        entries[key] = vals
        if key == "VERSION" and vals:
            version = vals[0]
        if key == "DATA":
            return entries, version, pos


def _parse_header(path: Path, blob: bytes) -> PcdHeader:
    entries, version, pos = _header_lines(path, blob)
    for key in ("FIELDS", "SIZE", "TYPE", "WIDTH", "DATA"):
        if key not in entries:
            raise SensorFileError(path, f"PCD header has no {key} line")
    fields = tuple(entries["FIELDS"])
    n = len(fields)
    try:
        sizes = tuple(int(v) for v in entries["SIZE"])
        counts = tuple(int(v) for v in entries.get("COUNT", ["1"] * n))
        width = int(entries["WIDTH"][0])
        height = int(entries.get("HEIGHT", ["1"])[0])
        points = int(entries["POINTS"][0]) if "POINTS" in entries else width * height
        viewpoint = tuple(float(v) for v in entries.get("VIEWPOINT", ["0", "0", "0", "1", "0", "0", "0"]))
    except (ValueError, IndexError) as exc:
        raise SensorFileError(path, f"PCD header has a malformed number: {exc}") from None
    types = tuple(t.upper() for t in entries["TYPE"])
    if not (len(sizes) == len(types) == len(counts) == n) or n == 0:
        raise SensorFileError(path, f"PCD header lists {n} FIELDS but {len(sizes)} SIZE, {len(types)} TYPE "
                              f"and {len(counts)} COUNT values")
    for name, t, s in zip(fields, types, sizes, strict=True):
        if t not in _VALID_SIZES or s not in _VALID_SIZES[t]:
            raise SensorFileError(path, f"PCD field '{name}' has an unsupported TYPE {t} / SIZE {s}")
    if points < 0 or width < 0 or height < 0 or any(c < 1 for c in counts):
        raise SensorFileError(path, "PCD header has a negative WIDTH/HEIGHT/POINTS or a COUNT below 1")
    if points != width * height:
        raise SensorFileError(path, f"PCD header POINTS {points} != WIDTH {width} x HEIGHT {height}")
    data = entries["DATA"][0].lower() if entries["DATA"] else ""
    if data not in ("ascii", "binary", "binary_compressed"):
        raise SensorFileError(path, f"PCD DATA '{data}' is not ascii, binary or binary_compressed")
    return PcdHeader(fields, sizes, types, counts, width, height, viewpoint, points, data, pos, version)


def _read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise SensorFileError(path, "no such file") from None
    except IsADirectoryError:
        raise SensorFileError(path, "is a directory, not a PCD file") from None
    except OSError as exc:
        raise SensorFileError(path, f"cannot read: {exc.strerror}") from None


def read_pcd_header(path: str | Path) -> PcdHeader:
    """Parse only the header of a PCD file (fast: the point count without reading the data).

    Raises:
        SensorFileError / TruncatedFileError: as ``read_pcd``.
    """
    p = Path(path)
    try:
        with p.open("rb") as fh:
            blob = fh.read(65536)
            if b"\nDATA" not in blob and b"DATA" != blob[:4]:
                blob += fh.read()
    except FileNotFoundError:
        raise SensorFileError(p, "no such file") from None
    except OSError as exc:
        raise SensorFileError(p, f"cannot read: {exc.strerror}") from None
    return _parse_header(p, blob)


def _fields_from_records(rec: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for name in rec.dtype.names:
        out[name] = np.ascontiguousarray(rec[name]).astype(rec.dtype[name].base.newbyteorder("="), copy=False)
    return out


def read_pcd(path: str | Path) -> PointCloud:
    """Read a PCD file (any DATA kind) with all its fields.

    Args:
        path: the .pcd file.

    Returns:
        A PointCloud whose fields keep the file's names and dtypes (use ``.xyzi()`` for (N, 4) float32).

    Raises:
        SensorFileError: not a PCD file, a malformed header, corrupt data (naming the file and reason).
        TruncatedFileError: the data section is shorter than the header's POINTS announce.
    """
    p = Path(path)
    blob = _read_bytes(p)
    h = _parse_header(p, blob)
    dt = h.dtype()
    n = h.points
    body = memoryview(blob)[h.data_offset:]
    if h.data == "binary":
        need = n * dt.itemsize
        if len(body) < need:
            raise TruncatedFileError(p, f"binary data has {len(body)} bytes, {n} points x {dt.itemsize} B "
                                     f"need {need}")
        rec = np.frombuffer(body, dtype=dt, count=n)
        fields = _fields_from_records(rec)
    elif h.data == "binary_compressed":
        if len(body) < 8:
            raise TruncatedFileError(p, "binary_compressed data ends before its 8-byte size header")
        csize, usize = np.frombuffer(body[:8], dtype="<u4")
        csize, usize = int(csize), int(usize)
        if usize != n * dt.itemsize:
            raise SensorFileError(p, f"binary_compressed uncompressed size {usize} != {n} points x "
                                  f"{dt.itemsize} B")
        if len(body) - 8 < csize:
            raise TruncatedFileError(p, f"compressed data has {len(body) - 8} bytes, header announces {csize}")
        try:
            raw = lzf_decompress(bytes(body[8:8 + csize]), usize) if usize else b""
        except LZFError as exc:
            raise SensorFileError(p, f"corrupt LZF data: {exc}") from None
        fields = {}
        off = 0
        for name in dt.names:
            sub = dt[name]
            size = sub.itemsize * n
            arr = np.frombuffer(raw, dtype=sub.base, count=n * max(1, sub.itemsize // sub.base.itemsize),
                                offset=off)
            off += size
            arr = arr.reshape(n, -1) if sub.shape else arr
            fields[name] = arr.astype(sub.base.newbyteorder("="), copy=True)
    else:
        fields = _read_ascii(p, h, bytes(body))
    return PointCloud(fields=fields, width=h.width, height=h.height, viewpoint=h.viewpoint)


def _read_ascii(path: Path, h: PcdHeader, body: bytes) -> dict[str, np.ndarray]:
    n = h.points
    per_point = sum(h.counts)
    text = body.decode("ascii", errors="replace")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            values = np.fromstring(text, dtype=np.float64, sep=" ") if text.strip() else np.zeros(0)
    except ValueError:  # newer numpy raises on text it cannot parse
        values = np.zeros(0)
    if values.size < n * per_point:
        lines = [ln for ln in text.splitlines() if ln.strip()]
        if len(lines) < n:
            raise TruncatedFileError(path, f"ascii data has {len(lines)} lines, the header announces {n} points")
        bad = next((k for k, ln in enumerate(lines[:n]) if len(ln.split()) != per_point
                    or not _all_numbers(ln)), None)
        where = f"data line {bad + 1}: '{lines[bad][:60]}'" if bad is not None else "the data"
        raise SensorFileError(path, f"ascii {where} is not {per_point} numbers")
    values = values[: n * per_point].reshape(n, per_point)
    fields = {}
    col = 0
    dt = h.dtype()
    for name in dt.names:
        sub = dt[name]
        c = int(np.prod(sub.shape)) if sub.shape else 1
        arr = values[:, col:col + c]
        col += c
        fields[name] = (arr if c > 1 else arr[:, 0]).astype(sub.base.newbyteorder("="))
    return fields


def _all_numbers(line: str) -> bool:
    try:
        [float(v) for v in line.split()]
    except ValueError:
        return False
    return True


def _as_cloud(points: np.ndarray | PointCloud) -> PointCloud:
    return points if isinstance(points, PointCloud) else PointCloud.from_xyzi(points)


def _header_for(cloud: PointCloud, data: str) -> tuple[str, np.dtype]:
    names, sizes, types, counts, formats = [], [], [], [], []
    n = len(cloud)
    for name, arr in cloud.fields.items():
        arr = np.asarray(arr)
        if arr.shape[0] != n:
            raise ValueError(f"field '{name}' has {arr.shape[0]} rows, expected {n}")
        kind = arr.dtype.kind
        if kind == "b":
            kind, size = "u", 1
        elif kind in "fiu":
            size = arr.dtype.itemsize
        else:
            raise ValueError(f"field '{name}' has dtype {arr.dtype}, not a number")
        if kind == "f" and size not in (4, 8):
            size = 4
        count = int(np.prod(arr.shape[1:])) if arr.ndim > 1 else 1
        names.append(name)
        sizes.append(size)
        types.append({"f": "F", "i": "I", "u": "U"}[kind])
        counts.append(count)
        formats.append((f"<{kind}{size}", (count,)) if count > 1 else f"<{kind}{size}")
    width = cloud.width if cloud.width * cloud.height == n and cloud.width > 0 else n
    height = cloud.height if cloud.width * cloud.height == n and cloud.width > 0 else 1
    vp = " ".join(f"{v:g}" for v in cloud.viewpoint)
    header = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
              f"FIELDS {' '.join(names)}\nSIZE {' '.join(map(str, sizes))}\nTYPE {' '.join(types)}\n"
              f"COUNT {' '.join(map(str, counts))}\nWIDTH {width}\nHEIGHT {height}\nVIEWPOINT {vp}\n"
              f"POINTS {n}\nDATA {data}\n")
    return header, np.dtype({"names": names, "formats": formats})


def write_pcd(path: str | Path, points: np.ndarray | PointCloud, data: str = "binary") -> None:
    """Write a PCD file.

    Args:
        path: the output file.
        points: (N, 3|4) array (written as float32 x y z intensity) or a PointCloud (all fields).
        data: 'binary' (default, fast), 'ascii' or 'binary_compressed' (pure-Python LZF: slow, small files).

    Raises:
        ValueError: unknown ``data`` kind or non-numeric fields.
    """
    if data not in ("ascii", "binary", "binary_compressed"):
        raise ValueError(f"data must be ascii, binary or binary_compressed, not {data!r}")
    cloud = _as_cloud(points)
    header, dt = _header_for(cloud, data)
    n = len(cloud)
    rec = np.empty(n, dtype=dt)
    for name in dt.names:
        rec[name] = np.asarray(cloud.fields[name]).reshape(rec[name].shape)
    p = Path(path)
    with p.open("wb") as fh:
        fh.write(header.encode("ascii"))
        if data == "binary":
            fh.write(rec.tobytes())
        elif data == "binary_compressed":
            raw = b"".join(np.ascontiguousarray(rec[name]).tobytes() for name in dt.names)
            comp = lzf_compress(raw)
            fh.write(np.array([len(comp), len(raw)], dtype="<u4").tobytes())
            fh.write(comp)
        else:
            cols = []
            for name in dt.names:
                arr = np.asarray(cloud.fields[name]).reshape(n, -1)
                fmt = ("%.17g" if arr.dtype.itemsize == 8 else "%.9g") if arr.dtype.kind == "f" else "%d"
                cols.append((arr, fmt))
            fmt_line = " ".join(" ".join([f] * a.shape[1]) for a, f in cols)
            if n:
                table = np.concatenate([a.astype(np.float64) for a, _ in cols], axis=1)
                lines = [fmt_line % tuple(row) for row in table.tolist()]
                fh.write(("\n".join(lines) + "\n").encode("ascii"))

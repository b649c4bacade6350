"""PLY (Stanford polygon) files: read and write ascii and binary little-endian vertex clouds.

Header::

    ply
    format ascii 1.0 | binary_little_endian 1.0 | binary_big_endian 1.0
    element vertex N
    property float|double|uchar|... x
    ...
    end_header

Only the ``vertex`` element is returned; other elements (faces) after it are ignored. Scalar property
types: char/int8, uchar/uint8, short/int16, ushort/uint16, int/int32, uint/uint32, float/float32,
double/float64. The paper's ``points_ped`` files are binary little-endian doubles x y z.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.errors import SensorFileError, TruncatedFileError
from perception.io.cloud import PointCloud

__all__ = ["read_ply", "write_ply"]

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_NAMES = {"i1": "char", "u1": "uchar", "i2": "short", "u2": "ushort", "i4": "int", "u4": "uint",
          "f4": "float", "f8": "double"}


def _parse_header(path: Path, blob: bytes) -> tuple[str, list[tuple[str, int, list]], int]:
    if not blob.startswith(b"ply"):
        raise SensorFileError(path, "not a PLY file (no 'ply' magic line)")
    end = blob.find(b"end_header")
    if end < 0:
        raise TruncatedFileError(path, "the file ends inside the header (no end_header line)")
    nl = blob.find(b"\n", end)
    data_offset = len(blob) if nl < 0 else nl + 1
    lines = blob[:end].decode("ascii", errors="replace").splitlines()[1:]
    fmt = None
    elements: list[tuple[str, int, list]] = []  # name, count, [(prop name, dtype str | ('list', ...))]
    for raw in lines:
        parts = raw.split()
        if not parts or parts[0] in ("comment", "obj_info"):
            continue
        if parts[0] == "format":
            if len(parts) < 2 or parts[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise SensorFileError(path, f"unsupported PLY format line '{raw.strip()}'")
            fmt = parts[1]
        elif parts[0] == "element":
            try:
                elements.append((parts[1], int(parts[2]), []))
            except (IndexError, ValueError):
                raise SensorFileError(path, f"malformed PLY element line '{raw.strip()}'") from None
        elif parts[0] == "property":
            if not elements:
                raise SensorFileError(path, "PLY property before any element")
            if len(parts) >= 5 and parts[1] == "list":
                if parts[2] not in _TYPES or parts[3] not in _TYPES:
                    raise SensorFileError(path, f"unknown PLY list type in '{raw.strip()}'")
                elements[-1][2].append((parts[4], ("list", _TYPES[parts[2]], _TYPES[parts[3]])))
            elif len(parts) == 3 and parts[1] in _TYPES:
                elements[-1][2].append((parts[2], _TYPES[parts[1]]))
            else:
                raise SensorFileError(path, f"unknown PLY property type in '{raw.strip()}'")
        else:
            raise SensorFileError(path, f"unknown PLY header line '{raw.strip()[:40]}'")
    if fmt is None:
        raise SensorFileError(path, "PLY header has no format line")
    return fmt, elements, data_offset


def read_ply(path: str | Path) -> PointCloud:
    """Read the vertex element of a PLY file.

    Args:
        path: the .ply file.

    Returns:
        A PointCloud with one field per vertex property (file dtypes, native byte order).

    Raises:
        SensorFileError: not a PLY file, unsupported header, no vertex element, corrupt ascii values.
        TruncatedFileError: fewer vertices in the body than the header announces.
    """
    p = Path(path)
    try:
        blob = p.read_bytes()
    except FileNotFoundError:
        raise SensorFileError(p, "no such file") from None
    except OSError as exc:
        raise SensorFileError(p, f"cannot read: {exc.strerror}") from None
    fmt, elements, offset = _parse_header(p, blob)
    if not elements or elements[0][0] != "vertex":
        names = [e[0] for e in elements]
        if "vertex" not in names:
            raise SensorFileError(p, "PLY file has no vertex element")
        if fmt != "ascii":
            raise SensorFileError(p, "PLY vertex element must come first in a binary file")
    _, n, props = next(e for e in elements if e[0] == "vertex")
    if any(isinstance(t, tuple) for _, t in props):
        raise SensorFileError(p, "PLY vertex element has a list property (not a point cloud)")
    if fmt == "ascii":
        return _read_ascii(p, blob[offset:], elements)
    order = "<" if fmt == "binary_little_endian" else ">"
    dt = np.dtype([(name, order + t) for name, t in props])
    need = n * dt.itemsize
    body = memoryview(blob)[offset:]
    if len(body) < need:
        raise TruncatedFileError(p, f"binary vertex data has {len(body)} bytes, {n} vertices x {dt.itemsize} B "
                                 f"need {need}")
    rec = np.frombuffer(body, dtype=dt, count=n)
    fields = {name: rec[name].astype(np.dtype(t).newbyteorder("="), copy=True) for name, t in props}
    return PointCloud(fields=fields, width=n, height=1)


def _read_ascii(path: Path, body: bytes, elements: list) -> PointCloud:
    lines = body.decode("ascii", errors="replace").splitlines()
    lines = [ln for ln in lines if ln.strip()]
    start = 0
    for name, count, props in elements:
        if name == "vertex":
            rows = lines[start:start + count]
            if len(rows) < count:
                raise TruncatedFileError(path, f"ascii body has {len(rows)} vertex lines, header announces {count}")
            try:
                values = np.array([[float(v) for v in ln.split()] for ln in rows], dtype=np.float64)
            except ValueError:
                raise SensorFileError(path, "ascii vertex data holds a value that is not a number") from None
            if count and (values.ndim != 2 or values.shape[1] != len(props)):
                raise SensorFileError(path, f"ascii vertex lines do not have {len(props)} values each")
            values = values.reshape(count, len(props))
            fields = {pn: values[:, i].astype(t) for i, (pn, t) in enumerate(props)}
            return PointCloud(fields=fields, width=count, height=1)
        start += count
    raise SensorFileError(path, "PLY file has no vertex element")


def write_ply(path: str | Path, points: np.ndarray | PointCloud, binary: bool = True,
              dtype: str = "f4") -> None:
    """Write a vertex-only PLY file.

    Args:
        path: the output file.
        points: (N, 3|4) array (x y z [intensity]) or a PointCloud (all its (N,) fields).
        binary: binary little-endian (default) or ascii.
        dtype: 'f4' (float) or 'f8' (double) for array input; a PointCloud keeps its dtypes.

    Raises:
        ValueError: multi-column fields or non-numeric dtypes.
    """
    if isinstance(points, PointCloud):
        cloud = points
    else:
        pts = np.asarray(points)
        if pts.ndim != 2 or pts.shape[1] < 3:
            raise ValueError(f"points must be (N, 3) or (N, 4), got shape {pts.shape}")
        names = ("x", "y", "z", "intensity")[: min(4, pts.shape[1])]
        cloud = PointCloud({name: pts[:, i].astype(dtype) for i, name in enumerate(names)}, len(pts))
    n = len(cloud)
    props = []
    for name, arr in cloud.fields.items():
        arr = np.asarray(arr)
        if arr.ndim != 1:
            raise ValueError(f"PLY field '{name}' must be one value per vertex, got shape {arr.shape}")
        key = arr.dtype.str[1:]
        if key not in _NAMES:
            raise ValueError(f"PLY field '{name}' has unsupported dtype {arr.dtype}")
        props.append((name, key))
    fmt = "binary_little_endian" if binary else "ascii"
    header = f"ply\nformat {fmt} 1.0\ncomment written by courtside\nelement vertex {n}\n"
    header += "".join(f"property {_NAMES[t]} {name}\n" for name, t in props) + "end_header\n"
    with Path(path).open("wb") as fh:
        fh.write(header.encode("ascii"))
        if binary:
            rec = np.empty(n, dtype=[(name, "<" + t) for name, t in props])
            for name, _ in props:
                rec[name] = cloud.fields[name]
            fh.write(rec.tobytes())
        elif n:
            fmts = " ".join("%.17g" if t.startswith("f") else "%d" for _, t in props)
            table = np.stack([np.asarray(cloud.fields[name], dtype=np.float64) for name, _ in props], axis=1)
            fh.write(("\n".join(fmts % tuple(r) for r in table.tolist()) + "\n").encode("ascii"))

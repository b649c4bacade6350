"""ROS 2 sensor messages (decoded by ``mcap-ros2-support``) to numpy: PointCloud2, Image, CompressedImage,
CameraInfo, TFMessage; and the header stamp / frame_id read straight from a message's CDR bytes.

Every decoder raises ``SensorFileError`` naming ``where`` (the file and topic) and the field at fault.
"""

from __future__ import annotations

import struct

import numpy as np

from perception.errors import SensorFileError

__all__ = ["cdr_header", "decode_pointcloud2", "decode_image", "decode_compressed_image", "camera_matrices",
           "tf_edges", "POINTCLOUD2", "IMAGE", "COMPRESSED_IMAGE", "CAMERA_INFO", "TF_MESSAGE", "ros_type"]

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
IMAGE = "sensor_msgs/msg/Image"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"

# PointField.datatype -> numpy kind and size
_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_INTENSITY_NAMES = ("intensity", "reflectivity", "i")


def ros_type(name: str) -> str:
    """A schema name in the ``pkg/msg/Name`` form (ROS 1-style ``pkg/Name`` accepted)."""
    parts = name.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name


def cdr_header(data: bytes, where: str) -> tuple[int, str]:
    """(stamp in µs, frame_id) of a message that starts with ``std_msgs/Header``, from its CDR bytes."""
    if len(data) < 16:
        raise SensorFileError(where, f"message of {len(data)} bytes is too short for a std_msgs/Header")
    endian = "<" if data[1] & 1 else ">"
    sec, nsec, n = struct.unpack_from(endian + "iII", data, 4)
    if n > len(data) - 16 or nsec >= 1_000_000_000:
        raise SensorFileError(where, "header: bad stamp or frame_id (not a CDR std_msgs/Header)")
    frame_id = data[16:16 + n].rstrip(b"\0").decode("utf-8", "replace")
    return sec * 1_000_000 + nsec // 1000, frame_id


def _cloud_dtype(msg, where: str) -> np.dtype:
    names, formats, offsets = [], [], []
    endian = ">" if msg.is_bigendian else "<"
    for f in msg.fields:
        if f.datatype not in _FIELD_TYPES:
            raise SensorFileError(where, f"PointCloud2 field '{f.name}': unknown datatype {f.datatype} (1..8)")
        if f.name in names:
            continue
        names.append(f.name)
        formats.append(endian + _FIELD_TYPES[f.datatype])
        offsets.append(int(f.offset))
    for axis in ("x", "y", "z"):
        if axis not in names:
            raise SensorFileError(where, f"PointCloud2 has no field '{axis}' (fields: {', '.join(names) or 'none'})")
    try:
        return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(msg.point_step)})
    except ValueError as exc:
        raise SensorFileError(where, f"PointCloud2 fields do not fit point_step {msg.point_step}: {exc}") from None


def decode_pointcloud2(msg, where: str) -> np.ndarray:
    """(N, 4) float32 x, y, z, intensity (0 without an intensity field); non-finite points dropped."""
    dt = _cloud_dtype(msg, where)
    h, w, row = int(msg.height), int(msg.width), int(msg.row_step)
    data = bytes(msg.data)
    need = 0 if h * w == 0 else (h - 1) * row + w * dt.itemsize
    if row < w * dt.itemsize or len(data) < need:
        raise SensorFileError(where, f"PointCloud2 data is {len(data)} bytes, row_step {row}: {h}x{w} points of "
                              f"{dt.itemsize} bytes need {need}")
    if h * w == 0:
        return np.zeros((0, 4), np.float32)
    rec = np.ndarray((h, w), dtype=dt, buffer=data, strides=(row, dt.itemsize)).reshape(-1)
    out = np.zeros((h * w, 4), np.float32)
    for k, axis in enumerate(("x", "y", "z")):
        out[:, k] = rec[axis]
    for name in _INTENSITY_NAMES:
        if name in dt.names:
            out[:, 3] = rec[name]
            break
    return out[np.isfinite(out[:, :3]).all(axis=1)]


def decode_image(msg, where: str) -> np.ndarray:
    """(H, W, 3) uint8 BGR from ``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8, mono8, mono16)."""
    import cv2

    enc = str(msg.encoding).lower()
    chans = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1, "8uc1": 1, "8uc3": 3, "mono16": 1}
    if enc not in chans:
        raise SensorFileError(where, f"Image encoding '{msg.encoding}' is not supported "
                              f"({', '.join(sorted(chans))})")
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    depth = 2 if enc == "mono16" else 1
    data = bytes(msg.data)
    if h <= 0 or w <= 0 or step < w * chans[enc] * depth or len(data) < h * step:
        raise SensorFileError(where, f"Image data is {len(data)} bytes: {h}x{w} {enc} with step {step} does not fit")
    dtype = np.dtype(">u2" if msg.is_bigendian else "<u2") if depth == 2 else np.uint8
    rows = np.frombuffer(data, np.uint8, h * step).reshape(h, step)[:, : w * chans[enc] * depth]
    img = np.ascontiguousarray(rows).view(dtype).reshape(h, w, chans[enc])
    if depth == 2:
        img = (img >> 8).astype(np.uint8)
    conv = {"rgb8": cv2.COLOR_RGB2BGR, "rgba8": cv2.COLOR_RGBA2BGR, "bgra8": cv2.COLOR_BGRA2BGR}
    if chans[enc] == 1:
        return cv2.cvtColor(img[:, :, 0], cv2.COLOR_GRAY2BGR)
    return cv2.cvtColor(img, conv[enc]) if enc in conv else np.ascontiguousarray(img)


def decode_compressed_image(msg, where: str) -> np.ndarray:
    """(H, W, 3) uint8 BGR from ``sensor_msgs/CompressedImage`` (any format OpenCV decodes: jpeg, png)."""
    import cv2

    img = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise SensorFileError(where, f"CompressedImage data ({len(msg.data)} bytes, format '{msg.format}') "
                              "cannot be decoded")
    return img


def camera_matrices(msg, where: str) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(K (3, 3), dist (5,), width, height) of a ``sensor_msgs/CameraInfo``."""
    k = np.asarray(msg.k, dtype=np.float64)
    if k.size != 9 or not np.isfinite(k).all() or k[0] <= 0 or k[4] <= 0:
        raise SensorFileError(where, "CameraInfo field 'k': not a 3x3 intrinsic matrix with positive focal lengths")
    if int(msg.width) <= 0 or int(msg.height) <= 0:
        raise SensorFileError(where, f"CameraInfo fields 'width'/'height': {msg.width}x{msg.height}")
    d = np.zeros(5)
    src = np.asarray(msg.d, dtype=np.float64)[:5]
    if str(msg.distortion_model) in ("plumb_bob", "rational_polynomial", ""):
        d[: src.size] = src
    return k.reshape(3, 3), d, int(msg.width), int(msg.height)


def tf_edges(msg) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(parent, child, R (3, 3), t (3,)) of each transform in a ``tf2_msgs/TFMessage``: p_parent = R p_child + t."""
    from scipy.spatial.transform import Rotation

    out = []
    for tf in msg.transforms:
        q, v = tf.transform.rotation, tf.transform.translation
        quat = np.array([q.x, q.y, q.z, q.w], dtype=np.float64)
        if not np.isfinite(quat).all() or np.linalg.norm(quat) < 1e-9:
            continue
        rot = Rotation.from_quat(quat / np.linalg.norm(quat)).as_matrix()
        out.append((tf.header.frame_id.lstrip("/"), tf.child_frame_id.lstrip("/"), rot,
                    np.array([v.x, v.y, v.z], dtype=np.float64)))
    return out

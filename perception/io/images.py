"""Images (JPEG / PNG) and video files through OpenCV, with typed errors for bad files.

OpenCV decodes a cut-short JPEG with only a warning (the missing rows come out grey), so the reader
checks the container's end marker itself: a JPEG needs its EOI marker (FF D9) in its last kilobyte, a
PNG its IEND chunk at the end.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from perception.errors import SensorFileError, TruncatedFileError

__all__ = ["read_image", "write_image", "decode_image", "VideoReader", "write_video", "image_size"]

_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_JPEG_SOI = b"\xff\xd8"


def decode_image(data: bytes, source: str | Path = "<bytes>") -> np.ndarray:
    """Decode JPEG or PNG bytes to an (H, W, 3) uint8 BGR image.

    Raises:
        TruncatedFileError: the JPEG has no end-of-image marker / the PNG no IEND chunk.
        SensorFileError: not a JPEG or PNG, or OpenCV cannot decode it.
    """
    if data.startswith(_JPEG_SOI):
        # EOI within the last KB: some cameras append padding or trailers after it (FF D9 cannot
        # occur inside entropy-coded data, where every FF byte is stuffed)
        if data.rfind(b"\xff\xd9", max(2, len(data) - 1024)) < 0:
            raise TruncatedFileError(source, "JPEG data ends without its end-of-image marker (FF D9)")
    elif data.startswith(_PNG_SIG):
        if data.find(b"IEND", max(0, len(data) - 16)) < 0:
            raise TruncatedFileError(source, "PNG data ends without its IEND chunk")
    elif not data:
        raise TruncatedFileError(source, "the file is empty")
    else:
        raise SensorFileError(source, "not a JPEG or PNG image (unknown signature)")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise SensorFileError(source, "corrupt image data (OpenCV cannot decode it)")
    return img


def read_image(path: str | Path) -> np.ndarray:
    """Read a JPEG or PNG file as (H, W, 3) uint8 BGR.

    Raises:
        SensorFileError: missing, unreadable or corrupt file; TruncatedFileError: cut short.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise SensorFileError(p, "no such image file") from None
    except OSError as exc:
        raise SensorFileError(p, f"cannot read: {exc.strerror}") from None
    return decode_image(data, p)


def image_size(path: str | Path) -> tuple[int, int]:
    """(width, height) of a JPEG or PNG from its header only (no decoding).

    Raises:
        SensorFileError: not a JPEG/PNG or no size marker found.
    """
    p = Path(path)
    try:
        with p.open("rb") as fh:
            head = fh.read(65536)
    except OSError as exc:
        raise SensorFileError(p, f"cannot read: {exc.strerror}") from None
    if head.startswith(_PNG_SIG) and len(head) >= 24:
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if head.startswith(_JPEG_SOI):
        i = 2
        while i + 9 < len(head):
            if head[i] != 0xFF:
                i += 1
                continue
            marker = head[i + 1]
            if marker in (0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF):
                h = int.from_bytes(head[i + 5:i + 7], "big")
                w = int.from_bytes(head[i + 7:i + 9], "big")
                return w, h
            seg = int.from_bytes(head[i + 2:i + 4], "big")
            i += 2 + seg
    raise SensorFileError(p, "cannot find the image size (not a JPEG/PNG, or no SOF marker in 64 KB)")


def write_image(path: str | Path, image: np.ndarray, jpeg_quality: int = 90) -> None:
    """Write an (H, W, 3) uint8 BGR (or (H, W) grey) image; the format follows the suffix.

    Raises:
        SensorFileError: OpenCV cannot encode or the file cannot be written.
    """
    p = Path(path)
    params = [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)] if p.suffix.lower() in (".jpg", ".jpeg") else []
    ok, buf = cv2.imencode(p.suffix or ".png", np.ascontiguousarray(image), params)
    if not ok:
        raise SensorFileError(p, f"OpenCV cannot encode an image as '{p.suffix}'")
    try:
        p.write_bytes(buf.tobytes())
    except OSError as exc:
        raise SensorFileError(p, f"cannot write: {exc.strerror}") from None


class VideoReader:
    """Frames of a video file, (H, W, 3) uint8 BGR, through ``cv2.VideoCapture``.

    Usage::

        with VideoReader("cam0.avi") as video:
            for frame in video:
                ...
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise SensorFileError(self.path, "no such video file")
        self._cap = cv2.VideoCapture(str(self.path))
        if not self._cap.isOpened():
            raise SensorFileError(self.path, "OpenCV cannot open this video (unknown or corrupt container)")
        self.fps = float(self._cap.get(cv2.CAP_PROP_FPS)) or 0.0
        self.frame_count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
        self.width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))

    def __iter__(self) -> Iterator[np.ndarray]:
        while True:
            ok, frame = self._cap.read()
            if not ok:
                return
            yield frame

    def read(self, index: int) -> np.ndarray:
        """Frame ``index`` (seeks; slower than iterating).

        Raises:
            SensorFileError: the frame cannot be decoded (past the end or corrupt).
        """
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, int(index))
        ok, frame = self._cap.read()
        if not ok:
            raise SensorFileError(self.path, f"cannot decode frame {index} (the video has {self.frame_count})")
        return frame

    def close(self) -> None:
        self._cap.release()

    def __enter__(self) -> VideoReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_video(path: str | Path, frames: list[np.ndarray] | Iterator[np.ndarray], fps: float,
                fourcc: str = "MJPG") -> int:
    """Write BGR frames to a video file (MJPG in .avi works with every OpenCV build).

    Returns:
        The number of frames written.

    Raises:
        SensorFileError: the writer cannot be opened, or a frame's size differs from the first.
    """
    p = Path(path)
    writer = None
    n = 0
    try:
        for frame in frames:
            if writer is None:
                h, w = frame.shape[:2]
                writer = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*fourcc), float(fps), (w, h))
                if not writer.isOpened():
                    raise SensorFileError(p, f"OpenCV cannot open a '{fourcc}' video writer for this file")
            if frame.shape[:2] != (h, w):
                raise SensorFileError(p, f"frame {n} is {frame.shape[1]}x{frame.shape[0]}, the video {w}x{h}")
            writer.write(np.ascontiguousarray(frame))
            n += 1
    finally:
        if writer is not None:
            writer.release()
    return n

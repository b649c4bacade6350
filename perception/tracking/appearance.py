"""Appearance features of detections from their 2D box crops in the valid camera views.

``project_views`` gives per-view 2D boxes and validity when the detector did not (the 3D box's corners
projected; a view is valid when the box is inside the image and no nearer detection covers more than
``max_overlap`` of it). ``HistogramEncoder`` needs no weights: HSV colour histograms of the upper and lower
half of the crop, square-rooted and L2-normalised (so a cosine is a Bhattacharyya coefficient). The CNN
encoder is in ``perception.tracking.reid``; ``CombinedEncoder`` concatenates encoders (e.g. histogram ++
CNN) so that a cosine is the weighted mean of their cosines.
"""

from __future__ import annotations

from typing import Protocol

import cv2
import numpy as np

from perception.geometry.boxes import _corners_batch
from perception.jit import HAVE_NUMBA
from perception.jit import jit as _jit
from perception.types import Detections, Rig, SensorFrame

__all__ = ["Encoder", "HistogramEncoder", "CombinedEncoder", "project_views", "crops_of", "detection_crops",
           "encode_crops", "detection_features"]


class Encoder(Protocol):
    dim: int

    def encode(self, crops: list[np.ndarray]) -> np.ndarray:
        """(n, D) unit-length float32 features of BGR crops."""
        ...


def project_views(boxes: np.ndarray, rig: Rig, max_overlap: float = 0.3,
                  min_height_px: float = 12.0) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Per-view 2D boxes and validity of 3D boxes.

    Args:
        boxes: (N, 7) court-frame boxes.
        rig: the cameras.
        max_overlap: a view is invalid when nearer boxes cover more than this fraction of the box.
        min_height_px: a view is invalid when the box is smaller than this.

    Returns:
        camera ids, boxes2d (N, C, 4) x0, y0, x1, y1 and valid (N, C) bool.
    """
    n, cams = len(boxes), rig.cameras
    b2 = np.zeros((n, len(cams), 4))
    valid = np.zeros((n, len(cams)), dtype=bool)
    if n == 0:
        return tuple(c.camera_id for c in cams), b2, valid
    corners = _corners_batch(np.asarray(boxes, dtype=np.float64)).reshape(-1, 3)
    for ci, cam in enumerate(cams):
        uv, depth = cam.project(corners, return_depth=True)
        uv, depth = uv.reshape(n, 8, 2), depth.reshape(n, 8)
        bx = np.concatenate([uv.min(axis=1), uv.max(axis=1)], axis=1)
        b2[:, ci] = bx
        front = np.all(depth > 0.1, axis=1)
        clipped = np.clip(bx, [0, 0, 0, 0], [cam.width, cam.height, cam.width, cam.height])
        area = np.prod(np.maximum(bx[:, 2:] - bx[:, :2], 1e-9), axis=1)
        in_img = np.prod(np.maximum(clipped[:, 2:] - clipped[:, :2], 0), axis=1) / area > 0.8
        ok = front & in_img & ((bx[:, 3] - bx[:, 1]) >= min_height_px)
        dmean = depth.mean(axis=1)
        for i in np.nonzero(ok)[0]:
            nearer = np.nonzero(front & (dmean < dmean[i]))[0]
            if len(nearer):
                wh = np.clip(np.minimum(bx[nearer, 2:], bx[i, 2:]) - np.maximum(bx[nearer, :2], bx[i, :2]), 0, None)
                if np.sum(wh[:, 0] * wh[:, 1]) / area[i] > max_overlap:
                    ok[i] = False
        valid[:, ci] = ok
    return tuple(c.camera_id for c in cams), b2, valid


def _crop_bounds(boxes2d: np.ndarray, w, h) -> np.ndarray:
    """(n, 4) int x0, y0, x1, y1 of (n, 4) boxes rounded outwards and clipped to ``w`` x ``h`` images
    (scalars or (n,) arrays), at least one pixel each.

    Raises:
        ValueError: for a box that is not finite.
    """
    b = np.asarray(boxes2d, dtype=np.float64).reshape(-1, 4)
    if not np.all(np.isfinite(b)):
        raise ValueError(f"crops_of: boxes must be finite, got {b[~np.all(np.isfinite(b), axis=1)][:1]}")
    xa = np.minimum(np.maximum(np.floor(b[:, 0]), 0), np.subtract(w, 1))
    ya = np.minimum(np.maximum(np.floor(b[:, 1]), 0), np.subtract(h, 1))
    xb = np.minimum(np.maximum(np.ceil(b[:, 2]), xa + 1), w)
    yb = np.minimum(np.maximum(np.ceil(b[:, 3]), ya + 1), h)
    return np.stack([xa, ya, xb, yb], axis=1).astype(np.int64)


def crops_of(image: np.ndarray, boxes2d: np.ndarray) -> list[np.ndarray]:
    """Crops (views into ``image``) of (n, 4) x0, y0, x1, y1 boxes, clipped to the image.

    Raises:
        ValueError: for a box that is not finite.
    """
    h, w = image.shape[:2]
    return [image[y0:y1, x0:x1] for x0, y0, x1, y1 in _crop_bounds(boxes2d, w, h).tolist()]


@_jit
def _band_counts_kernel(pix, widths, heights, y0, y1, th, ts, tv, out):  # pragma: no cover - compiled
    """``out[k, b]`` += the bin counts of band b of crop k; ``pix`` (P, 3) the HSV pixels of the crops
    stacked row-major, ``th[h] + ts[s]`` a pixel's hue-saturation bin and ``tv[v]`` its value bin."""
    off = 0
    for k in range(widths.shape[0]):
        w = widths[k]
        for b in range(y0.shape[1]):
            for p in range(off + y0[k, b] * w, off + y1[k, b] * w):
                out[k, b, th[pix[p, 0]] + ts[pix[p, 1]]] += 1
                out[k, b, tv[pix[p, 2]]] += 1
        off += heights[k] * w


def _bin_table(bins: int, hi: int) -> np.ndarray:
    """The bin (0..bins-1) ``cv2.calcHist`` gives each 8-bit value under the uniform range [0, hi), read off
    calcHist itself (values at or above ``hi`` get ``bins``: not counted)."""
    counts = cv2.calcHist([np.arange(256, dtype=np.uint8)[None, :]], [0], None, [bins], [0, hi]).ravel()
    table = np.full(256, bins, dtype=np.int64)
    table[:hi] = np.repeat(np.arange(bins), counts.astype(np.int64))
    return table


class HistogramEncoder:
    """Colour-histogram appearance (no weights): for five horizontal bands of the crop (head, shoulders,
    torso, shorts, legs) an HSV hue x saturation histogram and a value histogram, square-rooted and
    L2-normalised (so a cosine is a Bhattacharyya coefficient).

    The bins are ``cv2.calcHist``'s (hue over [0, 180), saturation and value over [0, 256)). All crops of a
    call are counted in one pass over their pixels (a numba kernel; without numba, one ``np.bincount`` over
    (crop row, bin) and a difference of cumulative row counts per band), so a call costs one colour
    conversion per crop and no per-band work in Python.

    Args:
        hue_bins, sat_bins, val_bins: histogram sizes.
        bands: band edges as fractions of the crop height.
    """

    def __init__(self, hue_bins: int = 16, sat_bins: int = 4, val_bins: int = 8,
                 bands: tuple[float, ...] = (0.0, 0.15, 0.3, 0.55, 0.8, 1.0)):
        self.bins = (hue_bins, sat_bins, val_bins)
        self.bands = bands
        self.dim = (len(bands) - 1) * (hue_bins * sat_bins + val_bins)
        self._tables: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _pixel_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per 8-bit value, its offset in a band's histogram: hue (bin x sat_bins), saturation, value
        (after the hue x saturation bins)."""
        if self._tables is None:
            hb, sb, vb = self.bins
            self._tables = (_bin_table(hb, 180) * sb, _bin_table(sb, 256), hb * sb + _bin_table(vb, 256))
        return self._tables

    def _band_rows(self, heights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, bands) first and end rows of each band of crops ``heights`` rows high (at least one row)."""
        h = heights[:, None]
        a, b = np.asarray(self.bands[:-1])[None, :], np.asarray(self.bands[1:])[None, :]
        y0 = np.minimum(np.floor(a * h).astype(np.int64), h - 1)
        return y0, np.maximum(np.floor(b * h).astype(np.int64), y0 + 1)

    def _band_counts(self, pix: np.ndarray, widths: np.ndarray, heights: np.ndarray, y0: np.ndarray,
                     y1: np.ndarray, compiled: bool) -> np.ndarray:
        """(n, bands, hs + v bins) int64 pixel counts of each band of each crop; ``pix`` (P, 3) the HSV
        pixels of the crops side by side, row-major."""
        th, ts, tv = self._pixel_tables()
        nb = self.dim // (len(self.bands) - 1)
        if compiled:
            out = np.zeros((len(widths), y0.shape[1], nb), dtype=np.int64)
            _band_counts_kernel(pix, widths, heights, y0, y1, th, ts, tv, out)
            return out
        rows = int(heights.sum())
        row = np.repeat(np.arange(rows, dtype=np.int64) * nb, np.repeat(widths, heights))
        keys = np.concatenate([row + th[pix[:, 0]] + ts[pix[:, 1]], row + tv[pix[:, 2]]])
        cum = np.zeros((rows + 1, nb), dtype=np.int64)
        np.cumsum(np.bincount(keys, minlength=rows * nb).reshape(rows, nb), axis=0, out=cum[1:])
        start = np.concatenate([[0], np.cumsum(heights)[:-1]])[:, None]
        return cum[start + y1] - cum[start + y0]

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) the counting kernel now, on one stand-in crop (a fresh install
        compiles it on first use: seconds of stall on a live stream's first frames)."""
        if HAVE_NUMBA:
            self.encode([np.zeros((2, 2, 3), np.uint8)])

    def encode(self, crops: list[np.ndarray], compiled: bool = HAVE_NUMBA) -> np.ndarray:
        """(n, D) features of uint8 BGR crops (zeros for an empty crop); ``compiled``: count with the numba
        kernel, else with numpy (the same counts).

        Raises:
            ValueError: for a crop that is not an (h, w, 3) uint8 image.
        """
        out = np.zeros((len(crops), self.dim), dtype=np.float32)
        keep = [i for i, c in enumerate(crops) if c.size]
        for i in keep:
            if crops[i].dtype != np.uint8 or crops[i].ndim != 3 or crops[i].shape[2] != 3:
                raise ValueError(f"HistogramEncoder: crop {i} must be an (h, w, 3) uint8 BGR image, "
                                 f"got {crops[i].dtype} {crops[i].shape}")
        if not keep:
            return out
        heights = np.array([crops[i].shape[0] for i in keep], dtype=np.int64)
        widths = np.array([crops[i].shape[1] for i in keep], dtype=np.int64)
        ends = np.cumsum(heights * widths).tolist()
        bgr = np.empty((1, ends[-1], 3), dtype=np.uint8)  # the crops' pixels side by side, row-major
        for i, a, b in zip(keep, [0] + ends[:-1], ends, strict=True):
            bgr[0, a:b].reshape(crops[i].shape)[...] = crops[i]
        hsv = cv2.cvtColor(bgr, cv2.COLOR_BGR2HSV)[0]  # per pixel: one call converts them all
        y0, y1 = self._band_rows(heights)
        hist = self._band_counts(hsv, widths, heights, y0, y1, compiled).astype(np.float32)
        npix = ((y1 - y0) * widths[:, None]).astype(np.float32)[:, :, None]  # each band's pixels (exact)
        f = np.sqrt(hist / npix).reshape(len(keep), -1)
        norm = np.array([np.sqrt(x.dot(x)) for x in f], dtype=np.float32)  # per row: np.linalg.norm's own operations
        out[keep] = f / np.maximum(norm, np.float32(1e-9))[:, None]
        return out


class CombinedEncoder:
    """Several encoders' unit features side by side, the i-th scaled by sqrt(w_i) (weights summing to 1),
    so the result has unit length and its cosine is the weighted mean of the encoders' cosines.

    Args:
        encoders: the encoders (each giving unit-length features).
        weights: one per encoder (default equal); normalised to sum 1.

    Raises:
        ValueError: for no encoders, a weight count that does not match or a weight that is not positive.
    """

    def __init__(self, encoders: list[Encoder], weights: list[float] | None = None):
        if not encoders:
            raise ValueError("CombinedEncoder needs at least one encoder")
        w = np.ones(len(encoders)) if weights is None else np.asarray(weights, dtype=np.float64)
        if len(w) != len(encoders) or np.any(w <= 0):
            raise ValueError(f"CombinedEncoder: {len(encoders)} encoders need as many positive weights, got {weights}")
        self.encoders = list(encoders)
        self.scales = np.sqrt(w / w.sum()).astype(np.float32)
        self.dim = int(sum(e.dim for e in encoders))

    def encode(self, crops: list[np.ndarray]) -> np.ndarray:
        if not crops:
            return np.zeros((0, self.dim), dtype=np.float32)
        return np.concatenate([e.encode(crops) * s for e, s in zip(self.encoders, self.scales, strict=True)],
                              axis=1).astype(np.float32)


def detection_crops(detections: Detections, frame: SensorFrame
                    ) -> tuple[tuple[str, ...], np.ndarray, list[tuple[int, int, np.ndarray]]]:
    """Crops of every detection in every valid view of ``frame``.

    Uses ``detections.boxes2d`` / ``valid2d`` when given (columns in ``detections.camera_ids`` order),
    else projects the 3D boxes. Views without an image are invalid.

    Returns:
        camera ids, validity (N, C) bool, and (detection, view, crop) triples of the valid views.
    """
    if detections.boxes2d is not None and detections.valid2d is not None and detections.camera_ids:
        cam_ids, b2, valid = detections.camera_ids, detections.boxes2d, np.array(detections.valid2d, dtype=bool)
    else:
        cam_ids, b2, valid = project_views(detections.boxes, frame.rig)
    images = [frame.images.get(cid) for cid in cam_ids]
    for ci, img in enumerate(images):
        if img is None:
            valid[:, ci] = False
    cols, rows = np.nonzero(valid.T)  # view by view, detections in order
    if not len(rows):
        return tuple(cam_ids), valid, []
    size = np.array([img.shape[:2] if img is not None else (0, 0) for img in images], dtype=np.float64)
    bounds = _crop_bounds(np.asarray(b2)[rows, cols], size[cols, 1], size[cols, 0]).tolist()
    crops = [(r, ci, images[ci][y0:y1, x0:x1])
             for r, ci, (x0, y0, x1, y1) in zip(rows.tolist(), cols.tolist(), bounds, strict=True)]
    return tuple(cam_ids), valid, crops


def encode_crops(n: int, views: int, crops: list[tuple[int, int, np.ndarray]], encoder: Encoder) -> np.ndarray:
    """Features (n, views, D) from (detection, view, crop) triples (zeros where there is no crop)."""
    feats = np.zeros((n, views, encoder.dim), dtype=np.float32)
    if crops:
        enc = encoder.encode([c for _, _, c in crops])
        rows = np.array([r for r, _, _ in crops])
        cols = np.array([c for _, c, _ in crops])
        feats[rows, cols] = enc
    return feats


def detection_features(detections: Detections, frame: SensorFrame, encoder: Encoder
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Features (N, C, D) and validity (N, C) of every detection in every camera of ``frame``
    (``detection_crops`` then ``encode_crops``)."""
    cam_ids, valid, crops = detection_crops(detections, frame)
    return encode_crops(len(detections), len(cam_ids), crops, encoder), valid

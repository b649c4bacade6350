"""The geometric player detector: no weights, numpy + scipy.ndimage only.

Steps per frame (``GeometricDetector.step``):

1. merge every node's cloud into the court frame and check it (finite, (N, >=3));
2. fit the floor plane (`perception.detection.floor`), keep points between ``floor_clear_m`` and
   ``z_max_m`` above it, inside the court grown by ``margin_m + roi_pad_m``, away from known posts;
3. cluster them in a bird's-eye grid and split touching players at upper-body density peaks
   (`perception.detection.clusters`); with ``head_split`` (off by default) a part too spread for one
   body is split at its heads first (crowds: bodies touch, heads stay apart);
4. per person: yaw from the PCA of its BEV points, length/width from the extents along those axes, the
   centre at the middle of the extents, height from its lowest point (the floor when it stands) to its
   highest; reject what is not a person (too few points, too low, too thin and tall = a pole, too wide)
   and everything whose centre is outside the court + margin (spectators, other courts); people in the
   outer band (court + margin .. court + ``outer_margin_m``) go to ``Detections.outside_boxes`` instead
   (never players: the tracker uses them only to follow a player who walks off the court);
5. per camera, the projected 2D box and a validity flag (`perception.detection.views`).
"""

from __future__ import annotations

import numpy as np

from perception.detection.cloud import check_cloud
from perception.detection.clusters import BevGrid, segment_people
from perception.detection.config import GeometricConfig
from perception.detection.floor import FloorPlane, fit_floor
from perception.detection.kernels import HAVE_NUMBA, roi_heights
from perception.detection.quick_stats import cov_rows, percentiles
from perception.detection.views import project_boxes
from perception.errors import PipelineError
from perception.geometry.courts import Court
from perception.types import Detections, Rig, SensorFrame

__all__ = ["GeometricDetector", "check_cloud"]


class GeometricDetector:
    """Clusters of points standing on the floor -> 3D player boxes (see the module docstring).

    Args:
        rig: the rig (its cameras get 2D boxes).
        court: the court (ROI and known posts).
        config: thresholds; defaults when None.
    """

    name = "geometric"

    def __init__(self, rig: Rig, court: Court, config: GeometricConfig | None = None):
        from perception.detection.kernels import warm_up

        warm_up()  # compile the point transform now, not on the first frame
        self.rig = rig
        self.court = court
        self.cfg = config or GeometricConfig()
        if self.cfg.roi not in ("auto", "court", "none"):
            raise PipelineError("detection", f"geometric.roi must be auto, court or none, got '{self.cfg.roi}'")
        if self.cfg.occlusion_measure not in ("iou", "cover"):
            raise PipelineError("detection", "geometric.occlusion_measure must be iou or cover, got "
                                f"'{self.cfg.occlusion_measure}'")
        self.last_floor: FloorPlane | None = None  # the floor of the last frame (diagnostics)
        self.last_n_components = 0
        self.last_cloud: np.ndarray | None = None  # the last frame's merged court-frame cloud (N, 4)

    # ---------------------------------------------------------------------------------------------
    def _use_court(self, floor: FloorPlane) -> bool:
        if self.cfg.roi == "court":
            return True
        if self.cfg.roi == "none":
            return False
        return abs(floor.c) < 0.5  # a court-frame cloud has its floor at z ~ 0

    def step(self, frame: SensorFrame) -> Detections:
        """Detect the players of one frame.

        Args:
            frame: a synchronised capture (clouds in node frames, or merged with
                ``clouds_in_court_frame``).

        Returns:
            `Detections` in the court frame with per-camera 2D boxes and validity.

        Raises:
            PipelineError: a corrupt cloud (NaN / inf, wrong shape) or no floor to be found.
        """
        cfg = self.cfg
        self.last_cloud = None
        cloud = check_cloud(frame)
        self.last_cloud = cloud
        cameras = tuple(self.rig.cameras)
        if cloud.shape[0] < 50:
            return self._empty(frame, cameras)
        floor = fit_floor(cloud[:, :3], band_m=cfg.floor_band_m, iterations=cfg.floor_iterations,
                          sample=cfg.floor_sample, max_tilt_deg=cfg.max_tilt_deg, seed=frame.frame_id)
        self.last_floor = floor
        use_court = self._use_court(floor)
        idx, h, lims = self._roi(cloud[:, :3], floor, use_court)
        if idx.size < cfg.min_points:
            return self._empty(frame, cameras)
        pts = cloud[idx]
        ph = h[idx]
        xy = pts[:, :2].astype(np.float64)
        if use_court:
            grid = BevGrid.around(-lims[0], lims[0], -lims[1], lims[1], cfg.cell_m)
        else:
            lo, hi = xy.min(axis=0) - 0.5, xy.max(axis=0) + 0.5
            grid = BevGrid.around(lo[0], hi[0], lo[1], hi[1], cfg.cell_m)
        seg = segment_people(xy, ph, grid, cfg)
        self.last_n_components = seg.n_components
        boxes, scores, members = self._boxes(xy, ph, floor, seg.person, len(seg.peaks))
        outside = np.zeros((0, 7))
        if use_court and len(boxes):
            inside = self.court.contains(boxes[:, :2], margin=cfg.margin_m)
            if cfg.outer_margin_m > cfg.margin_m:
                band = ~inside & self.court.contains(boxes[:, :2], margin=cfg.outer_margin_m)
                outside = boxes[band][np.argsort(-scores[band], kind="stable")]
            boxes, scores = boxes[inside], scores[inside]
            members = [m for m, ok in zip(members, inside, strict=True) if ok]
        order = np.argsort(-scores, kind="stable")
        boxes, scores = boxes[order], scores[order]
        members = [members[i] for i in order]
        boxes2d, valid = project_boxes(boxes, cameras, cfg.occlusion_iou, cfg.occlusion_measure)
        det = Detections(frame.frame_id, frame.t_capture_us, boxes, scores,
                         camera_ids=tuple(c.camera_id for c in cameras), boxes2d=boxes2d, valid2d=valid,
                         outside_boxes=outside)
        if cfg.keep_points:
            det.points = [pts[m] for m in members]
        return det

    def _roi(self, xyz: np.ndarray, floor: FloorPlane, use_court: bool
             ) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
        """Indices of the points between ``floor_clear_m`` and ``z_max_m`` above the floor (inside the grown
        court and away from its posts with ``use_court``), every point's height, and the court ROI's half
        extents (x, y)."""
        cfg = self.cfg
        reach = max(cfg.margin_m, cfg.outer_margin_m)
        lims = (self.court.half_length + reach + cfg.roi_pad_m, self.court.half_width + reach + cfg.roi_pad_m)
        if HAVE_NUMBA and xyz.dtype == np.float32:  # one compiled pass, the same floats
            idx, h = self._roi_compiled(xyz, floor, use_court, lims)
            return idx, h, lims
        h = floor.height(xyz)
        keep = (h > cfg.floor_clear_m) & (h < cfg.z_max_m)
        if use_court:
            keep &= (np.abs(xyz[:, 0]) <= lims[0]) & (np.abs(xyz[:, 1]) <= lims[1])
            for px, py, _z0, _z1, pr in self.court.posts:
                keep &= (xyz[:, 0] - px) ** 2 + (xyz[:, 1] - py) ** 2 > (pr + cfg.post_clear_m) ** 2
        return np.flatnonzero(keep), h, lims

    def _roi_compiled(self, xyz: np.ndarray, floor: FloorPlane, use_court: bool, lims: tuple[float, float]
                      ) -> tuple[np.ndarray, np.ndarray]:
        """``_roi``'s indices and heights by `perception.detection.kernels.roi_heights`."""
        cfg, f32 = self.cfg, np.float32
        posts = np.array([(px, py, (pr + cfg.post_clear_m) ** 2) for px, py, _z0, _z1, pr in self.court.posts],
                         np.float32).reshape(-1, 3)
        h = np.empty(len(xyz), np.float32)
        keep = np.empty(len(xyz), np.bool_)
        roi_heights(xyz, f32(floor.a), f32(floor.b), f32(floor.c), f32(cfg.floor_clear_m), f32(cfg.z_max_m),
                    use_court, f32(lims[0]), f32(lims[1]), posts, h, keep)
        return np.flatnonzero(keep), h

    # ---------------------------------------------------------------------------------------------
    def _empty(self, frame: SensorFrame, cameras: tuple) -> Detections:
        det = Detections.empty(frame.frame_id, frame.t_capture_us)
        det.camera_ids = tuple(c.camera_id for c in cameras)
        det.boxes2d = np.zeros((0, len(cameras), 4))
        det.valid2d = np.zeros((0, len(cameras)), bool)
        det.outside_boxes = np.zeros((0, 7))
        if self.cfg.keep_points:
            det.points = []
        return det

    def _boxes(self, xy: np.ndarray, h: np.ndarray, floor: FloorPlane, person: np.ndarray,
               n_people: int) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """One box per accepted person: (K, 7) boxes, (K,) scores, member point indices.

        A person wider than ``split_extent_m`` along its major axis is two (three when wider than
        ``split_three_m``) players side by side or front to back whose upper bodies gave one density
        peak: it is split by k-means along that axis, as long as every part stays a plausible person and
        the parts' centres are ``split_min_sep_m`` apart.
        """
        cfg = self.cfg
        sel = np.flatnonzero(person >= 0)
        order = sel[np.argsort(person[sel], kind="stable")]
        counts = np.bincount(person[sel], minlength=n_people)
        starts = np.r_[0, np.cumsum(counts)]
        queue = [(order[starts[p]:starts[p + 1]], 0, -1) for p in range(n_people)]
        parent_id = 0
        kept: list[tuple[np.ndarray, np.ndarray, int]] = []  # (box, members, parent split or -1)
        while queue:  # a loop over people (tens), not points
            m, depth, parent = queue.pop()
            fit = self._fit(xy, h, m)
            if fit is None:
                continue
            box, t, upper_extent, up = fit
            if depth < 2 and cfg.head_split:
                groups = self._head_split(xy, h, m, t, up)
                if groups is not None:
                    parent_id += 1
                    queue += [(g, depth + 1, parent_id) for g in groups]
                    continue
            if upper_extent >= cfg.split_extent_m and depth < 2:
                k = 2 if upper_extent < cfg.split_three_m else 3
                centres = _kmeans_1d(t[up], k)
                if centres is not None:
                    parts = np.argmin(np.abs(t[:, None] - centres[None, :]), axis=1)
                    groups = [m[parts == i] for i in range(k)]
                    fits = [self._fit(xy, h, g) for g in groups]
                    if all(f is not None for f in fits) and _valleys(t, parts, centres, cfg.split_valley):
                        cen = np.array([f[0][:2] for f in fits])
                        gap = np.linalg.norm(cen[:, None] - cen[None], axis=2) + np.eye(k) * 1e9
                        if gap.min() >= cfg.split_min_sep_m:
                            parent_id += 1
                            queue += [(g, depth + 1, parent_id) for g in groups]
                            continue
            if box[3] > cfg.max_extent_m and _lower_extent(xy, h, m, box, cfg.upper_min_m) > cfg.max_extent_m:
                continue  # too long for one person even below the arms (arms spread reach 2.1 m)
            kept.append((box, m, parent))
        kept = self._merge_fragments(xy, h, kept)
        return self._final_boxes(h, floor, self._merge_arms(xy, h, kept))

    def _final_boxes(self, h: np.ndarray, floor: FloorPlane, kept: list[tuple[np.ndarray, np.ndarray, int]]
                     ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """Boxes standing on the floor with their heights, minimum footprints and scores."""
        cfg = self.cfg
        boxes, scores, members = [], [], []
        for box, m, _ in kept:
            hp = h[m]
            top, bottom = float(hp.max()), float(hp.min())
            if bottom < 0.3:  # standing: the box starts on the floor
                bottom = 0.0
            z_floor = float(floor.z_at(box[0], box[1]))
            box[2] = z_floor + 0.5 * (bottom + top)
            box[5] = top - bottom
            box[3] = max(box[3], cfg.min_box_m)
            box[4] = max(box[4], cfg.min_box_m)
            upper = int((hp >= cfg.upper_min_m).sum())
            score = (1.0 - np.exp(-m.size / 60.0)) * min(1.0, upper / 25.0) * min(1.0, top / 1.4)
            boxes.append(box)
            scores.append(float(np.clip(score, 0.01, 1.0)))
            members.append(m)
        if not boxes:
            return np.zeros((0, 7)), np.zeros(0), []
        return np.asarray(boxes, dtype=np.float64), np.asarray(scores), members

    def _head_split(self, xy: np.ndarray, h: np.ndarray, m: np.ndarray, t: np.ndarray,
                    up: np.ndarray) -> list[np.ndarray] | None:
        """Split a person whose upper body is too spread for one body at its heads, or None.

        Players in a crowd touch at the arms and torsos, but their heads stay apart. Only a person whose
        upper body's spread along its major axis (standard deviation of ``t``) is at least
        ``head_split_sd_m`` is tried. Its heads are the points higher than every other point within
        ``head_top_radius_m`` (BEV) and at least ``head_min_m`` high, carrying ``head_min_points`` points
        within 0.12 m (BEV) and ``head_band_m`` below them, and ``head_min_sep_m`` apart (the higher head
        wins). With 2 or 3 heads every point goes to the nearest head (BEV), refined by k-means steps on
        all points; the split stands when every part is a plausible person (`_fit`) and the parts'
        centres are ``split_min_sep_m`` apart.
        """
        cfg = self.cfg
        if float(np.std(t[up])) < cfg.head_split_sd_m:
            return None
        hp = h[m]
        cand = np.flatnonzero(hp >= cfg.head_min_m - cfg.head_band_m)
        if cand.size < 2 * cfg.head_min_points:
            return None
        q, qh = xy[m[cand]], hp[cand]
        d = np.linalg.norm(q[:, None, :] - q[None, :, :], axis=2)  # (n, n); n is a few hundred at most
        higher = (qh[None, :] > qh[:, None]) & (d < cfg.head_top_radius_m)
        top = ~higher.any(axis=1) & (qh >= cfg.head_min_m)
        if top.sum() < 2:
            return None
        ti = np.flatnonzero(top)
        support = ((d[ti] < 0.12) & (qh[None, :] >= qh[ti, None] - cfg.head_band_m)).sum(axis=1)
        ti = ti[support >= cfg.head_min_points]
        ti = ti[np.argsort(-qh[ti], kind="stable")]
        heads: list[int] = []
        for i in ti:
            if all(d[i, j] >= cfg.head_min_sep_m for j in heads):
                heads.append(int(i))
        if len(heads) < 2:
            return None
        heads = heads[:3]
        centres = q[heads].astype(np.float64)
        pxy = xy[m]
        for _ in range(1 + max(0, cfg.refine_iterations)):
            part = np.argmin(np.linalg.norm(pxy[:, None, :] - centres[None, :, :], axis=2), axis=1)
            cnt = np.bincount(part, minlength=len(heads))
            if (cnt == 0).any():
                return None
            centres = np.stack([np.bincount(part, weights=pxy[:, k], minlength=len(heads)) / cnt
                                for k in (0, 1)], axis=1)
        groups = [m[part == i] for i in range(len(heads))]
        fits = [self._fit(xy, h, g) for g in groups]
        if any(f is None for f in fits):
            return None
        cen = np.array([f[0][:2] for f in fits])
        gap = np.linalg.norm(cen[:, None] - cen[None], axis=2) + np.eye(len(heads)) * 1e9
        if gap.min() < cfg.split_min_sep_m:
            return None
        return groups

    def _merge_fragments(self, xy: np.ndarray, h: np.ndarray,
                         kept: list[tuple[np.ndarray, np.ndarray, int]]) -> list[tuple[np.ndarray, np.ndarray, int]]:
        """Re-join two split parts of *different* splits that are one person: three players in a row with
        two density peaks split into four parts; the two middle parts are closer than ``merge_sep_m`` and
        together narrower than ``split_extent_m``."""
        cfg = self.cfg
        frag = [i for i, (_, _, p) in enumerate(kept) if p >= 0]
        if len(frag) < 2:
            return kept
        dead: set[int] = set()
        out = []
        for ii, i in enumerate(frag):
            for j in frag[ii + 1:]:
                if i in dead or j in dead or kept[i][2] == kept[j][2]:
                    continue
                if np.hypot(*(kept[i][0][:2] - kept[j][0][:2])) >= cfg.merge_sep_m:
                    continue
                m = np.concatenate([kept[i][1], kept[j][1]])
                fit = self._fit(xy, h, m)
                if fit is not None and fit[2] < cfg.split_extent_m:
                    dead |= {i, j}
                    out.append((fit[0], m, -1))
        return [k for i, k in enumerate(kept) if i not in dead] + out

    def _merge_arms(self, xy: np.ndarray, h: np.ndarray,
                    kept: list[tuple[np.ndarray, np.ndarray, int]]) -> list[tuple[np.ndarray, np.ndarray, int]]:
        """Re-join two people closer than ``arms_merge_m`` that are one player with arms spread: below the
        arms (``upper_min_m``) their points are one pair of legs, narrower than ``arms_legs_m`` along the
        line between them, and that line has no deep density valley between the two (`_valleys` with
        ``arms_valley``: the torso's two flanks seen from outside leave a shallow one)."""
        cfg = self.cfg
        if cfg.arms_merge_m <= 0 or len(kept) < 2:
            return kept
        dead: set[int] = set()
        out = []
        for i in range(len(kept)):
            for j in range(i + 1, len(kept)):
                if i in dead or j in dead:
                    continue
                d = kept[j][0][:2] - kept[i][0][:2]
                dist = float(np.hypot(*d))
                if dist >= cfg.arms_merge_m or dist < 1e-6:
                    continue
                m = np.concatenate([kept[i][1], kept[j][1]])
                axis = d / dist
                low = m[h[m] < cfg.upper_min_m]
                if low.size < 10:
                    continue
                lo, hi = percentiles(xy[low] @ axis, (3.0, 97.0))
                if hi - lo > cfg.arms_legs_m:
                    continue
                t = xy[m] @ axis
                parts = np.r_[np.zeros(kept[i][1].size, np.int64), np.ones(kept[j][1].size, np.int64)]
                centres = np.array([t[parts == 0].mean(), t[parts == 1].mean()])
                if centres[0] > centres[1]:
                    centres, parts = centres[::-1], 1 - parts
                if _valleys(t, parts, centres, cfg.arms_valley):
                    continue  # a deep gap between them: two players
                fit = self._fit(xy, h, m)
                if fit is not None:
                    dead |= {i, j}
                    out.append((fit[0], m, -1))
        return [k for i, k in enumerate(kept) if i not in dead] + out

    def _fit(self, xy: np.ndarray, h: np.ndarray, m: np.ndarray) -> tuple | None:
        """Fit points ``m``: None when they are not a person (too few, too low or high, a pole), else
        (box (7,) as cx, cy, 0, length, width, 0, yaw; each point's coordinate along the upper body's
        major axis; the upper body's robust extent along it; the upper-body mask)."""
        cfg = self.cfg
        if m.size < cfg.min_points:
            return None
        hp = h[m]
        top = float(hp.max())
        if top < cfg.min_top_m or top > cfg.max_top_m or top - float(hp.min()) < cfg.min_body_m:
            return None
        if int((hp >= cfg.upper_min_m).sum()) < cfg.peak_min_points:
            return None
        pxy = xy[m]
        mean = pxy.mean(axis=0)
        cov = cov_rows((pxy - mean).T) if m.size > 2 else np.eye(2)
        _, evecs = np.linalg.eigh(cov)
        major = evecs[:, 1]
        yaw = float(np.arctan2(major[1], major[0]))
        if yaw > np.pi / 2:  # a box is symmetric under a half turn: keep yaw in (-pi/2, pi/2]
            yaw -= np.pi
        elif yaw <= -np.pi / 2:
            yaw += np.pi
        c, s = np.cos(yaw), np.sin(yaw)
        u = (pxy - mean) @ np.array([c, s])
        v = (pxy - mean) @ np.array([-s, c])
        u0, u1 = float(u.min()), float(u.max())
        v0, v1 = float(v.min()), float(v.max())
        length, width = u1 - u0, v1 - v0
        if length < cfg.min_extent_m:
            return None
        # a pole: as thin as this, standing on the floor and reaching the top of the ROI
        if length < 0.36 and top > 0.95 * cfg.z_max_m and float(hp.min()) < 0.5:
            return None
        cu, cv = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
        cxy = mean + cu * np.array([c, s]) + cv * np.array([-s, c])
        # the split axis: the major axis of the upper body (legs in a running stride spread along the
        # heading, arms across it); its robust (3-97 %) extent decides whether this is more than one person
        up = hp >= cfg.upper_min_m
        q = pxy[up]
        qm = q.mean(axis=0)
        _, qv = np.linalg.eigh(cov_rows((q - qm).T))
        t = (pxy - qm) @ qv[:, 1]
        lo, hi = percentiles(t[up], (3.0, 97.0))
        return np.array([cxy[0], cxy[1], 0.0, length, width, 0.0, yaw]), t, float(hi - lo), up


def _valleys(t: np.ndarray, parts: np.ndarray, centres: np.ndarray, ratio: float, half_m: float = 0.1) -> bool:
    """Whether every boundary between adjacent k-means parts lies in a valley of the points' density along
    the split axis: the points within ``half_m`` of the boundary are fewer than ``ratio`` times those of the
    densest window of the same width in the sparser of the two parts. Two players have a gap (or a thin
    contact) between their bodies; one player with arms spread has the k-means boundary in the torso, the
    densest part of the body, so the split is refused."""
    if ratio <= 0:
        return True
    for i in range(len(centres) - 1):
        b = 0.5 * (centres[i] + centres[i + 1])
        at = int((np.abs(t - b) < half_m).sum())
        peaks = []
        for g in (i, i + 1):
            u = np.sort(t[parts == g])
            if u.size == 0:
                return False
            right = np.searchsorted(u, u + 2 * half_m)  # points in [u_k, u_k + 2 half) for every k
            peaks.append(int((right - np.arange(u.size)).max()))
        if at >= ratio * min(peaks):
            return False
    return True


def _lower_extent(xy: np.ndarray, h: np.ndarray, m: np.ndarray, box: np.ndarray, upper_min_m: float) -> float:
    """Extent along the box's major axis of the points below ``upper_min_m`` (legs and hips, no arms)."""
    low = m[h[m] < upper_min_m]
    if low.size < 3:
        return float(box[3])
    u = xy[low] @ np.array([np.cos(box[6]), np.sin(box[6])])
    lo, hi = percentiles(u, (2.0, 98.0))
    return float(hi - lo)


def _kmeans_1d(u: np.ndarray, k: int, iterations: int = 10) -> np.ndarray | None:
    """k-means along one axis: the (k,) sorted centres, or None when a group comes out empty."""
    lo, hi = float(u.min()), float(u.max())
    centres = lo + (np.arange(k) + 0.5) / k * (hi - lo)
    group = np.full(u.size, -1, np.int64)
    for _ in range(iterations):
        new = np.argmin(np.abs(u[:, None] - centres[None, :]), axis=1)
        cnt = np.bincount(new, minlength=k)
        if (cnt == 0).any():
            return None
        centres = np.bincount(new, weights=u, minlength=k) / cnt
        if np.array_equal(new, group):
            break
        group = new
    return np.sort(centres)

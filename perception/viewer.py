"""``courtside view``: draw one frame so a person can check the geometry by eye.

Left: a grid of the camera images with the court lines, ground-truth 3D boxes (projected edges) and
skeletons (``perception.skeleton.BONES``), 2D poses and per-person points projected on them. Right: a
bird's-eye plot of the points (coloured by height, or by ground-truth label), the court lines and the boxes.

    courtside view DIR --frame 0 --out frame.png [--detections [--detector geometric]] [--poses [fast]]

``--poses`` runs detection, tracking and the pose stage over frames 0..FRAME and draws every track's
skeleton with its pose state (``Pose.state``: "not estimated" players get a grey box and no skeleton,
implausible ones a red skeleton) and mean joint confidence.

``FrameView`` is the drawing surface; ``draw_detections(view, detections)`` is the hook for detector
output (boxes in the bird's-eye plot and projected into every view).
"""

from __future__ import annotations

import argparse
import colorsys
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from perception.argtypes import int_in
from perception.errors import CourtsideError
from perception.geometry.boxes import bev_polygon, box_corners
from perception.geometry.camera import Camera
from perception.geometry.courts import Court, get_court
from perception.skeleton import BONES
from perception.types import POINT_LABEL_FLOOR, POINT_LABEL_FURNITURE, Detections, GroundTruth, SensorFrame

__all__ = ["FrameView", "draw_detections", "draw_poses", "run_poses", "render_frame", "id_color", "add_arguments",
           "run"]

_BOX_EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4), (0, 4), (1, 5), (2, 6), (3, 7))
_DET_COLOR = (0, 255, 255)  # yellow (BGR)
_POSE2D_COLOR = (255, 0, 255)  # magenta


def id_color(player_id: int) -> tuple[int, int, int]:
    """A stable, distinct BGR colour for a player / track id."""
    h = (int(player_id) * 0.61803398875) % 1.0
    r, g, b = colorsys.hsv_to_rgb(h, 0.85, 1.0)
    return int(b * 255), int(g * 255), int(r * 255)


class FrameView:
    """A canvas for one frame: camera tiles (``cols`` per row) beside a bird's-eye panel.

    Args:
        frame: the frame to draw (its rig gives the cameras; images missing from it are black tiles).
        court: the court whose lines are drawn (default: the rig's court).
        tile_width: width of each camera tile in pixels.
        cols: tiles per row.
        margin_m: how far the bird's-eye panel reaches beyond the court.
    """

    def __init__(self, frame: SensorFrame, court: Court | None = None, tile_width: int = 640, cols: int = 2,
                 margin_m: float = 3.0):
        self.frame = frame
        self.rig = frame.rig
        self.court = court or get_court(self.rig.court)
        self.cameras: list[Camera] = list(self.rig.cameras)
        n = max(1, len(self.cameras))
        self.cols = min(cols, n)
        rows = -(-n // self.cols)
        ref = self.cameras[0] if self.cameras else None
        self.tile_w = int(tile_width)
        self.tile_h = int(round(tile_width * (ref.height / ref.width))) if ref else int(tile_width * 0.75)
        self.grid_w, self.grid_h = self.tile_w * self.cols, self.tile_h * rows
        # bird's-eye mapping: x right, y up
        self.bev_x0, self.bev_x1 = -self.court.half_length - margin_m, self.court.half_length + margin_m
        self.bev_y0, self.bev_y1 = -self.court.half_width - margin_m, self.court.half_width + margin_m
        self.bev_h = max(self.grid_h, 360)
        self.bev_scale = self.bev_h / (self.bev_y1 - self.bev_y0)
        self.bev_w = int(round((self.bev_x1 - self.bev_x0) * self.bev_scale))
        self.canvas = np.zeros((max(self.grid_h, self.bev_h) + 28, self.grid_w + self.bev_w, 3), np.uint8)
        self._tiles()
        self._bev_background()

    # -- layout ---------------------------------------------------------------------------------
    def tile_origin(self, k: int) -> tuple[int, int]:
        return (k % self.cols) * self.tile_w, (k // self.cols) * self.tile_h

    def _tile_scale(self, cam: Camera) -> tuple[float, float]:
        return self.tile_w / cam.width, self.tile_h / cam.height

    def _tiles(self) -> None:
        for k, cam in enumerate(self.cameras):
            x0, y0 = self.tile_origin(k)
            img = self.frame.images.get(cam.camera_id)
            if img is not None:
                self.canvas[y0:y0 + self.tile_h, x0:x0 + self.tile_w] = cv2.resize(
                    img, (self.tile_w, self.tile_h), interpolation=cv2.INTER_AREA)
            else:
                cv2.putText(self.canvas, "no image", (x0 + 10, y0 + self.tile_h // 2), cv2.FONT_HERSHEY_SIMPLEX,
                            0.6, (128, 128, 128), 1, cv2.LINE_AA)
            cv2.putText(self.canvas, cam.camera_id, (x0 + 6, y0 + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                        (255, 255, 255), 1, cv2.LINE_AA)
            cv2.rectangle(self.canvas, (x0, y0), (x0 + self.tile_w - 1, y0 + self.tile_h - 1), (60, 60, 60), 1)

    def project(self, k: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Court points (N, 3) -> canvas pixels in tile ``k`` (N, 2) and a mask of those in front of the
        camera and inside the tile."""
        cam = self.cameras[k]
        uv, depth = cam.project(np.asarray(points, np.float64).reshape(-1, 3), return_depth=True)
        ok = cam.in_image(uv, depth, margin=0.0) & (depth > 0.2)
        sx, sy = self._tile_scale(cam)
        x0, y0 = self.tile_origin(k)
        return uv * np.array([sx, sy]) + np.array([x0, y0]), ok

    def bev(self, xy: np.ndarray) -> np.ndarray:
        """Court (N, 2) -> bird's-eye panel pixels (N, 2) float."""
        xy = np.asarray(xy, np.float64).reshape(-1, 2)
        u = self.grid_w + (xy[:, 0] - self.bev_x0) * self.bev_scale
        v = (self.bev_y1 - xy[:, 1]) * self.bev_scale
        return np.stack([u, v], axis=1)

    def _polyline_3d(self, k: int, pts: np.ndarray, color, thickness: int = 1, samples: int = 8) -> None:
        """Draw a 3D polyline in tile k, densified so lens distortion bends it, clipped per segment."""
        pts = np.asarray(pts, np.float64)
        dense = [pts[0]]
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            t = np.linspace(0, 1, samples + 1)[1:, None]
            dense.extend(a + t * (b - a))
        dense = np.array(dense)
        uv, ok = self.project(k, dense)
        x0, y0 = self.tile_origin(k)
        clip = (x0, y0, self.tile_w, self.tile_h)
        for i in range(len(dense) - 1):
            if ok[i] and ok[i + 1]:
                inside, p, q = cv2.clipLine(clip, tuple(np.round(uv[i]).astype(int)),
                                            tuple(np.round(uv[i + 1]).astype(int)))
                if inside:
                    cv2.line(self.canvas, p, q, color, thickness, cv2.LINE_AA)

    def _bev_background(self) -> None:
        x0 = self.grid_w
        self.canvas[:self.bev_h, x0:x0 + self.bev_w] = (30, 30, 30)
        for line in self.court.lines:
            p = np.round(self.bev(line)).astype(np.int32)
            cv2.polylines(self.canvas, [p], False, (200, 200, 200), 1, cv2.LINE_AA)
        for hx, hy, _, r in self.court.hoops:
            c = np.round(self.bev([[hx, hy]])[0]).astype(int)
            cv2.circle(self.canvas, tuple(c), max(2, int(r * self.bev_scale)), (0, 140, 255), 1, cv2.LINE_AA)

    # -- layers ---------------------------------------------------------------------------------
    def draw_court_lines(self, color=(255, 255, 255)) -> None:
        """Project the court's painted lines into every camera tile (a calibration check)."""
        for k in range(len(self.cameras)):
            for line in self.court.lines:
                pts = np.c_[line, np.zeros(len(line))]
                self._polyline_3d(k, pts, color, 1, samples=4)

    def draw_points(self, points: np.ndarray, labels: np.ndarray | None = None, max_height: float = 2.5) -> None:
        """Bird's-eye plot of court-frame points (N, >=3): coloured by height, or by label when given
        (floor grey, furniture brown, a player's points in its id colour)."""
        pts = np.asarray(points, np.float64)
        title = ("bird's-eye (colour = ground-truth label)" if labels is not None
                 else f"bird's-eye (colour = height 0..{max_height:g} m)")
        cv2.putText(self.canvas, title, (self.grid_w + 6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                    cv2.LINE_AA)
        if len(pts) == 0:
            return
        uv = np.round(self.bev(pts[:, :2])).astype(np.int64)
        inside = (uv[:, 0] >= self.grid_w) & (uv[:, 0] < self.grid_w + self.bev_w) & (uv[:, 1] >= 0) & (
            uv[:, 1] < self.bev_h)
        if labels is not None:
            labels = np.asarray(labels).reshape(-1)
            colors = np.zeros((len(pts), 3), np.uint8)
            colors[:] = (90, 90, 90)
            colors[labels == POINT_LABEL_FLOOR] = (110, 110, 110)
            colors[labels == POINT_LABEL_FURNITURE] = (40, 90, 160)
            for pid in np.unique(labels[labels >= 0]):
                colors[labels == pid] = id_color(int(pid))
            order = np.argsort(labels >= 0, kind="stable")
        else:
            z = 0.15 + 0.85 * np.clip(pts[:, 2] / max_height, 0, 1)  # the floor stays visible (blue)
            lut = cv2.applyColorMap(np.arange(256, dtype=np.uint8)[:, None], cv2.COLORMAP_TURBO)[:, 0]
            colors = lut[(z * 255).astype(np.int64)]
            order = np.argsort(pts[:, 2], kind="stable")
        order = order[inside[order]]
        self.canvas[uv[order, 1], uv[order, 0]] = colors[order]

    def draw_box(self, box: np.ndarray, color, label: str = "", thickness: int = 2) -> None:
        """One 3D box (cx, cy, cz, l, w, h, yaw): its edges in every tile and its footprint bird's-eye."""
        corners = box_corners(box)
        for k in range(len(self.cameras)):
            for a, b in _BOX_EDGES:
                self._polyline_3d(k, corners[[a, b]], color, thickness, samples=4)
            if label:
                top = corners[4:].mean(axis=0) + np.array([0, 0, 0.15])
                uv, ok = self.project(k, top[None])
                if ok[0]:
                    cv2.putText(self.canvas, label, tuple(np.round(uv[0]).astype(int)), cv2.FONT_HERSHEY_SIMPLEX,
                                0.45, color, 1, cv2.LINE_AA)
        poly = np.round(self.bev(bev_polygon(box))).astype(np.int32)
        cv2.polylines(self.canvas, [poly], True, color, thickness, cv2.LINE_AA)
        if label:
            c = np.round(self.bev(np.asarray(box)[None, :2])[0]).astype(int)
            cv2.putText(self.canvas, label, (int(c[0]) + 6, int(c[1]) - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, color, 1,
                        cv2.LINE_AA)

    def draw_skeleton(self, joints: np.ndarray, color, thickness: int = 2) -> None:
        """One 15-joint 3D skeleton (15, 3) projected into every tile (bones of perception.skeleton)."""
        joints = np.asarray(joints, np.float64).reshape(15, 3)
        placed = np.isfinite(joints).all(axis=1)
        joints = np.where(placed[:, None], joints, 0.0)
        for k in range(len(self.cameras)):
            uv, ok = self.project(k, joints)
            ok &= placed
            for a, b in BONES:
                if ok[a] and ok[b]:
                    cv2.line(self.canvas, tuple(np.round(uv[a]).astype(int)), tuple(np.round(uv[b]).astype(int)),
                             color, thickness, cv2.LINE_AA)
            for j in np.flatnonzero(ok):
                cv2.circle(self.canvas, tuple(np.round(uv[j]).astype(int)), 2, color, -1, cv2.LINE_AA)

    def draw_ground_truth(self, gt: GroundTruth, skeletons: bool = True) -> None:
        """Boxes (and skeletons) of every ground-truth player."""
        for pid, box, joints in zip(gt.player_ids, gt.boxes, gt.joints, strict=True):
            col = id_color(int(pid))
            self.draw_box(box, col, str(int(pid)))
            if skeletons:
                self.draw_skeleton(joints, col)

    def draw_pose2d(self, min_confidence: float = 0.1) -> None:
        """The frame's 2D poses (``SensorFrame.pose2d``, in full-resolution image pixels) on their tiles."""
        for k, cam in enumerate(self.cameras):
            poses = self.frame.pose2d.get(cam.camera_id)
            if poses is None or len(poses) == 0:
                continue
            sx, sy = self._tile_scale(cam)
            x0, y0 = self.tile_origin(k)
            for pose in np.asarray(poses).reshape(-1, 15, 3):
                ok = pose[:, 2] >= min_confidence
                uv = pose[:, :2] * np.array([sx, sy]) + np.array([x0, y0])
                for a, b in BONES:
                    if ok[a] and ok[b]:
                        cv2.line(self.canvas, tuple(np.round(uv[a]).astype(int)),
                                 tuple(np.round(uv[b]).astype(int)), _POSE2D_COLOR, 1, cv2.LINE_AA)
                for j in np.flatnonzero(ok):
                    cv2.circle(self.canvas, tuple(np.round(uv[j]).astype(int)), 2, _POSE2D_COLOR, -1)

    def draw_person_points(self, persons: dict[int, np.ndarray]) -> None:
        """Per-person court-frame points: big dots bird's-eye, small dots projected into every tile."""
        for pid, pts in persons.items():
            col = id_color(pid)
            pts = np.asarray(pts, np.float64)
            for p in np.round(self.bev(pts[:, :2])).astype(int):
                cv2.circle(self.canvas, (int(p[0]), int(p[1])), 1, col, -1)
            c = np.round(self.bev(pts[:, :2].mean(axis=0)[None])[0]).astype(int)
            cv2.putText(self.canvas, f"p{pid}", (int(c[0]) + 6, int(c[1]) - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4, col,
                        1, cv2.LINE_AA)
            for k in range(len(self.cameras)):
                uv, ok = self.project(k, pts[:, :3])
                for q in np.round(uv[ok]).astype(int):
                    cv2.circle(self.canvas, (int(q[0]), int(q[1])), 1, col, -1)

    def caption(self, text: str) -> None:
        """A line of text under the picture."""
        cv2.putText(self.canvas, text, (6, self.canvas.shape[0] - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                    (255, 255, 255), 1, cv2.LINE_AA)

    def image(self) -> np.ndarray:
        """The drawn picture, (H, W, 3) uint8 BGR."""
        return self.canvas


def draw_detections(view: FrameView, detections: Detections, color=_DET_COLOR) -> None:
    """Draw detector output on a FrameView: every box (3D edges in the tiles, footprint bird's-eye) with
    its score, and its per-view 2D boxes when the detector gives them."""
    for n, box in enumerate(np.asarray(detections.boxes).reshape(-1, 7)):
        score = float(detections.scores[n]) if len(detections.scores) > n else 1.0
        view.draw_box(box, color, f"{score:.2f}", thickness=1)
    if detections.boxes2d is not None and detections.camera_ids:
        for c, cid in enumerate(detections.camera_ids):
            k = next((i for i, cam in enumerate(view.cameras) if cam.camera_id == cid), None)
            if k is None:
                continue
            cam = view.cameras[k]
            sx, sy = view._tile_scale(cam)
            x0, y0 = view.tile_origin(k)
            for n in range(len(detections)):
                if detections.valid2d is not None and not detections.valid2d[n, c]:
                    continue
                b = detections.boxes2d[n, c]
                if not np.all(np.isfinite(b)):
                    continue
                p = (int(b[0] * sx + x0), int(b[1] * sy + y0))
                q = (int(b[2] * sx + x0), int(b[3] * sy + y0))
                cv2.rectangle(view.canvas, p, q, color, 1, cv2.LINE_AA)


_STATE_LABEL = {"ESTIMATED": "", "NOT_ESTIMATED": "not estimated", "POINTS_ONLY": "points only",
                "IMAGES_ONLY": "images only", "IMPLAUSIBLE": "implausible"}
_GREY = (150, 150, 150)
_RED = (0, 0, 255)


def draw_poses(view: FrameView, tracks, poses) -> dict[str, int]:
    """The pose stage's output on a FrameView: each track's box labelled with its id, pose state and mean
    joint confidence; its skeleton in the track's colour (IMPLAUSIBLE: red; NOT_ESTIMATED: no skeleton,
    a grey box). Returns the count of poses per state name."""
    counts: dict[str, int] = {}
    boxes = {int(t.track_id): t.box for t in tracks.tracks}
    for tid, pose in sorted(poses.poses.items()):
        name = pose.state.name
        counts[name] = counts.get(name, 0) + 1
        conf = np.asarray(pose.confidence, np.float64)
        label = f"{tid} {_STATE_LABEL[name]}".strip()
        if name != "NOT_ESTIMATED":
            label += f" {conf.mean():.2f}"
        col = _GREY if name == "NOT_ESTIMATED" else _RED if name == "IMPLAUSIBLE" else id_color(tid)
        if tid in boxes:
            view.draw_box(boxes[tid], col, label, thickness=1)
        if name != "NOT_ESTIMATED":
            view.draw_skeleton(pose.joints, col)
    return counts


def run_poses(ds, frame_index: int, variant: str, checkpoint: str | None = None):
    """Detection, tracking and the pose stage over frames 0..``frame_index`` of a dataset (so tracks have
    their history); returns the last frame's ``PipelineOutput``."""
    from perception.pipeline import Pipeline, PipelineOptions

    pipe = Pipeline(ds.rig, get_court(ds.rig.court), options=PipelineOptions(
        pose=variant, pose_checkpoint=checkpoint, appearance=False, stats=False))
    out = None
    try:
        for i in range(frame_index + 1):
            out = pipe.step(ds.frame(i))
    finally:
        pipe.close()
    return out


def render_frame(frame: SensorFrame, gt: GroundTruth | None = None, detections: Detections | None = None,
                 person_points: dict[int, np.ndarray] | None = None, tile_width: int = 640,
                 court_lines: bool = True, pose2d: bool = True, skeletons: bool = True) -> np.ndarray:
    """Draw a whole frame (see the module docstring).

    Args:
        frame: the frame (images, clouds, rig, 2D poses).
        gt: ground truth to draw (boxes, skeletons; point labels colour the bird's-eye points).
        detections: detector boxes to draw (``draw_detections``).
        person_points: per-person court points (the paper's points_ped) to highlight.
        tile_width: camera tile width in pixels.
        court_lines: project the court lines into the camera tiles.
        pose2d: draw the frame's 2D poses.
        skeletons: draw the ground-truth skeletons (boxes are always drawn).

    Returns:
        (H, W, 3) uint8 BGR picture.
    """
    view = FrameView(frame, tile_width=tile_width)
    if court_lines:
        view.draw_court_lines((255, 255, 0))  # cyan: tells projected lines from painted ones
    cloud = frame.merged_cloud()
    labels = None
    if gt is not None and gt.point_labels and all(nid in gt.point_labels for nid in frame.clouds):
        parts = [np.asarray(gt.point_labels[nid]).reshape(-1) for nid in frame.clouds]
        if sum(len(p) for p in parts) == len(cloud):
            labels = np.concatenate(parts) if parts else None
    view.draw_points(cloud, labels)
    if person_points:
        view.draw_person_points(person_points)
    if gt is not None:
        view.draw_ground_truth(gt, skeletons=skeletons)
    if pose2d:
        view.draw_pose2d()
    if detections is not None:
        draw_detections(view, detections)
    n_players = 0 if gt is None else len(gt.player_ids)
    det = "" if detections is None else f", {len(detections)} detections"
    view.caption(f"frame {frame.frame_id}  t={frame.t_capture_us} us  {len(cloud)} points  "
                 f"{n_players} GT players{det}  rig {frame.rig.name}")
    return view.image()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", help="a dataset directory (Courtside sequence or the paper's BasketBall layout)")
    parser.add_argument("--frame", type=int, default=0, help="frame index, 0-based (default 0)")
    parser.add_argument("--out", required=True, help="the PNG (or JPEG) file to write")
    parser.add_argument("--tile-width", type=int_in(16, 8192), default=640,
                        help="width of each camera tile in pixels, 16..8192 (default 640)")
    parser.add_argument("--detections", action="store_true", help="run a detector and draw its boxes")
    parser.add_argument("--detector", default="geometric", help="detector name for --detections (default "
                        "geometric)")
    parser.add_argument("--no-court-lines", action="store_true", help="do not project the court lines")
    parser.add_argument("--no-pose2d", action="store_true", help="do not draw the 2D poses")
    parser.add_argument("--no-skeletons", action="store_true", help="do not draw the ground-truth skeletons")
    parser.add_argument("--poses", nargs="?", const="fast", default=None, metavar="VARIANT",
                        help="run detection, tracking and the pose stage (fast | full | triangulation; default "
                             "fast) over frames 0..FRAME and draw each track's skeleton and pose state")
    parser.add_argument("--pose-checkpoint", default=None, help="a PointVoxel checkpoint for --poses")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")


def _run_detector(name: str, ds, frame: SensorFrame) -> Detections:
    from perception.detection import make_detector

    detector = make_detector(name, ds.rig, ds.rig.court)
    return detector.step(frame)


def run(args: argparse.Namespace) -> int:
    from perception.io.dataset import open_dataset

    t0 = time.perf_counter()
    ds = open_dataset(args.dir)
    n = len(ds)
    if not 0 <= args.frame < n:
        raise CourtsideError(f"--frame {args.frame} is out of range: {args.dir} has {n} frames (0..{n - 1})")
    frame = ds.frame(args.frame)
    gt = ds.ground_truth(args.frame)
    persons = ds.person_points(args.frame) if hasattr(ds, "person_points") else None
    detections = _run_detector(args.detector, ds, frame) if args.detections else None
    img = render_frame(frame, gt, detections, persons, tile_width=args.tile_width,
                       court_lines=not args.no_court_lines, pose2d=not args.no_pose2d,
                       skeletons=not args.no_skeletons)
    states = None
    if args.poses:
        if args.poses not in ("fast", "full", "triangulation"):
            raise CourtsideError(f"--poses: must be fast, full or triangulation, got '{args.poses}'")
        out = run_poses(ds, args.frame, args.poses, args.pose_checkpoint)
        view = FrameView(frame, tile_width=args.tile_width)
        view.canvas = img
        states = draw_poses(view, out.tracks, out.poses)
    from perception.io.images import write_image

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_image(out, img)
    result = {"out": str(out), "format": ds.format, "frame": args.frame, "width": int(img.shape[1]),
              "height": int(img.shape[0]), "players": 0 if gt is None else int(len(gt.player_ids)),
              "detections": None if detections is None else len(detections), "pose_states": states,
              "seconds": round(time.perf_counter() - t0, 3)}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"wrote {out} ({img.shape[1]}x{img.shape[0]}, {ds.format} frame {args.frame}, "
              f"{result['players']} GT players) in {result['seconds']} s", file=sys.stderr)
    return 0

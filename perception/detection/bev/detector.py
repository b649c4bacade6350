"""Inference with the BEV network: ``BevDetector.step(frame) -> Detections``."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import torch

from perception.detection.bev.data import prepare_images, prepare_points
from perception.detection.bev.head import decode
from perception.detection.bev.network import BevNet
from perception.detection.config import BevConfig, DetectionConfig
from perception.detection.views import project_boxes
from perception.errors import SensorFileError
from perception.geometry.courts import Court
from perception.io.checkpoint import load_torch_file
from perception.types import Detections, Rig, SensorFrame

__all__ = ["BevDetector", "load_checkpoint", "bev_config_from_dict", "SHIPPED_CHECKPOINT"]

SHIPPED_CHECKPOINT = Path(__file__).resolve().parent.parent / "weights" / "bev_small.pt"


def bev_config_from_dict(data: dict) -> BevConfig:
    """A BevConfig from a checkpoint's stored dict (lists back to tuples; unknown keys ignored)."""
    names = {f.name for f in fields(BevConfig)}
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items() if k in names}
    return BevConfig(**kw)


def load_checkpoint(path: str | Path) -> dict:
    """Read a checkpoint written by `courtside train detector`.

    Raises:
        SensorFileError: missing or not a Courtside BEV checkpoint (naming the file).
    """
    p = Path(path)
    ck = load_torch_file(p, missing="no such checkpoint (train one with `courtside train detector`)")
    if not isinstance(ck, dict) or ck.get("format") != "courtside-bev" or "model" not in ck:
        raise SensorFileError(p, "not a Courtside BEV checkpoint (no 'format: courtside-bev')")
    return ck


class BevDetector:
    """The multimodal BEV network as a detector.

    Args:
        rig: the rig (its cameras set the projection grids and get 2D boxes).
        court: the court (detections outside court + margin are dropped, as the geometric detector does).
        checkpoint: weights (None: the shipped ``weights/bev_small.pt``).
        config: the detection section (its score threshold / NMS radius override the checkpoint's).
        device: torch device.
    """

    name = "bev"

    def __init__(self, rig: Rig, court: Court, checkpoint: str | Path | None = None,
                 config: DetectionConfig | None = None, device: str = "cpu"):
        self.rig = rig
        self.court = court
        self.det_cfg = config or DetectionConfig()
        path = Path(checkpoint) if checkpoint else SHIPPED_CHECKPOINT
        ck = load_checkpoint(path)
        self.cfg = bev_config_from_dict(ck["config"])
        self.cfg.score_threshold = self.det_cfg.bev.score_threshold
        self.cfg.nms_radius_m = self.det_cfg.bev.nms_radius_m
        self.net = BevNet(self.cfg, tuple(rig.cameras))
        self.net.load_state_dict(ck["model"])
        self.net.eval()
        self.device = torch.device(device)
        self.net.to(self.device)
        self.checkpoint = str(path)

    def to(self, device: str) -> BevDetector:
        """Move the network to ``device``."""
        self.device = torch.device(device)
        self.net.to(self.device)
        return self

    @torch.no_grad()
    def step(self, frame: SensorFrame) -> Detections:
        """Detect the players of one frame.

        Raises:
            PipelineError: a corrupt cloud (NaN / inf, wrong shape) or no floor.
        """
        pts = prepare_points(frame, self.cfg)
        cams = tuple(self.rig.cameras)
        inputs = {"points": torch.from_numpy(pts).to(self.device),
                  "batch": torch.zeros(len(pts), dtype=torch.int64, device=self.device), "batch_size": 1}
        if self.cfg.image_branch:
            imgs, ok = prepare_images(frame, self.rig, self.cfg)
            inputs["images"] = (torch.from_numpy(imgs[None]).float() / 255.0).to(self.device)
            inputs["view_ok"] = torch.from_numpy(ok[None]).to(self.device)
        cls, reg, dirs = self.net(**inputs)
        g = self.net.grid
        boxes, scores = decode(cls, reg, dirs, g.x0, g.y0, g.voxel, self.cfg.score_threshold,
                               self.cfg.nms_radius_m)[0]
        if len(boxes):
            inside = self.court.contains(boxes[:, :2], margin=self.det_cfg.geometric.margin_m)
            boxes, scores = boxes[inside], scores[inside]
        b2d, valid = project_boxes(boxes, cams, self.det_cfg.geometric.occlusion_iou,
                                   self.det_cfg.geometric.occlusion_measure)
        return Detections(frame.frame_id, frame.t_capture_us, np.asarray(boxes, np.float64).reshape(-1, 7),
                          np.asarray(scores, np.float64), camera_ids=tuple(c.camera_id for c in cams),
                          boxes2d=b2d, valid2d=valid)

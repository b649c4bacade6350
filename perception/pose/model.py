"""A PointVoxel model: network + its shape, input building (occupancy, back-projected heatmaps),
prediction (soft-argmax), and checkpoints.

    model = PoseModel.load("perception/pose/weights/full.pt")
    joints, entropy = model.predict(points, centres, pose2d, cams)   # batched over players
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch

from perception.errors import SensorFileError
from perception.io.checkpoint import load_torch_file
from perception.pose.backprojection import CameraTensors, backproject_heatmaps
from perception.pose.config import TTA_CHOICES, NetConfig
from perception.pose.nets import build_net, count_parameters, soft_argmax
from perception.pose.volume import occupancy
from perception.skeleton import FLIP_PAIRS, NUM_JOINTS

__all__ = ["HeatPart", "PoseModel", "build_inputs", "WEIGHTS_DIR", "tta_transforms"]

# joint channel order after a left/right mirror
_FLIP_PERM = list(range(NUM_JOINTS))
for _a, _b in FLIP_PAIRS:
    _FLIP_PERM[_a], _FLIP_PERM[_b] = _b, _a


def tta_transforms(tta: str) -> list[tuple[int, bool]]:
    """The (quarter turns about z, mirror of x) pairs of a test-time augmentation; identity first."""
    if tta not in TTA_CHOICES:
        raise ValueError(f"tta must be one of {', '.join(TTA_CHOICES)}, got '{tta}'")
    if tta == "none":
        return [(0, False)]
    if tta == "flip":
        return [(0, False), (0, True)]
    return [(k, m) for m in (False, True) for k in range(4)]


def _to_view(v: torch.Tensor, k: int, mirror: bool) -> torch.Tensor:
    """A (B, C, X, Y, Z) volume seen mirrored in x, then turned k quarter turns in the xy plane (exact on the
    symmetric voxel grid); joint channels are swapped left/right by the caller."""
    if mirror:
        v = torch.flip(v, dims=(2,))
    return torch.rot90(v, k, dims=(2, 3)) if k else v


def _from_view(v: torch.Tensor, k: int, mirror: bool) -> torch.Tensor:
    if k:
        v = torch.rot90(v, -k, dims=(2, 3))
    return torch.flip(v, dims=(2,)) if mirror else v

WEIGHTS_DIR = Path(__file__).parent / "weights"


@dataclasses.dataclass(frozen=True)
class HeatPart:
    """Heatmap volumes of a set of players made in part: ``volume`` (B, 15, R, R, R), of which the first
    ``done`` are filled (`PoseModel.heat_part`); ``build_inputs`` fills the rest in place."""

    volume: torch.Tensor
    done: int


def build_inputs(points: Sequence[np.ndarray], centres: np.ndarray, pose2d: np.ndarray, cams: CameraTensors,
                 cfg: NetConfig, max_views: int | None = None, heat: HeatPart | None = None,
                 columns: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    """Network inputs of B players.

    Args:
        points: B arrays (Ni, >=3) of court-frame points.
        centres: (B, 3) cube centres.
        pose2d: (B, V, 15, 3) per-view 2D poses.
        cams: the V cameras.
        cfg: the network shape (mode, R, cube, sigma, crop).
        max_views: heatmaps from at most this many views per player (`backprojection.select_views`; None: all).
        heat: a `HeatPart` of these players: their heatmap volumes go into its buffer, whose first ``done``
            are back-projected already (each player's volume is computed on its own: the same values).
        columns: heatmaps in the inner C x C columns of the cube only (`backprojection.inner_columns`; 0: all).

    Returns:
        occupancy (B, 1, R, R, R) and heatmaps (B, 15, R, R, R); an unused modality is an empty (B, 0, ...) tensor.
    """
    B, R = len(points), cfg.resolution
    if cfg.mode in ("points", "both"):
        occ = torch.from_numpy(np.stack([occupancy(p, c, cfg.cube_m, R) for p, c in zip(points, centres, strict=True)])
                               if B else np.zeros((0, R, R, R), np.float32))[:, None]
    else:
        occ = torch.zeros((B, 0, R, R, R))
    if cfg.mode not in ("heatmaps", "both"):
        return occ, torch.zeros((B, 0, R, R, R))
    if heat is None:
        return occ, backproject_heatmaps(pose2d, centres, cams, cfg.cube_m, R, cfg.sigma_m, cfg.crop_px, max_views,
                                         columns=columns)
    if heat.done < B:
        backproject_heatmaps(pose2d[heat.done:], centres[heat.done:], cams, cfg.cube_m, R, cfg.sigma_m, cfg.crop_px,
                             max_views, out=heat.volume[heat.done:B], columns=columns)
    return occ, heat.volume[:B]


class PoseModel:
    """A PointVoxel network with its ``NetConfig`` (state: the network weights)."""

    def __init__(self, cfg: NetConfig, net: torch.nn.Module | None = None, meta: dict | None = None):
        cfg.validate()
        self.cfg = cfg
        self.net = net if net is not None else build_net(cfg)
        self.meta = dict(meta or {})
        self.path: Path | None = None  # the checkpoint file when loaded from one
        self.calibration = None  # a perception.pose.calibration.ConfidenceCalibration, or None (raw)
        self.device = torch.device("cpu")  # where the network runs (``to``)
        self._folded = None  # (net, its tensors, their versions, the folded plane U-Nets): forward_fused
        # what runs the plane U-Nets in forward_fused: "torch" | "onnxruntime" (`perception.pose.engine`; the
        # pose stage sets it from pose.engine, resolved: "torch" where onnxruntime is not installed)
        self.engine = "torch"
        self._engine_nets = None  # (the folded plane U-Nets, their ONNX Runtime sessions)

    def to(self, device) -> PoseModel:
        """Move the network to ``device`` (``predict`` moves its inputs there and its outputs back)."""
        self.device = torch.device(device)
        self.net.to(self.device)
        self._folded = self._engine_nets = None  # made again from the moved weights
        return self

    @property
    def parameters(self) -> int:
        return count_parameters(self.net)

    def forward(self, occ: torch.Tensor, heat: torch.Tensor, centres: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """Joints (B, 15, 3) in the court frame and their entropies (B, 15)."""
        logits = self.net(occ, heat)
        rel, ent = soft_argmax(logits, self.cfg.cube_m, self.cfg.beta)
        return rel + centres[:, None, :].to(rel.dtype), ent

    def forward_fused(self, occ: torch.Tensor, heat: torch.Tensor, centres: torch.Tensor, columns: int = 0
                      ) -> tuple[torch.Tensor, torch.Tensor] | None:
        """``forward`` of a ``fast`` network on the CPU with its per-voxel passes compiled
        (`perception.pose.fused`); None where that path does not apply (another network or device, no numba)
        (``columns``: the heatmaps are those of ``build_inputs(..., columns)``, 0 outside the inner columns)."""
        from perception.pose import fused
        from perception.pose.nets import PlaneNet, uses_skip

        if not (fused.HAVE_NUMBA and isinstance(self.net, PlaneNet) and self.device.type == "cpu"):
            return None
        nets, channels_last = self._plane_runners()
        a, b, c = self.net.plane_maps(occ, heat, project=fused.max_planes, channels_last=channels_last,
                                      nets=nets, heat_columns=columns)
        skip = uses_skip(self.cfg)
        rel, ent = fused.plane_soft_argmax(a, b, c, heat if skip else None,
                                           float(self.net.skip_gain) if skip else 0.0, self.cfg.cube_m, self.cfg.beta)
        return rel + centres[:, None, :], ent

    def set_engine(self, engine: str) -> None:
        """Run the plane U-Nets of ``forward_fused`` on ``engine`` ("torch" | "onnxruntime", installed); the ONNX
        Runtime sessions are made now (a process's first export ~1.3 s of CPU, then ~0.1 s a U-Net), not in the
        first frame that needs them."""
        self.engine = engine
        from perception.pose import fused
        from perception.pose.nets import PlaneNet

        if fused.HAVE_NUMBA and isinstance(self.net, PlaneNet) and self.device.type == "cpu":
            self._plane_runners()

    def _plane_runners(self) -> tuple[list, bool]:
        """What runs the three plane U-Nets under ``self.engine``, and whether it wants channels-last inputs: the
        folded copies (torch), or ONNX Runtime sessions of them, made again with them (`engine.onnx_planes`)."""
        planes = self._folded_planes()
        if self.engine == "torch":
            return planes, True
        if self.engine != "onnxruntime":
            from perception.errors import ConfigError
            from perception.pose.engine import ENGINES

            raise ConfigError("pose.engine", f"must be one of {', '.join(ENGINES)}, got {self.engine!r}")
        c = self._engine_nets
        if c is None or c[0] is not planes:
            from perception.pose.engine import onnx_planes

            self._engine_nets = c = (planes, onnx_planes(planes, self.cfg.resolution))
        return c[1], False

    def _folded_planes(self) -> list[torch.nn.Module]:
        """The plane U-Nets with their batch norms folded into the convolutions (`nets.fold_batch_norms`), made
        again whenever a weight or running statistic of the network changed in place since (a training step,
        ``load_state_dict``; their version counters), another network was set, or the model moved (``to``)."""
        from perception.pose.nets import fold_batch_norms

        f = self._folded
        if f is None or f[0] is not self.net or [t._version for t in f[1]] != f[2]:
            tensors = [*self.net.parameters(), *self.net.buffers()]
            with torch.inference_mode(False):  # normal tensors even when first made inside predict()
                planes = [fold_batch_norms(p) for p in self.net.planes]
            self._folded = f = (self.net, tensors, [t._version for t in tensors], planes)
        return f[3]

    def forward_tta(self, occ: torch.Tensor, heat: torch.Tensor, centres: torch.Tensor, tta: str = "none"
                    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``forward`` averaged over mirrored / turned copies of the input volumes (test-time augmentation).

        Each copy's output heatmaps are turned back to the court frame (joint channels swapped back after a
        mirror) before the soft-argmax; the copies' joints are averaged with weights ``exp(-H)`` per joint
        (a sharper heatmap counts more), and the entropies are averaged. ``tta="none"`` is ``forward``.
        """
        views = tta_transforms(tta)
        if len(views) == 1:
            return self.forward(occ, heat, centres)
        js, hs = [], []
        for k, mirror in views:
            rel, ent = self.forward_view(occ, heat, k, mirror)
            js.append(rel)
            hs.append(ent)
        j, h = torch.stack(js), torch.stack(hs)  # (T, B, 15, 3), (T, B, 15)
        w = torch.exp(-(h - h.min(dim=0).values))  # relative weights, no underflow
        rel = (j * w[..., None]).sum(0) / w.sum(0)[..., None]
        return rel + centres[:, None, :].to(rel.dtype), h.mean(0)

    def forward_view(self, occ: torch.Tensor, heat: torch.Tensor, k: int, mirror: bool
                     ) -> tuple[torch.Tensor, torch.Tensor]:
        """Joints relative to the cube centre (B, 15, 3) and entropies of one mirrored / turned copy of the
        input, its heatmaps turned back to the court frame first (see ``forward_tta``)."""
        h = heat[:, _FLIP_PERM] if mirror and heat.shape[1] else heat
        logits = _from_view(self.net(_to_view(occ, k, mirror), _to_view(h, k, mirror)), k, mirror)
        if mirror:
            logits = logits[:, _FLIP_PERM]
        return soft_argmax(logits, self.cfg.cube_m, self.cfg.beta)

    def heat_part(self, players: int, centres: np.ndarray, pose2d: np.ndarray, cams: CameraTensors,
                  max_views: int | None = None, columns: int = 0) -> HeatPart | None:
        """A `HeatPart` for ``players`` players with the heatmap volumes of the first ``len(centres)`` made
        as ``build_inputs`` makes them with ``max_views`` and ``columns`` (None: the network reads no heatmaps),
        to hand to ``predict``."""
        cfg = self.cfg
        if cfg.mode not in ("heatmaps", "both"):
            return None
        R, done = cfg.resolution, len(centres)
        vol = torch.empty((players, NUM_JOINTS, R, R, R))
        backproject_heatmaps(pose2d, centres, cams, cfg.cube_m, R, cfg.sigma_m, cfg.crop_px, max_views,
                             out=vol[:done], columns=columns)
        return HeatPart(vol, done)

    @torch.inference_mode()
    def predict(self, points: Sequence[np.ndarray], centres: np.ndarray, pose2d: np.ndarray, cams: CameraTensors,
                batch_size: int = 16, tta: str = "none", max_views: int | None = None,
                heat: HeatPart | None = None, columns: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Joints (B, 15, 3) float64 and entropies (B, 15) of B players (eval mode, batched; ``tta``: see
        ``forward_tta``; ``max_views``, ``columns``: see ``build_inputs``; ``heat``: a `HeatPart` of these B
        players, ``heat_part``, its first volumes made already, e.g. in another thread)."""
        if self.net.training:  # eval() walks every module: only when needed
            self.net.eval()
        B = len(points)
        joints = np.zeros((B, NUM_JOINTS, 3))
        ent = np.zeros((B, NUM_JOINTS))
        for s in range(0, B, batch_size):
            e = min(B, s + batch_size)
            part = None if heat is None else HeatPart(heat.volume[s:e], max(0, min(e, heat.done) - s))
            occ, hm = build_inputs(points[s:e], centres[s:e], pose2d[s:e], cams, self.cfg, max_views, part, columns)
            dev = self.device
            c = torch.as_tensor(centres[s:e], dtype=torch.float32, device=dev)
            out = self.forward_fused(occ, hm, c, columns) if tta == "none" else None
            j, h = out if out is not None else self.forward_tta(occ.to(dev), hm.to(dev), c, tta)
            joints[s:e] = j.cpu().numpy()
            ent[s:e] = h.cpu().numpy()
        return joints, ent

    def confidence(self, ent: np.ndarray) -> np.ndarray:
        """Per-joint confidence in [0, 1] of ``predict``'s entropies: the raw ``1 - H_j / ln(R^3)``, mapped
        by the checkpoint's calibration when it has one (`perception.pose.calibration`)."""
        raw = np.clip(1.0 - np.asarray(ent, np.float64) / math.log(self.cfg.resolution ** 3), 0.0, 1.0)
        return raw if self.calibration is None else self.calibration.apply(raw)

    def mobility(self, conf: np.ndarray) -> np.ndarray:
        """How far each joint may move in the bone fit (`perception.pose.bonefit`): ``exp(H_j)`` from its
        (raw, uncalibrated) confidence, so an uncertain joint moves more than a sharp one."""
        conf = conf if self.calibration is None else self.calibration.invert(conf)
        return np.exp((1.0 - np.asarray(conf, np.float64)) * math.log(self.cfg.resolution ** 3))

    # -- checkpoints ----------------------------------------------------------------------------
    def state(self, **extra) -> dict:
        return {"net_config": dataclasses.asdict(self.cfg), "state_dict": self.net.state_dict(),
                "meta": self.meta, **extra}

    def save(self, path: str | Path, **extra) -> None:
        """Write a checkpoint (weights in float32; ``extra`` keys such as optimiser state for resuming)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        torch.save(self.state(**extra), tmp)
        tmp.replace(path)

    @staticmethod
    def read(path: str | Path) -> dict:
        """The raw checkpoint dict.

        Raises:
            SensorFileError: missing or not a PointVoxel checkpoint.
        """
        path = Path(path)
        ck = load_torch_file(path, missing="no such checkpoint", weights_only=False)
        if not isinstance(ck, dict) or "net_config" not in ck or "state_dict" not in ck:
            raise SensorFileError(path, "not a PointVoxel checkpoint (needs net_config and state_dict)")
        return ck

    @classmethod
    def load(cls, path: str | Path, device="cpu") -> PoseModel:
        """Load a checkpoint written by ``save``.

        Raises:
            SensorFileError: missing, unreadable, or weights that do not fit its own config.
        """
        ck = cls.read(path)
        nc = dict(ck["net_config"])
        nc["channels"] = tuple(nc["channels"])
        cfg = NetConfig(**nc)
        model = cls(cfg, meta=ck.get("meta"))
        try:
            model.net.load_state_dict(ck["state_dict"])
        except RuntimeError as exc:
            raise SensorFileError(path, f"weights do not match the stored net_config: {exc}") from None
        model.net.eval()
        model.path = Path(path)
        from perception.pose.calibration import load_calibration

        model.calibration = load_calibration(path)
        return model.to(device)

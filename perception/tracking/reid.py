"""The appearance CNN: a small re-identification network trained by metric learning on simulator crops.

Network (``ReidNet``): input 64 x 32 BGR crop (scaled to [0, 1], mean-centred), four conv-BN-ReLU stages
(``widths`` channels, default 32, 48, 64, 96; max-pool between), global average + max pooling, a linear
layer to D = 64, L2-normalised. The widths are stored in the checkpoint.

Training (``train_reid``, in ``perception.tools.tracking.reid_train``): batches of P identities x K crops drawn
from *one* sequence at a time, so most negatives are team-mates in the same kit; batch-hard triplet loss (margin 0.3) plus a cosine-softmax
identity loss (scale 16, label smoothing 0.1) over the training identities; augmentation (``augment``):
mirror, crop jitter (scale / shift), down-scaling blur, brightness / contrast and small per-channel gains
(no hue change, so skin, hair and shoes stay distinguishable), and partial occlusion by a patch of another
crop of the batch. Validation on held-out *sequences* (other people): rank-1 and mAP against crops of the
same sequence from another camera or at least 20 frames away (``retrieval_scores``).

    enc = CnnEncoder.load(None)          # the shipped perception/tracking/weights/reid.pt
    feats = enc.encode(crops)            # (n, 64) float32, unit length

Training data: ``crops_from_runs`` (detector crops of prepared sequences labelled by the ground-truth
player they are matched to; what the tracker sees) or ``perception.tools.tracking.reid_train.collect_crops`` (ground-truth 2D boxes).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from perception.errors import ConfigError, SensorFileError

__all__ = ["CROP_H", "CROP_W", "WEIGHTS", "DEFAULT_WIDTHS", "EVALUATION_SEEDS", "CnnEncoder", "CropSet",
           "crops_from_runs", "concat_cropsets", "build_net", "save_checkpoint",
           "retrieval_scores", "augment", "check_training_seed"]

CROP_H, CROP_W = 64, 32
WEIGHTS = Path(__file__).parent / "weights" / "reid.pt"
DEFAULT_WIDTHS = (32, 48, 64, 96)
# seeds of the tracking benchmark's held-out sequences: never train on them
EVALUATION_SEEDS = {"basketball-4": range(11, 31), "soccer-8": range(31, 41), "soccer-16": range(31, 41)}


def check_training_seed(rig: str, seed: int, where: str = "seed") -> None:
    """Raise ConfigError when ``seed`` of ``rig`` is one of the tracking benchmark's evaluation seeds."""
    if seed in EVALUATION_SEEDS.get(rig, ()):
        r = EVALUATION_SEEDS[rig]
        raise ConfigError(where, f"{rig} seed {seed} is an evaluation seed of the tracking benchmark "
                                 f"({r.start}-{r.stop - 1}); never train on it")


def build_net(dim: int = 64, widths: tuple[int, ...] = DEFAULT_WIDTHS):
    """The ReidNet (see the module docstring) as a torch module."""
    import torch
    from torch import nn

    if len(widths) != 4:
        raise ConfigError("widths", f"ReidNet has 4 stages, got {len(widths)} widths")

    def stage(cin: int, cout: int) -> nn.Sequential:
        return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))

    w = [int(v) for v in widths]

    class ReidNet(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.body = nn.Sequential(stage(3, w[0]), nn.MaxPool2d(2), stage(w[0], w[1]), nn.MaxPool2d(2),
                                      stage(w[1], w[2]), nn.MaxPool2d(2), stage(w[2], w[3]))
            self.head = nn.Linear(2 * w[3], dim)

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            f = self.body(x)
            f = torch.cat([f.mean(dim=(2, 3)), f.amax(dim=(2, 3))], dim=1)
            return nn.functional.normalize(self.head(f), dim=1)

    return ReidNet()


def _prepare(crops: list[np.ndarray]) -> np.ndarray:
    """(n, 3, H, W) float32 network input of BGR crops."""
    return _as_input(_prepare_u8(crops))


def _prepare_u8(crops: list[np.ndarray]) -> np.ndarray:
    """(n, 3, H, W) uint8 resized BGR crops (the compact storage of a CropSet)."""
    out = np.zeros((len(crops), 3, CROP_H, CROP_W), dtype=np.uint8)
    for i, c in enumerate(crops):
        if c.size == 0:
            continue
        r = cv2.resize(np.ascontiguousarray(c), (CROP_W, CROP_H), interpolation=cv2.INTER_LINEAR)
        out[i] = r.transpose(2, 0, 1)
    return out


def _as_input(images: np.ndarray) -> np.ndarray:
    """Network input (float32, [0, 1] - 0.5) of stored images (uint8 or already float)."""
    if images.dtype == np.uint8:
        return images.astype(np.float32) / 255.0 - 0.5
    return images.astype(np.float32, copy=False)


class CnnEncoder:
    """Appearance features from the trained ReidNet on ``device`` (torch's thread count is the command line's)."""

    def __init__(self, net, dim: int, threads: int = 1, device="cpu"):
        self.device = device
        self.net = net.eval().to(device)
        self.dim = dim
        self.threads = threads  # kept for callers; the thread count is set once by the command line

    @staticmethod
    def load(path: str | Path | None = None, threads: int = 1, device="cpu") -> CnnEncoder:
        """Load a checkpoint (None -> the shipped weights).

        Raises:
            SensorFileError: naming the file when it is missing or not a ReidNet checkpoint.
        """
        import torch

        p = Path(path) if path else WEIGHTS
        if not p.exists():
            raise SensorFileError(p, "no ReidNet checkpoint here; train one with 'courtside train reid'")
        try:
            ckpt = torch.load(p, map_location="cpu", weights_only=True)
            widths = tuple(int(v) for v in ckpt.get("widths", DEFAULT_WIDTHS))
            net = build_net(int(ckpt["dim"]), widths)
            net.load_state_dict(ckpt["state_dict"])
        except (KeyError, RuntimeError, ValueError, TypeError, AttributeError) as exc:
            raise SensorFileError(p, f"not a ReidNet checkpoint: {exc}") from None
        return CnnEncoder(net, int(ckpt["dim"]), threads, device)

    def encode(self, crops: list[np.ndarray]) -> np.ndarray:
        """(n, D) unit-length float32 features of BGR crops."""
        import torch

        if not crops:
            return np.zeros((0, self.dim), dtype=np.float32)
        with torch.inference_mode():
            x = torch.from_numpy(_prepare(crops)).to(self.device)
            return self.net(x).cpu().numpy().astype(np.float32)


@dataclass
class CropSet:
    """Training crops: images (n, 3, H, W) uint8 (or float32 network input), identity labels (n,),
    sequence, frame and camera index."""

    images: np.ndarray
    labels: np.ndarray
    sequence: np.ndarray
    frame: np.ndarray  # (n,) frame index within its sequence
    camera: np.ndarray  # (n,) camera index


def concat_cropsets(sets: list[CropSet]) -> CropSet:
    """One CropSet of several; labels and sequence indices are renumbered so they stay distinct."""
    if not sets:
        z = np.zeros(0, np.int64)
        return CropSet(np.zeros((0, 3, CROP_H, CROP_W), np.uint8), z, z.copy(), z.copy(), z.copy())
    labels, seqs, lab0, seq0 = [], [], 0, 0
    for s in sets:
        labels.append(s.labels + lab0)
        seqs.append(s.sequence + seq0)
        lab0 += int(s.labels.max()) + 1 if len(s.labels) else 0
        seq0 += int(s.sequence.max()) + 1 if len(s.sequence) else 0
    return CropSet(np.concatenate([s.images for s in sets]), np.concatenate(labels), np.concatenate(seqs),
                   np.concatenate([s.frame for s in sets]), np.concatenate([s.camera for s in sets]))


class _CropCollector:
    """Gathers crops with a label per (sequence, player) and builds the CropSet."""

    def __init__(self) -> None:
        self.imgs: list[np.ndarray] = []
        self.rows: list[tuple[int, int, int, int]] = []  # label, sequence, frame, camera
        self.labels: dict[tuple[int, int], int] = {}

    def add(self, crop: np.ndarray, seq: int, player_id: int, frame: int, cam: int) -> None:
        label = self.labels.setdefault((seq, player_id), len(self.labels))
        self.imgs.append(crop)
        self.rows.append((label, seq, frame, cam))

    def build(self) -> CropSet:
        cols = np.array(self.rows, dtype=np.int64).reshape(-1, 4)
        return CropSet(_prepare_u8(self.imgs), cols[:, 0].copy(), cols[:, 1].copy(), cols[:, 2].copy(),
                       cols[:, 3].copy())


def crops_from_runs(runs, every: int = 1, min_height_px: float = 16.0) -> CropSet:
    """Crops of prepared sequences (``perception.tools.tracking.benchmark.SequenceRun``: detector boxes, their
    kept crops and ground truth), labelled with the ground-truth player each detection is matched to
    (BEV distance < 0.5 m, Hungarian); one sequence index per run; every ``every``-th frame."""
    from scipy.optimize import linear_sum_assignment

    out = _CropCollector()
    for si, run in enumerate(runs):
        for fi, (det, gt, crops) in enumerate(zip(run.detections, run.gts, run.crops, strict=True)):
            if fi % every or not crops or len(gt.player_ids) == 0 or len(det) == 0:
                continue
            d = np.hypot(det.boxes[:, None, 0] - gt.boxes[None, :, 0], det.boxes[:, None, 1] - gt.boxes[None, :, 1])
            r, c = linear_sum_assignment(d)
            owner = {int(i): int(gt.player_ids[j]) for i, j in zip(r, c, strict=True) if d[i, j] < 0.5}
            for di, ci, crop in crops:
                if di not in owner or crop.shape[0] < min_height_px:
                    continue
                out.add(crop, si, owner[di], fi, ci)
    return out.build()


def augment(x, gen):
    """Augment a batch of network inputs (B, 3, H, W) in [-0.5, 0.5] (torch; ``gen`` a torch Generator).

    Mirror (p 0.5), crop jitter (scale 0.85-1.1, shift up to 10 % / 8 % of width / height), down-scaling
    blur (p 0.3, to 30-70 % of the size), brightness x 0.75-1.25, contrast x 0.8-1.2, per-channel gain
    x 0.95-1.05 (no hue rotation: skin / hair / shoe colours keep their differences), pixel noise
    (sigma 0.02) and partial occlusion (p 0.5: a patch, 25-55 % of the width and 20-50 % of the height, of
    another crop of the batch pasted at a random place).
    """
    import torch
    from torch.nn import functional as F

    b, _, h, w = x.shape

    def u(lo: float, hi: float, *shape: int):
        return torch.rand(*shape, generator=gen) * (hi - lo) + lo

    flip = torch.rand(b, generator=gen) < 0.5
    x = torch.where(flip[:, None, None, None], torch.flip(x, dims=[3]), x)
    s = u(0.85, 1.1, b)
    theta = torch.zeros(b, 2, 3)
    theta[:, 0, 0] = s
    theta[:, 1, 1] = s * u(0.95, 1.05, b)
    theta[:, 0, 2] = u(-0.2, 0.2, b)  # normalised coordinates: 0.2 = 10 % of the width
    theta[:, 1, 2] = u(-0.16, 0.16, b)
    grid = F.affine_grid(theta, list(x.shape), align_corners=False)
    x = F.grid_sample(x, grid, mode="bilinear", padding_mode="border", align_corners=False)
    blur = torch.nonzero(torch.rand(b, generator=gen) < 0.3).flatten().tolist()
    for i in blur:
        f = float(u(0.3, 0.7, 1))
        small = F.interpolate(x[i:i + 1], size=(max(4, int(h * f)), max(2, int(w * f))), mode="bilinear",
                              align_corners=False)
        x[i:i + 1] = F.interpolate(small, size=(h, w), mode="bilinear", align_corners=False)
    y = x + 0.5
    mean = y.mean(dim=(1, 2, 3), keepdim=True)
    y = (y - mean) * u(0.8, 1.2, b, 1, 1, 1) + mean
    y = y * u(0.75, 1.25, b, 1, 1, 1) * u(0.95, 1.05, b, 3, 1, 1)
    y = y + torch.randn(y.shape, generator=gen) * 0.02
    x = y.clamp(0, 1) - 0.5
    occ = torch.nonzero(torch.rand(b, generator=gen) < 0.5).flatten().tolist()
    for i in occ:
        pw, ph = max(1, int(w * float(u(0.25, 0.55, 1)))), max(1, int(h * float(u(0.2, 0.5, 1))))
        x0, y0 = int(torch.randint(0, w - pw + 1, (1,), generator=gen)), int(torch.randint(0, h - ph + 1, (1,), generator=gen))
        j = (i + 1 + int(torch.randint(0, b - 1, (1,), generator=gen))) % b if b > 1 else i
        sx, sy = int(torch.randint(0, w - pw + 1, (1,), generator=gen)), int(torch.randint(0, h - ph + 1, (1,), generator=gen))
        x[i, :, y0:y0 + ph, x0:x0 + pw] = x[j, :, sy:sy + ph, sx:sx + pw]
    return x


def _histogram_features(data: CropSet, idx: np.ndarray) -> np.ndarray:
    from perception.tracking.appearance import HistogramEncoder

    imgs = data.images[idx]
    if imgs.dtype != np.uint8:
        imgs = ((imgs + 0.5) * 255).clip(0, 255).astype(np.uint8)
    return HistogramEncoder().encode([np.ascontiguousarray(im.transpose(1, 2, 0)) for im in imgs])


def retrieval_scores(emb: np.ndarray, data: CropSet, idx: np.ndarray, min_gap: int = 20) -> dict[str, float]:
    """Re-identification of the crops ``idx`` by their features ``emb``: every crop is a query against the
    crops of the same sequence from another camera or at least ``min_gap`` frames away (team-mates are the
    distractors).

    Returns:
        ``rank1_pct`` (the most similar crop shows the same player) and ``map_pct`` (mean average precision).
    """
    lab, seq, fr, cam = data.labels[idx], data.sequence[idx], data.frame[idx], data.camera[idx]
    hits, aps = [], []
    for s in np.unique(seq):
        sel = np.nonzero(seq == s)[0]
        e, la, f, c = emb[sel], lab[sel], fr[sel], cam[sel]
        for a in range(0, len(sel), 256):
            q = slice(a, a + 256)
            sim = e[q] @ e.T
            near = (c[q, None] == c[None, :]) & (np.abs(f[q, None] - f[None, :]) < min_gap)
            sim[near] = -np.inf
            order = np.argsort(-sim, axis=1)
            valid = np.take_along_axis(np.isfinite(sim), order, axis=1)
            match = (la[order] == la[q, None]) & valid
            ok = valid.any(axis=1)
            hits.append(match[ok, 0])
            npos = match.sum(axis=1)
            prec = np.cumsum(match, axis=1) / np.arange(1, match.shape[1] + 1)
            has = npos > 0
            aps.append((prec * match).sum(axis=1)[has] / npos[has])
    h = np.concatenate(hits) if hits else np.zeros(0)
    ap = np.concatenate(aps) if aps else np.zeros(0)
    return {"rank1_pct": round(100 * float(h.mean()), 2) if len(h) else float("nan"),
            "map_pct": round(100 * float(ap.mean()), 2) if len(ap) else float("nan")}


def save_checkpoint(net, path: str | Path, dim: int, meta: dict, widths: tuple[int, ...] = DEFAULT_WIDTHS) -> int:
    """Write a checkpoint (weights, D, stage widths, ``meta``); returns its size in bytes."""
    import torch

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_suffix(".tmp")
    torch.save({"state_dict": net.state_dict(), "dim": dim, "widths": list(widths), "meta": meta}, tmp)
    tmp.replace(p)
    return p.stat().st_size


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


"""The appearance CNN: a small re-identification network trained by metric learning on simulator crops.

Network (``ReidNet``, ~0.1 M parameters): input 64 x 32 BGR crop (scaled to [0, 1], mean-centred), four
conv-BN-ReLU stages (32, 48, 64, 96 channels, max-pool between), global average + max pooling, a linear
layer to D = 64, L2-normalised. Trained with the batch-hard triplet loss (margin 0.3) on batches of P
identities x K crops drawn from *one* sequence at a time, so most negatives are teammates in the same kit.

    enc = CnnEncoder.load(None)          # the shipped perception/tracking/weights/reid.pt
    feats = enc.encode(crops)            # (n, 64) float32, unit length

Training data (``collect_crops``): simulator sequences (``perception.sim``), ground-truth 2D boxes of
players whose view is at least 60 % visible and at least 16 px tall.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from perception.errors import SensorFileError

__all__ = ["CROP_H", "CROP_W", "WEIGHTS", "CnnEncoder", "CropSet", "collect_crops", "crops_from_runs", "train_reid",
           "build_net"]

CROP_H, CROP_W = 64, 32
WEIGHTS = Path(__file__).parent / "weights" / "reid.pt"


def build_net(dim: int = 64):
    """The ReidNet (see the module docstring) as a torch module."""
    import torch
    from torch import nn

    def stage(cin: int, cout: int) -> nn.Sequential:
        return nn.Sequential(nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True))

    class ReidNet(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.body = nn.Sequential(stage(3, 32), nn.MaxPool2d(2), stage(32, 48), nn.MaxPool2d(2),
                                      stage(48, 64), nn.MaxPool2d(2), stage(64, 96))
            self.head = nn.Linear(192, dim)

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            f = self.body(x)
            f = torch.cat([f.mean(dim=(2, 3)), f.amax(dim=(2, 3))], dim=1)
            return nn.functional.normalize(self.head(f), dim=1)

    return ReidNet()


def _prepare(crops: list[np.ndarray]) -> np.ndarray:
    """(n, 3, H, W) float32 network input of BGR crops."""
    out = np.zeros((len(crops), 3, CROP_H, CROP_W), dtype=np.float32)
    for i, c in enumerate(crops):
        if c.size == 0:
            continue
        r = cv2.resize(np.ascontiguousarray(c), (CROP_W, CROP_H), interpolation=cv2.INTER_LINEAR)
        out[i] = r.transpose(2, 0, 1).astype(np.float32) / 255.0 - 0.5
    return out


class CnnEncoder:
    """Appearance features from the trained ReidNet (CPU, at most ``threads`` torch threads)."""

    def __init__(self, net, dim: int, threads: int = 1):
        self.net = net.eval()
        self.dim = dim
        self.threads = threads

    @staticmethod
    def load(path: str | Path | None = None, threads: int = 1) -> CnnEncoder:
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
            net = build_net(int(ckpt["dim"]))
            net.load_state_dict(ckpt["state_dict"])
        except (KeyError, RuntimeError, ValueError) as exc:
            raise SensorFileError(p, f"not a ReidNet checkpoint: {exc}") from None
        return CnnEncoder(net, int(ckpt["dim"]), threads)

    def encode(self, crops: list[np.ndarray]) -> np.ndarray:
        import torch

        if not crops:
            return np.zeros((0, self.dim), dtype=np.float32)
        prev = torch.get_num_threads()
        torch.set_num_threads(self.threads)
        try:
            with torch.inference_mode():
                return self.net(torch.from_numpy(_prepare(crops))).numpy().astype(np.float32)
        finally:
            torch.set_num_threads(prev)


@dataclass
class CropSet:
    """Training crops: images (n, 3, H, W) float32, identity labels (n,), sequence, frame and camera index."""

    images: np.ndarray
    labels: np.ndarray
    sequence: np.ndarray
    frame: np.ndarray  # (n,) frame index within its sequence
    camera: np.ndarray  # (n,) camera index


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
        return CropSet(_prepare(self.imgs), cols[:, 0].copy(), cols[:, 1].copy(), cols[:, 2].copy(),
                       cols[:, 3].copy())


def collect_crops(specs: list[dict], min_visible: float = 0.6, min_height_px: float = 16.0,
                  every: int = 2, progress=None) -> CropSet:
    """Crops of every player in simulator sequences.

    Args:
        specs: SimConfig keyword dicts, one per sequence (e.g. ``{"rig": "basketball-4", "seed": 100}``).
        min_visible: smallest visible fraction of a view to use it.
        min_height_px: smallest 2D box height.
        every: use every n-th frame.

    Returns:
        CropSet with a label per (sequence, player).
    """
    from perception.sim import SimConfig, Simulator
    from perception.tracking.appearance import crops_of

    out = _CropCollector()
    for si, spec in enumerate(specs):
        sim = Simulator(SimConfig(**{"pose2d": False, "render_images": True, **spec}))
        for fi, (frame, gt) in enumerate(sim.frames()):
            if fi % every:
                continue
            for ci, (cid, img) in enumerate(sorted(frame.images.items())):
                b2 = gt.boxes2d.get(cid)
                vis = gt.visibility.get(cid)
                if b2 is None or vis is None:
                    continue
                ok = (np.asarray(vis) >= min_visible) & ((b2[:, 3] - b2[:, 1]) >= min_height_px)
                rows = np.nonzero(ok)[0]
                for r, crop in zip(rows, crops_of(img, b2[rows]), strict=True):
                    out.add(crop, si, int(gt.player_ids[r]), fi, ci)
        if progress:
            progress(f"sequence {si + 1}/{len(specs)}: {len(out.imgs)} crops, {len(out.labels)} identities")
    return out.build()


def crops_from_runs(runs, every: int = 1, min_height_px: float = 16.0) -> CropSet:
    """Crops of prepared sequences (``perception.tracking.benchmark.SequenceRun``: detector boxes, their
    kept crops and ground truth), labelled with the ground-truth player each detection is matched to
    (BEV distance < 0.5 m, Hungarian); one sequence index per run."""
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


def _batch_hard_triplet(emb, labels, margin: float):
    import torch

    d = torch.cdist(emb, emb)
    same = labels[:, None] == labels[None, :]
    hardest_pos = torch.where(same, d, torch.zeros_like(d)).amax(dim=1)
    hardest_neg = torch.where(same, torch.full_like(d, 1e6), d).amin(dim=1)
    return torch.relu(hardest_pos - hardest_neg + margin).mean()


def _retrieval_accuracy(net, data: CropSet, idx: np.ndarray, min_gap: int = 20) -> float:
    """Rank-1 re-identification: share of crops whose most similar crop of the same sequence, from another
    camera or at least ``min_gap`` frames away, shows the same player (teammates are the distractors)."""
    import torch

    with torch.inference_mode():
        emb = net.eval()(torch.from_numpy(data.images[idx])).numpy()
    return _rank1(emb, data, idx, min_gap)


def _histogram_rank1(data: CropSet, idx: np.ndarray, min_gap: int = 20) -> float:
    """The same rank-1 measure for the colour-histogram encoder (the no-weights baseline)."""
    from perception.tracking.appearance import HistogramEncoder

    crops = [((data.images[i].transpose(1, 2, 0) + 0.5) * 255).clip(0, 255).astype(np.uint8) for i in idx]
    return _rank1(HistogramEncoder().encode(crops), data, idx, min_gap)


def _rank1(emb: np.ndarray, data: CropSet, idx: np.ndarray, min_gap: int) -> float:
    """Rank-1 (as in ``_retrieval_accuracy``) of the embeddings ``emb`` of the crops ``idx``."""
    lab, seq, fr, cam = data.labels[idx], data.sequence[idx], data.frame[idx], data.camera[idx]
    sim = emb @ emb.T
    near = (cam[:, None] == cam[None, :]) & (np.abs(fr[:, None] - fr[None, :]) < min_gap)
    sim[near | (seq[:, None] != seq[None, :])] = -np.inf
    ok = np.isfinite(sim).any(axis=1)
    return float(np.mean(lab[np.argmax(sim[ok], axis=1)] == lab[ok])) if ok.any() else float("nan")


def train_reid(data: CropSet, epochs: int = 8, p_ids: int = 8, k_crops: int = 4, lr: float = 2e-3,
               margin: float = 0.3, dim: int = 64, seed: int = 0, threads: int = 2, progress=None):
    """Train a ReidNet with the batch-hard triplet loss; returns (net, stats dict)."""
    import torch

    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    rng = np.random.default_rng(seed)
    n = len(data.labels)
    last = int(data.sequence.max())
    if last > 0:
        train_mask = data.sequence != last  # hold out the last sequence
    else:  # one sequence: hold out its last fifth (in time)
        train_mask = data.frame < np.quantile(data.frame, 0.8)
    val = np.nonzero(~train_mask)[0]
    net = build_net(dim)
    opt = torch.optim.Adam(net.parameters(), lr=lr, weight_decay=1e-4)
    by_seq: dict[int, dict[int, np.ndarray]] = {}
    for s in np.unique(data.sequence):
        sel = np.nonzero(train_mask & (data.sequence == s))[0]
        groups = {int(lab): sel[data.labels[sel] == lab] for lab in np.unique(data.labels[sel])}
        groups = {lab: ix for lab, ix in groups.items() if len(ix) >= 2}
        if len(groups) >= 2:
            by_seq[int(s)] = groups
    steps = max(1, int(train_mask.sum()) // (p_ids * k_crops))
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=epochs * steps)
    stats = {"crops": int(n), "identities": int(len(np.unique(data.labels))), "epochs": epochs,
             "val_crops": int(len(val)), "val_rank1_histogram_pct": round(100 * _histogram_rank1(data, val), 2)}
    t0 = time.perf_counter()
    for ep in range(epochs):
        net.train()
        total = 0.0
        for _ in range(steps):
            s = int(rng.choice(list(by_seq)))
            labs = list(by_seq[s])
            chosen = rng.choice(labs, size=min(p_ids, len(labs)), replace=False)
            idx = np.concatenate([rng.choice(by_seq[s][int(lab)], size=k_crops, replace=len(by_seq[s][int(lab)]) < k_crops)
                                  for lab in chosen])
            x = torch.from_numpy(data.images[idx])
            if rng.random() < 0.5:
                x = torch.flip(x, dims=[3])  # mirror: the same player seen from the other side
            x = x * float(rng.uniform(0.8, 1.2)) + float(rng.uniform(-0.1, 0.1))  # lighting
            loss = _batch_hard_triplet(net(x), torch.from_numpy(data.labels[idx]), margin)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach())
        acc = _retrieval_accuracy(net, data, val)
        if progress:
            progress(f"epoch {ep + 1}/{epochs}: loss {total / steps:.3f}, val rank-1 {100 * acc:.1f} % "
                     f"({time.perf_counter() - t0:.0f} s)")
    stats["val_rank1_pct"] = round(100 * _retrieval_accuracy(net, data, val), 2)
    stats["train_s"] = round(time.perf_counter() - t0, 1)
    return net.eval(), stats


def save_checkpoint(net, path: str | Path, dim: int, meta: dict) -> int:
    """Write a checkpoint; returns its size in bytes."""
    import torch

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": net.state_dict(), "dim": dim, "meta": meta}, p)
    return p.stat().st_size


def _progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)

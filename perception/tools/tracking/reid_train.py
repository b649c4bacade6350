"""Training of the appearance CNN (``perception.tracking.reid`` has the network, the encoder and the crops).

``train_reid`` runs the phases: hold out the validation crops (``_validation``), group the training crops by
sequence and identity (``_identity_groups``), build the network, classifier and optimiser (``_Trainer``),
resume from a saved state when there is one, train epoch by epoch (``_Trainer.epoch``: P identities x K crops
of one sequence per batch, batch-hard triplet loss plus a cosine-softmax identity loss) with validation and
a saved state after each, and report the final retrieval scores (``_final_stats``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from perception.errors import ConfigError
from perception.tracking.reid import (
    DEFAULT_WIDTHS,
    CropSet,
    _as_input,
    _CropCollector,
    _histogram_features,
    augment,
    build_net,
    retrieval_scores,
)

__all__ = ["train_reid", "collect_crops"]


def _batch_hard_triplet(emb, labels, margin: float):
    import torch

    d = torch.cdist(emb, emb)
    same = labels[:, None] == labels[None, :]
    hardest_pos = torch.where(same, d, torch.zeros_like(d)).amax(dim=1)
    hardest_neg = torch.where(same, torch.full_like(d, 1e6), d).amin(dim=1)
    return torch.relu(hardest_pos - hardest_neg + margin).mean()


def _embed(net, data: CropSet, idx: np.ndarray, chunk: int = 512) -> np.ndarray:
    import torch

    out = []
    with torch.inference_mode():
        net.eval()
        for a in range(0, len(idx), chunk):
            out.append(net(torch.from_numpy(_as_input(data.images[idx[a:a + chunk]]))).numpy())
    return np.concatenate(out) if out else np.zeros((0, 1), np.float32)


def _val_report(emb: np.ndarray, data: CropSet, val: np.ndarray, hist: np.ndarray | None) -> dict[str, float]:
    """CNN (embeddings ``emb`` of the crops ``val``), and CNN ++ histogram (each unit length, equal weight),
    retrieval scores on ``val``."""
    out = {f"cnn_{k}": v for k, v in retrieval_scores(emb, data, val).items()}
    if hist is not None:
        comb = np.concatenate([emb, hist], axis=1) / np.sqrt(2.0)
        out.update({f"combined_{k}": v for k, v in retrieval_scores(comb, data, val).items()})
    return out


def _subsample(idx: np.ndarray, cap: int, rng: np.random.Generator) -> np.ndarray:
    return np.sort(rng.choice(idx, size=cap, replace=False)) if len(idx) > cap else idx


def _validation(data: CropSet, val_mask: np.ndarray | None, val_cap: int) -> tuple[np.ndarray, np.ndarray]:
    """(train mask (n,), validation crop indices): ``val_mask`` or the last sequence (with one sequence its
    last fifth in time), at most ``val_cap`` crops per sequence (random, fixed)."""
    if val_mask is None:
        last = int(data.sequence.max())
        if last > 0:
            val_mask = data.sequence == last
        else:
            val_mask = data.frame >= np.quantile(data.frame, 0.8)
    train_mask = ~np.asarray(val_mask, dtype=bool)
    val_all = np.nonzero(~train_mask)[0]
    vrng = np.random.default_rng(1234)
    val = np.concatenate([_subsample(val_all[data.sequence[val_all] == s], val_cap, vrng)
                          for s in np.unique(data.sequence[val_all])]) if len(val_all) else val_all
    return train_mask, val


def _identity_groups(data: CropSet, train_mask: np.ndarray) -> dict[int, dict[int, np.ndarray]]:
    """Training crops per sequence and identity (identities with two or more crops; sequences with two or
    more such identities).

    Raises:
        ConfigError: no sequence qualifies.
    """
    by_seq: dict[int, dict[int, np.ndarray]] = {}
    for s in np.unique(data.sequence):
        sel = np.nonzero(train_mask & (data.sequence == s))[0]
        groups = {int(lab): sel[data.labels[sel] == lab] for lab in np.unique(data.labels[sel])}
        groups = {lab: ix for lab, ix in groups.items() if len(ix) >= 2}
        if len(groups) >= 2:
            by_seq[int(s)] = groups
    if not by_seq:
        raise ConfigError("train reid", "no training sequence with two or more identities")
    return by_seq


@dataclass
class _Trainer:
    """The network, the identity classifier, the optimiser and the random streams of one training run."""

    data: CropSet
    by_seq: dict[int, dict[int, np.ndarray]]
    label_index: np.ndarray  # label -> classifier row
    net: object
    classifier: object
    opt: object
    sched: object
    rng: np.random.Generator
    gen: object  # torch.Generator
    p_ids: int
    k_crops: int
    margin: float
    id_loss: float
    use_augment: bool
    seq_keys: list[int] = field(default_factory=list)

    def batch(self):
        """One batch: P identities x K crops of one random sequence, augmented; (input, crop indices)."""
        import torch

        rng, by_seq = self.rng, self.by_seq
        s = self.seq_keys[int(rng.integers(len(self.seq_keys)))]
        labs = list(by_seq[s])
        chosen = rng.choice(labs, size=min(self.p_ids, len(labs)), replace=False)
        idx = np.concatenate([rng.choice(by_seq[s][int(lab)], size=self.k_crops,
                                         replace=len(by_seq[s][int(lab)]) < self.k_crops) for lab in chosen])
        x = torch.from_numpy(_as_input(self.data.images[idx]))
        if self.use_augment:
            x = augment(x, self.gen)
        else:
            if rng.random() < 0.5:
                x = torch.flip(x, dims=[3])  # mirror: the same player seen from the other side
            x = x * float(rng.uniform(0.8, 1.2)) + float(rng.uniform(-0.1, 0.1))  # lighting
        return x, idx

    def step(self) -> float:
        """One optimiser step; its loss."""
        import torch
        from torch.nn import functional as F

        x, idx = self.batch()
        emb = self.net(x)
        labels = self.data.labels[idx]
        loss = _batch_hard_triplet(emb, torch.from_numpy(labels), self.margin)
        if self.id_loss > 0:
            logits = 16.0 * emb @ F.normalize(self.classifier.weight, dim=1).T
            loss = loss + self.id_loss * F.cross_entropy(logits, torch.from_numpy(self.label_index[labels]),
                                                         label_smoothing=0.1)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.sched.step()
        return float(loss.detach())

    def epoch(self, ep: int, steps: int, t0: float, progress) -> float:
        """``steps`` optimiser steps; the mean loss."""
        self.net.train()
        total = 0.0
        for it in range(steps):
            total += self.step()
            if progress and (it + 1) % max(1, steps // 5) == 0 and it + 1 < steps:
                progress(f"  epoch {ep + 1} step {it + 1}/{steps}: loss {total / (it + 1):.3f} "
                         f"({time.perf_counter() - t0:.0f} s)")
        return total / steps

    def state(self, settings: list, epoch: int, history: list, elapsed: float) -> dict:
        return {"settings": settings, "net": self.net.state_dict(), "classifier": self.classifier.state_dict(),
                "opt": self.opt.state_dict(), "sched": self.sched.state_dict(), "rng": self.rng.bit_generator.state,
                "gen": self.gen.get_state(), "epoch": epoch, "history": history, "elapsed": elapsed}

    def resume(self, st: dict) -> tuple[int, list, float]:
        """Load a saved state; (epochs done, history, seconds spent)."""
        self.net.load_state_dict(st["net"])
        self.classifier.load_state_dict(st["classifier"])
        self.opt.load_state_dict(st["opt"])
        self.sched.load_state_dict(st["sched"])
        self.rng.bit_generator.state = st["rng"]
        self.gen.set_state(st["gen"])
        return int(st["epoch"]), list(st["history"]), float(st["elapsed"])


def _make_trainer(data: CropSet, train_mask: np.ndarray, by_seq: dict, total_steps: int, *, dim: int,
                  widths: tuple[int, ...], lr: float, seed: int, p_ids: int, k_crops: int, margin: float,
                  id_loss: float, use_augment: bool) -> _Trainer:
    import torch

    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(seed)
    net = build_net(dim, widths)
    train_labels = np.unique(data.labels[train_mask])
    label_index = np.full(int(data.labels.max()) + 1 if len(data.labels) else 1, -1, dtype=np.int64)
    label_index[train_labels] = np.arange(len(train_labels))
    classifier = torch.nn.Linear(dim, max(len(train_labels), 1), bias=False)
    params = list(net.parameters()) + (list(classifier.parameters()) if id_loss > 0 else [])
    opt = torch.optim.Adam(params, lr=lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=total_steps)
    return _Trainer(data, by_seq, label_index, net, classifier, opt, sched, rng, gen, p_ids, k_crops, margin,
                    id_loss, use_augment, sorted(by_seq))


def _final_stats(net, data: CropSet, val: np.ndarray, hist: np.ndarray | None, stats: dict) -> None:
    """The final validation scores, over all and per validation sequence, into ``stats``."""
    emb = _embed(net, data, val) if len(val) else None
    final = _val_report(emb, data, val, hist) if len(val) else {}
    stats.update({f"val_{k}": v for k, v in final.items()})
    per_seq = {}
    for s in np.unique(data.sequence[val]) if len(val) else []:
        sel = data.sequence[val] == s  # the retrieval is within a sequence: slices of the whole are exact
        sub, h = val[sel], hist[sel]
        per_seq[int(s)] = {**_val_report(emb[sel], data, sub, h),
                           **{f"histogram_{k}": v for k, v in retrieval_scores(h, data, sub).items()}}
    stats["val_per_sequence"] = per_seq
    stats["val_rank1_pct"] = final.get("cnn_rank1_pct", float("nan"))


def _start_stats(data: CropSet, train_mask: np.ndarray, val: np.ndarray, hist: np.ndarray | None, epochs: int,
                 steps: int, widths: tuple[int, ...]) -> dict:
    stats: dict = {"crops": int(len(data.labels)), "identities": int(len(np.unique(data.labels))),
                   "train_identities": int(len(np.unique(data.labels[train_mask]))), "epochs": epochs,
                   "steps_per_epoch": steps, "val_crops": int(len(val)), "widths": list(widths)}
    if hist is not None:
        stats.update({f"val_histogram_{k}": v for k, v in retrieval_scores(hist, data, val).items()})
        stats["val_rank1_histogram_pct"] = stats["val_histogram_rank1_pct"]
    return stats


def _resume(tr: _Trainer, sp: Path, settings: list, epochs: int, progress) -> tuple[int, list, float]:
    """Resume from the state at ``sp``.

    Raises:
        ConfigError: it was written for other data or settings.
    """
    import torch

    st = torch.load(sp, map_location="cpu", weights_only=False)
    if st.get("settings") != settings:
        raise ConfigError("resume", f"{sp} was written for other data or settings; delete it to start over")
    start, history, elapsed = tr.resume(st)
    if progress:
        progress(f"resumed from {sp} after epoch {start}/{epochs}")
    return start, history, elapsed


def _save(sp: Path, state: dict) -> None:
    import torch

    sp.parent.mkdir(parents=True, exist_ok=True)
    tmp = sp.with_suffix(".tmp")
    torch.save(state, tmp)
    tmp.replace(sp)


def train_reid(data: CropSet, epochs: int = 8, p_ids: int = 8, k_crops: int = 4, lr: float = 2e-3,
               margin: float = 0.3, dim: int = 64, seed: int = 0, threads: int = 2, progress=None,
               val_mask: np.ndarray | None = None, widths: tuple[int, ...] = DEFAULT_WIDTHS,
               steps_per_epoch: int | None = None, id_loss: float = 1.0, use_augment: bool = False,
               val_cap: int = 3000, state_path: str | Path | None = None,
               on_epoch: Callable | None = None):
    """Train a ReidNet; returns (net, stats dict).

    Args:
        data: the crops.
        epochs, steps_per_epoch: training length (default steps: training crops / (P x K)).
        p_ids, k_crops: P identities x K crops per batch, all from one sequence.
        val_mask: (n,) bool crops to validate on (None: the last sequence; with one sequence its last
            fifth in time).
        widths: the four stage widths.
        id_loss: weight of the cosine-softmax identity loss (0: triplet only).
        use_augment: apply ``augment`` to every batch (else mirror + lighting only).
        val_cap: at most this many validation crops per sequence (random, fixed).
        state_path: write the training state here after every epoch and resume from it when it exists
            (same data and settings).
        on_epoch: called as ``on_epoch(net, epoch, report)`` after every epoch.

    Raises:
        ConfigError: when there is nothing to train on or the resume state does not fit.
    """
    import torch

    torch.manual_seed(seed)  # the thread count (``threads``) is set by the caller's command line
    train_mask, val = _validation(data, val_mask, val_cap)
    by_seq = _identity_groups(data, train_mask)
    steps = steps_per_epoch or max(1, int(train_mask.sum()) // (p_ids * k_crops))
    tr = _make_trainer(data, train_mask, by_seq, epochs * steps, dim=dim, widths=widths, lr=lr, seed=seed,
                       p_ids=p_ids, k_crops=k_crops, margin=margin, id_loss=id_loss, use_augment=use_augment)
    hist = _histogram_features(data, val) if len(val) else None
    stats = _start_stats(data, train_mask, val, hist, epochs, steps, widths)
    start, history, elapsed = 0, [], 0.0
    settings = [len(data.labels), epochs, steps, p_ids, k_crops, lr, dim, list(widths), seed, id_loss, use_augment]
    sp = Path(state_path) if state_path else None
    if sp is not None and sp.exists():
        start, history, elapsed = _resume(tr, sp, settings, epochs, progress)
    t0 = time.perf_counter() - elapsed
    for ep in range(start, epochs):
        loss = tr.epoch(ep, steps, t0, progress)
        rep = _val_report(_embed(tr.net, data, val), data, val, hist) if len(val) else {}
        history.append({"epoch": ep + 1, "loss": round(loss, 4), **rep, "s": round(time.perf_counter() - t0, 1)})
        if progress:
            progress(f"epoch {ep + 1}/{epochs}: loss {loss:.3f}, val " +
                     ", ".join(f"{k} {v}" for k, v in rep.items()) + f" ({time.perf_counter() - t0:.0f} s)")
        if on_epoch is not None:
            on_epoch(tr.net, ep + 1, history[-1])
        if sp is not None:
            _save(sp, tr.state(settings, ep + 1, history, time.perf_counter() - t0))
    _final_stats(tr.net, data, val, hist, stats)
    stats["history"] = history
    stats["train_s"] = round(time.perf_counter() - t0, 1)
    return tr.net.eval(), stats


def collect_crops(specs: list[dict], min_visible: float = 0.6, min_height_px: float = 16.0,
                  every: int = 2, progress=None) -> CropSet:
    """Crops of every player in simulator sequences (ground-truth 2D boxes).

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

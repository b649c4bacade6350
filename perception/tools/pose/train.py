"""``courtside train pose``: supervised training and unsupervised adaptation of PointVoxel.

    courtside train pose --data DIR [DIR ...] --val DIR --out CKPT [--variant full|fast] [--input both]
    courtside train pose --mode unsup --init SOURCE.pt --data TARGET_DIR --out ADAPTED.pt

``sup``: L1 (mm) to the ground-truth joints. ``unsup`` (no 3D labels are read):
``L = w2d * L2D + w3d * 1[H < lambda] * L3D + wprior * Lprior`` (`perception.pose.losses`), where a
sample's prediction with max-joint entropy H < lambda becomes its pseudo 3D label the next time it is
drawn (the paper's form; flags change how the terms are computed: ``--l2d-robust``, ``--w2d``, ``--teacher
ema``, ``--adabn``, see ``perception.pose.config.UnsupConfig`` and docs/pose.md). ``--view-dropout`` /
``--joint-dropout`` / ``--min-views`` / ``--keypoint-noise`` / ``--keypoint-outliers`` / ``--limb-swap`` augment
the (student's) 2D input and ``--point-noise`` its LiDAR points, in both modes (`perception.pose.augmentation`).
Training stops after ``--epochs`` or ``--minutes``, whichever comes first. Learning rate
(``--schedule``): ``step`` drops it to 30 % for the last 30 % of the run; ``cosine`` decays it from ``--lr``
to 2 % of it along a half cosine; the run's progress is the larger of its time and epoch fractions. Every ``--save-every`` steps (and at the end) it writes CKPT
(weights + config, small) and ``CKPT.resume`` (optimiser state, pseudo labels); running the same command
again resumes from ``CKPT.resume`` (``--fresh`` starts over). Validation (``--val``, with ground truth) is
reported per epoch, never used to pick weights. ``--consistency`` passes the training and validation
samples' 2D poses through the pose stage's multi-view consistency check (``pose.consistency``,
`perception.pose.pose2d_consistency`) once after loading, so the net trains on the 2D it is given at run time.

Supervised training may mix sequences of different rig layouts (e.g. ``courtside simulate --rig random:SEED``
next to ``basketball-4``): the samples are grouped by camera layout and every batch is drawn from one layout
(an epoch = every layout's batches in a shuffled order). Unsupervised adaptation takes one layout.
Validation on several directories reports each directory and the sample-weighted mean.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

from perception.errors import ConfigError
from perception.pose.augmentation import PoseAugmentation
from perception.pose.backprojection import CameraTensors
from perception.pose.bonefit import fit_sequence
from perception.pose.config import PRIOR_PRESETS, NetConfig, PoseConfig, PriorConfig, UnsupConfig
from perception.pose.losses import l1_loss, prior_loss, reprojection_loss
from perception.pose.model import PoseModel, build_inputs
from perception.pose.nets import soft_argmax, with_point_features
from perception.pose.pose2d_consistency import make_consistent
from perception.pose.samples import SampleSet, group_by_rig, load_samples
from perception.progress import progress
from perception.tools.pose.train_args import add_arguments
from perception.tools.pose.train_weights import check_weights, weighted

__all__ = ["add_arguments", "run", "train", "evaluate_mpjpe", "learning_rate", "adapt_batchnorm", "resume_path"]


def _net_config(args: argparse.Namespace) -> NetConfig:
    base = NetConfig(variant=args.variant, mode=args.input)
    if args.variant == "fast":
        base.channels = (8, 8, 16, 24)
    base.resolution = 24
    if args.resolution is not None:
        base.resolution = args.resolution
    if args.channels is not None:
        base.channels = tuple(args.channels)
    if args.fusion_channels is not None:
        base.fusion_channels = args.fusion_channels
    if args.beta is not None:
        base.beta = args.beta
    if args.sigma is not None:
        base.sigma_m = args.sigma
    if args.point_features is not None:
        base.point_features = args.point_features
    base.validate("--")
    return base


def resume_path(out: str | Path) -> Path:
    """``CKPT.resume`` next to a checkpoint path."""
    out = Path(out)
    return out.with_name(out.name + ".resume")


def learning_rate(lr: float, progress: float, schedule: str) -> float:
    """The learning rate at ``progress`` in [0, 1] of a run.

    Args:
        lr: the peak rate.
        progress: fraction of the run done (time or epochs, the larger).
        schedule: ``step`` (30 % after 70 % of the run) or ``cosine`` (half cosine down to 2 %).

    Raises:
        ConfigError: unknown schedule.
    """
    p = min(max(progress, 0.0), 1.0)
    if schedule == "step":
        return lr * (0.3 if p > 0.7 else 1.0)
    if schedule == "cosine":
        return lr * (0.02 + 0.98 * 0.5 * (1.0 + float(np.cos(np.pi * p))))
    raise ConfigError("--schedule", f"must be step or cosine, got '{schedule}'")


def _batch_plan(sizes: list[int], bs: int, rng: np.random.Generator) -> list[tuple[int, np.ndarray]]:
    """One epoch of batches over several sample groups: (group, indices) pairs, each batch within one group,
    the groups' batches shuffled together (a group's remainder smaller than ``bs`` is left out)."""
    plan = []
    for g, n in enumerate(sizes):
        order = rng.permutation(n)
        plan += [(g, order[i: i + bs]) for i in range(0, n - bs + 1, bs)]
    return [plan[i] for i in rng.permutation(len(plan))]


def evaluate_mpjpe(model: PoseModel, samples: SampleSet, batch_size: int = 16) -> float:
    """Mean per-joint position error (mm) of a model on samples with ground truth."""
    cams = CameraTensors(samples.rig.cameras)
    pts = [samples.player_points(i) for i in range(len(samples))]
    pred, _ = model.predict(pts, samples.centres, samples.pose2d, cams, batch_size)
    return float(np.mean(np.linalg.norm(pred - samples.joints, axis=-1)) * 1000.0)


def _ema_update(teacher: torch.nn.Module, student: torch.nn.Module, decay: float) -> None:
    """``teacher = decay * teacher + (1 - decay) * student`` for parameters; buffers (BN statistics) copied."""
    with torch.no_grad():
        for t, s in zip(teacher.parameters(), student.parameters(), strict=True):
            t.mul_(decay).add_(s.detach(), alpha=1.0 - decay)
        for t, s in zip(teacher.buffers(), student.buffers(), strict=True):
            t.copy_(s)


def adapt_batchnorm(model: PoseModel, samples: SampleSet, batch_size: int = 16) -> int:
    """AdaBN: replace every BatchNorm layer's running statistics by those of ``samples`` (no labels used).

    Returns:
        The number of BatchNorm layers re-estimated.
    """
    bns = [m for m in model.net.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    saved = [m.momentum for m in bns]
    for m in bns:
        m.reset_running_stats()
        m.momentum = None  # cumulative average over the batches
    cams = CameraTensors(samples.rig.cameras)
    model.net.train()
    with torch.no_grad():
        for s in range(0, len(samples), batch_size):
            ii = np.arange(s, min(len(samples), s + batch_size))
            occ, heat = build_inputs([samples.player_points(i) for i in ii], samples.centres[ii], samples.pose2d[ii],
                                     cams, model.cfg)
            model.net(occ, heat)
    for m, mom in zip(bns, saved, strict=True):
        m.momentum = mom
    return len(bns)


def tta_labels(model: PoseModel, data: SampleSet, cams: CameraTensors, entropy_lambda: float,
               pseudo: np.ndarray, pseudo_ok: np.ndarray, tta: str = "d4", batch_size: int = 16,
               bone_fit: bool = False) -> float:
    """Pseudo 3D labels of every sample from the model's test-time-augmented prediction (eval mode), kept
    where the averaged max-joint entropy is below ``entropy_lambda``; with ``bone_fit`` each label is
    fitted to its player's median bone lengths so far (`perception.pose.bonefit`, frame order). Returns the
    labelled fraction."""
    pts = [data.player_points(i) for i in range(len(data))]
    joints, ent = model.predict(pts, data.centres, data.pose2d, cams, batch_size, tta)
    if bone_fit:
        pc = PoseConfig()
        conf = model.confidence(ent)
        joints = fit_sequence(joints, conf, model.mobility(conf), data.player_keys(), data.frame_ids,
                              pc.bone_fit_min_frames, pc.bone_fit_iters)
    ok = ent.max(axis=1) < entropy_lambda
    pseudo[:] = joints.astype(np.float32)
    pseudo_ok[:] = ok
    model.net.train()
    return float(ok.mean())


def _unsup_loss(joints: torch.Tensor, ent: torch.Tensor, idx: np.ndarray, data: SampleSet, cams: CameraTensors,
                ucfg: UnsupConfig, prior: PriorConfig, pseudo: np.ndarray, pseudo_ok: np.ndarray,
                teacher: torch.nn.Module | None, pts: list, centres: np.ndarray, model: PoseModel,
                inputs: tuple[torch.Tensor, torch.Tensor], augmented: bool, gated: float) -> tuple[torch.Tensor, float]:
    """``w2d L2D + w3d 1[H < lambda] L3D + wprior Lprior`` of one batch (updates the pseudo labels in place).

    ``teacher`` None: the paper's pseudo labels (a sample's own prediction with H < lambda, used the next
    time it is drawn). An EMA teacher: its prediction on the un-augmented input, gated by its own entropy,
    is the label of this very step. The robust L2D forms judge residuals against the teacher's prediction
    (or the student's own, detached).
    """
    pose2d = torch.as_tensor(data.pose2d[idx])
    ref = joints.detach()
    if teacher is not None:
        with torch.no_grad():
            # the teacher sees every view (the student's input may have dropped some)
            occ, heat = build_inputs(pts, centres, data.pose2d[idx], cams, model.cfg) if augmented else inputs
            rel, t_ent = soft_argmax(teacher(occ, heat), model.cfg.cube_m, model.cfg.beta)
            ref = rel + torch.as_tensor(centres, dtype=torch.float32)[:, None, :]
    loss = ucfg.w2d * reprojection_loss(joints, pose2d, cams, ucfg.l2d_robust, ucfg.l2d_delta, ref,
                                        ucfg.l2d_view_delta)
    if ucfg.use_entropy:
        if teacher is not None:
            ok = t_ent.max(dim=1).values.numpy() < ucfg.entropy_lambda
            pseudo[idx[ok]] = ref.numpy()[ok]
            pseudo_ok[idx[ok]] = True
            w = torch.as_tensor(ok, dtype=torch.float32)
            if w.sum() > 0:
                loss = loss + ucfg.w3d * l1_loss(joints, ref, w)
        else:
            w = torch.as_tensor(pseudo_ok[idx], dtype=torch.float32)
            if w.sum() > 0:
                loss = loss + ucfg.w3d * l1_loss(joints, torch.as_tensor(pseudo[idx]), w)
            if ucfg.teacher == "last":  # "tta": the labels were made once before training (tta_labels)
                h = ent.detach().max(dim=1).values.numpy()
                ok = h < ucfg.entropy_lambda
                pseudo[idx[ok]] = joints.detach().numpy()[ok]
                pseudo_ok[idx[ok]] = True
        gated = float(pseudo_ok.mean())
    if ucfg.use_prior:
        scale = 1.0 if ucfg.prior_units == "mm" else 1e-3
        loss = loss + ucfg.wprior * scale * prior_loss(joints, prior)
    return loss, gated


def train(args: argparse.Namespace) -> dict:
    """Run one training job (see the module docstring); returns the summary."""
    if not 1 <= args.threads <= 2:
        raise ConfigError("--threads", f"must be 1 or 2 on this shared machine, got {args.threads}")
    if args.entropy_lambda is not None and not args.entropy_lambda > 0:
        raise ConfigError("--entropy-lambda", f"must be > 0, got {args.entropy_lambda}")
    aug = PoseAugmentation(args.view_dropout, args.joint_dropout, args.min_views, args.keypoint_noise,
                           args.keypoint_outliers, args.point_noise, args.limb_swap)
    aug.validate()
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    pcfg = PoseConfig()
    groups = [_checked(g, args.consistency, pcfg) for g in _training_groups(args, pcfg, rng)]
    val_sets = [_checked(load_samples(d, pcfg), args.consistency, pcfg) for d in args.val]
    if args.init:
        model = _init_model(args)
    else:
        model = PoseModel(_net_config(args))
    ucfg, prior = _unsup_config(args)
    if args.adabn and args.mode == "unsup" and not (resume_path(args.out).exists() and not args.fresh):
        n = adapt_batchnorm(model, groups[0])
        print(f"train pose: AdaBN re-estimated {n} BatchNorm layers on {len(groups[0])} target samples",
              file=sys.stderr)
    job = _TrainJob(args, model, groups, val_sets, ucfg, prior, aug, rng)
    job.resume()
    model.meta.update(_train_meta(args, ucfg))
    return job.run()


def _checked(samples: SampleSet, on: bool, pcfg: PoseConfig) -> SampleSet:
    """``samples`` with their 2D poses after the multi-view consistency check (unchanged when ``on`` is false)."""
    if not on or not len(samples):
        return samples
    c = pcfg.consistency
    pose2d = make_consistent(samples.pose2d, samples.rig.cameras, samples.boxes, c.inlier, c.drop, c.floor,
                             c.swap).pose2d
    return dataclasses.replace(samples, pose2d=pose2d.astype(np.float32))


def _init_model(args: argparse.Namespace) -> PoseModel:
    """The ``--init`` checkpoint in training mode, given ``--point-features`` where it asks for other ones."""
    model = PoseModel.load(args.init)
    if args.point_features is not None and args.point_features != model.cfg.point_features:
        cfg = dataclasses.replace(model.cfg, point_features=args.point_features)
        cfg.validate("--")
        try:
            net = with_point_features(model.net, cfg)
        except ValueError as exc:
            raise ConfigError("--point-features", f"cannot start from {args.init}: {exc}") from None
        model = PoseModel(cfg, net, meta=model.meta)
    model.net.train()
    return model


def _training_groups(args: argparse.Namespace, pcfg: PoseConfig, rng: np.random.Generator) -> list[SampleSet]:
    """The training samples grouped by rig layout (at most ``--max-samples`` in all)."""
    weights = check_weights(getattr(args, "data_weights", None), len(args.data))
    groups = group_by_rig([weighted(load_samples(d, pcfg), w, rng) for d, w in zip(args.data, weights, strict=True)])
    if len(groups) > 1 and args.mode == "unsup":
        raise ConfigError("--data", f"unsupervised adaptation takes sequences of one rig layout, got {len(groups)}")
    total = sum(len(g) for g in groups)
    if args.max_samples and total > args.max_samples:
        keep = np.sort(rng.choice(total, args.max_samples, replace=False))
        offsets = np.cumsum([0] + [len(g) for g in groups])
        groups = [g.subset(keep[(keep >= a) & (keep < b)] - a) for g, a, b in zip(groups, offsets[:-1], offsets[1:],
                                                                                  strict=True)]
        groups = [g for g in groups if len(g)]
    return groups


def _unsup_config(args: argparse.Namespace) -> tuple[UnsupConfig, PriorConfig]:
    ucfg = UnsupConfig(use_entropy=not args.no_entropy, use_prior=not args.no_prior, preset=args.prior_preset,
                       prior_units=args.prior_units, l2d_robust=args.l2d_robust, l2d_delta=args.l2d_delta,
                       l2d_view_delta=args.l2d_view_delta, teacher=args.teacher, ema_decay=args.ema_decay)
    ucfg.validate("--")
    prior = PriorConfig()
    ucfg.w2d = PRIOR_PRESETS[ucfg.preset]["w2d"]
    prior.l_min_m = PRIOR_PRESETS[ucfg.preset]["l_min_m"]
    if args.entropy_lambda is not None:
        ucfg.entropy_lambda = args.entropy_lambda
    if args.w2d is not None:
        if args.w2d < 0:
            raise ConfigError("--w2d", f"must be >= 0, got {args.w2d}")
        ucfg.w2d = args.w2d
    return ucfg, prior


def _train_meta(args: argparse.Namespace, ucfg: UnsupConfig) -> dict:
    """The checkpoint's record of how it was trained."""
    return {"mode": args.mode, "data": [str(d) for d in args.data], "init": args.init,
            "no_entropy": args.no_entropy, "no_prior": args.no_prior, "prior_preset": args.prior_preset,
            "prior_units": args.prior_units, "schedule": args.schedule,
            "view_dropout": args.view_dropout, "joint_dropout": args.joint_dropout,
            "min_views": args.min_views, "keypoint_noise": args.keypoint_noise,
            "keypoint_outliers": args.keypoint_outliers, "limb_swap": args.limb_swap,
            "point_noise_m": args.point_noise,
            "adabn": args.adabn, "w2d": ucfg.w2d if args.mode == "unsup" else None, "l2d_robust": args.l2d_robust,
            "l2d_delta": args.l2d_delta, "l2d_view_delta": args.l2d_view_delta, "teacher": args.teacher,
            "label_bone_fit": args.label_bone_fit, "consistency": args.consistency,
            "data_weights": getattr(args, "data_weights", None),
            "ema_decay": args.ema_decay if args.teacher == "ema" else None,
            "entropy_lambda": ucfg.entropy_lambda if args.mode == "unsup" else None,
            "command": "courtside train pose " + " ".join(sys.argv[sys.argv.index("pose") + 1:])
            if "pose" in sys.argv else ""}


class _TrainJob:
    """The state of one training run: optimiser, EMA teacher, pseudo labels, step and epoch counters."""

    def __init__(self, args, model: PoseModel, groups: list[SampleSet], val_sets: list[SampleSet],
                 ucfg: UnsupConfig, prior: PriorConfig, aug: PoseAugmentation, rng: np.random.Generator):
        self.args, self.model, self.groups, self.val_sets = args, model, groups, val_sets
        self.ucfg, self.prior, self.aug, self.rng = ucfg, prior, aug, rng
        self.opt = torch.optim.Adam(model.net.parameters(), lr=args.lr)
        self.teacher = copy.deepcopy(model.net).eval() if args.mode == "unsup" and ucfg.teacher == "ema" else None
        if self.teacher is not None:
            for q in self.teacher.parameters():
                q.requires_grad_(False)
        self.group_cams = [CameraTensors(g.rig.cameras) for g in groups]
        self.S = sum(len(g) for g in groups)
        self.pseudo = np.zeros((self.S, 15, 3), np.float32)
        self.pseudo_ok = np.zeros(self.S, bool)
        self.step, self.epoch_f, self.elapsed0 = 0, 0.0, 0.0
        self.out = Path(args.out)
        self.resume_file = resume_path(self.out)
        self.val_by_dir: dict[str, float] = {}
        self.last_loss, self.gated = float("nan"), 0.0

    def resume(self) -> None:
        if not self.resume_file.exists() or self.args.fresh:
            return
        st = torch.load(self.resume_file, map_location="cpu", weights_only=False)
        self.model.net.load_state_dict(st["state_dict"])
        self.opt.load_state_dict(st["optimizer"])
        if self.teacher is not None and st.get("teacher") is not None:
            self.teacher.load_state_dict(st["teacher"])
        self.step, self.epoch_f, self.elapsed0 = st["step"], st["epoch"], st["elapsed_s"]
        if st.get("pseudo") is not None and len(st["pseudo"]) == self.S:
            self.pseudo, self.pseudo_ok = st["pseudo"], st["pseudo_ok"]
        print(f"train pose: resumed at step {self.step} (epoch {self.epoch_f:.2f})", file=sys.stderr)

    def save(self) -> None:
        self.model.meta.update({"steps": self.step, "epochs": self.epoch_f, "train_s": time.perf_counter() - self.t0})
        self.model.save(self.out)
        torch.save({"state_dict": self.model.net.state_dict(), "optimizer": self.opt.state_dict(), "step": self.step,
                    "epoch": self.epoch_f, "elapsed_s": time.perf_counter() - self.t0, "pseudo": self.pseudo,
                    "pseudo_ok": self.pseudo_ok,
                    "teacher": self.teacher.state_dict() if self.teacher is not None else None}, self.resume_file)

    def validate(self) -> float | None:
        if not self.val_sets:
            return None
        errs = [evaluate_mpjpe(self.model, v) for v in self.val_sets]
        self.val_by_dir.clear()
        self.val_by_dir.update({str(d): round(e, 3) for d, e in zip(self.args.val, errs, strict=True)})
        self.model.net.train()
        n = np.array([len(v) for v in self.val_sets], np.float64)
        return float(np.dot(errs, n) / n.sum())

    def _start_epoch_plan(self) -> None:
        bs, multi = self.args.batch_size, len(self.groups) > 1
        if multi:
            self.plan = _batch_plan([len(g) for g in self.groups], bs, self.rng)
            self.steps_per_epoch = max(1, len(self.plan))
            self.pos = int((self.epoch_f % 1.0) * self.steps_per_epoch)
        else:
            self.steps_per_epoch = max(1, self.S // bs)
            self.order = self.rng.permutation(self.S)
            self.pos = int((self.epoch_f % 1.0) * self.steps_per_epoch) * bs

    def _next_batch(self) -> tuple[SampleSet, CameraTensors, np.ndarray]:
        bs = self.args.batch_size
        if len(self.groups) > 1:
            if self.pos >= len(self.plan):
                self.plan, self.pos = _batch_plan([len(g) for g in self.groups], bs, self.rng), 0
            gi, idx = self.plan[self.pos]
            self.pos += 1
            return self.groups[gi], self.group_cams[gi], idx
        if self.pos + bs > self.S:
            self.order, self.pos = self.rng.permutation(self.S), 0
        idx = self.order[self.pos: self.pos + bs]
        self.pos += bs
        return self.groups[0], self.group_cams[0], idx

    def _train_step(self, data: SampleSet, cams: CameraTensors, idx: np.ndarray) -> float:
        args, model, rng, aug = self.args, self.model, self.rng, self.aug
        frac = (time.perf_counter() - self.t0) / self.budget
        for g in self.opt.param_groups:
            g["lr"] = learning_rate(args.lr, max(frac, self.epoch_f / args.epochs), args.schedule)
        centres = data.centres[idx] + (rng.uniform(-0.05, 0.05, (len(idx), 3)) if args.mode == "sup" else 0.0)
        pts = [data.player_points(i) for i in idx]
        p2d = aug.apply(data.pose2d[idx], rng) if aug.active else data.pose2d[idx]
        occ, heat = build_inputs(aug.apply_points(pts, rng), centres, p2d, cams, model.cfg)
        joints, ent = model.forward(occ, heat, torch.as_tensor(centres, dtype=torch.float32))
        if args.mode == "sup":
            loss = l1_loss(joints, torch.as_tensor(data.joints[idx], dtype=torch.float32))
        else:
            loss, self.gated = _unsup_loss(joints, ent, idx, data, cams, self.ucfg, self.prior, self.pseudo,
                                           self.pseudo_ok, self.teacher, pts, centres, model, (occ, heat),
                                           aug.active or aug.point_noise_m > 0, self.gated)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        if self.teacher is not None:
            _ema_update(self.teacher, model.net, self.ucfg.ema_decay)
        return loss.item()

    def _progress(self, history: list[dict], prev_epoch: int) -> None:
        args = self.args
        self.bar.update(1)
        self.bar.set_postfix_str(f"epoch {self.epoch_f:.2f} loss {self.last_loss:.2f}"
                                 + (f" pseudo {self.gated:.2f}" if args.mode == "unsup" else ""), refresh=False)
        if self.step % args.save_every == 0:
            self.save()
        if int(self.epoch_f) > prev_epoch:
            v = self.validate()
            history.append({"epoch": round(self.epoch_f, 2), "loss": self.last_loss, "val_mpjpe_mm": v,
                            "val_by_dir": dict(self.val_by_dir)})
            self.bar.write(f"train pose: epoch {self.epoch_f:.2f} loss {self.last_loss:.2f} val MPJPE {v}"
                           + (f" {self.val_by_dir}" if len(self.val_by_dir) > 1 else ""), file=sys.stderr)

    def run(self) -> dict:
        args, model = self.args, self.model
        self.budget = args.minutes * 60.0
        self.t0 = time.perf_counter() - self.elapsed0
        history: list[dict] = []
        self._start_epoch_plan()
        if args.mode == "unsup" and self.ucfg.teacher == "tta" and self.ucfg.use_entropy and self.step == 0:
            # one labelling, by the (AdaBN'd) source model; relabelling every epoch drifts (measured)
            frac = tta_labels(model, self.groups[0], self.group_cams[0], self.ucfg.entropy_lambda, self.pseudo,
                              self.pseudo_ok, bone_fit=args.label_bone_fit)
            print(f"train pose: pseudo 3D labels from the 8-copy prediction, {frac:.2f} of the samples",
                  file=sys.stderr)
        model.net.train()
        self.bar = progress(total=math.ceil(args.epochs * self.steps_per_epoch), initial=self.step,
                            desc="train pose", unit="step")
        while self.epoch_f < args.epochs and time.perf_counter() - self.t0 < self.budget:
            loss = self._train_step(*self._next_batch())
            self.step += 1
            prev_epoch = int(self.epoch_f)
            self.epoch_f += 1.0 / self.steps_per_epoch
            self.last_loss = 0.9 * self.last_loss + 0.1 * loss if np.isfinite(self.last_loss) else loss
            self._progress(history, prev_epoch)
        self.bar.close()
        self.save()
        v = self.validate()
        return {"out": str(self.out), "variant": model.cfg.variant, "input": model.cfg.mode, "mode": args.mode,
                "resolution": model.cfg.resolution, "parameters": model.parameters, "samples": self.S,
                "rig_layouts": len(self.groups), "steps": self.step,
                "epochs": round(self.epoch_f, 3), "train_s": round(time.perf_counter() - self.t0, 1),
                "loss": self.last_loss if np.isfinite(self.last_loss) else None,
                "val_mpjpe_mm": v, "val_by_dir": dict(self.val_by_dir), "checkpoint_mb": round(self.out.stat().st_size / 1e6, 2),
                "pseudo_fraction": self.gated, "history": history}


def run(args: argparse.Namespace) -> int:
    summary = train(args)
    print(f"train pose: {summary['steps']} steps, {summary['epochs']} epochs in {summary['train_s']} s, "
          f"val MPJPE {summary['val_mpjpe_mm']} mm -> {summary['out']} ({summary['checkpoint_mb']} MB)", file=sys.stderr)
    if args.json:
        print(json.dumps(summary))
    return 0

"""`courtside train detector`: train the multimodal BEV network on simulator sequences.

    courtside simulate --rig basketball-4 --players 10 --seconds 30 --seed 101 --image-scale 0.1 \
        --no-pose2d --out /tmp/bev/s101
    courtside train detector --data /tmp/bev/s101 /tmp/bev/s102 --out bev.pt --epochs 8

Frames are read once into memory (points above the floor, views resized). The last ``val_fraction`` of
each sequence is the validation split (the end of a sequence, so neighbouring frames do not leak). After
every epoch the validation loss, recall and precision at 0.5 m are printed; the best weights by
validation F1 go to ``--out`` (small: weights + config, what the detector loads) and the full training
state (weights, optimiser, schedule, epoch, history, RNG) to ``--out`` + ``.state``: ``--resume``
continues from it. ``--max-minutes`` stops cleanly (state saved) when the time is up. ``--init CKPT`` starts from a
trained network's weights (and its shape) instead of a random one, e.g. to fine-tune with other targets.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from perception import jsonout

__all__ = ["add_arguments", "run", "validate", "close_count"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """`courtside train detector` arguments."""
    parser.add_argument("--data", nargs="+", required=True, metavar="DIR", help="simulator sequence directories")
    parser.add_argument("--out", required=True, help="checkpoint to write (best weights); its .state file "
                        "holds the resumable training state")
    parser.add_argument("--resume", action="store_true", help="continue from OUT.state")
    parser.add_argument("--init", default=None, metavar="CKPT", help="start from these weights (a checkpoint "
                        "of `courtside train detector`; its network shape is used, a fresh schedule)")
    parser.add_argument("--config", default=None, help="a training YAML (detection.bev: the network to train, "
                        "detection.train: how; docs/config.md)")
    parser.add_argument("--epochs", type=int, default=None)
    parser.add_argument("--batch-size", type=int, default=None)
    parser.add_argument("--lr", type=float, default=None)
    parser.add_argument("--close-pair-weight", type=float, default=None, help="draw frames with probability "
                        "proportional to 1 + W x (players in close pairs); 0: a plain shuffle")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads (default 1: see docs/detection.md)")
    parser.add_argument("--device", default="cpu", help="cpu or cuda")
    parser.add_argument("--limit", type=int, default=None, help="at most this many frames per directory")
    parser.add_argument("--no-images", action="store_true", help="train the point branch only")
    parser.add_argument("--max-minutes", type=float, default=None, help="stop (saving) after this long")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def validate(net, samples, cfg, device, batch_size: int = 4, court=None, margin: float = 1.0) -> dict:
    """Validation loss, recall / precision / close-pair recall at 0.5 m of ``net`` on ``samples``; with a
    ``court``, ground truth outside court + ``margin`` is ignored (as `courtside eval detection` does)."""
    import torch

    from perception.detection.bev.data import collate
    from perception.detection.bev.head import decode
    from perception.detection.bev.losses import detection_loss
    from perception.evaluation.detection import match_frame

    net.eval()
    g = net.grid
    losses, tp, n_det, n_gt, close_hit, close_n = [], 0, 0, 0, 0, 0
    with torch.no_grad():
        for i in range(0, len(samples), batch_size):
            chunk = samples[i:i + batch_size]
            b = collate(chunk, device)
            cls, reg, dirs = net(b["points"], b["batch"], b["batch_size"], b.get("images"), b.get("view_ok"))
            loss, _ = detection_loss(cls, reg, dirs, b["t_cls"], b["t_reg"], b["t_dir"],
                                     heatmap=cfg.heatmap_sigma_m > 0)
            losses.append(float(loss.detach()))
            for s, (boxes, scores) in zip(chunk, decode(cls, reg, dirs, g.x0, g.y0, g.voxel, cfg.score_threshold,
                                                        cfg.nms_radius_m), strict=True):
                gxy = s.gt_boxes[:, :2]
                ign = ~court.contains(gxy, margin=margin) if court is not None else np.zeros(len(gxy), bool)
                dm, gm, _ = match_frame(boxes[:, :2], scores, gxy, 0.5, ign)
                tp += int((dm >= 0).sum())
                n_det += int((dm != -2).sum())
                n_gt += int((~ign).sum())
                if len(gxy) > 1:
                    gd = np.linalg.norm(gxy[:, None] - gxy[None], axis=2) + np.eye(len(gxy)) * 1e9
                    close = (gd.min(axis=1) < 0.8) & ~ign
                    close_n += int(close.sum())
                    close_hit += int((gm[close] >= 0).sum())
    net.train()
    rec = tp / n_gt if n_gt else float("nan")
    prec = tp / n_det if n_det else float("nan")
    f1 = 2 * rec * prec / (rec + prec) if n_det and n_gt and rec + prec > 0 else 0.0
    return {"loss": float(np.mean(losses)) if losses else float("nan"), "recall": rec, "precision": prec,
            "f1": f1, "close_pair_recall": close_hit / close_n if close_n else float("nan"), "frames": len(samples)}


def close_count(boxes: np.ndarray, close_m: float = 0.8) -> int:
    """How many players of a frame stand less than ``close_m`` from another (BEV centres)."""
    xy = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)[:, :2]
    if len(xy) < 2:
        return 0
    d = np.linalg.norm(xy[:, None] - xy[None], axis=2) + np.eye(len(xy)) * 1e9
    return int((d.min(axis=1) < close_m).sum())


def _split(origin: list[str], fraction: float) -> tuple[list[int], list[int]]:
    """The last ``fraction`` of each directory's frames -> validation."""
    train, val = [], []
    for d in dict.fromkeys(origin):
        idx = [i for i, o in enumerate(origin) if o == d]
        n_val = max(1, int(round(len(idx) * fraction))) if len(idx) > 1 and fraction > 0 else 0
        train += idx[: len(idx) - n_val]
        val += idx[len(idx) - n_val:]
    return train, val


def _train_config(args: argparse.Namespace):
    """The BEV network and training sections of ``--config``, with the command-line overrides.

    Raises:
        ConfigError: epochs or batch size below 1.
    """
    from perception.config_train import load_training_config
    from perception.errors import ConfigError

    dcfg = load_training_config(args.config).detection
    cfg, tcfg = dcfg.bev, dcfg.train
    for name in ("epochs", "batch_size", "lr", "threads", "close_pair_weight"):
        if getattr(args, name, None) is not None:
            setattr(tcfg, name, getattr(args, name))
    if args.no_images:
        cfg.image_branch = False
    if tcfg.epochs < 1 or tcfg.batch_size < 1:
        raise ConfigError("detection.train", "epochs and batch_size must be >= 1")
    return cfg, tcfg


def _start_state(args: argparse.Namespace, cfg, state_path: Path):
    """The training state to resume (``--resume``) and the checkpoint to start from (``--init``), with the
    network config they imply: (state or None, init or None, cfg)."""
    import torch

    from perception.detection.bev.detector import bev_config_from_dict, load_checkpoint
    from perception.errors import ConfigError

    state = init = None
    if args.resume:
        if not state_path.is_file():
            raise ConfigError("--resume", f"no training state at {state_path}")
        state = torch.load(state_path, map_location="cpu", weights_only=False)
        cfg = bev_config_from_dict(state["config"])
    if getattr(args, "init", None) and state is None:
        init = load_checkpoint(args.init)
        sigma = cfg.heatmap_sigma_m
        cfg = bev_config_from_dict(init["config"])
        cfg.heatmap_sigma_m = sigma  # a training-only field: this run's
    return state, init, cfg


def _resume(state: dict, net, opt, sched, tcfg, steps_per_epoch: int, total: int, state_path: Path):
    """Load a saved state into the network, optimiser and schedule: (sched, total, epoch0, history, best_f1,
    rng); a changed epoch count gets a fresh one-cycle schedule over the remaining steps."""
    import torch

    net.load_state_dict(state["model"])
    opt.load_state_dict(state["optimizer"])
    if state.get("total_steps") == total:
        sched.load_state_dict(state["scheduler"])
    else:  # a different epoch count: a fresh one-cycle schedule over the remaining steps
        remaining = max(1, steps_per_epoch * (tcfg.epochs - state["epoch"]))
        for grp in opt.param_groups:
            grp["lr"] = tcfg.lr
        sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=tcfg.lr, total_steps=remaining, pct_start=0.15)
        total = remaining
        print(f"train detector: epochs changed; a new schedule over {remaining} steps", file=sys.stderr)
    rng = np.random.default_rng()
    rng.bit_generator.state = state["rng"]
    print(f"train detector: resumed at epoch {state['epoch']} from {state_path}", file=sys.stderr)
    return sched, total, state["epoch"], state["history"], state["best_f1"], rng


def _clock(seconds: float) -> str:
    """``[h:]mm:ss`` of a duration."""
    from tqdm import tqdm

    return tqdm.format_interval(seconds)


def _train_epoch(ctx: dict, epoch: int, rng: np.random.Generator, t_start: float, max_minutes) -> tuple[list, bool]:
    """One epoch of steps: the per-step [loss, cls, box, dir] and whether ``--max-minutes`` stopped it."""
    import torch

    from perception.detection.bev.data import collate
    from perception.detection.bev.losses import detection_loss

    net, opt, sched, tcfg, cfg = ctx["net"], ctx["opt"], ctx["sched"], ctx["tcfg"], ctx["cfg"]
    samples, tr_idx, steps = ctx["samples"], ctx["tr_idx"], ctx["steps_per_epoch"]
    t_ep = time.perf_counter()
    if tcfg.close_pair_weight > 0:  # oversample frames with close pairs (drawn with replacement)
        w = 1.0 + tcfg.close_pair_weight * np.array([close_count(samples[i].gt_boxes) for i in tr_idx], float)
        order = rng.choice(np.asarray(tr_idx), size=len(tr_idx), replace=True, p=w / w.sum())
    else:
        order = rng.permutation(tr_idx)
    parts = []
    for step in range(steps):
        chunk = [samples[i] for i in order[step * tcfg.batch_size:(step + 1) * tcfg.batch_size]]
        if not chunk:
            continue
        b = collate(chunk, ctx["device"])
        cls, reg, dirs = net(b["points"], b["batch"], b["batch_size"], b.get("images"), b.get("view_ok"))
        loss, part = detection_loss(cls, reg, dirs, b["t_cls"], b["t_reg"], b["t_dir"], tcfg.focal_alpha,
                                    tcfg.focal_gamma, tcfg.box_weight, tcfg.dir_weight,
                                    heatmap=cfg.heatmap_sigma_m > 0)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
        opt.step()
        if sched.last_epoch < ctx["total"] - 1:
            sched.step()
        parts.append([float(loss.detach()), part["cls"], part["box"], part["dir"]])
        if (step + 1) % 10 == 0 or step + 1 == steps:
            m = np.mean(parts[-10:], axis=0)
            print(f"train detector: epoch {epoch + 1}/{tcfg.epochs} step {step + 1}/{steps} "
                  f"loss {m[0]:.3f} (cls {m[1]:.3f} box {m[2]:.3f} dir {m[3]:.3f}) "
                  f"{(time.perf_counter() - t_ep) / (step + 1):.2f} s/step, elapsed "
                  f"{_clock(time.perf_counter() - t_start)}", file=sys.stderr, flush=True)
        if max_minutes is not None and time.perf_counter() - t_start > 60 * max_minutes:
            return parts, True
    return parts, False


def _save(ctx: dict, args: argparse.Namespace, epoch: int, val: dict, f1: float, history: list, best_f1: float,
          rng: np.random.Generator) -> float:
    """Write the checkpoint when this epoch is the best so far (or none exists) and the resumable state
    always; returns the best F1."""
    import torch

    net, out, cfg_dict = ctx["net"], ctx["out"], asdict(ctx["cfg"])
    if f1 > best_f1 or not out.exists():
        best_f1 = max(f1, best_f1)
        out.parent.mkdir(parents=True, exist_ok=True)
        torch.save({"format": "courtside-bev", "version": 1, "config": cfg_dict,
                    "model": {k: v.detach().cpu() for k, v in net.state_dict().items()},
                    "epoch": epoch + 1, "val": val, "data": [str(d) for d in args.data],
                    "init": getattr(args, "init", None),
                    "command": "courtside " + " ".join(sys.argv[1:])}, out)
    torch.save({"config": cfg_dict, "model": net.state_dict(), "optimizer": ctx["opt"].state_dict(),
                "scheduler": ctx["sched"].state_dict(), "total_steps": ctx["total"], "epoch": epoch + 1,
                "history": history, "best_f1": best_f1, "rng": rng.bit_generator.state}, ctx["state_path"])
    return best_f1


def _setup(args: argparse.Namespace) -> tuple[dict, np.random.Generator, int, list, float, float]:
    """Read the data and build the network, optimiser and schedule (resumed or initialised as asked): the
    training context, the sampling stream, the first epoch, the history, the best F1 and the start time."""
    import torch

    from perception.detection.bev.data import load_samples
    from perception.detection.bev.network import BevNet
    from perception.errors import ConfigError

    cfg, tcfg = _train_config(args)
    torch.set_num_threads(max(1, tcfg.threads))
    torch.manual_seed(tcfg.seed)
    rng = np.random.default_rng(tcfg.seed)
    out = Path(args.out)
    state_path = out.with_name(out.name + ".state")
    state, init, cfg = _start_state(args, cfg, state_path)
    t_start = time.perf_counter()
    samples, origin, rig = load_samples(list(args.data), cfg, args.limit)
    tr_idx, va_idx = _split(origin, tcfg.val_fraction)
    print(f"train detector: {len(samples)} frames ({len(tr_idx)} train, {len(va_idx)} validation) read in "
          f"{time.perf_counter() - t_start:.0f} s", file=sys.stderr)
    device = torch.device(args.device)
    net = BevNet(cfg, tuple(rig.cameras)).to(device)
    if init is not None:
        try:
            net.load_state_dict(init["model"])
        except RuntimeError as exc:
            raise ConfigError("--init", f"{args.init} does not fit the network: {exc}") from None
        print(f"train detector: weights from {args.init}", file=sys.stderr)
    opt = torch.optim.AdamW(net.parameters(), lr=tcfg.lr, weight_decay=tcfg.weight_decay)
    steps_per_epoch = max(1, math.ceil(len(tr_idx) / tcfg.batch_size))
    total = steps_per_epoch * tcfg.epochs
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=tcfg.lr, total_steps=total, pct_start=0.15)
    epoch0, history, best_f1 = 0, [], -1.0
    if state is not None:
        sched, total, epoch0, history, best_f1, rng = _resume(state, net, opt, sched, tcfg, steps_per_epoch,
                                                              total, state_path)
    ctx = {"net": net, "opt": opt, "sched": sched, "total": total, "cfg": cfg, "tcfg": tcfg, "samples": samples,
           "tr_idx": tr_idx, "va_idx": va_idx, "steps_per_epoch": steps_per_epoch, "device": device,
           "court": _court_of(rig), "out": out, "state_path": state_path,
           "n_params": sum(p.numel() for p in net.parameters())}
    print(f"train detector: {ctx['n_params'] / 1e6:.2f} M parameters, image branch {cfg.image_branch}, "
          f"{tcfg.epochs} epochs x {steps_per_epoch} steps, {tcfg.threads} threads, {device}", file=sys.stderr)
    return ctx, rng, epoch0, history, best_f1, t_start


def _court_of(rig):
    """The court of a rig."""
    from perception.geometry.courts import get_court

    return get_court(rig.court)


def run(args: argparse.Namespace) -> int:
    """Train; prints progress on stderr and a one-line summary (``--json``: the result on stdout)."""
    ctx, rng, epoch0, history, best_f1, t_start = _setup(args)
    tcfg, samples, va_idx = ctx["tcfg"], ctx["samples"], ctx["va_idx"]
    stopped = False
    ctx["net"].train()
    for epoch in range(epoch0, tcfg.epochs):
        t_ep = time.perf_counter()
        parts, stopped = _train_epoch(ctx, epoch, rng, t_start, args.max_minutes)
        val = validate(ctx["net"], [samples[i] for i in va_idx], ctx["cfg"], ctx["device"],
                       court=ctx["court"]) if va_idx else {}
        rec = {"epoch": epoch + 1, "train_loss": float(np.mean([p[0] for p in parts])) if parts else float("nan"),
               "seconds": time.perf_counter() - t_ep, **{f"val_{k}": v for k, v in val.items()}}
        history.append(rec)
        print(f"train detector: epoch {epoch + 1} done in {rec['seconds']:.0f} s: train loss {rec['train_loss']:.3f}"
              + (f", val loss {val['loss']:.3f} recall {val['recall']:.3f} precision {val['precision']:.3f} "
                 f"close-pair recall {val['close_pair_recall']:.3f}" if val else ""), file=sys.stderr)
        f1 = val.get("f1", 0.0) if val else -float(rec["train_loss"])
        best_f1 = _save(ctx, args, epoch, val, f1, history, best_f1, rng)
        if stopped:
            print(f"train detector: stopped after {args.max_minutes} min (resume with --resume)", file=sys.stderr)
            break
    result = {"out": str(ctx["out"]), "state": str(ctx["state_path"]), "parameters": ctx["n_params"],
              "frames": len(samples), "train_frames": len(ctx["tr_idx"]), "val_frames": len(va_idx),
              "epochs_done": len(history), "best_val_f1": best_f1, "history": history,
              "minutes": (time.perf_counter() - t_start) / 60, "threads": tcfg.threads,
              "device": str(ctx["device"]), "stopped_early": stopped}
    if args.json:
        print(jsonout.dumps(result, indent=1))
    last = history[-1] if history else {}
    print(f"train detector: {len(history)} epochs in {result['minutes']:.1f} min, best val F1 {best_f1:.3f}, "
          f"last val recall {last.get('val_recall', float('nan')):.3f} -> {ctx['out']}", file=sys.stderr)
    return 0

"""``courtside train reid [--seeds SPEC] [--val-seeds SPEC] [--epochs N] [--cache DIR] [--resume] --json``.

Simulates sequences of both presets (``--seeds``, default basketball-4 seeds 101-108 and soccer-8 seeds
201-203: every seed has other people), runs the geometric detector on them (through the ``eval tracking``
cache, ``--cache``) and labels each detection's crops with the ground-truth player it matches; trains the
appearance CNN (``perception.tracking.reid``: P x K batches from one sequence, batch-hard triplet +
identity loss, strong augmentation) on at most ``--threads`` torch threads and validates on held-out
*sequences* (``--val-seeds``; rank-1 / mAP against crops from another camera or >= 20 frames away; the
histogram encoder and the CNN ++ histogram combination are reported beside it). The tracking benchmark's
evaluation seeds (basketball-4 11-30, soccer-8 31-40) are refused. Writes the checkpoint (default: the
shipped ``perception/tracking/weights/reid.pt``) after the last epoch; ``--resume`` continues from the
state file written after every epoch (``OUT.state``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

from perception.device import set_threads

__all__ = ["add_arguments", "run", "parse_seeds"]

_PLAYERS = {"basketball-4": 10, "soccer-8": 22}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", default="basketball-4:101-108,soccer-8:201-203",
                        help="training sequences as RIG:SEEDS, comma-separated (SEEDS: A-B or A/B/C; default "
                             "basketball-4:101-108,soccer-8:201-203)")
    parser.add_argument("--val-seeds", default="basketball-4:117,soccer-8:204",
                        help="held-out validation sequences, same form (default basketball-4:117,soccer-8:204)")
    parser.add_argument("--seconds", type=float, default=30.0, help="seconds per basketball-4 sequence (default 30)")
    parser.add_argument("--soccer-seconds", type=float, default=20.0, help="seconds per soccer-8 sequence (default 20)")
    parser.add_argument("--from-source", action="append", default=None, metavar="SOURCE",
                        help="train on these prepared sources instead (as for 'eval tracking', e.g. "
                             "sim:basketball-4:10:procedural:30:101; the last one validates)")
    parser.add_argument("--detector", default="geometric", help="detector whose crops are used (default geometric)")
    parser.add_argument("--cache", default=None, metavar="DIR",
                        help="the 'eval tracking --cache' directory (prepared sequences and the crop set)")
    parser.add_argument("--every", type=int, default=2, help="use every n-th frame (default 2)")
    parser.add_argument("--min-height", type=float, default=8.0, help="smallest crop height in px (default 8)")
    parser.add_argument("--image-scale", type=float, default=0.25, help="simulator image scale (default 0.25)")
    parser.add_argument("--epochs", type=int, default=8, help="training epochs (default 8)")
    parser.add_argument("--steps", type=int, default=150, help="batches per epoch (default 150)")
    parser.add_argument("--p-ids", type=int, default=12, help="identities per batch (default 12)")
    parser.add_argument("--k-crops", type=int, default=4, help="crops per identity in a batch (default 4)")
    parser.add_argument("--lr", type=float, default=3e-3, help="peak learning rate (one-cycle; default 3e-3)")
    parser.add_argument("--widths", default="32,48,64,96", help="the four stage widths (default 32,48,64,96)")
    parser.add_argument("--id-loss", type=float, default=1.0, help="identity-loss weight, 0 = triplet only (default 1)")
    parser.add_argument("--no-augment", action="store_true", help="mirror + lighting only (no crop jitter, "
                        "blur, colour gains, occlusion)")
    parser.add_argument("--train-seed", type=int, default=0, help="training random seed (default 0)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads, at most 2 (default 1: faster on a loaded machine)")
    parser.add_argument("--out", default=None, help="checkpoint path (default: the shipped weights)")
    parser.add_argument("--resume", action="store_true", help="continue from OUT.state when it exists")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def parse_seeds(spec: str, field: str = "--seeds") -> list[tuple[str, int]]:
    """``"basketball-4:101-103,soccer-8:201/205"`` -> [(rig, seed), ...].

    Raises:
        ConfigError: naming ``field`` for a malformed item, an unknown rig or an evaluation seed.
    """
    from perception.errors import ConfigError
    from perception.tracking.reid import check_training_seed

    out: list[tuple[str, int]] = []
    for item in (s.strip() for s in spec.split(",") if s.strip()):
        rig, _, seeds = item.partition(":")
        if rig not in _PLAYERS:
            raise ConfigError(field, f"'{item}': rig must be one of {', '.join(_PLAYERS)}")
        try:
            if "-" in seeds:
                a, b = (int(v) for v in seeds.split("-"))
                values = list(range(a, b + 1))
            else:
                values = [int(v) for v in seeds.split("/")]
        except ValueError:
            raise ConfigError(field, f"'{item}': expected RIG:A-B or RIG:A/B/C") from None
        for s in values:
            check_training_seed(rig, s, field)
            out.append((rig, s))
    return out


def _source(rig: str, seed: int, args: argparse.Namespace) -> str:
    seconds = args.seconds if rig == "basketball-4" else args.soccer_seconds
    return f"sim:{rig}:{_PLAYERS[rig]}:procedural:{seconds:g}:{seed}"


def _cropset(sources: list[str], args: argparse.Namespace, progress):
    """The CropSet of ``sources`` (one sequence index each), through an .npz in the cache directory."""
    import numpy as np

    from perception.tools.tracking.benchmark import cached_source
    from perception.tracking.reid import CropSet, concat_cropsets, crops_from_runs

    key = hashlib.sha1(repr((sources, args.detector, args.every, args.min_height, args.image_scale)).encode()
                       ).hexdigest()[:16]
    path = Path(args.cache) / f"reid_crops_{key}.npz" if args.cache else None
    if path is not None and path.exists():
        z = np.load(path)
        progress(f"train reid: crop set from {path}")
        return CropSet(z["images"], z["labels"], z["sequence"], z["frame"], z["camera"])
    sets = []
    for i, src in enumerate(sources):
        run = cached_source(args.cache, src, args.detector, "histogram", progress=progress,
                            image_scale=args.image_scale)
        cs = crops_from_runs([run], every=args.every, min_height_px=args.min_height)
        del run
        sets.append(cs)
        progress(f"train reid: source {i + 1}/{len(sources)} {src}: {len(cs.labels)} crops, "
                 f"{len(np.unique(cs.labels))} identities")
    data = concat_cropsets(sets)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.stem + ".tmp.npz")
        np.savez(tmp, images=data.images, labels=data.labels, sequence=data.sequence, frame=data.frame,
                 camera=data.camera)
        tmp.replace(path)
    return data


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from perception.errors import ConfigError
    from perception.tools.tracking.reid_train import train_reid
    from perception.tracking.reid import WEIGHTS, _progress, save_checkpoint

    if not 1 <= args.threads <= 2:
        raise ConfigError("threads", f"must be 1 or 2 (the CPU is shared), got {args.threads}")
    try:
        widths = tuple(int(v) for v in args.widths.split(","))
    except ValueError:
        raise ConfigError("--widths", f"'{args.widths}' is not four comma-separated integers") from None
    if len(widths) != 4 or min(widths) < 1:
        raise ConfigError("--widths", f"'{args.widths}' must be four positive integers")
    t0 = time.perf_counter()
    if args.from_source:
        sources, n_val = list(args.from_source), 1
        from perception.tools.tracking.benchmark import parse_sim_source
        from perception.tracking.reid import check_training_seed

        for src in sources:
            if src.startswith("sim:"):
                rig, _, _, _, seed = parse_sim_source(src)
                check_training_seed(rig, seed, "--from-source")
    else:
        train = parse_seeds(args.seeds, "--seeds")
        val = parse_seeds(args.val_seeds, "--val-seeds")
        overlap = set(train) & set(val)
        if overlap:
            raise ConfigError("--val-seeds", f"also training sequences: {sorted(overlap)}")
        if not train or not val:
            raise ConfigError("--seeds", "need at least one training and one validation sequence")
        sources = [_source(r, s, args) for r, s in train + val]
        n_val = len(val)
    _progress(f"train reid: {len(sources) - n_val} training + {n_val} validation sequence(s)")
    data = _cropset(sources, args, _progress)
    val_mask = data.sequence >= len(sources) - n_val if len(sources) > 1 else None
    out = Path(args.out) if args.out else WEIGHTS
    state = out.with_name(out.name + ".state")
    if not args.resume and state.exists():
        state.unlink()
    set_threads(args.threads)
    net, stats = train_reid(data, epochs=args.epochs, p_ids=args.p_ids, k_crops=args.k_crops, lr=args.lr,
                            seed=args.train_seed, threads=args.threads, progress=_progress, val_mask=val_mask,
                            widths=widths, steps_per_epoch=args.steps, id_loss=args.id_loss,
                            use_augment=not args.no_augment, state_path=state)
    meta = {"sources": sources, "validation_sources": sources[len(sources) - n_val:], "command": sys.argv[1:],
            **{k: v for k, v in stats.items() if k != "history"}}
    size = save_checkpoint(net, out, 64, meta, widths)
    stats.update({"checkpoint": str(out), "checkpoint_bytes": size, "seconds": round(time.perf_counter() - t0, 1),
                  "sources": sources, "validation_sources": meta["validation_sources"],
                  "per_sequence_crops": np.bincount(data.sequence).tolist()})
    if args.json:
        print(json.dumps(stats, indent=1))
    print(f"train reid: {stats['crops']} crops, {stats['identities']} identities, held-out rank-1 "
          f"{stats['val_rank1_pct']} % / mAP {stats.get('val_cnn_map_pct')} % (histogram "
          f"{stats.get('val_histogram_rank1_pct')} / {stats.get('val_histogram_map_pct')} %), "
          f"{size / 1e6:.2f} MB -> {out} in {stats['seconds']} s", file=sys.stderr)
    return 0

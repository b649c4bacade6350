"""``courtside train reid [--sequences 6] [--seconds 12] [--epochs 8] [--out PATH] --json``.

Simulates short sequences (basketball-4 and soccer-8, seeds from ``--seed``; not the evaluation seeds),
collects ground-truth crops of the players and trains the appearance CNN (``perception.tracking.reid``)
with the batch-hard triplet loss on at most ``--threads`` torch threads. Writes the checkpoint (default:
the shipped ``perception/tracking/weights/reid.pt``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sequences", type=int, default=6, help="simulated sequences (default 6)")
    parser.add_argument("--seconds", type=float, default=12.0, help="seconds per sequence (default 12)")
    parser.add_argument("--seed", type=int, default=100, help="first simulator seed (default 100)")
    parser.add_argument("--image-scale", type=float, default=0.25, help="simulator image scale (default 0.25)")
    parser.add_argument("--epochs", type=int, default=8, help="training epochs (default 8)")
    parser.add_argument("--threads", type=int, default=2, help="torch threads, at most 2 (default 2)")
    parser.add_argument("--out", default=None, help="checkpoint path (default: the shipped weights)")
    parser.add_argument("--from-source", action="append", default=None, metavar="SOURCE",
                        help="train on the detector crops of prepared sources (as for 'eval tracking', e.g. "
                             "sim:basketball-4:10:procedural:30:1) instead of simulating new sequences")
    parser.add_argument("--detector", default="geometric", help="detector of --from-source (default geometric)")
    parser.add_argument("--cache", default=None, metavar="DIR", help="the 'eval tracking --cache' directory")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from perception.errors import ConfigError
    from perception.tracking.reid import WEIGHTS, _progress, collect_crops, save_checkpoint, train_reid

    if not 1 <= args.threads <= 2:
        raise ConfigError("threads", f"must be 1 or 2 (the CPU is shared), got {args.threads}")
    t0 = time.perf_counter()
    specs: list = []
    if args.from_source:
        from perception.tracking.benchmark import cached_source
        from perception.tracking.reid import crops_from_runs

        runs = [cached_source(args.cache, src, args.detector, "none", progress=_progress,
                              image_scale=args.image_scale) for src in args.from_source]
        specs = list(args.from_source)
        data = crops_from_runs(runs)
        _progress(f"train reid: {len(data.labels)} crops from {len(runs)} prepared source(s)")
    else:
        for i in range(args.sequences):
            soccer = i % 3 == 2
            specs.append({"rig": "soccer-8" if soccer else "basketball-4", "players": 22 if soccer else 10,
                          "seconds": args.seconds, "seed": args.seed + i, "image_scale": args.image_scale})
        _progress(f"train reid: simulating {len(specs)} sequences ...")
        data = collect_crops(specs, progress=_progress)
    net, stats = train_reid(data, epochs=args.epochs, threads=args.threads, progress=_progress)
    out = args.out or str(WEIGHTS)
    size = save_checkpoint(net, out, 64, {"specs": specs, **stats})
    stats.update({"checkpoint": out, "checkpoint_bytes": size, "seconds": round(time.perf_counter() - t0, 1),
                  "sequences": specs})
    if args.json:
        print(json.dumps(stats, indent=1))
    print(f"train reid: {stats['crops']} crops, {stats['identities']} identities, val rank-1 "
          f"{stats['val_rank1_pct']} %, {size / 1e6:.2f} MB -> {out} in {stats['seconds']} s", file=sys.stderr)
    return 0

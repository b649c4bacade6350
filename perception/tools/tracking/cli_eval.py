"""``courtside eval tracking SOURCE... [--detector ...] [--ablation all] [--peer ab3dmot] --json``.

A row per ablation (the paper's Table 1: 3d, 2d, 2d+3d, 2d+3d+regain, full) and per peer, with HOTA / DetA /
AssA / LocA, MOTA / MOTP / IDSW, IDF1 (distance similarity, plus HOTA with 3D IoU), IDSW per 1,000
player-frames, exit / re-entry statistics and milliseconds per frame; with ``--oracle-ids`` each row is
followed by the same boxes scored with ground-truth ids (the association ceiling of those boxes).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: tiny products must not spawn threads
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import functools  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from perception.tools.tracking.benchmark import cached_source, score_rows, stderr_progress, track_sequence  # noqa: E402
from perception.tracking.config import (  # noqa: E402
    ABLATIONS,
    EXTRA_ABLATIONS,
    RETIRED_KEYS,
    TrackingConfig,
    ablation_config,
)

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("sources", nargs="+", metavar="SOURCE",
                        help="sequence directory, sim:RIG:PLAYERS:MOTION:SECONDS:SEED or scene:PLAYERS:SECONDS:SEED")
    parser.add_argument("--detector", default="gt", choices=("gt", "geometric", "bev"),
                        help="where the boxes come from (gt = ground truth + noise/misses; default gt)")
    parser.add_argument("--ablation", default="full",
                        help=f"a comma list of {', '.join(ABLATIONS)} ('all': these, the paper's Table 1) and of the "
                        f"extra rows {', '.join(EXTRA_ABLATIONS)} (default full)")
    parser.add_argument("--encoder", default="histogram", choices=("histogram", "cnn", "none"),
                        help="appearance encoder on the camera crops (default histogram)")
    parser.add_argument("--motion", default=None, choices=("cv", "ca"), help="override the Kalman motion model")
    parser.add_argument("--peer", default="", help="comma list of peers to add as rows: ab3dmot")
    parser.add_argument("--gt-noise-m", type=float, default=0.05, help="centre noise of the gt detector (m)")
    parser.add_argument("--gt-miss", type=float, default=0.02, help="miss rate of the gt detector")
    parser.add_argument("--limit", type=int, default=None, help="at most this many frames per source")
    parser.add_argument("--seed", type=int, default=0, help="seed of the gt detector's noise")
    parser.add_argument("--image-scale", type=float, default=0.25, help="simulator image scale (default 0.25)")
    parser.add_argument("--spectators", type=int, default=0,
                        help="sim: sources: people standing outside the court margin (never players; default 0)")
    parser.add_argument("--cache", default=None, metavar="DIR",
                        help="keep each prepared source (detections, features, ground truth) here and reuse it")
    parser.add_argument("--roster", default="auto", metavar="auto|none|N",
                        help="people on the team sheet (players + officials), for the tracker's roster rule "
                             "(tracking.roster_size): auto = every person of the sequence's ground truth (the "
                             "simulated match's team sheet), none = not known (0), or a number (default auto)")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", dest="overrides",
                        help="override a tracking config field for every row before the ablation switches, e.g. "
                        "--set bank_hold_m=0 (repeatable; values parsed as YAML)")
    parser.add_argument("--oracle-ids", action="store_true",
                        help="after each row a row METHOD+oracle-ids: the same boxes with the ground-truth ids "
                        "(perception.evaluation.tracking.oracle_ids), the AssA that perfect association would "
                        "reach on them")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _base_config(overrides: list[str]) -> TrackingConfig:
    """TrackingConfig with ``FIELD=VALUE`` overrides applied (typed and validated like a config file).

    Raises:
        ConfigError: naming the override when it is not FIELD=VALUE, names no field, or has the wrong type.
    """
    import yaml

    from perception.config import from_dict, to_dict
    from perception.errors import ConfigError

    data = to_dict(TrackingConfig())
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError("--set", f"'{item}' is not FIELD=VALUE")
        if key.strip() in RETIRED_KEYS:
            raise ConfigError(f"tracking.{key.strip()}", f"no longer a setting: {RETIRED_KEYS[key.strip()]}")
        if key.strip() not in data:
            raise ConfigError(f"tracking.{key.strip()}", f"unknown field; known: {', '.join(sorted(data))}")
        data[key.strip()] = yaml.safe_load(text)
    base = from_dict(TrackingConfig, data, "tracking")
    base.validate()
    return base


def _ours(run, config, roster: str = "none"):
    if roster == "auto":
        config = dataclasses.replace(config, roster_size=run.roster_size())
    elif roster != "none":
        config = dataclasses.replace(config, roster_size=int(roster))
    outs, ms, _ = track_sequence(run, config)
    return outs, ms


def _with_oracle(methods: dict) -> dict:
    """Each method followed by METHOD+oracle-ids: its outputs (computed once per run) with ground-truth ids."""
    from perception.evaluation.tracking import oracle_ids

    out = {}
    for name, fn in methods.items():
        memo: dict[int, tuple] = {}

        def once(r, fn=fn, memo=memo):
            if id(r) not in memo:
                memo[id(r)] = fn(r)
            return memo[id(r)]

        def oracle(r, once=once):
            outs, ms = once(r)
            return oracle_ids(r.gts, outs), ms

        out[name] = once
        out[f"{name}+oracle-ids"] = oracle
    return out


def _check_roster(text: str) -> str:
    from perception.errors import ConfigError

    if text in ("auto", "none") or (text.isdigit() and int(text) > 0):
        return text
    raise ConfigError("--roster", f"'{text}' is not auto, none or a positive number of people")


def run(args: argparse.Namespace) -> int:
    from perception.errors import ConfigError

    names: list[str] = []
    for a in (a.strip() for a in args.ablation.split(",")):
        for n in (list(ABLATIONS) if a == "all" else [a] if a else []):
            if n not in names:
                names.append(n)
    base = _base_config(args.overrides)
    if args.motion:
        base.motion = args.motion
    configs = {n: ablation_config(n, base) for n in names}
    peers = [p.strip() for p in args.peer.split(",") if p.strip()]
    for p in peers:
        if p != "ab3dmot":
            raise ConfigError("peer", f"unknown peer '{p}'; known: ab3dmot")
    t0 = time.perf_counter()
    runs = []
    for src in args.sources:
        stderr_progress(f"loading {src} (detector {args.detector}) ...")
        runs.append(cached_source(args.cache, src, args.detector, args.encoder, args.gt_noise_m, args.gt_miss,
                                  args.seed, stderr_progress, args.limit, args.image_scale, args.spectators))
    roster = _check_roster(args.roster)
    methods = {n: functools.partial(_ours, config=cfg, roster=roster) for n, cfg in configs.items()}
    if "ab3dmot" in peers:
        from perception.tools.tracking.peers.ab3dmot import run_ab3dmot

        def _ab3d(r):
            res = run_ab3dmot(r.detections)
            return res.outputs, float(res.step_ms.mean()) if len(res.step_ms) else 0.0

        methods["ab3dmot"] = _ab3d
    if args.oracle_ids:
        methods = _with_oracle(methods)
    rows = score_rows(runs, methods, stderr_progress)
    result = {
        "sources": args.sources, "detector": args.detector, "encoder": args.encoder, "overrides": args.overrides,
        "roster": roster, "roster_sizes": [r.roster_size() for r in runs],
        "frames": sum(len(r.gts) for r in runs), "player_frames": rows[0]["num_gt_dets"] if rows else 0,
        "detect_ms_per_frame": round(sum(r.detect_ms for r in runs) / len(runs), 3),
        "encode_ms_per_frame": round(sum(r.encode_ms for r in runs) / len(runs), 3),
        "rows": rows, "seconds": round(time.perf_counter() - t0, 1),
    }
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        print(f"{'method':24s} {'HOTA':>6s} {'DetA':>6s} {'AssA':>6s} {'LocA':>6s} {'MOTA':>6s} {'IDF1':>6s} "
              f"{'IDSW':>5s} {'HOTAiou':>7s} {'exits':>7s} {'ms':>7s}")
        for r in rows:
            print(f"{r['method']:24s} {r['HOTA']:6.1f} {r['DetA']:6.1f} {r['AssA']:6.1f} {r['LocA']:6.1f} "
                  f"{r['MOTA']:6.1f} {r['IDF1']:6.1f} {r['IDSW']:5d} {r['HOTA_iou3d']:7.1f} "
                  f"{r['exits_kept']:>3d}/{r['exits']:<3d} {r['ms_per_frame']:7.3f}")
    best = max(rows, key=lambda r: r["HOTA"]) if rows else None
    print(f"eval tracking: {len(runs)} sequence(s), {result['frames']} frames, {len(rows)} rows"
          + (f", best {best['method']} HOTA {best['HOTA']:.1f}" if best else "") + f" in {result['seconds']} s",
          file=sys.stderr)
    return 0

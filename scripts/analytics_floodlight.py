"""Courtside's kinematics vs floodlight's on kloppy's real Hawk-Eye files, side by side (markdown table).

    python -m venv /tmp/fl && /tmp/fl/bin/pip install floodlight==1.2.0     # its own virtualenv
    python scripts/analytics_floodlight.py --floodlight-python /tmp/fl/bin/python [--seeds 5] [--json]

Both tools get the same inputs: each Hawk-Eye file as is (50 Hz) and downsampled to 10 Hz with 5 cm
Gaussian noise (the generator of `perception.analytics.validation.downsample_with_noise`). Every
method's speeds are scored by the same code (`score_series`): distance against the sum of Hawk-Eye's
distances, speed RMSE against Hawk-Eye's speed (50 Hz only), top speed (best 1-s mean) and sprints
(> 6 m/s held 1 s) against the same rules on Hawk-Eye's speed. Players + referee only (23 people);
the assistant referees are reported apart by `courtside eval stats`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from perception.analytics.batch import batch_stats
from perception.analytics.config import AnalyticsConfig
from perception.analytics.sources import load_hawkeye_centroids
from perception.analytics.validation import downsample_with_noise, kloppy_test_files, score_series

HERE = Path(__file__).resolve().parent


def _matrix(frame, pids):
    times = np.unique(frame["t"].to_numpy())
    xy = np.full((len(times), 2 * len(pids)), np.nan)
    for j, pid in enumerate(pids):
        g = frame[frame["player_id"] == pid]
        idx = np.searchsorted(times, g["t"].to_numpy())
        xy[idx, 2 * j] = g["x"].to_numpy()
        xy[idx, 2 * j + 1] = g["y"].to_numpy()
    return times, xy


def _score_ours(files, meta, seeds: int, cfg: AnalyticsConfig):
    """Courtside's methods on every file and condition: (cases for floodlight, Hawk-Eye truth, scores)."""
    ours = {"full": [("courtside-auto(none)", cfg)],
            "noisy": [(f"courtside-{k}", replace(cfg, smoothing=k)) for k in ("savgol", "butterworth", "kalman")]
            + [("courtside-none", replace(cfg, smoothing="none"))]}
    cases, truth = {}, {}
    scores: dict[tuple[str, str], list[dict]] = {}
    for f in files:
        he = load_hawkeye_centroids(f, meta)
        pids = sorted(p for p, r in he.roles.items() if not r.lower().startswith("assistant"))
        truth[f.name] = he
        conds = [("full", he.frame, 0)] + [("noisy", downsample_with_noise(he.frame, 5, 0.05, s), s)
                                           for s in range(seeds)]
        for cond, frame, seed in conds:
            rate = 50.0 if cond == "full" else 10.0
            key = f"{f.stem}:{cond}:{seed}"
            times, xy = _matrix(frame, pids)
            cases[key] = (times, xy, rate, pids, f.name, cond)
            for name, c in ours[cond]:
                res = batch_stats(frame, c, provider="hawkeye" if cond == "full" else None,
                                  field_size=he.field_size, rate_hz=rate)
                for pid in pids:
                    g = he.frame[he.frame["player_id"] == pid].sort_values("t")
                    q = res.samples[res.samples["player_id"] == pid].sort_values("t")
                    scores.setdefault((cond, name), []).append(score_series(
                        g["t"].to_numpy(), g["speed"].to_numpy(), float(g["distance"].sum()), q["t"].to_numpy(),
                        q["speed"].to_numpy(), res.players[pid].distance_m, c, rate, 50.0))
            print(f"courtside: {key} done", file=sys.stderr)
    return cases, truth, scores


def _score_floodlight(python: str, cases: dict, truth: dict, cfg: AnalyticsConfig, scores: dict) -> None:
    """floodlight's methods on the same cases (in its own interpreter), scored into ``scores``."""
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(src, **{f"{k}/xy": v[1] for k, v in cases.items()}, **{f"{k}/rate": v[2] for k, v in cases.items()})
        subprocess.run([python, str(HERE / "floodlight_kinematics.py"), str(src), str(dst)], check=True)
        fl = np.load(dst)
        methods = sorted({k.split("/")[1] for k in fl.files})
        for key, (times, _xy, rate, pids, fname, cond) in cases.items():
            he = truth[fname]
            for m in methods:
                speed = fl[f"{key}/{m}/speed"]
                dist = fl[f"{key}/{m}/distance"]
                for j, pid in enumerate(pids):
                    g = he.frame[he.frame["player_id"] == pid].sort_values("t")
                    scores.setdefault((cond, m), []).append(score_series(
                        g["t"].to_numpy(), g["speed"].to_numpy(), float(g["distance"].sum()), times,
                        speed[:, j], float(dist[j]), cfg, rate, 50.0))


def _table(scores: dict) -> list[dict]:
    table = []
    for (cond, name), rows in sorted(scores.items()):
        de = np.array([r["distance_err_pct"] for r in rows])
        te = np.array([r["top_err_mps"] for r in rows])
        rm = [r["speed_rmse_mps"] for r in rows if "speed_rmse_mps" in r]
        table.append({"condition": cond, "method": name, "n": len(rows),
                      "max_abs_distance_err_pct": float(np.abs(de).max()), "mean_distance_err_pct": float(de.mean()),
                      "max_abs_top_err_mps": float(np.abs(te).max()), "mean_top_err_mps": float(te.mean()),
                      "max_speed_rmse_mps": float(max(rm)) if rm else None,
                      "sprints": int(sum(r["sprints"] for r in rows)),
                      "he_sprints": int(sum(r["he_sprints"] for r in rows)),
                      "false_sprints": int(sum(r["false_sprints"] for r in rows))})
    return table


def _print_markdown(table: list[dict]) -> None:
    print("| condition | method | person-runs | max abs distance err % | mean distance err % | "
          "max abs top-speed err m/s | max speed RMSE m/s | sprints (Hawk-Eye) | false sprints |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in table:
        rm = "-" if r["max_speed_rmse_mps"] is None else f"{r['max_speed_rmse_mps']:.3f}"
        print(f"| {r['condition']} | {r['method']} | {r['n']} | {r['max_abs_distance_err_pct']:.2f} | "
              f"{r['mean_distance_err_pct']:+.2f} | {r['max_abs_top_err_mps']:.3f} | {rm} | "
              f"{r['sprints']} ({r['he_sprints']}) | {r['false_sprints']} |")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--floodlight-python", default="/tmp/fl/bin/python",
                    help="the interpreter of a virtualenv with floodlight==1.2.0")
    ap.add_argument("--seeds", type=int, default=5, help="noise seeds of the 10 Hz condition")
    ap.add_argument("--json", action="store_true", help="print the table as JSON on stdout")
    args = ap.parse_args()
    files, meta = kloppy_test_files()
    cfg = AnalyticsConfig()
    cases, truth, scores = _score_ours(files, meta, args.seeds, cfg)
    _score_floodlight(args.floodlight_python, cases, truth, cfg, scores)
    table = _table(scores)
    if args.json:
        print(json.dumps(table, indent=2))
    else:
        _print_markdown(table)
    print(f"analytics_floodlight: {len(files)} files, {args.seeds} noise seeds, {len(table)} method rows",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

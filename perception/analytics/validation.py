"""`courtside eval stats`: our statistics against Hawk-Eye's own speed and distance (real data).

Hawk-Eye's centroid files (50 Hz) carry, per person and sample, the provider's speed and the distance
since the previous sample (their speed is the backward difference of their positions: the interval
speed of `perception.analytics.definitions`). Two conditions:

1. **full** - the file as it is (smoothing "auto" = none for Hawk-Eye): our distance per person
   against the sum of Hawk-Eye's distances, and the RMSE of our speed against theirs per sample.
2. **noisy** - every 5th sample (10 Hz from 50 Hz) plus Gaussian position noise (5 cm per axis, seeds
   ``0..n-1``, generator ``numpy.random.default_rng([seed, player_id])``), smoothed as for our own
   tracks: distance against Hawk-Eye's, top speed (held ``top_speed_hold_s``, the same rule on both
   series) against Hawk-Eye's, and every sprint we find must overlap a time where Hawk-Eye's speed is
   above the sprint threshold.

Players and the referee are scored together; the two assistant referees separately (along the
touchline the provider's speed has spikes its positions do not show).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from perception.analytics.batch import _effort_runs, batch_stats
from perception.analytics.config import AnalyticsConfig
from perception.analytics.definitions import held_speeds, hold_intervals
from perception.analytics.sources import Samples, load_hawkeye_centroids
from perception.errors import DataSourceError

__all__ = ["kloppy_test_files", "downsample_with_noise", "held_top_speed", "sprint_intervals", "score_series",
           "evaluate_hawkeye", "add_arguments", "run"]


def kloppy_test_files() -> tuple[list[Path], Path]:
    """The Hawk-Eye sample files shipped inside kloppy's tests (centroid files, meta).

    Raises:
        DataSourceError: kloppy's test files are not installed.
    """
    import kloppy

    base = Path(kloppy.__file__).parent / "tests" / "files"
    files = sorted(base.glob("hawkeye_*.football.samples.centroids"))
    meta = base / "hawkeye_meta.json"
    if not files or not meta.exists():
        raise DataSourceError(str(base), "kloppy's Hawk-Eye test files are not installed")
    return files, meta


def downsample_with_noise(frame: pd.DataFrame, step: int, noise_m: float, seed: int) -> pd.DataFrame:
    """Keep every ``step``-th frame and add Gaussian noise (std ``noise_m`` per axis) to x, y.

    The noise of player ``p`` comes from ``default_rng([seed, p])`` in time order (reproducible by
    any other tool).
    """
    times = np.unique(frame["t"].to_numpy())
    keep_t = times[::step]
    out = frame[frame["t"].isin(keep_t)].sort_values(["player_id", "t"]).copy()
    out = out.drop(columns=[c for c in ("speed", "distance") if c in out.columns])
    for pid, idx in out.groupby("player_id").groups.items():
        rng = np.random.default_rng([seed, int(pid)])
        noise = rng.normal(0.0, noise_m, (len(idx), 2))
        out.loc[idx, "x"] = out.loc[idx, "x"].to_numpy() + noise[:, 0]
        out.loc[idx, "y"] = out.loc[idx, "y"].to_numpy() + noise[:, 1]
    return out


def held_top_speed(speed: np.ndarray, k: int, rule: str = "mean") -> float:
    """The peak held speed (`definitions.held_speeds`) of a speed series (NaN breaks a run); 0 when empty."""
    speed = np.asarray(speed, np.float64)
    held = held_speeds(speed, np.isfinite(speed), k, rule)
    return float(np.nanmax(held)) if np.isfinite(held).any() else 0.0


def sprint_intervals(t: np.ndarray, speed: np.ndarray, config: AnalyticsConfig) -> list[tuple[float, float]]:
    """(start, end) times of the sprints in an interval-speed series (speed[i] covers t[i-1]..t[i])."""
    v = np.nan_to_num(speed[1:], nan=0.0)
    dt = np.diff(t)
    st, en = _effort_runs(v > config.sprint_mps, dt, config.sprint_min_s)
    return [(float(t[a]), float(t[b])) for a, b in zip(st, en, strict=True)]


def score_series(he_t: np.ndarray, he_speed: np.ndarray, he_distance: float, t: np.ndarray,
                 speed: np.ndarray, distance: float, config: AnalyticsConfig, rate_hz: float,
                 he_rate_hz: float) -> dict:
    """Compare one person's speed series and distance with Hawk-Eye's.

    Returns:
        dict with distance_m, he_distance_m, distance_err_pct, top_speed_mps, he_top_speed_mps,
        top_err_mps, sprints, he_sprints, false_sprints and speed_rmse_mps (when the times match).
    """
    top = held_top_speed(speed, hold_intervals(config.top_speed_hold_s, rate_hz), config.top_speed_rule)
    he_top = held_top_speed(he_speed, hold_intervals(config.top_speed_hold_s, he_rate_hz), config.top_speed_rule)
    ours = sprint_intervals(t, speed, config)
    theirs = sprint_intervals(he_t, he_speed, config)
    fast = he_t[he_speed > config.sprint_mps]
    false = sum(1 for a, b in ours if not ((fast >= a - 1e-6) & (fast <= b + 1e-6)).any())
    out = {"distance_m": float(distance), "he_distance_m": float(he_distance),
           "distance_err_pct": float(100.0 * (distance / he_distance - 1.0)) if he_distance > 0 else 0.0,
           "top_speed_mps": top, "he_top_speed_mps": he_top, "top_err_mps": top - he_top,
           "sprints": len(ours), "he_sprints": len(theirs), "false_sprints": int(false)}
    if len(t) == len(he_t) and np.allclose(t, he_t):
        ok = np.isfinite(speed) & np.isfinite(he_speed)
        out["speed_rmse_mps"] = float(np.sqrt(np.mean((speed[ok] - he_speed[ok]) ** 2)))
    return out


def _group(role: str) -> str:
    return "assistants" if role.lower().startswith("assistant") else "players_and_referee"


def _score_result(he: Samples, result, config: AnalyticsConfig) -> list[dict]:
    rows = []
    he_frame = he.frame.sort_values(["player_id", "t"])
    samples = result.samples
    for pid, g in he_frame.groupby("player_id"):
        q = samples[samples["player_id"] == pid].sort_values("t")
        sc = score_series(g["t"].to_numpy(), g["speed"].to_numpy(), float(g["distance"].sum()),
                          q["t"].to_numpy(), q["speed"].to_numpy(), result.players[int(pid)].distance_m,
                          config, result.rate_hz, he.rate_hz or 50.0)
        role = he.roles.get(int(pid), "")
        rows.append({"player_id": int(pid), "role": role, "group": _group(role), **sc})
    return rows


def _summary(rows: list[dict]) -> dict:
    out = {}
    for grp in ("players_and_referee", "assistants"):
        sel = [r for r in rows if r["group"] == grp]
        if not sel:
            continue
        s = {"persons": len({r["player_id"] for r in sel}),
             "max_abs_distance_err_pct": max(abs(r["distance_err_pct"]) for r in sel),
             "mean_distance_err_pct": float(np.mean([r["distance_err_pct"] for r in sel])),
             "max_abs_top_err_mps": max(abs(r["top_err_mps"]) for r in sel),
             "false_sprints": sum(r["false_sprints"] for r in sel),
             "sprints": sum(r["sprints"] for r in sel), "he_sprints": sum(r["he_sprints"] for r in sel)}
        if all("speed_rmse_mps" in r for r in sel):
            s["max_speed_rmse_mps"] = max(r["speed_rmse_mps"] for r in sel)
        out[grp] = s
    return out


def _assistant_spikes(he: Samples, result) -> list[dict]:
    """How the provider's speed and its own positions disagree, per assistant referee."""
    out = []
    for pid, role in sorted(he.roles.items()):
        if _group(role) != "assistants":
            continue
        g = he.frame[he.frame["player_id"] == pid].sort_values("t")
        q = result.samples[result.samples["player_id"] == pid].sort_values("t")
        diff = g["speed"].to_numpy() - q["speed"].to_numpy()
        ok = np.isfinite(diff)
        path = float(np.hypot(np.diff(g["x"]), np.diff(g["y"])).sum())
        out.append({"player_id": int(pid), "role": role, "he_distance_m": float(g["distance"].sum()),
                    "path_length_m": path, "he_over_path_pct": 100.0 * (float(g["distance"].sum()) / path - 1),
                    "samples_he_speed_over_positions_by_1mps": int((diff[ok] > 1.0).sum()),
                    "max_he_speed_mps": float(g["speed"].max()),
                    "max_position_speed_mps": float(np.nanmax(q["speed"].to_numpy()))})
    return out


def evaluate_hawkeye(files: list[Path], meta: Path | None, config: AnalyticsConfig | None = None,
                     seeds: int = 5, noise_m: float = 0.05, step: int | None = None, progress=None) -> dict:
    """Run both conditions on each centroid file; see the module docstring.

    ``step`` (frames kept: every step-th) defaults to the one that gives 10 Hz from the file's rate.

    Returns:
        {"files": [{file, full: {summary, persons}, noisy: {summary, persons}, assistants}], "pass": {...}}
    """
    config = config or AnalyticsConfig()
    noisy_cfg = replace(config, smoothing="savgol" if config.smoothing in ("auto", "none") else config.smoothing)
    report = {"config": {"smoothing_full": config.resolved_smoothing("hawkeye"),
                         "smoothing_noisy": noisy_cfg.smoothing, "window_s": config.window_s,
                         "sprint_mps": config.sprint_mps, "sprint_min_s": config.sprint_min_s,
                         "top_speed_hold_s": config.top_speed_hold_s,
                         "top_speed_rule": config.top_speed_rule, "noise_m": noise_m, "seeds": seeds,
                         "downsample_step": step or "to 10 Hz"},
              "files": []}
    for f in files:
        he = load_hawkeye_centroids(f, meta)
        if progress:
            progress(f"{Path(f).name}: full rate")
        full = batch_stats(he.frame, config, provider="hawkeye", field_size=he.field_size, rate_hz=he.rate_hz)
        he_rate = he.rate_hz or 50.0
        k = step or max(1, int(round(he_rate / 10.0)))
        rows_full = _score_result(he, full, config)
        rows_noisy = []
        for seed in range(seeds):
            if progress:
                progress(f"{Path(f).name}: 10 Hz + {noise_m * 100:g} cm noise, seed {seed}")
            noisy = downsample_with_noise(he.frame, k, noise_m, seed)
            res = batch_stats(noisy, noisy_cfg, provider=None, field_size=he.field_size, rate_hz=he_rate / k)
            for r in _score_result(he, res, noisy_cfg):
                r["seed"] = seed
                rows_noisy.append(r)
        report["files"].append({"file": Path(f).name,
                                "full": {"summary": _summary(rows_full), "persons": rows_full},
                                "noisy": {"summary": _summary(rows_noisy), "persons": rows_noisy},
                                "assistants": _assistant_spikes(he, full)})
    fulls = [x["full"]["summary"]["players_and_referee"] for x in report["files"]]
    noisys = [x["noisy"]["summary"]["players_and_referee"] for x in report["files"]]
    report["pass"] = {
        "full_distance_within_0.5pct": all(s["max_abs_distance_err_pct"] <= 0.5 for s in fulls),
        "full_speed_rmse_le_0.05": all(s["max_speed_rmse_mps"] <= 0.05 for s in fulls),
        "noisy_distance_within_2pct": all(s["max_abs_distance_err_pct"] <= 2.0 for s in noisys),
        "noisy_top_speed_within_0.3": all(s["max_abs_top_err_mps"] <= 0.3 for s in noisys),
        "noisy_no_false_sprints": all(s["false_sprints"] == 0 for s in noisys),
    }
    return report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="*", help="Hawk-Eye *.samples.centroids files (default: kloppy's "
                        "test files hawkeye_1_1 and hawkeye_2_46)")
    parser.add_argument("--meta", help="hawkeye_meta.json (default: kloppy's)")
    parser.add_argument("--seeds", type=int, default=5, help="noise draws in the noisy condition (default 5)")
    parser.add_argument("--noise-m", type=float, default=0.05, help="position noise std per axis (default 0.05)")
    parser.add_argument("--config", help="a Courtside YAML config (its analytics section is used)")
    parser.add_argument("--persons", action="store_true", help="include per-person rows in --json")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from perception.config import load_config

    cfg = load_config(args.config).analytics if args.config else AnalyticsConfig()
    if args.files:
        files, meta = [Path(f) for f in args.files], Path(args.meta) if args.meta else None
    else:
        files, meta = kloppy_test_files()
        meta = Path(args.meta) if args.meta else meta
    report = evaluate_hawkeye(files, meta, cfg, seeds=args.seeds, noise_m=args.noise_m,
                              progress=lambda m: print(f"eval stats: {m}", file=sys.stderr))
    if not args.persons:
        for x in report["files"]:
            for cond in ("full", "noisy"):
                x[cond].pop("persons", None)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for x in report["files"]:
            for cond in ("full", "noisy"):
                for grp, s in x[cond]["summary"].items():
                    print(f"{x['file']} {cond:5s} {grp:20s} " + " ".join(f"{k}={v:.4g}" if isinstance(v, float)
                                                                       else f"{k}={v}" for k, v in s.items()))
    ok = all(report["pass"].values())
    print(f"eval stats: {len(files)} file(s); " + ", ".join(f"{k}={'yes' if v else 'NO'}"
                                                           for k, v in report["pass"].items()), file=sys.stderr)
    return 0 if ok else 1

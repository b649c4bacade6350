"""Bounds on what limits the fast model on MediaPipe 2D, with ground truth (a diagnosis, never a run-time path).

    python scripts/pose_mp_diag.py MP_SEQ [MP_SEQ ...] [--sim SIM_SEQ ...] [--model CKPT] [--json]

Per MediaPipe sequence (``pose2d_into_sequence.py`` output) it scores the model as ``courtside eval pose``
does (consistency check and bone fit on) and then with ground truth used as oracles:

- ``mirror``: every output skeleton relabelled left / right where that is closer to the truth;
- ``oracle2d``: every 2D joint more than ``--gross`` person heights from the projected truth zeroed;
- ``both``: the two together;
- ``check``: the pose stage's own 3D mirror check (`perception.pose.pose_mirror`), no ground truth
  (``base`` and the oracles are without it).

With ``--sim`` (the same frames with the simulated detector's 2D, in the same order) it also prints each
source's per-joint 2D error (median, share > ``--gross``, mean confidence of those) and the share of gross
joints by crop height in pixels, to tell MediaPipe's errors from the renders'.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from perception.pose.pose2d_flips import flip_left_right
from perception.skeleton import JOINT_NAMES

GROSS = 0.2


def per_player_mpjpe(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """(S,) mean joint error in mm over the joints with truth."""
    e = np.linalg.norm(pred - gt, axis=-1)
    return 1000 * np.nanmean(np.where(np.isfinite(gt).all(-1), e, np.nan), axis=1)


def projected_truth(data) -> tuple[np.ndarray, np.ndarray]:
    """(S, V, 15, 2) ground-truth joints projected into every view and (S, V) their pixel height."""
    uv = np.stack([np.stack([cam.project(j) for j in data.joints]) for cam in data.rig.cameras], axis=1)
    return uv, uv[..., 1].max(-1) - uv[..., 1].min(-1)


def joint_errors_2d(data) -> tuple[np.ndarray, np.ndarray]:
    """(S, V, 15) 2D error in person heights (NaN where the joint is not seen) and (S, V) crop heights."""
    uv, tall = projected_truth(data)
    e = np.linalg.norm(data.pose2d[..., :2] - uv, axis=-1) / np.maximum(tall, 1.0)[..., None]
    return np.where(data.pose2d[..., 2] > 0, e, np.nan), tall


def run_model(data, ckpt: str, pose2d: np.ndarray | None = None, mirror_check: bool = False,
              rate_hz: float = 5.0) -> np.ndarray:
    """Fitted joints (S, 15, 3) of ``eval pose``'s path (``pose2d``: replaces the set's 2D; the mirror
    check only with ``mirror_check``)."""
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.pose.model import PoseModel

    cfg = PoseConfig()
    cfg.mirror_check = "on" if mirror_check else "off"
    est = PoseEstimator(cfg, data.rig, PoseModel.load(ckpt))
    p2 = data.pose2d if pose2d is None else pose2d
    points = [data.player_points(i) for i in range(len(data))]
    raw, conf = est.estimate(points, data.centres, p2, data.boxes)
    raw, conf = est.unmirror_samples(raw, conf, data.player_keys(), data.frame_ids, data.boxes[:, :3], rate_hz)
    return est.fit_samples(raw, conf, data.player_keys(), data.frame_ids)


def bounds(data, ckpt: str, rate_hz: float) -> dict:
    """MPJPE (mm) of the model without the mirror check, with the mirror oracle, the 2D oracle, both, and
    with the check."""
    err2d, _ = joint_errors_2d(data)
    clean = np.array(data.pose2d, copy=True)
    clean[np.nan_to_num(err2d, nan=0.0) > GROSS] = 0.0
    base = run_model(data, ckpt, rate_hz=rate_hz)
    o2 = run_model(data, ckpt, clean, rate_hz=rate_hz)
    chk = run_model(data, ckpt, mirror_check=True, rate_hz=rate_hz)
    e = {"base": per_player_mpjpe(base, data.joints), "oracle2d": per_player_mpjpe(o2, data.joints),
         "check": per_player_mpjpe(chk, data.joints)}
    e["mirror"] = np.minimum(e["base"], per_player_mpjpe(flip_left_right(base), data.joints))
    e["both"] = np.minimum(e["oracle2d"], per_player_mpjpe(flip_left_right(o2), data.joints))
    mirrored = per_player_mpjpe(flip_left_right(base), data.joints) < e["base"]
    out = {k: round(float(np.nanmean(v)), 2) for k, v in e.items()}
    out["players"] = len(data)
    out["mirrored_players"] = int(mirrored.sum())
    worst = np.argsort(-e["base"])[: max(1, len(data) // 10)]
    out["worst10_base_mm"] = round(float(np.nanmean(e["base"][worst])), 1)
    out["worst10_mirrored"] = int(mirrored[worst].sum())
    return out


def joint_table(data) -> dict:
    """Per joint: median error, share > GROSS, mean confidence of the gross ones; gross share by crop height."""
    err, tall = joint_errors_2d(data)
    conf = data.pose2d[..., 2]
    rows = {}
    for j, name in enumerate(JOINT_NAMES):
        col, c = err[..., j], conf[..., j]
        g = np.nan_to_num(col, nan=0.0) > GROSS
        rows[name] = {"median": round(float(np.nanmedian(col)), 3), "gross": round(float(g.sum() / max(
            np.isfinite(col).sum(), 1)), 3), "conf_gross": round(float(c[g].mean()), 2) if g.any() else None}
    seen = np.isfinite(err)
    by_h = {}
    for lo, hi in ((0, 60), (60, 90), (90, 130), (130, 200), (200, 10_000)):
        m = seen & ((tall >= lo) & (tall < hi))[..., None]
        if m.any():
            by_h[f"{lo}-{hi}px"] = {"joints": int(m.sum()), "gross": round(float((err[m] > GROSS).mean()), 3)}
    posed = (conf.max(-1) > 0)
    return {"joints": rows, "by_height": by_h, "views_posed": int(posed.sum()),
            "gross_all": round(float((np.nan_to_num(err) > GROSS).sum() / max(seen.sum(), 1)), 3)}


def main(argv: list[str]) -> int:
    from perception.evaluation.pose import sequence_rates
    from perception.pose.samples import load_samples

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mp", nargs="+", help="sequences with MediaPipe 2D")
    ap.add_argument("--sim", nargs="*", default=[], help="the same frames with the simulated detector's 2D")
    ap.add_argument("--model", default="perception/pose/weights/fast.pt")
    ap.add_argument("--no-bounds", action="store_true", help="only the 2D tables")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    out = {}
    for k, path in enumerate(a.mp):
        data = load_samples(path)
        row = {"2d": joint_table(data)}
        if not a.no_bounds:
            row["mpjpe_mm"] = bounds(data, a.model, float(sequence_rates([path])[0]))
        if k < len(a.sim):
            row["2d_sim"] = joint_table(load_samples(a.sim[k]))
        out[path] = row
        print(f"{path}: {row.get('mpjpe_mm')}", file=sys.stderr)
    if a.json:
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

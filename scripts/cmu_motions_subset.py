"""Make the committed CMU motion subset (perception/sim/motions/) from BVH files of the CMU Graphics Lab
Motion Capture Database: keep only the joints body-15 needs (and their ancestors), resample to 30 Hz,
round the channels, and split by subject into ``train/``, ``val/`` and ``test/``.

    python scripts/cmu_motions_subset.py SRC_DIR --out perception/sim/motions --train 1,3,5,7 --test 2,6
    python scripts/cmu_motions_subset.py SRC131 --train "" --test "" --val 131   # the validation subject

SRC_DIR holds ``SSS_TT.bvh`` files (any depth). ``--gzip`` writes ``SS_TT.bvh.gz`` (the reader takes both).
A kept leaf keeps an End Site: the head's at the midpoint of the eyes, a foot's at its toe joint, a hand's at its middle finger's base (the first child otherwise).
Prints one JSON line per file and a summary; ``--json`` prints the summary alone.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from perception.sim.bvh import BvhMotion, _index, read_bvh, write_bvh

_END_CHILD = {"foot": ("{side}toebase",), "hand": ("{side}mid1",), "head": ("leye", "reye", "lefteye", "righteye")}


def _subject(path: Path) -> int:
    return int(path.stem.split("_")[0])


def _kept(bvh: BvhMotion) -> list[int]:
    """Indices (hierarchy order) of the body-15 joints and all their ancestors."""
    keep: set[int] = set()
    for k in _index(bvh).values():
        while k >= 0 and k not in keep:
            keep.add(k)
            k = int(bvh.parents[k])
    return sorted(keep)


def _rest_offset(bvh: BvhMotion, joint: int, desc: int) -> np.ndarray:
    """Rest-pose offset of descendant ``desc`` from ``joint`` (parent frame of each step: rest = no rotation)."""
    off = np.zeros(3)
    while desc != joint:
        off += bvh.offsets[desc]
        desc = int(bvh.parents[desc])
    return off


def _end_site(bvh: BvhMotion, j: int) -> np.ndarray:
    """End Site offset for a joint that becomes a leaf (module docstring)."""
    low = [n.lower().replace("_", "").removeprefix("ccbase") for n in bvh.names]
    part = next((p for p in _END_CHILD if low[j].endswith(p)), None)
    if part:
        want = {w.format(side=low[j][0]) for w in _END_CHILD[part]}
        hits = [k for k in range(len(low)) if low[k] in want and _is_below(bvh, k, j)]
        if hits:
            return np.mean([_rest_offset(bvh, j, k) for k in hits], axis=0)
    if j in bvh.end_sites:
        return bvh.end_sites[j]
    kids = [k for k in range(len(low)) if bvh.parents[k] == j]
    return bvh.offsets[kids[0]] if kids else np.zeros(3)


def _is_below(bvh: BvhMotion, k: int, j: int) -> bool:
    p = int(bvh.parents[k])
    while p >= 0:
        if p == j:
            return True
        p = int(bvh.parents[p])
    return False


def prune(bvh: BvhMotion, out: Path, rate_hz: float, decimals: int) -> dict:
    """Write the pruned, resampled copy of ``bvh`` to ``out``; returns a summary row."""
    keep = _kept(bvh)
    new = {old: i for i, old in enumerate(keep)}
    cols, start = [], 0
    for j, ch in enumerate(bvh.channels):
        if j in new:
            cols += list(range(start, start + len(ch)))
        start += len(ch)
    step = max(1, int(round(1.0 / (bvh.frame_time * rate_hz))))
    motion = bvh.motion[::step][:, cols]
    leaves = [j for j in keep if not any(int(bvh.parents[c]) == j for c in keep)]
    write_bvh(out, [bvh.names[j] for j in keep], [new.get(int(bvh.parents[j]), -1) for j in keep],
              bvh.offsets[keep], motion, bvh.frame_time * step, [bvh.channels[j] for j in keep],
              {new[j]: _end_site(bvh, j) for j in leaves}, decimals)
    return {"file": out.name, "frames": int(len(motion)), "rate_hz": round(1.0 / (bvh.frame_time * step), 3),
            "joints": len(keep), "bytes": out.stat().st_size}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("src", type=Path, help="directory of CMU BVH files named SSS_TT.bvh")
    ap.add_argument("--out", type=Path, default=Path("perception/sim/motions"))
    ap.add_argument("--train", default="1,3,5,7", help="training subjects (comma-separated numbers)")
    ap.add_argument("--test", default="2,6", help="held-out test subjects")
    ap.add_argument("--val", default="", help="validation subjects (kept whole; none trained on)")
    ap.add_argument("--skip", default="01_08,01_14", help="trials left out (SS_TT, comma-separated)")
    ap.add_argument("--rate-hz", type=float, default=30.0)
    ap.add_argument("--decimals", type=int, default=1)
    ap.add_argument("--gzip", action="store_true", help="write SS_TT.bvh.gz (gzip-compressed) files")
    ap.add_argument("--json", action="store_true", help="print only the summary as JSON")
    a = ap.parse_args(argv)
    split = {int(s): part for part, arg in (("train", a.train), ("val", a.val), ("test", a.test))
             for s in arg.split(",") if s}
    rows = []
    for f in sorted(a.src.rglob("*.bvh")):
        part = split.get(_subject(f))
        if part is None:
            continue
        (a.out / part).mkdir(parents=True, exist_ok=True)
        name = f"{_subject(f):02d}_{f.stem.split('_')[1]}"
        if name in a.skip.split(","):
            continue
        name += ".bvh.gz" if a.gzip else ".bvh"
        row = prune(read_bvh(f), a.out / part / name, a.rate_hz, a.decimals) | {"split": part}
        rows.append(row)
        if not a.json:
            print(json.dumps(row))
    summary = {p: {"files": sum(r["split"] == p for r in rows), "seconds": round(sum(r["frames"] / r["rate_hz"]
               for r in rows if r["split"] == p), 1), "bytes": sum(r["bytes"] for r in rows if r["split"] == p)}
               for p in ("train", "val", "test")}
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())

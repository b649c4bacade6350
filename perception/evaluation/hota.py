"""Multi-object tracking metrics through the ``trackeval`` package's metric classes (no files).

HOTA / DetA / AssA / LocA (TrackEval's HOTA), MOTA / MOTP / IDSW (CLEAR) and IDF1 (Identity) are
computed from per-frame ground-truth ids, tracker ids and a gt x tracker similarity in [0, 1]. Ids of
any value are remapped to 0..N-1 per sequence, as TrackEval's metric classes require. Combined results
over several sequences are recomputed from pooled counts (TrackEval's ``combine_sequences``), not
averaged.

    seq = SequenceData("s1", gt_ids=[...], tracker_ids=[...], similarity=[...])
    result = evaluate([seq])          # MetricsResult: .combined["HOTA"], .per_sequence["s1"]["MOTA"]

All reported scores are percentages (0..100), like TrackEval's printed tables; counts are integers.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from perception.errors import CourtsideError, PipelineError

__all__ = ["SequenceData", "MetricsResult", "evaluate", "to_trackeval", "METRIC_KEYS"]

METRIC_KEYS = ("HOTA", "DetA", "AssA", "LocA", "DetRe", "DetPr", "AssRe", "AssPr", "MOTA", "MOTP", "IDSW",
               "IDF1", "IDP", "IDR", "MT", "ML", "Frag", "CLR_TP", "CLR_FN", "CLR_FP", "num_gt_dets",
               "num_tracker_dets", "num_gt_ids", "num_tracker_ids", "num_timesteps")


TRACKEVAL_MISSING = "trackeval is not installed: pip install 'courtside[eval]' (or ./run.sh, which installs it)"


def _metric_classes():
    # trackeval prints a warning about optional datasets (BURST/pycocotools) on import: keep stdout clean.
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            from trackeval.metrics import CLEAR, HOTA, Identity
    except ImportError:
        raise CourtsideError(TRACKEVAL_MISSING) from None
    return HOTA(), CLEAR({"THRESHOLD": 0.5, "PRINT_CONFIG": False}), Identity({"THRESHOLD": 0.5,
                                                                               "PRINT_CONFIG": False})


@dataclass
class SequenceData:
    """One sequence's matching input: per frame the gt ids, the tracker ids and their similarity."""

    name: str
    gt_ids: list[np.ndarray] = field(default_factory=list)  # per frame (G_t,) int64, any id values
    tracker_ids: list[np.ndarray] = field(default_factory=list)  # per frame (T_t,) int64
    similarity: list[np.ndarray] = field(default_factory=list)  # per frame (G_t, T_t) float in [0, 1]

    def append(self, gt_ids: np.ndarray, tracker_ids: np.ndarray, similarity: np.ndarray) -> None:
        """Add one frame."""
        self.gt_ids.append(np.asarray(gt_ids, dtype=np.int64).ravel())
        self.tracker_ids.append(np.asarray(tracker_ids, dtype=np.int64).ravel())
        self.similarity.append(np.asarray(similarity, dtype=np.float64).reshape(len(self.gt_ids[-1]),
                                                                                len(self.tracker_ids[-1])))


@dataclass
class MetricsResult:
    """Scores per sequence and combined (percentages; counts as integers)."""

    per_sequence: dict[str, dict[str, float]]
    combined: dict[str, float]


def to_trackeval(seq: SequenceData) -> dict:
    """TrackEval's per-sequence data dict, ids remapped to 0..N-1.

    Raises:
        PipelineError: when the per-frame lists differ in length or a similarity has the wrong shape
            or values outside [0, 1].
    """
    n = len(seq.gt_ids)
    if len(seq.tracker_ids) != n or len(seq.similarity) != n:
        raise PipelineError("evaluation", f"sequence '{seq.name}': gt_ids, tracker_ids and similarity "
                            f"must have one entry per frame ({n}, {len(seq.tracker_ids)}, {len(seq.similarity)})")
    gt_all = np.unique(np.concatenate(seq.gt_ids)) if n else np.zeros(0, np.int64)
    tr_all = np.unique(np.concatenate(seq.tracker_ids)) if n else np.zeros(0, np.int64)
    gt_ids, tr_ids, sims = [], [], []
    for t in range(n):
        g, k, s = seq.gt_ids[t], seq.tracker_ids[t], np.asarray(seq.similarity[t], dtype=np.float64)
        if s.shape != (len(g), len(k)):
            raise PipelineError("evaluation", f"sequence '{seq.name}' frame {t}: similarity shape {s.shape} "
                                f"!= ({len(g)}, {len(k)})")
        if s.size and (not np.all(np.isfinite(s)) or s.min() < 0 or s.max() > 1):
            raise PipelineError("evaluation", f"sequence '{seq.name}' frame {t}: similarity outside [0, 1]")
        if len(np.unique(g)) != len(g) or len(np.unique(k)) != len(k):
            raise PipelineError("evaluation", f"sequence '{seq.name}' frame {t}: an id appears twice")
        gt_ids.append(np.searchsorted(gt_all, g).astype(int))
        tr_ids.append(np.searchsorted(tr_all, k).astype(int))
        sims.append(s)
    return {
        "seq": seq.name,
        "num_timesteps": n,
        "num_gt_ids": int(len(gt_all)),
        "num_tracker_ids": int(len(tr_all)),
        "num_gt_dets": int(sum(len(g) for g in gt_ids)),
        "num_tracker_dets": int(sum(len(k) for k in tr_ids)),
        "gt_ids": gt_ids,
        "tracker_ids": tr_ids,
        "similarity_scores": sims,
    }


def _summary(hota: dict, clear: dict, ident: dict, data: dict | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for key in ("HOTA", "DetA", "AssA", "LocA", "DetRe", "DetPr", "AssRe", "AssPr"):
        out[key] = float(np.mean(hota[key]) * 100)
    for key in ("MOTA", "MOTP"):
        out[key] = float(clear[key] * 100)
    for key in ("IDSW", "MT", "ML", "Frag", "CLR_TP", "CLR_FN", "CLR_FP"):
        out[key] = int(clear[key])
    for key in ("IDF1", "IDP", "IDR"):
        out[key] = float(ident[key] * 100)
    if data is not None:
        for key in ("num_gt_dets", "num_tracker_dets", "num_gt_ids", "num_tracker_ids", "num_timesteps"):
            out[key] = int(data[key])
    return out


def evaluate(sequences: Sequence[SequenceData]) -> MetricsResult:
    """HOTA, CLEAR and Identity metrics per sequence and combined.

    Args:
        sequences: one or more sequences (names must be unique).

    Returns:
        MetricsResult with percentages (HOTA, DetA, AssA, LocA, MOTA, MOTP, IDF1, ...) and counts (IDSW, ...).

    Raises:
        PipelineError: on malformed input (see ``to_trackeval``) or duplicate sequence names.
    """
    if not sequences:
        raise PipelineError("evaluation", "no sequences to evaluate")
    names = [s.name for s in sequences]
    if len(set(names)) != len(names):
        raise PipelineError("evaluation", f"duplicate sequence names in {names}")
    hota_m, clear_m, id_m = _metric_classes()
    res_h, res_c, res_i, per_seq = {}, {}, {}, {}
    totals = {"num_gt_dets": 0, "num_tracker_dets": 0, "num_gt_ids": 0, "num_tracker_ids": 0, "num_timesteps": 0}
    for seq in sequences:
        data = to_trackeval(seq)
        with contextlib.redirect_stdout(io.StringIO()):
            res_h[seq.name] = hota_m.eval_sequence(data)
            res_c[seq.name] = clear_m.eval_sequence(data)
            res_i[seq.name] = id_m.eval_sequence(data)
        per_seq[seq.name] = _summary(res_h[seq.name], res_c[seq.name], res_i[seq.name], data)
        for key in totals:
            totals[key] += data[key]
    with contextlib.redirect_stdout(io.StringIO()):
        comb = _summary(hota_m.combine_sequences(res_h), clear_m.combine_sequences(res_c),
                        id_m.combine_sequences(res_i), None)
    comb.update(totals)
    return MetricsResult(per_seq, comb)

"""List the full method's id errors on cached tracking sequences: id changes and lost exits.

    python scripts/tracking_errors.py CACHE SOURCE... [--encoder histogram|cnn] [--set FIELD=VALUE ...]

CACHE is a ``courtside eval tracking --cache DIR`` folder that already holds the sources (geometric
detector). For every on-court ground-truth player, each change of the tracker id matched to him (distance
similarity >= 0.5) is printed with its frame, whether the id is new, an earlier one of his, or one that
belonged first to another player (``swap``), and how far the nearest other player stood; then every exit the statistic
of ``perception.evaluation.tracking.regain_statistics`` counts as lost (``exit_records``), with the ids
before and after.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np

from perception.evaluation.tracking import _match, exit_records, similarity_matrix
from perception.tools.tracking.benchmark import cached_source, track_sequence
from perception.tools.tracking.cli_eval import _base_config
from perception.tracking.config import ablation_config


def _assignments(run, outs) -> list[dict[int, int]]:
    """Per frame {player: tracker id} of the matched on-court players."""
    assigned = []
    for gt, out in zip(run.gts, outs, strict=True):
        ids = np.asarray(gt.player_ids)
        on = np.asarray(gt.on_court, dtype=bool)
        assigned.append({int(ids[i]): int(out.ids[j]) for i, j in _match(similarity_matrix(gt.boxes, out.boxes))
                         if on[i]})
    return assigned


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cache", help="the --cache folder of courtside eval tracking")
    ap.add_argument("sources", nargs="+", help="sources as given to courtside eval tracking")
    ap.add_argument("--encoder", default="histogram", choices=("histogram", "cnn"))
    ap.add_argument("--set", action="append", default=[], dest="overrides", metavar="FIELD=VALUE",
                    help="tracking config override, as for courtside eval tracking")
    args = ap.parse_args(argv)
    base = _base_config(args.overrides)
    for src in args.sources:
        run = cached_source(args.cache, src, "geometric", args.encoder)
        cfg = dataclasses.replace(ablation_config("full", base), roster_size=run.roster_size())
        outs, _, _ = track_sequence(run, cfg)
        assigned = _assignments(run, outs)
        owner: dict[int, tuple[int, int]] = {}  # tracker id -> (player, frame) it was first matched to
        last: dict[int, int] = {}
        for f, (gt, frame) in enumerate(zip(run.gts, assigned, strict=True)):
            ids = [int(i) for i in gt.player_ids]
            for p, t in frame.items():
                owner.setdefault(t, (p, f))
                if p in last and last[p] != t:
                    xy = np.asarray(gt.boxes)[:, :2]
                    d = np.hypot(*(xy - xy[ids.index(p)]).T)
                    d[ids.index(p)] = np.inf
                    first_p, first_f = owner[t]
                    kind = ("new id" if first_f == f else "an earlier id of his") if first_p == p else \
                        f"swap (first p{first_p}'s)"
                    print(f"{src}: frame {f} p{p} id {last[p]} -> {t} {kind}, nearest player {d.min():.2f} m")
                last[p] = t
        for r in exit_records(run.gts, outs):
            if not r.kept:
                print(f"{src}: exit LOST p{r.player} out at frame {r.exit_frame} at ({r.exit_xy[0]:.1f}, "
                      f"{r.exit_xy[1]:.1f}), back at {r.back_frame}, id before {r.before}, after {r.after}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

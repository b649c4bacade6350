"""The kit team of each recorded sample, and the cross-team swaps it shows undone (``eval stats-e2e``; ``--no-kit-swaps``).

Each sample's kit team is its track's recorded team at its frame (``TeamClassifier.recorded_team``: the
classifier the team figures use — the team sheet's kit colours when one is given, else the roster rule —
fed each frame's torso colours); ``perception.identity.kit_swaps`` undoes the swaps it shows.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from perception.identity.kit_swaps import KitSwapConfig, undo_kit_swaps

__all__ = ["sample_kits", "kit_swap_step"]


def sample_kits(
    samples: pd.DataFrame, tracks: list, run, rate_hz: float, team_config, sheet=None
) -> np.ndarray:
    """Per sample (t, track_id) the recorded kit team of its track at its frame (-1: none known)."""
    from perception.analytics.teams import TEAM_UNKNOWN, TeamClassifier
    from perception.analytics.teams_eval import frame_colours, frame_positions
    from perception.geometry.courts import get_court

    if not any(run.crops):
        return np.full(len(samples), TEAM_UNKNOWN, np.int64)
    clf = (
        TeamClassifier(team_config)
        if sheet is None
        else TeamClassifier.from_sheet(sheet, team_config, court=get_court(run.court))
    )
    for tr, crops in zip(tracks, run.crops, strict=True):
        clf.observe(frame_colours(tr, crops), frame_positions(tr))
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    return np.array(
        [
            clf.recorded_team(int(t), int(f) + 1)
            for t, f in zip(samples["track_id"].to_numpy(), frame, strict=True)
        ],
        np.int64,
    )


def kit_swap_step(config: KitSwapConfig, tracks: list, run, rate_hz: float, team_config, sheet=None):
    """A recorded-correction step: samples -> (samples with the kit swaps undone, the swaps as dicts)."""

    def step(samples: pd.DataFrame) -> tuple[pd.DataFrame, list[dict]]:
        kit = sample_kits(samples, tracks, run, rate_hz, team_config, sheet)
        out, found = undo_kit_swaps(samples, kit, rate_hz, config)
        return out, [
            {
                "identities": [s.ident_a, s.ident_b],
                "from_s": round(s.first / rate_hz, 1),
                "to_s": round(s.last / rate_hz, 1),
            }
            for s in found
        ]

    return step

"""Officials from a team sheet's head count: the tracks most like officials, at most as many as it lists.

Kit colour alone cannot keep officials out of a team dressed like them, nor a player whose kit reads dark
out of the officials. A team sheet that lists ``count`` officials bounds them: each frame the live tracks
(seen in the last ``live_frames`` frames) are scored by how official they look, the larger of

- the faded share of their frames on or outside the boundary lines (assistant referees run the touchlines;
  players rarely stand on them), and
- where their colour lies between the two teams' kits and the officials' — ``d_team / (d_team + d_off)``
  of the median of their latest crops, 0.5 halfway — with the officials' kit measured on the tracks that
  stay on the lines (the assistant referees), else the colour cluster named officials, else the sheet's
  (not used when the sheet's officials' kit is within ``official_gap`` of a team's: the sheet says that
  team dresses like them);

and the ``count`` highest-scored tracks scoring at least ``min_score`` are the officials; every other track
keeps its team vote between the two teams and is never an official.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LineEvidence", "colour_scores", "official_centre", "pick_officials", "on_line"]


@dataclass
class LineEvidence:
    """A track's faded count of frames on or outside the boundary lines."""

    line: float = 0.0  # faded count of frames on or outside the lines
    frames: float = 0.0  # faded count of frames with a position
    last: int = -1  # the last frame the track was seen

    def share(self) -> float:
        return self.line / self.frames if self.frames > 0 else 0.0


def on_line(court, xy, margin_m: float) -> bool:
    """Whether ``xy`` is on a boundary line or outside the playing area (within ``margin_m`` of the edge)."""
    return not bool(court.contains(np.asarray(xy, np.float64).reshape(1, 2), -margin_m)[0])


def official_centre(colours: dict[int, np.ndarray], lines: dict[int, float], fallback: np.ndarray | None,
                    min_share: float = 0.8) -> np.ndarray | None:
    """The officials' kit: the median colour of the tracks on the lines at least ``min_share`` of their frames,
    else ``fallback``."""
    on = [colours[t] for t, s in lines.items() if s >= min_share and t in colours]
    return np.median(np.stack(on), axis=0) if on else fallback


def colour_scores(colours: dict[int, np.ndarray], teams: np.ndarray, official: np.ndarray | None) -> dict[int, float]:
    """track -> ``d_team / (d_team + d_off)`` of its colour (``teams``: (2, 3) the teams' centres)."""
    if official is None or not colours:
        return {}
    out = {}
    for tid, c in colours.items():
        d_team = float(np.min(np.linalg.norm(teams - c, axis=1)))
        d_off = float(np.linalg.norm(official - c))
        out[tid] = d_team / (d_team + d_off) if d_team + d_off > 0 else 0.5
    return out


def pick_officials(scores: dict[int, float], count: int, min_score: float) -> set[int]:
    """The ``count`` best-scored track ids scoring at least ``min_score``."""
    ranked = sorted((s, t) for t, s in scores.items() if s >= min_score)
    return {t for _s, t in ranked[-count:]} if count > 0 else set()

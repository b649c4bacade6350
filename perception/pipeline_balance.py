"""How much of the pose stage's back-projection the detection side takes in the overlapped loop.

In ``Pipeline.run`` with ``PipelineOptions.overlap`` the caller's thread detects and tracks frame k + 1 while a
worker thread runs the pose stage of frame k; a frame then takes as long as the longer of the two. On a
football frame the pose side is the longer (about 85 against 50 CPU ms on this project's 2-core VM), and the
heatmap back-projection is each player's own work, so the detection side back-projects the first ``players``
main-route players of its frame (`PoseEstimator.prepare_heat`) and the pose side the rest: the volumes, and
so every output, are the same however the players are shared.

``HeatShare`` picks that number from each side's CPU time on its own thread (``time.thread_time``, which a
loaded machine distorts less than the wall clock): after each frame the share of players moves by half the
gap between the two sides over the measured back-projection time per player, so the sides converge to equal
CPU; an exponential average keeps a single slow frame from moving it far.
"""

from __future__ import annotations

__all__ = ["HeatShare"]


class HeatShare:
    """The fraction of a frame's main-route players whose heatmaps the detection side back-projects."""

    def __init__(self, start: float = 0.5, smooth: float = 0.3):
        self.fraction = float(start)  # of the frame's players, in [0, 1]
        self.smooth = float(smooth)  # weight of the newest frame in the averages
        self.per_player_s: float | None = None  # back-projection CPU seconds per player (average)
        self.gap_s = 0.0  # pose side minus detection side, CPU seconds (average)

    def players(self, n: int) -> int:
        """How many of a frame's ``n`` main-route players the detection side takes."""
        return max(0, min(n, round(self.fraction * n)))

    def update(self, n: int, taken: int, heat_s: float, front_s: float, back_s: float) -> None:
        """Learn from one frame: ``n`` main-route players, ``taken`` of them back-projected on the detection
        side in ``heat_s`` CPU seconds; ``front_s`` / ``back_s`` the two sides' CPU seconds of that frame."""
        a = self.smooth
        if taken > 0 and heat_s > 0:
            p = heat_s / taken
            self.per_player_s = p if self.per_player_s is None else (1 - a) * self.per_player_s + a * p
        self.gap_s = (1 - a) * self.gap_s + a * (back_s - front_s)
        if self.per_player_s is None or n <= 0:
            return
        step = self.gap_s / (2.0 * self.per_player_s * n)  # moving k players moves each side by k p
        self.fraction = min(1.0, max(0.0, self.fraction + a * step))

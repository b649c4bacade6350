"""Configuration of the live kit-colour teams (section ``teams`` of `perception.config.CourtsideConfig`).

Kept apart from ``perception.analytics.teams_live`` so that loading a config does not import OpenCV.
"""

from __future__ import annotations

from dataclasses import dataclass

from perception.errors import ConfigError

__all__ = ["LiveTeamsConfig", "OFFICIALS_MODES"]

OFFICIALS_MODES = ("auto", "yes", "no")


@dataclass(frozen=True)
class LiveTeamsConfig:
    # kit-colour teams on live perception streams (`serve --perception`, `demo`, live rigs): each track's torso
    # colour from its camera crops, clustered into two teams + officials (perception.analytics.teams) in a
    # worker thread; the stream's roster gets each player's team and kit colour, officials leave the Stats
    live: bool = True
    sample_every: int = 3  # frames between two colour samples of one track (tracks staggered by id)
    views: int = 3  # crops per sample: the track's largest unhidden camera views
    queue_frames: int = 8  # frames of samples waiting for the worker thread; one more is dropped (counted)
    # "auto": the colours decide (a simulated game: whether its roster has officials); "yes": there are
    # officials (three colour groups); "no": the game has none (a far third colour group is no one)
    officials: str = "auto"
    kit_step: int = 12  # a team's kit colour is announced again when a channel (0..255) moved this much
    # a team sheet's officials: while fewer tracks hold their places than it lists, the tracks next in line for
    # an empty place show no team rather than their team vote (an official whose kit reads between the teams')
    official_doubt: bool = True
    # > 0: a track that held an official place since its last side change point ranks this far ahead for that
    # doubt (teams.official_doubt_lead of TeamConfig; 0: off; 0.2 measured on the tuning games, not kept)
    official_doubt_lead: float = 0.0
    # the live classifier's teams.refit_step (TeamConfig): 1 = each refit's centres taken whole (the recorded
    # teams move 0.2 of the way; live, 0.2 put one track on procedural 401 wrong for 3 s: not measured better)
    refit_step: float = 1.0

    def __post_init__(self) -> None:
        if self.sample_every < 1:
            raise ConfigError("teams.sample_every", f"must be >= 1, got {self.sample_every!r}")
        if self.views < 1:
            raise ConfigError("teams.views", f"must be >= 1, got {self.views!r}")
        if self.queue_frames < 1:
            raise ConfigError("teams.queue_frames", f"must be >= 1, got {self.queue_frames!r}")
        if self.officials not in OFFICIALS_MODES:
            raise ConfigError("teams.officials", f"must be one of {', '.join(OFFICIALS_MODES)}, got {self.officials!r}")
        if not self.official_doubt_lead >= 0:
            raise ConfigError("teams.official_doubt_lead", f"must be >= 0, got {self.official_doubt_lead!r}")
        if not 0 < self.refit_step <= 1:
            raise ConfigError("teams.refit_step", f"must be in (0, 1], got {self.refit_step!r}")
        if not 0 <= self.kit_step <= 255:
            raise ConfigError("teams.kit_step", f"must be in 0..255, got {self.kit_step!r}")

    def team_officials(self) -> bool | None:
        """``TeamConfig.officials`` of this mode (None: the colours decide)."""
        return {"auto": None, "yes": True, "no": False}[self.officials]

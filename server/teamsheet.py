"""A team sheet on a live stream (``courtside serve`` / ``demo --team-sheet FILE``, docs/FORMAT.md §5).

``with_roster_size`` puts the sheet's head count (players and officials) into the perception loop's config
(the tracker's and the identity layer's roster cap) before the source is built; ``TeamSheetSource`` wraps
the built source: its Hello roster gets the sheet's names, numbers, teams and kit colours for the ids the
sheet binds (on a perception stream: player identities), and the sheet's officials are left out of every
Stats message (no player or team total includes them; their tracks stay in the Frames). The sheet's own
limits and thresholds of each bound player (``max_speed``, ``max_accel``, ``hsr_speed``, ``accel_threshold``)
go to the stream's stats engine (``GameInfo.player_profiles``; on a perception stream, the perception loop's
engine too), so a stream's Stats use the per-player thresholds ``courtside stats --team-sheet`` uses.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterator

from perception.analytics.teamsheet import TeamSheet, roster_entries, without_officials
from perception.errors import CourtsideError
from server.source import LiveSource, LiveState

__all__ = ["TeamSheetSource", "load_sheet", "with_roster_size", "with_team_sheet"]

log = logging.getLogger(__name__)


def load_sheet(path: str | None) -> TeamSheet | None:
    """The team sheet at ``path`` (None: no sheet). Raises DataSourceError naming the file and field."""
    if not path:
        return None
    from perception.analytics.teamsheet import load_team_sheet

    return load_team_sheet(path)


def with_team_sheet(source: LiveSource, sheet: TeamSheet | None) -> LiveSource:
    """``source`` with ``sheet`` applied (``TeamSheetSource``), or ``source`` itself without a sheet."""
    return source if sheet is None else TeamSheetSource(source, sheet)


def with_roster_size(config, sheet: TeamSheet | None):
    """``config`` (None: the defaults) with ``tracking.roster_size`` = the sheet's head count, unless the
    config sets one; unchanged (None stays None) without a sheet."""
    if sheet is None or not sheet.roster_size:
        return config
    from perception.config import CourtsideConfig

    config = config or CourtsideConfig()
    if config.tracking.roster_size:
        return config
    return dataclasses.replace(config, tracking=dataclasses.replace(config.tracking, roster_size=sheet.roster_size))


class TeamSheetSource(LiveSource):
    """``inner`` with ``sheet`` applied (see the module docstring); everything else is the inner source's."""

    def __init__(self, inner: LiveSource, sheet: TeamSheet):
        self.inner = inner
        self.sheet = sheet
        inner.team_sheet = sheet  # a perception source's live kit-colour teams: the sheet's kits, its bound ids win
        self.realtime = inner.realtime
        own = {**inner.info.player_profiles, **sheet.profiles()}
        self.info = dataclasses.replace(inner.info, profiles=roster_entries(sheet, inner.info.profiles),
                                        player_max_mps={**inner.info.player_max_mps, **sheet.max_speeds()},
                                        player_profiles=own)
        _to_perception_stats(inner, self.info)
        if inner.info.hello is not None:  # a replay announces its recorded Hello: the sheet's roster goes over it
            self.info.hello = _hello_with_roster(inner.info.hello, sheet)
        self._engine = None

    @property
    def errors(self) -> int:
        return self.inner.errors

    def states(self) -> Iterator[LiveState]:
        return self._filtered(self.inner.states())

    def __getattr__(self, name: str):
        inner = self.__dict__.get("inner")
        if inner is None or name.startswith("__"):
            raise AttributeError(name)
        attr = getattr(inner, name)
        if name == "seek":  # a replay's Seek: the states after it are filtered too
            return lambda *a, **kw: self._filtered(attr(*a, **kw))
        return attr

    def _filtered(self, states) -> Iterator[LiveState]:
        officials = self.sheet.official_ids()
        for st in states:
            if officials:
                if st.stats is None:  # a ground-truth source: the stats the runner would compute, here
                    st.stats = self._stats(st)
                st.stats = without_officials(st.stats, self.sheet)
            yield st

    def _stats(self, st: LiveState):
        from server.livestats import engine_for

        for _ in range(2):
            if self._engine is None:
                self._engine = engine_for(self.info)
            try:
                return self._engine.step(st.tracks)
            except CourtsideError as exc:  # a looped or sought source starts again: so do its stats
                log.info("team sheet stats restarted (%s)", exc)
                self._engine = None
        return {}


def _to_perception_stats(inner: LiveSource, info) -> None:
    """The players' own maxima and thresholds into the stats engine of ``inner``'s perception loop, if it has
    one (its Stats are the loop's own; its lanes take their thresholds when a player first appears)."""
    engine = getattr(getattr(inner, "pipeline", None), "stats", None)
    if engine is None or not hasattr(engine, "player_profiles"):
        return
    engine.player_profiles = {**engine.player_profiles, **info.player_profiles}
    engine.player_max = {**engine.player_max, **{int(k): float(v) for k, v in info.player_max_mps.items()}}


def _hello_with_roster(hello, sheet: TeamSheet):
    """A copy of a recorded Hello with the sheet's bound entries over (or added to) its roster."""
    from server import codec

    out = type(hello)()
    out.CopyFrom(hello)
    bound, kits = sheet.bound(), sheet.kits_rgb
    for m in out.roster:
        e = bound.pop(int(m.player_id), None)
        if e is not None:
            m.team, m.number, m.name = e.team, e.number, e.name
            if e.team in kits:
                m.kit_rgb = codec.rgb_from_bgr(kits[e.team][::-1])
    out.roster.extend(codec.encode_profiles(roster_entries(TeamSheet(list(bound.values()), kits_rgb=kits))))
    return out

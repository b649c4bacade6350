"""The procedural game's players: roster, per-player state and leaving the court and coming back (parts of
``perception.sim.procedural.ProceduralMotion``).

Now and then a player leaves by 1-3.3 m beyond a sideline or baseline, waits 0.5-3 s and comes back,
either across the same edge or, walking round a corner, across another edge.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception.sim.motion import ACTION_STAND, TEAM_OFFICIAL, PlayerInfo

__all__ = ["CourtExits", "Agent", "make_roster"]


def make_roster(teams: list[int], rng: np.random.Generator) -> list[PlayerInfo]:
    """Ids 1..N and shirt numbers (distinct within a team, 0 for officials) in the random stream's order."""
    roster = []
    used: dict[int, set] = {0: set(), 1: set(), TEAM_OFFICIAL: set()}
    for i, team in enumerate(teams):
        pool = [n for n in range(0, 100) if n not in used[team]]
        number = int(pool[rng.integers(0, min(len(pool), 40))]) if team != TEAM_OFFICIAL else 0
        used[team].add(number)
        roster.append(PlayerInfo(player_id=i + 1, team=team, number=number))
    return roster


@dataclass
class Agent:
    """Decision state of one simulated person (positions live in the vectorised arrays)."""

    index: int
    team: int
    slot: int = 0
    mode: str = "game"  # game | screen | cut | rebound | exit | reenter
    waypoints: list = field(default_factory=list)
    wait_until: float = 0.0
    mode_until: float = 0.0
    retarget_at: float = 0.0
    exit_at: float = 1e9
    exit_kind: str = "same"
    screen_index: int = -1
    screen_side: float = 1.0
    action: int = ACTION_STAND
    action_until: float = 0.0
    jitter: np.ndarray = field(default_factory=lambda: np.zeros(2))

    @property
    def out(self) -> bool:
        """Off the court on purpose (leaving, waiting outside or coming back)."""
        return self.mode in ("exit", "reenter")


class CourtExits:
    """The exit behaviour; the host class provides the court, the random stream and the dynamic state."""

    JOG_MPS = 3.0  # the host's jog speed (a floor while going round a corner)

    def _plan_exit(self, ag: Agent, t: float) -> None:
        """Leave the court by 1-4 m; come back across the same edge or, round a corner, another one."""
        rng = self._rng
        i = ag.index
        hl, hw = self.court.half_length, self.court.half_width
        p = self._pos[i]
        ag.exit_kind = "same" if rng.random() < 0.5 else "other"
        ag.mode_until = t + 10.0  # give up the walk outside after this (come back at once)
        depth = float(rng.uniform(1.0, 3.3))
        sx = 1.0 if p[0] >= 0 else -1.0
        sy = 1.0 if p[1] >= 0 else -1.0
        side = rng.random() < 0.6  # leave over the sideline (else the baseline)
        if ag.exit_kind == "same":
            if side:
                q = np.array([np.clip(p[0] + rng.normal(0, 2.0), -hl + 1, hl - 1), sy * (hw + depth)])
            else:
                qy = float(np.clip(p[1] + rng.normal(0, 1.5), -hw + 1, hw - 1))
                for x, y, _z0, _z1, _rad in self.court.posts:  # not into a backboard post
                    if abs(sx * (hl + depth) - x) < 1.0 and abs(qy - y) < 1.0:
                        qy = y + (1.0 if qy >= y else -1.0)
                q = np.array([sx * (hl + depth), qy])
            ag.waypoints = [q]
        else:  # round the nearest corner (sx, sy)
            c = np.array([sx * hl, sy * hw])
            d2 = float(rng.uniform(1.0, 3.3))
            if side:
                q1 = c + np.array([-sx * rng.uniform(1.0, 3.0), sy * depth])
                q3 = c + np.array([sx * d2, -sy * rng.uniform(1.5, 3.5)])
            else:
                q1 = c + np.array([sx * depth, -sy * rng.uniform(1.0, 3.0)])
                q3 = c + np.array([-sx * rng.uniform(1.5, 3.5), sy * d2])
            q2 = c + np.array([sx * max(depth, d2) * 0.8, sy * max(depth, d2) * 0.8])
            ag.waypoints = [q1, q2, q3]
        ag.wait_until = -1.0
        ag.mode = "exit"
        self._target[i] = ag.waypoints[0]
        self._goal_speed[i] = self._speed("jog" if rng.random() < 0.7 else "run", i)

    def _step_exit(self, ag: Agent, t: float) -> None:
        rng = self._rng
        i = ag.index
        self._focus[i] = self._ball
        if ag.waypoints and t >= ag.mode_until:  # stuck outside (blocked): come back now
            ag.waypoints = []
            ag.wait_until = t
        if ag.waypoints:
            if np.hypot(*(self._pos[i] - ag.waypoints[0])) < 0.5:
                ag.waypoints.pop(0)
                if not ag.waypoints:
                    ag.wait_until = t + float(rng.uniform(0.5, 3.0))
                    self._target[i] = self._pos[i].copy()
                    self._goal_speed[i] = 0.0
            if ag.waypoints:
                self._target[i] = ag.waypoints[0]
                if len(ag.waypoints) == 2:  # going round the corner
                    self._goal_speed[i] = max(self._goal_speed[i], self.JOG_MPS)
                return
        if ag.mode == "reenter":  # straight back over the line, then into the game
            if self.court.contains(self._pos[i][None], margin=-1.0)[0] or t >= ag.mode_until:
                ag.mode, ag.retarget_at = "game", t
            return
        if t >= ag.wait_until:  # come back
            ag.mode = "reenter"
            ag.mode_until = t + 6.0
            ag.exit_at = t + float(rng.exponential(25.0)) + 8.0
            back = np.clip(self._pos[i], (-self.court.half_length + 2.5, -self.court.half_width + 2.5),
                           (self.court.half_length - 2.5, self.court.half_width - 2.5))
            self._target[i] = back
            self._goal_speed[i] = self._speed("run", i)

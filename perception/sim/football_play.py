"""Football behaviour of the procedural game (a mixin of ``ProceduralMotion``).

Each team keeps a 4-4-2 block whose x follows a simulated ball and whose depth shifts forward when
in possession; the player of each team nearest to the ball goes to it (carrier / presser); now and
then that player jumps for a header. Officials: a referee running a diagonal behind and beside the
play and two assistants just outside the touchlines, level with the play in their half.
"""

from __future__ import annotations

import numpy as np

from perception.sim.motion import ACTION_JUMP

__all__ = ["FootballPlay"]


class FootballPlay:
    """Decisions of football players and officials; needs the state of ``ProceduralMotion``."""

    # football: a 4-4-2 block per team (depth from own goal line as a fraction of the length, width fraction)
    _FORMATION = np.array([(0.04, 0.0), (0.22, 0.33), (0.2, 0.11), (0.2, -0.11), (0.22, -0.33), (0.45, 0.33),
                           (0.42, 0.11), (0.42, -0.11), (0.45, -0.33), (0.66, 0.12), (0.66, -0.12),
                           (0.55, 0.0)])

    def _step_football(self, ag, t: float, attacking: bool) -> None:
        rng = self._rng
        i = ag.index
        hl, hw = self.court.half_length, self.court.half_width
        d = self._attack_dir[ag.team]
        self._focus[i] = self._ball
        slot = ag.slot % len(self._FORMATION)
        depth, width = self._FORMATION[slot]
        shift = 0.10 if attacking else -0.05
        if slot == 0 and ag.slot < len(self._FORMATION):  # goalkeeper
            x = -d * (hl - 3.0) + 0.05 * self._ball[0]
            y = 0.15 * self._ball[1]
        else:
            x = 0.5 * self._ball[0] + d * (depth - 0.45 + shift) * self.court.length * 0.75
            y = width * 2 * hw * 0.9 + 0.3 * self._ball[1]
        target = np.array([min(max(float(x), -hl + 1), hl - 1), min(max(float(y), -hw + 1), hw - 1)]) + ag.jitter * 2
        # the nearest player of each team goes to the ball (carrier / presser): close encounters
        dist_i = np.hypot(*(self._pos[i] - self._ball))
        nearest = self._nearest_to_ball(ag.team, t)
        if nearest == i and dist_i < 15.0:
            target = self._ball + (np.zeros(2) if attacking else np.array([-d * 0.7, 0.0]))
        self._target[i] = target
        dt_ = np.hypot(*(target - self._pos[i]))
        self._goal_speed[i] = self._speed("sprint" if dt_ > 12 else "run" if dt_ > 5 else "jog" if dt_ > 1.5
                                          else "walk", i)
        if t >= ag.retarget_at:
            ag.retarget_at = t + float(rng.uniform(2.0, 6.0))
            ag.jitter = rng.normal(0, 0.8, 2)
            if nearest == i and dist_i < 2.0 and rng.random() < 0.15:
                ag.action, ag.action_until = ACTION_JUMP, t + 0.7  # a header

    def _nearest_to_ball(self, team: int, t: float) -> int:
        """Index of the team's player nearest to the ball (not out of the court), cached per decision tick."""
        key = (team, t)
        cache = self.__dict__.setdefault("_nearest_cache", {})
        if key not in cache:
            if len(cache) > 8:
                cache.clear()
            idx = [a.index for a in self._members(team) if not a.out]
            if idx:
                d = np.hypot(*(self._pos[idx] - self._ball).T)
                cache[key] = idx[int(np.argmin(d))]
            else:
                cache[key] = -1
        return cache[key]

    def _step_official(self, ag, t: float) -> None:
        i = ag.index
        hl, hw = self.court.half_length, self.court.half_width
        k = self._team_rank(ag)
        self._focus[i] = self._ball
        if k == 0:  # referee: diagonal system, behind and beside the play
            target = self._ball + np.array([-8.0 * self._attack_dir[self._offence], -10.0 * np.sign(self._ball[1] + 1e-3)])
        else:  # assistants just outside a touchline, each in one half, level with the last defender
            sgn = 1.0 if k == 1 else -1.0
            x = np.clip(self._ball[0] * 0.8, 0.0, hl - 2.0) if sgn > 0 else np.clip(self._ball[0] * 0.8, -hl + 2, 0)
            target = np.array([x, sgn * (hw + 1.5)])
        target = np.clip(target, (-hl - 2, -hw - 2), (hl + 2, hw + 2))
        self._target[i] = target
        dd = np.hypot(*(target - self._pos[i]))
        self._goal_speed[i] = self._speed("run" if dd > 6 else "jog" if dd > 1.5 else "walk", i)

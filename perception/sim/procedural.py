"""A simulated, game-like motion model (the default motion source).

The model, integrated on a fine internal step (``DT`` = 0.05 s) and linearly interpolated to any t:

- **Dynamics** (vectorised over players): each player steers towards a target with a goal speed
  (walk 1.5, jog 3, run 5, sprint 6-8.5 m/s, individual top speed). Desired velocity
  ``v* = u * min(v_goal, sqrt(1.6 * A_MAX * d))`` (slows on arrival), acceleration
  ``a = (v* - v) / TAU`` clipped to ``|a| <= A_MAX`` (3.8 m/s^2), plus a short-range repulsion between
  players (contact distance ``CONTACT_M`` = 0.5 m; closing speed damped within 1.2 m; players predicted
  to pass nearer than 0.6 m within 1.5 s swerve apart), which has priority within the same clip; speed
  capped at the player's top speed; semi-implicit Euler. Heading turns towards the velocity when running and
  towards a focus point (ball, man marked) when slow, at most ``TURN_RATE`` rad/s.
- **Game** (decided every 0.1 s): two teams; the team in possession sets up in its attacking half
  (basketball: slots around the arc, wings, corners, posts; football: a 4-4-2 block that moves with
  the ball), the other team marks (basketball: man-to-man between attacker and basket) or holds its
  block. Possession changes after 12-24 s (basketball: the shooter jumps, a defender contests with
  arms up, and the two players of each team nearest to the basket crash the boards: they cluster
  under it for 1.4-2 s and jump), so team blocks move up and down the court. Attackers cut through
  the key (paths cross closely) and set screens (standing ~0.6 m beside a team-mate's defender for
  2.5-4 s).
- **Exits**: now and then a player leaves the court by 1-3.3 m beyond a sideline or baseline, waits
  0.5-3 s and comes back, either across the same edge or, walking round a corner, across another
  edge. At most two players are out at once.
- **Officials** (football only): a referee following the play and two assistants along the touchlines
  (team 2, in addition to ``players``).

Deterministic for a seed: the random stream is consumed in simulation order only, so any query
order of ``state(t)`` gives the same trajectories.
"""

from __future__ import annotations

import math

import numpy as np

from perception.errors import DataSourceError
from perception.geometry.courts import Court, get_court
from perception.sim.football_play import FootballPlay
from perception.sim.motion import (
    ACTION_ARMS_UP,
    ACTION_JUMP,
    ACTION_LOCOMOTION,
    ACTION_STAND,
    ACTION_TURN,
    TEAM_OFFICIAL,
    MotionState,
    PlayerInfo,
)
from perception.sim.procedural_agents import Agent, CourtExits, make_roster

__all__ = ["ProceduralMotion", "DT", "A_MAX", "SPEEDS"]

DT = 0.05  # internal integration step, s
TICK_STEPS = 2  # decisions every TICK_STEPS * DT = 0.1 s
A_MAX = 3.8  # m/s^2
TAU = 0.35  # s, velocity tracking time constant
TURN_RATE = 7.0  # rad/s
CONTACT_M = 0.5  # players closer than this push apart
AVOID_M = 1.2  # pairs nearer than this damp their closing speed
PASS_M = 0.6  # predicted passes nearer than this are avoided ...
HORIZON_S = 1.5  # ... when they would happen within this time
CHUNK_S = 10.0  # the trajectory is extended in chunks of this length
SPEEDS = {"walk": 1.5, "jog": 3.0, "run": 5.0}  # sprint: the player's own top speed (6-8.5 m/s)


class ProceduralMotion(FootballPlay, CourtExits):
    """A simulated game on a basketball court or football pitch (see the module docstring).

    Args:
        court: court name ("basketball" or "football").
        players: number of team players (split into two teams; football adds three officials).
        seconds: nominal duration; ``state(t)`` also works beyond it (the game goes on).
        seed: random seed.
        options: reserved for spec options after ``procedural:`` (must be empty).

    Raises:
        DataSourceError: unknown court, players < 1, or options given.
    """

    JOG_MPS = SPEEDS["jog"]

    def __init__(self, court: str = "basketball", players: int = 10, seconds: float = 60.0, seed: int = 0,
                 options: str = ""):
        if options:
            raise DataSourceError(f"procedural:{options}", "the procedural source takes no options")
        try:
            self.court: Court = get_court(court)
        except KeyError as exc:
            raise DataSourceError("procedural", str(exc)) from None
        if players < 1:
            raise DataSourceError("procedural", f"players must be >= 1, got {players}")
        self.football = self.court.name == "football"
        self.duration_s = float(seconds)
        self._rng = np.random.default_rng(seed)
        rng = self._rng
        n0 = (players + 1) // 2
        teams = [0] * n0 + [1] * (players - n0)
        if self.football:
            teams += [TEAM_OFFICIAL] * 3
        roster = make_roster(teams, rng)
        self.players: tuple[PlayerInfo, ...] = tuple(roster)
        p = len(roster)
        self._ids = np.array([pi.player_id for pi in roster], dtype=np.int64)
        self._team = np.array(teams, dtype=np.int64)
        self._top = np.where(self._team == TEAM_OFFICIAL, rng.uniform(6.0, 7.0, p), rng.uniform(6.5, 8.5, p))
        self._agents = [Agent(i, t) for i, t in enumerate(teams)]
        # vectorised dynamic state, then the game state
        self._pos = np.zeros((p, 2))
        self._vel = np.zeros((p, 2))
        self._head = np.zeros(p)
        self._target = np.zeros((p, 2))
        self._goal_speed = np.zeros(p)
        self._focus = np.zeros((p, 2))
        self._turning = np.zeros(p)  # heading still to turn, rad
        self._side = np.where(np.arange(p)[:, None] < np.arange(p)[None, :], 1.0, -1.0)  # swerve sides
        self._offence = int(rng.integers(0, 2))
        self._attack_dir = {0: 1.0, 1: -1.0}  # +x / -x attacked by team 0 / 1
        self._possession_until = float(rng.uniform(6.0, 14.0))
        self._transition_until = 0.0
        self._handler = -1
        self._handler_until = 0.0
        self._ball = np.zeros(2)
        self._ball_target = np.zeros(2)
        self._ball_until = 0.0
        self._init_positions()
        self._start_recording(p)
        self._extend(self.duration_s + 1.0)

    def _start_recording(self, p: int) -> None:
        """Recorded trajectory: step k is time k * DT, steps 0..self._steps in buffers grown by doubling."""
        self._t = 0.0
        self._steps = 0
        cap = int(math.ceil((self.duration_s + 1.0) / DT)) + 4
        self._arr_pos = np.zeros((cap, p, 2))
        self._arr_vel = np.zeros((cap, p, 2))
        self._arr_head = np.zeros((cap, p))
        self._arr_act = np.zeros((cap, p), np.int64)
        self._record(0)

    # ---------------------------------------------------------------- public
    def state(self, t: float) -> MotionState:
        """Everybody at time ``t`` (s, >= 0; clipped at 0), interpolated from the internal steps."""
        t = max(0.0, float(t))
        if t + 2 * DT > self._t:
            self._extend(t + CHUNK_S)
        u = t / DT
        k = min(int(u), self._steps - 1)
        w = u - k
        xy = (1 - w) * self._arr_pos[k] + w * self._arr_pos[k + 1]
        vel = (1 - w) * self._arr_vel[k] + w * self._arr_vel[k + 1]
        h0, h1 = self._arr_head[k], self._arr_head[k + 1]
        dh = (h1 - h0 + np.pi) % (2 * np.pi) - np.pi
        heading = (h0 + w * dh + np.pi) % (2 * np.pi) - np.pi
        action = self._arr_act[k + 1 if w >= 0.5 else k].copy()
        n = len(self._ids)
        return MotionState(t=t, ids=self._ids.copy(), xy=xy, velocity=vel, heading=heading,
                           present=np.ones(n, bool), action=action)

    # ---------------------------------------------------------------- set-up
    def _init_positions(self) -> None:
        rng = self._rng
        hl, hw = self.court.half_length, self.court.half_width
        for ag in self._agents:
            for _ in range(200):  # start at least 1.2 m from everybody placed so far
                if ag.team == TEAM_OFFICIAL:
                    p = np.array([rng.uniform(-5, 5), rng.uniform(-hw, hw) * 0.5])
                else:
                    d = self._attack_dir[ag.team]
                    p = np.array([-d * rng.uniform(0.1, 0.6) * hl, rng.uniform(-0.8, 0.8) * hw])
                placed = self._pos[: ag.index]
                if not len(placed) or np.min(np.hypot(*(placed - p).T)) >= 1.2:
                    break
            self._pos[ag.index] = p
            ag.slot = self._team_rank(ag)
            ag.exit_at = float(rng.uniform(2.0, 25.0))
            ag.retarget_at = float(rng.uniform(0.0, 2.0))
            ag.jitter = rng.normal(0, 0.7, 2)
        self._target[:] = self._pos
        self._head[:] = np.where(self._team == 1, np.pi, 0.0)

    def _team_rank(self, ag: Agent) -> int:
        ranks = self.__dict__.get("_ranks")
        if ranks is None:
            ranks = self._ranks = [sum(1 for o in self._agents[: a.index] if o.team == a.team) for a in self._agents]
        return ranks[ag.index]

    def _members(self, team: int) -> list[Agent]:
        teams = self.__dict__.get("_by_team")
        if teams is None:
            teams = self._by_team = {t: [a for a in self._agents if a.team == t] for t in (0, 1, TEAM_OFFICIAL)}
        return teams.get(team, [])

    # ---------------------------------------------------------------- simulation
    def _extend(self, until: float) -> None:
        n_target = int(math.ceil(until / DT)) + 2
        while self._steps < n_target:
            if self._steps % TICK_STEPS == 0:
                self._decide(self._t)
            self._integrate()
            self._steps += 1
            self._t = self._steps * DT
            self._record(self._steps)

    def _record(self, k: int) -> None:
        if k >= self._arr_pos.shape[0]:
            for name in ("_arr_pos", "_arr_vel", "_arr_head", "_arr_act"):
                old = getattr(self, name)
                grown = np.zeros((2 * old.shape[0],) + old.shape[1:], old.dtype)
                grown[: old.shape[0]] = old
                setattr(self, name, grown)
        self._arr_pos[k] = self._pos
        self._arr_vel[k] = self._vel
        self._arr_head[k] = self._head
        self._arr_act[k] = [a.action for a in self._agents]

    def _integrate(self) -> None:
        d = self._target - self._pos
        dist = np.hypot(d[:, 0], d[:, 1])
        u = d / np.maximum(dist, 1e-9)[:, None]
        speed = np.minimum(self._goal_speed, np.sqrt(1.6 * A_MAX * dist))
        speed = np.where(dist < 0.05, 0.0, speed)
        steer = (u * speed[:, None] - self._vel) / TAU
        # pairwise terms on complex numbers (x + iy): fewer numpy calls than (P, P, 2) arrays
        zp = self._pos[:, 0] + 1j * self._pos[:, 1]
        zv = self._vel[:, 0] + 1j * self._vel[:, 1]
        diff = zp[:, None] - zp[None, :]  # j -> i
        r = np.abs(diff)
        np.fill_diagonal(r, np.inf)
        n = diff / np.maximum(r, 1e-6)
        dv = zv[:, None] - zv[None, :]
        # repulsion between players closer than CONTACT_M; closing speed damped within AVOID_M
        closing = np.maximum(-(dv * n.conj()).real, 0.0)
        push = 60.0 * np.maximum(CONTACT_M - r, 0.0)
        push += (2.0 / TAU) * closing * np.minimum(np.maximum((AVOID_M - r) / (AVOID_M - CONTACT_M), 0.0), 1.0)
        # predictive avoidance: pairs heading for a pass nearer than PASS_M within HORIZON_S swerve apart
        # (each takes half of the lateral displacement needed, a = (PASS_M - d_min) / tau^2)
        vv = np.maximum((dv * dv.conj()).real, 1e-9)
        tau = -(diff * dv.conj()).real / vv
        c = diff + dv * tau
        dmin = np.abs(c)
        cu = np.where(dmin > 1e-3, c / np.maximum(dmin, 1e-9), 1j * dv / np.sqrt(vv) * self._side)
        active = (tau > 0) & (tau < HORIZON_S) & (dmin < PASS_M) & np.isfinite(r)
        mag = np.where(active, (PASS_M - dmin) / np.maximum(tau, 0.25) ** 2, 0.0)
        za = (push * n + mag * cu).sum(axis=1)
        acc = np.stack([za.real, za.imag], axis=1)
        for x, y, _z0, _z1, rad in self.court.posts:  # keep off the backboard posts
            dp = self._pos - (x, y)
            rp = np.hypot(dp[:, 0], dp[:, 1])
            acc += 30.0 * (np.maximum(rad + 0.45 - rp, 0.0) / np.maximum(rp, 1e-6))[:, None] * dp
        # avoidance has priority: steering gets what is left of the acceleration budget
        a_norm = np.hypot(acc[:, 0], acc[:, 1])
        acc *= (np.minimum(1.0, A_MAX / np.maximum(a_norm, 1e-9)))[:, None]
        left = A_MAX - np.minimum(a_norm, A_MAX)
        s_norm = np.hypot(steer[:, 0], steer[:, 1])
        acc += steer * (np.minimum(1.0, left / np.maximum(s_norm, 1e-9)))[:, None]
        vel = self._vel + acc * DT
        v_norm = np.hypot(vel[:, 0], vel[:, 1])
        vel *= np.minimum(1.0, self._top / np.maximum(v_norm, 1e-9))[:, None]
        self._vel = vel
        self._pos = self._pos + vel * DT
        # heading: velocity direction when running, else the focus point
        v_norm = np.hypot(vel[:, 0], vel[:, 1])
        f = self._focus - self._pos
        h_focus = np.arctan2(f[:, 1], f[:, 0])
        h_vel = np.arctan2(vel[:, 1], vel[:, 0])
        wv = np.minimum(np.maximum((v_norm - 1.2) / 2.0, 0.0), 1.0)
        dv = (h_vel - h_focus + np.pi) % (2 * np.pi) - np.pi
        want = h_focus + wv * dv
        dh = (want - self._head + np.pi) % (2 * np.pi) - np.pi
        self._head = (self._head + np.minimum(np.maximum(dh, -TURN_RATE * DT), TURN_RATE * DT) + np.pi) % (2 * np.pi) - np.pi
        self._turning = np.abs(dh)

    # ---------------------------------------------------------------- decisions (every 0.1 s)
    def _decide(self, t: float) -> None:
        rng = self._rng
        if t >= self._possession_until:
            self._end_possession(t)
        off = self._offence
        attackers = self._members(off)
        if t >= self._handler_until and attackers:
            on = [a for a in attackers if a.mode in ("game", "cut")] or attackers
            self._handler = on[int(rng.integers(0, len(on)))].index
            self._handler_until = t + float(rng.uniform(1.0, 4.0))
        self._update_ball(t)
        out_now = sum(1 for a in self._agents if a.out)
        for ag in self._agents:
            i = ag.index
            if ag.mode in ("exit", "reenter"):
                self._step_exit(ag, t)
            elif ag.mode == "rebound":
                self._step_rebound(ag, t)
            elif ag.team != TEAM_OFFICIAL and t >= ag.exit_at and out_now < 2 and i != self._handler:
                self._plan_exit(ag, t)
                out_now += 1
            elif ag.team == TEAM_OFFICIAL:
                self._step_official(ag, t)
            elif self.football:
                self._step_football(ag, t, ag.team == off)
            elif ag.team == off:
                self._step_attacker(ag, t)
            else:
                self._step_defender(ag, t, attackers)
            self._step_action(ag, t)

    def _end_possession(self, t: float) -> None:
        rng = self._rng
        off = self._offence
        if not self.football and self._handler >= 0:
            shooter = self._agents[self._handler]
            if not shooter.out:
                shooter.action, shooter.action_until = ACTION_JUMP, t + 0.7
                others = [a for a in self._members(1 - off) if not a.out]
                if others:
                    dist = [np.hypot(*(self._pos[a.index] - self._pos[shooter.index])) for a in others]
                    contest = others[int(np.argmin(dist))]
                    contest.action, contest.action_until = ACTION_ARMS_UP, t + 1.0
        if not self.football:
            self._crash_boards(t, off)
        self._offence = 1 - off
        self._transition_until = t + float(rng.uniform(4.0, 6.0))
        self._possession_until = t + float(rng.uniform(12.0, 24.0) * (2.0 if self.football else 1.0))
        self._handler_until = t
        for a in self._agents:
            if a.mode in ("screen", "cut"):
                a.mode = "game"
            a.retarget_at = t + float(rng.uniform(0.0, 1.0))

    def _crash_boards(self, t: float, off: int) -> None:
        """After a shot the two players of each team nearest to the basket fight for the rebound:
        they cluster under the basket for 1.4-2.0 s and jump."""
        rng = self._rng
        basket = self._basket(off)
        for team in (off, 1 - off):
            near = sorted((a for a in self._members(team) if not a.out and a.index != self._handler),
                          key=lambda a: float(np.hypot(*(self._pos[a.index] - basket))))[:2]
            for a in near:
                a.mode, a.mode_until = "rebound", t + float(rng.uniform(1.4, 2.0))
                a.waypoints = [basket + np.array([-self._attack_dir[off] * rng.uniform(0.8, 2.0),
                                                  rng.normal(0.0, 0.9)])]
                a.wait_until = t + float(rng.uniform(0.6, 1.0))  # the jump

    def _step_rebound(self, ag: Agent, t: float) -> None:
        i = ag.index
        if t >= ag.mode_until:
            ag.mode, ag.retarget_at = "game", t
            return
        self._target[i] = self._inside(ag.waypoints[0])
        self._goal_speed[i] = self._speed("run", i)
        self._focus[i] = ag.waypoints[0]
        if ag.wait_until <= t < ag.wait_until + 0.1 and ag.action != ACTION_JUMP:
            ag.action, ag.action_until = ACTION_JUMP, t + 0.7

    def _update_ball(self, t: float) -> None:
        rng = self._rng
        hl, hw = self.court.half_length, self.court.half_width
        if self.football:
            if t >= self._ball_until:
                d = self._attack_dir[self._offence]
                move = np.array([d * rng.uniform(-6.0, 18.0), rng.normal(0.0, 10.0)])
                self._ball_target = np.clip(self._ball + move, (-0.85 * hl, -0.85 * hw), (0.85 * hl, 0.85 * hw))
                self._ball_until = t + float(rng.uniform(3.0, 8.0))
            step = self._ball_target - self._ball
            n = np.hypot(*step)
            self._ball = self._ball + step * min(1.0, 0.5 / max(n, 1e-9))  # 5 m/s
        elif self._handler >= 0:
            self._ball = self._pos[self._handler].copy()

    def _speed(self, kind: str, i: int) -> float:
        if kind == "sprint":
            return float(self._top[i])
        return SPEEDS[kind] * float(self._rng.uniform(0.85, 1.15))

    def _basket(self, team: int) -> np.ndarray:
        d = self._attack_dir[team]
        return np.array([d * (self.court.half_length - 1.575), 0.0])

    _SLOTS = np.array([(7.3, 0.0), (5.8, 4.6), (5.8, -4.6), (0.6, 6.4), (0.6, -6.4), (2.2, 2.6), (2.2, -2.6),
                       (4.5, 0.0)])

    def _slot_xy(self, team: int, slot: int) -> np.ndarray:
        d = self._attack_dir[team]
        b = self._basket(team)
        rx, ry = self._SLOTS[slot % len(self._SLOTS)]
        return np.array([b[0] - d * rx, ry])

    def _inside(self, xy: np.ndarray, margin: float = 0.5) -> np.ndarray:
        """``xy`` clipped to the court shrunk by ``margin`` (game targets stay on the court)."""
        hl, hw = self.court.half_length - margin, self.court.half_width - margin
        return np.clip(xy, (-hl, -hw), (hl, hw))

    def _step_attacker(self, ag: Agent, t: float) -> None:
        rng = self._rng
        i = ag.index
        basket = self._basket(ag.team)
        self._focus[i] = self._ball if i != self._handler else basket
        transition = t < self._transition_until
        if ag.mode == "screen" and self._hold_screen(ag, t):
            return
        if ag.mode == "cut":
            if ag.waypoints and np.hypot(*(self._pos[i] - ag.waypoints[0])) < 0.6:
                ag.waypoints.pop(0)
            if ag.waypoints:
                self._target[i] = ag.waypoints[0]
                return
            ag.mode = "game"
        if transition:
            self._target[i] = self._inside(self._slot_xy(ag.team, ag.slot) + ag.jitter)
            far = np.hypot(*(self._target[i] - self._pos[i])) > 6.0
            self._goal_speed[i] = self._speed("sprint" if far and rng.random() < 0.3 else "run" if far else "jog", i)
            return
        if t >= ag.retarget_at:
            self._retarget_attacker(ag, t, basket)

    def _hold_screen(self, ag: Agent, t: float) -> bool:
        """Stand beside the screened defender; False when the screen is over (back to the game)."""
        i = ag.index
        if t >= ag.mode_until or ag.screen_index < 0:
            ag.mode, ag.retarget_at = "game", t
            return False
        j = ag.screen_index
        side = np.array([-self._vel[j, 1], self._vel[j, 0]])
        if np.hypot(*side) < 0.3:
            side = np.array([0.0, 1.0])
        side = side / np.hypot(*side) * ag.screen_side
        self._target[i] = self._inside(self._pos[j] + 0.62 * side)
        self._goal_speed[i] = self._speed("jog", i)
        self._focus[i] = self._pos[j]
        return True

    def _retarget_attacker(self, ag: Agent, t: float, basket: np.ndarray) -> None:
        """A new move: screen, cut through the key, relocate or hold the slot."""
        rng = self._rng
        i = ag.index
        ag.retarget_at = t + float(rng.uniform(2.0, 5.0))
        r = rng.random()
        team_n = len(self._members(ag.team))
        if r < 0.22 and team_n > 1:  # screen a team-mate's defender
            mates = [a for a in self._members(ag.team) if a.index != i and not a.out]
            defenders = [a for a in self._members(1 - ag.team) if not a.out]
            if mates and defenders:
                mate = mates[int(rng.integers(0, len(mates)))]
                defender = min(defenders, key=lambda a: np.hypot(*(self._pos[a.index] - self._pos[mate.index])))
                ag.mode, ag.screen_index = "screen", defender.index
                ag.screen_side = float(rng.choice([-1.0, 1.0]))
                ag.mode_until = t + float(rng.uniform(2.5, 4.0))
                return
        if r < 0.5:  # cut through the key to the opposite side
            ag.slot = int(rng.integers(0, len(self._SLOTS)))
            end = self._inside(self._slot_xy(ag.team, ag.slot) + ag.jitter)
            mid = basket + np.array([-self._attack_dir[ag.team] * rng.uniform(0.8, 2.0), rng.normal(0, 0.6)])
            ag.mode, ag.waypoints = "cut", [mid, end]
            self._target[i] = mid
            r2 = rng.random()
            self._goal_speed[i] = self._speed("jog" if r2 < 0.55 else "run" if r2 < 0.9 else "sprint", i)
            return
        if r < 0.75:  # relocate to another slot
            ag.slot = int(rng.integers(0, len(self._SLOTS)))
            ag.jitter = rng.normal(0, 0.7, 2)
            self._goal_speed[i] = self._speed("walk" if rng.random() < 0.45 else "jog", i)
        else:  # hold the slot, drifting a little
            ag.jitter = ag.jitter + rng.normal(0, 0.4, 2)
            self._goal_speed[i] = 1.0
        self._target[i] = self._inside(self._slot_xy(ag.team, ag.slot) + ag.jitter)

    def _step_defender(self, ag: Agent, t: float, attackers: list[Agent]) -> None:
        i = ag.index
        basket = self._basket(1 - ag.team)  # the basket this team defends
        if not attackers:
            self._target[i] = basket * 0.8
            self._goal_speed[i] = self._speed("jog", i)
            return
        mark = attackers[self._team_rank(ag) % len(attackers)]
        m = self._pos[mark.index]
        if mark.out:  # do not follow a player off the court: sag into the key
            m = basket * 0.85
        to_b = basket - m
        gap = 1.0 if mark.index == self._handler else 1.6
        self._target[i] = self._inside(m + to_b / max(np.hypot(*to_b), 1e-6) * min(gap, np.hypot(*to_b) * 0.5))
        self._focus[i] = self._ball if mark.index != self._handler else m
        d = np.hypot(*(self._target[i] - self._pos[i]))
        self._goal_speed[i] = min(float(self._top[i]), float(np.hypot(*self._vel[mark.index])) + 0.7 * max(d - 0.3, 0.0))

    # ---------------------------------------------------------------- actions
    def _step_action(self, ag: Agent, t: float) -> None:
        if ag.action in (ACTION_JUMP, ACTION_ARMS_UP) and t < ag.action_until:
            return
        i = ag.index
        speed = float(np.hypot(*self._vel[i]))
        turning = float(self._turning[i])
        if ag.team != self._offence and not self.football and ag.team != TEAM_OFFICIAL and speed < 1.0 \
                and ag.mode == "game" and self._rng.random() < 0.01:
            ag.action, ag.action_until = ACTION_ARMS_UP, t + float(self._rng.uniform(0.8, 1.6))
        elif turning > 0.6 and speed < 1.5:
            ag.action = ACTION_TURN
        elif speed < 0.35:
            ag.action = ACTION_STAND
        else:
            ag.action = ACTION_LOCOMOTION

"""The game clock: periods (quarters, halves), stoppages and the end of the game, on capture time.

    clock = GameClock(preset_for("basketball"), mode="manual")
    clock.command("start", t_us=t)          # an operator: start | stop | period N | set SECONDS | end | reset
    state = clock.update(t_us)              # once per frame: a ClockState (period, elapsed, running, ...)

The clock runs on the stream's capture time, not the wall clock, so a recording replays the same clock
and a slow loop does not stretch the game. Modes:

- ``auto``: starts at the first frame; when a period's time is up the next one begins at once; after the
  last regular period the game has ended (a simulated game, a demo, a feed with no operator);
- ``manual``: stopped until ``start``; a period's clock stops at zero (a break) until the operator sets
  the next period and starts it; ``end`` ends the game.

A period is *in play* from its first start until its time is up (stoppages inside it included); before
the first start, in the breaks between periods and after the end it is not. Per-period splits count only
time in play (`perception.analytics.periods`).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

__all__ = ["ClockPreset", "ClockState", "GameClock", "PRESETS", "CLOCK_MODES", "CLOCK_COMMANDS", "preset_for", "period_label",
           "format_clock"]

CLOCK_MODES = ("auto", "manual")
CLOCK_COMMANDS = ("start", "stop", "period", "set", "end", "reset")
MAX_EXTRA_PERIODS = 9  # overtime / extra-time periods after the regular ones


@dataclass(frozen=True)
class ClockPreset:
    """A sport's periods: how many, how long, overtime length and how the clock is shown."""

    sport: str
    periods: int
    period_s: float
    overtime_s: float
    counts_down: bool  # shown as the time left in the period (basketball) or as game time played (football)
    period_name: str  # "quarter" | "half"

    def length(self, period: int) -> float:
        """Length (s) of ``period`` (1-based): regular, then overtime periods."""
        return self.period_s if period <= self.periods else self.overtime_s

    def offset(self, period: int) -> float:
        """Game time (s) before ``period``: a count-up clock shows offset + elapsed (the second half from 45:00)."""
        return sum(self.length(p) for p in range(1, period))


PRESETS = {
    "basketball": ClockPreset("basketball", 4, 600.0, 300.0, True, "quarter"),  # FIBA: 4 x 10 min, 5 min OT
    "football": ClockPreset("football", 2, 2700.0, 900.0, False, "half"),  # 2 x 45 min, extra time 2 x 15
}


def preset_for(sport: str, periods: int | None = None, period_minutes: float | None = None) -> ClockPreset:
    """The preset of ``sport`` (a court name), with the number and length of periods overridden when given.

    Raises:
        ValueError: unknown sport, or a count / length out of range (names the option).
    """
    base = PRESETS.get(str(sport).lower())
    if base is None:
        raise ValueError(f"--sport: unknown sport {sport!r}; one of {', '.join(PRESETS)}")
    n = base.periods if periods is None else int(periods)
    if not 1 <= n <= 12:
        raise ValueError(f"--periods: must be 1 to 12, got {periods!r}")
    length = base.period_s if period_minutes is None else float(period_minutes) * 60.0
    if not (math.isfinite(length) and 1.0 <= length <= 4 * 3600.0):
        raise ValueError(f"--period-minutes: must be between 1/60 and 240, got {period_minutes!r}")
    return ClockPreset(base.sport, n, length, min(base.overtime_s, length), base.counts_down, base.period_name)


@dataclass(frozen=True)
class ClockState:
    """The clock at one capture time (what the wire's GameClock carries)."""

    period: int  # 1-based
    periods: int  # regular periods of the game
    period_length_s: float
    elapsed_s: float  # game time played in this period
    running: bool
    ended: bool
    in_play: bool  # the period has started and its time is not up (stoppages included)
    counts_down: bool
    offset_s: float = 0.0  # game time before this period
    sport: str = ""
    t_us: int = 0  # the capture time it describes

    @property
    def clock_s(self) -> float:
        """The clock as shown: time left in the period (counting down) or game time played (counting up)."""
        if self.counts_down:
            return max(0.0, self.period_length_s - self.elapsed_s)
        return self.offset_s + self.elapsed_s

    @property
    def phase(self) -> str:
        """"ended" | "play" | "break" (a period's time is up, or the next not started) | "pre" (before the game)."""
        if self.ended:
            return "ended"
        if self.in_play:
            return "play"
        return "pre" if self.period == 1 and self.elapsed_s == 0.0 else "break"

    def to_json(self) -> dict:
        """The ``clock`` fields of ``/stats.json`` and ``courtside stats``."""
        return {"period": self.period, "periods": self.periods, "period_length_s": self.period_length_s,
                "elapsed_s": round(self.elapsed_s, 3), "clock_s": round(self.clock_s, 3), "running": self.running,
                "ended": self.ended, "in_play": self.in_play, "phase": self.phase, "counts_down": self.counts_down,
                "offset_s": self.offset_s, "sport": self.sport, "shown": format_clock(self.clock_s),
                "label": period_label(self.period, self.periods, self.sport)}


def format_clock(seconds: float | None) -> str:
    """"MM:SS" (whole seconds; a count-down clock under a minute as "SS.s")."""
    if seconds is None or not math.isfinite(seconds):
        return "--:--"
    if 0 < seconds < 60 and seconds != int(seconds):
        return f"{seconds:04.1f}"
    m, s = divmod(int(seconds), 60)
    return f"{m:02d}:{s:02d}"


def period_label(period: int, periods: int, sport: str = "") -> str:
    """"Q3" (basketball quarters), "H2" (football halves), "OT1" (a period after the regular ones)."""
    if period > periods:
        return f"OT{period - periods}"
    letter = {"basketball": "Q", "football": "H"}.get(sport) or {4: "Q", 2: "H"}.get(periods, "P")
    return f"{letter}{period}"


class GameClock:
    """A thread-safe game clock: `update` from the stream's worker, `command` from the control route.

    Args:
        preset: periods and lengths.
        mode: "auto" or "manual" (see the module docstring).
    """

    def __init__(self, preset: ClockPreset, mode: str = "auto"):
        if mode not in CLOCK_MODES:
            raise ValueError(f"--clock: one of {', '.join(CLOCK_MODES)}, got {mode!r}")
        self.preset, self.mode = preset, mode
        self._lock = threading.Lock()
        self._reset()
        self.changes = 0  # +1 on every change of period, running, in-play or ended (the runner sends Stats then)

    def _reset(self) -> None:
        self.period, self.base_s, self.anchor_us, self.running = 1, 0.0, 0, False
        self.started, self.ended = False, False
        self.last_us: int | None = None

    def _elapsed(self, t_us: int) -> float:
        if not self.running:
            return self.base_s
        return self.base_s + max(0, t_us - self.anchor_us) / 1e6

    def _length(self) -> float:
        return self.preset.length(self.period)

    def _state(self, t_us: int) -> ClockState:
        length = self._length()
        elapsed = min(self._elapsed(t_us), length)
        return ClockState(self.period, self.preset.periods, length, elapsed, self.running, self.ended,
                          self.started and not self.ended and elapsed < length, self.preset.counts_down,
                          self.preset.offset(self.period), self.preset.sport, int(t_us))

    def update(self, t_us: int) -> ClockState:
        """Advance to capture time ``t_us`` (a time before the last one is taken as the last)."""
        with self._lock:
            t_us = int(t_us) if self.last_us is None else max(int(t_us), self.last_us)
            self.last_us = t_us
            if self.mode == "auto" and not self.started and not self.ended and self.period == 1:
                self._start(t_us)
            while self.running and self._elapsed(t_us) >= self._length():
                self._period_over(t_us)
            return self._state(t_us)

    def _start(self, t_us: int) -> None:
        self.running, self.anchor_us, self.started = True, t_us, True
        self.changes += 1

    def _period_over(self, t_us: int) -> None:
        """The running clock reached the end of its period at some time <= ``t_us``."""
        length = self._length()
        end_us = self.anchor_us + int(round((length - self.base_s) * 1e6))
        self.changes += 1
        if self.mode == "auto" and self.period < self.preset.periods:
            self.period, self.base_s, self.anchor_us = self.period + 1, 0.0, end_us  # the next one begins at once
            return
        self.running, self.base_s = False, length
        if self.mode == "auto":
            self.ended = True

    def restart(self) -> None:
        """Back to the start, forgetting the last capture time (the stream's time went back)."""
        with self._lock:
            self._reset()
            self.changes += 1

    def state(self) -> ClockState:
        """The clock at the last capture time it saw."""
        with self._lock:
            return self._state(self.last_us or 0)

    def command(self, name: str, value: float | None = None, t_us: int | None = None) -> ClockState:
        """Apply an operator command at capture time ``t_us`` (default: the last one seen).

        Commands: ``start``, ``stop``, ``period`` N (a new period, stopped at its full length), ``set`` SECONDS
        (the clock as shown: time left when counting down, game time when counting up), ``end``, ``reset``.

        Raises:
            ValueError: an unknown command, a missing or out-of-range value, or a command the state refuses
                (names what to do instead).
        """
        with self._lock:
            t = int(t_us) if t_us is not None else (self.last_us or 0)
            handler = getattr(self, f"_cmd_{name}", None) if name in CLOCK_COMMANDS else None
            if handler is None:
                raise ValueError(f"cmd: unknown clock command {name!r}; one of {', '.join(CLOCK_COMMANDS)}")
            handler(t, value)
            self.changes += 1
            return self._state(t)

    def _cmd_start(self, t: int, value) -> None:
        if self.ended:
            raise ValueError("cmd: the game has ended (reset, or set a period, to start again)")
        if self._elapsed(t) >= self._length():
            raise ValueError(f"cmd: period {self.period}'s time is up: set the next period first (period "
                             f"{self.period + 1})")
        if not self.running:
            self.base_s = self._elapsed(t)
            self.running, self.anchor_us, self.started = True, t, True

    def _cmd_stop(self, t: int, value) -> None:
        self.base_s, self.running = min(self._elapsed(t), self._length()), False

    def _cmd_period(self, t: int, value) -> None:
        n = _number(value, "n")
        top = self.preset.periods + MAX_EXTRA_PERIODS
        if n != int(n) or not 1 <= n <= top:
            raise ValueError(f"n: a period from 1 to {top}, got {value!r}")
        self.period, self.base_s, self.running, self.started, self.ended = int(n), 0.0, False, False, False

    def _cmd_set(self, t: int, value) -> None:
        shown = _number(value, "seconds")
        length, offset = self._length(), self.preset.offset(self.period)
        elapsed = length - shown if self.preset.counts_down else shown - offset
        if not -1e-6 <= elapsed <= length + 1e-6:
            lo, hi = (0.0, length) if self.preset.counts_down else (offset, offset + length)
            raise ValueError(f"seconds: the shown clock of period {self.period} is from {lo:g} to {hi:g}, "
                             f"got {value!r}")
        self.base_s, self.anchor_us = min(max(elapsed, 0.0), length), t
        if self.base_s > 0 and not self.ended:
            self.started = True

    def _cmd_end(self, t: int, value) -> None:
        self.base_s, self.running, self.ended = min(self._elapsed(t), self._length()), False, True

    def _cmd_reset(self, t: int, value) -> None:
        last = self.last_us
        self._reset()
        self.last_us = last


def _number(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: a number is needed, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name}: a finite number is needed, got {value!r}")
    return v

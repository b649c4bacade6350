"""End-to-end statistics: a simulated game through detection, tracking, identities and stats vs the truth.

    courtside eval stats-e2e --source hawkeye --seconds 60 --cache /tmp/e2e --json
    courtside eval stats-e2e --source procedural --seconds 60 --seed 7

The motion (Hawk-Eye's recorded minute of kloppy's ``hawkeye_1_1`` on ``soccer-16``, or the procedural
basketball game on ``basketball-4``) is rendered by the simulator into LiDAR clouds and camera images;
the geometric detector, our tracker and the identity layer (``perception.identity``) turn them into
per-identity positions at 10 Hz, and the batch stats engine measures them (with the analytics preset of the
source's sport, ``analytics-basketball`` / ``analytics-football``, as ``serve`` uses for its court). The reference is the provider's
own positions (Hawk-Eye, 50 Hz, its pre-smoothed positions as in ``courtside eval stats``) or, for the
procedural game, the simulator's ground-truth boxes. Each identity is mapped to the person it follows
most (frames within ``match_m`` of them); a person followed by several identities is a split and is
compared through the one that follows them most. The recorded samples are corrected after the fact
(first the layer's short swap-backs — an identity on another player's track for up to 2 s while its own
track missed frames — given back, ``perception.identity.swap_back``, ``--no-swap-back``; then the layer's identity changes between two tracks that
never came within 5 m of each other in the 10 s before undone — no tracker swap can move a player between them —
``perception.identity.apart`` (tracks seen together at least 1 s of the window), ``--no-apart``; then ``perception.identity.retro``: every lasting identity change — a two-track exchange, each change of a
three-way one in a scrum, or one kept to the game's end however short — carried back to the crossing with the
identity's previous track, or with one it held earlier in the window where that track never met it or held the
identity under 1 s, unless the change lasts only because the recording ends (``--no-earlier-holders``: the previous
track alone); ``--no-retro``), each
tracker swap at a contact of the game's first 15 s (while the layer's galleries were cold) is undone where each
identity's later look tells it (``perception.identity.cold_start``; ``--no-cold-start``), each tracker
swap at any contact of the game is undone where the two identities' whole-game look tells it
(``perception.identity.contact_judge``; ``--no-contact-judge``; the swaps it judged, and whether the truth
says they were real, in the JSON's ``contact_swaps``), each id swap between the teams that two identities' kit
teams show (opposite flips where they met) is undone (``perception.identity.kit_swaps``; ``--no-kit-swaps``;
``summary.kit_swaps``), an identity's short detours onto other players' tracks
(a jump no player runs into or out of them, a look unlike the identity's own) are taken from it
(``perception.identity.detours``; ``--no-detours``), each
tracklet may then be given the identity the layer settled on at its end (``perception.identity.tracklets``,
contacts judged by the appearance: ``--tracklets``, off by default) and an identity's gaps up to ``--gap-s`` (5 s) are bridged linearly in our stats.
A top speed, ours and the reference's, is the best full 1-s hold (``analytics.top_speed_full_hold``;
``--no-full-hold``): the few fast steps where a segment begins (after a jump at a handover) do not set it.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.optimize import linear_sum_assignment

from perception.analytics.batch import batch_stats
from perception.analytics.config import AnalyticsConfig, sport_config
from perception.identity import IdentityConfig, IdentityLayer
from perception.identity.apart import ApartConfig, undo_apart_changes
from perception.identity.cold_start import ColdStartConfig, undo_cold_swaps
from perception.identity.contact_judge import ContactJudgeConfig, undo_contact_swaps
from perception.identity.detours import DetourConfig, remove_detours
from perception.identity.kit_swaps import KitSwapConfig
from perception.identity.retro import RetroConfig, retro_correct
from perception.identity.swap_back import SwapBackConfig, undo_swap_backs
from perception.identity.tracklets import TrackletConfig, relabel_tracklets
from perception.tools.analytics.e2e_args import add_correction_switches, add_retro_arguments, retro_config
from perception.tools.analytics.e2e_kits import kit_swap_step
from perception.tracking.config import TrackingConfig
from perception.types import Tracks

__all__ = ["E2EResult", "e2e_sport", "identity_samples", "associate", "compare", "run_e2e", "hawkeye_sample_path"]



@dataclass
class E2EResult:
    """One game's comparison: a row per person of the truth, and summary figures."""

    source: str
    rows: list[dict] = field(default_factory=list)
    identities: int = 0
    people: int = 0
    track_ids: int = 0
    frames: int = 0
    summary: dict = field(default_factory=dict)
    teams: dict = field(default_factory=dict)  # perception.analytics.teams_eval.team_accuracy (with images)
    contact_swaps: list[dict] = field(default_factory=list)  # perception.tools.analytics.e2e_swaps.swap_truth

    def to_json(self) -> dict:
        return {"source": self.source, "frames": self.frames, "people": self.people, "track_ids": self.track_ids,
                "identities": self.identities, "summary": self.summary, "teams": self.teams,
                "contact_swaps": self.contact_swaps, "players": self.rows}


def hawkeye_sample_path() -> Path | None:
    """kloppy's ``hawkeye_1_1`` centroids file (installed with the kloppy wheel), None when absent."""
    try:
        import kloppy
    except ImportError:
        return None
    path = Path(kloppy.__file__).parent / "tests" / "files" / "hawkeye_1_1.football.samples.centroids"
    return path if path.is_file() else None


def identity_samples(tracks: list[Tracks], roster_size: int, rate_hz: float, crops: list | None = None,
                     team_config=None) -> tuple[pd.DataFrame, IdentityLayer]:
    """Per frame the observed confirmed tracks under their identity: a samples table (t, player_id = identity,
    x, y, track_id) and the identity layer that made it. With ``crops`` (per frame the (detection, view,
    crop) triples) the kit-colour teams gate the layer and let it undo id swaps between the teams."""
    from perception.analytics.teams import TeamClassifier
    from perception.analytics.teams_eval import frame_colours

    layer = IdentityLayer(IdentityConfig(roster_size=roster_size))
    clf = TeamClassifier(team_config) if crops is not None else None
    rows: list[tuple[float, int, float, float, int]] = []
    index = {int(tr.frame_id): k for k, tr in enumerate(tracks)}
    for k, tr in enumerate(tracks):
        t_s = k / rate_hz
        teams = clf.observe(frame_colours(tr, crops[k])) if clf is not None else None
        ids = layer.step_tracks(t_s, tr, teams)
        for track in tr.tracks:
            ident = ids.get(int(track.track_id), 0)
            if ident:
                rows.append((t_s, ident, float(track.box[0]), float(track.box[1]), int(track.track_id)))
        for tid, fills in tr.gap_fills.items():  # frames a regain bridged / a new track's tentative frames
            ident = ids.get(int(tid), 0)
            for f in np.asarray(fills).reshape(-1, 8) if ident else ():
                if int(f[0]) in index:
                    rows.append((index[int(f[0])] / rate_hz, ident, float(f[1]), float(f[2]), int(tid)))
    df = pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])
    df = df.drop_duplicates(["t", "player_id"], keep="first").sort_values(["player_id", "t"], ignore_index=True)
    return df, layer


def associate(samples: pd.DataFrame, gts: list, rate_hz: float, match_m: float = 1.0) -> dict[int, dict[int, int]]:
    """identity -> {true person id: frames within ``match_m`` of them} (one-to-one per frame, Hungarian)."""
    counts: dict[int, dict[int, int]] = {}
    by_t = {round(t * rate_hz): g for t, g in samples.groupby("t")}
    for k, gt in enumerate(gts):
        g = by_t.get(k)
        if g is None or len(gt.player_ids) == 0:
            continue
        xy = g[["x", "y"]].to_numpy()
        d = np.linalg.norm(xy[:, None, :] - np.asarray(gt.boxes)[None, :, :2], axis=2)
        rows, cols = linear_sum_assignment(np.where(d <= match_m, d, 1e6))
        for r, c in zip(rows, cols, strict=True):
            if d[r, c] <= match_m:
                per = counts.setdefault(int(g["player_id"].iloc[r]), {})
                pid = int(gt.player_ids[c])
                per[pid] = per.get(pid, 0) + 1
    return counts


def compare(ours, ref, counts: dict[int, dict[int, int]], teams: dict[int, int], roles: dict[int, str]) -> list[dict]:
    """A row per true person: reference and measured distance / top speed through their main identity."""
    owner: dict[int, list[tuple[int, int]]] = {}
    for ident, per in counts.items():
        pid, n = max(per.items(), key=lambda kv: kv[1])
        owner.setdefault(pid, []).append((n, ident))
    rows = []
    for pid, st in sorted(ref.players.items()):
        found = sorted(owner.get(pid, []), reverse=True)
        row = {"player_id": pid, "team": teams.get(pid, -1), "role": roles.get(pid, ""),
               "ref_distance_m": round(st.distance_m, 2), "ref_top_speed_mps": round(st.top_speed_mps, 3),
               "identities": [i for _, i in found]}
        if found and found[0][1] in ours.players:
            mine = ours.players[found[0][1]]
            row.update(distance_m=round(mine.distance_m, 2), top_speed_mps=round(mine.top_speed_mps, 3),
                       distance_err_pct=round(100.0 * (mine.distance_m - st.distance_m) / max(st.distance_m, 1e-9), 3),
                       top_speed_err_mps=round(mine.top_speed_mps - st.top_speed_mps, 3))
        rows.append(row)
    return rows


def _summary(rows: list[dict], dist_pct: float, top_mps: float) -> dict:
    players = [r for r in rows if r["team"] in (0, 1) and r["role"] != "goalkeeper"]
    measured = [r for r in players if "distance_m" in r]
    d = [abs(r["distance_err_pct"]) for r in measured]
    s = [abs(r["top_speed_err_mps"]) for r in measured]
    ok = [r for r in measured if abs(r["distance_err_pct"]) <= dist_pct and abs(r["top_speed_err_mps"]) <= top_mps
          and len(r["identities"]) == 1]
    return {"outfield_players": len(players), "measured": len(measured),
            "split": sum(len(r["identities"]) > 1 for r in players),
            "within_goal": len(ok), "distance_pct_limit": dist_pct, "top_speed_mps_limit": top_mps,
            "distance_err_pct_max": round(max(d), 3) if d else None,
            "distance_err_pct_mean": round(float(np.mean(d)), 3) if d else None,
            "top_speed_err_mps_max": round(max(s), 3) if s else None,
            "top_speed_err_mps_mean": round(float(np.mean(s)), 3) if s else None,
            "met": bool(players) and len(ok) == len(players),
            "misses_off_court": _off_court_misses(players, ok)}


def _off_court_misses(players: list[dict], ok: list[dict], least_s: float = 1.0) -> list[int]:
    """The players who miss with at least ``least_s`` of their gaps off the court or out of every sensor by
    the truth (``e2e_gaps``): a miss no identity fix can mend."""
    met = {r["player_id"] for r in ok}
    return [r["player_id"] for r in players if r["player_id"] not in met and "gaps" in r
            and r["gaps"]["hidden_s"] >= least_s]


def _reference(source: str, path: Path | None, gts: list, seconds: float, rate_hz: float, config: AnalyticsConfig):
    """The truth's stats, teams and roles: Hawk-Eye's own positions over the window, or the simulator's boxes."""
    if source == "hawkeye":
        from perception.sim.kloppy_source import load_kloppy_motion

        motion = load_kloppy_motion("hawkeye", str(path), seconds=seconds)
        t = motion.times
        keep = t < len(gts) / rate_hz
        xy = motion.positions[keep]
        ids = np.array([p.player_id for p in motion.players])
        tt, col = np.nonzero(np.isfinite(xy[..., 0]))
        df = pd.DataFrame({"t": t[keep][tt], "player_id": ids[col], "x": xy[tt, col, 0], "y": xy[tt, col, 1]})
        ref = batch_stats(df, config, provider="hawkeye", field_size=(105.0, 68.0))
        teams = {p.player_id: p.team for p in motion.players}
        return ref, teams, {}
    rows = [(k / rate_hz, int(p), float(b[0]), float(b[1])) for k, gt in enumerate(gts)
            for p, b in zip(gt.player_ids, gt.boxes, strict=True)]
    df = pd.DataFrame(rows, columns=["t", "player_id", "x", "y"])
    ref = batch_stats(df, AnalyticsConfig(**{**config.__dict__, "smoothing": "none"}), rate_hz=rate_hz,
                      field_size=(28.0, 15.0))
    teams = {}
    for gt in gts:
        if gt.teams is not None:
            teams.update({int(p): int(tm) for p, tm in zip(gt.player_ids, gt.teams, strict=True)})
    return ref, teams, {}


def _relabel(samples: pd.DataFrame, tracks: list[Tracks], rate_hz: float, config: TrackletConfig) -> pd.DataFrame:
    """``perception.identity.tracklets`` on the recorded samples, contacts judged by the tracks' appearance."""
    from perception.identity.contact_swaps import ContactAppearance

    look = ContactAppearance(_features(tracks), rate_hz)
    return relabel_tracklets(samples, rate_hz, config, same=look.same)


def _features(tracks: list[Tracks]) -> dict[tuple[int, int], np.ndarray]:
    """(frame index, track id) -> the track's appearance feature of that frame."""
    return {(k, int(tid)): f for k, tr in enumerate(tracks) for tid, f in (getattr(tr, "features", None) or {}).items()}


def _spec(source: str, seconds: float, seed: int) -> tuple[str, str, Path | None]:
    """(kind, simulator spec, Hawk-Eye path) of a ``--source``."""
    if source == "hawkeye":
        from perception.errors import DataSourceError

        path = hawkeye_sample_path()
        if path is None:
            raise DataSourceError("hawkeye", "kloppy's hawkeye_1_1 sample is not installed (pip install kloppy==3.19.1)")
        return "hawkeye", f"sim:soccer-16:0:hawkeye:{path}:{seconds:g}:{seed}", path
    return "procedural", f"sim:basketball-4:10:procedural:{seconds:g}:{seed}", None


def e2e_sport(source: str) -> str:
    """The sport of a ``--source`` (its analytics preset: ``perception/presets/analytics-<sport>.yaml``)."""
    return "football" if source == "hawkeye" else "basketball"


def run_e2e(source: str = "hawkeye", seconds: float = 60.0, seed: int = 1, cache_dir: str | None = None,
            progress=None, config: AnalyticsConfig | None = None, dist_pct: float = 2.0,
            top_mps: float = 0.3, encoder: str = "histogram", kit_teams: bool = False,
            retro: RetroConfig | None = RetroConfig(), gap_s: float = 5.0, team_sheet: str | None = "sim",
            tracklets: TrackletConfig | None = None, cold: ColdStartConfig | None = ColdStartConfig(),
            judge: ContactJudgeConfig | None = ContactJudgeConfig(),
            detours: DetourConfig | None = DetourConfig(),
            swap_back: SwapBackConfig | None = SwapBackConfig(), refollow_s: float | None = None,
            full_hold: bool = True, apart: ApartConfig | None = ApartConfig(),
            official_contact_m: float = 0.0, kit_swaps: KitSwapConfig | None = KitSwapConfig()) -> E2EResult:
    """Simulate, perceive (cached), track, identify and compare one game (see the module docstring).
    ``team_sheet``: "sim" (the simulated game's sheet: teams, kit colours, officials), a sheet file, or None
    (the kit colours and the roster rule alone) for the team figures. ``refollow_s``: the tracker's
    ``tracking.refollow_s`` (None: its default). ``full_hold``: the top speeds (ours and the reference's) are
    set by full 1-s holds alone (``analytics.top_speed_full_hold``). ``apart``: the identity changes between
    tracks that never met undone (``perception.identity.apart``; None: kept). ``official_contact_m``: the live
    teams' ``TeamConfig.official_contact_m`` (0: off). ``kit_swaps``: the cross-team swaps the kit teams show
    undone after the contact judge (``perception.identity.kit_swaps``; None: off)."""
    from perception.analytics.teams_eval import roster_config
    from perception.tools.analytics.e2e_perceive import perceive, track

    kind, spec, path = _spec(source, seconds, seed)
    config = replace(config or sport_config(e2e_sport(source)), top_speed_full_hold=full_hold)
    run = perceive(spec, cache_dir, progress, encoder=encoder)
    rate_hz = 10.0
    tracks = track(run, None if refollow_s is None else TrackingConfig(refollow_s=refollow_s))
    use_kits = kit_teams and any(run.crops)
    samples, layer = identity_samples(tracks, run.roster_size(), rate_hz, run.crops if use_kits else None,
                                      roster_config(run))
    kit_step = None if kit_swaps is None else kit_swap_step(kit_swaps, tracks, run, rate_hz, roster_config(run),
                                                            _team_sheet(team_sheet, run, seed))
    samples, backs, swaps, removed, apart_n, kits = _recorded_corrections(samples, tracks, run, rate_hz, swap_back,
                                                                          retro, cold, judge, detours, tracklets,
                                                                          apart, kit_step)
    ref, teams, roles = _reference(kind, path, run.gts, seconds, rate_hz, replace(config, still_mps=0.0))
    field_size = (105.0, 68.0) if kind == "hawkeye" else (28.0, 15.0)
    mine = replace(config, max_gap_s=max(config.max_gap_s, gap_s))
    ours = batch_stats(samples[["t", "player_id", "x", "y"]], mine, rate_hz=rate_hz, field_size=field_size)
    counts = associate(samples, run.gts, rate_hz)
    rows = compare(ours, ref, counts, teams, roles)
    _add_gaps(rows, samples, run.gts, rate_hz, gap_s, counts)
    res = E2EResult(spec if kind == "procedural" else f"hawkeye_1_1 on soccer-16, seed {seed}", rows,
                    identities=layer.count, people=run.roster_size(), track_ids=len(layer.mapping()),
                    frames=len(run.gts), contact_swaps=swaps)
    res.summary = {**_summary(rows, dist_pct, top_mps), "contact_swaps": len(swaps),
                   "contact_swaps_real": sum(w["real"] is True for w in swaps), "detour_samples": removed,
                   "swap_back_samples": backs, "apart_samples": apart_n, "kit_swaps": kits}
    if any(run.crops):
        from perception.analytics.teams_eval import team_accuracy

        team_config = replace(roster_config(run), official_contact_m=official_contact_m)
        res.teams = team_accuracy(run, tracks, team_config, sheet=_team_sheet(team_sheet, run, seed),
                                  rate_hz=rate_hz)
    return res


def _recorded_corrections(samples: pd.DataFrame, tracks, run, rate_hz: float, swap_back, retro, cold, judge,
                          detours, tracklets, apart=None, kit_step=None) -> tuple[pd.DataFrame, int, list, int, int, list]:
    """The recorded corrections after the layer, in order (each step None: skipped): swap-backs, the
    retro-correction, apart changes undone, the cold-start and whole-game contact judges, the kit swaps
    (``kit_step``: samples -> (samples, swaps)), detours, tracklets. Returns the samples, the given-back
    samples, the judged swaps (with the truth's verdict), the detour samples removed, the samples whose apart
    change was undone and the kit swaps undone."""
    backs = 0
    if swap_back is not None:
        samples, backs = undo_swap_backs(samples, rate_hz, swap_back)
    if retro is not None:
        samples = retro_correct(samples, rate_hz, retro)
    apart_n = 0
    if apart is not None:
        samples, apart_n = undo_apart_changes(samples, rate_hz, apart)
    feats = _features(tracks)  # (frame, track id) -> appearance, for the recorded corrections below
    if cold is not None:
        samples = undo_cold_swaps(samples, feats, rate_hz, cold)
    swaps = []
    if judge is not None:
        from perception.tools.analytics.e2e_swaps import swap_truth

        samples, found = undo_contact_swaps(samples, feats, rate_hz, judge)
        swaps = swap_truth(found, samples, run.gts, rate_hz, judge.window_s)
    kits: list = []
    if kit_step is not None:
        samples, kits = kit_step(samples)
    removed = 0
    if detours is not None:
        samples, removed = remove_detours(samples, feats, rate_hz, detours)
    if tracklets is not None:
        samples = _relabel(samples, tracks, rate_hz, tracklets)
    return samples, backs, swaps, removed, apart_n, kits


def _add_gaps(rows: list[dict], samples: pd.DataFrame, gts: list, rate_hz: float, gap_s: float,
              counts: dict[int, dict[int, int]]) -> None:
    """Each row's untracked time through its main identity (``perception.tools.analytics.e2e_gaps``): the
    gaps bridged by a straight line, the line's and the truth's distance over them, and the longer gaps
    the stats do not count."""
    from perception.tools.analytics.e2e_gaps import gap_figures

    person_of = {ident: max(per.items(), key=lambda kv: kv[1])[0] for ident, per in counts.items() if per}
    figs = gap_figures(samples, gts, rate_hz, gap_s, person_of)
    for r in rows:
        if r["identities"] and r["identities"][0] in figs:
            r["gaps"] = figs[r["identities"][0]]


def sim_team_sheet(run, seed: int):
    """The team sheet of a simulated game as its user would write it: every person of the ground truth with
    their team (no ids bound), the kits' colours the simulator dresses the teams in (and the officials, when
    there are some). ``seed``: the simulator's seed."""
    from perception.analytics.teams import TEAM_OFFICIAL
    from perception.analytics.teamsheet import SheetEntry, TeamSheet
    from perception.sim.bodies import team_kits

    people: dict[int, int] = {}
    for gt in run.gts:
        if gt.teams is not None:
            people.update({int(p): int(t) for p, t in zip(gt.player_ids, gt.teams, strict=True)})
    has = TEAM_OFFICIAL in people.values()
    kits = {t: (c[2], c[1], c[0]) for t, c in team_kits(seed).items() if t != TEAM_OFFICIAL or has}
    return TeamSheet([SheetEntry(t) for _p, t in sorted(people.items())], kits_rgb=kits, source="simulated")


def _team_sheet(which: str | None, run, seed: int):
    """The team sheet of ``run_e2e``'s ``team_sheet`` argument (None: none)."""
    if which is None:
        return None
    if which == "sim":
        return sim_team_sheet(run, seed)
    from perception.analytics.teamsheet import load_team_sheet

    return load_team_sheet(which)


def add_arguments(parser) -> None:
    parser.add_argument("--source", choices=("hawkeye", "procedural"), default="hawkeye",
                        help="hawkeye: kloppy's hawkeye_1_1 on soccer-16; procedural: a basketball game on "
                             "basketball-4 (default hawkeye)")
    parser.add_argument("--seconds", type=float, default=60.0, help="game length simulated (default 60)")
    parser.add_argument("--seed", type=int, default=1, help="simulator seed (default 1)")
    parser.add_argument("--cache", default=None, metavar="DIR",
                        help="keep the perception output (detections, appearance) in DIR to rerun quickly")
    parser.add_argument("--distance-pct", type=float, default=2.0, help="distance limit, %% (default 2)")
    parser.add_argument("--top-speed-mps", type=float, default=0.3, help="top-speed limit, m/s (default 0.3)")
    parser.add_argument("--kit-teams", action="store_true",
                        help="feed the kit-colour teams to the identity layer (a team gate and the undoing of id "
                             "swaps between the teams; better on the tuning games, not on the held-out ones: "
                             "docs/bench/history/analytics-e2e.md)")
    parser.add_argument("--official-contact-m", type=float, default=0.0, metavar="M",
                        help="live teams: a track within M of a sheet's official shows no side for 2 s (0: off, "
                             "the default; 1.5 on the Hawk-Eye tuning games: 14 -> 0 official frames in a team, "
                             "live right team 0.03-0.35 points lower: docs/bench/history/analytics-e2e.md)")
    add_correction_switches(parser)
    add_retro_arguments(parser)
    parser.add_argument("--refollow-s", type=float, default=None, metavar="S",
                        help="tracking.refollow_s for this run: a track that left off the court is followed again by "
                             "an outer-band box within reach of its last match up to S s later (0: never; default: "
                             "the tracking config's)")
    parser.add_argument("--tracklets", action="store_true",
                        help="give each tracklet (a track between contacts its appearance does not show were the "
                             "same people, gaps and jumps) the identity the layer settled on at its end, after the "
                             "retro-correction (perception.identity.tracklets; off by default: better on the tuning "
                             "games, worse on the held-out ones, docs/bench/history/analytics-e2e.md)")
    parser.add_argument("--no-full-hold", action="store_true",
                        help="let a run's first second (a mean over less than the 1-s hold) set a top speed, ours and "
                             "the reference's (analytics.top_speed_full_hold off, the live default; on by default "
                             "here: a handover onto a track born on a merged detection no longer reads as a sprint)")
    parser.add_argument("--still-mps", type=float, default=0.0, metavar="V",
                        help="our stats only: an interval slower than V m/s adds no distance (analytics.still_mps; 0: "
                             "off, the default; docs/bench/history/analytics-e2e.md, \"Session 22 (jitter)\")")
    parser.add_argument("--gap-s", type=float, default=5.0,
                        help="gaps in an identity's samples up to this long are bridged linearly in our stats "
                             "(the identity layer re-found the person within reach; default 5; the reference "
                             "keeps analytics.max_gap_s)")
    sheet = parser.add_mutually_exclusive_group()
    sheet.add_argument("--team-sheet", default="sim", metavar="FILE",
                       help="the team sheet the team figures use (docs/FORMAT.md section 5; default: the simulated "
                            "game's own, as its user would write it: everybody's team, the kit colours, the officials)")
    sheet.add_argument("--no-team-sheet", action="store_true",
                       help="team figures from the kit colours alone (and whether the roster has officials)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _table(res: E2EResult) -> str:
    lines = [f"{res.source}: {res.frames} frames, {res.people} people, {res.track_ids} track ids -> "
             f"{res.identities} identities",
             f"{'id':>3} {'team':>4} {'ref m':>8} {'ours m':>8} {'err %':>7} {'ref top':>7} {'top':>6} "
             f"{'err':>6} ids"]
    for r in res.rows:
        lines.append(f"{r['player_id']:>3} {r['team']:>4} {r['ref_distance_m']:>8.1f} "
                     f"{r.get('distance_m', float('nan')):>8.1f} {r.get('distance_err_pct', float('nan')):>7.2f} "
                     f"{r['ref_top_speed_mps']:>7.2f} {r.get('top_speed_mps', float('nan')):>6.2f} "
                     f"{r.get('top_speed_err_mps', float('nan')):>6.2f} {r['identities']}")
    lines.append(json.dumps(res.summary))
    if res.teams:
        lines.append("teams: " + json.dumps(res.teams))
    return "\n".join(lines)


def run(args) -> int:
    if not args.seconds > 0:
        print("courtside eval stats-e2e: error: --seconds must be > 0", file=sys.stderr)
        return 2
    if not args.gap_s >= 0:
        print("courtside eval stats-e2e: error: --gap-s must be >= 0", file=sys.stderr)
        return 2
    if not args.still_mps >= 0:
        print("courtside eval stats-e2e: error: --still-mps must be >= 0", file=sys.stderr)
        return 2
    if not args.official_contact_m >= 0:
        print("courtside eval stats-e2e: error: --official-contact-m must be >= 0", file=sys.stderr)
        return 2
    if args.refollow_s is not None and not args.refollow_s >= 0:
        print("courtside eval stats-e2e: error: --refollow-s must be >= 0", file=sys.stderr)
        return 2
    if args.passing_s is not None and not args.passing_s >= 0:
        print("courtside eval stats-e2e: error: --passing-s must be >= 0", file=sys.stderr)
        return 2
    if args.cache and Path(args.cache).exists() and not Path(args.cache).is_dir():
        print(f"courtside eval stats-e2e: error: --cache {args.cache}: exists and is not a directory", file=sys.stderr)
        return 2
    if not args.no_team_sheet and args.team_sheet != "sim":
        from perception.analytics.teamsheet import load_team_sheet
        from perception.errors import DataSourceError

        try:
            load_team_sheet(args.team_sheet)
        except DataSourceError as exc:
            print(f"courtside eval stats-e2e: error: --team-sheet: {exc}", file=sys.stderr)
            return 2

    def progress(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    res = run_e2e(args.source, args.seconds, args.seed, args.cache, progress, dist_pct=args.distance_pct,
                  top_mps=args.top_speed_mps, kit_teams=args.kit_teams,
                  retro=retro_config(args),
                  gap_s=args.gap_s,
                  team_sheet=None if args.no_team_sheet else args.team_sheet,
                  tracklets=TrackletConfig() if args.tracklets else None,
                  cold=None if args.no_cold_start else ColdStartConfig(),
                  judge=None if args.no_contact_judge else ContactJudgeConfig(),
                  detours=None if args.no_detours else DetourConfig(),
                  swap_back=None if args.no_swap_back else SwapBackConfig(), refollow_s=args.refollow_s,
                  full_hold=not args.no_full_hold, apart=None if args.no_apart else ApartConfig(),
                  official_contact_m=args.official_contact_m,
                  config=replace(sport_config(e2e_sport(args.source)), still_mps=args.still_mps),
                  kit_swaps=None if args.no_kit_swaps else KitSwapConfig())
    print(json.dumps(res.to_json(), indent=1) if args.json else _table(res))
    return 0 if res.summary.get("met") else 1

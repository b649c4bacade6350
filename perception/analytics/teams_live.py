"""Kit-colour teams on a live perception stream: the classifier fed from the tracks' camera crops, off the frame thread.

    teams = LiveTeams(LiveTeamsConfig(), rig)          # or attach_live_teams(source) on a perception source
    teams.submit(frame, tracks, detections)            # the frame thread: cut this frame's due crops, queue them
    teams.teams()                                       # track id -> 0 / 1 / 2 official / -1 not known yet

Per frame the frame thread only slices the crops of the tracks due for a sample (each observed track every
``sample_every`` frames, staggered by track id, in its ``views`` largest unhidden views: the detector's 2D
boxes) and copies them; a worker thread reduces each crop to its torso colour
(``perception.analytics.teams.torso_colour``) and feeds ``TeamClassifier.observe`` (every observed track's
court position too, for a team sheet's officials). The queue holds ``queue_frames`` frames; a frame beyond it is
dropped and counted, so the frame loop never waits for the classifier. Its decisions are the classifier's live
ones: no team until the evidence is sure, and none at all before the colours were clustered again on the first
``refit_frames`` frames and each track sampled after that (5.3 s at 10 Hz: the first fit, on a few crops, can put the officials in a team). ``perception.analytics.teams_stream.StreamTeams`` maps them onto the
stream's ids, roster and Stats.
"""

from __future__ import annotations

import functools
import logging
import queue
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from perception.analytics.teams_live_config import LiveTeamsConfig
from perception.types import OBSERVED_STATUSES

__all__ = ["LiveTeams", "TeamSample", "attach_live_teams", "live_teams", "sim_has_officials", "with_live_teams"]

log = logging.getLogger(__name__)



@dataclass
class TeamSample:
    """One frame's input to the classifier: the due tracks' crops and every observed track's position."""

    crops: dict[int, list[np.ndarray]] = field(default_factory=dict)  # track id -> BGR crops (copies)
    xy: dict[int, tuple[float, float]] = field(default_factory=dict)  # observed track id -> court (x, y)


def _views(dets, frame, rig, rows: list[int]) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """(camera ids, boxes2d (n, C, 4), valid (n, C)) of detections ``rows``: the detector's 2D boxes, else
    the 3D boxes projected."""
    if dets.boxes2d is not None and dets.valid2d is not None and dets.camera_ids:
        return tuple(dets.camera_ids), np.asarray(dets.boxes2d)[rows], np.asarray(dets.valid2d, bool)[rows]
    from perception.tracking.appearance import project_views

    return project_views(np.asarray(dets.boxes)[rows], rig)


def _cut(image: np.ndarray, box: np.ndarray) -> np.ndarray | None:
    """A copy of ``image`` inside ``box`` (x0, y0, x1, y1), clipped; None when under 2 x 4 pixels or not finite."""
    from perception.tracking.appearance import crops_of

    if not np.all(np.isfinite(box)):
        return None
    crop = crops_of(image, np.asarray(box)[None])[0]
    return crop.copy() if crop.shape[1] >= 2 and crop.shape[0] >= 4 else None


class LiveTeams:
    """The kit-colour classifier of one live stream (see the module docstring).

    Args:
        config: the ``teams`` config section.
        rig: the rig (its cameras, for projecting boxes when the detector gives no 2D boxes).
        sheet: a team sheet (``TeamClassifier.from_sheet``: its kits name the clusters, its officials bound them).
        court: the playing area (a sheet's officials: the on-the-line evidence).
        officials: ``TeamConfig.officials`` where ``config.officials`` is "auto" (None: the colours decide).
        threaded: classify in a worker thread (False: in ``submit``, for tests and measurements).
    """

    def __init__(self, config: LiveTeamsConfig, rig, *, sheet=None, court=None, officials: bool | None = None,
                 threaded: bool = True):
        from perception.analytics.teams import TeamClassifier, TeamConfig

        self.config, self.rig = config, rig
        # a sheet's officials: the colour score over the same span of frames as when every frame is sampled
        team_config = TeamConfig(officials=officials if config.officials == "auto" else config.team_officials(),
                                 official_history=max(10, TeamConfig.official_history // config.sample_every),
                                 official_doubt=config.official_doubt, refit_step=config.refit_step,
                                 official_doubt_lead=config.official_doubt_lead)
        self.classifier = TeamClassifier.from_sheet(sheet, team_config, court=court) if sheet is not None \
            else TeamClassifier(team_config, court=court)
        self.counts = {"frames": 0, "samples": 0, "crops": 0, "dropped": 0}
        self.submit_ms: list[float] = []  # the frame thread's ms per frame (cutting the crops)
        self.observe_ms: list[float] = []  # the classifier's ms per frame (colours + observe)
        self._lock = threading.Lock()
        self._teams: dict[int, int] = {}
        self._kits: dict[int, tuple[int, int, int]] = {}
        self._frame = 0
        self._queue: queue.Queue | None = None
        self._thread: threading.Thread | None = None
        if threaded:
            self._queue = queue.Queue(maxsize=config.queue_frames)
            self._thread = threading.Thread(target=self._work, name="courtside-teams", daemon=True)
            self._thread.start()

    def due(self, tracks, n_detections: int) -> tuple[TeamSample, list]:
        """This frame's schedule: a ``TeamSample`` with every observed track's position (no crops yet) and the
        observed tracks due for a sample (staggered by id, every ``sample_every`` frames, with a detection among
        the frame's ``n_detections``). Advances the frame counter."""
        out = TeamSample()
        due: list = []
        for t in tracks.tracks:
            if t.status not in OBSERVED_STATUSES or t.time_since_update != 0:
                continue
            out.xy[int(t.track_id)] = (float(t.box[0]), float(t.box[1]))
            if 0 <= t.detection_index < n_detections and (self._frame + t.track_id) % self.config.sample_every == 0:
                due.append(t)
        self._frame += 1
        return out, due

    def sample(self, frame, tracks, dets) -> TeamSample:
        """This frame's ``TeamSample``: crops of the observed tracks due for a sample (see the module docstring)."""
        out, due = self.due(tracks, len(dets.boxes))
        images = getattr(frame, "images", None) or {}
        if not due or not images:
            return out
        cams, boxes, valid = _views(dets, frame, self.rig, [int(t.detection_index) for t in due])
        area = np.prod(np.clip(boxes[..., 2:] - boxes[..., :2], 0, None), axis=-1) * valid
        for k, t in enumerate(due):
            crops = []
            for ci in np.argsort(-area[k], kind="stable")[:self.config.views]:
                img = images.get(cams[ci])
                crop = _cut(img, boxes[k, ci]) if valid[k, ci] and img is not None else None
                if crop is not None:
                    crops.append(crop)
            out.crops[int(t.track_id)] = crops
        return out

    def submit(self, frame, tracks, dets) -> None:
        """The frame thread: this frame's sample to the classifier (queued; dropped when the queue is full)."""
        t0 = time.perf_counter()
        try:
            job = self.sample(frame, tracks, dets)
        except (ValueError, IndexError, TypeError) as exc:  # odd boxes or images: this frame's sample only
            self.counts["dropped"] += 1
            if self.counts["dropped"] <= 3:
                log.warning("live teams: frame %s not sampled: %s", getattr(tracks, "frame_id", "?"), exc)
            return
        self.submit_ms.append((time.perf_counter() - t0) * 1000.0)
        if self._queue is None:
            self.observe(job)
            return
        try:
            self._queue.put_nowait(job)
        except queue.Full:
            self.counts["dropped"] += 1

    def observe(self, job: TeamSample) -> None:
        """One sample through the classifier (the worker thread, or ``submit`` unthreaded)."""
        from perception.analytics.teams import torso_colour

        t0 = time.perf_counter()
        colours = {tid: [c for c in (torso_colour(crop) for crop in crops) if c is not None]
                   for tid, crops in job.crops.items()}
        self.observe_colours(colours, job.xy, crops=sum(len(c) for c in job.crops.values()))
        self.observe_ms.append((time.perf_counter() - t0) * 1000.0)

    def observe_colours(self, colours: dict[int, list[np.ndarray]], xy: dict[int, tuple[float, float]],
                        crops: int | None = None) -> None:
        """One sample's torso colours (track id -> Lab colours of its due crops; ``xy``: every observed track's
        court position) through the classifier, and the teams published (``crops``: the crops cut, counted)."""
        colours = dict(colours)
        samples = len(colours)
        colours.update({tid: [] for tid in xy if tid not in colours})
        teams = self.classifier.observe(colours, xy)
        kits = self.classifier.kit_bgr()
        settled = self.classifier.frame >= self.classifier.config.refit_frames + self.config.sample_every
        with self._lock:
            self._teams, self._kits = (dict(teams), kits) if settled else ({}, {})
            self.counts["frames"] += 1
            self.counts["samples"] += samples
            self.counts["crops"] += sum(len(c) for c in colours.values()) if crops is None else crops

    def _work(self) -> None:
        while True:
            job = self._queue.get()
            try:
                if job is None:
                    return
                self.observe(job)
            except Exception:  # the classifier must never take the stream down: log, count, go on
                log.exception("live teams: a frame's sample failed")
                self.counts["dropped"] += 1
            finally:
                self._queue.task_done()

    def teams(self) -> dict[int, int]:
        """track id -> its live team (0, 1; 2 = official; -1 = not known yet); empty until the colours were
        clustered on ``TeamConfig.refit_frames`` frames and every track sampled since (a first fit on a few
        crops can miss the officials)."""
        with self._lock:
            return dict(self._teams)

    def kits(self) -> dict[int, tuple[int, int, int]]:
        """team -> its measured kit colour (B, G, R)."""
        with self._lock:
            return dict(self._kits)

    def drain(self) -> None:
        """Wait until every queued sample is classified."""
        if self._queue is not None:
            self._queue.join()

    def close(self) -> None:
        """Stop the worker thread (the samples queued before are classified first)."""
        if self._thread is not None and self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(timeout=5.0)
        self._thread = None


def sim_has_officials(source) -> bool | None:
    """Whether a simulated source's roster has officials (None: not a simulated source, the colours decide)."""
    players = getattr(getattr(getattr(source, "sim", None), "source", None), "players", None)
    if players is None:
        return None
    return any(int(getattr(p, "team", -1)) == 2 for p in players)


def attach_live_teams(source):
    """``perception.analytics.teams_stream.StreamTeams`` for a perception source (its ``pipeline`` gets the
    ``LiveTeams`` its frame loop feeds), or None: teams off in its config, no cameras, or no pipeline."""
    from perception.analytics.teams_stream import StreamTeams

    pipe = getattr(source, "pipeline", None)
    config = getattr(getattr(pipe, "config", None), "teams", None)
    if config is None or not config.live or not getattr(pipe.rig, "cameras", None):
        return None
    sheet = getattr(source, "team_sheet", None)
    # a simulated game without officials never names a third colour group officials; with them (or not known)
    # the colours decide (forcing three groups splits a team dressed like the officials: Hawk-Eye sim seed 4)
    officials = None if sim_has_officials(source) in (None, True) else False
    live = LiveTeams(config, pipe.rig, sheet=sheet, court=pipe.court, officials=officials)
    pipe.live_teams = live
    bound = set(sheet.bound()) if sheet is not None else set()
    return StreamTeams(live, bound, config.kit_step)


def with_live_teams(source, states):
    """``states`` (LiveState) of a perception ``source`` with the live teams applied (``attach_live_teams``):
    each state's roster gets the changed teams and kits, its Stats lose the officials; unchanged when off."""
    teams = attach_live_teams(source)
    if teams is None:
        yield from states
        return
    source.live_teams = teams
    try:
        for st in states:
            st.stats, st.roster = teams.apply(st.tracks, st.stats, st.roster)
            yield st
    finally:
        teams.live.close()
        source.pipeline.live_teams = None


def live_teams(states_of):
    """Decorates a perception source's states generator ``states_of(source, ...)`` with ``with_live_teams``."""

    @functools.wraps(states_of)
    def wrapped(source, *args, **kwargs):
        return with_live_teams(source, states_of(source, *args, **kwargs))

    return wrapped

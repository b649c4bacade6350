"""The rig simulator: a motion source drives articulated bodies that simulated sensors observe.

    from perception.sim import SimConfig, Simulator
    sim = Simulator(SimConfig(rig="basketball-4", players=10, seconds=5.0, seed=1))
    for frame, gt in sim.frames():       # SensorFrame, GroundTruth at rate_hz
        ...

Per frame (t = i / rate_hz): the motion source's state -> ``BodyAnimator`` joints -> ``body_capsules``
-> the LiDAR scan of every node (``lidar.MidScanner``), the camera renders (``render.CameraRenderer``),
the simulated 2D-pose detector (``pose2d.SimulatedPose2DDetector``) and the ground truth. Everything is
deterministic for a seed. Capture times start at 2026-01-01T00:00:00Z.

Spectators (``spectators > 0``) stand outside the court margin: sensors see them, but they are not
players: not in the ground truth, their LiDAR points are labelled ``POINT_LABEL_NONE`` and their 2D
poses carry id -1.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from perception.errors import ConfigError
from perception.geometry.courts import Court
from perception.sim.bodies import PART_TORSO, BodyAnimator, BodyProfile, body_capsules, make_profiles
from perception.sim.lidar import BodyVolumes, MidScanner, ScanConfig
from perception.sim.motion import ACTION_STAND, MotionState, load_motion
from perception.sim.pose2d import NOISE_MODELS, SimulatedPose2DDetector
from perception.sim.render import CameraRenderer
from perception.sim.rig import load_rig, preset_for_court, preset_rig
from perception.sim.scene import FloorTexture, build_furniture, venue_for
from perception.types import POINT_LABEL_NONE, GroundTruth, Rig, SensorFrame

__all__ = ["SimConfig", "Simulator", "T0_US", "SPECTATOR_ID_BASE", "tight_boxes"]

log = logging.getLogger(__name__)

T0_US = 1_767_225_600_000_000  # 2026-01-01T00:00:00Z in microseconds
SPECTATOR_ID_BASE = 1_000_000  # capsule owner ids of spectators (never a player id)


@dataclass
class SimConfig:
    """What to simulate (every field has a default)."""

    rig: str = "basketball-4"  # preset name, rig file (.yaml/.json) or "auto" (the preset covering the court)
    players: int = 10  # players of the procedural source (recorded sources bring their own)
    seconds: float = 60.0
    seed: int = 0
    motion: str = "procedural"  # motion spec, see perception.sim.motion.load_motion
    image_scale: float = 0.5  # camera images are rendered at this fraction of 2048 x 1536
    render_images: bool = True
    pose2d: bool = True  # run the simulated 2D-pose detector (fills SensorFrame.pose2d)
    rate_hz: float = 10.0
    lidar_noise_m: float = 0.02
    pose2d_noise: str = "shelf"  # a name in perception.sim.pose2d.NOISE_MODELS
    spectators: int = 0  # people standing outside the court margin
    body_motion: str = "gait"  # body motion spec, see perception.sim.body_motion (gait | bvh:DIR | poses, mixed)

    def validate(self) -> None:
        """Raises ConfigError naming the first bad field."""
        if self.players < 0:
            raise ConfigError("players", f"must be >= 0, got {self.players}")
        if not self.seconds > 0:
            raise ConfigError("seconds", f"must be > 0, got {self.seconds}")
        if not 0.05 <= self.image_scale <= 2.0:
            raise ConfigError("image_scale", f"must be in [0.05, 2], got {self.image_scale}")
        if not 0 < self.rate_hz <= 100:
            raise ConfigError("rate_hz", f"must be in (0, 100], got {self.rate_hz}")
        if not 0 <= self.lidar_noise_m < 1:
            raise ConfigError("lidar_noise_m", f"must be in [0, 1), got {self.lidar_noise_m}")
        if self.pose2d_noise not in NOISE_MODELS:
            raise ConfigError(
                "pose2d_noise",
                f"unknown noise model '{self.pose2d_noise}'; known: {', '.join(sorted(NOISE_MODELS))}",
            )
        if self.spectators < 0:
            raise ConfigError("spectators", f"must be >= 0, got {self.spectators}")


def tight_boxes(caps: BodyVolumes, ids: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """3D boxes (P, 7) ``cx, cy, cz, l, w, h, yaw`` tight around each player's capsules, ``yaw`` the
    heading (l along it, w across); the bottom is clamped to the floor."""
    out = np.zeros((len(ids), 7))
    for i, (pid, yaw) in enumerate(zip(ids, heading, strict=True)):
        m = caps.owner == pid
        ends = np.concatenate([caps.a[m], caps.b[m]])
        r = np.concatenate([caps.radius[m], caps.radius[m]])
        c, s = np.cos(yaw), np.sin(yaw)
        lx = ends[:, 0] * c + ends[:, 1] * s
        ly = -ends[:, 0] * s + ends[:, 1] * c
        x0, x1 = float(np.min(lx - r)), float(np.max(lx + r))
        y0, y1 = float(np.min(ly - r)), float(np.max(ly + r))
        z0, z1 = max(0.0, float(np.min(ends[:, 2] - r))), float(np.max(ends[:, 2] + r))
        mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        out[i] = (mx * c - my * s, mx * s + my * c, 0.5 * (z0 + z1), x1 - x0, y1 - y0, z1 - z0, yaw)
    return out


class Simulator:
    """Simulates a rig watching a game (state: motion time, body animation, scan phase).

    Args:
        config: a ``SimConfig``.

    Raises:
        ConfigError: a bad config field, an unknown rig, or a motion source on another court than the rig's.
        DataSourceError: the motion source cannot be loaded.
    """

    def __init__(self, config: SimConfig | None = None):
        cfg = config or SimConfig()
        cfg.validate()
        self.config = cfg
        if cfg.rig == "auto":
            self.source = load_motion(
                cfg.motion, court=None, players=cfg.players, seconds=cfg.seconds, seed=cfg.seed
            )
            base = preset_rig(preset_for_court(self.source.court.name))
        else:
            base = load_rig(cfg.rig)
            self.source = load_motion(
                cfg.motion, court=base.court, players=cfg.players, seconds=cfg.seconds, seed=cfg.seed
            )
            if self.source.court.name != base.court:
                raise ConfigError(
                    "rig",
                    f"rig '{base.name}' covers a {base.court} court but the motion source "
                    f"'{cfg.motion}' plays on a {self.source.court.name} court; use --rig auto",
                )
        self.court: Court = self.source.court
        cams = (
            tuple(c.scaled(cfg.image_scale) for c in base.cameras) if cfg.image_scale != 1 else base.cameras
        )
        self.rig: Rig = Rig(base.name, base.court, base.nodes, cams, cfg.rate_hz)
        self.profiles: dict[int, BodyProfile] = make_profiles(self.source.players, cfg.seed)
        self.numbers = {p.player_id: p.number for p in self.source.players}
        self.teams = {p.player_id: p.team for p in self.source.players}
        self.n_frames = max(1, int(round(cfg.seconds * cfg.rate_hz)))
        from perception.sim.body_motion import MixedAnimator, parse_body_motion

        bank, share = parse_body_motion(cfg.body_motion, cfg.seed)
        self._animator = MixedAnimator(self.profiles, cfg.seed, bank, share) if bank else BodyAnimator(
            self.profiles, cfg.seed)
        venue = venue_for(self.court)
        floor = FloorTexture(self.court, venue)
        furniture = build_furniture(self.court)
        self._scanner = MidScanner(
            self.rig.nodes,
            self.court,
            ScanConfig(rate_hz=cfg.rate_hz, noise_m=cfg.lidar_noise_m),
            cfg.seed,
            venue,
            floor,
            furniture,
        )
        need_render = cfg.render_images or cfg.pose2d
        self._renderers = (
            [
                CameraRenderer(cam, venue, floor, furniture, seed=cfg.seed * 131 + k)
                for k, cam in enumerate(self.rig.cameras)
            ]
            if need_render
            else []
        )
        self._detector = SimulatedPose2DDetector(cfg.pose2d_noise, cfg.seed) if cfg.pose2d else None
        self._spectators = self._make_spectators(cfg.spectators, cfg.seed, venue)
        self.last_renders: dict = {}  # camera_id -> render.RenderResult of the frame last yielded
        self.timings: dict[str, float] = {k: 0.0 for k in ("motion", "lidar", "render", "pose2d")}  # seconds

    # -- spectators -----------------------------------------------------------------------------
    @property
    def spectator_xy(self) -> np.ndarray:
        """(S, 2) floor positions of the spectators (they stand still)."""
        _, _, joints = self._spectators
        return joints[:, 2, :2].copy() if len(joints) else np.zeros((0, 2))

    def _make_spectators(
        self, count: int, seed: int, venue
    ) -> tuple[BodyVolumes | None, np.ndarray, np.ndarray]:
        """Standing spectators outside the court margin: their capsules, ids and joints."""
        if count == 0:
            return None, np.zeros(0, np.int64), np.zeros((0, 15, 3))
        rng = np.random.default_rng([seed, 0x5BEC])
        court = self.court
        margin = 2.0
        ids, xy = [], []
        tries = 0
        while len(xy) < count:
            tries += 1
            if tries > 100_000:
                raise ConfigError(
                    "spectators", f"no room for {count} spectators around the {court.name} court"
                )
            p = rng.uniform([-venue.half_x + 1, -venue.half_y + 1], [venue.half_x - 1, venue.half_y - 1])
            if court.contains(p[None], margin=margin)[0]:
                continue
            if any(np.hypot(*(p - q)) < 0.7 for q in xy):
                continue
            if any(np.hypot(*(p - nd.translation[:2])) < 3.0 for nd in self.rig.nodes):
                continue
            xy.append(p)
            ids.append(SPECTATOR_ID_BASE + len(ids))
        xy = np.array(xy)
        ids = np.array(ids, np.int64)
        profiles = {}
        for pid in ids:
            grey = tuple(int(v) for v in rng.integers(30, 220, 3))
            profiles[int(pid)] = BodyProfile(
                int(pid),
                3,
                0,
                float(rng.uniform(1.6, 1.9)),
                float(rng.uniform(0.9, 1.2)),
                tuple(int(v) for v in rng.integers(40, 200, 3)),
                (30, 30, 30),
                (50, 50, 50),
                grey,
                tuple(int(v) for v in rng.integers(20, 120, 3)),
            )
        heading = np.arctan2(-xy[:, 1], -xy[:, 0])
        state = MotionState(
            0.0,
            ids,
            xy,
            np.zeros_like(xy),
            heading,
            np.ones(len(ids), bool),
            np.full(len(ids), ACTION_STAND, np.int64),
        )
        joints = BodyAnimator(profiles, seed).step(state, 0.0)
        caps = BodyVolumes.from_capsules(body_capsules(profiles, joints))
        return caps, ids, np.stack([joints[int(p)] for p in ids])

    # -- frames ---------------------------------------------------------------------------------
    def _views(self, scene: BodyVolumes, i: int, ids: np.ndarray, jt: np.ndarray, gt: GroundTruth
               ) -> tuple[dict, dict, dict]:
        """Render every camera of frame ``i`` (filling ``gt``'s 2D boxes and visibilities): the images, the
        simulated 2D poses and their ids per camera."""
        cfg = self.config
        _spec_caps, spec_ids, spec_joints = self._spectators
        images, pose2d, pose2d_ids = {}, {}, {}
        all_ids = np.concatenate([ids, spec_ids])
        all_joints = np.concatenate([jt, spec_joints]) if len(spec_ids) else jt
        views = zip(self.rig.cameras, self._renderers, strict=True) if self._renderers else ()
        for k, (cam, rend) in enumerate(views):
            tick = time.perf_counter()
            res = rend.render(scene, i, self.numbers, PART_TORSO)
            self.last_renders[cam.camera_id] = res
            tock = time.perf_counter()
            self.timings["render"] += tock - tick
            order = {int(p): n for n, p in enumerate(res.player_ids)}
            idx = np.array([order.get(int(p), -1) for p in ids], np.int64)
            boxes = np.full((len(ids), 4), np.nan)
            vis = np.zeros(len(ids))
            ok = idx >= 0
            boxes[ok] = res.boxes2d[idx[ok]]
            vis[ok] = res.visibility[idx[ok]]
            gt.boxes2d[cam.camera_id] = boxes
            gt.visibility[cam.camera_id] = vis
            if cfg.render_images:
                images[cam.camera_id] = res.image
            if self._detector is not None:
                svis = np.array([res.visibility[order[int(p)]] if int(p) in order else 0.0 for p in spec_ids])
                poses, pid = self._detector.detect(
                    cam, all_ids, all_joints, np.concatenate([vis, svis]), res.ids, res.depth, i, k
                )
                pose2d[cam.camera_id] = poses
                pose2d_ids[cam.camera_id] = np.where(pid >= SPECTATOR_ID_BASE, -1, pid)
                self.timings["pose2d"] += time.perf_counter() - tock
        return images, pose2d, pose2d_ids

    def frames(self, start: int = 0) -> Iterator[tuple[SensorFrame, GroundTruth]]:
        """Yield (SensorFrame, GroundTruth) for every frame from ``start`` on, in order (a fresh simulator
        repeats them; the frames before ``start`` only step the body animation, so frame ``start`` is the
        one a run from 0 yields: scans and images draw their noise per frame)."""
        cfg = self.config
        dt = 1.0 / cfg.rate_hz
        spec_caps, spec_ids, spec_joints = self._spectators
        for i in range(self.n_frames):
            t = i * dt
            tick = time.perf_counter()
            state = self.source.state(t)
            joints = self._animator.step(state, dt if i else 0.0)
            if i < start:
                continue
            ids = np.array(sorted(joints), np.int64)
            row = {int(p): k for k, p in enumerate(np.asarray(state.ids))}
            sel = np.array([row[int(p)] for p in ids], np.int64)
            jt = np.stack([joints[int(p)] for p in ids]) if len(ids) else np.zeros((0, 15, 3))
            caps = BodyVolumes.from_capsules(
                body_capsules(self.profiles, {int(p): joints[int(p)] for p in ids})
            )
            heading = np.asarray(state.heading, np.float64)[sel] if len(ids) else np.zeros(0)
            xy = np.asarray(state.xy, np.float64)[sel] if len(ids) else np.zeros((0, 2))
            scene = _with_spectators(caps, spec_caps)
            tock = time.perf_counter()
            self.timings["motion"] += tock - tick
            clouds, labels = self._scanner.scan(i, scene)
            tick = time.perf_counter()
            self.timings["lidar"] += tick - tock
            if spec_caps is not None:
                for lab in labels.values():
                    lab[lab >= SPECTATOR_ID_BASE] = POINT_LABEL_NONE
            t_us = T0_US + int(round(t * 1e6))
            gt = GroundTruth(
                frame_id=i,
                t_capture_us=t_us,
                player_ids=ids,
                boxes=tight_boxes(caps, ids, heading) if len(ids) else np.zeros((0, 7)),
                joints=jt,
                on_court=self.court.contains(xy) if len(ids) else np.zeros(0, bool),
                point_labels=labels,
                teams=np.array([self.teams.get(int(p), -1) for p in ids], np.int64),
            )
            images, pose2d, pose2d_ids = self._views(scene, i, ids, jt, gt)
            frame = SensorFrame(
                frame_id=i,
                t_capture_us=t_us,
                clouds=clouds,
                images=images,
                rig=self.rig,
                pose2d=pose2d,
                pose2d_ids=pose2d_ids,
            )
            yield frame, gt


def _with_spectators(caps: BodyVolumes, spec_caps: BodyVolumes | None) -> BodyVolumes:
    """The players' capsules followed by the spectators' (the players' alone without spectators)."""
    if spec_caps is None:
        return caps
    return BodyVolumes(
        np.concatenate([caps.a, spec_caps.a]),
        np.concatenate([caps.b, spec_caps.b]),
        np.concatenate([caps.radius, spec_caps.radius]),
        np.concatenate([caps.owner, spec_caps.owner]),
        np.concatenate([caps.color_bgr, spec_caps.color_bgr]),
        None if caps.part is None or spec_caps.part is None else np.concatenate([caps.part, spec_caps.part]),
    )

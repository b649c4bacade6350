"""Configuration of the pose stage (a section of `perception.config.CourtsideConfig`).

Three estimators share it: ``triangulation`` (no weights), and the PointVoxel network in its ``full``
(3D V2V-style convolutions) and ``fast`` (Faster-VoxelPose-style plane projections + 2D convolutions)
variants. The network shape (``NetConfig``) is stored inside every checkpoint; a checkpoint's own shape
wins, so a runtime YAML may not set ``pose.net``. ``UnsupConfig`` and ``PriorConfig`` are training options
(``courtside train pose``), not part of the runtime section. Every field has a default; the YAML loader
refuses unknown keys.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from perception.errors import ConfigError

__all__ = ["PoseConfig", "NetConfig", "PriorConfig", "UnsupConfig", "TriangulationConfig", "PRIOR_PRESETS"]


@dataclass
class NetConfig:
    """Shape of a PointVoxel network (stored in its checkpoint)."""

    variant: str = "full"  # "full" (3D convs) | "fast" (three plane projections, 2D convs)
    mode: str = "both"  # "points" | "heatmaps" | "both" (the paper's Table-4 rows)
    resolution: int = 24  # R: voxels per cube edge (the paper: 64; 24 is what trains on a 2-core CPU)
    cube_m: float = 2.0  # cube edge (m), centred on the middle of the player's point bounding box
    channels: tuple[int, ...] = (8, 16, 32, 48)  # widths of the encoder levels (full res, /2, /4, /8)
    front_kernel: int = 3  # the front convolution (V2V: 7; 3 on this CPU)
    stem_stride: int = 2  # the front convolution's stride: 2 works at R/2 inside, 1 = V2V's full resolution
    fusion_channels: int = 32  # width of the fusion net
    beta: float = 100.0  # soft-argmax sharpness: softmax(beta * V)
    sigma_m: float = 0.06  # 2D Gaussian heatmap sigma, metres at the player's depth
    crop_px: int = 48  # per-view heatmap crop (pixels a side) that back-projection samples
    heat_skip: bool = True  # add the back-projected heatmaps to the output logits (the net learns a residual)
    # what the ``fast`` net's planes see of the points: "occupancy" (its max-projection, a silhouette) | "depth"
    # (the silhouette plus, per plane, the nearest and farthest occupied voxel along the projected axis and
    # the fraction occupied along it: six orthogonal depth maps and a thickness map)
    point_features: str = "occupancy"

    def validate(self, where: str = "pose.net") -> None:
        """Raises ConfigError naming the first bad field."""
        if self.variant not in ("full", "fast"):
            raise ConfigError(f"{where}.variant", f"must be 'full' or 'fast', got '{self.variant}'")
        if self.mode not in ("points", "heatmaps", "both"):
            raise ConfigError(f"{where}.mode", f"must be points, heatmaps or both, got '{self.mode}'")
        if self.resolution < 8 or self.resolution % 8:
            raise ConfigError(f"{where}.resolution", f"must be a multiple of 8, >= 8, got {self.resolution}")
        if len(self.channels) != 4 or min(self.channels) < 1:
            raise ConfigError(f"{where}.channels", f"needs 4 positive widths, got {self.channels}")
        if self.stem_stride not in (1, 2):
            raise ConfigError(f"{where}.stem_stride", f"must be 1 or 2, got {self.stem_stride}")
        if not self.cube_m > 0:
            raise ConfigError(f"{where}.cube_m", f"must be > 0, got {self.cube_m}")
        if self.point_features not in ("occupancy", "depth"):
            raise ConfigError(f"{where}.point_features", f"must be occupancy or depth, got '{self.point_features}'")
        if self.point_features == "depth" and self.variant != "fast":
            raise ConfigError(f"{where}.point_features", "depth features need the fast variant")


@dataclass
class PriorConfig:
    """The skeleton prior: bone length range, left/right symmetry, angle (nose in front, knees forward)."""

    l_min_m: float = 0.05  # paper text (released code: 0.1)
    l_max_m: float = 0.7  # bones longer than this are penalised (shorter than l_min_m too)
    w_length: float = 1.0  # weight of the bone-length term
    w_symmetry: float = 1.0  # weight of the left/right symmetry term
    w_angle: float = 1.0  # weight of the angle term (nose in front, knees forward)
    knee_margin_m: float = 0.02  # a knee may sit this far behind the hip-ankle line (straight legs)


# the two published value sets: paper text (default) and the released LiCamPose code
PRIOR_PRESETS = {"text": {"w2d": 0.02, "l_min_m": 0.05}, "code": {"w2d": 0.1, "l_min_m": 0.1}}


@dataclass
class UnsupConfig:
    """Unsupervised adaptation: L = w2d L2D + w3d 1[H < lambda] L3D + wprior Lprior."""

    w2d: float = 0.02  # paper text (released code: 0.1)
    w3d: float = 1.0  # weight of the pseudo-3D term
    wprior: float = 10.0  # weight of the prior term
    entropy_lambda: float = 6.0  # H < lambda -> the prediction becomes the sample's pseudo 3D label
    use_entropy: bool = True  # ablation switch: the gated pseudo-3D term
    use_prior: bool = True  # ablation switch: the prior term
    preset: str = "text"  # "text" | "code": the w2d / l_min values of PRIOR_PRESETS
    prior_units: str = "m"  # "m" | "mm": units of Lprior before its weight (mm: 1000 x stronger; worse, measured)
    # how the terms are computed (the paper's form by default; see perception.pose.losses / train)
    l2d_robust: str = "none"  # "none" (paper: confidence-weighted L1 px) | "huber" | "truncated"
    l2d_delta: float = 0.1  # Huber knee / truncation threshold, in person image heights
    l2d_view_delta: float = 0.0  # > 0: drop a view from L2D when its median residual exceeds this (person heights)
    teacher: str = "last"  # pseudo 3D labels: "last" (paper: the sample's own previous prediction) | "ema"
    # | "tta": once before training, the source model's prediction averaged over 8 mirrored / turned inputs
    ema_decay: float = 0.99  # "ema": teacher = decay * teacher + (1 - decay) * student, every step

    def validate(self, where: str = "pose.unsup") -> None:
        """Raises ConfigError naming the first bad field."""
        if self.l2d_robust not in ("none", "huber", "truncated"):
            raise ConfigError(f"{where}.l2d_robust", f"must be none, huber or truncated, got '{self.l2d_robust}'")
        if not self.l2d_delta > 0:
            raise ConfigError(f"{where}.l2d_delta", f"must be > 0, got {self.l2d_delta}")
        if self.l2d_view_delta < 0:
            raise ConfigError(f"{where}.l2d_view_delta", f"must be >= 0, got {self.l2d_view_delta}")
        if self.teacher not in ("last", "ema", "tta"):
            raise ConfigError(f"{where}.teacher", f"must be last, ema or tta, got '{self.teacher}'")
        if not 0.0 <= self.ema_decay < 1.0:
            raise ConfigError(f"{where}.ema_decay", f"must be in [0, 1), got {self.ema_decay}")
        if self.prior_units not in ("m", "mm"):
            raise ConfigError(f"{where}.prior_units", f"must be m or mm, got '{self.prior_units}'")


@dataclass
class TriangulationConfig:
    """Confidence-weighted DLT with RANSAC over view subsets."""

    min_confidence: float = 0.2  # 2D joints below this are not used
    inlier_px: float = 0.06  # reprojection inlier threshold, fraction of the person's image height
    min_views: int = 2  # consistent views a joint needs (fewer: confidence 0)


@dataclass
class ConsistencyConfig:
    """Multi-view consistency of the 2D joints before the network (perception.pose.pose2d_consistency)."""

    enabled: bool = True  # check each player's 2D joints against its other views before the network
    inlier: float = 0.08  # error (person heights) up to which a view's joint agrees with the other views
    drop: float = 0.25  # error at which a joint's confidence is scaled by ``floor``
    floor: float = 0.1  # confidence factor of the worst-disagreeing joints
    swap: bool = True  # swap a view's left / right pair that fits the other views better swapped

    def validate(self, where: str = "pose.consistency") -> None:
        if not 0 < self.inlier < self.drop:
            raise ConfigError(f"{where}.inlier", f"must be > 0 and below drop ({self.drop}), got {self.inlier}")
        if not 0 <= self.floor <= 1:
            raise ConfigError(f"{where}.floor", f"must be in [0, 1], got {self.floor}")


TTA_CHOICES = ("none", "flip", "d4")  # pose.tta (perception.pose.model.tta_transforms)
MIRROR_CHECK_CHOICES = ("auto", "on", "off")  # pose.mirror_check
ENGINES = ("torch", "onnxruntime")  # pose.engine (perception.pose.engine)
# pose.cube_columns' default on a football pitch: 16 of the 24 columns, chosen on tuning seed 101 (MPJPE against the
# whole cube: 20 -0.10, 16 +0.10, 14 +0.64 mm; docs/bench/history/pipeline.md, "Session 20 (ospeed)")
FOOTBALL_CUBE_COLUMNS = 16


@dataclass
class PoseConfig:
    """Settings of the pose stage; every field has a default."""

    estimator: str = "auto"  # "auto" (network when a checkpoint is given, else triangulation) | "triangulation"
    checkpoint: str = ""  # a PointVoxel checkpoint; empty -> the shipped one for the variant, else triangulation
    net: NetConfig = field(default_factory=NetConfig)
    triangulation: TriangulationConfig = field(default_factory=TriangulationConfig)
    consistency: ConsistencyConfig = field(default_factory=ConsistencyConfig)
    # per-player point crop around the track box (when the detector attached no points)
    crop_margin_m: float = 0.2  # grown around the box footprint
    floor_clear_m: float = 0.08  # points lower than this are floor
    max_points: int = 1024  # random subsample above this
    # 2D pose -> track association (perception.pose.association): centre distance and height ratio
    assoc_min_affinity: float = 0.3  # weakest accepted affinity of a 2D pose to a projected track box
    batch_size: int = 32  # players per network forward (32: one forward for a football frame's 25 people)
    # back-project each player's heatmaps from at most this many views: those with the most 2D evidence
    # times pixels per metre (perception.pose.backprojection.select_views; 0: every view)
    max_views: int = 6
    # back-project the heatmaps into the inner C x C vertical columns of each player's voxel cube only, the
    # outer ones 0 (perception.pose.backprojection.inner_columns; 0 or >= the resolution: the whole cube).
    # None (default): by the rig's court, 16 (FOOTBALL_CUBE_COLUMNS) on a football pitch, where a player is small in
    # every view, the whole cube on any other court; 0: the whole cube everywhere (docs/bench/history/pipeline.md,
    # "Session 19 (ospeed)", "Session 20 (ospeed)")
    cube_columns: int | None = None
    # test-time augmentation of the network: "none" | "flip" (2 forwards: + the left/right mirror) | "d4"
    # (8: mirror x quarter turns); joints averaged by sharpness (perception.pose.model.PoseModel.forward_tta)
    tta: str = "none"
    # what runs the fast network's three plane U-Nets on the CPU: "torch" | "onnxruntime" (ONNX Runtime's CPU
    # provider, torch when it is not installed; perception.pose.engine, docs/bench/history/pipeline.md,
    # "Session 23 (engine)")
    engine: str = "onnxruntime"
    threads: int = 1  # torch threads at run time (2 threads oversubscribe a shared 2-core CPU: 2.7x slower, measured)
    profile_min_frames: int = 5  # frames of history before a body profile is published
    # fit each pose to its track's median bone lengths so far (perception.pose.bonefit): uncertain joints move
    bone_fit: bool = True
    bone_fit_min_frames: int = 5  # poses of a track before its lengths are imposed
    bone_fit_iters: int = 3  # projection sweeps over the 14 bones (3 and 5 measure the same)
    # relabel a skeleton left / right when its facing disagrees with its track's recent facings, travel, knees,
    # elbows and nose (a whole-body mirror of the 2D in every view; perception.pose.pose_mirror): "auto" (on
    # when a real single-view estimator runs here, pose2d_source mediapipe; off for the frame's own 2D) | "on" | "off"
    mirror_check: str = "auto"
    # where 2D poses come from: "frame" (the frame's own: simulated detector or files) | "mediapipe" (a real
    # estimator on player crops, perception.pose.pose2d_source; needs .venv-mediapipe, see docs/pose2d.md)
    pose2d_source: str = "frame"
    # what a pose rests on (Pose.state, perception.pose.states) and when it is flagged implausible
    points_checkpoint: str = ""  # points-only checkpoint for players with no 2D pose (empty: weights/points.pt
    # when shipped, else such players are NOT_ESTIMATED)
    heatmaps_checkpoint: str = ""  # heatmaps-only checkpoint for players with 2D poses but no points (empty:
    # weights/heatmaps.pt when shipped, else such players are triangulated)
    min_points: int = 20  # LiDAR points a player needs for the point modality
    min_2d_joints: int = 4  # detected 2D joints (all views together) a player needs for the image modality
    min_placed_joints: int = 8  # triangulated joints a pose needs; fewer: NOT_ESTIMATED
    plausible_max_deviation: float = 0.4  # largest relative bone deviation of a reported (fitted) pose
    profile_max_deviation: float = 1.0  # a raw pose further off than this does not feed the body profile
    implausible_confidence_scale: float = 0.25  # confidences of an IMPLAUSIBLE pose are multiplied by this

    def validate(self, where: str = "pose") -> None:
        """Raises ConfigError for a bad ``pose.engine`` when the file is read (the stage checks the rest where
        it is built)."""
        if self.engine not in ENGINES:
            raise ConfigError(f"{where}.engine", f"must be one of {', '.join(ENGINES)}, got {self.engine!r}")


def cube_columns_for(config: PoseConfig, court: str) -> int:
    """The ``pose.cube_columns`` a rig on ``court`` runs with: the configured value, or when it is None (the
    default) ``FOOTBALL_CUBE_COLUMNS`` on a football pitch and 0 (the whole cube) on any other court.

    Raises:
        ConfigError: a value that is not None or a whole number >= 0.
    """
    c = config.cube_columns
    if c is None:
        return FOOTBALL_CUBE_COLUMNS if court == "football" else 0
    if not isinstance(c, int) or isinstance(c, bool) or c < 0:
        raise ConfigError("pose.cube_columns", f"must be a whole number >= 0 (0: the whole cube) or null (by the "
                                               f"court), got {c!r}")
    return c


def mirror_check_enabled(config: PoseConfig) -> bool:
    """Whether ``pose.mirror_check`` runs: "on", or "auto" with a real single-view 2D estimator run here
    (its whole-body mirrors are what the check undoes; on the simulated detector's 2D it only adds false
    flips of unusual poses)."""
    if config.mirror_check not in MIRROR_CHECK_CHOICES:
        raise ConfigError("pose.mirror_check", f"must be one of {', '.join(MIRROR_CHECK_CHOICES)}, "
                                               f"got '{config.mirror_check}'")
    return config.mirror_check == "on" or (config.mirror_check == "auto" and config.pose2d_source != "frame")

"""Configuration of the detection stage (a section of `perception.config.CourtsideConfig`).

Two detectors share this section: the geometric one (``detector: geometric``, no weights) and the
multimodal BEV network (``detector: bev``, needs a checkpoint). Every field has a default; the YAML loader
refuses unknown keys. ``BevTrainConfig`` is a training option (``perception.config_train``), not part of
the runtime section; the checkpoint owns every ``BevConfig`` field but the two decoding thresholds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["DetectionConfig", "GeometricConfig", "BevConfig", "BevTrainConfig"]


@dataclass
class GeometricConfig:
    """Settings of the geometric detector (`perception.detection.geometric`)."""

    # region of interest: the court grown by this margin (m); clusters whose centre is outside never
    # become players. "auto" uses the court only when the fitted floor is at z ~ 0 (a court-frame cloud);
    # "court" always; "none" keeps the whole cloud (e.g. an already cropped recording in its own frame).
    margin_m: float = 1.0
    roi: str = "auto"  # "auto" | "court" | "none" (see margin_m)
    roi_pad_m: float = 0.6  # extra band clustered beyond the margin, so a body on the edge is judged whole
    # outer band: people whose centre is beyond the margin but within this of the court are reported
    # separately in Detections.outside_boxes (never as players; the tracker only follows a player who
    # leaves with them). 0 or <= margin_m: no outer band.
    outer_margin_m: float = 4.0
    z_max_m: float = 2.85  # points higher than this above the floor are dropped (backboards, rims)
    # floor: robust plane fit z = a x + b y + c
    floor_band_m: float = 0.25  # initial band around the floor mode used for the fit
    floor_iterations: int = 4  # least-squares refits of the plane, each on the points near the last
    floor_sample: int = 8000  # about this many points (a strided subset) are used for the fit
    floor_clear_m: float = 0.12  # points lower than this above the plane are floor
    max_tilt_deg: float = 5.0  # a fit steeper than this is refused (flat floor assumed)
    # bird's-eye grid and clustering
    cell_m: float = 0.1
    close_cells: int = 1  # occupied cells are dilated by this many cells before connected components
    min_points: int = 25  # fewer points in a cluster: noise, not a person
    # splitting touching players: peaks of the smoothed upper-body density
    upper_min_m: float = 0.9  # points above this height form the upper-body density map
    peak_sigma_m: float = 0.12  # Gaussian smoothing of the density map
    peak_min_sep_m: float = 0.32  # two peaks closer than this are one person
    peak_rel: float = 0.3  # a peak weaker than this fraction of its cluster's strongest is dropped
    peak_min_points: int = 12  # a person needs at least this many upper-body points
    refine_iterations: int = 2  # k-means steps refining the peak -> point assignment
    split_extent_m: float = 0.9  # upper body (3-97 %) longer than this along its major axis: two people
    split_three_m: float = 1.5  # ... longer than this: three people
    split_min_sep_m: float = 0.3  # ... unless the two halves' centres are closer than this
    merge_sep_m: float = 0.45  # parts of two different splits closer than this may be one person
    # a split stands only where the parts' boundary is a valley of the density along the split axis (its
    # points < this x the sparser part's densest window): one player with arms spread has its torso there.
    # 0: no valley test
    split_valley: float = 0.85
    arms_merge_m: float = 1.2  # two people closer than this may be one player with arms spread (0: never)
    arms_legs_m: float = 0.6  # ... when their points below upper_min_m span less than this between them
    arms_valley: float = 0.5  # ... and the density between them is not a valley this deep (see split_valley)
    # splitting players in a crowd at their heads (heads stay apart when bodies touch): tried on a person
    # whose upper body's spread along its major axis (std) is at least head_split_sd_m. Off by default: it
    # raises recall in crowds but also splits some single players, which cost the tracker more than the
    # recall gave on the tuning sequences (docs/bench/history/tracking.md)
    head_split: bool = False
    head_split_sd_m: float = 0.25  # see head_split
    head_min_m: float = 1.2  # a head is at least this high
    head_top_radius_m: float = 0.2  # ... and the highest point within this (BEV)
    head_band_m: float = 0.25  # its support: points within 0.12 m (BEV) and this far below it
    head_min_points: int = 5  # ... at least this many
    head_min_sep_m: float = 0.25  # two heads closer than this are one
    # rejection of non-human clusters
    min_top_m: float = 0.95  # the highest point of a person is at least this high (crouching)
    max_top_m: float = 3.2  # ... and at most this high
    min_body_m: float = 1.0  # a person's points span at least this height (crouching; jumping people too)
    min_extent_m: float = 0.22  # BEV major extent below this: a post or pole
    max_extent_m: float = 1.6  # BEV major extent above this after splitting: not one person
    post_clear_m: float = 0.25  # points within this radius of a known court post are dropped
    # output
    min_box_m: float = 0.4  # boxes are at least this long and wide
    occlusion_iou: float = 0.3  # 2D overlap with a nearer box above this -> the view is invalid
    occlusion_measure: str = "iou"  # "iou" (2D IoU) | "cover" (fraction of the farther box covered)
    keep_points: bool = False  # attach each detection's points to Detections.points


@dataclass
class BevConfig:
    """Shape of the multimodal BEV network (`perception.detection.bev`); stored in its checkpoint."""

    voxel_m: float = 0.2  # pillar size on the ground grid
    x_range: tuple[float, float] = (-15.2, 15.2)  # court frame, metres (court + margin)
    y_range: tuple[float, float] = (-8.8, 8.8)  # court frame, metres, across the court
    z_range: tuple[float, float] = (-0.3, 3.0)  # heights; the top is used (points from 5 cm above the floor)
    pillar_channels: int = 16  # features per pillar (the pseudo-image channels)
    backbone_channels: tuple[int, ...] = (16, 32, 64)  # per scale (strides 1, 2, 4); the small CPU config
    up_channels: int = 16  # each deconvolved scale
    image_branch: bool = True  # fuse the camera views (false: LiDAR pillars only)
    image_channels: int = 8  # channels of each view's feature map projected to BEV
    image_width: tuple[int, ...] = (16, 24, 32, 48)  # ResNet-18-style stage widths (small config)
    image_size: tuple[int, int] = (96, 72)  # (W, H) the views are resized to before the CNN
    max_views: int = 4  # camera views fused at most
    # score targets: 0 = binary discs; > 0 = a CenterNet Gaussian heat map of this
    # width (m) with the penalty-reduced focal loss (only training reads it; decoding is the same)
    heatmap_sigma_m: float = 0.1
    # both tuned on the training runs' validation frames (best F1; docs/bench/history/detection.md)
    score_threshold: float = 0.35
    nms_radius_m: float = 0.25  # of two peaks closer than this, the weaker goes


@dataclass
class BevTrainConfig:
    """Training settings of `courtside train detector`."""

    epochs: int = 6  # passes over the training frames
    batch_size: int = 4  # frames per step
    lr: float = 2e-3  # AdamW learning rate
    weight_decay: float = 1e-4  # AdamW weight decay
    val_fraction: float = 0.15  # the last part of each sequence, held out for validation
    threads: int = 1  # 2 threads on a shared, loaded 2-core machine ran 8x slower (OpenMP contention)
    seed: int = 0  # torch and numpy seed (batch order, initial weights)
    focal_alpha: float = 0.25  # focal loss of the score map: positive-class weight
    focal_gamma: float = 2.0  # ... and focusing exponent
    box_weight: float = 1.0  # weight of the box regression loss
    dir_weight: float = 0.2  # weight of the heading-direction loss
    # frames are drawn with probability ~ 1 + close_pair_weight x (players < 0.8 m from another); 0: shuffle
    close_pair_weight: float = 0.0


@dataclass
class DetectionConfig:
    """Settings of the detection stage; every field has a default."""

    detector: str = "geometric"  # "geometric" | "bev"
    checkpoint: str = ""  # BEV network checkpoint ("" = the shipped one)
    geometric: GeometricConfig = field(default_factory=GeometricConfig)
    bev: BevConfig = field(default_factory=BevConfig)

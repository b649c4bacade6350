"""Configuration of the tracking stage (a section of `perception.config.CourtsideConfig`).

The paper's Table-1 switches are plain fields (``affinity``, ``regain``, ``regain_geometry``,
``follow_outside``); the named ablations in ``ABLATIONS`` set them. What every row ran with the same way is
no field but the tracker's behaviour: a regained in-field gap, a reported track's short miss (at most
``phases.RECENT_MISSES`` frames) and a new track's tentative frames are always reported as gap fills, and a
tentative track dies after ``phases.TENTATIVE_MAX_MISSES`` miss. A config file that still sets one of the
keys those fields had (``RETIRED_KEYS``) is refused with one line naming the key, like any unknown key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from perception.errors import ConfigError

__all__ = ["TrackingConfig", "ABLATIONS", "EXTRA_ABLATIONS", "ablation_config", "RETIRED_KEYS"]

# keys of fields every benchmark row set the same way, now the tracker's fixed behaviour
RETIRED_KEYS = {
    "fill_short_gaps": "always on: a reported track's short miss is reported as gap fills",
    "fill_births": "always on: a new track's tentative frames are reported once it is confirmed",
    "interpolate_gaps": "always on: a regained in-field gap up to interpolate_max_s is interpolated",
    "tentative_max_misses": "fixed at 1",
    "appearance_center_rate": "removed (0: no running-mean feature subtracted)",
}


@dataclass
class TrackingConfig:
    """Settings of the tracking stage; every field has a default."""

    # --- Table-1 switches ---------------------------------------------------------------------
    affinity: str = "2d+3d"  # "3d" (DIoU only) | "2d" (appearance only) | "2d+3d" (alpha-fused)
    regain: bool = True  # keep lost tracks and regain them from unmatched detections
    regain_geometry: bool = True  # the regain module's edge / local-radius / player-count constraints
    follow_outside: bool = True  # follow a confirmed player off the court with Detections.outside_boxes
    # --- association --------------------------------------------------------------------------
    alpha: float = 0.5  # S = alpha * S_ge + (1 - alpha) * S_ap
    match_threshold: float = 0.35  # minimum DIoU of a match (appearance-only: minimum S_ap)
    gate_m: float = 1.6  # maximum BEV distance predicted track -> detection for a match
    gate_growth_mps: float = 1.0  # the gate grows by this per second without a match (lost tracks)
    min_score: float = 0.0  # detections below this score are ignored
    # --- motion model -------------------------------------------------------------------------
    motion: str = "cv"  # "cv" constant velocity | "ca" constant acceleration
    process_noise: float = 6.0  # white-noise acceleration (cv) / jerk (ca) spectral density, m^2/s^3
    measurement_noise_m: float = 0.08  # std of a detection centre
    # the reported centre of a track matched this frame: filter state + w * (matched box centre - filter state).
    # 0: the filter state alone (its steady-state gain peaks above 1 at 0.1-1 Hz: 1-s displacements read ~1 %
    # long); 1: the matched box centre; unmatched frames report the filter state (docs/tracking.md)
    report_detection_weight: float = 0.5
    # --- lifecycle ----------------------------------------------------------------------------
    birth_hits: int = 2  # matched frames before a track is confirmed
    lost_max_s: float = 60.0  # a lost (in-field) track is dropped after this long
    left_max_s: float = 120.0  # a track seen leaving is kept this long for regain across its edge
    predict_lost_s: float = 1.0  # a lost track's filter extrapolates at most this long, then it stays put
    # --- appearance ---------------------------------------------------------------------------
    encoder: str = "histogram"  # "histogram" | "cnn" | "none" (features may also come in Detections)
    cnn_weights: str = ""  # checkpoint path; "" = the shipped perception/tracking/weights/reid.pt
    bank_size: int = 16  # K: features kept per track
    bank_frames: int = 60  # l: features older than this many frames are forgotten
    top_k: int = 3  # top-k cosine similarities per view, averaged
    appearance_floor: float = 0.6  # the cosine mapped to S_ap = 0 (S_ap is linear from here to cosine 1)
    # > 0: a matched detection within this (BEV, m) of another detection or of another track's prediction
    # adds nothing to its track's memory bank (its crops show two players; a merged box is not one player)
    bank_hold_m: float = 0.5
    # --- regain -------------------------------------------------------------------------------
    regain_threshold: float = 0.55  # score above which a detection takes a lost track's id
    regain_radius_m: float = 1.0  # local radius right after a loss inside the field
    regain_radius_growth_mps: float = 2.5  # radius growth per second lost
    regain_radius_max_m: float = 15.0
    edge_margin_m: float = 1.5  # lost within this of an edge (or outside) while moving out -> "left"
    entry_margin_m: float = 2.0  # a detection within this of an edge (or outside) may enter across it
    exit_radius_m: float = 6.0  # > 0: a left track may also come back across another edge this near its exit
    exit_radius_growth_mps: float = 1.0  # ... that radius grows by this per second out (capped at regain_radius_max_m)
    # --- edge rules: a rig that does not see the court's edges (regain.py; a pitch edge seen in ~30 % of frames)
    edge_rules: str = "auto"  # "always" | "never" | "auto" (= for the courts in regain.WIDE_COURTS: football)
    entry_far_m: float = 6.0  # ... a young track this far inside an edge, moving inward, may enter across it
    entry_inward_mps: float = 0.5  # ... "moving inward": velocity component into the field of at least this
    entry_back_s: float = 2.0  # ... or up to this many seconds of its inward speed inside (a runner first seen late)
    exit_horizon_s: float = 3.0  # ... a lost track that its velocity carries across an edge within this has left
    edge_regain_threshold: float = 0.40  # ... the regain threshold of a track that left across an edge
    wide_regain_threshold: float = 0.35  # ... the regain threshold of a track lost inside (few close encounters)
    edge_rank_per_m: float = 0.005  # ... cost per metre from the exit point, ranking left tracks of equal score
    regain_at_prediction: bool = True  # ... an in-field lost track is regained around its filter prediction
    regain_seed_velocity: bool = True  # ... a track regained after a short gap takes the gap's mean velocity
    recent_exit_s: float = 1.0  # ... a track that left at most this long ago is also regained like one lost inside
    # the team sheet: how many people (players + officials) are on the field; 0 = not known. Once the tracker
    # holds this many ids (confirmed, regained, lost or left), a young track is somebody it already has: its
    # regain threshold drops to roster_regain_threshold for lost tracks last seen within roster_near_m of it
    # (the geometry constraints still apply)
    roster_size: int = 0
    roster_regain_threshold: float = 0.3
    roster_near_m: float = 10.0
    follow_gate_m: float = 1.0  # an outer-band box this near a track's prediction (m) continues it off court
    follow_lost_s: float = 1.0  # ... and a followed track missing band boxes is still followed this long
    # > 0: a track that left off the court at most this long ago (s) is followed again by an outer-band box no
    # other track took, within follow_gate_m + refollow_mps * (seconds since its last match) of where it was last
    # matched (a player the band lost for a while, in a corner the LiDAR sees sparsely); 0: never
    refollow_s: float = 3.0
    refollow_mps: float = 3.0  # ... the reach's growth per second since the last match
    count_radius_m: float = 0.0  # > 0: the player-count check counts within this (at most r(t)); 0: within r(t)
    # > 0: a lost / left / followed track may be regained only by a young track within
    # regain_reach_mps * (seconds since the track's last match) + regain_reach_margin_m of where it was last
    # matched (no player covers more); 0: no such gate
    regain_reach_mps: float = 10.0
    regain_reach_margin_m: float = 1.0  # ... plus this (m: box-centre noise, a first step)
    interpolate_max_s: float = 1.5  # a regained in-field gap at most this long is filled by linear interpolation
    duplicate_radius_m: float = 0.8  # a young track this near (BEV) a track matched in the same frame ...
    duplicate_hits: int = 2  # ... needs this many hits before it may take a lost id (a split detection of a
    # tracked player lasts a frame or two; 1 = no such wait)
    # > 0: ... except for a lost track lost at most this long ago (s) whose last match is within duplicate_lost_m
    # of the young track (a player hidden beside another one who shows for a frame where he was lost); 0: always
    duplicate_lost_s: float = 0.0
    duplicate_lost_m: float = 2.0  # ... the reach of that exception (m)

    def validate(self) -> TrackingConfig:
        """Check ranges and choices.

        Returns:
            self.

        Raises:
            ConfigError: naming the field and the reason.
        """
        if self.affinity not in ("3d", "2d", "2d+3d"):
            raise ConfigError("tracking.affinity", f"'{self.affinity}' is not one of 3d, 2d, 2d+3d")
        if self.motion not in ("cv", "ca"):
            raise ConfigError("tracking.motion", f"'{self.motion}' is not one of cv, ca")
        if self.edge_rules not in ("always", "never", "auto"):
            raise ConfigError("tracking.edge_rules", f"'{self.edge_rules}' is not one of always, never, auto")
        if self.encoder not in ("histogram", "cnn", "none"):
            raise ConfigError("tracking.encoder", f"'{self.encoder}' is not one of histogram, cnn, none")
        if not -1.0 <= self.appearance_floor < 1.0:
            raise ConfigError("tracking.appearance_floor", f"{self.appearance_floor} is outside [-1, 1)")
        if not 0.0 <= self.alpha <= 1.0:
            raise ConfigError("tracking.alpha", f"{self.alpha} is outside [0, 1]")
        if not 0.0 <= self.report_detection_weight <= 1.0:
            raise ConfigError("tracking.report_detection_weight", f"{self.report_detection_weight} is outside [0, 1]")
        for name in ("bank_size", "bank_frames", "top_k", "birth_hits", "duplicate_hits"):
            if getattr(self, name) < 1:
                raise ConfigError(f"tracking.{name}", f"must be >= 1, got {getattr(self, name)}")
        for name in ("follow_lost_s", "refollow_s", "refollow_mps", "exit_radius_m", "exit_radius_growth_mps", "entry_margin_m", "edge_margin_m",
                     "bank_hold_m", "entry_far_m", "entry_inward_mps", "edge_regain_threshold", "edge_rank_per_m",
                     "wide_regain_threshold", "exit_horizon_s", "recent_exit_s", "entry_back_s", "roster_size",
                     "roster_near_m", "roster_regain_threshold", "count_radius_m", "duplicate_radius_m",
                     "regain_reach_mps", "regain_reach_margin_m", "duplicate_lost_s", "duplicate_lost_m"):
            if getattr(self, name) < 0:
                raise ConfigError(f"tracking.{name}", f"must be >= 0, got {getattr(self, name)}")
        for name in ("gate_m", "follow_gate_m", "measurement_noise_m", "process_noise", "regain_radius_m"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"tracking.{name}", f"must be > 0, got {getattr(self, name)}")
        return self


# The paper's Table 1 rows, in order.
ABLATIONS: dict[str, dict] = {
    "3d": {"affinity": "3d", "regain": False, "regain_geometry": False, "encoder": "none", "follow_outside": False},
    "2d": {"affinity": "2d", "regain": False, "regain_geometry": False, "follow_outside": False},
    "2d+3d": {"affinity": "2d+3d", "regain": False, "regain_geometry": False, "follow_outside": False},
    "2d+3d+regain": {"affinity": "2d+3d", "regain": True, "regain_geometry": False, "follow_outside": False},
    "full": {"affinity": "2d+3d", "regain": True, "regain_geometry": True, "follow_outside": True},
}
# Extra rows (not in Table 1; run with --ablation NAME): what following players off the court with the
# detector's outer band adds on its own, and the full method without it (session-1 behaviour).
EXTRA_ABLATIONS: dict[str, dict] = {
    "3d+follow": {**ABLATIONS["3d"], "follow_outside": True},
    "full-nofollow": {**ABLATIONS["full"], "follow_outside": False},
}


def ablation_config(name: str, base: TrackingConfig | None = None) -> TrackingConfig:
    """The config of a named ablation (a row of Table 1) on top of ``base``.

    Raises:
        ConfigError: for an unknown ablation name.
    """
    rows = {**ABLATIONS, **EXTRA_ABLATIONS}
    if name not in rows:
        raise ConfigError("ablation", f"unknown ablation '{name}'; known: {', '.join(rows)}")
    base = base or TrackingConfig()
    return dataclasses.replace(base, **rows[name]).validate()

"""Simulated rigs: nodes of a Livox Mid-100 (three Mid-40 units side by side) beside a camera.

A node is mounted at ``position`` (court frame, metres) and aimed at ``target``. Its LiDAR sensor frame
follows Livox's convention (x forward, y left, z up); ``LidarNode.rotation`` / ``translation`` map sensor ->
court. The camera sits ``camera_offset_m`` above the LiDAR with the same aim, OpenCV axes (x right, y down,
z forward), world -> camera ``R``, ``T``, and the paper's lens: 2048 x 1536 px, focal ~1200 px and the
radial distortion measured in the paper's calibration (k1 -0.10, k2 0.093, k3 -0.017).

Presets:

- ``basketball-4``: the paper's layout — four nodes near the corners of a 34 x 17.6 m rectangle around
  the 28 x 15 m court (the paper's calibration puts its cameras there), 2 m up, each aimed so its
  98.4 deg field covers the court;
- ``soccer-8``: eight nodes around a 105 x 68 m pitch (four corners, four beside the half-way zones),
  6 m up on masts. It covers the middle of the pitch but not its edges: its nodes stand within 2-6 m of
  the lines, so the band in front of them lies below their field of view, and the rest of each line is
  seen only at the edge of a corner node's field or from 60-110 m across the pitch (a standing player
  at the touchline gets a median of ~22 points, the detector needs 25);
- ``soccer-16``: a stadium rig that also covers the edges and the run-off: per quadrant (mirrored into
  the other three) two 6 m masts 4 m behind the goal line (one aimed along the goal line to the corner,
  one across the penalty area), one node on the stand's corner 10 m up and 10 m back, and a 6 m mast
  4 m behind the touchline aimed along it past the half-way line. Every point of the pitch and of a 4 m
  band around it lies in the cones of Mid-40 units worth at least 1.5 units at 30 m. The layout was
  chosen by a coverage search over candidate mounts (rays through each 0.5 m cell at player heights,
  ``docs/bench/history/simulate.md``), not on any sequence.

Random rigs (``random:SEED`` or ``random:SEED:N``, ``random_rig``): a seeded generator of generic
basketball rigs, for training data that has seen many layouts (players seen by 2, 3, 4 ... cameras from many
angles and heights). Its distribution (fixed in session 4 before any result on the shifted target domain):

- N nodes, uniform in 3..6 unless given (2..12 allowed);
- azimuths around the court centre uniform on the circle, redrawn while two nodes are closer than 25 deg;
- each node on the ray from the centre at its azimuth, a stand-off uniform in 1.5..8 m beyond the court's
  boundary rectangle, and a height uniform in 1.8..8 m (tripods to balconies);
- aimed at a point uniform in the middle half of the court (|x| <= 7 m, |y| <= 3.75 m), 0..1.2 m up;
- a whole rig is drawn again (up to 500 times) until every point of a 15 x 9 grid over the court, 1 m up,
  is inside at least two camera images.

A custom rig is a rig file (YAML or JSON) read by ``perception.io.rigfile.read_rig``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import ConfigError
from perception.geometry.camera import Camera
from perception.types import LidarNode, Rig

__all__ = [
    "NodeMount",
    "MID40_FOV_DEG",
    "MID100_UNIT_YAW_DEG",
    "CAMERA_SIZE",
    "CAMERA_FOCAL_PX",
    "CAMERA_DIST",
    "PRESETS",
    "make_rig",
    "preset_rig",
    "random_rig",
    "parse_random_spec",
    "load_rig",
    "preset_for_court",
    "unit_rotations",
]

MID40_FOV_DEG = 38.4  # circular field of view of one Mid-40 unit
MID100_UNIT_YAW_DEG = (30.0, 0.0, -30.0)  # left, centre, right unit boresights: 38.4 + 2 * 30 = 98.4 deg
CAMERA_SIZE = (2048, 1536)  # width, height (px), as in the paper's calibration
CAMERA_FOCAL_PX = 1200.0
CAMERA_DIST = np.array([-0.10, 0.093, 0.0, 0.0, -0.017])  # k1, k2, p1, p2, k3 (paper's lenses)


@dataclass(frozen=True)
class NodeMount:
    """Where one node stands and what it looks at (court frame, metres)."""

    node_id: str
    position: tuple[float, float, float]
    target: tuple[float, float, float]
    camera_offset_m: float = 0.15  # camera centre above the LiDAR centre


def _sensor_rotation(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Sensor -> court rotation whose columns are the sensor's forward, left and up axes."""
    fwd = target - position
    fwd = fwd / np.linalg.norm(fwd)
    left = np.cross(np.array([0.0, 0.0, 1.0]), fwd)
    if np.linalg.norm(left) < 1e-9:
        raise ConfigError("rig.target", "a node may not look straight up or down")
    left /= np.linalg.norm(left)
    up = np.cross(fwd, left)
    return np.stack([fwd, left, up], axis=1)


def unit_rotations(units: int = 3) -> np.ndarray:
    """Rotations (units, 3, 3) of each Mid-40 unit's boresight frame inside the node's sensor frame."""
    yaws = MID100_UNIT_YAW_DEG if units == 3 else (0.0,) * units
    out = []
    for yaw in np.radians(yaws):
        c, s = np.cos(yaw), np.sin(yaw)
        out.append(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))
    return np.stack(out)


def make_rig(name: str, court: str, mounts: list[NodeMount], rate_hz: float = 10.0) -> Rig:
    """Build a rig of Mid-100 + camera nodes.

    Args:
        name: rig name.
        court: court name known to ``perception.geometry.courts``.
        mounts: one ``NodeMount`` per node.
        rate_hz: frame rate.

    Returns:
        The ``Rig`` (cameras at full 2048 x 1536 resolution).

    Raises:
        ConfigError: a mount is degenerate.
    """
    nodes, cams = [], []
    w, h = CAMERA_SIZE
    K = np.array([[CAMERA_FOCAL_PX, 0.0, (w - 1) / 2], [0.0, CAMERA_FOCAL_PX, (h - 1) / 2], [0.0, 0.0, 1.0]])
    for m in mounts:
        pos = np.asarray(m.position, dtype=np.float64)
        tgt = np.asarray(m.target, dtype=np.float64)
        rot = _sensor_rotation(pos, tgt)
        nodes.append(LidarNode(m.node_id, rot, pos, "mid100", 3))
        cam_pos = pos + np.array([0.0, 0.0, m.camera_offset_m])
        # OpenCV camera axes in court coordinates: right = -left, down = -up, forward
        r_wc = np.stack([-rot[:, 1], -rot[:, 2], rot[:, 0]], axis=0)
        cams.append(
            Camera(
                f"cam{m.node_id[4:] if m.node_id.startswith('node') else m.node_id}",
                K.copy(),
                r_wc,
                -r_wc @ cam_pos,
                w,
                h,
                CAMERA_DIST.copy(),
            )
        )
    return Rig(name, court, tuple(nodes), tuple(cams), rate_hz)


def _aim_over(position: np.ndarray, hl: float, hw: float, z: float = 0.0) -> tuple[float, float, float]:
    """A target on the floor at the bisector of the court's angular extent seen from ``position``."""
    corners = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    ang = np.arctan2(corners[:, 1] - position[1], corners[:, 0] - position[0])
    centre = np.arctan2(-position[1], -position[0])
    rel = np.angle(np.exp(1j * (ang - centre)))
    mid = centre + 0.5 * (rel.max() + rel.min())
    dist = 0.6 * float(np.hypot(position[0], position[1]))
    return (float(position[0] + dist * np.cos(mid)), float(position[1] + dist * np.sin(mid)), z)


def _basketball_4() -> Rig:
    mounts = []
    for i, (sx, sy) in enumerate([(-1, -1), (1, -1), (1, 1), (-1, 1)]):
        pos = np.array([sx * 17.0, sy * 8.8, 2.0])
        mounts.append(NodeMount(f"node{i}", tuple(pos), _aim_over(pos, 14.0, 7.5, z=1.0)))
    return make_rig("basketball-4", "basketball", mounts)


def _soccer_8() -> Rig:
    spots = [
        (-56.0, -38.0),
        (56.0, -38.0),
        (56.0, 38.0),
        (-56.0, 38.0),
        (-20.0, -40.0),
        (20.0, -40.0),
        (20.0, 40.0),
        (-20.0, 40.0),
    ]
    targets = [
        (-30.0, -12.0),
        (30.0, -12.0),
        (30.0, 12.0),
        (-30.0, 12.0),
        (-14.0, -4.0),
        (14.0, -4.0),
        (14.0, 4.0),
        (-14.0, 4.0),
    ]
    mounts = [
        NodeMount(f"node{i}", (x, y, 6.0), (tx, ty, 0.0))
        for i, ((x, y), (tx, ty)) in enumerate(zip(spots, targets, strict=True))
    ]
    return make_rig("soccer-8", "football", mounts)


# soccer-16: per quadrant (mirrored into the other three) position (x, y, z) and floor target (x, y)
_SOCCER_16_QUADRANT = (
    ((56.5, 12.0, 6.0), (39.0, 42.0)),  # mast 4 m behind the goal line, aimed along it to the corner
    ((56.5, 24.0, 6.0), (39.0, -6.0)),  # mast 4 m behind the goal line, aimed across the penalty area
    ((62.5, 44.0, 10.0), (34.0, 24.0)),  # stand corner, 10 m up, aimed at the quarter of the pitch
    ((12.0, 38.0, 6.0), (-18.0, 20.5)),  # mast 4 m behind the touchline, aimed along it past half-way
)


def _soccer_16() -> Rig:
    mounts = []
    for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        for (x, y, z), (tx, ty) in _SOCCER_16_QUADRANT:
            mounts.append(
                NodeMount(f"node{len(mounts)}", (sx * x, sy * y, z), (sx * tx, sy * ty, 0.0))
            )
    return make_rig("soccer-16", "football", mounts)


RANDOM_NODES = (3, 6)  # inclusive range of the node count when not given
RANDOM_STANDOFF_M = (1.5, 8.0)  # beyond the court's boundary rectangle
RANDOM_HEIGHT_M = (1.8, 8.0)
RANDOM_MIN_SEPARATION_DEG = 25.0
RANDOM_AIM_FRACTION = 0.5  # aim points within this fraction of the court's half length / half width
RANDOM_AIM_Z_M = (0.0, 1.2)
RANDOM_MIN_VIEWS = 2  # every court grid point (1 m up) inside at least this many camera images


def _ray_to_rectangle(theta: float, hl: float, hw: float) -> float:
    """Distance from the centre along azimuth ``theta`` to the rectangle of half sizes ``hl`` x ``hw``."""
    c, s = abs(np.cos(theta)), abs(np.sin(theta))
    return float(min(hl / c if c > 1e-12 else np.inf, hw / s if s > 1e-12 else np.inf))


def _court_views(rig: Rig, hl: float, hw: float) -> np.ndarray:
    """How many camera images hold each point of a 15 x 9 grid over the court, 1 m up."""
    xs, ys = np.meshgrid(np.linspace(-hl, hl, 15), np.linspace(-hw, hw, 9))
    pts = np.stack([xs.ravel(), ys.ravel(), np.ones(xs.size)], axis=1)
    seen = np.zeros(len(pts), int)
    for cam in rig.cameras:
        uv, z = cam.project(pts, return_depth=True)
        pc = cam.to_camera(pts)
        # guard against the radial polynomial folding far off-axis points back into the image
        near_axis = (np.abs(pc[:, 0]) < 1.2 * pc[:, 2]) & (np.abs(pc[:, 1]) < 1.0 * pc[:, 2])
        seen += cam.in_image(uv, z) & near_axis
    return seen


def random_rig(seed: int, nodes: int | None = None, court: str = "basketball") -> Rig:
    """A seeded random rig of Mid-100 + camera nodes around a basketball court (simulated layouts).

    The distribution is the module docstring's; the same ``(seed, nodes)`` always gives the same rig.

    Args:
        seed: non-negative random seed.
        nodes: number of nodes (2..12), or None for a random 3..6.
        court: court name (only ``basketball`` is supported).

    Returns:
        The ``Rig`` named ``random-SEED`` (``random-SEED-N`` when ``nodes`` is given).

    Raises:
        ConfigError: a bad seed, node count or court, or no rig that covers the court within 500 draws.
    """
    from perception.geometry.courts import get_court

    if court != "basketball":
        raise ConfigError("rig", f"random rigs cover the basketball court only, not '{court}'")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError("rig", f"random rig seed must be a non-negative integer, got {seed!r}")
    if nodes is not None and (
        isinstance(nodes, bool) or not isinstance(nodes, (int, np.integer)) or not 2 <= nodes <= 12
    ):
        raise ConfigError("rig", f"random rig node count must be an integer in 2..12, got {nodes!r}")
    c = get_court(court)
    hl, hw = c.half_length, c.half_width
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0 if nodes is None else int(nodes)]))
    name = f"random-{seed}" if nodes is None else f"random-{seed}-{nodes}"
    min_sep = np.radians(RANDOM_MIN_SEPARATION_DEG)
    for _ in range(500):
        n = int(nodes) if nodes is not None else int(rng.integers(RANDOM_NODES[0], RANDOM_NODES[1] + 1))
        while True:
            az = np.sort(rng.uniform(0.0, 2 * np.pi, n))
            gaps = np.diff(np.concatenate([az, az[:1] + 2 * np.pi]))
            if gaps.min() >= min_sep:
                break
        mounts = []
        for i, theta in enumerate(az):
            standoff = rng.uniform(*RANDOM_STANDOFF_M)
            r = _ray_to_rectangle(theta, hl + standoff, hw + standoff)
            pos = (float(r * np.cos(theta)), float(r * np.sin(theta)), float(rng.uniform(*RANDOM_HEIGHT_M)))
            tgt = (
                float(rng.uniform(-1, 1) * RANDOM_AIM_FRACTION * hl),
                float(rng.uniform(-1, 1) * RANDOM_AIM_FRACTION * hw),
                float(rng.uniform(*RANDOM_AIM_Z_M)),
            )
            mounts.append(NodeMount(f"node{i}", pos, tgt))
        rig = make_rig(name, court, mounts)
        if _court_views(rig, hl, hw).min() >= RANDOM_MIN_VIEWS:
            return rig
    raise ConfigError("rig", f"random rig {name}: no layout covering the court in 500 draws")


def parse_random_spec(spec: str) -> tuple[int, int | None]:
    """``random:SEED`` or ``random:SEED:N`` -> ``(seed, N or None)``.

    Raises:
        ConfigError: the spec is malformed.
    """
    parts = spec.split(":")
    if parts[0] != "random" or len(parts) not in (2, 3):
        raise ConfigError("rig", f"bad random rig spec '{spec}'; expected random:SEED or random:SEED:N")
    try:
        seed = int(parts[1])
        n = int(parts[2]) if len(parts) == 3 else None
    except ValueError:
        raise ConfigError(
            "rig", f"bad random rig spec '{spec}': SEED and N must be integers (random:SEED[:N])"
        ) from None
    return seed, n


PRESETS = {"basketball-4": _basketball_4, "soccer-8": _soccer_8, "soccer-16": _soccer_16}
_COURT_PRESET = {"basketball": "basketball-4", "football": "soccer-8"}


def preset_rig(name: str) -> Rig:
    """A preset rig by name.

    Raises:
        ConfigError: unknown preset.
    """
    try:
        return PRESETS[name]()
    except KeyError:
        raise ConfigError(
            "rig",
            f"unknown preset '{name}'; known: {', '.join(sorted(PRESETS))}, or a rig file (.yaml/.json)",
        ) from None


def preset_for_court(court: str) -> str:
    """The preset that covers a court ('basketball' -> basketball-4, 'football' -> soccer-8; the edge-covering
    ``soccer-16`` is chosen by name).

    Raises:
        ConfigError: no preset covers that court.
    """
    try:
        return _COURT_PRESET[court]
    except KeyError:
        raise ConfigError("rig", f"no preset rig covers court '{court}'; give a rig file") from None


def load_rig(spec: str) -> Rig:
    """A preset name, ``random:SEED[:N]`` (``random_rig``) or a rig file path (YAML/JSON, via
    ``perception.io.rigfile``).

    Raises:
        ConfigError: unknown preset or bad random spec; CalibrationError / SensorFileError: a bad rig file.
    """
    if spec.startswith("random:") or spec == "random":
        return random_rig(*parse_random_spec(spec))
    if spec in PRESETS:
        return preset_rig(spec)
    path = Path(spec)
    if path.suffix.lower() in (".yaml", ".yml", ".json") or path.exists():
        if not path.exists():
            raise ConfigError("rig", f"rig file '{spec}' does not exist")
        from perception.io.rigfile import read_rig

        return read_rig(path)
    return preset_rig(spec)

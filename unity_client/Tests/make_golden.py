"""Write the golden wire messages the C# Core tests decode (unity_client/Tests/golden/).

Each message is built with ``server/codec.py`` (and the generated ``proto/courtside_pb2``), serialised as an
Envelope into ``golden/<name>.bin``, and described in ``golden/<name>.txt``: one ``path=value`` line per set
scalar leaf (C# field names, PascalCase; floats as the hex of their 32-bit pattern, bytes as hex, repeated
scalars comma-separated, map entries as ``path[key]``), sorted. The C# test walks its decoded object the
same way and compares the two line sets. ``frame_unity.txt`` holds the joints of ``frame.bin`` converted to
Unity metres by the Python side (``unity = (x, z, y)``), for the conversion test.

    python unity_client/Tests/make_golden.py            # (re)write the files
    python unity_client/Tests/make_golden.py --check    # exit 1 when the checked-in files are stale
"""

from __future__ import annotations

import argparse
import struct
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from perception.analytics.clock import ClockState  # noqa: E402
from perception.geometry.courts import basketball_court  # noqa: E402
from perception.types import PlayerStats, Pose, Poses, PoseState, Track, Tracks, TrackStatus  # noqa: E402
from proto import courtside_pb2 as pb  # noqa: E402
from server import codec  # noqa: E402

GOLDEN = Path(__file__).resolve().parent / "golden"
T0 = 1_765_500_000_000_000  # a fixed capture time (µs), so the files are reproducible
SEND = T0 + 42_000


def _pascal(name: str) -> str:
    return "".join(p[:1].upper() + p[1:] for p in name.split("_"))


def _scalar(field, value) -> str:
    if field.type == field.TYPE_FLOAT:
        return f"{struct.unpack('<I', struct.pack('<f', value))[0]:08x}"
    if field.type == field.TYPE_DOUBLE:
        return f"{struct.unpack('<Q', struct.pack('<d', value))[0]:016x}"
    if field.type == field.TYPE_BYTES:
        return value.hex()
    if field.type == field.TYPE_BOOL:
        return "true" if value else "false"
    if field.type == field.TYPE_STRING:
        return value
    return str(int(value))


def _default(field, value) -> bool:
    if field.type in (field.TYPE_STRING, field.TYPE_BYTES):
        return len(value) == 0
    return value == 0 or value is False


def describe(msg, path: str = "") -> list[str]:
    """The ``path=value`` leaf lines of a message (see the module docstring)."""
    lines: list[str] = []
    for field, value in msg.ListFields():
        name = path + _pascal(field.name)
        repeated = getattr(field, "is_repeated", None)
        repeated = repeated if repeated is not None else field.label == field.LABEL_REPEATED
        if field.message_type is not None and field.message_type.GetOptions().map_entry:
            vfield = field.message_type.fields_by_name["value"]
            for k in sorted(value):
                lines.append(f"{name}[{k}]={_scalar(vfield, value[k])}")
        elif field.message_type is not None:
            if repeated:
                for i, m in enumerate(value):
                    lines.extend(describe(m, f"{name}[{i}]."))
            else:
                lines.extend(describe(value, name + "."))
        elif repeated:
            if len(value):
                lines.append(f"{name}=" + ",".join(_scalar(field, v) for v in value))
        elif not _default(field, value):
            lines.append(f"{name}={_scalar(field, value)}")
    return sorted(lines)


class _Profile:
    def __init__(self, pid, team, number, height, build, kit):
        self.player_id, self.team, self.number, self.height_m, self.build = pid, team, number, height, build
        self.name = f"Player {number}"
        self.kit_bgr, self.skin_bgr, self.hair_bgr = kit, (90, 120, 170), (20, 20, 30)
        self.shoe_bgr, self.shorts_bgr = (240, 240, 240), kit


class _Node:  # a perception.types.LidarNode-like LiDAR node
    def __init__(self, node_id, model, translation, yaw):
        c, s = np.cos(yaw), np.sin(yaw)
        self.node_id, self.model, self.translation = node_id, model, np.asarray(translation, dtype=float)
        self.rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class _Camera:  # a perception.types.Camera-like camera
    def __init__(self, camera_id, center, width, height):
        self.camera_id, self.center, self.width, self.height = camera_id, np.asarray(center, dtype=float), width, height
        self.R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


class _Rig:  # a perception.types.Rig-like rig, fixed here so the golden files do not follow the simulator
    name = "golden-rig"
    nodes = (_Node("lidar-a", "mid100", [-15.0, -8.5, 4.0], 0.5), _Node("lidar-b", "mid100", [15.0, 8.5, 4.0], -2.6))
    cameras = (_Camera("cam-a", [0.0, -10.0, 6.0], 1920, 1080),)


class _Measured:  # a perception.pose.profile.BodyProfileEstimate-like measured profile
    def __init__(self, track_id, height, bones, confidence, frames):
        self.track_id, self.height_m, self.bone_lengths_m = track_id, height, bones
        self.confidence, self.frames = confidence, frames


def _poses_and_tracks():
    rng = np.random.default_rng(8)
    # a standing body-15 pose (court frame, facing +x), metres, relative to the ground point
    base = np.array([
        [0.0, 0.0, 1.50], [0.10, 0.0, 1.62], [0.0, 0.0, 0.95],
        [0.0, 0.20, 1.45], [0.0, 0.25, 1.17], [0.05, 0.26, 0.92],
        [0.0, 0.10, 0.93], [0.03, 0.11, 0.50], [0.0, 0.11, 0.08],
        [0.0, -0.20, 1.45], [0.05, -0.25, 1.18], [0.20, -0.24, 1.00],
        [0.0, -0.10, 0.93], [-0.05, -0.11, 0.50], [-0.10, -0.11, 0.08]])
    tracks, poses = [], {}
    for k, (tid, status) in enumerate([(3, TrackStatus.CONFIRMED), (7, TrackStatus.REGAINED),
                                        (11, TrackStatus.TENTATIVE), (12, TrackStatus.LEFT)]):
        xy = rng.uniform([-13, -7], [13, 7])
        yaw = rng.uniform(-np.pi, np.pi)
        box = np.array([xy[0], xy[1], 0.9, 0.6, 0.5, 1.8, yaw])
        vel = np.array([rng.normal(0, 3), rng.normal(0, 3), 0.0])
        # schema v4: the first two tracks carry a player identity (tracks 11 and 12 are not identified)
        tracks.append(Track(tid, box, vel, status, score=float(0.5 + 0.1 * k), identity_id=(2, 5, 0, 0)[k]))
        if k == 2:  # the tentative track: no pose evidence this frame (schema v3: sent as pose_state only)
            poses[tid] = Pose(tid, np.full((15, 3), np.nan), np.zeros(15), PoseState.NOT_ESTIMATED)
        if k < 2:  # the left track travels without a pose
            c, s = np.cos(yaw), np.sin(yaw)
            rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            joints = base @ rot.T + np.array([xy[0], xy[1], 0.0]) + rng.normal(0, 0.004, base.shape)
            conf = np.ones(15) if k == 0 else rng.uniform(0.3, 1.0, 15)
            poses[tid] = Pose(tid, joints, conf, PoseState.ESTIMATED if k == 0 else PoseState.POINTS_ONLY)
    return Tracks(120, T0, tracks), Poses(120, T0, poses)


def messages() -> dict[str, tuple[object, int]]:
    """name -> (payload message, capture time) of every golden file."""
    tracks, poses = _poses_and_tracks()
    frame = codec.encode_frame(tracks, poses)
    stats = codec.encode_stats([
        PlayerStats(player_id=3, playing_time_s=61.5, distance_m=212.25, speed_mps=4.5, mean_speed_mps=3.45,
                    top_speed_mps=7.9, sprint_distance_m=20.5, sprint_time_s=3.0, sprint_count=2, jog_time_s=15.0,
                    accelerations=4, decelerations=3, metres_per_minute=207.07, mean_position=np.array([1.5, -2.25]),
                    zone_time_s={"walk": 30.0, "sprint": 3.0}, zone_distance_m={"walk": 40.5, "sprint": 20.5},
                    heatmap=np.arange(6, dtype=float).reshape(3, 2) * 0.5),
        PlayerStats(player_id=5, distance_m=5.0, identity_id=5)], frame_id=120,  # kept per identity (v4)
        clock=ClockState(2, 4, 600.0, 123.5, True, False, True, True, 600.0, "basketball"))  # the game clock (v5)
    profiles = [_Profile(3, 0, 23, 1.98, 1.05, (40, 40, 200)), _Profile(7, 1, 6, 2.06, 0.95, (200, 120, 20)),
                _Profile(99, 2, 0, 1.80, 1.0, (10, 10, 10))]
    hello = codec.make_hello(game_id="golden-game", court=basketball_court(), rig=_Rig(), profiles=profiles, rate_hz=10.0,
                             is_replay=True, start_time_us=T0 - 5_000_000, end_time_us=T0 + 60_000_000)
    event = codec.make_event(pb.EVENT_TYPE_REGAINED, 7, 120, T0, position_m=[1.25, -3.5, 0.0], detail="after 4 frames")
    snapshot = pb.Snapshot(frame=frame, stats=stats, recent_events=[event], roster=codec.encode_profiles(profiles[:1]))
    snapshot.stats.clock.CopyFrom(codec.encode_clock(ClockState(4, 4, 600.0, 600.0, False, True, False, True, 1800.0,
                                                                "basketball")))  # a game that has ended
    return {
        "hello": (hello, 0),
        "snapshot": (snapshot, T0),
        "frame": (frame, T0),
        "frame_empty": (pb.Frame(frame_id=121), T0 + 100_000),
        "stats": (stats, T0),
        "event": (event, T0),
        "error": (codec.make_error(pb.ERROR_CODE_NOT_REPLAY, "seek on a live stream", field="seek", fatal=True), 0),
        "pong": (pb.Pong(client_time_us=987_654_321, server_receive_time_us=SEND - 1000, nonce=17), 0),
        "roster": (pb.Roster(players=codec.encode_measured_profiles([_Measured(
            12, 1.915, [0.52, 0.21, 0.19, 0.18, 0.3, 0.27, 0.3, 0.27, 0.45, 0.43, 0.45, 0.43, 0.1, 0.1], 0.85, 57)])), T0),
        "subscribe": (pb.Subscribe(channels=[pb.CHANNEL_FRAMES, pb.CHANNEL_EVENTS], player_ids=[3, 7], max_rate_hz=5.0,
                                   token="secret", joints_off=True), 0),
        "ping": (pb.Ping(client_time_us=987_654_321, nonce=17), 0),
        # every field set (pause and resume together only so that the golden file fills both)
        "seek": (pb.Seek(time_us=T0 + 2_000_000, relative_us=-500_000, speed=1.5, pause=True, resume=True,
                         token="secret"), 0),
    }


def frame_unity_lines(frame: pb.Frame) -> list[str]:
    """``id j ux uy uz`` per joint (Unity metres) of each posed player, from the Python decoder."""
    a = codec.decode_frame(frame)
    out = []
    for i in range(len(a)):
        if not a.has_pose[i]:
            continue
        for j in range(15):
            x, y, z = a.joints[i, j]
            out.append(f"{int(a.ids[i])} {j} {x:.6f} {z:.6f} {y:.6f}")
    return out


def build() -> dict[str, bytes]:
    """Every golden file's name and content."""
    files: dict[str, bytes] = {}
    for i, (name, (msg, capture)) in enumerate(messages().items()):
        env = codec.unpack(codec.pack(msg, sequence=i + 1, capture_time_us=capture, send_time_us=SEND))
        # deterministic: map entries (Stats zones) in key order, so the files do not change from run to run
        data = env.SerializeToString(deterministic=True)
        files[name + ".bin"] = data
        files[name + ".txt"] = ("\n".join(describe(env)) + "\n").encode()
    frame = messages()["frame"][0]
    files["frame_unity.txt"] = ("\n".join(frame_unity_lines(frame)) + "\n").encode()
    return files


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="write (or --check) the Unity client's golden wire messages")
    parser.add_argument("--check", action="store_true", help="exit 1 when a checked-in file differs")
    parser.add_argument("--out", type=Path, default=GOLDEN, help=f"folder (default {GOLDEN})")
    args = parser.parse_args(argv)
    files = build()
    stale = [n for n, b in files.items() if not (args.out / n).exists() or (args.out / n).read_bytes() != b]
    if args.check:
        for n in stale:
            print(f"stale golden file: {args.out / n}", file=sys.stderr)
        print(f"{len(files)} golden files, {len(stale)} stale")
        return 1 if stale else 0
    args.out.mkdir(parents=True, exist_ok=True)
    for n, b in files.items():
        (args.out / n).write_bytes(b)
    print(f"wrote {len(files)} golden files to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Codec: numpy frame objects (perception.types) <-> protobuf messages (proto/courtside.proto).

No I/O here: the server, the recording format (perception.io.recording), the stats reader and clients call these functions with objects and bytes.

Fixed point (see the .proto): positions and joints in millimetres (``round(m * 1000)``), velocities in
mm/s, yaw in milliradians, joint confidences as bytes ``round(c * 255)``. Joints travel relative to the
player's position (``joints_mm = round(joints_m * 1000) - position_mm``), so a client adds ``position_mm``
back; this keeps every joint value within two varint bytes. Repeated fields are assigned from
``ndarray.tolist()`` (4-5x faster than assigning numpy arrays).

    frame = encode_frame(tracks, poses)              # pb.Frame
    data = pack(frame, sequence=7, capture_time_us=t)  # Envelope bytes
    env = unpack(data)                               # pb.Envelope (ProtocolError if malformed)
    arrays = decode_frame(env.frame)                 # FrameArrays (numpy, metres)
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np
from google.protobuf.message import DecodeError, Message

from perception.errors import ProtocolError
from perception.io.wire_stats import decode_clock, decode_stats, encode_clock, encode_stats
from perception.skeleton import BONES, JOINT_NAMES, NUM_JOINTS
from perception.types import Pose, Poses, PoseState, Rig, Track, Tracks, TrackStatus
from proto import courtside_pb2 as pb

__all__ = [
    "SCHEMA_VERSION",
    "SERVER_VERSION",
    "PAYLOADS",
    "CLIENT_PAYLOADS",
    "SERVER_PAYLOADS",
    "FrameArrays",
    "now_us",
    "pack",
    "unpack",
    "pack_bytes",
    "encode_frame",
    "decode_frame",
    "frame_to_tracks_poses",
    "filter_frame",
    "encode_stats",
    "decode_stats",
    "encode_clock",
    "decode_clock",
    "encode_court",
    "encode_rig",
    "encode_skeleton",
    "encode_profiles",
    "make_hello",
    "make_event",
    "make_error",
    "rgb_from_bgr",
    "encode_measured_profiles",
    "TEAM_UNKNOWN",
]

SCHEMA_VERSION = pb.SCHEMA_VERSION_5  # the highest SchemaVersion value (see courtside.proto)
SERVER_VERSION = "courtside 0.1.0"
# the names of the Envelope's oneof payload fields
PAYLOADS = tuple(f.name for f in pb.Envelope.DESCRIPTOR.oneofs_by_name["payload"].fields)
SERVER_PAYLOADS = ("hello", "snapshot", "frame", "stats", "event", "error", "pong", "roster")
CLIENT_PAYLOADS = ("subscribe", "ping", "seek")
_MM = 1000.0
_CONF = 255.0


def now_us() -> int:
    """Wall clock in int64 microseconds since the Unix epoch."""
    return time.time_ns() // 1000


def pack(payload: Message, *, sequence: int = 0, capture_time_us: int = 0, send_time_us: int | None = None) -> bytes:
    """Wrap a payload message in an Envelope and serialise it.

    Args:
        payload: one of the Envelope's payload messages (pb.Frame, pb.Hello, ...).
        sequence: the envelope sequence number.
        capture_time_us: sensor capture time of the data (0 when none).
        send_time_us: defaults to now.
    Returns:
        The serialised Envelope.
    Raises:
        ProtocolError: the payload is not an Envelope payload type.
    """
    name = _PAYLOAD_OF_TYPE.get(type(payload))
    if name is None:
        raise ProtocolError("payload", f"{type(payload).__name__} is not an Envelope payload")
    env = pb.Envelope(schema_version=SCHEMA_VERSION, sequence=sequence, capture_time_us=capture_time_us,
                      send_time_us=now_us() if send_time_us is None else send_time_us)
    getattr(env, name).CopyFrom(payload)
    return env.SerializeToString()


_PAYLOAD_OF_TYPE = {getattr(pb, f.message_type.name): f.name
                    for f in pb.Envelope.DESCRIPTOR.oneofs_by_name["payload"].fields}


_FIELD_NUMBER = {f.name: f.number for f in pb.Envelope.DESCRIPTOR.oneofs_by_name["payload"].fields}


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def pack_bytes(name: str, payload: bytes, *, sequence: int = 0, capture_time_us: int = 0,
               send_time_us: int | None = None) -> bytes:
    """Like ``pack`` for an already serialised payload (no copy of the message; a frame is built once).

    Protobuf parses concatenated fields as one message, so the envelope header and the length-delimited
    payload field are simply joined.

    Args:
        name: the payload field name ("frame", "stats", ...).
        payload: the serialised payload message.
    Raises:
        ProtocolError: ``name`` is not a payload field.
    """
    num = _FIELD_NUMBER.get(name)
    if num is None:
        raise ProtocolError("payload", f"'{name}' is not an Envelope payload field")
    head = pb.Envelope(schema_version=SCHEMA_VERSION, sequence=sequence, capture_time_us=capture_time_us,
                       send_time_us=now_us() if send_time_us is None else send_time_us).SerializeToString()
    return head + _varint((num << 3) | 2) + _varint(len(payload)) + payload


def unpack(data: bytes, *, max_size: int | None = None) -> pb.Envelope:
    """Parse Envelope bytes.

    Args:
        data: the serialised Envelope (a str from a text WebSocket message is refused).
        max_size: refuse larger inputs before parsing.
    Returns:
        The Envelope, with exactly one payload set.
    Raises:
        ProtocolError: not bytes, too large, not a valid Envelope, or no payload.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ProtocolError("envelope", f"expected binary data, got {type(data).__name__}")
    if max_size is not None and len(data) > max_size:
        raise ProtocolError("envelope", f"{len(data)} bytes is over the limit of {max_size}")
    env = pb.Envelope()
    try:
        env.ParseFromString(bytes(data))
    except DecodeError as exc:
        raise ProtocolError("envelope", f"not a valid Envelope: {exc}") from None
    if env.WhichOneof("payload") is None:
        raise ProtocolError("envelope.payload", "no payload set (or only unknown fields)")
    return env


# ---------------------------------------------------------------------------------------------------
# Frames
# ---------------------------------------------------------------------------------------------------

@dataclass
class FrameArrays:
    """A decoded Frame as numpy arrays (metres, seconds, radians)."""

    frame_id: int
    ids: np.ndarray  # (P,) int64 player / track ids
    status: np.ndarray  # (P,) int64 TrackStatus values
    position: np.ndarray  # (P, 3) float64 box centre, court frame
    velocity: np.ndarray  # (P, 3) float64 m/s
    yaw: np.ndarray  # (P,) float64 rad
    size: np.ndarray  # (P, 3) float64 l, w, h
    joints: np.ndarray  # (P, 15, 3) float64 court frame (NaN where has_pose is False)
    confidence: np.ndarray  # (P, 15) float64 in [0, 1] (0 where has_pose is False)
    has_pose: np.ndarray  # (P,) bool
    score: np.ndarray  # (P,) float64
    pose_state: np.ndarray  # (P,) int64 PoseState values (0 = writer older than schema v3)
    identity: np.ndarray  # (P,) int64 player identity ids (0 = not identified, or a writer older than v4)

    def __len__(self) -> int:
        return int(self.ids.shape[0])


def _q(a: np.ndarray, scale: float) -> np.ndarray:
    return np.rint(np.asarray(a, dtype=np.float64) * scale).astype(np.int64)


def encode_frame(tracks: Tracks, poses: Poses | None = None, *, joints: bool = True) -> pb.Frame:
    """Build the Frame message of one frame's tracks and poses.

    Args:
        tracks: every track to send (all statuses; the client decides what to draw).
        poses: skeletons keyed by track id (missing ids travel without joints).
        joints: False to leave joints and confidences out.
    Returns:
        A pb.Frame with one PlayerState per track.
    Raises:
        ProtocolError: a pose does not have 15 joints.
    """
    frame = pb.Frame(frame_id=int(tracks.frame_id))
    tl = tracks.tracks
    if not tl:
        return frame
    n = len(tl)
    boxes = np.array([t.box for t in tl], dtype=np.float64).reshape(n, 7)
    vel = np.array([t.velocity for t in tl], dtype=np.float64).reshape(n, 3)
    pos_mm = _q(boxes[:, :3], _MM)
    pos_l = pos_mm.tolist()
    size_l = _q(boxes[:, 3:6], _MM).tolist()
    yaw_l = _q(_wrap(boxes[:, 6]), _MM).tolist()
    vel_l = _q(vel, _MM).tolist()
    marks, fields = _pose_fields(tl, poses.poses if (poses is not None and joints) else {}, boxes, pos_mm)
    players = frame.players
    for i, t in enumerate(tl):
        ps = players.add(player_id=int(t.track_id), status=int(t.status), position_mm=pos_l[i],
                         velocity_mm_s=vel_l[i], yaw_mrad=yaw_l[i], size_mm=size_l[i], score=float(t.score))
        if t.identity_id:  # v4; 0 (not identified) is not written
            ps.identity_id = int(t.identity_id)
        mark = marks[i]
        if mark is None:
            continue
        if mark is not True:  # a pose state other than ESTIMATED
            ps.pose_state = mark
            if mark == PoseState.NOT_ESTIMATED:
                continue
        rel, conf = fields[i]
        ps.joints_mm.extend(rel)
        if conf is not None:
            ps.joint_confidence = conf
    return frame


def _pose_fields(tl: list, pose_map: Mapping, boxes: np.ndarray, pos_mm: np.ndarray) -> tuple[list, list]:
    """Per track: (None: no pose | the pose state when not ESTIMATED | True) and (joints relative to the
    player in mm, joint_confidence bytes or None), every posed player's joints quantised in one pass.

    Raises:
        ProtocolError: a pose does not have 15 joints or 15 confidences (the first such track, in order).
    """
    marks: list = [None] * len(tl)
    fields: list = [None] * len(tl)
    rows, js, cs = [], [], []
    for i, t in enumerate(tl):
        pose = pose_map.get(t.track_id)
        if pose is None:
            continue
        marks[i] = True if pose.state == PoseState.ESTIMATED else int(pose.state)
        if pose.state == PoseState.NOT_ESTIMATED:
            continue
        j = np.asarray(pose.joints, dtype=np.float64)
        if j.shape != (NUM_JOINTS, 3):
            raise ProtocolError("pose.joints", f"track {t.track_id}: expected (15, 3), got {j.shape}")
        c = np.asarray(pose.confidence, dtype=np.float64).reshape(-1)
        if c.size != NUM_JOINTS:
            raise ProtocolError("pose.confidence", f"track {t.track_id}: expected 15 values, got {c.size}")
        rows.append(i)
        js.append(j)
        cs.append(c)
    if rows:
        idx = np.array(rows)
        j, c = np.stack(js), np.stack(cs)
        placed = np.isfinite(j).all(axis=-1)  # an unplaced (NaN) joint travels at the player, confidence 0
        j = np.where(placed[..., None], j, boxes[idx, None, :3])
        rel = (_q(j, _MM) - pos_mm[idx, None, :]).reshape(len(rows), -1).tolist()
        c = np.where(placed, c, 0.0)
        partial = (~np.all(c >= 1.0, axis=1)).tolist()
        cb = np.clip(np.rint(c * _CONF), 0, 255).astype(np.uint8)
        for k, i in enumerate(rows):
            fields[i] = (rel[k], cb[k].tobytes() if partial[k] else None)
    return marks, fields


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi


def _fixed(values, n: int, where: str) -> np.ndarray:
    if len(values) != n:
        raise ProtocolError(where, f"expected {n} values, got {len(values)}")
    return np.asarray(values, dtype=np.float64)


def decode_frame(frame: pb.Frame) -> FrameArrays:
    """Turn a Frame message back into arrays (metres).

    Raises:
        ProtocolError: a packed field has the wrong number of values (names the field and player).
    """
    n = len(frame.players)
    out = FrameArrays(
        frame_id=int(frame.frame_id), ids=np.zeros(n, np.int64), status=np.zeros(n, np.int64),
        position=np.zeros((n, 3)), velocity=np.zeros((n, 3)), yaw=np.zeros(n), size=np.zeros((n, 3)),
        joints=np.full((n, NUM_JOINTS, 3), np.nan), confidence=np.zeros((n, NUM_JOINTS)),
        has_pose=np.zeros(n, bool), score=np.zeros(n), pose_state=np.zeros(n, np.int64),
        identity=np.zeros(n, np.int64))
    for i, ps in enumerate(frame.players):
        where = f"frame.players[{i}]"
        out.ids[i] = ps.player_id
        out.status[i] = ps.status
        pos = _fixed(ps.position_mm, 3, where + ".position_mm")
        out.position[i] = pos / _MM
        out.velocity[i] = _fixed(ps.velocity_mm_s, 3, where + ".velocity_mm_s") / _MM if ps.velocity_mm_s else 0.0
        out.size[i] = _fixed(ps.size_mm, 3, where + ".size_mm") / _MM if ps.size_mm else 0.0
        out.yaw[i] = ps.yaw_mrad / _MM
        out.score[i] = ps.score
        out.pose_state[i] = ps.pose_state
        out.identity[i] = ps.identity_id
        if ps.joints_mm:
            j = _fixed(ps.joints_mm, NUM_JOINTS * 3, where + ".joints_mm").reshape(NUM_JOINTS, 3)
            out.joints[i] = (j + pos) / _MM
            out.has_pose[i] = True
            if ps.joint_confidence:
                if len(ps.joint_confidence) != NUM_JOINTS:
                    raise ProtocolError(where + ".joint_confidence",
                                        f"expected {NUM_JOINTS} bytes, got {len(ps.joint_confidence)}")
                out.confidence[i] = np.frombuffer(ps.joint_confidence, np.uint8) / _CONF
            else:
                out.confidence[i] = 1.0
    return out


def frame_to_tracks_poses(frame: pb.Frame, t_capture_us: int = 0) -> tuple[Tracks, Poses]:
    """Decode a Frame into perception Tracks and Poses (for clients written against perception.types)."""
    a = decode_frame(frame)
    tracks, poses = [], {}
    for i in range(len(a)):
        box = np.concatenate([a.position[i], a.size[i], [a.yaw[i]]])
        tid = int(a.ids[i])
        tracks.append(Track(tid, box, a.velocity[i].copy(), TrackStatus(int(a.status[i])), float(a.score[i]),
                            identity_id=int(a.identity[i])))
        state = int(a.pose_state[i])
        if a.has_pose[i]:
            poses[tid] = Pose(tid, a.joints[i].copy(), a.confidence[i].copy(),
                              PoseState(state) if state else PoseState.ESTIMATED)
        elif state == PoseState.NOT_ESTIMATED:
            poses[tid] = Pose(tid, a.joints[i].copy(), a.confidence[i].copy(), PoseState.NOT_ESTIMATED)
    return Tracks(a.frame_id, t_capture_us, tracks), Poses(a.frame_id, t_capture_us, poses)


def filter_frame(frame: pb.Frame, player_ids: Iterable[int] | None = None, *, joints: bool = True) -> pb.Frame:
    """A copy of ``frame`` with only ``player_ids`` (None = all), optionally without joints."""
    keep = None if player_ids is None else set(int(p) for p in player_ids)
    out = pb.Frame(frame_id=frame.frame_id)
    for ps in frame.players:
        if keep is not None and ps.player_id not in keep:
            continue
        q = out.players.add()
        q.CopyFrom(ps)
        if not joints:
            q.ClearField("joints_mm")
            q.ClearField("joint_confidence")
    return out


# ---------------------------------------------------------------------------------------------------
# Hello: court, rig, skeleton, roster
# ---------------------------------------------------------------------------------------------------

def encode_court(court) -> pb.Court:
    """A perception.geometry.courts.Court as a Court message (lines and hoops in mm)."""
    msg = pb.Court(name=court.name, length_m=float(court.length), width_m=float(court.width))
    for line in court.lines:
        msg.lines.add(xy_mm=_q(np.asarray(line)[:, :2], _MM).ravel().tolist())
    for hoop in getattr(court, "hoops", ()):
        msg.hoops_mm.extend(_q(np.asarray(hoop[:4]), _MM).tolist())
    return msg


def encode_rig(rig: Rig | None) -> pb.RigSummary:
    """A Rig as a RigSummary: sensor ids, models and positions (no images, no intrinsics)."""
    msg = pb.RigSummary()
    if rig is None:
        return msg
    msg.name = rig.name
    for node in rig.nodes:
        msg.lidars.add(id=node.node_id, model=node.model, position_mm=_q(node.translation, _MM).tolist(),
                       rotation=np.asarray(node.rotation, dtype=np.float64).ravel().tolist())
    for cam in rig.cameras:
        msg.cameras.add(id=cam.camera_id, model="pinhole", position_mm=_q(cam.center, _MM).tolist(),
                        image_width=int(cam.width), image_height=int(cam.height),
                        rotation=cam.R.T.ravel().tolist())
    return msg


def encode_skeleton() -> pb.Skeleton:
    """The body-15 skeleton topology of perception.skeleton."""
    return pb.Skeleton(name="body15", joint_names=list(JOINT_NAMES), bones=[i for b in BONES for i in b])


def rgb_from_bgr(bgr) -> int:
    """A (b, g, r) tuple of 0..255 as 0xRRGGBB."""
    b, g, r = (int(v) & 0xFF for v in bgr)
    return (r << 16) | (g << 8) | b


def encode_profiles(profiles: Mapping[int, object] | Iterable[object]) -> list[pb.PlayerProfile]:
    """Roster entries from BodyProfile-like objects (perception.sim.bodies) or PlayerInfo-like ones.

    Any object with ``player_id``, ``team``, ``number`` works; ``name``, ``height_m``, ``build`` and the
    ``*_bgr`` colours are used when present.
    """
    items = profiles.values() if isinstance(profiles, Mapping) else profiles
    out = []
    for p in items:
        m = pb.PlayerProfile(player_id=int(p.player_id), team=int(p.team), number=int(getattr(p, "number", 0)),
                             name=str(getattr(p, "name", "") or ""),
                             height_m=float(getattr(p, "height_m", 0.0) or 0.0),
                             build=float(getattr(p, "build", 0.0) or 0.0))
        for colour in ("skin", "hair", "shoe", "kit", "shorts"):
            bgr = getattr(p, f"{colour}_bgr", None)
            if bgr is not None:
                setattr(m, f"{colour}_rgb", rgb_from_bgr(bgr))
        out.append(m)
    return out


TEAM_UNKNOWN = 3  # PlayerProfile.team of a tracked player whose team is not known


def encode_measured_profiles(estimates: Mapping[int, object] | Iterable[object]) -> list[pb.PlayerProfile]:
    """Roster entries from measured body profiles (``perception.pose.profile.BodyProfileEstimate``).

    Each entry is keyed by the track id (``player_id``), team ``TEAM_UNKNOWN``, with the median height,
    the bone lengths (``perception.skeleton.BONES`` order = Hello's skeleton bones), the confidence
    and the number of samples.
    """
    items = estimates.values() if isinstance(estimates, Mapping) else estimates
    out = []
    for e in items:
        out.append(pb.PlayerProfile(
            player_id=int(e.track_id), team=TEAM_UNKNOWN, height_m=float(e.height_m),
            bone_length_m=[float(x) for x in np.asarray(e.bone_lengths_m, np.float64).ravel()],
            profile_confidence=float(e.confidence), profile_frames=int(e.frames)))
    return out


def make_hello(*, game_id: str, court=None, rig: Rig | None = None, profiles=(), rate_hz: float = 10.0,
               is_replay: bool = False, start_time_us: int = 0, end_time_us: int = 0) -> pb.Hello:
    """The Hello message sent first on every connection."""
    hello = pb.Hello(server_version=SERVER_VERSION, schema_version=SCHEMA_VERSION, game_id=game_id,
                     rate_hz=float(rate_hz), is_replay=is_replay, start_time_us=int(start_time_us),
                     end_time_us=int(end_time_us), position_unit_um=1000,
                     channels=[pb.CHANNEL_FRAMES, pb.CHANNEL_STATS, pb.CHANNEL_EVENTS])
    if court is not None:
        hello.court.CopyFrom(encode_court(court))
    hello.rig.CopyFrom(encode_rig(rig))
    hello.skeleton.CopyFrom(encode_skeleton())
    hello.roster.extend(encode_profiles(profiles))
    return hello


def make_event(kind: int, player_id: int, frame_id: int, time_us: int, position_m=None, detail: str = "") -> pb.Event:
    """An Event message (kind: pb.EVENT_TYPE_*)."""
    ev = pb.Event(type=kind, player_id=int(player_id), frame_id=int(frame_id), time_us=int(time_us), detail=detail)
    if position_m is not None:
        ev.position_mm.extend(_q(np.asarray(position_m).reshape(-1)[:3], _MM).tolist())
    return ev


def make_error(code: int, message: str, field: str = "", fatal: bool = False) -> pb.Error:
    """An Error message (code: pb.ERROR_CODE_*)."""
    return pb.Error(code=code, message=message, field=field, fatal=fatal)

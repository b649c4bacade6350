"""Perception output to MCAP with Foxglove's protobuf schemas, so Foxglove opens it as a 3D scene.

Topics (every message stamped with the frame's capture time; frame ``court`` is the court frame):

- ``/courtside/tracks`` ``foxglove.SceneUpdate``: per track an entity ``track/<id>`` with its box (cube)
  and a text label; metadata ``track_id``, ``status``, ``score``, ``vx``/``vy``/``vz``, ``frame_id``.
- ``/courtside/skeletons`` ``foxglove.SceneUpdate``: per pose an entity ``skeleton/<id>`` with a
  LINE_LIST of the body-15 joints (``perception.skeleton.BONES`` as indices); metadata ``track_id``,
  ``state``, ``confidence`` (mean), ``joints`` (which of the 15 joints are in ``points``, in order).
- ``/courtside/points`` ``foxglove.PointCloud``: the frame's merged court-frame points, float32 x, y, z,
  intensity (only when the writer is given points).
- ``/tf`` ``foxglove.FrameTransforms``: court -> each LiDAR node (written once, at the first frame).

Every update first deletes all entities of the previous frame, so a track that ends disappears.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.skeleton import BONES
from perception.types import Poses, PoseState, Rig, Tracks, TrackStatus

__all__ = ["McapSceneWriter", "tee_source", "check_output_path", "TOPIC_TRACKS", "TOPIC_SKELETONS", "TOPIC_POINTS", "TOPIC_TF", "COURT_FRAME"]

TOPIC_TRACKS = "/courtside/tracks"
TOPIC_SKELETONS = "/courtside/skeletons"
TOPIC_POINTS = "/courtside/points"
TOPIC_TF = "/tf"
COURT_FRAME = "court"

_TEAM_RGBA = (0.95, 0.55, 0.1, 0.6)
_BONE_RGBA = (0.2, 0.8, 1.0, 1.0)


def check_output_path(path: str | Path) -> Path:
    """``path`` if an MCAP file can be created there (checked before a long run starts).

    Raises:
        SensorFileError: its directory does not exist or it is a directory.
    """
    p = Path(path)
    if p.is_dir():
        raise SensorFileError(p, "cannot create the MCAP output: it is a directory")
    if not p.parent.is_dir():
        raise SensorFileError(p, f"cannot create the MCAP output: directory {p.parent} does not exist")
    return p


def _stamp(msg_ts, t_us: int) -> None:
    msg_ts.seconds, msg_ts.nanos = int(t_us // 1_000_000), int(t_us % 1_000_000) * 1000


def _rgba(color, rgba) -> None:
    color.r, color.g, color.b, color.a = rgba


def _yaw_quaternion(q, yaw: float) -> None:
    q.x, q.y, q.z, q.w = 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


def _meta(entity, **items) -> None:
    for key, value in items.items():
        kv = entity.metadata.add()
        kv.key, kv.value = key, str(value)


def _matrix_quaternion(q, r: np.ndarray) -> None:
    """Rotation matrix (3, 3) -> unit quaternion (x, y, z, w) into ``q``."""
    m = np.asarray(r, dtype=np.float64)
    w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    x = math.copysign(math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0, m[2, 1] - m[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0, m[0, 2] - m[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0, m[1, 0] - m[0, 1])
    q.x, q.y, q.z, q.w = x, y, z, w


class McapSceneWriter:
    """Writes tracks, skeletons and points frame by frame to an MCAP file (``close`` finishes it).

    Args:
        path: the output file (its directory must exist).
        rig: the rig, for the court -> LiDAR transforms (None: no ``/tf``).
    Raises:
        SensorFileError: the file cannot be created.
    """

    def __init__(self, path: str | Path, rig: Rig | None = None):
        from mcap_protobuf.writer import Writer

        self.path = Path(path)
        try:
            self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise SensorFileError(self.path, f"cannot create the MCAP output: {exc.strerror}") from None
        self._writer = Writer(self._file)
        self._rig = rig
        self.frames = 0
        self.tracks_written = 0
        self.skeletons_written = 0
        self._closed = False

    def write(self, tracks: Tracks, poses: Poses | None = None, points: np.ndarray | None = None,
              t_us: int | None = None) -> None:
        """One frame: its tracks, poses (None: none), court-frame points (N, >=3) (None: not written), at
        ``t_us`` (default: the tracks' capture time)."""
        t_us = int(tracks.t_capture_us if t_us is None else t_us)
        log_ns = t_us * 1000
        if self.frames == 0 and self._rig is not None and self._rig.nodes:
            self._writer.write_message(TOPIC_TF, self._transforms(t_us), log_ns, log_ns)
        self._writer.write_message(TOPIC_TRACKS, self._track_update(tracks, t_us), log_ns, log_ns)
        if poses is not None:
            self._writer.write_message(TOPIC_SKELETONS, self._skeleton_update(poses, t_us), log_ns, log_ns)
        if points is not None:
            self._writer.write_message(TOPIC_POINTS, _point_cloud(points, t_us), log_ns, log_ns)
        self.frames += 1

    def _update(self, t_us: int):
        from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
        from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

        update = SceneUpdate()
        deletion = update.deletions.add()
        _stamp(deletion.timestamp, t_us)
        deletion.type = SceneEntityDeletion.Type.ALL
        return update

    def _entity(self, update, t_us: int, entity_id: str):
        entity = update.entities.add()
        _stamp(entity.timestamp, t_us)
        entity.frame_id, entity.id = COURT_FRAME, entity_id
        return entity

    def _track_update(self, tracks: Tracks, t_us: int):
        update = self._update(t_us)
        for tr in tracks.tracks:
            box = np.asarray(tr.box, dtype=np.float64)
            entity = self._entity(update, t_us, f"track/{tr.track_id}")
            cube = entity.cubes.add()
            cube.pose.position.x, cube.pose.position.y, cube.pose.position.z = (float(v) for v in box[:3])
            _yaw_quaternion(cube.pose.orientation, float(box[6]))
            cube.size.x, cube.size.y, cube.size.z = (float(v) for v in box[3:6])
            _rgba(cube.color, _TEAM_RGBA)
            text = entity.texts.add()
            text.pose.position.x, text.pose.position.y = float(box[0]), float(box[1])
            text.pose.position.z = float(box[2] + box[5] / 2 + 0.3)
            text.pose.orientation.w = 1.0
            text.billboard, text.font_size, text.scale_invariant = True, 14.0, True
            text.text = str(tr.track_id)
            _rgba(text.color, (1.0, 1.0, 1.0, 1.0))
            vel = np.asarray(tr.velocity, dtype=np.float64)
            _meta(entity, track_id=tr.track_id, status=TrackStatus(tr.status).name, score=f"{tr.score:.4f}",
                  vx=f"{vel[0]:.4f}", vy=f"{vel[1]:.4f}", vz=f"{vel[2]:.4f}", frame_id=tracks.frame_id)
            self.tracks_written += 1
        return update

    def _skeleton_update(self, poses: Poses, t_us: int):
        update = self._update(t_us)
        for tid, pose in poses.poses.items():
            joints = np.asarray(pose.joints, dtype=np.float64)
            present = np.flatnonzero(np.isfinite(joints).all(axis=1))
            entity = self._entity(update, t_us, f"skeleton/{tid}")
            conf = np.asarray(pose.confidence, dtype=np.float64)
            mean_conf = float(conf[present].mean()) if present.size else 0.0
            _meta(entity, track_id=tid, state=PoseState(pose.state).name, confidence=f"{mean_conf:.4f}",
                  joints=",".join(str(int(j)) for j in present))
            if present.size:
                _add_bones(entity, joints, present)
            self.skeletons_written += 1
        return update

    def _transforms(self, t_us: int):
        from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms

        msg = FrameTransforms()
        for node in self._rig.nodes:
            tf = msg.transforms.add()
            _stamp(tf.timestamp, t_us)
            tf.parent_frame_id, tf.child_frame_id = COURT_FRAME, node.node_id
            tf.translation.x, tf.translation.y, tf.translation.z = (float(v) for v in node.translation)
            _matrix_quaternion(tf.rotation, node.rotation)
        return msg

    def close(self) -> None:
        """Finish the file (its summary and index); safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        self._file.close()

    def __enter__(self) -> McapSceneWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _add_bones(entity, joints: np.ndarray, present: np.ndarray) -> None:
    """A LINE_LIST of the present joints, with the bones whose both ends are present as indices."""
    from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive

    line = entity.lines.add()
    line.type = LinePrimitive.Type.LINE_LIST
    line.pose.orientation.w = 1.0
    line.thickness, line.scale_invariant = 0.04, False
    _rgba(line.color, _BONE_RGBA)
    where = {int(j): k for k, j in enumerate(present)}
    for j in present:
        p = line.points.add()
        p.x, p.y, p.z = (float(v) for v in joints[j])
    for a, b in BONES:
        if a in where and b in where:
            line.indices.extend((where[a], where[b]))


def _point_cloud(points: np.ndarray, t_us: int):
    from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
    from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud

    pts = np.zeros((len(points), 4), dtype="<f4")
    src = np.asarray(points, dtype=np.float32)
    pts[:, : min(4, src.shape[1])] = src[:, :4]
    msg = PointCloud()
    _stamp(msg.timestamp, t_us)
    msg.frame_id = COURT_FRAME
    msg.pose.orientation.w = 1.0
    msg.point_stride = 16
    for k, name in enumerate(("x", "y", "z", "intensity")):
        f = msg.fields.add()
        f.name, f.offset, f.type = name, 4 * k, PackedElementField.NumericType.FLOAT32
    msg.data = pts.tobytes()
    return msg


def tee_source(source, path: str | Path, points: bool = True) -> McapSceneWriter:
    """Write every state a stream source yields (``source.states()``) to MCAP as well; returns the writer
    (close it when the source is done).

    A source with a perception ``pipeline`` also gets each frame's merged points and its sensor capture
    time; other sources (ground truth, recordings) give tracks and skeletons at the state's time.
    """
    writer = McapSceneWriter(path, getattr(source.info, "rig", None))
    last: dict = {}
    pipeline = getattr(source, "pipeline", None)
    if pipeline is not None:
        step = pipeline.step

        def step_and_keep(frame):
            out = step(frame)
            last["t_us"] = int(frame.t_capture_us)
            if points:
                last["points"] = frame.merged_cloud()
            return out

        pipeline.step = step_and_keep
    states = source.states

    def teed():
        for state in states():
            writer.write(state.tracks, state.poses, last.pop("points", None), last.pop("t_us", state.t_capture_us))
            yield state

    source.states = teed
    return writer

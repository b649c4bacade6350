"""A ROS 2 bag in MCAP as a dataset: ``sensor_msgs/PointCloud2`` topics are LiDAR nodes,
``Image`` / ``CompressedImage`` topics with a ``CameraInfo`` of the same ``frame_id`` are cameras.

- Frames: each message of the first PointCloud2 topic (by name; the first image topic when there is no
  cloud) is a frame at its header stamp; every other sensor topic gives the message nearest in stamp,
  within half a frame period (none: that sensor is absent from the frame).
- Calibration: ``/tf_static`` (and ``/tf``) transforms from each sensor's ``frame_id`` to the court
  frame, which is the ``court`` frame if the tree has one, else the tree's single root. A bag with no
  transforms at all has its points taken as already in the court frame.
- Ids: a sensor's id is its topic without the leading ``/`` and with ``/`` -> ``_``.
- The court: the bag's ``courtside`` metadata record's ``court`` key, else "basketball".

Bad input raises ``SensorFileError`` naming the file, the topic and the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.geometry.camera import Camera
from perception.io import ros2msg as rm
from perception.io.dataset import Dataset
from perception.types import LidarNode, Rig, SensorFrame

__all__ = ["McapDataset", "is_mcap_path"]

_IMAGE_TYPES = (rm.IMAGE, rm.COMPRESSED_IMAGE)


def is_mcap_path(path: str | Path) -> bool:
    """True for ``mcap:FILE`` or a path named ``*.mcap`` that is not a directory."""
    s = str(path)
    return s.startswith("mcap:") or (s.lower().endswith(".mcap") and not Path(s).is_dir())


def sensor_id(topic: str) -> str:
    return topic.strip("/").replace("/", "_") or "root"


@dataclass
class _Topic:
    """One sensor topic: its type, frame_id, and (stamp µs, log_time ns) of each message in log order."""

    name: str
    type: str
    frame_id: str = ""
    stamps: list[int] = field(default_factory=list)
    log_times: list[int] = field(default_factory=list)


def _reader(f):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    return make_reader(f, decoder_factories=[DecoderFactory()])


class _Decoders:
    """ROS 2 CDR decoders, one per schema."""

    def __init__(self):
        from mcap_ros2.decoder import DecoderFactory

        self.factory, self.cache = DecoderFactory(), {}

    def __call__(self, schema, chan, msg, where: str):
        try:
            if schema.id not in self.cache:
                self.cache[schema.id] = self.factory.decoder_for(chan.message_encoding, schema)
            decoder = self.cache[schema.id]
            if decoder is None:
                raise ValueError(f"message encoding '{chan.message_encoding}' is not ROS 2 CDR")
            return decoder(msg.data)
        except Exception as exc:
            raise SensorFileError(where, f"cannot decode a {schema.name} message: {type(exc).__name__}: {exc}") \
                from None


class McapDataset(Dataset):
    """Frames of a ROS 2 MCAP bag (see the module docstring). No ground truth.

    Raises:
        SensorFileError: not an MCAP file, no sensor topic, a sensor without a transform to the court frame,
            a bad CameraInfo.
    """

    format = "mcap"

    def __init__(self, path: str | Path):
        path = Path(str(path)[5:] if str(path).startswith("mcap:") else path)
        self.path = path
        if not path.is_file():
            raise SensorFileError(path, "no such MCAP file")
        try:
            with open(path, "rb") as f:
                topics, infos, edges, court = _scan(_reader(f), path)
        except SensorFileError:
            raise
        except Exception as exc:  # the mcap reader's own errors (bad magic, truncated, bad CDR)
            raise SensorFileError(path, f"not a readable MCAP file: {type(exc).__name__}: {exc}") from None
        self.topics = topics
        clouds = sorted(t for t, v in topics.items() if v.type == rm.POINTCLOUD2)
        images = sorted(t for t, v in topics.items() if v.type in _IMAGE_TYPES)
        if not clouds and not images:
            raise SensorFileError(path, "no sensor_msgs/PointCloud2, Image or CompressedImage topic with messages")
        tree = _Tree(edges, path)
        nodes = tuple(LidarNode(sensor_id(t), *tree.to_court(topics[t]), model="ros2", units=1) for t in clouds)
        cameras = tuple(cam for t in images if (cam := _camera(topics[t], infos, tree, path)) is not None)
        self.camera_topics = {sensor_id(t): t for t in images if sensor_id(t) in {c.camera_id for c in cameras}}
        self.node_topics = {sensor_id(t): t for t in clouds}
        ref = topics[clouds[0] if clouds else images[0]]
        period = float(np.median(np.diff(ref.stamps))) if len(ref.stamps) > 1 else 1e5
        rate = round(1e6 / period, 3) if period > 0 else 10.0
        super().__init__(path.parent, Rig(path.stem, court, nodes, cameras, rate_hz=rate))
        self._frames = _match(ref, [topics[t] for t in (*self.node_topics.values(), *self.camera_topics.values())],
                              period / 2)
        self._ref = ref

    def __len__(self) -> int:
        return len(self._frames)

    def frame_time_us(self, i: int) -> int:
        return int(self._ref.stamps[self._frames[self._check_index(i)][self._ref.name]])

    def frame(self, i: int) -> SensorFrame:
        i = self._check_index(i)
        chosen = self._frames[i]
        clouds: dict[str, np.ndarray] = {}
        images: dict[str, np.ndarray] = {}
        with open(self.path, "rb") as f:
            reader = _reader(f)
            for sid, topic in self.node_topics.items():
                if topic in chosen:
                    clouds[sid] = rm.decode_pointcloud2(self._read(reader, topic, chosen[topic]), self._where(topic))
            for cid, topic in self.camera_topics.items():
                if topic in chosen:
                    msg = self._read(reader, topic, chosen[topic])
                    decode = rm.decode_image if self.topics[topic].type == rm.IMAGE else rm.decode_compressed_image
                    images[cid] = decode(msg, self._where(topic))
        return SensorFrame(i, self.frame_time_us(i), clouds, images, self.rig)

    def _where(self, topic: str) -> str:
        return f"{self.path} topic {topic}"

    def _read(self, reader, topic: str, k: int):
        """Message ``k`` of ``topic``, decoded (found by its log time and stamp)."""
        t = self.topics[topic]
        log_time, stamp = t.log_times[k], t.stamps[k]
        try:
            for _schema, _chan, msg, decoded in reader.iter_decoded_messages(
                    topics=[topic], starting_at=log_time, ending_at=log_time):
                if rm.cdr_header(msg.data, self._where(topic))[0] == stamp:
                    return decoded
        except SensorFileError:
            raise
        except Exception as exc:
            raise SensorFileError(self._where(topic), f"cannot decode message {k}: {type(exc).__name__}: {exc}") \
                from None
        raise SensorFileError(self._where(topic), f"message {k} (log time {log_time} ns) is gone from the file")


def _scan(reader, path: Path):
    """One pass over the file: sensor topics' stamps, the first CameraInfo per frame_id, TF edges, the court."""
    summary = reader.get_summary()
    if summary is None:
        raise SensorFileError(path, "MCAP file has no summary section (not finished by its writer?)")
    kinds = {ch.topic: rm.ros_type(summary.schemas[ch.schema_id].name) for ch in summary.channels.values()
             if ch.schema_id in summary.schemas}
    wanted = [t for t, k in kinds.items() if k in (rm.POINTCLOUD2, *_IMAGE_TYPES, rm.CAMERA_INFO, rm.TF_MESSAGE)]
    topics: dict[str, _Topic] = {}
    infos: dict[str, tuple] = {}
    edges: list = []
    decode = _Decoders()
    for _schema, chan, msg in reader.iter_messages(topics=wanted):
        kind, where = kinds[chan.topic], f"{path} topic {chan.topic}"
        if kind == rm.TF_MESSAGE:
            edges.extend(rm.tf_edges(decode(_schema, chan, msg, where)))
            continue
        stamp, frame_id = rm.cdr_header(msg.data, where)
        if kind == rm.CAMERA_INFO:
            if frame_id not in infos:
                infos[frame_id] = rm.camera_matrices(decode(_schema, chan, msg, where), where)
            continue
        t = topics.setdefault(chan.topic, _Topic(chan.topic, kind, frame_id))
        t.stamps.append(stamp)
        t.log_times.append(msg.log_time)
    court = "basketball"
    for rec in reader.iter_metadata():
        if rec.name == "courtside" and rec.metadata.get("court"):
            court = rec.metadata["court"]
    return topics, infos, edges, court


class _Tree:
    """TF edges as child -> (parent, R, t), composed up to the court frame."""

    def __init__(self, edges, path: Path):
        self.path = path
        self.parent = {child: (parent, r, t) for parent, child, r, t in edges}
        roots = {p for p, _, _ in self.parent.values()} - set(self.parent)
        self.court = "court" if "court" in roots or "court" in self.parent else (
            next(iter(roots)) if len(roots) == 1 else None)
        self.roots = roots

    def to_court(self, topic: _Topic) -> tuple[np.ndarray, np.ndarray]:
        """(R, t) with p_court = R p_sensor + t for the topic's frame_id."""
        r, t = np.eye(3), np.zeros(3)
        if not self.parent:
            return r, t
        where = f"{self.path} topic {topic.name}"
        if self.court is None:
            raise SensorFileError(where, f"the TF tree has {len(self.roots)} roots ({', '.join(sorted(self.roots))}) "
                                  "and no 'court' frame")
        frame, seen = topic.frame_id.lstrip("/"), set()
        while frame != self.court:
            if frame not in self.parent or frame in seen:
                raise SensorFileError(where, f"header.frame_id '{topic.frame_id}' has no transform to the court "
                                      f"frame '{self.court}' in /tf_static or /tf")
            seen.add(frame)
            parent, rp, tp = self.parent[frame]
            r, t = rp @ r, rp @ t + tp
            frame = parent
        return r, t


def _camera(topic: _Topic, infos: dict, tree: _Tree, path: Path) -> Camera | None:
    """The camera of an image topic, or None (logged) when no CameraInfo has its frame_id."""
    import logging

    if topic.frame_id not in infos:
        logging.getLogger(__name__).warning("%s topic %s: no CameraInfo with frame_id '%s'; its images are not "
                                            "used", path, topic.name, topic.frame_id)
        return None
    k, dist, w, h = infos[topic.frame_id]
    r, t = tree.to_court(topic)  # camera (optical frame) -> court
    return Camera(sensor_id(topic.name), k, r.T, -r.T @ t, w, h, dist)


def _match(ref: _Topic, others: list[_Topic], tol_us: float) -> list[dict[str, int]]:
    """Per reference message, topic -> index of its nearest message within ``tol_us`` (the reference's own)."""
    ref_order = np.argsort(np.asarray(ref.stamps, dtype=np.int64), kind="stable")
    frames = [{ref.name: int(k)} for k in ref_order]
    ref_t = np.asarray(ref.stamps, dtype=np.int64)[ref_order]
    for t in others:
        if t.name == ref.name or not t.stamps:
            continue
        st = np.asarray(t.stamps, dtype=np.int64)
        order = np.argsort(st, kind="stable")
        pos = np.clip(np.searchsorted(st[order], ref_t), 1, len(st) - 1) if len(st) > 1 else np.zeros_like(ref_t)
        cand = np.stack([order[pos - 1], order[pos]]) if len(st) > 1 else np.stack([order[pos]] * 2)
        best = cand[np.argmin(np.abs(st[cand] - ref_t[None]), axis=0), np.arange(len(ref_t))]
        for k, j in enumerate(best):
            if abs(int(st[j]) - int(ref_t[k])) <= tol_us:
                frames[k][t.name] = int(j)
    return frames

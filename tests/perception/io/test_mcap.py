"""ROS 2 bags in MCAP as datasets, and our perception output to MCAP with Foxglove schemas.

The bags are written with the ``mcap-ros2-support`` writer (another tool than our reader); the message
definitions are the ROS 2 interface texts of the messages used (comments left out).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.cli import main
from perception.errors import SensorFileError
from perception.io.dataset import open_dataset

SEP = "=" * 80

TIME = "int32 sec\nuint32 nanosec"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id"
POINT_FIELD = ("uint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\nuint8 INT32=5\nuint8 UINT32=6\n"
               "uint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count")
ROI = "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify"


def _with_deps(main: str, deps: dict[str, str]) -> str:
    return main + "".join(f"\n{SEP}\nMSG: {name}\n{text}" for name, text in deps.items())


HEADER_DEPS = {"std_msgs/Header": HEADER, "builtin_interfaces/Time": TIME}
POINTCLOUD2 = _with_deps("std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] fields\n"
                         "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense",
                         {**HEADER_DEPS, "sensor_msgs/PointField": POINT_FIELD})
IMAGE = _with_deps("std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
                   "uint32 step\nuint8[] data", HEADER_DEPS)
COMPRESSED_IMAGE = _with_deps("std_msgs/Header header\nstring format\nuint8[] data", HEADER_DEPS)
CAMERA_INFO = _with_deps("std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n"
                         "float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n"
                         "uint32 binning_y\nsensor_msgs/RegionOfInterest roi",
                         {**HEADER_DEPS, "sensor_msgs/RegionOfInterest": ROI})
TF_MESSAGE = _with_deps("geometry_msgs/TransformStamped[] transforms", {
    "geometry_msgs/TransformStamped": "std_msgs/Header header\nstring child_frame_id\n"
                                      "geometry_msgs/Transform transform",
    **HEADER_DEPS,
    "geometry_msgs/Transform": "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Quaternion": "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1",
})


def header(t_us: int, frame_id: str) -> dict:
    return {"stamp": {"sec": t_us // 1_000_000, "nanosec": (t_us % 1_000_000) * 1000}, "frame_id": frame_id}


def pointcloud2(t_us: int, frame_id: str, pts: np.ndarray) -> dict:
    """x, y, z, intensity float32 and a uint16 ring field, as a Livox / Velodyne driver packs them."""
    dt = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("intensity", "<f4"), ("ring", "<u2")])
    rec = np.zeros(len(pts), dtype=dt)
    for k, name in enumerate(("x", "y", "z", "intensity")):
        rec[name] = pts[:, k]
    fields = [{"name": n, "offset": o, "datatype": 7, "count": 1} for n, o in
              (("x", 0), ("y", 4), ("z", 8), ("intensity", 12))] + [
        {"name": "ring", "offset": 16, "datatype": 4, "count": 1}]
    return {"header": header(t_us, frame_id), "height": 1, "width": len(pts), "fields": fields,
            "is_bigendian": False, "point_step": dt.itemsize, "row_step": dt.itemsize * len(pts),
            "data": rec.tobytes(), "is_dense": True}


def image(t_us: int, frame_id: str, bgr: np.ndarray) -> dict:
    h, w = bgr.shape[:2]
    return {"header": header(t_us, frame_id), "height": h, "width": w, "encoding": "rgb8", "is_bigendian": 0,
            "step": 3 * w, "data": np.ascontiguousarray(bgr[:, :, ::-1]).tobytes()}


def compressed_image(t_us: int, frame_id: str, bgr: np.ndarray) -> dict:
    import cv2

    ok, buf = cv2.imencode(".png", bgr)
    assert ok
    return {"header": header(t_us, frame_id), "format": "png", "data": buf.tobytes()}


def camera_info(t_us: int, frame_id: str, K: np.ndarray, width: int, height: int, dist=None) -> dict:
    d = [0.0] * 5 if dist is None else [float(v) for v in dist]
    p = np.zeros((3, 4))
    p[:, :3] = K
    return {"header": header(t_us, frame_id), "height": height, "width": width, "distortion_model": "plumb_bob",
            "d": d, "k": [float(v) for v in np.asarray(K).ravel()], "r": [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0],
            "p": [float(v) for v in p.ravel()], "binning_x": 0, "binning_y": 0,
            "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False}}


def quaternion(r: np.ndarray) -> dict:
    """Rotation matrix -> quaternion dict (x, y, z, w), via scipy."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(r, dtype=np.float64)).as_quat()
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}


def tf_message(t_us: int, parent: str, transforms: dict[str, tuple[np.ndarray, np.ndarray]]) -> dict:
    """child frame -> (R (3, 3), t (3,)) with p_parent = R p_child + t."""
    return {"transforms": [
        {"header": header(t_us, parent), "child_frame_id": child,
         "transform": {"translation": {"x": float(t[0]), "y": float(t[1]), "z": float(t[2])},
                       "rotation": quaternion(r)}}
        for child, (r, t) in transforms.items()]}


# -- the tests ----------------------------------------------------------------------------------------------

COURT_T = 1_700_000_000_000_000


def _write_bag(path, rig, frames, *, compressed=False, cloud_jitter_us=0, skip_info=False, tf=True):
    """A ROS 2 bag of ``frames`` (SensorFrame list): one PointCloud2 topic per node, one image + CameraInfo
    per camera, the calibration on /tf_static, written with mcap-ros2-support's writer."""
    from mcap_ros2.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        s_pc = w.register_msgdef("sensor_msgs/msg/PointCloud2", POINTCLOUD2)
        s_img = w.register_msgdef("sensor_msgs/msg/CompressedImage" if compressed else "sensor_msgs/msg/Image",
                                  COMPRESSED_IMAGE if compressed else IMAGE)
        s_info = w.register_msgdef("sensor_msgs/msg/CameraInfo", CAMERA_INFO)
        s_tf = w.register_msgdef("tf2_msgs/msg/TFMessage", TF_MESSAGE)
        t0 = frames[0].t_capture_us
        if tf:
            edges = {n.node_id: (n.rotation, n.translation) for n in rig.nodes}
            edges.update({f"{c.camera_id}_optical": (c.R.T, -c.R.T @ c.T) for c in rig.cameras})
            w.write_message("/tf_static", s_tf, tf_message(t0, "court", edges), t0 * 1000, t0 * 1000)
        for fr in frames:
            t = fr.t_capture_us
            for k, (nid, pts) in enumerate(fr.clouds.items()):
                ts = t + (k * cloud_jitter_us)
                w.write_message(f"/{nid}/points", s_pc, pointcloud2(ts, nid, pts), ts * 1000 + 500, ts * 1000)
            for cam in rig.cameras:
                fid = f"{cam.camera_id}_optical"
                img = fr.images[cam.camera_id]
                msg = compressed_image(t, fid, img) if compressed else image(t, fid, img)
                topic = f"/{cam.camera_id}/image_raw" + ("/compressed" if compressed else "")
                w.write_message(topic, s_img, msg, t * 1000 + 900, t * 1000)
                if not skip_info:
                    w.write_message(f"/{cam.camera_id}/camera_info", s_info,
                                    camera_info(t, fid, cam.K, cam.width, cam.height, cam.dist), t * 1000 + 900,
                                    t * 1000)
        w.finish()


def _sensor_frames(frames):
    return [fr for fr, _gt in frames]


def test_ros2_bag_reads_as_a_dataset(tmp_path, rig, frames):
    bag = tmp_path / "game.mcap"
    _write_bag(bag, rig, _sensor_frames(frames), cloud_jitter_us=3000)
    ds = open_dataset(bag)
    assert ds.format == "mcap" and len(ds) == 3 and not ds.has_ground_truth
    assert ds.rig.rate_hz == pytest.approx(10.0)
    assert sorted(n.node_id for n in ds.rig.nodes) == ["node0_points", "node1_points"]
    assert sorted(c.camera_id for c in ds.rig.cameras) == ["cam0_image_raw", "cam1_image_raw"]
    for node in rig.nodes:  # extrinsics from /tf_static
        got = ds.rig.node(f"{node.node_id}_points")
        np.testing.assert_allclose(got.rotation, node.rotation, atol=1e-9)
        np.testing.assert_allclose(got.translation, node.translation, atol=1e-9)
    for cam in rig.cameras:  # intrinsics from CameraInfo, pose from the optical frame's transform
        got = ds.rig.camera(f"{cam.camera_id}_image_raw")
        np.testing.assert_allclose(got.K, cam.K)
        np.testing.assert_allclose(got.dist, cam.dist)
        np.testing.assert_allclose(got.R, cam.R, atol=1e-9)
        np.testing.assert_allclose(got.T, cam.T, atol=1e-9)
    for i, (fr, _gt) in enumerate(frames):
        got = ds.frame(i)
        assert got.t_capture_us == fr.t_capture_us
        for nid, pts in fr.clouds.items():
            np.testing.assert_array_equal(got.clouds[f"{nid}_points"], pts)
        for cid, img in fr.images.items():
            np.testing.assert_array_equal(got.images[f"{cid}_image_raw"], img)
        # the merged cloud in the court frame equals the original rig's
        np.testing.assert_allclose(got.merged_cloud()[:, :3], fr.merged_cloud()[:, :3], atol=1e-3)


def test_compressed_images_and_dataset_command(tmp_path, rig, frames, capsys):
    bag = tmp_path / "game.mcap"
    _write_bag(bag, rig, _sensor_frames(frames), compressed=True)
    ds = open_dataset(f"mcap:{bag}")
    np.testing.assert_array_equal(ds.frame(1).images["cam0_image_raw_compressed"], frames[1][0].images["cam0"])
    assert main(["dataset", "info", str(bag), "--json"]) == 0
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert info["format"] == "mcap" and info["frames"] == 3 and info["nodes"] == 2 and info["cameras"] == 2


def test_bag_without_tf_or_camera_info(tmp_path, rig, frames):
    bag = tmp_path / "raw.mcap"
    _write_bag(bag, rig, _sensor_frames(frames), tf=False, skip_info=True)
    ds = open_dataset(bag)
    assert ds.rig.cameras == ()  # no CameraInfo: the images are not used (logged)
    np.testing.assert_allclose(ds.rig.nodes[0].rotation, np.eye(3))  # no TF: already in the court frame
    assert ds.frame(0).images == {}


def test_bad_bags_name_the_file_topic_and_field(tmp_path, rig, frames):
    from mcap_ros2.writer import Writer

    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(SensorFileError, match="junk.mcap.*not a readable MCAP"):
        open_dataset(junk)
    bad = tmp_path / "bad.mcap"
    with open(bad, "wb") as f:
        w = Writer(f)
        s = w.register_msgdef("sensor_msgs/msg/PointCloud2", POINTCLOUD2)
        msg = pointcloud2(COURT_T, "lidar", np.ones((4, 4), np.float32))
        msg["fields"] = [fd for fd in msg["fields"] if fd["name"] != "z"]
        w.write_message("/lidar/points", s, msg, COURT_T * 1000, COURT_T * 1000)
        w.finish()
    ds = open_dataset(bad)
    with pytest.raises(SensorFileError, match=r"bad.mcap topic /lidar/points: PointCloud2 has no field 'z'"):
        ds.frame(0)
    main_rc = main(["dataset", "info", str(bad), "--json"])
    assert main_rc != 0


def test_foxglove_output_holds_every_track_and_skeleton(tmp_path, rig):
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from perception.io.mcap_out import McapSceneWriter
    from perception.types import Pose, Poses, PoseState, Track, Tracks, TrackStatus

    rng = np.random.default_rng(2)
    written = []
    out = tmp_path / "out.mcap"
    with McapSceneWriter(out, rig) as w:
        for f in range(5):
            t = COURT_T + f * 100_000
            tracks = [Track(tid, np.r_[rng.uniform(-5, 5, 3), 0.6, 0.5, 1.9, 0.3], np.zeros(3),
                            TrackStatus.CONFIRMED, 0.9) for tid in range(1, 4 + f % 2)]
            poses = {tr.track_id: Pose(tr.track_id, rng.normal(0, 1, (15, 3)), np.full(15, 0.8)) for tr in tracks}
            poses[1].joints[3] = np.nan  # a joint not seen: left out, not invented
            poses[2] = Pose(2, np.full((15, 3), np.nan), np.zeros(15), PoseState.NOT_ESTIMATED)
            w.write(Tracks(f, t, tracks), Poses(f, t, poses), rng.normal(0, 3, (100, 4)).astype(np.float32))
            written.append((t, tracks, poses))
    with open(out, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        msgs = [(ch.topic, m.log_time, d) for _s, ch, m, d in reader.iter_decoded_messages()]
    by_topic = {}
    for topic, log_time, d in msgs:
        by_topic.setdefault(topic, []).append((log_time, d))
    assert len(by_topic["/courtside/tracks"]) == len(by_topic["/courtside/skeletons"]) == 5
    assert len(by_topic["/courtside/points"]) == 5 and len(by_topic["/tf"]) == 1
    for (t, tracks, poses), (lt, upd), (_, skel) in zip(written, by_topic["/courtside/tracks"],
                                                       by_topic["/courtside/skeletons"], strict=True):
        assert lt == t * 1000
        got = {e.id: e for e in upd.entities}
        assert sorted(got) == sorted(f"track/{tr.track_id}" for tr in tracks)
        for tr in tracks:
            cube = got[f"track/{tr.track_id}"].cubes[0]
            np.testing.assert_allclose([cube.pose.position.x, cube.pose.position.y, cube.size.z],
                                       [tr.box[0], tr.box[1], tr.box[5]])
        sk = {e.id: e for e in skel.entities}
        assert sorted(sk) == sorted(f"skeleton/{tid}" for tid in poses)
        for tid, pose in poses.items():
            meta = {kv.key: kv.value for kv in sk[f"skeleton/{tid}"].metadata}
            assert meta["state"] == pose.state.name
            present = np.flatnonzero(np.isfinite(pose.joints).all(axis=1))
            assert meta["joints"] == ",".join(map(str, present))
            pts = [[p.x, p.y, p.z] for line in sk[f"skeleton/{tid}"].lines for p in line.points]
            np.testing.assert_allclose(np.reshape(pts, (-1, 3)), pose.joints[present])
    cloud = by_topic["/courtside/points"][0][1]
    assert cloud.point_stride == 16 and len(cloud.data) == 100 * 16


def test_serve_tee_writes_what_the_source_streams(tmp_path, rig, frames):
    """``serve --mcap-out``: every state of a perception source goes to the file, with the frame's points."""
    from types import SimpleNamespace

    from mcap.reader import make_reader

    from perception.io.mcap_out import tee_source
    from perception.types import Poses, Track, Tracks, TrackStatus

    class FakePipeline:
        def step(self, frame):
            box = np.array([1.0, 2.0, 0.9, 0.6, 0.5, 1.8, 0.0])
            return Tracks(frame.frame_id, frame.t_capture_us, [Track(7, box, np.zeros(3), TrackStatus.CONFIRMED)])

    class FakeSource:
        info = SimpleNamespace(rig=rig)
        pipeline = FakePipeline()

        def states(self):
            for i, (fr, _gt) in enumerate(frames):
                tracks = self.pipeline.step(fr)
                yield SimpleNamespace(t_capture_us=i, tracks=tracks, poses=Poses(i, i, {}))

    src = FakeSource()
    writer = tee_source(src, tmp_path / "tee.mcap")
    assert len(list(src.states())) == 3
    writer.close()
    with open(tmp_path / "tee.mcap", "rb") as fh:
        got = [(ch.topic, m.log_time, len(m.data)) for _s, ch, m in make_reader(fh).iter_messages()]
    assert [lt for topic, lt, _ in got if topic == "/courtside/tracks"] == [fr.t_capture_us * 1000 for fr, _ in frames]
    sizes = [n for topic, _, n in got if topic == "/courtside/points"]
    assert len(sizes) == 3 and all(n > 16 * 1000 for n in sizes)
    assert writer.tracks_written == 3


def test_mcap_out_bad_path_is_one_line(tmp_path, capsys):
    rc = main(["serve", "--source", "sim", "--seconds", "0.1", "--port", "0",
               "--mcap-out", str(tmp_path / "no" / "such" / "dir" / "x.mcap")])
    assert rc != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("courtside: error:") and "x.mcap" in err[-1] and "cannot create" in err[-1]


@pytest.mark.slow
def test_serve_a_ros2_bag_through_perception_to_foxglove_mcap(tmp_path, capsys):
    """``serve --source BAG.mcap --perception --mcap-out OUT.mcap`` on a simulated game written as a ROS 2 bag:
    every frame's tracks, skeletons and points in the output."""
    from mcap.reader import make_reader

    sim_mod = pytest.importorskip("perception.sim.simulator")
    sim = sim_mod.Simulator(sim_mod.SimConfig(rig="basketball-4", players=4, seconds=0.4, seed=3,
                                              image_scale=0.25))
    bag = tmp_path / "game.mcap"
    _write_bag(bag, sim.rig, [f for f, _gt in sim.frames()], compressed=True)
    out = tmp_path / "out.mcap"
    assert main(["serve", "--source", str(bag), "--perception", "--no-loop", "--port", "0", "--seconds", "120",
                 "--mcap-out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    with open(out, "rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {ch.topic: summary.statistics.channel_message_counts[cid] for cid, ch in summary.channels.items()}
    assert res["frames"] == 4
    assert counts["/courtside/tracks"] == counts["/courtside/skeletons"] == counts["/courtside/points"] == 4

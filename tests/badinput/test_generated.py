"""Generated bad input (hypothesis): CLI arguments, rig files, point-cloud files and recordings.

Each property runs its examples in-process with a per-example deadline, and checks that bad input is
refused with the layer's own error naming the file / argument (never another exception, never a hang).
About 580 examples in all; ``derandomize`` keeps the run reproducible.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
import yaml
from badinput_helpers import assert_one_line, run_cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from perception.cli import build_parser
from perception.errors import CourtsideError
from perception.io.cloud import read_points
from perception.io.rigfile import read_rig

pytestmark = pytest.mark.timeout(120)
FAST = settings(max_examples=100, deadline=2000, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

# -- CLI arguments ---------------------------------------------------------------------------------------
NUMBERS = st.one_of(st.integers(-10**6, 10**6).map(str), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.sampled_from(["nan", "inf", "-inf", "", "1e309", "0x10", "ten", "--", "-1", "0"]))
OPTIONS = {
    "replay": ["--speed", "--port", "--seconds", "--max-per-address", "--max-buffer"],
    "serve": ["--port", "--seconds", "--max-per-address", "--max-buffer", "--players"],
    "view": ["--tile-width", "--frame"],
    "edge": ["--port", "--seconds", "--wait"],
}


@FAST
@given(cmd=st.sampled_from(sorted(OPTIONS)), data=st.data())
def test_cli_arguments_parse_or_refuse_in_one_line(cmd, data):
    opts = data.draw(st.lists(st.tuples(st.sampled_from(OPTIONS[cmd]), NUMBERS), min_size=1, max_size=3))
    argv = [cmd] + (["some/file"] if cmd in ("replay", "view") else []) + (["--out", "x.png"] if cmd == "view" else [])
    for name, value in opts:
        argv += [f"{name}={value}"]
    import contextlib
    import io

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            args = build_parser(argv).parse_args(argv)
        except SystemExit as exc:
            assert exc.code == 2
            assert_one_line(2, err.getvalue(), "argument", codes=(2,))
            return
    for name, _value in opts:  # what parsed is in range
        v = getattr(args, name[2:].replace("-", "_"))
        if isinstance(v, float):
            assert math.isfinite(v) and v >= 0
        if name == "--speed":
            assert 1 / 16 <= v <= 16
        if name == "--port":
            assert 0 <= v <= 65535
        if name in ("--tile-width", "--max-per-address", "--max-buffer"):
            assert v >= 1


@settings(max_examples=40, deadline=3000, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(blob=st.binary(max_size=300), name=st.sampled_from(["x.csrec", "x", "x.pcd"]))
def test_recording_check_of_any_bytes(tmp_path_factory, blob, name):
    path = tmp_path_factory.mktemp("any") / name
    path.write_bytes(blob)
    rc, _out, err = run_cli(["recording", "check", str(path)], limit_s=5)
    assert_one_line(rc, err, str(path), codes=(1,))
    rc, _out, err = run_cli(["replay", str(path), "--port", "0"], limit_s=5)
    assert_one_line(rc, err, str(path), codes=(1,))


# -- rig files -------------------------------------------------------------------------------------------
SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True, allow_infinity=True),
                    st.text(max_size=5))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                      st.dictionaries(st.text(max_size=4), inner, max_size=3)),
                      max_leaves=12)


def _good_rig() -> dict:
    return {"name": "r", "court": "basketball", "rate_hz": 10.0,
            "nodes": [{"id": "n0", "rotation": np.eye(3).tolist(), "translation": [0, 0, 4]}],
            "cameras": [{"id": "c0", "width": 640, "height": 480, "K": [[500, 0, 320], [0, 500, 240], [0, 0, 1]],
                         "R": np.eye(3).tolist(), "T": [0, 0, 5]}]}


def _set_path(rig: dict, where: list, value) -> None:
    obj = rig
    for key in where[:-1]:
        obj = obj[key]
    obj[where[-1]] = value


FIELDS = [["name"], ["court"], ["rate_hz"], ["nodes"], ["cameras"], ["nodes", 0], ["nodes", 0, "rotation"],
          ["nodes", 0, "translation"], ["nodes", 0, "units"], ["nodes", 0, "id"], ["cameras", 0, "K"],
          ["cameras", 0, "width"], ["cameras", 0, "R"], ["cameras", 0, "T"], ["cameras", 0, "dist"],
          ["cameras", 0, "height"], ["cameras", 0, "K", 0, 0], ["nodes", 0, "rotation", 1, 1]]


@FAST
@given(where=st.sampled_from(FIELDS), value=VALUES, fmt=st.sampled_from([".yaml", ".json"]))
def test_rig_files_with_a_bad_field(tmp_path_factory, where, value, fmt):
    import json

    rig = _good_rig()
    _set_path(rig, where, value)
    path = tmp_path_factory.mktemp("rig") / f"rig{fmt}"
    try:
        text = json.dumps(rig) if fmt == ".json" else yaml.safe_dump(rig)
    except (ValueError, TypeError):
        return
    path.write_text(text)
    try:
        read_rig(path)
    except CourtsideError as exc:
        assert str(path) in str(exc)


@settings(max_examples=40, deadline=3000, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(where=st.sampled_from(FIELDS), value=VALUES)
def test_dataset_info_with_a_bad_rig_file(tmp_path_factory, where, value):
    rig = _good_rig()
    _set_path(rig, where, value)
    seq = tmp_path_factory.mktemp("seq")
    try:
        (seq / "rig.yaml").write_text(yaml.safe_dump(rig))
    except (ValueError, TypeError):
        return
    (seq / "meta.json").write_text('{"format": "courtside-sequence", "version": 1}')
    (seq / "frames.jsonl").write_text("")
    rc, _out, err = run_cli(["dataset", "info", str(seq), "--json"], limit_s=5)
    if rc != 0:
        assert_one_line(rc, err, str(seq), codes=(1,))


@FAST
@given(text=st.text(max_size=200))
def test_rig_files_of_any_text(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("rigtext") / "rig.yaml"
    path.write_text(text)
    try:
        read_rig(path)
    except CourtsideError as exc:
        assert str(path) in str(exc)


# -- point clouds ----------------------------------------------------------------------------------------
HEADER_LINES = ["VERSION 0.7", "FIELDS x y z intensity", "SIZE 4 4 4 4", "TYPE F F F F", "COUNT 1 1 1 1",
                "WIDTH {n}", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0", "POINTS {n}", "DATA {data}"]


@FAST
@given(n=st.integers(0, 30), declared=st.integers(-3, 40), data=st.sampled_from(["ascii", "binary", "binary_compressed"]),
       drop=st.lists(st.integers(0, 9), max_size=2), body=st.binary(max_size=400),
       values=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), max_size=40))
def test_point_cloud_files(tmp_path_factory, n, declared, data, drop, body, values):
    lines = [ln.format(n=declared, data=data) for i, ln in enumerate(HEADER_LINES) if i not in drop]
    if data == "ascii":
        vals = (values + [0.0] * (4 * n))[: 4 * n]
        payload = "\n".join(" ".join(repr(v) for v in vals[4 * i: 4 * i + 4]) for i in range(n)).encode()
    elif data == "binary":
        vals = (values + [0.0] * (4 * n))[: 4 * n]
        payload = struct.pack(f"<{4 * n}f", *vals)
    else:
        payload = body
    path = tmp_path_factory.mktemp("pcd") / "c.pcd"
    path.write_bytes(("\n".join(lines) + "\n").encode() + payload)
    try:
        pts = read_points(path)
    except CourtsideError as exc:
        assert str(path) in str(exc)
        return
    assert pts.ndim == 2 and pts.shape[1] == 4 and np.isfinite(pts).all()


# -- recordings ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def recording_bytes(tmp_path_factory) -> bytes:
    from server import codec
    from server.hub import Published
    from server.recorder import Recorder
    from server.source import SimulatedSource

    path = tmp_path_factory.mktemp("rec") / "r.csrec"
    src = SimulatedSource(players=3, seconds=3.0, backend="walkers")
    with Recorder(path, codec.make_hello(game_id="gen"), index_every=7) as rec:
        for s in src.states():
            f = codec.encode_frame(s.tracks, s.poses)
            stats = codec.encode_stats({}, s.frame_id) if s.frame_id % 5 == 0 else None
            rec.write_published(Published(s.frame_id, 10**6 + s.t_capture_us, f, f.SerializeToString(), stats))
    return path.read_bytes()


MUTATION = st.one_of(
    st.tuples(st.just("flip"), st.integers(0, 10**6), st.integers(1, 400), st.integers(1, 255)),
    st.tuples(st.just("cut"), st.integers(0, 10**6), st.just(0), st.just(0)),
    st.tuples(st.just("insert"), st.integers(0, 10**6), st.integers(1, 200), st.integers(0, 255)),
    st.tuples(st.just("zero"), st.integers(0, 10**6), st.integers(1, 400), st.just(0)),
)


def _mutate(data: bytes, mutations) -> bytes:
    buf = bytearray(data)
    for kind, at, n, v in mutations:
        at %= max(1, len(buf))
        if kind == "flip":
            for k in range(at, min(len(buf), at + n)):
                buf[k] ^= v
        elif kind == "cut":
            del buf[at:]
        elif kind == "insert":
            buf[at:at] = bytes([v]) * n
        else:
            buf[at:at + n] = bytes(len(buf[at:at + n]))
    return bytes(buf)


@FAST
@given(mutations=st.lists(MUTATION, min_size=1, max_size=3))
def test_damaged_recordings_replay_what_is_left(tmp_path_factory, recording_bytes, mutations):
    from server.recorder import RecordingReader
    from server.replay import RecordingSource

    path = tmp_path_factory.mktemp("dmg") / "d.csrec"
    path.write_bytes(_mutate(recording_bytes, mutations))
    try:
        src = RecordingSource(path)
    except CourtsideError as exc:
        assert str(path) in str(exc)
        return
    states = list(src.states())  # every remaining frame decodes
    times = [s.t_capture_us for s in states]
    assert len(states) == len(src.reader) and times == sorted(times)
    for s in src.reader.skipped:
        assert 0 <= s.offset < len(path.read_bytes()) and s.length > 0
    r = RecordingReader(path)
    if r.problems():
        assert all(line.startswith(str(path)) for line in r.problems())
    src.close()
    r.close()

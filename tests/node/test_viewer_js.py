"""The 3D web viewer's JavaScript modules (server/static/js) under Node: the wire decoder against the .proto and
the C# client's goldens, the playback model against the C# JitterBuffer cases, pose states from the codec."""

from __future__ import annotations

import asyncio
import json
import re
import shutil
import subprocess
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from perception.types import Pose, Poses, PoseState, Track, Tracks, TrackStatus
from server import codec
from server.local import LocalStream
from server.source import SimulatedSource

HERE = Path(__file__).parent
REPO = HERE.parents[1]
NODE = shutil.which("node")
pytestmark = pytest.mark.skipif(NODE is None, reason="node is not installed")


def _node(*args: str, timeout: float = 60) -> str:
    res = subprocess.run([NODE, *args], capture_output=True, text=True, timeout=timeout, cwd=REPO)
    assert res.returncode == 0, res.stderr
    return res.stdout


def test_wire_js_matches_the_proto_and_decodes_every_golden():
    if not (HERE / "node_modules" / "protobufjs").exists():
        pytest.skip("tests/node/node_modules is missing: run scripts/system-deps.sh")
    got = json.loads(_node(str(HERE / "wire_check.mjs"), str(REPO / "unity_client" / "Tests" / "golden")))
    assert got["schema"] == []
    assert len(got["goldens"]) >= 12
    for name, g in got["goldens"].items():
        assert g["missing"] == [] and g["extra"] == [], name
        assert g["roundtrip"] and g["same_bytes"], name


def test_playback_js_reproduces_the_csharp_jitter_buffer_cases():
    assert _node(str(HERE / "playback_check.mjs")).startswith("ok ")


def test_pose_states_from_the_codec_reach_the_viewer(tmp_path):
    tracks = Tracks(frame_id=3, t_capture_us=1_765_500_000_000_000, tracks=[
        Track(track_id=i, box=np.array([i, 0, 0.9, 0.6, 0.5, 1.8, 0.0]), velocity=np.zeros(3),
              status=TrackStatus.CONFIRMED, score=0.9) for i in (1, 2, 3)])
    joints = np.tile(np.array([[1.0, 0.0, 1.0]]), (15, 1))
    poses = Poses(3, tracks.t_capture_us, {
        1: Pose(1, joints, np.ones(15)),
        2: Pose(2, np.full((15, 3), np.nan), np.zeros(15), PoseState.NOT_ESTIMATED),
        3: Pose(3, joints + [2.0, 0, 0], np.ones(15), PoseState.IMPLAUSIBLE)})
    (tmp_path / "f.bin").write_bytes(codec.pack(codec.encode_frame(tracks, poses), capture_time_us=tracks.t_capture_us))
    script = ("import fs from 'node:fs'; import {decode} from './server/static/js/wire.js';"
              "import {frameFromWire} from './server/static/js/playback.js';"
              f"const f = frameFromWire(decode(fs.readFileSync('{tmp_path / 'f.bin'}')));"
              "console.log(JSON.stringify([...f.players.values()].map(p => [p.id, p.poseState, !!p.joints])));")
    got = json.loads(_node("--input-type=module", "-e", script))
    assert got == [[1, 0, True], [2, int(PoseState.NOT_ESTIMATED), False], [3, int(PoseState.IMPLAUSIBLE), True]]


def test_identities_from_the_codec_reach_the_viewer_and_its_stats_card(tmp_path):
    tracks = Tracks(frame_id=3, t_capture_us=1_765_500_000_000_000, tracks=[
        Track(track_id=i, box=np.array([i, 0, 0.9, 0.6, 0.5, 1.8, 0.0]), velocity=np.zeros(3),
              status=TrackStatus.CONFIRMED, score=0.9, identity_id=ident) for i, ident in ((11, 4), (12, 0))])
    (tmp_path / "f.bin").write_bytes(codec.pack(codec.encode_frame(tracks), capture_time_us=tracks.t_capture_us))
    script = ("import fs from 'node:fs'; import {decode} from './server/static/js/wire.js';"
              "import {frameFromWire} from './server/static/js/playback.js';"
              "import {statsCard} from './server/static/js/hud.js';"
              f"const f = frameFromWire(decode(fs.readFileSync('{tmp_path / 'f.bin'}')));"
              "const p = f.players.get(11);"
              "console.log(JSON.stringify([[...f.players.values()].map(q => [q.id, q.identityId]),"
              " statsCard(11, {number: 7, name: 'A', team: 0}, {distanceM: 12}, p)]));")
    ids, card = json.loads(_node("--input-type=module", "-e", script))
    assert ids == [[11, 4], [12, 0]]
    assert "identity 4 (track 11)" in card and "#7 A" in card


def test_avatar_pose_states_bone_lengths_and_retarget():
    assert _node(str(HERE / "avatar_check.mjs")).startswith("ok ")


def test_server_serves_the_3d_viewer_its_modules_and_the_flat_view():
    def get(url: str) -> tuple[int, str, bytes]:
        try:
            with urllib.request.urlopen(url, timeout=5) as r:
                return r.status, r.headers["Content-Type"], r.read()
        except urllib.error.HTTPError as exc:
            return exc.code, "", b""

    async def main():
        async with LocalStream(SimulatedSource(players=2, seconds=5, backend="walkers")) as s:
            return {p: await asyncio.to_thread(get, s.http + p) for p in (
                "/", "/3d", "/top", "/static/js/main.js", "/static/vendor/three.bundle.min.js",
                "/static/vendor/three.LICENSE", "/static/../app.py", "/static/js/missing.js")}

    got = asyncio.run(main())
    assert got["/"][0] == 200 and b"/static/js/main.js" in got["/"][2] and got["/3d"][2] == got["/"][2]
    assert got["/top"][0] == 200 and b"top view" in got["/top"][2]
    for path in ("/static/js/main.js", "/static/vendor/three.bundle.min.js"):
        assert got[path][0] == 200 and got[path][1].startswith("text/javascript"), path
    assert got["/static/vendor/three.LICENSE"][0] == 200 and b"MIT" in got["/static/vendor/three.LICENSE"][2]
    for path in ("/static/../app.py", "/static/js/missing.js"):
        assert got[path][0] == 404, path
    # every module the page imports is served (no 404 for a relative import)
    for js in (REPO / "server" / "static" / "js").glob("*.js"):
        for dep in re.findall(r'from "\.\./(vendor/[^"]+)"|from "\./([^"]+)"', js.read_text()):
            name = dep[0] or f"js/{dep[1]}"
            assert (REPO / "server" / "static" / name).exists(), (js.name, name)

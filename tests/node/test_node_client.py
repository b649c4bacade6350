"""A Node.js client (protobufjs loading the .proto, ws) receives Hello, Snapshot and 50 frames."""

from __future__ import annotations

import asyncio
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from perception.skeleton import JOINT_NAMES
from server import codec
from server.local import LocalStream
from server.source import SimulatedSource

HERE = Path(__file__).parent
NODE = shutil.which("node")


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_node_client_receives_hello_snapshot_and_50_frames():
    if not (HERE / "node_modules" / "protobufjs").exists() or not (HERE / "node_modules" / "ws").exists():
        pytest.skip("tests/node/node_modules is missing: run scripts/system-deps.sh (npm install in tests/node)")

    async def main():
        src = SimulatedSource(players=10, seconds=60, backend="walkers", rate_hz=50.0)
        async with LocalStream(src, keep=True) as s:
            await s.wait_frames(2)
            proc = await asyncio.create_subprocess_exec(NODE, str(HERE / "client.mjs"), s.url, "50",
                                                        stdout=asyncio.subprocess.PIPE,
                                                        stderr=asyncio.subprocess.PIPE)
            out, err = await asyncio.wait_for(proc.communicate(), 60)
            assert proc.returncode == 0, err.decode()
            return json.loads(out), s.published

    got, published = asyncio.run(main())
    assert got["order"][:2] == ["hello", "snapshot"]
    h = got["hello"]
    assert h["game_id"] == "sim" and h["schema_version"] == codec.SCHEMA_VERSION and h["roster"] == 10
    assert h["joints"] == list(JOINT_NAMES) and h["bones"] == 14 and h["court"] == "basketball"
    assert got["snapshot"]["has_frame"] and got["snapshot"]["players"] == 10
    frames = got["frames"]
    assert len(frames) == 50
    ids = [f["frame_id"] for f in frames]
    assert ids == list(range(ids[0], ids[0] + 50))
    for f in frames:  # what Node decoded equals the server's own state for that frame
        item = published[f["frame_id"]]
        assert f["capture_time_us"] == item.t_capture_us
        mine = codec.decode_frame(item.frame)
        assert [p["id"] for p in f["players"]] == mine.ids.tolist()
        assert np.allclose([p["position_m"] for p in f["players"]], mine.position, atol=1e-9)
        assert np.allclose([p["joints_m"] for p in f["players"]], mine.joints, atol=1e-9)


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_web_viewer_page_decodes_hello_and_frame(tmp_path):
    """The viewer page's own decoder (no protobuf library) reads what the server sends."""
    from perception.geometry.courts import basketball_court
    from server.codec import encode_frame, make_hello, pack

    src = SimulatedSource(players=4, seconds=1, backend="walkers")
    st = next(iter(src.states()))
    hello = make_hello(game_id="page", court=basketball_court(), profiles=src.info.profiles)
    (tmp_path / "h.bin").write_bytes(pack(hello))
    frame = encode_frame(st.tracks, st.poses)
    (tmp_path / "f.bin").write_bytes(pack(frame, capture_time_us=1_700_000_000_000_000))
    res = subprocess.run([NODE, str(HERE / "viewer_check.mjs"), str(tmp_path / "h.bin"), str(tmp_path / "f.bin")],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    got = json.loads(res.stdout)
    assert got["game"] == "page" and got["players"] == 4 and got["ids"] == [1, 2, 3, 4]
    assert got["first_pos_mm"] == list(frame.players[0].position_mm) and got["first_joints"] == 45
    assert got["lines"] == len(hello.court.lines) and got["bones"] == 28
    assert got["numbers"] == [p.number for p in hello.roster] and got["arcs"] == 4
    assert got["url"].endswith("/ws")

"""The Unity client's pure-C# Core, built and tested with mono (unity_client/Tests/run.sh).

Skipped when mono is not installed here (CI installs it: scripts/system-deps.sh).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RUN = REPO / "unity_client" / "Tests" / "run.sh"

needs_mono = pytest.mark.skipif(
    shutil.which("mcs") is None or shutil.which("mono") is None,
    reason="mono is not installed (apt-get install mono-mcs mono-runtime; scripts/system-deps.sh does it in CI)")


def _run(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(RUN), *args], capture_output=True, text=True, timeout=timeout)


@needs_mono
def test_core_tests_pass_under_mono(tmp_path, monkeypatch):
    monkeypatch.setenv("COURTSIDE_UNITY_BUILD", str(tmp_path))
    monkeypatch.setenv("COURTSIDE_UNITY_OUT", str(tmp_path / "client"))
    proc = _run()
    out = proc.stdout + proc.stderr
    m = re.search(r"^(\d+) passed, (\d+) failed$", proc.stdout, re.M)
    assert m, f"no summary line in run.sh output:\n{out[-3000:]}"
    passed, failed = int(m.group(1)), int(m.group(2))
    assert failed == 0 and proc.returncode == 0, f"{failed} C# tests failed:\n" + "\n".join(
        line for line in out.splitlines() if line.startswith("FAIL") or "error" in line)
    assert passed >= 55
    # every area the issue asks for has tests
    for name in ("WireTests.Frame", "WireTests.Hello", "JitterBufferTests.InterpolatesBetweenTwoFrames",
                 "JitterBufferTests.ExtrapolatesOverOneMissingFrame", "MathTests.CourtToUnityHandCheckedPoint",
                 "RetargetTests.KnownPoseBonesWithinTwoDegrees", "CameraTests.OrbitLooksAtTheTarget",
                 "CameraTests.FreeMovesInItsOwnAxes", "CameraTests.FollowSitsBehindAndLooksAhead",
                 "CameraTests.FirstPersonFromTheHead",
                 # issue 22: garbage, watchdog, paused queue, forward compatibility, the proto walk
                 "AllocationTests.SteadyStateRenderFrameAllocatesAtMost256Bytes", "AllocationTests.TheMeterSeesAllocations",
                 "WatchdogTests.HungServerIsDetectedWithinOneSecondAndReconnected",
                 "StreamTests.PausedQueueHoldsOneFrameAndCoalescesStats", "StreamTests.AConsumerThatStopsTakingCountsAsPaused",
                 "ForwardCompatTests.UnknownPayloadTypeIsSkippedAndCountedNotMalformed",
                 "ForwardCompatTests.UnknownFieldsInsideMessagesAreCounted", "ForwardCompatTests.OneBadPlayerIsDroppedNotTheFrame",
                 "ForwardCompatTests.PoseHoldKeepsTheLastGoodPoseFaded",
                 "ProtoWalkTests.EveryProtoFieldHasACSharpField",
                 "ProtoWalkTests.GoldenFilesFillAndTheReaderDecodesEveryField"):
        assert f"PASS {name}" in proc.stdout, name
    assert (tmp_path / "Courtside.Core.dll").exists()


def test_failing_tests_exit_non_zero(unity_build, tmp_path):
    """The runner exits 1 when a test fails (and when a filter runs no test at all)."""
    exe = str(unity_build / "CoreTests.exe")
    golden = tmp_path / "golden"
    shutil.copytree(REPO / "unity_client" / "Tests" / "golden", golden)
    proc = subprocess.run(["mono", exe, str(golden), "no-such-test-name"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1 and "0 passed, 0 failed" in proc.stdout
    data = bytearray((golden / "frame.bin").read_bytes())
    data[-5] ^= 0x55  # corrupt one byte of a golden frame: its decoding test must fail
    (golden / "frame.bin").write_bytes(bytes(data))
    proc = subprocess.run(["mono", exe, str(golden), "WireTests.Frame"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert re.search(r"^\d+ passed, [1-9]\d* failed$", proc.stdout, re.M), proc.stdout


def test_core_has_no_unityengine_reference():
    """Runtime/Core compiles outside Unity: no UnityEngine in its sources, and its asmdef says so."""
    core = REPO / "unity_client" / "Runtime" / "Core"
    sources = list(core.rglob("*.cs"))
    assert len(sources) >= 10
    for cs in sources:
        code = [ln for ln in cs.read_text(encoding="utf-8").splitlines() if not ln.strip().startswith("//")]
        assert not any("UnityEngine" in ln for ln in code), f"{cs} uses UnityEngine"
    asmdef = (core / "Courtside.Core.asmdef").read_text()
    assert '"noEngineReferences": true' in asmdef


@needs_mono
def test_client_messages_decode_in_python(unity_build, tmp_path):
    """Ping, Subscribe and Seek as the C# client writes them are what server/codec.py reads."""
    from server import codec

    env = {**os.environ, "COURTSIDE_UNITY_OUT": str(tmp_path)}
    proc = subprocess.run(["mono", str(unity_build / "CoreTests.exe"), str(REPO / "unity_client" / "Tests" / "golden"),
                           "WriteClientMessagesForPython"], capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stdout
    ping = codec.unpack((tmp_path / "ping.bin").read_bytes())
    assert ping.WhichOneof("payload") == "ping" and ping.schema_version == codec.SCHEMA_VERSION
    assert (ping.ping.client_time_us, ping.ping.nonce, ping.sequence) == (987654321, 17, 3)
    sub = codec.unpack((tmp_path / "subscribe.bin").read_bytes()).subscribe
    assert list(sub.channels) == [1, 3] and list(sub.player_ids) == [3, 700000]
    assert (sub.max_rate_hz, sub.token, sub.joints_off) == (5.0, "secret", True)
    seek = codec.unpack((tmp_path / "seek.bin").read_bytes())
    assert seek.send_time_us == 1765500000000001
    assert (seek.seek.time_us, seek.seek.relative_us, seek.seek.speed, seek.seek.pause, seek.seek.resume) == (
        1765500002000000, -500000, 1.5, True, False)


@needs_mono
def test_runtime_editor_and_sample_typecheck_against_the_stand_ins(unity_build, monkeypatch):
    """Runtime/, Samples~/ and Editor/ compile against Tests/UnityStandIn~ without and with every optional package
    (catches C# errors and members we use that the stand-ins do not declare; not a Unity compile)."""
    monkeypatch.setenv("COURTSIDE_UNITY_BUILD", str(unity_build))  # Core is already built there
    proc = _run("typecheck")
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    for variant in ("plain", "full"):
        for dll in ("Courtside.Runtime.dll", "Courtside.Samples.Demo.dll", "Courtside.Editor.dll"):
            assert (unity_build / variant / dll).exists(), f"{variant}/{dll}"


@needs_mono
def test_monobehaviour_logic_through_the_stand_in(unity_build, monkeypatch):
    """The Unity Test Framework tests (Tests/Runtime, Tests/Editor) and the stand-in tests (Tests/StandIn~) pass under
    mono: the demo with no config plays a live (stub) stream as capsules, avatars are pooled and share materials,
    a not-estimated pose is held faded, the desktop camera never moves an XR rig."""
    monkeypatch.setenv("COURTSIDE_UNITY_BUILD", str(unity_build))
    proc = _run("runtime")
    m = re.search(r"^(\d+) passed, (\d+) failed$", proc.stdout, re.M)
    assert m and proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    for name in ("StandInTests.DemoViewerWithNoConfigPlaysALiveStreamAsCapsules",
                 "StandInTests.AnAvatarManagerWhoseConfigIsSetToNullStillDraws",
                 "StandInTests.DesktopCameraNeverMovesTheXrRig", "StandInTests.XrSeatChangeIsOneFadeTeleport",
                 "StandInTests.XrFollowSeatIsBoundedAndNeverTurns",
                 "CourtsideRuntimeTests.ViewerWithoutConfigDrawsCapsules",
                 "CourtsideRuntimeTests.AvatarsArePooledOnIdChurnAndShareMaterials",
                 "CourtsideRuntimeTests.NotEstimatedKeepsTheLastPoseFaded",
                 "CourtsideEditorTests.DesktopViewerHasEveryPart",
                 "ArTabletopTests.TabletopPlacesAnchorsScalesAndGoesFullSize"):
        assert f"PASS {name}" in proc.stdout, name

"""Headless Chromium (WebGL through SwiftShader) against running servers: the 3D viewer (``/``) connects with the
stream token, draws the players, keeps a true freshness clock, follows and picks players, plays a paused
replay that matches a reference screenshot, and runs WebXR sessions on an emulated Meta Quest 3 (iwer).

Needs Debian's ``chromium`` + ``chromium-driver`` and ``selenium`` (skipped without them); the WebXR test also
needs ``tests/browser/node_modules/iwer`` (scripts/system-deps.sh). ``COURTSIDE_SAVE_SCREENSHOTS=DIR`` keeps
the PNGs (docs/img holds them); ``COURTSIDE_UPDATE_VIEWER_REFERENCE=1`` rewrites the reference screenshot.
The page's clock is skewed by 7 s in every test, so the freshness check only passes through the Ping/Pong offset.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import cv2
import numpy as np
import pytest
from selenium import webdriver
from selenium.webdriver.chrome.options import Options  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.action_chains import ActionChains  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402

from tests.browser.helpers import save_screenshot, stop  # noqa: E402

HERE = Path(__file__).parent
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
IWER = HERE / "node_modules" / "iwer" / "build" / "iwer.min.js"
REFERENCE = HERE / "reference" / "viewer-replay.png"
TOKEN = "viewer-test-token"
SKEW_MS = 7000
TOLERANCE = 0.3  # per cent of pixels allowed to differ from the reference screenshot (the 10 players cover ~1.5 %)
pytestmark = pytest.mark.skipif(not (os.path.exists(CHROMIUM) and os.path.exists(DRIVER)),
                                reason="needs Debian chromium + chromium-driver (scripts/system-deps.sh)")
# WebGL through SwiftShader with the page composited in software: what Chromium itself does on a machine with
# no usable GPU (compositing through SwiftShader as well costs about three times as much per frame)
FLAGS = ("--headless", "--no-sandbox", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
         "--in-process-gpu", "--disable-gpu-compositing", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-dev-shm-usage", "--disable-quic", "--window-size=960,640")
SKEW = (f"(() => {{ const t = performance.timeOrigin + {SKEW_MS};"
        " Object.defineProperty(performance, 'timeOrigin', {get: () => t}); })();")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args: list[str], log: Path) -> tuple[subprocess.Popen, str]:
    port = _free_port()
    with open(log, "wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "perception.cli", *args, "--port", str(port), "--token", TOKEN],
                                stdout=out, stderr=subprocess.STDOUT)
    http = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(http + "/healthz", timeout=2) as r:
                if r.status == 200 and json.loads(r.read())["frames"] > 0:
                    return proc, http
        except OSError:
            pass
        time.sleep(0.3)
    proc.kill()
    raise TimeoutError(f"{args[0]} did not serve frames in 60 s: {log.read_text()[-2000:]}")




@pytest.fixture(scope="module")
def live(tmp_path_factory):
    proc, http = _start(["serve", "--players", "22", "--sim-backend", "walkers"],
                        tmp_path_factory.mktemp("live") / "serve.log")
    yield http
    stop(proc)


NO_POSE, IMPLAUSIBLE = 2, 3  # player ids whose pose state the recorded game changes


def _with_pose_states(src):
    """The simulated game as perception would mark it (test-only wrapper): player NO_POSE has no pose
    (NOT_ESTIMATED, NaN joints: the wire carries none), player IMPLAUSIBLE's pose is flagged IMPLAUSIBLE."""
    import dataclasses

    from perception.types import PoseState

    inner = src.states

    def states():
        for st in inner():
            poses = dict(st.poses.poses)
            if NO_POSE in poses:
                p = poses[NO_POSE]
                poses[NO_POSE] = dataclasses.replace(p, joints=np.full_like(p.joints, np.nan),
                                                     confidence=np.zeros_like(p.confidence),
                                                     state=PoseState.NOT_ESTIMATED)
            if IMPLAUSIBLE in poses:
                poses[IMPLAUSIBLE] = dataclasses.replace(poses[IMPLAUSIBLE], state=PoseState.IMPLAUSIBLE)
            yield dataclasses.replace(st, poses=dataclasses.replace(st.poses, poses=poses))

    src.states = states
    return src


def _record(path: Path, seconds: float = 8.0) -> None:
    """A short simulated game recorded at 16x speed (the fastest a runner plays) (10 players, walkers, seed 1: the same game every run)."""
    from server.hub import Hub
    from server.local import LocalStream
    from server.metrics import Metrics
    from server.recorder import Recorder
    from server.source import SimulatedSource

    async def main():
        src = _with_pose_states(SimulatedSource(players=10, seconds=seconds, backend="walkers", rate_hz=10.0))
        hub = Hub(src.info, Metrics())
        with Recorder(path, hub.hello, {"source": "test_viewer3d_browser"}) as rec:
            async with LocalStream(src, hub=hub, recorder=rec, speed=16.0) as s:
                await s.wait_frames(int(seconds * 10) - 1, timeout=60)
                await asyncio.sleep(0.3)

    asyncio.run(main())


SEEK_FRAME = 40  # the simulator's frame id the replay test jumps to (4 s into the game)


def _capture_time_of(path: Path, frame_id: int) -> int:
    """Capture time (µs) of the recorded frame with the simulator's ``frame_id`` (whatever frame the file starts at)."""
    from server.recorder import RecordingReader

    reader = RecordingReader(path)
    try:
        for env in reader.envelopes(0):
            if env.WhichOneof("payload") == "frame" and env.frame.frame_id == frame_id:
                return int(env.capture_time_us)
    finally:
        reader.close()
    raise AssertionError(f"{path}: no frame {frame_id}")


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    _record(d / "game.csrec")
    target = _capture_time_of(d / "game.csrec", SEEK_FRAME)
    proc, http = _start(["replay", str(d / "game.csrec"), "--loop"], d / "replay.log")
    yield http, target
    stop(proc)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    opts = Options()
    opts.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={tmp_path_factory.mktemp('chrome') / 'profile'}"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(DRIVER), options=opts)
    drv.set_page_load_timeout(60)
    drv.set_script_timeout(30)
    drv.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument", {"source": SKEW})
    yield drv
    drv.quit()


def _open(drv, url: str, players: int, timeout: float = 60) -> None:
    drv.get(url)
    WebDriverWait(drv, timeout, poll_frequency=0.3).until(lambda d: d.execute_script(
        "const c = window.courtside; return !!c && c.ready && c.players.length === arguments[0]"
        " && c.stream.counts.pongs >= 3 && !!c.freshness", players))


def _js(drv, expr: str, *args):
    return drv.execute_script("return " + expr, *args)




def _errors(drv) -> list[dict]:
    return [e for e in drv.get_log("browser") if e.get("level") == "SEVERE"]


def _changed(a: Path, b: Path) -> float:
    """Per cent of pixels whose colour differs by more than 48 levels in some channel (2 px blur first)."""
    x, y = (cv2.GaussianBlur(cv2.imread(str(p)), (5, 5), 0).astype(np.int16) for p in (a, b))
    if x.shape != y.shape:
        return 100.0
    return float((np.abs(x - y).max(axis=2) > 48).mean() * 100)


def test_live_players_freshness_and_frame_rate(live, browser, tmp_path):
    _open(browser, f"{live}/?token={TOKEN}", 22)
    players = _js(browser, "courtside.players")
    assert len({p["id"] for p in players}) == 22
    assert all(p["number"] is not None and p["draw"] == "pose" and not p["faded"] for p in players)
    assert _js(browser, "courtside.stream.url").endswith(f"/ws?token={TOKEN}")
    # SwiftShader is detected and said on the page; the performance quality draws every player as capsules
    assert _js(browser, "courtside.quality.name") == "performance" and _js(browser, "courtside.software")
    assert "SwiftShader" in browser.find_element(By.ID, "gl").text
    assert _js(browser, "courtside.view.avatars.sink.solid.count") == 22 * 28  # 13 bones, 14 joints, a head
    # freshness: the page's clock runs 7 s off; its age of the newest frame must still match the truth
    errors = []
    for _ in range(10):
        t0 = time.time() * 1e6
        f = _js(browser, "courtside.freshNow()")
        t1 = time.time() * 1e6
        lo, hi = (t0 - f["newestUs"]) / 1000, (t1 - f["newestUs"]) / 1000
        errors.append(max(lo - f["ageMs"], f["ageMs"] - hi, 0.0))
        assert not f["replayClock"], (f, _js(browser, "courtside.stream.buffer.lagUs"))
        time.sleep(0.1)
    assert max(errors) < 50, errors
    assert "live · newest frame" in _js(browser, "courtside.statusText")
    assert re.match(r"Q1 \d\d:\d\d · ", _js(browser, "courtside.statusText"))  # the game clock (v5), auto
    r0, t0 = _js(browser, "[courtside.renders, performance.now()]")
    time.sleep(3)
    r1, t1 = _js(browser, "[courtside.renders, performance.now()]")
    fps = (r1 - r0) / (t1 - t0) * 1000
    assert fps > 1, "the page stopped rendering"
    print(json.dumps({"players": 22, "fps": round(fps, 1), "freshness_error_ms": round(max(errors), 1)}))
    save_screenshot(browser, tmp_path, "viewer-orbit.png")
    assert _errors(browser) == []


def test_follow_eye_and_stats_card(live, browser, tmp_path):
    if "token=" not in browser.current_url or not browser.current_url.startswith(live):
        _open(browser, f"{live}/?token={TOKEN}", 22)
    # the player who faces the court centre the most (his eye view then shows the court, not a stand)
    pid = _js(browser, "courtside.players.map(p => [p.id, -(Math.cos(p.headingRad) * p.position[0]"
                       " + Math.sin(p.headingRad) * p.position[1]) / Math.hypot(...p.position.slice(0, 2))])"
                       ".sort((a, b) => b[1] - a[1])[0][0]")
    _js(browser, "courtside.follow(arguments[0])", pid)
    time.sleep(2.0)
    cam, p = _js(browser, "[courtside.camera, courtside.players.find(q => q.id === arguments[0])]", pid)
    assert cam["mode"] == "follow" and cam["target"] == pid
    x, y = p["position"][:2]
    cx, cy, cz = cam["position"][0], -cam["position"][2], cam["position"][1]  # three (x, z, -y) -> court
    assert 3.0 < math.hypot(cx - x, cy - y) < 7.5 and 2.0 < cz < 4.5, (cam, p)
    assert math.hypot(cam["lookAt"][0] - x, -cam["lookAt"][2] - y) < 1.5
    save_screenshot(browser, tmp_path, "viewer-follow.png")
    _js(browser, "courtside.setMode('eye', arguments[0])", pid)
    time.sleep(0.5)
    cam, p = _js(browser, "[courtside.camera, courtside.players.find(q => q.id === arguments[0])]", pid)
    assert abs(cam["position"][1] - p["head"][2]) < 0.05
    assert math.hypot(cam["position"][0] - p["head"][0], -cam["position"][2] - p["head"][1]) < 0.3
    save_screenshot(browser, tmp_path, "viewer-eye.png")
    # broadcast view, then a real mouse click on a player opens his stats card
    _js(browser, "courtside.setMode('broadcast')")
    time.sleep(1.2)  # a Stats message (about 1 Hz) has arrived by now
    canvas = browser.find_element(By.TAG_NAME, "canvas")
    size = canvas.size
    _js(browser, "courtside.select(null)")  # closes the card opened by follow (it would cover the canvas)

    def clickable():  # on screen, clear of the HUD, far from the others and slow (they walk while we click)
        before = {q["id"]: q["screen"] for q in _js(browser, "courtside.players") if q["screen"]}
        time.sleep(0.3)
        shown = [q for q in _js(browser, "courtside.players") if q["screen"] and q["id"] in before
                 and 20 < q["screen"][0] < size["width"] - 20 and 70 < q["screen"][1] < size["height"] - 20]
        return max(shown, key=lambda q: min(math.dist(q["screen"], o["screen"]) for o in shown if o is not q)
                   - 3 * math.dist(q["screen"], before[q["id"]]))

    for _ in range(3):  # a real mouse click; another try if he walked out of the 40 px pick radius meanwhile
        target = clickable()
        sx, sy = target["screen"]
        ActionChains(browser).move_to_element_with_offset(canvas, int(sx - size["width"] / 2),
                                                          int(sy - size["height"] / 2)).click().perform()
        time.sleep(0.5)
        if _js(browser, "courtside.selected") == target["id"]:
            break
    assert _js(browser, "courtside.selected") == target["id"]
    card = _js(browser, "courtside.card")
    assert f"#{target['number']}" in card and "speed" in card and "distance" in card
    save_screenshot(browser, tmp_path, "viewer-broadcast.png")
    assert _errors(browser) == []


def test_replay_clock_seek_pause_and_reference_screenshot(replay, browser, tmp_path):
    http, target = replay
    _open(browser, f"{http}/?token={TOKEN}&mode=broadcast", 10)
    assert browser.find_element(By.ID, "replay").is_displayed()
    f = _js(browser, "courtside.freshNow()")
    assert f["replayClock"] and abs(f["ageMs"]) < 500, f
    assert "replay 00:0" in _js(browser, "courtside.statusText"), _js(browser, "courtside.statusText")
    # jump to frame 40 and pause there: the view holds that one frame, every run
    _js(browser, "courtside.stream.seek({timeUs: arguments[0], pause: true})", target)
    WebDriverWait(browser, 25).until(lambda d: _js(d, "courtside.stream.buffer.newestCaptureUs") == target
                                     and _js(d, "courtside.counts.kind") == "held")
    time.sleep(0.5)
    players = {p["id"]: p for p in _js(browser, "courtside.players")}
    assert len(players) == 10
    # pose states as sent: no pose -> a faded capsule (nothing seen since the Seek), implausible -> faded pose
    assert (players[NO_POSE]["draw"], players[NO_POSE]["faded"], players[NO_POSE]["label"]) == ("capsule", True, "no pose")
    assert (players[IMPLAUSIBLE]["draw"], players[IMPLAUSIBLE]["faded"]) == ("pose", True)
    assert players[IMPLAUSIBLE]["label"] == "implausible"
    assert all(p["draw"] == "pose" and not p["faded"] for i, p in players.items() if i not in (NO_POSE, IMPLAUSIBLE))
    save_screenshot(browser, tmp_path, "viewer-replay.png")
    _js(browser, "document.getElementById('hud').style.visibility = 'hidden'")
    time.sleep(0.3)
    shot = save_screenshot(browser, tmp_path, "viewer-replay-nohud.png")
    if os.environ.get("COURTSIDE_UPDATE_VIEWER_REFERENCE") == "1":
        REFERENCE.parent.mkdir(exist_ok=True)
        shutil.copy(shot, REFERENCE)
    diff = _changed(shot, REFERENCE)
    # the players are what the comparison sees: without them the same view is far off the reference
    browser.execute_script("for (const m of Object.values(courtside.view.avatars.meshes)) m.visible = false;"
                           "courtside.view.avatars.labels.points.visible = false")
    time.sleep(0.3)
    empty = _changed(save_screenshot(browser, tmp_path, "viewer-empty.png"), REFERENCE)
    print(json.dumps({"changed_pct": round(diff, 3), "without_players_pct": round(empty, 3)}))
    assert diff < TOLERANCE < empty / 2, (diff, empty)
    _js(browser, "courtside.stream.seek({resume: true})")
    assert _errors(browser) == []


TABLE_SEM = """
window.__tableHeight = 0.8;
class TablePlaneSEM {  // test stand-in for @iwer/sem: one horizontal plane (a table top) for hit tests
  constructor() { this.version = "test"; this.planesVisible = false; this.boundingBoxesVisible = false;
    this.meshesVisible = false; this._c = document.createElement("canvas"); this._p = new Set(); this._m = new Set(); }
  get environmentCanvas() { return this._c; } get trackedPlanes() { return this._p; } get trackedMeshes() { return this._m; }
  render() {} loadEnvironment() {} loadDefaultEnvironment() {} deleteAll() {} computeDepthBuffer() { return null; }
  computeHitTestResults(m) {
    const o = [m[12], m[13], m[14]], d = [-m[8], -m[9], -m[10]];
    if (d[1] > -1e-6) return [];
    const t = (window.__tableHeight - o[1]) / d[1];
    return t < 0 ? [] : [new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, o[0] + t * d[0], window.__tableHeight, o[2] + t * d[2], 1])];
  }
}
const device = new IWER.XRDevice(IWER.metaQuest3);
device.installSEM(TablePlaneSEM);
device.installRuntime({ forceInstall: true });
window.__xrdevice = device;
// iwer 2.5.0 builds an offset space from the XRRigidTransform object itself, not its matrix, so the offset
// is lost; the WebXR spec (and Quest's browser) apply it. Hand iwer the matrix, as the spec means.
const offsetSpace = XRReferenceSpace.prototype.getOffsetReferenceSpace;
XRReferenceSpace.prototype.getOffsetReferenceSpace = function (t) { return offsetSpace.call(this, t && t.matrix ? t.matrix : t); };
"""


def _xr_frames(drv, n: int = 6) -> None:
    start = _js(drv, "courtside.renders")
    WebDriverWait(drv, 20, poll_frequency=0.1).until(lambda d: _js(d, "courtside.renders") >= start + n)


def _press(drv, script: str) -> None:
    _js(drv, script.replace("VALUE", "1"))
    _xr_frames(drv, 3)
    _js(drv, script.replace("VALUE", "0"))
    _xr_frames(drv, 3)


@pytest.mark.skipif(not IWER.exists(), reason="tests/browser/node_modules/iwer is missing: run scripts/system-deps.sh")
def test_webxr_vr_teleport_snap_turn_and_ar_tabletop_on_emulated_quest3(live, browser, tmp_path):
    added = browser.execute_cdp_cmd("Page.addScriptToEvaluateOnNewDocument",
                                    {"source": IWER.read_text() + "\n" + TABLE_SEM})
    try:
        _open(browser, f"{live}/?token={TOKEN}&xr_scale=0.3", 22)  # a small XR framebuffer: SwiftShader is slow
        WebDriverWait(browser, 10).until(lambda d: not d.find_element(By.ID, "vr").get_property("disabled"))
        assert not browser.find_element(By.ID, "ar").get_property("disabled")
        browser.execute_async_script("courtside.xr.enter('immersive-vr').then(() => arguments[0](1), e => arguments[0](String(e)))")
        _xr_frames(browser)
        st = _js(browser, "courtside.xr.state")
        seats = _js(browser, "Object.fromEntries(Object.entries(courtside.xr.seats).map(([k, s]) => [k, s.position.toArray()]))")
        assert st["mode"] == "immersive-vr" and st["seat"] == "courtside"
        near = lambda v, s: math.hypot(v[0] - s[0], v[2] - s[2]) < 0.3 and s[1] + 0.5 < v[1] < s[1] + 2.5  # noqa: E731
        assert near(st["viewer"], seats["courtside"]), st
        _js(browser, "courtside.xr.teleport('behind_basket')")
        _xr_frames(browser)
        st = _js(browser, "courtside.xr.state")
        assert near(st["viewer"], seats["behind_basket"]), st
        save_screenshot(browser, tmp_path, "viewer-vr.png")
        yaw = st["yaw"]
        _press(browser, "__xrdevice.controllers.right.updateAxes('thumbstick', VALUE, 0)")  # stick right: snap turn
        st = _js(browser, "courtside.xr.state")
        assert st["turns"] == 1 and abs(abs(st["yaw"] - yaw) - math.radians(30)) < 1e-6
        _press(browser, "__xrdevice.controllers.right.updateButtonValue('trigger', VALUE)")  # trigger: the next seat
        st = _js(browser, "courtside.xr.state")
        assert st["selects"] == 1 and st["seat"] == "top_of_stand" and near(st["viewer"], seats["top_of_stand"]), st
        _js(browser, "__xrdevice.primaryInputMode = 'hand'")
        _xr_frames(browser)
        _press(browser, "__xrdevice.hands.right.updatePinchValue(VALUE)")  # a pinch selects as the trigger did
        st = _js(browser, "courtside.xr.state")
        assert "hand:right" in st["inputs"] and st["selects"] == 2 and st["seat"] == "courtside", st
        browser.execute_async_script("courtside.xr.session.end().then(() => arguments[0](1))")
        # AR: look down at a table, the reticle follows the hit test, a trigger places the tabletop court
        browser.execute_script("__xrdevice.primaryInputMode = 'controller';"
                               "__xrdevice.quaternion.set(Math.sin(-25 * Math.PI / 180), 0, 0, Math.cos(25 * Math.PI / 180))")
        browser.execute_async_script("courtside.xr.enter('immersive-ar').then(() => arguments[0](1), e => arguments[0](String(e)))")
        _xr_frames(browser)
        st = _js(browser, "courtside.xr.state")
        assert st["mode"] == "immersive-ar" and st["hits"] > 0 and not st["placed"]
        _press(browser, "__xrdevice.controllers.right.updateButtonValue('trigger', VALUE)")
        st = _js(browser, "courtside.xr.state")
        assert st["placed"] and abs(st["placedAt"][1] - 0.8) < 0.02, st
        stage = _js(browser, "[courtside.xr.stage.position.toArray(), courtside.xr.stage.scale.x, courtside.xr.stage.visible]")
        assert np.allclose(stage[0], st["placedAt"]) and abs(stage[1] - 1 / 40) < 1e-9 and stage[2]
        save_screenshot(browser, tmp_path, "viewer-ar.png")
        browser.execute_async_script("courtside.xr.session.end().then(() => arguments[0](1))")
    finally:
        browser.execute_cdp_cmd("Page.removeScriptToEvaluateOnNewDocument", {"identifier": added["identifier"]})
    assert _errors(browser) == []

// The 3D viewer page: connects to the stream the page was served from (passing its ?token= on), builds the
// venue from Hello, draws the jitter-buffered players every animation frame, and exposes its state on
// window.courtside (read by tests/browser/test_viewer3d_browser.py).
import * as THREE from "../vendor/three.bundle.min.js";
import { StreamState, nowUs } from "./stream.js";
import { freshness } from "./playback.js";
import { buildVenue, addLights, courtToThree } from "./scene.js";
import { Avatars } from "./avatars.js";
import { CameraRig } from "./cameras.js";
import { XRViewer } from "./xr.js";
import { Hud, statsCard } from "./hud.js";
import { qualitySettings } from "./quality.js";

const params = new URLSearchParams(location.search);
const token = params.get("token") || "";
const wsUrl = `${location.protocol === "https:" ? "wss:" : "ws:"}//${location.host}/ws` +
  (token ? `?token=${encodeURIComponent(token)}` : "");
const delayMs = parseFloat(params.get("delay_ms") || "200");
const stream = new StreamState(wsUrl, { delayUs: (Number.isFinite(delayMs) ? delayMs : 200) * 1000,
  seekToken: params.get("control") || token, onError: (t) => console.warn(t) });

/** The WebGL renderer's name (WEBGL_debug_renderer_info), and whether it runs on the CPU (SwiftShader, llvmpipe). */
function glRenderer() {
  const gl = document.createElement("canvas").getContext("webgl2");
  if (!gl) return { name: "", software: false };
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
  const lose = gl.getExtension("WEBGL_lose_context");
  if (lose) lose.loseContext();
  return { name, software: /swiftshader|llvmpipe|software/i.test(name) };
}
const gpu = glRenderer(), software = gpu.software;
const quality = qualitySettings(params, software);
// an opaque canvas (the compositor need not blend it); AR draws into the XR layer, which has its own alpha
const renderer = new THREE.WebGLRenderer({ antialias: quality.antialias, alpha: false });
renderer.setPixelRatio(quality.pixelRatio);
renderer.setSize(window.innerWidth, window.innerHeight);
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x14181f);
const camera = new THREE.PerspectiveCamera(50, window.innerWidth / window.innerHeight, 0.05, 400);
addLights(scene);
const stage = new THREE.Group();  // court + players + labels: moved and scaled as one in AR
scene.add(stage);

const view = { avatars: null, rig: null, xr: null, venue: null, selected: null, players: [], renders: 0,
  fps: 0, fpsWindow: [], last: performance.now(), fresh: null, kind: "empty" };

const hud = new Hud({
  onMode: (m) => setMode(m),
  onSeek: (cmd) => stream.seek(cmd),
  onXr: (mode) => view.xr && view.xr.enter(mode).catch((e) => hud.showCard(`<b>WebXR</b><br>${e.message}`)),
  onFollow: (id) => { select(id); if (view.rig.mode === "orbit" || view.rig.mode === "broadcast") setMode("follow"); else view.rig.target = id; },
});

function setMode(mode, id = null) {
  view.rig.setMode(mode, id ?? view.selected);
  hud.setMode(mode);
}

function select(id) {
  view.selected = id;
  if (id === null) { hud.showCard(""); return; }
  const p = view.players.find((q) => q.id === id);
  const key = p && p.identityId ? p.identityId : id;  // an identified stream keys stats and roster by identity
  hud.showCard(statsCard(id, stream.roster.get(key), stream.stats.get(key), p));
}

function build(hello) {
  const court = hello.court || {};
  const world = buildVenue(court);
  stage.add(world);
  view.venue = world;
  view.avatars = new Avatars(stage, world, { impostors: quality.impostors });
  view.rig = new CameraRig(camera, renderer.domElement, court);
  view.xr = new XRViewer(renderer, scene, stage, court, [world.getObjectByName("stands"), world.getObjectByName("apron")]);
  view.xr.onend = () => { scene.background = new THREE.Color(0x14181f); };
  const xrScale = parseFloat(params.get("xr_scale") || "1");  // XR framebuffer scale (1 = the headset's own)
  if (Number.isFinite(xrScale) && xrScale > 0 && xrScale <= 2) renderer.xr.setFramebufferScaleFactor(xrScale);
  view.xr.supported().then((s) => hud.setXr(s));
  hud.setHello(hello);
  hud.setQuality(quality, gpu.name);
  setMode(params.get("mode") || "orbit", params.has("player") ? parseInt(params.get("player"), 10) : null);
}

function pick(ev) {
  const r = renderer.domElement.getBoundingClientRect(), v = new THREE.Vector3();
  let best = null, bestD = 40;
  for (const p of view.players) {
    v.copy(courtToThree([p.position[0], p.position[1], 1.0])).project(camera);
    if (v.z > 1) continue;
    const d = Math.hypot((v.x + 1) / 2 * r.width - (ev.clientX - r.left), (1 - v.y) / 2 * r.height - (ev.clientY - r.top));
    if (d < bestD) { bestD = d; best = p.id; }
  }
  select(best);
}

/** Screen position (CSS px) of each player's centre: for the tests' clicks. */
function screenOf(p) {
  const v = courtToThree([p.position[0], p.position[1], 1.0]).project(camera);
  return v.z > 1 ? null : [(v.x + 1) / 2 * window.innerWidth, (1 - v.y) / 2 * window.innerHeight];
}

function frame(t, xrFrame) {
  if (!view.avatars) { if (stream.hello) build(stream.hello); renderer.render(scene, camera); return; }
  const now = performance.now(), dt = (now - view.last) / 1000;
  view.last = now;
  if (stream.buffer.cleared !== view.cleared) { view.cleared = stream.buffer.cleared; view.avatars.reset(); }
  const s = stream.sampleNow();
  view.kind = s.kind; view.fresh = s.fresh;
  const bones = stream.hello.skeleton && stream.hello.skeleton.bones;
  view.players = view.avatars.update(s.players, stream.roster, bones && bones.length === 28 ? bones : undefined, view.selected);
  if (view.xr.session) view.xr.frame(xrFrame); else view.rig.update(view.players, dt);
  const table = stage.scale.x < 1;  // the AR tabletop: small labels for small players
  // label sizes in drawing-buffer pixels: at a reduced render scale the smallest label stays legible (twice
  // as tall on the page at scale 0.5), on a high-density screen it grows with the pixel ratio
  const pr = renderer.xr.isPresenting ? 1 : renderer.getPixelRatio(), k = Math.max(pr, 1);
  view.avatars.labels.setScale(camera, renderer.xr.isPresenting ? 1600 : window.innerHeight * pr, stage.scale.x,
    (table ? 8 : 22) * k, (table ? 26 : 64) * k);
  renderer.render(scene, camera);
  view.renders++;
  view.fpsWindow.push(now);
  while (view.fpsWindow.length && view.fpsWindow[0] < now - 1000) view.fpsWindow.shift();
  view.fps = view.fpsWindow.length;
  if (now - (view.hudAt || 0) > 250) {  // the HUD text four times a second
    view.hudAt = now;
    hud.update(stream, s.fresh, view.players, view.fps);
    if (view.selected !== null) select(view.selected);
  }
}

renderer.domElement.addEventListener("click", pick);
window.addEventListener("resize", () => {
  camera.aspect = window.innerWidth / window.innerHeight; camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});
renderer.setAnimationLoop(frame);
stream.connect();

window.courtside = {
  stream, view, renderer, software, quality, gpu: gpu.name,
  get ready() { return !!view.avatars && view.players.length > 0; },
  get players() { return view.players.map((p) => ({ ...p, screen: screenOf(p) })); },
  get camera() { return view.rig ? view.rig.describe() : null; },
  get freshness() { return view.fresh; },
  freshNow: () => freshness(stream.buffer, nowUs(), stream.isReplay),
  get statusText() { return document.getElementById("status").textContent; },
  get fps() { return view.fps; },
  get renders() { return view.renders; },
  get selected() { return view.selected; },
  get card() { return document.getElementById("card").hidden ? "" : document.getElementById("card").textContent; },
  get xr() { return view.xr; },
  get counts() { return { ...stream.counts, late: stream.buffer.late, kind: view.kind, buffered: stream.buffer.count }; },
  setMode, select,
  follow: (id) => { select(id); setMode("follow", id); document.getElementById("player").value = String(id); },
};

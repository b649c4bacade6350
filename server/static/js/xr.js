// WebXR: immersive-vr at full scale with teleport between seats and snap turning; immersive-ar with a
// tabletop court placed by hit-test. Input: controllers and hands alike through the session's select events
// (trigger or pinch) and the thumbstick (snap turn). No three.js addon: the session is handed to
// renderer.xr, the reference space is moved with XRReferenceSpace.getOffsetReferenceSpace.
import * as THREE from "../vendor/three.bundle.min.js";
import { courtToThree, standLayout } from "./scene.js";

export const SNAP_DEG = 30;
export const TABLE_SCALE = 1 / 40;  // a 28 m court becomes 0.7 m on the table

/** The seats (three.js position of the feet, and a yaw that faces the court centre). */
export function seats(court) {
  const s = standLayout(court), top = s.rows - 1;
  const face = (p) => Math.atan2(p[0], -p[1]);  // yaw turning three's -z towards the court centre
  const make = (p) => ({ position: courtToThree(p), yaw: face(p) });
  return {
    courtside: make([0, -(s.W / 2 + 1.2), 0]),
    behind_basket: make([-(s.L / 2 + 2.5), 2.5, 0]),  // off the hoop's post, which would hide the court
    top_of_stand: make([0, -(s.W / 2 + s.gap + s.rowDepth * (top + 0.5)), s.rowRise * (top + 1)]),
  };
}

export class XRViewer {
  /** renderer: THREE.WebGLRenderer; stage: the group holding the court, players and labels; venue: the stands etc. */
  constructor(renderer, scene, stage, court, hideInAr = []) {
    this.renderer = renderer; this.scene = scene; this.stage = stage; this.hideInAr = hideInAr;
    this.seats = seats(court); this.seatNames = Object.keys(this.seats);
    this.session = null; this.mode = null; this.base = null; this.hitSource = null;
    this.state = { mode: null, seat: null, yaw: 0, placed: false, placedAt: null, hits: 0, viewer: null,
      selects: 0, turns: 0, inputs: [] };
    this.reticle = new THREE.Mesh(new THREE.RingGeometry(0.04, 0.05, 32).rotateX(-Math.PI / 2),
      new THREE.MeshBasicMaterial({ color: 0xffd36a }));
    this.reticle.matrixAutoUpdate = false; this.reticle.visible = false;
    scene.add(this.reticle);
    this._stick = new Map();
    renderer.xr.enabled = true;
    const ray = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0), new THREE.Vector3(0, 0, -2)]);
    for (const i of [0, 1]) {  // a pointing ray on each controller (target-ray space: hands too)
      const c = renderer.xr.getController(i);
      c.add(new THREE.Line(ray, new THREE.LineBasicMaterial({ color: 0xffd36a })));
      scene.add(c);
    }
  }

  async supported() {
    if (!navigator.xr) return { vr: false, ar: false };
    const [vr, ar] = await Promise.all(["immersive-vr", "immersive-ar"].map((m) => navigator.xr.isSessionSupported(m).catch(() => false)));
    return { vr, ar };
  }

  async enter(mode) {
    if (!navigator.xr) throw new Error("WebXR is not available in this browser");
    if (this.session) await this.session.end();
    const opts = mode === "immersive-ar"
      ? { requiredFeatures: ["hit-test"], optionalFeatures: ["local-floor", "hand-tracking", "dom-overlay"],
        domOverlay: { root: document.getElementById("hud") } }
      : { optionalFeatures: ["local-floor", "hand-tracking"] };
    const session = await navigator.xr.requestSession(mode, opts);
    this.renderer.xr.setReferenceSpaceType("local-floor");
    await this.renderer.xr.setSession(session);
    this.session = session; this.mode = mode;
    this.base = this.renderer.xr.getReferenceSpace();
    this.state.mode = mode;
    session.addEventListener("select", (ev) => this._onSelect(ev));
    session.addEventListener("end", () => this._onEnd());
    if (mode === "immersive-ar") {
      const viewer = await session.requestReferenceSpace("viewer");
      this.hitSource = await session.requestHitTestSource({ space: viewer });
      this.stage.scale.setScalar(TABLE_SCALE); this.stage.visible = false; this.state.placed = false;
      for (const o of this.hideInAr) o.visible = false;
      this.scene.background = null;
    } else {
      this.teleport("courtside");
    }
    return session;
  }

  _onEnd() {
    this.session = null; this.mode = null; this.hitSource = null; this.reticle.visible = false;
    this.stage.scale.setScalar(1); this.stage.position.set(0, 0, 0); this.stage.visible = true;
    for (const o of this.hideInAr) o.visible = true;
    Object.assign(this.state, { mode: null, seat: null, placed: false });
    if (this.onend) this.onend();
  }

  /** Move the viewer to a seat (VR): the reference space's origin is offset so the feet stand on the seat. */
  teleport(name, yaw = null) {
    const seat = this.seats[name];
    if (!seat) throw new Error(`seat must be one of ${this.seatNames.join(", ")}, not '${name}'`);
    this.state.seat = name;
    this.state.yaw = yaw === null ? seat.yaw : yaw;
    this._applyOffset();
  }

  /** Turn the view by a fixed step about the seat (VR). */
  snapTurn(direction) {
    this.state.yaw += Math.sign(direction) * THREE.MathUtils.degToRad(SNAP_DEG);
    this.state.turns++;
    this._applyOffset();
  }

  _applyOffset() {
    if (!this.base || this.mode !== "immersive-vr") return;
    const seat = this.seats[this.state.seat];
    const pose = new THREE.Matrix4().compose(seat.position, new THREE.Quaternion().setFromAxisAngle(
      new THREE.Vector3(0, 1, 0), this.state.yaw), new THREE.Vector3(1, 1, 1)).invert();
    const p = new THREE.Vector3(), q = new THREE.Quaternion(), s = new THREE.Vector3();
    pose.decompose(p, q, s);
    const offset = this.base.getOffsetReferenceSpace(new XRRigidTransform(
      { x: p.x, y: p.y, z: p.z }, { x: q.x, y: q.y, z: q.z, w: q.w }));
    this.renderer.xr.setReferenceSpace(offset);
  }

  _onSelect(ev) {
    this.state.selects++;
    const src = ev.inputSource;
    this.state.lastInput = src ? (src.hand ? "hand" : src.targetRayMode) : "?";
    if (this.mode === "immersive-ar") { this.place(); return; }
    const i = (this.seatNames.indexOf(this.state.seat) + 1) % this.seatNames.length;
    this.teleport(this.seatNames[i]);  // trigger or pinch: the next seat
  }

  /** AR: put the court where the reticle is (the last hit-test result). */
  place() {
    if (!this.reticle.visible) return false;
    const p = new THREE.Vector3().setFromMatrixPosition(this.reticle.matrix);
    this.stage.position.copy(p); this.stage.visible = true;
    this.state.placed = true; this.state.placedAt = p.toArray();
    return true;
  }

  /** Per XR frame (from renderer.setAnimationLoop): hit test, thumbsticks, viewer pose for the HUD and tests. */
  frame(xrFrame) {
    if (!xrFrame || !this.session) return;
    const ref = this.renderer.xr.getReferenceSpace();
    const vp = xrFrame.getViewerPose(ref);
    if (vp) this.state.viewer = [vp.transform.position.x, vp.transform.position.y, vp.transform.position.z];
    if (this.hitSource) {
      const hits = xrFrame.getHitTestResults(this.hitSource);
      this.reticle.visible = hits.length > 0;
      if (hits.length) { this.state.hits++; this.reticle.matrix.fromArray(hits[0].getPose(ref).transform.matrix); }
    }
    this.state.inputs = [];
    for (const src of this.session.inputSources) {
      this.state.inputs.push(src.hand ? `hand:${src.handedness}` : `controller:${src.handedness}`);
      const axes = src.gamepad ? src.gamepad.axes : null;
      if (!axes || this.mode !== "immersive-vr") continue;
      const x = axes.length >= 4 ? axes[2] : axes[0] || 0, key = src.handedness, was = this._stick.get(key) || 0;
      const now = Math.abs(x) > 0.7 ? Math.sign(x) : Math.abs(x) < 0.3 ? 0 : was;
      if (now !== 0 && was === 0) this.snapTurn(-now);  // stick right = turn right (yaw about +y is to the left)
      this._stick.set(key, now);
    }
  }
}

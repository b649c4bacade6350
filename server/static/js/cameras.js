// Camera modes of the desktop view: orbit (mouse), broadcast (a fixed high side view), follow a player (behind
// him, along his heading), eye (a player's eye view). Positions are three.js coordinates (y up).
import * as THREE from "../vendor/three.bundle.min.js";
import { courtToThree } from "./scene.js";

export const MODES = ["orbit", "broadcast", "follow", "eye"];

export class CameraRig {
  constructor(camera, dom, court) {
    this.camera = camera; this.court = court; this.mode = "orbit"; this.target = null;
    this.controls = new THREE.OrbitControls(camera, dom);
    this.controls.enableDamping = true; this.controls.maxPolarAngle = Math.PI * 0.49;
    this.controls.target.set(0, 0, 0);
    camera.position.set(0, 14, 22);
    this._look = new THREE.Vector3();
  }

  /** Switch mode; follow and eye need a player id (the current one is kept when none is given). */
  setMode(mode, playerId = null) {
    if (!MODES.includes(mode)) throw new Error(`camera mode must be one of ${MODES.join(", ")}, not '${mode}'`);
    if (playerId !== null) this.target = playerId;
    this.mode = mode;
    this.controls.enabled = mode === "orbit";
    if (mode === "broadcast") this._broadcast();
    if (mode === "orbit") this.controls.update();
  }

  _broadcast() {
    const W = this.court.widthM || 15;
    this.camera.position.copy(courtToThree([0, -(W / 2 + 13), 11]));
    this.camera.lookAt(courtToThree([0, 0.5, 0]));
  }

  /** Per rendered frame: `players` is the avatars' state list (court metres). */
  update(players, dt) {
    if (this.mode === "orbit") { this.controls.update(); return; }
    if (this.mode === "broadcast") return;
    const p = players.find((q) => q.id === this.target) || players[0];
    if (!p) return;
    this.target = p.id;
    const h = p.headingRad || 0, dir = [Math.cos(h), Math.sin(h)];
    if (this.mode === "follow") {
      const want = courtToThree([p.position[0] - 5 * dir[0], p.position[1] - 5 * dir[1], 3.2]);
      const k = dt > 0 ? 1 - Math.exp(-dt * 4) : 1;
      this.camera.position.lerp(want, k);
      this._look.lerp(courtToThree([p.position[0], p.position[1], 1.1]), k);
      this.camera.lookAt(this._look);
    } else {
      const eye = p.head || [p.position[0], p.position[1], 1.7];
      this.camera.position.copy(courtToThree([eye[0] + 0.12 * dir[0], eye[1] + 0.12 * dir[1], eye[2]]));
      this.camera.lookAt(courtToThree([eye[0] + 10 * dir[0], eye[1] + 10 * dir[1], eye[2] - 0.6]));
    }
  }

  describe() {
    const t = this.mode === "orbit" ? this.controls.target : this._look;
    return { mode: this.mode, target: this.target, position: this.camera.position.toArray(), lookAt: t.toArray() };
  }
}

// Capsule avatars driven by the 15 joints: a cylinder per bone and a sphere per joint (instanced: four draw
// calls for every player, solid and faded), bone lengths from the roster's body profile, kit colours, a
// number label per player. The pose state decides what is drawn (see poseStyle) - never an invented pose.
import * as THREE from "../vendor/three.bundle.min.js";
import { PoseState, TrackStatus } from "./wire.js";
import { courtToThree } from "./scene.js";
import { ImpostorAvatars } from "./impostors.js";

// body-15 bones (Hello.skeleton.bones order) with a reference length (fraction of body height, adult
// proportions) and a radius (m, for build 1.0); used when the roster has no measured bone lengths.
const REFERENCE = { "2-0": [0.288, 0.13], "0-1": [0.11, 0.05], "0-3": [0.105, 0.06], "3-4": [0.172, 0.045],
  "4-5": [0.157, 0.038], "2-6": [0.055, 0.08], "6-7": [0.245, 0.07], "7-8": [0.246, 0.052], "0-9": [0.105, 0.06],
  "9-10": [0.172, 0.045], "10-11": [0.157, 0.038], "2-12": [0.055, 0.08], "12-13": [0.245, 0.07], "13-14": [0.246, 0.052] };
const DEFAULT_BONES = [2, 0, 0, 1, 0, 3, 3, 4, 4, 5, 2, 6, 6, 7, 7, 8, 0, 9, 9, 10, 10, 11, 2, 12, 12, 13, 13, 14];
const SKIN_BONES = new Set(["4-5", "10-11", "0-1", "7-8", "13-14"]), SHORTS_BONES = new Set(["2-6", "2-12", "6-7", "12-13"]);
const JOINT_R = [0.07, 0, 0.09, 0.06, 0.05, 0.045, 0.075, 0.06, 0.05, 0.06, 0.05, 0.045, 0.075, 0.06, 0.05];
const MAX_INSTANCES = 64 * 16;

/** What to draw for a player: {draw: "pose" | "last" | "capsule", faded, label}. */
export function poseStyle(state, hasJoints, hasLastGood, status = TrackStatus.CONFIRMED) {
  const lost = status === TrackStatus.LOST;
  if (hasJoints && state !== PoseState.NOT_ESTIMATED) {
    const label = { [PoseState.POINTS_ONLY]: "points only", [PoseState.IMAGES_ONLY]: "images only",
      [PoseState.IMPLAUSIBLE]: "implausible" }[state] || (lost ? "lost" : "");
    return { draw: "pose", faded: state === PoseState.IMPLAUSIBLE || lost, label };
  }
  return { draw: hasLastGood ? "last" : "capsule", faded: true, label: "no pose" };
}

/** Bone lengths (m) for a roster profile, in `bones` order: measured where known, else reference x height. */
export function boneLengths(profile, bones = DEFAULT_BONES) {
  const h = profile && profile.heightM > 0.5 ? profile.heightM : 1.8, measured = (profile && profile.boneLengthM) || [];
  const out = [];
  for (let b = 0; 2 * b + 1 < bones.length; b++) {
    const m = measured[b], ref = REFERENCE[`${bones[2 * b]}-${bones[2 * b + 1]}`];
    out.push(Number.isFinite(m) && m > 0.02 ? m : (ref ? ref[0] : 0.2) * h);
  }
  return out;
}

/** Rebuild a pose with the profile's bone lengths: directions from the joints, lengths from the body, root at
 * mid-hip, then lifted or lowered so the lower ankle stays where the measured one was. */
export function retarget(joints, bones, lengths) {
  const out = new Float32Array(joints), done = new Set([bones[0]]);
  for (let b = 0; 2 * b + 1 < bones.length; b++) {
    const p = bones[2 * b], c = bones[2 * b + 1];
    if (!done.has(p)) continue;
    const d = [0, 1, 2].map((a) => joints[3 * c + a] - joints[3 * p + a]), n = Math.hypot(...d);
    if (n < 1e-6) continue;
    for (let a = 0; a < 3; a++) out[3 * c + a] = out[3 * p + a] + (d[a] / n) * lengths[b];
    done.add(c);
  }
  const low = (j) => Math.min(j[26], j[44]), dz = low(joints) - low(out);
  for (let j = 0; j < 15; j++) out[3 * j + 2] += dz;
  return out;
}

const hex = (rgb, fallback) => (rgb ? rgb : fallback);

/** A matcap texture: a white sphere lit from the upper left (the instance colour tints it). */
function litSphere() {
  const c = document.createElement("canvas");
  c.width = c.height = 64;
  const g = c.getContext("2d"), grad = g.createRadialGradient(22, 20, 2, 32, 32, 34);
  grad.addColorStop(0, "#ffffff"); grad.addColorStop(0.5, "#d0d0d0"); grad.addColorStop(1, "#4a4a4a");
  g.fillStyle = grad; g.fillRect(0, 0, 64, 64);
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
}

const CELLS = 8, CELL = 128;  // label atlas: 8 x 8 cells of 128 px, one per player on screen

/** Every player's number label in one draw: a point sprite per player reading its cell of a canvas atlas. */
class Labels {
  constructor(parent) {
    this.canvas = document.createElement("canvas");
    this.canvas.width = this.canvas.height = CELLS * CELL;
    this.texture = new THREE.CanvasTexture(this.canvas);
    this.slots = new Map(); this.texts = new Map(); this.free = [...Array(CELLS * CELLS).keys()];
    this.geometry = new THREE.BufferGeometry();
    this.pos = new Float32Array(3 * CELLS * CELLS); this.cell = new Float32Array(CELLS * CELLS);
    this.geometry.setAttribute("position", new THREE.BufferAttribute(this.pos, 3).setUsage(THREE.DynamicDrawUsage));
    this.geometry.setAttribute("cell", new THREE.BufferAttribute(this.cell, 1).setUsage(THREE.DynamicDrawUsage));
    this.material = new THREE.ShaderMaterial({
      uniforms: { atlas: { value: this.texture }, scale: { value: 300 }, minPx: { value: 22 }, maxPx: { value: 64 } },
      transparent: true, depthTest: false,
      vertexShader: `attribute float cell; varying float vCell; uniform float scale, minPx, maxPx;
        void main() { vCell = cell; vec4 mv = modelViewMatrix * vec4(position, 1.0);
          gl_Position = projectionMatrix * mv; gl_PointSize = clamp(scale / max(-mv.z, 0.05), minPx, maxPx); }`,
      fragmentShader: `uniform sampler2D atlas; varying float vCell;
        void main() { vec2 c = vec2(mod(vCell, ${CELLS}.0), floor(vCell / ${CELLS}.0));
          vec4 t = texture2D(atlas, vec2((c.x + gl_PointCoord.x) / ${CELLS}.0, 1.0 - (c.y + gl_PointCoord.y) / ${CELLS}.0));
          if (t.a < 0.05) discard; gl_FragColor = t; }`,
    });
    this.points = new THREE.Points(this.geometry, this.material);
    this.points.frustumCulled = false; this.points.renderOrder = 10;
    parent.add(this.points);
    this.count = 0;
  }

  /** Label size on screen: `metres` tall at the label's distance for this camera and viewport height. */
  setScale(camera, heightPx, metres = 1.0, minPx = 22, maxPx = 64) {
    const f = camera.isPerspectiveCamera ? heightPx / (2 * Math.tan(THREE.MathUtils.degToRad(camera.fov) / 2)) : 300;
    const u = this.material.uniforms;
    u.scale.value = metres * f; u.minPx.value = minPx; u.maxPx.value = maxPx;
  }

  _draw(slot, number, colour, note) {
    const g = this.canvas.getContext("2d"), x = (slot % CELLS) * CELL, y = Math.floor(slot / CELLS) * CELL;
    g.clearRect(x, y, CELL, CELL);
    g.fillStyle = "rgba(10,12,16,0.78)"; g.beginPath(); g.roundRect(x + 24, y + 20, 80, 46, 10); g.fill();
    g.fillStyle = "#" + colour.toString(16).padStart(6, "0"); g.fillRect(x + 24, y + 60, 80, 6);
    g.fillStyle = "#fff"; g.font = "bold 34px system-ui, sans-serif"; g.textAlign = "center";
    g.fillText(String(number), x + 64, y + 55);
    if (note) {
      g.font = "bold 19px system-ui, sans-serif"; g.fillStyle = "rgba(10,12,16,0.78)";
      g.fillRect(x + 4, y + 72, 120, 26); g.fillStyle = "#ffd36a"; g.fillText(note, x + 64, y + 92);
    }
    this.texture.needsUpdate = true;
  }

  begin() { this.count = 0; this.seen = new Set(); }

  put(id, number, colour, note, p) {
    let slot = this.slots.get(id);
    if (slot === undefined) {
      if (!this.free.length) return;
      slot = this.free.shift(); this.slots.set(id, slot);
    }
    this.seen.add(id);
    const text = `${number}|${colour}|${note}`;
    if (this.texts.get(id) !== text) { this.texts.set(id, text); this._draw(slot, number, colour, note); }
    this.pos.set([p.x, p.y, p.z], 3 * this.count);
    this.cell[this.count++] = slot;
  }

  end() {
    for (const [id, slot] of this.slots) {
      if (!this.seen.has(id)) { this.slots.delete(id); this.texts.delete(id); this.free.push(slot); }
    }
    this.geometry.setDrawRange(0, this.count);
    this.geometry.attributes.position.needsUpdate = true; this.geometry.attributes.cell.needsUpdate = true;
  }
}

/** The mesh sink of Avatars ("quality"): a cylinder per bone and a sphere per joint, instanced (four draws). */
class MeshAvatars {
  constructor(parent) {
    const cyl = new THREE.CylinderGeometry(1, 1, 1, 6, 1, true), sph = new THREE.SphereGeometry(1, 6, 4);
    // matcap shading: one texture lookup per pixel, lit-looking, and light on a software renderer
    const matcap = litSphere();
    const solid = new THREE.MeshMatcapMaterial({ matcap });
    const faded = new THREE.MeshMatcapMaterial({ matcap, transparent: true, opacity: 0.32, depthWrite: false });
    this.meshes = {};
    for (const [k, geo, mat] of [["cylS", cyl, solid], ["sphS", sph, solid], ["cylF", cyl, faded], ["sphF", sph, faded]]) {
      const m = new THREE.InstancedMesh(geo, mat, MAX_INSTANCES);
      m.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
      m.setColorAt(0, new THREE.Color());
      m.frustumCulled = false; m.count = 0;
      parent.add(m); this.meshes[k] = m;
    }
    this._m = new THREE.Matrix4(); this._q = new THREE.Quaternion(); this._v = new THREE.Vector3();
    this._p = new THREE.Vector3(); this._s = new THREE.Vector3(); this._c = new THREE.Color();
    this._up = new THREE.Vector3(0, 1, 0);
  }

  begin() { for (const m of Object.values(this.meshes)) m.count = 0; }

  _put(kind, faded, pos, quat, scale, rgb) {
    const m = this.meshes[kind + (faded ? "F" : "S")];
    if (m.count >= MAX_INSTANCES) return;
    this._m.compose(pos, quat, scale);
    m.setMatrixAt(m.count, this._m);
    m.setColorAt(m.count, this._c.setHex(rgb));
    m.count++;
  }

  bone(a, b, r, rgb, faded) {
    const d = this._v.set(b[0] - a[0], b[1] - a[1], b[2] - a[2]), len = d.length();
    if (len < 1e-4) return;
    this._q.setFromUnitVectors(this._up, d.divideScalar(len));
    this._p.set((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2);
    this._put("cyl", faded, this._p, this._q, this._s.set(r, len, r), rgb);
  }

  ball(p, r, rgb, faded) {
    this._q.identity();
    this._put("sph", faded, this._p.set(p[0], p[1], p[2]), this._q, this._s.set(r, r, r), rgb);
  }

  end() {
    for (const m of Object.values(this.meshes)) {
      m.instanceMatrix.needsUpdate = true;
      if (m.instanceColor) m.instanceColor.needsUpdate = true;
    }
  }
}

export class Avatars {
  /** `impostors`: draw the players as shaded capsule quads (the "performance" quality) instead of meshes. */
  constructor(scene, world, { impostors = false } = {}) {
    this.scene = scene; this.world = world;
    this.sink = impostors ? new ImpostorAvatars(world) : new MeshAvatars(world);
    this.meshes = this.sink.meshes;
    this.labels = new Labels(scene); this.lastGood = new Map(); this.state = [];
    this.ring = new THREE.Mesh(new THREE.RingGeometry(0.45, 0.55, 32), new THREE.MeshBasicMaterial({ color: 0xffd36a, side: THREE.DoubleSide }));
    this.ring.visible = false; world.add(this.ring);
  }

  _bone(a, b, r, rgb, faded) { this.sink.bone(a, b, r, rgb, faded); }

  _ball(p, r, rgb, faded) { this.sink.ball(p, r, rgb, faded); }

  _skeleton(j, bones, prof, faded) {
    const build = prof && prof.build > 0.5 ? prof.build : 1, h = prof && prof.heightM > 0.5 ? prof.heightM / 1.8 : 1;
    const kit = hex(prof && prof.kitRgb, 0x8a8f98), shorts = hex(prof && prof.shortsRgb, kit);
    const skin = hex(prof && prof.skinRgb, 0xc8a07a), shoe = hex(prof && prof.shoeRgb, 0xeeeeee);
    const P = (i) => [j[3 * i], j[3 * i + 1], j[3 * i + 2]];
    for (let b = 0; 2 * b + 1 < bones.length; b++) {
      const key = `${bones[2 * b]}-${bones[2 * b + 1]}`, ref = REFERENCE[key] || [0, 0.05];
      const rgb = SKIN_BONES.has(key) ? skin : SHORTS_BONES.has(key) ? shorts : kit;
      if (key !== "0-1") this._bone(P(bones[2 * b]), P(bones[2 * b + 1]), ref[1] * build * h, rgb, faded);
    }
    for (let i = 0; i < 15; i++) {
      if (i === 1) continue;
      const rgb = i === 8 || i === 14 ? shoe : i === 5 || i === 11 ? skin : i >= 6 && i !== 9 && i !== 10 ? shorts : kit;
      this._ball(P(i), JOINT_R[i] * build * h, rgb, faded);
    }
    const neck = P(0), nose = P(1), head = [0, 1, 2].map((a) => neck[a] + 0.6 * (nose[a] - neck[a]) + (a === 2 ? 0.05 : 0));
    this._ball(head, 0.115 * h, skin, faded);
    return head;
  }

  _capsule(p, prof, faded) {
    const height = prof && prof.heightM > 0.5 ? prof.heightM : 1.8, kit = hex(prof && prof.kitRgb, 0x8a8f98);
    this._bone([p[0], p[1], 0.25], [p[0], p[1], height - 0.25], 0.22, kit, faded);
    this._ball([p[0], p[1], 0.25], 0.22, kit, faded);
    this._ball([p[0], p[1], height - 0.25], 0.22, kit, faded);
    return [p[0], p[1], height - 0.1];
  }

  /** Forget the last good poses (after a Seek: they belong to another moment of the game). */
  reset() { this.lastGood.clear(); }

  /** Draw every sampled player (Map id -> state) with the roster (Map id -> PlayerProfile). */
  update(players, roster, bones = DEFAULT_BONES, selected = null) {
    this.sink.begin();
    const seen = new Set(), state = [];
    this.labels.begin();
    for (const [id, s] of players) {
      if (s.status === TrackStatus.LEFT) continue;
      seen.add(id);
      const prof = roster.get(id), style = poseStyle(s.poseState, !!s.joints, this.lastGood.has(id), s.status);
      let head;
      if (style.draw === "pose") {
        const j = retarget(s.joints, bones, boneLengths(prof, bones));
        if (s.poseState !== PoseState.IMPLAUSIBLE) this.lastGood.set(id, j.map((v, i) => v - s.position[i % 3]));
        head = this._skeleton(j, bones, prof, style.faded);
      } else if (style.draw === "last") {
        const rel = this.lastGood.get(id), j = rel.map((v, i) => v + s.position[i % 3]);
        head = this._skeleton(j, bones, prof, true);
      } else {
        head = this._capsule(s.position, prof, true);
      }
      this.labels.put(id, prof ? prof.number || 0 : id, hex(prof && prof.kitRgb, 0x8a8f98), style.label,
        courtToThree([head[0], head[1], head[2] + 0.45]));
      state.push({ id, number: prof ? prof.number || 0 : null, team: prof ? prof.team || 0 : null, draw: style.draw,
        faded: style.faded, label: style.label, poseState: s.poseState || 0, position: s.position.slice(), head,
        headingRad: s.headingRad });
    }
    this.labels.end();
    this.sink.end();
    const sel = selected !== null && state.find((p) => p.id === selected);
    this.ring.visible = !!sel;
    if (sel) this.ring.position.set(sel.position[0], sel.position[1], 0.01);
    this.state = state;
    return state;
  }
}

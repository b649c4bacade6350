// The avatars of the "performance" quality: every bone, joint and head of every player as a capsule drawn on
// one camera-facing quad (two triangles), shaded as a round body in the fragment shader, all of them in one
// buffer and one draw call (one more for the faded ones). A software renderer (SwiftShader) pays per triangle
// and per instance, so this draws 22 players with about 1,200 triangles instead of 16,000 in 600 instances.
import * as THREE from "../vendor/three.bundle.min.js";

const VERTEX = `attribute vec3 aB; attribute vec4 aRc; attribute vec2 corner;
varying vec2 vUv; varying float vHalf; varying vec3 vColor; varying vec3 vLight;
const vec3 LIGHT = vec3(-0.42, 0.62, 0.66);
void main() {
  vec3 a = (modelViewMatrix * vec4(position, 1.0)).xyz, b = (modelViewMatrix * vec4(aB, 1.0)).xyz;
  float r = aRc.x * length(modelViewMatrix[0].xyz);
  vec3 mid = 0.5 * (a + b), view = normalize(-mid), d = b - a, dp = d - dot(d, view) * view;
  float len = length(dp);
  vec3 ax = len > 1e-4 * r ? dp / len : normalize(cross(view, vec3(0.0, 1.0, 0.0)) + vec3(1e-4, 0.0, 0.0));
  vec3 side = normalize(cross(view, ax));
  float hl = 0.5 * len;
  vec3 p = mid + ax * corner.x * (hl + r) + side * corner.y * r + view * r;
  vUv = vec2(corner.x * (hl + r) / r, corner.y); vHalf = hl / r;
  vLight = vec3(dot(LIGHT, ax), dot(LIGHT, side), dot(LIGHT, view));
  float c = aRc.y;
  float hi = floor((c + 0.5) / 65536.0), lo = c - 65536.0 * hi, mi = floor((lo + 0.5) / 256.0);
  vColor = vec3(hi, mi, lo - 256.0 * mi) / 255.0;
  gl_Position = projectionMatrix * vec4(p, 1.0);
}`;

const FRAGMENT = `uniform float opacity; varying vec2 vUv; varying float vHalf; varying vec3 vColor; varying vec3 vLight;
void main() {
  float x = max(abs(vUv.x) - vHalf, 0.0) * sign(vUv.x), d2 = x * x + vUv.y * vUv.y;
  if (d2 > 1.0) discard;
  vec3 n = vec3(x, vUv.y, sqrt(1.0 - d2));
  float diff = max(dot(n, normalize(vLight)), 0.0);
  gl_FragColor = vec4(vColor * (0.32 + 0.78 * diff), opacity);
}`;

/** Capsules (segment a-b, radius r, colour 0xRRGGBB) in one geometry, refilled every frame. */
class CapsuleBatch {
  constructor(max, faded) {
    this.max = max; this.count = 0;
    const g = new THREE.BufferGeometry(), corner = new Float32Array(8 * max), index = new Uint32Array(6 * max);
    for (let i = 0; i < max; i++) {
      corner.set([-1, -1, 1, -1, 1, 1, -1, 1], 8 * i);
      index.set([0, 1, 2, 0, 2, 3].map((k) => 4 * i + k), 6 * i);
    }
    this.a = new Float32Array(12 * max); this.b = new Float32Array(12 * max); this.rc = new Float32Array(16 * max);
    g.setAttribute("position", new THREE.BufferAttribute(this.a, 3).setUsage(THREE.DynamicDrawUsage));
    g.setAttribute("aB", new THREE.BufferAttribute(this.b, 3).setUsage(THREE.DynamicDrawUsage));
    g.setAttribute("aRc", new THREE.BufferAttribute(this.rc, 4).setUsage(THREE.DynamicDrawUsage));
    g.setAttribute("corner", new THREE.BufferAttribute(corner, 2));
    g.setIndex(new THREE.BufferAttribute(index, 1));
    this.geometry = g;
    this.mesh = new THREE.Mesh(g, new THREE.ShaderMaterial({
      vertexShader: VERTEX, fragmentShader: FRAGMENT, uniforms: { opacity: { value: faded ? 0.32 : 1.0 } },
      transparent: faded, depthWrite: !faded }));
    this.mesh.frustumCulled = false;
  }

  add(ax, ay, az, bx, by, bz, r, rgb) {
    if (this.count >= this.max) return;
    const i = this.count++;
    for (let k = 0; k < 4; k++) {
      const o = 12 * i + 3 * k, q = 16 * i + 4 * k;
      this.a[o] = ax; this.a[o + 1] = ay; this.a[o + 2] = az;
      this.b[o] = bx; this.b[o + 1] = by; this.b[o + 2] = bz;
      this.rc[q] = r; this.rc[q + 1] = rgb;
    }
  }

  end() {
    const g = this.geometry;
    g.setDrawRange(0, 6 * this.count);
    for (const name of ["position", "aB", "aRc"]) {
      const at = g.getAttribute(name);
      at.clearUpdateRanges(); at.addUpdateRange(0, at.itemSize * 4 * this.count); at.needsUpdate = true;
    }
  }
}

/** The impostor sink of Avatars: bone(a, b, r, rgb, faded), ball(p, r, rgb, faded), begin(), end(). */
export class ImpostorAvatars {
  constructor(parent, max = 64 * 32) {
    this.solid = new CapsuleBatch(max, false); this.faded = new CapsuleBatch(max, true);
    this.meshes = { capsules: this.solid.mesh, capsulesFaded: this.faded.mesh };
    parent.add(this.solid.mesh, this.faded.mesh);
  }

  begin() { this.solid.count = 0; this.faded.count = 0; }

  bone(a, b, r, rgb, faded) { (faded ? this.faded : this.solid).add(a[0], a[1], a[2], b[0], b[1], b[2], r, rgb); }

  ball(p, r, rgb, faded) { (faded ? this.faded : this.solid).add(p[0], p[1], p[2], p[0], p[1], p[2], r, rgb); }

  end() { this.solid.end(); this.faded.end(); }
}

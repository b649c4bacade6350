// The venue: floor, painted lines (Hello.court), hoops, a simple stand on each long side, lights.
// Everything is built in the court frame (x along, y across, z up, metres) inside `world`, a group turned
// so that court z is three.js's (and WebXR's) y: three = (x, z, -y).
import * as THREE from "../vendor/three.bundle.min.js";

export const courtToThree = (p) => new THREE.Vector3(p[0], p[2], -p[1]);

/** The stand geometry the seats and the cameras use: rows rise away from the court on both long sides. */
export function standLayout(court) {
  const L = court.lengthM || 28, W = court.widthM || 15;
  return { L, W, gap: 2.0, rows: 10, rowDepth: 0.9, rowRise: 0.45 };
}

function linesMesh(court) {
  // each polyline segment as a thin floor quad (5 cm wide): WebGL lines are one pixel wide everywhere
  const pos = [], half = 0.025, z = 0.004;
  for (const line of court.lines || []) {
    const xy = line.xyMm || [];
    for (let i = 0; i + 3 < xy.length; i += 2) {
      const ax = xy[i] / 1000, ay = xy[i + 1] / 1000, bx = xy[i + 2] / 1000, by = xy[i + 3] / 1000;
      const dx = bx - ax, dy = by - ay, n = Math.hypot(dx, dy) || 1, ox = (-dy / n) * half, oy = (dx / n) * half;
      pos.push(ax + ox, ay + oy, z, bx + ox, by + oy, z, bx - ox, by - oy, z,
        ax + ox, ay + oy, z, bx - ox, by - oy, z, ax - ox, ay - oy, z);
    }
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.Float32BufferAttribute(pos, 3));
  const m = new THREE.MeshBasicMaterial({ color: 0xf4f1ea, side: THREE.DoubleSide });
  const mesh = new THREE.Mesh(g, m);
  mesh.name = "lines";
  return mesh;
}

function hoops(court) {
  const group = new THREE.Group(), h = court.hoopsMm || [];
  const metal = new THREE.MeshLambertMaterial({ color: 0xe0592a }), board = new THREE.MeshLambertMaterial(
    { color: 0xffffff, transparent: true, opacity: 0.7 }), pole = new THREE.MeshLambertMaterial({ color: 0x333a44 });
  for (let i = 0; i + 3 < h.length; i += 4) {
    const x = h[i] / 1000, y = h[i + 1] / 1000, z = h[i + 2] / 1000, r = h[i + 3] / 1000, out = Math.sign(x) || 1;
    const ring = new THREE.Mesh(new THREE.TorusGeometry(r, 0.012, 6, 24), metal);
    ring.position.set(x, y, z);
    const bb = new THREE.Mesh(new THREE.BoxGeometry(0.03, 1.8, 1.05), board);
    bb.position.set(x + out * (r + 0.15), y, z + 0.45);
    const post = new THREE.Mesh(new THREE.BoxGeometry(0.15, 0.15, z + 0.5), pole);
    post.position.set(x + out * (r + 1.4), y, (z + 0.5) / 2);
    const arm = new THREE.Mesh(new THREE.BoxGeometry(1.3, 0.1, 0.1), pole);
    arm.position.set(x + out * (r + 0.8), y, z + 0.4);
    group.add(ring, bb, post, arm);
  }
  return group;
}

/** A quad (4 corners in order) as two triangles wound so that their front faces the direction `out`. */
function pushQuad(pos, col, q, out, rgb) {
  const u = [0, 1, 2].map((k) => q[1][k] - q[0][k]), v = [0, 1, 2].map((k) => q[2][k] - q[0][k]);
  const n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
  const c = n[0] * out[0] + n[1] * out[1] + n[2] * out[2] < 0 ? [q[0], q[3], q[2], q[1]] : q;
  for (const i of [0, 1, 2, 0, 2, 3]) { pos.push(...c[i]); col.push(rgb.r, rgb.g, rgb.b); }
}

function stands(court) {
  // both stands as one stepped solid: only the faces that show (treads, risers, ends, back), so a software
  // renderer fills each pixel of them about once
  const s = standLayout(court), X = (s.L + 6) / 2, pos = [], col = [], c = new THREE.Color();
  for (const side of [-1, 1]) {
    const y0 = side * (s.W / 2 + s.gap), y = (r) => y0 + side * s.rowDepth * r, h = (r) => s.rowRise * (r + 1);
    for (let r = 0; r < s.rows; r++) {
      const tone = c.setHex(0x39404d).multiplyScalar(0.8 + 0.04 * r).clone(), dark = tone.clone().multiplyScalar(0.85);
      const lo = r ? h(r - 1) : 0;
      pushQuad(pos, col, [[-X, y(r), h(r)], [X, y(r), h(r)], [X, y(r + 1), h(r)], [-X, y(r + 1), h(r)]], [0, 0, 1], tone);
      pushQuad(pos, col, [[-X, y(r), lo], [X, y(r), lo], [X, y(r), h(r)], [-X, y(r), h(r)]], [0, -side, 0], dark);
      for (const e of [-1, 1]) {
        pushQuad(pos, col, [[e * X, y(r), 0], [e * X, y(r + 1), 0], [e * X, y(r + 1), h(r)], [e * X, y(r), h(r)]], [e, 0, 0], dark);
      }
    }
    const top = h(s.rows - 1), back = y(s.rows);
    pushQuad(pos, col, [[-X, back, 0], [X, back, 0], [X, back, top], [-X, back, top]], [0, side, 0], c.setHex(0x2b3039));
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.Float32BufferAttribute(pos, 3));
  g.setAttribute("color", new THREE.Float32BufferAttribute(col, 3));
  return new THREE.Mesh(g, new THREE.MeshBasicMaterial({ vertexColors: true }));
}

/** The venue in court coordinates, and the lights. */
export function buildVenue(court) {
  const world = new THREE.Group();
  world.rotation.x = -Math.PI / 2;  // court z up -> three y up
  const L = court.lengthM || 28, W = court.widthM || 15;
  const apron = new THREE.Mesh(new THREE.PlaneGeometry(L + 8, W + 6), new THREE.MeshBasicMaterial({ color: 0x5a3e2b }));
  const floor = new THREE.Mesh(new THREE.PlaneGeometry(L, W), new THREE.MeshBasicMaterial({ color: 0xb98556 }));
  floor.position.z = 0.002;
  floor.name = "floor"; apron.name = "apron";
  const seating = stands(court);
  seating.name = "stands";
  world.add(apron, floor, linesMesh(court), hoops(court), seating);
  return world;
}

export function addLights(scene) {
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(-6, 20, 8);
  scene.add(sun);
}

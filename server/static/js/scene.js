// The venue: floor, painted lines (Hello.court), hoops, a simple stand on each long side, lights; few draw
// calls (a software renderer pays for each).
// Everything is built in the court frame (x along, y across, z up, metres) inside `world`, a group turned
// so that court z is three.js's (and WebXR's) y: three = (x, z, -y).
import * as THREE from "../vendor/three.bundle.min.js";

export const courtToThree = (p) => new THREE.Vector3(p[0], p[2], -p[1]);

/** The stand geometry the seats and the cameras use: rows rise away from the court on both long sides. */
export function standLayout(court) {
  const L = court.lengthM || 28, W = court.widthM || 15;
  return { L, W, gap: 2.0, rows: 10, rowDepth: 0.9, rowRise: 0.45 };
}

/** The floor and its painted lines (each polyline segment a 5 cm wide quad) in one vertex-coloured mesh, and
 * the lines' centres once more as one-pixel GL lines (child "lines"), so that a line thinner than a pixel
 * far away, or at a reduced render scale, stays unbroken. */
function floorMesh(court, L, W) {
  const pos = [], col = [], centre = [], half = 0.025, z = 0.012, up = [0, 0, 1];
  const wood = new THREE.Color(0xb98556), paint = new THREE.Color(0xf4f1ea);
  pushQuad(pos, col, [[-L / 2, -W / 2, 0.004], [L / 2, -W / 2, 0.004], [L / 2, W / 2, 0.004], [-L / 2, W / 2, 0.004]], up, wood);
  for (const line of court.lines || []) {
    const xy = line.xyMm || [];
    for (let i = 0; i + 3 < xy.length; i += 2) {
      const ax = xy[i] / 1000, ay = xy[i + 1] / 1000, bx = xy[i + 2] / 1000, by = xy[i + 3] / 1000;
      const dx = bx - ax, dy = by - ay, n = Math.hypot(dx, dy) || 1, ox = (-dy / n) * half, oy = (dx / n) * half;
      pushQuad(pos, col, [[ax + ox, ay + oy, z], [bx + ox, by + oy, z], [bx - ox, by - oy, z], [ax - ox, ay - oy, z]], up, paint);
      centre.push(ax, ay, z, bx, by, z);
    }
  }
  const mesh = new THREE.Mesh(colouredGeometry(pos, col), new THREE.MeshBasicMaterial({ vertexColors: true }));
  mesh.name = "floor";
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.Float32BufferAttribute(centre, 3));
  // drawn right after the floor without a depth test (a line's depth is not a triangle's: it would break up
  // against the floor); everything else is drawn after them and covers them where it stands in front
  const lines = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: 0xf4f1ea, depthTest: false, depthWrite: false }));
  lines.name = "lines";
  mesh.renderOrder = -2; lines.renderOrder = -1;
  mesh.add(lines);
  return mesh;
}

function colouredGeometry(pos, col, normals = null) {
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.Float32BufferAttribute(pos, 3));
  g.setAttribute("color", new THREE.Float32BufferAttribute(col, 3));
  if (normals) g.setAttribute("normal", new THREE.Float32BufferAttribute(normals, 3));
  return g;
}

/** Geometries (each moved to its place) merged into one vertex-coloured geometry. */
function merged(parts) {
  const pos = [], nor = [], col = [], c = new THREE.Color();
  for (const [geo, x, y, z, hex] of parts) {
    const g = geo.toNonIndexed().translate(x, y, z), p = g.getAttribute("position").array;
    c.setHex(hex);
    pos.push(...p); nor.push(...g.getAttribute("normal").array);
    for (let i = 0; i < p.length; i += 3) col.push(c.r, c.g, c.b);
  }
  return colouredGeometry(pos, col, nor);
}

function hoops(court) {
  // both hoops in two draws: rings, posts and arms (opaque), backboards (see-through)
  const h = court.hoopsMm || [], solid = [], boards = [];
  for (let i = 0; i + 3 < h.length; i += 4) {
    const x = h[i] / 1000, y = h[i + 1] / 1000, z = h[i + 2] / 1000, r = h[i + 3] / 1000, out = Math.sign(x) || 1;
    solid.push([new THREE.TorusGeometry(r, 0.012, 6, 24), x, y, z, 0xe0592a],
      [new THREE.BoxGeometry(0.15, 0.15, z + 0.5), x + out * (r + 1.4), y, (z + 0.5) / 2, 0x333a44],
      [new THREE.BoxGeometry(1.3, 0.1, 0.1), x + out * (r + 0.8), y, z + 0.4, 0x333a44]);
    boards.push([new THREE.BoxGeometry(0.03, 1.8, 1.05), x + out * (r + 0.15), y, z + 0.45, 0xffffff]);
  }
  const group = new THREE.Group();
  if (!solid.length) return group;
  group.add(new THREE.Mesh(merged(solid), new THREE.MeshLambertMaterial({ vertexColors: true })),
    new THREE.Mesh(merged(boards), new THREE.MeshLambertMaterial({ vertexColors: true, transparent: true, opacity: 0.7 })));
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
  return new THREE.Mesh(colouredGeometry(pos, col), new THREE.MeshBasicMaterial({ vertexColors: true }));
}

/** The surround of the court, 4 m beyond each end and 3 m beyond each side, with the court cut out (no pixel
 * drawn twice under the floor). */
function apronGeometry(L, W) {
  const pos = [], col = [], c = new THREE.Color(0x5a3e2b), X = L / 2 + 4, Y = W / 2 + 3, x = L / 2, y = W / 2;
  for (const [x0, y0, x1, y1] of [[-X, -Y, X, -y], [-X, y, X, Y], [-X, -y, -x, y], [x, -y, X, y]]) {
    pushQuad(pos, col, [[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], [0, 0, 1], c);
  }
  return colouredGeometry(pos, col);
}

/** The venue in court coordinates, and the lights. */
export function buildVenue(court) {
  const world = new THREE.Group();
  world.rotation.x = -Math.PI / 2;  // court z up -> three y up
  const L = court.lengthM || 28, W = court.widthM || 15;
  const apron = new THREE.Mesh(apronGeometry(L, W), new THREE.MeshBasicMaterial({ vertexColors: true }));
  apron.name = "apron"; apron.renderOrder = -3;
  const seating = stands(court);
  seating.name = "stands";
  world.add(apron, floorMesh(court, L, W), hoops(court), seating);
  return world;
}

export function addLights(scene) {
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(-6, 20, 8);
  scene.add(sun);
}

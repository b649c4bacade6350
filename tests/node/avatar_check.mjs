// The avatar rules of the 3D viewer (server/static/js/avatars.js) without a browser:
//   node tests/node/avatar_check.mjs   -> prints "ok N" or throws
// what each pose state draws, bone lengths from the roster profile, and the retargeted pose keeping
// the joints' directions with the profile's lengths.
import assert from "node:assert/strict";
import { boneLengths, poseStyle, retarget } from "../../server/static/js/avatars.js";
import { PoseState, TrackStatus } from "../../server/static/js/wire.js";
import { qualitySettings } from "../../server/static/js/quality.js";

let checks = 0;
const eq = (a, b, what) => { assert.deepEqual(a, b, what); checks++; };
eq(poseStyle(PoseState.UNSPECIFIED, true, false), { draw: "pose", faded: false, label: "" }, "v1/v2 joints = estimated");
eq(poseStyle(PoseState.ESTIMATED, true, true), { draw: "pose", faded: false, label: "" }, "estimated");
eq(poseStyle(PoseState.POINTS_ONLY, true, false), { draw: "pose", faded: false, label: "points only" }, "points only");
eq(poseStyle(PoseState.IMAGES_ONLY, true, false), { draw: "pose", faded: false, label: "images only" }, "images only");
eq(poseStyle(PoseState.IMPLAUSIBLE, true, true), { draw: "pose", faded: true, label: "implausible" }, "implausible: faded");
eq(poseStyle(PoseState.NOT_ESTIMATED, false, true), { draw: "last", faded: true, label: "no pose" }, "last good, faded");
eq(poseStyle(PoseState.NOT_ESTIMATED, false, false), { draw: "capsule", faded: true, label: "no pose" }, "capsule");
eq(poseStyle(PoseState.UNSPECIFIED, false, false), { draw: "capsule", faded: true, label: "no pose" }, "no joints");
eq(poseStyle(PoseState.ESTIMATED, true, true, TrackStatus.LOST), { draw: "pose", faded: true, label: "lost" }, "lost track");

const bones = [2, 0, 0, 1, 0, 3, 3, 4, 4, 5, 2, 6, 6, 7, 7, 8, 0, 9, 9, 10, 10, 11, 2, 12, 12, 13, 13, 14];
const tall = boneLengths({ heightM: 2.0 }, bones), short = boneLengths({ heightM: 1.6 }, bones);
assert.ok(Math.abs(tall[0] / short[0] - 2.0 / 1.6) < 1e-9); checks++;
const measured = boneLengths({ heightM: 1.9, boneLengthM: [0.5, NaN, ...Array(12).fill(0.3)] }, bones);
assert.equal(measured[0], 0.5); assert.ok(Math.abs(measured[1] - 0.11 * 1.9) < 1e-9); checks += 2;  // NaN: reference

// a pose whose bones are all 1 m long, straight: retargeted to the profile, directions kept, ankle on the floor
const j = new Float32Array(45);
const place = (i, x, y, z) => { j[3 * i] = x; j[3 * i + 1] = y; j[3 * i + 2] = z; };
place(2, 0, 0, 2); place(0, 0, 0, 3); place(1, 1, 0, 3); place(3, 0, 1, 3); place(4, 0, 2, 3); place(5, 0, 3, 3);
place(9, 0, -1, 3); place(10, 0, -2, 3); place(11, 0, -3, 3); place(6, 0, 1, 2); place(7, 0, 1, 1); place(8, 0, 1, 0);
place(12, 0, -1, 2); place(13, 0, -1, 1); place(14, 0, -1, 0);
const L = boneLengths({ heightM: 1.8 }, bones), r = retarget(j, bones, L);
for (let b = 0; b < 14; b++) {
  const p = bones[2 * b], c = bones[2 * b + 1];
  const d = [0, 1, 2].map((a) => r[3 * c + a] - r[3 * p + a]), e = [0, 1, 2].map((a) => j[3 * c + a] - j[3 * p + a]);
  assert.ok(Math.abs(Math.hypot(...d) - L[b]) < 1e-5, `bone ${b} length`);
  const cos = d.reduce((s, v, a) => s + v * e[a], 0) / (Math.hypot(...d) * Math.hypot(...e));
  assert.ok(cos > 1 - 1e-6, `bone ${b} direction`); checks += 2;
}
assert.ok(Math.abs(Math.min(r[26], r[44]) - 0) < 1e-5, "lower ankle stays on the floor"); checks++;

// the quality setting: performance by default on software WebGL, quality on a GPU, the URL wins
const q = (query, software, dpr = 1) => qualitySettings(new URLSearchParams(query), software, dpr);
eq(q("", true), { name: "performance", chosen: false, software: true, antialias: false, pixelRatio: 0.5, impostors: true }, "software GL");
eq(q("", false, 3), { name: "quality", chosen: false, software: false, antialias: true, pixelRatio: 2, impostors: false }, "GPU, dpr capped");
eq(q("quality=quality", true).impostors, false, "asked for quality on software GL");
eq(q("quality=performance&scale=0.75&aa=1", false), { name: "performance", chosen: true, software: false, antialias: true,
  pixelRatio: 0.75, impostors: true }, "URL scale and aa");
eq(q("quality=ultra&scale=9", true), q("", true), "unknown quality and out-of-range scale: the defaults");
console.log(`ok ${checks}`);

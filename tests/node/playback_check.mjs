// The browser viewer's playback model (server/static/js/playback.js) against the cases of the C# client's
// unity_client/Tests/Core/JitterBufferTests.cs (same inputs, same expected numbers).
//   node tests/node/playback_check.mjs   -> prints "ok N" or throws
import assert from "node:assert/strict";
import { ClockOffset, JitterBuffer, SampleKind, freshness } from "../../server/static/js/playback.js";
import { freshnessText, gameClockText } from "../../server/static/js/hud.js";

const T0 = 1765500000000000;
let checks = 0;
const near = (a, b, tol, what) => {
  const xs = Array.isArray(a) || ArrayBuffer.isView(a) ? Array.from(a) : [a], ys = Array.isArray(b) ? b : [b];
  xs.forEach((x, i) => assert.ok(Math.abs(x - ys[i]) <= tol, `${what}: ${xs} vs ${ys}`));
  checks++;
};
function frame(id, t, x, vx, joints = true, lag = 30000) {
  const s = { id: 5, position: [x, 0.9, 2], velocity: [vx, 0, 0], headingRad: 0, joints: null, poseState: 0 };
  if (joints) { s.joints = new Float32Array(45); for (let j = 0; j < 15; j++) [0.01, 0.05, -0.02].forEach((d, a) => { s.joints[3 * j + a] = s.position[a] + d * j; }); }
  return { frameId: id, captureUs: t, sendUs: t + lag, players: new Map([[5, s]]) };
}
const joint = (s, j) => Array.from(s.joints.slice(3 * j, 3 * j + 3));

{ // interpolates between two frames
  const jb = new JitterBuffer();
  jb.add(frame(1, T0, 0, 4)); jb.add(frame(2, T0 + 100000, 0.4, 4));
  let o = jb.sample(T0 + 25000);
  assert.equal(o.kind, SampleKind.INTERPOLATED);
  near(o.players.get(5).position, [0.1, 0.9, 2], 1e-5, "position at 25 %");
  near(joint(o.players.get(5), 7), [0.17, 1.25, 1.86], 1e-5, "joint 7 at 25 %");
  o = jb.sample(T0 + 100000);
  assert.equal(o.kind, SampleKind.EXACT);
  near(o.players.get(5).position, [0.4, 0.9, 2], 1e-6, "on frame 2");
}
{ // Hermite with velocities, clamped bend, linear without velocities
  const jb = new JitterBuffer({ maxCurveDeviationM: 0.2 });
  jb.add(frame(1, T0, 0, 0)); jb.add(frame(2, T0 + 100000, 0.3, 6));
  let s = jb.sample(T0 + 50000).players.get(5);
  near(s.position[0], 0.075, 1e-5, "Hermite midpoint");
  near(s.joints[21], 0.145, 1e-5, "joints move with the curve");
  const jbc = new JitterBuffer();
  jbc.add(frame(1, T0, 0, 0)); jbc.add(frame(2, T0 + 100000, 0.3, 6));
  near(jbc.sample(T0 + 50000).players.get(5).position[0], 0.11, 1e-5, "bend clamped to 4 cm");
  const a = frame(1, T0, 0, 0), b = frame(2, T0 + 100000, 0.3, 6);
  a.players.get(5).velocity = null; b.players.get(5).velocity = null;
  const jb2 = new JitterBuffer(); jb2.add(a); jb2.add(b);
  s = jb2.sample(T0 + 50000).players.get(5);
  near(s.position[0], 0.15, 1e-5, "linear without velocities");
}
{ // extrapolates over one missing frame, then holds
  const jb = new JitterBuffer({ maxExtrapolationUs: 150000 });
  jb.add(frame(1, T0, 0, 5)); jb.add(frame(2, T0 + 100000, 0.5, 5));
  let o = jb.sample(T0 + 180000);
  assert.equal(o.kind, SampleKind.EXTRAPOLATED);
  near(o.players.get(5).position, [0.9, 0.9, 2], 1e-5, "x = 0.5 + 5 * 0.08");
  near(joint(o.players.get(5), 3), [0.93, 1.05, 1.94], 1e-5, "joints carried along");
  o = jb.sample(T0 + 400000);
  assert.equal(o.kind, SampleKind.HELD);
  near(o.players.get(5).position[0], 1.25, 1e-5, "held at 0.5 + 5 * 0.15");
  jb.add(frame(4, T0 + 300000, 1.5, 5));
  o = jb.sample(T0 + 200000);
  assert.equal(o.kind, SampleKind.INTERPOLATED);
  near(o.players.get(5).position[0], 1.0, 1e-5, "across the gap");
}
{ // out of order, duplicates, bounded
  const jb = new JitterBuffer({ capacity: 4 });
  assert.ok(jb.add(frame(2, T0 + 100000, 0.4, 4)));
  assert.ok(jb.add(frame(1, T0, 0, 4)));
  assert.ok(!jb.add(frame(1, T0, 0, 4)));
  assert.equal(jb.duplicates, 1); assert.equal(jb.frames[0].captureUs, T0);
  for (let i = 3; i < 8; i++) jb.add(frame(i, T0 + (i - 1) * 100000, 0.4 * (i - 1), 4));
  assert.equal(jb.count, 4); assert.equal(jb.frames[0].captureUs, T0 + 300000);
  checks += 5;
}
{ // players coming and going
  const jb = new JitterBuffer(), a = frame(1, T0, 0, 1), b = frame(2, T0 + 100000, 0.1, 1);
  a.players.set(9, { id: 9, position: [3, 0.9, 0], velocity: [0, 0, 2], headingRad: 0, joints: null });
  b.players.set(8, { id: 8, position: [-3, 0.9, 0], velocity: null, headingRad: 0, joints: null });
  jb.add(a); jb.add(b);
  let o = jb.sample(T0 + 50000);
  near(o.players.get(9).position, [3, 0.9, 0.1], 1e-5, "leaving player moved 50 ms");
  assert.ok(!o.players.has(8));
  o = jb.sample(T0 + 100000);
  assert.ok(o.players.has(8));
}
{ // clock offset
  const off = 5000000, c = new ClockOffset(8);
  c.addRoundTrip(1000000, 0, 1000000 + off + 40000, 1000000 + 60000);
  c.addRoundTrip(2000000, 0, 2000000 + off + 3000, 2000000 + 6000);
  c.addRoundTrip(3000000, 0, 3000000 + off + 90000, 3000000 + 100000);
  near(c.offsetUs, off, 1, "offset from the 6 ms round trip"); assert.equal(c.bestRoundTripUs, 6000);
  const c4 = new ClockOffset();
  c4.addRoundTrip(1000, 1000 + off + 3000, 1000 + off + 5000, 1000 + 8000);
  near(c4.offsetUs, off, 1, "NTP offset"); assert.equal(c4.bestRoundTripUs, 6000);
  const c1 = new ClockOffset();
  c1.addOneWay(10000000 + off, 10000000 + 7000); c1.addOneWay(10100000 + off, 10100000 + 2000);
  near(c1.offsetUs, off - 2000, 1, "one-way bound");
}
{ // playback delay on the server clock; discontinuity clears; freshness on live and replay clocks
  const jb = new JitterBuffer({ delayUs: 150000 }), off = -3000000;
  jb.clock.addRoundTrip(50000000, 0, 50000000 + off + 1000, 50000000 + 2000);
  jb.add(frame(1, T0, 0, 1, true, 30000)); jb.add(frame(2, T0 + 100000, 0.1, 1, true, 35000));
  assert.equal(jb.lagUs, 30000);
  const client = T0 + 30000 + 150000 - off;
  near(jb.playbackTimeUs(client), T0, 1, "playback time");
  const f = freshness(jb, T0 + 100000 + 80000 - off, false);  // 80 ms after the newest capture, server time
  near(f.ageMs, 80, 0.01, "live freshness"); assert.equal(f.replayClock, false);
  const r = freshness(jb, T0 + 100000 + 80000 - off, true);   // replay: since the newest frame was sent
  near(r.ageMs, 45, 0.01, "replay freshness"); near(r.clockUs, T0 + 150000, 1, "replay clock = server now - lag");
  jb.add(frame(3, T0 - 600000000, 0, 0, true, 600030000));
  assert.equal(jb.count, 1); assert.equal(jb.cleared, 1);
}
{ // the status line: live age; replay clock and position; a stalled replay says so
  const hello = { isReplay: true, startTimeUs: T0, endTimeUs: T0 + 60e6 };
  assert.equal(freshnessText({ replayClock: false, ageMs: 42.4 }, {}), "live · newest frame 42 ms old");
  assert.equal(freshnessText({ replayClock: true, ageMs: 30, playbackUs: T0 + 12.3e6, newestUs: T0 + 12.5e6 }, hello),
    "replay 00:12.3 / 01:00.0 · newest frame sent 30 ms ago");
  assert.equal(freshnessText({ replayClock: true, ageMs: 2500, playbackUs: T0 + 20e6, newestUs: T0 + 12.5e6 }, hello),
    "replay 00:12.5 / 01:00.0 · no new frame for 2.5 s (paused?)");
  assert.equal(freshnessText({ replayClock: true, ageMs: 10, playbackUs: T0 + 1e6, newestUs: T0 + 2e6 }, { startTimeUs: T0 }),
    "recorded clock 00:01.0 · newest frame sent 10 ms ago");
  checks += 4;
}
{ // the game clock (v5): advances on capture time while running, capped; counts down or up; stopped, final
  const q = { period: 2, periods: 4, periodLengthS: 600, elapsedS: 100, running: true, countsDown: true, sport: "basketball" };
  assert.equal(gameClockText({ clock: q, atUs: T0 }, T0 + 2.5e6), "Q2 08:17");
  assert.equal(gameClockText({ clock: { ...q, running: false }, atUs: T0 }, T0 + 9e6), "Q2 08:20 stopped");
  assert.equal(gameClockText({ clock: { ...q, elapsedS: 599 }, atUs: T0 }, T0 + 9e6), "Q2 00:00");
  assert.equal(gameClockText({ clock: { ...q, period: 4, elapsedS: 600, running: false, ended: true }, atUs: T0 }, T0),
    "Q4 00:00 final");
  const h = { period: 2, periods: 2, periodLengthS: 2700, elapsedS: 12, offsetS: 2700, running: true, sport: "football" };
  assert.equal(gameClockText({ clock: h, atUs: T0 }, T0), "H2 45:12");
  assert.equal(gameClockText({ clock: { ...q, period: 5 }, atUs: T0 }, T0), "OT1 08:20");
  assert.equal(gameClockText(null, T0), "");
  checks += 7;
}
console.log(`ok ${checks}`);

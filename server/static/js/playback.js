// The playback model of the Unity client (unity_client/Runtime/Core: ClockOffset.cs, JitterBuffer.cs) in
// JavaScript: a fixed-delay jitter buffer with Hermite interpolation and bounded extrapolation, and the
// Ping/Pong clock offset. Times are microseconds (Numbers); positions metres in the court frame.
import { PoseState } from "./wire.js";

/** server clock - client clock (µs), NTP style from Ping/Pong; the shortest round trip of the last `window` wins. */
export class ClockOffset {
  constructor(window = 16) {
    this.window = window; this.samples = []; this.oneWayBest = -Infinity; this.oneWayCount = 0;
  }
  get hasEstimate() { return this.samples.length > 0 || this.oneWayCount > 0; }
  get hasRoundTrip() { return this.samples.length > 0; }
  /** A Pong: client send t0, server receive, server send (Envelope.send_time_us), client receive t1. */
  addRoundTrip(clientSend, serverRecv, serverSend, clientRecv) {
    const hold = serverSend - serverRecv;
    let offset, rtt;
    if (serverRecv <= 0 || hold < 0) {
      rtt = clientRecv - clientSend; offset = serverSend - (clientSend + clientRecv) / 2;
    } else {
      rtt = clientRecv - clientSend - hold; offset = ((serverRecv - clientSend) + (serverSend - clientRecv)) / 2;
    }
    if (!(rtt >= 0)) return false;
    this.samples.push({ offset, rtt });
    if (this.samples.length > this.window) this.samples.shift();
    return true;
  }
  /** A message the server sent at `serverSend` arrived at client time `clientRecv`. */
  addOneWay(serverSend, clientRecv) {
    if (serverSend <= 0) return;
    this.oneWayBest = Math.max(this.oneWayBest, serverSend - clientRecv);
    this.oneWayCount++;
  }
  get offsetUs() {
    if (!this.samples.length) return this.oneWayCount ? this.oneWayBest : 0;
    let best = this.samples[0];
    for (const s of this.samples) if (s.rtt < best.rtt) best = s;
    return best.offset;
  }
  get bestRoundTripUs() { return this.samples.length ? Math.min(...this.samples.map((s) => s.rtt)) : -1; }
  toServer(clientUs) { return clientUs + this.offsetUs; }
  reset() { this.samples = []; this.oneWayBest = -Infinity; this.oneWayCount = 0; }
}

export const SampleKind = { EMPTY: "empty", INTERPOLATED: "interpolated", EXTRAPOLATED: "extrapolated",
  HELD: "held", EXACT: "exact" };

/** A decoded wire Frame (Envelope.frame) to {captureUs, sendUs, frameId, players: Map(id -> state)}. */
export function frameFromWire(env, unitUm = 1000) {
  const k = unitUm * 1e-6, players = new Map();
  for (const p of (env.frame || env.snapshot?.frame || {}).players || []) {
    const pos = p.positionMm || [0, 0, 0], position = [pos[0] * k, pos[1] * k, pos[2] * k];
    const v = p.velocityMmS;
    let joints = null;
    if (p.jointsMm && p.jointsMm.length === 45) {
      joints = new Float32Array(45);
      for (let i = 0; i < 45; i++) joints[i] = p.jointsMm[i] * k + position[i % 3];
    }
    const c = p.jointConfidence;
    players.set(p.playerId || 0, {
      id: p.playerId || 0, status: p.status || 0, position, headingRad: (p.yawMrad || 0) / 1000,
      velocity: v && v.length === 3 ? [v[0] * k, v[1] * k, v[2] * k] : null, joints,
      confidence: c && c.length ? Array.from(c, (x) => x / 255) : null,
      poseState: p.poseState || (joints ? PoseState.UNSPECIFIED : PoseState.NOT_ESTIMATED),
      size: p.sizeMm ? p.sizeMm.map((x) => x * k) : null, score: p.score || 0,
      identityId: p.identityId || 0,  // schema v4: the player identity (0 = not identified)
    });
  }
  const frame = env.frame || env.snapshot?.frame || {};
  return { captureUs: env.captureTimeUs || 0, sendUs: env.sendTimeUs || 0, frameId: frame.frameId || 0, players };
}

function clone(s) {
  return { ...s, position: s.position.slice(), velocity: s.velocity && s.velocity.slice(),
    joints: s.joints && s.joints.slice() };
}

export function extrapolate(s, dtS) {
  const o = clone(s);
  if (!s.velocity) return o;
  const d = s.velocity.map((v) => v * dtS);
  for (let a = 0; a < 3; a++) o.position[a] += d[a];
  if (o.joints) for (let i = 0; i < 45; i++) o.joints[i] += d[i % 3];
  return o;
}

export function lerpAngle(a, b, u) {
  let d = (b - a) % (2 * Math.PI);
  if (d > Math.PI) d -= 2 * Math.PI; else if (d < -Math.PI) d += 2 * Math.PI;
  return a + d * u;
}

/** Two states of one player at fraction u of an interval of h seconds (JitterBuffer.Interpolate). */
export function interpolate(a, b, u, h, maxDev) {
  const line = a.position.map((x, i) => x + (b.position[i] - x) * u);
  let pos = line, velocity;
  if (a.velocity && b.velocity) {
    const u2 = u * u, u3 = u2 * u;
    const dev = line.map((l, i) => a.position[i] * (2 * u3 - 3 * u2 + 1) + a.velocity[i] * h * (u3 - 2 * u2 + u)
      + b.position[i] * (-2 * u3 + 3 * u2) + b.velocity[i] * h * (u3 - u2) - l);
    const m = Math.hypot(...dev);
    const f = m > maxDev ? maxDev / m : 1;
    pos = line.map((l, i) => l + dev[i] * f);
    velocity = a.velocity.map((x, i) => x + (b.velocity[i] - x) * u);
  } else {
    velocity = h > 0 ? b.position.map((x, i) => (x - a.position[i]) / h) : [0, 0, 0];
  }
  const near = u < 0.5 ? a : b;
  const o = { ...near, position: pos, velocity, headingRad: lerpAngle(a.headingRad, b.headingRad, u), joints: null };
  const shift = pos.map((x, i) => x - line[i]);
  if (a.joints && b.joints) {
    o.joints = new Float32Array(45);
    for (let i = 0; i < 45; i++) o.joints[i] = a.joints[i] + (b.joints[i] - a.joints[i]) * u + shift[i % 3];
    o.poseState = near.poseState;
  } else if (a.joints || b.joints) {  // pose in one frame only: the nearer one's, moved with the centre
    const src = (u < 0.5 && a.joints) || !b.joints ? a : b;
    o.joints = new Float32Array(45);
    for (let i = 0; i < 45; i++) o.joints[i] = src.joints[i] + pos[i % 3] - src.position[i % 3];
    o.poseState = src.poseState;
  }
  return o;
}

/** Plays the stream `delayUs` behind its newest capture time (see JitterBuffer.cs for the model). */
export class JitterBuffer {
  constructor({ delayUs = 200000, maxExtrapolationUs = 150000, capacity = 32, maxCurveDeviationM = 0.04,
    discontinuityUs = 2000000 } = {}, clock = new ClockOffset()) {
    Object.assign(this, { delayUs, maxExtrapolationUs, capacity, maxCurveDeviationM, discontinuityUs, clock });
    this.frames = []; this.lags = []; this.lastSampleUs = -Infinity;
    this.accepted = 0; this.duplicates = 0; this.late = 0; this.cleared = 0;
  }
  get count() { return this.frames.length; }
  get newestCaptureUs() { return this.frames.length ? this.frames[this.frames.length - 1].captureUs : null; }
  /** The server's own latency, min(send - capture) over recent frames (huge and constant for a replay). */
  get lagUs() { return this.lags.length ? Math.min(...this.lags) : 0; }
  playbackTimeUs(clientNowUs) { return clientNowUs + this.clock.offsetUs - this.lagUs - this.delayUs; }
  clear() { this.frames = []; this.lags = []; this.lastSampleUs = -Infinity; this.cleared++; }
  resetTiming() { this.lags = []; this.lastSampleUs = -Infinity; }

  add(frame, clientRecvUs = 0) {
    if (frame.sendUs > 0) {
      const lag = frame.sendUs - frame.captureUs;
      if (this.lags.length && Math.abs(lag - this.lagUs) > this.discontinuityUs) this.clear();
      this.lags.push(lag);
      if (this.lags.length > 64) this.lags.shift();
      if (clientRecvUs > 0) this.clock.addOneWay(frame.sendUs, clientRecvUs);
    }
    if (frame.captureUs < this.lastSampleUs) this.late++;
    let i = this.frames.length;
    while (i > 0 && this.frames[i - 1].captureUs > frame.captureUs) i--;
    if (i > 0 && this.frames[i - 1].captureUs === frame.captureUs) { this.duplicates++; return false; }
    this.frames.splice(i, 0, frame);
    this.accepted++;
    while (this.frames.length > this.capacity) this.frames.shift();
    return true;
  }

  trim(playUs) { while (this.frames.length > 2 && this.frames[1].captureUs <= playUs) this.frames.shift(); }

  /** Every player at capture time playUs: {kind, players: Map(id -> state)}. */
  sample(playUs) {
    const out = new Map(), f = this.frames, n = f.length;
    if (playUs > this.lastSampleUs) this.lastSampleUs = playUs;
    if (!n) return { kind: SampleKind.EMPTY, players: out };
    const copy = (fr) => { for (const [k, s] of fr.players) out.set(k, clone(s)); };
    if (playUs <= f[0].captureUs) { copy(f[0]); return { kind: SampleKind.EXACT, players: out }; }
    const last = f[n - 1];
    if (playUs >= last.captureUs) {
      const dt = playUs - last.captureUs;
      if (dt === 0) { copy(last); return { kind: SampleKind.EXACT, players: out }; }
      const held = dt > this.maxExtrapolationUs, use = held ? this.maxExtrapolationUs : dt;
      for (const [k, s] of last.players) out.set(k, extrapolate(s, use * 1e-6));
      return { kind: held ? SampleKind.HELD : SampleKind.EXTRAPOLATED, players: out };
    }
    let hi = 1;
    while (f[hi].captureUs < playUs) hi++;
    const a = f[hi - 1], b = f[hi];
    if (b.captureUs === playUs) { copy(b); return { kind: SampleKind.EXACT, players: out }; }
    const h = (b.captureUs - a.captureUs) * 1e-6, u = (playUs - a.captureUs) / (b.captureUs - a.captureUs);
    for (const [k, sa] of a.players) {
      const sb = b.players.get(k);
      if (sb) out.set(k, interpolate(sa, sb, u, h, this.maxCurveDeviationM));
      else out.set(k, extrapolate(sa, Math.min(playUs - a.captureUs, this.maxExtrapolationUs) * 1e-6));
    }
    return { kind: SampleKind.INTERPOLATED, players: out };
  }
}

/** A stream whose capture clock runs this far (µs) from the server clock is not on the wall clock. */
export const OFF_WALL_CLOCK_US = 5_000_000;

/**
 * The freshness indicator: how old the newest frame is, on the server clock (Ping/Pong offset).
 * Live stream (capture times on the wall clock): server now - newest capture time, the sensor-to-viewer age.
 * Replay, or a stream whose capture times are not wall-clock times (perception over a recorded sequence,
 * slower than real time): server now - the newest frame's send time (how long the view has had nothing
 * newer), and `clockUs`, the capture time the stream's clock reads (server now - lag), shown as its position.
 */
export function freshness(buffer, clientNowUs, isReplay) {
  const newest = buffer.newestCaptureUs;
  if (newest === null || !buffer.clock.hasEstimate) return null;
  const serverNow = buffer.clock.toServer(clientNowUs), lag = buffer.lagUs;
  const replayClock = isReplay || Math.abs(lag) > OFF_WALL_CLOCK_US;
  const sent = buffer.frames[buffer.frames.length - 1].sendUs || newest + lag;
  return { ageMs: ((replayClock ? serverNow - sent : serverNow - newest)) / 1000,
    clockUs: replayClock ? serverNow - lag : serverNow, newestUs: newest, replayClock,
    playbackUs: buffer.playbackTimeUs(clientNowUs) };
}

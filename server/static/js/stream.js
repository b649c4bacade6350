// The stream connection of the 3D viewer: WebSocket, decoding, Ping/Pong clock, jitter buffer, roster, stats,
// Seek. Everything the page draws comes from a StreamState; nothing here touches the DOM or three.js.
import { decode, envelope } from "./wire.js";
import { JitterBuffer, frameFromWire, freshness } from "./playback.js";

/** The page's clock in µs (performance.timeOrigin + now: monotonic within the page). */
export const nowUs = () => (performance.timeOrigin + performance.now()) * 1000;

export class StreamState {
  /**
   * @param {string} url WebSocket URL (with ?token= when the stream is private)
   * @param {{delayUs?: number, seekToken?: string, onError?: (text: string) => void}} options
   */
  constructor(url, { delayUs = 200000, seekToken = "", onError = () => {} } = {}) {
    this.url = url; this.seekToken = seekToken; this.onError = onError;
    this.buffer = new JitterBuffer({ delayUs });
    this.hello = null; this.roster = new Map(); this.stats = new Map(); this.events = []; this.game = null;
    this.counts = { messages: 0, frames: 0, malformed: 0, unknown: 0, pongs: 0, errors: 0 };
    this.connected = false; this.lastError = ""; this.sequence = 0; this.nonce = 0; this.pings = new Map();
    this.ws = null; this.closed = false; this.pingTimer = null;
  }

  connect() {
    const ws = new WebSocket(this.url);
    ws.binaryType = "arraybuffer";
    this.ws = ws;
    ws.onopen = () => { this.connected = true; this.startPings(); };
    ws.onmessage = (ev) => this.onMessage(ev.data, nowUs());
    ws.onclose = (ev) => {
      this.connected = false; clearInterval(this.pingTimer);
      this.lastError = ev.code === 1000 ? "" : `closed (${ev.code}${ev.reason ? ": " + ev.reason : ""})`;
      if (!this.closed) setTimeout(() => this.connect(), 1000);
    };
  }

  close() { this.closed = true; clearInterval(this.pingTimer); if (this.ws) this.ws.close(1000); }

  send(payload, body) {
    if (!this.ws || this.ws.readyState !== 1) return false;
    this.ws.send(envelope(payload, body, ++this.sequence, Math.round(nowUs())));
    return true;
  }

  /** Ping five times quickly (a good offset within a second), then every 2 s. */
  startPings() {
    let n = 0;
    const ping = () => {
      const t = Math.round(nowUs()), nonce = ++this.nonce;
      this.pings.set(nonce, t);
      this.send("ping", { clientTimeUs: t, nonce });
      if (++n === 5) { clearInterval(this.pingTimer); this.pingTimer = setInterval(ping, 2000); }
    };
    ping();
    this.pingTimer = setInterval(ping, 200);
  }

  onMessage(data, recvUs) {
    let env;
    try {
      env = decode(data);
    } catch (err) {
      this.counts.malformed++; this.onError(`stream: a message could not be decoded (${err.message})`);
      return;
    }
    this.counts.messages++;
    const handler = this[`on_${env.payload}`];
    if (handler) handler.call(this, env, recvUs); else this.counts.unknown++;
  }

  on_hello(env) {
    this.hello = env.hello;
    this.roster = new Map((env.hello.roster || []).map((p) => [p.playerId || 0, p]));
    this.buffer.clear();
  }

  on_snapshot(env, recvUs) {
    for (const p of env.snapshot.roster || []) this.roster.set(p.playerId || 0, p);
    if (env.snapshot.stats) this.on_stats({ stats: env.snapshot.stats, captureTimeUs: env.captureTimeUs });
    if (env.snapshot.frame && env.captureTimeUs) {
      // a Snapshot starts the stream afresh (on connect, after a Seek): frames from before it, even a near
      // one still on its way, belong to the old position
      this.buffer.clear();
      this.buffer.add(frameFromWire(env, this.unitUm), 0);
    }
  }

  on_frame(env, recvUs) {
    this.counts.frames++;
    this.buffer.add(frameFromWire(env, this.unitUm), recvUs);
  }

  on_stats(env) {
    for (const p of env.stats.players || []) this.stats.set(p.playerId || 0, p);
    if (env.stats.clock) this.game = { clock: env.stats.clock, atUs: env.captureTimeUs || 0 };  // v5 game clock
  }
  on_roster(env) { for (const p of env.roster.players || []) this.roster.set(p.playerId || 0, p); }
  on_event(env) { this.events.push(env.event); if (this.events.length > 20) this.events.shift(); }

  on_error(env) {
    this.counts.errors++;
    const e = env.error;
    this.lastError = `server: ${e.message || "error"}${e.field ? ` (${e.field})` : ""}`;
    this.onError(this.lastError);
  }

  on_pong(env, recvUs) {
    const p = env.pong, sent = this.pings.get(p.nonce || 0);
    if (sent === undefined) return;
    this.pings.delete(p.nonce || 0);
    this.counts.pongs++;
    this.buffer.clock.addRoundTrip(sent, p.serverReceiveTimeUs || 0, env.sendTimeUs || 0, recvUs);
  }

  get unitUm() { return (this.hello && this.hello.positionUnitUm) || 1000; }
  get isReplay() { return !!(this.hello && this.hello.isReplay); }

  /** What to draw now: {kind, players, playUs, fresh}. */
  sampleNow() {
    const t = nowUs(), playUs = this.buffer.playbackTimeUs(t), s = this.buffer.sample(playUs);
    this.buffer.trim(playUs - this.buffer.maxExtrapolationUs);
    return { ...s, playUs, fresh: freshness(this.buffer, t, this.isReplay) };
  }

  /** Replay control: {timeUs?, relativeUs?, speed?, pause?, resume?}. */
  seek(cmd) {
    const ok = this.send("seek", { ...cmd, token: this.seekToken });
    if (ok && (cmd.pause || cmd.resume || cmd.speed)) this.buffer.resetTiming();
    return ok;
  }
}

// The Courtside wire (proto/courtside.proto) for the browser and Node: a table of the schema and a
// protobuf reader/writer driven by it. No dependency; the table is checked against the .proto by
// tests/node/test_viewer_js.py (wire_check.mjs loads the .proto with protobufjs and compares every field).
//
// Decoded messages are plain objects with camelCase field names (as protobufjs names them); 64-bit
// integers become Numbers (exact up to 2^53: microsecond times until the year 2255). Unknown fields are
// skipped; a wrong wire type or a truncated buffer throws WireError naming the field.

// [number, name, type, repeated]; type: a scalar name below or a message name in MESSAGES; "map:<value>"
// for map<string, value>. Packed repeated scalars are read packed or unpacked (as the spec requires).
const MESSAGES = {
  Envelope: [[1, "schemaVersion", "uint32"], [2, "sequence", "uint64"], [3, "captureTimeUs", "int64"],
    [4, "sendTimeUs", "int64"], [10, "hello", "Hello"], [11, "snapshot", "Snapshot"], [12, "frame", "Frame"],
    [13, "stats", "Stats"], [14, "event", "Event"], [15, "error", "Error"], [16, "pong", "Pong"],
    [17, "roster", "Roster"], [20, "subscribe", "Subscribe"], [21, "ping", "Ping"], [22, "seek", "Seek"]],
  Hello: [[1, "serverVersion", "string"], [2, "schemaVersion", "uint32"], [3, "gameId", "string"],
    [4, "court", "Court"], [5, "rig", "RigSummary"], [6, "skeleton", "Skeleton"],
    [7, "roster", "PlayerProfile", true], [8, "rateHz", "float"], [9, "isReplay", "bool"],
    [10, "startTimeUs", "int64"], [11, "endTimeUs", "int64"], [12, "positionUnitUm", "uint32"],
    [13, "channels", "enum", true]],
  Court: [[1, "name", "string"], [2, "lengthM", "float"], [3, "widthM", "float"], [4, "lines", "Polyline", true],
    [5, "hoopsMm", "sint32", true]],
  Polyline: [[1, "xyMm", "sint32", true]],
  RigSummary: [[1, "name", "string"], [2, "lidars", "SensorPose", true], [3, "cameras", "SensorPose", true]],
  SensorPose: [[1, "id", "string"], [2, "model", "string"], [3, "positionMm", "sint32", true],
    [4, "imageWidth", "uint32"], [5, "imageHeight", "uint32"], [6, "rotation", "float", true]],
  Skeleton: [[1, "jointNames", "string", true], [2, "bones", "uint32", true], [3, "name", "string"]],
  PlayerProfile: [[1, "playerId", "uint32"], [2, "team", "uint32"], [3, "number", "uint32"], [4, "name", "string"],
    [5, "heightM", "float"], [6, "build", "float"], [7, "skinRgb", "uint32"], [8, "hairRgb", "uint32"],
    [9, "shoeRgb", "uint32"], [10, "kitRgb", "uint32"], [11, "shortsRgb", "uint32"],
    [12, "boneLengthM", "float", true], [13, "profileConfidence", "float"], [14, "profileFrames", "uint32"]],
  Roster: [[1, "players", "PlayerProfile", true]],
  Snapshot: [[1, "frame", "Frame"], [2, "stats", "Stats"], [3, "recentEvents", "Event", true],
    [4, "roster", "PlayerProfile", true]],
  Frame: [[1, "frameId", "uint64"], [2, "players", "PlayerState", true]],
  PlayerState: [[1, "playerId", "uint32"], [2, "status", "enum"], [3, "positionMm", "sint32", true],
    [4, "velocityMmS", "sint32", true], [5, "yawMrad", "sint32"], [6, "sizeMm", "sint32", true],
    [7, "jointsMm", "sint32", true], [8, "jointConfidence", "bytes"], [9, "score", "float"],
    [10, "poseState", "enum"], [11, "identityId", "uint32"]],
  Stats: [[1, "frameId", "uint64"], [2, "players", "PlayerStatsMsg", true], [3, "clock", "GameClock"]],
  GameClock: [[1, "period", "uint32"], [2, "periods", "uint32"], [3, "periodLengthS", "float"],
    [4, "elapsedS", "float"], [5, "running", "bool"], [6, "ended", "bool"], [7, "inPlay", "bool"],
    [8, "countsDown", "bool"], [9, "offsetS", "float"], [10, "sport", "string"]],
  PlayerStatsMsg: [[1, "playerId", "uint32"], [2, "playingTimeS", "float"], [3, "distanceM", "float"],
    [4, "speedMps", "float"], [5, "meanSpeedMps", "float"], [6, "topSpeedMps", "float"],
    [7, "sprintDistanceM", "float"], [8, "sprintTimeS", "float"], [9, "sprintCount", "uint32"],
    [10, "jogTimeS", "float"], [11, "accelerations", "uint32"], [12, "decelerations", "uint32"],
    [13, "metresPerMinute", "float"], [14, "meanPosition", "float", true], [15, "zoneTimeS", "map:float"],
    [16, "zoneDistanceM", "map:float"], [17, "heatmapNx", "uint32"], [18, "heatmapNy", "uint32"],
    [19, "heatmap", "float", true], [20, "identityId", "uint32"]],
  Event: [[1, "type", "enum"], [2, "playerId", "uint32"], [3, "frameId", "uint64"], [4, "timeUs", "int64"],
    [5, "positionMm", "sint32", true], [6, "detail", "string"]],
  Error: [[1, "code", "enum"], [2, "message", "string"], [3, "field", "string"], [4, "fatal", "bool"]],
  Pong: [[1, "clientTimeUs", "int64"], [2, "serverReceiveTimeUs", "int64"], [3, "nonce", "uint64"]],
  Subscribe: [[1, "channels", "enum", true], [2, "playerIds", "uint32", true], [3, "maxRateHz", "float"],
    [4, "token", "string"], [5, "jointsOff", "bool"]],
  Ping: [[1, "clientTimeUs", "int64"], [2, "nonce", "uint64"]],
  Seek: [[1, "timeUs", "int64"], [2, "relativeUs", "int64"], [3, "speed", "float"], [4, "pause", "bool"],
    [5, "resume", "bool"], [6, "token", "string"]],
};
const PAYLOADS = new Set(["hello", "snapshot", "frame", "stats", "event", "error", "pong", "roster",
  "subscribe", "ping", "seek"]);
const VARINT = new Set(["uint32", "uint64", "int64", "sint32", "bool", "enum"]);
export const SCHEMA_VERSION = 5;
export const PoseState = { UNSPECIFIED: 0, ESTIMATED: 1, NOT_ESTIMATED: 2, POINTS_ONLY: 3, IMAGES_ONLY: 4,
  IMPLAUSIBLE: 5 };
export const TrackStatus = { TENTATIVE: 0, CONFIRMED: 1, LOST: 2, REGAINED: 3, LEFT: 4 };

export class WireError extends Error {}

const FIELDS = {};
for (const [msg, list] of Object.entries(MESSAGES)) {
  FIELDS[msg] = new Map(list.map(([num, name, type, repeated]) => [num, { num, name, type, repeated: !!repeated }]));
}
export const SCHEMA = MESSAGES;

class Reader {
  constructor(buf, start = 0, end = buf.length) { this.b = buf; this.p = start; this.end = end; }
  varint(field) {  // unsigned, as a Number (exact below 2^53)
    let r = 0, m = 1, x;
    const start = this.p;
    for (let i = 0; i < 10; i++) {
      if (this.p >= this.end) throw new WireError(`${field}: truncated varint`);
      x = this.b[this.p++];
      r += (x & 0x7f) * m;
      if (!(x & 0x80)) return i < 7 ? r : this.wide(start);
      m *= 128;
    }
    throw new WireError(`${field}: varint longer than 10 bytes`);
  }
  wide(start) {  // a varint of 8+ bytes (a negative int64): exact through BigInt, as a signed Number
    let r = 0n, s = 0n;
    for (let p = start; p < this.p; p++, s += 7n) r |= BigInt(this.b[p] & 0x7f) << s;
    return Number(BigInt.asIntN(64, r));
  }
  len(field) {
    const n = this.varint(field);
    if (this.p + n > this.end) throw new WireError(`${field}: length ${n} past the end of the message`);
    return n;
  }
  skip(wt, field) {
    if (wt === 0) this.varint(field);
    else if (wt === 1) this.p += 8;
    else if (wt === 2) this.p += this.len(field);
    else if (wt === 5) this.p += 4;
    else throw new WireError(`${field}: unsupported wire type ${wt}`);
    if (this.p > this.end) throw new WireError(`${field}: truncated`);
  }
}

function fromVarint(v, type) {
  if (type === "sint32") return v % 2 ? -(v + 1) / 2 : v / 2;
  if (type === "bool") return v !== 0;
  if (type === "uint64" && v < 0) return v + 2 ** 64;  // wide() reads 64 bits as signed
  return v;
}

function readScalar(r, type, field) {
  if (VARINT.has(type)) return fromVarint(r.varint(field), type);
  if (type === "float") {
    if (r.p + 4 > r.end) throw new WireError(`${field}: truncated float`);
    const v = new DataView(r.b.buffer, r.b.byteOffset + r.p, 4).getFloat32(0, true);
    r.p += 4;
    return v;
  }
  const n = r.len(field), s = r.b.subarray(r.p, r.p + n);
  r.p += n;
  return type === "string" ? new TextDecoder().decode(s) : s.slice();
}

function wireTypeOf(type) {
  if (VARINT.has(type)) return 0;
  if (type === "float") return 5;
  return 2;
}

function readMap(r, valueType, field) {
  const n = r.len(field), end = r.p + n;
  let key = "", value = valueType === "float" ? 0 : undefined;
  while (r.p < end) {
    const tag = r.varint(field);
    if (tag >>> 3 === 1 && (tag & 7) === 2) key = readScalar(r, "string", field);
    else if (tag >>> 3 === 2) value = readScalar(r, valueType, field);
    else r.skip(tag & 7, field);
  }
  return [key, value];
}

function readMessage(r, msg, end, path) {
  const out = {}, fields = FIELDS[msg];
  while (r.p < end) {
    const tag = r.varint(path), wt = tag & 7, f = fields.get(tag >>> 3);
    if (!f) { r.skip(wt, `${path}.${tag >>> 3}`); continue; }
    const where = `${path}.${f.name}`;
    if (f.type.startsWith("map:")) {
      if (wt !== 2) throw new WireError(`${where}: wire type ${wt}, want 2`);
      const [k, v] = readMap(r, f.type.slice(4), where);
      (out[f.name] ||= {})[k] = v;
    } else if (FIELDS[f.type]) {
      if (wt !== 2) throw new WireError(`${where}: wire type ${wt}, want 2`);
      const n = r.len(where), value = readMessage(r, f.type, r.p + n, where);
      if (f.repeated) (out[f.name] ||= []).push(value); else out[f.name] = value;
    } else if (f.repeated && wt === 2 && f.type !== "string" && f.type !== "bytes") {
      const n = r.len(where), stop = r.p + n, list = (out[f.name] ||= []);
      const sub = new Reader(r.b, r.p, stop);
      while (sub.p < stop) list.push(readScalar(sub, f.type, where));
      r.p = stop;
    } else {
      if (wt !== wireTypeOf(f.type)) throw new WireError(`${where}: wire type ${wt}, want ${wireTypeOf(f.type)}`);
      const v = readScalar(r, f.type, where);
      if (f.repeated) (out[f.name] ||= []).push(v); else out[f.name] = v;
    }
    if (r.p > end) throw new WireError(`${where}: runs past the end of its message`);
  }
  return out;
}

/** Decode one Envelope (Uint8Array or ArrayBuffer). Sets `payload` to the name of the oneof member. */
export function decode(data, msg = "Envelope") {
  const buf = data instanceof Uint8Array ? data : new Uint8Array(data);
  const out = readMessage(new Reader(buf), msg, buf.length, msg);
  if (msg === "Envelope") out.payload = Object.keys(out).find((k) => PAYLOADS.has(k)) || null;
  return out;
}

// -- writing (the client messages: Ping, Subscribe, Seek; any message works) --------------------------
class Writer {
  constructor() { this.parts = []; }
  byte(x) { this.parts.push(x); }
  varint(v) {  // v: a non-negative Number or a negative int64 (written as 10 bytes, two's complement)
    if (v < 0) {
      let big = BigInt.asUintN(64, BigInt(Math.trunc(v)));
      for (let i = 0; i < 10 && (i === 0 || big > 0n); i++) {
        const b = Number(big & 0x7fn);
        big >>= 7n;
        this.byte(big > 0n ? b | 0x80 : b);
      }
      return;
    }
    while (v >= 128) { this.byte((v % 128) | 0x80); v = Math.floor(v / 128); }
    this.byte(v);
  }
  bytes(arr) { this.varint(arr.length); for (const x of arr) this.byte(x); }
  result() { return Uint8Array.from(this.parts); }
}

function scalarBytes(type, v) {
  const w = new Writer();
  if (type === "sint32") w.varint(v < 0 ? -2 * v - 1 : 2 * v);
  else if (type === "bool") w.varint(v ? 1 : 0);
  else if (VARINT.has(type)) w.varint(v);
  else if (type === "float") { const d = new DataView(new ArrayBuffer(4)); d.setFloat32(0, v, true); for (let i = 0; i < 4; i++) w.byte(d.getUint8(i)); }
  else w.bytes(type === "string" ? new TextEncoder().encode(v) : v);
  return w.result();
}

function isDefault(v) { return v === undefined || v === null || v === 0 || v === false || v === "" || (v.length === 0); }

function writeMessage(w, msg, obj) {
  for (const [num, name, type, repeated] of MESSAGES[msg]) {
    const v = obj[name];
    if (isDefault(v)) continue;
    if (type.startsWith("map:")) {
      for (const k of Object.keys(v)) {
        const entry = [...scalarBytes("uint32", 10), ...scalarBytes("string", k), 21, ...scalarBytes(type.slice(4), v[k])];
        w.varint((num << 3) | 2); w.bytes(entry);
      }
    } else if (FIELDS[type]) {
      for (const item of repeated ? v : [v]) {
        const sub = new Writer();
        writeMessage(sub, type, item);
        w.varint((num << 3) | 2); w.bytes(sub.result());
      }
    } else if (repeated && type !== "string" && type !== "bytes") {
      const body = [];
      for (const x of v) body.push(...scalarBytes(type, x));
      w.varint((num << 3) | 2); w.bytes(body);
    } else {
      for (const x of repeated ? v : [v]) { w.varint((num << 3) | wireTypeOf(type)); for (const b of scalarBytes(type, x)) w.byte(b); }
    }
  }
}

/** Encode an object as message `msg` (fields in number order, defaults left out, as protobuf writes them). */
export function encode(obj, msg = "Envelope") {
  const w = new Writer();
  writeMessage(w, msg, obj);
  return w.result();
}

/** A client Envelope around one payload, e.g. envelope("ping", {clientTimeUs, nonce}, 1). */
export function envelope(payload, body, sequence = 0, sendTimeUs = 0) {
  return encode({ schemaVersion: SCHEMA_VERSION, sequence, sendTimeUs, [payload]: body });
}

// -- golden description (unity_client/Tests/make_golden.py's path=value lines) --------------------------
const pascal = (name) => name[0].toUpperCase() + name.slice(1);
function hexFloat(v) { const d = new DataView(new ArrayBuffer(4)); d.setFloat32(0, v, true); return d.getUint32(0, true).toString(16).padStart(8, "0"); }
function leaf(type, v) {
  if (type === "float") return hexFloat(v);
  if (type === "bytes") return Array.from(v, (x) => x.toString(16).padStart(2, "0")).join("");
  if (type === "bool") return v ? "true" : "false";
  return String(v);
}

/** The sorted `Path.To.Field=value` lines of a decoded message (the goldens' .txt format). */
export function describe(obj, msg = "Envelope", path = "") {
  const lines = [];
  for (const [, name, type, repeated] of MESSAGES[msg]) {
    const v = obj[name];
    if (v === undefined) continue;
    const key = path + pascal(name);
    if (type.startsWith("map:")) for (const k of Object.keys(v).sort()) lines.push(`${key}[${k}]=${leaf(type.slice(4), v[k])}`);
    else if (FIELDS[type] && repeated) v.forEach((m, i) => lines.push(...describe(m, type, `${key}[${i}].`)));
    else if (FIELDS[type]) lines.push(...describe(v, type, `${key}.`));
    else if (repeated) { if (v.length) lines.push(`${key}=` + v.map((x) => leaf(type, x)).join(",")); }
    else if (!isDefault(v)) lines.push(`${key}=${leaf(type, v)}`);
  }
  return path ? lines : lines.sort();
}

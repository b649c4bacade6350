// A Node.js viewer of the Courtside stream, written against the .proto only (protobufjs + ws):
//   node tests/node/client.mjs ws://127.0.0.1:8765/ 50
// Prints one JSON line: hello summary, snapshot summary and every received frame decoded to metres.
import path from "node:path";
import { fileURLToPath } from "node:url";
import protobuf from "protobufjs";
import WebSocket from "ws";

const here = path.dirname(fileURLToPath(import.meta.url));
const [url, wanted = "50"] = process.argv.slice(2);
const nFrames = parseInt(wanted, 10);
const root = await protobuf.load(path.join(here, "..", "..", "proto", "courtside.proto"));
const Envelope = root.lookupType("courtside.v1.Envelope");

const out = { hello: null, snapshot: null, frames: [], order: [] };
const ws = new WebSocket(url, { perMessageDeflate: false });
ws.binaryType = "nodebuffer";
const timer = setTimeout(() => { console.error("timeout"); process.exit(2); }, 20000);

function frameToJson(env, frame) {
  const players = (frame.players || []).map((p) => {
    const pos = p.positionMm || [];
    const j = p.jointsMm || [];
    return {
      id: p.playerId,
      status: p.status || 0,
      position_m: pos.map((v) => v / 1000),
      // joints travel relative to the position: add it back
      joints_m: j.length ? Array.from({ length: 15 }, (_, k) => [0, 1, 2].map((a) => (j[3 * k + a] + pos[a]) / 1000)) : null,
    };
  });
  return { frame_id: Number(frame.frameId || 0), sequence: Number(env.sequence || 0),
           capture_time_us: Number(env.captureTimeUs || 0), players };
}

ws.on("message", (data) => {
  const env = Envelope.decode(data);
  out.order.push(env.payload);
  if (env.payload === "hello") {
    const h = env.hello;
    out.hello = { game_id: h.gameId, schema_version: h.schemaVersion, rate_hz: h.rateHz, roster: h.roster.length,
                  joints: h.skeleton.jointNames, bones: h.skeleton.bones.length / 2, court: h.court.name };
  } else if (env.payload === "snapshot") {
    out.snapshot = { has_frame: !!env.snapshot.frame, players: env.snapshot.frame ? env.snapshot.frame.players.length : 0 };
  } else if (env.payload === "frame" && out.frames.length < nFrames) {
    out.frames.push(frameToJson(env, env.frame));
    if (out.frames.length >= nFrames) {
      clearTimeout(timer);
      ws.close(1000);
      console.log(JSON.stringify(out));
    }
  }
});
ws.on("error", (err) => { console.error(String(err)); process.exit(1); });

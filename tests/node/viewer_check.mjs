// Runs server/static/viewer.html's script in a stubbed browser and feeds it recorded Envelopes:
//   node tests/node/viewer_check.mjs hello.bin frame.bin   -> JSON {game, players, ids, first_pos_mm, lines}
import fs from "node:fs";
import path from "node:path";
import vm from "node:vm";
import { fileURLToPath } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
const html = fs.readFileSync(path.join(here, "..", "..", "server", "static", "viewer.html"), "utf8");
const script = html.split("<script>")[1].split("</script>")[0];
const calls = { arc: 0, lineTo: 0 };
const ctx = new Proxy({}, { get: (t, k) => (k in t ? t[k] : (...a) => { if (k in calls) calls[k]++; }), set: (t, k, v) => { t[k] = v; return true; } });
let socket = null;
const sandbox = {
  document: { getElementById: (id) => (id === "court" ? { width: 1120, height: 600, getContext: () => ctx } : { textContent: "" }) },
  location: { protocol: "http:", host: "127.0.0.1:1", search: "" },
  WebSocket: function (url) { socket = this; this.url = url; },
  requestAnimationFrame: () => {}, setTimeout: () => {}, TextDecoder, DataView, Uint8Array, Math, String, Date, console,
};
vm.createContext(sandbox);
vm.runInContext(script, sandbox);
for (const f of process.argv.slice(2)) {
  const b = fs.readFileSync(f);
  socket.onmessage({ data: b.buffer.slice(b.byteOffset, b.byteOffset + b.length) });
}
vm.runInContext("draw()", sandbox);
const out = vm.runInContext("({game: hello.game, players: frame ? frame.length : 0, ids: frame ? frame.map(p => p.id) : [], " +
  "first_pos_mm: frame ? frame[0].pos : null, first_joints: frame ? frame[0].joints.length : 0, lines: hello.court.lines.length, " +
  "bones: hello.bones.length, numbers: Object.values(hello.roster).map(p => p.number)})", sandbox);
out.arcs = calls.arc; out.url = socket.url;
console.log(JSON.stringify(out));

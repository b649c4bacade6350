// Checks server/static/js/wire.js (the browser viewer's decoder):
//   node tests/node/wire_check.mjs GOLDEN_DIR   -> one JSON line {schema: [...problems], goldens: {name: {...}}}
// 1. its schema table equals proto/courtside.proto field by field (protobufjs loads the .proto);
// 2. every golden Envelope (unity_client/Tests/golden/*.bin) decodes to exactly the lines of its .txt
//    (the file the C# client is tested against), and re-encodes to the same lines.
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import protobuf from "protobufjs";
import { SCHEMA, decode, describe, encode } from "../../server/static/js/wire.js";

const here = path.dirname(fileURLToPath(import.meta.url));
const root = await protobuf.load(path.join(here, "..", "..", "proto", "courtside.proto"));
const problems = [];
const SCALARS = new Set(["uint32", "uint64", "int64", "sint32", "float", "bool", "string", "bytes"]);
for (const [name, fields] of Object.entries(SCHEMA)) {
  const t = root.lookupType(`courtside.v1.${name}`);
  const mine = new Map(fields.map((f) => [f[0], f]));
  for (const f of t.fieldsArray) {
    const m = mine.get(f.id);
    if (!m) { problems.push(`${name}.${f.name} (${f.id}) missing from wire.js`); continue; }
    let want = f.map ? `map:${f.type}` : SCALARS.has(f.type) ? f.type : (root.lookup(`courtside.v1.${f.type}`) instanceof protobuf.Enum ? "enum" : f.type);
    if (m[1] !== f.name || m[2] !== want || !!m[3] !== (f.repeated && !f.map)) {
      problems.push(`${name}.${f.id}: wire.js has ${JSON.stringify(m)}, the .proto ${f.name} ${want} repeated=${f.repeated}`);
    }
    mine.delete(f.id);
  }
  for (const id of mine.keys()) problems.push(`${name}.${id} is in wire.js but not in the .proto`);
}
const goldens = {};
const dir = process.argv[2];
for (const file of fs.readdirSync(dir).filter((f) => f.endsWith(".bin")).sort()) {
  const stem = file.slice(0, -4);
  const want = fs.readFileSync(path.join(dir, `${stem}.txt`), "utf8").split("\n").filter(Boolean).sort();
  const bin = fs.readFileSync(path.join(dir, file));
  const env = decode(new Uint8Array(bin));
  const got = describe(env);
  const again = describe(decode(encode(env)));
  const wantSet = new Set(want), gotSet = new Set(got);
  goldens[stem] = { payload: env.payload, lines: want.length, missing: want.filter((l) => !gotSet.has(l)),
    extra: got.filter((l) => !wantSet.has(l)), roundtrip: JSON.stringify(again) === JSON.stringify(got),
    same_bytes: Buffer.from(encode(env)).equals(bin) };
}
console.log(JSON.stringify({ schema: problems, goldens }));

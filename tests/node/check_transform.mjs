// The published transform used as tf2 uses it, on data read by Foxglove's reader: each raw DVL
// message of a log (its velocity as logged, in its frame_id's axes) scaled per axis by the
// estimate's k, turned by the rotation of estimate.json's ros.static_transform_publisher
// (x y z yaw pitch roll parent child; the quaternion as tf2's setRPY makes it, the vector turned
// as tf2's quatRotate, q v q*) and shifted by its b, against dvlinit's corrected topic at the same
// stamp (installation terms off: no time offset, no lever arm). PROTOCOL section 1:
//   v_body = q ((1 + k) .* v_logged) q* + b.
// Prints one JSON line {messages, max_abs_mps, rms_mps}; exit 1 over --tol (default 1e-6 m/s).
//   node check_transform.mjs RAW.mcap DVL_TOPIC ESTIMATE.json CORRECTED.mcap [TOL]
import { readFileSync } from "node:fs";
import { McapIndexedReader, MessageReader, parse, readable, zstd } from "./common.mjs";

const [rawFile, topic, estimateFile, correctedFile, tolText = "1e-6"] = process.argv.slice(2);
if (!correctedFile) {
  console.error("usage: node check_transform.mjs RAW.mcap DVL_TOPIC ESTIMATE.json CORRECTED.mcap [TOL]");
  process.exit(2);
}
await zstd.isLoaded;
const fail = (why) => { console.error(`check_transform: ${why}`); process.exit(1); };

/** Every message of one topic: stamp (ns, as a string) -> linear velocity [x, y, z]. */
async function velocities(file, wanted) {
  const reader = await McapIndexedReader.Initialize({
    readable: readable(readFileSync(file)),
    decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) },
  });
  const ch = [...reader.channelsById.values()].find((c) => c.topic === wanted);
  if (!ch) fail(`${file}: no topic ${wanted}`);
  const schema = reader.schemasById.get(ch.schemaId);
  const cdr = new MessageReader(parse(new TextDecoder().decode(schema.data), { ros2: true }));
  const out = new Map();
  for await (const m of reader.readMessages({ topics: [wanted] })) {
    const msg = cdr.readMessage(m.data);
    const s = msg.header.stamp;
    const v = msg.velocity ?? msg.twist.twist.linear;  // marine_acoustic_msgs/Dvl or a twist
    out.set(String(BigInt(s.sec) * 1000000000n + BigInt(s.nanosec)), [v.x, v.y, v.z]);
  }
  return out;
}

// tf2's Quaternion::setRPY(roll, pitch, yaw) = qz(yaw) qy(pitch) qx(roll).
function setRPY(roll, pitch, yaw) {
  const [cr, sr] = [Math.cos(roll / 2), Math.sin(roll / 2)];
  const [cp, sp] = [Math.cos(pitch / 2), Math.sin(pitch / 2)];
  const [cy, sy] = [Math.cos(yaw / 2), Math.sin(yaw / 2)];
  return { w: cr * cp * cy + sr * sp * sy, x: sr * cp * cy - cr * sp * sy,
           y: cr * sp * cy + sr * cp * sy, z: cr * cp * sy - sr * sp * cy };
}
const mul = (a, b) => ({ w: a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
                         x: a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                         y: a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                         z: a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w });
function rotate(q, [x, y, z]) {  // tf2::quatRotate: q (0, v) q*
  const r = mul(mul(q, { w: 0, x, y, z }), { w: q.w, x: -q.x, y: -q.y, z: -q.z });
  return [r.x, r.y, r.z];
}

const est = JSON.parse(readFileSync(estimateFile, "utf8"));
const args = est.ros?.static_transform_publisher?.split(/\s+/);
if (!args) fail(`${estimateFile}: no ros.static_transform_publisher`);
const at = args.indexOf("static_transform_publisher");
const [, , , yaw, pitch, roll] = args.slice(at + 1, at + 7).map(Number);
const q = setRPY(roll, pitch, yaw);
const k = est.k, b = est.b;
const raw = await velocities(rawFile, topic);
const corrected = await velocities(correctedFile, est.ros.corrected_topic ?? `${topic}_corrected`);
let n = 0, maxAbs = 0, sum = 0;
for (const [stamp, v] of corrected) {
  const logged = raw.get(stamp);
  if (!logged) fail(`corrected message at ${stamp} ns: no raw message at that stamp`);
  const mine = rotate(q, logged.map((x, i) => (1 + k[i]) * x)).map((x, i) => x + b[i]);
  for (let i = 0; i < 3; ++i) {
    const d = Math.abs(mine[i] - v[i]);
    maxAbs = Math.max(maxAbs, d);
    sum += d * d;
  }
  ++n;
}
if (n === 0) fail("no corrected messages");
const result = { messages: n, max_abs_mps: maxAbs, rms_mps: Math.sqrt(sum / (3 * n)) };
console.log(JSON.stringify(result));
if (!(maxAbs <= Number(tolText))) fail(`the published transform misses the corrected topic by ${maxAbs} m/s (tolerance ${tolText})`);

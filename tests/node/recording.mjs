// One recording in the ROS 2 forms, written by Foxglove's libraries: an A-KIT TrajectoryN folder
// (the DVL in its own frame, the GT or dvl_noise's REF as the reference) as an MCAP file and a
// rosbag2 Jazzy .db3, the way a vehicle would log it, for the tests that check every data tool
// gives on them what it gives on the folder itself (tests/test_cli.cpp, "same recording").
//   node recording.mjs DATA_DIR ID OUT.mcap OUT_DIR_FOR_DB3
// Topics, REP-103 (FLU) axes: /dvl/twist geometry_msgs/TwistWithCovarianceStamped in base_link
// axes (the DVL velocity with y and z negated), /nav/odom nav_msgs/Odometry (child base_link, the
// reference and the body rates of the GT attitude as its twist), each at the folder's own stamps
// from t0 = 1700000000 s. The db3 is OUT_DIR/seed_jazzy.db3 (make_db3.py --seeds: one file);
// OUT_DIR "-" writes the MCAP only.
// A sixth argument writes the DVL otherwise, for the frame tests (tests/python/test_published_
// transform.py), beside the same /nav/odom:
//   dvl-frd       /dvl/data marine_acoustic_msgs/msg/Dvl in dvl_link, the DVL's own FRD axes, no tf;
//   twist-flu-tf  /dvl/twist in dvl_link, FLU axes, /tf_static base_link -> dvl_link at
//                 (0.5, 0, -0.3) m, no turn;
//   dvl-yaw45     /dvl/data (Dvl) in dvl_link, the DVL turned by a further 45 deg of yaw about its
//                 z (down) axis, and /tf_static base_link -> dvl_link stating it: the half turn of
//                 FRD in FLU and the 45 deg, q = qx(180 deg) qz(45 deg), at (0.5, 0, -0.3) m.
import { existsSync, readFileSync, writeFileSync, mkdirSync } from "node:fs";
import { execFileSync } from "node:child_process";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { McapWriter, Sink, compressors, definition, writerFor, zstd } from "./common.mjs";

const here = dirname(fileURLToPath(import.meta.url));
const [data, id, mcapFile, db3Dir, variant = "twist-body"] = process.argv.slice(2);
if (!["twist-body", "dvl-frd", "twist-flu-tf", "dvl-yaw45"].includes(variant)) {
  console.error(`recording.mjs: unknown DVL form ${variant}`);
  process.exit(2);
}
if (!db3Dir) {
  console.error("usage: node recording.mjs DATA_DIR ID OUT.mcap OUT_DIR_FOR_DB3");
  process.exit(2);
}
await zstd.isLoaded;
const T0 = 1700000000n;

function table(file) {
  const lines = readFileSync(file, "utf8").trim().split("\n").slice(1);
  return lines.map((l) => l.split(",").map(Number));
}
const dir = join(data, `Trajectory${id}`);
const dvl = table(join(dir, `DVL_trajectory${id}.csv`));
const gt = table(join(dir, `GT_trajectory${id}.csv`));
const refFile = join(dir, `REF_trajectory${id}.csv`);
const ref = existsSync(refFile) ? table(refFile) : null;

// C_b^n = Rz(yaw) Ry(pitch) Rx(roll), row-major 3x3.
function rot([r, p, y]) {
  const [cr, sr, cp, sp, cy, sy] = [Math.cos(r), Math.sin(r), Math.cos(p), Math.sin(p), Math.cos(y), Math.sin(y)];
  return [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
          [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
          [-sp, cp * sr, cp * cr]];
}
const mulTv = (C, v) => [0, 1, 2].map((j) => C[0][j] * v[0] + C[1][j] * v[1] + C[2][j] * v[2]);
const mulTm = (A, B) => [0, 1, 2].map((i) => [0, 1, 2].map((j) => A[0][i] * B[0][j] + A[1][i] * B[1][j] + A[2][i] * B[2][j]));
// log of a rotation matrix as a rotation vector.
function logSo3(R) {
  const c = Math.min(1, Math.max(-1, (R[0][0] + R[1][1] + R[2][2] - 1) / 2));
  const th = Math.acos(c);
  const k = th < 1e-12 ? 0.5 : th / (2 * Math.sin(th));
  return [k * (R[2][1] - R[1][2]), k * (R[0][2] - R[2][0]), k * (R[1][0] - R[0][1])];
}
const t = gt.map((row) => row[0]);
const C = gt.map((row) => rot([row[7], row[8], row[9]]));
const vBody = gt.map((row, i) => (ref ? ref[i].slice(1, 4) : mulTv(C[i], row.slice(4, 7))));
// Body rates by central differences, one-sided at the ends (as core's body_rates).
const omega = t.map((_, i) => {
  const a = Math.max(0, i - 1), b = Math.min(t.length - 1, i + 1);
  return logSo3(mulTm(C[a], C[b])).map((w) => w / (t[b] - t[a]));
});

const flu = ([x, y, z]) => [x, -y, -z];
const vec = ([x, y, z]) => ({ x, y, z });
const ns = (s) => T0 * 1000000000n + BigInt(Math.round(s * 1e9));
const stamp = (s) => { const n = ns(s); return { sec: Number(n / 1000000000n), nanosec: Number(n % 1000000000n) }; };
const cov6 = (lin, ang) => { const c = new Array(36).fill(0); for (let i = 0; i < 3; ++i) { c[7 * i] = lin; c[7 * (i + 3)] = ang; } return c; };

const T = { twistCov: "geometry_msgs/msg/TwistWithCovarianceStamped", odom: "nav_msgs/msg/Odometry",
            dvl: "marine_acoustic_msgs/msg/Dvl", tf: "tf2_msgs/msg/TFMessage" };
const s45 = Math.SQRT1_2;
// The DVL turned by 45 deg of yaw: v_turned = Rz(45 deg)^T v.
const yaw45 = ([x, y, z]) => [s45 * x + s45 * y, -s45 * x + s45 * y, z];
const dvlMessage = (row, v) => ({
  header: { stamp: stamp(row[0]), frame_id: "dvl_link" }, velocity_mode: 1, dvl_type: 1,
  velocity: vec(v), velocity_covar: [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4], altitude: 12.5,
  course_gnd: 0, speed_gnd: 1, num_good_beams: 4, sound_speed: 1500, beam_ranges_valid: true,
  beam_velocities_valid: true, beam_unit_vec: [0, 1, 2, 3].map(() => vec([0, 0, 1])),
  range: [12, 12, 12, 12], range_covar: [0, 0, 0, 0], beam_quality: [1, 1, 1, 1],
  beam_velocity: [0, 0, 0, 0], beam_velocity_covar: [0, 0, 0, 0] });
const twistMessage = (row, v, frame) => ({
  header: { stamp: stamp(row[0]), frame_id: frame },
  twist: { twist: { linear: vec(v), angular: vec([0, 0, 0]) }, covariance: cov6(1e-4, 1e6) } });
const tfStatic = (q) => ({ transforms: [{ header: { stamp: stamp(t[0]), frame_id: "base_link" },
  child_frame_id: "dvl_link", transform: { translation: vec([0.5, 0, -0.3]), rotation: q } }] });
// qx(180 deg) qz(45 deg), Hamilton's product: w 0, x cos(22.5 deg), y -sin(22.5 deg), z 0.
const qYaw45 = { x: Math.cos(Math.PI / 8), y: -Math.sin(Math.PI / 8), z: 0, w: 0 };
const dvlTopic = {
  "twist-body": { "/dvl/twist": { type: T.twistCov, messages: dvl.map((row) => twistMessage(row, flu(row.slice(1, 4)), "base_link")) } },
  "dvl-frd": { "/dvl/data": { type: T.dvl, messages: dvl.map((row) => dvlMessage(row, row.slice(1, 4))) } },
  "twist-flu-tf": {
    "/dvl/twist": { type: T.twistCov, messages: dvl.map((row) => twistMessage(row, flu(row.slice(1, 4)), "dvl_link")) },
    "/tf_static": { type: T.tf, messages: [tfStatic({ x: 0, y: 0, z: 0, w: 1 })] } },
  "dvl-yaw45": {
    "/dvl/data": { type: T.dvl, messages: dvl.map((row) => dvlMessage(row, yaw45(row.slice(1, 4)))) },
    "/tf_static": { type: T.tf, messages: [tfStatic(qYaw45)] } },
}[variant];
const topics = {
  ...dvlTopic,
  "/nav/odom": { type: T.odom, messages: t.map((s, i) => ({
    header: { stamp: stamp(s), frame_id: "odom" }, child_frame_id: "base_link",
    pose: { pose: { position: vec([0, 0, 0]), orientation: { x: 0, y: 0, z: 0, w: 1 } }, covariance: cov6(1e-2, 1e-3) },
    twist: { twist: { linear: vec(flu(vBody[i])), angular: vec(flu(omega[i])) }, covariance: cov6(1e-4, 1e-4) } })) },
};
const logTime = (m) => {
  const h = m.header ?? m.transforms[0].header;
  return BigInt(h.stamp.sec) * 1000000000n + BigInt(h.stamp.nanosec);
};

const sink = new Sink();
const w = new McapWriter({ writable: sink, chunkSize: 1 << 16, compressChunk: compressors.zstd });
await w.start({ profile: "ros2", library: "dvlinit tests/node/recording.mjs" });
const all = [];
for (const [name, tp] of Object.entries(topics)) {
  const text = definition(tp.type);
  const schemaId = await w.registerSchema({ name: tp.type, encoding: "ros2msg", data: new TextEncoder().encode(text) });
  const channelId = await w.registerChannel({ schemaId, topic: name, messageEncoding: "cdr", metadata: new Map() });
  const writer = writerFor(tp.type, text);
  for (const m of tp.messages) all.push({ channelId, writer, m, time: logTime(m) });
}
all.sort((a, b) => (a.time < b.time ? -1 : a.time > b.time ? 1 : 0));
let seq = 0;
for (const x of all)
  await w.addMessage({ channelId: x.channelId, sequence: seq++, logTime: x.time, publishTime: x.time, data: x.writer.writeMessage(x.m) });
await w.end();
writeFileSync(mcapFile, sink.bytes());

if (db3Dir === "-") {
  console.log(`wrote ${mcapFile}: ${dvl.length} DVL, ${t.length} odometry messages`);
  process.exit(0);
}
const payload = {};
for (const [name, tp] of Object.entries(topics)) {
  const writer = writerFor(tp.type, definition(tp.type));
  payload[name] = { type: tp.type, definition: definition(tp.type),
    messages: tp.messages.map((m) => [logTime(m).toString(), Buffer.from(writer.writeMessage(m)).toString("hex")]) };
}
mkdirSync(db3Dir, { recursive: true });
const json = join(db3Dir, ".payload.json");
writeFileSync(json, JSON.stringify(payload));
execFileSync("/usr/bin/python3", [join(here, "make_db3.py"), json, db3Dir, "--seeds"], { stdio: "inherit" });
console.log(`wrote ${mcapFile} and ${join(db3Dir, "seed_jazzy.db3")}: ${dvl.length} DVL, ${t.length} odometry messages`);

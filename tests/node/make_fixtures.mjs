// Writes the ROS 2 fixtures of tests/test_ros2.cpp into tests/data/ros2/ with Foxglove's MCAP
// writer (@mcap/core) and CDR serializer (@foxglove/rosmsg2-serialization), and the .db3
// fixtures through make_db3.py (Python's sqlite3) with payloads serialized here.
//   cd tests/node && npm ci && node make_fixtures.mjs
// The trajectory (tests/test_ros2.cpp recomputes it): from t0 = 1700000000 s, for 20 s,
//   v_frd(tau) = (1 + 0.1 sin(2 pi tau / 10), 0.2, 0.05) m/s   (DVL frame dvl_link, FRD axes)
//   v_flu = (v_x, -v_y, -v_z)                                   (FLU axes: dvl_flu, base_link)
// DVL topics at 4 Hz (80 messages), odometry at 5 Hz (100), /tf_static base_link -> dvl_link
// (0.5, 0, -0.3) m, a half turn about x, and base_link -> imu_link.
import { writeFileSync, mkdirSync } from "node:fs";
import { execFileSync } from "node:child_process";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { McapWriter, Sink, compressors, definition, writerFor, zstd } from "./common.mjs";

const here = dirname(fileURLToPath(import.meta.url));
const out = join(here, "..", "data", "ros2");
mkdirSync(out, { recursive: true });
await zstd.isLoaded;

const T0 = 1700000000;
const stamp = (sec, nsec) => ({ sec, nanosec: nsec });
const vFrd = (tau) => [1 + 0.1 * Math.sin((2 * Math.PI * tau) / 10), 0.2, 0.05];
const dvlTime = (k) => stamp(T0 + Math.floor(k / 4), (k % 4) * 250000000);
const odomTime = (j) => stamp(T0 + Math.floor(j / 5), (j % 5) * 200000000);
const ns = (s) => BigInt(s.sec) * 1000000000n + BigInt(s.nanosec);
const vec = ([x, y, z]) => ({ x, y, z });
const flu = ([x, y, z]) => [x, -y, -z];

function cov6(lin, ang) {
  const c = new Array(36).fill(0);
  for (let i = 0; i < 3; ++i) { c[7 * i] = lin[i]; c[7 * (i + 3)] = ang; }
  return c;
}

const twistCov = (k, v, frame) => ({
  header: { stamp: dvlTime(k), frame_id: frame },
  twist: { twist: { linear: vec(v), angular: vec([0, 0, 0]) },
           covariance: k === 30 ? [-1, ...new Array(35).fill(0)] : cov6([1e-4, 1e-4, 4e-4], 1e6) },
});

function dvlMsg(k) {
  let v = vFrd(k * 0.25);
  if (k === 20) v = [NaN, NaN, NaN];
  const covar = k < 4 ? new Array(9).fill(-1) : [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 4e-4];
  return {
    header: { stamp: dvlTime(k), frame_id: "dvl_link" }, velocity_mode: 1, dvl_type: 1,
    velocity: vec(v), velocity_covar: covar, altitude: 12.5, course_gnd: 0, speed_gnd: 1,
    num_good_beams: k === 10 || k === 11 ? 2 : 4, sound_speed: 1500, beam_ranges_valid: true,
    beam_velocities_valid: true, beam_unit_vec: [0, 1, 2, 3].map(() => vec([0, 0, 1])),
    range: [12, 12, 12, 12], range_covar: [0, 0, 0, 0], beam_quality: [1, 1, 1, 1],
    beam_velocity: [0, 0, 0, 0], beam_velocity_covar: [0, 0, 0, 0],
  };
}

const odom = (j) => ({
  header: { stamp: odomTime(j), frame_id: "odom" }, child_frame_id: "base_link",
  pose: { pose: { position: vec([0.2 * j, 0, 0]), orientation: { x: 0, y: 0, z: 0, w: 1 } },
          covariance: cov6([1e-2, 1e-2, 1e-2], 1e-3) },
  twist: { twist: { linear: vec(flu(vFrd(0.2 * j))), angular: vec([0, 0, 0.01]) },
           covariance: cov6([1e-4, 1e-4, 1e-4], 1e-4) },
});

const tfStatic = [
  { transforms: [
    { header: { stamp: stamp(T0, 0), frame_id: "base_link" }, child_frame_id: "dvl_link",
      transform: { translation: vec([0.5, 0, -0.3]), rotation: { x: 1, y: 0, z: 0, w: 0 } } },
    { header: { stamp: stamp(T0, 0), frame_id: "base_link" }, child_frame_id: "imu_link",
      transform: { translation: vec([0, 0, 0]), rotation: { x: 0, y: 0, z: 0, w: 1 } } }] },
  { transforms: [
    { header: { stamp: stamp(T0, 0), frame_id: "base_link" }, child_frame_id: "imu_link",
      transform: { translation: vec([0.1, 0, 0]), rotation: { x: 0, y: 0, z: 0, w: 1 } } }] },
];

const T = {
  twistCov: "geometry_msgs/msg/TwistWithCovarianceStamped",
  twist: "geometry_msgs/msg/TwistStamped",
  dvl: "marine_acoustic_msgs/msg/Dvl",
  odom: "nav_msgs/msg/Odometry",
  tf: "tf2_msgs/msg/TFMessage",
  string: "std_msgs/msg/String",
};

/** Topics: name -> { type, messages: [[logTimeNs, object]], text? }. */
function topics(set) {
  const dvlK = [...Array(80).keys()];
  const all = {
    "/dvl/twist": { type: T.twistCov, messages: dvlK.map((k) => [k, twistCov(k, vFrd(k * 0.25), "dvl_link")]) },
    "/odom": { type: T.odom, messages: [...Array(100).keys()].map((j) => [j, odom(j)]) },
    "/tf_static": { type: T.tf, messages: tfStatic.map((m, i) => [i, m]) },
    "/dvl/data": { type: T.dvl, messages: dvlK.map((k) => [k, dvlMsg(k)]) },
    "/dvl/twist_flu": { type: T.twistCov, messages: dvlK.map((k) => [k, twistCov(k, flu(vFrd(k * 0.25)), "dvl_flu")]) },
    "/dvl/twist_stamped": { type: T.twist, messages: dvlK.map((k) => [k, { header: { stamp: dvlTime(k), frame_id: "dvl_link" }, twist: { linear: vec(vFrd(k * 0.25)), angular: vec([0, 0, 0]) } }]) },
    "/empty": { type: T.twist, messages: [] },
    "/chatter": { type: T.string, text: "string data\n", messages: [[0, { data: "hello" }], [1, { data: "world" }]] },
  };
  const pick = {};
  for (const name of set) pick[name] = all[name];
  return pick;
}

/** Log time of a message: its header stamp's ns (or t0 + index for messages without one). */
function logTime(obj, index) {
  const s = obj.header?.stamp ?? obj.transforms?.[0]?.header?.stamp;
  return s ? ns(s) + BigInt(index) : BigInt(T0) * 1000000000n + BigInt(index);
}

async function writeMcap(file, set, { compression = "zstd", summary = true, chunkSize = 1 << 20, defs = {} } = {}) {
  const sink = new Sink();
  const noSummary = { useStatistics: false, useSummaryOffsets: false, repeatSchemas: false,
    repeatChannels: false, useAttachmentIndex: false, useMetadataIndex: false, useChunkIndex: false };
  const w = new McapWriter({ writable: sink, chunkSize, compressChunk: compressors[compression], ...(summary ? {} : noSummary) });
  await w.start({ profile: "ros2", library: "dvlinit tests/node/make_fixtures.mjs" });
  const channels = [];
  for (const [name, t] of Object.entries(set)) {
    const text = defs[name] ?? t.text ?? definition(t.type);
    const schemaId = await w.registerSchema({ name: t.type, encoding: "ros2msg", data: new TextEncoder().encode(text) });
    const channelId = await w.registerChannel({ schemaId, topic: name, messageEncoding: "cdr", metadata: new Map() });
    channels.push({ channelId, writer: writerFor(t.type, text), t });
  }
  // Interleaved by log time, as a recorder writes them.
  const all = [];
  for (const c of channels) c.t.messages.forEach(([i, obj], n) => all.push({ c, obj, time: c.t.logTimes?.[n] ?? logTime(obj, 0) }));
  all.sort((a, b) => (a.time < b.time ? -1 : a.time > b.time ? 1 : 0));
  let seq = 0;
  for (const m of all)
    await w.addMessage({ channelId: m.c.channelId, sequence: seq++, logTime: m.time, publishTime: m.time, data: m.c.writer.writeMessage(m.obj) });
  await w.end();
  const bytes = sink.bytes();
  if (file) writeFileSync(join(out, file), bytes);
  return bytes;
}

// Record offsets of an MCAP file's data section (opcode, offset, body length).
function records(buf) {
  const list = [];
  let pos = 8;
  while (pos + 9 <= buf.length) {
    const op = buf[pos], len = Number(buf.readBigUInt64LE(pos + 1));
    list.push({ op, pos, len });
    if (op === 0x0f || op === 0x02) break;
    pos += 9 + len;
  }
  return list;
}

const main = ["/dvl/twist", "/odom", "/tf_static"];
const everything = [...main, "/dvl/data", "/dvl/twist_flu", "/dvl/twist_stamped", "/empty", "/chatter"];
const full = await writeMcap("dvl_zstd.mcap", topics(everything), { chunkSize: 16384 });
await writeMcap("dvl_lz4.mcap", topics(main), { compression: "lz4", chunkSize: 16384 });
await writeMcap("dvl_none.mcap", topics(main), { compression: "none", chunkSize: 16384 });
await writeMcap("dvl_nosummary.mcap", topics(main), { summary: false, chunkSize: 16384 });

// Cut off: the file up to 60 % of its bytes, inside a chunk (no footer).
const chunked = await writeMcap(null, topics(main), { chunkSize: 8192 });
writeFileSync(join(out, "dvl_truncated.mcap"), chunked.subarray(0, Math.floor(chunked.length * 0.6)));

// Wrong CRC: the second chunk's uncompressed_crc flipped (and the Data End's CRC set to 0,
// "not available", so that the chunk is the only thing wrong).
const bad = Buffer.from(chunked);
const recs = records(bad);
const chunk = recs.filter((r) => r.op === 0x06)[1];
bad.writeUInt32LE(bad.readUInt32LE(chunk.pos + 9 + 24) ^ 0x1, chunk.pos + 9 + 24);
const dataEnd = recs.find((r) => r.op === 0x0f);
bad.writeUInt32LE(0, dataEnd.pos + 9);
writeFileSync(join(out, "dvl_badcrc.mcap"), bad);
writeFileSync(join(out, "dvl_badcrc.offset"), `${chunk.pos}\n`);

// Stamps: message 4 repeats message 3's stamp, message 6 goes back before message 5.
const unsorted = topics(["/dvl/twist"]);
const ks = [0, 1, 2, 3, 3, 5, 4, 7, 8, 9, 10, 11];
unsorted["/dvl/twist"].messages = ks.map((k, i) => [i, twistCov(k, vFrd(k * 0.25), "dvl_link")]);
unsorted["/dvl/twist"].logTimes = ks.map((_, i) => BigInt(T0) * 1000000000n + BigInt(i) * 250000000n);
await writeMcap("dvl_unsorted.mcap", unsorted);

// A Dvl definition of another layout: velocity_covar as a sequence.
const wrongText = definition(T.dvl, { "marine_acoustic_msgs/Dvl": definition(T.dvl).split("=".repeat(80))[0].replace("float64[9] velocity_covar", "float64[] velocity_covar") });
await writeMcap("dvl_wrongdef.mcap", topics(["/dvl/data"]), { defs: { "/dvl/data": wrongText } });

// Payloads for the .db3 fixtures (make_db3.py): hex CDR per topic, log time = header stamp.
const payload = {};
for (const [name, t] of Object.entries(topics(main))) {
  const w = writerFor(t.type, definition(t.type));
  payload[name] = { type: t.type, definition: definition(t.type),
    messages: t.messages.map(([i, obj]) => [logTime(obj, i).toString(), Buffer.from(w.writeMessage(obj)).toString("hex")]) };
}
const json = join(out, ".payload.json");
writeFileSync(json, JSON.stringify(payload));
execFileSync("/usr/bin/python3", [join(here, "make_db3.py"), json, out], { stdio: "inherit" });
execFileSync("rm", ["-f", json]);
console.log(`fixtures written to ${out} (${full.length} bytes for dvl_zstd.mcap)`);

// Seed corpora of the fuzz targets (tests/fuzz/corpus/{mcap,cdr,db3}): tiny files of each kind.
const seeds = join(here, "..", "fuzz", "corpus");
for (const d of ["mcap", "cdr", "db3"]) mkdirSync(join(seeds, d), { recursive: true });
const tiny = (names) => {
  const t = topics(names);
  for (const v of Object.values(t)) v.messages = v.messages.slice(0, 3);
  return t;
};
const tinySet = ["/dvl/twist", "/odom", "/tf_static", "/dvl/data", "/dvl/twist_stamped"];
for (const [name, opts] of Object.entries({
  zstd: {}, lz4: { compression: "lz4" }, none: { compression: "none" },
  nosummary: { summary: false }, smallchunks: { chunkSize: 512 },
})) await writeMcap(`../../fuzz/corpus/mcap/seed_${name}.mcap`, tiny(tinySet), opts);
const cut = await writeMcap(null, tiny(tinySet), { chunkSize: 512 });
writeFileSync(join(seeds, "mcap", "seed_cut.mcap"), cut.subarray(0, Math.floor(cut.length / 2)));
// CDR seeds: one type byte (tests/fuzz/fuzz_cdr.cpp: 0 Dvl, 1 TwistWithCovarianceStamped,
// 2 TwistStamped, 3 Odometry, 4 TFMessage), then the message.
const cdrTypes = [["/dvl/data", 0], ["/dvl/twist", 1], ["/dvl/twist_stamped", 2], ["/odom", 3], ["/tf_static", 4]];
for (const [name, code] of cdrTypes) {
  const t = topics([name])[name];
  const w = writerFor(t.type, definition(t.type));
  const bytes = Buffer.from(w.writeMessage(t.messages[0][1]));
  writeFileSync(join(seeds, "cdr", `seed_${name.replaceAll("/", "_").slice(1)}.cdr`), Buffer.concat([Buffer.from([code]), bytes]));
}
const seedPayload = {};
for (const [name, t] of Object.entries(tiny(main))) {
  const w = writerFor(t.type, definition(t.type));
  seedPayload[name] = { type: t.type, definition: definition(t.type),
    messages: t.messages.map(([i, obj]) => [logTime(obj, i).toString(), Buffer.from(w.writeMessage(obj)).toString("hex")]) };
}
writeFileSync(json, JSON.stringify(seedPayload));
execFileSync("/usr/bin/python3", [join(here, "make_db3.py"), json, join(seeds, "db3"), "--seeds"], { stdio: "inherit" });
execFileSync("rm", ["-f", json]);
console.log(`fuzz seeds written to ${seeds}/{mcap,cdr,db3}`);

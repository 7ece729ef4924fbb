// Reads an MCAP written by dvlinit (write_mcap) with Foxglove's McapIndexedReader and CDR
// reader, and checks it against the expected JSON the C++ test wrote: one message per input
// sample, in order, with its stamp (log time and header), frame id, linear velocity and
// covariance; the schema (ros2msg, parsed by @foxglove/rosmsg), the cdr encoding, the ros2
// profile, and the dvlinit_estimate metadata record. Exit 0 and "N messages match", else 1.
//   node read_back.mjs FILE.mcap EXPECTED.json
import { readFileSync } from "node:fs";
import { McapIndexedReader, MessageReader, parse, readable, zstd } from "./common.mjs";

const [file, expectedFile] = process.argv.slice(2);
const expected = JSON.parse(readFileSync(expectedFile, "utf8"));
await zstd.isLoaded;
const fail = (why) => { console.error(`read_back: ${file}: ${why}`); process.exit(1); };

const reader = await McapIndexedReader.Initialize({
  readable: readable(readFileSync(file)),
  decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) },
});
if (reader.header.profile !== "ros2") fail(`profile ${reader.header.profile}, expected ros2`);
const channels = [...reader.channelsById.values()];
if (channels.length !== 1 || channels[0].topic !== expected.topic) fail("expected one channel on " + expected.topic);
const ch = channels[0];
if (ch.messageEncoding !== "cdr") fail(`message encoding ${ch.messageEncoding}`);
const schema = reader.schemasById.get(ch.schemaId);
if (schema.name !== "geometry_msgs/msg/TwistWithCovarianceStamped" || schema.encoding !== "ros2msg")
  fail(`schema ${schema.name} (${schema.encoding})`);
const cdr = new MessageReader(parse(new TextDecoder().decode(schema.data), { ros2: true }));
if (reader.chunkIndexes.length < 2) fail(`expected several chunks, found ${reader.chunkIndexes.length}`);
if (reader.statistics?.messageCount !== BigInt(expected.messages.length)) fail("statistics message count");

let n = 0;
const close = (a, b) => Math.abs(a - b) <= 1e-15 * Math.max(1, Math.abs(b));
for await (const m of reader.readMessages()) {
  const want = expected.messages[n];
  if (!want) fail(`more messages than the ${expected.messages.length} samples`);
  const msg = cdr.readMessage(m.data);
  const stamp = BigInt(msg.header.stamp.sec) * 1000000000n + BigInt(msg.header.stamp.nanosec);
  if (String(m.logTime) !== want[0] || String(stamp) !== want[0]) fail(`message ${n}: stamp ${stamp}, log time ${m.logTime}, expected ${want[0]}`);
  if (msg.header.frame_id !== want[1]) fail(`message ${n}: frame ${msg.header.frame_id}, expected ${want[1]}`);
  const l = msg.twist.twist.linear, c = msg.twist.covariance;
  if (!close(l.x, want[2]) || !close(l.y, want[3]) || !close(l.z, want[4])) fail(`message ${n}: linear ${JSON.stringify(l)}`);
  if (!close(c[14], want[5]) || !close(c[1], want[6]) || c[21] !== 1e6 || c[35] !== 1e6) fail(`message ${n}: covariance`);
  ++n;
}
if (n !== expected.messages.length) fail(`${n} messages, expected ${expected.messages.length}`);
const meta = [];
for await (const r of reader.readMetadata({ name: "dvlinit_estimate" })) meta.push(r);
if (meta.length !== 1 || meta[0].metadata.get("estimate") !== expected.estimate) fail("the dvlinit_estimate metadata record");
console.log(`read_back: ${n} messages match (${reader.chunkIndexes.length} chunks), estimate metadata found`);

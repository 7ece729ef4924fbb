// Shared by the Node scripts of dvlinit's ROS 2 tests: Foxglove's MCAP writer and reader over
// in-memory buffers, and ROS 2 message definitions as rosbag2 stores them (the type's fields,
// then each dependency after a line of 80 '=' and "MSG: pkg/Type").
import { McapIndexedReader, McapWriter } from "@mcap/core";
import { parse } from "@foxglove/rosmsg";
import { MessageReader, MessageWriter } from "@foxglove/rosmsg2-serialization";
import * as zstd from "@foxglove/wasm-zstd";
import msgs from "@foxglove/rosmsg-msgs-common";
import { execFileSync } from "node:child_process";

export { MessageReader, MessageWriter, McapIndexedReader, McapWriter, parse, zstd };

/** An IWritable that keeps the bytes. */
export class Sink {
  #parts = [];
  #pos = 0n;
  position() { return this.#pos; }
  async write(data) { this.#parts.push(Buffer.from(data)); this.#pos += BigInt(data.byteLength); }
  bytes() { return Buffer.concat(this.#parts); }
}

/** An IReadable over a Buffer. */
export function readable(buf) {
  return {
    size: async () => BigInt(buf.length),
    read: async (offset, size) => buf.subarray(Number(offset), Number(offset + size)),
  };
}

/** Foxglove's parsed definitions of ROS 2 Jazzy, keyed "pkg/Type". */
const common = msgs.ros2jazzy;

// marine_acoustic_msgs/Dvl is not in @foxglove/rosmsg-msgs-common: its fields by hand, from the
// message's documented field list.
const DVL = `uint8 DVL_MODE_BOTTOM=1
uint8 DVL_MODE_WATER=2
uint8 DVL_TYPE_PISTON=0
uint8 DVL_TYPE_PHASED_ARRAY=1
std_msgs/Header header
uint8 velocity_mode
uint8 dvl_type
geometry_msgs/Vector3 velocity
float64[9] velocity_covar
float64 altitude
float64 course_gnd
float64 speed_gnd
uint8 num_good_beams
float32 sound_speed
bool beam_ranges_valid
bool beam_velocities_valid
geometry_msgs/Vector3[4] beam_unit_vec
float64[4] range
float32[4] range_covar
float32[4] beam_quality
float32[4] beam_velocity
float32[4] beam_velocity_covar
`;

/** The .msg text of one type, rendered from Foxglove's parsed definition (whose parser turns
 * builtin_interfaces/Time into its own "time": rosbag2 writes the type's name). */
function msgText(type) {
  if (type === "builtin_interfaces/Time") return "int32 sec\nuint32 nanosec\n";
  const def = common[type];
  if (!def) throw new Error(`no definition of ${type}`);
  let out = "";
  for (const f of def.definitions) {
    if (f.isConstant) { out += `${f.type} ${f.name}=${f.valueText ?? f.value}\n`; continue; }
    const arr = f.isArray ? `[${f.arrayLength ?? ""}]` : "";
    const t = f.type === "time" ? "builtin_interfaces/Time" : f.type;
    out += `${t}${arr} ${f.name}\n`;
  }
  return out;
}

function depsOf(text) {
  const out = [];
  for (const line of text.split("\n")) {
    const t = line.trim();
    if (!t || t.startsWith("#") || t.includes("=")) continue;
    const type = t.split(/\s+/)[0].replace(/\[.*\]$/, "");
    if (type.includes("/")) out.push(type);
  }
  return out;
}

/** The full ros2msg text of a type ("pkg/msg/Type"), with `overrides` of some types' text. */
export function definition(fullType, overrides = {}) {
  const top = fullType.replace("/msg/", "/");
  const text = (t) => overrides[t] ?? (t === "marine_acoustic_msgs/Dvl" ? DVL : msgText(t));
  let out = text(top);
  const done = new Set([top]);
  const add = (t) => {
    for (const d of depsOf(text(t))) {
      if (done.has(d)) continue;
      done.add(d);
      out += `${"=".repeat(80)}\nMSG: ${d}\n${text(d)}`;
      add(d);
    }
  };
  add(top);
  return out;
}

/** A CDR writer of a type, from its definition text. */
export function writerFor(fullType, text) {
  return new MessageWriter(parse(text, { ros2: true }));
}

/** LZ4 frame compression through Debian's lz4 command (liblz4): the npm libraries have none. */
export function lz4(data) {
  return execFileSync("lz4", ["-c", "-q", "-9"], { input: Buffer.from(data) });
}

export const compressors = {
  zstd: (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) }),
  lz4: (data) => ({ compression: "lz4", compressedData: lz4(data) }),
  none: undefined,
};

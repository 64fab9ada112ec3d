// Writes reference MCAP files with @mcap/core's McapWriter, their messages
// CDR-encoded by @foxglove/rosmsg2-serialization's MessageWriter from the
// .msg text sensvla embeds (read from DEFS.json), in several layouts:
//   zstd.mcap, lz4.mcap, stored.mcap   chunked, full summary
//   unchunked.mcap                     no chunks, summary
//   no_summary.mcap                    chunked zstd, no summary, no indexes
//   unchunked_no_summary.mcap          neither chunks nor summary
// and expected.json: per layout every message (topic, schema, times,
// sequence, CDR bytes as hex, decoded JSON) in write order.
//   node write_reference.cjs OUT_DIR DEFS.json
"use strict";
const fs = require("fs");
const path = require("path");
const { mcap, parse, MessageWriter, zstd, lz4js, ready, plain } = require("./common.cjs");

// Deterministic pseudo-random numbers (the file must be the same every run).
let state = 12345;
function rnd() {
  state = (state * 1103515245 + 12345) % 2147483648;
  return state / 2147483648;
}
const real = () => Math.round((rnd() * 200 - 100) * 1e6) / 1e6;
const header = (t) => ({ stamp: { sec: Math.floor(t / 1e9), nanosec: t % 1e9 }, frame_id: "base_link" });

function sampleMessages(t, i) {
  const cloud = new Uint8Array(26 * 3);
  for (let k = 0; k < cloud.length; k++) cloud[k] = Math.floor(rnd() * 256);
  return [
    ["/vehicle/command", "sensvla_msgs/msg/LoaderCommand",
      { header: header(t), vx: real(), articulation: real(), boom_rate: real(), bucket_rate: real() }],
    ["/sensors/imu_front", "sensor_msgs/msg/Imu", {
      header: header(t), orientation: { x: 0, y: 0, z: real(), w: 1 },
      orientation_covariance: Array.from({ length: 9 }, real),
      angular_velocity: { x: real(), y: real(), z: real() },
      angular_velocity_covariance: Array.from({ length: 9 }, real),
      linear_acceleration: { x: real(), y: real(), z: real() },
      linear_acceleration_covariance: Array.from({ length: 9 }, real),
    }],
    ["/task/prompt", "std_msgs/msg/String", { data: `load the truck ${i}` }],
    ["/sensors/lidar_front/points", "sensor_msgs/msg/PointCloud2", {
      header: header(t), height: 1, width: 3,
      fields: ["x", "y", "z", "intensity", "t"].map((name, k) => ({ name, offset: 4 * k, datatype: 7, count: 1 }))
        .concat([{ name: "ring", offset: 20, datatype: 4, count: 1 }]),
      is_bigendian: false, point_step: 26, row_step: 78, data: cloud, is_dense: true,
    }],
    ["/tf_static", "tf2_msgs/msg/TFMessage", {
      transforms: [{ header: header(t), child_frame_id: "lidar_front",
        transform: { translation: { x: real(), y: real(), z: real() }, rotation: { x: 0, y: 0, z: 0, w: 1 } } }],
    }],
  ];
}

// @mcap/core hands us the whole chunk; the codecs below match the MCAP spec.
const compressors = {
  zstd: (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) }),
  lz4: (data) => ({ compression: "lz4", compressedData: Uint8Array.from(lz4js.compress(data)) }),
};

const layouts = {
  zstd: { useChunks: true, compress: "zstd" },
  lz4: { useChunks: true, compress: "lz4" },
  stored: { useChunks: true },
  unchunked: { useChunks: false },
  no_summary: { useChunks: true, compress: "zstd", summary: false },
  unchunked_no_summary: { useChunks: false, summary: false },
};

class FileWritable {
  constructor() { this.parts = []; this.size = 0n; }
  async write(buffer) { this.parts.push(Buffer.from(buffer)); this.size += BigInt(buffer.byteLength); }
  position() { return this.size; }
}

async function writeLayout(name, layout, defs, out) {
  const summary = layout.summary !== false;
  const writable = new FileWritable();
  const writer = new mcap.McapWriter({
    writable,
    useChunks: layout.useChunks,
    chunkSize: 2048,
    compressChunk: layout.compress ? compressors[layout.compress] : undefined,
    useStatistics: summary, useSummaryOffsets: summary, useChunkIndex: summary, useMessageIndex: summary,
    useAttachmentIndex: summary, useMetadataIndex: summary, repeatSchemas: summary, repeatChannels: summary,
  });
  await writer.start({ profile: "ros2", library: "@mcap/core reference" });
  const channels = new Map();
  const encoders = new Map();
  const expected = [];
  const sequences = new Map();
  for (let i = 0; i < 40; i++) {
    // Below 2^53 so times survive JSON numbers exactly.
    const t = 1_000_000_000_000_000 + i * 40_000_000;
    for (const [topic, type, message] of sampleMessages(t, i)) {
      if (!channels.has(topic)) {
        const schemaId = await writer.registerSchema({ name: type, encoding: "ros2msg", data: new TextEncoder().encode(defs[type]) });
        channels.set(topic, await writer.registerChannel({ topic, schemaId, messageEncoding: "cdr", metadata: new Map() }));
        encoders.set(topic, new MessageWriter(parse(defs[type], { ros2: true })));
      }
      const data = encoders.get(topic).writeMessage(message);
      const sequence = sequences.get(topic) ?? 0;
      sequences.set(topic, sequence + 1);
      const logTime = BigInt(t) + BigInt(expected.length);
      await writer.addMessage({ channelId: channels.get(topic), sequence, logTime, publishTime: logTime + 5n, data });
      expected.push({ topic, schema: type, log_time: Number(logTime), publish_time: Number(logTime) + 5, sequence,
        cdr: Buffer.from(data).toString("hex"), message: plain(message) });
    }
  }
  await writer.addMetadata({ name: "sensvla", metadata: new Map([["scenario", "driving"], ["seed", "9"]]) });
  await writer.end();
  fs.writeFileSync(path.join(out, `${name}.mcap`), Buffer.concat(writable.parts));
  return expected;
}

async function main() {
  await ready();
  const [out, defsPath] = process.argv.slice(2);
  const defs = JSON.parse(fs.readFileSync(defsPath, "utf8"));
  fs.mkdirSync(out, { recursive: true });
  const expected = {};
  for (const [name, layout] of Object.entries(layouts)) expected[name] = await writeLayout(name, layout, defs, out);
  fs.writeFileSync(path.join(out, "expected.json"), JSON.stringify(expected));
}

main().catch((e) => {
  console.error(`write_reference: ${e.stack || e}`);
  process.exit(1);
});

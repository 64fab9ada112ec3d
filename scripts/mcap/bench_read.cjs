// Reference timing for bench_mcap: @mcap/core's indexed reader on FILE,
// (1) reading every message of TOPIC, (2) reading every message and decoding
// it with rosmsg2-serialization. A first untimed pass warms the JIT, the
// wasm decompressors and the page cache, as bench_mcap does for its own
// reader. Prints one JSON object with wall and CPU seconds and message counts.
//   node bench_read.cjs FILE TOPIC
"use strict";
const { mcap, ready, decompressHandlers, fileReadable, readerCache } = require("./common.cjs");

async function open(file) {
  return mcap.McapIndexedReader.Initialize({ readable: fileReadable(file), decompressHandlers });
}

// Runs fn and returns [result, wall seconds, CPU seconds].
async function timed(fn) {
  const t = process.hrtime.bigint();
  const c = process.cpuUsage();
  const result = await fn();
  const cpu = process.cpuUsage(c);
  return [result, Number(process.hrtime.bigint() - t) / 1e9, (cpu.user + cpu.system) / 1e6];
}

async function readTopic(file, topic) {
  const reader = await open(file);
  let n = 0;
  for await (const m of reader.readMessages({ topics: [topic] })) n += m.data.byteLength > 0 ? 1 : 0;
  return n;
}

async function decodeAll(file) {
  const reader = await open(file);
  const decoderFor = readerCache();
  let n = 0;
  for await (const m of reader.readMessages()) {
    const schema = reader.schemasById.get(reader.channelsById.get(m.channelId).schemaId);
    n += decoderFor(schema).readMessage(m.data) ? 1 : 0;
  }
  return n;
}

async function main() {
  await ready();
  const [file, topic] = process.argv.slice(2);
  await decodeAll(file);  // warm-up
  const [topicMessages, topicSeconds, topicCpu] = await timed(() => readTopic(file, topic));
  const [decodeMessages, decodeSeconds, decodeCpu] = await timed(() => decodeAll(file));
  console.log(JSON.stringify({
    topic_seconds: topicSeconds, topic_cpu_seconds: topicCpu, topic_messages: topicMessages,
    decode_seconds: decodeSeconds, decode_cpu_seconds: decodeCpu, decode_messages: decodeMessages,
  }));
}

main().catch((e) => {
  console.error(`bench_read: ${e.stack || e}`);
  process.exit(1);
});

// Reference timing for bench_mcap: @mcap/core's indexed reader on FILE,
// (1) reading every message of TOPIC, (2) reading every message and decoding
// it with rosmsg2-serialization. Prints one JSON object with seconds and
// message counts.
//   node bench_read.cjs FILE TOPIC
"use strict";
const { mcap, ready, decompressHandlers, fileReadable, readerCache } = require("./common.cjs");

async function open(file) {
  return mcap.McapIndexedReader.Initialize({ readable: fileReadable(file), decompressHandlers });
}

async function main() {
  await ready();
  const [file, topic] = process.argv.slice(2);
  let t = process.hrtime.bigint();
  let reader = await open(file);
  let topicMessages = 0;
  let sink = 0;
  for await (const m of reader.readMessages({ topics: [topic] })) {
    topicMessages++;
    sink += m.data.byteLength;
  }
  const topicSeconds = Number(process.hrtime.bigint() - t) / 1e9;

  t = process.hrtime.bigint();
  reader = await open(file);
  const decoderFor = readerCache();
  let decodeMessages = 0;
  for await (const m of reader.readMessages()) {
    const schema = reader.schemasById.get(reader.channelsById.get(m.channelId).schemaId);
    const decoded = decoderFor(schema).readMessage(m.data);
    sink += decoded.header ? 1 : 0;
    decodeMessages++;
  }
  const decodeSeconds = Number(process.hrtime.bigint() - t) / 1e9;
  console.log(JSON.stringify({ topic_seconds: topicSeconds, topic_messages: topicMessages,
    decode_seconds: decodeSeconds, decode_messages: decodeMessages, sink }));
}

main().catch((e) => {
  console.error(`bench_read: ${e.stack || e}`);
  process.exit(1);
});

// Reads an MCAP file with @mcap/core's indexed reader (or, with --stream,
// its stream reader: the indexed reader only reads chunked files) and
// decodes every message with @foxglove/rosmsg2-serialization from the schema
// embedded in the file. Prints one JSON document: profile, statistics,
// metadata and, per message (log-time order for the indexed reader, file
// order for the stream reader), topic, schema, times, sequence and the
// decoded message.
//   node read_decode.cjs FILE.mcap [--stream]
"use strict";
const fs = require("fs");
const { mcap, ready, decompressHandlers, fileReadable, plain, readerCache } = require("./common.cjs");

function describe(channel, schema, m, decoderFor) {
  return {
    topic: channel.topic,
    schema: schema.name,
    schema_encoding: schema.encoding,
    message_encoding: channel.messageEncoding,
    log_time: Number(m.logTime),
    publish_time: Number(m.publishTime),
    sequence: m.sequence,
    message: plain(decoderFor(schema).readMessage(m.data)),
  };
}

function streamRead(file) {
  const reader = new mcap.McapStreamReader({ decompressHandlers, validateCrcs: true });
  reader.append(fs.readFileSync(file));
  const schemas = new Map(), channels = new Map(), metadata = {}, messages = [];
  const decoderFor = readerCache();
  let profile = null, stats = null, chunks = 0;
  for (let r; (r = reader.nextRecord());) {
    if (r.type === "Header") profile = r.profile;
    else if (r.type === "Schema") schemas.set(r.id, r);
    else if (r.type === "Channel") channels.set(r.id, r);
    else if (r.type === "Metadata") metadata[r.name] = Object.fromEntries(r.metadata);
    else if (r.type === "Statistics") stats = r;
    else if (r.type === "ChunkIndex") chunks++;
    else if (r.type === "Message") {
      const channel = channels.get(r.channelId);
      messages.push(describe(channel, schemas.get(channel.schemaId), r, decoderFor));
    }
  }
  if (!reader.done()) throw new Error("stream reader did not reach the end of the file");
  return { profile, stats, chunk_count: chunks, metadata, messages };
}

async function main() {
  await ready();
  if (process.argv[3] === "--stream") {
    const r = streamRead(process.argv[2]);
    console.log(JSON.stringify({
      profile: r.profile,
      message_count: r.stats ? Number(r.stats.messageCount) : null,
      chunk_count: r.chunk_count,
      metadata: r.metadata,
      messages: r.messages,
    }));
    return;
  }
  const reader = await mcap.McapIndexedReader.Initialize({ readable: fileReadable(process.argv[2]), decompressHandlers });
  const decoderFor = readerCache();
  const messages = [];
  for await (const m of reader.readMessages()) {
    const channel = reader.channelsById.get(m.channelId);
    const schema = reader.schemasById.get(channel.schemaId);
    messages.push(describe(channel, schema, m, decoderFor));
  }
  const metadata = {};
  for await (const md of reader.readMetadata()) metadata[md.name] = Object.fromEntries(md.metadata);
  const stats = reader.statistics;
  console.log(JSON.stringify({
    profile: reader.header.profile,
    message_count: stats ? Number(stats.messageCount) : null,
    channel_message_counts: stats ? Object.fromEntries([...stats.channelMessageCounts].map(([k, v]) => [k, Number(v)])) : null,
    chunk_count: reader.chunkIndexes.length,
    metadata,
    messages,
  }));
}

main().catch((e) => {
  console.error(`read_decode: ${e.stack || e}`);
  process.exit(1);
});

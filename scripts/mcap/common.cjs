// Shared helpers of the node reference tools: load the pinned packages from
// third_party/npm, open a file as an @mcap/core IReadable, decompress chunks,
// and turn decoded ROS messages into plain JSON (typed arrays -> arrays,
// bigint -> number) so C++ can compare them field by field.
"use strict";
const fs = require("fs");
const path = require("path");
const { createRequire } = require("module");

const npmDir = path.resolve(__dirname, "../../third_party/npm");
const npmRequire = createRequire(path.join(npmDir, "package.json"));

const mcap = npmRequire("@mcap/core");
const { parse } = npmRequire("@foxglove/rosmsg");
const { MessageReader, MessageWriter } = npmRequire("@foxglove/rosmsg2-serialization");
const zstd = npmRequire("@foxglove/wasm-zstd");
const lz4wasm = npmRequire("@foxglove/wasm-lz4");
const lz4js = npmRequire("lz4js");

// Both wasm modules load asynchronously.
async function ready() {
  await zstd.isLoaded;
  await lz4wasm.isLoaded;
}

const decompressHandlers = {
  zstd: (data, size) => zstd.decompress(data, Number(size)),
  lz4: (data, size) => lz4wasm(data, Number(size)),
};

// IReadable over a file descriptor (positioned reads, no whole-file buffer).
function fileReadable(file) {
  const fd = fs.openSync(file, "r");
  const size = BigInt(fs.fstatSync(fd).size);
  return {
    size: async () => size,
    read: async (offset, length) => {
      const buf = new Uint8Array(Number(length));
      fs.readSync(fd, buf, 0, buf.length, Number(offset));
      return buf;
    },
  };
}

function plain(value) {
  if (typeof value === "bigint") return Number(value);
  if (ArrayBuffer.isView(value)) return Array.from(value, plain);
  if (Array.isArray(value)) return value.map(plain);
  if (value && typeof value === "object") {
    const out = {};
    for (const [k, v] of Object.entries(value)) out[k] = plain(v);
    return out;
  }
  return value;
}

// One MessageReader per schema, built from the schema text in the file.
function readerCache() {
  const readers = new Map();
  return (schema) => {
    let r = readers.get(schema.id);
    if (!r) {
      const text = new TextDecoder().decode(schema.data);
      r = new MessageReader(parse(text, { ros2: true }));
      readers.set(schema.id, r);
    }
    return r;
  };
}

module.exports = { mcap, parse, MessageReader, MessageWriter, zstd, lz4js, ready, decompressHandlers, fileReadable, plain, readerCache };

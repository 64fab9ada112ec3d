"""Writes reference MCAP files with the official Python `mcap` writer, their
messages CDR-encoded by `mcap-ros2-support` from the .msg text sensvla embeds
(DEFS.json: {type: ros2msg schema text}), messages of every SPEC §2 topic
(mcap_common.sample_messages). The Python twin of
scripts/mcap/write_reference.cjs, in the same layouts:
  zstd.mcap, lz4.mcap, stored.mcap  mcap_ros2.writer.Writer (chunked, full summary)
  unchunked.mcap                    mcap.writer.Writer, no chunks, summary
  no_summary.mcap                   chunked zstd, no summary, no indexes
  unchunked_no_summary.mcap         neither chunks nor summary
The last three use mcap.writer.Writer directly (mcap_ros2's Writer has no
such options) with the encoder mcap_ros2's Writer itself uses.
expected.json holds, per layout, every message in write order: topic,
schema, log_time, publish_time (log_time + 5), sequence (per topic from 0),
the CDR bytes as hex and the message as plain JSON.

  mcap_write.py OUT_DIR DEFS.json [ROUNDS]
"""

import json
import os
import sys

from mcap.well_known import SchemaEncoding
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.writer import Writer as Ros2Writer

sys.dont_write_bytecode = True  # importing mcap_common leaves no __pycache__ in the tree
from mcap_common import fail, sample_messages

LAYOUTS = {
    "zstd": ("ros2", CompressionType.ZSTD),
    "lz4": ("ros2", CompressionType.LZ4),
    "stored": ("ros2", CompressionType.NONE),
    "unchunked": ("plain", dict(use_chunking=False)),
    "no_summary": ("plain", dict(compression=CompressionType.ZSTD, index_types=IndexType.NONE,
                                 repeat_channels=False, repeat_schemas=False, use_statistics=False,
                                 use_summary_offsets=False)),
    "unchunked_no_summary": ("plain", dict(use_chunking=False, index_types=IndexType.NONE,
                                           repeat_channels=False, repeat_schemas=False, use_statistics=False,
                                           use_summary_offsets=False)),
}


def for_writer(message):
    """uint8[] as bytes (the writer's fast path); everything else as is."""
    if isinstance(message, dict):
        return {k: (bytes(v) if k == "data" and isinstance(v, list) else for_writer(v)) for k, v in message.items()}
    if isinstance(message, list):
        return [for_writer(v) for v in message]
    return message


def write_layout(path, kind, options, defs, samples):
    encoders = {}
    sequences = {}
    expected = []
    with open(path, "wb") as f:
        if kind == "ros2":
            writer = Ros2Writer(f, chunk_size=2048, compression=options)
            schemas = {}
        else:
            writer = McapWriter(f, chunk_size=2048, **options)
            writer.start(profile="ros2", library="python mcap reference")
            schema_ids, channel_ids = {}, {}
        for topic, msgtype, log_time, message in samples:
            if msgtype not in encoders:
                encoders[msgtype] = serialize_dynamic(msgtype, defs[msgtype])[msgtype]
                if kind == "ros2":
                    schemas[msgtype] = writer.register_msgdef(msgtype, defs[msgtype])
                else:
                    schema_ids[msgtype] = writer.register_schema(msgtype, SchemaEncoding.ROS2, defs[msgtype].encode())
            sequence = sequences.get(topic, 0)
            sequences[topic] = sequence + 1
            data = encoders[msgtype](for_writer(message))
            if kind == "ros2":
                writer.write_message(topic, schemas[msgtype], for_writer(message), log_time=log_time,
                                     publish_time=log_time + 5, sequence=sequence)
            else:
                if topic not in channel_ids:
                    channel_ids[topic] = writer.register_channel(topic, "cdr", schema_ids[msgtype])
                writer.add_message(channel_ids[topic], log_time, data, log_time + 5, sequence)
            expected.append({"topic": topic, "schema": msgtype, "log_time": log_time, "publish_time": log_time + 5,
                             "sequence": sequence, "cdr": data.hex(), "message": message})
        writer.add_metadata("sensvla", {"scenario": "driving", "seed": "9"})
        writer.finish()
    return expected


def main():
    if len(sys.argv) not in (3, 4):
        raise ValueError("usage: mcap_write.py OUT_DIR DEFS.json [ROUNDS]")
    out, defs_path = sys.argv[1], sys.argv[2]
    rounds = int(sys.argv[3]) if len(sys.argv) == 4 else 12
    with open(defs_path) as f:
        defs = json.load(f)
    os.makedirs(out, exist_ok=True)
    samples = sample_messages(rounds, seed=36)
    expected = {}
    for name, (kind, options) in LAYOUTS.items():
        expected[name] = write_layout(os.path.join(out, f"{name}.mcap"), kind, options, defs, samples)
    with open(os.path.join(out, "expected.json"), "w") as f:
        json.dump(expected, f)


if __name__ == "__main__":
    try:
        main()
    except Exception as e:
        fail("mcap_write", e)

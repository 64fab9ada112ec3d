"""Writes reference rosbag2 bags with `rosbags`' writer and its MCAP storage
plugin, messages of every SPEC §2 topic (mcap_common.sample_messages) built
as rosbags message objects and CDR-encoded by rosbags' serialiser. Standard
types come from rosbags' own ROS 2 Humble typestore (its definitions, not
ours); sensvla_msgs/msg/LoaderCommand is registered from the definition
sensvla embeds (DEFS.json: {type: ros2msg schema text}, own part only).
  OUT_DIR/stored/stored.mcap   chunks stored
  OUT_DIR/zstd/zstd.mcap       chunks zstd-compressed (compression mode "storage")
each beside its metadata.yaml. expected.json holds, per bag, every message
in write order: topic, schema, log_time, publish_time and sequence (rosbags
writes log_time and 0), the CDR bytes as hex and the message as plain JSON.

  rosbags_write.py OUT_DIR DEFS.json [ROUNDS]
"""

import json
import os
import sys

import numpy as np
from rosbags.interfaces import Nodetype
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

sys.dont_write_bytecode = True  # importing mcap_common leaves no __pycache__ in the tree
from mcap_common import fail, sample_messages

NUMPY = {"bool": np.bool_, "uint8": np.uint8, "int8": np.int8, "uint16": np.uint16, "int16": np.int16,
         "uint32": np.uint32, "int32": np.int32, "uint64": np.uint64, "int64": np.int64,
         "float32": np.float32, "float64": np.float64}


def build(store, msgtype, value):
    """A rosbags message object of `msgtype` from its plain dict."""
    fields = store.fielddefs[msgtype][1]
    return store.types[msgtype](**{name: build_field(store, desc, value[name]) for name, desc in fields})


def build_field(store, desc, value):
    nodetype, detail = desc
    if nodetype == Nodetype.BASE:
        return value
    if nodetype == Nodetype.NAME:
        return build(store, detail, value)
    element, _ = detail  # ARRAY or SEQUENCE
    if element[0] == Nodetype.BASE and element[1][0] in NUMPY:
        return np.array(value, dtype=NUMPY[element[1][0]])
    return [build_field(store, element, v) for v in value]


def main():
    if len(sys.argv) not in (3, 4):
        raise ValueError("usage: rosbags_write.py OUT_DIR DEFS.json [ROUNDS]")
    out, defs_path = sys.argv[1], sys.argv[2]
    rounds = int(sys.argv[3]) if len(sys.argv) == 4 else 12
    with open(defs_path) as f:
        defs = json.load(f)
    store = get_typestore(Stores.ROS2_HUMBLE)
    own = defs["sensvla_msgs/msg/LoaderCommand"].split("\n" + "=" * 80 + "\n")[0]
    store.register(get_types_from_msg(own, "sensvla_msgs/msg/LoaderCommand"))
    samples = sample_messages(rounds, seed=37)
    expected = {}
    os.makedirs(out, exist_ok=True)
    for name, mode in (("stored", None), ("zstd", CompressionMode.STORAGE)):
        writer = Writer(os.path.join(out, name), version=9, storage_plugin=StoragePlugin.MCAP)
        if mode is not None:
            writer.set_compression(mode, CompressionFormat.ZSTD)
        connections = {}
        expected[name] = []
        with writer:
            for topic, msgtype, log_time, message in samples:
                if topic not in connections:
                    connections[topic] = writer.add_connection(topic, msgtype, typestore=store)
                data = store.serialize_cdr(build(store, msgtype, message), msgtype)
                writer.write(connections[topic], log_time, data)
                expected[name].append({"topic": topic, "schema": msgtype, "log_time": log_time,
                                       "publish_time": log_time, "sequence": 0, "cdr": bytes(data).hex(),
                                       "message": message})
    with open(os.path.join(out, "expected.json"), "w") as f:
        json.dump(expected, f)


if __name__ == "__main__":
    try:
        main()
    except Exception as e:
        fail("rosbags_write", e)

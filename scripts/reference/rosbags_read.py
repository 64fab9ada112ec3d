"""Reads an MCAP file (or a rosbag2 directory) with `rosbags`: its MCAP
storage reader through rosbags.highlevel.AnyReader, which registers every
message type from the ros2msg schema text embedded in the file (our
sensvla_msgs/msg/LoaderCommand included) in an empty typestore, and its CDR
deserialiser. Prints one JSON document: message_count, start_time, end_time,
topics ({topic: {type, count}}) and, per message in rosbags' order
(timestamp), topic, schema, log_time and the decoded message
(mcap_common.plain; rosbags gives neither publish time nor sequence).

  rosbags_read.py PATH [--digest-over N]
"""

import argparse
import json
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader

sys.dont_write_bytecode = True  # importing mcap_common leaves no __pycache__ in the tree
from mcap_common import fail, plain


def main():
    p = argparse.ArgumentParser()
    p.add_argument("path")
    p.add_argument("--digest-over", type=int, default=None)
    args = p.parse_args()
    with AnyReader([Path(args.path)]) as reader:
        store = reader.typestore

        def fields_of(message):
            return [name for name, _ in store.fielddefs[message.__msgtype__][1]]

        messages = []
        for connection, timestamp, raw in reader.messages():
            decoded = reader.deserialize(raw, connection.msgtype)
            messages.append({
                "topic": connection.topic,
                "schema": connection.msgtype,
                "log_time": timestamp,
                "message": plain(decoded, fields_of, args.digest_over),
            })
        topics = {t: {"type": info.msgtype, "count": info.msgcount} for t, info in reader.topics.items()}
        doc = {"message_count": reader.message_count, "start_time": reader.start_time,
               "end_time": reader.end_time, "topics": topics, "messages": messages}
    json.dump(doc, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    try:
        main()
    except Exception as e:
        fail("rosbags_read", e)

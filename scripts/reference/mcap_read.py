"""Reads an MCAP file with the official Python `mcap` reader and decodes every
message with `mcap-ros2-support` (mcap_ros2.decoder.DecoderFactory, which
builds its CDR decoders from the ros2msg schema text embedded in the file),
CRCs validated. The Python twin of scripts/mcap/read_decode.cjs, printing the
same JSON document: profile, library, message_count, channel_message_counts,
chunk_count, metadata, attachments (name, media type, times, length, SHA-256
and, where the summary indexes the record, whether its CRC is written and
holds) and, per message (log-time order; file order with --stream), topic,
schema, schema_encoding, message_encoding, log_time, publish_time, sequence
and the decoded message (mcap_common.plain).

  mcap_read.py FILE.mcap [--stream] [--digest-over N]

--stream reads with NonSeekingReader (one pass in file order, as a pipe would)
instead of the indexed SeekingReader; --digest-over N replaces uint8[] fields
longer than N bytes by their length and SHA-256.
"""

import argparse
import hashlib
import json
import sys
import zlib

from mcap.reader import NonSeekingReader, SeekingReader
from mcap.records import Attachment, ChunkIndex, Header, Metadata, Statistics
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

sys.dont_write_bytecode = True  # importing mcap_common leaves no __pycache__ in the tree
from mcap_common import fail, plain


def fields_of(message):
    return message.__slots__


def describe_attachment(a, raw=None):
    # The library skips attachment CRCs. With the record's raw bytes (from
    # the summary's attachment index) zlib checks it: the CRC-32 of the
    # record's fields before it, i.e. after opcode and length (9 bytes).
    crc_ok = None
    if raw is not None:
        crc = int.from_bytes(raw[-4:], "little")
        crc_ok = crc != 0 and zlib.crc32(raw[9:-4]) == crc
    return {"name": a.name, "media_type": a.media_type, "log_time": a.log_time, "create_time": a.create_time,
            "length": len(a.data), "sha256": hashlib.sha256(a.data).hexdigest(), "crc_ok": crc_ok}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("file")
    p.add_argument("--stream", action="store_true")
    p.add_argument("--digest-over", type=int, default=None)
    args = p.parse_args()
    with open(args.file, "rb") as f:
        reader_class = NonSeekingReader if args.stream else SeekingReader
        reader = reader_class(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        messages = []
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            messages.append({
                "topic": channel.topic,
                "schema": schema.name,
                "schema_encoding": schema.encoding,
                "message_encoding": channel.message_encoding,
                "log_time": message.log_time,
                "publish_time": message.publish_time,
                "sequence": message.sequence,
                "message": plain(decoded, fields_of, args.digest_over),
            })
        metadata, attachments = {}, []
        if not args.stream:
            header = reader.get_header()
            summary = reader.get_summary()
            stats = summary.statistics if summary else None
            chunks = len(summary.chunk_indexes) if summary else 0
            for m in reader.iter_metadata():
                metadata[m.name] = dict(m.metadata)
            indexes = summary.attachment_indexes if summary else []
            for k, a in enumerate(reader.iter_attachments()):
                raw = None
                if k < len(indexes):
                    f.seek(indexes[k].offset)
                    raw = f.read(indexes[k].length)
                attachments.append(describe_attachment(a, raw))
    if args.stream:
        # A non-seeking reader answers one query only: header, metadata and
        # statistics come from a pass of the library's record stream reader.
        header, stats, chunks = None, None, 0
        with open(args.file, "rb") as f:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Attachment):
                    attachments.append(describe_attachment(record))
                elif isinstance(record, Header):
                    header = record
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Statistics):
                    stats = record
                elif isinstance(record, ChunkIndex):
                    chunks += 1
    json.dump({
        "profile": header.profile,
        "library": header.library,
        "message_count": stats.message_count if stats else None,
        "channel_message_counts": ({str(k): v for k, v in stats.channel_message_counts.items()}
                                   if stats else None),
        "chunk_count": chunks,
        "metadata": metadata,
        "attachments": attachments,
        "messages": messages,
    }, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    try:
        main()
    except Exception as e:
        fail("mcap_read", e)

"""sensvla.io.read_mcap: an MCAP recording's messages, decoded by the C++
reader and CDR codecs (src/io) into dicts.

Each message is ``{"topic", "log_time_ns", "publish_time_ns", "type",
"message"}`` with ``message`` the decoded fields (nested dicts and lists;
byte payloads as ``bytes``), in log-time order.
"""
from . import _native


def read_mcap(path, topics=None, *, start_ns=0, end_ns=None, with_problems=False):
    """Messages of `path` (only `topics` when given) with start_ns <= log time <= end_ns.

    with_problems: return (messages, problems), problems being the
    (file offset, message) pairs of damage the reader recovered from.
    """
    if isinstance(topics, str):
        topics = [topics]
    end = (1 << 64) - 1 if end_ns is None else int(end_ns)
    out = _native.read_mcap(str(path), list(topics or []), int(start_ns), end)
    if with_problems:
        return out["messages"], out["problems"]
    return out["messages"]

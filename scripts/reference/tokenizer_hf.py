"""Hugging Face `tokenizers` (the Rust library) as the reference for our Qwen3
tokenizer's parity test (tests/text/test_tokenizer_hf_parity.cpp).

Reads JSON lines on stdin and writes one JSON line per input line on stdout:

  encode:       a string              -> its ids (no special tokens added; the
                                         added tokens in the text are still cut out)
  decode:       an array of ids       -> [decode(ids), decode(ids, skip_special_tokens=True)]
  pretokenize:  a string              -> the words of the pre-tokeniser after NFC,
                                         as raw UTF-8 (for diagnosing a mismatch)

  python tokenizer_hf.py TOKENIZER_JSON encode|decode|pretokenize < in.jsonl

Output is ASCII JSON (non-ASCII escaped), so no encoding question arises on
the way back.
"""
import json
import os
import sys

# One thread: the answers do not depend on it, and the machine is shared.
os.environ.setdefault("RAYON_NUM_THREADS", "1")
os.environ.setdefault("TOKENIZERS_PARALLELISM", "false")

import tokenizers  # noqa: E402  (after the thread settings)

# The byte-level alphabet (GPT-2's): printable Latin-1 bytes stand for
# themselves, the others are shifted to U+0100 onwards.
_printable = list(range(ord("!"), ord("~") + 1)) + list(range(0xA1, 0xAC + 1)) + list(range(0xAE, 0xFF + 1))
_shifted = [b for b in range(256) if b not in _printable]
BYTE_OF_CHAR = {chr(b): b for b in _printable}
BYTE_OF_CHAR.update({chr(0x100 + i): b for i, b in enumerate(_shifted)})


def word_text(spelled):
    raw = bytes(BYTE_OF_CHAR[c] for c in spelled)
    return raw.decode("utf-8", errors="surrogateescape")


def main():
    if len(sys.argv) != 3 or sys.argv[2] not in ("encode", "decode", "pretokenize"):
        sys.exit("usage: tokenizer_hf.py TOKENIZER_JSON encode|decode|pretokenize < in.jsonl")
    tokenizer = tokenizers.Tokenizer.from_file(sys.argv[1])
    values = [json.loads(line) for line in sys.stdin.read().split("\n") if line]
    out = []
    if sys.argv[2] == "encode":
        for encoding in tokenizer.encode_batch(values, add_special_tokens=False):
            out.append(encoding.ids)
    elif sys.argv[2] == "decode":
        for ids in values:
            out.append([tokenizer.decode(ids, skip_special_tokens=False), tokenizer.decode(ids, skip_special_tokens=True)])
    else:
        for text in values:
            normalized = tokenizer.normalizer.normalize_str(text)
            out.append([word_text(w) for w, _ in tokenizer.pre_tokenizer.pre_tokenize_str(normalized)])
    sys.stdout.write("".join(json.dumps(v) + "\n" for v in out))


if __name__ == "__main__":
    main()

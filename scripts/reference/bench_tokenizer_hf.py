"""Times Hugging Face `tokenizers` (the Rust library, one thread) on the
documents of a JSON-lines file, for bench_tokenizer's same-run comparison.

Prints one JSON object: the library's version, tokenizer.json load time
(first and best of LOADS), and for `encode` one string at a time and for
`encode_batch` over all documents the best pass's wall and CPU seconds, with
the token count and an FNV-1a checksum of all ids (so the C++ side can
confirm that both produced the same ids).

  python bench_tokenizer_hf.py TOKENIZER_JSON DOCS.jsonl [PASSES] [LOADS]
"""
import json
import os
import platform
import sys
import time

# One thread, set before the library starts its pool: the comparison is
# single-thread against single-thread.
os.environ["RAYON_NUM_THREADS"] = "1"
os.environ["TOKENIZERS_PARALLELISM"] = "false"

import tokenizers  # noqa: E402  (after the thread settings)


def fnv1a(ids_lists):
    h, count = 0x811C9DC5, 0
    for ids in ids_lists:
        for i in ids:
            h = ((h ^ i) * 0x01000193) & 0xFFFFFFFF
        count += len(ids)
    return h, count


def timed(fn, passes):
    """Best wall and CPU seconds of `passes` calls, the first call's wall time, the last result."""
    best = best_cpu = float("inf")
    first = 0.0
    result = None
    for p in range(passes):
        cpu0, t0 = time.process_time(), time.perf_counter()
        result = fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
        if p == 0:
            first = wall
        best, best_cpu = min(best, wall), min(best_cpu, cpu)
    return {"seconds": best, "cpu_seconds": best_cpu, "first_seconds": first}, result


def main():
    if len(sys.argv) < 3:
        sys.exit("usage: bench_tokenizer_hf.py TOKENIZER_JSON DOCS.jsonl [PASSES] [LOADS]")
    path, docs_path = sys.argv[1], sys.argv[2]
    passes = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    loads = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    with open(docs_path, encoding="utf-8") as f:
        docs = [json.loads(line) for line in f if line.strip()]

    load, tokenizer = timed(lambda: tokenizers.Tokenizer.from_file(path), loads)
    single, encodings = timed(lambda: [tokenizer.encode(d, add_special_tokens=False) for d in docs], passes)
    batch, batch_encodings = timed(lambda: tokenizer.encode_batch(docs, add_special_tokens=False), passes)

    checksum, tokens = fnv1a(e.ids for e in encodings)
    batch_checksum, batch_tokens = fnv1a(e.ids for e in batch_encodings)
    print(json.dumps({
        "name": "tokenizers",
        "version": tokenizers.__version__,
        "python": platform.python_version(),
        "bytes": sum(len(d.encode("utf-8")) for d in docs),
        "docs": len(docs),
        "tokens": tokens,
        "checksum": checksum,
        "batch_same_ids": batch_checksum == checksum and batch_tokens == tokens,
        "load_seconds": load["seconds"],
        "load_cpu_seconds": load["cpu_seconds"],
        "first_load_seconds": load["first_seconds"],
        "encode": single,
        "encode_batch": batch,
    }))


if __name__ == "__main__":
    main()

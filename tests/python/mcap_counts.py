#!/usr/bin/env python3
"""Message counts of MCAP files with the reference Python `mcap` reader, for the
`irfront-log recover` test. For every PATH prints one JSON line:
{"path", "streamed": messages read front to back until the first incomplete or broken
record (what a cut file still holds), "indexed": messages read through the summary and
indexes with make_reader in file order (null when that fails), "digests": a short
hash of each of those messages (topic + data), "metadata": metadata names, "error": the
first error of the front-to-back read, or null}.
"""
import hashlib
import json
import sys

from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader


def streamed(path):
    n = 0
    err = None
    try:
        with open(path, "rb") as f:
            for rec in StreamReader(f, skip_magic=False, emit_chunks=False,
                                    validate_crcs=True).records:
                if isinstance(rec, Message):
                    n += 1
    except Exception as e:  # noqa: BLE001 - a cut file ends in some error
        err = f"{type(e).__name__}: {e}"
    return n, err


def indexed(path):
    try:
        with open(path, "rb") as f:
            r = make_reader(f)
            digests = [hashlib.sha1(c.topic.encode() + m.data).hexdigest()[:12]
                       for _, c, m in r.iter_messages(log_time_order=False)]
            return digests, sorted(m.name for m in r.iter_metadata())
    except Exception:  # noqa: BLE001
        return None, None


def main():
    for p in sys.argv[1:]:
        n, err = streamed(p)
        digests, meta = indexed(p)
        print(json.dumps({"path": p, "streamed": n,
                          "indexed": None if digests is None else len(digests),
                          "digests": digests, "metadata": meta, "error": err}))


if __name__ == "__main__":
    main()

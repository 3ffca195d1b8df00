#!/usr/bin/env python3
"""Reads an irfront MCAP log with the reference Python `mcap` reader and prints a JSON
summary: messages per topic, schema names/encodings, metadata names, attachments, every
/irfront/diagnostics message (in order), foxglove.Log lines, and decoded image facts
(PNG signature + IHDR size, foxglove.RawImage width/height/encoding/step/topic/frame_id
via mcap-protobuf-support).

--truncated reads a file whose writer was killed (no summary/footer): it streams the
records in order and stops at the first incomplete one (everything up to the last
complete chunk is returned).
"""
import argparse
import json
import struct
import sys

from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Schema


def png_size(data):
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    assert data[12:16] == b"IHDR"
    w, h, depth, color = struct.unpack(">IIBB", data[16:26])
    return [w, h, depth, color]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("--truncated", action="store_true")
    a = ap.parse_args()

    from mcap_protobuf.decoder import DecoderFactory

    factory = DecoderFactory()
    schemas, channels = {}, {}
    out = {"topics": {}, "schemas": {}, "metadata": [], "attachments": [], "png": [],
           "raw": [], "logs": [], "diagnostics": [], "truncated_at_error": None,
           "summary_burst": []}
    decoders = {}

    def on_message(msg):
        ch = channels[msg.channel_id]
        out["topics"][ch.topic] = out["topics"].get(ch.topic, 0) + 1
        sch = schemas.get(ch.schema_id)
        if ch.message_encoding == "protobuf":
            if ch.schema_id not in decoders:
                decoders[ch.schema_id] = factory.decoder_for("protobuf", sch)
            m = decoders[ch.schema_id](msg.data)
            if sch.name == "foxglove.CompressedImage":
                out["png"].append(png_size(m.data) + [m.format])
            elif sch.name == "foxglove.RawImage":
                assert len(m.data) == m.step * m.height
                out["raw"].append([m.width, m.height, m.encoding, m.step, ch.topic, m.frame_id])
            elif sch.name == "foxglove.Log":
                out["logs"].append([m.level, m.message])
        elif ch.message_encoding == "json":
            v = json.loads(msg.data)
            if ch.topic == "/irfront/burst/summary":
                out["summary_burst"].append([v["burst"], v["n_frames"], v["t_start_s"]])
            elif ch.topic == "/irfront/diagnostics":
                out["diagnostics"].append(v)

    def on_record(r):
        if isinstance(r, Schema):
            schemas[r.id] = r
            out["schemas"][r.name] = r.encoding
        elif isinstance(r, Channel):
            channels[r.id] = r
        elif isinstance(r, Message):
            on_message(r)
        elif isinstance(r, Metadata):
            out["metadata"].append(r.name)
        elif isinstance(r, Attachment):
            out["attachments"].append([r.name, r.media_type, len(r.data)])

    with open(a.path, "rb") as f:
        reader = StreamReader(f, skip_magic=False, emit_chunks=True, validate_crcs=True)
        try:
            for r in reader.records:
                if isinstance(r, Chunk):
                    for inner in breakup_chunk(r, validate_crc=True):
                        on_record(inner)
                else:
                    on_record(r)
        except Exception as e:  # noqa: BLE001 - a killed writer leaves a torn record
            if not a.truncated:
                raise
            out["truncated_at_error"] = type(e).__name__
    print(json.dumps(out))


if __name__ == "__main__":
    sys.exit(main())

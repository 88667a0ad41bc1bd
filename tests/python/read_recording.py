#!/usr/bin/env python3
"""Reads a `sim record` MCAP file with the PyPI `mcap` package and prints a JSON summary.

Used by sim-core/sim/tests/record_study/record_replay.rs; also a worked example of reading a recording
without any sim-core code: the field layout comes from the ROS 2 .msg schema stored in the
file itself (docs/recording.md), each message is a 4-byte CDR header and then the fields
little-endian, no padding.

    python3 read_recording.py FILE            # the standard (seeking) reader
    python3 read_recording.py FILE --stream   # the streaming reader

A cut file (the recorder killed: no summary, no footer, maybe half a record at the end)
reads too, in either mode: the seeking reader cannot find its footer, so the file is read
with the streaming reader in file order (`log_time_order=False`: sorting by log time would
read to the end first and lose every message to the error there), and the error at the cut
is caught and reported in "error" after every message before it.
"""

import json
import struct
import sys

from mcap.reader import NonSeekingReader, make_reader

PRIM = {"uint32": "I", "int32": "i", "uint64": "Q", "float64": "d", "uint8": "B"}


def layout(schema_text):
    """[(name, count, struct format)] from the .msg text."""
    fields = []
    for line in schema_text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ty, name = line.split()[:2]
        count = 1
        if "[" in ty:
            ty, n = ty[:-1].split("[")
            count = int(n)
        fields.append((name, count, PRIM[ty]))
    return fields


def decoder(schema_text):
    fields = layout(schema_text)
    fmt = "<" + "".join(f"{c}{p}" for _, c, p in fields)
    size = struct.calcsize(fmt)

    def decode(data):
        if len(data) != size + 4 or data[:4] != b"\x00\x01\x00\x00":
            raise ValueError(f"{len(data)} bytes, expected CDR_LE header + {size}")
        values = struct.unpack(fmt, data[4:])
        out, i = {}, 0
        for name, count, _ in fields:
            out[name] = values[i] if count == 1 else list(values[i : i + count])
            i += count
        return out

    return decode, size


def records(data, at, end):
    """(opcode, body start, body length) of the records wholly inside data[at:end]."""
    while at + 9 <= end:
        op = data[at]
        (length,) = struct.unpack_from("<Q", data, at + 1)
        if at + 9 + length > end:
            return
        yield op, at + 9, length
        if op == 0x02:  # footer
            return
        at += 9 + length


def chunk_records(data, start):
    """The records of the chunk whose body starts at `start`, decompressed."""
    _, _, usize, _, clen = struct.unpack_from("<QQQIi", data, start)
    compression = data[start + 32 : start + 32 + clen].decode()
    (size,) = struct.unpack_from("<Q", data, start + 32 + clen)
    body = data[start + 40 + clen : start + 40 + clen + size]
    if compression == "zstd":
        import zstandard  # a dependency of the `mcap` package

        body = zstandard.ZstdDecompressor().decompress(body, max_output_size=usize)
    elif compression:
        raise ValueError(f"chunk compression {compression!r}")
    return compression, body


def complete_message_records(path):
    """Message records (opcode 0x05) wholly inside the file, by plain record framing, and
    inside the chunks (opcode 0x06) wholly inside it, decompressed; and the chunks'
    compressions."""
    with open(path, "rb") as f:
        data = f.read()
    n, compressions = 0, {}
    for op, start, length in records(data, 8, len(data)):
        if op == 0x05:
            n += 1
        elif op == 0x06:
            compression, body = chunk_records(data, start)
            compressions[compression] = compressions.get(compression, 0) + 1
            n += sum(1 for op, _, _ in records(body, 0, len(body)) if op == 0x05)
    return n, compressions


def open_reader(f, stream, **kwargs):
    """(reader, log_time_order, why the seeking reader was not used or None)."""
    if not stream:
        reader = make_reader(f, **kwargs)
        try:
            reader.get_summary()  # raises on a file without a footer (a cut file)
            return reader, True, None
        except Exception as e:
            why = f"no summary ({type(e).__name__}: {e}): read in file order"
        f.seek(0)
        return NonSeekingReader(f, **kwargs), False, why
    return NonSeekingReader(f, **kwargs), False, None


def ros2_check(path, decoders, topics):
    """The messages decoded by a ROS 2 .msg + CDR decoder (what Foxglove does), compared
    field by field with the plain struct decoding; skipped without `mcap-ros2-support`."""
    try:
        from mcap_ros2.decoder import DecoderFactory
    except ImportError as e:
        return {"ros2_decoder": f"unavailable: {e}"}
    checked, mismatches, error = 0, 0, None
    with open(path, "rb") as f:
        reader, _, _ = open_reader(f, False, decoder_factories=[DecoderFactory()])
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=[t for t in topics if t.endswith(("/command", "/state"))],
                log_time_order=False,
            ):
                plain = decoders[schema.id][0](message.data)
                for name, value in plain.items():
                    got = getattr(decoded, name)
                    got = list(got) if isinstance(value, list) else got
                    if got != value and not (value != value and got != got):  # NaN == NaN
                        mismatches += 1
                checked += 1
        except Exception as e:  # a cut file ends with an error after its last record
            error = f"{type(e).__name__}: {e}"
    out = {"ros2_decoder": "mcap_ros2", "ros2_checked": checked, "ros2_mismatches": mismatches}
    if error:
        out["ros2_error"] = error
    return out


def main():
    path = sys.argv[1]
    stream = "--stream" in sys.argv
    out = {"channels": {}, "metadata": {}, "error": None}
    decoders = {}
    states = []
    with open(path, "rb") as f:
        reader, log_time_order, why = open_reader(f, stream)
        if why:
            out["summary_error"] = why
        try:
            # A streaming reader in file order: sorting by log time would read a cut file
            # to its end first.
            for schema, channel, message in reader.iter_messages(log_time_order=log_time_order):
                c = out["channels"].setdefault(
                    channel.topic,
                    {
                        "schema": schema.name if schema else None,
                        "schema_encoding": schema.encoding if schema else None,
                        "message_encoding": channel.message_encoding,
                        "type_name": channel.metadata.get("type_name"),
                        "count": 0,
                    },
                )
                c["count"] += 1
                if schema is None:
                    # Schemaless: the solver's full state snapshots (`sim-snapshot`, their
                    # own bytes, docs/recording.md), counted, not decoded here.
                    continue
                if schema.encoding == "jsonschema":
                    # Foxglove's JSON channels: the last of each kept, decoded.
                    if schema.id not in decoders:
                        json.loads(schema.data)  # the schema is JSON
                        decoders[schema.id] = (json.loads, 0)
                    msg = json.loads(message.data)
                    last = out.setdefault("json_last", {})
                    if schema.name == "foxglove.SceneUpdate" and schema.name not in last:
                        out["scene_first"] = msg
                    last[schema.name] = {"log_time": message.log_time, "message": msg}
                    continue
                if schema.id not in decoders:
                    decoders[schema.id] = decoder(schema.data.decode())
                msg = decoders[schema.id][0](message.data)
                if channel.topic.endswith("/state"):
                    states.append((msg["seq"], msg["step_count"], msg["q"][0], msg["sim_time"]))
        except Exception as e:  # a cut file ends with an error after its last record
            out["error"] = f"{type(e).__name__}: {e}"
    if not stream:
        with open(path, "rb") as f:
            try:
                reader, _, _ = open_reader(f, False)
                for meta in reader.iter_metadata():
                    out["metadata"][meta.name] = dict(meta.metadata)
            except Exception as e:  # a cut file: the metadata before the cut are kept
                out["metadata_error"] = f"{type(e).__name__}: {e}"
        out.update(ros2_check(path, decoders, list(out["channels"])))
        with open(path, "rb") as f:
            try:
                summary = make_reader(f).get_summary()
                out["summary"] = {
                    "chunk_indexes": len(summary.chunk_indexes),
                    "chunk_compressions": sorted({c.compression for c in summary.chunk_indexes}),
                    "message_index_offsets": sum(
                        len(c.message_index_offsets) for c in summary.chunk_indexes
                    ),
                    "statistics_messages": summary.statistics.message_count,
                }
            except Exception as e:
                out["summary_error"] = f"{type(e).__name__}: {e}"
    out["messages"] = sum(c["count"] for c in out["channels"].values())
    out["complete_message_records"], out["chunk_compression"] = complete_message_records(path)
    if states:
        seqs = [s[0] for s in states]
        out["state_first_seq"] = seqs[0]
        out["state_last_seq"] = seqs[-1]
        out["state_last_step_count"] = states[-1][1]
        out["state_last_q0_bits"] = struct.unpack("<Q", struct.pack("<d", states[-1][2]))[0]
        out["state_seq_increasing"] = all(b > a for a, b in zip(seqs, seqs[1:]))
    print(json.dumps(out))


if __name__ == "__main__":
    main()

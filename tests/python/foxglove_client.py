#!/usr/bin/env python3
"""A Foxglove WebSocket client (PyPI `websockets`) for `sim foxglove`, written from
Foxglove's ws-protocol spec (v1) alone, with no sim-core code: connects with the
subprotocol `foxglove.websocket.v1`, reads the `serverInfo` and `advertise` ops, subscribes
to the channels whose topics end in the given suffixes, decodes the binary message frames
(opcode 0x01, u32 LE subscription id, u64 LE log time ns, JSON) for SECONDS and prints one
JSON object on stdout.

Used by sim-core/sim/tests/record_study/foxglove_live.rs.

    python3 foxglove_client.py ws://127.0.0.1:8765 SECONDS tf signals [scene]
"""

import asyncio
import json
import struct
import sys
import time

import websockets

SUBPROTOCOL = "foxglove.websocket.v1"


async def main(url, seconds, suffixes):
    out = {"subprotocol": None, "server_info": None, "channels": [], "frames": [], "errors": []}
    async with websockets.connect(
        url, subprotocols=[SUBPROTOCOL], max_size=16 * 1024 * 1024, open_timeout=10
    ) as ws:
        out["subprotocol"] = ws.subprotocol
        channels = None
        # serverInfo, then advertise (text ops).
        while channels is None:
            m = json.loads(await asyncio.wait_for(ws.recv(), 10))
            if m["op"] == "serverInfo":
                out["server_info"] = m
            elif m["op"] == "advertise":
                channels = m["channels"]
        out["channels"] = [
            {k: c[k] for k in ("id", "topic", "encoding", "schemaName", "schemaEncoding")}
            | {"schema_is_json": isinstance(json.loads(c["schema"]), dict)}
            for c in channels
        ]
        subs = {}
        for k, suffix in enumerate(suffixes):
            for c in channels:
                if c["topic"].endswith("/" + suffix):
                    subs[100 + k] = c
        await ws.send(json.dumps({
            "op": "subscribe",
            "subscriptions": [{"id": i, "channelId": c["id"]} for i, c in subs.items()],
        }))
        start = time.monotonic()
        while (left := seconds - (time.monotonic() - start)) > 0:
            try:
                m = await asyncio.wait_for(ws.recv(), left)
            except asyncio.TimeoutError:
                break
            if isinstance(m, str):
                op = json.loads(m)
                if op.get("op") == "status":
                    out["errors"].append(op)
                continue
            if m[0] != 0x01:
                out["errors"].append({"opcode": m[0]})
                continue
            sub, log_time = struct.unpack_from("<IQ", m, 1)
            c = subs.get(sub)
            if c is None:
                out["errors"].append({"unknown subscription": sub})
                continue
            out["frames"].append({
                "topic": c["topic"],
                "log_time": log_time,
                "wall": time.monotonic() - start,
                "message": json.loads(m[13:].decode("utf-8")),
            })
        # A bad request is answered by a status and changes nothing.
        await ws.send("{not json")
        try:
            while True:
                m = await asyncio.wait_for(ws.recv(), 2)
                if isinstance(m, str) and json.loads(m).get("op") == "status":
                    out["bad_request_status"] = json.loads(m)
                    break
        except asyncio.TimeoutError:
            pass
    return out


if __name__ == "__main__":
    url, seconds = sys.argv[1], float(sys.argv[2])
    print(json.dumps(asyncio.run(main(url, seconds, sys.argv[3:]))))

#!/usr/bin/env python3
"""Independent CAN peer for the io-bridge tests: frames encoded by cantools from our DBC,
sent and received by python-can (slcan interface or candump log writer).

  can_peer.py log OUT.log               a candump -L log of a scripted valve sequence with
                                        bad frames mixed in; prints the expected commands
  can_peer.py every                     every signal of every message of the DBC at its
                                        minimum, maximum, middle and each named value,
                                        encoded by cantools with strict range checks; prints
                                        the frames and what they decode to (JSON)
  can_peer.py slcan PORT --seconds S    python-can slcan bus on PORT: sends valve 1 extend
                                        at --flow % every 100 ms (plus bad frames), receives
                                        the bridge's estimated flow, prints a JSON summary
"""
import argparse
import json
import os
import sys
import time

import can
import cantools

DBC = os.path.join(os.path.dirname(__file__), "..", "..", "io-bridge", "dbc", "iso11783_aux_valves.dbc")
db = cantools.database.load_file(DBC)


def command(valve, flow, state, fail_safe="Block", extended=None, source=0x80):
    """A cantools-encoded auxiliary valve command as a python-can Message."""
    m = db.get_message_by_name(f"AV{valve:02d}C")
    ext = extended is not None
    data = m.encode({
        "PortFlow": min(flow, 100.0),
        "ResolutionMode": "ExtendedValid" if ext else "StandardOnly",
        "ValveState": state,
        "FailSafeMode": fail_safe,
        "PortFlowExtended": extended if ext else 0,
    })
    arb = (m.frame_id & ~0xFF) | source
    return can.Message(arbitration_id=arb, is_extended_id=True, data=data)


def bad_frames():
    """Frames the bridge must reject: wrong DLC, unknown PGN, out-of-range flow, reserved
    state, an 11-bit frame."""
    good = command(1, 50, "Extend")
    short = can.Message(arbitration_id=good.arbitration_id, is_extended_id=True, data=good.data[:5])
    # PGN 0xFEF1 (cruise control/vehicle speed): a valid J1939 PGN this bridge does not read.
    unknown = can.Message(arbitration_id=0x18FEF100, is_extended_id=True, data=bytes(8))
    over = bytearray(good.data)
    over[0] = 0xFE  # error indicator: not a flow
    reserved = bytearray(good.data)
    reserved[2] = (reserved[2] & 0xF0) | 0x07
    std = can.Message(arbitration_id=0x123, is_extended_id=False, data=bytes(8))
    return [
        ("wrong_dlc", short),
        ("unknown_pgn", unknown),
        ("out_of_range", can.Message(arbitration_id=good.arbitration_id, is_extended_id=True, data=bytes(over))),
        ("reserved", can.Message(arbitration_id=good.arbitration_id, is_extended_id=True, data=bytes(reserved))),
        ("not_extended", std),
    ]


def write_log(path):
    """Valve 1 extend 60 %, a burst of bad frames, valve 2 retract at 25 % in extended
    resolution, valve 1 float, valve 1 block."""
    t = 1700000000.0
    steps = []
    expected = []
    with can.CanutilsLogWriter(path, channel="can0") as w:
        def put(msg):
            nonlocal t
            msg.timestamp = t
            w.on_message_received(msg)
            t += 0.01
        put(command(1, 60, "Extend"))
        expected.append({1: 0.6})
        for kind, m in bad_frames():
            put(m)
            steps.append(kind)
        put(command(2, 25.0, "Retract", extended=25.0))
        expected.append({1: 0.6, 2: -0.25})
        put(command(1, 60, "Float"))
        expected.append({1: 0.0, 2: -0.25})
        put(command(1, 0, "Block"))
        expected.append({1: 0.0, 2: -0.25})
    print(json.dumps({"expected": expected, "bad": steps}))


def slcan(port, seconds, flow, period):
    bus = can.Bus(interface="slcan", channel=port, bitrate=250000, sleep_after_open=0.05)
    sent = 0
    bad_sent = 0
    feedback = []
    start = time.monotonic()
    next_send = start
    try:
        while time.monotonic() - start < seconds:
            now = time.monotonic()
            if now >= next_send:
                bus.send(command(1, flow, "Extend"))
                sent += 1
                if sent % 5 == 0:
                    for _, m in bad_frames():
                        bus.send(m)
                        bad_sent += 1
                next_send += period
            msg = bus.recv(timeout=0.005)
            if msg is None or not msg.is_extended_id:
                continue
            pgn = (msg.arbitration_id >> 8) & 0x3FFFF
            if 0xFE10 <= pgn <= 0xFE1F:
                m = db.get_message_by_name(f"AV{pgn - 0xFE10:02d}EF")
                d = m.decode(msg.data, decode_choices=False)
                d["valve"] = pgn - 0xFE10
                d["source"] = msg.arbitration_id & 0xFF
                d["t"] = time.monotonic() - start
                feedback.append(d)
    finally:
        bus.shutdown()
    print(json.dumps({"sent": sent, "bad_sent": bad_sent, "feedback": feedback}))


COMMAND_BASE = {
    "PortFlow": 50.0,
    "ResolutionMode": "StandardOnly",
    "ValveState": "Extend",
    "FailSafeMode": "Block",
    "PortFlowExtended": 0.0,
}


def signal_values(sig):
    """Minimum, middle, maximum and every named value of a signal."""
    vals = []
    if sig.minimum is not None and sig.maximum is not None:
        vals += [sig.minimum, (sig.minimum + sig.maximum) / 2, sig.maximum]
    vals += [str(c) for c in (sig.choices or {}).values()]
    return vals


def every():
    """Each signal of each message set to each of its values, the rest at a nominal
    command; encoded with strict=True (cantools refuses a value outside the DBC's range)."""
    cases = []
    encoded = 0
    for m in db.messages:
        for sig in m.signals:
            for v in signal_values(sig):
                if m.name.endswith("C"):
                    values = dict(COMMAND_BASE)
                else:
                    values = {s.name: (s.minimum if s.minimum is not None else 0) for s in m.signals}
                values[sig.name] = v
                if sig.name == "PortFlowExtended":
                    values["ResolutionMode"] = "ExtendedValid"
                data = m.encode(values, strict=True)
                encoded += 1
                if not m.name.endswith("C"):
                    continue
                d = m.decode(data, decode_choices=False)
                raw = m.decode(data, decode_choices=False, scaling=False)
                # A command: a flow byte 0..250 (254 error, 255 not available are not flows)
                # and, for the enumerated fields, a value the DBC names (others are reserved).
                named = all(
                    raw[n] in db.get_message_by_name(m.name).get_signal_by_name(n).choices
                    for n in ("ResolutionMode", "ValveState", "FailSafeMode")
                )
                std_ok = raw["PortFlow"] <= 250 and named
                ext = raw["ResolutionMode"] == 1 and raw["PortFlowExtended"] != 65535
                flow = d["PortFlowExtended"] if ext else d["PortFlow"]
                cases.append({
                    "message": m.name,
                    "signal": sig.name,
                    "value": v,
                    "id": m.frame_id,
                    "data": data.hex(),
                    "accepted": bool(std_ok),
                    "flow": flow,
                    "extended": bool(ext),
                    "state": int(raw["ValveState"]),
                    "fail_safe": int(raw["FailSafeMode"]),
                })
    print(json.dumps({"encoded": encoded, "messages": len(db.messages), "cases": cases}))


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="cmd", required=True)
    lg = sub.add_parser("log")
    lg.add_argument("out")
    sub.add_parser("every")
    sl = sub.add_parser("slcan")
    sl.add_argument("port")
    sl.add_argument("--seconds", type=float, default=3.0)
    sl.add_argument("--flow", type=float, default=60.0)
    sl.add_argument("--period", type=float, default=0.1)
    a = p.parse_args()
    if a.cmd == "log":
        write_log(a.out)
    elif a.cmd == "every":
        every()
    else:
        slcan(a.port, a.seconds, a.flow, a.period)


if __name__ == "__main__":
    sys.exit(main())

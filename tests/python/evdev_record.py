#!/usr/bin/env python3
"""Writes recorded evdev streams (the kernel's struct input_event, 64-bit: two longs for the
timeval, u16 type, u16 code, s32 value, little-endian) for a pair of Logitech Extreme 3D Pro
sticks, with Python's struct module.

  evdev_record.py OUTDIR [--seconds S]

left.bin : at rest (512, 512), slider at 0 (full throttle), one trigger press.
right.bin: pulled back to ABS_Y 1023 over 0.2 s and held (boom up in the ISO pattern), with
           one sample out of range (1100) and a SYN_DROPPED burst whose values must be ignored.
Prints a JSON summary.
"""
import json
import os
import struct
import sys

EV_SYN, EV_KEY, EV_ABS = 0, 1, 3
SYN_REPORT, SYN_DROPPED = 0, 3
ABS_X, ABS_Y, ABS_THROTTLE = 0, 1, 6
BTN_TRIGGER = 0x120
T0 = 1_700_000_000.0


def rec(t, typ, code, value):
    sec = int(t)
    usec = int(round((t - sec) * 1e6))
    return struct.pack("<qqHHi", sec, usec, typ, code, value)


def main():
    out = sys.argv[1]
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 and sys.argv[2] == "--seconds" else 2.0
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "left.bin"), "wb") as f:
        t = T0
        f.write(rec(t, EV_ABS, ABS_X, 512) + rec(t, EV_ABS, ABS_Y, 512) + rec(t, EV_ABS, ABS_THROTTLE, 0) + rec(t, EV_SYN, SYN_REPORT, 0))
        t += 0.05
        f.write(rec(t, EV_KEY, BTN_TRIGGER, 1) + rec(t, EV_SYN, SYN_REPORT, 0))
        t += 0.05
        f.write(rec(t, EV_KEY, BTN_TRIGGER, 0) + rec(t, EV_SYN, SYN_REPORT, 0))
    reports = 0
    with open(os.path.join(out, "right.bin"), "wb") as f:
        t = T0 + 0.01
        f.write(rec(t, EV_ABS, ABS_X, 512) + rec(t, EV_ABS, ABS_Y, 512) + rec(t, EV_SYN, SYN_REPORT, 0))
        reports += 1
        for i in range(1, 11):
            t += 0.02
            f.write(rec(t, EV_ABS, ABS_Y, 512 + (1023 - 512) * i // 10) + rec(t, EV_SYN, SYN_REPORT, 0))
            reports += 1
        t += 0.02
        f.write(rec(t, EV_ABS, ABS_Y, 1100) + rec(t, EV_SYN, SYN_REPORT, 0))  # out of range
        reports += 1
        t += 0.02
        # Buffer overrun: the kernel says SYN_DROPPED; these values are stale, up to the report.
        f.write(rec(t, EV_SYN, SYN_DROPPED, 0) + rec(t, EV_ABS, ABS_Y, 0) + rec(t, EV_SYN, SYN_REPORT, 0))
        t += 0.02
        f.write(rec(t, EV_ABS, ABS_Y, 1023) + rec(t, EV_SYN, SYN_REPORT, 0))
        reports += 1
        # Held still: the kernel reports nothing more; one last report at the end.
        t = T0 + seconds
        f.write(rec(t, EV_ABS, ABS_Y, 1022) + rec(t, EV_SYN, SYN_REPORT, 0))
        reports += 1
    print(json.dumps({"right_reports": reports, "left_reports": 3}))


if __name__ == "__main__":
    main()

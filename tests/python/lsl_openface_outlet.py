"""Sends the rows of an OpenFace CSV over LSL with pylsl, as OpenFace bridges do, for the
LSL tests.

Usage: python3 lsl_openface_outlet.py NAME FILE.csv RATE_HZ TIMEOUT_S

Opens an outlet NAME (type OpenFace, one double64 channel per column, labelled with the
column names in desc/channels), waits up to TIMEOUT_S for an inlet, then pushes every
row at RATE_HZ (kept to the clock), stamped with pylsl.local_clock(), prints how many it pushed, and keeps
the outlet open a second longer.
"""

import sys
import time

import pylsl


def main(name, path, rate, timeout):
    with open(path) as f:
        lines = [line.strip() for line in f if line.strip()]
    labels = [c.strip() for c in lines[0].split(",")]
    rows = [[float(v) for v in line.split(",")] for line in lines[1:]]
    info = pylsl.StreamInfo(name, "OpenFace", len(labels), rate, "double64", "test-bridge")
    channels = info.desc().append_child("channels")
    for label in labels:
        channels.append_child("channel").append_child_value("label", label)
    outlet = pylsl.StreamOutlet(info)
    if not outlet.wait_for_consumers(timeout):
        print("no consumer", flush=True)
        return 1
    start = time.monotonic()
    for i, row in enumerate(rows):
        outlet.push_sample(row, pylsl.local_clock())
        # Paced by the clock, not by sleeps that add up.
        time.sleep(max(0.0, start + (i + 1) / rate - time.monotonic()))
    print(f"pushed {len(rows)}", flush=True)
    time.sleep(1.0)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])))

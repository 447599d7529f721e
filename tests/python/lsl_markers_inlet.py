"""Receives the markers of an LSL stream with pylsl, for the LSL tests.

Usage: python3 lsl_markers_inlet.py NAME COUNT TIMEOUT_S

Resolves the stream NAME, prints `ready` once its inlet is open, then one JSON line per
marker received: [time stamp, text, pylsl.local_clock() on arrival], until COUNT markers
came or TIMEOUT_S passed; then the inlet's time_correction().
"""

import json
import sys

import pylsl


def main(name, count, timeout):
    found = pylsl.resolve_byprop("name", name, 1, timeout)
    if not found:
        print(json.dumps({"error": f"no stream {name}"}), flush=True)
        return 1
    inlet = pylsl.StreamInlet(found[0])
    inlet.open_stream(timeout)
    print("ready", flush=True)
    received = 0
    deadline = pylsl.local_clock() + timeout
    while received < count and pylsl.local_clock() < deadline:
        sample, stamp = inlet.pull_sample(timeout=0.5)
        if sample is None:
            continue
        print(json.dumps([stamp, sample[0], pylsl.local_clock()]), flush=True)
        received += 1
    print(json.dumps({"time_correction": inlet.time_correction(timeout)}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3])))

"""Receives LSL streams with pylsl, for the LSL tests and the LSL bench.

Usage: python3 lsl_inlet.py TIMEOUT_S ENDS NAME...

Resolves every stream NAME (waiting up to TIMEOUT_S for each), opens an inlet on each
(the first NAME last, so the others are connected once it is), prints one line
{"time_correction": {name: seconds}} and then `ready`. Then
prints one JSON line per sample received: [name, time stamp, values, pylsl.local_clock()
on arrival], until the first stream has sent ENDS markers of an episode's end (an
`episode_end` event) and the others a half second more, or TIMEOUT_S passed.
"""

import json
import sys
import time

import pylsl


def main(timeout, ends, names):
    inlets = {}
    corrections = {}
    for name in reversed(names):
        found = pylsl.resolve_byprop("name", name, 1, timeout)
        if not found:
            print(json.dumps({"error": f"no stream {name}"}), flush=True)
            return 1
        inlet = pylsl.StreamInlet(found[0])
        # Measured before the stream is opened: its outlet may start pushing then.
        corrections[name] = inlet.time_correction(timeout)
        inlet.open_stream(timeout)
        inlets[name] = inlet
    print(json.dumps({"time_correction": corrections}), flush=True)
    print("ready", flush=True)
    seen_ends = 0
    deadline = pylsl.local_clock() + timeout
    stop = None
    while pylsl.local_clock() < (stop or deadline):
        got = False
        for name in names:
            # One stream is waited on; several are polled in turn.
            wait = 0.1 if len(names) == 1 else 0.0
            sample, stamp = inlets[name].pull_sample(timeout=wait)
            if sample is None:
                continue
            got = True
            print(json.dumps([name, stamp, sample, pylsl.local_clock()]), flush=True)
            if name == names[0] and '"event":"episode_end"' in str(sample[0]):
                seen_ends += 1
                if seen_ends >= ends and stop is None:
                    stop = pylsl.local_clock() + 0.5
        if not got and len(names) > 1:
            time.sleep(0.001)
    return 0 if seen_ends >= ends else 1


if __name__ == "__main__":
    sys.exit(main(float(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]))

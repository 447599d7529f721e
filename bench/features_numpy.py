"""`empathic features` in numpy: an OpenFace CSV's pooled feature frames.

A straightforward numpy implementation of the feature pipeline (docs/reactions.md:
baseline pose, rotation windows, nod and shake with their spectra, max pooling over 5
frames, a pooled frame every S rows), for the speed comparison beside
`cargo bench --bench streaming`, which runs it on the same file in the same run:

    python bench/features_numpy.py FILE.csv [--stride 5] [--face 0] [--out FILE] [--quiet]

It writes what `empathic features` writes (the same columns and values; numbers in
Python's notation) to stdout or --out, and its wall time, rows/s and peak resident
memory to stderr (--quiet: the features are computed and formatted, then thrown away,
and nothing is said). `--compare FEATURES.csv` checks the values against a file
`empathic features` wrote instead (to 1e-9 relative).
"""

import argparse
import resource
import sys
import time

import numpy as np

AU_C = ["AU01_c", "AU02_c", "AU04_c", "AU05_c", "AU06_c", "AU07_c", "AU09_c", "AU10_c",
        "AU12_c", "AU14_c", "AU15_c", "AU17_c", "AU20_c", "AU23_c", "AU25_c", "AU26_c",
        "AU28_c", "AU45_c"]
AU_R = ["AU01_r", "AU02_r", "AU04_r", "AU05_r", "AU06_r", "AU07_r", "AU09_r", "AU10_r",
        "AU12_r", "AU14_r", "AU15_r", "AU17_r", "AU20_r", "AU23_r", "AU25_r", "AU26_r",
        "AU45_r"]
POSE = ["pose_Tx", "pose_Ty", "pose_Tz", "pose_Rx", "pose_Ry", "pose_Rz"]
NEEDED = ["frame", "timestamp", "confidence", "success"] + AU_C + AU_R + POSE
POOL = 5
BASELINE_FRAMES = 25
HISTORY = 50
SPECTRUM = HISTORY // 2 + 1
FAU = len(AU_C) + len(AU_R)


def read(path, face):
    """The needed columns of the rows of face `face`, one row per data row."""
    with open(path, encoding="utf-8-sig") as f:
        header = [name.strip() for name in f.readline().split(",")]
    missing = [name for name in NEEDED if name not in header]
    if missing:
        sys.exit(f"{path}: missing columns {', '.join(missing)}")
    columns = [header.index(name) for name in NEEDED]
    if "face_id" in header:
        columns.append(header.index("face_id"))
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=columns, ndmin=2)
    if "face_id" in header:
        data = data[data[:, -1] == face, :-1]
    return data


def head_motion(pose):
    """The 54 head-motion values of each tracked frame, from its 6 pose values."""
    out = np.zeros((len(pose), 2 + 2 * SPECTRUM))
    baseline = np.zeros(6)
    pitch = np.zeros(HISTORY)
    yaw = np.zeros(HISTORY)
    nods, shakes = [], []
    for n, p in enumerate(pose):
        if n < BASELINE_FRAMES:
            baseline = pose[: n + 1].mean(axis=0)
        rx, ry = p[3] - baseline[3], p[4] - baseline[4]
        if n == 0:
            pitch[:] = rx
            yaw[:] = ry
        else:
            pitch[n % HISTORY] = rx
            yaw[n % HISTORY] = ry
        nod, shake = rx - pitch.mean(), ry - yaw.mean()
        nods = (nods + [nod])[-HISTORY:]
        shakes = (shakes + [shake])[-HISTORY:]
        out[n, 0] = 10 * nod * nod
        out[n, 1] = 10 * shake * shake
        nod_spectrum = np.fft.rfft(nods).real
        shake_spectrum = np.fft.rfft(shakes).real
        out[n, 2 : 2 + len(nod_spectrum)] = nod_spectrum
        out[n, 2 + SPECTRUM : 2 + SPECTRUM + len(shake_spectrum)] = shake_spectrum
    return out


def features(data, stride):
    """`(frame numbers, pooled frames)`: a pooled frame after every `stride`-th data row
    once a frame was tracked, the maximum over the last 5 frame vectors (an untracked row
    repeating the newest), intensities binarised at 1."""
    tracked = data[:, 3] >= 0.5
    if not tracked.any():
        return np.zeros(0), np.zeros((0, FAU + 2 + 2 * SPECTRUM))
    vectors = np.zeros((len(data), FAU + 2 + 2 * SPECTRUM))
    vectors[tracked, :FAU] = data[tracked, 4 : 4 + FAU]
    vectors[tracked, FAU:] = head_motion(data[tracked, 4 + FAU :])
    first = int(np.argmax(tracked))
    # Each row's vector is that of the last tracked row up to it.
    last_tracked = np.maximum.accumulate(np.where(tracked, np.arange(len(data)), 0))
    vectors = vectors[last_tracked]
    rows = np.arange(first, len(data))
    rows = rows[rows % stride == 0]
    pooled = np.stack(
        [vectors[max(first, row - POOL + 1) : row + 1].max(axis=0) for row in rows]
    ) if len(rows) else np.zeros((0, vectors.shape[1]))
    pooled[:, len(AU_C) : FAU] = (pooled[:, len(AU_C) : FAU] >= 1.0).astype(float)
    return data[rows, 0].astype(np.int64), pooled


def names():
    return (AU_C + AU_R + ["nod_energy", "shake_energy"]
            + [f"nod_fft_{k}" for k in range(SPECTRUM)]
            + [f"shake_fft_{k}" for k in range(SPECTRUM)])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("file")
    parser.add_argument("--stride", type=int, default=5)
    parser.add_argument("--face", type=int, default=0)
    parser.add_argument("--out", help="where to write the features (default: stdout)")
    parser.add_argument("--compare", help="a CSV `empathic features` wrote, to check against")
    parser.add_argument("--quiet", action="store_true", help="no figures on stderr, no output")
    args = parser.parse_args()
    start = time.perf_counter()
    data = read(args.file, args.face)
    frames, pooled = features(data, args.stride)
    if args.compare:
        theirs = np.loadtxt(args.compare, delimiter=",", skiprows=1, ndmin=2)
        same = theirs.shape == (len(frames), 1 + pooled.shape[1]) and (
            np.array_equal(theirs[:, 0], frames)
            and np.allclose(theirs[:, 1:], pooled, rtol=1e-9, atol=1e-12))
        print(f"{args.compare}: {'the same' if same else 'DIFFERENT'} features", file=sys.stderr)
        sys.exit(0 if same else 1)
    out = open(args.out or "/dev/null", "w") if args.out or args.quiet else sys.stdout
    out.write("frame," + ",".join(names()) + "\n")
    for frame, values in zip(frames, pooled):
        out.write(f"{frame}," + ",".join(repr(float(v)) for v in values) + "\n")
    out.flush()
    if args.quiet:
        return
    seconds = time.perf_counter() - start
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"numpy {np.__version__}: {len(data)} rows, {len(frames)} pooled frames in "
          f"{seconds:.2f} s ({len(data) / seconds:.0f} rows/s), peak RSS {peak_mib:.1f} MiB",
          file=sys.stderr)


if __name__ == "__main__":
    main()

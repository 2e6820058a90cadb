#!/usr/bin/env python3
"""Writes example labelled series for `feedlab import`: three correlated channels at
10 Hz with a `;` delimiter and ISO timestamps; three anomaly-free training files and
three test files with injected level shifts, spikes and drifts (label 1 inside them).

Usage: python3 scripts/example-series.py OUT_DIR
"""
import datetime
import math
import os
import random
import sys


def write(path, n, seed, injected):
    rng = random.Random(seed)
    start = datetime.datetime(2026, 12, 14, 9, 0, 0)
    with open(path, "w") as f:
        f.write("timestamp;pressure;flow;temperature;label\n")
        for i in range(n):
            t = i / 10.0
            phase = 2 * math.pi * t / 6.4
            s = math.sin(phase)
            v = [s + 0.05 * rng.gauss(0, 1), 0.8 * s + 0.3 * math.cos(phase) + 0.05 * rng.gauss(0, 1), -0.5 * s + 0.05 * rng.gauss(0, 1)]
            label = 0
            for kind, begin, length in injected:
                if begin <= i < begin + length:
                    label = 1
                    if kind == "level_shift":
                        v[0] += 1.0
                    elif kind == "spike":
                        v[1] += 3.0
                    else:
                        v[2] += 1.5 * (i - begin) / length
            stamp = (start + datetime.timedelta(seconds=t)).isoformat(sep=" ", timespec="milliseconds")
            f.write(f"{stamp};{v[0]!r};{v[1]!r};{v[2]!r};{label}\n")


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out/example-series"
    os.makedirs(out, exist_ok=True)
    for k in range(3):
        write(os.path.join(out, f"normal_{k}.csv"), 1200, 10 + k, [])
    for k, kind in enumerate(["level_shift", "spike", "drift"]):
        length = 4 if kind == "spike" else 40
        write(os.path.join(out, f"test_{k}_{kind}.csv"), 600, 20 + k, [(kind, 150, length), (kind, 420, length)])
    print(f"wrote 6 files to {out}")


if __name__ == "__main__":
    main()

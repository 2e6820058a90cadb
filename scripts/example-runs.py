#!/usr/bin/env python3
"""Writes example multi-run data for `feedlab import --train-rows 400`, shaped like a
test-rig benchmark: 16 runs (one CSV each) of 8 correlated sensors at 1 Hz, each run at
its own operating point with its own sensor offsets and a slow drift, 1,000 rows per
run, the first 400 anomaly-free. After row 400 each run has two anomalies (label 1
inside) of a size that is small against the run-to-run offsets: a level shift on two
sensors, a broken correlation (one sensor stops following the process), a noise burst,
or a ramp.

Usage: python3 scripts/example-runs.py OUT_DIR [SEED]
"""
import math
import os
import random
import sys

SENSORS = 8
ROWS = 1000
TRAIN_ROWS = 400
NOISE = 0.1
# How the 3 slow process variables reach the 8 sensors.
MIX = [
    [1.0, 0.0, 0.0], [0.8, 0.3, 0.0], [0.0, 1.0, 0.0], [0.2, 0.9, 0.1],
    [0.0, 0.0, 1.0], [0.5, 0.0, 0.7], [0.3, 0.3, 0.3], [-0.6, 0.4, 0.2],
]
KINDS = ["level_shift", "correlation_break", "noise_burst", "ramp"]


def run(path, rng, run_index):
    offsets = [rng.gauss(0.0, 2.0) for _ in range(SENSORS)]
    gains = [rng.uniform(0.7, 1.3) for _ in range(SENSORS)]
    drift = [rng.gauss(0.0, 0.1) / ROWS for _ in range(SENSORS)]
    periods = [rng.uniform(60, 200) for _ in range(3)]
    phases = [rng.uniform(0, 2 * math.pi) for _ in range(3)]
    anomalies = []
    for k in range(2):
        kind = KINDS[(2 * run_index + k) % len(KINDS)]
        begin = rng.randint(TRAIN_ROWS + 30 + 280 * k, TRAIN_ROWS + 250 + 280 * k)
        anomalies.append((kind, begin, rng.randint(30, 80), rng.sample(range(SENSORS), 2)))
    with open(path, "w") as f:
        f.write("time_s," + ",".join(f"s{c}" for c in range(SENSORS)) + ",label\n")
        for i in range(ROWS):
            process = [math.sin(2 * math.pi * i / p + ph) for p, ph in zip(periods, phases)]
            v = [offsets[c] + gains[c] * sum(m * x for m, x in zip(MIX[c], process)) + drift[c] * i + rng.gauss(0, NOISE) for c in range(SENSORS)]
            label = 0
            for kind, begin, length, (a, b) in anomalies:
                if begin <= i < begin + length:
                    label = 1
                    if kind == "level_shift":
                        v[a] += 0.5
                        v[b] -= 0.5
                    elif kind == "correlation_break":
                        v[a] = offsets[a] + rng.gauss(0, NOISE)
                    elif kind == "noise_burst":
                        v[a] += rng.gauss(0, 5 * NOISE)
                        v[b] += rng.gauss(0, 5 * NOISE)
                    else:
                        v[a] += 1.0 * (i - begin) / length
            f.write(f"{i}," + ",".join(f"{x:.5f}" for x in v) + f",{label}\n")


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out/example-runs"
    rng = random.Random(int(sys.argv[2]) if len(sys.argv) > 2 else 2026)
    os.makedirs(out, exist_ok=True)
    for r in range(16):
        run(os.path.join(out, f"run_{r:02d}.csv"), rng, r)
    print(f"wrote 16 runs to {out}")


if __name__ == "__main__":
    main()

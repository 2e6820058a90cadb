#!/usr/bin/env python3
"""AUCs of a study's cached folds under evaluation protocol version 1, beside version 2.

Version 1 (before 2026-12-16) swept c over at most 200 quantiles of each execution's
*whole-window* statistic while counting an anomalous execution as detected only from its
onset on; version 2 uses each execution's statistic from its onset (the exact
Mann-Whitney AUC). Run on the same cached margins, the two differ by the protocol alone:

    python3 scripts/protocol-v1-auc.py out/experiments/paper_table1

Prints one line per (input, method): version 1, version 2, difference.
"""
import json
import math
import sys
from pathlib import Path

K = 2


def num(v):
    # Non-finite margins: null (older caches) or "inf", "-inf", "NaN"; -inf is what
    # RANDOM uses where it never alarms.
    if v is None:
        return -math.inf
    return float(v) if isinstance(v, str) else v


def kth(values, k=K):
    values = [num(v) for v in values]
    if any(math.isnan(v) for v in values):
        return math.nan
    s = sorted(values, reverse=True)
    return s[k - 1] if len(s) >= k else -math.inf


def alarm(o, c):
    from_s = o["onset_s"] if o["anomaly_type"] is not None else None
    over = 0
    for t, v in zip(o["margins"]["time_s"], o["margins"]["margin"]):
        if (from_s is None or t >= from_s) and num(v) > c:
            over += 1
            if over >= K:
                return True
    return False


def v1_auc(outcomes, sweep_points=200):
    stats = sorted({kth(o["margins"]["margin"]) for o in outcomes if math.isfinite(kth(o["margins"]["margin"]))})
    cs = [math.inf]
    if stats:
        n = min(max(sweep_points, 2), len(stats))
        for i in reversed(range(n)):
            s = stats[i * (len(stats) - 1) // max(n - 1, 1)]
            cs.append(s - 1e-9 * max(abs(s), 1.0))
    cs.append(-math.inf)
    p = max(sum(o["anomaly_type"] is not None for o in outcomes), 1)
    q = max(sum(o["anomaly_type"] is None for o in outcomes), 1)
    pts = []
    for c in cs:
        tp = sum(o["anomaly_type"] is not None and alarm(o, c) for o in outcomes)
        fp = sum(o["anomaly_type"] is None and alarm(o, c) for o in outcomes)
        pts.append((fp / q, tp / p))
    pts.append((1.0, 1.0))
    pts.sort()
    return sum((b[0] - a[0]) * (a[1] + b[1]) / 2 for a, b in zip(pts, pts[1:]))


def v2_auc(outcomes):
    def stat(o):
        from_s = o["onset_s"] if o["anomaly_type"] is not None else None
        return kth([v for t, v in zip(o["margins"]["time_s"], o["margins"]["margin"]) if from_s is None or t >= from_s])
    pos = [stat(o) for o in outcomes if o["anomaly_type"] is not None]
    neg = [stat(o) for o in outcomes if o["anomaly_type"] is None]
    wins = sum(1.0 if a > b else 0.5 if a == b else 0.0 for a in pos for b in neg)
    return wins / (len(pos) * len(neg))


def main():
    folds = Path(sys.argv[1]) / "folds"
    pooled = {}
    for f in sorted(folds.glob("*.json")):
        r = json.loads(f.read_text())
        inp = f.name.split("-")[0]
        for method, outcomes in r["outcomes"].items():
            pooled.setdefault((inp, method), []).extend(outcomes)
    print(f"{'input':<10} {'method':<16} {'v1':>7} {'v2':>7} {'v2-v1':>7}")
    for (inp, method), outcomes in sorted(pooled.items()):
        a, b = v1_auc(outcomes), v2_auc(outcomes)
        print(f"{inp:<10} {method:<16} {a:7.4f} {b:7.4f} {b - a:+7.4f}")


if __name__ == "__main__":
    main()

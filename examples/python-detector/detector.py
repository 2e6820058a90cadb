#!/usr/bin/env python3
"""A small external detector for `feedlab evaluate`: a progress-binned Gaussian band.

For each fold of the folds file it fits, on the fold's training executions only, the mean
and spread of every raw signal in bins of time since the feeding window began, and scores
each step of the fold's test executions by the mean squared z over the signals. Its own
threshold (the optional column) is the 95th percentile, over the training executions, of
each execution's highest score: an in-sample choice, kept simple for the example.

Every fold is treated alike, including the cross-fit folds (`calibrates` not null): their
test rows are normal executions of training people, scored by a model fitted without
them, and `feedlab evaluate` chooses each study fold's c on them, as for its own methods;
the own threshold is reported beside it.

It reads no label: the folds file's `train` rows are already the normal executions.

    detector.py FOLDS.parquet DATASET_DIR SCORES.parquet
"""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

BIN_S = 0.35  # width of a progress bin, s
FEEDING = ("approach", "retreat")  # the phases the study scores


def feeding_steps(dataset: Path) -> tuple[pd.DataFrame, list[str]]:
    signals = [s["name"] for s in json.loads((dataset / "manifest.json").read_text())["signals"]]
    steps = pd.read_parquet(dataset / "steps", columns=["execution_id", "time_s", "phase", *signals])
    steps = steps[steps["phase"].isin(FEEDING)].copy()
    start = steps.groupby("execution_id")["time_s"].transform("min")
    steps["bin"] = ((steps["time_s"] - start) / BIN_S).astype(int)
    return steps, signals


def fit(train: pd.DataFrame, signals: list[str]):
    x = train[signals].to_numpy()
    centre, scale = x.mean(axis=0), x.std(axis=0) + 1e-9
    z = pd.DataFrame((x - centre) / scale, columns=signals, index=train.index)
    z["bin"] = train["bin"].to_numpy()
    last = int(z["bin"].max())
    mean = z.groupby("bin")[signals].mean().reindex(range(last + 1)).ffill().to_numpy()
    spread = z.groupby("bin")[signals].std().reindex(range(last + 1)).ffill().fillna(1.0).to_numpy() + 1e-3
    return centre, scale, mean, spread, last


def score(model, steps: pd.DataFrame, signals: list[str]) -> np.ndarray:
    centre, scale, mean, spread, last = model
    z = (steps[signals].to_numpy() - centre) / scale
    b = np.minimum(steps["bin"].to_numpy(), last)
    return (((z - mean[b]) / spread[b]) ** 2).mean(axis=1)


def main(folds_path: str, dataset: str, out: str) -> None:
    folds = pd.read_parquet(folds_path)
    steps, signals = feeding_steps(Path(dataset))
    parts = []
    for fold, rows in folds.groupby("fold"):
        ids = lambda role: rows.loc[rows["role"] == role, "execution_id"]
        train = steps[steps["execution_id"].isin(ids("train"))]
        test = steps[steps["execution_id"].isin(ids("test"))].sort_values(["execution_id", "time_s"])
        model = fit(train, signals)
        train_peaks = pd.Series(score(model, train, signals), index=train.index).groupby(train["execution_id"]).max()
        threshold = float(np.quantile(train_peaks, 0.95))
        parts.append(pd.DataFrame({
            "fold": fold,
            "execution_id": test["execution_id"].to_numpy(),
            "time_s": test["time_s"].to_numpy(),
            "margin": score(model, test, signals),
            "threshold": threshold,
        }))
        print(f"fold {fold}: fitted on {train['execution_id'].nunique()} executions, scored {test['execution_id'].nunique()}", file=sys.stderr)
    pd.concat(parts).to_parquet(out, index=False)


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])

#!/usr/bin/env bash
# Redraws every picture in docs/src/pictures/ (PNG and SVG) from the runs they show: the paper
# studies' results.json (`feedlab report`, nothing re-run), the datasets in out/
# (`feedlab inspect`), the quick model's scores, and the example series (imported and
# studied here, about a minute). Run the studies first (README: Table I).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
feedlab="${CARGO_TARGET_DIR:-target}/debug/feedlab"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
both() { cp "$1.png" "docs/src/pictures/$2.png"; cp "$1.svg" "docs/src/pictures/$2.svg"; }

"$feedlab" report out/experiments/paper_table1/results.json --out "$tmp/paper" >/dev/null
for p in roc_raw17 roc_features4 difficulty_raw17 difficulty_features4 severity_raw17 thresholds_raw17 thresholds_features4; do
  both "$tmp/paper/$p" "paper_$p"
done
"$feedlab" report out/experiments/paper_table1_ideal/results.json --out "$tmp/ideal" >/dev/null
for p in roc_raw17 difficulty_raw17; do both "$tmp/ideal/$p" "paper_ideal_$p"; done

"$feedlab" inspect out/paper --plot "$tmp/anomalies.png" >/dev/null && both "$tmp/anomalies" anomalies
"$feedlab" inspect out/paper --raw --plot "$tmp/anomalies_raw17.png" >/dev/null && both "$tmp/anomalies_raw17" anomalies_raw17
"$feedlab" inspect out/paper-ideal --plot "$tmp/anomalies_ideal.png" >/dev/null && both "$tmp/anomalies_ideal" anomalies_ideal
"$feedlab" inspect out/paper-ideal --raw --plot "$tmp/anomalies_raw17_ideal.png" >/dev/null && both "$tmp/anomalies_raw17_ideal" anomalies_raw17_ideal

"$feedlab" score --model out/quick-realistic-model --data out/quick-realistic --set test --out "$tmp/quick-scores.parquet" --plot "$tmp/quick-scores.png" >/dev/null
both "$tmp/quick-scores" quick-realistic-scores

python3 scripts/example-series.py "$tmp/example" >/dev/null
"$feedlab" import --input "$tmp"/example/*.csv --out "$tmp/example-ds" --time-column timestamp --train-files 'normal_*' >/dev/null
"$feedlab" inspect "$tmp/example-ds" --plot "$tmp/example-signals.png" >/dev/null && both "$tmp/example-signals" example-series-signals
"$feedlab" experiment --dataset "$tmp/example-ds" --methods random,osvm,hmm_gp,ae,encdec_ad,lstm_vae,lstm_vae_fixed --out "$tmp/example-results" >/dev/null
both "$tmp/example-results/roc_all" example-series-roc
both "$tmp/example-results/pr_all" example-series-pr
echo "docs-pictures: redrew $(ls docs/src/pictures/*.png | wc -l) pictures in docs/src/pictures/ (PNG and SVG)"

#!/usr/bin/env bash
# Screenshots of the pinned Rerun 0.36.3 viewer showing recordings feedlab made, for the
# README: one anomalous execution of the quick dataset with the detector's overlay
# (`feedlab view --model`), the same execution fed by the Franka FR3 (the quick-fr3
# dataset, generated when missing), and the quick study's results (`feedlab experiment
# --save`).
# The native viewer renders with Mesa's software Vulkan (lavapipe) into a virtual X
# display (Xvfb); both come from Debian's packages, installed here when missing (root).
# Needs `out/quick` and `out/quick-model` (the ideal quick scenario: `feedlab generate --scenario scenarios/quick.toml --out out/quick`, then `feedlab train`).
#   scripts/rerun-screenshots.sh [EXECUTION_ID]   (default 236: utensil_miss_by_user)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
execution="${1:-236}"
feedlab="${CARGO_TARGET_DIR:-target}/debug/feedlab"
if ! command -v xvfb-run >/dev/null || [[ ! -f /usr/share/vulkan/icd.d/lvp_icd.x86_64.json ]]; then
  echo "rerun-screenshots: installing xvfb, xauth and mesa-vulkan-drivers from Debian's packages" >&2
  apt-get install -y --no-install-recommends xvfb xauth mesa-vulkan-drivers >/dev/null
fi
./scripts/setup-rerun.sh
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$feedlab" view out/quick --execution "$execution" --model out/quick-model --save "$tmp/execution.rrd" >/dev/null
[[ -f out/quick-fr3/manifest.json ]] || "$feedlab" generate --scenario scenarios/quick-fr3.toml --out out/quick-fr3 >/dev/null
"$feedlab" view out/quick-fr3 --execution "$execution" --save "$tmp/fr3.rrd" >/dev/null
"$feedlab" experiment experiments/quick.toml --save "$tmp/results.rrd" >/dev/null

# The viewer saves the screenshot, then exits through a panic of its own ("Failed to take
# store hub"); success is the picture being there.
shot() {
  rm -f "$2"
  HOME="$tmp/home" timeout 300 xvfb-run -a -s "-screen 0 1920x1080x24" \
    .deps/rerun/rerun --renderer vulkan --window-size 1600x900 --screenshot-to "$2" "$1" >"$tmp/viewer.log" 2>&1 || true
  if [[ ! -s "$2" ]]; then
    cat "$tmp/viewer.log" >&2
    echo "rerun-screenshots: the viewer wrote no screenshot of $1" >&2
    exit 1
  fi
  echo "rerun-screenshots: $2"
}
shot "$tmp/execution.rrd" docs/src/pictures/rerun-execution.png
shot "$tmp/fr3.rrd" docs/src/pictures/rerun-fr3-execution.png
shot "$tmp/results.rrd" docs/src/pictures/rerun-results.png

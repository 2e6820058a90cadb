#!/usr/bin/env bash
# Fetches the Rerun 0.36.3 command-line tool and viewer (the version our recordings are
# written with) from PyPI's `rerun-sdk==0.36.3` wheel into `.deps/rerun/rerun`. The tests
# read recordings back with its `rerun rrd` subcommands; users can open `.rrd` files with
# it. Idempotent.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
version="0.36.3"
dir="$root/.deps/rerun"
if [[ -x "$dir/rerun" && -f "$dir/VERSION" && "$(cat "$dir/VERSION")" == "$version" ]]; then
  exit 0
fi
echo "setup-rerun: fetching rerun-sdk $version from PyPI (163 MB, once)" >&2
"$root/scripts/fetch-wheel-file.sh" "rerun-sdk==$version" abi3 "rerun_sdk/rerun_cli/rerun" "$dir/rerun"
echo "$version" > "$dir/VERSION"
echo "setup-rerun: Rerun $version is $dir/rerun" >&2

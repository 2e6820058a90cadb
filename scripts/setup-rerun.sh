#!/usr/bin/env bash
# Fetches the Rerun 0.36.3 command-line tool and viewer (the version our recordings are
# written with) from PyPI's `rerun-sdk==0.36.3` wheel into `.deps/rerun/rerun`. The tests
# read recordings back with its `rerun rrd` subcommands; users can open `.rrd` files with
# it. Idempotent.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
version="0.36.3"
dir="$root/.deps/rerun"
bin="$dir/rerun"
if [[ -x "$bin" && -f "$dir/VERSION" && "$(cat "$dir/VERSION")" == "$version" ]]; then
  exit 0
fi
python="$(command -v python3 || command -v python || true)"
if [[ -z "$python" ]]; then
  echo "setup-rerun: python3 with pip is needed to fetch rerun-sdk $version from PyPI" >&2
  exit 1
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
echo "setup-rerun: fetching rerun-sdk $version from PyPI (163 MB, once)" >&2
"$python" -m pip download --quiet --no-deps --only-binary=:all: \
  --python-version 3.11 --implementation cp --abi abi3 \
  --platform manylinux_2_28_x86_64 "rerun-sdk==$version" -d "$tmp"
wheel="$(ls "$tmp"/rerun_sdk-"$version"-*.whl)"
"$python" - "$wheel" "$tmp/rerun" <<'PY'
import sys, zipfile, shutil, os
wheel, dest = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(wheel) as z, z.open("rerun_sdk/rerun_cli/rerun") as src, open(dest, "wb") as out:
    shutil.copyfileobj(src, out)
os.chmod(dest, 0o755)
PY
mkdir -p "$dir"
mv "$tmp/rerun" "$bin.partial"
mv "$bin.partial" "$bin"
echo "$version" > "$dir/VERSION"
echo "setup-rerun: Rerun $version is $bin" >&2

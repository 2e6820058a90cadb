#!/usr/bin/env bash
# Fetches the MuJoCo 3.17.0 shared library (the version mujoco-rs 7.0.0 binds) from
# PyPI's `mujoco` wheel into the project-local, git-ignored `.deps/mujoco/lib`.
# Idempotent: does nothing when the library is already there.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
version="3.17.0"
lib_dir="$root/.deps/mujoco/lib"
so="$lib_dir/libmujoco.so.$version"
if [[ -f "$so" && -L "$lib_dir/libmujoco.so" ]]; then
  exit 0
fi
python="$(command -v python3 || command -v python || true)"
if [[ -z "$python" ]]; then
  echo "setup-mujoco: python3 with pip is needed to fetch MuJoCo $version from PyPI" >&2
  exit 1
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
echo "setup-mujoco: fetching MuJoCo $version from PyPI (mujoco==$version wheel)" >&2
"$python" -m pip download --quiet --no-deps --only-binary=:all: \
  --python-version 3.11 --implementation cp --abi cp311 \
  --platform manylinux_2_28_x86_64 "mujoco==$version" -d "$tmp"
wheel="$(ls "$tmp"/mujoco-"$version"-*.whl)"
"$python" - "$wheel" "$tmp/libmujoco.so.$version" <<'PY'
import sys, zipfile, shutil
wheel, dest = sys.argv[1], sys.argv[2]
name = "mujoco/libmujoco.so." + dest.rsplit("libmujoco.so.", 1)[1]
with zipfile.ZipFile(wheel) as z, z.open(name) as src, open(dest, "wb") as out:
    shutil.copyfileobj(src, out)
PY
mkdir -p "$lib_dir"
# Rename into place last so an interrupted set-up never leaves a half-written library.
mv "$tmp/libmujoco.so.$version" "$so.partial"
mv "$so.partial" "$so"
ln -sfn "libmujoco.so.$version" "$lib_dir/libmujoco.so"
echo "setup-mujoco: MuJoCo $version is in $lib_dir" >&2

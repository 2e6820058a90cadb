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
echo "setup-mujoco: fetching MuJoCo $version from PyPI (mujoco==$version wheel)" >&2
"$root/scripts/fetch-wheel-file.sh" "mujoco==$version" cp311 "mujoco/libmujoco.so.$version" "$so"
ln -sfn "libmujoco.so.$version" "$lib_dir/libmujoco.so"
echo "setup-mujoco: MuJoCo $version is in $lib_dir" >&2

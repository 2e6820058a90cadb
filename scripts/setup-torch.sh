#!/usr/bin/env bash
# Creates the benchmark's own Python environment with PyTorch, for the LSTM-VAE speed
# comparison (`make bench` only: PyPI's torch is the CUDA build, about 5 GB installed,
# and nothing else in the project needs it). Idempotent.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
version="2.15.0"
venv="$root/.deps/torch-venv"
if [[ -x "$venv/bin/python" && -f "$venv/TORCH_VERSION" && "$(cat "$venv/TORCH_VERSION")" == "$version" ]]; then
  exit 0
fi
echo "setup-torch: creating $venv with torch==$version from PyPI (several GB, once)" >&2
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "torch==$version"
echo "$version" > "$venv/TORCH_VERSION"
echo "setup-torch: $("$venv/bin/python" -c 'import torch; print("torch", torch.__version__)')" >&2

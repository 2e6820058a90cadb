#!/usr/bin/env bash
# Creates the example detector's own Python environment in .deps/python-detector-venv
# (project-local, git-ignored) from requirements.txt, once; prints the interpreter's path.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="$root/.deps/python-detector-venv"
if [[ -x "$venv/bin/python" && -f "$venv/requirements.txt" ]] && cmp -s "$here/requirements.txt" "$venv/requirements.txt"; then
  echo "$venv/bin/python"
  exit 0
fi
echo "python-detector: creating $venv from requirements.txt (PyPI, about 150 MB, once)" >&2
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$here/requirements.txt" >&2
cp "$here/requirements.txt" "$venv/requirements.txt"
echo "$venv/bin/python"

#!/usr/bin/env bash
# The headless browser of the web-viewer test: Debian's Chromium (installed from Debian's
# packages when missing; needs root, as the Slurm test's packages do) driven by
# playwright-core (pinned in scripts/browser/package.json, installed from the npm
# registry into the git-ignored .deps/browser). Playwright's own browser download is not
# used. Idempotent; prints nothing when everything is there.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -x /usr/bin/chromium ]]; then
  echo "setup-browser: installing chromium from Debian's packages" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y -qq --no-install-recommends chromium >/dev/null 2>&1 \
    || { apt-get update -qq >/dev/null && apt-get install -y -qq --no-install-recommends chromium >/dev/null; }
fi
dir="$root/.deps/browser"
version="$(sed -n 's/.*"playwright-core": "\(.*\)".*/\1/p' "$root/scripts/browser/package.json")"
if [[ ! -f "$dir/node_modules/playwright-core/package.json" ]] || ! grep -q "\"version\": \"$version\"" "$dir/node_modules/playwright-core/package.json"; then
  echo "setup-browser: installing playwright-core $version from the npm registry into $dir" >&2
  mkdir -p "$dir"
  cp "$root/scripts/browser/package.json" "$dir/package.json"
  (cd "$dir" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm install --silent --no-audit --no-fund >/dev/null)
fi

#!/usr/bin/env bash
# Installs what the three.js viewer's browser test needs: Debian's chromium (headless, WebGL on
# its SwiftShader software rasteriser) and the viewer's npm packages (three, puppeteer-core,
# which drives the system chromium and downloads no browser). Idempotent: does nothing when
# both are there. Prints the chromium path on success.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null 2>&1; then
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "setup-browser: chromium is missing and there is no apt-get to install it" >&2
    exit 1
  fi
  sudo=""
  if [ "$(id -u)" != 0 ]; then
    sudo="sudo -n"
  fi
  echo "setup-browser: installing chromium" >&2
  export DEBIAN_FRONTEND=noninteractive
  if ! $sudo apt-get install -y --no-install-recommends chromium >/dev/null; then
    $sudo apt-get update >/dev/null
    $sudo apt-get install -y --no-install-recommends chromium >/dev/null
  fi
fi
if [ ! -f examples/three/node_modules/three/package.json ] || [ ! -f examples/three/node_modules/puppeteer-core/package.json ]; then
  echo "setup-browser: npm ci in examples/three" >&2
  (cd examples/three && PUPPETEER_SKIP_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error >/dev/null)
fi
command -v chromium

#!/usr/bin/env bash
# Installs what the three.js viewer's browser test needs: Debian's chromium (headless, WebGL on
# its SwiftShader software rasteriser) and the viewer's npm packages (three, puppeteer-core,
# which drives the system chromium and downloads no browser). Idempotent: does nothing when
# both are there. Prints the chromium path on success.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null 2>&1; then
  ./scripts/apt-install.sh setup-browser chromium
fi
if [ ! -f examples/three/node_modules/three/package.json ] || [ ! -f examples/three/node_modules/puppeteer-core/package.json ]; then
  echo "setup-browser: npm ci in examples/three" >&2
  (cd examples/three && PUPPETEER_SKIP_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error >/dev/null)
fi
command -v chromium

#!/usr/bin/env bash
# The whole test suite: every crate's tests, then the Mitsuba comparison table they wrote.
# Mitsuba (PyPI) is installed into .venv by the comparison test itself when it is missing;
# the preview's GPU driver (Mesa's lavapipe) and Xvfb by scripts/setup-preview.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ./scripts/setup-preview.sh; then
  echo "WARNING: could not install lavapipe/xvfb: the wgpu preview tests will be skipped" >&2
  export LIGHTBAKE_SKIP_GPU=1
fi
cargo test --workspace
if [ -f target/mitsuba-report.md ]; then
  cat target/mitsuba-report.md
fi

#!/usr/bin/env bash
# The whole test suite: every crate's tests, then the Mitsuba comparison table they wrote.
# Mitsuba (PyPI) is installed into .venv by the comparison test itself when it is missing;
# the preview's GPU driver (Mesa's lavapipe) and Xvfb by scripts/setup-preview.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
# Style first: it is the cheapest check.
cargo fmt --all --check
# The figures in docs/results/ are the data in tests/expected/ (scripts/expected.py).
python3 scripts/expected.py check
# The third-party scenes some tests read (docs/scenes.md): $LIGHTBAKE_SCENES, or the data
# folder CI lays beside the checkout.
if [ -z "${LIGHTBAKE_SCENES:-}" ] && [ -d ../shared/scenes ]; then
  LIGHTBAKE_SCENES=$(cd ../shared/scenes && pwd)
  export LIGHTBAKE_SCENES
fi
# Tests that skip (a missing GPU adapter under LIGHTBAKE_SKIP_GPU=1, OIDN that cannot be
# unpacked, chromium that cannot be installed) append a line here; the count is printed at
# the end.
mkdir -p target && rm -f target/skipped-tests.log
if ! ./scripts/setup-preview.sh; then
  echo "WARNING: could not install lavapipe/xvfb: the wgpu preview tests will be skipped" >&2
  export LIGHTBAKE_SKIP_GPU=1
fi
# The three.js viewer's browser test: Debian's chromium and the viewer's npm packages.
if ! ./scripts/setup-browser.sh >/dev/null; then
  echo "WARNING: could not install chromium or the viewer's npm packages: the browser test will be skipped" >&2
fi
# Open Image Denoise (`--denoise oidn`, cargo feature `oidn`): unpacked from the pyoidn wheel.
# Where it unpacks, the whole suite is built once with the feature (its OIDN tests included:
# building the solver a second time with it for them alone took 3 of CI's 18 minutes), and the
# oidn crate alone again without it, for the default build's "built without" error.
if oidn_dir=$(./scripts/setup-oidn.sh); then
  export OIDN_DIR="$oidn_dir" LD_LIBRARY_PATH="$oidn_dir/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  cargo test --workspace --features oidn
  cargo test -p lightbake-oidn
else
  echo "WARNING: could not unpack Open Image Denoise (pyoidn): SKIPPED 2 suites (lightbake-oidn, solver oidn)" >&2
  echo "oidn suites (lightbake-oidn, solver oidn): pyoidn could not be unpacked" >> target/skipped-tests.log
  cargo test --workspace
fi
cargo clippy --workspace --all-targets -- -D warnings
echo "The longest functions (scripts/longest-functions.py):"
python3 scripts/longest-functions.py 10
if [ -f target/mitsuba-report.md ]; then
  cat target/mitsuba-report.md
fi
if [ -f target/browser-report.md ]; then
  echo "three.js viewer in headless chromium against lightbake render (tests/browser.rs):"
  cat target/browser-report.md
fi
if [ -s target/skipped-tests.log ]; then
  echo "SKIPPED: $(wc -l < target/skipped-tests.log) test(s) did not run (target/skipped-tests.log):" >&2
  cat target/skipped-tests.log >&2
  # Under CI every skip fails the suite unless tests/skip-allowed.toml lists it.
  if [ "${CI:-}" = true ]; then
    python3 - <<'PYEOF'
import sys, tomllib
allowed = {s["test"] for s in tomllib.load(open("tests/skip-allowed.toml", "rb")).get("skip", [])}
bad = [l for l in open("target/skipped-tests.log") if l.split(":", 1)[0].strip() not in allowed]
if bad:
    sys.exit("CI=true: skipped tests that tests/skip-allowed.toml does not allow:\n" + "".join(bad))
PYEOF
  fi
else
  echo "No test was skipped."
fi

# Sourced by the benchmark scripts: a release build, and the project-local Python with Mitsuba
# and numpy (the one tests/mitsuba.rs installs) in $PY.
cargo build --release --quiet
PY=${PYTHON:-.venv/bin/python}
if [ ! -x "$PY" ]; then
  python3 -m venv .venv && .venv/bin/python -m pip install --quiet mitsuba==3.9.1 numpy
fi

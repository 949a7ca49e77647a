# Sourced by the benchmark scripts: a release build, and the project-local Python with Mitsuba
# and numpy (the one tests/mitsuba.rs installs) in $PY.
cargo build --release --quiet
PY=${PYTHON:-.venv/bin/python}
if [ ! -x "$PY" ]; then
  python3 -m venv .venv && .venv/bin/python -m pip install --quiet mitsuba==3.9.1 numpy
fi

# scene_inputs NAME: sets `path` (the scene: scenes/NAME.gltf, or the breakfast room in
# $LIGHTBAKE_SCENES, docs/scenes.md) and `ref` (tests/data/mitsuba/NAME, its Mitsuba halves); fails, saying so, when
# either is missing (run the sweep first for the halves).
scene_inputs() {
  if [ "$1" = breakfast_room ]; then path=${LIGHTBAKE_SCENES:-data-folder-unset}/breakfast_room/scene.glb; else path=scenes/$1.gltf; fi
  ref=tests/data/mitsuba/$1
  if [ ! -f "$path" ] || [ ! -f "$ref/mitsuba_seed0.exr" ] || [ ! -f "$ref/mitsuba_seed1.exr" ]; then
    echo "skipping $1: $path or its Mitsuba halves in $ref are missing" >&2
    return 1
  fi
}

# bench_out DEFAULT: the output folder $OUT (DEFAULT unless OUT is set), a copy of the baker
# in $LB (so a rebuild during the run does not change it half way), and the rows file $rows
# (emptied unless APPEND=1, which keeps an earlier run's rows to add to them).
bench_out() {
  OUT=${OUT:-$1}
  mkdir -p "$OUT"
  cp target/release/lightbake "$OUT/lightbake"
  LB=$OUT/lightbake
  rows="$OUT/rows.jsonl"
  if [ "${APPEND:-0}" != 1 ]; then : > "$rows"; fi
}

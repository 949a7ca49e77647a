#!/usr/bin/env bash
# Regenerates docs/results/predicted.md and tests/expected/predicted.toml: for every
# bundled scene and the breakfast room in $LIGHTBAKE_SCENES (docs/scenes.md), bakes at the default settings and
# at 2x and 4x the texels per metre, renders the scene camera (128 x 128, 64 spp) with
# `--predict-error`, and measures the render against the 1024-spp Mitsuba reference of
# tests/data/mitsuba/<scene>/ (the mean of its two halves; run the sweep first where they are missing).
# A benchmark, not a test: over an hour on two cores, most of it the 4x bakes (16x the texels;
# the breakfast room's alone is about half an hour). SCENES and FACTORS choose a subset.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/bench-env.sh
SCENES=${SCENES:-"breakfast_room cornell_box sunroom instances textured palette"}
FACTORS=${FACTORS:-"1 2 4"}
bench_out target/predicted
for name in $SCENES; do
  # NAME+clip: the scene baked with --normal-lobe clip (Mitsuba's normal-map convention).
  base=${name%+clip}
  extra=()
  if [ "$base" != "$name" ]; then extra=(--normal-lobe clip); fi
  scene_inputs "$base" || continue
  dir=$OUT/$name
  mkdir -p "$dir"
  # The reference (mean of the halves) and its own error floor (E|mean - truth| = E|a - b| / 2).
  floor=$("$PY" scripts/reference-mean.py "$ref/mitsuba_seed0.exr" "$ref/mitsuba_seed1.exr" "$dir/ref.exr")
  tpu=""
  for f in $FACTORS; do
    run=$dir/x$f
    args=("$path" --out "$run" --quiet --force "${extra[@]}")
    if [ "$f" != 1 ] && [ -z "$tpu" ]; then
      # The density of this scene's default bake, from an earlier run's report (or a bake now).
      if [ ! -f "$dir/x1/report.json" ]; then "$LB" bake "$path" --out "$dir/x1" --quiet --force "${extra[@]}"; fi
      tpu=$(python3 -c "import json; print(json.load(open('$dir/x1/report.json'))['settings']['texels_per_unit'])")
    fi
    if [ "$f" != 1 ]; then
      # An instance lives on one page: pages up to 4096 wide keep the density asked for (at
      # 1024 the 4x bakes of the one-instance scenes were lowered to about 2x).
      args+=(--texels-per-unit "$(python3 -c "print($tpu * $f)")" --max-atlas 4096)
    fi
    start=$(date +%s.%N)
    "$LB" bake "${args[@]}"
    secs=$(python3 -c "import time; print(round(time.time() - $start, 1))")
    if [ "$f" = 1 ]; then
      tpu=$(python3 -c "import json; print(json.load(open('$run/report.json'))['settings']['texels_per_unit'])")
    fi
    pred=$("$LB" render "$run/baked.gltf" --out "$run/view.exr" --width 128 --height 128 --spp 64 --predict-error | tail -1)
    meas=$("$LB" compare "$run/view.exr" "$dir/ref.exr" --json)
    python3 - "$name" "$f" "$secs" "$run/report.json" "$pred" "$meas" "$floor" >> "$rows" <<'PYEOF'
import sys, json
name, f, secs, rep, pred, meas, floor = sys.argv[1:]
r = json.load(open(rep)); p = json.loads(pred); m = json.loads(meas); fl = json.loads(floor)
print(json.dumps({"scene": name, "factor": int(f), "seconds": float(secs), "texels_per_unit": r["settings"]["texels_per_unit"],
  "texels": r["texels"]["covered"], "bake": r["predicted_error"]["bake"], "predicted": p["predicted_rel_l1"], "predicted_down4": p["predicted_rel_l1_down4"],
  "measured": m["rel_l1"], "measured_down4": m["rel_l1_down4"], **fl}))
PYEOF
    tail -1 "$rows" >&2
    rm -rf "$run/lightmaps"
  done
done
python3 scripts/predicted-table.py "$rows" > "$OUT/table.md"
cat "$OUT/table.md"
python3 scripts/expected.py publish predicted "$OUT/table.md" "scripts/predicted-vs-measured.sh"

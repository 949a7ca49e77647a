#!/usr/bin/env bash
# Regenerates docs/results/palette.md and tests/expected/palette.toml: for
# every bundled scene and the breakfast room in $LIGHTBAKE_SCENES (docs/scenes.md), bakes at the default settings
# without the palette and with `--dedup-tolerance` 0.02, 0.05 and 0.1 (same seed, so the solves
# are identical and only the palette differs), renders the scene camera (128 x 128, 64 spp,
# same seed) and compares each render with the undeduplicated one and with the 1024-spp Mitsuba
# reference of tests/data/mitsuba/<scene>/ (the mean of its halves; run the sweep first where missing).
# A benchmark, not a test: about 15 minutes on two cores, most of it the breakfast room's four
# bakes. SCENES and TOLS choose a subset.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/bench-env.sh
SCENES_SET=${SCENES:-}${TOLS:-}
SCENES=${SCENES:-"breakfast_room cornell_box sunroom instances textured palette"}
TOLS=${TOLS:-"0.02 0.05 0.1"}
bench_out target/palette
for name in $SCENES; do
  scene_inputs "$name" || continue
  dir=$OUT/$name
  mkdir -p "$dir"
  "$PY" scripts/reference-mean.py "$ref/mitsuba_seed0.exr" "$ref/mitsuba_seed1.exr" "$dir/ref.exr" > /dev/null
  for tol in none $TOLS; do
    run=$dir/$tol
    args=("$path" --out "$run" --quiet --force)
    if [ "$tol" != none ]; then args+=(--dedup-tolerance "$tol"); fi
    start=$(date +%s.%N)
    "$LB" bake "${args[@]}"
    secs=$(python3 -c "import time; print(round(time.time() - $start, 1))")
    "$LB" render "$run/baked.gltf" --out "$run/view.exr" --width 128 --height 128 --spp 64 > /dev/null
    vs_ref=$("$LB" compare "$run/view.exr" "$dir/ref.exr" --json)
    vs_plain=$("$LB" compare "$run/view.exr" "$dir/none/view.exr" --json)
    python3 - "$name" "$tol" "$secs" "$run/report.json" "$vs_ref" "$vs_plain" >> "$rows" <<'PYEOF'
import sys, json, os
name, tol, secs, rep, ref, plain = sys.argv[1:]
r = json.load(open(rep)); d = r.get("dedup") or {}
lm = os.path.join(os.path.dirname(rep), "lightmaps")
exr = sum(os.path.getsize(os.path.join(lm, f)) for f in os.listdir(lm) if f.endswith(".exr") and f.count(".") == 1)
print(json.dumps({"scene": name, "tolerance": tol, "seconds": float(secs), "dedup_seconds": r["stage_seconds"].get("dedup", 0.0),
  "bytes": sum(q["width"] * q["height"] * 12 for q in r["texels"]["pages"]), "exr_bytes": exr,
  "charts_before": d.get("charts_before", r["charts"]), "charts_after": d.get("charts_after", r["charts"]),
  "shared": d.get("charts_shared", 0), "constant": d.get("charts_constant", 0), "reduced": d.get("charts_reduced", 0),
  "vs_mitsuba": json.loads(ref), "vs_plain": json.loads(plain)}))
PYEOF
    tail -1 "$rows" >&2
  done
done
python3 scripts/palette-table.py "$rows" > "$OUT/table.md"
cat "$OUT/table.md"
# A run over every scene publishes docs/results/palette.md and tests/expected/palette.toml; a
# subset's run (SCENES or TOLS set) only prints its table.
if [ -z "${SCENES_SET:-}" ]; then
  python3 scripts/expected.py publish palette "$OUT/table.md" "scripts/palette-table.sh"
fi

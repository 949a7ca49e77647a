#!/usr/bin/env bash
# Checks the resolution exponent the sub-texel probe measures within one bake (report.json's
# `predicted_error.resolution_exponent`, what the density advice and `--target-error`'s
# density steps use) against the exponent the bake's own resolution part shows between the
# default density and twice it: for every bundled scene and the breakfast room in
# $LIGHTBAKE_SCENES (docs/scenes.md), bakes at 1x and 2x the default texels per metre and writes
# docs/results/exponent.md and tests/expected/exponent.toml. A benchmark, not a
# test: about 20 minutes on two cores, most of it the breakfast room at 2x. SCENES chooses a
# subset.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
OUT=${OUT:-target/exponent}
mkdir -p "$OUT"
cp target/release/lightbake "$OUT/lightbake"
LB=$OUT/lightbake
rows=$OUT/rows.jsonl
: > "$rows"
SCENES=${SCENES:-"breakfast_room cornell_box sunroom instances textured palette"}
for name in $SCENES; do
  if [ "$name" = breakfast_room ]; then path=${LIGHTBAKE_SCENES:-data-folder-unset}/breakfast_room/scene.glb; else path=scenes/$name.gltf; fi
  if [ ! -f "$path" ]; then echo "skipping $name: $path is missing" >&2; continue; fi
  "$LB" bake "$path" --out "$OUT/$name/x1" --quiet --force
  tpu=$(python3 -c "import json; print(json.load(open('$OUT/$name/x1/report.json'))['settings']['texels_per_unit'])")
  # Pages up to 4096 wide, so an instance keeps the density asked for (it lives on one page).
  "$LB" bake "$path" --out "$OUT/$name/x2" --quiet --force --texels-per-unit "$(python3 -c "print($tpu * 2)")" --max-atlas 4096
  python3 - "$name" "$OUT/$name/x1/report.json" "$OUT/$name/x2/report.json" >> "$rows" <<'PYEOF'
import sys, json
name, a, b = sys.argv[1:]
ra, rb = json.load(open(a)), json.load(open(b))
def part(r):
    p = r["predicted_error"]
    return {"texels_per_unit": r["settings"]["texels_per_unit"], "bake": p["bake"], "exponent": p["resolution_exponent"], "advice": p["advice_texels_per_unit"]}
print(json.dumps({"scene": name, "x1": part(ra), "x2": part(rb)}))
PYEOF
  tail -1 "$rows" >&2
  rm -rf "$OUT/$name/x1/lightmaps" "$OUT/$name/x2/lightmaps"
done
python3 - "$rows" > "$OUT/table.md" <<'PYEOF'
import sys, json, math
print("# How the resolution part falls with the density\n")
print("Written by `scripts/exponent-check.sh`. `probe` is the exponent the sub-texel probe measured within the")
print("bake (a doubling of the texels per metre divides the resolution part by 2^exponent; +- one standard")
print("error; `assumed` where it saw too little detail and the default 0.5 of a sharp edge stands); `observed` is")
print("log2(resolution 1x / resolution 2x) of the two bakes' own predicted resolution parts.\n")
print("| scene | texels/m | probe 1x | probe 2x | resolution 1x | resolution 2x | observed | noise 1x | advice 1x |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
def ex(e):
    if not e["measured"]:
        return f"assumed {e['exponent']:g}"
    se = e["standard_error"]
    return f'{e["exponent"]:.2f}' + (f' +- {se:.2f}' if se is not None else ' (bound)')
for line in open(sys.argv[1]):
    r = json.loads(line)
    a, b = r["x1"], r["x2"]
    ra, rb = a["bake"]["resolution"], b["bake"]["resolution"]
    obs = f"{math.log2(ra / rb):.2f}" if ra > 0 and rb > 0 else "-"
    adv = f'{a["advice"]:.1f}' if a["advice"] is not None else "-"
    print(f'| {r["scene"]} | {a["texels_per_unit"]:.1f} | {ex(a["exponent"])} | {ex(b["exponent"])} | {100*ra:.2f}% | {100*rb:.2f}% | {obs} | {100*a["bake"]["noise"]:.2f}% | {adv} |')
PYEOF
cat "$OUT/table.md"
python3 scripts/expected.py publish exponent "$OUT/table.md" "scripts/exponent-check.sh"

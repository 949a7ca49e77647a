#!/usr/bin/env bash
# Checks that two lightbake binaries bake the same light maps, byte for byte: a refactoring's
# proof. `scripts/same-bakes.sh OLD_BINARY NEW_BINARY [SCENE...]` bakes each scene (default:
# every bundled scene, and the breakfast room where $LIGHTBAKE_SCENES has it) with both at
# the same settings (BAKE_ARGS, default `--quality draft --texel-budget 65536`), then compares
# every file under lightmaps/ and baked.gltf. Exits 1 on the first difference.
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1 new=$2
shift 2
scenes=("$@")
if [ ${#scenes[@]} -eq 0 ]; then
  scenes=(scenes/*.gltf)
  if [ -n "${LIGHTBAKE_SCENES:-}" ] && [ -f "$LIGHTBAKE_SCENES/breakfast_room/scene.glb" ]; then
    scenes+=("$LIGHTBAKE_SCENES/breakfast_room/scene.glb")
  fi
fi
read -r -a args <<< "${BAKE_ARGS:---quality draft --texel-budget 65536}"
work=$(mktemp -d "${TMPDIR:-/tmp}/same-bakes.XXXXXX")
trap 'rm -rf "$work"' EXIT
status=0
for s in "${scenes[@]}"; do
  name=$(basename "$(dirname "$s")")-$(basename "$s" | sed 's/\.[^.]*$//')
  "$old" bake "$s" --out "$work/$name/old" --quiet --force "${args[@]}"
  "$new" bake "$s" --out "$work/$name/new" --quiet --force "${args[@]}"
  files=$(cd "$work/$name/old" && find lightmaps baked.gltf baked.bin -type f 2>/dev/null | sort)
  same=1
  for f in $files; do
    if ! cmp -s "$work/$name/old/$f" "$work/$name/new/$f"; then
      echo "$s: $f differs" >&2
      same=0
    fi
  done
  newfiles=$(cd "$work/$name/new" && find lightmaps baked.gltf baked.bin -type f 2>/dev/null | sort)
  if [ "$files" != "$newfiles" ]; then
    echo "$s: the two bakes wrote different files" >&2
    same=0
  fi
  if [ $same = 1 ]; then
    echo "$s: the same bytes ($(echo "$files" | wc -l) files)"
  else
    status=1
  fi
done
exit $status

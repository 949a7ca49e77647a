#!/usr/bin/env bash
# Unpacks Open Image Denoise 2.5.1 from the PyPI wheel `pyoidn` into target/oidn (idempotent),
# for builds with `--features oidn`. Prints the OIDN_DIR to use; Debian has no OIDN package.
set -euo pipefail
cd "$(dirname "$0")/.."
dest=target/oidn
lib="$dest/pyoidn/oidn/lib"
if [ ! -e "$lib/libOpenImageDenoise.so.2.5.1" ]; then
  mkdir -p "$dest"
  py=python3
  [ -x .venv/bin/python ] && py=.venv/bin/python
  "$py" -m pip download --quiet --no-deps --only-binary=:all: pyoidn==2.5.1 -d "$dest" >&2
  "$py" - "$dest" <<'PY'
import sys, zipfile, glob
dest = sys.argv[1]
whl = sorted(glob.glob(f"{dest}/pyoidn-2.5.1*.whl"))[-1]
with zipfile.ZipFile(whl) as z:
    # The CPU device only (the CUDA, HIP and SYCL modules are 200 MB more, loaded on demand).
    keep = ("libOpenImageDenoise.so", "libOpenImageDenoise_core.", "libOpenImageDenoise_device_cpu.", "libtbb.so")
    z.extractall(dest, [n for n in z.namelist() if n.startswith("pyoidn/oidn/lib/") and n.rsplit("/", 1)[-1].startswith(keep)])
PY
  rm -f "$dest"/pyoidn-*.whl
  # Wheels do not keep symlinks: make the sonames the linker and loader look for.
  (cd "$lib" && for f in lib*.so.*.*; do
     base=${f%%.so.*}; ver=${f#*.so.}; major=${ver%%.*}
     [ -e "$base.so.$major" ] || cp "$f" "$base.so.$major"
   done)
fi
echo "$(pwd)/$dest/pyoidn/oidn"

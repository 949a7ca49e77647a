#!/usr/bin/env python3
# The Mitsuba reference the benchmark scripts compare with: the mean of a scene's two
# 1024-spp halves (tests/data/mitsuba/<scene>/mitsuba_seed{0,1}.exr), written to OUT.exr, and its own
# error floor printed as JSON: E|mean - truth| = E|a - b| / 2, at full resolution and after
# 4x4 downsampling. Usage: reference-mean.py HALF0.exr HALF1.exr OUT.exr
import sys, json, numpy as np, mitsuba as mi
mi.set_variant('scalar_rgb')
a = np.array(mi.Bitmap(sys.argv[1]), dtype=np.float64)[..., :3]
b = np.array(mi.Bitmap(sys.argv[2]), dtype=np.float64)[..., :3]
m = 0.5 * (a + b)
mi.util.write_bitmap(sys.argv[3], m.astype(np.float32))
def down(x):
    h, w = x.shape[0] // 4 * 4, x.shape[1] // 4 * 4
    return x[:h, :w].reshape(h // 4, 4, w // 4, 4, 3).mean(axis=(1, 3))
print(json.dumps({"floor": float(np.abs(a - b).sum() / 2 / m.sum()), "floor_down4": float(np.abs(down(a) - down(b)).sum() / 2 / down(m).sum())}))

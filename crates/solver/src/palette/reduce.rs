//! The palette's third rule, between a kept chart and a constant cell: a chart whose light a
//! copy at `1/f` of the bake's density reproduces within the tolerance is stored at that
//! density. A constant cell is the limit of this (one value for the whole chart); walls under
//! sky light, ceilings and the shaded sides of furniture sit in between, smooth but not
//! uniform, and in a real interior they hold most of the texels (a chart-level palette alone
//! saves little there, since congruent charts rarely see the same light).
//!
//! The reduced raster starts as the box filter of the chart's own old texels (`f x f` of them
//! per new texel, aligned to the old grid, invalid texels left out when a valid one is
//! there), dilated as the repacked page will be; then its texels and the ring around them are
//! fitted by least squares (conjugate gradients) so that bilinear reads at the old texels'
//! centres reproduce the old texels, which removes the box filter's error at the chart's
//! border (a border texel's box holds only the chart's side of it). It is accepted only when the light read back bilinearly
//! through it at every sample point of the chart (and of every chart that reads it, through
//! its corner correspondence) passes the same test as a merge: [`super::matches_grouped`],
//! the tolerance plus twice the noise of the original, per point, per 4 x 4 block and over the
//! chart. A linear light is reproduced exactly, so what fails is curvature and edges (a shadow boundary, the sun's stripes), which keep their
//! density. The texels and the ring around them that bilinear reads reach are written to the
//! new page as verified ([`super::repack`]), so the render reads what was checked.
//!
//! The noise data of a reduced texel are the means of its old texels' (variance carried, not
//! divided, as the repack does for resampled texels): the report's noise stays an upper bound.

use super::charts::ChartBlock;
use super::repack::TexelSum;
use crate::lightmap::page::{bilinear, PageResult};
use glam::{IVec2, Vec2, Vec3};
use lightbake_geometry::metrics::touched_texels;
use lightbake_geometry::unwrap::InstanceUv;

/// Local raster margin around the reduced chart, texels: the packer's padding (2, dilated)
/// and one more so that touched texels of a chart that reaches its bounding box still have
/// their ring inside the raster.
pub(super) const MARGIN: i32 = 3;

/// Reduction factors tried, in order; each is accepted only if the one before it was.
pub(super) const FACTORS: [u32; 4] = [2, 4, 8, 16];

/// A chart stored at `1 / factor` of the bake's density.
pub(super) struct Reduced {
    /// Old-page texels per new texel, along each axis.
    pub factor: u32,
    /// Old-page UV (texels) of the reduced chart's local origin: local `(old - origin) / factor`.
    pub origin: Vec2,
    /// The reduced chart's bounding box, whole texels (the packer's shape size).
    pub size: Vec2,
    /// The reduced texels: texel `(x, y)` is centred on chart-local `(x - MARGIN, y - MARGIN)`
    /// (the packer places charts at half-texel offsets, so integer local coordinates are texel
    /// centres on the new page, rotated or not), values dilated by two rings.
    pub local: PageResult,
    /// Local texels the chart's triangles touch (its own), then the ring around them that
    /// bilinear reads inside the chart reach: `(x, y, own)`.
    pub texels: Vec<(i32, i32, bool)>,
}

impl Reduced {
    /// Chart-local UV (new texels) of an old-page UV.
    pub fn local_uv(&self, old: Vec2) -> Vec2 {
        (old - self.origin) / self.factor as f32
    }

    /// The reduced light at an old-page UV, as the new page will read it.
    pub fn read(&self, old: Vec2) -> Vec3 {
        let q = self.local_uv(old) + Vec2::splat(MARGIN as f32 + 0.5);
        bilinear(&self.local.value, self.local.width, self.local.height, q)
    }

    /// The chart-local position (new texels) of local texel `(x, y)`'s centre: what the
    /// packer's placement maps onto the centre of a texel of the new page.
    pub fn centre(&self, x: i32, y: i32) -> Vec2 {
        Vec2::new((x - MARGIN) as f32, (y - MARGIN) as f32)
    }
}

/// The chart `c` (of `iu`, on `old`) at `1 / factor` of its density (module docs).
pub(super) fn reduce(c: &ChartBlock, iu: &InstanceUv, old: &PageResult, factor: u32) -> Reduced {
    let f = factor as f32;
    // Local texel x (centre at local x) covers old [origin + (x - 0.5) f, origin + (x + 0.5) f]:
    // whole old texels when origin - f/2 is an integer.
    let base = (c.lo - Vec2::splat(0.5 * f)).floor();
    let origin = base + Vec2::splat(0.5 * f);
    let size = ((c.hi - origin) / f).ceil().max(Vec2::ONE);
    let (lw, lh) = (size.x as u32 + 1 + 2 * MARGIN as u32, size.y as u32 + 1 + 2 * MARGIN as u32);
    let tri_uv = |t: u32| [0, 1, 2].map(|m| iu.uv_texels[iu.indices[3 * t as usize + m] as usize]);
    // The chart's own old texels (no other chart's texel is touched: the padding).
    let (ow, oh) = (old.width, old.height);
    let lo_old = IVec2::new(base.x as i32, base.y as i32);
    let (bw, bh) = ((size.x as i32 + 2) * factor as i32, (size.y as i32 + 2) * factor as i32);
    let mut mine = vec![false; (bw * bh) as usize];
    for &t in &c.tris {
        touched_texels(&tri_uv(t), ow, oh, |x, y| {
            let (dx, dy) = (x as i32 - lo_old.x, y as i32 - lo_old.y);
            if dx >= 0 && dy >= 0 && dx < bw && dy < bh {
                mine[(dy * bw + dx) as usize] = true;
            }
        });
    }
    let mut local = PageResult::empty(lw, lh);
    let mut own = vec![false; (lw * lh) as usize];
    let mut texels = Vec::new();
    for &t in &c.tris {
        let q = tri_uv(t).map(|u| (u - origin) / f + Vec2::splat(MARGIN as f32 + 0.5));
        touched_texels(&q, lw, lh, |x, y| {
            let i = (y * lw + x) as usize;
            if !std::mem::replace(&mut own[i], true) {
                texels.push((x as i32, y as i32, true));
            }
        });
    }
    for &(x, y, _) in &texels {
        let i = (y as u32 * lw + x as u32) as usize;
        // Old texels under local texel (x, y).
        let (ox, oy) = ((x - MARGIN) * factor as i32, (y - MARGIN) * factor as i32);
        let (mut sum_valid, mut sum_all) = (TexelSum::default(), TexelSum::default());
        for dy in 0..factor as i32 {
            for dx in 0..factor as i32 {
                let (bx, by) = (ox + dx, oy + dy);
                if bx < 0 || by < 0 || bx >= bw || by >= bh || !mine[(by * bw + bx) as usize] {
                    continue;
                }
                let (px, py) = (lo_old.x + bx, lo_old.y + by);
                if px < 0 || py < 0 || px >= ow as i32 || py >= oh as i32 {
                    continue;
                }
                let j = (py as u32 * ow + px as u32) as usize;
                if !old.covered[j] {
                    continue;
                }
                let t = TexelSum::of_texel(old, j);
                sum_all.add(&t);
                if !old.invalid[j] {
                    sum_valid.add(&t);
                }
            }
        }
        // The valid texels' mean, else (all invalid) the invalid ones', marked invalid.
        let acc = if sum_valid.count() > 0 { sum_valid } else { sum_all };
        acc.write(&mut local, i);
    }
    // The ring bilinear reads inside the chart reach.
    let own_count = texels.len();
    for k in 0..own_count {
        let (x, y, _) = texels[k];
        for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (xx, yy) = (x + dx, y + dy);
            if xx < 0 || yy < 0 || xx >= lw as i32 || yy >= lh as i32 {
                continue;
            }
            let i = (yy as u32 * lw + xx as u32) as usize;
            if !std::mem::replace(&mut own[i], true) {
                texels.push((xx, yy, false));
            }
        }
    }
    local.value = crate::lightmap::dilate::dilated(&local, 2);
    // Least squares: the texels (own and ring) whose bilinear reads at the old texels' centres
    // best reproduce the old texels (the box filter is the start; it is already exact for a
    // linear light inside the chart, not at its border, where a texel's box holds only the
    // chart's side of it).
    let mut observations = Vec::new();
    for by in 0..bh {
        for bx in 0..bw {
            if !mine[(by * bw + bx) as usize] {
                continue;
            }
            let (px, py) = (lo_old.x + bx, lo_old.y + by);
            if px < 0 || py < 0 || px >= ow as i32 || py >= oh as i32 {
                continue;
            }
            let j = (py as u32 * ow + px as u32) as usize;
            if old.valid(j) {
                let centre = Vec2::new(px as f32 + 0.5, py as f32 + 0.5);
                let q = (centre - origin) / f + Vec2::splat(MARGIN as f32 + 0.5);
                observations.push((crate::lightmap::page::bilinear_taps(lw, lh, q), old.value[j]));
            }
        }
    }
    let unknown: Vec<usize> =
        texels.iter().map(|&(x, y, _)| (y as u32 * lw + x as u32) as usize).collect();
    fit(&mut local.value, &unknown, &observations);
    Reduced { factor, origin, size, local, texels }
}

/// Conjugate gradients on the normal equations of `sum_o (sum_taps w x - y)^2 + lambda sum_u
/// (x - x0)^2` over the texels `unknown` of `x` (the others fixed), per channel; `lambda`
/// (small) holds a texel no observation reaches at its start. Values are clamped at zero
/// after (light is not negative; the verification sees the clamped result).
fn fit(x: &mut [Vec3], unknown: &[usize], observations: &[([(u32, f32); 4], Vec3)]) {
    const LAMBDA: f32 = 1e-3;
    const ITERATIONS: usize = 60;
    if unknown.is_empty() || observations.is_empty() {
        return;
    }
    let mut slot = std::collections::HashMap::with_capacity(unknown.len());
    for (k, &u) in unknown.iter().enumerate() {
        slot.insert(u as u32, k);
    }
    // Observations as (unknown slot or fixed value, weight) taps and a target with the fixed
    // taps moved to its side.
    let rows: Vec<(Vec<(usize, f32)>, Vec3)> = observations
        .iter()
        .map(|(taps, y)| {
            let mut t = Vec::with_capacity(4);
            let mut rhs = *y;
            for &(i, w) in taps {
                if w == 0.0 {
                    continue;
                }
                match slot.get(&i) {
                    Some(&k) => t.push((k, w)),
                    None => rhs -= x[i as usize] * w,
                }
            }
            (t, rhs)
        })
        .collect();
    let x0: Vec<Vec3> = unknown.iter().map(|&u| x[u]).collect();
    let n = unknown.len();
    // A v = A^T A v + lambda v.
    let apply = |v: &[Vec3], out: &mut Vec<Vec3>| {
        out.clear();
        out.extend(v.iter().map(|q| *q * LAMBDA));
        for (t, _) in &rows {
            let r: Vec3 = t.iter().map(|&(k, w)| v[k] * w).sum();
            for &(k, w) in t {
                out[k] += r * w;
            }
        }
    };
    let mut b = x0.iter().map(|q| *q * LAMBDA).collect::<Vec<_>>();
    for (t, y) in &rows {
        for &(k, w) in t {
            b[k] += *y * w;
        }
    }
    let mut v = x0.clone();
    let mut av = Vec::with_capacity(n);
    apply(&v, &mut av);
    let mut r: Vec<Vec3> = b.iter().zip(&av).map(|(b, a)| *b - *a).collect();
    let mut p = r.clone();
    let dot = |a: &[Vec3], b: &[Vec3]| a.iter().zip(b).fold(Vec3::ZERO, |s, (x, y)| s + *x * *y);
    let mut rr = dot(&r, &r);
    let mut ap = Vec::with_capacity(n);
    for _ in 0..ITERATIONS {
        if rr.max_element() <= 1e-20 {
            break;
        }
        apply(&p, &mut ap);
        let pap = dot(&p, &ap);
        let alpha = Vec3::select(pap.cmpgt(Vec3::ZERO), rr / pap, Vec3::ZERO);
        for k in 0..n {
            v[k] += p[k] * alpha;
            r[k] -= ap[k] * alpha;
        }
        let rr_next = dot(&r, &r);
        let beta = Vec3::select(rr.cmpgt(Vec3::ZERO), rr_next / rr, Vec3::ZERO);
        for k in 0..n {
            p[k] = r[k] + p[k] * beta;
        }
        rr = rr_next;
    }
    for (k, &u) in unknown.iter().enumerate() {
        x[u] = if v[k].is_finite() { v[k].max(Vec3::ZERO) } else { x0[k] };
    }
}

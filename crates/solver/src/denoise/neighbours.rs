//! Where a texel's neighbours are on the surface: the texels' world features (from their
//! sample points), a hash grid of their positions, the tap that an à-trous offset reads (the
//! atlas texel if it lies where the surface continues, else the nearest texel of any chart
//! there; mirrored where the surface ends), and the 3 x 3 surface neighbourhoods of the
//! variance prefilter. See the rules in `super`'s docs.

use crate::lightmap::page::PageResult;
use crate::lightmap::raster::PageTexels;
use crate::trace::surface::BakeScene;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use rustc_hash::FxHashMap;

/// Per-texel surface features of one page: where each texel lies in the world.
#[derive(Clone, Debug)]
pub struct TexelFeatures {
    /// Page width, texels.
    pub width: u32,
    /// Page height, texels.
    pub height: u32,
    /// Mean world position of the texel's sample points, m.
    pub position: Vec<Vec3>,
    /// Unit interpolated vertex normal there (no normal map), world.
    pub normal: Vec<Vec3>,
    /// World offset of one texel step along the page's +x and +y, m (zero where the
    /// triangle's light-map UVs are degenerate).
    pub du: Vec<Vec3>,
    /// See `du`.
    pub dv: Vec<Vec3>,
    /// World size of the texel, `sqrt(|du x dv|)`, m.
    pub size: Vec<f32>,
    /// Texels the filter may read ([`PageResult::valid`]).
    pub valid: Vec<bool>,
}

/// The features of the valid texels of `page` (solved as `r`) from their sample points.
pub fn texel_features(s: &BakeScene, page: &PageTexels, r: &PageResult) -> TexelFeatures {
    let n = (page.width * page.height) as usize;
    let per: Vec<(Vec3, Vec3, Vec3, Vec3, f32)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let smps = page.texel(i);
            if !r.valid(i) || smps.is_empty() {
                return (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, 0.0);
            }
            let (mut p, mut nrm) = (Vec3::ZERO, Vec3::ZERO);
            for smp in smps {
                let t = smp.triangle as usize;
                let w = Vec3::new(1.0 - smp.b[0] - smp.b[1], smp.b[0], smp.b[1]);
                let tri = &s.bvh.triangles[t];
                p += tri[0] * w.x + tri[1] * w.y + tri[2] * w.z;
                let d = &s.tris[t];
                nrm += d.ns[0] * w.x + d.ns[1] * w.y + d.ns[2] * w.z;
            }
            p /= smps.len() as f32;
            let t0 = smps[0].triangle as usize;
            let nrm = nrm.try_normalize().unwrap_or(s.tris[t0].ng);
            let (du, dv) = match s.tris[t0].lm {
                Some((_, uv)) => world_per_texel(&s.bvh.triangles[t0], &uv),
                None => (Vec3::ZERO, Vec3::ZERO),
            };
            (p, nrm, du, dv, du.cross(dv).length().sqrt())
        })
        .collect();
    TexelFeatures {
        width: page.width,
        height: page.height,
        position: per.iter().map(|x| x.0).collect(),
        normal: per.iter().map(|x| x.1).collect(),
        du: per.iter().map(|x| x.2).collect(),
        dv: per.iter().map(|x| x.3).collect(),
        size: per.iter().map(|x| x.4).collect(),
        valid: (0..n).map(|i| r.valid(i) && per[i].4 > 0.0 && per[i].4.is_finite()).collect(),
    }
}

/// Lengyel's tangent solve on light-map UVs: the world offsets of one texel along +x and +y
/// of the page, for a triangle with world corners `p` and texel-space UVs `uv`. Zero for a
/// degenerate UV triangle.
fn world_per_texel(p: &[Vec3; 3], uv: &[Vec2; 3]) -> (Vec3, Vec3) {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let (d1, d2) = (uv[1] - uv[0], uv[2] - uv[0]);
    let det = d1.perp_dot(d2);
    if !(det.abs() > 1e-12) {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let r = 1.0 / det;
    let du = (e1 * d2.y - e2 * d1.y) * r;
    let dv = (e2 * d1.x - e1 * d2.x) * r;
    if du.is_finite() && dv.is_finite() {
        (du, dv)
    } else {
        (Vec3::ZERO, Vec3::ZERO)
    }
}

/// A hash grid over the valid texels' world positions, cells of twice the median texel size,
/// so that a query of radius up to one median texel reads at most the 2 x 2 x 2 cells around it. Each
/// cell's texels lie side by side in one array with their positions (the queries, most of the
/// denoiser's time on a scene of many small charts, read them without a jump per texel), in
/// texel order.
///
/// Most queries find nothing: on the breakfast room at 262k texels 33.3M of 35.0M (a tap that
/// left a small chart aims into the air past its edge), and each read up to eight hash-table
/// cells, out of cache. A bitmap of the occupied cells (one bit per hashed cell key, 16 bits
/// per occupied cell, so about one empty cell in 16 reads as occupied: 9M of the 157M empty
/// cells those queries visited) answers the rest from cache; the table is read only for cells the bitmap says may hold texels,
/// so the results are those of the table alone. A second bitmap (the *reach*) marks every cell
/// within half a cell of a texel, so that most of those queries end after one bit: on the
/// Cornell box at 16Ki texels (2 samples per texel, one thread, counted by callgrind) 1.84M of
/// the denoiser's 3.58M taps asked the grid, 315k passed the reach and 21.5k found a texel;
/// the taps' instructions fell from 1,281M to 827M, the bake's from 4,686M to 4,234M, with
/// the light maps the same bit for bit.
pub(super) struct Grid {
    cell: f32,
    /// Cell -> its range in `entries`.
    cells: FxHashMap<(i32, i32, i32), (u32, u32)>,
    /// Per texel of every cell: its world position and index.
    entries: Vec<(Vec3, u32)>,
    /// Bit [`occupancy_bit`] of each occupied cell set (a cell whose bit is clear is empty).
    occupied: Vec<u64>,
    /// `occupied`'s length in bits, minus one (a power of two).
    occupied_mask: u64,
    /// Bit [`occupancy_bit`] of every cell within half a cell of a texel set (see [`Grid::new`]).
    reach: Vec<u64>,
    /// `reach`'s length in bits, minus one (a power of two).
    reach_mask: u64,
}

/// The bit of cell `k` in a bitmap of `mask + 1` bits (a multiplicative hash of the three
/// coordinates; collisions only make an empty cell read as occupied).
fn occupancy_bit(k: (i32, i32, i32), mask: u64) -> u64 {
    let h = (k.0 as u32 as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (k.1 as u32 as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (k.2 as u32 as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    (h ^ (h >> 29)) & mask
}

impl Grid {
    pub(super) fn new(f: &TexelFeatures) -> Option<Grid> {
        let mut sizes: Vec<f32> =
            f.size.iter().zip(&f.valid).filter(|(_, v)| **v).map(|(s, _)| *s).collect();
        if sizes.is_empty() {
            return None;
        }
        let mid = sizes.len() / 2;
        let h = *sizes.select_nth_unstable_by(mid, f32::total_cmp).1;
        let cell = 2.0 * h;
        let mut lists: FxHashMap<(i32, i32, i32), Vec<u32>> = FxHashMap::default();
        for (i, p) in f.position.iter().enumerate() {
            if f.valid[i] {
                lists.entry(key(*p, cell, 0.0)).or_default().push(i as u32);
            }
        }
        let mut cells = FxHashMap::default();
        cells.reserve(lists.len());
        let mut entries = Vec::with_capacity(lists.values().map(Vec::len).sum());
        for (k, list) in lists {
            cells.insert(k, (entries.len() as u32, list.len() as u32));
            entries.extend(list.iter().map(|&q| (f.position[q as usize], q)));
        }
        let bits = (16 * cells.len() as u64).next_power_of_two().max(64);
        let mut occupied = vec![0u64; (bits / 64) as usize];
        for k in cells.keys() {
            let b = occupancy_bit(*k, bits - 1);
            occupied[(b / 64) as usize] |= 1 << (b % 64);
        }
        // The reach bitmap: a cell's bit is set where a texel lies within half a cell of it
        // (every cell that the box `p +- cell / 2` of a texel `p` touches), so a query of
        // radius up to half a cell whose own cell's bit is clear has no texel within reach:
        // one bit read instead of up to eight.
        let reach_bits = (64 * cells.len() as u64).next_power_of_two().max(64);
        let mut reach = vec![0u64; (reach_bits / 64) as usize];
        for &(p, _) in &entries {
            let (lo, hi) = (
                key(p - Vec3::splat(0.5 * cell), cell, 0.0),
                key(p + Vec3::splat(0.5 * cell), cell, 0.0),
            );
            for z in [lo.2, hi.2] {
                for y in [lo.1, hi.1] {
                    for x in [lo.0, hi.0] {
                        let b = occupancy_bit((x, y, z), reach_bits - 1);
                        reach[(b / 64) as usize] |= 1 << (b % 64);
                    }
                }
            }
        }
        Some(Grid {
            cell,
            cells,
            entries,
            occupied,
            occupied_mask: bits - 1,
            reach,
            reach_mask: reach_bits - 1,
        })
    }

    /// The valid texel nearest `target` within `radius` whose normal faces `normal`'s side.
    fn nearest(&self, f: &TexelFeatures, target: Vec3, radius: f32, normal: Vec3) -> Option<u32> {
        let radius = radius.min(0.5 * self.cell);
        let b = occupancy_bit(key(target, self.cell, 0.0), self.reach_mask);
        if self.reach[(b / 64) as usize] & (1 << (b % 64)) == 0 {
            return None;
        }
        // The cells the query's box touches: one or two along each axis (its width is at most
        // a cell), among the 2 x 2 x 2 around it; the others hold no texel within `radius`.
        let (lo, hi) = (
            key(target - Vec3::splat(radius), self.cell, 0.0),
            key(target + Vec3::splat(radius), self.cell, 0.0),
        );
        let mut best: Option<(f32, u32)> = None;
        for z in lo.2..=hi.2 {
            for y in lo.1..=hi.1 {
                for x in lo.0..=hi.0 {
                    let b = occupancy_bit((x, y, z), self.occupied_mask);
                    if self.occupied[(b / 64) as usize] & (1 << (b % 64)) == 0 {
                        continue;
                    }
                    let Some(&(start, len)) = self.cells.get(&(x, y, z)) else { continue };
                    for &(pos, q) in &self.entries[start as usize..(start + len) as usize] {
                        let d = pos.distance_squared(target);
                        if d < radius * radius
                            && best.is_none_or(|b| d < b.0)
                            && f.normal[q as usize].dot(normal) > 0.0
                        {
                            best = Some((d, q));
                        }
                    }
                }
            }
        }
        best.map(|b| b.1)
    }
}

/// The grid cell of `p` (coordinates shifted by `shift` cells), clamped into `i32`.
fn key(p: Vec3, cell: f32, shift: f32) -> (i32, i32, i32) {
    let c = p / cell + Vec3::splat(shift);
    // Clamp, truncate, step down where truncation rounded up: `floor` without a call to libm's
    // `floorf`, which the baseline x86-64 target has no instruction for (it was 8% of the
    // denoiser's instructions). The same cell as `floor` then clamp for every input, NaN
    // (cell 0) and values beyond i32 (clamped) included.
    let k = |x: f32| {
        let x = x.clamp(i32::MIN as f32, i32::MAX as f32);
        let t = x as i32;
        if (t as f32) > x {
            t - 1
        } else {
            t
        }
    };
    (k(c.x), k(c.y), k(c.z))
}

/// What every tap of one texel reads of it, loaded once per texel and pass rather than once
/// per tap (its 25 taps and their mirrored retries).
#[derive(Clone, Copy)]
pub(super) struct Origin {
    p: usize,
    x: i32,
    y: i32,
    position: Vec3,
    du: Vec3,
    dv: Vec3,
    size: f32,
    normal: Vec3,
}

impl Origin {
    pub(super) fn new(f: &TexelFeatures, p: usize) -> Origin {
        let w = f.width as i32;
        Origin {
            p,
            x: (p as i32) % w,
            y: (p as i32) / w,
            position: f.position[p],
            du: f.du[p],
            dv: f.dv[p],
            size: f.size[p],
            normal: f.normal[p],
        }
    }
}

/// The texel that tap `(a, b)` at step `step` of the texel at `o` reads (see the module docs).
pub(super) fn tap_from(
    f: &TexelFeatures,
    grid: &Grid,
    o: &Origin,
    a: i32,
    b: i32,
    step: i32,
) -> Option<u32> {
    if a == 0 && b == 0 {
        return Some(o.p as u32);
    }
    let (w, h) = (f.width as i32, f.height as i32);
    let target = o.position + (o.du * a as f32 + o.dv * b as f32) * step as f32;
    let hp = o.size;
    let (qx, qy) = (o.x + a * step, o.y + b * step);
    if qx >= 0 && qy >= 0 && qx < w && qy < h {
        let q = (qy * w + qx) as usize;
        // Conformal charts bend away from the texel's own linear map over long steps: allow
        // a sixteenth of a texel per texel of offset (at least two steps' worth).
        let reach = step * a.abs().max(b.abs()).max(2);
        let tol = 0.75 * hp * (1.0 + reach as f32 / 16.0);
        if f.valid[q] && f.position[q].distance_squared(target) < tol * tol {
            return Some(q as u32);
        }
    }
    grid.nearest(f, target, 0.75 * hp, o.normal)
}

/// Where a tap at offset `a` (in steps, |a| <= 2) that left the surface goes instead: mirrored
/// past the other side's taps (-1 -> 3, -2 -> 4, and likewise for +1, +2), so the fit keeps
/// five positions along that axis.
fn mirror(a: i32) -> i32 {
    -(a + 2 * a.signum())
}

/// The offsets a tap at `(a, b)` that left the surface tries instead, in order: mirrored along
/// x, along y, along both (see [`mirror`]); never `(a, b)` itself.
pub(super) fn mirrored(a: i32, b: i32) -> impl Iterator<Item = (i32, i32)> {
    let (sa, sb) = (mirror(a), mirror(b));
    [(sa, b), (a, sb), (sa, sb)].into_iter().filter(move |&t| t != (a, b))
}

/// The 3x3 surface neighbourhood of every valid texel (itself first), with the Gaussian
/// weights 1/4, 1/8, 1/16, for the variance prefilter and the residual estimate.
pub(super) fn neighbourhoods(f: &TexelFeatures, grid: &Grid) -> Vec<Vec<(u32, f32)>> {
    (0..f.valid.len())
        .into_par_iter()
        .map(|p| {
            if !f.valid[p] {
                return Vec::new();
            }
            let mut out = Vec::with_capacity(9);
            let origin = Origin::new(f, p);
            for b in -1..=1i32 {
                for a in -1..=1i32 {
                    if let Some(q) = tap_from(f, grid, &origin, a, b, 1) {
                        let w = [0.25, 0.125, 0.0625][(a.abs() + b.abs()) as usize];
                        if f.normal[q as usize].dot(f.normal[p]) > 0.5 {
                            out.push((q, w));
                        }
                    }
                }
            }
            out
        })
        .collect()
}

/// The weighted mean of `x` over each texel's 3x3 neighbourhood (or any weighted neighbour
/// lists `nb`; a texel without neighbours keeps its value). `T`: a luminance, a variance or a
/// colour.
pub(super) fn prefilter<T>(nb: &[Vec<(u32, f32)>], x: &[T]) -> Vec<T>
where
    T: Copy
        + Default
        + Send
        + Sync
        + std::ops::Add<Output = T>
        + std::ops::Mul<f32, Output = T>
        + std::ops::Div<f32, Output = T>,
{
    nb.par_iter()
        .enumerate()
        .map(|(p, list)| {
            let (mut s, mut w) = (T::default(), 0.0f32);
            for &(q, k) in list {
                s = s + x[q as usize] * k;
                w += k;
            }
            if w > 0.0 {
                s / w
            } else {
                x[p]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use crate::denoise::regression::{second_order_weights, Tap};
    use crate::denoise::B3;

    /// The 5 x 5 taps of a texel whose surface holds only the offsets `keep` admits, with
    /// the kernel's weights: dropped where they leave it, or (`mirrored`) moved as the
    /// filter moves them.
    fn border_taps(keep: impl Fn(i32, i32) -> bool, mirrored: bool) -> (Vec<Tap>, Vec<f32>) {
        let (mut taps, mut w) = (Vec::new(), Vec::new());
        for b in -2..=2i32 {
            for a in -2..=2i32 {
                let k = B3[(a + 2) as usize] * B3[(b + 2) as usize];
                let tries =
                    std::iter::once((a, b)).chain(super::mirrored(a, b).filter(|_| mirrored));
                if let Some((x, y)) = tries.into_iter().find(|&(x, y)| keep(x, y)) {
                    taps.push((taps.len(), 0.0, x as f32, y as f32));
                    w.push(k);
                }
            }
        }
        (taps, w)
    }

    #[test]
    fn the_grid_finds_the_nearest_texel_a_brute_force_search_finds() {
        // Texels (0.02 m) on two crossing planes 0.5 m across, a third a sliver's distance from one of them and
        // facing the other way, and points scattered between them (one in five facing away);
        // queries near texels and anywhere in the box, at radii up to the half cell the grid
        // reads: every answer, early outs included (the occupancy and reach bitmaps), is the
        // nearest valid texel within the radius that faces the query's side, or none, as a
        // search over every texel says.
        use crate::trace::sampling::Rng;
        use glam::Vec3;
        let mut rng = Rng::new(11, 0, 0, 0);
        let mut position = Vec::new();
        let mut normal = Vec::new();
        for i in 0..4000 {
            let (a, b, c, pick) =
                (0.5 * rng.f32() - 0.25, 0.5 * rng.f32() - 0.25, 0.5 * rng.f32() - 0.25, rng.f32());
            let (p, n) = match i % 4 {
                0 => (Vec3::new(a, 0.0, b), Vec3::Y),
                1 => (Vec3::new(0.0, a, b), Vec3::X),
                2 => (Vec3::new(a, 0.001, b), -Vec3::Y),
                _ => (Vec3::new(a, b, c), if pick < 0.2 { -Vec3::Z } else { Vec3::Z }),
            };
            position.push(p);
            normal.push(n);
        }
        let n = position.len();
        let valid: Vec<bool> = (0..n).map(|i| i % 17 != 0).collect();
        let feats = super::TexelFeatures {
            width: n as u32,
            height: 1,
            position,
            normal,
            du: vec![Vec3::ZERO; n],
            dv: vec![Vec3::ZERO; n],
            size: vec![0.02; n],
            valid,
        };
        let grid = super::Grid::new(&feats).unwrap();
        let brute = |t: Vec3, radius: f32, facing: Vec3| -> Option<u32> {
            let radius = radius.min(0.5 * grid.cell);
            (0..n)
                .filter(|&q| feats.valid[q] && feats.normal[q].dot(facing) > 0.0)
                .map(|q| (feats.position[q].distance_squared(t), q))
                .filter(|(d, _)| *d < radius * radius)
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, q)| q as u32)
        };
        let (mut found, mut none) = (0, 0);
        for k in 0..20000 {
            let base = feats.position[(rng.next_u32() as usize) % n];
            let jitter = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5);
            let t = if k % 2 == 0 { base + 0.04 * jitter } else { 0.7 * jitter };
            let radius = 0.02 * (0.25 + 1.5 * rng.f32());
            let facing = [Vec3::Y, Vec3::X, -Vec3::Y, Vec3::Z, -Vec3::Z][k % 5];
            let want = brute(t, radius, facing);
            assert_eq!(
                grid.nearest(&feats, t, radius, facing),
                want,
                "query {k} at {t}, radius {radius}"
            );
            if want.is_some() {
                found += 1;
            } else {
                none += 1;
            }
        }
        // Both outcomes are exercised.
        assert!(found > 2000 && none > 2000, "found {found}, none {none}");
    }

    #[test]
    fn the_cell_key_is_floor_then_clamp_for_every_input() {
        // `key` floors without libm: against `floor` then the clamp it replaced, on values at
        // and around integers, halves, the f32 integer limit (2^23, 2^24), i32's range and
        // beyond, infinities and NaN.
        let reference = |x: f32| x.floor().clamp(i32::MIN as f32, i32::MAX as f32) as i32;
        let mut xs = vec![
            0.0f32,
            -0.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            8388608.0,
            16777216.0,
            2147483520.0,
            2147483648.0,
            3e9,
            -2147483648.0,
            -2147483904.0,
            -3e9,
            1e-30,
            -1e-30,
        ];
        for i in -40..=40 {
            let b = i as f32 * 0.5;
            xs.extend([
                b,
                b + 1e-4,
                b - 1e-4,
                f32::from_bits(b.to_bits() + 1),
                f32::from_bits(b.to_bits().saturating_sub(1)),
            ]);
        }
        for x in xs {
            assert_eq!(
                super::key(glam::Vec3::splat(x), 1.0, 0.0),
                (reference(x), reference(x), reference(x)),
                "x = {x:e}"
            );
        }
    }

    #[test]
    fn mirrored_border_taps_keep_the_quadratic_exact_and_cut_its_noise() {
        // The noise gain (sum of squared kernel weights: 1 would keep all of a texel's noise)
        // of the quadratic fit at a border and a corner, with the taps that left the surface
        // dropped (0.400, 0.900) and mirrored (0.332, 0.613), from numpy's solve of the same
        // normal equations.
        let quad =
            |x: f32, y: f32| 1.0 + 0.3 * x - 0.2 * y + 0.05 * x * x + 0.04 * x * y - 0.03 * y * y;
        for (name, keep, dropped, mirrored) in [
            ("border", &(|a: i32, _: i32| a >= 0) as &dyn Fn(i32, i32) -> bool, 0.400, 0.332),
            ("corner", &|a: i32, b: i32| a >= 0 && b >= 0, 0.900, 0.613),
        ] {
            for (m, want) in [(false, dropped), (true, mirrored)] {
                let (taps, w) = border_taps(keep, m);
                let l = second_order_weights(&taps, &w);
                let at_centre: f32 =
                    taps.iter().zip(&l).map(|(&(_, _, x, y), &k)| k * quad(x, y)).sum();
                assert!(
                    (at_centre - 1.0).abs() < 1e-4,
                    "{name} (mirrored {m}): the quadratic is reproduced: {at_centre}"
                );
                let gain: f32 = l.iter().map(|k| k * k).sum();
                assert!(
                    (gain - want).abs() < 2e-3,
                    "{name} (mirrored {m}): noise gain {gain}, want {want}"
                );
            }
        }
    }
}

//! The sub-texel probe: a denser look at a few texels, to see lighting detail that lies
//! between a texel's 2x2 strata (a slatted blind's stripes, a column's shadow narrower than a
//! texel), which the strata-based `detail` assumes smooth.
//!
//! One texel in [`PROBE_EVERY`] (at least [`MIN_PROBED`] per page; chosen by a hash of page
//! and texel, so the same texels for the same inputs) is sampled at 8 x 8 sub-texel points with [`PROBE_SAMPLES`] path samples
//! each, through the same light code as the bake. Its detail is the mean squared miss of the
//! light map, read bilinearly at each point, against that point's mean, less the points' own
//! noise. Over the probed texels of each instance (of the page, for an instance with too few)
//! this gives the relative resolution error as the probe sees it, and that instance's texels
//! are set so their resolution error matches the probe's: their `sqrt(detail)` scaled, up or
//! down (the strata's detail, clamped at zero texel by texel, errs high where their samples are
//! noisy), so the detail stays where the strata found it; or, where the strata saw almost
//! nothing (a pattern their 2x2 points alias), the missing relative error added in proportion
//! to brightness; or, where they could not look (one sample per point, 4 samples per texel or
//! fewer), the missing mean square spread where the light map misses its points. Points
//! under or inside other geometry (most of their rays on back faces) are left out, as the
//! strata leave theirs: no camera sees them. Cost: 64 x [`PROBE_SAMPLES`] / [`PROBE_EVERY`] samples per texel on average (5 at
//! the defaults: 8% of a 64-sample bake), reported as `probe_samples`.

use super::{variance_of_mean, Ctx, RayCounts};
use crate::lightmap::page::{bilinear, bilinear_taps, luminance, PageResult};
use crate::lightmap::raster::PageTexels;
use crate::trace::sampling::{mix64, Rng};
use glam::{Vec2, Vec3};
use rayon::prelude::*;

/// One texel in this many is probed.
pub const PROBE_EVERY: u64 = 100;
/// Texels probed at least on a page (all of them on a page with fewer).
pub const MIN_PROBED: u64 = 64;
/// Probed texels an instance needs for a gap of its own.
const MIN_GROUP: usize = 4;
/// Path samples per sub-texel point.
pub const PROBE_SAMPLES: u32 = 8;
/// Sub-texel points per axis.
const GRID: u32 = 8;

/// What the probe saw on one page.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ProbeStats {
    /// Texels probed.
    pub texels: usize,
    /// Path samples the probe took.
    pub samples: u64,
    /// Over the probed texels, the RMS of the strata's detail over their mean brightness.
    pub strata_rel: f64,
    /// The same from the 8 x 8 probe (its mean squared miss, less its points' noise).
    pub probe_rel: f64,
    /// How the miss falls with the texel size, measured on the probe's own points: level `l`
    /// regroups a probed texel's 8 x 8 points into cells of `8 >> l` points a side (a light
    /// map at 1x, 2x and 4x the density, each cell read as its points' mean) and sums, over
    /// the probed texels, the mean squared miss of the points against their cell (less their
    /// noise: `sum (m - c)^2 - (1 - 1/n) sum var` per cell of `n` points), in luminance^2.
    pub cell_miss: [f64; 3],
    /// The sums of squares of the probed texels' level misses, for their standard errors.
    pub cell_miss_sq: [f64; 3],
    /// The sum of the products of the probed texels' level 0 and level 1 misses (the two are
    /// measured on the same points, so their ratio is known better than either).
    pub cell_miss_cross: f64,
    /// Over the probed texels, the sum of each texel's mean squared miss (the light map read
    /// bilinearly at its points against their means, less their noise), luminance^2.
    #[serde(default)]
    pub point_miss: f64,
    /// The same of the square of each texel's mean miss (less the noise of that mean): the
    /// part of the miss that a block covering the whole texel still sees. The rest averages to
    /// zero over the texel (a normal map's bumps inside it), and a render block covering it
    /// averages it away ([`ProbeStats::texel_share`]).
    #[serde(default)]
    pub texel_miss: f64,
}

impl ProbeStats {
    /// The same counts over several pages (their sums add).
    pub fn pooled<'a>(stats: impl IntoIterator<Item = &'a ProbeStats>) -> ProbeStats {
        let mut all = ProbeStats::default();
        for s in stats {
            all.texels += s.texels;
            all.samples += s.samples;
            for l in 0..3 {
                all.cell_miss[l] += s.cell_miss[l];
                all.cell_miss_sq[l] += s.cell_miss_sq[l];
            }
            all.cell_miss_cross += s.cell_miss_cross;
            all.point_miss += s.point_miss;
            all.texel_miss += s.texel_miss;
        }
        all
    }

    /// The share of the light map's miss at sub-texel detail that does not average to zero
    /// over a texel (`texel_miss / point_miss`, in [0, 1]): a smooth gradient read bilinearly,
    /// or a shadow the texel's value misses as a whole, keep it near 1; a normal map's bumps
    /// inside the texel, near 0. 1 where the probe measured no miss (all of it shared, the
    /// prediction before the probe told the two apart). See [`crate::render::render_noise`].
    pub fn texel_share(&self) -> f32 {
        if self.point_miss > 0.0 && self.point_miss.is_finite() && self.texel_miss.is_finite() {
            (self.texel_miss / self.point_miss).clamp(0.0, 1.0) as f32
        } else {
            1.0
        }
    }

    /// The measured exponent of the resolution error against the texel size: a doubling of
    /// the density divides the RMS miss by `2^exponent`, from the probe's levels 0 and 1
    /// (`log2(miss_0 / miss_1) / 2`, the miss being a mean square). It is the scaling of
    /// `detail` (an RMS miss, which is what the probe matches the texels to): 1/2 at a sharp
    /// shadow edge (the cells it crosses miss by a constant, their share of the area falls as
    /// `h`), 1 for a smooth gradient read cell by cell (a bilinear read falls faster there, so
    /// this errs towards more density). Level 2 (2 points a side) is kept in the report but not
    /// used: it resolves an edge too coarsely (a step between its two points reads as a
    /// quarter miss, not the mean 1/6), which would raise the exponent. The ratio of the two
    /// levels is a ratio estimator over the probed texels, paired (both levels read the same
    /// points), whose standard error comes with it: `(exponent, standard error)`, the exponent
    /// clamped to [[`MIN_EXPONENT`], [`MAX_EXPONENT`]]. `None` when level 0's miss is not two
    /// standard errors above zero (too little detail measured to say).
    pub fn resolution_exponent(&self) -> Option<(f64, f64)> {
        let k = self.texels as f64;
        if k < 2.0 {
            return None;
        }
        let mean = |l: usize| self.cell_miss[l] / k;
        let se = |l: usize| ((self.cell_miss_sq[l] / k - mean(l).powi(2)).max(0.0) / k).sqrt();
        let (a0, a1) = (mean(0), mean(1));
        if !(a0 > 2.0 * se(0)) {
            return None;
        }
        if !(a1 > 2.0 * se(1)) {
            // Level 1's miss is lost in its noise: the detail falls faster than the probe can
            // tell, as far as its two standard errors bound it.
            let r = a0 / (a1.max(0.0) + 2.0 * se(1)).max(1e-300);
            return Some(((0.5 * r.log2()).clamp(MIN_EXPONENT, MAX_EXPONENT), f64::INFINITY));
        }
        // R = sum x / sum y, var(R) ~ var(x - R y) / (k mean(y)^2); the exponent is
        // log2(R) / 2, so its standard error is se(R) / (2 R ln 2).
        let r = a0 / a1;
        let var_d = ((self.cell_miss_sq[0] - 2.0 * r * self.cell_miss_cross
            + r * r * self.cell_miss_sq[1])
            / k)
            .max(0.0);
        let se_r = (var_d / k).sqrt() / a1;
        Some((
            (0.5 * r.log2()).clamp(MIN_EXPONENT, MAX_EXPONENT),
            se_r / (2.0 * r * std::f64::consts::LN_2),
        ))
    }
}

/// The smallest resolution exponent [`ProbeStats::resolution_exponent`] states: below it,
/// detail finer than a quarter texel (a grille's stripes) dominates and would advise
/// densities without bound.
pub const MIN_EXPONENT: f64 = 0.25;
/// The largest: a bilinear read of smooth light falls as `h^2`.
pub const MAX_EXPONENT: f64 = 2.0;

/// The misses of one probed texel's points against cells of 8, 4 and 2 points a side (see
/// [`ProbeStats::cell_miss`]): `points` are `(x, y, mean, variance of the mean)` on the 8 x 8
/// grid, each level's miss a mean over the points.
fn cell_levels(points: &[(u32, u32, f64, f64)]) -> [f64; 3] {
    let mut out = [0.0; 3];
    if points.is_empty() {
        return out;
    }
    for (l, o) in out.iter_mut().enumerate() {
        let side = GRID >> l;
        let cells = (GRID / side) as usize;
        // (points, sum, sum of squares, sum of variances) per cell.
        let mut c = vec![(0u32, 0.0f64, 0.0f64, 0.0f64); cells * cells];
        for &(x, y, m, v) in points {
            let e = &mut c[(y / side) as usize * cells + (x / side) as usize];
            e.0 += 1;
            e.1 += m;
            e.2 += m * m;
            e.3 += v;
        }
        let miss: f64 = c
            .iter()
            .filter(|e| e.0 > 0)
            .map(|&(n, s, sq, v)| (sq - s * s / n as f64) - (1.0 - 1.0 / n as f64) * v)
            .sum();
        *o = miss / points.len() as f64;
    }
    out
}

/// Probes a solved page and raises its `detail` where the probe sees more (module docs).
///
/// Reports itself as the stage `probe{label}`, in texels.
#[allow(clippy::too_many_arguments)]
pub(super) fn probe(
    ctx: &Ctx,
    page: &PageTexels,
    page_index: u64,
    r: &mut PageResult,
    lum_page: &[Vec3],
    var_page: &[f32],
    shape: &[Option<f32>],
    seed: u64,
    bounces: u32,
    counts: &mut RayCounts,
    progress: &dyn crate::progress::Progress,
    label: &str,
) -> ProbeStats {
    let w = page.width as usize;
    let n = w * page.height as usize;
    // One in PROBE_EVERY, but at least about MIN_PROBED texels on a small page, or the
    // estimate rests on a handful of texels.
    let valid = (0..n).filter(|&i| r.valid(i)).count() as u64;
    let every = (valid / MIN_PROBED).clamp(1, PROBE_EVERY);
    let chosen: Vec<usize> = (0..n)
        .filter(|&i| {
            r.valid(i)
                && mix64(seed ^ mix64(page_index ^ mix64(i as u64 ^ 0x9A0B))).is_multiple_of(every)
        })
        .collect();
    if chosen.is_empty() {
        return ProbeStats::default();
    }
    progress.begin(&format!("probe{label}"), chosen.len() as u64, "texels");
    let results: Vec<(f64, [f64; 3], u64, RayCounts, f64)> = chosen
        .par_iter()
        .map(|&i| {
            let mut c = RayCounts::default();
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let samples = page.texel(i);
            let mut rng = Rng::new(seed, page_index, i as u64, 0x9A0B);
            let (mut miss, mut pts, mut taken) = (0.0f64, 0u32, 0u64);
            // The sum of the points' misses and of their means' variances, for the texel's
            // mean miss.
            let (mut miss_sum, mut var_sum) = (0.0f64, 0.0f64);
            // Per texel the texel's mean read-back blends, the sum of its weights over the
            // points (at most the 3 x 3 texels around it), for the noise of that mean.
            let mut mean_taps: Vec<(u32, f64)> = Vec::with_capacity(9);
            let mut points = Vec::with_capacity((GRID * GRID) as usize);
            for gy in 0..GRID {
                for gx in 0..GRID {
                    let uv = Vec2::new(
                        x + (gx as f32 + 0.5) / GRID as f32,
                        y + (gy as f32 + 0.5) / GRID as f32,
                    );
                    // The texel's triangle that holds this point, if any.
                    let Some((t, b1, b2)) = samples.iter().find_map(|s| {
                        let (_, tri) = ctx.s.tris[s.triangle as usize].lm?;
                        let d = (tri[1] - tri[0]).perp_dot(tri[2] - tri[0]);
                        if d.abs() < 1e-20 {
                            return None;
                        }
                        let b1 = (uv - tri[0]).perp_dot(tri[2] - tri[0]) / d;
                        let b2 = (tri[1] - tri[0]).perp_dot(uv - tri[0]) / d;
                        (b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0).then_some((s.triangle, b1, b2))
                    }) else {
                        continue;
                    };
                    let sp = ctx.texel_point(t, b1, b2);
                    let (mut sum, mut sq, mut back) = (Vec3::ZERO, 0.0f64, 0u32);
                    for _ in 0..PROBE_SAMPLES {
                        let (v, b) = ctx.path(&sp, bounces, &mut rng, &mut c);
                        let v = super::finite_or_counted(v, &mut c.non_finite.punctual);
                        sum += v;
                        sq += (luminance(v) as f64).powi(2);
                        back += b as u32;
                    }
                    taken += PROBE_SAMPLES as u64;
                    // A point under or inside other geometry (most of its rays hit back faces,
                    // the rule the bake's own sample points follow) is seen by no camera: its
                    // darkness is not a miss of the light map. Counted, it was most of what the
                    // probe found on `palette` and `instances` (crates standing on the ground)
                    // at 16Ki texels.
                    if 2 * back > PROBE_SAMPLES {
                        continue;
                    }
                    let m = luminance(sum / PROBE_SAMPLES as f32) as f64;
                    let rec = luminance(bilinear(lum_page, page.width, page.height, uv)) as f64;
                    let var = variance_of_mean(sq, m, PROBE_SAMPLES) as f64;
                    points.push((gx, gy, m, var));
                    // Less the point's own noise and the light map's there (that of the texels
                    // its read-back blends, as for the strata).
                    let taps = bilinear_taps(page.width, page.height, uv);
                    miss += (rec - m).powi(2) - var - read_noise(var_page, &taps);
                    for (k, wk) in taps {
                        match mean_taps.iter_mut().find(|t| t.0 == k) {
                            Some(t) => t.1 += wk as f64,
                            None => mean_taps.push((k, wk as f64)),
                        }
                    }
                    miss_sum += rec - m;
                    var_sum += var;
                    pts += 1;
                }
            }
            // Unclamped: summed over texels below, the points' noise (subtracted) cancels; a
            // per-texel clamp at zero would leave a positive bias where noise dominates.
            let d = if pts > 0 { miss / pts as f64 } else { 0.0 };
            // The texel's mean miss squared, less its noise: the points' (independent) and the
            // light map's, which their mean reads through each texel's bilinear weights averaged
            // over the points (over a whole texel 9/16 on itself, 3/32 on each side neighbour,
            // 1/64 on each corner one).
            let t = if pts > 0 {
                let k = pts as f64;
                let map_noise: f64 = mean_taps
                    .iter()
                    .map(|&(q, wsum)| (wsum / k).powi(2) * var_page[q as usize] as f64)
                    .sum();
                (miss_sum / k).powi(2) - var_sum / (k * k) - map_noise
            } else {
                0.0
            };
            progress.advance(1);
            (d, cell_levels(&points), taken, c, t)
        })
        .collect();
    progress.end();
    // Per instance (a texel's group is its first sample's instance): over its probed texels,
    // the mean squared miss the probe measured and the strata's detail, and the mean
    // brightness. An instance with fewer than MIN_GROUP probed texels takes the page's sums.
    // Means of squares, not of their roots: the probe's points are noisy (8 samples each) and
    // the noise it subtracts cancels only in a sum.
    let group = |i: usize| {
        page.texel(i).first().map_or(u32::MAX, |s| ctx.s.tris[s.triangle as usize].instance)
    };
    // (probe miss, strata detail, brightness, texels, probe miss squared, shape, texels with
    // a shape) summed over a group's probed texels.
    type Sums = (f64, f64, f64, usize, f64, f64, usize);
    let mut sums: std::collections::BTreeMap<u32, Sums> = std::collections::BTreeMap::new();
    let mut all: Sums = Default::default();
    let mut samples = 0u64;
    let (mut cell_miss, mut cell_miss_sq, mut cell_miss_cross) = ([0.0f64; 3], [0.0f64; 3], 0.0f64);
    let (mut point_miss, mut texel_miss) = (0.0f64, 0.0f64);
    for (&i, (d, levels, taken, c, t)) in chosen.iter().zip(&results) {
        point_miss += *d;
        texel_miss += *t;
        for l in 0..3 {
            cell_miss[l] += levels[l];
            cell_miss_sq[l] += levels[l] * levels[l];
        }
        cell_miss_cross += levels[0] * levels[1];
        let (a, b, m) = (*d, r.detail[i].max(0.0) as f64, luminance(r.value[i]) as f64);
        for e in [sums.entry(group(i)).or_default(), &mut all] {
            e.0 += a;
            e.1 += b;
            e.2 += m;
            e.3 += 1;
            e.4 += a * a;
            if let Some(sh) = shape.get(i).copied().flatten() {
                e.5 += sh as f64;
                e.6 += 1;
            }
        }
        samples += taken;
        *counts = counts.add(*c);
    }
    // (probe RMS miss, its upper bound, strata RMS detail, mean brightness) of a group. The
    // bound adds two standard errors of the mean miss (from its spread over the probed
    // texels): below its noise floor the probe cannot say the detail is smaller.
    let rms = |v: &Sums| -> (f64, f64, f64, f64) {
        let k = v.3.max(1) as f64;
        let mean = v.0 / k;
        let se = ((v.4 / k - mean * mean).max(0.0) / k).sqrt();
        (mean.max(0.0).sqrt(), (mean + 2.0 * se).max(0.0).sqrt(), (v.1 / k).sqrt(), v.2 / k)
    };
    let (pa, _, pb, pm) = rms(&all);
    let stats = ProbeStats {
        texels: chosen.len(),
        samples,
        strata_rel: pb / pm.max(1e-30),
        probe_rel: pa / pm.max(1e-30),
        cell_miss,
        cell_miss_sq,
        cell_miss_cross,
        point_miss,
        texel_miss,
    };

    // How an instance's texels are raised: where the strata saw a fair part of what the probe
    // sees (a quarter), in proportion to what they saw (the detail stays where they found it:
    // uniform texels stay at zero); where they saw almost nothing (a pattern their 2x2 points
    // alias, as a grille's stripes), by the missing relative error in proportion to brightness.
    //
    // Where the strata could not measure at all (one sample per point: `shape` holds their
    // miss, of the noise-free punctual part where that lights the texel most, else of the
    // whole, noise included), the missing mean square is spread in proportion to that miss
    // instead: detail lies where the light map misses its points most, at a spot light's rim
    // or a shadow's edge, not in proportion to brightness. Spread by brightness, a rim's
    // detail covered the whole page as a uniform relative error, and `textured` at 16Ki texels
    // and 4 samples per texel was predicted at 4x its measured error (a mean of square roots
    // is largest for a uniform spread).
    #[derive(Clone, Copy)]
    enum Raise {
        Scale(f64),
        Add(f64),
        Shape(f64),
    }
    let raise = |v: &Sums| -> Option<Raise> {
        let (a, a_hi, b, m) = rms(v);
        if m <= 0.0 || (a == 0.0 && b == 0.0) {
            None
        } else if b > a_hi {
            // Down, to the probe's upper bound: the strata's detail is clamped at zero texel
            // by texel, so where their few samples are noisy it errs high.
            Some(Raise::Scale(a_hi / b))
        } else if b >= a {
            None
        } else if b > 0.25 * a {
            Some(Raise::Scale(a / b))
        } else if 2 * v.6 >= v.3 && v.5 / v.3 as f64 >= 0.25 * (a * a - b * b) {
            // Most of the group's strata could not measure (a texel with fewer points took
            // several samples at each); the missing mean square goes to those that could not,
            // so that the group's mean over its probed texels is the probe's (a ratio over the
            // same texels: where a shadow edge crosses one, both see it). Only where the shape
            // shows at least a quarter of what the probe saw, as for the strata above: where
            // the points missed it (detail between them), a scale on their small miss made a
            // few texels carry the page's detail (`palette`'s radiosity bakes at 4 samples per
            // texel were predicted at 330 relative L1), and it goes by brightness instead.
            Some(Raise::Shape((a * a - b * b) * v.3 as f64 / v.5))
        } else {
            Some(Raise::Add((a - b) / m))
        }
    };
    let page_raise = raise(&all);
    let raise_of: std::collections::BTreeMap<u32, Option<Raise>> =
        sums.iter().filter(|(_, v)| v.3 >= MIN_GROUP).map(|(k, v)| (*k, raise(v))).collect();
    for i in 0..n {
        if r.valid(i) {
            let rz = raise_of.get(&group(i)).copied().unwrap_or(page_raise);
            let d = (r.detail[i].max(0.0) as f64).sqrt();
            let s = match rz {
                None => continue,
                Some(Raise::Scale(f)) => d * f,
                Some(Raise::Add(g)) => d + g * luminance(r.value[i]) as f64,
                Some(Raise::Shape(l)) => {
                    (d * d + l * shape.get(i).copied().flatten().unwrap_or(0.0) as f64).sqrt()
                }
            };
            r.detail[i] = (s * s) as f32;
        }
    }
    stats
}

/// The noise of the light map read bilinearly through `taps` (a point's
/// [`bilinear_taps`]): `sum w_k^2 var_k` over the texels it blends, of per-texel variances
/// `var` (luminance^2).
pub(super) fn read_noise(var: &[f32], taps: &[(u32, f32); 4]) -> f64 {
    taps.iter().map(|&(k, wk)| (wk as f64).powi(2) * var[k as usize] as f64).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_levels_of_a_step_are_its_closed_form() {
        // A noise-free step between columns 2 and 3 of the 8 x 8 grid: level 0 misses by
        // f(1 - f) = (3/8)(5/8); level 1's left cell (3 lit of 4) by (3/4)(1/4) on half the
        // points; level 2's cells of columns 2-3 by (1/2)(1/2) on a quarter of them.
        let pts: Vec<(u32, u32, f64, f64)> =
            (0..64).map(|i| (i % 8, i / 8, if i % 8 < 3 { 1.0 } else { 0.0 }, 0.0)).collect();
        let l = cell_levels(&pts);
        for (got, want) in l.iter().zip([15.0 / 64.0, 3.0 / 32.0, 1.0 / 16.0]) {
            assert!((got - want).abs() < 1e-12, "{l:?}");
        }
    }

    #[test]
    fn cell_levels_subtract_the_points_noise() {
        // Uniform truth, each point's mean off by +-s with the variance s^2 it states: the sum
        // of squared deviations from a cell's mean is (1 - 1/n) of the summed variances in
        // expectation, which the level subtracts. Alternating signs in every cell make the
        // deviations exact: level 0 and 1 come out at 0 (their cells hold as many + as -).
        let s = 0.3;
        let pts: Vec<(u32, u32, f64, f64)> = (0..64u32)
            .map(|i| (i % 8, i / 8, 1.0 + if (i % 8 + i / 8) % 2 == 0 { s } else { -s }, s * s))
            .collect();
        let l = cell_levels(&pts);
        // Per cell of n points: sum (m - c)^2 = n s^2, less (1 - 1/n) n s^2 = s^2: per point s^2 / n.
        for (k, n) in [64.0, 16.0, 4.0].into_iter().enumerate() {
            assert!((l[k] - s * s / n).abs() < 1e-12, "level {k}: {l:?}");
        }
    }

    #[test]
    fn the_exponent_is_the_ratio_of_the_levels_and_none_without_detail() {
        let stats = |texels: &[[f64; 3]]| {
            let mut p = ProbeStats { texels: texels.len(), ..Default::default() };
            for t in texels {
                for l in 0..3 {
                    p.cell_miss[l] += t[l];
                    p.cell_miss_sq[l] += t[l] * t[l];
                }
                p.cell_miss_cross += t[0] * t[1];
            }
            p
        };
        // Every texel halves its mean square miss per level: RMS / sqrt(2), exponent 1/2, known
        // exactly (no spread between texels).
        let (e, se) = stats(&[[0.2, 0.1, 0.05]; 10]).resolution_exponent().unwrap();
        assert!((e - 0.5).abs() < 1e-12 && se < 1e-9, "{e} {se}");
        // Texels of different detail but the same ratio (4: exponent 1): still exact.
        let (e, se) = stats(&[[0.4, 0.1, 0.0], [0.08, 0.02, 0.0], [1.2, 0.3, 0.0]])
            .resolution_exponent()
            .unwrap();
        assert!((e - 1.0).abs() < 1e-12 && se < 1e-9, "{e} {se}");
        // Misses that are noise around zero: nothing to say.
        assert_eq!(
            stats(&[[0.01, 0.01, 0.0], [-0.01, -0.01, 0.0], [0.005, 0.0, 0.0], [-0.006, 0.0, 0.0]])
                .resolution_exponent(),
            None
        );
        // Falling faster than the clamp allows: clamped.
        let (e, _) = stats(&[[1.0, 1e-6, 0.0], [1.0, 2e-6, 0.0]]).resolution_exponent().unwrap();
        assert_eq!(e, MAX_EXPONENT);
    }
}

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
//! to brightness. Cost: 64 x [`PROBE_SAMPLES`] / [`PROBE_EVERY`] samples per texel on average (5 at
//! the defaults: 8% of a 64-sample bake), reported as `probe_samples`.

use super::{variance_of_mean, Ctx, RayCounts};
use crate::page::{bilinear, luminance, PageResult};
use crate::sampling::{mix64, Rng};
use crate::texels::PageTexels;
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
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct ProbeStats {
    /// Texels probed.
    pub texels: usize,
    /// Path samples the probe took.
    pub samples: u64,
    /// Over the probed texels, the RMS of the strata's detail over their mean brightness.
    pub strata_rel: f64,
    /// The same from the 8 x 8 probe (its mean squared miss, less its points' noise).
    pub probe_rel: f64,
}

/// Probes a solved page and raises its `detail` where the probe sees more (module docs).
///
/// Reports itself as the stage `probe{label}`, in texels.
#[allow(clippy::too_many_arguments)]
pub(super) fn probe(ctx: &Ctx, page: &PageTexels, page_index: u64, r: &mut PageResult, lum_page: &[Vec3], seed: u64, bounces: u32, counts: &mut RayCounts, progress: &dyn crate::progress::Progress, label: &str) -> ProbeStats {
    let w = page.width as usize;
    let n = w * page.height as usize;
    // One in PROBE_EVERY, but at least about MIN_PROBED texels on a small page, or the
    // estimate rests on a handful of texels.
    let valid = (0..n).filter(|&i| r.valid(i)).count() as u64;
    let every = (valid / MIN_PROBED).clamp(1, PROBE_EVERY);
    let chosen: Vec<usize> = (0..n).filter(|&i| r.valid(i) && mix64(seed ^ mix64(page_index ^ mix64(i as u64 ^ 0x9A0B))) % every == 0).collect();
    if chosen.is_empty() {
        return ProbeStats::default();
    }
    progress.begin(&format!("probe{label}"), chosen.len() as u64, "texels");
    let results: Vec<(f64, u64, RayCounts)> = chosen
        .par_iter()
        .map(|&i| {
            let mut c = RayCounts::default();
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let samples = page.texel(i);
            let mut rng = Rng::new(seed, page_index, i as u64, 0x9A0B);
            let (mut miss, mut pts, mut taken) = (0.0f64, 0u32, 0u64);
            for gy in 0..GRID {
                for gx in 0..GRID {
                    let uv = Vec2::new(x + (gx as f32 + 0.5) / GRID as f32, y + (gy as f32 + 0.5) / GRID as f32);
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
                    let (mut sum, mut sq) = (Vec3::ZERO, 0.0f64);
                    for _ in 0..PROBE_SAMPLES {
                        let (v, _) = ctx.path(&sp, bounces, &mut rng, &mut c);
                        let v = super::finite_or_counted(v, &mut c.non_finite.punctual);
                        sum += v;
                        sq += (luminance(v) as f64).powi(2);
                    }
                    taken += PROBE_SAMPLES as u64;
                    let m = luminance(sum / PROBE_SAMPLES as f32) as f64;
                    let rec = luminance(bilinear(lum_page, page.width, page.height, uv)) as f64;
                    // Less the point's own noise and the light map's (4/9 of a texel's, as for
                    // the strata).
                    miss += (rec - m).powi(2) - variance_of_mean(sq, m, PROBE_SAMPLES) as f64 - 4.0 / 9.0 * r.variance[i] as f64;
                    pts += 1;
                }
            }
            // Unclamped: summed over texels below, the points' noise (subtracted) cancels; a
            // per-texel clamp at zero would leave a positive bias where noise dominates.
            let d = if pts > 0 { miss / pts as f64 } else { 0.0 };
            progress.advance(1);
            (d, taken, c)
        })
        .collect();
    progress.end();
    // Per instance (a texel's group is its first sample's instance): over its probed texels,
    // the mean squared miss the probe measured and the strata's detail, and the mean
    // brightness. An instance with fewer than MIN_GROUP probed texels takes the page's sums.
    // Means of squares, not of their roots: the probe's points are noisy (8 samples each) and
    // the noise it subtracts cancels only in a sum.
    let group = |i: usize| page.texel(i).first().map_or(u32::MAX, |s| ctx.s.tris[s.triangle as usize].instance);
    let mut sums: std::collections::BTreeMap<u32, (f64, f64, f64, usize, f64)> = std::collections::BTreeMap::new();
    let mut all = (0.0f64, 0.0f64, 0.0f64, 0usize, 0.0f64);
    let mut samples = 0u64;
    for (&i, (d, taken, c)) in chosen.iter().zip(&results) {
        let (a, b, m) = (*d, r.detail[i].max(0.0) as f64, luminance(r.value[i]) as f64);
        for e in [sums.entry(group(i)).or_default(), &mut all] {
            e.0 += a;
            e.1 += b;
            e.2 += m;
            e.3 += 1;
            e.4 += a * a;
        }
        samples += taken;
        *counts = counts.add(*c);
    }
    // (probe RMS miss, its upper bound, strata RMS detail, mean brightness) of a group. The
    // bound adds two standard errors of the mean miss (from its spread over the probed
    // texels): below its noise floor the probe cannot say the detail is smaller.
    let rms = |v: &(f64, f64, f64, usize, f64)| -> (f64, f64, f64, f64) {
        let k = v.3.max(1) as f64;
        let mean = v.0 / k;
        let se = ((v.4 / k - mean * mean).max(0.0) / k).sqrt();
        (mean.max(0.0).sqrt(), (mean + 2.0 * se).max(0.0).sqrt(), (v.1 / k).sqrt(), v.2 / k)
    };
    let (pa, pa_hi, pb, pm) = rms(&all);
    let stats = ProbeStats { texels: chosen.len(), samples, strata_rel: pb / pm.max(1e-30), probe_rel: pa / pm.max(1e-30) };

    // How an instance's texels are raised: where the strata saw a fair part of what the probe
    // sees (a quarter), in proportion to what they saw (the detail stays where they found it:
    // uniform texels stay at zero); where they saw almost nothing (a pattern their 2x2 points
    // alias, as a grille's stripes), by the missing relative error in proportion to brightness.
    #[derive(Clone, Copy)]
    enum Raise {
        Scale(f64),
        Add(f64),
    }
    let raise = |(a, a_hi, b, m): (f64, f64, f64, f64)| -> Option<Raise> {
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
        } else {
            Some(Raise::Add((a - b) / m))
        }
    };
    let page_raise = raise((pa, pa_hi, pb, pm));
    let raise_of: std::collections::BTreeMap<u32, Option<Raise>> = sums.iter().filter(|(_, v)| v.3 >= MIN_GROUP).map(|(k, v)| (*k, raise(rms(v)))).collect();
    for i in 0..n {
        if r.valid(i) {
            let rz = raise_of.get(&group(i)).copied().unwrap_or(page_raise);
            let d = (r.detail[i].max(0.0) as f64).sqrt();
            let s = match rz {
                None => continue,
                Some(Raise::Scale(f)) => d * f,
                Some(Raise::Add(g)) => d + g * luminance(r.value[i]) as f64,
            };
            r.detail[i] = (s * s) as f32;
        }
    }
    stats
}

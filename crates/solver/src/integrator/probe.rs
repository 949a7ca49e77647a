//! The sub-texel probe: a denser look at a few texels, to see lighting detail that lies
//! between a texel's 2x2 strata (a slatted blind's stripes, a column's shadow narrower than a
//! texel), which the strata-based `detail` assumes smooth.
//!
//! One texel in [`PROBE_EVERY`] (at least [`MIN_PROBED`] per page; chosen by a hash of page
//! and texel, so the same texels for the same inputs) is sampled at 8 x 8 sub-texel points with [`PROBE_SAMPLES`] path samples
//! each, through the same light code as the bake. Its detail is the mean squared miss of the
//! light map, read bilinearly at each point, against that point's mean, less the points' own
//! noise. Over the probed texels of each instance (of the page, for an instance with too few)
//! this gives the relative resolution error as the probe sees it; where it exceeds what the
//! strata saw there, that instance's texels are raised so its resolution error matches the
//! probe's: their `sqrt(detail)` scaled (where the strata saw a fair part of it, so the detail
//! stays where they found it) or, where the strata saw almost nothing (a pattern their 2x2
//! points alias), the missing relative error added in proportion to brightness. Cost: 64 x [`PROBE_SAMPLES`] / [`PROBE_EVERY`] samples per texel on average (5 at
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
    /// Relative resolution error over the probed texels from the bake's 2x2 strata.
    pub strata_rel: f64,
    /// The same from the 8 x 8 probe.
    pub probe_rel: f64,
}

/// Probes a solved page and raises its `detail` where the probe sees more (module docs).
pub(super) fn probe(ctx: &Ctx, page: &PageTexels, page_index: u64, r: &mut PageResult, lum_page: &[Vec3], seed: u64, bounces: u32, counts: &mut RayCounts) -> ProbeStats {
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
                    let ng = ctx.s.tris[t as usize].ng;
                    let sp = ctx.s.point(t, b1, b2, -ng);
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
            let d = if pts > 0 { (miss / pts as f64).max(0.0) } else { 0.0 };
            (d, taken, c)
        })
        .collect();
    // Per instance (a texel's group is its first sample's instance): the probe's and the
    // strata's sums over its probed texels. An instance with fewer than MIN_GROUP probed texels
    // takes the page's gap.
    let group = |i: usize| page.texel(i).first().map_or(u32::MAX, |s| ctx.s.tris[s.triangle as usize].instance);
    let mut sums: std::collections::BTreeMap<u32, (f64, f64, f64, usize)> = std::collections::BTreeMap::new();
    let (mut sp, mut ss, mut mu, mut samples) = (0.0f64, 0.0f64, 0.0f64, 0u64);
    for (&i, (d, taken, c)) in chosen.iter().zip(&results) {
        let (a, b, m) = (d.sqrt(), (r.detail[i].max(0.0) as f64).sqrt(), luminance(r.value[i]) as f64);
        sp += a;
        ss += b;
        mu += m;
        let e = sums.entry(group(i)).or_default();
        e.0 += a;
        e.1 += b;
        e.2 += m;
        e.3 += 1;
        samples += taken;
        *counts = counts.add(*c);
    }
    let stats = ProbeStats { texels: chosen.len(), samples, strata_rel: ss / mu.max(1e-30), probe_rel: sp / mu.max(1e-30) };
    // How an instance's texels are raised, from the sums over its probed ones: where the
    // strata saw a fair part of what the probe sees (a quarter), in proportion to what they
    // saw (the detail is where they found it: uniform texels stay at zero); where they saw
    // almost nothing (a pattern the 2x2 strata alias, as a grille's stripes), by the missing
    // relative error in proportion to brightness.
    #[derive(Clone, Copy)]
    enum Raise {
        Scale(f64),
        Add(f64),
    }
    let raise = |(a, b, m): (f64, f64, f64)| -> Option<Raise> {
        if a <= b || m <= 0.0 {
            None
        } else if b > 0.25 * a {
            Some(Raise::Scale(a / b))
        } else {
            Some(Raise::Add((a - b) / m))
        }
    };
    let page_raise = raise((sp, ss, mu));
    let raise_of: std::collections::BTreeMap<u32, Option<Raise>> = sums.iter().filter(|(_, v)| v.3 >= MIN_GROUP).map(|(k, v)| (*k, raise((v.0, v.1, v.2)))).collect();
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

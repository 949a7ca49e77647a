//! Light-map denoising in texel space, per page, before dilation.
//!
//! What: an edge-avoiding à-trous filter (Dammertz et al. 2010) with SVGF's variance-guided
//! luminance stop (Schied et al. 2017, made Gaussian), run over the surface rather than the
//! atlas: five passes of 25 taps, a footprint of 125 texels; each pass fits a weighted
//! quadratic through its taps (`regression.rs`); then twicing gives back the part of the
//! residual that is signal (`twicing.rs`). `--denoise oidn` runs Open Image Denoise instead
//! (`oidn.rs`).
//!
//! How to use: [`denoise`] takes a page with its two half-buffers and returns the filtered
//! page, its residual variance (what `report.json`'s predicted error describes afterwards)
//! and the page's statistics; the bake calls it when `--denoise` is on.
//!
//! How it works:
//! - a tap aims at a world point along the texel's own surface and reads the texel that lies
//!   there, in whichever chart continues the surface (`neighbours.rs`), so the filter crosses
//!   seams and never reaches a chart merely beside it in the atlas; where the surface ends, a
//!   tap is mirrored past the taps on the other side;
//! - normals, distance from the tangent plane and luminance (in units of the texel's measured
//!   noise) stop it; invalid and uncovered texels are never inputs;
//! - the two half-buffers are cross-filtered (Rousselle, Manzi and Zwicker 2013): the weights
//!   one half chooses are applied to the other's values, so no weight depends on the noise it
//!   averages, and half the difference of the halves measures the error that is left;
//! - the punctual lights' part of a texel (noise-free at its fixed sample points) is not
//!   filtered; directional planes get weights of their own.
//!
//! **Every texel's output depends only on its page's inputs, in a fixed order: the same bits
//! whatever the thread count.**
//!
//! Caveat: the residual estimate reads low (the halves' stops share their width), by up to
//! 1.75x at 4 samples per texel. The measurements behind each choice: `docs/design/denoiser.md`.

mod neighbours;
mod oidn;
mod regression;
mod twicing;
use neighbours::{mirrored, neighbourhoods, prefilter, tap_from, Grid, Origin};
pub use neighbours::{texel_features, TexelFeatures};
pub use oidn::oidn_pages;
pub use regression::FitOrder;
use regression::{Kernel, Tap, MAX_TAPS};

use crate::lightmap::page::{luminance, PageResult};
use crate::lightmap::raster::PageTexels;
use crate::trace::surface::BakeScene;
use glam::{Vec3, Vec4};
use rayon::prelude::*;

/// Denoiser settings; every field has a default.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DenoiseOptions {
    /// À-trous passes; pass `k` steps `2^k` texels, so the footprint spans
    /// `4 (2^levels - 1) + 1` texels (default 5: 125 texels).
    pub levels: u32,
    /// Luminance edge stop `exp(-(l_p - l_q)^2 / (2 (k sigma_p)^2))`: `k`, in standard
    /// deviations of the centre's filtered noise (default 3). Gaussian rather than SVGF's
    /// `exp(-|l_p - l_q| / (4 sigma_p))`: measured on a box's contact shadow, the exponential
    /// still gives a six-sigma difference a fifth of the weight, and its bias doubled the error
    /// it removed at 64 samples per texel. 3 rather than 2.5 or 4: on the Cornell box at 16
    /// samples per texel 2.5 left 2.5% RMS error, 3 2.0%, 4 1.7%, but 4 let the contact shadow's
    /// bias reach twice the predicted error (`tests/adaptive.rs`).
    pub sigma_luminance: f32,
    /// Exponent of the normal edge stop `max(0, n_p.n_q)^k` (default 64: weight 1/2 at 8.4
    /// degrees apart).
    pub normal_power: f32,
    /// Plane-distance edge stop `exp(-|n_p.(x_q - x_p)| / (plane_scale h_p))`, in texel sizes
    /// `h_p` (default 0.5).
    pub plane_scale: f32,
    /// The local regression each pass fits through its taps (default a quadratic in the tap
    /// offsets; see `regression.rs` for what each order costs and gains).
    pub order: FitOrder,
    /// Output the cross-filtered chains (each half's values averaged with the weights the
    /// other half chose) rather than the self-filtered ones (default true; see the module
    /// docs). The residual estimate comes from the self-filtered chains either way.
    pub cross: bool,
    /// The directional planes' own edge stop, `exp(-z^2 / 2)` with `z` the largest over the
    /// planes of `|p_p - p_q| / (k sigma_p)` (each plane's luminance, in units of the centre's
    /// filtered noise of that plane, from the planes' half-buffers): `k` (default 5). Wider
    /// than the value's 3 because it takes the largest of four differences: measured on a box's
    /// foot under a sky (L1 SH, the read-back for a normal tilted 30 degrees, against a
    /// 4096-sample bake), 3 left the open floor's read-back 28% noisier at 16 samples per
    /// texel than without the stop, 5 5% (the foot 1.8-1.9% at 512 samples either way, 6.6%
    /// without).
    pub sigma_planes: f32,
    /// Give back the part of the smoothed residual that the half-buffers say is signal,
    /// with one gain per page (default true; `twicing.rs`): 0 where the residual is mostly
    /// noise (few samples per texel), towards 1 where blur is most of the error.
    pub twicing: bool,
}

impl Default for DenoiseOptions {
    fn default() -> Self {
        DenoiseOptions {
            levels: 5,
            sigma_luminance: 3.0,
            normal_power: 64.0,
            plane_scale: 0.5,
            order: FitOrder::Quadratic,
            cross: true,
            sigma_planes: 5.0,
            twicing: true,
        }
    }
}

/// What the denoiser did to one page.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct DenoiseStats {
    /// Mean absolute change of the valid texels' luminance over their mean luminance.
    pub mean_abs_change: f64,
    /// Predicted relative L1 of the page before ([`PageResult::noise`] of the input).
    pub noise_before: f64,
    /// The residual noise the half-buffers measure after denoising, as a relative L1.
    pub noise_after: f64,
    /// The share of the smoothed residual given back (`twicing.rs`), in [0, 1].
    pub twicing_gain: f64,
}

/// The luminance edge stop for a difference of `z` stop widths: Gaussian, cut to exactly zero
/// beyond [`STOP_CUT`] widths. A neighbour that far off (12 sigma of the centre's noise at the
/// default width) lies across a lighting edge, never within the noise; without the cut its
/// weight, under 1e-3 but not zero, let a sealed box's lit inside reach the unlit floor outside
/// by 3e-10 once the punctual part was kept out of the filter.
fn luminance_stop(z: f32) -> f32 {
    if z.abs() > STOP_CUT {
        0.0
    } else if z == 0.0 {
        // Equal values (an unlit region's zeros): `e^0`, without libm.
        1.0
    } else {
        (-0.5 * z * z).exp()
    }
}

/// Where [`luminance_stop`] is cut, in stop widths (weight `exp(-8)` = 3.4e-4 there).
const STOP_CUT: f32 = 4.0;

/// How far the spread of a texel's own samples may raise its stop's noise above the
/// (prefiltered) half-difference's, as a factor on the variance (see [`denoise`]).
const SPREAD_CAP: f32 = 4.0;

/// The cubic B-spline à-trous kernel.
const B3: [f32; 5] = [1.0 / 16.0, 1.0 / 4.0, 3.0 / 8.0, 1.0 / 4.0, 1.0 / 16.0];

/// Denoises a solved page in place: `value` of the valid texels is filtered, `variance`
/// becomes the residual variance the half-buffers measure, and `half_difference` the filtered
/// half-difference. Uncovered and invalid texels are left as they were.
pub fn denoise(r: &mut PageResult, f: &TexelFeatures, o: &DenoiseOptions) -> DenoiseStats {
    let n = r.value.len();
    let noise_before = r.noise();
    let Some(grid) = Grid::new(f) else {
        return DenoiseStats { noise_before, noise_after: noise_before, ..Default::default() };
    };
    let nb = neighbourhoods(f, &grid);
    let (mut lsum, mut lcnt) = (0.0f64, 0usize);
    for i in 0..n {
        if f.valid[i] {
            lsum += luminance(r.value[i]) as f64;
            lcnt += 1;
        }
    }
    // A floor on the luminance stop's scale, so zero-noise regions still merge equal values
    // (and never divide by zero); far below any lighting difference a user could see.
    let eps = (1e-4 * lsum / lcnt.max(1) as f64) as f32 + 1e-30;
    let input = r.value.clone();
    // The punctual lights' part, where the solver kept it apart, is not filtered (see
    // `PunctualPart`): the filter sees the rest (sky, emitters, bounces), which is where the
    // noise is, and its stops are not confused by a sun pattern that has no noise.
    let zeros = vec![Vec3::ZERO; n];
    let (kept, kept_half) = match r.punctual.as_ref().filter(|p| p.value.len() == n) {
        Some(p) => (&p.value, &p.half_difference),
        None => (&zeros, &zeros),
    };
    // The two half-buffers, each filtered on its own, with its own weights: two denoised
    // estimates, whose difference measures the error of their mean (low where both chains'
    // stops, whose width they share, keep the same deviation: see the module docs).
    let filtered_half = |sign: f32| -> Vec<Vec3> {
        (0..n)
            .map(|i| {
                ((r.value[i] - kept[i]) + sign * (r.half_difference[i] - kept_half[i]))
                    .max(Vec3::ZERO)
            })
            .collect()
    };
    let mut half: [Vec<Vec3>; 2] = [filtered_half(1.0), filtered_half(-1.0)];
    // The output's chains: each half's values filtered with the weights the *other* half's
    // chain chose (see the module docs), so no weight depends on the noise it averages.
    let mut cross: [Vec<Vec3>; 2] = half.clone();
    // The noise of each half's mean for the luminance stop: twice the mean's, from the
    // half-buffers' squared difference, tracked through the passes as SVGF does. Not the
    // samples' variance: a texel split by a shadow edge has a large spread between its
    // stratified sample points that is not noise (each half sees every point equally), and
    // taking it for noise would blur the edge.
    let var0: Vec<f32> = (0..n)
        .map(|i| {
            (2.0 * crate::lightmap::page::square_saturating(luminance(
                r.half_difference[i] - kept_half[i],
            )))
            .min(f32::MAX)
        })
        .collect();
    // But one texel's squared half-difference is a chi-square of one degree of freedom: where
    // its halves happen to agree it reads near zero, and even prefiltered (about 13 degrees)
    // a neighbourhood can read a quarter of the truth. Such a texel refuses its neighbours
    // while its tracked variance falls faster than its own error (a lockout: on the open
    // plane at 64 samples per texel a texel 12% off raw, its halves within 0.02% of each other,
    // kept 6.6%). So the noise is at least what the spread of the texel's own samples says
    // (`variance`, every sample: many degrees of freedom), times 2 for a half, but never more
    // than 4x the prefiltered half-difference's: the spread also holds the light's change
    // across the texel's strata (a shadow edge through it), which is not noise, so a texel on
    // an edge loosens its stop by at most 2x. Measured: the open plane's worst texel 26.2% ->
    // 7.1% (4 samples per texel), 7.4% -> 2.2% (64); the Cornell box at 64Ki texels against a
    // 4096-sample bake, per texel, 2.71% -> 2.59% (4), 1.34% -> 1.28% (64), 1.06% -> 1.04%
    // (256).
    let floor = prefilter(&nb, &prefilter(&nb, &var0));
    let var0: Vec<f32> =
        (0..n).map(|i| var0[i].max((2.0 * r.variance[i]).min(SPREAD_CAP * floor[i]))).collect();
    let mut var: [Vec<f32>; 2] = [var0.clone(), var0];
    // Directional planes, filtered with their own weights (below), less
    // their punctual part, kept apart like the value's: the weights see only the rest of the
    // light, so they would carry a grazing spot light's direction across its own cone and
    // shadow edges (on `scenes/textured.gltf` at 1024 samples per texel the denoised render
    // measured 1.26x the raw one's error against the truth, 0.86x without).
    let mut planes: Vec<Vec<Vec3>> =
        r.directional.as_ref().map(|d| d.planes.clone()).unwrap_or_default();
    let kept_planes: Option<&Vec<Vec<Vec3>>> = r
        .punctual
        .as_ref()
        .map(|p| &p.planes)
        .filter(|k| k.len() == planes.len() && k.iter().all(|pl| pl.len() == n));
    if let Some(k) = kept_planes {
        for (pl, kp) in planes.iter_mut().zip(k) {
            for (v, kv) in pl.iter_mut().zip(kp) {
                *v -= *kv;
            }
        }
    }
    // The planes' half-buffers, where the solver kept them: per half and plane, the plane's
    // luminance (the planes' stop compares it) and its noise, tracked through the passes as
    // the value's are. The planes vary where the value may not (at a box's foot the sky's
    // direction turns within a few texels while the irradiance changes little beyond the
    // noise), so the value's weights alone carry a direction across.
    let planes_half: Option<&Vec<Vec<Vec3>>> = r
        .directional
        .as_ref()
        .map(|d| &d.half_difference)
        .filter(|h| h.len() == planes.len() && h.iter().all(|x| x.len() == n));
    // Per texel, the (at most four) planes side by side: `Vec4` lanes and `[Vec3; 4]`.
    let planes_half = planes_half.filter(|h| h.len() <= 4);
    let nplanes = if planes_half.is_some() { planes.len() } else { 0 };
    let half_plane = |sign: f32, i: usize| -> [Vec3; 4] {
        std::array::from_fn(|k| {
            if k < nplanes {
                planes[k][i] + sign * planes_half.unwrap()[k][i]
            } else {
                Vec3::ZERO
            }
        })
    };
    let lanes = |x: [Vec3; 4]| {
        Vec4::new(luminance(x[0]), luminance(x[1]), luminance(x[2]), luminance(x[3]))
    };
    let mut pguide: [Vec<Vec4>; 2] = [1.0f32, -1.0]
        .map(|sign| (0..n * (nplanes > 0) as usize).map(|i| lanes(half_plane(sign, i))).collect());
    let mut pvar: [Vec<Vec4>; 2] = {
        let v: Vec<Vec4> = (0..n * (nplanes > 0) as usize)
            .map(|i| {
                (lanes(half_plane(1.0, i)) - lanes(half_plane(0.0, i)))
                    .map(|d| (2.0 * d * d).min(f32::MAX))
            })
            .collect();
        [v.clone(), v]
    };
    for level in 0..o.levels {
        let step = 1i32 << level;
        // The first pass's variances are the half-buffers' single squared differences (one
        // degree of freedom each): prefilter them twice (a 5x5 footprint, about 20 degrees
        // of freedom), or texels whose noise happens to read low keep it.
        let var_g = [0, 1].map(|h| {
            let g = prefilter(&nb, &var[h]);
            if level == 0 {
                prefilter(&nb, &g)
            } else {
                g
            }
        });
        // The luminance each half's stop compares. (A 3x3-prefiltered guide keeps less of the
        // centre's noise but, measured on the Cornell box, swaps it for as much bias, which
        // the half-buffers cannot see: the plain value keeps the prediction honest.)
        let guide: [Vec<f32>; 2] = [0, 1].map(|h| half[h].iter().map(|v| luminance(*v)).collect());
        let pvar_g: [Vec<Vec4>; 2] = [0, 1].map(|h| {
            if nplanes == 0 {
                return Vec::new();
            }
            let g = prefilter(&nb, &pvar[h]);
            if level == 0 {
                prefilter(&nb, &g)
            } else {
                g
            }
        });
        #[allow(clippy::type_complexity)]
        let next: Vec<([(Vec3, f32); 2], [Vec3; 2], Vec<Vec3>, Option<[(Vec4, Vec4); 2]>)> = (0..n)
            .into_par_iter()
            .map(|p| {
                if !f.valid[p] {
                    return (
                        [(half[0][p], var[0][p]), (half[1][p], var[1][p])],
                        [cross[0][p], cross[1][p]],
                        planes.iter().map(|pl| pl[p]).collect(),
                        (nplanes > 0)
                            .then(|| [(pguide[0][p], pvar[0][p]), (pguide[1][p], pvar[1][p])]),
                    );
                }
                let (np, xp, hp) = (f.normal[p], f.position[p], f.size[p]);
                let origin = Origin::new(f, p);
                let lp = [guide[0][p], guide[1][p]];
                // Per half: the sums of weights, weighted values and squared weights times
                // variances.
                // The taps that passed the geometric stops: texel, kernel weight times the
                // geometric stops, and the tap's offset in steps.
                let mut taps: [Tap; MAX_TAPS] = [(0, 0.0, 0.0, 0.0); MAX_TAPS];
                let mut nt = 0;
                // A tap at offset (a, b) steps, with kernel weight k: the texel there and its
                // weight after the geometric stops, or None where the surface does not
                // continue there (no texel, or one facing away: a weight under 1e-6).
                let geometric = |a: i32, b: i32, k: f32| -> Option<(usize, f32)> {
                    let q = tap_from(f, &grid, &origin, a, b, step)? as usize;
                    if q == p {
                        return Some((q, k));
                    }
                    // Both stops are exactly 1 between texels of one flat face (`1^k` and
                    // `e^0`: most pairs, 72% of the normal stops on the Cornell box and 91% on
                    // the breakfast room), where the shortcut skips libm's `powf` and `expf`
                    // with the same bits.
                    let dn = np.dot(f.normal[q]);
                    let wn = if dn == 1.0 { 1.0 } else { dn.max(0.0).powf(o.normal_power) };
                    if !(wn >= 1e-6) {
                        return None;
                    }
                    let z = np.dot(f.position[q] - xp).abs() / (o.plane_scale * hp);
                    let wz = if z == 0.0 { 1.0 } else { (-z).exp() };
                    Some((q, k * wn * wz))
                };
                for b in -2..=2i32 {
                    for a in -2..=2i32 {
                        let k = B3[(a + 2) as usize] * B3[(b + 2) as usize];
                        let mut found = geometric(a, b, k).map(|t| (t, a, b));
                        if found.is_none() {
                            found = mirrored(a, b)
                                .find_map(|(x, y)| geometric(x, y, k).map(|t| (t, x, y)));
                        }
                        let Some(((q, g), x, y)) = found else { continue };
                        taps[nt] = (q, g, x as f32, y as f32);
                        nt += 1;
                    }
                }
                let taps = &taps[..nt];
                let mut lw: [Kernel; 2] = [[0.0; MAX_TAPS]; 2];
                // Per chain h, its planes' luminance and noise after this pass.
                let mut pnext = [(Vec4::ZERO, Vec4::ZERO); 2];
                let mut crossed = [cross[0][p], cross[1][p]];
                let out = [0, 1].map(|h| {
                    // The centre's noise alone (SVGF's form): a noisy neighbour must not
                    // loosen the stop of a texel that knows its value. Tried: the mean of both
                    // texels' variances (the variance of their difference) took the open
                    // plane's worst texel at 4 samples from 21.6% to 9.3% off, where a texel
                    // whose few samples happened to agree refused every neighbour; but the
                    // unlit floor outside a sealed box, whose variance is exactly 0, then
                    // took the noisy lit floor inside for its equal, under the box's 1 cm
                    // wall (`lights_on_surfaces_inside_boxes_*` in tests/hard_cases.rs).
                    let denom = o.sigma_luminance * var_g[h][p].max(0.0).sqrt() + eps;
                    let mut w = [0.0f32; MAX_TAPS];
                    for (wk, &(q, g, _, _)) in w.iter_mut().zip(taps) {
                        *wk = if q == p {
                            g
                        } else {
                            g * luminance_stop((lp[h] - guide[h][q]) / denom)
                        };
                    }
                    let l = o.order.weights(taps, &w[..nt]);
                    // The other half's output chain, with these weights.
                    if o.cross {
                        let (mut v, mut lo, mut hi) = (
                            Vec3::ZERO,
                            Vec3::splat(f32::INFINITY),
                            Vec3::splat(f32::NEG_INFINITY),
                        );
                        for (&(q, ..), &lq) in taps.iter().zip(&l) {
                            let x = cross[1 - h][q];
                            v += lq * x;
                            lo = lo.min(x);
                            hi = hi.max(x);
                        }
                        crossed[1 - h] = v.clamp(lo, hi);
                    }
                    if nplanes > 0 {
                        // The planes' own weights: the value's, times a stop on the plane that
                        // differs most from the centre's, in units of the centre's filtered
                        // noise of that plane (as the luminance stop, from this half's chain).
                        // Unused lanes (fewer than four planes) are zero on both sides.
                        let inv_width = Vec4::ONE
                            / (o.sigma_planes * pvar_g[h][p].max(Vec4::ZERO).map(f32::sqrt)
                                + Vec4::splat(eps));
                        let mut wp = [0.0f32; MAX_TAPS];
                        for ((wk, &(q, ..)), &wv) in wp.iter_mut().zip(taps).zip(&w) {
                            *wk = if q == p {
                                wv
                            } else {
                                wv * luminance_stop(
                                    ((pguide[h][p] - pguide[h][q]).abs() * inv_width).max_element(),
                                )
                            };
                        }
                        let lp = o.order.weights(taps, &wp[..nt]);
                        let (mut v, mut s2, mut lo, mut hi) = (
                            Vec4::ZERO,
                            Vec4::ZERO,
                            Vec4::splat(f32::INFINITY),
                            Vec4::splat(f32::NEG_INFINITY),
                        );
                        for (&(q, ..), &lq) in taps.iter().zip(&lp) {
                            let x = pguide[h][q];
                            v += lq * x;
                            s2 += lq * lq * pvar[h][q];
                            lo = lo.min(x);
                            hi = hi.max(x);
                        }
                        pnext[h] = (v.clamp(lo, hi), s2);
                        lw[h] = lp;
                    } else if !planes.is_empty() {
                        lw[h] = l;
                    }
                    let (mut v, mut s2) = (Vec3::ZERO, 0.0f32);
                    let (mut lo, mut hi) =
                        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
                    for (&(q, ..), &lq) in taps.iter().zip(&l) {
                        v += lq * half[h][q];
                        s2 += lq * lq * var[h][q];
                        lo = lo.min(half[h][q]);
                        hi = hi.max(half[h][q]);
                    }
                    // A local plane may overshoot where the weights are lopsided: never beyond
                    // the values it was fitted to.
                    (v.clamp(lo, hi), s2)
                });
                // The planes: the mean of the two chains' planes weights (each sums to one; the
                // value's where the planes have no half-buffers, a page the path solver did
                // not make), clamped likewise to the values they blend. Not cross-filtered as
                // the value is: half of these weights see the noise they average. Measured on
                // a box's foot under a sky, per-half output chains left the open floor's
                // bumped read-back at 4 samples per texel at 2.94% against 2.75% (512
                // samples: 1.86% both), for 190 bytes more a texel.
                let pl = planes
                    .iter()
                    .map(|pl| {
                        let (mut v, mut lo, mut hi) = (
                            Vec3::ZERO,
                            Vec3::splat(f32::INFINITY),
                            Vec3::splat(f32::NEG_INFINITY),
                        );
                        for (k, &(q, ..)) in taps.iter().enumerate() {
                            v += 0.5 * (lw[0][k] + lw[1][k]) * pl[q];
                            lo = lo.min(pl[q]);
                            hi = hi.max(pl[q]);
                        }
                        v.clamp(lo, hi)
                    })
                    .collect();
                (out, crossed, pl, (nplanes > 0).then_some(pnext))
            })
            .collect();
        for (p, (x, c, pl, pg)) in next.into_iter().enumerate() {
            if let Some(g) = pg {
                for h in 0..2 {
                    pguide[h][p] = g[h].0;
                    pvar[h][p] = g[h].1;
                }
            }
            for h in 0..2 {
                cross[h][p] = c[h];
                half[h][p] = x[h].0;
                var[h][p] = x[h].1;
            }
            for (k, v) in pl.into_iter().enumerate() {
                planes[k][p] = v;
            }
        }
    }
    // The output: the mean of the two output chains plus the unfiltered punctual part.
    let out = if o.cross { &cross } else { &half };
    let mut value: Vec<Vec3> = (0..n).map(|i| 0.5 * (out[0][i] + out[1][i]) + kept[i]).collect();
    // The residual from the self-filtered chains, each of whose values are its own half's
    // (the cross-filtered ones are not independent: each one's weights come from the other's
    // noise); the self-filtered chains share only their stops' width (see the module docs). Measured
    // with a symmetric luminance stop (since reverted), the cross chains' own difference
    // predicted the open plane's error at 4 samples exactly (0.35%) where this one said 0.60%,
    // but on the box of `tests/adaptive.rs` it fell to 0.35% against 0.73% measured (the rest
    // there is blur the halves share), past the 2x bar, where this one said 0.42%.
    let mut diff: Vec<Vec3> =
        (0..n).map(|i| 0.5 * (half[0][i] - half[1][i]) + kept_half[i]).collect();
    // The residual variance: the filtered half-difference squared, averaged over the 3x3
    // neighbourhood (one texel's square alone is a chi-square of one degree: its square root
    // would underestimate the noise by sqrt(2/pi) on average).
    let residual_variance = |diff: &[Vec3]| -> Vec<f32> {
        let d2: Vec<f32> =
            diff.iter().map(|d| crate::lightmap::page::square_saturating(luminance(*d))).collect();
        prefilter(&nb, &d2)
    };
    let mut residual = residual_variance(&diff);
    let mut twicing_gain = 0.0;
    if o.twicing {
        // The noise the passes removed: the input's half-difference less the output's.
        let removed: Vec<Vec3> = (0..n).map(|i| r.half_difference[i] - diff[i]).collect();
        let t =
            twicing::twice(&nb, &f.valid, &input, &removed, &residual, eps, &mut value, &mut diff);
        if t.gain > 0.0 {
            twicing_gain = t.gain as f64;
            residual = residual_variance(&diff);
            // The directional planes move with the value (as through every other stage): their
            // own residual, less the punctual part kept out of the filter, smoothed alike.
            if let Some(d) = r.directional.as_ref() {
                for (k, pl) in planes.iter_mut().enumerate() {
                    let kp = kept_planes.map(|kp| &kp[k]);
                    let back = t.give_back(
                        &f.valid,
                        (0..n)
                            .map(|i| d.planes[k][i] - kp.map_or(Vec3::ZERO, |kp| kp[i]) - pl[i])
                            .collect(),
                    );
                    for (v, b) in pl.iter_mut().zip(back) {
                        *v += b;
                    }
                }
            }
        }
    }
    let (mut change, mut base) = (0.0f64, 0.0f64);
    if let Some(d) = r.directional.as_mut() {
        // Read; not needed downstream.
        d.half_difference = Vec::new();
        for (k, pl) in planes.into_iter().enumerate() {
            for p in 0..n {
                if f.valid[p] {
                    d.planes[k][p] = pl[p] + kept_planes.map_or(Vec3::ZERO, |kp| kp[k][p]);
                }
            }
        }
    }
    for p in 0..n {
        if f.valid[p] {
            change += (luminance(value[p]) - luminance(input[p])).abs() as f64;
            base += luminance(input[p]) as f64;
            r.value[p] = value[p];
            r.variance[p] = residual[p].min(f32::MAX);
            r.half_difference[p] = diff[p];
        }
    }
    DenoiseStats {
        mean_abs_change: if base > 0.0 { change / base } else { 0.0 },
        noise_before,
        noise_after: r.noise(),
        twicing_gain,
    }
}

/// Features, then [`denoise`], for every page of a bake (pages without valid texels, such as
/// the other shards' pages, pass through unchanged).
pub fn denoise_pages(
    s: &BakeScene,
    texels: &[PageTexels],
    pages: &mut [PageResult],
    o: &DenoiseOptions,
) -> Vec<DenoiseStats> {
    pages
        .iter_mut()
        .zip(texels)
        .map(|(r, t)| {
            let f = texel_features(s, t, r);
            denoise(r, &f, o)
        })
        .collect()
}

//! Texture light maps by path tracing, texel by texel: each texel's running estimate, the
//! adaptive allocation of samples under a target error, and the per-texel `detail` (the
//! resolution error) read back from the finished page.

use super::probe::read_noise;
use super::{variance_of_mean, Ctx, Hooks, RayCounts, SolveSettings};
use crate::lightmap::directional::{DirSums, Directional};
use crate::lightmap::page::{bilinear, bilinear_taps, luminance, PageResult};
use crate::lightmap::raster::PageTexels;
use crate::trace::sampling::Rng;
use crate::SolverError;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Pilot samples per texel under a target error, from which the allocation is made.
pub const ADAPTIVE_PILOT: u32 = 16;
/// Allocation rounds after the pilot, each from all samples so far.
const ADAPTIVE_ROUNDS: u32 = 3;

/// One sample point's running sums.
#[derive(Clone, Copy, Default)]
struct PointAcc {
    /// Sum of the samples.
    sum: Vec3,
    /// Sum of their squared luminances.
    sq: f64,
    /// Samples taken.
    n: u32,
    /// Samples whose hemisphere ray hit a back face that does not reflect.
    back: u32,
    /// Sums of the two independent halves of the samples (see [`half_of`]).
    half: [Vec3; 2],
    /// Sample counts of the halves.
    half_n: [u32; 2],
    /// The halves' sums of the part punctual lights give at the point itself
    /// ([`PageResult::punctual`]).
    punctual_half: [Vec3; 2],
}

impl PointAcc {
    /// A point with most hemisphere rays on back faces lies inside geometry.
    fn valid(&self) -> bool {
        self.n == 0 || (self.back as f32) <= 0.5 * self.n as f32
    }
}

/// Which half-buffer sample number `k` of a texel with `points` sample points goes to: the
/// halves alternate along each sweep over the points and swap between sweeps, so that each
/// half sees every point after two sweeps (a plain `k % 2` would give each half the same
/// points for ever when the count is even).
pub(crate) fn half_of(k: usize, points: usize) -> usize {
    (k / points.max(1) + k % points.max(1)) % 2
}

/// What a texel's samples say: the mean, the variance of the mean (luminance), half the
/// difference of the two half-buffer means (an independent estimate of the mean's error,
/// for the denoiser's residual error), and whether every sample point is invalid.
pub(crate) struct TexelSummary {
    pub mean: Vec3,
    /// The mean directional sums (the planes' accumulated form).
    pub dir: DirSums,
    /// The punctual part of `dir` (zero unless the state keeps it).
    pub punctual_dir: DirSums,
    /// Half the difference of the half-buffer means of `dir - punctual_dir`.
    pub dir_half_difference: DirSums,
    pub variance: f32,
    pub half_difference: Vec3,
    /// The punctual lights' part of `mean`, and half the difference of its half-buffer means.
    pub punctual: Vec3,
    pub punctual_half_difference: Vec3,
    pub invalid: bool,
}

/// One texel's running estimate: per sample point its sums; its random stream; samples taken.
struct TexelState {
    acc: Vec<PointAcc>,
    /// Per sample point, the sums of its directional contributions ([`crate::lightmap::directional`]);
    /// empty without directional light maps (so they cost nothing then).
    dir: Vec<DirSums>,
    /// Per sample point, the part of `dir` the punctual lights give at the point itself
    /// ([`crate::lightmap::page::PunctualPart::planes`]); empty unless both are kept.
    dir_punctual: Vec<DirSums>,
    /// Per sample point, the sum of `dir - dir_punctual` over the samples of half 0 (see
    /// [`half_of`]; half 1's is the rest): the planes' half-buffers, for the denoiser's planes
    /// stop. Empty without directional light maps.
    dir_half: Vec<DirSums>,
    rng: Rng,
    taken: u32,
}

impl TexelState {
    /// Sample points with most hemisphere rays on back faces are inside geometry: they are
    /// left out unless every point is.
    fn summary(&self) -> TexelSummary {
        let acc = &self.acc;
        let any_valid = acc.iter().any(|a| a.valid() && a.n > 0);
        let mut t = PointAcc::default();
        let mut dir: DirSums = [Vec3::ZERO; 4];
        let mut punctual_dir: DirSums = [Vec3::ZERO; 4];
        let mut dir_half0: DirSums = [Vec3::ZERO; 4];
        for (j, a) in acc.iter().enumerate() {
            if a.valid() || !any_valid {
                if let Some(d) = self.dir_half.get(j) {
                    for k in 0..4 {
                        dir_half0[k] += d[k];
                    }
                }
                if let Some(d) = self.dir.get(j) {
                    for k in 0..4 {
                        dir[k] += d[k];
                    }
                }
                if let Some(d) = self.dir_punctual.get(j) {
                    for k in 0..4 {
                        punctual_dir[k] += d[k];
                    }
                }
                t.sum += a.sum;
                t.sq += a.sq;
                t.n += a.n;
                for h in 0..2 {
                    t.half[h] += a.half[h];
                    t.half_n[h] += a.half_n[h];
                    t.punctual_half[h] += a.punctual_half[h];
                }
            }
        }
        let mean = t.sum / t.n.max(1) as f32;
        let m = luminance(mean) as f64;
        // With a single sample there is no second half: no independent error estimate.
        let halves = |x: &[Vec3; 2]| {
            if t.half_n[0] > 0 && t.half_n[1] > 0 {
                0.5 * (x[0] / t.half_n[0] as f32 - x[1] / t.half_n[1] as f32)
            } else {
                Vec3::ZERO
            }
        };
        let half_difference = halves(&t.half);
        let punctual = (t.punctual_half[0] + t.punctual_half[1]) / t.n.max(1) as f32;
        let punctual_half_difference = halves(&t.punctual_half);
        // Half 1's sums are the filtered part's total less half 0's.
        let dir_half_difference: DirSums = std::array::from_fn(|k| {
            halves(&[dir_half0[k], dir[k] - punctual_dir[k] - dir_half0[k]])
        });
        let dir = dir.map(|d| d / t.n.max(1) as f32);
        let punctual_dir = punctual_dir.map(|d| d / t.n.max(1) as f32);
        TexelSummary {
            mean,
            dir,
            punctual_dir,
            dir_half_difference,
            variance: variance_of_mean(t.sq, m, t.n),
            half_difference,
            punctual,
            punctual_half_difference,
            invalid: !any_valid,
        }
    }

    /// Per valid sample point (point index, luminance of its mean, variance of that mean).
    fn point_means(&self) -> Vec<(usize, f64, f64)> {
        self.acc
            .iter()
            .enumerate()
            .filter(|(_, a)| a.n > 1 && a.valid())
            .map(|(j, a)| {
                let m = luminance(a.sum / a.n as f32) as f64;
                (j, m, variance_of_mean(a.sq, m, a.n) as f64)
            })
            .collect()
    }

    /// Takes samples until `n` are taken, cycling over the texel's sample points, or until
    /// `cancel` is set (checked every 256 samples, so that an interrupt lands within a fraction
    /// of a second even at tens of thousands of samples per texel; the result is then
    /// discarded).
    fn take(
        &mut self,
        ctx: &Ctx,
        samples: &[crate::lightmap::raster::TexelSample],
        bounces: u32,
        n: u32,
        counts: &mut RayCounts,
        cancel: &std::sync::atomic::AtomicBool,
    ) {
        while self.taken < n {
            if self.taken.is_multiple_of(256) && cancel.load(Ordering::Relaxed) {
                return;
            }
            let k = self.taken as usize;
            let j = k % samples.len();
            let smp = samples[j];
            let sp = ctx.texel_point(smp.triangle, smp.b[0], smp.b[1]);
            let mut dir: DirSums = [Vec3::ZERO; 4];
            let mut ps = super::PunctualSums::default();
            let sums = if ctx.directional == Directional::None { None } else { Some(&mut dir) };
            let (v, back) =
                ctx.path_directional(&sp, bounces, &mut self.rng, counts, sums, Some(&mut ps));
            let (punctual, dir_punctual) = (ps.value, ps.dir);
            // Every contribution was checked as it was made (`finite_or_counted`); the sum can
            // still overflow (then the sample is zero, and so is its punctual part).
            let v = super::finite_or_counted(v, &mut counts.non_finite.punctual);
            let punctual = if v == Vec3::ZERO { Vec3::ZERO } else { punctual.min(v) };
            if let Some(d) = self.dir.get_mut(j) {
                // The punctual part goes with the whole: both or neither.
                if dir.iter().chain(&dir_punctual).all(|x| x.is_finite()) {
                    for k in 0..4 {
                        d[k] += dir[k];
                    }
                    if let Some(p) = self.dir_punctual.get_mut(j) {
                        for k in 0..4 {
                            p[k] += dir_punctual[k];
                        }
                    }
                    if half_of(k, samples.len()) == 0 {
                        if let Some(h) = self.dir_half.get_mut(j) {
                            // The part the denoiser filters: all of it unless the punctual
                            // part is kept apart (as `dir_punctual` is, only then).
                            for c in 0..4 {
                                h[c] += dir[c]
                                    - if self.dir_punctual.is_empty() {
                                        Vec3::ZERO
                                    } else {
                                        dir_punctual[c]
                                    };
                            }
                        }
                    }
                }
            }
            let a = &mut self.acc[j];
            a.sum += v;
            a.sq += (luminance(v) as f64).powi(2);
            a.n += 1;
            a.back += back as u32;
            let h = half_of(k, samples.len());
            a.half[h] += v;
            a.half_n[h] += 1;
            a.punctual_half[h] += punctual;
            self.taken += 1;
        }
    }
}

/// Per-texel sample counts that meet a page's target relative L1 error with the fewest
/// samples. With per-sample standard deviations `s_i`, a texel taking `n_i` samples has
/// standard error `s_i / sqrt(n_i)`; the page's predicted relative L1,
/// `sqrt(2/pi) sum_i s_i / sqrt(n_i) / sum_i mu_i`, is smallest for a given total when
/// `n_i` is proportional to `s_i^(2/3)` (a Lagrange multiplier; Hölder's inequality shows it
/// never needs more samples than a uniform count does), and the constant follows from the
/// target. `s_i` is the pilot's estimate, raised to its 3x3 neighbourhood mean so that a texel
/// whose few pilot samples happened to agree is not starved. Returns `None` for a black page.
fn adaptive_counts(
    width: usize,
    s: &[f64],
    mu: &[f64],
    valid: &[bool],
    target: f64,
) -> Option<Vec<f64>> {
    let n = s.len();
    let height = n / width.max(1);
    let mut s_eff = vec![0.0; n];
    for y in 0..height {
        for x in 0..width {
            let i = y * width + x;
            if !valid[i] {
                continue;
            }
            let (mut sum, mut cnt) = (0.0, 0usize);
            for yy in y.saturating_sub(1)..(y + 2).min(height) {
                for xx in x.saturating_sub(1)..(x + 2).min(width) {
                    let j = yy * width + xx;
                    if valid[j] {
                        sum += s[j];
                        cnt += 1;
                    }
                }
            }
            s_eff[i] = s[i].max(sum / cnt.max(1) as f64);
        }
    }
    // With n_i = k s_eff_i^(2/3), the predicted error (from the texels' own noise s_i) is
    // sqrt(2/pi) sum s_i s_eff_i^(-1/3) / (sqrt(k) sum mu_i): solve for k. Sequential sums in
    // texel order: the same result whatever the thread count.
    let (mut sum, mut m) = (0.0f64, 0.0f64);
    for i in 0..n {
        if valid[i] {
            if s_eff[i] > 0.0 {
                sum += s[i] / s_eff[i].cbrt();
            }
            m += mu[i];
        }
    }
    if !(m > 0.0) || !(target > 0.0) {
        return None;
    }
    let sqrt_k = (2.0 / std::f64::consts::PI).sqrt() * sum / (target * m);
    let k = sqrt_k * sqrt_k;
    Some(s_eff.iter().map(|se| k * se.powf(2.0 / 3.0)).collect())
}

/// The page as the texels' samples so far describe it (`detail` left empty).
fn snapshot(
    states: &[Option<TexelState>],
    page: &PageTexels,
    mode: Directional,
    punctual: bool,
) -> PageResult {
    let mut r = PageResult::empty(page.width, page.height);
    if punctual {
        r.punctual = Some(crate::lightmap::page::PunctualPart::zeros(r.value.len(), mode.planes()));
    }
    if mode != Directional::None {
        let mut d = crate::lightmap::directional::DirectionalPage::zeros(mode, r.value.len());
        d.half_difference = vec![vec![Vec3::ZERO; r.value.len()]; mode.planes()];
        r.directional = Some(d);
    }
    for (i, t) in states.iter().enumerate() {
        if let Some(t) = t {
            let sm = t.summary();
            r.value[i] = sm.mean;
            if let Some(d) = r.directional.as_mut() {
                for (k, plane) in d.planes.iter_mut().enumerate() {
                    plane[i] = sm.dir[k];
                }
                for (k, plane) in d.half_difference.iter_mut().enumerate() {
                    plane[i] = sm.dir_half_difference[k];
                }
            }
            r.variance[i] = sm.variance;
            r.half_difference[i] = sm.half_difference;
            if let Some(p) = r.punctual.as_mut() {
                p.value[i] = sm.punctual;
                p.half_difference[i] = sm.punctual_half_difference;
                for (k, plane) in p.planes.iter_mut().enumerate() {
                    plane[i] = sm.punctual_dir[k];
                }
            }
            r.covered[i] = true;
            r.invalid[i] = sm.invalid;
            r.samples[i] = t.taken;
        }
    }
    r.detail = Vec::new();
    r
}

/// Solves one page: its stages are `solve{label}` (samples) without a target error, else
/// `pilot{label}` and `round k{label}`, then `probe{label}`.
pub(super) fn solve_page(
    ctx: &Ctx,
    page: &PageTexels,
    page_index: u64,
    st: &SolveSettings,
    bounces: u32,
    hooks: &Hooks,
    label: &str,
) -> Result<(PageResult, RayCounts), SolverError> {
    let w = page.width as usize;
    let n = w * page.height as usize;
    let cap = st.samples.max(1);
    // Pass 1: every texel takes the pilot (or, without a target, all its samples).
    let first = match st.target_error {
        Some(_) => ADAPTIVE_PILOT.min(cap),
        None => cap,
    };
    // Progress is in samples, each row reporting those it took; a pass is one stage whose
    // total (the samples still wanted) is known before it starts.
    let run_rows = |states: &mut [Option<TexelState>],
                    want: &(dyn Fn(usize) -> u32 + Sync),
                    stage: &str|
     -> RayCounts {
        let total: u64 = states
            .iter()
            .enumerate()
            .filter_map(|(i, t)| t.as_ref().map(|t| want(i).saturating_sub(t.taken) as u64))
            .sum();
        hooks.progress.begin(stage, total, "samples");
        let counts = states
            .par_chunks_mut(w)
            .enumerate()
            .map(|(y, row)| {
                let mut counts = RayCounts::default();
                if hooks.cancel.load(Ordering::Relaxed) {
                    return counts;
                }
                let mut taken = 0u64;
                for (x, st) in row.iter_mut().enumerate() {
                    let i = y * w + x;
                    if let Some(t) = st {
                        let before = t.taken;
                        t.take(ctx, page.texel(i), bounces, want(i), &mut counts, hooks.cancel);
                        taken += (t.taken - before) as u64;
                    }
                }
                hooks.progress.advance(taken);
                counts
            })
            .reduce(RayCounts::default, |a, b| a.add(b));
        hooks.progress.end();
        counts
    };
    // The punctual lights' part is kept apart for the denoiser (which leaves it unfiltered).
    let punctual = st.keep_punctual && !ctx.s.scene.lights.is_empty();
    let directional = ctx.directional != Directional::None;
    let mut states: Vec<Option<TexelState>> = (0..n)
        .map(|i| {
            let k = page.texel(i).len();
            let sums = |keep: bool| if keep { vec![[Vec3::ZERO; 4]; k] } else { Vec::new() };
            (k > 0).then(|| TexelState {
                acc: vec![PointAcc::default(); k],
                dir: sums(directional),
                dir_punctual: sums(directional && punctual),
                dir_half: sums(directional),
                rng: Rng::new(st.seed, page_index, i as u64, 0),
                taken: 0,
            })
        })
        .collect();
    let first_stage =
        if st.target_error.is_some() { format!("pilot{label}") } else { format!("solve{label}") };
    let mut counts = run_rows(&mut states, &|_| first, &first_stage);
    if let Some(target) = st.target_error {
        // Then each texel continues its own stream to the count the allocation gives it. The
        // allocation is redone from all samples so far, up to ADAPTIVE_ROUNDS times, topping up
        // texels whose noise the pilot underestimated (counts only grow). With the denoiser on,
        // the target is the denoised page's: each round denoises a copy, and the allocation
        // aims the raw noise at the target times the noise reduction the denoiser achieved.
        // The texels' features, from the pilot's validity (taken once: geometry does not move).
        let mut features: Option<crate::denoise::TexelFeatures> = None;
        for round in 0..ADAPTIVE_ROUNDS {
            let r = snapshot(&states, page, ctx.directional, punctual);
            let mut raw_target = target as f64;
            if let Some(o) = &st.denoise {
                let f =
                    features.get_or_insert_with(|| crate::denoise::texel_features(ctx.s, page, &r));
                let mut d = r.clone();
                let stats = crate::denoise::denoise(&mut d, f, o);
                if stats.noise_after <= target as f64 {
                    break;
                }
                if stats.noise_after > 0.0 {
                    raw_target *= (stats.noise_before / stats.noise_after).max(1.0);
                }
            }
            let valid: Vec<bool> = (0..n).map(|i| r.valid(i)).collect();
            let s: Vec<f64> = (0..n)
                .map(|i| (r.variance[i] as f64 * r.samples[i] as f64).max(0.0).sqrt())
                .collect();
            let mu: Vec<f64> = r.value.iter().map(|v| luminance(*v) as f64).collect();
            let Some(want) = adaptive_counts(w, &s, &mu, &valid, raw_target) else { break };
            let want: Vec<u32> =
                want.iter().map(|n| (n.ceil().min(cap as f64) as u32).max(first)).collect();
            let short = states
                .iter()
                .zip(&want)
                .filter(|(t, n)| t.as_ref().is_some_and(|t| t.taken < **n))
                .count();
            // Stop when at most 1% of the texels still ask for more.
            if round > 0 && short * 100 <= n {
                break;
            }
            counts = counts.add(run_rows(
                &mut states,
                &|i| want[i],
                &format!("round {}{label}", round + 1),
            ));
        }
    }
    if hooks.cancel.load(Ordering::Relaxed) {
        return Err(SolverError::Interrupted);
    }
    let mut r = snapshot(&states, page, ctx.directional, punctual);
    // Detail: how far the light map, read back bilinearly at each sample point as a render
    // reads it, misses that point's own mean, beyond what noise explains. Gradients across
    // texels are followed by the filter; what it misses is the resolution bias.
    let lum_page: Vec<Vec3> = crate::lightmap::dilate::dilated(&r, 4);
    // The texels' variances, dilated as the values are: a point's read-back blends up to four
    // texels, so its noise is `sum w_k^2 var_k` over them (`read_noise`), which the detail and
    // the probe take off their squared misses. Before, 4/9 of the texel's own variance, right on
    // average where its neighbours are as noisy as it is, but not where the noise is a few rare
    // bright samples: a neighbour's was never taken off, the texel's own at its mean weight
    // rather than its weight at the point. Under a point light 5 cm below an unlit panel (the
    // original Cornell box's `scene_pointlight.glb`, 4 samples per texel) the probe's misses
    // read anywhere from -16 to +6 over three seeds, and the resolution part 0.28-0.43 against
    // 0.12 at 16 samples per texel.
    let var_page: Vec<f32> = {
        let v: Vec<Vec3> = r.variance.iter().map(|&x| Vec3::splat(x)).collect();
        crate::lightmap::dilate::dilated_values(&r, &v, 4).into_iter().map(|x| x.x).collect()
    };
    // The punctual lights' part of each texel, read back alike (for the detail's shape below).
    // (The snapshot holds it where the path solver keeps it apart; only otherwise is each
    // texel's summary taken a second time.)
    let punctual_page: Vec<Vec3> = {
        let own: Vec<Vec3> = match r.punctual.as_ref() {
            Some(p) => p.value.clone(),
            None => states
                .iter()
                .map(|t| t.as_ref().map_or(Vec3::ZERO, |t| t.summary().punctual))
                .collect(),
        };
        crate::lightmap::dilate::dilated_values(&r, &own, 4)
    };
    let sample_uv = |smp: &crate::lightmap::raster::TexelSample| -> Option<glam::Vec2> {
        let (_, uv) = ctx.s.tris[smp.triangle as usize].lm?;
        Some(uv[0] * (1.0 - smp.b[0] - smp.b[1]) + uv[1] * smp.b[0] + uv[2] * smp.b[1])
    };
    let read_back = |smp: &crate::lightmap::raster::TexelSample, map: &[Vec3]| -> Option<f64> {
        Some(luminance(bilinear(map, page.width, page.height, sample_uv(smp)?)) as f64)
    };
    // Per texel, (detail, its shape where the strata could not measure it).
    let detail: Vec<(f32, Option<f32>)> = states
        .par_iter()
        .enumerate()
        .map(|(i, t)| {
            let Some(t) = t else { return (0.0, None) };
            if r.invalid[i] {
                return (0.0, None);
            }
            let samples = page.texel(i);
            let pts = t.point_means();
            if pts.is_empty() {
                // One sample per point (a bake of 4 samples per texel or fewer): their noise
                // cannot be told from their spread, so the strata say nothing, and the probe
                // sets the detail. Where it lies, the points' miss tells ([`super::probe`]'s
                // shape): in a texel mostly lit by punctual lights, the miss of that part
                // alone, which has no noise (a shadow ray from a fixed point gives the same
                // answer every sample), so a spot light's rim or the sun's stripes stand out;
                // elsewhere the whole miss, noise and all.
                let (mut miss, mut miss_punctual, mut k, mut sum, mut sum_punctual) =
                    (0.0f64, 0.0f64, 0u32, 0.0f64, 0.0f64);
                for (j, a) in t.acc.iter().enumerate() {
                    if a.n == 1 && a.valid() {
                        let (Some(rec), Some(rec_p)) = (
                            read_back(&samples[j], &lum_page),
                            read_back(&samples[j], &punctual_page),
                        ) else {
                            return (0.0, None);
                        };
                        let (v, p) = (
                            luminance(a.sum) as f64,
                            luminance(a.punctual_half[0] + a.punctual_half[1]) as f64,
                        );
                        miss += (rec - v).powi(2);
                        miss_punctual += (rec_p - p).powi(2);
                        sum += v;
                        sum_punctual += p;
                        k += 1;
                    }
                }
                let m = if 2.0 * sum_punctual >= sum && sum > 0.0 { miss_punctual } else { miss };
                return (0.0, (k > 0).then(|| (m / k as f64) as f32));
            }
            let (mut miss, mut noise) = (0.0f64, 0.0f64);
            for &(j, m, v) in &pts {
                let (Some(rec), Some(luv)) =
                    (read_back(&samples[j], &lum_page), sample_uv(&samples[j]))
                else {
                    return (0.0, None);
                };
                miss += (rec - m).powi(2);
                // The point's own noise, and that of the texels its read-back blends.
                noise += v + read_noise(&var_page, &bilinear_taps(page.width, page.height, luv));
            }
            (((miss - noise) / pts.len() as f64).max(0.0) as f32, None)
        })
        .collect();
    r.detail = detail.iter().map(|d| d.0).collect();
    let shape: Vec<Option<f32>> = detail.into_iter().map(|d| d.1).collect();
    // The sub-texel probe calibrates `detail` with a denser look at a few texels.
    let mut pc = RayCounts::default();
    r.probe = Some(super::probe::probe(
        ctx,
        page,
        page_index,
        &mut r,
        &lum_page,
        &var_page,
        &shape,
        st.seed,
        bounces,
        &mut pc,
        hooks.progress,
        label,
    ));
    if hooks.cancel.load(Ordering::Relaxed) {
        return Err(SolverError::Interrupted);
    }
    Ok((r, counts.add(pc)))
}

#[cfg(test)]
mod adaptive_tests {
    use super::adaptive_counts;

    #[test]
    fn allocation_is_proportional_to_noise_to_the_two_thirds_and_meets_the_target() {
        // Two halves of a 4 x 2 page: noise 1 on the left, 8 on the right, same mean. The
        // neighbourhood floor lifts the left texels next to the right ones, so use texels
        // two apart from the boundary: columns 0 and 3.
        let (w, s) = (4usize, vec![1.0, 1.0, 8.0, 8.0, 1.0, 1.0, 8.0, 8.0]);
        let mu = vec![1.0; 8];
        let valid = vec![true; 8];
        let target = 0.05;
        let n = adaptive_counts(w, &s, &mu, &valid, target).unwrap();
        assert!((n[3] / n[0] - 4.0).abs() < 1e-9, "8^(2/3) / 1 = 4: {n:?}");
        // The page's predicted relative L1 at these counts, from the texels' own noise, is the
        // target (the left texels beside the right half got more samples than their own noise
        // asks for, having been raised to their neighbourhood mean).
        let e: f64 = (2.0 / std::f64::consts::PI).sqrt()
            * s.iter().zip(&n).map(|(s, n)| s / n.sqrt()).sum::<f64>()
            / 8.0;
        assert!((e - target).abs() < 1e-9, "predicted {e}, target {target}");
        // A black page asks for nothing.
        assert!(adaptive_counts(w, &s, &[0.0; 8], &valid, target).is_none());
    }
}

#[cfg(test)]
mod summary_tests {
    use super::{PointAcc, TexelState};
    use crate::trace::sampling::Rng;
    use glam::Vec3;

    #[test]
    fn the_planes_half_difference_is_of_the_filtered_part_and_matches_the_values() {
        // One point, four samples, two to each half: half 0's planes sum to (2, 4, 6, 8) of
        // which punctual lights gave (1, 1, 1, 1); half 1's to (6, 8, 10, 12), punctual
        // (3, 3, 3, 3). The filtered part's halves: (1, 3, 5, 7) / 2 and (3, 5, 7, 9) / 2, so
        // half their difference is -0.5 in every plane; the total's would be -1.
        let mut acc = PointAcc { n: 4, half_n: [2, 2], ..Default::default() };
        acc.half = [Vec3::splat(2.0), Vec3::splat(4.0)];
        let dir = [2.0 + 6.0, 4.0 + 8.0, 6.0 + 10.0, 8.0 + 12.0].map(Vec3::splat);
        let punctual = [4.0; 4].map(Vec3::splat);
        let half0 = [1.0, 3.0, 5.0, 7.0].map(Vec3::splat);
        let t = TexelState {
            acc: vec![acc],
            dir: vec![dir],
            dir_punctual: vec![punctual],
            dir_half: vec![half0],
            rng: Rng::new(0, 0, 0, 0),
            taken: 4,
        };
        let sm = t.summary();
        for (k, d) in dir.iter().enumerate() {
            assert!(
                (sm.dir_half_difference[k] - Vec3::splat(-0.5)).abs().max_element() < 1e-6,
                "plane {k}: {}",
                sm.dir_half_difference[k]
            );
            assert!((sm.dir[k] - *d / 4.0).abs().max_element() < 1e-6);
        }
        // The value's half-difference from the same halves: (2 / 2 - 4 / 2) / 2.
        assert!((sm.half_difference - Vec3::splat(-0.5)).abs().max_element() < 1e-6);
    }
}

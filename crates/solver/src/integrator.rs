//! The two global-illumination solvers over the same texels and BVH.
//!
//! A texel stores `E / pi` (irradiance over pi), so that a diffuse surface's outgoing radiance
//! is `albedo x texel + emission`. Per sample, with a cosine-distributed hemisphere direction
//! (pdf `cos / pi`), the estimate of `E / pi` is `D / pi + L_in(w)`, where D is the direct
//! irradiance from next-event estimation.
//!
//! - [`Solver::Path`]: unbiased path tracing per texel sample: next-event estimation to every
//!   light at every vertex, emitters hit by hemisphere rays weighted by the power heuristic
//!   against light sampling, Russian roulette after the third bounce.
//! - [`Solver::Radiosity`]: gathering. Pass 0 is direct light (the path tracer with no
//!   bounces); bounce k casts cosine rays from every texel and reads, at each hit, bounce k-1's
//!   light map (bilinear, at the hit's light-map UV) times the albedo there. It stops when a
//!   bounce carries less than `tolerance` of the direct energy. Cheap per bounce, but biased by
//!   the light-map resolution (a texel's value is smeared over its footprint, and light leaks
//!   through bilinear reads at chart borders are held off only by dilation).

use crate::direct::{emissive, power_heuristic, punctual, EmitterTable};
use crate::plan::EffectPlan;
use crate::sampling::{cosine_hemisphere, Rng};
use crate::surface::{BakeScene, SurfacePoint};
use crate::texels::PageTexels;
use crate::SolverError;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

/// Which global-illumination solver runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Solver {
    /// Unbiased path tracing per texel (default).
    #[default]
    Path,
    /// Light-map gathering radiosity.
    Radiosity,
}

/// Sampling settings of one solve.
#[derive(Clone, Debug)]
pub struct SolveSettings {
    /// Samples per texel (per bounce for radiosity).
    pub samples: u32,
    /// Seed of every random stream.
    pub seed: u64,
    /// The solver.
    pub solver: Solver,
    /// Radiosity: stop when a bounce's energy falls below this fraction of the direct energy.
    pub tolerance: f32,
    /// The sky, if any (used only where the plan found it visible).
    pub sky: Option<crate::sky::Sky>,
    /// Page shard `(I, N)`: solve only the pages `p` with `p % N == I` (the others stay empty),
    /// so N processes can share one huge scene. Path solver only.
    pub page_shard: Option<(usize, usize)>,
    /// Adaptive sampling: the target relative L1 error of each page's texels (the predicted
    /// error `sqrt(2/pi) sum sigma_i / sum mu_i` of [`crate::bake::BakeResult::page_noise`]).
    /// Every texel takes a pilot of [`ADAPTIVE_PILOT`] samples; then each takes the count that
    /// meets the page's target with the fewest samples in all (proportional to its noise to
    /// the 2/3), up to `samples`, the cap.
    pub target_error: Option<f32>,
}

/// Pilot samples per texel under a target error, from which the allocation is made.
pub const ADAPTIVE_PILOT: u32 = 16;
/// Allocation rounds after the pilot, each from all samples so far.
const ADAPTIVE_ROUNDS: u32 = 3;

/// Rays traced, per effect.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RayCounts {
    /// Shadow rays to punctual and directional lights.
    pub shadow_punctual: u64,
    /// Shadow rays to emissive triangles.
    pub shadow_emissive: u64,
    /// Hemisphere rays from texels (sky, emitters, first bounce).
    pub hemisphere: u64,
    /// Bounce rays of path tracing beyond the first hit.
    pub path_bounce: u64,
    /// Radiosity gather rays.
    pub gather: u64,
}

impl RayCounts {
    /// The sum of two counts.
    pub fn add(mut self, o: RayCounts) -> RayCounts {
        self.shadow_punctual += o.shadow_punctual;
        self.shadow_emissive += o.shadow_emissive;
        self.hemisphere += o.hemisphere;
        self.path_bounce += o.path_bounce;
        self.gather += o.gather;
        self
    }
    /// All rays.
    pub fn total(&self) -> u64 {
        self.shadow_punctual + self.shadow_emissive + self.hemisphere + self.path_bounce + self.gather
    }
}

/// One solved light-map page.
#[derive(Clone, Debug, PartialEq)]
pub struct PageResult {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// Irradiance / pi per texel (linear), zero where not covered.
    pub value: Vec<Vec3>,
    /// Estimated variance of each texel's mean (luminance), for the noise estimate.
    pub variance: Vec<f32>,
    /// Texels with samples.
    pub covered: Vec<bool>,
    /// Covered texels whose every sample point lies inside or under geometry.
    pub invalid: Vec<bool>,
    /// Samples taken per texel (differs between texels under adaptive sampling).
    pub samples: Vec<u32>,
    /// Mean squared difference between the light map read back bilinearly at each of a
    /// texel's sample points (its 2x2 strata) and that point's own mean, beyond what noise
    /// explains: the lighting inside the texel that a light map of this density cannot show
    /// (luminance of irradiance / pi, squared). The resolution bias of the bake, as its noise
    /// is `variance`. Direct light only under the radiosity solver (bounces are smooth).
    pub detail: Vec<f32>,
}

impl PageResult {
    /// A page of `width x height` texels, all zero and uncovered.
    pub fn empty(width: u32, height: u32) -> PageResult {
        let k = (width * height) as usize;
        PageResult { width, height, value: vec![Vec3::ZERO; k], variance: vec![0.0; k], covered: vec![false; k], invalid: vec![false; k], samples: vec![0; k], detail: vec![0.0; k] }
    }
}

/// Progress and cancellation hooks.
pub struct Hooks<'a> {
    /// Called with the number of texel rows finished.
    pub progress: &'a (dyn Fn(u64) + Sync),
    /// Set to stop early with [`SolverError::Interrupted`].
    pub cancel: &'a AtomicBool,
}

/// Rec. 709 luminance of linear RGB.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// Estimated variance of a mean of `n` samples, from the sum of their squared luminances and
/// the mean luminance (the unbiased sample variance divided by `n`).
fn variance_of_mean(sum_sq: f64, mean: f64, n: u32) -> f32 {
    if n > 1 {
        ((sum_sq / n as f64 - mean * mean).max(0.0) / (n as f64 - 1.0)) as f32
    } else {
        0.0
    }
}

struct Ctx<'a, 'b> {
    s: &'a BakeScene<'b>,
    plan: &'a EffectPlan,
    emitters: &'a EmitterTable,
    sky: Option<&'a crate::sky::Sky>,
}

impl Ctx<'_, '_> {
    /// Direct irradiance at a point (all lights, one emitter sample).
    fn direct(&self, sp: &SurfacePoint, rng: &mut Rng, mis: bool, c: &mut RayCounts) -> Vec3 {
        let mut e = Vec3::ZERO;
        for l in &self.s.scene.lights {
            e += punctual(self.s, l, sp, rng, &mut c.shadow_punctual);
        }
        if self.plan.emissive_triangles > 0 {
            // Without hemisphere rays the light sample carries all the weight (no MIS).
            e += emissive(self.s, self.emitters, sp, rng, &mut c.shadow_emissive, mis);
        }
        e
    }

    fn trace(&self, org: Vec3, dir: Vec3, rng: &mut Rng) -> Option<crate::bvh::Hit> {
        if self.s.alpha_test {
            let u = rng.f32();
            self.s.bvh.closest(org, dir, f32::INFINITY, |t, b1, b2| self.s.opacity(t, b1, b2) > u)
        } else {
            self.s.bvh.closest(org, dir, f32::INFINITY, |_, _, _| true)
        }
    }

    fn sky(&self, dir: Vec3) -> Vec3 {
        match self.sky {
            Some(k) if self.plan.sky_visible => k.radiance(dir),
            _ => Vec3::ZERO,
        }
    }

    /// One sample of `E / pi` at `sp` with up to `bounces` bounces; returns the estimate and
    /// whether the first hemisphere ray hit a back face that does not reflect.
    fn path(&self, sp: &SurfacePoint, bounces: u32, rng: &mut Rng, c: &mut RayCounts) -> (Vec3, bool) {
        let pi = std::f32::consts::PI;
        let hemi = self.plan.hemisphere_rays(bounces);
        let mut value = self.direct(sp, rng, hemi, c) / pi;
        if !hemi {
            return (value, false);
        }
        let mut beta = Vec3::ONE;
        let mut cur = *sp;
        let mut backface = false;
        for depth in 0..=bounces {
            let dir = cosine_hemisphere(cur.ns, rng.vec2());
            let cos = cur.ns.dot(dir);
            if cur.ng.dot(dir) <= 0.0 || cos <= 0.0 {
                break;
            }
            if depth == 0 { c.hemisphere += 1 } else { c.path_bounce += 1 }
            let Some(h) = self.trace(self.s.offset(cur.p, cur.ng), dir, rng) else {
                value += beta * self.sky(dir);
                break;
            };
            let hp = self.s.point(h.triangle, h.uv[0], h.uv[1], dir);
            let reflects = self.s.lit_side(&hp);
            if depth == 0 && !reflects {
                backface = true;
            }
            if hp.front && self.plan.emissive_triangles > 0 {
                let le = self.s.emission(h.triangle, hp.uv0);
                if le != Vec3::ZERO {
                    let pdf_light = self.emitters.pdf_solid_angle(self.s, h.triangle, cur.p, hp.p, self.s.tris[h.triangle as usize].ng);
                    value += beta * le * power_heuristic(cos / pi, pdf_light);
                }
            }
            if depth == bounces || !reflects {
                break;
            }
            beta *= self.s.albedo(h.triangle, hp.uv0);
            value += beta * self.direct(&hp, rng, true, c) / pi;
            cur = hp;
            // Russian roulette as in pbrt-v4: once the throughput is below 1, survive with
            // probability equal to it and renormalise, so survivors never gain weight (with
            // albedos near 1 a fixed cap on the survival probability would let weights grow).
            let m = beta.max_element();
            if depth >= 2 && m < 1.0 {
                if rng.f32() >= m {
                    break;
                }
                beta /= m;
            }
        }
        (value, backface)
    }
}

/// Solves every page. `bounces` is the number of diffuse bounces after direct light.
pub fn solve(
    s: &BakeScene,
    plan: &EffectPlan,
    texels: &[PageTexels],
    settings: &SolveSettings,
    bounces: u32,
    hooks: &Hooks,
) -> Result<(Vec<PageResult>, RayCounts, u32), SolverError> {
    let emitters = EmitterTable::new(s);
    let ctx = Ctx { s, plan, emitters: &emitters, sky: settings.sky.as_ref() };
    let path_bounces = match settings.solver {
        Solver::Path => bounces,
        Solver::Radiosity => 0,
    };
    if settings.page_shard.is_some() && settings.solver == Solver::Radiosity && bounces > 0 {
        return Err(SolverError::Unsupported("page shards need the path solver: radiosity bounces gather from every page".into()));
    }
    let mut counts = RayCounts::default();
    let mut pages = Vec::new();
    for (pi, page) in texels.iter().enumerate() {
        if let Some((i, n)) = settings.page_shard {
            if pi % n != i {
                pages.push(PageResult::empty(page.width, page.height));
                continue;
            }
        }
        let (r, c) = solve_page(&ctx, page, pi as u64, settings, path_bounces, hooks)?;
        counts = counts.add(c);
        pages.push(r);
    }
    let mut done_bounces = path_bounces;
    if settings.solver == Solver::Radiosity && bounces > 0 {
        let (b, c) = radiosity(&ctx, texels, &mut pages, settings, bounces, hooks)?;
        counts = counts.add(c);
        done_bounces = b;
    }
    Ok((pages, counts, done_bounces))
}

/// One texel's running estimate: per sample point, the sum, the sum of squared luminances,
/// the count and the back-face hits; its random stream; samples taken.
struct TexelState {
    acc: Vec<(Vec3, f64, u32, u32)>,
    rng: Rng,
    taken: u32,
}

impl TexelState {
    /// Mean, variance of the mean (luminance) and whether every sample point is invalid.
    /// Sample points with most hemisphere rays on back faces are inside geometry: they are
    /// left out unless every point is.
    fn summary(&self) -> (Vec3, f32, bool) {
        let acc = &self.acc;
        let valid: Vec<bool> = acc.iter().map(|a| a.2 == 0 || (a.3 as f32) <= 0.5 * a.2 as f32).collect();
        let any_valid = valid.iter().zip(acc).any(|(v, a)| *v && a.2 > 0);
        let (mut sum, mut sq, mut cnt) = (Vec3::ZERO, 0.0f64, 0u32);
        for (a, v) in acc.iter().zip(&valid) {
            if *v || !any_valid {
                sum += a.0;
                sq += a.1;
                cnt += a.2;
            }
        }
        let mean = sum / cnt.max(1) as f32;
        let m = luminance(mean) as f64;
        (mean, variance_of_mean(sq, m, cnt), !any_valid)
    }

    /// Per valid sample point (point index, luminance of its mean, variance of that mean).
    fn point_means(&self) -> Vec<(usize, f64, f64)> {
        self.acc
            .iter()
            .enumerate()
            .filter(|(_, a)| a.2 > 1 && (a.3 as f32) <= 0.5 * a.2 as f32)
            .map(|(j, a)| {
                let m = luminance(a.0 / a.2 as f32) as f64;
                (j, m, variance_of_mean(a.1, m, a.2) as f64)
            })
            .collect()
    }

    /// Takes samples until `n` are taken, cycling over the texel's sample points.
    fn take(&mut self, ctx: &Ctx, samples: &[crate::texels::TexelSample], bounces: u32, n: u32, counts: &mut RayCounts) {
        while self.taken < n {
            let j = self.taken as usize % samples.len();
            let smp = samples[j];
            let ng = ctx.s.tris[smp.triangle as usize].ng;
            let sp = ctx.s.point(smp.triangle, smp.b[0], smp.b[1], -ng);
            let (v, back) = ctx.path(&sp, bounces, &mut self.rng, counts);
            let v = if v.is_finite() { v } else { Vec3::ZERO };
            let a = &mut self.acc[j];
            a.0 += v;
            a.1 += (luminance(v) as f64).powi(2);
            a.2 += 1;
            a.3 += back as u32;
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
fn adaptive_counts(width: usize, s: &[f64], mu: &[f64], valid: &[bool], target: f64) -> Option<Vec<f64>> {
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

fn solve_page(ctx: &Ctx, page: &PageTexels, page_index: u64, st: &SolveSettings, bounces: u32, hooks: &Hooks) -> Result<(PageResult, RayCounts), SolverError> {
    let w = page.width as usize;
    let n = w * page.height as usize;
    let cap = st.samples.max(1);
    // Pass 1: every texel takes the pilot (or, without a target, all its samples).
    let first = match st.target_error {
        Some(_) => ADAPTIVE_PILOT.min(cap),
        None => cap,
    };
    // Progress is one unit per row: reported in the only pass without a target, in the
    // second (longer) pass with one.
    let run_rows = |states: &mut [Option<TexelState>], want: &(dyn Fn(usize) -> u32 + Sync), report: bool| -> RayCounts {
        states
            .par_chunks_mut(w)
            .enumerate()
            .map(|(y, row)| {
                let mut counts = RayCounts::default();
                if hooks.cancel.load(Ordering::Relaxed) {
                    return counts;
                }
                for (x, st) in row.iter_mut().enumerate() {
                    let i = y * w + x;
                    if let Some(t) = st {
                        t.take(ctx, page.texel(i), bounces, want(i), &mut counts);
                    }
                }
                if report {
                    (hooks.progress)(1);
                }
                counts
            })
            .reduce(RayCounts::default, |a, b| a.add(b))
    };
    let mut states: Vec<Option<TexelState>> = (0..n)
        .map(|i| {
            let k = page.texel(i).len();
            (k > 0).then(|| TexelState { acc: vec![(Vec3::ZERO, 0.0, 0, 0); k], rng: Rng::new(st.seed, page_index, i as u64, 0), taken: 0 })
        })
        .collect();
    let mut counts = run_rows(&mut states, &|_| first, st.target_error.is_none());
    if let Some(target) = st.target_error {
        // Then each texel continues its own stream to the count the allocation gives it. The
        // allocation is redone from all samples so far, up to ADAPTIVE_ROUNDS times, topping up
        // texels whose noise the pilot underestimated (counts only grow).
        let mut reported = false;
        for round in 0..ADAPTIVE_ROUNDS {
            let summaries: Vec<Option<(Vec3, f32, bool)>> = states.iter().map(|t| t.as_ref().map(TexelState::summary)).collect();
            let valid: Vec<bool> = summaries.iter().map(|s| s.is_some_and(|s| !s.2)).collect();
            let s: Vec<f64> = states
                .iter()
                .zip(&summaries)
                .map(|(t, sm)| match (t, sm) {
                    (Some(t), Some(sm)) => (sm.1 as f64 * t.taken as f64).max(0.0).sqrt(),
                    _ => 0.0,
                })
                .collect();
            let mu: Vec<f64> = summaries.iter().map(|sm| sm.map_or(0.0, |sm| luminance(sm.0) as f64)).collect();
            let Some(want) = adaptive_counts(w, &s, &mu, &valid, target as f64) else { break };
            let want: Vec<u32> = want.iter().map(|n| (n.ceil().min(cap as f64) as u32).max(first)).collect();
            let short = states.iter().zip(&want).filter(|(t, n)| t.as_ref().is_some_and(|t| t.taken < **n)).count();
            // Stop when at most 1% of the texels still ask for more.
            if round > 0 && short * 100 <= n {
                break;
            }
            counts = counts.add(run_rows(&mut states, &|i| want[i], !reported));
            reported = true;
        }
        if !reported {
            (hooks.progress)(page.height as u64);
        }
    }
    if hooks.cancel.load(Ordering::Relaxed) {
        return Err(SolverError::Interrupted);
    }
    let mut r = PageResult {
        width: page.width,
        height: page.height,
        value: Vec::with_capacity(n),
        variance: Vec::with_capacity(n),
        covered: Vec::with_capacity(n),
        invalid: Vec::with_capacity(n),
        samples: Vec::with_capacity(n),
        detail: Vec::new(),
    };
    for t in &states {
        let (v, var, cov, inv, k) = match t {
            Some(t) => {
                let (m, var, inv) = t.summary();
                (m, var, true, inv, t.taken)
            }
            None => (Vec3::ZERO, 0.0, false, false, 0),
        };
        r.value.push(v);
        r.variance.push(var);
        r.covered.push(cov);
        r.invalid.push(inv);
        r.samples.push(k);
    }
    // Detail: how far the light map, read back bilinearly at each sample point as a render
    // reads it, misses that point's own mean, beyond what noise explains. Gradients across
    // texels are followed by the filter; what it misses is the resolution bias.
    let lum_page: Vec<Vec3> = crate::dilate::dilated(&r, 4);
    r.detail = states
        .par_iter()
        .enumerate()
        .map(|(i, t)| {
            let Some(t) = t else { return 0.0 };
            let pts = t.point_means();
            if pts.is_empty() || r.invalid[i] {
                return 0.0;
            }
            let samples = page.texel(i);
            let (mut miss, mut noise) = (0.0f64, 0.0f64);
            for &(j, m, v) in &pts {
                let smp = samples[j];
                let Some((_, uv)) = ctx.s.tris[smp.triangle as usize].lm else { return 0.0 };
                let luv = uv[0] * (1.0 - smp.b[0] - smp.b[1]) + uv[1] * smp.b[0] + uv[2] * smp.b[1];
                let rec = luminance(bilinear(&lum_page, page.width, page.height, luv)) as f64;
                miss += (rec - m).powi(2);
                // The point's own noise, and the filtered texels' (4/9 of a texel's on average).
                noise += v + 4.0 / 9.0 * r.variance[i] as f64;
            }
            ((miss - noise) / pts.len() as f64).max(0.0) as f32
        })
        .collect();
    Ok((r, counts))
}

/// Vertex-level light maps (the lecture's cheapest kind): irradiance / pi at every vertex of
/// every instance, at its normal, with `settings.samples` path samples each (the path solver
/// whatever `settings.solver` says: radiosity gathers from light maps, which this mode has
/// not). Each vertex's point is pulled a hair into its first triangle so corner vertices do
/// not shoot rays along the neighbouring wall's plane.
pub fn solve_vertices(s: &BakeScene, plan: &EffectPlan, settings: &SolveSettings, bounces: u32, hooks: &Hooks) -> Result<(Vec<Vec<Vec3>>, RayCounts), SolverError> {
    let emitters = EmitterTable::new(s);
    let ctx = Ctx { s, plan, emitters: &emitters, sky: settings.sky.as_ref() };
    // Global triangle index of each instance's first triangle.
    let mut first = Vec::with_capacity(s.scene.instances.len());
    let mut acc = 0u32;
    for inst in &s.scene.instances {
        first.push(acc);
        acc += (inst.indices.len() / 3) as u32;
    }
    let mut out = Vec::new();
    let mut counts = RayCounts::default();
    for (ii, inst) in s.scene.instances.iter().enumerate() {
        if hooks.cancel.load(Ordering::Relaxed) {
            return Err(SolverError::Interrupted);
        }
        // For each vertex, one triangle using it and the corner's barycentrics.
        let mut corner: Vec<Option<(u32, [f32; 2])>> = vec![None; inst.positions.len()];
        for (t, c) in inst.indices.chunks_exact(3).enumerate() {
            let tri = first[ii] + t as u32;
            if s.tris[tri as usize].area <= 0.0 {
                continue;
            }
            for (k, &v) in c.iter().enumerate() {
                if corner[v as usize].is_none() {
                    let b = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]][k];
                    let inset = 1e-3;
                    corner[v as usize] = Some((tri, [b[0] * (1.0 - inset) + inset / 3.0, b[1] * (1.0 - inset) + inset / 3.0]));
                }
            }
        }
        let rows: Vec<(Vec3, RayCounts)> = corner
            .par_iter()
            .enumerate()
            .map(|(v, c)| {
                let mut counts = RayCounts::default();
                let Some((tri, b)) = *c else { return (Vec3::ZERO, counts) };
                let mut rng = Rng::new(settings.seed, 0x7E47 + ii as u64, v as u64, 0);
                let ng = s.tris[tri as usize].ng;
                let mut sp = s.point(tri, b[0], b[1], -ng);
                // The vertex's own normal, not the interpolated one at the inset point.
                sp.ns = inst.normals[v];
                if sp.ns.dot(sp.ng) <= 0.0 {
                    sp.ns = sp.ng;
                }
                let mut sum = Vec3::ZERO;
                for _ in 0..settings.samples.max(1) {
                    let (x, _) = ctx.path(&sp, bounces, &mut rng, &mut counts);
                    if x.is_finite() {
                        sum += x;
                    }
                }
                (sum / settings.samples.max(1) as f32, counts)
            })
            .collect();
        (hooks.progress)(1);
        let mut vals = Vec::with_capacity(rows.len());
        for (x, c) in rows {
            counts = counts.add(c);
            vals.push(x);
        }
        out.push(vals);
    }
    Ok((out, counts))
}

/// The bilinear footprint at texel coordinates `uv` of a `w x h` page (texel centres at +0.5,
/// clamped to the edge): the two columns, the two rows and the weights of the second ones.
fn bilinear_footprint(w: u32, h: u32, uv: Vec2) -> ([u32; 2], [u32; 2], Vec2) {
    let x = (uv.x - 0.5).clamp(0.0, w as f32 - 1.0);
    let y = (uv.y - 0.5).clamp(0.0, h as f32 - 1.0);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    ([x0, (x0 + 1).min(w - 1)], [y0, (y0 + 1).min(h - 1)], Vec2::new(x - x0 as f32, y - y0 as f32))
}

/// Bilinear read of a dilated page at texel coordinates (texel centres at +0.5).
pub fn bilinear(v: &[Vec3], w: u32, h: u32, uv: Vec2) -> Vec3 {
    let ([x0, x1], [y0, y1], f) = bilinear_footprint(w, h, uv);
    let at = |x: u32, y: u32| v[(y * w + x) as usize];
    at(x0, y0).lerp(at(x1, y0), f.x).lerp(at(x0, y1).lerp(at(x1, y1), f.x), f.y)
}

/// The four texels (indices into the page) and weights that [`bilinear`] blends at `uv`.
pub fn bilinear_taps(w: u32, h: u32, uv: Vec2) -> [(u32, f32); 4] {
    let ([x0, x1], [y0, y1], f) = bilinear_footprint(w, h, uv);
    [(y0 * w + x0, (1.0 - f.x) * (1.0 - f.y)), (y0 * w + x1, f.x * (1.0 - f.y)), (y1 * w + x0, (1.0 - f.x) * f.y), (y1 * w + x1, f.x * f.y)]
}

fn radiosity(ctx: &Ctx, texels: &[PageTexels], pages: &mut [PageResult], st: &SolveSettings, max_bounces: u32, hooks: &Hooks) -> Result<(u32, RayCounts), SolverError> {
    let energy = |ps: &[PageResult]| -> f64 { ps.iter().flat_map(|p| p.value.iter()).map(|v| luminance(*v) as f64).sum() };
    let e0 = energy(pages).max(1e-30);
    let mut prev: Vec<Vec<Vec3>> = pages.iter().map(|p| crate::dilate::dilated(p, 4)).collect();
    let mut counts = RayCounts::default();
    let mut done = 0;
    for k in 1..=max_bounces {
        let mut bounce: Vec<Vec<Vec3>> = Vec::new();
        for (pi, page) in texels.iter().enumerate() {
            let w = page.width as usize;
            let rows: Vec<(Vec<(Vec3, f32)>, u64)> = (0..page.height as usize)
                .into_par_iter()
                .map(|y| {
                    if hooks.cancel.load(Ordering::Relaxed) {
                        return (Vec::new(), 0);
                    }
                    let mut rays = 0u64;
                    let row = (0..w)
                        .map(|x| {
                            let i = y * w + x;
                            let samples = page.texel(i);
                            if samples.is_empty() || pages[pi].invalid[i] {
                                return (Vec3::ZERO, 0.0);
                            }
                            let mut rng = Rng::new(st.seed, pi as u64, i as u64, k as u64);
                            let mut sum = Vec3::ZERO;
                            let mut sq = 0.0f64;
                            let n = st.samples.max(1);
                            for j in 0..n as usize {
                                let smp = samples[j % samples.len()];
                                let ng = ctx.s.tris[smp.triangle as usize].ng;
                                let sp = ctx.s.point(smp.triangle, smp.b[0], smp.b[1], -ng);
                                let dir = cosine_hemisphere(sp.ns, rng.vec2());
                                if sp.ng.dot(dir) <= 0.0 {
                                    continue;
                                }
                                rays += 1;
                                let Some(h) = ctx.trace(ctx.s.offset(sp.p, sp.ng), dir, &mut rng) else { continue };
                                let hp = ctx.s.point(h.triangle, h.uv[0], h.uv[1], dir);
                                if !ctx.s.lit_side(&hp) {
                                    continue;
                                }
                                let d = &ctx.s.tris[h.triangle as usize];
                                let Some((hpage, uv)) = d.lm else { continue };
                                let b = [1.0 - h.uv[0] - h.uv[1], h.uv[0], h.uv[1]];
                                let luv = uv[0] * b[0] + uv[1] * b[1] + uv[2] * b[2];
                                let pr = &pages[hpage as usize];
                                let lm = bilinear(&prev[hpage as usize], pr.width, pr.height, luv);
                                let v = ctx.s.albedo(h.triangle, hp.uv0) * lm;
                                sum += v;
                                sq += (luminance(v) as f64).powi(2);
                            }
                            let mean = sum / n as f32;
                            let m = luminance(mean) as f64;
                            let var = variance_of_mean(sq, m, n);
                            (mean, var)
                        })
                        .collect();
                    (hooks.progress)(1);
                    (row, rays)
                })
                .collect();
            if hooks.cancel.load(Ordering::Relaxed) {
                return Err(SolverError::Interrupted);
            }
            let mut v = Vec::with_capacity(w * page.height as usize);
            for (row, r) in rows {
                counts.gather += r;
                for (x, var) in row {
                    // Bounce estimates are independent given the previous bounce: variances add.
                    let i = v.len();
                    pages[pi].variance[i] += var;
                    v.push(x);
                }
            }
            bounce.push(v);
        }
        let mut ek = 0.0;
        for (pi, b) in bounce.iter().enumerate() {
            for (i, x) in b.iter().enumerate() {
                pages[pi].value[i] += *x;
                ek += luminance(*x) as f64;
            }
        }
        done = k;
        prev = bounce
            .into_iter()
            .zip(pages.iter())
            .map(|(b, p)| crate::dilate::dilated(&PageResult { value: b, ..p.clone() }, 4))
            .collect();
        if ek / e0 < st.tolerance as f64 {
            break;
        }
    }
    Ok((done, counts))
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
        let e: f64 = (2.0 / std::f64::consts::PI).sqrt() * s.iter().zip(&n).map(|(s, n)| s / n.sqrt()).sum::<f64>() / 8.0;
        assert!((e - target).abs() < 1e-9, "predicted {e}, target {target}");
        // A black page asks for nothing.
        assert!(adaptive_counts(w, &s, &[0.0; 8], &valid, target).is_none());
    }
}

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
    /// Adaptive sampling: stop a texel once the estimated relative standard error of its mean
    /// falls below this (`samples` is then the cap). Texels darker than 5% of the page's mean
    /// are held to the error of that floor instead, so black texels do not run to the cap.
    pub target_error: Option<f32>,
}

/// Samples per adaptive batch: the error estimate is checked after each.
pub const ADAPTIVE_BATCH: u32 = 16;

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
}

impl PageResult {
    /// A page of `width x height` texels, all zero and uncovered.
    pub fn empty(width: u32, height: u32) -> PageResult {
        let k = (width * height) as usize;
        PageResult { width, height, value: vec![Vec3::ZERO; k], variance: vec![0.0; k], covered: vec![false; k], invalid: vec![false; k], samples: vec![0; k] }
    }
}

/// Progress and cancellation hooks.
pub struct Hooks<'a> {
    /// Called with the number of texel rows finished.
    pub progress: &'a (dyn Fn(u64) + Sync),
    /// Set to stop early with [`SolverError::Interrupted`].
    pub cancel: &'a AtomicBool,
}

fn luminance(c: Vec3) -> f32 {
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

/// Mean luminance of a page from a sparse pilot (every 7th covered texel, 4 samples each, on a
/// stream of its own): the floor of adaptive sampling's relative error.
fn pilot_mean(ctx: &Ctx, page: &PageTexels, page_index: u64, st: &SolveSettings, bounces: u32) -> f32 {
    let n = (page.width * page.height) as usize;
    let (sum, cnt) = (0..n)
        .into_par_iter()
        .filter(|i| i % 7 == 0 && !page.texel(*i).is_empty())
        .map(|i| {
            let samples = page.texel(i);
            let mut rng = Rng::new(st.seed, page_index, i as u64, u64::MAX);
            let mut c = RayCounts::default();
            let mut s = 0.0f64;
            for k in 0..4 {
                let smp = samples[k % samples.len()];
                let ng = ctx.s.tris[smp.triangle as usize].ng;
                let sp = ctx.s.point(smp.triangle, smp.b[0], smp.b[1], -ng);
                let v = ctx.path(&sp, bounces, &mut rng, &mut c).0;
                if v.is_finite() {
                    s += luminance(v) as f64;
                }
            }
            (s / 4.0, 1usize)
        })
        .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    if cnt > 0 { (sum / cnt as f64) as f32 } else { 0.0 }
}

type TexelOut = (Vec3, f32, bool, bool, u32);

fn solve_page(ctx: &Ctx, page: &PageTexels, page_index: u64, st: &SolveSettings, bounces: u32, hooks: &Hooks) -> Result<(PageResult, RayCounts), SolverError> {
    let w = page.width as usize;
    let n = w * page.height as usize;
    let floor = match st.target_error {
        Some(_) => 0.05 * pilot_mean(ctx, page, page_index, st, bounces),
        None => 0.0,
    };
    let cap = st.samples.max(1);
    let rows: Vec<(Vec<TexelOut>, RayCounts)> = (0..page.height as usize)
        .into_par_iter()
        .map(|y| {
            let mut counts = RayCounts::default();
            if hooks.cancel.load(Ordering::Relaxed) {
                return (Vec::new(), counts);
            }
            let row = (0..w)
                .map(|x| {
                    let i = y * w + x;
                    let samples = page.texel(i);
                    if samples.is_empty() {
                        return (Vec3::ZERO, 0.0, false, false, 0);
                    }
                    let mut rng = Rng::new(st.seed, page_index, i as u64, 0);
                    // Per sample point: sum, sum of squared luminance, count, back-face hits.
                    let mut acc = vec![(Vec3::ZERO, 0.0f64, 0u32, 0u32); samples.len()];
                    let mut taken = 0u32;
                    let summary = |acc: &[(Vec3, f64, u32, u32)]| {
                        // Sample points with most hemisphere rays on back faces are inside
                        // geometry: leave them out unless every point is.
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
                        let var = variance_of_mean(sq, m, cnt);
                        (mean, var, !any_valid)
                    };
                    loop {
                        let batch = match st.target_error {
                            Some(_) => ADAPTIVE_BATCH.min(cap - taken),
                            None => cap,
                        };
                        for _ in 0..batch {
                            let j = taken as usize % samples.len();
                            let smp = samples[j];
                            let ng = ctx.s.tris[smp.triangle as usize].ng;
                            let sp = ctx.s.point(smp.triangle, smp.b[0], smp.b[1], -ng);
                            let (v, back) = ctx.path(&sp, bounces, &mut rng, &mut counts);
                            let v = if v.is_finite() { v } else { Vec3::ZERO };
                            let a = &mut acc[j];
                            a.0 += v;
                            a.1 += (luminance(v) as f64).powi(2);
                            a.2 += 1;
                            a.3 += back as u32;
                            taken += 1;
                        }
                        let Some(target) = st.target_error else { break };
                        if taken >= cap {
                            break;
                        }
                        let (mean, var, _) = summary(&acc);
                        let scale = luminance(mean).max(floor);
                        if taken >= 2 * ADAPTIVE_BATCH.min(cap) && var.sqrt() <= target * scale {
                            break;
                        }
                        if scale <= 0.0 && taken >= 2 * ADAPTIVE_BATCH {
                            break; // a black page: nothing to refine
                        }
                    }
                    let (mean, var, invalid) = summary(&acc);
                    (mean, var, true, invalid, taken)
                })
                .collect();
            (hooks.progress)(1);
            (row, counts)
        })
        .collect();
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
    };
    let mut counts = RayCounts::default();
    for (row, c) in rows {
        counts = counts.add(c);
        for (v, var, cov, inv, k) in row {
            r.value.push(v);
            r.variance.push(var);
            r.covered.push(cov);
            r.invalid.push(inv);
            r.samples.push(k);
        }
    }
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

/// Bilinear read of a dilated page at texel coordinates (texel centres at +0.5).
pub fn bilinear(v: &[Vec3], w: u32, h: u32, uv: Vec2) -> Vec3 {
    let x = (uv.x - 0.5).clamp(0.0, w as f32 - 1.0);
    let y = (uv.y - 0.5).clamp(0.0, h as f32 - 1.0);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |x: u32, y: u32| v[(y * w + x) as usize];
    at(x0, y0).lerp(at(x1, y0), fx).lerp(at(x0, y1).lerp(at(x1, y1), fx), fy)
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


//! The two global-illumination solvers over the same texels and BVH.
//!
//! A texel stores `E / pi` (irradiance over pi), so that a diffuse surface's outgoing radiance
//! is `albedo x texel + emission`. Per sample, with a cosine-distributed hemisphere direction
//! (pdf `cos / pi`, the shading normal's lobe folded above the geometric surface or clipped
//! there: see [`crate::trace::surface::NormalLobe`]), the estimate of `E / pi` is
//! `D / pi + L_in(w)`, where D is the direct irradiance from next-event estimation with the
//! same cosine.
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

pub mod direct;
pub mod plan;
mod probe;
mod radiosity;
mod texel;
mod vertex;

pub use probe::{ProbeStats, MAX_EXPONENT, MIN_EXPONENT, PROBE_EVERY, PROBE_SAMPLES};
pub use texel::ADAPTIVE_PILOT;
pub use vertex::solve_vertices;

use crate::integrator::direct::{emissive, power_heuristic, punctual, EmitterTable};
use crate::integrator::plan::EffectPlan;
use crate::lightmap::directional::{self, DirSums, Directional};
use crate::lightmap::page::PageResult;
use crate::lightmap::raster::PageTexels;
use crate::trace::sampling::Rng;
use crate::trace::surface::{BakeScene, SurfacePoint};
use crate::SolverError;
use glam::Vec3;
use std::sync::atomic::AtomicBool;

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
    pub sky: Option<crate::trace::sky::Sky>,
    /// Page shard `(I, N)`: solve only the pages `p` with `p % N == I` (the others stay empty),
    /// so N processes can share one huge scene. Path solver only.
    pub page_shard: Option<(usize, usize)>,
    /// Adaptive sampling: the target relative L1 error of each page's texels (the predicted
    /// error `sqrt(2/pi) sum sigma_i / sum mu_i` of [`crate::bake::BakeResult::page_noise`]).
    /// Every texel takes a pilot of [`ADAPTIVE_PILOT`] samples; then each takes the count that
    /// meets the page's target with the fewest samples in all (proportional to its noise to
    /// the 2/3), up to `samples`, the cap.
    pub target_error: Option<f32>,
    /// The denoiser the bake will run, if any: under a target error, the target is then the
    /// denoised page's predicted error ([`crate::denoise`]).
    pub denoise: Option<crate::denoise::DenoiseOptions>,
    /// Keep the punctual lights' part of each texel apart ([`crate::lightmap::page::PunctualPart`]), for
    /// a denoiser (built-in or OIDN) that leaves it unfiltered.
    pub keep_punctual: bool,
    /// Directional data accumulated beside each texel's irradiance ([`crate::lightmap::directional`];
    /// texture light maps and the path solver only). Texel samples then use the vertex
    /// normal, not the normal map.
    pub directional: Directional,
}

/// Samples that came out infinite or NaN, per effect, before they were left out of the
/// estimate. Every count is zero unless a light's numbers exceed `f32` (a light of 1e38 W/sr at
/// a millimetre): the bake warns when one is not, and the tests fail.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct NonFinite {
    /// From punctual and directional lights.
    pub punctual: u64,
    /// From emissive triangles (light samples and hemisphere hits).
    pub emissive: u64,
    /// From the sky.
    pub sky: u64,
    /// From radiosity gathers.
    pub gather: u64,
}

impl NonFinite {
    /// The sum of two counts.
    #[allow(clippy::should_implement_trait)]
    pub fn add(self, o: NonFinite) -> NonFinite {
        NonFinite {
            punctual: self.punctual + o.punctual,
            emissive: self.emissive + o.emissive,
            sky: self.sky + o.sky,
            gather: self.gather + o.gather,
        }
    }
    /// All non-finite samples.
    pub fn total(&self) -> u64 {
        self.punctual + self.emissive + self.sky + self.gather
    }
}

/// `v` where finite, else zero with `count` raised: one non-finite contribution must not turn
/// a texel's whole estimate into NaN, and must not go unseen either.
pub(crate) fn finite_or_counted(v: Vec3, count: &mut u64) -> Vec3 {
    if v.is_finite() {
        v
    } else {
        *count += 1;
        Vec3::ZERO
    }
}

/// Rays traced, per effect (and the non-finite samples, per effect).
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
    /// Non-finite samples, left out of the estimates (reported apart from the rays).
    #[serde(skip)]
    pub non_finite: NonFinite,
}

impl RayCounts {
    /// The sum of two counts.
    #[allow(clippy::should_implement_trait)]
    pub fn add(mut self, o: RayCounts) -> RayCounts {
        self.shadow_punctual += o.shadow_punctual;
        self.shadow_emissive += o.shadow_emissive;
        self.hemisphere += o.hemisphere;
        self.path_bounce += o.path_bounce;
        self.gather += o.gather;
        self.non_finite = self.non_finite.add(o.non_finite);
        self
    }
    /// All rays.
    pub fn total(&self) -> u64 {
        self.shadow_punctual
            + self.shadow_emissive
            + self.hemisphere
            + self.path_bounce
            + self.gather
    }
}

/// Progress and cancellation hooks.
pub struct Hooks<'a> {
    /// Told each stage and its total before it starts, then the units done
    /// ([`crate::progress`]).
    pub progress: &'a dyn crate::progress::Progress,
    /// Set to stop early with [`SolverError::Interrupted`].
    pub cancel: &'a AtomicBool,
}

/// Estimated variance of a mean of `n` samples, from the sum of their squared luminances and
/// the mean luminance (the unbiased sample variance divided by `n`), saturated at `f32::MAX`
/// (see [`crate::lightmap::page::square_saturating`]).
pub(crate) fn variance_of_mean(sum_sq: f64, mean: f64, n: u32) -> f32 {
    if n > 1 {
        ((sum_sq / n as f64 - mean * mean).max(0.0) / (n as f64 - 1.0)).min(f32::MAX as f64) as f32
    } else {
        0.0
    }
}

/// What punctual lights give one sample at its own point ([`crate::lightmap::page::PunctualPart`]):
/// irradiance / pi, and its directional contributions (zero without directional data).
#[derive(Clone, Copy, Default)]
pub(crate) struct PunctualSums {
    pub value: Vec3,
    pub dir: DirSums,
}

pub(crate) struct Ctx<'a, 'b> {
    s: &'a BakeScene<'b>,
    plan: &'a EffectPlan,
    emitters: &'a EmitterTable,
    sky: Option<&'a crate::trace::sky::Sky>,
    /// The directional data texel samples accumulate (path solver only).
    directional: Directional,
}

impl Ctx<'_, '_> {
    /// Direct irradiance at a point (all lights, one emitter sample).
    pub(crate) fn direct(
        &self,
        sp: &SurfacePoint,
        rng: &mut Rng,
        mis: bool,
        c: &mut RayCounts,
    ) -> Vec3 {
        self.direct_each(sp, rng, mis, 0.0, c, &mut |_, _, _| {})
    }

    /// [`Ctx::direct`], telling `each` every light's irradiance contribution, its direction and
    /// whether it came from a punctual light (for directional light maps); `uniform_mix` as in
    /// [`emissive`].
    pub(crate) fn direct_each(
        &self,
        sp: &SurfacePoint,
        rng: &mut Rng,
        mis: bool,
        uniform_mix: f32,
        c: &mut RayCounts,
        each: &mut dyn FnMut(Vec3, Vec3, bool),
    ) -> Vec3 {
        let mut e = Vec3::ZERO;
        for l in &self.s.scene.lights {
            let (x, dir) = punctual(self.s, l, sp, rng, &mut c.shadow_punctual);
            let x = finite_or_counted(x, &mut c.non_finite.punctual);
            if x != Vec3::ZERO {
                each(x, dir, true);
            }
            e += x;
        }
        if self.plan.emissive_triangles > 0 {
            // Without hemisphere rays the light sample carries all the weight (no MIS).
            let (x, dir) =
                emissive(self.s, self.emitters, sp, rng, &mut c.shadow_emissive, mis, uniform_mix);
            let x = finite_or_counted(x, &mut c.non_finite.emissive);
            if x != Vec3::ZERO {
                each(x, dir, false);
            }
            e += x;
        }
        e
    }

    /// The surface point of a texel sample at barycentrics `(b1, b2)` of triangle `t`, seen
    /// from its front: with directional light maps, its shading normal is the vertex normal
    /// (the normal map is applied when the light map is read, not baked in).
    pub(crate) fn texel_point(&self, t: u32, b1: f32, b2: f32) -> SurfacePoint {
        let ng = self.s.tris[t as usize].ng;
        let mut sp = self.s.point(t, b1, b2, -ng);
        if self.directional != Directional::None {
            sp.ns = self.s.vertex_normal(t, b1, b2);
        }
        sp
    }

    pub(crate) fn sky(&self, dir: Vec3) -> Vec3 {
        match self.sky {
            Some(k) if self.plan.sky_visible => k.radiance(dir),
            _ => Vec3::ZERO,
        }
    }

    /// One sample of `E / pi` at `sp` with up to `bounces` bounces; returns the estimate and
    /// whether the first hemisphere ray hit a back face that does not reflect.
    pub(crate) fn path(
        &self,
        sp: &SurfacePoint,
        bounces: u32,
        rng: &mut Rng,
        c: &mut RayCounts,
    ) -> (Vec3, bool) {
        self.path_directional(sp, bounces, rng, c, None, None)
    }

    /// [`Ctx::path`], adding the sample's directional contributions to `dir` under
    /// `self.directional` (see [`crate::lightmap::directional`]): each light's at the texel, and the
    /// first hemisphere ray's, drawn from the cosine/uniform mixture in the SH mode. `delta`,
    /// when given, receives the part of the estimate that punctual lights (point, spot,
    /// directional) give at `sp` itself (the part the denoiser leaves unfiltered).
    pub(crate) fn path_directional(
        &self,
        sp: &SurfacePoint,
        bounces: u32,
        rng: &mut Rng,
        c: &mut RayCounts,
        mut dir_sums: Option<&mut DirSums>,
        delta: Option<&mut PunctualSums>,
    ) -> (Vec3, bool) {
        let pi = std::f32::consts::PI;
        let mode = if dir_sums.is_some() { self.directional } else { Directional::None };
        let hemi = self.plan.hemisphere_rays(bounces);
        let mix = if hemi && mode.mixes_uniform() { 0.5 } else { 0.0 };
        let lobe = self.s.lobe;
        let mut punctual_e = Vec3::ZERO;
        let mut punctual_dir: DirSums = [Vec3::ZERO; 4];
        let mut value = self.direct_each(sp, rng, hemi, mix, c, &mut |e, dir, punctual| {
            if punctual {
                punctual_e += e;
            }
            if let Some(sums) = dir_sums.as_deref_mut() {
                // A light's sample is `L cos / pdf`: its `L / pdf` divides the cosine out.
                let cos = sp.lobe_cos(dir, lobe);
                if cos > 0.0 {
                    directional::accumulate(mode, sums, dir, e / cos, e / pi, punctual);
                    if punctual {
                        directional::accumulate(
                            mode,
                            &mut punctual_dir,
                            dir,
                            e / cos,
                            e / pi,
                            punctual,
                        );
                    }
                }
            }
        }) / pi;
        if let Some(out) = delta {
            *out = PunctualSums { value: punctual_e / pi, dir: punctual_dir };
        }
        if !hemi {
            return (value, false);
        }
        // The radiance the first hemisphere ray brings back (beta starts at one), weighted into
        // `E / pi` at the end by `cos / (pi pdf)`: exactly 1 for the cosine lobe.
        let mut incoming = Vec3::ZERO;
        let mut first_weight = 1.0f32;
        let mut first_pdf = 0.0f32;
        let mut first_dir = Vec3::ZERO;
        let mut beta = Vec3::ONE;
        let mut cur = *sp;
        let mut backface = false;
        for depth in 0..=bounces {
            // The shading lobe as `NormalLobe` has it meet the surface (see
            // `SurfacePoint::lobe_cos`): its pdf is `cos / pi` with that cosine, so the
            // estimate stays `L_in`.
            let (dir, cos, pdf) = if depth == 0 && mix > 0.0 {
                // The mixture: the lobe, or the uniform hemisphere above the geometric surface.
                let d = if rng.f32() < 0.5 {
                    cur.sample_lobe(rng.vec2(), lobe)
                } else {
                    crate::trace::sampling::uniform_hemisphere(cur.ng, rng.vec2())
                };
                if cur.ng.dot(d) <= 0.0 {
                    break;
                }
                let cos = cur.lobe_cos(d, lobe);
                (d, cos, directional::mixture_pdf(cos))
            } else {
                let d = cur.sample_lobe(rng.vec2(), lobe);
                let cos = cur.lobe_cos(d, lobe);
                if cos <= 0.0 {
                    break; // into the surface under `NormalLobe::Clip` (or exactly grazing)
                }
                (d, cos, cos / pi)
            };
            if depth == 0 {
                c.hemisphere += 1;
                if mix > 0.0 {
                    first_weight = cos / (pi * pdf);
                }
                first_pdf = pdf;
                first_dir = dir;
            } else {
                c.path_bounce += 1
            }
            let (hit, tint) = self.s.trace(self.s.offset(cur.p, cur.ng, cur.triangle), dir, rng);
            beta *= tint;
            let Some(h) = hit else {
                incoming += finite_or_counted(beta * self.sky(dir), &mut c.non_finite.sky);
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
                    let pdf_light = self.emitters.pdf_solid_angle(
                        self.s,
                        h.triangle,
                        cur.p,
                        hp.p,
                        self.s.tris[h.triangle as usize].ng,
                    );
                    incoming += finite_or_counted(
                        beta * le * power_heuristic(pdf, pdf_light),
                        &mut c.non_finite.emissive,
                    );
                }
            }
            if depth == bounces || !reflects {
                break;
            }
            beta *= self.s.albedo(h.triangle, hp.uv0);
            // Each light's contribution is checked where it is made; the product with a large
            // throughput can still overflow.
            incoming += finite_or_counted(
                beta * self.direct(&hp, rng, true, c) / pi,
                &mut c.non_finite.punctual,
            );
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
        let e_first = if mix > 0.0 { incoming * first_weight } else { incoming };
        if let Some(sums) = dir_sums {
            if first_pdf > 0.0 && incoming != Vec3::ZERO {
                // `incoming` is radiance (the path's estimate of it along `first_dir`).
                directional::accumulate(
                    mode,
                    sums,
                    first_dir,
                    incoming / first_pdf,
                    e_first,
                    false,
                );
            }
        }
        value += e_first;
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
    if settings.directional != Directional::None && settings.solver == Solver::Radiosity {
        return Err(SolverError::Unsupported("directional light maps need the path solver (--solver path): radiosity gathers irradiance, not its direction".into()));
    }
    let ctx = Ctx {
        s,
        plan,
        emitters: &emitters,
        sky: settings.sky.as_ref(),
        directional: settings.directional,
    };
    let path_bounces = match settings.solver {
        Solver::Path => bounces,
        Solver::Radiosity => 0,
    };
    if settings.page_shard.is_some() && settings.solver == Solver::Radiosity && bounces > 0 {
        return Err(SolverError::Unsupported(
            "page shards need the path solver: radiosity bounces gather from every page".into(),
        ));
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
        // Stages are named per page where there are several ("solve page 2/3").
        let label = if texels.len() > 1 {
            format!(" page {}/{}", pi + 1, texels.len())
        } else {
            String::new()
        };
        let (r, c) =
            texel::solve_page(&ctx, page, pi as u64, settings, path_bounces, hooks, &label)?;
        counts = counts.add(c);
        pages.push(r);
    }
    let mut done_bounces = path_bounces;
    if settings.solver == Solver::Radiosity && bounces > 0 {
        let (b, c) = radiosity::radiosity(&ctx, texels, &mut pages, settings, bounces, hooks)?;
        counts = counts.add(c);
        done_bounces = b;
    }
    Ok((pages, counts, done_bounces))
}

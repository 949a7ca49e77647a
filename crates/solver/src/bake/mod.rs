//! A whole bake: light-map UVs, BVH, texels, the effect plan, the solve, dilation, and the
//! output files (`baked.gltf`, `lightmaps/*.exr`, PNG previews, `report.json`).

pub mod parts;
pub mod write;

use crate::integrator::plan::{derive, EffectPlan};
use crate::integrator::{solve, Hooks, RayCounts, SolveSettings, Solver};
use crate::lightmap::directional::Directional;
use crate::lightmap::page::PageResult;
use crate::lightmap::raster::rasterize;
use crate::progress::stage;
use crate::trace::bvh::BvhQuality;
use crate::trace::surface::{BakeScene, InstanceLayout};
use crate::SolverError;
use glam::{Vec2, Vec3};
use lightbake_geometry::unwrap::{
    unwrap, Density, InstanceInput, MeshInput, UnwrapOptions, Unwrapped,
};
use lightbake_scene::Scene;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// What kind of light map to bake.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Light-map textures on `TEXCOORD_1` (default).
    #[default]
    Texture,
    /// Vertex light maps in `COLOR_0` (no UV charting).
    Vertex,
    /// Both.
    Both,
}

/// Whether texture light maps are denoised ([`crate::denoise`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DenoiseMode {
    /// On for texture light maps at every quality preset (the default): the luminance edge
    /// stop scales with each texel's measured noise, so at high sample counts the filter
    /// merges less and adds no visible bias.
    #[default]
    Auto,
    /// On.
    On,
    /// Off: the light maps are the raw Monte Carlo means.
    Off,
    /// Open Image Denoise's `RTLightmap` filter on each dilated half-buffer (needs the `oidn`
    /// cargo feature; [`crate::denoise::oidn_pages`]).
    Oidn,
}

/// Sample-count presets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Quality {
    /// 16 samples per texel.
    Draft,
    /// 64 samples per texel (default).
    #[default]
    Medium,
    /// 256 samples per texel.
    High,
    /// 1024 samples per texel.
    Reference,
}

impl Quality {
    /// Samples per texel of the preset.
    pub fn samples(self) -> u32 {
        match self {
            Quality::Draft => 16,
            Quality::Medium => 64,
            Quality::High => 256,
            Quality::Reference => 1024,
        }
    }
}

/// Options of a bake; every field has a default.
#[derive(Clone, Debug)]
pub struct BakeOptions {
    /// Preset (default medium).
    pub quality: Quality,
    /// Samples per texel, overriding the preset.
    pub samples: Option<u32>,
    /// Texel density (default: a budget of 256Ki texels for the whole scene).
    pub density: Density,
    /// Largest page size, texels (default 1024).
    pub max_atlas: u32,
    /// Padding between charts, texels (default 2).
    pub padding: u32,
    /// Diffuse bounces; `None` follows the effect plan (default).
    pub bounces: Option<u32>,
    /// Solver (default path tracing).
    pub solver: Solver,
    /// Seed (default 0).
    pub seed: u64,
    /// Constant sky radiance, overriding the scene's `extras.sky_radiance`.
    pub sky: Option<Vec3>,
    /// An equirectangular sky map, overriding both constant skies.
    pub sky_map: Option<std::sync::Arc<crate::trace::sky::EnvMap>>,
    /// BVH build quality.
    pub bvh_quality: BvhQuality,
    /// Energy fraction under which further bounces are not simulated (default 0.01).
    pub tolerance: f32,
    /// Adaptive sampling target: each page's predicted relative L1 error over its texels,
    /// `sqrt(2/pi) sum sigma_i / sum mu_i` ([`BakeResult::page_noise`]; of the denoised page
    /// when the denoiser is on), not a per-texel bound (`None`: fixed samples). The sample
    /// count (`samples` or the preset) becomes the cap.
    pub target_error: Option<f32>,
    /// Refuse to bake (before tracing) when the memory estimate exceeds this many bytes.
    pub memory_limit: Option<u64>,
    /// Texture, vertex or both light maps.
    pub mode: Mode,
    /// Page shard `(I, N)`: bake only every N-th page from I (see `lightbake merge`).
    pub page_shard: Option<(usize, usize)>,
    /// Under a target error, raise the texel density where the light maps cannot resolve the
    /// lighting (default true; see [`bake`]).
    pub adapt_density: bool,
    /// Palette deduplication: the largest per-texel relative error allowed when one instance's
    /// light map stands for another's (`None`: off, the default).
    pub dedup_tolerance: Option<f32>,
    /// Denoising of texture light maps (default auto: on).
    pub denoise: DenoiseMode,
    /// Seam stitching after dilation (default true; [`crate::lightmap::seams`]).
    pub stitch_seams: bool,
    /// How shading lobes meet the geometric surface (default fold: energy-conserving; see
    /// [`crate::trace::surface::NormalLobe`]).
    pub normal_lobe: crate::trace::surface::NormalLobe,
    /// How the 8-bit `MOZ_lightmap` PNG pages are encoded (default sRGB over one intensity).
    pub png_encoding: PngEncoding,
    /// Directional light maps ([`crate::lightmap::directional`]); `None` (the default) is auto:
    /// [`Directional::Sh`] when a material the scene uses has a normal map and the bake makes
    /// texture light maps with the path solver, else [`Directional::None`]
    /// ([`BakeOptions::directional_mode`]).
    pub directional: Option<Directional>,
}

pub use crate::estimate::predict::PredictedError;

/// The encoding of the 8-bit light-map pages that engines load (the EXR pages are always
/// written beside them).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PngEncoding {
    /// sRGB RGB of `value / intensity`, what `MOZ_lightmap` means: every engine reads it; a
    /// shadow 100x under the page's peak gets only a few codes.
    #[default]
    Srgb,
    /// RGBM ([`crate::lightmap::files::write_png_rgbm`]): relative precision at every magnitude, decoded
    /// by a loader that reads `MOZ_lightmap.extras.lightbake_encoding` (the three.js viewer
    /// does, with one shader line).
    Rgbm,
}

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions {
            quality: Quality::Medium,
            samples: None,
            density: Density::default(),
            max_atlas: 1024,
            padding: 2,
            bounces: None,
            solver: Solver::Path,
            seed: 0,
            sky: None,
            sky_map: None,
            bvh_quality: BvhQuality::default(),
            tolerance: 0.01,
            target_error: None,
            memory_limit: None,
            mode: Mode::Texture,
            dedup_tolerance: None,
            page_shard: None,
            adapt_density: true,
            denoise: DenoiseMode::Auto,
            stitch_seams: true,
            normal_lobe: crate::trace::surface::NormalLobe::Fold,
            png_encoding: PngEncoding::Srgb,
            directional: None,
        }
    }
}

impl BakeOptions {
    /// Whether a denoiser runs that leaves the punctual lights' part of each texel unfiltered
    /// (both do: the built-in filter and OIDN), so the solver keeps that part apart.
    pub fn keeps_punctual(&self) -> bool {
        self.denoiser().is_some()
            || (self.denoise == DenoiseMode::Oidn && self.mode != Mode::Vertex)
    }

    /// The denoiser settings, when texture light maps are denoised.
    pub fn denoiser(&self) -> Option<crate::denoise::DenoiseOptions> {
        match (self.denoise, self.mode) {
            (DenoiseMode::Off | DenoiseMode::Oidn, _) | (_, Mode::Vertex) => None,
            _ => Some(crate::denoise::DenoiseOptions::default()),
        }
    }

    /// The directional mode the bake uses, and why (for the effect plan): the option if given,
    /// else [`Directional::Sh`] where a used material has a normal map, texture light maps are
    /// baked and the solver is the path tracer (a normal map can then still change the baked
    /// light at run time), else none.
    pub fn directional_mode(&self, scene: &Scene) -> (Directional, String) {
        if let Some(d) = self.directional {
            return (d, format!("directional light maps: {d:?} (--directional)").to_lowercase());
        }
        let normal_maps = scene
            .instances
            .iter()
            .any(|i| scene.materials[scene.meshes[i.mesh.0].material.0].normal_texture.is_some());
        match (normal_maps, self.mode, self.solver) {
            (false, _, _) => (Directional::None, "directional light maps: none (no normal maps)".into()),
            (true, Mode::Vertex, _) => (Directional::None, "directional light maps: none (vertex light maps only)".into()),
            (true, _, Solver::Radiosity) => (Directional::None, "directional light maps: none (radiosity gathers irradiance only; normal maps baked in at texel resolution)".into()),
            (true, _, Solver::Path) => (Directional::Sh, "directional light maps: sh (normal maps: L1 SH per texel so the map lights at run time, sampled with the vertex normal)".into()),
        }
    }

    /// The sky the bake uses: the sky map, else the constant override, else the scene's.
    pub fn effective_sky(&self, scene: &Scene) -> Option<crate::trace::sky::Sky> {
        match (&self.sky_map, self.sky.or(scene.sky)) {
            (Some(m), _) => Some(crate::trace::sky::Sky::Map(m.clone())),
            (None, Some(c)) if c.max_element() > 0.0 => Some(crate::trace::sky::Sky::Constant(c)),
            _ => None,
        }
    }
}

/// Wall time of each stage, seconds.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StageTimes {
    /// UV charting and packing.
    pub unwrap: f64,
    /// BVH build.
    pub bvh: f64,
    /// Texel rasterisation.
    pub texels: f64,
    /// Effect plan.
    pub plan: f64,
    /// Direct light and bounces.
    pub solve: f64,
    /// Denoising.
    pub denoise: f64,
    /// Dilation.
    pub dilate: f64,
    /// Seam stitching.
    pub stitch: f64,
    /// Palette deduplication (0 when it did not run).
    pub dedup: f64,
}

/// The result of [`bake`], before it is written.
pub struct BakeResult {
    /// The UV layout.
    pub layout: Unwrapped,
    /// Per page, the solved values, already dilated.
    pub pages: Vec<PageResult>,
    /// The plan followed.
    pub plan: EffectPlan,
    /// Rays traced.
    pub rays: RayCounts,
    /// Bounces simulated.
    pub bounces: u32,
    /// Samples per texel.
    pub samples: u32,
    /// Stage times.
    pub times: StageTimes,
    /// Warnings (albedo clamping, tangent fallbacks, density reduction).
    pub warnings: Vec<String>,
    /// Vertex light maps (irradiance / pi per source vertex, per instance), in vertex modes.
    pub vertex: Option<Vec<Vec<Vec3>>>,
    /// Palette deduplication results, when it ran.
    pub dedup: Option<crate::palette::DedupStats>,
    /// Per page, what the denoiser did, when it ran.
    pub denoise: Option<Vec<crate::denoise::DenoiseStats>>,
    /// What seam stitching did, when it ran.
    pub seams: Option<crate::lightmap::seams::SeamStats>,
    /// A page shard's seam edges, when some cross pages: written beside its pages
    /// (`seams.json`) for `lightbake merge` to stitch them ([`crate::lightmap::seams::stitch_across_pages`]).
    pub shard_seams: Option<Vec<crate::lightmap::seams::SeamEdge>>,
    /// The scene the bake ran on when instances too large for a page were split into parts
    /// ([`crate::bake::parts`]): the layout and pages index its instances, and [`BakeResult::write`]
    /// writes it. `None`: the scene given to [`bake`].
    pub scene: Option<std::sync::Arc<Scene>>,
    /// The instances split into parts, empty when none was.
    pub splits: Vec<crate::bake::parts::InstanceSplit>,
}

/// The UV-layout options a bake uses.
pub fn unwrap_options(opts: &BakeOptions) -> UnwrapOptions {
    UnwrapOptions {
        density: opts.density,
        pack: lightbake_geometry::pack::PackOptions {
            padding: opts.padding,
            max_atlas_size: opts.max_atlas,
        },
        ..Default::default()
    }
}

/// Unwraps the scene's instances into light-map UVs.
pub fn layout(scene: &Scene, opts: &BakeOptions) -> Result<Unwrapped, SolverError> {
    layout_with(scene, opts, None)
}

/// [`layout`], or with `resolution`, the densest layout that fits one `resolution x
/// resolution` page ([`lightbake_geometry::unwrap::unwrap_to_resolution`]).
pub fn layout_with(
    scene: &Scene,
    opts: &BakeOptions,
    resolution: Option<u32>,
) -> Result<Unwrapped, SolverError> {
    let meshes: Vec<MeshInput> = scene
        .meshes
        .iter()
        .map(|m| MeshInput { positions: &m.positions, indices: &m.indices })
        .collect();
    let insts: Vec<InstanceInput> = scene
        .instances
        .iter()
        .map(|i| InstanceInput {
            mesh: i.mesh.0,
            world_positions: &i.positions,
            world_indices: &i.indices,
            scale: 1.0,
        })
        .collect();
    Ok(match resolution {
        Some(r) => lightbake_geometry::unwrap::unwrap_to_resolution(
            &meshes,
            &insts,
            &unwrap_options(opts),
            r,
        )?,
        None => unwrap(&meshes, &insts, &unwrap_options(opts))?,
    })
}

/// Per-instance layout for [`BakeScene::new`] from an unwrap.
pub fn instance_layouts(u: &Unwrapped) -> Vec<InstanceLayout> {
    u.instances
        .iter()
        .map(|iu| {
            let tris: Vec<[Vec2; 3]> = iu
                .indices
                .chunks_exact(3)
                .map(|t| [0, 1, 2].map(|k| iu.uv_texels[t[k] as usize]))
                .collect();
            let tris = tris
                .into_iter()
                .zip(&iu.triangle_chart)
                .map(|(uv, c)| if c.is_some() { uv } else { [Vec2::ZERO; 3] })
                .collect();
            Some((iu.page as u32, tris))
        })
        .collect()
}

/// Estimated peak memory of a bake, bytes: the BVH and per-triangle data (about 300 bytes a
/// triangle), texel samples (4 per texel of 12 bytes), per-texel results and their dilated
/// and radiosity copies (about 80 bytes a texel).
pub fn memory_estimate(scene: &Scene, layout: &Unwrapped, opts: &BakeOptions) -> u64 {
    let tris = scene.triangle_count() as u64;
    let texels: u64 = layout.pages.iter().map(|p| p.x as u64 * p.y as u64).sum();
    let radiosity = if opts.solver == Solver::Radiosity { 48 } else { 0 };
    // Directional planes: the running sums of four sample points while solving, all samples
    // and half 0's (8 x 48 bytes), the page's planes and their half-difference (24 bytes a
    // plane), and the denoiser's per-half plane luminances and noise, old, new and
    // prefiltered (160 bytes).
    let planes = opts.directional_mode(scene).0.planes() as u64;
    let directional = if planes > 0 { 8 * 48 + 24 * planes + 160 } else { 0 };
    // The punctual part kept apart for the denoiser: two half sums at four sample points while
    // solving (4 x 24 bytes) and the page's value and half-difference (24 bytes); with
    // directional planes, their punctual part too (4 x 48 bytes while solving, 12 a plane).
    let punctual = if opts.keeps_punctual() && !scene.lights.is_empty() {
        4 * 24 + 24 + if planes > 0 { 4 * 48 + 12 * planes } else { 0 }
    } else {
        0
    };
    tris * 300 + texels * (4 * 12 + 80 + radiosity + directional + punctual)
}

/// Bakes a scene in memory.
///
/// The fewest samples per texel a bake takes (fewer are raised to it, with a warning): a
/// texel's noise estimate needs two, and the denoiser's half-buffers one each.
pub const MIN_SAMPLES: u32 = 2;

/// Under a target error ([`BakeOptions::target_error`]), adaptive sampling holds each page's
/// noise to the target, and the density is raised where the light maps cannot resolve the
/// lighting: when the resolution error ([`BakeResult::resolution_error`]) exceeds the target
/// by more than a quarter, the bake is redone at `(resolution_error / target)^(1 / exponent)`
/// times the texels per metre (at most 4x per step, twice), with the exponent the sub-texel
/// probe measured ([`BakeResult::resolution_exponent`]; linear where it saw too little). The
/// report names each step.
pub fn bake(scene: &Scene, opts: &BakeOptions, hooks: &Hooks) -> Result<BakeResult, SolverError> {
    let mut r = bake_adapted(scene, opts, hooks)?;
    // Advice with the number: where the resolution part dominates a total above 2%, say which
    // density would bring it down to the noise part (the plan records it too).
    let tpu = r.layout.texels_per_unit;
    let e = r.predicted_error().1;
    let x = r.resolution_exponent();
    let exponent = x.exponent;
    if let Some(want) = e.density_advice(tpu, exponent) {
        let how = if x.measured { "as the probe measured it falling" } else { "assuming it falls" };
        let line = format!(
            "predicted error {:.2}% is mostly resolution ({:.2}%, noise {:.2}%): --texels-per-unit {want:.1} (now {tpu:.1}; {:.1}x the texels) would bring the resolution part to the noise part ({how} as texel size^{exponent:.2})",
            100.0 * e.total,
            100.0 * e.resolution,
            100.0 * e.noise,
            (want / tpu).powi(2)
        );
        r.plan.reasons.push(line.clone());
        r.warnings.push(line);
    }
    Ok(r)
}

fn bake_adapted(
    scene: &Scene,
    opts: &BakeOptions,
    hooks: &Hooks,
) -> Result<BakeResult, SolverError> {
    let mut r = bake_once(scene, opts, hooks)?;
    let Some(target) = opts.target_error else { return Ok(r) };
    if opts.mode == Mode::Vertex
        || opts.page_shard.is_some()
        || !opts.adapt_density
        || target <= 0.0
    {
        return Ok(r);
    }
    let mut steps = Vec::new();
    for _ in 0..2 {
        let res = r.resolution_error();
        // A quarter over the target before paying for a second bake: a marginal raise costs a
        // whole bake and buys little.
        if res <= 1.25 * target as f64 || r.layout.texels_per_unit <= 0.0 {
            break;
        }
        // As the probe measured the resolution error falling with the texel size (linear
        // where it could not tell).
        let x = r.resolution_exponent();
        let factor = (res / target as f64).powf(1.0 / x.exponent).min(4.0) as f32;
        let tpu = r.layout.texels_per_unit * factor;
        steps.push(format!(
            "resolution error {res:.4} over the target {target}: texel density raised from {:.3} to {tpu:.3} texels/m (the error {} as texel size^{:.2})",
            r.layout.texels_per_unit,
            if x.measured { "measured falling" } else { "assumed to fall" },
            x.exponent
        ));
        let mut o = opts.clone();
        o.density = Density::TexelsPerUnit(tpu);
        let rays = r.rays;
        r = bake_once(scene, &o, hooks)?;
        r.rays = r.rays.add(rays);
    }
    r.warnings.extend(steps);
    Ok(r)
}

/// One bake at one density: first splits instances too large for a page at that density
/// ([`crate::bake::parts`]), so the density is kept.
fn bake_once(scene: &Scene, opts: &BakeOptions, hooks: &Hooks) -> Result<BakeResult, SolverError> {
    let Some((parts, splits)) = crate::bake::parts::split_for_pages(scene, opts) else {
        return bake_scene(scene, opts, hooks);
    };
    let mut r = bake_scene(&parts, opts, hooks)?;
    for s in &splits {
        let line = format!(
            "instance {} ({:?}): its charts need about {:.0} texels where a page holds {:.0}: split into {} parts ({:?}#0..{}) to keep {:.3} texels/m",
            s.instance,
            s.name,
            s.texels,
            s.page_texels,
            s.parts,
            s.name,
            s.parts - 1,
            r.layout.texels_per_unit
        );
        r.plan.reasons.push(line.clone());
        r.warnings.push(line);
    }
    r.scene = Some(std::sync::Arc::new(parts));
    r.splits = splits;
    Ok(r)
}

fn bake_scene(scene: &Scene, opts: &BakeOptions, hooks: &Hooks) -> Result<BakeResult, SolverError> {
    let mut times = StageTimes::default();
    let mut warnings = material_warnings(scene);
    let t = Instant::now();
    let textures = opts.mode != Mode::Vertex;
    let p = hooks.progress;
    let triangles: u64 =
        scene.instances.iter().map(|i| (scene.meshes[i.mesh.0].indices.len() / 3) as u64).sum();
    let layout = if textures {
        stage(p, "unwrap", triangles, "triangles", || layout(scene, opts))?
    } else {
        // Vertex light maps need no charting: an empty layout.
        Unwrapped {
            pages: vec![],
            instances: vec![],
            texels_per_unit: 0.0,
            chart_count: 0,
            overlap_splits: 0,
            density_reduced: false,
            size_splits: 0,
            lowered_for: None,
        }
    };
    warnings.extend(layout_warnings(scene, opts, &layout));
    times.unwrap = t.elapsed().as_secs_f64();
    let estimate = memory_estimate(scene, &layout, opts);
    if let Some(limit) = opts.memory_limit {
        if estimate > limit {
            return Err(SolverError::MemoryLimit { estimate, limit });
        }
    }
    let t = Instant::now();
    let pages: Vec<(u32, u32)> = layout.pages.iter().map(|p| (p.x, p.y)).collect();
    let lay = if textures { instance_layouts(&layout) } else { vec![None; scene.instances.len()] };
    let mut bs = stage(p, "bvh", triangles, "triangles", || {
        BakeScene::new(scene, &lay, pages, opts.bvh_quality)
    })?;
    bs.lobe = opts.normal_lobe;
    if bs.tangent_fallbacks > 0 {
        warnings.push(format!("{} vertices of normal-mapped meshes had degenerate UVs: tangent frame from the normal alone", bs.tangent_fallbacks));
    }
    times.bvh = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let texels = stage(p, "texels", layout.pages.len() as u64, "pages", || rasterize(&bs));
    times.texels = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let sky = opts.effective_sky(scene);
    let plan = stage(p, "plan", 1, "steps", || derive(&bs, sky.as_ref(), opts.tolerance, 2048));
    times.plan = t.elapsed().as_secs_f64();
    if plan.bounce_cap_binds && opts.bounces.is_none() {
        warnings.push(format!(
            "bounce cap: {} bounces fall short of the tolerance {} (albedo {:.3}); see the plan",
            plan.bounces, opts.tolerance, plan.max_albedo
        ));
    }
    let bounces = opts.bounces.unwrap_or(plan.bounces);
    let samples = samples_per_texel(opts, &mut warnings);
    let (directional, why) = opts.directional_mode(scene);
    let mut plan = plan;
    plan.reasons.push(why);
    let directional = if textures { directional } else { Directional::None };
    let st = SolveSettings {
        samples,
        seed: opts.seed,
        solver: opts.solver,
        tolerance: opts.tolerance,
        sky,
        target_error: opts.target_error,
        page_shard: opts.page_shard,
        denoise: opts.denoiser(),
        keep_punctual: textures && opts.keeps_punctual(),
        directional,
    };
    let t = Instant::now();
    let (mut pages, mut rays, mut done) = if textures {
        solve(&bs, &plan, &texels, &st, bounces, hooks)?
    } else {
        (vec![], RayCounts::default(), bounces)
    };
    let vertex = if opts.mode != Mode::Texture {
        if opts.solver == Solver::Radiosity {
            warnings.push(
                "vertex light maps use the path solver (radiosity gathers from light-map textures)"
                    .into(),
            );
        }
        let (v, c) = crate::integrator::solve_vertices(&bs, &plan, &st, bounces, hooks)?;
        rays = rays.add(c);
        if !textures {
            done = bounces;
        }
        Some(v)
    } else {
        None
    };
    times.solve = t.elapsed().as_secs_f64();
    let bad = rays.non_finite;
    if bad.total() > 0 {
        warnings.push(format!(
            "{} samples were infinite or NaN and were left out (punctual {}, emissive {}, sky {}, gather {}): a light's intensity or a distance exceeds single precision there",
            bad.total(), bad.punctual, bad.emissive, bad.sky, bad.gather
        ));
    }
    let denoise = filter_pages(&bs, &texels, &mut pages, opts, textures, p, &mut times)?;
    let t = Instant::now();
    let (seams, shard_seams) = if opts.stitch_seams && textures {
        stitch_stage(&bs, &mut pages, opts, p, &mut warnings)?
    } else {
        (None, None)
    };
    times.stitch = t.elapsed().as_secs_f64();
    let mut result = BakeResult {
        layout,
        pages,
        plan,
        rays,
        bounces: done,
        samples,
        times,
        warnings,
        vertex,
        dedup: None,
        denoise,
        seams,
        shard_seams,
        scene: None,
        splits: Vec::new(),
    };
    if let (Some(tol), true) = (opts.dedup_tolerance, textures) {
        palette_stage(scene, opts, &mut bs, &mut result, tol, p)?;
    }
    Ok(result)
}

/// Warnings about the scene's materials: albedos of 1 and above, clamped to conserve energy.
fn material_warnings(scene: &Scene) -> Vec<String> {
    let mut warnings = Vec::new();
    let used: std::collections::HashSet<usize> =
        scene.instances.iter().map(|i| scene.meshes[i.mesh.0].material.0).collect();
    for (mi, m) in scene.materials.iter().enumerate() {
        if used.contains(&mi) && m.base_color_factor.truncate().max_element() >= 1.0 {
            warnings.push(format!(
                "material {}: albedo {} clamped below 1 to conserve energy",
                m.name,
                m.base_color_factor.truncate()
            ));
        }
    }
    warnings
}

/// Warnings about the layout: a density lowered so that a chart fits a page (naming the
/// instance), charts split to keep the density.
fn layout_warnings(scene: &Scene, opts: &BakeOptions, layout: &Unwrapped) -> Vec<String> {
    let mut warnings = Vec::new();
    if layout.density_reduced {
        let at = layout.lowered_for.map_or(String::new(), |(i, size)| {
            let name = scene.instances.get(i).map_or("?", |n| n.name.as_str());
            format!(
                ": instance {i} ({name:?}) needed {size:.0} texels on a side where a page holds {}",
                opts.max_atlas
            )
        });
        warnings.push(format!(
            "texel density lowered to {:.3} texels/m so the largest chart fits a page{at}",
            layout.texels_per_unit
        ));
    }
    if layout.size_splits > 0 {
        warnings.push(format!(
            "charts larger than a page were split into {} more pieces to keep {:.3} texels/m",
            layout.size_splits, layout.texels_per_unit
        ));
    }
    warnings
}

/// Samples per texel: `--samples`, else the preset (under a target error the cap, 16x the
/// preset and at least 1024), raised to [`MIN_SAMPLES`] with a warning.
fn samples_per_texel(opts: &BakeOptions, warnings: &mut Vec<String>) -> u32 {
    // Under a target error the cap defaults to 16x the preset (at least 1024).
    let samples = match (opts.samples, opts.target_error) {
        (Some(n), _) => n,
        (None, Some(_)) => (opts.quality.samples() * 16).max(1024),
        (None, None) => opts.quality.samples(),
    };
    // A texel's noise estimate needs two samples (a variance, and the denoiser's half-buffers
    // one each): with one, every predicted error would read 0 and the denoiser could not tell
    // noise from light, so it would leave the map raw while the report called it clean.
    if samples < MIN_SAMPLES {
        warnings.push(format!("{samples} sample(s) per texel raised to {MIN_SAMPLES}: a texel's noise estimate (the predicted error, and the denoiser's half-buffers) needs two"));
    }
    samples.max(MIN_SAMPLES)
}

/// Dilates every page by its padding (at least one ring), the directional planes with it.
fn dilate_pages(pages: &mut [PageResult], padding: u32) {
    for p in pages.iter_mut() {
        let rings = padding.max(1);
        if let Some(d) = &p.directional {
            let planes = d
                .planes
                .iter()
                .map(|v| crate::lightmap::dilate::dilated_values(p, v, rings))
                .collect();
            p.directional.as_mut().unwrap().planes = planes;
        }
        p.value = crate::lightmap::dilate::dilated(p, rings);
    }
}

/// The palette (`--dedup-tolerance`), then the seams it changed stitched again.
fn palette_stage(
    scene: &Scene,
    opts: &BakeOptions,
    bs: &mut BakeScene,
    result: &mut BakeResult,
    tol: f32,
    p: &dyn crate::progress::Progress,
) -> Result<(), SolverError> {
    if opts.page_shard.is_some() {
        return Err(SolverError::Unsupported(
            "deduplication needs every page: it cannot run on a page shard".into(),
        ));
    }
    let t = Instant::now();
    let mut stats = stage(p, "dedup", scene.instances.len() as u64, "instances", || {
        crate::palette::dedup(
            scene,
            &mut result.layout,
            &mut result.pages,
            &unwrap_options(opts),
            tol,
        )
    })?;
    result.times.dedup = t.elapsed().as_secs_f64();
    // The re-stitch's per-texel inputs leave the stats here, used or not.
    let (weights, changed) =
        (std::mem::take(&mut stats.texel_weights), std::mem::take(&mut stats.texel_changed));
    if opts.stitch_seams {
        // Copies, cells and reduced charts meet their neighbours within the tolerance, not
        // exactly: the seams they touch are stitched again on the repacked pages (every
        // chart that reads a shared texel takes part in its solve), a texel held to its
        // value by how much surface reads it, so a coarse or shared texel stays and the
        // fine side meets it.
        let t = Instant::now();
        bs.set_light_map_layout(
            &instance_layouts(&result.layout),
            result.layout.pages.iter().map(|p| (p.x, p.y)).collect(),
        );
        let o = crate::lightmap::seams::SeamOptions::default();
        let found = crate::lightmap::seams::find_seams(bs, &o);
        let mut st = stage(p, "seams (palette)", result.pages.len() as u64, "pages", || {
            crate::lightmap::seams::stitch_weighted(
                &mut result.pages,
                &found,
                &o,
                Some(&weights),
                Some(&changed),
            )
        })?;
        st.cross_page_edges = found.iter().filter(|e| e.crosses_pages()).count();
        stats.seams = Some(st);
        result.times.stitch += t.elapsed().as_secs_f64();
    }
    result.dedup = Some(stats);
    Ok(())
}

/// Seam stitching after dilation; a page shard stitches its own pages' seams and keeps the
/// edges that cross pages for `lightbake merge`.
fn stitch_stage(
    bs: &BakeScene,
    pages: &mut [PageResult],
    opts: &BakeOptions,
    p: &dyn crate::progress::Progress,
    warnings: &mut Vec<String>,
) -> Result<
    (Option<crate::lightmap::seams::SeamStats>, Option<Vec<crate::lightmap::seams::SeamEdge>>),
    SolverError,
> {
    let mut shard_seams = None;
    let o = crate::lightmap::seams::SeamOptions::default();
    let st = stage(p, "seams", pages.len() as u64, "pages", || {
        let found = crate::lightmap::seams::find_seams(bs, &o);
        // A page shard has only its own pages: the seams that cross pages are stitched by
        // `lightbake merge`, from the edges the shard writes beside its pages.
        let across = opts.page_shard.is_none();
        let st = crate::lightmap::seams::stitch(pages, &found, &o, across)?;
        if !across && found.iter().any(|e| e.crosses_pages()) {
            shard_seams = Some(found);
        }
        Ok::<_, SolverError>(st)
    })?;
    if st.cross_page_edges > 0 && opts.page_shard.is_some() {
        warnings.push(format!("{} of {} seam edges cross light-map pages: `lightbake merge` stitches them (seams.json)", st.cross_page_edges, st.edges));
    }
    Ok((Some(st), shard_seams))
}

/// Denoising (the built-in filter before dilation, OIDN after it), the punctual part and the
/// planes' half-buffers dropped, and dilation: the pages as the seams and the palette see them.
fn filter_pages(
    bs: &BakeScene,
    texels: &[crate::lightmap::raster::PageTexels],
    pages: &mut [PageResult],
    opts: &BakeOptions,
    textures: bool,
    p: &dyn crate::progress::Progress,
    times: &mut StageTimes,
) -> Result<Option<Vec<crate::denoise::DenoiseStats>>, SolverError> {
    let t = Instant::now();
    let denoise = match (opts.denoiser(), textures) {
        (Some(o), true) => Some(stage(p, "denoise", pages.len() as u64, "pages", || {
            crate::denoise::denoise_pages(bs, texels, pages, &o)
        })),
        _ => None,
    };
    times.denoise = t.elapsed().as_secs_f64();
    // The punctual part is the denoiser's alone: later stages see the page's value only (OIDN,
    // which runs after dilation, drops it itself).
    if opts.denoise != DenoiseMode::Oidn {
        for p in pages.iter_mut() {
            p.punctual = None;
        }
    }
    // So are the planes' half-buffers (the built-in denoiser empties them as it reads them).
    for p in pages.iter_mut() {
        if let Some(d) = p.directional.as_mut() {
            d.half_difference = Vec::new();
        }
    }
    let t = Instant::now();
    stage(p, "dilate", pages.len() as u64, "pages", || dilate_pages(pages, opts.padding));
    times.dilate = t.elapsed().as_secs_f64();
    // OIDN reads every texel of a page, so it runs on the dilated page.
    Ok(match (opts.denoise, textures) {
        (DenoiseMode::Oidn, true) => {
            let t = Instant::now();
            let d = stage(p, "denoise (oidn)", pages.len() as u64, "pages", || {
                crate::denoise::oidn_pages(pages, opts.padding.max(1))
            })?;
            times.denoise = t.elapsed().as_secs_f64();
            Some(d)
        }
        _ => denoise,
    })
}

/// A cancel flag that is never set, for callers that cannot be interrupted.
pub fn no_cancel() -> &'static AtomicBool {
    static NEVER: AtomicBool = AtomicBool::new(false);
    &NEVER
}

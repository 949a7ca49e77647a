//! A whole bake: light-map UVs, BVH, texels, the effect plan, the solve, dilation, and the
//! output files (`baked.gltf`, `lightmaps/*.exr`, PNG previews, `report.json`).

mod options;
pub mod parts;
mod steps;
pub mod write;

pub use options::*;
use steps::*;

use crate::integrator::plan::{derive, EffectPlan};
use crate::integrator::{solve, Hooks, RayCounts, SolveSettings, Solver};
use crate::lightmap::directional::Directional;
use crate::lightmap::page::PageResult;
use crate::lightmap::raster::rasterize;
use crate::progress::stage;
use crate::trace::surface::{BakeScene, InstanceLayout};
use crate::SolverError;
use glam::{Vec2, Vec3};
use lightbake_geometry::unwrap::{
    unwrap, Density, InstanceInput, MeshInput, UnwrapOptions, Unwrapped,
};
use lightbake_scene::Scene;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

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

/// A cancel flag that is never set, for callers that cannot be interrupted.
pub fn no_cancel() -> &'static AtomicBool {
    static NEVER: AtomicBool = AtomicBool::new(false);
    &NEVER
}

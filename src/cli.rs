//! The command line (clap): every subcommand and its options, with their units and defaults.
//! `main.rs` runs them.

use crate::choices::*;
use clap::{Parser, Subcommand};
use glam::Vec3;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "lightbake",
    version,
    about = "Offline light-map baker: glTF in, per-texel global illumination out"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

// One command is parsed per run: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
pub(crate) enum Command {
    /// Summarise a scene: meshes, instances, triangles, materials, lights, cameras, bounds, warnings.
    Info(InfoArgs),
    /// Print the effect plan: what the scene calls for and why.
    Plan(PlanArgs),
    /// Bake light maps of one or more scenes (or a manifest).
    Bake(BakeArgs),
    /// Render a baked glTF from its camera: base colour x light map + emission.
    Render(RenderArgs),
    /// Preview a baked glTF on the GPU (wgpu): a window with an orbit camera, or with
    /// `--screenshot` an image rendered without one.
    Preview(PreviewArgs),
    /// Write light-map UVs (TEXCOORD_1) into a copy of a scene.
    Unwrap(UnwrapArgs),
    /// Export a Mitsuba 3 scene (scene.xml + PLY meshes) of a glTF scene for reference renders.
    ExportMitsuba(ExportMitsubaArgs),
    /// Compare a linear EXR against a reference EXR: relative L1 (also after 4x4 downsampling),
    /// relative MSE, mean-energy ratio.
    Compare(CompareArgs),
    /// Assemble the page shards of one scene (`bake --page-shard I/N`) into one bake.
    Merge(MergeArgs),
    /// Convert a height (bump) map PNG into a tangent-space normal map PNG.
    Normalmap(NormalmapArgs),
}

pub(crate) fn parse_rgb(s: &str) -> std::result::Result<Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|x| x.trim().parse::<f32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| e.to_string())?;
    match v.as_slice() {
        [x] if x.is_finite() && *x >= 0.0 => Ok(Vec3::splat(*x)),
        [r, g, b] if [r, g, b].iter().all(|c| c.is_finite() && **c >= 0.0) => {
            Ok(Vec3::new(*r, *g, *b))
        }
        _ => Err(format!("expected r,g,b (three finite non-negative numbers), got {s:?}")),
    }
}

/// The arguments of `lightbake info`.
#[derive(clap::Args)]
pub(crate) struct InfoArgs {
    /// A .gltf or .glb file.
    pub(crate) scene: PathBuf,
}

/// The arguments of `lightbake plan`.
#[derive(clap::Args)]
pub(crate) struct PlanArgs {
    /// A .gltf or .glb file.
    pub(crate) scene: PathBuf,
    /// Constant sky radiance r,g,b (overrides the scene's).
    #[arg(long, value_parser = parse_rgb)]
    pub(crate) sky: Option<Vec3>,
}

/// The arguments of `lightbake bake`.
#[derive(clap::Args)]
pub(crate) struct BakeArgs {
    /// .gltf or .glb files. With one scene, --out is its output folder; with several, each
    /// goes to --out/<file stem>.
    pub(crate) scenes: Vec<PathBuf>,
    /// A TOML manifest: `[defaults]` settings and `[[scene]]` entries (`path`, optional
    /// `out`, and any setting), overriding the command line field by field.
    #[arg(long)]
    pub(crate) manifest: Option<PathBuf>,
    /// Output folder (baked.gltf, lightmaps/, report.json).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Sample-count preset: draft 16, medium 64 (default), high 256, reference 1024 samples per texel.
    #[arg(long, value_enum)]
    pub(crate) quality: Option<QualityChoice>,
    /// Samples per texel (overrides --quality; at least 2, fewer are raised to 2 with a
    /// warning: a noise estimate needs two); with --target-error, the cap.
    #[arg(long)]
    pub(crate) samples: Option<u32>,
    /// Target error E (e.g. 0.02): the relative L1 error of each light-map page, as
    /// report.json predicts it. A 16-sample pilot, then samples per texel where the noise is
    /// (proportional to its noise to the 2/3); the cap is --samples, else 16x the preset
    /// (>= 1024). Where the light maps cannot resolve the lighting (their resolution error is
    /// over 1.25 E), the density is raised and the scene baked again (see --fixed-density).
    #[arg(long)]
    pub(crate) target_error: Option<f32>,
    /// With --target-error, keep the texel density as asked.
    #[arg(long)]
    pub(crate) fixed_density: bool,
    /// Texel density, texels per metre (default: derived from --texel-budget).
    #[arg(long, conflicts_with = "texel_budget")]
    pub(crate) texels_per_unit: Option<f32>,
    /// Texels for the whole scene (default 262144); the density follows from the surface area.
    #[arg(long)]
    pub(crate) texel_budget: Option<u64>,
    /// Largest atlas page, texels (default 1024).
    #[arg(long)]
    pub(crate) max_atlas: Option<u32>,
    /// Padding between charts, texels (default 2).
    #[arg(long)]
    pub(crate) padding: Option<u32>,
    /// Diffuse bounces: a number, or `auto` (default) to follow the effect plan.
    #[arg(long)]
    pub(crate) bounces: Option<String>,
    /// Global-illumination solver (default path).
    #[arg(long, value_enum)]
    pub(crate) solver: Option<SolverChoice>,
    /// Seed of every random stream (default 0).
    #[arg(long)]
    pub(crate) seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Constant sky radiance r,g,b (overrides the scene's).
    #[arg(long, value_parser = parse_rgb)]
    pub(crate) sky: Option<Vec3>,
    /// Equirectangular sky map (linear EXR; top row up, centre looking down -Z).
    #[arg(long)]
    pub(crate) sky_map: Option<PathBuf>,
    /// texture (light maps on TEXCOORD_1, default), vertex (COLOR_0, no charting) or both.
    #[arg(long, value_enum)]
    pub(crate) mode: Option<ModeChoice>,
    /// Palette: a chart reads a congruent chart's texels (any mesh or instance, mirrored
    /// included, same page) where their light matches within this relative error (e.g.
    /// 0.05, noise allowed); uniform charts share constant cells; pages are repacked.
    #[arg(long)]
    pub(crate) dedup_tolerance: Option<f32>,
    /// Denoise texture light maps: auto (default: on at every --quality), on, off, or oidn.
    /// on: an edge-avoiding, variance-guided filter over the surface; report.json's
    /// predicted error then describes the denoised maps, and --target-error aims at it.
    /// oidn: Open Image Denoise's RTLightmap (a build with `--features oidn`).
    #[arg(long, value_enum)]
    pub(crate) denoise: Option<DenoiseChoice>,
    /// Seam stitching after dilation: stitch (default) solves the texels along every smooth
    /// seam so that both sides read the same light; off leaves them.
    #[arg(long, value_enum)]
    pub(crate) seams: Option<SeamsChoice>,
    /// How a normal-mapped (or smooth-shaded) surface's cosine lobe meets the geometric
    /// surface: fold (default) mirrors the part that points into the surface back above
    /// it, so energy is conserved (a furnace stays a furnace); clip drops it, as Mitsuba 3
    /// and most offline renderers do, to match their renders.
    #[arg(long, value_enum)]
    pub(crate) normal_lobe: Option<NormalLobeChoice>,
    /// The 8-bit MOZ_lightmap pages: srgb (default: value / intensity, sRGB, what every
    /// engine reads) or rgbm (RGBA, value = rgb x a x intensity, flagged in
    /// MOZ_lightmap.extras.lightbake_encoding: precise in the shadows, for loaders that
    /// decode it, as examples/three does).
    #[arg(long, value_enum)]
    pub(crate) png_encoding: Option<PngEncodingChoice>,
    /// Directional light maps, so normal maps still change the baked light at run time:
    /// auto (default: sh when a material has a normal map, else none), none, sh (L1
    /// spherical harmonics, RGB: lightmaps/pageN.sh0..sh3.exr) or dominant (dominant
    /// direction x directionality: pageN.dominant.exr). Texture light maps, path solver.
    #[arg(long, value_enum)]
    pub(crate) directional: Option<DirectionalChoice>,
    /// Rebake scenes whose inputs are unchanged since their last successful bake.
    #[arg(long)]
    pub(crate) force: bool,
    /// Bake only share I of N of the scenes (sorted by path); `auto/N` takes I from
    /// JOB_COMPLETION_INDEX (Kubernetes Indexed Job) or SLURM_ARRAY_TASK_ID.
    #[arg(long)]
    pub(crate) shard: Option<String>,
    /// Bake only every N-th atlas page from I of a single scene (path solver), for one huge
    /// scene over a job array; `auto/N` as for --shard. `lightbake merge` assembles them.
    #[arg(long)]
    pub(crate) page_shard: Option<String>,
    /// Stop before baking a scene whose estimated memory exceeds this (e.g. 8G; default:
    /// half of the physical memory).
    #[arg(long)]
    pub(crate) memory_limit: Option<String>,
    /// No progress bars.
    #[arg(long)]
    pub(crate) quiet: bool,
}

/// The arguments of `lightbake render`.
#[derive(clap::Args)]
pub(crate) struct RenderArgs {
    /// baked.gltf from `lightbake bake`.
    pub(crate) baked: PathBuf,
    /// Output .exr (linear radiance) or .png (sRGB).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Camera index.
    #[arg(long, default_value_t = 0)]
    pub(crate) camera: usize,
    /// Width, pixels.
    #[arg(long, default_value_t = 256)]
    pub(crate) width: u32,
    /// Height, pixels.
    #[arg(long, default_value_t = 256)]
    pub(crate) height: u32,
    /// Samples per pixel.
    #[arg(long, default_value_t = 16)]
    pub(crate) spp: u32,
    /// Sky radiance seen by escaping rays (overrides the scene's).
    #[arg(long, value_parser = parse_rgb)]
    pub(crate) sky: Option<Vec3>,
    /// Equirectangular sky map seen by escaping rays.
    #[arg(long)]
    pub(crate) sky_map: Option<PathBuf>,
    /// Clamp every sample to [0, 1] before averaging a pixel's samples: what a display-range
    /// rasteriser's point sample gives on average, to compare with an engine's screenshot
    /// (without it a pixel is the mean of its samples' HDR radiance).
    #[arg(long)]
    pub(crate) clamp_samples: bool,
    /// Which light-map pages to read: exr (default, the linear HDR pages) or png (the
    /// 8-bit sRGB `MOZ_lightmap` pages times their intensity, what engines load).
    #[arg(long, default_value = "exr")]
    pub(crate) lightmaps: String,
    /// Print the predicted error of this image against the converged truth (from the
    /// texels' variance, detail and residual in `lightmaps/pageN.error.exr`, channels R, G,
    /// B) as one JSON line: relative L1 and relative RMS (`compare`'s truth measure), at
    /// full resolution and after 4x4 downsampling.
    #[arg(long)]
    pub(crate) predict_error: bool,
    /// The error map to use instead of `pageN.error.exr` (a bake with one page).
    #[arg(long)]
    pub(crate) error_map: Option<PathBuf>,
}

/// The arguments of `lightbake preview`.
#[derive(clap::Args)]
pub(crate) struct PreviewArgs {
    /// baked.gltf from `lightbake bake`.
    pub(crate) baked: PathBuf,
    /// Render offscreen to this .png (tone-mapped sRGB, as `render` writes) or .exr
    /// (linear radiance) instead of opening a window.
    #[arg(long)]
    pub(crate) screenshot: Option<PathBuf>,
    /// Width, pixels.
    #[arg(long, default_value_t = 256)]
    pub(crate) width: u32,
    /// Height, pixels.
    #[arg(long, default_value_t = 256)]
    pub(crate) height: u32,
    /// Camera index (the window starts there).
    #[arg(long, default_value_t = 0)]
    pub(crate) camera: usize,
    /// View: composite, lightmap, basecolor, grid (texels and chart borders), invalid, direction
    /// (the directional light map's dominant direction as colour).
    #[arg(long, default_value = "composite")]
    pub(crate) view: String,
    /// Exposure in stops (the image is multiplied by 2^EV before the tone curve).
    #[arg(long, default_value_t = 0.0)]
    pub(crate) exposure: f32,
    /// Reinhard tone map instead of a clip.
    #[arg(long)]
    pub(crate) reinhard: bool,
    /// Supersampling per axis for screenshots (4 = 16 samples per pixel).
    #[arg(long, default_value_t = 4)]
    pub(crate) supersample: u32,
    /// Close the window after this many frames (smoke tests).
    #[arg(long)]
    pub(crate) frames: Option<u32>,
}

/// The arguments of `lightbake unwrap`.
#[derive(clap::Args)]
pub(crate) struct UnwrapArgs {
    /// A .gltf or .glb file.
    pub(crate) scene: PathBuf,
    /// Output .glb or .gltf.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Texel density, texels per metre.
    #[arg(long, conflicts_with = "resolution")]
    pub(crate) texels_per_unit: Option<f32>,
    /// One N x N atlas page at the highest density whose charts fit it (xatlas's `resolution`).
    #[arg(long)]
    pub(crate) resolution: Option<u32>,
    /// Padding between charts, texels.
    #[arg(long, default_value_t = 2)]
    pub(crate) padding: u32,
    /// Largest atlas page, texels.
    #[arg(long, default_value_t = 1024)]
    pub(crate) max_atlas: u32,
}

/// The arguments of `lightbake export-mitsuba`.
#[derive(clap::Args)]
pub(crate) struct ExportMitsubaArgs {
    /// A .gltf or .glb file.
    pub(crate) scene: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Constant sky radiance r,g,b (overrides the scene's).
    #[arg(long, value_parser = parse_rgb)]
    pub(crate) sky: Option<Vec3>,
    /// Image width, pixels.
    #[arg(long, default_value_t = 128)]
    pub(crate) width: u32,
    /// Image height, pixels.
    #[arg(long, default_value_t = 128)]
    pub(crate) height: u32,
    /// Samples per pixel.
    #[arg(long, default_value_t = 256)]
    pub(crate) spp: u32,
    /// Path depth (-1 unlimited; 2 = direct light only, to compare with `bake --bounces 0`).
    #[arg(long, default_value_t = -1, allow_hyphen_values = true)]
    pub(crate) max_depth: i32,
    /// Camera index.
    #[arg(long, default_value_t = 0)]
    pub(crate) camera: usize,
}

/// The arguments of `lightbake compare`.
#[derive(clap::Args)]
pub(crate) struct CompareArgs {
    /// Test image (.exr).
    pub(crate) test: PathBuf,
    /// Reference image (.exr).
    pub(crate) reference: PathBuf,
    /// Write a false-colour difference image (.png).
    #[arg(long)]
    pub(crate) diff: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

/// The arguments of `lightbake merge`.
#[derive(clap::Args)]
pub(crate) struct MergeArgs {
    /// The shards' output folders.
    pub(crate) shards: Vec<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub(crate) out: PathBuf,
}

/// The arguments of `lightbake normalmap`.
#[derive(clap::Args)]
pub(crate) struct NormalmapArgs {
    /// 8- or 16-bit grey PNG.
    pub(crate) height: PathBuf,
    /// Output PNG.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Height of a full 0..1 step, in texels.
    #[arg(long, default_value_t = 1.0)]
    pub(crate) strength: f32,
    /// forward (the lecture's), central or sobel.
    #[arg(long, default_value = "forward")]
    pub(crate) derivative: String,
    /// Clamp at the borders instead of wrapping.
    #[arg(long)]
    pub(crate) clamp: bool,
}

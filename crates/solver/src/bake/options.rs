//! What a bake is asked to do: the options, every field with its default and unit, and the
//! named choices they hold.

use crate::integrator::Solver;
use crate::lightmap::directional::Directional;
use crate::trace::bvh::BvhQuality;
use glam::Vec3;
use lightbake_geometry::unwrap::Density;
use lightbake_scene::Scene;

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

//! A bake's results as the user receives them: the texel statistics, the predicted error and
//! `BakeResult::write`, which writes the light-map files, `report.json` and the baked glTF
//! (every file atomically, the glTF last).

use crate::bake::{BakeOptions, BakeResult, Mode, PngEncoding};
use crate::lightmap::directional::Directional;
use crate::lightmap::files::{write_exr, write_mask_png, write_png, ToneMap};
use crate::lightmap::page::PageResult;
use crate::SolverError;
use glam::Vec3;
use lightbake_scene::{BakedOutput, InstanceLightmap, LightmapPage, Scene};
use serde_json::json;
use std::path::Path;

impl BakeResult {
    /// Total texels with samples, and the fraction of them that were invalid.
    pub fn texel_stats(&self) -> (usize, f64) {
        let covered: usize =
            self.pages.iter().map(|p| p.covered.iter().filter(|c| **c).count()).sum();
        let invalid: usize =
            self.pages.iter().map(|p| p.invalid.iter().filter(|c| **c).count()).sum();
        (covered, if covered > 0 { invalid as f64 / covered as f64 } else { 0.0 })
    }

    /// Bytes of the baked lighting: light-map texels (RGB f32, the EXR payload before
    /// compression) and vertex colours (RGBA f32 in COLOR_0).
    pub fn memory(&self) -> serde_json::Value {
        let texel_bytes: u64 =
            self.pages.iter().map(|p| p.width as u64 * p.height as u64 * 12).sum();
        let vertex_bytes: u64 =
            self.vertex.as_ref().map_or(0, |v| v.iter().map(|x| x.len() as u64 * 16).sum());
        json!({"texture_bytes": texel_bytes, "vertex_bytes": vertex_bytes})
    }

    /// Under a target error: per page the predicted error against the target, how many texels
    /// got the samples the allocation asked for (the others stopped at the cap), and mean
    /// samples per texel.
    pub fn adaptive_stats(&self, opts: &BakeOptions) -> serde_json::Value {
        let Some(target) = opts.target_error else { return serde_json::Value::Null };
        let pages: Vec<serde_json::Value> = self
            .pages
            .iter()
            .zip(self.page_noise())
            .map(|(p, noise)| {
                let (mut reached, mut n, mut total) = (0usize, 0usize, 0u64);
                for i in 0..p.value.len() {
                    if p.covered[i] && !p.invalid[i] {
                        n += 1;
                        total += p.samples[i] as u64;
                        if p.samples[i] < self.samples {
                            reached += 1;
                        }
                    }
                }
                json!({"predicted_error": noise, "met_target": noise <= target as f64, "texels": n, "reached_target": reached, "at_sample_cap": n - reached, "mean_samples": total as f64 / n.max(1) as f64})
            })
            .collect();
        json!({"target_error": target, "sample_cap": self.samples, "resolution_error": self.resolution_error(), "texels_per_unit": self.layout.texels_per_unit, "pages": pages})
    }

    /// Per page, the predicted relative L1 error of its texels from their own noise
    /// ([`PageResult::noise`]; after denoising, the residual noise the denoiser estimates).
    pub fn page_noise(&self) -> Vec<f64> {
        self.pages.iter().map(PageResult::noise).collect()
    }

    /// The light maps' resolution error over all pages: `sqrt(2/pi) sum sqrt(detail_i) /
    /// sum mu_i` over valid texels, the relative L1 by which the light maps, read back
    /// bilinearly, miss the lighting at their own sample points (see
    /// [`crate::lightmap::page::PageResult::detail`]).
    pub fn resolution_error(&self) -> f64 {
        let (s, m) = self
            .pages
            .iter()
            .map(|p| p.sums(|i| p.detail.get(i).copied().unwrap_or(0.0)))
            .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        if m > 0.0 {
            (2.0 / std::f64::consts::PI).sqrt() * s / m
        } else {
            0.0
        }
    }

    /// A page shard's seams that cross pages (`seams.json`), for `lightbake merge`; a folder
    /// that held another bake loses any stale list.
    fn write_shard_seams(&self, dir: &Path) -> Result<(), SolverError> {
        // A page shard's seams that cross pages, for `lightbake merge`; a folder that held
        // another bake loses any stale list.
        let seams_path = dir.join("seams.json");
        match &self.shard_seams {
            Some(edges) => {
                let out = |e: String| SolverError::Output { path: seams_path.clone(), message: e };
                let text = serde_json::to_string(edges).map_err(|e| out(e.to_string()))?;
                lightbake_scene::write_atomic(&seams_path, text.as_bytes())
                    .map_err(|e| out(e.to_string()))?;
            }
            None => {
                let _ = std::fs::remove_file(&seams_path);
            }
        }
        Ok(())
    }

    /// `report.json`: settings, stage times, rays, texels, the predicted error, the denoiser's,
    /// seams' and palette's statistics, the plan and the warnings.
    fn report(
        &self,
        scene: &Scene,
        opts: &BakeOptions,
        owned: Vec<serde_json::Value>,
        extra_report: serde_json::Value,
    ) -> serde_json::Value {
        let (covered, invalid) = self.texel_stats();
        let predicted = self.predicted_error();
        let exponent = self.resolution_exponent();
        json!({
            "lightbake_version": env!("CARGO_PKG_VERSION"),
            "settings": {
                "quality": opts.quality,
                "samples_per_texel": self.samples,
                "solver": opts.solver,
                "bounces": self.bounces,
                "seed": opts.seed,
                "texels_per_unit": self.layout.texels_per_unit,
                "max_atlas": opts.max_atlas,
                "padding": opts.padding,
                "tolerance": opts.tolerance,
                "mode": opts.mode,
                "denoise": opts.denoise,
                "stitch_seams": opts.stitch_seams,
                "normal_lobe": opts.normal_lobe,
                "png_encoding": opts.png_encoding,
                "directional": if opts.mode == Mode::Vertex { Directional::None } else { opts.directional_mode(scene).0 },
            },
            "stage_seconds": self.times,
            "rays": self.rays,
            "rays_total": self.rays.total(),
            "non_finite_samples": self.rays.non_finite,
            "texels": {
                "covered": covered,
                "invalid_fraction": invalid,
                "pages": self.pages.iter().map(|p| json!({"width": p.width, "height": p.height})).collect::<Vec<_>>(),
            },
            "page_noise_rel_l1": self.page_noise(),
            "predicted_error": {
                "bake": predicted.1,
                "pages": predicted.0,
                "advice_texels_per_unit": predicted.1.density_advice(self.layout.texels_per_unit, exponent.exponent),
                // How the resolution part falls per doubling of the density (`2^-exponent`),
                // and whether the probe measured it (else the linear assumption).
                "resolution_exponent": exponent,
                // The sub-texel probe per page (texels, samples, and the relative resolution
                // error over the probed texels by the strata and by the probe).
                "probe": self.pages.iter().map(|p| p.probe).collect::<Vec<_>>(),
                "probe_samples": self.pages.iter().filter_map(|p| p.probe.map(|q| q.samples)).sum::<u64>(),
                "bake_samples": self.pages.iter().map(|p| p.samples.iter().map(|s| *s as u64).sum::<u64>()).sum::<u64>(),
            },
            "denoise": self.denoise,
            "seams": self.seams,
            "memory": self.memory(),
            "dedup": self.dedup,
            // Instances split into parts to keep the density (each part its own node).
            "instance_splits": self.splits,
            "page_shard": opts.page_shard.map(|(i, n)| json!({"index": i, "count": n, "pages": owned})),
            "adaptive": self.adaptive_stats(opts),
            "plan": self.plan,
            "charts": self.layout.chart_count,
            "warnings": self.warnings,
            "extra": extra_report,
        })
    }

    /// Writes `dir/baked.gltf` (+ `.bin`), `dir/lightmaps/page<N>.exr`, `.png` and
    /// `.mask.png` (texel validity, see [`crate::lightmap::files::MASK_VALID`]), and
    /// `dir/report.json`. Every file is written under a temporary name and renamed; the glTF,
    /// which references the rest, last.
    pub fn write(
        &self,
        scene: &Scene,
        opts: &BakeOptions,
        dir: &Path,
        extra_report: serde_json::Value,
    ) -> Result<(), SolverError> {
        // The scene the bake ran on (instances split for pages, when any were).
        let scene = self.scene.as_deref().unwrap_or(scene);
        let mut pages = Vec::new();
        let mut owned = Vec::new();
        for (i, p) in self.pages.iter().enumerate() {
            let exr = format!("lightmaps/page{i}.exr");
            let png = format!("lightmaps/page{i}.png");
            let rgbm = opts.png_encoding == PngEncoding::Rgbm;
            let scale = png_scale(&p.value, rgbm);
            let mine = opts.page_shard.is_none_or(|(s, n)| i % n == s);
            if mine {
                write_page_value(dir, i, p.width, p.height, &p.value, rgbm)?;
                write_page_extras(dir, i, p)?;
                owned.push(json!({"page": i, "png_intensity": scale}));
            }
            let directional = p.directional.as_ref().map(|d| {
                let mode = serde_json::to_value(d.mode)
                    .ok()
                    .and_then(|v| v.as_str().map(str::to_string))
                    .unwrap_or_default();
                (
                    mode,
                    d.mode
                        .file_suffixes()
                        .iter()
                        .map(|s| format!("lightmaps/page{i}.{s}.exr"))
                        .collect(),
                )
            });
            pages.push(LightmapPage {
                exr_uri: exr,
                png_uri: png,
                png_intensity: scale,
                png_rgbm: rgbm,
                width: p.width,
                height: p.height,
                directional,
            });
        }
        self.write_shard_seams(dir)?;
        let instances = self
            .layout
            .instances
            .iter()
            .map(|iu| {
                Some(InstanceLightmap {
                    page: iu.page,
                    vertex_xref: iu.vertex_xref.clone(),
                    indices: iu.indices.clone(),
                    uv1: iu.uv.clone(),
                })
            })
            .collect();
        let vertex_colors =
            self.vertex.clone().map(|v| v.into_iter().map(Some).collect()).unwrap_or_default();
        let baked = BakedOutput { pages, instances, vertex_colors, asset_extras: None };
        let report = self.report(scene, opts, owned, extra_report);
        let text = serde_json::to_string_pretty(&report).map_err(|e| SolverError::Output {
            path: dir.join("report.json"),
            message: e.to_string(),
        })?;
        lightbake_scene::write_atomic(&dir.join("report.json"), text.as_bytes())?;
        // The glTF records the sky this bake used (the command line's, if it overrode the
        // scene's), so `render` and `preview` show the same sky through windows and behind
        // open scenes without being told again. A sky map is written beside the light maps.
        let mut out_scene;
        let scene = match (&opts.sky_map, opts.sky) {
            (None, None) => scene,
            (map, constant) => {
                out_scene = scene.clone();
                if let Some(c) = constant {
                    out_scene.sky = Some(c);
                    out_scene.sky_map = None;
                }
                if let Some(m) = map {
                    write_exr(&dir.join("sky.exr"), m.width, m.height, &m.texels)?;
                    out_scene.sky_map = Some("sky.exr".into());
                }
                &out_scene
            }
        };
        lightbake_scene::write_gltf(scene, Some(&baked), &dir.join("baked.gltf"))?;
        Ok(())
    }
}

/// A page's files beside its value: `pageN.error.exr` (what `render --predict-error` reads),
/// `pageN.mask.png` (texel validity) and the directional planes.
fn write_page_extras(dir: &Path, i: usize, p: &PageResult) -> Result<(), SolverError> {
    // The error travels with the bake: per texel its variance (R) and detail (G),
    // luminance of irradiance / pi squared, and the residual half-difference (B,
    // luminance of irradiance / pi, signed: how the errors of a denoised map's
    // neighbours are correlated, `correlation::TexelCorrelation::measure`), for
    // `lightbake render --predict-error`.
    let err: Vec<Vec3> = (0..p.value.len())
        .map(|k| {
            Vec3::new(
                p.variance[k],
                p.detail.get(k).copied().unwrap_or(0.0),
                crate::lightmap::page::luminance(p.half_difference[k]),
            )
        })
        .collect();
    write_exr(&dir.join(format!("lightmaps/page{i}.error.exr")), p.width, p.height, &err)?;
    write_mask_png(
        &dir.join(format!("lightmaps/page{i}.mask.png")),
        p.width,
        p.height,
        &p.covered,
        &p.invalid,
    )?;
    if let Some(d) = &p.directional {
        for (plane, suffix) in d.stored().iter().zip(d.mode.file_suffixes()) {
            write_exr(
                &dir.join(format!("lightmaps/page{i}.{suffix}.exr")),
                p.width,
                p.height,
                plane,
            )?;
        }
    }
    Ok(())
}

/// The `MOZ_lightmap` intensity of a page's PNG: the PNG holds value / scale so the brightest
/// texel is 1, and the intensity restores the scale. RGBM's range is the peak itself; the sRGB
/// page's intensity is at least 1, so a dim page is not stretched over the 8 bits.
pub fn png_scale(value: &[Vec3], rgbm: bool) -> f32 {
    let peak = value.iter().map(|v| v.max_element()).fold(0.0f32, f32::max).max(1e-6);
    if rgbm {
        peak
    } else {
        peak.max(1.0)
    }
}

/// Writes page `i`'s value as `dir/lightmaps/page<i>.exr` (linear, lossless) and `.png`
/// (RGBM or sRGB over [`png_scale`]); returns the PNG's intensity. `lightbake merge` writes
/// the pages it stitches again with it, so they match a single bake's byte for byte.
pub fn write_page_value(
    dir: &Path,
    i: usize,
    width: u32,
    height: u32,
    value: &[Vec3],
    rgbm: bool,
) -> Result<f32, SolverError> {
    let scale = png_scale(value, rgbm);
    write_exr(&dir.join(format!("lightmaps/page{i}.exr")), width, height, value)?;
    let png = dir.join(format!("lightmaps/page{i}.png"));
    if rgbm {
        crate::lightmap::files::write_png_rgbm(&png, width, height, value, scale)?;
    } else {
        let scaled: Vec<Vec3> = value.iter().map(|v| *v / scale).collect();
        write_png(&png, width, height, &scaled, &ToneMap::default())?;
    }
    Ok(scale)
}

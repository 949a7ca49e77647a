//! `lightbake render`'s readers and reports beyond the render itself: the 8-bit
//! `MOZ_lightmap` pages (`--lightmaps png`) and the predicted error of the image
//! (`--predict-error`).

use anyhow::{bail, Context, Result};
use glam::Vec3;
use lightbake_solver::estimate::correlation::TexelCorrelation;
use std::path::Path;

/// A page reader for `render::load_lit_with` that decodes the 8-bit `MOZ_lightmap` PNG beside
/// each EXR page (sRGB over the intensity, or RGBM where the extension says so) instead.
pub fn png_page_reader(
    baked: &Path,
) -> Result<impl Fn(&Path) -> Result<(u32, u32, Vec<Vec3>), lightbake_solver::SolverError>> {
    let scales = moz_lightmap_scales(baked)?;
    Ok(move |exr: &Path| -> Result<(u32, u32, Vec<Vec3>), lightbake_solver::SolverError> {
        let png = exr.with_extension("png");
        let name = png.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        let (scale, rgbm) = scales
            .iter()
            .find(|(uri, _, _)| uri.ends_with(&name))
            .map(|(_, s, r)| (*s, *r))
            .ok_or_else(|| lightbake_solver::SolverError::Output {
                path: png.clone(),
                message: "no MOZ_lightmap names this page".into(),
            })?;
        let img = image::open(&png)
            .map_err(|e| lightbake_solver::SolverError::Output {
                path: png.clone(),
                message: e.to_string(),
            })?
            .to_rgba8();
        let v = img
            .pixels()
            .map(|p| {
                let c = p.0;
                if rgbm {
                    Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0
                        * (c[3] as f32 / 255.0)
                        * scale
                } else {
                    Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32)
                        .map(|x| lightbake_scene::srgb_to_linear(x / 255.0))
                        * scale
                }
            })
            .collect();
        Ok((img.width(), img.height(), v))
    })
}

/// The `MOZ_lightmap` pages of a baked glTF: (image URI, intensity, RGBM) per page texture.
fn moz_lightmap_scales(baked: &Path) -> Result<Vec<(String, f32, bool)>> {
    let text =
        std::fs::read_to_string(baked).with_context(|| format!("reading {}", baked.display()))?;
    let j: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", baked.display()))?;
    let mut out = Vec::new();
    for m in j["materials"].as_array().into_iter().flatten() {
        let ext = &m["extensions"]["MOZ_lightmap"];
        let (Some(t), Some(s)) = (ext["index"].as_u64(), ext["intensity"].as_f64()) else {
            continue;
        };
        let src = j["textures"][t as usize]["source"].as_u64();
        let rgbm = ext["extras"]["lightbake_encoding"].as_str() == Some("rgbm");
        if let Some(uri) = src.and_then(|i| j["images"][i as usize]["uri"].as_str()) {
            out.push((uri.to_string(), s as f32, rgbm));
        }
    }
    Ok(out)
}

/// `lightbake render --predict-error`: the predicted relative L1 of a render against the
/// converged truth, from each page's variance and detail (`pageN.error.exr`), carried through
/// the camera render (`render_noise`) at full resolution and after 4x4 downsampling. Denoised
/// texels' errors are correlated between neighbours (the report says whether the bake
/// denoised) as the error map's residual says ([`TexelCorrelation::measure`]).
pub fn predict_render_error(
    s: &lightbake_scene::Scene,
    baked: &Path,
    lit: &lightbake_solver::render::LitScene,
    opts: &lightbake_solver::render::RenderOptions,
    img: &[Vec3],
    error_map: Option<&Path>,
) -> Result<serde_json::Value> {
    let base = baked.parent().unwrap_or(Path::new("."));
    // The pages in the order `load_lit` met them.
    let mut uris: Vec<&String> = Vec::new();
    for inst in &s.instances {
        if let Some(u) = &s.meshes[inst.mesh.0].lightmap {
            if !uris.contains(&u) {
                uris.push(u);
            }
        }
    }
    if error_map.is_some() && uris.len() != 1 {
        bail!("--error-map names one map, but {} has {} pages: leave it out to read each page's pageN.error.exr", baked.display(), uris.len());
    }
    let (mut variance, mut detail, mut residual) = (Vec::new(), Vec::new(), Vec::new());
    for u in &uris {
        let page = base.join(u);
        let path = match error_map {
            Some(p) => p.to_path_buf(),
            None => page.with_file_name(format!(
                "{}.error.exr",
                page.file_stem().map(|f| f.to_string_lossy().to_string()).unwrap_or_default()
            )),
        };
        let (w, h, v) = lightbake_solver::lightmap::files::read_exr(&path).with_context(|| {
            format!("the error map of {} (bake again to write it)", page.display())
        })?;
        variance.push(v.iter().map(|x| x.x).collect::<Vec<f32>>());
        detail.push(v.iter().map(|x| x.y).collect::<Vec<f32>>());
        residual.push((w, h, v.iter().map(|x| x.z).collect::<Vec<f32>>()));
    }
    let report: serde_json::Value = std::fs::read(base.join("report.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or_default();
    let correlated = !report["denoise"].is_null();
    // A denoised map's neighbours share error, as its residual (the error map's third
    // channel) shows; a map written before that channel was kept reads as fully correlated.
    let correlation: Vec<TexelCorrelation> = residual
        .iter()
        .zip(&variance)
        .map(|((w, h, d), v)| {
            if correlated {
                TexelCorrelation::measure(*w, *h, v, d)
            } else {
                TexelCorrelation::independent()
            }
        })
        .collect();
    // How much of each page's detail does not average out over a texel, from the probe in
    // the report, which lists the bake's pages in order (`lightmaps/pageN.exr` is page N); a
    // report without it: all of it (`ProbeStats::texel_share`).
    let shares: Vec<f32> = uris
        .iter()
        .map(|u| {
            let page = Path::new(u.as_str())
                .file_stem()
                .and_then(|f| f.to_str())
                .and_then(|f| f.strip_prefix("page"))
                .and_then(|n| n.parse::<usize>().ok());
            page.and_then(|k| {
                serde_json::from_value::<lightbake_solver::integrator::ProbeStats>(
                    report["predicted_error"]["probe"][k].clone(),
                )
                .ok()
            })
            .map_or(1.0, |s| s.texel_share())
        })
        .collect();
    let n1 = lightbake_solver::render::render_noise(
        lit,
        &variance,
        &detail,
        &shares,
        opts,
        1,
        &correlation,
    )?;
    let n4 = lightbake_solver::render::render_noise(
        lit,
        &variance,
        &detail,
        &shares,
        opts,
        4,
        &correlation,
    )?;
    let (w, h) = (opts.width, opts.height);
    let (_, _, img4) = lightbake_solver::estimate::compare::downsample(w, h, img, 4);
    // E|X| = sigma sqrt(2/pi) per channel, the channel's sigma in proportion to its value.
    let rel = |im: &[Vec3], sd: &[f32]| {
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for (c, s) in im.iter().zip(sd) {
            let l = lightbake_solver::lightmap::page::luminance(*c);
            if l > 0.0 {
                num += (c.element_sum() * (*s / l)) as f64 * (2.0 / std::f64::consts::PI).sqrt();
            }
            den += c.element_sum() as f64;
        }
        num / den.max(1e-30)
    };
    // The relative RMS error in `compare::truth_rel_rmse`'s measure: each channel's variance
    // over the square of the pixel's channel mean plus a tenth of the image's mean, squared.
    let rel_rmse = |im: &[Vec3], sd: &[f32]| {
        let n = (im.len() * 3).max(1) as f64;
        let mean = im.iter().map(|c| c.element_sum() as f64).sum::<f64>() / n;
        let floor = (0.1 * mean).powi(2).max(1e-30);
        let mut sum = 0.0f64;
        for (c, s) in im.iter().zip(sd) {
            let l = lightbake_solver::lightmap::page::luminance(*c) as f64;
            if l > 0.0 {
                let xbar = c.element_sum() as f64 / 3.0;
                let div = xbar * xbar + floor;
                for k in 0..3 {
                    sum += (*s as f64 * c[k] as f64 / l).powi(2) / div;
                }
            }
        }
        (sum / n).sqrt()
    };
    Ok(serde_json::json!({
        "predicted_rel_l1": rel(img, &n1),
        "predicted_rel_l1_down4": rel(&img4, &n4),
        "predicted_rel_rmse": rel_rmse(img, &n1),
        "predicted_rel_rmse_down4": rel_rmse(&img4, &n4),
        "denoised": correlated,
        "pages": uris.len()
    }))
}

//! The steps of one bake that `bake_scene` runs in order, each a function: warnings about the
//! input, the sample count, filtering and dilation, seam stitching, the palette.

use super::{
    instance_layouts, unwrap_options, BakeOptions, BakeResult, DenoiseMode, StageTimes, MIN_SAMPLES,
};
use crate::lightmap::page::PageResult;
use crate::progress::stage;
use crate::trace::surface::BakeScene;
use crate::SolverError;
use lightbake_geometry::unwrap::Unwrapped;
use lightbake_scene::Scene;
use std::time::Instant;

/// Warnings about the scene's materials: albedos of 1 and above, clamped to conserve energy.
pub(super) fn material_warnings(scene: &Scene) -> Vec<String> {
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
pub(super) fn layout_warnings(
    scene: &Scene,
    opts: &BakeOptions,
    layout: &Unwrapped,
) -> Vec<String> {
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
pub(super) fn samples_per_texel(opts: &BakeOptions, warnings: &mut Vec<String>) -> u32 {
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
pub(super) fn dilate_pages(pages: &mut [PageResult], padding: u32) {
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
pub(super) fn palette_stage(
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
pub(super) fn stitch_stage(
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
pub(super) fn filter_pages(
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

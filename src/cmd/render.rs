//! `lightbake render`.

use anyhow::{bail, Context, Result};

use std::path::Path;

use crate::cli::RenderArgs;
use crate::{load_scene, render_cmd};

pub(crate) fn run(args: RenderArgs) -> Result<()> {
    let RenderArgs {
        baked,
        out,
        camera,
        width,
        height,
        spp,
        sky,
        sky_map,
        clamp_samples,
        lightmaps,
        predict_error,
        error_map,
    } = args;
    let (s, _) = load_scene(&baked)?;
    let base = baked.parent().unwrap_or(Path::new("."));
    let lit = match lightmaps.as_str() {
        "exr" => lightbake_solver::render::load_lit(&s, base)?,
        "png" => {
            let read = render_cmd::png_page_reader(&baked)?;
            lightbake_solver::render::load_lit_with(&s, base, &read)?
        }
        other => bail!("--lightmaps must be exr or png, got {other:?}"),
    };
    // The command line's sky, else the one the bake recorded in the glTF (its map,
    // else its constant, which `render` reads from the scene itself).
    let recorded_map = if sky.is_none() { s.sky_map.as_ref().map(|u| base.join(u)) } else { None };
    let sky = match sky_map.or(recorded_map) {
        Some(p) => Some(lightbake_solver::trace::sky::Sky::Map(std::sync::Arc::new(
            lightbake_solver::trace::sky::EnvMap::load(&p)
                .with_context(|| format!("sky map of {}", baked.display()))?,
        ))),
        None => sky.map(lightbake_solver::trace::sky::Sky::Constant),
    };
    let opts = lightbake_solver::render::RenderOptions {
        width,
        height,
        spp,
        camera,
        sky,
        seed: 0,
        clamp_samples,
    };
    let img = lightbake_solver::render::render(&lit, &opts)?;
    lightbake_solver::lightmap::files::write_image(&out, width, height, &img, &Default::default())?;
    println!("wrote {}", out.display());
    if predict_error {
        println!(
            "{}",
            render_cmd::predict_render_error(&s, &baked, &lit, &opts, &img, error_map.as_deref())?
        );
    }
    Ok(())
}

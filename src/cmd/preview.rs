//! `lightbake preview`.

use anyhow::{Context, Result};

use crate::cli::PreviewArgs;

pub(crate) fn run(args: PreviewArgs) -> Result<()> {
    let PreviewArgs {
        baked,
        screenshot,
        width,
        height,
        camera,
        view,
        exposure,
        reinhard,
        supersample,
        frames,
    } = args;
    let mode = lightbake_preview::ViewMode::parse(&view).with_context(|| {
        format!(
            "unknown --view {view:?}: composite, lightmap, basecolor, grid, invalid or direction"
        )
    })?;
    let preview = lightbake_preview::PreviewScene::load(&baked)?;
    let exposure = exposure.exp2();
    match screenshot {
        Some(out) => {
            let gpu = lightbake_preview::headless::Gpu::new()?;
            let opts = lightbake_preview::headless::ScreenshotOptions {
                width,
                height,
                supersample,
                camera,
                mode,
                exposure,
                reinhard,
            };
            lightbake_preview::headless::screenshot(&gpu, &preview, &opts, &out)?;
            println!("wrote {} ({} on {:?})", out.display(), gpu.info.name, gpu.info.backend);
            Ok(())
        }
        None => preview_window(preview, width, height, camera, mode, exposure, reinhard, frames),
    }
}

#[cfg(feature = "window")]
#[allow(clippy::too_many_arguments)]
fn preview_window(
    preview: lightbake_preview::PreviewScene,
    width: u32,
    height: u32,
    camera: usize,
    mode: lightbake_preview::ViewMode,
    exposure: f32,
    reinhard: bool,
    frames: Option<u32>,
) -> Result<()> {
    let opts = lightbake_preview::window::WindowOptions {
        width: width.max(640),
        height: height.max(480),
        camera,
        mode,
        exposure,
        reinhard,
        frames,
    };
    lightbake_preview::window::run(preview, opts)?;
    Ok(())
}

#[cfg(not(feature = "window"))]
#[allow(clippy::too_many_arguments)]
fn preview_window(
    _: lightbake_preview::PreviewScene,
    _: u32,
    _: u32,
    _: usize,
    _: lightbake_preview::ViewMode,
    _: f32,
    _: bool,
    _: Option<u32>,
) -> Result<()> {
    anyhow::bail!("this lightbake was built without the `window` feature: use --screenshot OUT.png, or build with --features window")
}

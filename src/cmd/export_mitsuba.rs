//! `lightbake export-mitsuba`.

use anyhow::Result;

use crate::cli::ExportMitsubaArgs;
use crate::load_scene;

pub(crate) fn run(args: ExportMitsubaArgs) -> Result<()> {
    let ExportMitsubaArgs { scene, out, sky, width, height, spp, max_depth, camera } = args;
    let (s, _) = load_scene(&scene)?;
    let opts = lightbake_scene::MitsubaOptions { width, height, spp, max_depth, sky, camera };
    lightbake_scene::export_mitsuba(&s, &out, &opts)?;
    println!("wrote {}", out.join("scene.xml").display());
    Ok(())
}

//! `lightbake info`.

use anyhow::Result;

use std::path::Path;

use crate::cli::InfoArgs;
use crate::load_scene;

pub(crate) fn run(args: InfoArgs) -> Result<()> {
    let InfoArgs { scene } = args;
    info(&scene)
}

fn info(path: &Path) -> Result<()> {
    let (s, warnings) = load_scene(path)?;
    println!("scene      {}", path.display());
    println!("meshes     {}", s.meshes.len());
    println!("instances  {}", s.instances.len());
    println!("triangles  {}", s.triangle_count());
    println!("materials  {}", s.materials.len());
    for m in &s.materials {
        println!(
            "  - {:<24} albedo {:?} emission {:?}{}{}",
            m.name,
            m.base_color_factor.truncate().to_array(),
            m.emission().to_array(),
            if m.double_sided { " double-sided" } else { "" },
            if m.normal_texture.is_some() { " normal-mapped" } else { "" }
        );
    }
    println!("lights     {}", s.lights.len());
    for l in &s.lights {
        println!(
            "  - {:<24} {:?} intensity {} colour {:?}",
            l.name,
            l.kind,
            l.intensity,
            l.color.to_array()
        );
    }
    println!("cameras    {}", s.cameras.len());
    if let Some(b) = s.bounds() {
        println!("bounds     {:?} .. {:?} m", b.min.to_array(), b.max.to_array());
    }
    println!("textures   {}", s.textures.len());
    let with_uv1 = s.meshes.iter().filter(|m| m.uv1.is_some()).count();
    println!("TEXCOORD_1 on {with_uv1} of {} meshes", s.meshes.len());
    if let Some(sky) = s.sky {
        println!("sky        {:?} W/(sr m^2)", sky.to_array());
    }
    println!("emitted    {:?} W", s.emitted_power().to_array());
    println!("warnings   {}", warnings.len());
    for w in &warnings {
        println!("  - {w}");
    }
    Ok(())
}

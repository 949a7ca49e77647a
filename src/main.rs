//! The `lightbake` command line.

mod batch;
mod cli;
mod merge;
mod progress;
mod render_cmd;

use anyhow::{bail, Context, Result};
use clap::Parser;
use cli::{Cli, Command, QualityArg, SolverArg};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::{load, Scene};
use lightbake_solver::bake::BakeOptions;
use lightbake_solver::trace::bvh::BvhQuality;

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn load_scene(path: &Path) -> Result<(Scene, Vec<lightbake_scene::Warning>)> {
    let l = load(path)?;
    Ok((l.scene, l.warnings))
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Info { scene } => info(&scene),
        Command::Plan { scene, sky } => {
            let (s, _) = load_scene(&scene)?;
            let opts = BakeOptions { sky, ..Default::default() };
            let layout = lightbake_solver::bake::layout(&s, &opts)?;
            let pages = layout.pages.iter().map(|p| (p.x, p.y)).collect();
            let bs = lightbake_solver::trace::surface::BakeScene::new(
                &s,
                &lightbake_solver::bake::instance_layouts(&layout),
                pages,
                BvhQuality::default(),
            )?;
            let plan = lightbake_solver::integrator::plan::derive(
                &bs,
                opts.effective_sky(&s).as_ref(),
                opts.tolerance,
                2048,
            );
            println!("effect plan for {}", scene.display());
            for r in &plan.reasons {
                println!("  - {r}");
            }
            println!("{}", serde_json::to_string_pretty(&plan)?);
            Ok(())
        }
        Command::Bake {
            scenes,
            manifest,
            out,
            quality,
            samples,
            target_error,
            texels_per_unit,
            texel_budget,
            max_atlas,
            padding,
            bounces,
            solver,
            seed,
            threads,
            sky,
            sky_map,
            mode,
            dedup_tolerance,
            denoise,
            seams,
            normal_lobe,
            png_encoding,
            directional,
            fixed_density,
            force,
            shard,
            page_shard,
            memory_limit,
            quiet,
        } => {
            let cli = batch::Settings {
                quality: quality.map(|q| {
                    match q {
                        QualityArg::Draft => "draft",
                        QualityArg::Medium => "medium",
                        QualityArg::High => "high",
                        QualityArg::Reference => "reference",
                    }
                    .to_string()
                }),
                samples,
                target_error,
                texels_per_unit,
                texel_budget,
                max_atlas,
                padding,
                bounces: bounces.map(batch::Bounces::Auto),
                solver: solver.map(|s| {
                    match s {
                        SolverArg::Path => "path",
                        SolverArg::Radiosity => "radiosity",
                    }
                    .to_string()
                }),
                seed,
                sky: sky.map(|s| s.to_array()),
                sky_map,
                mode,
                dedup_tolerance,
                fixed_density: fixed_density.then_some(true),
                denoise,
                seams,
                normal_lobe,
                png_encoding,
                directional,
            };
            // Fail early on bad flags, before any scene is touched.
            cli.to_options()?;
            let mut jobs: Vec<batch::Job> = Vec::new();
            if let Some(m) = &manifest {
                jobs.extend(batch::read_manifest(m, &cli, &out)?);
            }
            let single = manifest.is_none() && scenes.len() == 1;
            for s in &scenes {
                let dir =
                    if single { out.clone() } else { out.join(s.file_stem().unwrap_or_default()) };
                jobs.push(batch::Job { scene: s.clone(), out: dir, settings: cli.clone() });
            }
            if jobs.is_empty() {
                bail!("name a scene or a --manifest");
            }
            if let Some(s) = &shard {
                let (i, n) = batch::parse_shard(s)?;
                jobs = batch::shard(jobs, i, n);
            }
            let page_shard = match &page_shard {
                Some(s) => {
                    if jobs.len() != 1 {
                        bail!("--page-shard splits the pages of one scene: name exactly one");
                    }
                    Some(batch::parse_shard(s)?)
                }
                None => None,
            };
            let memory_limit = match memory_limit {
                Some(s) => Some(batch::parse_size(&s)?),
                None => batch::default_memory_limit(),
            };
            let cancel = Arc::new(AtomicBool::new(false));
            {
                let c = cancel.clone();
                // Ctrl-C / SIGTERM stop the solve between rows; nothing of that scene is written,
                // so its previous result stays intact.
                ctrlc_handler(move || c.store(true, Ordering::SeqCst));
            }
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build()?;
            let console = progress::Console::new(progress::Mode::detect(quiet), jobs.len());
            let outcomes = pool.install(|| {
                batch::run(&jobs, force, memory_limit, page_shard, quiet, &cancel, &console)
            });
            console.finish();
            let failed = outcomes
                .iter()
                .filter(|o| o.status != "ok" && !o.status.starts_with("skipped"))
                .count();
            if !quiet || failed > 0 {
                print!("{}", batch::summary(&outcomes));
            }
            for o in
                outcomes.iter().filter(|o| o.status != "ok" && !o.status.starts_with("skipped"))
            {
                eprintln!("error: {}: {}", o.scene.display(), o.status);
            }
            if failed > 0 {
                bail!("{failed} of {} scenes did not bake", outcomes.len());
            }
            Ok(())
        }
        Command::Render {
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
        } => {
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
            let recorded_map =
                if sky.is_none() { s.sky_map.as_ref().map(|u| base.join(u)) } else { None };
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
            lightbake_solver::lightmap::files::write_image(
                &out,
                width,
                height,
                &img,
                &Default::default(),
            )?;
            println!("wrote {}", out.display());
            if predict_error {
                println!(
                    "{}",
                    render_cmd::predict_render_error(
                        &s,
                        &baked,
                        &lit,
                        &opts,
                        &img,
                        error_map.as_deref()
                    )?
                );
            }
            Ok(())
        }
        Command::Preview {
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
        } => {
            let mode = lightbake_preview::ViewMode::parse(&view).with_context(|| format!("unknown --view {view:?}: composite, lightmap, basecolor, grid, invalid or direction"))?;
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
                    println!(
                        "wrote {} ({} on {:?})",
                        out.display(),
                        gpu.info.name,
                        gpu.info.backend
                    );
                    Ok(())
                }
                None => {
                    preview_window(preview, width, height, camera, mode, exposure, reinhard, frames)
                }
            }
        }
        Command::Unwrap { scene, out, texels_per_unit, resolution, padding, max_atlas } => {
            let (s, _) = load_scene(&scene)?;
            let density = match texels_per_unit {
                Some(t) => Density::TexelsPerUnit(t),
                None => Density::default(),
            };
            let opts = BakeOptions { density, padding, max_atlas, ..Default::default() };
            // --resolution N: one N x N page at the highest density that fits (as xatlas's
            // `resolution`), unless --texels-per-unit fixes the density.
            let u = lightbake_solver::bake::layout_with(
                &s,
                &opts,
                if texels_per_unit.is_none() { resolution } else { None },
            )?;
            let baked = lightbake_scene::BakedOutput {
                pages: vec![],
                instances: vec![],
                vertex_colors: vec![],
                asset_extras: Some(
                    serde_json::json!({"uv2_atlas": {"width": u.pages.first().map_or(0, |p| p.x), "height": u.pages.first().map_or(0, |p| p.y), "pages": u.pages.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()}}),
                ),
            };
            // Write the UVs as the meshes' own TEXCOORD_1 (split vertices per instance).
            let mut s2 = s.clone();
            let mut meshes = Vec::new();
            for (ii, iu) in u.instances.iter().enumerate() {
                let inst = &s.instances[ii];
                let m = &s.meshes[inst.mesh.0];
                let x: Vec<usize> = iu.vertex_xref.iter().map(|&v| v as usize).collect();
                let mut idx = iu.indices.clone();
                if inst.flipped {
                    for t in idx.chunks_exact_mut(3) {
                        t.swap(1, 2);
                    }
                }
                let mut nm = m.clone();
                nm.positions = x.iter().map(|&i| m.positions[i]).collect();
                nm.normals = x.iter().map(|&i| m.normals[i]).collect();
                nm.tangents = m.tangents.as_ref().map(|t| x.iter().map(|&i| t[i]).collect());
                nm.uv0 = m.uv0.as_ref().map(|t| x.iter().map(|&i| t[i]).collect());
                nm.colors = m.colors.as_ref().map(|t| x.iter().map(|&i| t[i]).collect());
                nm.uv1 = Some(iu.uv.clone());
                nm.indices = idx;
                meshes.push(nm);
                s2.instances[ii].mesh = lightbake_scene::MeshId(meshes.len() - 1);
            }
            s2.meshes = meshes;
            lightbake_scene::write_gltf(&s2, Some(&baked), &out)?;
            let insts: Vec<lightbake_geometry::unwrap::InstanceInput> = s
                .instances
                .iter()
                .map(|i| lightbake_geometry::unwrap::InstanceInput {
                    mesh: i.mesh.0,
                    world_positions: &i.positions,
                    world_indices: &i.indices,
                    scale: 1.0,
                })
                .collect();
            let m = lightbake_geometry::metrics::layout_metrics(&insts, &u);
            println!(
                "wrote {} ({} charts, {} pages, {:.2} texels/m, coverage {:.3}, L2 stretch {:.4}, shared texels {}, overlapping pairs {})",
                out.display(),
                u.chart_count,
                u.pages.len(),
                u.texels_per_unit,
                m.coverage,
                m.l2_stretch,
                m.shared_texels,
                m.overlapping_pairs
            );
            Ok(())
        }
        Command::Merge { shards, out } => {
            let n = merge::merge(&shards, &out)?;
            println!("merged {} shards, {n} pages -> {}", shards.len(), out.display());
            Ok(())
        }
        Command::ExportMitsuba { scene, out, sky, width, height, spp, max_depth, camera } => {
            let (s, _) = load_scene(&scene)?;
            let opts =
                lightbake_scene::MitsubaOptions { width, height, spp, max_depth, sky, camera };
            lightbake_scene::export_mitsuba(&s, &out, &opts)?;
            println!("wrote {}", out.join("scene.xml").display());
            Ok(())
        }
        Command::Compare { test, reference, diff, json } => {
            let (w, h, t) = lightbake_solver::lightmap::files::read_exr(&test)?;
            let (rw, rh, r) = lightbake_solver::lightmap::files::read_exr(&reference)?;
            if (w, h) != (rw, rh) {
                bail!("{} is {w}x{h} but {} is {rw}x{rh}", test.display(), reference.display());
            }
            let m = lightbake_solver::estimate::compare::compare(w, h, &t, &r)?;
            if let Some(d) = diff {
                lightbake_solver::estimate::compare::write_diff(&d, w, h, &t, &r)?;
            }
            if json {
                println!("{}", serde_json::to_string(&m)?);
            } else {
                println!("relative L1          {:.5}", m.rel_l1);
                println!("relative L1 (4x4)    {:.5}", m.rel_l1_down4);
                println!("relative MSE         {:.5}", m.rel_mse);
                println!("mean-energy ratio    {:.5}", m.energy_ratio);
            }
            Ok(())
        }
        Command::Normalmap { height, out, strength, derivative, clamp } => {
            use lightbake_geometry::normalmap::*;
            let img = image::open(&height)
                .with_context(|| format!("{}: cannot read height map", height.display()))?;
            let g = img.to_luma16();
            let (w, h) = g.dimensions();
            if w == 0 || h == 0 {
                bail!("{}: height map has zero size", height.display());
            }
            let hm: Vec<f32> = g.pixels().map(|p| p.0[0] as f32 / 65535.0).collect();
            let d = match derivative.as_str() {
                "forward" => Derivative::Forward,
                "central" => Derivative::Central,
                "sobel" => Derivative::Sobel,
                o => bail!("--derivative must be forward, central or sobel, got {o:?}"),
            };
            let n = height_to_normal(
                &hm,
                w as usize,
                h as usize,
                &NormalMapOptions {
                    strength,
                    derivative: d,
                    border: if clamp { Border::Clamp } else { Border::Wrap },
                },
            );
            let mut o = image::RgbImage::new(w, h);
            for (p, n) in o.pixels_mut().zip(&n) {
                p.0 = encode_normal(*n);
            }
            let mut buf = std::io::Cursor::new(Vec::new());
            o.write_to(&mut buf, image::ImageFormat::Png)?;
            lightbake_scene::write_atomic(&out, buf.get_ref())?;
            println!("wrote {}", out.display());
            Ok(())
        }
    }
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

/// Installs the Ctrl-C / SIGTERM handler (the `ctrlc` crate); a second signal is left to it.
fn ctrlc_handler(f: impl Fn() + Send + 'static) {
    // Failing to install (a handler already exists) only loses clean interruption.
    let _ = ctrlc::set_handler(f);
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
    bail!("this lightbake was built without the `window` feature: use --screenshot OUT.png, or build with --features window")
}

//! `lightbake bake`.

use anyhow::{bail, Result};

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::cli::BakeArgs;
use crate::{batch, progress};

pub(crate) fn run(args: BakeArgs) -> Result<()> {
    let BakeArgs {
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
    } = args;
    let cli = batch::Settings {
        quality,
        samples,
        target_error,
        texels_per_unit,
        texel_budget,
        max_atlas,
        padding,
        bounces: bounces.map(batch::Bounces::Auto),
        solver,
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
        let dir = if single { out.clone() } else { out.join(s.file_stem().unwrap_or_default()) };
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
    let outcomes = pool
        .install(|| batch::run(&jobs, force, memory_limit, page_shard, quiet, &cancel, &console));
    console.finish();
    let failed =
        outcomes.iter().filter(|o| o.status != "ok" && !o.status.starts_with("skipped")).count();
    if !quiet || failed > 0 {
        print!("{}", batch::summary(&outcomes));
    }
    for o in outcomes.iter().filter(|o| o.status != "ok" && !o.status.starts_with("skipped")) {
        eprintln!("error: {}: {}", o.scene.display(), o.status);
    }
    if failed > 0 {
        bail!("{failed} of {} scenes did not bake", outcomes.len());
    }
    Ok(())
}

/// Installs the Ctrl-C / SIGTERM handler (the `ctrlc` crate); a second signal is left to it.
fn ctrlc_handler(f: impl Fn() + Send + 'static) {
    // Failing to install (a handler already exists) only loses clean interruption.
    let _ = ctrlc::set_handler(f);
}

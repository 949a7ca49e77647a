//! The lab: measurement drivers that are not part of the baker. `lab sweep` bakes scenes over a
//! grid of settings and measures each bake against a Mitsuba 3 reference, writing the tables
//! and plots of `docs/results/sweep/`. Run it from the repository root:
//! `cargo run --release -p lightbake-lab -- sweep scenes/cornell_box.gltf --quick`.

mod sweep;

use anyhow::{bail, Context, Result};
use clap::Parser;
use std::path::PathBuf;

/// Measurement drivers for lightbake.
#[derive(Parser)]
#[command(name = "lab", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Subcommand)]
enum Command {
    /// Bake each scene over a grid of settings and report error (against Mitsuba 3) against
    /// time: a markdown table and a log-log plot per scene.
    Sweep {
        /// .gltf or .glb files.
        scenes: Vec<PathBuf>,
        /// Output folder (README.md, <scene>/section.md and plot.svg|png).
        #[arg(long, default_value = "docs/results/sweep")]
        out: PathBuf,
        /// Folder of the cached Mitsuba references (<scene>/mitsuba_seed{0,1}.exr).
        #[arg(long, default_value = "tests/data/mitsuba")]
        references: PathBuf,
        /// Python interpreter with Mitsuba 3 (default: .venv/bin/python if present, else python3).
        #[arg(long)]
        python: Option<PathBuf>,
        /// Image size, pixels.
        #[arg(long, default_value_t = 128)]
        size: u32,
        /// Reference samples per pixel.
        #[arg(long, default_value_t = 1024)]
        ref_spp: u32,
        /// A smaller grid.
        #[arg(long)]
        quick: bool,
        /// Samples per texel of the fixed rows, comma-separated (default 4,16,64,256 and, without
        /// --quick, 1024; the denoised path rows also 2).
        #[arg(long, value_delimiter = ',')]
        samples: Option<Vec<u32>>,
        /// Texel budgets of the fixed rows, comma-separated (default 16384,65536 and, without
        /// --quick, 262144).
        #[arg(long, value_delimiter = ',')]
        texels: Option<Vec<u64>>,
        /// Only the path solver, raw and denoised (no radiosity rows).
        #[arg(long)]
        path_only: bool,
        /// No adaptive (--target-error) rows.
        #[arg(long)]
        no_targets: bool,
        /// Path rows denoised by Open Image Denoise as well (a build with --features oidn).
        #[arg(long)]
        oidn: bool,
        /// Bake each row N times and keep the fastest time (the light maps are the same bit for
        /// bit every time; the wall time of one bake varies 10-25% from run to run here).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        repeat: u32,
        /// The bakes' `--normal-lobe`: clip (default) is Mitsuba's convention, which the
        /// references are rendered with, so the rows measure the baker and not the convention;
        /// fold (the bake's own default, energy-conserving) is brighter on normal-mapped and
        /// smooth-shaded surfaces by design.
        #[arg(long, default_value = "clip", value_parser = ["fold", "clip"])]
        normal_lobe: String,
    },
}

/// A scratch folder under `target/` for the exported Mitsuba scenes, removed when dropped (on
/// success and on error alike).
struct Scratch {
    path: PathBuf,
}

impl Scratch {
    fn new() -> Result<Self> {
        let path = PathBuf::from("target").join(format!("lab-scratch-{}", std::process::id()));
        std::fs::create_dir_all(&path).with_context(|| format!("creating {}", path.display()))?;
        // Ctrl-C or SIGTERM ends the process without unwinding: remove the folder first.
        let on_signal = path.clone();
        ctrlc::set_handler(move || {
            let _ = std::fs::remove_dir_all(&on_signal);
            std::process::exit(130);
        })
        .context("installing the Ctrl-C handler")?;
        Ok(Self { path })
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Sweep {
            scenes,
            out,
            references,
            python,
            size,
            ref_spp,
            quick,
            samples,
            texels,
            path_only,
            no_targets,
            oidn,
            repeat,
            normal_lobe,
        } => {
            if scenes.is_empty() {
                bail!("name at least one scene");
            }
            let python = python.unwrap_or_else(|| {
                let v = PathBuf::from(".venv/bin/python");
                if v.exists() {
                    v
                } else {
                    PathBuf::from("python3")
                }
            });
            let scratch = Scratch::new()?;
            let report = sweep::sweep(
                &scenes,
                &sweep::SweepOptions {
                    out: out.clone(),
                    references,
                    scratch: scratch.path.clone(),
                    python,
                    size,
                    ref_spp,
                    quick,
                    samples,
                    texels,
                    path_only,
                    no_targets,
                    oidn,
                    repeat,
                    normal_lobe: if normal_lobe == "fold" {
                        lightbake_solver::trace::surface::NormalLobe::Fold
                    } else {
                        lightbake_solver::trace::surface::NormalLobe::Clip
                    },
                },
            )?;
            println!("{report}");
            println!("wrote {}", out.join("README.md").display());
            Ok(())
        }
    }
}

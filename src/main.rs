//! The `lightbake` command line.

mod batch;
mod choices;
mod cli;
mod cmd;
mod merge;
mod progress;
mod render_cmd;

use anyhow::Result;
use clap::Parser;
use cli::{Cli, Command};
use lightbake_scene::{load, Scene};

use std::path::Path;

/// Loads a scene, keeping its warnings beside it.
pub(crate) fn load_scene(path: &Path) -> Result<(Scene, Vec<lightbake_scene::Warning>)> {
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
        Command::Info(a) => cmd::info::run(a),
        Command::Plan(a) => cmd::plan::run(a),
        Command::Bake(a) => cmd::bake::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::Preview(a) => cmd::preview::run(a),
        Command::Unwrap(a) => cmd::unwrap::run(a),
        Command::Merge(a) => cmd::merge::run(a),
        Command::ExportMitsuba(a) => cmd::export_mitsuba::run(a),
        Command::Compare(a) => cmd::compare::run(a),
        Command::Normalmap(a) => cmd::normalmap::run(a),
    }
}

//! `lab sweep`: what accuracy costs in time. For each scene, bake over a grid of settings
//! (samples per texel, both solvers, two texel densities, target errors), render the camera
//! view, measure the error against a Mitsuba 3 reference and against the highest setting, and
//! write a markdown table and a log-log plot of error against time (SVG and PNG) per scene.

use anyhow::{bail, Context, Result};
use lightbake_geometry::unwrap::Density;
use lightbake_solver::bake::{bake, BakeOptions, DenoiseMode};
use lightbake_solver::estimate::compare::{compare, truth_rel_rmse, TruthError};
use lightbake_solver::estimate::correlation::TexelCorrelation;
use lightbake_solver::integrator::{Hooks, Solver};
use lightbake_solver::render::{load_lit, render, render_noise, RenderOptions};
use lightbake_solver::trace::surface::NormalLobe;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicBool;

/// One bake of the sweep.
#[derive(Clone, Debug)]
pub struct Row {
    /// Solver.
    pub solver: Solver,
    /// Texel budget.
    pub texels: u64,
    /// Samples per texel (the cap under a target error).
    pub samples: u32,
    /// Adaptive target, if any.
    pub target: Option<f32>,
    /// The denoiser: `Off` (raw), `On` (the built-in filter) or `Oidn` (Open Image Denoise).
    pub denoise: DenoiseMode,
    /// Bake wall time, seconds.
    pub seconds: f64,
    /// Rays traced.
    pub rays: u64,
    /// Predicted error of the light maps: `page_noise_rel_l1`, the mean over pages.
    pub predicted: f64,
    /// Predicted error of the render against the reference: the light maps' noise carried
    /// through the render, plus the reference's own noise.
    pub predicted_render: f64,
    /// The same after 4x4 downsampling.
    pub predicted_render_4x4: f64,
    /// Relative L1 of the render against the Mitsuba reference.
    pub vs_mitsuba: f64,
    /// The same after 4x4 downsampling.
    pub vs_mitsuba_4x4: f64,
    /// Relative L1 against the highest setting of the sweep.
    pub vs_best: f64,
    /// Texels the bake used (more than `texels` where a target error raised the density).
    pub texels_used: u64,
    /// Relative RMS error against the converged truth, the reference's own noise taken out
    /// (from its two halves; full resolution and 4x4).
    pub truth: TruthError,
}

const MITSUBA_SCRIPT: &str = include_str!("templates/mitsuba_render.py");

/// Expected relative L1 of an image against a reference. Per pixel and channel the image
/// carries the light maps' zero-mean Gaussian noise, of standard deviation `bake[p] * img[p] /
/// lum(img[p])` (luminance noise spread over channels by colour), and the reference its own
/// noise, of which `ref_draw[p]` is one draw: half the difference of two independent halves has
/// exactly the distribution of the mean's error when the errors are symmetric, Gaussian or
/// not. Each term is then `E|N(0, s^2) - d|`, the folded normal's mean, and the expectation is
/// unbiased whatever the reference's noise looks like.
fn expected_rel_l1(
    img: &[glam::Vec3],
    reference: &[glam::Vec3],
    bake: &[f32],
    ref_draw: &[glam::Vec3],
) -> f64 {
    let lum = lightbake_solver::lightmap::page::luminance;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for i in 0..img.len() {
        let l = lum(img[i]);
        let sd = if l > 0.0 { img[i] * (bake[i] / l) } else { glam::Vec3::ZERO };
        for c in 0..3 {
            num += folded_normal_mean(sd[c] as f64, ref_draw[i][c] as f64);
        }
        den += reference[i].abs().element_sum() as f64;
    }
    num / den.max(1e-30)
}

/// `E|X - d|` for `X ~ N(0, s^2)`: `s sqrt(2/pi) exp(-d^2 / 2s^2) + |d| erf(|d| / (s sqrt 2))`.
fn folded_normal_mean(s: f64, d: f64) -> f64 {
    let d = d.abs();
    if s <= 0.0 {
        return d;
    }
    s * (2.0 / std::f64::consts::PI).sqrt() * (-d * d / (2.0 * s * s)).exp()
        + d * libm::erf(d / (s * std::f64::consts::SQRT_2))
}

impl Row {
    /// Whether the light maps were denoised (by either denoiser).
    fn denoised(&self) -> bool {
        self.denoise != DenoiseMode::Off
    }
}

/// Time a fixed-sample bake would take for a light-map error `e`, by log-log interpolation
/// between the fixed rows bracketing it (error against time), or `None` outside their range.
fn fixed_time_for(rows: &[Row], solver: Solver, texels: u64, e: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| {
            r.target.is_none()
                && r.solver == solver
                && r.texels == texels
                && r.predicted > 0.0
                && !r.denoised()
        })
        .map(|r| (r.predicted, r.seconds))
        .collect();
    pts.sort_by(|a, b| b.0.total_cmp(&a.0));
    pts.windows(2).find(|w| w[0].0 >= e && e >= w[1].0).map(|w| {
        let t = (e.ln() - w[0].0.ln()) / (w[1].0.ln() - w[0].0.ln());
        (w[0].1.ln() + t * (w[1].1.ln() - w[0].1.ln())).exp()
    })
}

/// Time the rows picked by `pick` would take to measure `e` against Mitsuba (by `metric`:
/// full resolution or after 4x4 downsampling), by log-log interpolation of measured error
/// against time, or `None` outside their range.
fn time_for_error(
    rows: &[Row],
    pick: impl Fn(&Row) -> bool,
    metric: impl Fn(&Row) -> f64,
    e: f64,
) -> Option<(f64, bool)> {
    let mut pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| pick(r) && metric(r) > 0.0)
        .map(|r| (metric(r), r.seconds))
        .collect();
    pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    // The cheapest row already as good: its time is an upper bound.
    if let Some(p) = pts.first().filter(|p| p.0 <= e) {
        return Some((p.1, true));
    }
    // Else, along increasing time, the first bracket whose errors straddle e.
    pts.windows(2).find(|w| w[0].0 >= e && e >= w[1].0 && w[0].0 > w[1].0).map(|w| {
        let t = (e.ln() - w[0].0.ln()) / (w[1].0.ln() - w[0].0.ln());
        ((w[0].1.ln() + t * (w[1].1.ln() - w[0].1.ln())).exp(), false)
    })
}

fn label(r: &Row) -> String {
    let s = match (r.solver, r.denoised()) {
        (Solver::Path, true) if r.denoise == DenoiseMode::Oidn => "path oidn",
        (Solver::Path, true) => "path denoised",
        (Solver::Path, false) => "path",
        (Solver::Radiosity, true) => "radiosity denoised",
        (Solver::Radiosity, false) => "radiosity",
    };
    match r.target {
        Some(t) => format!("{s} {}k texels target {t}", r.texels / 1024),
        None => format!("{s} {}k texels", r.texels / 1024),
    }
}

/// Options of the sweep.
pub struct SweepOptions {
    /// Output folder: `README.md`, `<scene>/section.md` and `<scene>/plot.svg|png`.
    pub out: PathBuf,
    /// Folder of the cached Mitsuba references: `<scene>/mitsuba_seed{0,1}.exr` and the key
    /// of the exported scene they were rendered from (`mitsuba_key.txt`).
    pub references: PathBuf,
    /// Scratch folder for the exported Mitsuba scenes; removed when the sweep ends.
    pub scratch: PathBuf,
    /// Python with Mitsuba 3.
    pub python: PathBuf,
    /// Image size.
    pub size: u32,
    /// Reference samples per pixel.
    pub ref_spp: u32,
    /// Smaller grid.
    pub quick: bool,
    /// Samples per texel of the fixed rows (default: 4, 16, 64, 256, and 1024 unless quick;
    /// the denoised path rows also 2).
    pub samples: Option<Vec<u32>>,
    /// Texel budgets of the fixed rows (default: 16Ki and 64Ki, and 256Ki unless quick).
    pub texels: Option<Vec<u64>>,
    /// Only the path solver (no radiosity rows).
    pub path_only: bool,
    /// No adaptive (`--target-error`) rows.
    pub no_targets: bool,
    /// Path rows denoised by Open Image Denoise too (needs a build with `--features oidn`).
    pub oidn: bool,
    /// Bakes per row, of which the fastest time is kept (at least 1; the light maps are the
    /// same bit for bit each time).
    pub repeat: u32,
    /// The bakes' normal lobe (the CLI's default: [`NormalLobe::Clip`], the references'
    /// convention).
    pub normal_lobe: NormalLobe,
}

/// The name a scene's section and folder go under: the file's stem, or its folder's name where
/// the file is called `scene.*` (`breakfast_room/scene.glb` names its section `breakfast_room`).
pub fn scene_name(path: &Path) -> String {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
    match (stem, path.parent().and_then(|p| p.file_name()).and_then(|s| s.to_str())) {
        ("scene", Some(dir)) => dir.to_string(),
        _ => stem.to_string(),
    }
}

const HEADER: &str = include_str!("templates/sweep_header.md");

/// Runs the sweep over the scenes; returns the markdown report.
pub fn sweep(scenes: &[PathBuf], o: &SweepOptions) -> Result<String> {
    std::fs::create_dir_all(&o.out)?;
    let mut sections: Vec<String> = Vec::new();
    for scene_path in scenes {
        let name = scene_name(scene_path);
        let mut report = String::new();
        let dir = o.out.join(&name);
        std::fs::create_dir_all(&dir)?;
        let scene = lightbake_scene::load(scene_path)?.scene;
        // The Mitsuba reference, as two independent halves: their mean is the reference, their
        // difference measures its own noise.
        let ref_dir = o.references.join(&name);
        std::fs::create_dir_all(&ref_dir)?;
        let halves = [ref_dir.join("mitsuba_seed0.exr"), ref_dir.join("mitsuba_seed1.exr")];
        // Cached halves are reused only for the same exported scene: a change to the exporter
        // (or the scene, or the settings) renders them again. The key is a hash of the XML.
        let mdir = o.scratch.join(&name);
        let mo = lightbake_scene::MitsubaOptions {
            width: o.size,
            height: o.size,
            spp: o.ref_spp,
            ..Default::default()
        };
        lightbake_scene::export_mitsuba(&scene, &mdir, &mo)?;
        let key = {
            let mut h = 0xcbf2_9ce4_8422_2325u64;
            for b in std::fs::read(mdir.join("scene.xml"))? {
                h = (h ^ b as u64).wrapping_mul(0x100_0000_01b3);
            }
            format!("{h:016x}")
        };
        let key_path = ref_dir.join("mitsuba_key.txt");
        if std::fs::read_to_string(&key_path).ok().as_deref() != Some(key.as_str()) {
            for half in &halves {
                let _ = std::fs::remove_file(half);
            }
        }
        for (seed, half) in halves.iter().enumerate() {
            if half.exists() {
                continue;
            }
            let script = mdir.join("render.py");
            std::fs::write(&script, MITSUBA_SCRIPT)?;
            let st = Command::new(&o.python)
                .arg(&script)
                .arg(mdir.join("scene.xml"))
                .arg(half)
                .arg(seed.to_string())
                .arg((o.ref_spp / 2).max(1).to_string())
                .status()
                .with_context(|| format!("running {}", o.python.display()))?;
            if !st.success() {
                bail!(
                    "the Mitsuba render of {} failed (is mitsuba installed for {}?)",
                    scene_path.display(),
                    o.python.display()
                );
            }
        }
        lightbake_scene::write_atomic(&key_path, key.as_bytes())?;
        let (_, _, ref_a) = lightbake_solver::lightmap::files::read_exr(&halves[0])?;
        let (_, _, ref_b) = lightbake_solver::lightmap::files::read_exr(&halves[1])?;
        let ref_img: Vec<glam::Vec3> =
            ref_a.iter().zip(&ref_b).map(|(a, b)| (*a + *b) * 0.5).collect();
        // One draw of the reference's own error, per pixel, and per 4x4 block.
        let ref_draw: Vec<glam::Vec3> =
            ref_a.iter().zip(&ref_b).map(|(a, b)| (*a - *b) * 0.5).collect();
        let (_, _, ref_img4) =
            lightbake_solver::estimate::compare::downsample(o.size, o.size, &ref_img, 4);
        let (_, _, ref_draw4) =
            lightbake_solver::estimate::compare::downsample(o.size, o.size, &ref_draw, 4);
        let samples: &[u32] = o.samples.as_deref().unwrap_or(if o.quick {
            &[4, 16, 64, 256]
        } else {
            &[4, 16, 64, 256, 1024]
        });
        let budgets: &[u64] = o.texels.as_deref().unwrap_or(if o.quick {
            &[16 * 1024, 64 * 1024]
        } else {
            &[16 * 1024, 64 * 1024, 256 * 1024]
        });
        let targets: &[f32] = if o.no_targets { &[] } else { &[0.1, 0.05, 0.02] };
        let mut solvers: Vec<(Solver, DenoiseMode)> =
            vec![(Solver::Path, DenoiseMode::Off), (Solver::Path, DenoiseMode::On)];
        if !o.path_only {
            solvers.push((Solver::Radiosity, DenoiseMode::On));
        }
        if o.oidn {
            solvers.push((Solver::Path, DenoiseMode::Oidn));
        }
        // (solver, texel budget, samples, target, denoiser): the path solver with and without
        // the denoiser (and with OIDN if asked), radiosity denoised (the default).
        let mut grid: Vec<(Solver, u64, u32, Option<f32>, DenoiseMode)> = Vec::new();
        for &(solver, denoise) in &solvers {
            for &b in budgets {
                // The denoised path rows start at 2 samples per texel (one in each half-buffer)
                // unless the samples are given: where their 4-sample row already beats a raw
                // row, the speed-up table then measures the time to its error rather than
                // bounding it.
                if solver == Solver::Path && denoise != DenoiseMode::Off && o.samples.is_none() {
                    grid.push((solver, b, 2, None, denoise));
                }
                for &s in samples {
                    grid.push((solver, b, s, None, denoise));
                }
            }
        }
        // The "reference" preset at the density of the adaptive rows, so that the tightest
        // target has a fixed setting to be compared with.
        if o.quick && o.samples.is_none() && o.texels.is_none() {
            grid.push((Solver::Path, 64 * 1024, 1024, None, DenoiseMode::Off));
            grid.push((Solver::Path, 64 * 1024, 1024, None, DenoiseMode::On));
            if o.oidn {
                grid.push((Solver::Path, 64 * 1024, 1024, None, DenoiseMode::Oidn));
            }
        }
        for &t in targets {
            grid.push((Solver::Path, 64 * 1024, 4096, Some(t), DenoiseMode::On));
        }
        let mut rows = Vec::new();
        let mut images = Vec::new();
        for (k, &(solver, texels, spp, target, denoise)) in grid.iter().enumerate() {
            let opts = BakeOptions {
                samples: Some(spp),
                target_error: target,
                solver,
                density: Density::TexelBudget(texels),
                denoise,
                normal_lobe: o.normal_lobe,
                ..Default::default()
            };
            let cancel = AtomicBool::new(false);
            let hooks =
                Hooks { progress: &lightbake_solver::progress::NoProgress, cancel: &cancel };
            // The fastest of `repeat` bakes: the same inputs and seed give the same light maps,
            // so only the time differs, and its spread here is the machine's, not the bake's.
            let t = std::time::Instant::now();
            let r = bake(&scene, &opts, &hooks)?;
            let mut seconds = t.elapsed().as_secs_f64();
            for _ in 1..o.repeat {
                let t = std::time::Instant::now();
                bake(&scene, &opts, &hooks)?;
                seconds = seconds.min(t.elapsed().as_secs_f64());
            }
            let run = o.scratch.join(format!("{name}-run{k}"));
            r.write(&scene, &opts, &run, serde_json::json!({}))?;
            let baked = lightbake_scene::load(&run.join("baked.gltf"))?.scene;
            let lit = load_lit(&baked, &run)?;
            let ropts =
                RenderOptions { width: o.size, height: o.size, spp: 64, ..Default::default() };
            let img = render(&lit, &ropts)?;
            let m = compare(o.size, o.size, &img, &ref_img)?;
            let truth = truth_rel_rmse(o.size, o.size, &img, &ref_a, &ref_b)?;
            let variance: Vec<Vec<f32>> = r.pages.iter().map(|p| p.variance.clone()).collect();
            let detail: Vec<Vec<f32>> = r.pages.iter().map(|p| p.detail.clone()).collect();
            let correlation: Vec<TexelCorrelation> = r
                .pages
                .iter()
                .map(|p| {
                    if r.denoise.is_some() {
                        TexelCorrelation::of_page(p)
                    } else {
                        TexelCorrelation::independent()
                    }
                })
                .collect();
            let shares: Vec<f32> =
                r.pages.iter().map(|p| p.probe.map_or(1.0, |s| s.texel_share())).collect();
            let noise1 = render_noise(&lit, &variance, &detail, &shares, &ropts, 1, &correlation)?;
            let noise4 = render_noise(&lit, &variance, &detail, &shares, &ropts, 4, &correlation)?;
            let (_, _, img4) =
                lightbake_solver::estimate::compare::downsample(o.size, o.size, &img, 4);
            let predicted_render = expected_rel_l1(&img, &ref_img, &noise1, &ref_draw);
            let predicted_render_4x4 = expected_rel_l1(&img4, &ref_img4, &noise4, &ref_draw4);
            let noise = r.page_noise();
            let predicted = noise.iter().sum::<f64>() / noise.len().max(1) as f64;
            std::fs::remove_dir_all(&run).ok();
            let texels_used =
                r.pages.iter().map(|p| p.covered.iter().filter(|c| **c).count() as u64).sum();
            // The samples the bake took (a count under `MIN_SAMPLES` is raised to it).
            let row = Row {
                solver,
                texels,
                samples: r.samples,
                target,
                denoise,
                seconds,
                rays: r.rays.total(),
                predicted,
                predicted_render,
                predicted_render_4x4,
                vs_mitsuba: m.rel_l1,
                vs_mitsuba_4x4: m.rel_l1_down4,
                vs_best: 0.0,
                texels_used,
                truth,
            };
            eprintln!("{name}: {} {spp} spp: {seconds:.2}s, error {:.4} (4x4 {:.4}), predicted {predicted_render:.4} (4x4 {predicted_render_4x4:.4}), vs truth {:.4} +- {:.4} (4x4 {:.4} +- {:.4})", label(&row), m.rel_l1, m.rel_l1_down4, truth.rel_rmse, truth.standard_error, truth.rel_rmse_down4, truth.standard_error_down4);
            rows.push(row);
            images.push(img);
        }
        // The highest setting: most samples at the highest density, path tracing.
        let best = rows
            .iter()
            .enumerate()
            .filter(|(_, r)| r.solver == Solver::Path && r.target.is_none() && !r.denoised())
            .max_by_key(|(_, r)| (r.texels, r.samples))
            .map(|(i, _)| i)
            .unwrap_or(0);
        for i in 0..rows.len() {
            rows[i].vs_best = compare(o.size, o.size, &images[i], &images[best])?.rel_l1;
        }
        let ref_noise = expected_rel_l1(&ref_img, &ref_img, &vec![0.0; ref_img.len()], &ref_draw);
        let _ = writeln!(report, "## {name}\n\n![{name}]({name}/plot.png)\n\nThe reference's own noise: {ref_noise:.4} relative L1 (estimated from its two halves).\n\n| solver | denoised | texels | samples/texel | target | time s | rays | light-map error (predicted) | render vs Mitsuba: predicted | measured | ratio | 4x4: predicted | measured | ratio | vs highest | vs truth (RMSE) | vs truth 4x4 |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
        for r in &rows {
            let _ = writeln!(
                report,
                "| {:?} | {} | {} | {} | {} | {:.2} | {} | {:.4} | {:.4} | {:.4} | {:.2} | {:.4} | {:.4} | {:.2} | {:.4} | {:.4} +- {:.4} | {:.4} +- {:.4} |",
                r.solver,
                match r.denoise {
                    DenoiseMode::Off => "no",
                    DenoiseMode::Oidn => "oidn",
                    _ => "yes",
                },
                r.texels,
                r.samples,
                r.target.map_or("-".to_string(), |t| t.to_string()),
                r.seconds,
                r.rays,
                r.predicted,
                r.predicted_render,
                r.vs_mitsuba,
                r.vs_mitsuba / r.predicted_render.max(1e-9),
                r.predicted_render_4x4,
                r.vs_mitsuba_4x4,
                r.vs_mitsuba_4x4 / r.predicted_render_4x4.max(1e-9),
                r.vs_best,
                r.truth.rel_rmse,
                r.truth.standard_error,
                r.truth.rel_rmse_down4,
                r.truth.standard_error_down4
            );
        }
        let ratios: Vec<f64> =
            rows.iter().map(|r| r.vs_mitsuba / r.predicted_render.max(1e-9)).collect();
        let ratios4: Vec<f64> =
            rows.iter().map(|r| r.vs_mitsuba_4x4 / r.predicted_render_4x4.max(1e-9)).collect();
        let span =
            |v: &[f64]| v.iter().fold((f64::INFINITY, 0.0f64), |(a, b), x| (a.min(*x), b.max(*x)));
        let (lo, hi) = span(&ratios);
        let (lo4, hi4) = span(&ratios4);
        let _ = writeln!(report, "\nMeasured over predicted error: {lo:.2} to {hi:.2} at full resolution, {lo4:.2} to {hi4:.2} after 4x4 downsampling.\n");
        // Time to the same error with and without the denoiser: for each raw path row, the time
        // the denoised path rows of the same density take to reach its error against the truth
        // (full resolution and 4x4), interpolated; for each denoiser the sweep ran.
        for (which, mode) in
            [("the built-in denoiser", DenoiseMode::On), ("Open Image Denoise", DenoiseMode::Oidn)]
        {
            if !rows.iter().any(|d| d.denoise == mode && d.solver == Solver::Path) {
                continue;
            }
            let _ = writeln!(report, "Time to the same render error against the truth (relative RMSE, the reference's noise taken out), path solver, raw against {which} at the same density (log-log interpolated between the denoised rows; `<=` where the cheapest denoised row is already as good, `-` where no denoised row reaches it):\n\n| texels | samples (raw) | raw s | vs truth | denoised s | speed-up | vs truth 4x4 | denoised s | speed-up |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
            for r in rows
                .iter()
                .filter(|r| r.solver == Solver::Path && r.target.is_none() && !r.denoised())
            {
                let pick = |d: &Row| {
                    d.solver == Solver::Path
                        && d.target.is_none()
                        && d.denoise == mode
                        && d.texels == r.texels
                };
                let cell = |t: Option<(f64, bool)>| {
                    t.map_or(("-".to_string(), "-".to_string()), |(t, bound)| {
                        let le = if bound { "<= " } else { "" };
                        let ge = if bound { ">= " } else { "" };
                        (format!("{le}{t:.2}"), format!("{ge}{:.1}x", r.seconds / t))
                    })
                };
                let (t1, s1) =
                    cell(time_for_error(&rows, pick, |d| d.truth.rel_rmse, r.truth.rel_rmse));
                let (t4, s4) = cell(time_for_error(
                    &rows,
                    pick,
                    |d| d.truth.rel_rmse_down4,
                    r.truth.rel_rmse_down4,
                ));
                let _ = writeln!(
                    report,
                    "| {} | {} | {:.2} | {:.4} | {t1} | {s1} | {:.4} | {t4} | {s4} |",
                    r.texels, r.samples, r.seconds, r.truth.rel_rmse, r.truth.rel_rmse_down4
                );
            }
            // No bias bought with the speed: at the most samples of the sweep, denoised
            // against raw at the same density.
            report.push('\n');
            let most =
                rows.iter().filter(|r| r.target.is_none()).map(|r| r.samples).max().unwrap_or(0);
            for raw in rows.iter().filter(|r| {
                r.solver == Solver::Path && r.target.is_none() && !r.denoised() && r.samples == most
            }) {
                if let Some(d) = rows.iter().find(|d| {
                    d.solver == Solver::Path
                        && d.target.is_none()
                        && d.denoise == mode
                        && d.texels == raw.texels
                        && d.samples == raw.samples
                }) {
                    let _ = writeln!(report, "- Bias check ({which}) at {} samples, {} texels: denoised {:.4} against raw {:.4} vs truth ({:.2}x), after 4x4 {:.4} against {:.4} ({:.2}x).", raw.samples, raw.texels, d.truth.rel_rmse, raw.truth.rel_rmse, d.truth.rel_rmse / raw.truth.rel_rmse.max(1e-12), d.truth.rel_rmse_down4, raw.truth.rel_rmse_down4, d.truth.rel_rmse_down4 / raw.truth.rel_rmse_down4.max(1e-12));
                }
            }
            report.push('\n');
        }
        report.push('\n');
        for r in rows.iter().filter(|r| r.target.is_some()) {
            let mut line = format!("- target {}: light-map noise {:.4}, {} covered texels, render error {:.4} against Mitsuba (4x4: {:.4}), in {:.2} s.", r.target.unwrap_or(0.0), r.predicted, r.texels_used, r.vs_mitsuba, r.vs_mitsuba_4x4, r.seconds);
            // The cheapest fixed setting of the sweep (either solver, any density, 4 to 1024
            // samples: the presets) that measures as well against Mitsuba after 4x4
            // downsampling (where the reference's own noise matters least), and, at the same
            // density, the fixed count that would predict the same light-map noise.
            let preset = rows
                .iter()
                .filter(|f| {
                    f.target.is_none() && !f.denoised() && f.vs_mitsuba_4x4 <= r.vs_mitsuba_4x4
                })
                .min_by(|a, b| a.seconds.total_cmp(&b.seconds));
            match preset {
                Some(f) => line += &format!(" The cheapest fixed setting that measures as well ({:?}, {} texels, {} samples) takes {:.2} s: adaptive takes {:.2}x its time.", f.solver, f.texels, f.samples, f.seconds, r.seconds / f.seconds),
                None => line += " No fixed setting of the sweep measures as well.",
            }
            if let Some(t) = fixed_time_for(&rows, r.solver, r.texels, r.predicted) {
                line += &format!(" At its density, fixed sampling for the same light-map noise would need {t:.2} s, interpolated ({:.2}x).", r.seconds / t);
            }
            let _ = writeln!(report, "{line}");
        }
        report.push('\n');
        plot(&dir, &name, &rows)?;
        lightbake_scene::write_atomic(&dir.join("section.md"), report.as_bytes())?;
        sections.push(report);
    }
    // The README: every scene's section in the folder (this run's and earlier runs'), by name.
    let mut names: Vec<String> = std::fs::read_dir(&o.out)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("section.md").is_file())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .collect();
    names.sort();
    let mut readme = HEADER.replace("{hardware}", &hardware()).replace("{commit}", &commit());
    for n in &names {
        readme += &std::fs::read_to_string(o.out.join(n).join("section.md"))?;
    }
    lightbake_scene::write_atomic(&o.out.join("README.md"), readme.as_bytes())?;
    Ok(sections.concat())
}

/// The machine the times were taken on: CPU model and logical cores.
fn hardware() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    format!("{model}, {cores} logical cores")
}

/// The commit the sweep ran at (`git rev-parse --short HEAD`), `+dirty` with local changes.
fn commit() -> String {
    let run =
        |args: &[&str]| Command::new("git").args(args).output().ok().filter(|o| o.status.success());
    let Some(head) = run(&["rev-parse", "--short", "HEAD"]) else {
        return "unknown".into();
    };
    let mut c = String::from_utf8_lossy(&head.stdout).trim().to_string();
    if run(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|o| !o.stdout.is_empty())
    {
        c.push_str("+dirty");
    }
    c
}

/// What the plot and its Pareto front show: the error against the truth, at least its standard
/// error (an estimate at 0 says only "below the reference's noise") so the log axis holds it.
fn plotted(r: &Row) -> f64 {
    r.truth.rel_rmse.max(r.truth.standard_error).max(1e-6)
}

/// Pareto front: rows not beaten in both time and error by another.
fn pareto(rows: &[Row]) -> Vec<usize> {
    (0..rows.len())
        .filter(|&i| {
            !rows.iter().any(|r| {
                r.seconds <= rows[i].seconds
                    && plotted(r) < plotted(&rows[i])
                    && (r.seconds < rows[i].seconds || plotted(r) < plotted(&rows[i]))
            })
        })
        .collect()
}

fn font() -> Option<&'static [u8]> {
    for p in [
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
    ] {
        if let Ok(b) = std::fs::read(p) {
            return Some(Box::leak(b.into_boxed_slice()));
        }
    }
    None
}

fn plot(dir: &Path, name: &str, rows: &[Row]) -> Result<()> {
    use plotters::prelude::*;
    static REGISTER: std::sync::Once = std::sync::Once::new();
    let have_font = font().is_some();
    REGISTER.call_once(|| {
        if let Some(f) = font() {
            let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, f);
        }
    });
    draw(SVGBackend::new(&dir.join("plot.svg"), (900, 600)).into_drawing_area(), name, rows)?;
    if have_font {
        draw(
            BitMapBackend::new(&dir.join("plot.png"), (900, 600)).into_drawing_area(),
            name,
            rows,
        )?;
    } else {
        eprintln!("warning: no DejaVu font found; wrote only {}", dir.join("plot.svg").display());
    }
    Ok(())
}

fn draw<DB: plotters::prelude::DrawingBackend>(
    root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    name: &str,
    rows: &[Row],
) -> Result<()> {
    use plotters::prelude::*;
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let (tmin, tmax) =
        rows.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(r.seconds), b.max(r.seconds)));
    let (emin, emax) = rows
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(plotted(r)), b.max(plotted(r))));
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{name}: render error against the truth vs bake time"), ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(
            (tmin * 0.8..tmax * 1.25).log_scale(),
            (emin * 0.8..emax * 1.25).log_scale(),
        )
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    chart
        .configure_mesh()
        .x_desc("bake time (s)")
        .y_desc("relative RMSE vs truth (Mitsuba, its noise taken out)")
        .draw()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut labels: Vec<String> = rows.iter().map(label).collect();
    labels.dedup();
    let mut seen = Vec::new();
    for l in labels {
        if seen.contains(&l) {
            continue;
        }
        seen.push(l.clone());
        let color = Palette99::pick(seen.len()).to_rgba();
        let mut pts: Vec<(f64, f64)> =
            rows.iter().filter(|r| label(r) == l).map(|r| (r.seconds, plotted(r))).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?
            .label(l)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    }
    let front: Vec<(f64, f64)> =
        pareto(rows).into_iter().map(|i| (rows[i].seconds, plotted(&rows[i]))).collect();
    chart
        .draw_series(front.iter().map(|p| Cross::new(*p, 7, BLACK.stroke_width(2))))
        .map_err(|e| anyhow::anyhow!("{e:?}"))?
        .label("Pareto front")
        .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    root.present().map_err(|e| anyhow::anyhow!("{e:?}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folded_normal_mean_matches_its_limits_and_a_quadrature() {
        // No noise: |d|. No offset: s sqrt(2/pi).
        assert!((folded_normal_mean(0.0, -0.3) - 0.3).abs() < 1e-12);
        assert!(
            (folded_normal_mean(2.0, 0.0) - 2.0 * (2.0 / std::f64::consts::PI).sqrt()).abs() < 1e-6
        );
        // Against a midpoint-rule integral of |x - d| phi(x).
        let (s, d) = (0.7f64, 0.4f64);
        let n = 200_000;
        let (lo, hi) = (-10.0 * s, 10.0 * s);
        let h = (hi - lo) / n as f64;
        let num: f64 = (0..n)
            .map(|i| {
                let x = lo + (i as f64 + 0.5) * h;
                (x - d).abs() * (-x * x / (2.0 * s * s)).exp()
                    / (s * (2.0 * std::f64::consts::PI).sqrt())
                    * h
            })
            .sum();
        assert!(
            (folded_normal_mean(s, d) - num).abs() < 1e-6,
            "{} vs {num}",
            folded_normal_mean(s, d)
        );
    }
}

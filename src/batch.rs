//! Batch baking: several scenes (or a manifest) in one job, incremental by input hash, sharded
//! for job arrays, with a summary table and a non-zero exit when any scene failed while every
//! other scene still completes.

use crate::choices::*;
use anyhow::{bail, Context, Result};
use lightbake_geometry::unwrap::Density;
use lightbake_solver::bake::{bake, BakeOptions};
use lightbake_solver::integrator::Hooks;
use lightbake_solver::progress::{stage, Progress};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// `bounces` in a manifest: a number or `"auto"`.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum Bounces {
    /// A fixed count.
    N(u32),
    /// `"auto"`.
    Auto(String),
}

/// Bake settings; every field optional so that layers (built-in defaults, command line,
/// manifest defaults, per-scene entries) override each other field by field.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// draft, medium, high or reference.
    pub quality: Option<QualityChoice>,
    /// Samples per texel.
    pub samples: Option<u32>,
    /// Adaptive target error.
    pub target_error: Option<f32>,
    /// Texels per metre.
    pub texels_per_unit: Option<f32>,
    /// Texel budget.
    pub texel_budget: Option<u64>,
    /// Largest page.
    pub max_atlas: Option<u32>,
    /// Padding, texels.
    pub padding: Option<u32>,
    /// Bounces.
    pub bounces: Option<Bounces>,
    /// path or radiosity.
    pub solver: Option<SolverChoice>,
    /// Seed.
    pub seed: Option<u64>,
    /// Constant sky radiance.
    pub sky: Option<[f32; 3]>,
    /// Sky map (EXR).
    pub sky_map: Option<PathBuf>,
    /// texture, vertex or both.
    pub mode: Option<ModeChoice>,
    /// Palette deduplication tolerance.
    pub dedup_tolerance: Option<f32>,
    /// Under a target error, keep the texel density as asked (do not raise it).
    pub fixed_density: Option<bool>,
    /// auto, on or off.
    pub denoise: Option<DenoiseChoice>,
    /// stitch or off.
    pub seams: Option<SeamsChoice>,
    /// fold or clip.
    pub normal_lobe: Option<NormalLobeChoice>,
    /// srgb or rgbm.
    pub png_encoding: Option<PngEncodingChoice>,
    /// auto, none, sh or dominant.
    pub directional: Option<DirectionalChoice>,
}

impl Settings {
    /// `over`'s fields where set, else ours.
    pub fn merge(&self, over: &Settings) -> Settings {
        Settings {
            quality: over.quality.or(self.quality),
            samples: over.samples.or(self.samples),
            target_error: over.target_error.or(self.target_error),
            texels_per_unit: over.texels_per_unit.or(self.texels_per_unit),
            texel_budget: over.texel_budget.or(self.texel_budget),
            max_atlas: over.max_atlas.or(self.max_atlas),
            padding: over.padding.or(self.padding),
            bounces: over.bounces.clone().or(self.bounces.clone()),
            solver: over.solver.or(self.solver),
            seed: over.seed.or(self.seed),
            sky: over.sky.or(self.sky),
            sky_map: over.sky_map.clone().or(self.sky_map.clone()),
            mode: over.mode.or(self.mode),
            dedup_tolerance: over.dedup_tolerance.or(self.dedup_tolerance),
            fixed_density: over.fixed_density.or(self.fixed_density),
            denoise: over.denoise.or(self.denoise),
            seams: over.seams.or(self.seams),
            normal_lobe: over.normal_lobe.or(self.normal_lobe),
            png_encoding: over.png_encoding.or(self.png_encoding),
            directional: over.directional.or(self.directional),
        }
    }

    /// Validated solver options.
    pub fn to_options(&self) -> Result<BakeOptions> {
        let mut o = BakeOptions::default();
        if let Some(q) = self.quality {
            o.quality = q.into();
        }
        o.samples = self.samples;
        if let Some(e) = self.target_error {
            if !(e.is_finite() && e > 0.0 && e < 1.0) {
                bail!("target error must be in (0, 1), got {e}");
            }
            o.target_error = Some(e);
        }
        o.density = match (self.texels_per_unit, self.texel_budget) {
            (Some(t), _) if !(t.is_finite() && t > 0.0) => {
                bail!("texels per unit must be a positive number, got {t}")
            }
            (Some(t), _) => Density::TexelsPerUnit(t),
            (None, Some(0)) => bail!("the texel budget must be positive"),
            (None, Some(b)) => Density::TexelBudget(b),
            (None, None) => Density::default(),
        };
        if let Some(m) = self.max_atlas {
            if m < 16 {
                bail!("--max-atlas (max_atlas) {m} is too small: a light-map page needs at least 16x16 texels");
            }
            o.max_atlas = m;
        }
        if let Some(p) = self.padding {
            o.padding = p;
        }
        o.bounces = match &self.bounces {
            None => None,
            Some(Bounces::N(n)) => Some(*n),
            Some(Bounces::Auto(s)) if s == "auto" => None,
            Some(Bounces::Auto(s)) => Some(
                s.parse::<u32>()
                    .with_context(|| format!("bounces must be a number or `auto`, got {s:?}"))?,
            ),
        };
        if let Some(s) = self.solver {
            o.solver = s.into();
        }
        if let Some(s) = self.seed {
            o.seed = s;
        }
        if let Some(c) = self.sky {
            if c.iter().any(|x| !x.is_finite() || *x < 0.0) {
                bail!("sky radiance must be finite and non-negative, got {c:?}");
            }
            o.sky = Some(glam::Vec3::from_array(c));
        }
        if let Some(m) = self.mode {
            o.mode = m.into();
        }
        if let Some(t) = self.dedup_tolerance {
            if !(t.is_finite() && (0.0..1.0).contains(&t)) {
                bail!("dedup tolerance must be in [0, 1), got {t}");
            }
            o.dedup_tolerance = Some(t);
        }
        if let Some(p) = &self.sky_map {
            o.sky_map = Some(std::sync::Arc::new(lightbake_solver::trace::sky::EnvMap::load(p)?));
        }
        if let Some(f) = self.fixed_density {
            o.adapt_density = !f;
        }
        if let Some(d) = self.denoise {
            o.denoise = d.into();
        }
        if let Some(d) = self.seams {
            o.stitch_seams = d == SeamsChoice::Stitch;
        }
        if let Some(d) = self.normal_lobe {
            o.normal_lobe = d.into();
        }
        if let Some(d) = self.png_encoding {
            o.png_encoding = d.into();
        }
        if let Some(d) = self.directional {
            o.directional = d.mode();
        }
        Ok(o)
    }
}

/// One scene of a batch.
#[derive(Clone, Debug)]
pub struct Job {
    /// The scene file.
    pub scene: PathBuf,
    /// Its output folder.
    pub out: PathBuf,
    /// Its settings (all layers merged).
    pub settings: Settings,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestEntry {
    path: PathBuf,
    out: Option<PathBuf>,
    #[serde(flatten)]
    settings: Settings,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Manifest {
    #[serde(default)]
    defaults: Settings,
    #[serde(default)]
    scene: Vec<ManifestEntry>,
}

/// Reads a manifest; scene paths are relative to its folder. Each scene's output goes to
/// `out/<entry.out or file stem>`.
pub fn read_manifest(path: &Path, base: &Settings, out: &Path) -> Result<Vec<Job>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read manifest", path.display()))?;
    let m: Manifest =
        toml::from_str(&text).with_context(|| format!("{}: invalid manifest", path.display()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let defaults = base.merge(&m.defaults);
    Ok(m.scene
        .into_iter()
        .map(|e| {
            let scene = dir.join(&e.path);
            let name = e
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from(scene.file_stem().unwrap_or_default()));
            Job { out: out.join(name), settings: defaults.merge(&e.settings), scene }
        })
        .collect())
}

/// Parses `I/N`, where I may be `auto` (from `JOB_COMPLETION_INDEX` or `SLURM_ARRAY_TASK_ID`).
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').with_context(|| format!("--shard wants I/N, got {s:?}"))?;
    let n: usize = n.parse().with_context(|| format!("--shard: bad count in {s:?}"))?;
    let i: usize = if i == "auto" {
        let v = std::env::var("JOB_COMPLETION_INDEX")
            .or_else(|_| std::env::var("SLURM_ARRAY_TASK_ID"))
            .context(
                "--shard auto/N: neither JOB_COMPLETION_INDEX nor SLURM_ARRAY_TASK_ID is set",
            )?;
        v.trim().parse().with_context(|| format!("shard index {v:?} is not a number"))?
    } else {
        i.parse().with_context(|| format!("--shard: bad index in {s:?}"))?
    };
    if n == 0 || i >= n {
        bail!("--shard {i}/{n}: the index must be below the count");
    }
    Ok((i, n))
}

/// A deterministic share of the jobs: sorted by scene path, every N-th from I.
pub fn shard(mut jobs: Vec<Job>, i: usize, n: usize) -> Vec<Job> {
    jobs.sort_by(|a, b| a.scene.cmp(&b.scene).then(a.out.cmp(&b.out)));
    jobs.into_iter().enumerate().filter(|(k, _)| k % n == i).map(|(_, j)| j).collect()
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x100_0000_01b3);
    }
}

/// Hash of everything a bake depends on: the scene file, every file it references by URI,
/// the settings, and the lightbake version.
pub fn input_hash(job: &Job) -> Result<String> {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let bytes = std::fs::read(&job.scene)
        .with_context(|| format!("{}: cannot read", job.scene.display()))?;
    fnv(&mut h, &bytes);
    if let Ok(g) = gltf::Gltf::from_slice_without_validation(&bytes) {
        let dir = job.scene.parent().unwrap_or(Path::new("."));
        let json = g.document.as_json();
        let uris = json
            .buffers
            .iter()
            .filter_map(|b| b.uri.clone())
            .chain(json.images.iter().filter_map(|i| i.uri.clone()));
        for uri in uris {
            if !uri.starts_with("data:") {
                if let Ok(b) = std::fs::read(dir.join(&uri)) {
                    fnv(&mut h, &b);
                }
            }
        }
    }
    if let Some(p) = &job.settings.sky_map {
        fnv(&mut h, &std::fs::read(p).unwrap_or_default());
    }
    fnv(&mut h, format!("{:?} {}", job.settings, env!("CARGO_PKG_VERSION")).as_bytes());
    // The build too: a rebuilt binary of the same version (a changed denoiser, say) must not
    // skip the rebake.
    fnv(&mut h, &build_id());
    Ok(format!("{h:016x}"))
}

/// A fingerprint of the running executable: its bytes, hashed once per process (about 20 ms
/// for 20 MB); empty if it cannot be read.
fn build_id() -> Vec<u8> {
    static ID: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    ID.get_or_init(|| {
        let Ok(bytes) = std::env::current_exe().and_then(std::fs::read) else { return Vec::new() };
        let mut h = 0xcbf2_9ce4_8422_2325u64;
        fnv(&mut h, &bytes);
        h.to_le_bytes().to_vec()
    })
    .clone()
}

/// What happened to one scene.
pub struct Outcome {
    /// Scene file.
    pub scene: PathBuf,
    /// ok, skipped, FAILED or not started.
    pub status: String,
    /// Wall seconds.
    pub seconds: f64,
    /// Texels baked.
    pub texels: usize,
    /// Predicted relative L1 error of the light maps, total ([`lightbake_solver::bake::PredictedError`]).
    pub error: f64,
    /// Its noise part.
    pub noise: f64,
    /// Its resolution part.
    pub resolution: f64,
}

/// Runs the jobs one after another; a failing scene is reported and the batch goes on, an
/// interrupt stops it (finished scenes keep their outputs, the running one leaves its previous
/// result intact, since outputs are only written after a successful solve).
pub fn run(
    jobs: &[Job],
    force: bool,
    memory_limit: Option<u64>,
    page_shard: Option<(usize, usize)>,
    quiet: bool,
    cancel: &AtomicBool,
    console: &crate::progress::Console,
) -> Vec<Outcome> {
    let mut out = Vec::new();
    let progress: &dyn Progress = console;
    for (ji, job) in jobs.iter().enumerate() {
        console.scene_begin(ji, jobs.len(), &job.scene.display().to_string());
        if cancel.load(Ordering::SeqCst) {
            out.push(Outcome {
                scene: job.scene.clone(),
                status: "not started (interrupted)".into(),
                seconds: 0.0,
                texels: 0,
                error: 0.0,
                noise: 0.0,
                resolution: 0.0,
            });
            continue;
        }
        let t = std::time::Instant::now();
        let r = (|| -> Result<Outcome> {
            let hash = input_hash(job)?;
            // The stamp also names the page shard, so a folder that held another shard rebakes;
            // the report keeps the plain hash, which `merge` checks across shards.
            let stamped = match page_shard {
                Some((i, n)) => format!("{hash}-page-shard-{i}-of-{n}"),
                None => hash.clone(),
            };
            let stamp = job.out.join("inputs.hash");
            if !force
                && job.out.join("baked.gltf").exists()
                && std::fs::read_to_string(&stamp).ok().as_deref() == Some(stamped.as_str())
            {
                return Ok(Outcome {
                    scene: job.scene.clone(),
                    status: "skipped (unchanged)".into(),
                    seconds: t.elapsed().as_secs_f64(),
                    texels: 0,
                    error: 0.0,
                    noise: 0.0,
                    resolution: 0.0,
                });
            }
            let mut opts = job.settings.to_options()?;
            opts.memory_limit = memory_limit;
            opts.page_shard = page_shard;
            let loaded = stage(progress, "load", 1, "files", || lightbake_scene::load(&job.scene))?;
            // A sky map the scene names (`scenes[0].extras.sky_map`, relative to the file),
            // unless the command line gave a sky.
            if let (None, None, Some(uri)) = (&opts.sky_map, opts.sky, &loaded.scene.sky_map) {
                let p = job.scene.parent().unwrap_or(Path::new(".")).join(uri);
                opts.sky_map = Some(std::sync::Arc::new(
                    lightbake_solver::trace::sky::EnvMap::load(&p).with_context(|| {
                        format!("the sky map {uri:?} named by {}", job.scene.display())
                    })?,
                ));
            }
            let hooks = Hooks { progress, cancel };
            let r = bake(&loaded.scene, &opts, &hooks)
                .with_context(|| format!("baking {}", job.scene.display()))?;
            let extra = serde_json::json!({
                "scene": job.scene.display().to_string(),
                "load_warnings": loaded.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
                "wall_seconds": t.elapsed().as_secs_f64(),
                "inputs_hash": hash,
            });
            stage(progress, "write", 1, "bakes", || {
                r.write(&loaded.scene, &opts, &job.out, extra)
            })?;
            lightbake_scene::write_atomic(&stamp, stamped.as_bytes())?;
            let (texels, invalid) = r.texel_stats();
            if !quiet {
                for w in r
                    .warnings
                    .iter()
                    .chain(loaded.warnings.iter().map(|w| w.to_string()).collect::<Vec<_>>().iter())
                {
                    console.line(format!("warning: {}: {w}", job.scene.display()));
                }
                console.line(format!(
                    "baked {} -> {}: {} pages, {texels} texels ({:.2}% invalid), {} bounces, {} rays",
                    job.scene.display(),
                    job.out.display(),
                    r.pages.len(),
                    invalid * 100.0,
                    r.bounces,
                    r.rays.total()
                ));
            }
            let e = r.predicted_error().1;
            Ok(Outcome {
                scene: job.scene.clone(),
                status: "ok".into(),
                seconds: t.elapsed().as_secs_f64(),
                texels,
                error: e.total,
                noise: e.noise,
                resolution: e.resolution,
            })
        })();
        console.scene_end();
        out.push(match r {
            Ok(o) => o,
            Err(e) => Outcome {
                scene: job.scene.clone(),
                status: format!("FAILED: {e:#}"),
                seconds: t.elapsed().as_secs_f64(),
                texels: 0,
                error: 0.0,
                noise: 0.0,
                resolution: 0.0,
            },
        });
    }
    out
}

/// The summary table.
pub fn summary(outcomes: &[Outcome]) -> String {
    let mut s = String::from("| scene | status | time s | texels | predicted error (noise, resolution) |\n| --- | --- | --- | --- | --- |\n");
    for o in outcomes {
        s.push_str(&format!(
            "| {} | {} | {:.2} | {} | {:.4} ({:.4}, {:.4}) |\n",
            o.scene.display(),
            o.status.replace('\n', " "),
            o.seconds,
            o.texels,
            o.error,
            o.noise,
            o.resolution
        ));
    }
    s
}

/// Half of the machine's memory (from /proc/meminfo), the default `--memory-limit`.
pub fn default_memory_limit() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kb: u64 = text
        .lines()
        .find(|l| l.starts_with("MemTotal:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some(kb * 1024 / 2)
}

/// Parses sizes like `512M`, `8G`, `1.5G` or plain bytes.
pub fn parse_size(s: &str) -> Result<u64> {
    let s = s.trim();
    let (num, mult) = match s.chars().last() {
        Some('K') | Some('k') => (&s[..s.len() - 1], 1u64 << 10),
        Some('M') | Some('m') => (&s[..s.len() - 1], 1 << 20),
        Some('G') | Some('g') => (&s[..s.len() - 1], 1 << 30),
        Some('T') | Some('t') => (&s[..s.len() - 1], 1 << 40),
        _ => (s, 1),
    };
    let v: f64 = num.parse().with_context(|| format!("bad size {s:?} (use e.g. 512M or 8G)"))?;
    if !(v.is_finite() && v > 0.0) {
        bail!("bad size {s:?}");
    }
    Ok((v * mult as f64) as u64)
}

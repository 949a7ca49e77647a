//! Every bundled scene against Mitsuba 3 references, both solvers, direct light only (`--bounces
//! 0` against `path` with `max_depth` 2) and full GI (against unlimited depth).
//!
//! Mitsuba is installed into `.venv` (project-local) if it is missing. References are cached in
//! `target/mitsuba-refs/` by a hash of the scene files, the render settings, the exporter's
//! source and the render script. The table is written to `target/mitsuba-report.md` (the test
//! script prints it). The test fails if any row's relative L1 after 4x4 downsampling exceeds
//! 1.5x the figure `tests/expected/mitsuba.toml` states for it (or the 5% bar), or its energy ratio
//! leaves 1 by more than 1% (2.5% on the normal-mapped scene, whose directional rows at a
//! sixteenth of the budget read up to 1.5% dark). The normal-mapped scene also runs each directional
//! mode at 1/16 of the budget, and the test holds them to issue 15's bars.

use std::path::{Path, PathBuf};
use std::process::Command;

const MITSUBA: &str = "mitsuba==3.9.1";
const SIZE: u32 = 128;
const REF_SPP: u32 = 512;
const BAR: f64 = 0.05;
/// The columns that name a row of tests/expected/mitsuba.toml (with `texels`).
const KEY: [&str; 6] = ["scene", "light", "solver", "denoise", "normal_lobe", "directional"];
/// The table's headers, in order (their slugs are the rows' keys).
const COLUMNS: [&str; 12] = [
    "scene",
    "light",
    "solver",
    "denoise",
    "normal lobe",
    "directional",
    "texels",
    "rel L1",
    "rel L1 4x4",
    "energy ratio",
    "bake s",
    "",
];
const EXPECTED_COMMENT: &str =
    "The Mitsuba 3 comparison (tests/mitsuba.rs): every bundled scene baked at --quality medium,
rendered at 128x128 with 64 spp and compared with a 512-spp Mitsuba `path` reference. The
test fails where a row's rel_l1_4x4 exceeds 1.5x the figure here or the 5% bar, or its
energy ratio leaves 1 by more than 1% (2.5% on textured). Written by
LIGHTBAKE_WRITE_EXPECTED=1 cargo test --release --test mitsuba; scripts/expected.py to-md mitsuba
renders docs/results/mitsuba.md from it.";

mod common;

fn round4(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

/// A row's key as text, for messages.
fn key_text(row: &toml::Table) -> String {
    let mut k: Vec<String> = KEY.iter().map(|c| row[*c].as_str().unwrap().to_string()).collect();
    k.push(row["texels"].to_string());
    k.join(" ")
}

/// One row of the markdown table.
fn row_markdown(row: &toml::Table) -> String {
    let f = |k: &str| common::num(row, k);
    format!(
        "| {} | {} | {:.4} | {:.4} | {:.4} | {:.2} | {} |",
        KEY.iter().map(|c| row[*c].as_str().unwrap()).collect::<Vec<_>>().join(" | "),
        row["texels"],
        f("rel_l1"),
        f("rel_l1_4x4"),
        f("energy_ratio"),
        f("bake_s"),
        row["status"].as_str().unwrap()
    )
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The project-local Python with Mitsuba, installed on first use. Once per test process: the
/// tests of this file run on parallel threads, and two `python3 -m venv` into one folder at
/// once fail (a clean clone's CI run lost that race).
fn python() -> PathBuf {
    static PY: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    PY.get_or_init(|| {
        let venv = root().join(".venv");
        let py = venv.join("bin/python");
        let ok = py.exists()
            && Command::new(&py)
                .args(["-c", "import mitsuba"])
                .status()
                .map(|s| s.success())
                .unwrap_or(false);
        if !ok {
            let st = Command::new("python3")
                .args(["-m", "venv"])
                .arg(&venv)
                .status()
                .expect("python3 -m venv");
            assert!(st.success(), "creating {} failed", venv.display());
            let st = Command::new(&py)
                .args(["-m", "pip", "install", "--quiet", MITSUBA])
                .status()
                .expect("pip install mitsuba");
            assert!(st.success(), "pip install {MITSUBA} failed");
        }
        py
    })
    .clone()
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x100_0000_01b3);
    }
}

fn lightbake(args: &[&str]) {
    let o =
        Command::new(env!("CARGO_BIN_EXE_lightbake")).args(args).output().expect("run lightbake");
    assert!(o.status.success(), "lightbake {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

fn reference(py: &Path, scene: &Path, max_depth: i32, work: &Path) -> PathBuf {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    fnv(&mut h, &std::fs::read(scene).unwrap());
    let bin = scene.with_extension("bin");
    if bin.exists() {
        fnv(&mut h, &std::fs::read(&bin).unwrap());
    }
    fnv(
        &mut h,
        format!("{SIZE} {REF_SPP} {max_depth} {MITSUBA} {}", env!("CARGO_PKG_VERSION")).as_bytes(),
    );
    // The exporter and the render script decide what the reference shows: a change to either
    // renders it again.
    fnv(&mut h, include_str!("../crates/scene/src/mitsuba.rs").as_bytes());
    fnv(&mut h, include_str!("mitsuba_render.py").as_bytes());
    let cache = root().join("target/mitsuba-refs");
    std::fs::create_dir_all(&cache).unwrap();
    let out = cache.join(format!("{h:016x}.exr"));
    if !out.exists() {
        let dir = work.join(format!("mts-{max_depth}"));
        let s = SIZE.to_string();
        let spp = REF_SPP.to_string();
        let depth = max_depth.to_string();
        lightbake(&[
            "export-mitsuba",
            scene.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--width",
            &s,
            "--height",
            &s,
            "--spp",
            &spp,
            "--max-depth",
            &depth,
        ]);
        let tmp = out.with_extension("tmp.exr");
        let st = Command::new(py)
            .arg(root().join("tests/mitsuba_render.py"))
            .arg(dir.join("scene.xml"))
            .arg(&tmp)
            .status()
            .unwrap();
        assert!(st.success(), "mitsuba render of {} failed", scene.display());
        std::fs::rename(&tmp, &out).unwrap();
    }
    out
}

#[test]
fn bundled_scenes_match_mitsuba_references() {
    let py = python();
    let work = std::env::temp_dir().join(format!("lb-mitsuba-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    // Textured, path, denoised, clip: (light, directional, budget, rel L1, rel L1 4x4).
    let mut directional_rows: Vec<(&str, String, String, f64, f64)> = Vec::new();
    for name in ["cornell_box", "sunroom", "instances", "textured", "palette", "cutouts"] {
        let scene = root().join("scenes").join(format!("{name}.gltf"));
        for (mode, bounces, depth) in [("direct", "0", 2), ("full GI", "auto", -1)] {
            let wdir = work.join(name).join(mode.replace(' ', "_"));
            let reference = reference(&py, &scene, depth, &wdir);
            // The denoiser is on by default; the raw path-traced maps are measured beside it.
            // Mitsuba's normal-mapped diffuse BSDF drops the part of the shading lobe that
            // points into the surface: the normal-mapped scene is compared under the same
            // convention (`--normal-lobe clip`), and the default (fold, energy-conserving) is
            // measured beside it, outside the bar (it is brighter by design: README).
            // The normal-mapped scene also runs each directional mode (issue 15: `auto` is sh
            // there), at the budget of every row and at 1/16 of it, where a light-map texel
            // holds many of the normal map's bumps and only a directional map can show them.
            let mut runs: Vec<(&str, &str, &str, &str, &str)> = vec![
                ("path", "on", "clip", "auto", "65536"),
                ("path", "off", "clip", "auto", "65536"),
                ("radiosity", "on", "clip", "auto", "65536"),
            ];
            if name == "textured" {
                runs.push(("path", "on", "fold", "auto", "65536"));
                for (d, b) in [
                    ("none", "65536"),
                    ("dominant", "65536"),
                    ("none", "4096"),
                    ("sh", "4096"),
                    ("dominant", "4096"),
                ] {
                    runs.push(("path", "on", "clip", d, b));
                }
            } else {
                runs.iter_mut().for_each(|r| r.2 = "fold");
            }
            for (solver, denoise, lobe, directional, budget) in runs {
                if bounces == "0" && solver == "radiosity" {
                    continue; // Direct light is the same code for both solvers.
                }
                let out = wdir.join(format!("{solver}-{denoise}-{lobe}-{directional}-{budget}"));
                let t = std::time::Instant::now();
                lightbake(&[
                    "bake",
                    scene.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                    "--quality",
                    "medium",
                    "--texel-budget",
                    budget,
                    "--bounces",
                    bounces,
                    "--solver",
                    solver,
                    "--denoise",
                    denoise,
                    "--normal-lobe",
                    lobe,
                    "--directional",
                    directional,
                    "--quiet",
                ]);
                let secs = t.elapsed().as_secs_f64();
                let report: serde_json::Value = serde_json::from_str(
                    &std::fs::read_to_string(out.join("report.json")).unwrap(),
                )
                .unwrap();
                let used = report["settings"]["directional"].as_str().unwrap().to_string();
                let img = out.join("view.exr");
                let s = SIZE.to_string();
                lightbake(&[
                    "render",
                    out.join("baked.gltf").to_str().unwrap(),
                    "--out",
                    img.to_str().unwrap(),
                    "--width",
                    &s,
                    "--height",
                    &s,
                    "--spp",
                    "64",
                ]);
                let (w, h, t_img) = lightbake_solver::lightmap::files::read_exr(&img).unwrap();
                let (_, _, r_img) =
                    lightbake_solver::lightmap::files::read_exr(&reference).unwrap();
                let m = lightbake_solver::estimate::compare::compare(w, h, &t_img, &r_img).unwrap();
                // The folded lobe on the normal-mapped scene is not Mitsuba's convention: shown,
                // not held to the bar.
                let held = !(name == "textured" && lobe == "fold");
                let pass = !held || m.rel_l1_down4 <= BAR;
                let mut row = toml::Table::new();
                for (k, v) in KEY.iter().zip([name, mode, solver, denoise, lobe, &used]) {
                    row.insert(k.to_string(), v.into());
                }
                row.insert("texels".into(), budget.parse::<i64>().unwrap().into());
                row.insert("rel_l1".into(), round4(m.rel_l1).into());
                row.insert("rel_l1_4x4".into(), round4(m.rel_l1_down4).into());
                row.insert("energy_ratio".into(), round4(m.energy_ratio).into());
                row.insert("bake_s".into(), ((secs * 100.0).round() / 100.0).into());
                let status = if !held {
                    "shown"
                } else if pass {
                    "ok"
                } else {
                    "FAIL"
                };
                row.insert("status".into(), status.into());
                rows.push(row);
                if name == "textured" && lobe == "clip" && solver == "path" && denoise == "on" {
                    directional_rows.push((
                        mode,
                        used.clone(),
                        budget.to_string(),
                        m.rel_l1,
                        m.rel_l1_down4,
                    ));
                }
                if !pass {
                    failures.push(format!("{name} {mode} {solver} denoise {denoise} directional {used} budget {budget}: {:.4}", m.rel_l1_down4));
                }
            }
        }
    }
    // Issue 15's bars on the normal-mapped scene, per light setting: at 1/16 of the budget the
    // better directional mode has at most half the plain map's full-resolution error; at the
    // budget the default (sh) is no worse than the plain map (full resolution; 10% after 4x4,
    // where the bumps average out and both are within noise of each other).
    for mode in ["direct", "full GI"] {
        let get = |d: &str, b: &str| {
            directional_rows
                .iter()
                .find(|r| r.0 == mode && r.1 == d && r.2 == b)
                .map(|r| (r.3, r.4))
                .unwrap_or_else(|| panic!("no textured {mode} row for {d} at {b}"))
        };
        let (plain_small, sh_small, dom_small) =
            (get("none", "4096"), get("sh", "4096"), get("dominant", "4096"));
        let best = sh_small.0.min(dom_small.0);
        if best > 0.5 * plain_small.0 {
            failures.push(format!("textured {mode} at 4096 texels: best directional {best:.4} over half the plain map's {:.4}", plain_small.0));
        }
        let (plain, sh) = (get("none", "65536"), get("sh", "65536"));
        if sh.0 > plain.0 || sh.1 > 1.1 * plain.1 {
            failures.push(format!("textured {mode} at 65536 texels: sh {:.4} / {:.4} (4x4) worse than the plain map's {:.4} / {:.4}", sh.0, sh.1, plain.0, plain.1));
        }
    }
    let table = format!(
        "Mitsuba 3 comparison ({SIZE}x{SIZE}, reference {REF_SPP} spp, bake --quality medium --texel-budget as stated, render 64 spp; bar {BAR} on relative L1 after 4x4 downsampling)\n\n| scene | light | solver | denoise | normal lobe | directional | texels | rel L1 | rel L1 4x4 | energy ratio | bake s | |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n{}\n",
        rows.iter().map(row_markdown).collect::<Vec<_>>().join("\n")
    );
    std::fs::write(root().join("target/mitsuba-report.md"), &table).unwrap();
    eprintln!("{table}");
    common::write_expected(
        "mitsuba",
        EXPECTED_COMMENT,
        "cargo test --release --test mitsuba",
        &COLUMNS,
        &rows,
    );
    let _ = std::fs::remove_dir_all(&work);
    assert!(failures.is_empty(), "over the bar: {failures:?}");
    // tests/expected/mitsuba.toml states every row: each measured figure stays within 1.5x of
    // it (the bake and the render are seeded, so only a change in the code moves them), and it
    // lists no row the test does not measure.
    let stated = common::expected_rows("mitsuba");
    let mut missing = Vec::new();
    for row in &rows {
        let same = |s: &&toml::Table| {
            KEY.iter().chain(["texels"].iter()).all(|k| s.get(*k) == row.get(*k))
        };
        let Some(s) = stated.iter().find(same) else {
            missing.push(key_text(row));
            continue;
        };
        let (got, want) = (common::num(row, "rel_l1_4x4"), common::num(s, "rel_l1_4x4"));
        let energy = common::num(row, "energy_ratio");
        let scene = row["scene"].as_str().unwrap();
        // The normal-mapped scene's directional rows at 4096 texels read up to 1.5% dark (a
        // texel holds many bumps there); every other row within 1%.
        let energy_tol = if scene == "textured" { 0.025 } else { 0.01 };
        if row["status"].as_str() == Some("shown") {
            continue; // shown beside the bar, not held to Mitsuba's convention
        }
        if got > 1.5 * want {
            failures.push(format!(
                "{}: rel L1 4x4 {got:.4} over 1.5x the expected {want:.4}",
                key_text(row)
            ));
        }
        if (energy - 1.0).abs() > energy_tol {
            failures.push(format!(
                "{}: energy ratio {energy:.4} beyond 1 +- {energy_tol}",
                key_text(row)
            ));
        }
    }
    assert!(missing.is_empty(), "rows tests/expected/mitsuba.toml does not state: {missing:?}");
    assert_eq!(
        stated.len(),
        rows.len(),
        "tests/expected/mitsuba.toml states rows the test no longer measures"
    );
    assert!(failures.is_empty(), "{failures:?}");
}

/// The exporter's spot light against glTF's falloff, in closed form: a spot 2 m above a white
/// plane, pointing down, inner cone 0.3 rad, outer 0.6 rad (a penumbra 0.75 m wide on the
/// plane), direct light only, seen from 6 m straight above. Each pixel's radiance is
/// `(1 / pi) I t(cos)^2 cos / d^2` (glTF's squared ramp `t`, linear in the cosine between the
/// cones), read at the pixel's centre. With Mitsuba's own spot falloff (linear in angle, the
/// exporter's old mapping) the reference read 17% off over the image and 39% in the penumbra;
/// the exporter now projects glTF's profile as the spot's texture (measured 0.37% / 0.68%).
#[test]
fn the_exported_spot_light_follows_gltf_falloff() {
    use glam::{Mat4, Vec2, Vec3, Vec4};
    use lightbake_scene::*;
    let py = python();
    let dir = std::env::temp_dir().join(format!("lb-mitsuba-spot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut scene = Scene::default();
    scene.materials.push(Material { base_color_factor: Vec4::ONE, ..Default::default() });
    let c = [
        Vec3::new(-4.0, 0.0, -4.0),
        Vec3::new(-4.0, 0.0, 4.0),
        Vec3::new(4.0, 0.0, 4.0),
        Vec3::new(4.0, 0.0, -4.0),
    ];
    scene.meshes.push(Mesh {
        name: "plane".into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions: c.to_vec(),
        normals: vec![Vec3::Y; 4],
        tangents: None,
        uv0: Some(vec![Vec2::ZERO; 4]),
        uv1: None,
        colors: None,
        indices: vec![0, 1, 2, 0, 2, 3],
        material: MaterialId(0),
        lightmap: None,
        lightmap_directional: None,
    });
    scene.instances.push(
        Instance::new(&scene.meshes[0], MeshId(0), 0, "plane".into(), Mat4::IDENTITY).unwrap(),
    );
    let (inner, outer, intensity, height) = (0.3f32, 0.6f32, 10.0f32, 2.0f32);
    scene.lights.push(Light {
        name: "spot".into(),
        kind: LightKind::Spot { inner_cone_angle: inner, outer_cone_angle: outer },
        color: Vec3::ONE,
        intensity,
        range: None,
        position: Vec3::new(0.0, height, 0.0),
        direction: -Vec3::Y,
        node: 0,
    });
    // Camera 6 m up looking down -Y (its -Z), its up along world -Z; 3.2 m across.
    let (cam_h, half) = (6.0f32, 1.6f32);
    let world_from_camera = Mat4::from_translation(Vec3::new(0.0, cam_h, 0.0))
        * Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    scene.cameras.push(Camera {
        name: "top".into(),
        yfov: 2.0 * (half / cam_h).atan(),
        aspect_ratio: Some(1.0),
        znear: 0.1,
        zfar: None,
        world_from_camera,
        node: 0,
    });
    let n = 64u32;
    lightbake_scene::export_mitsuba(
        &scene,
        &dir,
        &MitsubaOptions { width: n, height: n, spp: 64, max_depth: 2, ..Default::default() },
    )
    .unwrap();
    let img = dir.join("spot.exr");
    let st = Command::new(&py)
        .arg(root().join("tests/mitsuba_render.py"))
        .arg(dir.join("scene.xml"))
        .arg(&img)
        .status()
        .unwrap();
    assert!(st.success(), "mitsuba render failed");
    let (w, h, m) = lightbake_solver::lightmap::files::read_exr(&img).unwrap();
    assert_eq!((w, h), (n, n));
    let (mut num, mut den, mut pnum, mut pden) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for j in 0..n {
        for i in 0..n {
            // Pixel centre -> camera ray (x, y, -1) * tan -> world (x, -1, -y): the plane point.
            let x = (2.0 * (i as f32 + 0.5) / n as f32 - 1.0) * half;
            let z = -(1.0 - 2.0 * (j as f32 + 0.5) / n as f32) * half;
            let r2 = x * x + z * z;
            let d2 = height * height + r2;
            let cos = height / d2.sqrt();
            let want = (intensity * spot_attenuation(cos, inner, outer) * cos
                / d2
                / std::f32::consts::PI) as f64;
            let got = m[(j * n + i) as usize].y as f64;
            num += (got - want).abs();
            den += want;
            let r = r2.sqrt();
            // The penumbra, a pixel's width inside its borders.
            if r > height * inner.tan() + 0.05 && r < height * outer.tan() - 0.05 {
                pnum += (got - want).abs();
                pden += want;
            }
        }
    }
    let (all, pen) = (num / den, pnum / pden);
    eprintln!(
        "spot against glTF's falloff: rel L1 {all:.5} over the image, {pen:.5} in the penumbra"
    );
    let _ = std::fs::remove_dir_all(&dir);
    // Direct light from a point with a pixel's box filter: what is left is the curvature of the
    // profile across a pixel (5 cm, against the centre value) and across a texel of the
    // 1024-texel profile, and Mitsuba's jitter noise: each well under 1%.
    assert!(
        all < 0.01 && pen < 0.01,
        "Mitsuba's spot reads {all:.4} / {pen:.4} (penumbra) off glTF's falloff"
    );
}

//! Palette deduplication and vertex light maps end to end, on the bundled storage yard of 48
//! identical crates.

use std::path::PathBuf;
use std::process::Command;

mod common;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn lightbake(args: &[&str]) {
    let o =
        Command::new(env!("CARGO_BIN_EXE_lightbake")).args(args).output().expect("run lightbake");
    assert!(o.status.success(), "lightbake {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

fn report(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap()
}

#[test]
fn deduplicated_yard_renders_within_tolerance_and_saves_memory() {
    let dir = std::env::temp_dir().join(format!("lb-palette-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = root().join("scenes/palette.gltf");
    let (plain, dedup) = (dir.join("plain"), dir.join("dedup"));
    let common = ["--samples", "64", "--texel-budget", "32768", "--quiet"];
    let mut a = vec!["bake", scene.to_str().unwrap(), "--out", plain.to_str().unwrap()];
    a.extend(common);
    lightbake(&a);
    let mut b = vec![
        "bake",
        scene.to_str().unwrap(),
        "--out",
        dedup.to_str().unwrap(),
        "--dedup-tolerance",
        "0.1",
    ];
    b.extend(common);
    lightbake(&b);
    let d = &report(&dedup)["dedup"];
    eprintln!("dedup: {d}");
    assert!(
        d["blocks_after"].as_u64().unwrap() < d["blocks_before"].as_u64().unwrap() / 2,
        "most crates own no texels (their charts read others' or constant cells): {d}"
    );
    assert!(
        d["bytes_after"].as_u64().unwrap() < d["bytes_before"].as_u64().unwrap(),
        "the atlas shrinks: {d}"
    );
    assert!(d["texels_after"].as_u64().unwrap() < d["texels_before"].as_u64().unwrap());
    // Renders of the two bakes agree within the tolerance.
    for o in [&plain, &dedup] {
        lightbake(&[
            "render",
            o.join("baked.gltf").to_str().unwrap(),
            "--out",
            o.join("view.exr").to_str().unwrap(),
            "--width",
            "96",
            "--height",
            "96",
            "--spp",
            "16",
        ]);
    }
    let (w, h, t) = lightbake_solver::lightmap::files::read_exr(&dedup.join("view.exr")).unwrap();
    let (_, _, r) = lightbake_solver::lightmap::files::read_exr(&plain.join("view.exr")).unwrap();
    let m = lightbake_solver::estimate::compare::compare(w, h, &t, &r).unwrap();
    eprintln!("dedup vs plain render: {m:?}");
    // Measured: 0.35% relative L1 (0.16% after 4x4), energy 1.0005. The tolerance (0.1) bounds
    // each merged texel; the crates that merge are lit alike, so the render moves far less:
    // 1% and 0.5% of the energy hold that with margin and fail a block bound to the wrong
    // crate or a lost page.
    assert!(m.rel_l1 < 0.01 && (m.energy_ratio - 1.0).abs() < 0.005, "{m:?}");
    // The deduplicated glTF round-trips: it loads, every crate has light-map UVs on an existing
    // page, and crates that share a block have identical TEXCOORD_1.
    let l = lightbake_scene::load(&dedup.join("baked.gltf")).unwrap();
    let mut shared = 0;
    let crates: Vec<&lightbake_scene::Instance> =
        l.scene.instances.iter().filter(|i| i.name.starts_with("crate")).collect();
    for (k, a) in crates.iter().enumerate() {
        let ma = &l.scene.meshes[a.mesh.0];
        assert!(ma.uv1.is_some() && ma.lightmap.is_some());
        assert!(dedup.join(ma.lightmap.as_ref().unwrap()).exists());
        if crates[..k].iter().any(|b| {
            l.scene.meshes[b.mesh.0].uv1 == ma.uv1
                && l.scene.meshes[b.mesh.0].lightmap == ma.lightmap
        }) {
            shared += 1;
        }
    }
    assert!(shared > crates.len() / 2, "{shared} of {} crates reuse another's block", crates.len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn vertex_light_maps_match_the_analytic_sky_and_go_into_color_0() {
    // The yard's ground plane, direct light only (bounces 0: sky and sun): its corner vertices,
    // far from every crate, read the open-plane answer E / pi.
    let dir = std::env::temp_dir().join(format!("lb-vertex-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = root().join("scenes/palette.gltf");
    lightbake(&[
        "bake",
        scene.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--mode",
        "vertex",
        "--samples",
        "512",
        "--bounces",
        "0",
        "--quiet",
    ]);
    let r = report(&dir);
    assert_eq!(r["memory"]["texture_bytes"], 0);
    assert!(r["memory"]["vertex_bytes"].as_u64().unwrap() > 0);
    let l = lightbake_scene::load(&dir.join("baked.gltf")).unwrap();
    let ground = l.scene.instances.iter().find(|i| i.name == "ground").unwrap();
    let colors = l.scene.meshes[ground.mesh.0].colors.as_ref().expect("COLOR_0 written");
    // Ground corners are 4+ m from any crate: sky (0.3, 0.4, 0.6) seen over nearly the whole
    // hemisphere plus the sun, E = pi L + 3 cos(theta): E / pi = L + 3 cos / pi.
    let sun = glam::Vec3::new(0.3, -1.0, 0.2).normalize();
    let want =
        glam::Vec3::new(0.3, 0.4, 0.6) + glam::Vec3::splat(3.0 * (-sun.y) / std::f32::consts::PI);
    for c in colors {
        let got = c.truncate();
        assert!(((got - want).abs() / want).max_element() < 0.05, "vertex {got} vs {want}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn deduplication_keeps_the_noise_data_the_report_and_masks_read() {
    // The same yard baked with and without the palette. Before the repack carried them, the
    // deduplicated pages had zero variance (the report's noise read 0, every page "met" any
    // target) and every texel valid. The noise estimate is a ratio of sums over texels; the
    // repack changes which texels carry it (a uniform chart becomes a shared 2x2-texel cell), so the two
    // agree only to within the texel weighting: 35% allows that, while a page that lost its
    // variance reads 100% off. The raw estimator (no denoiser): its relative noise is about
    // the same on every chart, so the weighting moves the ratio little. The denoised residual
    // is not: since the sun's part is kept out of the filter, the sunlit charts' residual is
    // far below the shaded ones', and which of them become 2x2 cells moved the ratio by 44%
    // (0.0036 -> 0.0020) with every texel's variance carried exactly as here.
    let l = lightbake_scene::load(&root().join("scenes/palette.gltf")).unwrap();
    let base = lightbake_solver::bake::BakeOptions {
        samples: Some(16),
        density: lightbake_geometry::unwrap::Density::TexelBudget(16384),
        denoise: lightbake_solver::bake::DenoiseMode::Off,
        ..Default::default()
    };
    let hooks = lightbake_solver::integrator::Hooks {
        progress: &lightbake_solver::progress::NoProgress,
        cancel: lightbake_solver::bake::no_cancel(),
    };
    let plain = lightbake_solver::bake::bake(&l.scene, &base, &hooks).unwrap();
    let opts = lightbake_solver::bake::BakeOptions { dedup_tolerance: Some(0.1), ..base };
    let dedup = lightbake_solver::bake::bake(&l.scene, &opts, &hooks).unwrap();
    let d = dedup.dedup.as_ref().unwrap();
    assert!(d.blocks_after < d.blocks_before, "the palette merged something: {d:?}");
    let noise = |r: &lightbake_solver::bake::BakeResult| {
        let (s, m) = r
            .pages
            .iter()
            .map(|p| p.sums(|i| p.variance[i]))
            .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        s / m
    };
    let (a, b) = (noise(&plain), noise(&dedup));
    eprintln!(
        "noise sum: plain {a:.5}, dedup {b:.5}; resolution {:.5} vs {:.5}",
        plain.resolution_error(),
        dedup.resolution_error()
    );
    assert!(a > 0.0 && (b / a - 1.0).abs() < 0.35, "noise {b} after dedup vs {a} before");
    let (ra, rb) = (plain.resolution_error(), dedup.resolution_error());
    assert!(
        ra > 0.0 && (rb / ra - 1.0).abs() < 0.35,
        "resolution error {rb} after dedup vs {ra} before"
    );
    // Every page carries the sample counts the bake took.
    for p in &dedup.pages {
        for i in 0..p.value.len() {
            if p.covered[i] {
                assert_eq!(p.samples[i], 16, "texel {i} of a {}x{} page", p.width, p.height);
            }
        }
    }
    // The masks: the crates stand on the ground, so the ground texels under them are invalid.
    // The ground is one chart of its own, kept by the palette (its texels copied), so the deduplicated bake marks
    // as many texels invalid (up to the resampling at the footprints' rims: 10%), where a
    // repack that dropped the masks marks none.
    let (ca, fa) = plain.texel_stats();
    let (cb, fb) = dedup.texel_stats();
    let (ia, ib) = (ca as f64 * fa, cb as f64 * fb);
    eprintln!("invalid texels: plain {ia:.0} of {ca}, dedup {ib:.0} of {cb}");
    assert!(ia > 0.0 && (ib / ia - 1.0).abs() < 0.1, "{ib} invalid texels after dedup vs {ia}");
}

#[test]
fn the_palette_row_for_the_yard_holds() {
    // tests/expected/palette.toml (written by scripts/palette-table.sh) states what the default
    // bake of the yard saves at tolerance 0.05. The layout is deterministic, so the bytes saved
    // are reproduced to within a couple of points (a changed packer or a palette that stopped
    // matching moves them further), and the distinct charts to within 20% (the matching reads
    // noisy light).
    let rows = common::expected_rows("palette");
    let row = rows
        .iter()
        .find(|r| r["scene"].as_str() == Some("palette") && r["tolerance"].as_float() == Some(0.05))
        .expect("tests/expected/palette.toml: a row for the yard at 0.05");
    let saved = 100.0 * common::num(row, "saved");
    let charts = row["charts"].as_str().expect("charts as 'before -> after'");
    let charts_after: f64 = charts.split("->").nth(1).unwrap().trim().parse().unwrap();
    let dir = std::env::temp_dir().join(format!("lb-palette-readme-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scene = root().join("scenes/palette.gltf");
    let (plain, dedup) = (dir.join("plain"), dir.join("dedup"));
    lightbake(&["bake", scene.to_str().unwrap(), "--out", plain.to_str().unwrap(), "--quiet"]);
    lightbake(&[
        "bake",
        scene.to_str().unwrap(),
        "--out",
        dedup.to_str().unwrap(),
        "--quiet",
        "--dedup-tolerance",
        "0.05",
    ]);
    let bytes = |d: &std::path::Path| -> f64 {
        report(d)["texels"]["pages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["width"].as_f64().unwrap() * p["height"].as_f64().unwrap() * 12.0)
            .sum()
    };
    let measured = 100.0 * (1.0 - bytes(&dedup) / bytes(&plain));
    let after = report(&dedup)["dedup"]["charts_after"].as_f64().unwrap();
    eprintln!("yard at 0.05: {measured:.1}% saved (expected {saved}%), {after} charts after (expected {charts_after})");
    assert!(
        (measured - saved).abs() <= 2.0,
        "{measured:.1}% saved, tests/expected/palette.toml says {saved}%"
    );
    assert!(
        (after / charts_after - 1.0).abs() <= 0.2,
        "{after} charts after, tests/expected/palette.toml says {charts_after}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

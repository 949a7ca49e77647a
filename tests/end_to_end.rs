//! End-to-end: the CLI bakes and renders bundled scenes; layout invariants hold on every
//! bundled scene; both solvers agree on the Cornell box.

use std::path::PathBuf;

mod common;
use common::{lightbake, root};

fn tmp(name: &str) -> PathBuf {
    common::tmp("e2e", name)
}

#[test]
fn info_summarises_every_bundled_scene() {
    for s in [
        "cornell_box.gltf",
        "sunroom.gltf",
        "instances.gltf",
        "textured.gltf",
        "palette.gltf",
        "cutouts.gltf",
    ] {
        let o = lightbake(&["info", root().join("scenes").join(s).to_str().unwrap()]);
        assert!(o.status.success(), "{s}: {}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            text.contains("triangles") && text.contains("instances") && text.contains("bounds"),
            "{text}"
        );
    }
}

#[test]
fn bake_and_render_cornell_box() {
    let out = tmp("cornell");
    let scene = root().join("scenes/cornell_box.gltf");
    let o = lightbake(&[
        "bake",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quality",
        "draft",
        "--texel-budget",
        "16384",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in
        ["baked.gltf", "baked.bin", "report.json", "lightmaps/page0.exr", "lightmaps/page0.png"]
    {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert!(report["rays_total"].as_u64().unwrap() > 0);
    assert!(report["plan"]["emissive_triangles"].as_u64().unwrap() == 2);
    assert!(report["texels"]["invalid_fraction"].as_f64().unwrap() < 0.1);
    // The baked glTF loads and carries light-map UVs and the MOZ_lightmap extension.
    let text = std::fs::read_to_string(out.join("baked.gltf")).unwrap();
    assert!(
        text.contains("MOZ_lightmap")
            && text.contains("TEXCOORD_1")
            && text.contains("lightmaps/page0.exr")
    );
    let l = lightbake_scene::load(&out.join("baked.gltf")).unwrap();
    assert!(l.scene.meshes.iter().all(|m| m.uv1.is_some() && m.lightmap.is_some()));
    let img = out.join("view.exr");
    let o = lightbake(&[
        "render",
        out.join("baked.gltf").to_str().unwrap(),
        "--out",
        img.to_str().unwrap(),
        "--width",
        "32",
        "--height",
        "32",
        "--spp",
        "64",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, v) = lightbake_solver::lightmap::files::read_exr(&img).unwrap();
    assert_eq!((w, h), (32, 32));
    // The lamp (radiance 17, 12, 4) is visible near the top centre; the walls are lit.
    let max_r = v.iter().map(|c| c.x).fold(0.0f32, f32::max);
    assert!(max_r > 5.0, "lamp visible: {max_r}");
    // The view's mean green radiance against Mitsuba's: 0.1285 W/(sr m^2) in the 512-spp
    // full-GI reference of this camera (the mean of `tests/mitsuba.rs`'s 128x128 reference;
    // the mean does not depend on the resolution). A draft bake at 16Ki texels reads 1.9% low
    // (the 64-spp render's own noise in the lamp's pixels is about 1%): 4% holds that and fails
    // a lost bounce (~15%) or a unit slip.
    let mean = v.iter().map(|c| c.y).sum::<f32>() / v.len() as f32;
    eprintln!("mean green radiance of the 32x32 view: {mean}");
    assert!((mean / 0.1285 - 1.0).abs() < 0.04, "lit interior: {mean} vs Mitsuba's 0.1285");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn bad_input_gives_a_clear_error_and_no_output() {
    let out = tmp("bad");
    let bad = out.with_extension("gltf");
    std::fs::write(&bad, b"{ not json").unwrap();
    let o = lightbake(&["bake", bad.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(bad.file_name().unwrap().to_str().unwrap()) && err.contains("invalid glTF"),
        "{err}"
    );
    assert!(!out.join("baked.gltf").exists());
    let o = lightbake(&[
        "bake",
        root().join("scenes/cornell_box.gltf").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--max-atlas",
        "0",
        "--quiet",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("max-atlas"));
    let _ = std::fs::remove_file(bad);
}

#[test]
fn layout_invariants_hold_on_every_bundled_scene() {
    use lightbake_geometry::metrics::layout_metrics;
    use lightbake_geometry::unwrap::InstanceInput;
    for s in [
        "cornell_box.gltf",
        "sunroom.gltf",
        "instances.gltf",
        "textured.gltf",
        "palette.gltf",
        "cutouts.gltf",
    ] {
        let scene = lightbake_scene::load(&root().join("scenes").join(s)).unwrap().scene;
        let opts = lightbake_solver::bake::BakeOptions::default();
        let u = lightbake_solver::bake::layout(&scene, &opts).unwrap();
        let insts: Vec<InstanceInput> = scene
            .instances
            .iter()
            .map(|i| InstanceInput {
                mesh: i.mesh.0,
                world_positions: &i.positions,
                world_indices: &i.indices,
                scale: 1.0,
            })
            .collect();
        let m = layout_metrics(&insts, &u);
        eprintln!(
            "{s}: {} charts, coverage {:.3}, L2 stretch {:.4}, shared texels {}, overlaps {}",
            m.charts, m.coverage, m.l2_stretch, m.shared_texels, m.overlapping_pairs
        );
        assert_eq!(m.shared_texels, 0, "{s}: texels claimed by two charts");
        assert_eq!(m.overlapping_pairs, 0, "{s}: overlap inside a chart");
        // These scenes are made of planar faces: projection is isometric.
        assert!((m.l2_stretch - 1.0).abs() < 1e-3, "{s}: stretch {}", m.l2_stretch);
        assert!(m.coverage > 0.3, "{s}: coverage {}", m.coverage);
    }
}

#[test]
fn path_and_radiosity_agree_on_the_cornell_box() {
    use lightbake_solver::bake::{bake, no_cancel, BakeOptions};
    use lightbake_solver::integrator::{Hooks, Solver};
    let scene = lightbake_scene::load(&root().join("scenes/cornell_box.gltf")).unwrap().scene;
    let hooks = Hooks { progress: &lightbake_solver::progress::NoProgress, cancel: no_cancel() };
    let mean = |solver| {
        let opts = BakeOptions {
            samples: Some(64),
            density: lightbake_geometry::unwrap::Density::TexelBudget(8192),
            solver,
            ..Default::default()
        };
        let r = bake(&scene, &opts, &hooks).unwrap();
        let p = &r.pages[0];
        let (mut s, mut n) = (glam::Vec3::ZERO, 0);
        for i in 0..p.value.len() {
            if p.covered[i] && !p.invalid[i] {
                s += p.value[i];
                n += 1;
            }
        }
        s / n as f32
    };
    let a = mean(Solver::Path);
    let b = mean(Solver::Radiosity);
    let rel = ((a - b).abs() / a).max_element();
    eprintln!("cornell mean texel: path {a}, radiosity {b}, relative difference {rel:.4}");
    assert!(rel < 0.05, "path {a} vs radiosity {b}");
}

#[test]
fn unwrap_writes_light_map_uvs_and_the_atlas_size() {
    let out = tmp("unwrap").with_extension("glb");
    let o = lightbake(&[
        "unwrap",
        root().join("scenes/instances.gltf").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--resolution",
        "256",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let l = lightbake_scene::load(&out).unwrap();
    let orig = lightbake_scene::load(&root().join("scenes/instances.gltf")).unwrap().scene;
    assert_eq!(l.scene.instances.len(), orig.instances.len());
    assert_eq!(l.scene.triangle_count(), orig.triangle_count());
    for m in &l.scene.meshes {
        let uv = m.uv1.as_ref().expect("TEXCOORD_1 written");
        assert!(uv.iter().all(|t| t.is_finite()
            && t.x >= 0.0
            && t.x <= 1.0
            && t.y >= 0.0
            && t.y <= 1.0));
    }
    // World positions survive the vertex split.
    for (a, b) in l.scene.instances.iter().zip(&orig.instances) {
        let lo =
            |v: &[glam::Vec3]| v.iter().fold(glam::Vec3::splat(f32::INFINITY), |m, p| m.min(*p));
        assert!((lo(&a.positions) - lo(&b.positions)).abs().max_element() < 1e-4);
    }
    let g = gltf::Gltf::open(&out).unwrap();
    let extras: serde_json::Value =
        serde_json::from_str(g.document.as_json().asset.extras.as_ref().unwrap().get()).unwrap();
    // --resolution 256 is one 256 x 256 page (xatlas's meaning), filled at the densest layout
    // that fits it: the coverage the command prints is against that page.
    assert_eq!(
        (extras["uv2_atlas"]["width"].as_u64(), extras["uv2_atlas"]["height"].as_u64()),
        (Some(256), Some(256)),
        "{extras}"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let cov: f64 = stdout
        .split("coverage ")
        .nth(1)
        .and_then(|t| t.split(',').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(cov > 0.4 && cov < 1.0, "{stdout}");
    let _ = std::fs::remove_file(out);
}

#[test]
fn the_sky_a_bake_used_is_recorded_and_rendered_without_being_given_again() {
    // The storage yard is open to the sky: the sky fills the background of its camera view.
    // Bake it under a sky the command line gives (a constant, then a map), render the baked
    // glTF without `--sky` and with it: the two renders must be identical. Before the bake
    // recorded its sky, the first render showed the scene file's own sky instead.
    let out = tmp("sky");
    let scene = root().join("scenes/palette.gltf");
    let render =
        |baked: &std::path::Path, img: &std::path::Path, extra: &[&str]| -> Vec<glam::Vec3> {
            let mut a = vec![
                "render",
                baked.to_str().unwrap(),
                "--out",
                img.to_str().unwrap(),
                "--width",
                "32",
                "--height",
                "32",
                "--spp",
                "2",
            ];
            a.extend_from_slice(extra);
            let o = lightbake(&a);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            lightbake_solver::lightmap::files::read_exr(img).unwrap().2
        };
    // A 16 x 8 map: blue above the horizon, rising to the zenith; dark ground.
    let map = out.join("sky-in.exr");
    std::fs::create_dir_all(&out).unwrap();
    let texels: Vec<glam::Vec3> = (0..8)
        .flat_map(|y| {
            (0..16).map(move |_| {
                if y < 4 {
                    glam::Vec3::new(0.2, 0.4, 1.0) * (1.0 + (3 - y) as f32)
                } else {
                    glam::Vec3::splat(0.05)
                }
            })
        })
        .collect();
    lightbake_solver::lightmap::files::write_exr(&map, 16, 8, &texels).unwrap();
    for (name, flags) in [
        ("constant", vec!["--sky", "0.9,0.3,0.1"]),
        ("map", vec!["--sky-map", map.to_str().unwrap()]),
    ] {
        let dir = out.join(name);
        let mut a = vec![
            "bake",
            scene.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--samples",
            "4",
            "--texel-budget",
            "4096",
            "--quiet",
        ];
        a.extend(flags.iter().copied());
        let o = lightbake(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let baked = dir.join("baked.gltf");
        let plain = render(&baked, &dir.join("plain.exr"), &[]);
        let given = render(&baked, &dir.join("given.exr"), &flags);
        assert_eq!(plain, given, "{name}: the render without --sky shows the bake's sky");
        // And the scene file's own sky is not what it shows.
        let original = render(&baked, &dir.join("original.exr"), &["--sky", "0.3,0.4,0.6"]);
        assert_ne!(plain, original, "{name}");
        let l = lightbake_scene::load(&baked).unwrap();
        match name {
            "constant" => assert_eq!(l.scene.sky, Some(glam::Vec3::new(0.9, 0.3, 0.1))),
            _ => assert_eq!(l.scene.sky_map.as_deref(), Some("sky.exr")),
        }
    }
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn directional_light_maps_are_written_recorded_and_read_back() {
    // The normal-mapped scene: `auto` is sh; every mode writes its planes beside the page,
    // names them in the primitive's extras, and `render` reads them (and refuses a plane of
    // the wrong size).
    let scene = root().join("scenes/textured.gltf");
    for (flag, mode, files) in [
        ("auto", Some("sh"), vec!["sh0", "sh1", "sh2", "sh3"]),
        ("dominant", Some("dominant"), vec!["dominant"]),
        ("none", None, vec![]),
    ] {
        let out = tmp(&format!("directional-{flag}"));
        let o = lightbake(&[
            "bake",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quality",
            "draft",
            "--texel-budget",
            "16384",
            "--directional",
            flag,
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        assert_eq!(
            report["settings"]["directional"].as_str(),
            Some(mode.unwrap_or("none")),
            "{flag}"
        );
        let reasons = report["plan"]["reasons"].to_string();
        assert!(
            reasons.contains(&format!("directional light maps: {}", mode.unwrap_or("none"))),
            "{flag}: {reasons}"
        );
        let (pw, ph, _) =
            lightbake_solver::lightmap::files::read_exr(&out.join("lightmaps/page0.exr")).unwrap();
        for f in &files {
            let (w, h, v) = lightbake_solver::lightmap::files::read_exr(
                &out.join(format!("lightmaps/page0.{f}.exr")),
            )
            .unwrap();
            assert_eq!((w, h), (pw, ph), "{f}");
            assert!(
                v.iter().all(|c| c.is_finite()) && v.iter().any(|c| *c != glam::Vec3::ZERO),
                "{f}"
            );
        }
        assert!(!out.join("lightmaps/page0.sh0.exr").exists() || mode == Some("sh"));
        let l = lightbake_scene::load(&out.join("baked.gltf")).unwrap();
        for m in &l.scene.meshes {
            match (mode, &m.lightmap_directional) {
                (Some(want), Some((got, planes))) => {
                    assert_eq!(got, want);
                    assert_eq!(planes.len(), files.len());
                }
                (None, None) => {}
                (want, got) => panic!("{flag}: mesh {} directional {got:?}, want {want:?}", m.name),
            }
        }
        let img = out.join("view.exr");
        let o = lightbake(&[
            "render",
            out.join("baked.gltf").to_str().unwrap(),
            "--out",
            img.to_str().unwrap(),
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "4",
        ]);
        assert!(o.status.success(), "{flag}: {}", String::from_utf8_lossy(&o.stderr));
        if mode == Some("dominant") {
            // A plane of the wrong size is an error that names the file, not a panic.
            lightbake_solver::lightmap::files::write_exr(
                &out.join("lightmaps/page0.dominant.exr"),
                2,
                2,
                &[glam::Vec3::ZERO; 4],
            )
            .unwrap();
            let o = lightbake(&[
                "render",
                out.join("baked.gltf").to_str().unwrap(),
                "--out",
                img.to_str().unwrap(),
                "--width",
                "8",
                "--height",
                "8",
            ]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(
                !o.status.success() && err.contains("page0.dominant.exr") && err.contains("2x2"),
                "{err}"
            );
        }
        let _ = std::fs::remove_dir_all(out);
    }
}

#[test]
fn a_bake_split_across_pages_renders_as_the_unsplit_one() {
    // The Cornell box at 200 texels/m: on 256-texel pages its walls and blocks are too large
    // for a page and are split into part instances (one node each in the baked glTF), on
    // 1024-texel pages nothing is. The render of the baked glTF (light maps through the
    // written UVs and pages) agrees with the unsplit bake's within their noise: two
    // independent draft bakes and 16-spp renders of a 64 x 64 view differ by 0.9% (0.55% after
    // 4x4, measured), where a part reading another part's page or UVs would be off by tens of
    // percent; 3% after 4x4.
    let scene = root().join("scenes/cornell_box.gltf");
    let mut views = Vec::new();
    for (name, atlas) in [("split", "256"), ("whole", "1024")] {
        let out = tmp(&format!("split-{name}"));
        let o = lightbake(&[
            "bake",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quality",
            "draft",
            "--texels-per-unit",
            "200",
            "--max-atlas",
            atlas,
            "--quiet",
            "--force",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let report: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        let splits = report["instance_splits"].as_array().unwrap().len();
        assert_eq!(splits > 0, name == "split", "{name}: {splits} instances split");
        assert_eq!(report["settings"]["texels_per_unit"].as_f64().unwrap(), 200.0);
        let img = out.join("view.exr");
        let o = lightbake(&[
            "render",
            out.join("baked.gltf").to_str().unwrap(),
            "--out",
            img.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "64",
            "--spp",
            "16",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        views.push(lightbake_solver::lightmap::files::read_exr(&img).unwrap().2);
        let _ = std::fs::remove_dir_all(out);
    }
    let m = lightbake_solver::estimate::compare::compare(64, 64, &views[0], &views[1]).unwrap();
    eprintln!("split against whole: rel L1 {:.4}, after 4x4 {:.4}", m.rel_l1, m.rel_l1_down4);
    assert!(m.rel_l1_down4 < 0.03, "split and unsplit bakes render alike: {m:?}");
}

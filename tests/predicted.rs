//! The Cornell box's row of `tests/expected/predicted.toml` holds: the Cornell box at the defaults,
//! baked, rendered from its camera with `--predict-error`, and measured against the committed
//! 1024-spp Mitsuba reference (`tests/data/mitsuba/cornell_box/`, two independent halves), gives the
//! figures of its `cornell_box | 1x` row, and the prediction stays within 2x of the
//! measurement. The other rows come from `scripts/predicted-vs-measured.sh` (over an hour);
//! this one costs one default bake.

use std::path::PathBuf;

mod common;
use common::{lightbake, root, skipped, tmp};

/// The `SCENE` 1x row of tests/expected/predicted.toml, as (predicted, floor, measured)
/// fractions at full resolution and after 4x4.
fn expected_row(scene: &str) -> ([f64; 3], [f64; 3]) {
    let rows = common::expected_rows("predicted");
    let row = rows
        .iter()
        .find(|r| r["scene"].as_str() == Some(scene) && r["density"].as_str() == Some("1x"))
        .unwrap_or_else(|| panic!("tests/expected/predicted.toml: no {scene} 1x row"));
    let n = |k: &str| common::num(row, k);
    (
        [n("predicted"), n("floor"), n("measured")],
        [n("predicted_4x4"), n("floor_4x4"), n("measured_4x4")],
    )
}

fn mean_abs(a: &[glam::Vec3], b: &[glam::Vec3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (*x - *y).abs().element_sum() as f64).sum()
}

#[test]
fn the_cornell_box_prediction_holds_against_the_truth_and_the_expected_data() {
    let out: PathBuf = common::tmp("predicted", "cornell");
    let scene = root().join("scenes/cornell_box.gltf");
    let o = lightbake(&[
        "bake",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--force",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let view = out.join("view.exr");
    let o = lightbake(&[
        "render",
        out.join("baked.gltf").to_str().unwrap(),
        "--out",
        view.to_str().unwrap(),
        "--width",
        "128",
        "--height",
        "128",
        "--spp",
        "64",
        "--predict-error",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let p: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    let predicted =
        [p["predicted_rel_l1"].as_f64().unwrap(), p["predicted_rel_l1_down4"].as_f64().unwrap()];
    // The prediction is the same to the last bit from run to run (two processes, so two hash
    // seeds: its resolution term summed a hash map's values, and its last bits differed).
    let small = out.join("small.exr");
    let predict_small = || {
        let o = lightbake(&[
            "render",
            out.join("baked.gltf").to_str().unwrap(),
            "--out",
            small.to_str().unwrap(),
            "--width",
            "32",
            "--height",
            "32",
            "--spp",
            "16",
            "--predict-error",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).lines().last().unwrap().to_string()
    };
    let (first, second) = (predict_small(), predict_small());
    assert_eq!(first, second, "the predicted error differs between two runs of the same render");

    let read = |f: &str| {
        lightbake_solver::lightmap::files::read_exr(
            &root().join("tests/data/mitsuba/cornell_box").join(f),
        )
        .unwrap()
        .2
    };
    let (a, b) = (read("mitsuba_seed0.exr"), read("mitsuba_seed1.exr"));
    let reference: Vec<glam::Vec3> = a.iter().zip(&b).map(|(x, y)| (*x + *y) * 0.5).collect();
    let (_, _, img) = lightbake_solver::lightmap::files::read_exr(&view).unwrap();
    let m = lightbake_solver::estimate::compare::compare(128, 128, &img, &reference).unwrap();
    let measured = [m.rel_l1, m.rel_l1_down4];
    // The reference's own error: E|mean - truth| = E|a - b| / 2 for independent halves.
    let down = |x: &[glam::Vec3]| lightbake_solver::estimate::compare::downsample(128, 128, x, 4).2;
    let sum = |x: &[glam::Vec3]| x.iter().map(|v| v.element_sum() as f64).sum::<f64>();
    let floor = [
        mean_abs(&a, &b) / 2.0 / sum(&reference),
        mean_abs(&down(&a), &down(&b)) / 2.0 / sum(&down(&reference)),
    ];

    let (full, four) = expected_row("cornell_box");
    for (k, stated) in [full, four].into_iter().enumerate() {
        let got = [predicted[k], floor[k], measured[k]];
        eprintln!(
            "{}: predicted {:.4} floor {:.4} measured {:.4}; expected {stated:?}",
            ["full", "4x4"][k],
            got[0],
            got[1],
            got[2]
        );
        // The bake is deterministic (bit for bit, whatever the thread count) and so is the
        // render, so the figures reproduce unless the code changes; 10% (relative, at least
        // 0.0005 absolute for the data's two decimals in percent) lets a legitimate change
        // through only with tests/expected/predicted.toml updated.
        for (g, s) in got.iter().zip(stated) {
            assert!(
                (g - s).abs() <= (0.1 * s).max(0.0005),
                "{} {got:?} against tests/expected/predicted.toml's {stated:?}",
                ["full", "4x4"][k]
            );
        }
    }
    // The claim itself, against the truth with the reference's own noise taken out:
    // `truth_rel_rmse` estimates the render's relative RMS error against the converged truth
    // without bias from the two independent halves, with its standard error `se`; the render
    // predicts the same measure (`predicted_rel_rmse`). The prediction holds when the truth
    // lies within 2x of it (the project's bar), widened by 3 standard errors of the estimate
    // (a false failure under 0.2% of runs): a prediction of zero, or one 2x too high, fails.
    let truth =
        lightbake_solver::estimate::compare::truth_rel_rmse(128, 128, &img, &a, &b).unwrap();
    let predicted_rmse = [
        p["predicted_rel_rmse"].as_f64().unwrap(),
        p["predicted_rel_rmse_down4"].as_f64().unwrap(),
    ];
    let measured_rmse = [
        (truth.rel_rmse, truth.standard_error),
        (truth.rel_rmse_down4, truth.standard_error_down4),
    ];
    for k in 0..2 {
        let (t, se) = measured_rmse[k];
        let pr = predicted_rmse[k];
        eprintln!(
            "{}: predicted relative RMS {pr:.5}, against the truth {t:.5} +- {se:.5}",
            ["full", "4x4"][k]
        );
        assert!(
            t >= pr / 2.0 - 3.0 * se && t <= 2.0 * pr + 3.0 * se,
            "{}: the truth's relative RMS {t:.5} +- {se:.5} is not within 2x of the prediction \
             {pr:.5}",
            ["full", "4x4"][k]
        );
    }
    // tests/expected/exponent.toml's row for the Cornell box at 1x: the same default bake's
    // resolution part and the probe's exponent (not measured there: the 0.5 default).
    // Deterministic, so 5% (at least 0.0005) lets only a change that updates the data through.
    let rows = common::expected_rows("exponent");
    let row = rows
        .iter()
        .find(|r| r["scene"].as_str() == Some("cornell_box"))
        .expect("tests/expected/exponent.toml: a cornell_box row");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    let res = report["predicted_error"]["bake"]["resolution"].as_f64().unwrap();
    let stated = common::num(row, "resolution_1x");
    assert!(
        (res - stated).abs() <= (0.05 * stated).max(0.0005),
        "resolution part {res} against the expected {stated}"
    );
    let x = &report["predicted_error"]["resolution_exponent"];
    let shown = if x["measured"].as_bool().unwrap() {
        format!("{:.2}", x["exponent"].as_f64().unwrap())
    } else {
        format!("assumed {}", x["exponent"].as_f64().unwrap())
    };
    let probe = row["probe_1x"].as_str().expect("probe_1x as text");
    assert!(probe.starts_with(&shown), "exponent {shown} against the expected {probe}");
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn the_prediction_holds_where_normal_mapped_bumps_lie_inside_large_texels() {
    // `textured` with the radiosity solver (no directional map: the render reads one value
    // per texel) at 16Ki texels, so each texel holds several of the normal map's bumps, baked
    // under Mitsuba's convention (`--normal-lobe clip`) and measured against the committed
    // Mitsuba reference (`tests/data/mitsuba/textured/`). The bumps inside a texel are most of its
    // miss, and they average to zero over it: a 4x4 block covering the texel sees little of
    // them. Measured (the sweep's rows at 4-256 samples): with all of the miss taken as shared
    // over the texel, 0.35-0.37 of the prediction after 4x4 (outside the 2x bar); with the part
    // the probe finds averaging to zero over the texel (`ProbeStats::texel_share`) left to
    // average, 0.60-0.68, and 1.28-1.39 at full resolution.
    let out: PathBuf = common::tmp("predicted", "textured-radiosity");
    let scene = root().join("scenes/textured.gltf");
    let o = lightbake(&[
        "bake",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--force",
        "--solver",
        "radiosity",
        "--texel-budget",
        "16384",
        "--samples",
        "64",
        "--normal-lobe",
        "clip",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let view = out.join("view.exr");
    let o = lightbake(&[
        "render",
        out.join("baked.gltf").to_str().unwrap(),
        "--out",
        view.to_str().unwrap(),
        "--width",
        "128",
        "--height",
        "128",
        "--spp",
        "64",
        "--predict-error",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().last().unwrap()).unwrap();
    let predicted =
        [p["predicted_rel_l1"].as_f64().unwrap(), p["predicted_rel_l1_down4"].as_f64().unwrap()];
    let read = |f: &str| {
        lightbake_solver::lightmap::files::read_exr(
            &root().join("tests/data/mitsuba/textured").join(f),
        )
        .unwrap()
        .2
    };
    let (a, b) = (read("mitsuba_seed0.exr"), read("mitsuba_seed1.exr"));
    let reference: Vec<glam::Vec3> = a.iter().zip(&b).map(|(x, y)| (*x + *y) * 0.5).collect();
    let (_, _, img) = lightbake_solver::lightmap::files::read_exr(&view).unwrap();
    let m = lightbake_solver::estimate::compare::compare(128, 128, &img, &reference).unwrap();
    let down = |x: &[glam::Vec3]| lightbake_solver::estimate::compare::downsample(128, 128, x, 4).2;
    let sum = |x: &[glam::Vec3]| x.iter().map(|v| v.element_sum() as f64).sum::<f64>();
    let floor = [
        mean_abs(&a, &b) / 2.0 / sum(&reference),
        mean_abs(&down(&a), &down(&b)) / 2.0 / sum(&down(&reference)),
    ];
    for (k, measured) in [m.rel_l1, m.rel_l1_down4].into_iter().enumerate() {
        let ratio = measured / predicted[k].hypot(floor[k]);
        eprintln!(
            "{}: predicted {:.4} floor {:.4} measured {measured:.4}: ratio {ratio:.2}",
            ["full", "4x4"][k],
            predicted[k],
            floor[k]
        );
        assert!(
            (0.5..=2.0).contains(&ratio),
            "{}: measured / predicted {ratio}",
            ["full", "4x4"][k]
        );
    }
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn a_point_light_under_a_lamp_shade_is_not_read_as_detail_at_few_samples() {
    // The original Cornell box with a point light 5 cm under its light panel, the emitter's quad
    // unlit (a third-party scene from the data folder, docs/scenes.md): the panel's underside is lit hundreds of times
    // brighter than the walls, and the walls' light maps hold a few rare bright samples of it.
    // At 4 samples per texel the strata cannot measure (one sample per point) and the probe
    // sets the resolution part alone, from its points' misses less the light map's noise at
    // each read-back. With 4/9 of the probed texel's own variance for that noise (its
    // neighbours' rare bright samples never taken off) the resolution part read 0.28-0.43 over
    // three seeds, against 0.11 at 64 samples per texel where the strata see it too; now
    // 0.054 and 0.074 for seeds 1 and 2. The 4-sample figure rests on the probe's misses,
    // whose sum has a standard error about its own size here, so within 0.4-2x.
    let scene = match common::data_scene("cornell_box_original/scene_pointlight.glb") {
        Ok(p) => p,
        Err(why) => {
            skipped("a_point_light_under_a_lamp_shade_is_not_read_as_detail_at_few_samples", &why);
            return;
        }
    };
    let resolution = |samples: u32, seed: u32| -> f64 {
        let out = tmp("predicted", &format!("pointlight-{samples}-{seed}"));
        let o = lightbake(&[
            "bake",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--texel-budget",
            "65536",
            "--samples",
            &samples.to_string(),
            "--seed",
            &seed.to_string(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        let _ = std::fs::remove_dir_all(&out);
        r["predicted_error"]["bake"]["resolution"].as_f64().unwrap()
    };
    let full = resolution(64, 0);
    for seed in [1, 2] {
        let few = resolution(4, seed);
        eprintln!("resolution part: 4 samples, seed {seed}: {few:.4}; 64 samples: {full:.4}");
        assert!(
            (0.4..=2.0).contains(&(few / full)),
            "4 samples, seed {seed}: {few} against {full} at 64"
        );
    }
}

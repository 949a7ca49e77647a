//! The wgpu preview against the CPU renderer that bakes are measured with, and a window smoke
//! test. Both need a wgpu adapter (Mesa's lavapipe, installed by `scripts/setup-preview.sh`),
//! the window test also `xvfb-run`; without them these fail unless `LIGHTBAKE_SKIP_GPU=1`,
//! and then they say SKIPPED and are counted by `scripts/test.sh`.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{lightbake, root, skip_gpu, skipped};

fn tmp(name: &str) -> PathBuf {
    common::tmp("preview", name)
}

fn bake(scene: &str, out: &Path) -> PathBuf {
    let o = lightbake(&[
        "bake",
        root().join("scenes").join(scene).to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quality",
        "draft",
        "--texel-budget",
        "16384",
        "--quiet",
    ]);
    assert!(o.status.success(), "{scene}: {}", String::from_utf8_lossy(&o.stderr));
    out.join("baked.gltf")
}

fn run_ok(args: &[&str]) -> Option<()> {
    let o = lightbake(args);
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        if skip_gpu() && err.contains("no wgpu adapter") {
            skipped(&format!("preview ({})", args.first().unwrap_or(&"")), &err);
            return None;
        }
        panic!("lightbake {}: {err}", args.join(" "));
    }
    Some(())
}

/// Preview and CPU render of the same camera view agree. With enough pixel samples that
/// antialiasing has converged in both (64 jittered against a regular 8x8 grid), the mean
/// absolute difference in linear radiance over the image is below 2% of the mean radiance
/// (measured: see the test's output); what remains is edge sampling and the half-float HDR
/// target. At the defaults of both commands (16 jittered samples against a 4x4 grid), the
/// tone-mapped PNGs differ by under 1.5 8-bit steps on average.
#[test]
fn preview_screenshot_agrees_with_cpu_render() {
    for scene in ["cornell_box.gltf", "textured.gltf", "sunroom.gltf"] {
        let out = tmp(scene);
        let baked = bake(scene, &out);
        let b = baked.to_str().unwrap();
        let (cpu, gpu) = (out.join("cpu.exr"), out.join("gpu.exr"));
        run_ok(&[
            "render",
            b,
            "--out",
            cpu.to_str().unwrap(),
            "--width",
            "96",
            "--height",
            "96",
            "--spp",
            "64",
        ])
        .unwrap();
        if run_ok(&[
            "preview",
            b,
            "--screenshot",
            gpu.to_str().unwrap(),
            "--width",
            "96",
            "--height",
            "96",
            "--supersample",
            "8",
        ])
        .is_none()
        {
            return;
        }
        let (_, _, c) = lightbake_solver::lightmap::files::read_exr(&cpu).unwrap();
        let (w, h, g) = lightbake_solver::lightmap::files::read_exr(&gpu).unwrap();
        assert_eq!((w, h), (96, 96));
        let mean: f64 = c.iter().map(|v| (v.x + v.y + v.z) as f64).sum::<f64>() / c.len() as f64;
        let diff: f64 =
            c.iter().zip(&g).map(|(a, b)| ((*a - *b).abs().element_sum()) as f64).sum::<f64>()
                / c.len() as f64;
        let rel = diff / mean;
        eprintln!("{scene}: mean |preview - render| / mean radiance = {rel:.4}");
        assert!(rel < 0.02, "{scene}: preview and render differ by {rel:.4} of the mean radiance");

        let (cp, gp) = (out.join("cpu.png"), out.join("gpu.png"));
        run_ok(&["render", b, "--out", cp.to_str().unwrap(), "--width", "96", "--height", "96"])
            .unwrap();
        run_ok(&[
            "preview",
            b,
            "--screenshot",
            gp.to_str().unwrap(),
            "--width",
            "96",
            "--height",
            "96",
        ])
        .unwrap();
        let (ci, gi) =
            (image::open(&cp).unwrap().into_rgb8(), image::open(&gp).unwrap().into_rgb8());
        let steps: f64 = ci
            .as_raw()
            .iter()
            .zip(gi.as_raw())
            .map(|(a, b)| (*a as f64 - *b as f64).abs())
            .sum::<f64>()
            / ci.as_raw().len() as f64;
        eprintln!("{scene}: mean 8-bit difference of the PNGs = {steps:.3}");
        assert!(steps < 1.5, "{scene}: PNGs differ by {steps:.3} 8-bit steps on average");
        let _ = std::fs::remove_dir_all(out);
    }
}

#[test]
fn preview_rejects_a_zero_size_and_an_unknown_view() {
    let out = tmp("bad");
    let baked = bake("cornell_box.gltf", &out);
    let b = baked.to_str().unwrap();
    let png = out.join("x.png");
    let o = lightbake(&["preview", b, "--screenshot", png.to_str().unwrap(), "--view", "sideways"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("unknown --view"));
    let o = lightbake(&["preview", b, "--screenshot", png.to_str().unwrap(), "--width", "0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && (err.contains("not drawable") || (skip_gpu() && err.contains("no wgpu adapter"))),
        "{err}"
    );
    assert!(!png.exists(), "no half-written output");
    let _ = std::fs::remove_dir_all(out);
}

/// Opens the window under a virtual X server, draws three frames and closes.
#[test]
fn window_opens_draws_and_closes_under_xvfb() {
    let have_xvfb = Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !have_xvfb {
        assert!(skip_gpu(), "xvfb-run is missing: run scripts/setup-preview.sh");
        skipped("window_opens_draws_and_closes_under_xvfb", "xvfb-run is missing");
        return;
    }
    let out = tmp("window");
    let baked = bake("cornell_box.gltf", &out);
    let o = Command::new("xvfb-run")
        .args([
            "-a",
            "-s",
            "-screen 0 1024x768x24",
            env!("CARGO_BIN_EXE_lightbake"),
            "preview",
            baked.to_str().unwrap(),
            "--frames",
            "3",
        ])
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("run xvfb-run");
    let err = String::from_utf8_lossy(&o.stderr);
    if !o.status.success() && skip_gpu() && err.contains("no wgpu adapter") {
        skipped("window_opens_draws_and_closes_under_xvfb", &err);
        return;
    }
    assert!(o.status.success(), "window preview failed: {err}");
    let _ = std::fs::remove_dir_all(out);
}

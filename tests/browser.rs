//! The baked glTF in a real browser: `examples/three/` (three.js with a `MOZ_lightmap` plugin)
//! in Debian's headless chromium, WebGL on SwiftShader, driven by puppeteer-core, served from a
//! loopback HTTP server over the repository root as it is. Screenshots of every bundled scene
//! are compared with `lightbake render` of the same camera and size, which
//! reads the linear EXR pages: the browser reads the 8-bit sRGB PNG pages times their
//! `MOZ_lightmap` intensity, so this measures the loader's units and the 8-bit path together.
//!
//! `scripts/setup-browser.sh` (run by `scripts/test.sh`) installs chromium and the viewer's npm
//! packages. Without them the test is skipped loudly and counted, never passed silently.

use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

mod common;
use common::{lightbake, root, skipped};

/// The HTTP server, stopped when dropped.
struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn chromium() -> Option<PathBuf> {
    let o = Command::new("sh").args(["-c", "command -v chromium"]).output().ok()?;
    o.status.success().then(|| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()))
}

/// sRGB 8-bit RGB pixels of a PNG.
fn rgb8(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
    (img.width(), img.height(), img.pixels().map(|p| p.0).collect())
}

fn linear(c: u8) -> f64 {
    lightbake_scene::srgb_to_linear(c as f32 / 255.0) as f64
}

#[test]
fn the_three_js_viewer_shows_the_bake_as_lightbake_render_does() {
    let Some(chrome) = chromium() else {
        skipped(
            "the_three_js_viewer_shows_the_bake_as_lightbake_render_does",
            "chromium is not installed (scripts/setup-browser.sh)",
        );
        return;
    };
    let viewer = root().join("examples/three");
    if !viewer.join("node_modules/three/package.json").exists()
        || !viewer.join("node_modules/puppeteer-core/package.json").exists()
    {
        skipped(
            "the_three_js_viewer_shows_the_bake_as_lightbake_render_does",
            "examples/three/node_modules is missing (scripts/setup-browser.sh)",
        );
        return;
    }
    // Bakes go under the served root, in target/.
    let work = root().join(format!("target/browser-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).unwrap();
    let port = TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let _server = Server(
        Command::new("python3")
            .args(["-m", "http.server", &port.to_string(), "--bind", "127.0.0.1"])
            .current_dir(root())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start python3 -m http.server"),
    );
    let t = std::time::Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(t.elapsed().as_secs() < 20, "the HTTP server did not start");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let (w, h) = (256u32, 256u32);
    let mut rows = Vec::new();
    let mut failures: Vec<String> = Vec::new();
    // Every bundled scene with the default sRGB pages, and the one whose shadows lie furthest
    // under its peak (a spot light) with RGBM pages too.
    // Every bake at the default directional mode (sh on the normal-mapped scene, whose planes
    // the viewer reads from `extras.lightbake.directional`), and that scene also with the
    // dominant direction and with none (the plain irradiance page, what any MOZ_lightmap
    // loader shows).
    let cases = [
        ("cornell_box", "srgb", "auto"),
        ("sunroom", "srgb", "auto"),
        ("instances", "srgb", "auto"),
        ("textured", "srgb", "auto"),
        ("palette", "srgb", "auto"),
        ("textured", "rgbm", "auto"),
        ("textured", "srgb", "dominant"),
        ("textured", "srgb", "none"),
    ];
    for (scene, encoding, directional) in cases {
        let out = work.join(format!("{scene}-{encoding}-{directional}"));
        let o = lightbake(&[
            "bake",
            root().join(format!("scenes/{scene}.gltf")).to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quality",
            "draft",
            "--texel-budget",
            "16384",
            "--png-encoding",
            encoding,
            "--directional",
            directional,
            "--quiet",
        ]);
        assert!(o.status.success(), "{scene}: {}", String::from_utf8_lossy(&o.stderr));
        // The CPU render of the EXR pages; every sample clamped to the display range first, as
        // the browser's rasteriser sees it (an emitter's edge pixel then reads its coverage).
        let cpu = out.join("cpu.png");
        let o = lightbake(&[
            "render",
            out.join("baked.gltf").to_str().unwrap(),
            "--out",
            cpu.to_str().unwrap(),
            "--width",
            &w.to_string(),
            "--height",
            &h.to_string(),
            "--spp",
            "16",
            "--clamp-samples",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let rel = out.join("baked.gltf").strip_prefix(root()).unwrap().display().to_string();
        let url = format!(
            "http://127.0.0.1:{port}/examples/three/index.html?gltf=/{rel}&width={w}&height={h}"
        );
        let shot = out.join("three.png");
        let o = Command::new("node")
            .arg(viewer.join("screenshot.mjs"))
            .args([
                url.as_str(),
                shot.to_str().unwrap(),
                &w.to_string(),
                &h.to_string(),
                chrome.to_str().unwrap(),
            ])
            .output()
            .expect("run node");
        assert!(
            o.status.success(),
            "{scene}: the viewer failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let (bw, bh, browser) = rgb8(&shot);
        let (cw, ch, reference) = rgb8(&cpu);
        assert_eq!((bw, bh), (w, h), "the screenshot is the canvas at device pixel ratio 1");
        assert_eq!((cw, ch), (w, h));
        let n = browser.len() as f64 * 3.0;
        let mad = browser
            .iter()
            .zip(&reference)
            .flat_map(|(a, b)| (0..3).map(move |k| (a[k] as f64 - b[k] as f64).abs()))
            .sum::<f64>()
            / n;
        let (ea, eb): (f64, f64) =
            browser.iter().zip(&reference).fold((0.0, 0.0), |(x, y), (a, b)| {
                (
                    x + a.iter().map(|c| linear(*c)).sum::<f64>(),
                    y + b.iter().map(|c| linear(*c)).sum::<f64>(),
                )
            });
        let l1 = browser
            .iter()
            .zip(&reference)
            .map(|(a, b)| (0..3).map(|k| (linear(a[k]) - linear(b[k])).abs()).sum::<f64>())
            .sum::<f64>()
            / eb;
        let energy = ea / eb;
        // The same after 4x4 block averaging (linear): what is left of a low-frequency error
        // (a plane read upside down, a wrong light map) once per-pixel shading differences
        // average out.
        let down = |img: &[[u8; 3]]| -> Vec<f64> {
            let (bw4, bh4) = (w as usize / 4, h as usize / 4);
            let mut o = vec![0.0f64; bw4 * bh4 * 3];
            for y in 0..bh4 * 4 {
                for x in 0..bw4 * 4 {
                    for k in 0..3 {
                        o[((y / 4) * bw4 + x / 4) * 3 + k] +=
                            linear(img[y * w as usize + x][k]) / 16.0;
                    }
                }
            }
            o
        };
        let (da, db) = (down(&browser), down(&reference));
        let l1_down4 =
            da.iter().zip(&db).map(|(a, b)| (a - b).abs()).sum::<f64>() / db.iter().sum::<f64>();
        // The 8-bit pages alone, on the CPU: the same render from the PNG pages against the EXR
        // pages (HDR, so the shadows count at their own scale).
        let hdr = |lm: &str| {
            let img = out.join(format!("{lm}.exr"));
            let o = lightbake(&[
                "render",
                out.join("baked.gltf").to_str().unwrap(),
                "--out",
                img.to_str().unwrap(),
                "--width",
                "128",
                "--height",
                "128",
                "--spp",
                "16",
                "--lightmaps",
                lm,
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            lightbake_solver::lightmap::files::read_exr(&img).unwrap()
        };
        let ((pw, ph, png), (_, _, exr)) = (hdr("png"), hdr("exr"));
        let page = lightbake_solver::estimate::compare::compare(pw, ph, &png, &exr).unwrap();
        // The darkest quarter of the pixels, where an 8-bit page over one intensity bands.
        let mut lum: Vec<f32> = exr.iter().map(|v| v.element_sum()).filter(|l| *l > 0.0).collect();
        lum.sort_by(f32::total_cmp);
        let q = lum[lum.len() / 4];
        let (mut dn, mut dd) = (0.0f64, 0.0f64);
        for (a, b) in png.iter().zip(&exr) {
            if b.element_sum() > 0.0 && b.element_sum() <= q {
                dn += (*a - *b).abs().element_sum() as f64;
                dd += b.element_sum() as f64;
            }
        }
        let dark = dn / dd;
        eprintln!("{scene} ({encoding}, directional {directional}): browser vs lightbake render: mean |difference| {mad:.2} 8-bit steps, relative L1 {l1:.4} (linear; 4x4 {l1_down4:.4}), energy ratio {energy:.4}; 8-bit pages vs EXR: relative L1 {:.4}, darkest quarter {dark:.4}", page.rel_l1);
        rows.push(format!("| {scene} | {encoding} | {directional} | {mad:.2} | {l1:.4} | {l1_down4:.4} | {energy:.4} | {:.4} | {dark:.4} |", page.rel_l1));
        // The 8-bit page's own cost: under 1% everywhere (measured: at most 0.4% with sRGB
        // pages); in the darkest quarter sRGB pages over one intensity band (1.5% on
        // `textured`), RGBM pages do not (measured 0.06%): hold RGBM to 0.5%.
        assert!(
            page.rel_l1 < 0.01,
            "{scene} ({encoding}): the 8-bit pages cost {:.4}",
            page.rel_l1
        );
        if encoding == "rgbm" {
            assert!(dark < 0.005, "{scene} (rgbm): darkest quarter {dark:.4}");
        }
        // The bar: at most 2 8-bit steps on average and the energy within 2%. What is
        // left is antialiasing at geometric edges (the browser's 4x multisampling against 16
        // jittered samples) and texture filtering (mipmaps against supersampling); a loader
        // that forgot the pi, or read the PNG as linear, is off by 3x or 40%.
        // With directional planes the normal map is shaded per pixel: the browser shades once
        // per pixel (its multisampling resolves coverage, not shading), the CPU render
        // averages 16 shaded samples, and the bumps on `textured`'s wall are about two pixels
        // wide here. That aliasing is measured on the CPU alone, as the mean difference between
        // a render of one sample per pixel and the 16-sample reference, and added to the bar; a
        // real error would also show after 4x4 averaging, held to 1.5%.
        let directional_on = std::fs::read_to_string(out.join("report.json"))
            .unwrap()
            .contains("\"directional\": \"sh\"")
            || directional == "dominant";
        let aliasing = if directional_on {
            let one = out.join("cpu1.png");
            let o = lightbake(&[
                "render",
                out.join("baked.gltf").to_str().unwrap(),
                "--out",
                one.to_str().unwrap(),
                "--width",
                &w.to_string(),
                "--height",
                &h.to_string(),
                "--spp",
                "1",
                "--clamp-samples",
            ]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let (_, _, single) = rgb8(&one);
            single
                .iter()
                .zip(&reference)
                .flat_map(|(a, b)| (0..3).map(move |k| (a[k] as f64 - b[k] as f64).abs()))
                .sum::<f64>()
                / n
        } else {
            0.0
        };
        let bar = 2.0 + aliasing;
        if mad > bar {
            failures.push(format!("{scene} ({encoding}, {directional}): mean absolute difference {mad:.2} 8-bit steps, over 2 + the CPU's own aliasing {aliasing:.2}"));
        }
        if l1_down4 > 0.015 {
            failures.push(format!(
                "{scene} ({encoding}, {directional}): relative L1 after 4x4 {l1_down4:.4}"
            ));
        }
        if (energy - 1.0).abs() > 0.02 {
            failures.push(format!("{scene} ({encoding}, {directional}): energy ratio {energy:.4}"));
        }
    }
    let table = format!("| scene | pages | directional | browser: mean abs. difference (8-bit steps) | browser: relative L1 | browser: relative L1 4x4 | browser: energy ratio | 8-bit pages vs EXR: relative L1 | darkest quarter |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n{}\n", rows.join("\n"));
    std::fs::write(root().join("target/browser-report.md"), &table).unwrap();
    eprintln!("{table}");
    // Keep the last screenshots for the README (target/browser-shots/).
    let shots = root().join("target/browser-shots");
    let _ = std::fs::create_dir_all(&shots);
    for scene in ["cornell_box", "textured"] {
        let _ = std::fs::copy(
            work.join(format!("{scene}-srgb-auto")).join("three.png"),
            shots.join(format!("{scene}_three.png")),
        );
        let _ = std::fs::copy(
            work.join(format!("{scene}-srgb-auto")).join("cpu.png"),
            shots.join(format!("{scene}_cpu.png")),
        );
    }
    // Kept on failure, to look at.
    assert!(failures.is_empty(), "{failures:?} (screenshots in {})", work.display());
    let _ = std::fs::remove_dir_all(&work);
}

//! Every glTF lightbake writes, through the Khronos glTF validator (npm `gltf-validator`,
//! installed into `target/gltf-validator` by this test when missing): the bundled scenes, a
//! bake (texture, vertex and deduplicated), and `unwrap` output. No file may have errors.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn validator() -> PathBuf {
    let dir = root().join("target/gltf-validator");
    let module = dir.join("node_modules/gltf-validator");
    if !module.exists() {
        std::fs::create_dir_all(&dir).unwrap();
        let st = Command::new("npm")
            .args(["install", "--silent", "--no-audit", "--no-fund", "--prefix"])
            .arg(&dir)
            .arg("gltf-validator")
            .status()
            .expect("npm (Node.js) is needed to install gltf-validator");
        assert!(st.success(), "npm install gltf-validator failed");
    }
    module
}

fn lightbake(args: &[&str]) {
    let o =
        Command::new(env!("CARGO_BIN_EXE_lightbake")).args(args).output().expect("run lightbake");
    assert!(o.status.success(), "lightbake {args:?}: {}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn everything_lightbake_writes_passes_the_khronos_validator() {
    let module = validator();
    let work = std::env::temp_dir().join(format!("lb-validate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    let mut files: Vec<PathBuf> =
        ["cornell_box", "sunroom", "instances", "textured", "palette", "cutouts"]
            .iter()
            .map(|s| root().join("scenes").join(format!("{s}.gltf")))
            .collect();
    let scene = root().join("scenes/textured.gltf");
    // `split`: the Cornell box at 200 texels/m on 256-texel pages, where walls and blocks are
    // too large for a page and are split into part instances (one node each).
    for (name, extra) in [
        ("texture", vec![]),
        ("vertex", vec!["--mode", "both"]),
        ("dedup", vec!["--dedup-tolerance", "0.1"]),
        ("split", vec!["--texels-per-unit", "200", "--max-atlas", "256"]),
    ] {
        let out = work.join(name);
        let src = match name {
            "dedup" => root().join("scenes/palette.gltf"),
            "split" => root().join("scenes/cornell_box.gltf"),
            _ => scene.clone(),
        };
        let mut args = vec![
            "bake",
            src.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quality",
            "draft",
            "--quiet",
        ];
        if name != "split" {
            args.extend(["--texel-budget", "8192"]);
        }
        args.extend(extra);
        lightbake(&args);
        if name == "split" {
            let report: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                    .unwrap();
            let splits = report["instance_splits"].as_array().unwrap();
            assert!(
                !splits.is_empty(),
                "the Cornell box at 200 texels/m on 256-texel pages splits an instance"
            );
            assert_eq!(
                report["settings"]["texels_per_unit"].as_f64().unwrap(),
                200.0,
                "and keeps the density"
            );
        }
        files.push(out.join("baked.gltf"));
    }
    let glb = work.join("unwrapped.glb");
    lightbake(&[
        "unwrap",
        root().join("scenes/instances.gltf").to_str().unwrap(),
        "--out",
        glb.to_str().unwrap(),
    ]);
    files.push(glb);
    let o = Command::new("node")
        .arg(root().join("tests/gltf_validate.js"))
        .args(&files)
        .env("GLTF_VALIDATOR", &module)
        .output()
        .expect("node");
    let out = String::from_utf8_lossy(&o.stdout);
    eprintln!("{out}");
    assert!(o.status.success(), "validator errors:\n{out}\n{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(out.lines().count(), files.len());
    let _ = std::fs::remove_dir_all(&work);
}

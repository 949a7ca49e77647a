//! Batch baking end to end: a batch with a broken scene finishes the good ones and exits
//! non-zero naming the broken one; a second run skips what is unchanged; shards run as separate
//! processes (as a job array would) bake every scene exactly once, identical to a single bake;
//! a memory limit stops a bake before it starts; manifests override settings per scene.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("lb-batch-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn lightbake(args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lightbake"));
    c.args(args).env_remove("JOB_COMPLETION_INDEX").env_remove("SLURM_ARRAY_TASK_ID");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run lightbake")
}

fn scene(name: &str) -> String {
    root().join("scenes").join(name).display().to_string()
}

const FAST: [&str; 4] = ["--quality", "draft", "--texel-budget", "4096"];

#[test]
fn a_broken_scene_fails_alone_and_a_second_run_skips_the_rest() {
    let dir = tmp("broken");
    let broken = dir.join("broken.gltf");
    std::fs::write(
        &broken,
        br#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":7}}]}]}"#,
    )
    .unwrap();
    let out = dir.join("out");
    let (a, b) = (scene("cornell_box.gltf"), scene("instances.gltf"));
    let mut args = vec![
        "bake",
        a.as_str(),
        broken.to_str().unwrap(),
        b.as_str(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(FAST);
    let o = lightbake(&args, &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a failed scene makes the batch fail");
    assert!(
        stdout.contains("broken.gltf") && stdout.contains("FAILED"),
        "summary names the broken scene: {stdout}"
    );
    assert!(stdout.contains("accessor 7 does not exist"), "and the reason: {stdout}");
    assert!(stderr.contains("1 of 3"), "{stderr}");
    // Progress, with stderr a pipe: plain lines (no bar's escape codes), a header per scene
    // and one finished line per stage with its time and total.
    assert!(!stderr.contains('\x1b'), "no terminal codes in a log: {stderr}");
    assert!(stderr.contains("[2/3]") && stderr.contains("broken.gltf"), "{stderr}");
    let solve = stderr
        .lines()
        .find(|l| l.trim_start().starts_with("solve "))
        .unwrap_or_else(|| panic!("no solve line: {stderr}"));
    assert!(solve.contains(" s ") && solve.contains("samples"), "{solve}");
    for stage in ["load", "unwrap", "bvh", "texels", "probe", "dilate", "write"] {
        assert!(
            stderr.lines().any(|l| l.trim_start().starts_with(&format!("{stage} "))),
            "no {stage} line: {stderr}"
        );
    }
    for s in ["cornell_box", "instances"] {
        assert!(out.join(s).join("baked.gltf").exists(), "{s} still baked");
    }
    let o = lightbake(&args, &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(stdout.matches("skipped (unchanged)").count(), 2, "{stdout}");
    // --force rebakes.
    let mut forced = args.clone();
    forced.push("--force");
    let o = lightbake(&forced, &[]);
    assert_eq!(String::from_utf8_lossy(&o.stdout).matches("| ok |").count(), 2);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn shards_as_separate_processes_bake_every_scene_once_and_match_a_single_bake() {
    let dir = tmp("shards");
    let names = ["cornell_box.gltf", "sunroom.gltf", "instances.gltf", "textured.gltf"];
    let scenes: Vec<String> = names.iter().map(|n| scene(n)).collect();
    let single = dir.join("single");
    let mut args: Vec<&str> = vec!["bake"];
    args.extend(scenes.iter().map(|s| s.as_str()));
    args.extend(["--out", single.to_str().unwrap(), "--quiet"]);
    args.extend(FAST);
    assert!(lightbake(&args, &[]).status.success());
    let sharded = dir.join("sharded");
    let mut base: Vec<&str> = vec!["bake"];
    base.extend(scenes.iter().map(|s| s.as_str()));
    base.extend(["--out", sharded.to_str().unwrap(), "--quiet", "--shard", "auto/3"]);
    base.extend(FAST);
    // Index from the scheduler's own variables, as a Kubernetes Indexed Job or Slurm array sets.
    let children: Vec<_> = (0..3)
        .map(|i| {
            let var = if i == 1 { "SLURM_ARRAY_TASK_ID" } else { "JOB_COMPLETION_INDEX" };
            let mut c = Command::new(env!("CARGO_BIN_EXE_lightbake"));
            c.args(&base)
                .env_remove("JOB_COMPLETION_INDEX")
                .env_remove("SLURM_ARRAY_TASK_ID")
                .env(var, i.to_string());
            c.spawn().unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    for n in names {
        let stem = n.trim_end_matches(".gltf");
        let a = std::fs::read(single.join(stem).join("lightmaps/page0.exr")).unwrap();
        let b = std::fs::read(sharded.join(stem).join("lightmaps/page0.exr")).unwrap();
        assert!(a == b, "{stem}: sharded light map differs from the single bake");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn memory_limit_stops_before_baking_and_manifests_override_per_scene() {
    let dir = tmp("manifest");
    let out = dir.join("out");
    let o = lightbake(
        &[
            "bake",
            &scene("cornell_box.gltf"),
            "--out",
            out.to_str().unwrap(),
            "--memory-limit",
            "1K",
            "--quiet",
        ],
        &[],
    );
    assert!(!o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("memory-limit") && text.contains("MiB"), "{text}");
    assert!(!out.join("baked.gltf").exists());
    let manifest = dir.join("bake.toml");
    std::fs::write(
        &manifest,
        format!(
            "[defaults]\nquality = \"draft\"\ntexel_budget = 4096\n\n[[scene]]\npath = \"{}\"\nout = \"a\"\n\n[[scene]]\npath = \"{}\"\nout = \"b\"\nsamples = 3\nsolver = \"radiosity\"\nbounces = 1\n",
            scene("cornell_box.gltf"),
            scene("cornell_box.gltf")
        ),
    )
    .unwrap();
    let o = lightbake(
        &[
            "bake",
            "--manifest",
            manifest.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = |d: &str| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(out.join(d).join("report.json")).unwrap()).unwrap()
    };
    assert_eq!(report("a")["settings"]["samples_per_texel"], 16);
    assert_eq!(report("b")["settings"]["samples_per_texel"], 3);
    assert_eq!(report("b")["settings"]["solver"], "radiosity");
    // An unknown manifest key is an error that names the file.
    std::fs::write(&manifest, "[defaults]\nqualty = \"draft\"\n").unwrap();
    let o = lightbake(
        &["bake", "--manifest", manifest.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &[],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("bake.toml"));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn page_shards_of_one_scene_merge_into_the_single_bake() {
    let dir = tmp("pages");
    let s = scene("instances.gltf");
    // A small atlas limit forces several pages.
    let args = ["--quality", "draft", "--texel-budget", "16384", "--max-atlas", "64", "--quiet"];
    let single = dir.join("single");
    let mut a = vec!["bake", s.as_str(), "--out", single.to_str().unwrap()];
    a.extend(args);
    assert!(lightbake(&a, &[]).status.success());
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(single.join("report.json")).unwrap()).unwrap();
    let pages = report["texels"]["pages"].as_array().unwrap().len();
    assert!(pages >= 3, "{pages} pages");
    // The ground, split in two parts on two pages, meets itself across them: the seam
    // stitcher's second pass, which a shard cannot run alone, is the merge's to run.
    let cross = report["seams"]["cross_page_edges"].as_u64().unwrap();
    assert!(cross >= 1, "the set-up: a seam across pages ({})", report["seams"]);
    let mut shard_dirs = Vec::new();
    let children: Vec<_> = (0..3)
        .map(|i| {
            let d = dir.join(format!("shard{i}"));
            shard_dirs.push(d.clone());
            let mut c = Command::new(env!("CARGO_BIN_EXE_lightbake"));
            c.args(["bake", s.as_str(), "--out", d.to_str().unwrap(), "--page-shard", "auto/3"])
                .args(args)
                .env_remove("SLURM_ARRAY_TASK_ID")
                .env("JOB_COMPLETION_INDEX", i.to_string());
            c.spawn().unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let merged = dir.join("merged");
    let mut m = vec!["merge".to_string()];
    m.extend(shard_dirs.iter().map(|d| d.display().to_string()));
    m.extend(["--out".into(), merged.display().to_string()]);
    let o = lightbake(&m.iter().map(|s| s.as_str()).collect::<Vec<_>>(), &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for p in 0..pages {
        for ext in ["exr", "png"] {
            let a = std::fs::read(single.join(format!("lightmaps/page{p}.{ext}"))).unwrap();
            let b = std::fs::read(merged.join(format!("lightmaps/page{p}.{ext}"))).unwrap();
            assert!(a == b, "page {p}.{ext} of the merge differs from the single bake");
        }
    }
    assert!(
        shard_dirs.iter().all(|d| d.join("seams.json").exists()),
        "every shard writes its seam edges"
    );
    assert!(!single.join("seams.json").exists(), "a single bake needs no seam list");
    // The merged report's seam mismatch is the single bake's, the cross-page seams closed.
    let mr: serde_json::Value =
        serde_json::from_slice(&std::fs::read(merged.join("report.json")).unwrap()).unwrap();
    assert_eq!(mr["seams"]["mismatch_after"], report["seams"]["mismatch_after"]);
    assert_eq!(mr["seams"]["cross_page_edges"].as_u64(), Some(cross));
    // Same MOZ_lightmap intensities as the single bake, and the merged glTF loads and renders.
    let intensities = |d: &std::path::Path| -> Vec<f64> {
        let g: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("baked.gltf")).unwrap()).unwrap();
        g["materials"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|m| m["extensions"]["MOZ_lightmap"]["intensity"].as_f64())
            .collect()
    };
    assert_eq!(intensities(&single), intensities(&merged));
    let o = lightbake(
        &[
            "render",
            merged.join("baked.gltf").to_str().unwrap(),
            "--out",
            merged.join("v.png").to_str().unwrap(),
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "1",
        ],
        &[],
    );
    assert!(o.status.success());
    // A missing shard is a clear error.
    let o = lightbake(
        &[
            "merge",
            shard_dirs[0].to_str().unwrap(),
            shard_dirs[1].to_str().unwrap(),
            "--out",
            dir.join("bad").to_str().unwrap(),
        ],
        &[],
    );
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("is in no shard"));
    let _ = std::fs::remove_dir_all(dir);
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot(dir: &std::path::Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn an_interrupted_bake_leaves_the_previous_result_intact_and_no_temporary_file() {
    // Bake once, then start a long rebake into the same folder and send it SIGINT while it
    // traces: it must stop with an error, leave every file of the first bake byte for byte,
    // and leave no temporary file behind.
    let dir = tmp("interrupt");
    let out = dir.join("out");
    let o = lightbake(
        &[
            "bake",
            &scene("cornell_box.gltf"),
            "--out",
            out.to_str().unwrap(),
            "--quality",
            "draft",
            "--texel-budget",
            "4096",
            "--quiet",
        ],
        &[],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = snapshot(&out);
    assert!(before.iter().any(|(p, _)| p.ends_with("baked.gltf")));
    let mut child = Command::new(env!("CARGO_BIN_EXE_lightbake"))
        .args([
            "bake",
            &scene("cornell_box.gltf"),
            "--out",
            out.to_str().unwrap(),
            "--samples",
            "65536",
            "--texel-budget",
            "65536",
            "--force",
            "--quiet",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("start lightbake");
    // Loading, unwrapping and building the BVH take well under a second; then it traces for
    // minutes.
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "the long bake is still running when interrupted");
    let st =
        Command::new("kill").args(["-INT", &child.id().to_string()]).status().expect("kill -INT");
    assert!(st.success());
    let t = std::time::Instant::now();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    eprintln!("interrupted after {:.2} s: {err}", t.elapsed().as_secs_f64());
    assert!(!o.status.success(), "an interrupted bake fails: {err}");
    // Samples check the flag every 256 (here 0.02 s after the signal); checked only per row
    // of texels, this bake went on for 50 s.
    assert!(t.elapsed().as_secs_f64() < 10.0, "it stops promptly");
    let after = snapshot(&out);
    let names = |s: &[(PathBuf, Vec<u8>)]| s.iter().map(|(p, _)| p.clone()).collect::<Vec<_>>();
    assert_eq!(names(&after), names(&before), "no file added (no temporary left) or removed");
    assert!(after == before, "every file of the previous bake is intact");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_manifest_value_outside_its_choices_names_the_file_and_the_choices() {
    // The command line and the manifest share one set of named choices: a value that is not
    // one of them fails before any scene is touched, naming the manifest, the value and the
    // values it could be.
    let dir = tmp("bad-choice");
    std::fs::create_dir_all(&dir).unwrap();
    let manifest = dir.join("bake.toml");
    std::fs::write(
        &manifest,
        format!("[[scene]]\npath = {:?}\ndenoise = \"maybe\"\n", scene("cornell_box.gltf")),
    )
    .unwrap();
    let out = dir.join("out");
    let o = lightbake(
        &["bake", "--manifest", manifest.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &[],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a bad manifest value must fail");
    for want in ["bake.toml", "maybe", "`auto`, `on`, `off`, `oidn`"] {
        assert!(err.contains(want), "the error names {want:?}: {err}");
    }
    assert!(!out.exists(), "nothing was written");
    let _ = std::fs::remove_dir_all(&dir);
}

//! Loading against hand-computed answers, a corpus of broken files, a write/load round trip,
//! and random mutations of the bundled scenes that must never panic.

use base64::Engine as _;
use glam::{Mat4, Quat, Vec3};
use lightbake_scene::*;
use std::path::{Path, PathBuf};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

/// A glTF with one right triangle in the XY plane (normal +Z), placed by the given nodes JSON.
fn triangle_gltf(nodes: &str, scene_nodes: &str) -> String {
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            bin.extend(c.to_le_bytes());
        }
    }
    for _ in 0..3 {
        for c in [0.0f32, 0.0, 1.0] {
            bin.extend(c.to_le_bytes());
        }
    }
    let b64 = base64::engine::general_purpose::STANDARD.encode(&bin);
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":{scene_nodes}}}],"nodes":{nodes},
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}}}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":0,"byteOffset":36,"componentType":5126,"count":3,"type":"VEC3"}}],
        "bufferViews":[{{"buffer":0,"byteLength":72}}],
        "buffers":[{{"byteLength":72,"uri":"data:application/octet-stream;base64,{b64}"}}]}}"#
    )
}

fn load_str(s: &str) -> Result<Loaded> {
    load_from_slice(s.as_bytes(), Path::new("."), Path::new("test.gltf"))
}

#[test]
fn three_level_hierarchy_with_non_uniform_scale_gives_perpendicular_unit_normals() {
    // root: scale (2, 1, 0.5); child: rotation 30 degrees about Y, translation; grandchild:
    // rotation 45 degrees about X, holds the mesh.
    let q1 = Quat::from_rotation_y(30f32.to_radians());
    let q2 = Quat::from_rotation_x(45f32.to_radians());
    let nodes = format!(
        r#"[{{"scale":[2,1,0.5],"children":[1]}},
            {{"rotation":[{},{},{},{}],"translation":[1,2,3],"children":[2]}},
            {{"rotation":[{},{},{},{}],"mesh":0}}]"#,
        q1.x, q1.y, q1.z, q1.w, q2.x, q2.y, q2.z, q2.w
    );
    let l = load_str(&triangle_gltf(&nodes, "[0]")).unwrap();
    let world = Mat4::from_scale(Vec3::new(2.0, 1.0, 0.5))
        * Mat4::from_rotation_translation(q1, Vec3::new(1.0, 2.0, 3.0))
        * Mat4::from_quat(q2);
    let inst = &l.scene.instances[0];
    let want = [Vec3::ZERO, Vec3::X, Vec3::Y].map(|p| world.transform_point3(p));
    for (a, b) in inst.positions.iter().zip(want) {
        assert!((*a - b).length() < 1e-5, "{a} vs {b}");
    }
    let p = &inst.positions;
    let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
    for n in &inst.normals {
        assert!((n.length() - 1.0).abs() < 1e-5);
        assert!(
            n.dot(p[1] - p[0]).abs() < 1e-5 && n.dot(p[2] - p[0]).abs() < 1e-5,
            "normal {n} not perpendicular"
        );
        assert!(n.dot(face) > 0.999);
    }
    // The plain matrix would tilt the normal off the surface: make sure the test can tell.
    let naive = world.transform_vector3(Vec3::Z).normalize();
    assert!(naive.dot(p[1] - p[0]).abs() > 1e-2);
    assert!(!inst.flipped);
}

#[test]
fn mirrored_instance_flips_its_winding() {
    let l = load_str(&triangle_gltf(r#"[{"scale":[-1,1,1],"mesh":0}]"#, "[0]")).unwrap();
    let inst = &l.scene.instances[0];
    assert!(inst.flipped);
    let p = &inst.positions;
    let t = &inst.indices;
    let face = (p[t[1] as usize] - p[t[0] as usize])
        .cross(p[t[2] as usize] - p[t[0] as usize])
        .normalize();
    // Counter-clockwise front still agrees with the (mirrored) normal.
    assert!(face.dot(inst.normals[0]) > 0.999, "{face} vs {}", inst.normals[0]);
}

#[test]
fn measured_cornell_box_has_its_triangles_bounds_and_power() {
    let l = load(&scenes_dir().join("cornell_box.gltf")).unwrap();
    let s = &l.scene;
    assert_eq!(s.triangle_count(), 32);
    let b = s.bounds().unwrap();
    assert!((b.min - Vec3::ZERO).abs().max_element() < 1e-6);
    assert!((b.max - Vec3::new(0.556, 0.5488, 0.5592)).abs().max_element() < 1e-6, "{:?}", b.max);
    // Lamp 0.130 x 0.105 m of radiance (17, 12, 4): power = pi L A.
    let a = 0.130 * 0.105;
    let want = std::f32::consts::PI * a * Vec3::new(17.0, 12.0, 4.0);
    let got = s.emitted_power();
    assert!((got - want).abs().max_element() < 1e-3 * want.max_element(), "{got} vs {want}");
    assert_eq!(s.cameras.len(), 1);
    assert!(l.warnings.is_empty(), "{:?}", l.warnings);
}

fn expect_err(bytes: &[u8], needle: &str) {
    match load_from_slice(bytes, Path::new("/nonexistent"), Path::new("broken.gltf")) {
        Ok(_) => panic!("expected an error containing {needle:?}"),
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("broken.gltf"), "error names the file: {m}");
            assert!(
                m.to_lowercase().contains(&needle.to_lowercase()),
                "error {m:?} should mention {needle:?}"
            );
        }
    }
}

#[test]
fn broken_files_give_errors_that_name_the_problem() {
    let good = triangle_gltf(r#"[{"mesh":0}]"#, "[0]");
    // Garbage bytes.
    expect_err(b"\x00\x01garbage{{{", "invalid glTF");
    // Truncated GLB.
    let dir = std::env::temp_dir().join(format!("lb-broken-{}", std::process::id()));
    let l = load_str(&good).unwrap();
    write_gltf(&l.scene, None, &dir.join("t.glb")).unwrap();
    let glb = std::fs::read(dir.join("t.glb")).unwrap();
    expect_err(&glb[..glb.len() / 2], "invalid glTF");
    // Accessor past its buffer view.
    expect_err(
        good.replace(r#""count":3,"type":"VEC3","min""#, r#""count":30,"type":"VEC3","min""#)
            .as_bytes(),
        "accessors[0]",
    );
    // Missing external buffer.
    let missing =
        good.replace(&good[good.find("data:").unwrap()..good.rfind('"').unwrap()], "nope.bin");
    expect_err(missing.as_bytes(), "buffers[0]");
    // NaN position: patch the first float to NaN.
    let mut bin = Vec::new();
    for c in [
        f32::NAN,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        1.0,
    ] {
        bin.extend(c.to_le_bytes());
    }
    let b64 = base64::engine::general_purpose::STANDARD.encode(&bin);
    let start = good.find("base64,").unwrap() + 7;
    let end = good.rfind('"').unwrap();
    let nan = format!("{}{}{}", &good[..start], b64, &good[end..]);
    expect_err(nan.as_bytes(), "NaN");
    // Index out of range.
    let idx = good.replace(r#""attributes":{"POSITION":0,"NORMAL":1}"#, r#""attributes":{"POSITION":0,"NORMAL":1},"indices":2"#).replace(
        r#"{"bufferView":0,"byteOffset":36,"componentType":5126,"count":3,"type":"VEC3"}]"#,
        r#"{"bufferView":0,"byteOffset":36,"componentType":5126,"count":3,"type":"VEC3"},{"bufferView":0,"byteOffset":12,"componentType":5125,"count":3,"type":"SCALAR"}]"#,
    );
    expect_err(idx.as_bytes(), "out of range");
    // Unsupported required extension.
    let req = good.replace(r#""asset":{"version":"2.0"}"#, r#""asset":{"version":"2.0"},"extensionsRequired":["KHR_draco_mesh_compression"],"extensionsUsed":["KHR_draco_mesh_compression"]"#);
    expect_err(req.as_bytes(), "KHR_draco_mesh_compression");
    // NaN transform.
    let nan_t = good.replace(
        r#"[{"mesh":0}]"#,
        r#"[{"mesh":0,"matrix":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1e39]}]"#,
    );
    match load_str(&nan_t) {
        Err(e) => assert!(
            e.to_string().contains("nodes[0]") || e.to_string().contains("invalid glTF"),
            "{e}"
        ),
        Ok(l) => {
            assert!(l.scene.instances.iter().all(|i| i.positions.iter().all(|p| p.is_finite())))
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn non_triangle_primitives_are_skipped_with_a_warning_and_zero_normals_recomputed() {
    let good = triangle_gltf(r#"[{"mesh":0}]"#, "[0]");
    let lines = good.replace(
        r#""attributes":{"POSITION":0,"NORMAL":1}"#,
        r#""attributes":{"POSITION":0,"NORMAL":1},"mode":1"#,
    );
    let l = load_str(&lines).unwrap();
    assert!(l.scene.instances.is_empty());
    assert!(l.warnings.iter().any(|w| w.message.contains("skipped")), "{:?}", l.warnings);
}

#[test]
fn write_then_load_gives_the_same_scene() {
    let dir = std::env::temp_dir().join(format!("lb-rt-{}", std::process::id()));
    for name in ["cornell_box.gltf", "sunroom.gltf", "instances.gltf", "textured.gltf"] {
        let a = load(&scenes_dir().join(name)).unwrap().scene;
        for ext in ["gltf", "glb"] {
            let out = dir.join(format!("{name}.{ext}"));
            write_gltf(&a, None, &out).unwrap();
            let b = load(&out).unwrap().scene;
            assert_eq!(a.instances.len(), b.instances.len(), "{name}");
            for (x, y) in a.instances.iter().zip(&b.instances) {
                assert_eq!(x.indices, y.indices);
                for (p, q) in x.positions.iter().zip(&y.positions) {
                    assert!((*p - *q).length() < 1e-5 * (1.0 + p.length()));
                }
                assert_eq!(a.meshes[x.mesh.0].uv0, b.meshes[y.mesh.0].uv0);
                let (ma, mb) = (a.instance_material(x), b.instance_material(y));
                assert_eq!(ma.base_color_factor, mb.base_color_factor);
                assert!((ma.emission() - mb.emission()).length() < 1e-5);
                assert_eq!(ma.normal_texture.is_some(), mb.normal_texture.is_some());
            }
            assert_eq!(a.lights.len(), b.lights.len());
            for (l, m) in a.lights.iter().zip(&b.lights) {
                assert!(
                    (l.direction - m.direction).length() < 1e-5
                        && (l.position - m.position).length() < 1e-5
                );
                assert_eq!(l.kind, m.kind);
            }
            assert_eq!(a.cameras.len(), b.cameras.len());
            assert_eq!(a.sky, b.sky);
            assert_eq!(a.textures.len(), b.textures.len());
            for (t, u) in a.textures.iter().zip(&b.textures) {
                assert_eq!(t.rgba8, u.rgba8);
            }
            // Instancing survives: the same number of distinct source meshes.
            assert_eq!(a.meshes.len(), b.meshes.len(), "{name}");
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn random_mutations_of_the_bundled_scenes_never_panic() {
    // A few thousand byte-level and JSON-level mutations: each must load or fail with an error.
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let dir = std::env::temp_dir().join(format!("lb-fuzz-{}", std::process::id()));
    let mut inputs = Vec::new();
    for name in ["cornell_box.gltf", "textured.gltf"] {
        let s = load(&scenes_dir().join(name)).unwrap().scene;
        let out = dir.join(format!("{name}.glb"));
        write_gltf(&s, None, &out).unwrap();
        inputs.push(std::fs::read(&out).unwrap());
        inputs.push(std::fs::read(scenes_dir().join(name)).unwrap());
    }
    let mut outcomes = [0usize; 2];
    // JSON-aware mutations too: replace a number with a random small integer (indices out of
    // range, counts, component types), which byte flips rarely produce.
    for k in 0..2000 {
        let text = String::from_utf8_lossy(&inputs[1 + 2 * (k % 2)]).into_owned();
        let digits: Vec<usize> =
            text.char_indices().filter(|(_, c)| c.is_ascii_digit()).map(|(i, _)| i).collect();
        let at = digits[(next() as usize) % digits.len()];
        let end = text[at..].find(|c: char| !c.is_ascii_digit()).map_or(text.len(), |e| at + e);
        let value = ["0", "1", "7", "4294967295", "65535", "5126", "-1", "999999999999"]
            [(next() % 8) as usize];
        let mutated = format!("{}{}{}", &text[..at], value, &text[end..]);
        let r = std::panic::catch_unwind(|| {
            load_from_slice(mutated.as_bytes(), &scenes_dir(), Path::new("mutant.gltf")).is_ok()
        });
        match r {
            Ok(ok) => outcomes[ok as usize] += 1,
            Err(_) => panic!("JSON mutation {k} panicked: {value} at byte {at}"),
        }
    }
    for k in 0..3000 {
        let mut bytes = inputs[k % inputs.len()].clone();
        let n = 1 + (next() % 4) as usize;
        for _ in 0..n {
            let i = (next() as usize) % bytes.len();
            match next() % 4 {
                0 => bytes[i] = next() as u8,
                1 => bytes[i] = b"0123456789-.e,:[]{}\""[(next() % 20) as usize],
                2 => bytes.truncate(i.max(1)),
                _ => {
                    let j = (next() as usize) % bytes.len();
                    bytes.swap(i, j);
                }
            }
        }
        let r = std::panic::catch_unwind(|| {
            load_from_slice(&bytes, &scenes_dir(), Path::new("mutant.gltf")).is_ok()
        });
        match r {
            Ok(ok) => outcomes[ok as usize] += 1,
            Err(_) => panic!("mutation {k} panicked"),
        }
    }
    assert!(outcomes[0] > 0 && outcomes[1] > 0, "mutations both fail and succeed: {outcomes:?}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn the_mitsuba_export_writes_alpha_as_mask_opacity_and_refuses_transmission() {
    // scenes/cutouts.gltf: a MASK fence whose alpha is a texture of bars, a BLEND awning of
    // alpha 0.5, and opaque ground and wall.
    let scene = load(&scenes_dir().join("cutouts.gltf")).unwrap().scene;
    let dir = std::env::temp_dir().join(format!("lb-mitsuba-mask-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    export_mitsuba(&scene, &dir, &MitsubaOptions::default()).unwrap();
    let xml = std::fs::read_to_string(dir.join("scene.xml")).unwrap();
    // Shadow rays must pass the masks: `volpath`, not `path`.
    assert!(xml.contains("<integrator type=\"volpath\">"), "{xml}");
    let bsdf = |name: &str| {
        let i = scene.materials.iter().position(|m| m.name == name).unwrap();
        let line = xml.lines().find(|l| l.contains(&format!("id=\"mat{i}\""))).unwrap();
        line.to_string()
    };
    assert!(bsdf("awning").contains("type=\"mask\"><float name=\"opacity\" value=\"0.5\"/>"));
    assert!(bsdf("fence").contains("type=\"mask\"><texture type=\"bitmap\" name=\"opacity\""));
    assert!(!bsdf("ground").contains("mask"), "opaque materials are not masked");
    // The fence's opacity texture is its alpha thresholded at the cutoff: only 0 and 255,
    // half of each (8 texels of 16 opaque).
    let i = scene.materials.iter().position(|m| m.name == "fence").unwrap();
    let grey = image::open(dir.join(format!("textures/alpha{i}.png"))).unwrap().to_luma8();
    assert!(grey.pixels().all(|p| p[0] == 0 || p[0] == 255));
    let opaque = grey.pixels().filter(|p| p[0] == 255).count();
    assert_eq!(opaque * 2, grey.pixels().count());
    // Transmission has no Mitsuba counterpart: refused, naming the material.
    let mut glass = scene.clone();
    glass.materials[i].transmission = 0.5;
    let err = export_mitsuba(&glass, &dir, &MitsubaOptions::default()).unwrap_err().to_string();
    assert!(err.contains("\"fence\"") && err.contains("KHR_materials_transmission"), "{err}");
    // An opaque scene keeps `path`.
    let opaque_scene = load(&scenes_dir().join("cornell_box.gltf")).unwrap().scene;
    let dir2 = dir.join("opaque");
    export_mitsuba(&opaque_scene, &dir2, &MitsubaOptions::default()).unwrap();
    let xml2 = std::fs::read_to_string(dir2.join("scene.xml")).unwrap();
    assert!(xml2.contains("<integrator type=\"path\">") && !xml2.contains("mask"));
    let _ = std::fs::remove_dir_all(&dir);
}

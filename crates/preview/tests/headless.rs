//! Headless renders with closed-form answers: blending order from two opposite viewpoints,
//! alpha testing, and each debug view of a constant light map.
//!
//! These need a wgpu adapter; `scripts/setup-preview.sh` (run by `scripts/test.sh`) installs
//! Mesa's lavapipe where none is present. Without one they fail, unless `LIGHTBAKE_SKIP_GPU=1`
//! says to skip them.

use glam::{Mat4, Vec2, Vec3, Vec4};
use lightbake_preview::headless::{render_linear, Gpu};
use lightbake_preview::{LightmapPage, PreviewScene, ViewMode, ViewParams};
use lightbake_scene::*;

/// The GPU, or `None` (the test skips, loudly and counted: `target/skipped-tests.log`, which
/// `scripts/test.sh` prints) when there is no adapter and `LIGHTBAKE_SKIP_GPU` is set and not
/// `0`. Without that, no adapter is a failure, and so it is under `CI=true` (as every skip
/// there that `tests/skip-allowed.toml` does not list, which names none of these).
#[track_caller]
fn gpu() -> Option<Gpu> {
    match Gpu::new() {
        Ok(g) => Some(g),
        Err(e)
            if std::env::var("LIGHTBAKE_SKIP_GPU").is_ok_and(|v| v != "0")
                && !std::env::var("CI").is_ok_and(|v| v == "true") =>
        {
            let at = std::panic::Location::caller();
            eprintln!("SKIPPED headless test at {at}: {e}");
            let log = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../target/skipped-tests.log");
            if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(log) {
                use std::io::Write;
                let _ = writeln!(f, "preview headless test at {at}: {e}");
            }
            None
        }
        Err(e) => panic!("{e}"),
    }
}

/// A quad in the plane z = `z`, spanning [-1, 1]^2, facing +Z, with one vertex colour.
fn quad(
    positions: &mut Vec<Vec3>,
    colors: &mut Vec<Vec4>,
    indices: &mut Vec<u32>,
    z: f32,
    color: Vec3,
) {
    let b = positions.len() as u32;
    positions.extend([
        Vec3::new(-1.0, -1.0, z),
        Vec3::new(1.0, -1.0, z),
        Vec3::new(1.0, 1.0, z),
        Vec3::new(-1.0, 1.0, z),
    ]);
    colors.extend([color.extend(1.0); 4]);
    indices.extend([b, b + 1, b + 2, b, b + 2, b + 3]);
}

fn scene_of(mesh: Mesh, material: Material) -> Scene {
    let mut s = Scene::default();
    s.materials.push(material);
    s.meshes.push(mesh);
    s.instances
        .push(Instance::new(&s.meshes[0], MeshId(0), 0, "quads".into(), Mat4::IDENTITY).unwrap());
    s
}

fn mesh(
    positions: Vec<Vec3>,
    colors: Option<Vec<Vec4>>,
    uv1: Option<Vec<Vec2>>,
    indices: Vec<u32>,
) -> Mesh {
    let n = positions.len();
    Mesh {
        name: "m".into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions,
        normals: vec![Vec3::Z; n],
        tangents: None,
        uv0: Some(vec![Vec2::ZERO; n]),
        uv1,
        colors,
        indices,
        material: MaterialId(0),
        lightmap: None,
        lightmap_directional: None,
    }
}

fn view_from(eye: Vec3) -> ViewParams {
    let cam = Camera {
        name: "c".into(),
        yfov: 0.5,
        aspect_ratio: None,
        znear: 0.01,
        zfar: None,
        world_from_camera: glam::camera::rh::view::look_at_mat4(eye, Vec3::ZERO, Vec3::Y).inverse(),
        node: 0,
    };
    let mut v = ViewParams::from_camera(&cam, Vec3::ZERO);
    v.linear_output = true;
    v
}

fn center(img: &[Vec3], w: u32, h: u32) -> Vec3 {
    img[(h / 2 * w + w / 2) as usize]
}

#[test]
fn blended_quads_composite_back_to_front_from_both_sides() {
    let Some(gpu) = gpu() else { return };
    // Two half-transparent double-sided layers, red at z = +0.5 and blue at z = -0.5, in one
    // primitive (so that only per-triangle sorting can order them), over a black background.
    // Lit by vertex light maps of value 1, so each layer's radiance is its vertex colour.
    let (mut p, mut c, mut i) = (Vec::new(), Vec::new(), Vec::new());
    quad(&mut p, &mut c, &mut i, 0.5, Vec3::X);
    quad(&mut p, &mut c, &mut i, -0.5, Vec3::Z);
    let m = Material {
        base_color_factor: Vec4::new(1.0, 1.0, 1.0, 0.5),
        alpha_mode: AlphaMode::Blend,
        double_sided: true,
        ..Default::default()
    };
    let scene = PreviewScene::new(scene_of(mesh(p, Some(c), None, i), m), vec![], &[None]);
    // Over-compositing, nearest layer a: 0.5 a + 0.5 (0.5 b + 0.5 * 0) = 0.5 a + 0.25 b.
    let front =
        render_linear(&gpu, &scene, &view_from(Vec3::new(0.0, 0.0, 4.0)), 32, 32, 1).unwrap();
    let back =
        render_linear(&gpu, &scene, &view_from(Vec3::new(0.0, 0.0, -4.0)), 32, 32, 1).unwrap();
    let (f, b) = (center(&front, 32, 32), center(&back, 32, 32));
    assert!(f.abs_diff_eq(Vec3::new(0.5, 0.0, 0.25), 0.01), "seen from +Z (red in front): {f}");
    assert!(b.abs_diff_eq(Vec3::new(0.25, 0.0, 0.5), 0.01), "seen from -Z (blue in front): {b}");
}

#[test]
fn blended_layer_behind_an_opaque_one_is_hidden_and_in_front_is_composited() {
    let Some(gpu) = gpu() else { return };
    // Opaque green at z = 0 and a blended red layer at z = +0.5 (one instance each).
    let (mut p, mut c, mut i) = (Vec::new(), Vec::new(), Vec::new());
    quad(&mut p, &mut c, &mut i, 0.0, Vec3::Y);
    let (mut p2, mut c2, mut i2) = (Vec::new(), Vec::new(), Vec::new());
    quad(&mut p2, &mut c2, &mut i2, 0.5, Vec3::X);
    let mut s = Scene::default();
    s.materials.push(Material { double_sided: true, ..Default::default() });
    s.materials.push(Material {
        base_color_factor: Vec4::new(1.0, 1.0, 1.0, 0.25),
        alpha_mode: AlphaMode::Blend,
        double_sided: true,
        ..Default::default()
    });
    s.meshes.push(mesh(p, Some(c), None, i));
    let mut m2 = mesh(p2, Some(c2), None, i2);
    m2.material = MaterialId(1);
    s.meshes.push(m2);
    for k in 0..2 {
        s.instances.push(
            Instance::new(&s.meshes[k], MeshId(k), k, format!("q{k}"), Mat4::IDENTITY).unwrap(),
        );
    }
    let scene = PreviewScene::new(s, vec![], &[None, None]);
    let front = center(
        &render_linear(&gpu, &scene, &view_from(Vec3::new(0.0, 0.0, 4.0)), 16, 16, 1).unwrap(),
        16,
        16,
    );
    let back = center(
        &render_linear(&gpu, &scene, &view_from(Vec3::new(0.0, 0.0, -4.0)), 16, 16, 1).unwrap(),
        16,
        16,
    );
    assert!(front.abs_diff_eq(Vec3::new(0.25, 0.75, 0.0), 0.01), "red over green: {front}");
    assert!(back.abs_diff_eq(Vec3::Y, 0.01), "red hidden behind opaque green: {back}");
}

#[test]
fn alpha_mask_cuts_out_below_the_cutoff() {
    let Some(gpu) = gpu() else { return };
    let (mut p, mut c, mut i) = (Vec::new(), Vec::new(), Vec::new());
    quad(&mut p, &mut c, &mut i, 0.0, Vec3::ONE);
    let cut = |alpha: f32| {
        let m = Material {
            base_color_factor: Vec4::new(0.5, 0.5, 0.5, alpha),
            alpha_mode: AlphaMode::Mask,
            alpha_cutoff: 0.5,
            ..Default::default()
        };
        let mut s = scene_of(mesh(p.clone(), Some(c.clone()), None, i.clone()), m);
        s.sky = Some(Vec3::splat(0.125));
        let scene = PreviewScene::new(s, vec![], &[None]);
        let mut v = view_from(Vec3::new(0.0, 0.0, 4.0));
        v.background = Vec3::splat(0.125);
        center(&render_linear(&gpu, &scene, &v, 16, 16, 1).unwrap(), 16, 16)
    };
    assert!(
        cut(0.4).abs_diff_eq(Vec3::splat(0.125), 1e-3),
        "alpha 0.4 < 0.5 is cut out: the sky shows"
    );
    assert!(cut(0.6).abs_diff_eq(Vec3::splat(0.5), 1e-3), "alpha 0.6 is kept, fully opaque");
}

/// A camera-facing quad with a constant 4x4 light map of 0.3, base colour 0.5 and emission 0.1.
fn lightmapped(mask: Option<Vec<u8>>) -> PreviewScene {
    let p = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    let uv1 =
        vec![Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0)];
    let m = Material {
        base_color_factor: Vec4::new(0.5, 0.5, 0.5, 1.0),
        emissive_factor: Vec3::splat(0.1),
        ..Default::default()
    };
    let page = LightmapPage {
        width: 4,
        height: 4,
        values: vec![Vec3::splat(0.3); 16],
        mask,
        directional: None,
    };
    PreviewScene::new(
        scene_of(mesh(p, None, Some(uv1), vec![0, 1, 2, 0, 2, 3]), m),
        vec![page],
        &[Some(0)],
    )
}

#[test]
fn each_view_shows_what_it_names() {
    let Some(gpu) = gpu() else { return };
    let scene = lightmapped(None);
    let at = |mode: ViewMode, eye: Vec3| {
        let mut v = view_from(eye);
        v.mode = mode;
        render_linear(&gpu, &scene, &v, 64, 64, 1).unwrap()
    };
    let front = Vec3::new(0.0, 0.0, 4.0);
    let c = |img: Vec<Vec3>| center(&img, 64, 64);
    assert!(c(at(ViewMode::Composite, front)).abs_diff_eq(Vec3::splat(0.5 * 0.3 + 0.1), 1e-3));
    assert!(c(at(ViewMode::Lightmap, front)).abs_diff_eq(Vec3::splat(0.3), 1e-3));
    assert!(c(at(ViewMode::BaseColor, front)).abs_diff_eq(Vec3::splat(0.5), 1e-3));
    // The single-sided back face gets neither light map nor emission: black, as in the CPU
    // renderer and Mitsuba.
    assert!(c(at(ViewMode::Composite, -front)).abs_diff_eq(Vec3::ZERO, 1e-6));
    // The texel grid draws lines at 4 texel edges across the quad: some pixels are brightened
    // and most are left alone.
    let grid = at(ViewMode::TexelGrid, front);
    let plain = 0.5 * 0.3 + 0.1;
    let lines = grid.iter().filter(|v| v.x > plain + 0.05).count();
    let untouched = grid.iter().filter(|v| (v.x - plain).abs() < 1e-3).count();
    assert!(lines > 20 && untouched > lines, "{lines} grid pixels, {untouched} plain");
}

#[test]
fn invalid_and_empty_texels_are_highlighted() {
    let Some(gpu) = gpu() else { return };
    // Texel (1, 1) is invalid, texel (3, 3) uncovered, the rest valid.
    let mut mask = vec![255u8; 16];
    mask[5] = 128;
    mask[15] = 0;
    let scene = lightmapped(Some(mask));
    let mut v = view_from(Vec3::new(0.0, 0.0, 4.0));
    v.mode = ViewMode::InvalidTexels;
    let img = render_linear(&gpu, &scene, &v, 64, 64, 1).unwrap();
    let magenta = img.iter().filter(|c| c.abs_diff_eq(Vec3::new(1.0, 0.0, 1.0), 1e-3)).count();
    let cyan = img.iter().filter(|c| c.y > 0.5 && c.z > 0.5 && c.x < 0.2).count();
    let plain = img.iter().filter(|c| c.abs_diff_eq(Vec3::splat(0.25), 1e-3)).count();
    // The quad covers about 62 x 62 of the 64 x 64 pixels: one of its 16 texels is about 240.
    assert!((150..=350).contains(&magenta), "{magenta} magenta pixels");
    assert!((150..=350).contains(&cyan), "{cyan} cyan pixels");
    assert!(plain > 10 * magenta, "{plain} plain pixels");
}

#[test]
fn directional_pages_relight_the_normal_map_as_the_cpu_renderer_does() {
    // A camera-facing quad (normal +Z, tangent +X) whose normal map tilts every normal 30
    // degrees towards +X, under a sun from l, 45 degrees towards +X: a page of 0.3 for the
    // vertex normal becomes 0.3 cos 15 / cos 45 for the mapped one, in both modes (one sun
    // is what SH read as a sun plus a sky, and a dominant direction of directionality 1,
    // describe exactly).
    let Some(gpu) = gpu() else { return };
    let l = Vec3::new(45f32.to_radians().sin(), 0.0, 45f32.to_radians().cos());
    let t = 30f32.to_radians();
    let want = 0.3 * (45f32 - 30.0).to_radians().cos() / l.z;
    let u = 0.3 / (4.0 * l.z);
    let planes = [
        (
            lightbake_solver::lightmap::directional::Directional::Sh,
            vec![
                vec![Vec3::splat(u); 16],
                vec![Vec3::splat(2.0 * u * l.x); 16],
                vec![Vec3::ZERO; 16],
                vec![Vec3::splat(2.0 * u * l.z); 16],
            ],
        ),
        (lightbake_solver::lightmap::directional::Directional::Dominant, vec![vec![l; 16]]),
    ];
    for (mode, pl) in planes {
        let p = vec![
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        ];
        let uv1 = vec![
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 0.0),
        ];
        let mut m = mesh(p, None, Some(uv1), vec![0, 1, 2, 0, 2, 3]);
        m.tangents = Some(vec![Vec4::new(1.0, 0.0, 0.0, 1.0); 4]);
        let e = lightbake_geometry::normalmap::encode_normal(Vec3::new(t.sin(), 0.0, t.cos()));
        let mut s = scene_of(
            m,
            Material {
                base_color_factor: Vec4::new(0.5, 0.5, 0.5, 1.0),
                normal_texture: Some(TextureRef { texture: TextureId(0), tex_coord: 0 }),
                normal_scale: 1.0,
                ..Default::default()
            },
        );
        s.textures.push(Texture {
            name: "n".into(),
            width: 1,
            height: 1,
            rgba8: vec![[e[0], e[1], e[2], 255]],
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
            encoded: vec![],
            mime_type: "image/png".into(),
        });
        let page = LightmapPage {
            width: 4,
            height: 4,
            values: vec![Vec3::splat(0.3); 16],
            mask: None,
            directional: Some((mode, pl)),
        };
        let scene = PreviewScene::new(s, vec![page], &[Some(0)]);
        let mut v = view_from(Vec3::new(0.0, 0.0, 4.0));
        v.mode = ViewMode::Lightmap;
        let got = center(&render_linear(&gpu, &scene, &v, 32, 32, 1).unwrap(), 32, 32);
        // The 8-bit normal map is within one code (1/255 of the tilt's sine) of 30 degrees.
        assert!((got.x / want - 1.0).abs() < 0.01, "{mode:?}: {got} against {want}");
        v.mode = ViewMode::Direction;
        let dir = center(&render_linear(&gpu, &scene, &v, 32, 32, 1).unwrap(), 32, 32);
        assert!(
            dir.abs_diff_eq(Vec3::splat(0.5) + 0.5 * l, 1e-3),
            "{mode:?}: direction view {dir}"
        );
    }
}

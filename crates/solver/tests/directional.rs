//! Directional light maps ([`lightbake_solver::lightmap::directional`]) against closed forms: a plane
//! under one sun whose normal map tilts it by +-30 degrees in stripes much finer than a texel,
//! the same under a constant sky, mirrored UVs, a flat map, and thread counts.
//!
//! The plane (2 m square, 2 texels per metre: texels of 50 cm) carries a normal map of 8
//! stripes, 25 cm each, tilting the normal by +30 / -30 degrees about the world x axis. The sun
//! (irradiance pi, so E / pi = cos) comes from 30 degrees off vertical in the tilt's plane: a
//! stripe tilted towards it sees cos 0 = 1, one tilted away cos 60 = 0.5. A plain light map
//! holds one value per texel, two stripes wide, so it cannot show them: the render reads about
//! the mean of the two everywhere.

mod common;
use common::*;
use glam::{Mat4, Quat, Vec3};
use lightbake_geometry::normalmap::encode_normal;
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{instance_layouts, BakeOptions, BakeResult};
use lightbake_solver::lightmap::directional::Directional;
use lightbake_solver::render::{render, LitScene, RenderOptions};
use lightbake_solver::trace::bvh::BvhQuality;
use lightbake_solver::trace::surface::BakeScene;

const SIZE: u32 = 64;
/// Half the view's width on the plane, metres (the camera is 3 m above it, looking down).
const HALF_VIEW: f32 = 0.9;
const TILT_DEG: f32 = 30.0;

/// The stripes' normal map: 64 x 1 texels, 8 texels a stripe, tangent-space x tilt +-30 degrees.
fn stripes(scene: &mut Scene) -> TextureId {
    let t = TILT_DEG.to_radians();
    let rgba8 = (0..64u32)
        .map(|x| {
            let sign = if (x / 8) % 2 == 0 { 1.0 } else { -1.0 };
            let e = encode_normal(Vec3::new(sign * t.sin(), 0.0, t.cos()));
            [e[0], e[1], e[2], 255]
        })
        .collect();
    scene.textures.push(Texture {
        name: "stripes".into(),
        width: 64,
        height: 1,
        rgba8,
        wrap_s: Wrap::Repeat,
        wrap_t: Wrap::Repeat,
        encoded: vec![],
        mime_type: "image/png".into(),
    });
    TextureId(scene.textures.len() - 1)
}

/// The plane y = 0 over [-1, 1]^2 (u along +z, or -z when `mirrored`), white, with the stripes
/// (or `map`), and a camera 3 m above looking down (image up = -z, right = +x).
fn plane(map: Option<fn(&mut Scene) -> TextureId>, mirrored: bool) -> Scene {
    let mut b = Builder::new();
    let tex = map.map(|f| f(&mut b.scene));
    let m = b.material(Material {
        normal_texture: tex.map(|t| TextureRef { texture: t, tex_coord: 0 }),
        normal_scale: 1.0,
        ..mat(1.0, Vec3::ZERO)
    });
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    if mirrored {
        let uv = b.scene.meshes[0].uv0.as_mut().unwrap();
        for t in uv.iter_mut() {
            t.x = 1.0 - t.x;
        }
        let inst =
            Instance::new(&b.scene.meshes[0], MeshId(0), 0, "i".into(), Mat4::IDENTITY).unwrap();
        b.scene.instances[0] = inst;
    }
    b.scene.cameras.push(Camera {
        name: "down".into(),
        yfov: 2.0 * (HALF_VIEW / 3.0).atan(),
        aspect_ratio: Some(1.0),
        znear: 0.01,
        zfar: None,
        world_from_camera: Mat4::from_rotation_translation(
            Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2),
            Vec3::new(0.0, 3.0, 0.0),
        ),
        node: 0,
    });
    b.scene
}

/// Towards the sun: 30 degrees off vertical towards +z.
fn to_sun() -> Vec3 {
    let t = TILT_DEG.to_radians();
    Vec3::new(0.0, t.cos(), t.sin())
}

fn add_sun(scene: &mut Scene) {
    scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: std::f32::consts::PI,
        range: None,
        position: Vec3::ZERO,
        direction: -to_sun(),
        node: 0,
    });
}

fn opts(d: Directional) -> BakeOptions {
    BakeOptions {
        samples: Some(256),
        density: Density::TexelsPerUnit(2.0),
        directional: Some(d),
        bounces: Some(0),
        ..Default::default()
    }
}

/// The bake as `lightbake render` reads it back, with (or without) its directional planes.
fn lit<'a>(scene: &'a Scene, r: &BakeResult, with_planes: bool) -> LitScene<'a> {
    let bake = BakeScene::new(
        scene,
        &instance_layouts(&r.layout),
        r.pages.iter().map(|p| (p.width, p.height)).collect(),
        BvhQuality::Medium,
    )
    .unwrap();
    let directional = r
        .pages
        .iter()
        .map(|p| p.directional.as_ref().filter(|_| with_planes).map(|d| (d.mode, d.stored())))
        .collect();
    let vertex = vec![None; bake.tris.len()];
    LitScene { bake, pages: r.pages.iter().map(|p| p.value.clone()).collect(), vertex, directional }
}

fn view(l: &LitScene) -> Vec<Vec3> {
    render(l, &RenderOptions { width: SIZE, height: SIZE, spp: 4, ..Default::default() }).unwrap()
}

/// Per pixel well inside a stripe (clear of the normal map's bilinear blend at its borders):
/// whether the stripe tilts towards +z (the sun) in world space, given the UV direction.
fn pixels(mirrored: bool) -> Vec<(usize, bool)> {
    let mut out = Vec::new();
    for py in 0..SIZE {
        for px in 0..SIZE {
            // The camera ray through the pixel centre meets the plane at z = -3 y_cam.
            let y = (1.0 - 2.0 * (py as f32 + 0.5) / SIZE as f32) * HALF_VIEW / 3.0;
            let z = -3.0 * y;
            let u = (z + 1.0) / 2.0;
            let u = if mirrored { 1.0 - u } else { u };
            let s = (u * 64.0).rem_euclid(8.0);
            if (2.0..=6.0).contains(&s) {
                let plus = ((u * 64.0 / 8.0).floor() as i64).rem_euclid(2) == 0;
                // u along -z mirrors the tangent: a "+" stripe then tilts towards -z.
                out.push(((py * SIZE + px) as usize, plus != mirrored));
            }
        }
    }
    out
}

/// Mean relative error of the stripes' pixels against `truth(towards_sun)`, and the worst.
fn errors(img: &[Vec3], px: &[(usize, bool)], truth: impl Fn(bool) -> f32) -> (f32, f32) {
    let (mut sum, mut worst) = (0.0f32, 0.0f32);
    for &(i, towards) in px {
        let e = (img[i].x - truth(towards)).abs() / truth(towards);
        sum += e;
        worst = worst.max(e);
    }
    (sum / px.len() as f32, worst)
}

#[test]
fn a_sun_lights_bumps_finer_than_a_texel_in_both_directional_modes() {
    let t = TILT_DEG.to_radians();
    // The true irradiance over pi: cos 0 towards the sun, cos 60 away.
    let truth = |towards: bool| if towards { 1.0 } else { (2.0 * t).cos() };
    for mirrored in [false, true] {
        let mut scene = plane(Some(stripes), mirrored);
        add_sun(&mut scene);
        let px = pixels(mirrored);
        assert!(px.len() > 1000, "{} pixels inside stripes", px.len());
        let mut by_mode = Vec::new();
        for d in [Directional::None, Directional::Sh, Directional::Dominant] {
            let r = run(&scene, &opts(d));
            let img = view(&lit(&scene, &r, true));
            let (mean, worst) = errors(&img, &px, truth);
            eprintln!(
                "sun, mirrored {mirrored}, {d:?}: mean relative error {mean:.4}, worst {worst:.4}"
            );
            by_mode.push((d, mean, worst));
        }
        let (plain, sh, dominant) = (by_mode[0], by_mode[1], by_mode[2]);
        // One sun and no sky: every sample is the same number (a delta light, no hemisphere
        // rays), so both modes are exact up to float rounding and the 8-bit normal map's
        // quantisation (a code is 1/255 of the tilt's sine: under 0.5% of the cosine).
        assert!(dominant.2 < 0.01, "dominant, mirrored {mirrored}: worst {}", dominant.2);
        // The L1 data read as a sun plus a sky is exact for a sun (the linear form
        // `a + b . n'` would give (1/4 + cos t'/2) / (1/4 + cos t/2): 1.10 for the stripe
        // towards the sun, 0.73 away, 5% and 27% off).
        assert!(sh.2 < 0.01, "sh, mirrored {mirrored}: worst {}", sh.2);
        // The plain map reads about the mean of 1 and 0.5 everywhere: a third off on average.
        assert!(
            plain.1 > 0.2,
            "plain map, mirrored {mirrored}: mean {} (it cannot show the stripes)",
            plain.1
        );
    }
}

#[test]
fn a_constant_sky_lights_tilted_bumps_as_its_closed_form() {
    // A unit sky over the open plane: E / pi = (1 + cos 30) / 2 on either stripe (the sky
    // seen above both the surface and the tilted normal).
    let t = TILT_DEG.to_radians();
    let truth = |_| (1.0 + t.cos()) / 2.0;
    let mut scene = plane(Some(stripes), false);
    scene.sky = Some(Vec3::ONE);
    let px = pixels(false);
    for (d, tol) in [(Directional::Sh, 0.01), (Directional::Dominant, 0.01)] {
        let r = run(&scene, &BakeOptions { samples: Some(1024), ..opts(d) });
        let img = view(&lit(&scene, &r, true));
        let (mean, worst) = errors(&img, &px, truth);
        eprintln!("sky, {d:?}: mean relative error {mean:.4}, worst {worst:.4}");
        // Both reconstructions are exact for a constant sky; what is left is the estimate's
        // noise after denoising. The dominant mode's sky is all ambient (no punctual light):
        // no noise reaches its direction. The SH decoder reads noise in `b` as a faint sun
        // (a tangential error e in `b` gives a sun of e / sqrt 3 at 60 degrees, whose response
        // at a 30-degree tilt is 1.6x what the linear form's would be), so it needs more
        // samples than the linear form for the same error: measured 1.1% at 256 samples per
        // texel (half of the first rays uniform), 0.35% at 1024, on these 16 texels.
        assert!(mean < tol, "{d:?}: mean relative error {mean} under a sky");
    }
}

#[test]
fn a_flat_normal_map_renders_the_plain_light_map() {
    // Without a normal map the shading normal is the vertex normal: the planes change
    // nothing, bit for bit. With an 8-bit "flat" map (128/255 is not 0.5: a tilt of 0.3
    // degrees) within 0.5%.
    fn flat(scene: &mut Scene) -> TextureId {
        scene.textures.push(Texture {
            name: "flat".into(),
            width: 1,
            height: 1,
            rgba8: vec![[128, 128, 255, 255]],
            wrap_s: Wrap::Repeat,
            wrap_t: Wrap::Repeat,
            encoded: vec![],
            mime_type: "image/png".into(),
        });
        TextureId(scene.textures.len() - 1)
    }
    for (map, tol) in [(None, 0.0f32), (Some(flat as fn(&mut Scene) -> TextureId), 0.005)] {
        let mut scene = plane(map, false);
        add_sun(&mut scene);
        scene.sky = Some(Vec3::splat(0.3));
        for d in [Directional::Sh, Directional::Dominant] {
            let r = run(&scene, &opts(d));
            let (with, without) = (view(&lit(&scene, &r, true)), view(&lit(&scene, &r, false)));
            let worst = with
                .iter()
                .zip(&without)
                .map(|(a, b)| (a.x - b.x).abs() / b.x.max(1e-6))
                .fold(0.0f32, f32::max);
            assert!(
                worst <= tol,
                "{d:?}, map {}: worst relative difference {worst}",
                map.is_some()
            );
        }
    }
}

#[test]
fn directional_light_maps_are_bit_identical_for_one_and_two_threads() {
    let mut scene = plane(Some(stripes), false);
    add_sun(&mut scene);
    scene.sky = Some(Vec3::splat(0.5));
    for d in [Directional::Sh, Directional::Dominant] {
        let o = BakeOptions { samples: Some(32), ..opts(d) };
        let bits = |r: &BakeResult| -> Vec<u32> {
            r.pages
                .iter()
                .flat_map(|p| {
                    p.value
                        .iter()
                        .chain(p.directional.as_ref().unwrap().planes.iter().flatten())
                        .flat_map(|v| v.to_array().map(f32::to_bits))
                })
                .collect()
        };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| run(&scene, &o));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| run(&scene, &o));
        assert_eq!(bits(&one), bits(&two), "{d:?}");
    }
}

#[test]
fn auto_picks_sh_for_normal_maps_and_radiosity_refuses_an_explicit_mode() {
    let with = plane(Some(stripes), false);
    let without = plane(None, false);
    assert_eq!(BakeOptions::default().directional_mode(&with).0, Directional::Sh);
    assert_eq!(BakeOptions::default().directional_mode(&without).0, Directional::None);
    let radiosity = BakeOptions {
        solver: lightbake_solver::integrator::Solver::Radiosity,
        ..Default::default()
    };
    assert_eq!(radiosity.directional_mode(&with).0, Directional::None);
    let hooks = lightbake_solver::integrator::Hooks {
        progress: &lightbake_solver::progress::NoProgress,
        cancel: lightbake_solver::bake::no_cancel(),
    };
    let mut scene = with;
    add_sun(&mut scene);
    let err = lightbake_solver::bake::bake(
        &scene,
        &BakeOptions { directional: Some(Directional::Sh), bounces: Some(1), ..radiosity },
        &hooks,
    )
    .err()
    .expect("radiosity with sh must fail");
    assert!(err.to_string().contains("path solver"), "{err}");
}

#[test]
fn deduplication_carries_the_planes() {
    // The striped plane and two more instances of its mesh (one moved, one turned a quarter
    // about +Y), evenly lit: the palette makes them constant cells. The cells carry the
    // planes' means, so the camera's view of the first plane (its bumps lit by the sun) is
    // unchanged within 1%; planes lost in the repack would read as no direction at all (the
    // plain irradiance: the stripes 25-50% off).
    let mut scene = plane(Some(stripes), false);
    add_sun(&mut scene);
    for (name, world) in [
        ("moved", Mat4::from_translation(Vec3::new(3.0, 0.0, 0.0))),
        (
            "turned",
            Mat4::from_translation(Vec3::new(-3.0, 0.0, 0.0))
                * Mat4::from_rotation_y(std::f32::consts::FRAC_PI_2),
        ),
    ] {
        let inst = Instance::new(&scene.meshes[0], MeshId(0), 0, name.into(), world).unwrap();
        scene.instances.push(inst);
    }
    let plain = run(&scene, &opts(Directional::Sh));
    let dedup = run(&scene, &BakeOptions { dedup_tolerance: Some(0.05), ..opts(Directional::Sh) });
    let stats = dedup.dedup.as_ref().expect("dedup ran");
    assert!(stats.constants == 3 && stats.bytes_after < stats.bytes_before, "{stats:?}");
    assert!(dedup.pages.iter().all(|p| p.directional.is_some()));
    let (a, b) = (view(&lit(&scene, &plain, true)), view(&lit(&scene, &dedup, true)));
    let px = pixels(false);
    let worst = px.iter().map(|&(i, _)| (a[i].x - b[i].x).abs() / a[i].x).fold(0.0f32, f32::max);
    assert!(worst < 0.01, "dedup changed the re-lit view by {worst}");
}

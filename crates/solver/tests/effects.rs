//! Each effect both ways: the plan turns it on when the scene calls for it (and the light maps
//! change where they should) and off when it does not (its rays drop to zero and the maps stay
//! the same). Plus the lecture's surfaces: a normal-mapped wall under a grazing sun shows its
//! bumps, and an alpha-masked leaf casts the shadow of its mask, not of its quad.

mod common;
use common::*;
use glam::{Mat4, Vec2, Vec3, Vec4};
use lightbake_geometry::normalmap::{encode_normal, height_to_normal, NormalMapOptions};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::BakeOptions;

/// The normal map baked in at the texels' sample points, which these tests are about.
const NO_DIRECTIONAL: lightbake_solver::lightmap::directional::Directional =
    lightbake_solver::lightmap::directional::Directional::None;

fn texture(scene: &mut Scene, w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> TextureId {
    let rgba8 = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect();
    scene.textures.push(Texture {
        name: "t".into(),
        width: w,
        height: h,
        rgba8,
        wrap_s: Wrap::Repeat,
        wrap_t: Wrap::Repeat,
        encoded: vec![],
        mime_type: "image/png".into(),
    });
    TextureId(scene.textures.len() - 1)
}

fn sun(dir: Vec3, e: f32) -> Light {
    Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: e,
        range: None,
        position: Vec3::ZERO,
        direction: dir.normalize(),
        node: 0,
    }
}

fn bits(r: &lightbake_solver::bake::BakeResult) -> Vec<u32> {
    r.pages
        .iter()
        .flat_map(|p| p.value.iter().flat_map(|v| v.to_array().map(f32::to_bits)))
        .collect()
}

#[test]
fn sky_is_simulated_only_where_it_can_be_seen() {
    // A closed box: a given sky cannot be seen, the plan drops it, the maps equal the no-sky bake.
    let mut b = Builder::new();
    let m = b.material(mat(0.6, Vec3::ZERO));
    b.boxed(Vec3::splat(-1.0), Vec3::splat(1.0), m, true);
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 2.0,
        range: None,
        position: Vec3::new(0.2, 0.3, -0.1),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let base = BakeOptions {
        samples: Some(8),
        density: Density::TexelsPerUnit(6.0),
        bounces: Some(2),
        ..Default::default()
    };
    let with_sky = run(&b.scene, &BakeOptions { sky: Some(Vec3::ONE), ..base.clone() });
    let without = run(&b.scene, &base);
    assert!(!with_sky.plan.sky_visible);
    assert_eq!(bits(&with_sky), bits(&without), "an unseen sky changes nothing");
    // An open plane: the plan turns the sky on and the maps change.
    let mut b = Builder::new();
    let m = b.material(mat(0.6, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    let opts = BakeOptions {
        samples: Some(8),
        density: Density::TexelsPerUnit(6.0),
        bounces: Some(0),
        ..Default::default()
    };
    let off = run(&b.scene, &opts);
    let on = run(&b.scene, &BakeOptions { sky: Some(Vec3::ONE), ..opts.clone() });
    assert!(on.plan.sky_visible && on.rays.hemisphere > 0);
    assert_eq!(off.rays.total(), 0, "no lights, no sky, no bounces: nothing to trace");
    assert!(on.pages[0].value.iter().any(|v| v.x > 0.5));
}

#[test]
fn emitters_and_bounces_turn_their_rays_on_and_off() {
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-2.0, 2.0, -2.0, 2.0, 0.0, m, true);
    b.scene.lights.push(sun(Vec3::new(0.2, -1.0, 0.1), 2.0));
    // The raw estimator, with enough samples (1024) that the panel's light at one texel is within 1%
    // (solid-angle sampling of a square seen from 1.7 m varies little), and texels small
    // enough (1/16 m) that the light map read bilinearly at a point is its value there to well
    // under 1% (interpolation between texel centres misses only the curvature).
    let opts = BakeOptions {
        samples: Some(1024),
        density: Density::TexelsPerUnit(16.0),
        bounces: Some(0),
        denoise: lightbake_solver::bake::DenoiseMode::Off,
        ..Default::default()
    };
    let plain = run(&b.scene, &opts);
    assert_eq!(plain.plan.emissive_triangles, 0);
    assert_eq!(
        (plain.rays.shadow_emissive, plain.rays.hemisphere, plain.rays.path_bounce),
        (0, 0, 0)
    );
    assert!(plain.rays.shadow_punctual > 0);
    // Add an emissive panel: the plan samples it and the floor gets brighter under it.
    let e = b.material(mat(0.0, Vec3::splat(3.0)));
    b.floor(-0.5, 0.5, -0.5, 0.5, 1.0, e, false);
    let lit = run(&b.scene, &opts);
    assert_eq!(lit.plan.emissive_triangles, 2);
    assert!(lit.rays.shadow_emissive > 0);
    // Points outside the panel's sun shadow: the panel adds its Lambert irradiance over pi,
    // within 3% (the texel's footprint and noise, ~1% each).
    for q in [Vec3::new(1.1, 0.0, -1.1), Vec3::new(-1.3, 0.0, -0.9), Vec3::new(-0.2, 0.0, 1.5)] {
        let (p0, p1) =
            (value_bilinear(&b.scene, &plain, 0, q), value_bilinear(&b.scene, &lit, 0, q));
        let want = lambert_square(3.0, 1.0, 0.5, q) / std::f32::consts::PI;
        eprintln!("{q}: the panel adds {} (Lambert {want})", p1.x - p0.x);
        assert!(
            ((p1.x - p0.x) / want - 1.0).abs() < 0.03,
            "{q}: emitter adds light: {p0} -> {p1}, want +{want}"
        );
    }
    // An opaque scene never needs the opacity callback.
    assert!(!lit.plan.alpha_test);
}

#[test]
fn alpha_masked_leaf_casts_the_shadow_of_its_mask() {
    // A 1 x 1 m leaf quad at height 1 whose alpha is a disc of radius 0.3 (MASK, cutoff 0.5),
    // over a black floor, under a sun straight down (a -0.0-free direction).
    let mut b = Builder::new();
    let floor = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, floor, true);
    let tex = texture(&mut b.scene, 64, 64, |x, y| {
        let (u, v) = ((x as f32 + 0.5) / 64.0 - 0.5, (y as f32 + 0.5) / 64.0 - 0.5);
        [40, 120, 40, if u * u + v * v < 0.09 { 255 } else { 0 }]
    });
    let leaf = Material {
        base_color_texture: Some(TextureRef { texture: tex, tex_coord: 0 }),
        alpha_mode: AlphaMode::Mask,
        alpha_cutoff: 0.5,
        double_sided: true,
        ..mat(0.3, Vec3::ZERO)
    };
    let lm = b.material(leaf);
    b.floor(-0.5, 0.5, -0.5, 0.5, 1.0, lm, true);
    b.scene.lights.push(sun(Vec3::NEG_Y, 4.0));
    // The raw estimator: exactly zero under the disc (the denoiser's shadow tests are in
    // denoise/mod.rs).
    let opts = BakeOptions {
        samples: Some(4),
        density: Density::TexelsPerUnit(20.0),
        bounces: Some(0),
        denoise: lightbake_solver::bake::DenoiseMode::Off,
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    assert!(r.plan.alpha_test);
    let lit = 4.0 / std::f32::consts::PI;
    let centre = value_at(&b.scene, &r, 0, Vec3::new(0.0, 0.0, 0.0)).x;
    let corner = value_at(&b.scene, &r, 0, Vec3::new(0.42, 0.0, 0.42)).x;
    let outside = value_at(&b.scene, &r, 0, Vec3::new(0.8, 0.0, 0.8)).x;
    assert!(centre < 1e-6, "under the disc: shadow ({centre})");
    assert!(
        (corner - lit).abs() < 1e-3,
        "under the cut-out corner of the quad: lit ({corner} vs {lit})"
    );
    assert!((outside - lit).abs() < 1e-3);
    // The same quad made opaque shadows the corner too.
    b.scene.materials[lm].alpha_mode = AlphaMode::Opaque;
    let r2 = run(&b.scene, &opts);
    assert!(!r2.plan.alpha_test);
    assert!(value_at(&b.scene, &r2, 0, Vec3::new(0.42, 0.0, 0.42)).x < 1e-6);
}

#[test]
fn normal_mapped_wall_under_grazing_sun_shows_its_bumps() {
    // A wall facing +Z with a normal map of horizontal ridges (height varies with v), lit by a
    // sun grazing from above: texels on ridge flanks facing up are brighter than those facing
    // down. Without the map the wall is uniform.
    let mut b = Builder::new();
    let (w, h) = (8usize, 64usize);
    let heights: Vec<f32> = (0..w * h)
        .map(|i| 0.5 + 0.5 * ((i / w) as f32 / h as f32 * std::f32::consts::TAU * 4.0).sin())
        .collect();
    let normals = height_to_normal(
        &heights,
        w,
        h,
        &NormalMapOptions { strength: 10.0, ..Default::default() },
    );
    let tex = texture(&mut b.scene, w as u32, h as u32, |x, y| {
        let e = encode_normal(normals[y as usize * w + x as usize]);
        [e[0], e[1], e[2], 255]
    });
    let wall = Material {
        normal_texture: Some(TextureRef { texture: tex, tex_coord: 0 }),
        normal_scale: 1.0,
        ..mat(0.8, Vec3::ZERO)
    };
    let wm = b.material(wall);
    // Quad facing +Z with uv0 (0,0) at top-left: u along +X, v down (-Y).
    let c = [
        Vec3::new(-1.0, 1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(-1.0, -1.0, 0.0),
    ];
    let mut mesh = quad_mesh("wall", [c[0], c[3], c[2], c[1]], wm);
    mesh.uv0 = Some(vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(0.0, 1.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(1.0, 0.0),
    ]);
    assert!(mesh.normals[0].z > 0.99);
    b.add(mesh, Mat4::IDENTITY);
    b.scene.lights.push(sun(Vec3::new(0.0, -1.0, -0.25), 3.0));
    // The normal map baked in at the texels' sample points (`--directional none`; the
    // directional modes bake with the vertex normal and light the map when it is read:
    // tests/directional.rs).
    let opts = BakeOptions {
        samples: Some(4),
        density: Density::TexelsPerUnit(32.0),
        bounces: Some(0),
        directional: Some(NO_DIRECTIONAL),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    assert!(r.plan.normal_maps);
    let column: Vec<f32> = (0..40)
        .map(|k| value_at(&b.scene, &r, 0, Vec3::new(0.1, 0.95 - k as f32 * 0.0475, 0.0)).x)
        .collect();
    let (lo, hi) = column.iter().fold((f32::INFINITY, 0.0f32), |(l, h), v| (l.min(*v), h.max(*v)));
    // Flat: E = 3 cos(76 deg) / pi ~ 0.23; ridges swing it by tens of percent.
    assert!(hi > 1.5 * lo, "bump pattern visible: {lo}..{hi}");
    b.scene.materials[wm].normal_texture = None;
    let flat = run(&b.scene, &opts);
    let column: Vec<f32> = (0..40)
        .map(|k| value_at(&b.scene, &flat, 0, Vec3::new(0.1, 0.95 - k as f32 * 0.0475, 0.0)).x)
        .collect();
    let (lo, hi) = column.iter().fold((f32::INFINITY, 0.0f32), |(l, h), v| (l.min(*v), h.max(*v)));
    assert!(hi - lo < 1e-4, "without the map the wall is uniform: {lo}..{hi}");
    let _ = Vec4::ZERO;
}

/// A normal map of strong ridges in both directions (tilts up to ~60 degrees).
fn ridged_normal_map(scene: &mut Scene) -> TextureId {
    let (w, h) = (32usize, 32usize);
    let heights: Vec<f32> = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32 / w as f32, (i / w) as f32 / h as f32);
            0.5 + 0.25 * (x * std::f32::consts::TAU * 2.0).sin()
                + 0.25 * (y * std::f32::consts::TAU * 3.0).cos()
        })
        .collect();
    let normals = height_to_normal(
        &heights,
        w,
        h,
        &NormalMapOptions { strength: 12.0, ..Default::default() },
    );
    let mean_tilt: f32 =
        normals.iter().map(|n| n.z.acos().to_degrees()).sum::<f32>() / normals.len() as f32;
    assert!(mean_tilt > 30.0, "the map is strong: mean tilt {mean_tilt} degrees");
    texture(scene, w as u32, h as u32, |x, y| {
        let e = encode_normal(normals[y as usize * w + x as usize]);
        [e[0], e[1], e[2], 255]
    })
}

#[test]
fn normal_mapped_surfaces_keep_their_energy_in_a_furnace_and_under_a_sky() {
    // The white furnace: a closed box whose every wall emits 0.5 and reflects 0.5 sees radiance
    // L = 0.5 / (1 - 0.5) = 1 in every direction, so every texel's E / pi is 1, whatever its
    // shading normal. With the shading lobe's part below the surface dropped, a map this strong
    // lost a third (the path tracer read 0.67: it ended those paths, compounding per bounce;
    // the gatherer counted them as black). Both
    // solvers must now agree with the furnace within 2% (the estimate's noise here is the
    // Russian roulette's and the gatherer's, well under 1% over the box's texels).
    let mut b = Builder::new();
    let tex = ridged_normal_map(&mut b.scene);
    let wall = Material {
        normal_texture: Some(TextureRef { texture: tex, tex_coord: 0 }),
        normal_scale: 1.0,
        ..mat(0.5, Vec3::splat(0.5))
    };
    let m = b.material(wall);
    b.boxed(Vec3::splat(-1.0), Vec3::splat(1.0), m, true);
    for solver in [
        lightbake_solver::integrator::Solver::Path,
        lightbake_solver::integrator::Solver::Radiosity,
    ] {
        // The shading lobe under the normal map is what is tested: baked in (`none`).
        let opts = BakeOptions {
            samples: Some(64),
            density: Density::TexelsPerUnit(8.0),
            solver,
            tolerance: 1e-4,
            denoise: lightbake_solver::bake::DenoiseMode::Off,
            directional: Some(NO_DIRECTIONAL),
            ..Default::default()
        };
        let r = run(&b.scene, &opts);
        assert!(r.plan.normal_maps);
        let (mut s, mut n) = (0.0f64, 0);
        for p in &r.pages {
            for i in 0..p.value.len() {
                if p.valid(i) {
                    s += p.value[i].x as f64;
                    n += 1;
                }
            }
        }
        let mean = s / n as f64;
        eprintln!(
            "{solver:?} furnace: mean E/pi {mean:.4} over {n} texels (bounces {})",
            r.bounces
        );
        assert!((mean - 1.0).abs() < 0.02, "{solver:?}: furnace mean {mean}, want 1");
    }
    // An open plane under a unit sky, direct light only: every folded direction sees the sky,
    // so every texel is exactly 1 (E / pi = L), bumps or not.
    let mut b = Builder::new();
    let tex = ridged_normal_map(&mut b.scene);
    let m = b.material(Material {
        normal_texture: Some(TextureRef { texture: tex, tex_coord: 0 }),
        normal_scale: 1.0,
        ..mat(0.5, Vec3::ZERO)
    });
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    let opts = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(8.0),
        sky: Some(Vec3::ONE),
        bounces: Some(0),
        denoise: lightbake_solver::bake::DenoiseMode::Off,
        directional: Some(NO_DIRECTIONAL),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    for p in &r.pages {
        for i in 0..p.value.len() {
            if p.valid(i) {
                assert!((p.value[i].x - 1.0).abs() < 1e-4, "texel {i}: {}", p.value[i].x);
            }
        }
    }
}

#[test]
fn sky_probes_find_a_small_opening_by_area_not_by_triangle_index() {
    // A sealed box of 58,800 small triangles (a 70 x 70 grid on each face) and, outside it, one
    // small quad open to the sky: 2 triangles of 58,802. Probes chosen by triangle index never
    // landed on it (the plan dropped the sky); chosen per instance and by area, they do.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    let g = 70usize;
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    // Each face as (origin, u, v), wound so the normal points inwards.
    let faces = [
        (Vec3::new(-1.0, -1.0, -1.0), Vec3::X * 2.0, Vec3::Z * 2.0),
        (Vec3::new(-1.0, 1.0, -1.0), Vec3::Z * 2.0, Vec3::X * 2.0),
        (Vec3::new(-1.0, -1.0, -1.0), Vec3::Z * 2.0, Vec3::Y * 2.0),
        (Vec3::new(1.0, -1.0, -1.0), Vec3::Y * 2.0, Vec3::Z * 2.0),
        (Vec3::new(-1.0, -1.0, -1.0), Vec3::Y * 2.0, Vec3::X * 2.0),
        (Vec3::new(-1.0, -1.0, 1.0), Vec3::X * 2.0, Vec3::Y * 2.0),
    ];
    for (o, v, u) in faces {
        let base = positions.len() as u32;
        for j in 0..=g {
            for i in 0..=g {
                positions.push(o + u * (i as f32 / g as f32) + v * (j as f32 / g as f32));
            }
        }
        let at = |i: usize, j: usize| base + (j * (g + 1) + i) as u32;
        for j in 0..g {
            for i in 0..g {
                indices.extend([
                    at(i, j),
                    at(i + 1, j),
                    at(i + 1, j + 1),
                    at(i, j),
                    at(i + 1, j + 1),
                    at(i, j + 1),
                ]);
            }
        }
    }
    let normals = area_weighted_normals(&positions, &indices);
    let sealed = Mesh {
        name: "sealed".into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions,
        normals,
        tangents: None,
        uv0: None,
        uv1: None,
        colors: None,
        indices,
        material: MaterialId(m),
        lightmap: None,
        lightmap_directional: None,
    };
    assert!(sealed.normals[g + 2].y > 0.99, "the floor faces into the box");
    b.add(sealed, Mat4::IDENTITY);
    b.floor(2.85, 3.15, -0.15, 0.15, -1.0, m, true);
    assert_eq!(b.scene.triangle_count(), 58_802);
    let layouts = vec![None; b.scene.instances.len()];
    let bs = lightbake_solver::trace::surface::BakeScene::new(
        &b.scene,
        &layouts,
        vec![],
        lightbake_solver::trace::bvh::BvhQuality::Medium,
    )
    .unwrap();
    let sky = lightbake_solver::trace::sky::Sky::Constant(Vec3::ONE);
    let plan = lightbake_solver::integrator::plan::derive(&bs, Some(&sky), 0.01, 2048);
    assert!(plan.sky_visible, "{:?}", plan.reasons);
    // And the box alone is closed: no probe escapes.
    b.scene.instances.truncate(1);
    let bs = lightbake_solver::trace::surface::BakeScene::new(
        &b.scene,
        &layouts[..1],
        vec![],
        lightbake_solver::trace::bvh::BvhQuality::Medium,
    )
    .unwrap();
    assert!(!lightbake_solver::integrator::plan::derive(&bs, Some(&sky), 0.01, 2048).sky_visible);
}

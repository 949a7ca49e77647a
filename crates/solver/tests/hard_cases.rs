//! Numerically hard cases, each asserting finite output and a bounded error: the defect-named
//! meshes under a sky, mirrored and negative-scale instances, coincident faces, inverted
//! normals, scale from 0.001 to 1000 and kilometres from the origin, lights on surfaces,
//! inside boxes, of zero or enormous intensity, and albedo of 1 and above.

mod common;
use common::*;
use glam::{Mat4, Vec2, Vec3};
use lightbake_geometry::testmeshes::defect_corpus;
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{BakeOptions, BakeResult};

/// Finite, non-negative texels, and no sample anywhere was infinite or NaN (a non-finite
/// sample is left out of its texel, so the texels alone would hide it).
fn all_finite(r: &BakeResult) -> bool {
    assert_eq!(r.rays.non_finite.total(), 0, "non-finite samples: {:?}", r.rays.non_finite);
    r.pages.iter().all(|p| {
        p.value.iter().all(|v| v.is_finite() && v.min_element() >= 0.0)
            && p.variance.iter().all(|v| v.is_finite())
    }) && r.vertex.iter().flatten().flatten().all(|v| v.is_finite())
}

fn mean_covered(r: &BakeResult) -> Vec3 {
    let (mut s, mut n) = (Vec3::ZERO, 0);
    for p in &r.pages {
        for i in 0..p.value.len() {
            if p.covered[i] && !p.invalid[i] {
                s += p.value[i];
                n += 1;
            }
        }
    }
    s / n.max(1) as f32
}

fn mesh_of(name: &str, p: Vec<Vec3>, idx: Vec<u32>, material: usize) -> Mesh {
    let normals = area_weighted_normals(&p, &idx);
    let uv0 = Some(p.iter().map(|q| Vec2::new(q.x, q.z)).collect());
    Mesh {
        name: name.into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions: p,
        normals,
        tangents: None,
        uv0,
        uv1: None,
        colors: None,
        indices: idx,
        material: MaterialId(material),
        lightmap: None,
        lightmap_directional: None,
    }
}

/// Corpus meshes that shade themselves (the fan past 2 pi winds over its own lower turn).
const NOT_PLANAR: [&str; 3] = ["open_scan", "non_manifold_edge", "boundary_fan_over_2pi"];

#[test]
fn defect_meshes_under_a_sky_bake_finite_and_close_to_pi_l() {
    // Every corpus mesh lies in (or near) a horizontal plane facing up, open to the sky, so
    // each valid texel must read E/pi = L (within noise: 64 samples).
    for m in defect_corpus() {
        if NOT_PLANAR.contains(&m.name) {
            continue; // not planar: checked for finiteness below
        }
        let mut b = Builder::new();
        let mat_id = b.material(mat(0.0, Vec3::ZERO));
        b.add(mesh_of(m.name, m.positions.clone(), m.indices.clone(), mat_id), Mat4::IDENTITY);
        let opts = BakeOptions {
            samples: Some(64),
            density: Density::TexelsPerUnit(16.0),
            sky: Some(Vec3::ONE),
            bounces: Some(0),
            ..Default::default()
        };
        let r = run(&b.scene, &opts);
        assert!(all_finite(&r), "{}", m.name);
        let mean = mean_covered(&r);
        eprintln!("{}: mean {mean}", m.name);
        // Open sky all round (a constant sky surrounds the scene): every sample is exactly L,
        // so every valid texel reads 1 up to rounding, slivers and zero-area faces included.
        // Coincident faces facing opposite ways each see the sky on their own side: the other
        // face lies exactly behind every ray origin, and is not hit.
        assert!((mean.x - 1.0).abs() < 1e-4, "{}: mean {mean}", m.name);
    }
    for m in defect_corpus().into_iter().filter(|m| NOT_PLANAR.contains(&m.name)) {
        let mut b = Builder::new();
        let mat_id = b.material(mat(0.5, Vec3::ZERO));
        b.add(mesh_of(m.name, m.positions, m.indices, mat_id), Mat4::IDENTITY);
        let opts = BakeOptions {
            samples: Some(16),
            density: Density::TexelsPerUnit(16.0),
            sky: Some(Vec3::ONE),
            bounces: Some(2),
            ..Default::default()
        };
        let r = run(&b.scene, &opts);
        assert!(all_finite(&r), "{}", m.name);
        // Irradiance from a unit sky over a reflecting (rho 0.5) surface stays below the
        // furnace bound 1 / (1 - 0.5).
        assert!(
            r.pages.iter().all(|p| p.value.iter().all(|v| v.max_element() <= 2.0)),
            "{}",
            m.name
        );
    }
}

fn floor_scene(world: Mat4) -> Scene {
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    let c = [
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, -1.0),
    ];
    b.add(quad_mesh("floor", c, m), world);
    b.scene
}

#[test]
fn mirrored_and_negative_scale_instances_face_the_same_way() {
    let opts = BakeOptions {
        samples: Some(64),
        density: Density::TexelsPerUnit(8.0),
        sky: Some(Vec3::ONE),
        bounces: Some(0),
        ..Default::default()
    };
    for world in [
        Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
        Mat4::from_scale(Vec3::new(1.0, 1.0, -2.0)),
        Mat4::from_scale(Vec3::new(-1.0, 1.0, -1.0)),
    ] {
        let s = floor_scene(world);
        let r = run(&s, &opts);
        assert!(all_finite(&r));
        assert!((mean_covered(&r).x - 1.0).abs() < 0.03, "{world:?}: {}", mean_covered(&r));
    }
    // Mirrored UVs: the light-map layout does not use TEXCOORD_0, and texel values do not care.
    let mut s = floor_scene(Mat4::IDENTITY);
    if let Some(uv) = s.meshes[0].uv0.as_mut() {
        for t in uv.iter_mut() {
            t.x = -t.x;
        }
    }
    let r = run(&s, &opts);
    assert!((mean_covered(&r).x - 1.0).abs() < 0.03);
}

#[test]
fn inverted_normals_face_away_from_the_sky() {
    // A floor whose winding faces down, under a constant unit sky: a constant sky surrounds the
    // scene, so its lit (lower) side sees the sky below: E / pi = 1 exactly, no more (it must
    // not see the sky above through itself) and no less.
    let s = floor_scene(Mat4::from_rotation_x(std::f32::consts::PI));
    let opts = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(8.0),
        sky: Some(Vec3::ONE),
        bounces: Some(0),
        ..Default::default()
    };
    let r = run(&s, &opts);
    assert!(r.plan.sky_visible, "the sky is traced");
    assert!(all_finite(&r));
    assert!((mean_covered(&r).x - 1.0).abs() < 1e-4, "{}", mean_covered(&r));
    // The same floor with a sky seen only from above (a map dark below the horizon): nothing.
    let (w, h) = (16u32, 8u32);
    let texels: Vec<Vec3> =
        (0..w * h).map(|i| if i / w < h / 2 { Vec3::ONE } else { Vec3::ZERO }).collect();
    let map =
        std::sync::Arc::new(lightbake_solver::trace::sky::EnvMap { width: w, height: h, texels });
    let r = run(&s, &BakeOptions { sky: None, sky_map: Some(map), ..opts.clone() });
    assert!(all_finite(&r));
    assert!(
        mean_covered(&r).x < 0.02,
        "a face turned from the lit half of the sky: {}",
        mean_covered(&r)
    );
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, false);
    b.scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 5.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let r = run(&b.scene, &BakeOptions { sky: Some(Vec3::ZERO), ..opts });
    assert!(all_finite(&r));
    assert_eq!(mean_covered(&r), Vec3::ZERO, "a face turned from the sun gets nothing");
}

/// A room lit only by an emissive ceiling panel, with a block, and a camera.
fn emissive_room(scale: f32, offset: Vec3) -> Scene {
    let mut b = Builder::new();
    let wall = b.material(mat(0.6, Vec3::ZERO));
    let lamp = b.material(mat(0.0, Vec3::splat(4.0)));
    b.boxed(Vec3::new(-2.0, 0.0, -2.0), Vec3::new(2.0, 2.5, 2.0), wall, true);
    // The block stands 1 cm above the floor: a face coincident with another (a block bottom on
    // the floor) flips between texels in and out of contact on rounding alone.
    b.boxed(Vec3::new(-0.5, 0.01, -0.5), Vec3::new(0.5, 0.8, 0.5), wall, false);
    b.floor(-0.5, 0.5, -0.5, 0.5, 2.49, lamp, false);
    let world = Mat4::from_translation(offset) * Mat4::from_scale(Vec3::splat(scale));
    let mut s = Scene { materials: b.scene.materials.clone(), ..Default::default() };
    for inst in &b.scene.instances {
        let mesh = b.scene.meshes[inst.mesh.0].clone();
        s.meshes.push(mesh);
        let id = MeshId(s.meshes.len() - 1);
        s.instances.push(Instance::new(&s.meshes[id.0], id, 0, "i".into(), world).unwrap());
    }
    s
}

/// Per instance, the mean of the valid texels its triangles cover.
fn instance_means(r: &BakeResult) -> Vec<f32> {
    r.layout
        .instances
        .iter()
        .map(|iu| {
            let p = &r.pages[iu.page];
            let mut seen = std::collections::HashSet::new();
            for t in iu.indices.chunks_exact(3) {
                let q = [0, 1, 2].map(|k| iu.uv_texels[t[k] as usize]);
                lightbake_geometry::metrics::touched_texels(&q, p.width, p.height, |x, y| {
                    seen.insert((y * p.width + x) as usize);
                });
            }
            let vals: Vec<f32> = seen
                .into_iter()
                .filter(|&i| p.covered[i] && !p.invalid[i])
                .map(|i| p.value[i].x)
                .collect();
            vals.iter().sum::<f32>() / vals.len().max(1) as f32
        })
        .collect()
}

fn mean_texel_diff(a: &BakeResult, b: &BakeResult) -> f32 {
    let (mut sum, mut n) = (0.0f32, 0);
    for (p, q) in a.pages.iter().zip(&b.pages) {
        assert_eq!((p.width, p.height), (q.width, q.height));
        for i in 0..p.value.len() {
            if p.covered[i] && !p.invalid[i] && !q.invalid[i] {
                sum += (p.value[i] - q.value[i]).abs().max_element()
                    / p.value[i].max_element().max(1e-3);
                n += 1;
            }
        }
    }
    sum / n.max(1) as f32
}

#[test]
fn scale_and_distance_from_the_origin_change_nothing() {
    // Direct light: the same random streams see the same geometry up to rounding, so texels
    // agree texel by texel. With bounces, a few paths graze an edge differently after
    // rounding and then draw different random numbers, so texels differ by noise: compare each
    // instance's mean instead.
    let direct = BakeOptions {
        samples: Some(16),
        density: Density::TexelBudget(8192),
        bounces: Some(0),
        ..Default::default()
    };
    let gi = BakeOptions {
        samples: Some(64),
        density: Density::TexelBudget(8192),
        bounces: Some(3),
        ..Default::default()
    };
    let base_d = run(&emissive_room(1.0, Vec3::ZERO), &direct);
    let base_g = run(&emissive_room(1.0, Vec3::ZERO), &gi);
    assert!(all_finite(&base_d) && all_finite(&base_g));
    let means = instance_means(&base_g);
    for (scale, offset) in
        [(0.001, Vec3::ZERO), (1000.0, Vec3::ZERO), (1.0, Vec3::new(5000.0, 20.0, -3000.0))]
    {
        let d = run(&emissive_room(scale, offset), &direct);
        let g = run(&emissive_room(scale, offset), &gi);
        assert!(all_finite(&d) && all_finite(&g));
        let td = mean_texel_diff(&base_d, &d);
        let worst = instance_means(&g)
            .iter()
            .zip(&means)
            .filter(|(_, m)| **m > 0.01)
            .map(|(a, m)| (a - m).abs() / m)
            .fold(0.0f32, f32::max);
        eprintln!("scale {scale}, offset {offset}: direct mean texel difference {td:.5}, GI worst instance-mean difference {worst:.4}");
        // Far from the origin the float spacing of positions (0.5 mm at 5 km) moves sample
        // points by a fraction of a texel: allow 2% there, 0.1% for pure scaling.
        assert!(
            td < if offset == Vec3::ZERO { 1e-3 } else { 0.02 },
            "scale {scale} offset {offset}: direct texels differ by {td}"
        );
        assert!(worst < 0.03, "scale {scale} offset {offset}: instance means differ by {worst}");
    }
}

#[test]
fn lights_on_surfaces_inside_boxes_zero_and_enormous() {
    let opts = BakeOptions {
        samples: Some(8),
        density: Density::TexelsPerUnit(8.0),
        bounces: Some(1),
        ..Default::default()
    };
    let point = |p: Vec3, i: f32| Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: i,
        range: None,
        position: p,
        direction: Vec3::NEG_Y,
        node: 0,
    };
    // On the surface: the plane it sits on gets no light from it (cos = 0), nothing is NaN.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    b.scene.lights.push(point(Vec3::new(0.1, 0.0, 0.1), 10.0));
    let r = run(&b.scene, &opts);
    assert!(all_finite(&r));
    // The light lies in the floor's plane: cos = 0 at every texel, and the floor cannot light
    // itself, so the answer is exactly zero.
    assert_eq!(mean_covered(&r), Vec3::ZERO, "a light in the plane lights nothing");
    // Inside a sealed box standing on the floor: no light outside it.
    b.boxed(Vec3::new(-0.3, 0.0, -0.3), Vec3::new(0.3, 0.5, 0.3), m, false);
    b.boxed(Vec3::new(-0.29, 0.01, -0.29), Vec3::new(0.29, 0.49, 0.29), m, true);
    b.scene.lights[0].position = Vec3::new(0.0, 0.25, 0.0);
    let r = run(&b.scene, &opts);
    assert!(all_finite(&r));
    assert_eq!(
        value_at(&b.scene, &r, 0, Vec3::new(0.8, 0.0, 0.8)),
        Vec3::ZERO,
        "no light escapes the box"
    );
    // Zero intensity: black. Enormous next to dim: finite.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    b.scene.lights.push(point(Vec3::new(0.0, 1.0, 0.0), 0.0));
    let r = run(&b.scene, &opts);
    assert_eq!(mean_covered(&r), Vec3::ZERO);
    b.scene.lights.push(point(Vec3::new(0.5, 1.0, 0.0), 1e30));
    b.scene.lights.push(point(Vec3::new(-0.5, 1.0, 0.0), 1e-6));
    let r = run(&b.scene, &opts);
    assert!(all_finite(&r), "1e30 W/sr stays finite");
    assert!(mean_covered(&r).x > 1e27);
}

#[test]
fn albedo_of_one_and_above_is_clamped_and_stays_finite() {
    // A closed emitting box with albedo 1 and 1.5: without clamping, the furnace diverges.
    for albedo in [1.0f32, 1.5] {
        let mut b = Builder::new();
        let m = b.material(mat(albedo, Vec3::splat(0.1)));
        b.boxed(Vec3::splat(-1.0), Vec3::splat(1.0), m, true);
        let opts = BakeOptions {
            samples: Some(8),
            density: Density::TexelsPerUnit(2.0),
            ..Default::default()
        };
        let r = run(&b.scene, &opts);
        assert!(all_finite(&r));
        assert!(r.warnings.iter().any(|w| w.contains("clamped")), "{:?}", r.warnings);
        // Clamped at 0.999, with the plan's k bounces after the emission seen directly:
        // E / pi = 0.1 (1 - 0.999^(k+1)) / 0.001 (100 in the limit; about 22.7 at the cap of
        // 256 bounces). The paths' throughputs are 0.999^j, so Russian roulette almost never
        // ends one: the estimate's spread is a few tenths of a percent; allow 2%.
        let k = r.bounces as i32;
        let want = 0.1 * (1.0 - 0.999f32.powi(k + 1)) / 0.001;
        let m = mean_covered(&r).x;
        eprintln!("albedo {albedo}: {m} vs {want} at {k} bounces");
        assert!((m / want - 1.0).abs() < 0.02, "albedo {albedo}: {m} vs {want} ({k} bounces)");
        // The bounce cap bound (the tolerance was not reached) and the bake says so.
        assert_eq!(k, 256);
        assert!(r.warnings.iter().any(|w| w.contains("bounce cap")), "{:?}", r.warnings);
    }
}

#[test]
fn layout_is_the_same_at_every_scale() {
    let opts = BakeOptions {
        samples: Some(1),
        density: Density::TexelBudget(8192),
        bounces: Some(0),
        ..Default::default()
    };
    let a = lightbake_solver::bake::layout(&emissive_room(1.0, Vec3::ZERO), &opts).unwrap();
    for s in [0.001f32, 1000.0] {
        let b = lightbake_solver::bake::layout(&emissive_room(s, Vec3::ZERO), &opts).unwrap();
        assert_eq!(a.pages, b.pages, "scale {s}");
        let mut worst = 0.0f32;
        for (x, y) in a.instances.iter().zip(&b.instances) {
            assert_eq!(x.page, y.page);
            for (p, q) in x.uv_texels.iter().zip(&y.uv_texels) {
                worst = worst.max((*p - *q).length());
            }
        }
        assert!(worst < 0.05, "scale {s}: UVs move by {worst} texels");
    }
}

#[test]
fn lights_whose_distance_squared_exceeds_single_precision() {
    // A point light 2e19 m above a black floor, of 1e38 W/sr: d^2 = 4e38 is past f32::MAX
    // (3.4e38), but E = 1e38 / 4e38 = 0.25 W/m^2 exactly (cos = 1 at the floor's texels to
    // within 1e-19). The f32 inverse square gave E = 0 (the direction became 0/inf).
    let opts = BakeOptions {
        samples: Some(4),
        density: Density::TexelsPerUnit(8.0),
        bounces: Some(0),
        denoise: lightbake_solver::bake::DenoiseMode::Off,
        ..Default::default()
    };
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    b.scene.lights.push(Light {
        name: "far".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 1e38,
        range: None,
        position: Vec3::new(0.0, 2e19, 0.0),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let r = run(&b.scene, &opts);
    assert!(all_finite(&r));
    let got = mean_covered(&r).x;
    let want = 0.25 / std::f32::consts::PI;
    assert!((got / want - 1.0).abs() < 1e-5, "far light: {got} vs {want}");
    // And a light 1e-20 m above the floor's centre: irradiance near it is past f32 (1e30 /
    // 1e-40); the texel under it saturates instead of going infinite, and no sample is NaN.
    b.scene.lights[0] = Light {
        position: Vec3::new(0.0625, 1e-20, 0.0625),
        intensity: 1e30,
        ..b.scene.lights[0].clone()
    };
    let r = run(&b.scene, &opts);
    assert!(all_finite(&r));
}

#[test]
fn thin_walls_and_contact_shadows_hold_near_the_origin_and_at_5_km() {
    // A 2 km scene (a marker quad 2 km from the rest) holding, at `c`: a 2 x 2 m floor, a wall
    // 1 cm thick (a closed box, 2 m tall) standing on it, and a thin plate 1 mm above the floor
    // on the lit side, with a point light on that side only. Direct light: the wall's far face
    // and the floor under the plate's centre see no light at all, so they are exactly zero.
    // Ray offsets that followed the scene's size (its diagonal / 8) pushed every origin near
    // the origin 3.8 mm off its surface here, past the plate; offsets of 32 ULPs were 16 mm at
    // 5 km, more than the wall is thick.
    for c in [Vec3::ZERO, Vec3::new(5000.0, 0.0, 3000.0)] {
        let mut b = Builder::new();
        let m = b.material(mat(0.5, Vec3::ZERO));
        b.floor(c.x - 1.0, c.x + 1.0, c.z - 1.0, c.z + 1.0, 0.0, m, true);
        let first_wall = b.scene.instances.len();
        b.boxed(c + Vec3::new(-0.005, 0.0, -0.8), c + Vec3::new(0.005, 2.0, 0.8), m, false);
        let plate = b.scene.instances.len();
        b.floor(c.x - 0.8, c.x - 0.4, c.z - 0.2, c.z + 0.2, 0.001, m, true);
        let marker = c + Vec3::new(if c.x > 0.0 { -2000.0 } else { 2000.0 }, 0.0, 0.0);
        b.floor(marker.x - 0.5, marker.x + 0.5, marker.z - 0.5, marker.z + 0.5, 0.0, m, true);
        b.scene.lights.push(Light {
            name: "p".into(),
            kind: LightKind::Point,
            color: Vec3::ONE,
            intensity: 10.0,
            range: None,
            position: c + Vec3::new(-0.6, 0.5, 0.0),
            direction: Vec3::NEG_Y,
            node: 0,
        });
        let opts = BakeOptions {
            samples: Some(4),
            density: Density::TexelsPerUnit(20.0),
            bounces: Some(0),
            denoise: lightbake_solver::bake::DenoiseMode::Off,
            stitch_seams: false,
            ..Default::default()
        };
        let r = run(&b.scene, &opts);
        assert!(all_finite(&r));
        assert!(plate > first_wall);
        // The wall's +X face is the box's fourth quad.
        let dark_face = first_wall + 3;
        for (y, z) in [(0.05, 0.0), (0.5, 0.3), (1.0, -0.5), (1.9, 0.7)] {
            let v = value_at(&b.scene, &r, dark_face, c + Vec3::new(0.005, y, z));
            assert_eq!(v, Vec3::ZERO, "c = {c}: the wall's dark face at y {y}, z {z}: {v}");
        }
        // The lit face is lit (the test sees the light at all).
        let lit = value_at(&b.scene, &r, first_wall + 2, c + Vec3::new(-0.005, 0.5, 0.0));
        assert!(lit.x > 0.5, "c = {c}: lit face {lit}");
        // Under the plate's centre: the light is 0.5 m up, so no ray from there escapes
        // through the 1 mm gap within the plate's 0.2 m.
        let under = value_at(&b.scene, &r, 0, c + Vec3::new(-0.6, 0.0, 0.0));
        assert_eq!(under, Vec3::ZERO, "c = {c}: the contact shadow under the plate: {under}");
        // The floor beside the plate is lit.
        let beside = value_at(&b.scene, &r, 0, c + Vec3::new(-0.6, 0.0, 0.5));
        assert!(beside.x > 1.0, "c = {c}: floor beside the plate {beside}");
    }
}

//! Instances too large for one page at the density asked for are split into parts
//! (`solver::bake::parts`), so the bake keeps the density: a box whose six faces together exceed a
//! page, and one finely tessellated floor whose single chart does, under a constant sky that
//! gives every texel the closed form.

use glam::{Mat4, Vec2, Vec3};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{BakeOptions, BakeResult, DenoiseMode};

mod common;
use common::*;

/// Every sample of an outward face of a convex body under a constant sky (radiance 1 over the
/// whole sphere) escapes: irradiance / pi is exactly 1 at every texel, with no noise.
fn sky_opts(texels_per_unit: f32) -> BakeOptions {
    BakeOptions {
        samples: Some(4),
        density: Density::TexelsPerUnit(texels_per_unit),
        sky: Some(Vec3::ONE),
        bounces: Some(1),
        max_atlas: 256,
        denoise: DenoiseMode::Off,
        ..Default::default()
    }
}

/// One mesh: an axis-aligned box of side `s` centred at `c`, faces outward (24 vertices).
fn box_mesh(s: f32, c: Vec3, material: usize) -> Mesh {
    let h = s / 2.0;
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut indices = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0f32, 1.0] {
            let mut n = Vec3::ZERO;
            n[axis] = sign;
            let (mut u, mut v) = (Vec3::ZERO, Vec3::ZERO);
            u[(axis + 1) % 3] = 1.0;
            v[(axis + 2) % 3] = 1.0;
            let base = positions.len() as u32;
            for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                positions.push(c + n * h + u * (a * h) + v * (b * h));
                normals.push(n);
            }
            // Counter-clockwise seen from outside: u x v = n for sign +1.
            if sign > 0.0 {
                indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            } else {
                indices.extend([base, base + 2, base + 1, base, base + 3, base + 2]);
            }
        }
    }
    Mesh {
        name: "box".into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        uv0: None,
        uv1: None,
        tangents: None,
        colors: None,
        positions,
        normals,
        indices,
        material: MaterialId(material),
        lightmap: None,
        lightmap_directional: None,
    }
}

/// A floor of `n` x `n` quads over [-s/2, s/2]^2 facing up: one chart.
fn grid_floor(n: u32, s: f32, material: usize) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(Vec3::new(
                -s / 2.0 + s * i as f32 / n as f32,
                0.0,
                -s / 2.0 + s * j as f32 / n as f32,
            ));
        }
    }
    let mut indices = Vec::new();
    let at = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            indices.extend([
                at(i, j),
                at(i, j + 1),
                at(i + 1, j + 1),
                at(i, j),
                at(i + 1, j + 1),
                at(i + 1, j),
            ]);
        }
    }
    let normals = vec![Vec3::Y; positions.len()];
    let uv0 = Some(positions.iter().map(|p| Vec2::new(p.x, p.z)).collect());
    Mesh {
        name: "floor".into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        uv0,
        uv1: None,
        tangents: None,
        colors: None,
        positions,
        normals,
        indices,
        material: MaterialId(material),
        lightmap: None,
        lightmap_directional: None,
    }
}

/// Every valid texel of every page, against the closed form 1.
fn worst_texel_error(r: &BakeResult) -> (f32, usize) {
    let mut worst = 0.0f32;
    let mut n = 0;
    for p in &r.pages {
        for i in 0..p.value.len() {
            if p.valid(i) {
                worst = worst.max((p.value[i] - Vec3::ONE).abs().max_element());
                n += 1;
            }
        }
    }
    (worst, n)
}

fn check(scene: &Scene, opts: &BakeOptions, what: &str) -> BakeResult {
    let r = run(scene, opts);
    let asked = match opts.density {
        Density::TexelsPerUnit(t) => t,
        _ => unreachable!(),
    };
    let (worst, n) = worst_texel_error(&r);
    eprintln!("{what}: {} pages, {} texels/m, splits {:?}, {n} texels, worst |E/pi - 1| {worst:e}; warnings {:?}", r.pages.len(), r.layout.texels_per_unit, r.splits, r.warnings);
    assert_eq!(r.layout.texels_per_unit, asked, "{what}: the density asked for is kept");
    assert!(
        !r.layout.density_reduced && !r.warnings.iter().any(|w| w.contains("lowered")),
        "{what}: {:?}",
        r.warnings
    );
    assert!(!r.splits.is_empty() && r.pages.len() >= 2, "{what}: split across pages");
    let split = r.scene.as_ref().expect("the bake keeps the split scene");
    assert_eq!(
        split.triangle_count(),
        scene.triangle_count(),
        "{what}: every triangle is in one part"
    );
    assert_eq!(
        split.instances.len(),
        scene.instances.len() - r.splits.len() + r.splits.iter().map(|s| s.parts).sum::<usize>()
    );
    // The texels cover the surface at the density asked for: area x density^2, within the
    // texels that chart borders half-cover.
    let area: f64 = scene
        .instances
        .iter()
        .map(|i| {
            (0..i.indices.len() / 3)
                .map(|t| {
                    0.5 * (i.positions[i.indices[3 * t + 1] as usize]
                        - i.positions[i.indices[3 * t] as usize])
                        .cross(
                            i.positions[i.indices[3 * t + 2] as usize]
                                - i.positions[i.indices[3 * t] as usize],
                        )
                        .length() as f64
                })
                .sum::<f64>()
        })
        .sum();
    let want = area * (asked as f64).powi(2);
    assert!(
        (n as f64) > want && (n as f64) < 1.2 * want,
        "{what}: {n} valid texels for {want} at the density asked for"
    );
    // Exactly 1 up to the f32 sums of four samples.
    assert!(worst < 1e-5, "{what}: worst texel off the closed form by {worst}");
    r
}

#[test]
fn a_box_whose_faces_exceed_a_page_is_split_and_keeps_its_density() {
    // 2 m faces at 64 texels/m: 128 x 128 texels each, 98k in all, against a 256-texel page
    // (61.5k for charts): one page cannot hold them, so before the split the density was
    // lowered to about 0.7x.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.add(box_mesh(2.0, Vec3::new(0.0, 1.5, 0.0), m), Mat4::IDENTITY);
    let r = check(&b.scene, &sky_opts(64.0), "box");
    assert!(r.splits[0].parts >= 2);
}

#[test]
fn one_chart_larger_than_a_page_is_cut_into_parts_far_from_the_origin_and_mirrored() {
    // A 4 m floor of 32 x 32 quads at 64 texels/m is one 256 x 256 chart, more than a
    // 256-texel page holds with its padding: cut along its long axis into runs of triangles.
    // Placed 2 km from the origin by a mirroring transform (the parts keep the winding).
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    let world = Mat4::from_translation(Vec3::new(2000.0, 0.0, -1500.0))
        * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
    b.add(grid_floor(32, 4.0, m), world);
    let r = check(&b.scene, &sky_opts(64.0), "floor");
    let split = r.scene.as_ref().unwrap();
    assert!(split.instances.iter().all(|i| i.flipped), "every part keeps the mirror");
    assert!(split.instances.iter().all(|i| i.name.starts_with("i#")));
}

#[test]
fn instances_that_fit_are_not_split() {
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.add(box_mesh(2.0, Vec3::ZERO, m), Mat4::IDENTITY);
    let r = run(&b.scene, &sky_opts(20.0));
    assert!(r.splits.is_empty() && r.scene.is_none() && r.pages.len() == 1, "{:?}", r.splits);
}

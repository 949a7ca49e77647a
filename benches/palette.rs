//! The chart-level palette at scale: a grid of `n x n` crates (one mesh, 1 m boxes of six
//! quads: six charts each) 2.5 m apart on a ground plane under a sky, baked with and without
//! `--dedup-tolerance 0.05`; prints the charts before and after, the page bytes and the
//! palette stage's time against the whole bake's (the target: under 10% at 100k charts).
//! Run: `cargo bench --bench palette` (130 x 130 crates: 101,400 charts; `-- --quick`: 40 x 40).

use glam::{Mat4, Vec3};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{bake, no_cancel, BakeOptions};
use lightbake_solver::integrator::Hooks;
use std::time::Instant;

fn quad(corners: [Vec3; 4], name: &str) -> Mesh {
    let normals = area_weighted_normals(&corners, &[0, 1, 2, 0, 2, 3]);
    Mesh {
        name: name.into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions: corners.to_vec(),
        normals,
        tangents: None,
        uv0: None,
        uv1: None,
        colors: None,
        indices: vec![0, 1, 2, 0, 2, 3],
        material: MaterialId(0),
        lightmap: None,
        lightmap_directional: None,
    }
}

/// A unit box standing on y = 0, six separate quads (flat normals), outward.
fn crate_mesh() -> Mesh {
    let p = |x: f32, y: f32, z: f32| Vec3::new(x - 0.5, y, z - 0.5);
    let faces = [
        [p(0., 1., 0.), p(0., 1., 1.), p(1., 1., 1.), p(1., 1., 0.)],
        [p(0., 0., 0.), p(1., 0., 0.), p(1., 0., 1.), p(0., 0., 1.)],
        [p(0., 0., 0.), p(0., 0., 1.), p(0., 1., 1.), p(0., 1., 0.)],
        [p(1., 0., 0.), p(1., 1., 0.), p(1., 1., 1.), p(1., 0., 1.)],
        [p(0., 0., 0.), p(0., 1., 0.), p(1., 1., 0.), p(1., 0., 0.)],
        [p(0., 0., 1.), p(1., 0., 1.), p(1., 1., 1.), p(0., 1., 1.)],
    ];
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for f in faces {
        let b = positions.len() as u32;
        positions.extend(f);
        indices.extend([b, b + 1, b + 2, b, b + 2, b + 3]);
    }
    let normals = area_weighted_normals(&positions, &indices);
    Mesh {
        name: "crate".into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions,
        normals,
        tangents: None,
        uv0: None,
        uv1: None,
        colors: None,
        indices,
        material: MaterialId(0),
        lightmap: None,
        lightmap_directional: None,
    }
}

fn yard(n: usize) -> Scene {
    let mut s = Scene::default();
    s.materials.push(Material {
        base_color_factor: glam::Vec4::new(0.6, 0.6, 0.6, 1.0),
        ..Default::default()
    });
    let half = n as f32 * 1.25 + 2.0;
    s.meshes.push(quad(
        [
            Vec3::new(-half, 0.0, -half),
            Vec3::new(-half, 0.0, half),
            Vec3::new(half, 0.0, half),
            Vec3::new(half, 0.0, -half),
        ],
        "ground",
    ));
    s.instances
        .push(Instance::new(&s.meshes[0], MeshId(0), 0, "ground".into(), Mat4::IDENTITY).unwrap());
    s.meshes.push(crate_mesh());
    for i in 0..n {
        for j in 0..n {
            let at = Vec3::new(
                (i as f32 - n as f32 / 2.0) * 2.5,
                0.0,
                (j as f32 - n as f32 / 2.0) * 2.5,
            );
            s.instances.push(
                Instance::new(
                    &s.meshes[1],
                    MeshId(1),
                    0,
                    format!("crate{i}_{j}"),
                    Mat4::from_translation(at),
                )
                .unwrap(),
            );
        }
    }
    s
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let n = if quick { 40 } else { 130 };
    let scene = yard(n);
    let hooks = Hooks { progress: &lightbake_solver::progress::NoProgress, cancel: no_cancel() };
    // 4 texels per metre: a crate face is 4 x 4 texels; 16 samples and one bounce keep the
    // solve short, so the palette's share is measured against a fast bake (the worst case).
    let base = BakeOptions {
        samples: Some(16),
        bounces: Some(1),
        sky: Some(Vec3::ONE),
        density: Density::TexelsPerUnit(4.0),
        max_atlas: 4096,
        ..Default::default()
    };
    println!("| crates | tolerance | charts before | charts after | shared | constant | bytes before | bytes after | dedup s | bake s | dedup share |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for tol in [0.02f32, 0.05, 0.1] {
        let t = Instant::now();
        let r = bake(&scene, &BakeOptions { dedup_tolerance: Some(tol), ..base.clone() }, &hooks)
            .unwrap();
        let total = t.elapsed().as_secs_f64();
        let d = r.dedup.as_ref().unwrap();
        println!(
            "| {} | {tol} | {} | {} | {} | {} | {} | {} | {:.2} | {:.1} | {:.1}% |",
            n * n,
            d.charts_before,
            d.charts_after,
            d.charts_shared,
            d.charts_constant,
            d.bytes_before,
            d.bytes_after,
            r.times.dedup,
            total,
            100.0 * r.times.dedup / total
        );
    }
}

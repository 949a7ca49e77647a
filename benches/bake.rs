//! Bake throughput: the Cornell box and a 1M-triangle sunlit terrain at each quality preset,
//! direct light only (`--bounces 0`), and the terrain with a sky and one bounce (incoherent
//! rays), printing rays per second per core.
//! Run: `cargo bench --bench bake` (add `-- --quick` for draft and medium only).

use glam::{Mat4, Vec2, Vec3};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{bake, no_cancel, BakeOptions, Quality};
use lightbake_solver::integrator::Hooks;
use std::path::Path;
use std::time::Instant;

/// A smooth wavy terrain of `n x n` quads (2 n^2 triangles), 100 m across, under a sun.
fn terrain(n: usize) -> Scene {
    let mut s = Scene::default();
    s.materials.push(Material::default());
    let mut p = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f32 / n as f32 * 100.0, j as f32 / n as f32 * 100.0);
            p.push(Vec3::new(
                x,
                3.0 * (x * 0.11).sin() * (z * 0.07).cos() + 1.5 * (x * 0.31 + z * 0.23).sin(),
                z,
            ));
        }
    }
    let mut idx = Vec::with_capacity(n * n * 6);
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            idx.extend([
                id(i, j),
                id(i, j + 1),
                id(i + 1, j + 1),
                id(i, j),
                id(i + 1, j + 1),
                id(i + 1, j),
            ]);
        }
    }
    let normals = area_weighted_normals(&p, &idx);
    let uv0 = Some(p.iter().map(|q| Vec2::new(q.x, q.z)).collect());
    s.meshes.push(Mesh {
        name: "terrain".into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions: p,
        normals,
        tangents: None,
        uv0,
        uv1: None,
        colors: None,
        indices: idx,
        material: MaterialId(0),
        lightmap: None,
        lightmap_directional: None,
    });
    s.instances
        .push(Instance::new(&s.meshes[0], MeshId(0), 0, "terrain".into(), Mat4::IDENTITY).unwrap());
    s.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 3.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::new(0.5, -0.4, 0.3).normalize(),
        node: 0,
    });
    s
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let cores = rayon::current_num_threads();
    let cornell =
        load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell_box.gltf")).unwrap().scene;
    let t = Instant::now();
    let big = terrain(708);
    eprintln!(
        "terrain: {} triangles, built in {:.2}s",
        big.triangle_count(),
        t.elapsed().as_secs_f64()
    );
    let hooks = Hooks { progress: &lightbake_solver::progress::NoProgress, cancel: no_cancel() };
    println!("| scene | triangles | quality | texels | rays | unwrap s | bvh s | solve s | rays/s/core |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let qualities: &[Quality] = if quick {
        &[Quality::Draft, Quality::Medium]
    } else {
        &[Quality::Draft, Quality::Medium, Quality::High, Quality::Reference]
    };
    // The third case adds a sky and one bounce: incoherent hemisphere and bounce rays.
    for (name, scene, sky, bounces) in [
        ("cornell_box", &cornell, None, 0),
        ("terrain_1m", &big, None, 0),
        ("terrain_1m_sky_1_bounce", &big, Some(Vec3::ONE), 1),
    ] {
        for &q in qualities {
            let opts = BakeOptions {
                quality: q,
                bounces: Some(bounces),
                sky,
                density: Density::TexelBudget(256 * 1024),
                ..Default::default()
            };
            let r = bake(scene, &opts, &hooks).unwrap();
            let (texels, _) = r.texel_stats();
            let rays = r.rays.total();
            println!(
                "| {name} | {} | {q:?} | {texels} | {rays} | {:.2} | {:.2} | {:.2} | {:.2}M |",
                scene.triangle_count(),
                r.times.unwrap,
                r.times.bvh,
                r.times.solve,
                rays as f64 / r.times.solve / cores as f64 / 1e6
            );
        }
    }
}

//! criterion benchmarks of the bake's stages on the bundled scenes, so that a change that slows
//! one shows: BVH build, texel rasterisation, direct light, one bounce (path and radiosity
//! gather), dilation, the built-in denoiser. Run: `cargo bench --bench stages`.

use criterion::{criterion_group, criterion_main, Criterion};
use lightbake_geometry::unwrap::Density;
use lightbake_solver::bake::{instance_layouts, layout, no_cancel, BakeOptions};
use lightbake_solver::integrator::plan::derive;
use lightbake_solver::integrator::{solve, Hooks, SolveSettings, Solver};
use lightbake_solver::lightmap::raster::rasterize;
use lightbake_solver::trace::bvh::{BvhQuality, SceneBvh};
use lightbake_solver::trace::surface::BakeScene;
use std::path::Path;

fn stages(c: &mut Criterion) {
    for name in ["cornell_box", "sunroom", "instances"] {
        let scene = lightbake_scene::load(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.gltf")),
        )
        .unwrap()
        .scene;
        let opts = BakeOptions { density: Density::TexelBudget(16 * 1024), ..Default::default() };
        let lay = layout(&scene, &opts).unwrap();
        let pages: Vec<(u32, u32)> = lay.pages.iter().map(|p| (p.x, p.y)).collect();
        let bs = BakeScene::new(&scene, &instance_layouts(&lay), pages.clone(), BvhQuality::Medium)
            .unwrap();
        let texels = rasterize(&bs);
        let sky = opts.effective_sky(&scene);
        let plan = derive(&bs, sky.as_ref(), 0.01, 2048);
        let hooks =
            Hooks { progress: &lightbake_solver::progress::NoProgress, cancel: no_cancel() };
        let mut g = c.benchmark_group(name);
        g.sample_size(10);
        g.bench_function("unwrap", |b| b.iter(|| layout(&scene, &opts).unwrap()));
        g.bench_function("bvh_build", |b| {
            b.iter(|| SceneBvh::build(bs.bvh.triangles.clone(), BvhQuality::Medium).unwrap())
        });
        g.bench_function("texel_rasterisation", |b| b.iter(|| rasterize(&bs)));
        for (label, solver, bounces) in [
            ("direct_16spp", Solver::Path, 0),
            ("path_1_bounce_16spp", Solver::Path, 1),
            ("radiosity_1_bounce_16spp", Solver::Radiosity, 1),
        ] {
            let st = SolveSettings {
                samples: 16,
                seed: 0,
                solver,
                tolerance: 0.0,
                sky: sky.clone(),
                target_error: None,
                page_shard: None,
                denoise: None,
                keep_punctual: false,
                directional: Default::default(),
            };
            g.bench_function(label, |b| {
                b.iter(|| solve(&bs, &plan, &texels, &st, bounces, &hooks).unwrap())
            });
        }
        let st = SolveSettings {
            samples: 4,
            seed: 0,
            solver: Solver::Path,
            tolerance: 0.0,
            sky: sky.clone(),
            target_error: None,
            page_shard: None,
            denoise: None,
            keep_punctual: false,
            directional: Default::default(),
        };
        let (pages_r, _, _) = solve(&bs, &plan, &texels, &st, 0, &hooks).unwrap();
        g.bench_function("dilation", |b| {
            b.iter(|| {
                for p in &pages_r {
                    criterion::black_box(lightbake_solver::lightmap::dilate::dilated(p, 2));
                }
            })
        });
        // The built-in denoiser on 4-sample pages with the half-buffers and the punctual part
        // it reads (texel features, surface grid and five passes per page).
        let st = SolveSettings { denoise: Some(Default::default()), keep_punctual: true, ..st };
        let (pages_d, _, _) = solve(&bs, &plan, &texels, &st, 2, &hooks).unwrap();
        let o = lightbake_solver::denoise::DenoiseOptions::default();
        g.bench_function("denoise_4spp", |b| {
            b.iter(|| {
                lightbake_solver::denoise::denoise_pages(&bs, &texels, &mut pages_d.clone(), &o)
            })
        });
        g.finish();
    }
}

// The macro's `benches` function has no doc comment of its own.
#[allow(missing_docs)]
mod group {
    use super::*;
    criterion_group!(benches, stages);
}
use group::benches;
criterion_main!(benches);

//! Closed-form checks of the solver: a point light over a plane, a sky over an open plane, a
//! square emitter over a parallel plane (Lambert's polygon formula), a sun behind an occluder,
//! a sealed box in sunlight (no leaks), the white furnace for both solvers, and determinism
//! across thread counts.

use glam::{Mat4, Vec2, Vec3};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{BakeOptions, DenoiseMode};
use lightbake_solver::integrator::Solver;

mod common;
use common::*;

#[test]
fn point_light_over_plane_matches_inverse_square_cosine_law() {
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO)); // black: no bounce light
    b.floor(-4.0, 4.0, -4.0, 4.0, 0.0, m, true);
    let (h, intensity) = (1.5f32, 10.0f32);
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity,
        range: None,
        position: Vec3::new(0.0, h, 0.0),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let opts = BakeOptions {
        samples: Some(4),
        density: Density::TexelsPerUnit(16.0),
        bounces: Some(0),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    assert_eq!(r.rays.hemisphere, 0, "no sky, no emitters, no bounces: no hemisphere rays");
    for x in [0.0f32, 0.7, 1.5, 2.9] {
        let p = Vec3::new(x, 0.0, 0.3);
        let got = value_at(&b.scene, &r, 0, p).x;
        // Texel values average over the texel: compare with the mean of E over the texel
        // footprint (1/16 m), approximated by the centre value with a 2% tolerance.
        let d = Vec3::new(0.0, h, 0.0) - p;
        let e = intensity * (d.y / d.length()) / d.length_squared();
        let want = e / std::f32::consts::PI;
        assert!((got - want).abs() / want < 0.03, "x={x}: got {got}, want {want}");
    }
}

#[test]
fn sky_over_open_plane_gives_pi_l() {
    // E = pi L for an unoccluded plane under a constant sky, so the texel (E/pi) equals L.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    let l = Vec3::new(0.8, 1.0, 1.3);
    let opts = BakeOptions {
        samples: Some(256),
        density: Density::TexelsPerUnit(8.0),
        sky: Some(l),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    assert!(r.plan.sky_visible);
    let page = &r.pages[0];
    let (mut sum, mut n) = (Vec3::ZERO, 0);
    for (i, v) in page.value.iter().enumerate() {
        if page.covered[i] {
            sum += *v;
            n += 1;
            // Every sample is exactly L (each hemisphere ray and each bounce escapes to the
            // same sky): the estimator has no variance, so only the rounding of 256-term f32
            // sums (and the denoiser's weighted means of equal values) remains, ~1e-5.
            assert!(((*v - l).abs() / l).max_element() < 1e-4, "texel {i}: {v}");
        }
    }
    let mean = sum / n as f32;
    assert!(((mean - l).abs() / l).max_element() < 1e-4, "mean {mean} vs {l}");
}

#[test]
fn square_emitter_over_parallel_plane_matches_lambert_polygon_formula() {
    // A 1x1 m emitter of radiance Le facing down at height h over the centre of a black plane.
    let mut b = Builder::new();
    let black = b.material(mat(0.0, Vec3::ZERO));
    let le = 5.0;
    let emit = b.material(mat(0.0, Vec3::splat(le)));
    b.floor(-2.0, 2.0, -2.0, 2.0, 0.0, black, true);
    let h = 1.0;
    b.floor(-0.5, 0.5, -0.5, 0.5, h, emit, false);
    // 32 texels per metre keeps the variation of E across one texel under 2%.
    let opts = BakeOptions {
        samples: Some(256),
        density: Density::TexelsPerUnit(32.0),
        bounces: Some(0),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    // Lambert's formula: E = Le/2 * sum_i Theta_i (n . (R_i x R_{i+1}) normalised).
    let lambert = |p: Vec3| lambert_square(le, h, 0.5, p);
    for x in [0.0f32, 0.6, 1.4] {
        let p = Vec3::new(x, 0.0, 0.1);
        let got = value_at(&b.scene, &r, 0, p).x;
        let want = lambert(p) / std::f32::consts::PI;
        assert!((got - want).abs() / want < 0.04, "x={x}: got {got}, want {want}");
    }
}

#[test]
fn sun_shadow_boundary_lands_where_the_geometry_puts_it() {
    let (b, dir) = shadow_edge_scene();
    let tpu = 16.0;
    // The raw estimator: where the geometry puts the edge (the denoiser's own shadow-edge test
    // is in denoise/mod.rs).
    let opts = BakeOptions {
        samples: Some(4),
        density: Density::TexelsPerUnit(tpu),
        bounces: Some(0),
        denoise: DenoiseMode::Off,
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    // The shadow edge on the floor is at x = 0 + 1 (height 1, 45 degrees).
    let lit = 3.0 * dir.dot(Vec3::NEG_Y) / std::f32::consts::PI;
    for x in [-1.0f32, 0.5, 0.9] {
        assert!(value_at(&b.scene, &r, 0, Vec3::new(x, 0.0, 0.0)).x < 1e-6, "x={x} is in shadow");
    }
    for x in [1.1f32, 1.5] {
        let v = value_at(&b.scene, &r, 0, Vec3::new(x, 0.0, 0.0)).x;
        assert!((v - lit).abs() < 1e-3 * lit, "x={x} is lit: {v} vs {lit}");
    }
}

#[test]
fn sealed_box_in_sunlight_has_no_light_inside() {
    let mut b = Builder::new();
    let m = b.material(mat(0.8, Vec3::ZERO));
    // A thin closed box (walls are single quads): inside faces point inwards; an outer shell
    // faces out, 1 mm away, like a real wall with thickness.
    b.boxed(Vec3::splat(-0.5), Vec3::splat(0.5), m, true);
    b.boxed(Vec3::splat(-0.501), Vec3::splat(0.501), m, false);
    b.scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.01 },
        color: Vec3::ONE,
        intensity: 10.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::new(0.3, -1.0, 0.2).normalize(),
        node: 0,
    });
    let opts = BakeOptions {
        samples: Some(32),
        density: Density::TexelsPerUnit(24.0),
        sky: Some(Vec3::ONE),
        bounces: Some(3),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    let mut inside_max = 0.0f32;
    for inst in 0..6 {
        let iu = &r.layout.instances[inst];
        let page = &r.pages[iu.page];
        for t in iu.indices.chunks_exact(3) {
            let c = (iu.uv_texels[t[0] as usize]
                + iu.uv_texels[t[1] as usize]
                + iu.uv_texels[t[2] as usize])
                / 3.0;
            inside_max = inside_max
                .max(page.value[(c.y as u32 * page.width + c.x as u32) as usize].max_element());
        }
    }
    // Check every covered texel of the inner instances.
    for inst in 0..6 {
        let iu = &r.layout.instances[inst];
        let page = &r.pages[iu.page];
        for t in iu.indices.chunks_exact(3) {
            let uv: Vec<Vec2> = t.iter().map(|&k| iu.uv_texels[k as usize]).collect();
            lightbake_geometry::metrics::touched_texels(
                &[uv[0], uv[1], uv[2]],
                page.width,
                page.height,
                |x, y| {
                    let i = (y * page.width + x) as usize;
                    if page.covered[i] {
                        inside_max = inside_max.max(page.value[i].max_element());
                    }
                },
            );
        }
    }
    assert_eq!(inside_max, 0.0, "light leaked into the sealed box");
}

fn furnace(rho: f32, solver: Solver) -> (f32, f32, f32) {
    let mut b = Builder::new();
    let le = 0.5;
    let m = b.material(mat(rho, Vec3::splat(le)));
    b.boxed(Vec3::splat(-1.0), Vec3::splat(1.0), m, true);
    let opts = BakeOptions {
        samples: Some(if solver == Solver::Path { 128 } else { 64 }),
        density: Density::TexelsPerUnit(4.0),
        solver,
        tolerance: 1e-4,
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    let want = le / (1.0 - rho);
    let (mut sum, mut sq, mut n, mut worst) = (0.0f64, 0.0f64, 0, 0.0f32);
    for p in &r.pages {
        for i in 0..p.value.len() {
            if p.covered[i] {
                let e = (p.value[i].x - want) / want;
                sum += p.value[i].x as f64;
                sq += (e * e) as f64;
                n += 1;
                worst = worst.max(e.abs());
            }
        }
    }
    (((sum / n as f64) as f32 - want).abs() / want, (sq / n as f64).sqrt() as f32, worst)
}

#[test]
fn white_furnace_both_solvers() {
    // A closed box of albedo rho emitting Le everywhere: L = Le / (1 - rho) on every texel.
    for rho in [0.5f32, 0.8, 0.95] {
        for solver in [Solver::Path, Solver::Radiosity] {
            let (mean_err, rms, worst) = furnace(rho, solver);
            eprintln!("furnace {solver:?} rho={rho}: mean error {mean_err:.4}, rms {rms:.4}, worst {worst:.4}");
            // Mean within 2%, RMS texel error within 10%, no texel off by more than 50%.
            assert!(mean_err < 0.02, "{solver:?} rho={rho}: mean error {mean_err}");
            assert!(rms < 0.10, "{solver:?} rho={rho}: rms texel error {rms}");
            assert!(worst < 0.5, "{solver:?} rho={rho}: worst texel error {worst}");
        }
    }
}

#[test]
fn same_seed_gives_identical_light_maps_for_one_and_two_threads() {
    let (mut b, _) = box_on_floor(0.7);
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 4.0,
        range: None,
        position: Vec3::new(0.5, 1.5, 0.2),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let opts = BakeOptions {
        samples: Some(8),
        density: Density::TexelsPerUnit(12.0),
        sky: Some(Vec3::splat(0.3)),
        bounces: Some(2),
        ..Default::default()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&b.scene, &opts));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| run(&b.scene, &opts));
    for (a, c) in one.pages.iter().zip(&two.pages) {
        let bits = |v: &Vec<Vec3>| {
            v.iter().flat_map(|x| x.to_array().map(f32::to_bits)).collect::<Vec<_>>()
        };
        assert_eq!(bits(&a.value), bits(&c.value));
    }
}

#[test]
fn sky_map_upper_hemisphere_gives_pi_l_and_a_bright_side_lights_the_wall_facing_it() {
    use lightbake_solver::trace::sky::EnvMap;
    use std::sync::Arc;
    // Upper half radiance 1.5, lower half 0: an up-facing open plane sees E = pi * 1.5.
    let (w, h) = (64u32, 32u32);
    let texels: Vec<Vec3> =
        (0..w * h).map(|i| if i / w < h / 2 { Vec3::splat(1.5) } else { Vec3::ZERO }).collect();
    let map = Arc::new(EnvMap { width: w, height: h, texels });
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    let opts = BakeOptions {
        samples: Some(256),
        density: Density::TexelsPerUnit(8.0),
        sky_map: Some(map),
        bounces: Some(0),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    assert!(r.plan.sky_map && r.plan.sky_visible);
    let p = &r.pages[0];
    let (mut s, mut n) = (0.0, 0);
    for i in 0..p.value.len() {
        if p.covered[i] {
            s += p.value[i].x;
            n += 1;
        }
    }
    let mean = s / n as f32;
    assert!((mean - 1.5).abs() < 0.02 * 1.5, "mean {mean}");
    // A map that is bright only where d.x > 0 (u in (0.5, 1)): a plane facing +X gets light, one
    // facing -X almost none.
    let texels: Vec<Vec3> = (0..w * h)
        .map(|i| if i % w >= w / 2 + 2 && i % w < w - 2 { Vec3::ONE } else { Vec3::ZERO })
        .collect();
    let map = Arc::new(EnvMap { width: w, height: h, texels });
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    let q = |x: f32, facing_plus: bool| {
        let c = [
            Vec3::new(x, -0.5, -0.5),
            Vec3::new(x, 0.5, -0.5),
            Vec3::new(x, 0.5, 0.5),
            Vec3::new(x, -0.5, 0.5),
        ];
        let n = (c[1] - c[0]).cross(c[2] - c[0]);
        if (n.x > 0.0) == facing_plus {
            c
        } else {
            [c[0], c[3], c[2], c[1]]
        }
    };
    b.add(quad_mesh("plus", q(2.0, true), m), Mat4::IDENTITY);
    b.add(quad_mesh("minus", q(-2.0, false), m), Mat4::IDENTITY);
    let opts = BakeOptions {
        samples: Some(64),
        density: Density::TexelsPerUnit(8.0),
        sky_map: Some(map),
        bounces: Some(0),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    let plus = value_at(&b.scene, &r, 0, Vec3::new(2.0, 0.0, 0.0)).x;
    let minus = value_at(&b.scene, &r, 1, Vec3::new(-2.0, 0.0, 0.0)).x;
    assert!(plus > 0.3 && minus < 0.05 * plus, "plus {plus}, minus {minus}");
}

/// The light map's miss at its own sample points (`PageResult::detail`, the resolution bias
/// the sweep predicts) is large where texels straddle the sun's shadow edge, and zero in the
/// uniform light and shadow away from it. A point sees irradiance/pi `L` or 0 and the filtered
/// light map lies between, so no miss exceeds `L^2`.
#[test]
fn detail_measures_a_shadow_edge_inside_texels_and_nothing_in_uniform_light() {
    let (b, dir) = shadow_edge_scene();
    let opts = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(8.0),
        bounces: Some(0),
        ..Default::default()
    };
    let r = run(&b.scene, &opts);
    let lit = 3.0 * dir.dot(Vec3::NEG_Y) / std::f32::consts::PI;
    let lum = lit; // grey light
    let (mut edge_max, mut uniform_max) = (0.0f32, 0.0f32);
    // The floor's page (the occluder, facing the sun, is uniformly lit too).
    let page = &r.pages[r.layout.instances[0].page];
    let (w, h) = (page.width as i64, page.height as i64);
    for (i, d) in page.detail.iter().enumerate() {
        if !page.covered[i] {
            continue;
        }
        let (x, y) = (i as i64 % w, i as i64 / w);
        let v = page.value[i].x;
        // Uniform: every covered texel within two of it has the same value.
        let mut uniform = true;
        for yy in (y - 2).max(0)..(y + 3).min(h) {
            for xx in (x - 2).max(0)..(x + 3).min(w) {
                let j = (yy * w + xx) as usize;
                if page.covered[j] && (page.value[j].x - v).abs() > 1e-3 * lit {
                    uniform = false;
                }
            }
        }
        if v > 0.05 * lit && v < 0.95 * lit {
            edge_max = edge_max.max(*d);
        } else if uniform {
            uniform_max = uniform_max.max(*d);
        }
    }
    assert!(uniform_max < 1e-6 * lum * lum, "uniform texels: detail {uniform_max}");
    assert!(
        edge_max > lum * lum / 20.0 && edge_max <= lum * lum * 1.01,
        "edge texels: detail {edge_max}, L^2 = {}",
        lum * lum
    );
}

#[test]
fn two_samples_per_texel_read_the_texels_centre_not_its_top_row() {
    // Samples cycle over a texel's 2x2 strata, so a count under four reads only the first
    // points: in row order, 2 samples were the texel's top row, a quarter texel off its centre,
    // and the light map was shifted by the gradient times that. With diagonal pairs first the
    // pair's centroid is the centre: a linear field reads exactly as the four points do.
    // A point light only, over a black floor: no hemisphere rays, so every point's value is
    // exact (a shadow ray from a fixed point), and the 4-sample bake is the mean of all four
    // points, the brute-force answer.
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-3.0, 3.0, -3.0, 3.0, 0.0, m, true);
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 10.0,
        range: None,
        position: Vec3::new(0.0, 1.5, 0.0),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let base = BakeOptions {
        density: Density::TexelsPerUnit(16.0),
        bounces: Some(0),
        denoise: DenoiseMode::Off,
        ..Default::default()
    };
    let four = run(&b.scene, &BakeOptions { samples: Some(4), ..base.clone() });
    let two = run(&b.scene, &BakeOptions { samples: Some(2), ..base.clone() });
    let (p4, p2) = (&four.pages[0], &two.pages[0]);
    assert_eq!((p4.width, p4.height), (p2.width, p2.height));
    let (mut sum, mut n, mut worst) = (0.0f64, 0usize, 0.0f64);
    for i in 0..p4.value.len() {
        if p4.valid(i) && p4.value[i].x > 0.0 {
            let e = ((p2.value[i].x - p4.value[i].x) / p4.value[i].x).abs() as f64;
            sum += e;
            worst = worst.max(e);
            n += 1;
        }
    }
    let mean = sum / n as f64;
    eprintln!("2 against 4 samples per texel over {n} texels: mean relative difference {mean:.6}, largest {worst:.6}");
    // The field's relative gradient here is at most about 1/m (at 1.5 m from the light's
    // foot), so a quarter texel (1/64 m) off the centre is up to 1.6%: measured in row order
    // a mean of 0.0082 (largest 0.0156); diagonal pairs leave the curvature over a quarter
    // texel and the chart's border texels with three points, measured 0.00023 (largest 0.011).
    assert!(
        mean < 0.001,
        "2 samples per texel read {mean} off the 4 points' mean (largest {worst})"
    );
}

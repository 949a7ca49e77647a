//! How the resolution error falls with the density, as the sub-texel probe measures it within
//! one bake (`ProbeStats::resolution_exponent`), against closed forms and against a second
//! bake at the density the advice names.

use glam::Vec3;
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{BakeOptions, DenoiseMode};
use lightbake_solver::integrator::ProbeStats;

mod common;
use common::*;

/// Black slats 0.19 m wide at a 0.37 m pitch, 0.5 m over a black floor over [-1, 1]^2, turned
/// 20 degrees about +Y against the floor's edges, under a sun straight down: the floor's light
/// is sharp stripes whose edges cross the floor's texels (the floor's chart is square to its
/// edges) at every offset along their length, so the probed edge texels sample the offset
/// uniformly, as the closed form below assumes.
fn stripes() -> Scene {
    let mut b = Builder::new();
    let black = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, black, true);
    let turn = glam::Mat4::from_rotation_y(20f32.to_radians());
    for k in 0..5 {
        let (x0, x1) = (-0.8 + 0.37 * k as f32, -0.8 + 0.37 * k as f32 + 0.19);
        // Facing down (counter-clockwise seen from below).
        let c = [
            Vec3::new(x0, 0.5, -0.8),
            Vec3::new(x1, 0.5, -0.8),
            Vec3::new(x1, 0.5, 0.8),
            Vec3::new(x0, 0.5, 0.8),
        ];
        b.add(quad_mesh("slat", c, black), turn);
    }
    b.scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 3.0,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::new(0.0001, -1.0, 0.0).normalize(),
        node: 0,
    });
    b.scene
}

fn opts(texels_per_unit: f32) -> BakeOptions {
    BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(texels_per_unit),
        bounces: Some(0),
        denoise: DenoiseMode::Off,
        adapt_density: false,
        ..Default::default()
    }
}

fn pooled(r: &lightbake_solver::bake::BakeResult) -> ProbeStats {
    ProbeStats::pooled(r.pages.iter().filter_map(|p| p.probe.as_ref()))
}

#[test]
fn a_sharp_shadow_edge_measures_an_exponent_of_one_half() {
    // Closed form: a straight step through a cell of side h misses by f(1 - f) E^2 in mean
    // square (f the lit fraction), and only the cells it crosses miss: per area the mean
    // square falls as h, the RMS as h^(1/2). On the probe's 8 points a side, a step at a
    // uniform offset gives E[f(1-f)] = 0.164 over a texel and 0.078 over its halves (4
    // points each), so the exponent read from the probe's levels 0 and 1 is
    // log2(0.164/0.078)/2 = 0.54; with a dozen edge texels probed, +-0.15.
    let r = run(&stripes(), &opts(10.0));
    let p = pooled(&r);
    let x = r.resolution_exponent();
    let e = x.exponent;
    eprintln!("stripes: {x:?}; probe {p:?}");
    assert!(x.measured, "the probe measured the edges' detail: {p:?}");
    assert!((0.39..=0.69).contains(&e), "exponent {e} at a sharp edge, closed form 0.54");
    // And within 2 of the probe's own standard errors of the closed form (the estimate reports
    // it from the spread of the probed texels' misses).
    let se = x.standard_error.expect("a measured exponent has a standard error");
    assert!(se < 0.15, "standard error {se}: too few edge texels probed to test the exponent");
    assert!((e - 0.54).abs() <= 2.0 * se, "exponent {e} +- {se}, closed form 0.54");
}

#[test]
fn a_smooth_gradient_measures_an_exponent_of_one() {
    // A point light 1 m over a 4 m square floor: smooth light, no edge. Read cell by cell (each
    // cell its points' mean), a linear ramp misses by g^2 (n^2 - 1) / 12 (h / n)^2 over n
    // points a side: 63/768 on a texel's 8, 15/768 on its halves' 4, so log2(4.2)/2 = 1.03.
    // Curvature adds terms that fall faster; +-0.2.
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-2.0, 2.0, -2.0, 2.0, 0.0, m, true);
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 5.0,
        range: None,
        position: Vec3::new(0.3, 1.0, 0.2),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let r = run(&b.scene, &opts(4.0));
    let x = r.resolution_exponent();
    let e = x.exponent;
    eprintln!("gradient: {x:?}; probe {:?}", pooled(&r));
    assert!(x.measured);
    assert!((0.83..=1.23).contains(&e), "exponent {e} for a smooth gradient, closed form 1.03");
    assert!((e - 1.03).abs() < 0.01, "README: 1.03, now {e}");
}

#[test]
fn noise_alone_measures_no_exponent() {
    // An open floor under a sky whose radiance is 0.5 over one half of the directions and 1.5
    // over the other: every point's samples are noisy, the truth is uniform. The probe's
    // misses are noise, which it subtracts: it must not report detail it did not see.
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    let sky = std::sync::Arc::new(lightbake_solver::trace::sky::EnvMap {
        width: 2,
        height: 1,
        texels: vec![Vec3::splat(0.5), Vec3::splat(1.5)],
    });
    let r = run(&b.scene, &BakeOptions { sky_map: Some(sky), ..opts(8.0) });
    let p = pooled(&r);
    eprintln!("noise only: {:?}; probe {p:?}", r.resolution_exponent());
    assert!(p.texels >= 64, "the probe ran: {p:?}");
    let x = r.resolution_exponent();
    assert!(
        !x.measured && x.exponent == lightbake_solver::estimate::predict::ASSUMED_EXPONENT,
        "{x:?}"
    );
}

#[test]
fn the_advised_density_brings_the_resolution_part_to_the_noise_part() {
    // The stripes under a noisy sky as well (slats facing down shade the floor from it too),
    // baked raw at 10 texels/m: the edges dominate. The advice, from the measured exponent,
    // names a density; a second bake there must show a resolution part within [0.67, 1.5] of
    // its noise part. The bound: the exponent's standard error (about 0.07 here) moves the
    // advised density by about a quarter and the resolution part there by about 15%, the
    // probe's estimate of it at the new density by about as much again, and the noise part
    // moves too (it falls where denser texels hold less of the sky's variation). The linear
    // advice lands at about 1.8 here.
    let sky = std::sync::Arc::new(lightbake_solver::trace::sky::EnvMap {
        width: 2,
        height: 1,
        texels: vec![Vec3::splat(0.1), Vec3::splat(0.3)],
    });
    let base = BakeOptions { sky_map: Some(sky), ..opts(10.0) };
    let s = stripes();
    let r = run(&s, &base);
    let e = r.predicted_error().1;
    let x = r.resolution_exponent();
    let (exponent, measured) = (x.exponent, x.measured);
    let want = e.density_advice(r.layout.texels_per_unit, exponent).expect("resolution dominates");
    let linear = e.density_advice(r.layout.texels_per_unit, 1.0).unwrap();
    let r2 = run(&s, &BakeOptions { density: Density::TexelsPerUnit(want), ..base.clone() });
    let e2 = r2.predicted_error().1;
    let r3 = run(&s, &BakeOptions { density: Density::TexelsPerUnit(linear), ..base.clone() });
    let e3 = r3.predicted_error().1;
    eprintln!("at 10/m: {e:?}, exponent {exponent:.3} ({measured}); advised {want:.1}/m: {e2:?}; linear advice {linear:.1}/m: {e3:?}");
    assert!(measured && e.resolution > 2.0 * e.noise, "the case the advice is for: {e:?}");
    let ratio = e2.resolution / e2.noise;
    assert!(
        (0.67..=1.5).contains(&ratio),
        "at the advised {want} texels/m the resolution part is {ratio} x the noise part"
    );
    // The README's figures: 72.6 texels/m, resolution 3.7% against noise 3.9% there, and the
    // linear advice's 27.2 texels/m leaving 8.8% against 4.5% (73.0/m, 3.7%, 3.8%, 27.3/m,
    // 7.8%, 4.4% when the detail took 4/9 of the texel's own variance for a point's read-back
    // noise, not that of the texels it blends; 75.7/m, 3.6%, 3.8%, 27.8/m, 7.9%, 4.3% before
    // the strata's diagonal order changed which random draws each point gets).
    assert!(
        (want - 72.6).abs() < 1.0
            && (e2.resolution - 0.037).abs() < 0.002
            && (e2.noise - 0.0385).abs() < 0.002,
        "README: 72.6/m, 3.7% vs 3.9%; now {want} {e2:?}"
    );
    assert!(
        (linear - 27.2).abs() < 0.5
            && (e3.resolution - 0.088).abs() < 0.003
            && (e3.noise - 0.045).abs() < 0.002,
        "README: 27.2/m, 8.8% vs 4.5%; now {linear} {e3:?}"
    );
}

#[test]
fn points_inside_a_box_through_the_floor_are_not_a_miss() {
    // A closed box pushed up through a floor, its top 1 mm above it, under a constant sky:
    // every visible point sees the sky whole (but for the 1 mm step), so the light is L
    // everywhere, noise-free, and a light map of any density reads it exactly: there is no
    // detail. The floor inside the box sees the box's back faces; no camera sees it, and the
    // bake's 2x2 strata leave such points out. The probe's 8 x 8 points there read black
    // against the lit texel; counted, they were a miss of the light map (measured: the probe's
    // RMS miss 0.107 of the mean brightness with them, 0 without; the bake's resolution part
    // 0.074 with them, 0.0019 without).
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    b.boxed(Vec3::new(-0.37, -0.5, -0.41), Vec3::new(0.29, 0.001, 0.33), m, false);
    let o = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(32.0),
        bounces: Some(0),
        sky: Some(Vec3::ONE),
        denoise: DenoiseMode::Off,
        adapt_density: false,
        ..Default::default()
    };
    let r = run(&b.scene, &o);
    let p = r.pages[0].probe.expect("the probe ran");
    eprintln!(
        "box through the floor: probe {:.4}, strata {:.4} ({} texels); resolution part {:.5}",
        p.probe_rel,
        p.strata_rel,
        p.texels,
        r.predicted_error().1.resolution
    );
    assert!(p.texels >= 64, "{p:?}");
    // Bounded by the 1 mm step's sub-texel shadow: a few rays in a thousand.
    assert!(p.probe_rel < 0.01, "the probe saw a miss of {} of the brightness: {p:?}", p.probe_rel);
    assert!(
        r.predicted_error().1.resolution < 0.005,
        "resolution part {}",
        r.predicted_error().1.resolution
    );
}

#[test]
fn few_samples_per_texel_put_the_probes_detail_where_the_light_map_misses() {
    // At 4 samples per texel each of a texel's 2x2 points has one sample, so the strata cannot
    // tell detail from noise and the probe sets the detail alone; at 64 they measure it.
    let at = |scene: &Scene, spp: u32| {
        let o = BakeOptions { samples: Some(spp), sky: Some(Vec3::splat(0.3)), ..opts(10.0) };
        run(scene, &o).predicted_error().1.resolution
    };
    // The probe's mean square was spread over every texel in proportion to its brightness:
    // right for the stripes, which cross the whole floor (4 spp 0.1497 against 0.1527 at 64),
    // but one shadow edge across a 4 m floor became a uniform relative error, 0.0342 against
    // 0.0058 (5.9x; a mean of square roots is largest for a uniform spread). Spread where the
    // light map misses the sun's noise-free part at the points: 0.1478 and 0.0062 (1.07x).
    // The probe's 8 x 8 points are random, so 1.5x either way.
    let (edge, _) = shadow_edge_scene();
    for (name, scene) in [("stripes", stripes()), ("one edge", edge.scene)] {
        let (few, many) = (at(&scene, 4), at(&scene, 64));
        eprintln!("{name}: resolution part: 4 spp {few:.4}, 64 spp {many:.4}");
        assert!(few < 1.5 * many && few > many / 1.5, "{name}: 4 spp {few}, 64 spp {many}");
    }
}

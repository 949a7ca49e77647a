//! Adaptive sampling under `--target-error`: it meets its target against a converged bake,
//! spends fewer samples than the uniform count that predicts the same error, and stays
//! deterministic across thread counts.

use glam::Vec3;
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{BakeOptions, BakeResult, DenoiseMode};

mod common;
use common::*;

/// A floor with a box on it under a point light and a sky: sunlit, penumbra-free shadowed and
/// sky-only texels, whose noise differs by an order of magnitude.
fn scene() -> Scene {
    floor_box_point_light()
}

/// The raw estimator (no denoiser), whose noise the adaptive allocation models.
fn opts(samples: u32, target: Option<f32>) -> BakeOptions {
    opts_with(samples, target, DenoiseMode::Off)
}

/// The density is held (`adapt_density: false`) so that texels can be compared one to one.
fn opts_with(samples: u32, target: Option<f32>, denoise: DenoiseMode) -> BakeOptions {
    BakeOptions {
        samples: Some(samples),
        target_error: target,
        density: Density::TexelsPerUnit(10.0),
        sky: Some(Vec3::splat(0.4)),
        bounces: Some(2),
        adapt_density: false,
        denoise,
        ..Default::default()
    }
}

/// Relative L1 of `a` against `r` over covered, valid texels (luminance), as
/// `page_noise` predicts it.
fn rel_l1(a: &BakeResult, r: &BakeResult) -> f64 {
    let lum = |v: Vec3| lightbake_solver::lightmap::page::luminance(v) as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for (pa, pr) in a.pages.iter().zip(&r.pages) {
        for i in 0..pa.value.len() {
            if pa.covered[i] && !pa.invalid[i] {
                num += (lum(pa.value[i]) - lum(pr.value[i])).abs();
                den += lum(pr.value[i]);
            }
        }
    }
    num / den
}

/// Mean samples per valid texel.
fn mean_samples(r: &BakeResult) -> f64 {
    let (mut n, mut k) = (0u64, 0u64);
    for p in &r.pages {
        for i in 0..p.value.len() {
            if p.valid(i) {
                n += p.samples[i] as u64;
                k += 1;
            }
        }
    }
    n as f64 / k as f64
}

#[test]
fn target_error_is_met_with_fewer_samples_than_a_uniform_count() {
    let s = scene();
    let target = 0.006f32;
    let reference = run(&s, &opts(4096, None));
    let adaptive = run(&s, &opts(2048, Some(target)));
    let predicted = adaptive.page_noise().into_iter().fold(0.0f64, f64::max);
    let measured = rel_l1(&adaptive, &reference);
    let ref_noise = reference.page_noise().into_iter().fold(0.0f64, f64::max);
    eprintln!("target {target}: predicted {predicted:.4}, measured {measured:.4} (reference's own {ref_noise:.4})");
    assert!(predicted <= target as f64 * 1.1, "predicted {predicted} over the target {target}");
    // The measurement includes the reference's own noise; both are Gaussian-like and
    // independent, so they add in quadrature.
    let expected = (predicted * predicted + ref_noise * ref_noise).sqrt();
    assert!(
        measured < 1.3 * expected && measured > 0.6 * expected,
        "measured {measured}, predicted {predicted} (+ reference {ref_noise})"
    );

    // The uniform count with the same predicted error, from the pilot-sized uniform bake
    // (error falls as 1/sqrt(n)).
    let pilot = run(&s, &opts(16, None));
    let e16 = pilot.page_noise().into_iter().fold(0.0f64, f64::max);
    let uniform = 16.0 * (e16 / predicted).powi(2);
    let mean = mean_samples(&adaptive);
    eprintln!(
        "adaptive: {mean:.1} samples per texel; uniform for the same predicted error: {uniform:.1}"
    );
    assert!(mean < uniform, "adaptive {mean} samples per texel, uniform {uniform}");
}

#[test]
fn a_denoised_target_is_met_with_fewer_samples_and_its_prediction_holds() {
    // Under the denoiser the target is the denoised page's residual error, which the
    // half-buffers measure: it must hold against a converged bake (within 2x, the issue's
    // bar: the estimate sees the residual noise, not a bias both halves share) and cost fewer
    // samples than the raw target.
    let s = scene();
    let target = 0.006f32;
    let reference = run(&s, &opts(4096, None));
    let raw = run(&s, &opts(2048, Some(target)));
    let den = run(&s, &opts_with(2048, Some(target), DenoiseMode::On));
    let predicted = den.page_noise().into_iter().fold(0.0f64, f64::max);
    let measured = rel_l1(&den, &reference);
    let ref_noise = reference.page_noise().into_iter().fold(0.0f64, f64::max);
    let spent = mean_samples;
    eprintln!("denoised target {target}: predicted {predicted:.4}, measured {measured:.4} (reference's own {ref_noise:.4}); samples per texel {:.1} denoised, {:.1} raw", spent(&den), spent(&raw));
    assert!(predicted <= target as f64 * 1.1, "predicted {predicted} over the target {target}");
    let expected = (predicted * predicted + ref_noise * ref_noise).sqrt();
    assert!(
        measured < 2.0 * expected && measured > 0.5 * expected,
        "measured {measured}, predicted {predicted} (+ reference {ref_noise})"
    );
    assert!(
        spent(&den) < 0.5 * spent(&raw),
        "denoised {} samples per texel, raw {}",
        spent(&den),
        spent(&raw)
    );
}

#[test]
fn adaptive_light_maps_are_identical_for_one_and_two_threads() {
    let s = scene();
    let o = opts(512, Some(0.05));
    let one =
        rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| run(&s, &o));
    let two =
        rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| run(&s, &o));
    for (a, c) in one.pages.iter().zip(&two.pages) {
        let bits = |v: &Vec<Vec3>| {
            v.iter().flat_map(|x| x.to_array().map(f32::to_bits)).collect::<Vec<_>>()
        };
        assert_eq!(bits(&a.value), bits(&c.value));
        assert_eq!(a.samples, c.samples);
    }
}

/// A sun's shadow edge at 4 texels per metre is under-resolved: the light map misses the
/// lighting at its own sample points by more than the target, so a target error raises the
/// density until the resolution error falls (as the probe measures it falling with the texel
/// size: about as its square root at an edge).
#[test]
fn a_target_error_raises_the_density_where_a_shadow_edge_is_under_resolved() {
    let (b, _) = shadow_edge_scene();
    let base = BakeOptions {
        samples: Some(64),
        density: Density::TexelsPerUnit(4.0),
        bounces: Some(0),
        ..Default::default()
    };
    let coarse = run(&b.scene, &base);
    let res0 = coarse.resolution_error();
    let r = run(&b.scene, &BakeOptions { target_error: Some(0.01), ..base.clone() });
    eprintln!(
        "resolution error {res0:.4} at 4 texels/m; {:.4} at {:.2} texels/m; {:?}",
        r.resolution_error(),
        r.layout.texels_per_unit,
        r.warnings
    );
    assert!(
        res0 > 0.0125,
        "the edge is under-resolved at 4 texels/m: {res0} (over 1.25x the target)"
    );
    assert!(r.layout.texels_per_unit > 4.0 * 1.25, "density raised: {}", r.layout.texels_per_unit);
    assert!(
        r.resolution_error() < 0.7 * res0,
        "resolution error {} after, {res0} before",
        r.resolution_error()
    );
    assert!(r.warnings.iter().any(|w| w.contains("texel density raised")));
    // Without a target the density is the one asked for.
    assert_eq!(coarse.layout.texels_per_unit, 4.0);
}

/// A slatted grille 0.5 m above a floor, slats 1 cm wide at a 2 cm pitch, under a sun straight
/// down: the floor's light is a stripe pattern of period 2 cm. Baked at 5 texels per metre
/// (texels 10x the pitch) the light map shows the stripes' mean only.
fn grille() -> Scene {
    slatted_grille(0.0, 80, 0.02, 0.01, true, 3.0)
}

#[test]
fn the_predicted_resolution_error_sees_detail_below_the_texel() {
    // Against the same floor baked at 16x the density (80 texels/m: 4 texels per stripe
    // period), read at the fine bake's texel centres: the coarse light map's relative L1 there
    // is the resolution error a render of it would show. The strata see only 2x2 points of
    // each coarse texel (they alias the 2 cm stripes); the 8x8 probe sees the pattern. Within
    // 2x of the measured error, or the test fails.
    let s = grille();
    let coarse_opts = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(5.0),
        bounces: Some(0),
        denoise: DenoiseMode::Off,
        ..Default::default()
    };
    let coarse = run(&s, &coarse_opts);
    let fine = run(
        &s,
        &BakeOptions {
            density: Density::TexelsPerUnit(80.0),
            samples: Some(4),
            ..coarse_opts.clone()
        },
    );
    // The floor (instance 0), over the middle of the grille's shadow.
    let lum = |v: Vec3| lightbake_solver::lightmap::page::luminance(v) as f64;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    let mut k = 0;
    for ix in 0..100 {
        for iz in 0..10 {
            let p =
                Vec3::new(-0.5 + 0.01 * ix as f32 + 0.0031, 0.0, -0.5 + 0.1 * iz as f32 + 0.0013);
            let c = value_bilinear(&s, &coarse, 0, p);
            let f = value_at(&s, &fine, 0, p);
            num += (lum(c) - lum(f)).abs();
            den += lum(f);
            k += 1;
        }
    }
    let measured = num / den;
    // The prediction over the floor's texels (instance 0's footprint on its page).
    let iu = &coarse.layout.instances[0];
    let pg = &coarse.pages[iu.page];
    let (lo, hi) = iu
        .uv_texels
        .iter()
        .fold((glam::Vec2::splat(f32::INFINITY), glam::Vec2::ZERO), |(l, h), v| {
            (l.min(*v), h.max(*v))
        });
    let (mut sd, mut sm) = (0.0f64, 0.0f64);
    for y in lo.y as u32..hi.y.ceil() as u32 {
        for x in lo.x as u32..hi.x.ceil() as u32 {
            let i = (y * pg.width + x) as usize;
            if pg.valid(i) {
                sd += (pg.detail[i].max(0.0) as f64).sqrt();
                sm += lum(pg.value[i]);
            }
        }
    }
    let floor_pred = (2.0 / std::f64::consts::PI).sqrt() * sd / sm;
    let e = coarse.predicted_error().1;
    let probe = coarse.pages.iter().filter_map(|p| p.probe).next().unwrap();
    eprintln!("grille: measured resolution error {measured:.4} over {k} floor points; predicted on the floor {floor_pred:.4}; whole bake {:.4} (noise {:.4}, total {:.4}); probe {probe:?}", e.resolution, e.noise, e.total);
    assert!(probe.texels > 0, "the probe ran");
    assert!(
        floor_pred > measured / 2.0 && floor_pred < measured * 2.0,
        "predicted resolution error {floor_pred} on the floor against measured {measured}"
    );
}

//! The denoiser and seam stitching against closed forms: a noisy sky over an open plane, a sun
//! shadow edge, a box lit from inside only, thread-count determinism, the residual error the
//! half-buffers predict against a converged bake, and seams that close.

use glam::{Mat4, Vec3};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{BakeOptions, BakeResult, DenoiseMode};
use lightbake_solver::lightmap::directional::{reconstruct, Directional};
use lightbake_solver::lightmap::page::luminance;
use lightbake_solver::trace::sky::EnvMap;
use std::sync::Arc;

mod common;
use common::*;

/// A sky whose radiance runs linearly from `lo` to `hi` and back around the horizon (two
/// columns, bilinear), the same at every elevation: over an open horizontal plane each cosine
/// sample sees a radiance uniform on [lo, hi], and E / pi is exactly the mean, (lo + hi) / 2.
fn striped_sky(lo: f32, hi: f32) -> Arc<EnvMap> {
    Arc::new(EnvMap { width: 2, height: 1, texels: vec![Vec3::splat(lo), Vec3::splat(hi)] })
}

/// Over a page's valid texels: (mean relative |error| against `want`, the largest).
fn errors_against(r: &BakeResult, want: f32) -> (f32, f32) {
    let p = &r.pages[0];
    let (mut sum, mut max, mut n) = (0.0f32, 0.0f32, 0);
    for i in 0..p.value.len() {
        if p.valid(i) {
            let e = (luminance(p.value[i]) - want).abs() / want;
            sum += e;
            max = max.max(e);
            n += 1;
        }
    }
    (sum / n as f32, max)
}

/// Mean relative |error| against `want` over the valid texels of page 0 with an invalid
/// (or off-page) 4-neighbour: a chart's outermost ring.
fn border_ring_error(r: &BakeResult, want: f32) -> f32 {
    let p = &r.pages[0];
    let (w, h) = (p.width as i64, p.height as i64);
    let valid =
        |x: i64, y: i64| x >= 0 && y >= 0 && x < w && y < h && p.valid((y * w + x) as usize);
    let (mut sum, mut n) = (0.0f32, 0);
    for y in 0..h {
        for x in 0..w {
            if valid(x, y)
                && !(valid(x - 1, y) && valid(x + 1, y) && valid(x, y - 1) && valid(x, y + 1))
            {
                sum += (luminance(p.value[(y * w + x) as usize]) - want).abs() / want;
                n += 1;
            }
        }
    }
    sum / n.max(1) as f32
}

#[test]
fn noisy_sky_over_an_open_plane_denoises_to_the_closed_form() {
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-4.0, 4.0, -4.0, 4.0, 0.0, m, true);
    // Each sample is uniform on [0.5, 1.5]: a relative standard deviation of 0.29, so 4 samples
    // per texel leave 14% per texel.
    let base = BakeOptions {
        samples: Some(4),
        density: Density::TexelsPerUnit(16.0),
        sky_map: Some(striped_sky(0.5, 1.5)),
        bounces: Some(0),
        ..Default::default()
    };
    let raw = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let den = run(&b.scene, &base);
    let (raw_mean, raw_max) = errors_against(&raw, 1.0);
    let (mean, max) = errors_against(&den, 1.0);
    let predicted = den.page_noise()[0] as f32;
    eprintln!("raw: mean {raw_mean:.4} max {raw_max:.4}; denoised: mean {mean:.4} max {max:.4}, predicted {predicted:.4}");
    assert!(raw_mean > 0.10, "the input must be noisy: {raw_mean}");
    // At 4 samples a texel each half-buffer has 2, so the luminance stop sees a noise estimate
    // of few degrees of freedom and stays cautious: measured, the mean error falls about 31x
    // (11.8% to 0.38% with the quadratic fit, mirrored border taps and the samples' spread as
    // a floor on the noise, 0.42% without the floor; 0.60% with the border taps dropped, 0.37%
    // with the plane, which on a flat field averages with less variance),
    // not the 60x a blind 125-texel B-spline would give here.
    assert!(mean < 0.01, "mean error after denoising {mean}");
    // The chart's outermost ring (512 texels), where the taps that left the plane are
    // mirrored back onto it: measured 1.16% (1.35% without the noise floor; 2.37% with them dropped, when a quadratic
    // through three positions across the border interpolated them). The ring's mean is a
    // fixed function of the seeded samples; 1.8% sits between the two.
    let border = border_ring_error(&den, 1.0);
    eprintln!("border ring: mean error {border:.4}");
    assert!(border < 0.018, "border ring's mean error {border}");
    // The residual the half-buffers predict describes the denoised map (the bar: 2x).
    assert!(
        predicted < 2.0 * mean && predicted > 0.5 * mean,
        "predicted {predicted}, measured {mean}"
    );
    // No texel locked on its own noise: measured 7.1% worst (26.2% when a texel whose halves
    // happened to agree took its half-difference, one degree of freedom, for its noise and
    // refused its neighbours; the spread of its samples now bounds that from below). 10%: the
    // raw map's typical texel is 11.8% off.
    assert!(max < 0.10, "largest texel error {max} (raw {raw_max})");
    // At 64 samples per texel (raw 2.9% a texel), the same lockout left a texel 12% off raw at
    // 6.6% (worst 7.4%); measured now 2.2% worst, two texels over 1%.
    let more = BakeOptions { samples: Some(64), ..base.clone() };
    let (mean64, max64) = errors_against(&run(&b.scene, &more), 1.0);
    eprintln!("64 samples per texel, denoised: mean {mean64:.4} max {max64:.4}");
    assert!(max64 < 0.04, "largest texel error at 64 samples {max64} (mean {mean64})");
}

#[test]
fn one_sample_per_texel_is_raised_to_two_so_the_error_is_measured() {
    // With one sample a texel has no variance and the denoiser no second half-buffer: before,
    // the bake kept the raw map and predicted an error of exactly 0 for it.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-4.0, 4.0, -4.0, 4.0, 0.0, m, true);
    let o = BakeOptions {
        samples: Some(1),
        density: Density::TexelsPerUnit(16.0),
        sky_map: Some(striped_sky(0.5, 1.5)),
        bounces: Some(0),
        ..Default::default()
    };
    let r = run(&b.scene, &o);
    assert_eq!(r.samples, 2);
    assert!(r.warnings.iter().any(|w| w.contains("raised to 2")), "{:?}", r.warnings);
    let (mean, _) = errors_against(&r, 1.0);
    let predicted = r.page_noise()[0] as f32;
    eprintln!("2 samples per texel, denoised: mean error {mean:.4}, predicted {predicted:.4}");
    // Denoised: a sample's relative deviation is 0.29, so 2 samples leave 20% raw; the filter
    // takes it under 1.5% (measured 0.67%) and the half-buffers predict it within the 2x
    // (measured 0.85%).
    assert!(mean < 0.015, "mean error {mean}");
    assert!(
        predicted > 0.5 * mean && predicted < 2.0 * mean,
        "predicted {predicted}, measured {mean}"
    );
}

/// A sky of `n` columns around the horizon, all at `lo` but one at `hi` (bilinear between
/// columns, the same at every elevation): over an open horizontal plane each cosine sample
/// sees the radiance of a uniform azimuth, and E / pi is exactly the columns' mean.
fn one_bright_column_sky(n: u32, lo: f32, hi: f32) -> (Arc<EnvMap>, f32) {
    let texels = (0..n).map(|i| Vec3::splat(if i == 0 { hi } else { lo })).collect();
    (Arc::new(EnvMap { width: n, height: 1, texels }), ((n - 1) as f32 * lo + hi) / n as f32)
}

/// Mean luminance over a page's valid texels.
fn page_mean(r: &BakeResult) -> f64 {
    let p = &r.pages[0];
    let v: Vec<f64> =
        (0..p.value.len()).filter(|&i| p.valid(i)).map(|i| luminance(p.value[i]) as f64).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn skewed_noise_is_not_denoised_into_darkness() {
    // One column in 32 at 40x the rest: a sample sees the bright ramp with probability 1/16,
    // so at 4 samples most texels saw none and a few saw one (a small light among dark
    // paths). A filter whose weights come from the noise it averages is biased here: a texel
    // that drew low refuses its bright neighbours, one that drew high reads wide and falls.
    // Measured: the self-filtered dual buffers (before cross-filtering) kept 0.778 of the raw
    // mean, texel error 23% against the closed form; the cross-filtered ones 0.985, 3.6% with
    // the first-order fit, 1.024, 5.4% with the quadratic, 1.023, 4.9% with its border taps
    // mirrored. What is left: the luminance stop's width, the half-buffers' squared
    // difference, which both halves share (a texel whose half A drew the bright ramp reads
    // wide in the weights applied to A as well), and with the quadratic the clamp of each fit
    // to its taps' range, which its negative outer weights reach from below when a bright
    // sample sits there. (Tracking each pass's variance from the prefiltered one rather than
    // each tap's own took the open plane's worst texel from 26% to 13%, but this mean to
    // 1.034: the dark texels took their bright neighbours' smeared variance for their own.)
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-4.0, 4.0, -4.0, 4.0, 0.0, m, true);
    let (sky, want) = one_bright_column_sky(32, 0.25, 10.0);
    let base = BakeOptions {
        samples: Some(4),
        density: Density::TexelsPerUnit(32.0),
        sky_map: Some(sky),
        bounces: Some(0),
        ..Default::default()
    };
    let raw = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let den = run(&b.scene, &base);
    let (raw_mean, den_mean) = (page_mean(&raw), page_mean(&den));
    let (raw_err, _) = errors_against(&raw, want);
    let (den_err, _) = errors_against(&den, want);
    eprintln!("closed form {want:.4}; raw mean {raw_mean:.4} (texel error {raw_err:.4}); denoised mean {den_mean:.4} ({:.4} of raw, texel error {den_err:.4})", den_mean / raw_mean);
    assert!(raw_err > 0.5, "the input must be noisy and skewed: {raw_err}");
    // The raw mean of 65,536 texels x 4 samples (a sample's relative deviation about 2.5:
    // 0.5% for the mean) is the closed form within 3 of its standard deviations.
    assert!((raw_mean / want as f64 - 1.0).abs() < 0.015, "raw mean {raw_mean} against {want}");
    // The denoised mean against the raw one (the same samples, so most of their noise
    // cancels): the filter moves light about and must not lose it or make it. 3%: a seventh
    // of what the self-filtered buffers lost.
    assert!((den_mean / raw_mean - 1.0).abs() < 0.03, "denoised mean {den_mean}, raw {raw_mean}");
    assert!(
        den_err < 0.08,
        "texel error {den_err} denoised against the closed form ({raw_err} raw)"
    );
}

/// Luminance profile across x on the floor (instance 0) at z = 0.1, one point per quarter
/// texel from x0 to x1.
fn profile(b: &Builder, r: &BakeResult, x0: f32, x1: f32, tpu: f32) -> Vec<(f32, f32)> {
    let n = ((x1 - x0) * tpu * 4.0) as usize;
    (0..=n)
        .map(|k| {
            let x = x0 + (x1 - x0) * k as f32 / n as f32;
            (x, luminance(value_at(&b.scene, r, 0, Vec3::new(x, 0.0, 0.1))))
        })
        .collect()
}

/// The x at which a rising profile first crosses `f` of the way from `lo` to `hi`.
fn crossing(p: &[(f32, f32)], lo: f32, hi: f32, f: f32) -> f32 {
    let t = lo + f * (hi - lo);
    p.iter().find(|(_, v)| *v >= t).map(|(x, _)| *x).unwrap_or(f32::NAN)
}

#[test]
fn a_sun_shadow_edge_stays_at_its_closed_form_place_and_as_sharp_as_a_converged_bake() {
    // The shared shadow-edge scene (edge at x = 1 on the floor) with a grey floor and a noisy
    // striped sky added, so that both sides are noisy at 16 samples a texel.
    let (mut b, _) = shadow_edge_scene();
    b.scene.materials[0].base_color_factor = glam::Vec4::new(0.5, 0.5, 0.5, 1.0);
    let tpu = 16.0;
    let base = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(tpu),
        sky_map: Some(striped_sky(0.05, 0.25)),
        bounces: Some(0),
        ..Default::default()
    };
    let reference = run(
        &b.scene,
        &BakeOptions { samples: Some(1024), denoise: DenoiseMode::Off, ..base.clone() },
    );
    let raw = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let den = run(&b.scene, &base);
    let level = |p: &[(f32, f32)], a: f32, c: f32| {
        let v: Vec<f32> = p.iter().filter(|(x, _)| *x >= a && *x <= c).map(|(_, v)| *v).collect();
        v.iter().sum::<f32>() / v.len() as f32
    };
    let pr = profile(&b, &reference, 0.0, 2.0, tpu);
    let (lo, hi) = (level(&pr, 0.2, 0.7), level(&pr, 1.3, 1.8));
    let texel = 1.0 / tpu;
    let edge = |p: &[(f32, f32)]| crossing(p, lo, hi, 0.5);
    let width = |p: &[(f32, f32)]| crossing(p, lo, hi, 0.9) - crossing(p, lo, hi, 0.1);
    let (pd, praw) = (profile(&b, &den, 0.0, 2.0, tpu), profile(&b, &raw, 0.0, 2.0, tpu));
    eprintln!("edge: reference {:.3} (10-90% {:.3}), raw {:.3} ({:.3}), denoised {:.3} ({:.3}); texel {texel}", edge(&pr), width(&pr), edge(&praw), width(&praw), edge(&pd), width(&pd));
    // The closed form: the wall's shadow edge lies at x = 1, for the converged bake and for the
    // denoised one alike (within a texel: the light map reads the step bilinearly).
    assert!((edge(&pr) - 1.0).abs() <= texel, "the reference's edge is at x = 1: {}", edge(&pr));
    assert!((edge(&pd) - 1.0).abs() <= texel, "the denoised edge is at x = 1: {}", edge(&pd));
    assert!((edge(&pd) - edge(&pr)).abs() <= texel, "edge moved: {} vs {}", edge(&pd), edge(&pr));
    assert!(width(&pd) <= width(&pr) + texel, "penumbra widened: {} vs {}", width(&pd), width(&pr));
    // And the noise fell on both sides (least next to the edge, where the stops cut every
    // tap that crosses it and the footprint is one-sided).
    let err = |p: &[(f32, f32)], a: f32, c: f32| {
        let v: Vec<f32> = p
            .iter()
            .zip(&pr)
            .filter(|((x, _), _)| *x >= a && *x <= c)
            .map(|((_, v), (_, w))| (v - w).abs() / w)
            .collect();
        v.iter().sum::<f32>() / v.len() as f32
    };
    for (a, c) in [(0.2, 0.7), (1.3, 1.8)] {
        eprintln!(
            "x in [{a}, {c}]: error {:.4} denoised, {:.4} raw",
            err(&pd, a, c),
            err(&praw, a, c)
        );
        assert!(
            err(&pd, a, c) < err(&praw, a, c),
            "x in [{a}, {c}]: denoised error {} vs raw {}",
            err(&pd, a, c),
            err(&praw, a, c)
        );
    }
}

#[test]
fn directional_planes_keep_a_sun_shadow_edge_through_denoising_against_a_converged_bake() {
    // The shadow-edge scene (sun from 45 degrees towards -x, edge at x = 1) under a noisy sky,
    // with L1 SH planes. Read back for a normal tilted 30 degrees towards the sun (what a bump
    // does at run time), a sunlit texel brightens by cos 15 / cos 45 = 1.37 and a shadowed
    // one, lit by the sky alone, dims. The value's filter sees only the sky (the sun's part is
    // kept out of it) and so does not stop at the edge: planes filtered with its weights, sun
    // and all, carried the sun's direction a metre into the shadow (measured before the
    // punctual part of the planes was kept out too: 52% off within 8 texels of the edge,
    // where the raw planes' noise leaves 24%; kept out, 3.9%).
    let (mut b, _) = shadow_edge_scene();
    b.scene.materials[0].base_color_factor = glam::Vec4::new(0.5, 0.5, 0.5, 1.0);
    let tpu = 16.0;
    let base = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(tpu),
        sky_map: Some(striped_sky(0.05, 0.25)),
        bounces: Some(0),
        directional: Some(Directional::Sh),
        ..Default::default()
    };
    let reference = run(
        &b.scene,
        &BakeOptions { samples: Some(1024), denoise: DenoiseMode::Off, ..base.clone() },
    );
    let raw = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let den = run(&b.scene, &base);
    let t = 30f32.to_radians();
    let bumped = Vec3::new(-t.sin(), t.cos(), 0.0);
    let lit = |r: &BakeResult, x: f32| {
        let p = Vec3::new(x, 0.0, 0.1);
        reconstruct(
            Directional::Sh,
            value_at(&b.scene, r, 0, p),
            &planes_at(&b.scene, r, 0, p),
            Vec3::Y,
            bumped,
        )
        .x
    };
    // Texel centres within 8 texels of the edge on each side (the reference's own noise at
    // 1024 samples, about 1.5% a texel, is in both figures alike).
    let err = |r: &BakeResult, a: f32, c: f32| {
        let xs: Vec<f32> =
            (0..((c - a) * tpu) as usize).map(|k| a + (k as f32 + 0.5) / tpu).collect();
        xs.iter().map(|&x| (lit(r, x) - lit(&reference, x)).abs() / lit(&reference, x)).sum::<f32>()
            / xs.len() as f32
    };
    for (a, c, side) in [(0.5, 1.0, "shadow"), (1.0, 1.5, "sun")] {
        let (e_den, e_raw) = (err(&den, a, c), err(&raw, a, c));
        eprintln!("{side} side, x in [{a}, {c}]: bumped irradiance off by {e_den:.4} denoised, {e_raw:.4} raw");
        // Never worse than the raw planes, and within 5% (measured 3.9% on the shadow side,
        // 0.2% on the sunlit one, where the sun's exact part dominates): the sky's share,
        // denoised, is still a few percent off at 16 samples.
        assert!(e_den <= e_raw && e_den < 0.05, "{side} side: denoised {e_den}, raw {e_raw}");
    }
}

#[test]
fn a_box_lit_inside_only_stays_black_outside_and_its_border_matches_a_converged_bake() {
    let mut b = Builder::new();
    let m = b.material(mat(0.6, Vec3::ZERO));
    b.boxed(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0), m, false); // instances 0..6: outside
    b.boxed(Vec3::new(-0.98, 0.02, -0.98), Vec3::new(0.98, 1.98, 0.98), m, true); // 6..12: inside
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 2.0,
        range: None,
        position: Vec3::new(0.2, 1.2, -0.1),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let base = BakeOptions {
        samples: Some(32),
        density: Density::TexelsPerUnit(12.0),
        bounces: Some(2),
        ..Default::default()
    };
    let den = run(&b.scene, &base);
    let reference = run(
        &b.scene,
        &BakeOptions { samples: Some(1024), denoise: DenoiseMode::Off, ..base.clone() },
    );
    // Outside: every texel of the outer faces exactly zero.
    for (ii, iu) in den.layout.instances.iter().enumerate().take(6) {
        let p = &den.pages[iu.page];
        for t in iu.indices.chunks_exact(3) {
            let c = (iu.uv_texels[t[0] as usize]
                + iu.uv_texels[t[1] as usize]
                + iu.uv_texels[t[2] as usize])
                / 3.0;
            let v = p.value[(c.y as u32 * p.width + c.x as u32) as usize];
            assert_eq!(v, Vec3::ZERO, "outer face {ii} got light");
        }
    }
    // Inside: texels at a chart border (a valid texel with an invalid or uncovered atlas
    // neighbour) against the converged bake, as a ratio of sums.
    let (p, q) = (&den.pages[0], &reference.pages[0]);
    let w = p.width as usize;
    let (mut sd, mut sr, mut n) = (0.0f64, 0.0f64, 0);
    for i in 0..p.value.len() {
        let (x, y) = (i % w, i / w);
        let border = [(0i64, 1i64), (1, 0), (0, -1), (-1, 0)].iter().any(|(dx, dy)| {
            let (xx, yy) = (x as i64 + dx, y as i64 + dy);
            xx < 0
                || yy < 0
                || xx >= w as i64
                || yy >= p.height as i64
                || !p.valid((yy as usize) * w + xx as usize)
        });
        if p.valid(i) && q.valid(i) && border && luminance(q.value[i]) > 0.0 {
            sd += luminance(p.value[i]) as f64;
            sr += luminance(q.value[i]) as f64;
            n += 1;
        }
    }
    eprintln!("{n} lit border texels: denoised / converged = {:.4}", sd / sr);
    assert!(n > 100);
    // The border texels' mean is a mean of hundreds of texels, each within its noise: the
    // ratio is 1 within 2% unless the filter darkens (or brightens) the seams.
    assert!((sd / sr - 1.0).abs() < 0.02, "border texels: denoised / converged = {}", sd / sr);
}

#[test]
fn denoised_light_maps_are_identical_for_one_and_two_threads() {
    let (b, _) = box_on_floor(0.5);
    let o = BakeOptions {
        samples: Some(8),
        density: Density::TexelsPerUnit(16.0),
        sky_map: Some(striped_sky(0.5, 1.5)),
        bounces: Some(1),
        ..Default::default()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run(&b.scene, &o));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| run(&b.scene, &o));
    assert!(one.denoise.is_some());
    for (a, c) in one.pages.iter().zip(&two.pages) {
        let bits = |v: &Vec<Vec3>| {
            v.iter().flat_map(|x| x.to_array().map(f32::to_bits)).collect::<Vec<_>>()
        };
        assert_eq!(bits(&a.value), bits(&c.value));
        assert_eq!(
            a.variance.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            c.variance.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn seams_between_coplanar_meshes_close_and_hard_edges_are_left() {
    // Two floor quads that share the edge x = 0 (separate meshes, so separate charts), and a
    // wall standing on the first one's far edge (a hard edge: its light really differs).
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-1.0, 0.0, -1.0, 1.0, 0.0, m, true);
    b.floor(0.0, 1.0, -1.0, 1.0, 0.0, m, true);
    let wall = [
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(0.0, 0.0, -1.0),
        Vec3::new(0.0, 1.0, -1.0),
        Vec3::new(-1.0, 1.0, -1.0),
    ];
    b.add(quad_mesh("wall", wall, m), Mat4::IDENTITY);
    let o = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        sky_map: Some(striped_sky(0.5, 1.5)),
        bounces: Some(1),
        ..Default::default()
    };
    let stitched = run(&b.scene, &o);
    let s = stitched.seams.expect("stitching ran");
    eprintln!("{s:?}");
    assert_eq!(s.edges, 1, "the shared floor edge only: the wall's edge is hard");
    // Before: the two charts' independent noise (what is left of it after denoising) and
    // their one-sided dilation at the border disagree by about 1%.
    assert!(s.mismatch_before > 0.005, "the charts disagree before: {}", s.mismatch_before);
    assert!(
        s.mismatch_after < 0.01 && s.mismatch_after < 0.25 * s.mismatch_before,
        "after stitching within 1%: {} (before {})",
        s.mismatch_after,
        s.mismatch_before
    );
    // Stitching moves only what the seam needs: the page's mean is unchanged within 0.5%.
    let plain = run(&b.scene, &BakeOptions { stitch_seams: false, ..o.clone() });
    let mean = |r: &BakeResult| {
        let p = &r.pages[0];
        (0..p.value.len())
            .filter(|&i| p.valid(i))
            .map(|i| luminance(p.value[i]) as f64)
            .sum::<f64>()
    };
    assert!((mean(&stitched) / mean(&plain) - 1.0).abs() < 0.005);
}

#[test]
fn a_seam_across_pages_is_stitched_by_the_second_pass() {
    // The previous test's two coplanar floors and wall (1 m squares here) on pages of at most
    // 32 x 32 texels: one chart (16 x 16 plus padding) a page, so the floors' shared edge
    // crosses pages. The first pass (each page on its own) cannot touch it; the second closes
    // it as the one-page bake closes the same edge. (Under a constant sky with nothing
    // above, every sample is exactly pi L and there is nothing to stitch: the wall and the
    // striped sky make the light vary and the noise real.)
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-1.0, 0.0, 0.0, 1.0, 0.0, m, true);
    b.floor(0.0, 1.0, 0.0, 1.0, 0.0, m, true);
    let wall = [
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    b.add(quad_mesh("wall", wall, m), Mat4::IDENTITY);
    let o = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        sky_map: Some(striped_sky(0.5, 1.5)),
        bounces: Some(1),
        max_atlas: 32,
        ..Default::default()
    };
    let r = run(&b.scene, &o);
    assert_eq!(r.pages.len(), 3, "the set-up: one quad a page");
    let s = r.seams.expect("stitching ran");
    eprintln!("two pages: {s:?}");
    assert_eq!((s.edges, s.cross_page_edges), (1, 1), "{s:?}");
    // Before: the two floors' independent noise after denoising and their one-sided
    // dilation disagree by about 1% (the one-page test's figure); after, within 1%, and to a
    // quarter of before, the one-page test's bar.
    assert!(s.mismatch_before > 0.005, "the pages disagree before: {}", s.mismatch_before);
    assert!(
        s.mismatch_after < 0.01 && s.mismatch_after < 0.25 * s.mismatch_before,
        "after stitching within 1%: {} (before {})",
        s.mismatch_after,
        s.mismatch_before
    );
    assert!(!r.warnings.iter().any(|w| w.contains("cross light-map pages")), "{:?}", r.warnings);
    // The only seam is the cross-page one: its own figures are the same.
    assert_eq!(
        (s.cross_page_mismatch_before, s.cross_page_mismatch_after),
        (s.mismatch_before, s.mismatch_after)
    );
    // A page shard leaves the cross-page edge for the merge, and says so.
    let shard = run(&b.scene, &BakeOptions { page_shard: Some((0, 1)), ..o.clone() });
    let ss = shard.seams.expect("stitching ran");
    assert_eq!(shard.shard_seams.as_ref().map(Vec::len), Some(1));
    assert!(
        (ss.mismatch_after - s.mismatch_before).abs() < 1e-9,
        "the shard leaves the cross-page seam: {ss:?}"
    );
    assert!(
        shard.warnings.iter().any(|w| w
            .contains("1 of 1 seam edges cross light-map pages: `lightbake merge` stitches them")),
        "{:?}",
        shard.warnings
    );
    // On one page the same edge is a same-page seam.
    let one = run(&b.scene, &BakeOptions { max_atlas: 1024, ..o });
    let s = one.seams.expect("stitching ran");
    assert_eq!((one.pages.len(), s.edges, s.cross_page_edges), (1, 1, 0), "{s:?}");
}

#[test]
fn a_needle_the_unwrap_leaves_out_is_not_a_seam() {
    // A floor quad and, as a mesh of its own sharing the floor's edge x = 1, a needle triangle
    // whose apex lies 1.2e-7 m off that edge: not zero area, but degenerate to the unwrap
    // (area under 1e-7 of its edge squared), which charts no texels for it and leaves its
    // light-map UVs at the origin. Its shared edge is not a seam: before, it was one, and
    // stitching tied the page's texel (0, 0) to the floor's edge (in the breakfast room, four
    // such edges made every seam after the palette read three times worse).
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    let p = vec![
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, -1.0),
        Vec3::new(1.0 + 1.2e-7, 0.0, 0.0),
    ];
    let needle = Mesh {
        name: "needle".into(),
        normals: vec![Vec3::Y; 3],
        positions: p,
        uv0: None,
        indices: vec![0, 1, 2],
        ..quad_mesh("needle", [Vec3::ZERO, Vec3::X, Vec3::ONE, Vec3::Z], m)
    };
    b.add(needle, Mat4::IDENTITY);
    let o = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        sky: Some(Vec3::ONE),
        ..Default::default()
    };
    let r = run(&b.scene, &o);
    assert!(
        r.layout.instances[1].triangle_chart.iter().all(Option::is_none),
        "the set-up: the needle is left out of every chart"
    );
    let s = r.seams.expect("stitching ran");
    eprintln!("{s:?}");
    assert_eq!(s.edges, 0, "no seam: the floor is one chart and the needle has no texels");
}

#[test]
fn sun_stripes_through_slats_keep_a_converged_bakes_contrast_beside_a_noisy_sky() {
    // The sun's part at a texel's fixed sample points has no noise, so the denoiser leaves it
    // as it is and filters the sky's part alone (`PunctualPart`); before, it filtered both
    // together and softened the stripes (`common::sun_through_slats`).
    let (scene, base) = sun_through_slats();
    let s = stripe_stats(&scene, &base, DenoiseMode::On);
    eprintln!("stripes: contrast converged {:.4}, raw {:.4} (error {:.4}), denoised {:.4} (error {:.4}); {} texels", s.contrast_converged, s.contrast_raw, s.error_raw, s.contrast, s.error, s.texels);
    assert!(
        s.contrast_converged > 0.1 && s.error_raw > 0.03,
        "the set-up: stripes {}, raw noise {}",
        s.contrast_converged,
        s.error_raw
    );
    // The stripes keep their contrast, within 3% (measured 1.4%; the raw map's is unbiased but
    // noisy: 8% off, two standard errors of 900 texels at 14%). Filtering the sun's part with
    // the rest, as before, kept 38% of it (0.0436 against 0.1144) and left 6.4% error.
    assert!(
        (s.contrast - s.contrast_converged).abs() < 0.03 * s.contrast_converged,
        "denoised stripe contrast {} against {}",
        s.contrast,
        s.contrast_converged
    );
    // And the noise is removed: at most half the raw map's error, texel by texel (measured
    // 2.4% against 13.8%).
    assert!(s.error < 0.5 * s.error_raw, "denoised error {} against raw {}", s.error, s.error_raw);
}

#[test]
fn twicing_gives_back_a_contact_shadows_light_against_a_converged_bake() {
    // A box on a floor under a uniform sky, at 512 samples per texel with L1 SH planes: little
    // noise is left, so what the à-trous passes get wrong is blur at the box's foot, and the
    // half-buffers must see it (a twicing gain above 0: measured 0.24).
    let (b, _) = box_on_floor(0.5);
    let base = BakeOptions {
        samples: Some(512),
        density: Density::TexelsPerUnit(16.0),
        sky: Some(Vec3::ONE),
        bounces: Some(1),
        directional: Some(Directional::Sh),
        ..Default::default()
    };
    let den = run(&b.scene, &base);
    let raw = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let reference = run(
        &b.scene,
        &BakeOptions { samples: Some(4096), denoise: DenoiseMode::Off, ..base.clone() },
    );
    let gain =
        den.denoise.as_ref().expect("denoised").iter().map(|s| s.twicing_gain).fold(0.0, f64::max);
    let t = 30f32.to_radians();
    let bumped = Vec3::new(t.sin(), t.cos(), 0.0);
    let lit = |r: &BakeResult, p: Vec3| {
        reconstruct(
            Directional::Sh,
            value_at(&b.scene, r, 0, p),
            &planes_at(&b.scene, r, 0, p),
            Vec3::Y,
            bumped,
        )
        .x
    };
    // The floor 0.02-0.29 m from the box's -x face, beside its whole length; the read-back for
    // a normal tilted 30 degrees towards the box (what a bump does at run time) and the
    // plain value, against the converged bake, mean relative error.
    let points: Vec<Vec3> = (0..9)
        .flat_map(|i| {
            (0..16).map(move |j| Vec3::new(-0.32 - 0.03 * i as f32, 0.0, -0.27 + 0.035 * j as f32))
        })
        .collect();
    let err = |f: &dyn Fn(&BakeResult, Vec3) -> f32, r: &BakeResult| {
        points.iter().map(|&p| (f(r, p) - f(&reference, p)).abs() / f(&reference, p)).sum::<f32>()
            / points.len() as f32
    };
    let value = |r: &BakeResult, p: Vec3| value_at(&b.scene, r, 0, p).x;
    let (v_den, v_raw, l_den, l_raw) =
        (err(&value, &den), err(&value, &raw), err(&lit, &den), err(&lit, &raw));
    eprintln!("twicing gain {gain:.3}; at the box's foot: value {v_den:.4} denoised, {v_raw:.4} raw; bumped read-back {l_den:.4} denoised, {l_raw:.4} raw");
    assert!(gain > 0.0, "no twicing at 512 samples per texel");
    // The value: better than raw (measured 0.89% against 1.69%).
    assert!(v_den < 0.8 * v_raw, "value at the box's foot: denoised {v_den}, raw {v_raw}");
    // The bumped read-back: measured 1.80% against raw 3.19% with the planes' own stop (1.85%
    // before the noise floor); 6.6% when the planes followed the value's weights, which carried
    // the direction across where the box cuts off half the sky (the irradiance there changes
    // little beyond its noise).
    assert!(
        l_den < 0.8 * l_raw,
        "bumped read-back at the box's foot: denoised {l_den}, raw {l_raw}"
    );
    // The stop must not keep the planes' noise where the direction is even: the open floor
    // 0.3-0.6 m beyond the foot at 16 samples per texel, where raw is all noise (measured 2.46%
    // denoised, 2.43% before the noise floor, 15.4% raw; 2.32% without the planes' stop). A quarter of raw: the stop then
    // gives up at most a third of what the filter does there.
    let far: Vec<Vec3> = (0..10)
        .flat_map(|i| {
            (0..20).map(move |j| Vec3::new(-0.6 - 0.035 * i as f32, 0.0, -0.9 + 0.09 * j as f32))
        })
        .collect();
    let few = BakeOptions { samples: Some(16), ..base.clone() };
    let (den16, raw16) = (
        run(&b.scene, &few),
        run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..few.clone() }),
    );
    let err_far = |r: &BakeResult| {
        far.iter()
            .map(|&p| (lit(r, p) - lit(&reference, p)).abs() / lit(&reference, p))
            .sum::<f32>()
            / far.len() as f32
    };
    let (f_den, f_raw) = (err_far(&den16), err_far(&raw16));
    eprintln!("open floor at 16 samples, bumped read-back: {f_den:.4} denoised, {f_raw:.4} raw");
    assert!(
        f_den < 0.25 * f_raw,
        "bumped read-back on the open floor at 16 samples: denoised {f_den}, raw {f_raw}"
    );
}

/// Over `b x b` blocks of page 0 whose texels are all valid: (the mean square of the blocks'
/// mean error against `want`, the mean block variance `corr` predicts, the same fully
/// correlated).
fn block_errors(
    r: &BakeResult,
    want: f32,
    b: u32,
    corr: &lightbake_solver::estimate::correlation::TexelCorrelation,
) -> (f64, f64, f64) {
    use lightbake_solver::estimate::correlation::{combined_variance, TexelCorrelation};
    let p = &r.pages[0];
    let (mut measured, mut predicted, mut full, mut n) = (0.0f64, 0.0f64, 0.0f64, 0usize);
    for by in 0..p.height / b {
        for bx in 0..p.width / b {
            let texels: Vec<(u32, u32, usize)> = (0..b * b)
                .map(|k| {
                    (
                        bx * b + k % b,
                        by * b + k / b,
                        ((by * b + k / b) * p.width + bx * b + k % b) as usize,
                    )
                })
                .collect();
            if !texels.iter().all(|t| p.valid(t.2)) {
                continue;
            }
            let c = 1.0 / (b * b) as f32;
            let e: f64 =
                texels.iter().map(|t| (luminance(p.value[t.2]) - want) as f64).sum::<f64>()
                    * c as f64;
            let mut entries: Vec<(u32, u32, u32, f32)> =
                texels.iter().map(|t| (0, t.0, t.1, c * p.variance[t.2].sqrt())).collect();
            measured += e * e;
            predicted += combined_variance(&mut entries, std::slice::from_ref(corr)) as f64;
            full += combined_variance(&mut entries, &[TexelCorrelation::full()]) as f64;
            n += 1;
        }
    }
    (measured / n as f64, predicted / n as f64, full / n as f64)
}

#[test]
fn the_residuals_correlation_predicts_the_denoised_errors_over_blocks() {
    // The open plane under the striped sky: the exact answer is 1 everywhere and a constant
    // has no blur to lose, so the denoised map's error is its noise alone, and a block's mean
    // error has the variance its texels' correlation implies. The correlation is measured from
    // the residual half-difference only; here it is checked against the true error's.
    use lightbake_solver::estimate::correlation::TexelCorrelation;
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-4.0, 4.0, -4.0, 4.0, 0.0, m, true);
    for spp in [4, 16] {
        let o = BakeOptions {
            samples: Some(spp),
            density: Density::TexelsPerUnit(16.0),
            sky_map: Some(striped_sky(0.5, 1.5)),
            bounces: Some(0),
            ..Default::default()
        };
        let r = run(&b.scene, &o);
        let p = &r.pages[0];
        let corr = TexelCorrelation::of_page(p);
        let err: Vec<f32> = (0..p.value.len())
            .map(|i| if p.valid(i) { luminance(p.value[i]) - 1.0 } else { 0.0 })
            .collect();
        let truth = TexelCorrelation::measure(p.width, p.height, &p.variance, &err);
        eprintln!(
            "{spp} spp: residual rho {:?}",
            corr.rho.iter().map(|x| (x * 1000.0).round() / 1000.0).collect::<Vec<_>>()
        );
        eprintln!(
            "{spp} spp: error rho    {:?}",
            truth.rho.iter().map(|x| (x * 1000.0).round() / 1000.0).collect::<Vec<_>>()
        );
        // Lag by lag: measured 0.82 / 0.76 at one texel (4 samples), 0.84 / 0.85 (16), at most
        // 0.085 apart to 16 texels. One page's error field is one draw, correlated over tens of
        // texels: 0.12. (In units of each texel's own 3x3 deviation, as first built, the
        // residual read 0.68 and 0.69 at one texel: nearly its sign's correlation.)
        for (k, (a, b)) in corr.rho.iter().zip(&truth.rho).enumerate() {
            assert!((a - b).abs() < 0.12, "{spp} spp, lag {k}: residual {a}, error {b}");
        }
        assert!(
            corr.rho.len() > 8 && truth.rho.len() > 8,
            "both reach far: {:?} {:?}",
            corr.rho,
            truth.rho
        );
        for bs in [1, 4, 8, 16] {
            let (measured, predicted, full) = block_errors(&r, 1.0, bs, &corr);
            let (ratio, ratio_full) = ((predicted / measured).sqrt(), (full / measured).sqrt());
            eprintln!("{spp} spp, {bs}x{bs} blocks: measured rms {:.5}, predicted {:.5} ({ratio:.2}x), fully correlated {:.5} ({ratio_full:.2}x)", measured.sqrt(), predicted.sqrt(), full.sqrt());
            // Measured (128 x 128 texels): 1.27x, 1.34x, 1.27x, 1.23x at 4 samples per
            // texel and 1.52x, 1.44x, 1.32x, 1.18x at 16, where full correlation said 1.52x
            // to 1.66x over blocks. What is over is the residual per texel (the guide chains'
            // error, which errs high: module docs of `denoise`), not its correlation. The
            // issue's bar is 2x; the block means of a 128-texel page are few and correlated,
            // so a tighter bound would test the seed.
            assert!(
                (0.5..2.0).contains(&ratio),
                "{spp} spp, {bs}x{bs}: predicted {ratio}x the measured"
            );
            if bs >= 4 {
                assert!(
                    ratio.ln().abs() < ratio_full.ln().abs(),
                    "{spp} spp, {bs}x{bs}: measured correlation {ratio}x, full {ratio_full}x"
                );
            }
        }
    }
}

//! `--denoise oidn` (Open Image Denoise's RTLightmap on both half-buffers), in builds with the
//! `oidn` feature: `scripts/test.sh` runs it when `scripts/setup-oidn.sh` could unpack OIDN.
#![cfg(feature = "oidn")]

use glam::Vec3;
use lightbake_geometry::unwrap::Density;
use lightbake_solver::bake::{BakeOptions, BakeResult, DenoiseMode};
use lightbake_solver::lightmap::directional::{reconstruct, Directional};
use lightbake_solver::lightmap::page::luminance;
use lightbake_solver::trace::sky::EnvMap;
use std::sync::Arc;

mod common;
use common::*;

#[test]
fn oidn_denoises_a_noisy_sky_over_a_plane_and_states_its_residual() {
    // The closed form of tests/denoise.rs: each sample uniform on [0.5, 1.5], E / pi = 1.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-4.0, 4.0, -4.0, 4.0, 0.0, m, true);
    let sky =
        Arc::new(EnvMap { width: 2, height: 1, texels: vec![Vec3::splat(0.5), Vec3::splat(1.5)] });
    let base = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        sky_map: Some(sky),
        bounces: Some(0),
        ..Default::default()
    };
    let raw = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let den = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Oidn, ..base.clone() });
    let err = |r: &lightbake_solver::bake::BakeResult| {
        let p = &r.pages[0];
        let v: Vec<f32> = (0..p.value.len())
            .filter(|&i| p.valid(i))
            .map(|i| (luminance(p.value[i]) - 1.0).abs())
            .collect();
        v.iter().sum::<f32>() / v.len() as f32
    };
    let predicted = den.page_noise()[0] as f32;
    eprintln!("OIDN: raw {:.4}, denoised {:.4}, predicted {predicted:.4}", err(&raw), err(&den));
    assert!(err(&den) < 0.3 * err(&raw), "OIDN left {} of {}", err(&den), err(&raw));
    assert!(
        predicted < 2.0 * err(&den) && predicted > 0.5 * err(&den),
        "predicted {predicted}, measured {}",
        err(&den)
    );
}

#[test]
fn oidn_keeps_sun_stripes_through_slats_beside_a_noisy_sky() {
    // As `tests/denoise.rs`'s built-in filter: OIDN filters what is left after the punctual
    // part, so the sun's stripes are not its to blur (measured: contrast 0.6% off the converged
    // bake's, error 1.75% against raw 13.8%; run on the whole texel, OIDN kept 36% of the
    // contrast and left 5.9%).
    let (scene, base) = sun_through_slats();
    let s = stripe_stats(&scene, &base, DenoiseMode::Oidn);
    eprintln!("OIDN stripes: contrast converged {:.4}, raw {:.4} (error {:.4}), denoised {:.4} (error {:.4})", s.contrast_converged, s.contrast_raw, s.error_raw, s.contrast, s.error);
    assert!(
        (s.contrast - s.contrast_converged).abs() < 0.03 * s.contrast_converged,
        "OIDN stripe contrast {} against {}",
        s.contrast,
        s.contrast_converged
    );
    assert!(s.error < 0.5 * s.error_raw, "OIDN error {} against raw {}", s.error, s.error_raw);
}

#[test]
fn oidn_filters_the_sh_planes_so_a_bump_reads_back_clean() {
    // tests/denoise.rs's box on a floor under a uniform sky, L1 SH: the read-back for a normal
    // tilted 30 degrees towards the box (what a bump does at run time) on the open floor
    // 0.6-0.95 m from the box's -x face, at 16 samples per texel, against a 4096-sample bake.
    // Before, OIDN filtered the value only and left the planes raw: the read-back took the raw
    // planes' noise through `R(n') / R(n_v)`.
    let (b, _) = box_on_floor(0.5);
    let base = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        sky: Some(Vec3::ONE),
        bounces: Some(1),
        directional: Some(Directional::Sh),
        denoise: DenoiseMode::Oidn,
        ..Default::default()
    };
    let den = run(&b.scene, &base);
    let raw = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let reference = run(
        &b.scene,
        &BakeOptions { samples: Some(4096), denoise: DenoiseMode::Off, ..base.clone() },
    );
    let t = 30f32.to_radians();
    let bumped = Vec3::new(t.sin(), t.cos(), 0.0);
    // The read-back from one bake's value and another's (or the same) planes.
    let lit = |v: &BakeResult, pl: &BakeResult, p: Vec3| {
        reconstruct(
            Directional::Sh,
            value_at(&b.scene, v, 0, p),
            &planes_at(&b.scene, pl, 0, p),
            Vec3::Y,
            bumped,
        )
        .x
    };
    let far: Vec<Vec3> = (0..10)
        .flat_map(|i| {
            (0..20).map(move |j| Vec3::new(-0.6 - 0.035 * i as f32, 0.0, -0.9 + 0.09 * j as f32))
        })
        .collect();
    let err = |v: &BakeResult, pl: &BakeResult| {
        far.iter()
            .map(|&p| {
                (lit(v, pl, p) - lit(&reference, &reference, p)).abs()
                    / lit(&reference, &reference, p)
            })
            .sum::<f32>()
            / far.len() as f32
    };
    let (both, value_only, none) = (err(&den, &den), err(&den, &raw), err(&raw, &raw));
    eprintln!("OIDN SH, open floor at 16 samples, bumped read-back: planes filtered {both:.4}, planes raw {value_only:.4}, all raw {none:.4}");
    // Measured: 2.86% with the planes filtered, 13.3% with them raw (the value filtered),
    // 15.4% all raw (the built-in filter: 2.43%). Half of the planes-raw figure: the planes' noise is most of what is left when
    // they are not filtered, and a quarter of the all-raw one, as the built-in filter's test.
    assert!(
        both < 0.5 * value_only && both < 0.25 * none,
        "bumped read-back: {both} (planes raw {value_only}, all raw {none})"
    );
    // At the box's foot (0.02-0.29 m from it), where the direction the sky comes from turns
    // within a few texels, at 512 samples per texel (little noise left, so what is left is
    // blur): OIDN's read-back against raw.
    let many = BakeOptions { samples: Some(512), ..base.clone() };
    let (den512, raw512) = (
        run(&b.scene, &many),
        run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..many.clone() }),
    );
    let foot: Vec<Vec3> = (0..9)
        .flat_map(|i| {
            (0..16).map(move |j| Vec3::new(-0.32 - 0.03 * i as f32, 0.0, -0.27 + 0.035 * j as f32))
        })
        .collect();
    let err_foot = |v: &BakeResult| {
        foot.iter()
            .map(|&p| {
                (lit(v, v, p) - lit(&reference, &reference, p)).abs()
                    / lit(&reference, &reference, p)
            })
            .sum::<f32>()
            / foot.len() as f32
    };
    let (f_den, f_raw) = (err_foot(&den512), err_foot(&raw512));
    let f_value_only = foot
        .iter()
        .map(|&p| {
            (lit(&den512, &raw512, p) - lit(&reference, &reference, p)).abs()
                / lit(&reference, &reference, p)
        })
        .sum::<f32>()
        / foot.len() as f32;
    eprintln!("OIDN SH at the box's foot, 512 samples, bumped read-back: {f_den:.4} denoised, {f_value_only:.4} planes raw, {f_raw:.4} raw");
    // Measured 1.88% against raw 3.19% (the built-in filter's planes stop: 1.85%): OIDN does
    // not carry the direction across the foot. The built-in test's bar.
    assert!(f_den < 0.8 * f_raw, "bumped read-back at the box's foot: OIDN {f_den}, raw {f_raw}");
    // The planes stay finite and band 1 within what band 0 allows (|b_k| <= 2a per channel).
    let d = den.pages[0].directional.as_ref().expect("SH planes");
    for i in 0..d.planes[0].len() {
        let a = d.planes[0][i];
        assert!(a.is_finite() && a.min_element() >= 0.0, "band 0 at texel {i}: {a}");
        for k in 1..4 {
            let bk = d.planes[k][i];
            assert!(
                bk.is_finite()
                    && (bk.abs() - 2.0 * a).max_element() <= 1e-4 * (1.0 + a.max_element()),
                "band 1 plane {k} at texel {i}: {bk} against a = {a}"
            );
        }
    }
}

#[test]
fn oidn_filters_the_dominant_weight_plane_and_keeps_the_suns_direction() {
    // Sun through slats beside a noisy sky (tests/denoise.rs's stripes), dominant direction:
    // the direction plane is the sun's alone (noise-free, unfiltered), the weight plane every
    // contribution's: filtered, so the stored directionality `s` (the sun's share) is the
    // raw bake's where the sky's noise is small and never outside [0, 1].
    let (scene, base) = sun_through_slats();
    let o = BakeOptions {
        directional: Some(Directional::Dominant),
        denoise: DenoiseMode::Oidn,
        ..base.clone()
    };
    let den = run(&scene, &o);
    let raw = run(&scene, &BakeOptions { denoise: DenoiseMode::Off, ..o.clone() });
    let (dd, dr) =
        (den.pages[0].directional.as_ref().unwrap(), raw.pages[0].directional.as_ref().unwrap());
    let (sd, sr) = (dd.stored(), dr.stored());
    let p = &den.pages[0];
    let (mut diff, mut n) = (0.0f32, 0);
    for i in 0..p.value.len() {
        if p.valid(i) {
            let s = sd[0][i].length();
            assert!(s.is_finite() && s <= 1.0 + 1e-4, "directionality {s} at texel {i}");
            // The sun's direction plane is not filtered: where it is lit, the same direction.
            if sr[0][i].length() > 0.1 {
                assert!(
                    sd[0][i].normalize().dot(sr[0][i].normalize()) > 0.999,
                    "texel {i}: {} against {}",
                    sd[0][i],
                    sr[0][i]
                );
                diff += (s - sr[0][i].length()).abs();
                n += 1;
            }
        }
    }
    let mean = diff / n.max(1) as f32;
    eprintln!("OIDN dominant: {n} sunlit texels, mean |s - s_raw| {mean:.4}");
    assert!(n > 100 && mean < 0.1, "{n} sunlit texels, mean |s - s_raw| {mean}");
}

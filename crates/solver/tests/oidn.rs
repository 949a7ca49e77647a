//! `--denoise oidn` (Open Image Denoise's RTLightmap on both half-buffers), in builds with the
//! `oidn` feature: `scripts/test.sh` runs it when `scripts/setup-oidn.sh` could unpack OIDN.
#![cfg(feature = "oidn")]

use glam::Vec3;
use lightbake_geometry::unwrap::Density;
use lightbake_solver::bake::{BakeOptions, DenoiseMode};
use lightbake_solver::page::luminance;
use lightbake_solver::sky::EnvMap;
use std::sync::Arc;

mod common;
use common::*;

#[test]
fn oidn_denoises_a_noisy_sky_over_a_plane_and_states_its_residual() {
    // The closed form of tests/denoise.rs: each sample uniform on [0.5, 1.5], E / pi = 1.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.floor(-4.0, 4.0, -4.0, 4.0, 0.0, m, true);
    let sky = Arc::new(EnvMap { width: 2, height: 1, texels: vec![Vec3::splat(0.5), Vec3::splat(1.5)] });
    let base = BakeOptions { samples: Some(16), density: Density::TexelsPerUnit(16.0), sky_map: Some(sky), bounces: Some(0), ..Default::default() };
    let raw = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let den = run(&b.scene, &BakeOptions { denoise: DenoiseMode::Oidn, ..base.clone() });
    let err = |r: &lightbake_solver::bake::BakeResult| {
        let p = &r.pages[0];
        let v: Vec<f32> = (0..p.value.len()).filter(|&i| p.valid(i)).map(|i| (luminance(p.value[i]) - 1.0).abs()).collect();
        v.iter().sum::<f32>() / v.len() as f32
    };
    let predicted = den.page_noise()[0] as f32;
    eprintln!("OIDN: raw {:.4}, denoised {:.4}, predicted {predicted:.4}", err(&raw), err(&den));
    assert!(err(&den) < 0.3 * err(&raw), "OIDN left {} of {}", err(&den), err(&raw));
    assert!(predicted < 2.0 * err(&den) && predicted > 0.5 * err(&den), "predicted {predicted}, measured {}", err(&den));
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
    assert!((s.contrast - s.contrast_converged).abs() < 0.03 * s.contrast_converged, "OIDN stripe contrast {} against {}", s.contrast, s.contrast_converged);
    assert!(s.error < 0.5 * s.error_raw, "OIDN error {} against raw {}", s.error, s.error_raw);
}

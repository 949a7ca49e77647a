//! Image comparison for checking renders against references: relative L1, the same after 4x4
//! box downsampling (robust to reference noise and edge aliasing), relative MSE, and the
//! mean-energy ratio; a false-colour difference image.

use crate::output::write_png;
use crate::SolverError;
use glam::Vec3;
use std::path::Path;

/// Error metrics of a test image against a reference.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// `sum |t - r| / sum |r|` over all pixels and channels.
    pub rel_l1: f64,
    /// `rel_l1` after averaging both images over 4x4 blocks.
    pub rel_l1_down4: f64,
    /// Mean of `(t - r)^2 / (r^2 + 1e-2)` over pixels and channels.
    pub rel_mse: f64,
    /// `mean(t) / mean(r)` (1 = same energy).
    pub energy_ratio: f64,
}

fn check(w: u32, h: u32, t: &[Vec3], r: &[Vec3]) -> Result<(), SolverError> {
    if t.len() != r.len() || t.len() != (w * h) as usize || w == 0 || h == 0 {
        return Err(SolverError::Output { path: "compare".into(), message: format!("images differ in size or are empty ({} vs {} pixels)", t.len(), r.len()) });
    }
    Ok(())
}

fn rel_l1(t: &[Vec3], r: &[Vec3]) -> f64 {
    let num: f64 = t.iter().zip(r).map(|(a, b)| ((*a - *b).abs().element_sum()) as f64).sum();
    let den: f64 = r.iter().map(|b| b.abs().element_sum() as f64).sum();
    num / den.max(1e-30)
}

/// Averages over `k x k` blocks (the last partial blocks are dropped).
pub fn downsample(w: u32, h: u32, v: &[Vec3], k: u32) -> (u32, u32, Vec<Vec3>) {
    let (dw, dh) = (w / k, h / k);
    let mut out = vec![Vec3::ZERO; (dw * dh) as usize];
    for y in 0..dh * k {
        for x in 0..dw * k {
            out[((y / k) * dw + x / k) as usize] += v[(y * w + x) as usize];
        }
    }
    let n = (k * k) as f32;
    out.iter_mut().for_each(|p| *p /= n);
    (dw, dh, out)
}

/// Compares two linear images of the same size.
pub fn compare(w: u32, h: u32, test: &[Vec3], reference: &[Vec3]) -> Result<Metrics, SolverError> {
    check(w, h, test, reference)?;
    let (dw, dh, td) = downsample(w, h, test, 4);
    let (_, _, rd) = downsample(w, h, reference, 4);
    let rel_l1_down4 = if dw * dh > 0 { rel_l1(&td, &rd) } else { rel_l1(test, reference) };
    let n = (test.len() * 3) as f64;
    let rel_mse = test
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            let d = *a - *b;
            (d * d / (*b * *b + Vec3::splat(1e-2))).element_sum() as f64
        })
        .sum::<f64>()
        / n;
    let mean = |v: &[Vec3]| v.iter().map(|p| p.element_sum() as f64).sum::<f64>() / v.len() as f64;
    Ok(Metrics { rel_l1: rel_l1(test, reference), rel_l1_down4, rel_mse, energy_ratio: mean(test) / mean(reference).max(1e-30) })
}

/// Writes a false-colour image of the per-pixel relative error `|t - r| / (|r| + 0.01)`:
/// black 0, through blue and green, to red at 20% and above.
pub fn write_diff(path: &Path, w: u32, h: u32, test: &[Vec3], reference: &[Vec3]) -> Result<(), SolverError> {
    check(w, h, test, reference)?;
    let v: Vec<Vec3> = test
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            let e = ((*a - *b).abs().element_sum() / (b.abs().element_sum() + 0.03)).min(0.2) / 0.2;
            // A simple ramp black -> blue -> green -> red, in display values, undone to linear so
            // write_png's sRGB encoding shows it as designed.
            let c = if e < 0.33 { Vec3::new(0.0, 0.0, e / 0.33) } else if e < 0.66 { Vec3::new(0.0, (e - 0.33) / 0.33, 1.0 - (e - 0.33) / 0.33) } else { Vec3::new((e - 0.66) / 0.34, 1.0 - (e - 0.66) / 0.34, 0.0) };
            c.map(|x| lightbake_scene::srgb_to_linear(x.clamp(0.0, 1.0)))
        })
        .collect();
    write_png(path, w, h, &v, &Default::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_errors_are_measured() {
        let (w, h) = (16u32, 16u32);
        let r: Vec<Vec3> = (0..w * h).map(|i| Vec3::splat(0.5 + (i % 7) as f32 * 0.1)).collect();
        let same = compare(w, h, &r, &r).unwrap();
        assert_eq!((same.rel_l1, same.rel_l1_down4, same.rel_mse), (0.0, 0.0, 0.0));
        assert!((same.energy_ratio - 1.0).abs() < 1e-12);
        // 10% brighter everywhere: relative L1 0.1, energy ratio 1.1.
        let t: Vec<Vec3> = r.iter().map(|p| *p * 1.1).collect();
        let m = compare(w, h, &t, &r).unwrap();
        assert!((m.rel_l1 - 0.1).abs() < 1e-6 && (m.rel_l1_down4 - 0.1).abs() < 1e-6 && (m.energy_ratio - 1.1).abs() < 1e-6);
        // Zero-mean checkerboard noise: large per-pixel L1, almost none after downsampling.
        let n: Vec<Vec3> = r.iter().enumerate().map(|(i, p)| *p + Vec3::splat(if (i % 2 == 0) ^ ((i / 16) % 2 == 0) { 0.2 } else { -0.2 })).collect();
        let m = compare(w, h, &n, &r).unwrap();
        assert!(m.rel_l1 > 0.2 && m.rel_l1_down4 < 1e-6, "{m:?}");
        assert!(compare(w, h, &r[..10], &r).is_err());
    }
}

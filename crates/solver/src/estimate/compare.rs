//! Image comparison for checking renders against references: relative L1, the same after 4x4
//! box downsampling (robust to reference noise and edge aliasing), relative MSE, and the
//! mean-energy ratio; a false-colour difference image; and the error against the converged truth
//! from a reference given as two independent halves ([`truth_rel_rmse`]), which no reference
//! noise inflates.

use crate::lightmap::files::write_png;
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
        return Err(SolverError::Output {
            path: "compare".into(),
            message: format!(
                "images differ in size or are empty ({} vs {} pixels)",
                t.len(),
                r.len()
            ),
        });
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
    Ok(Metrics {
        rel_l1: rel_l1(test, reference),
        rel_l1_down4,
        rel_mse,
        energy_ratio: mean(test) / mean(reference).max(1e-30),
    })
}

/// Relative RMS error of `test` against the converged truth that two independent, unbiased
/// reference halves estimate, with the reference's own noise taken out; full resolution and
/// after 4x4 box downsampling.
///
/// Why: against a 1024-sample reference every error measured in L1 floors at the reference's
/// own noise (1.2% on the Cornell box at 128 x 128), so two bakes whose errors against the truth
/// differ by 4x can measure alike. For halves `a = t + n_a`, `b = t + n_b` with independent
/// zero-mean noise, `E[(x - a)(x - b)] = (x - t)^2` exactly for any fixed `x`, so the mean of
/// `(x - a)(x - b)` estimates the square error against `t` without bias, whatever the
/// reference's noise looks like. Each pixel's term is divided by the square of the test's own
/// value there (the mean of its channels, plus a tenth of the reference's mean so dark pixels
/// count absolutely), a relative MSE as in the denoising literature: a plain RMSE is all the
/// emitter's edge pixels (17x the mean on the Cornell box; their 64-sample antialiasing noise
/// made 9% of a 1.4% error). The divisor is the test's value, not the reference's, since the
/// reference's is correlated with its halves and would bias the estimate. The mean can come
/// out negative where the true error is far below the reference's noise; the root is then 0
/// and the standard error says how far below.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TruthError {
    /// `sqrt(max(0, mean((x - a)(x - b) / (xbar^2 + (m / 10)^2))))` over pixels and channels,
    /// `xbar` the test pixel's channel mean, `m` the reference's mean.
    pub rel_rmse: f64,
    /// Standard error of `rel_rmse` (from the spread of the per-pixel terms, through the root:
    /// `se(mse) / (2 rmse)`, at most `sqrt(se(mse))`, which it is where the estimate is 0).
    pub standard_error: f64,
    /// `rel_rmse` after averaging the three images over 4x4 blocks.
    pub rel_rmse_down4: f64,
    /// Its standard error.
    pub standard_error_down4: f64,
}

/// See [`TruthError`]: `half_a` and `half_b` are independent renders of the reference (same
/// size as `test`), each unbiased.
pub fn truth_rel_rmse(
    w: u32,
    h: u32,
    test: &[Vec3],
    half_a: &[Vec3],
    half_b: &[Vec3],
) -> Result<TruthError, SolverError> {
    check(w, h, test, half_a)?;
    check(w, h, test, half_b)?;
    let one = |t: &[Vec3], a: &[Vec3], b: &[Vec3]| -> (f64, f64) {
        let n = (t.len() * 3) as f64;
        let mean =
            a.iter().zip(b).map(|(a, b)| 0.5 * (*a + *b).element_sum() as f64).sum::<f64>() / n;
        let floor = (0.1 * mean).powi(2).max(1e-30);
        let (mut s, mut s2) = (0.0f64, 0.0f64);
        for i in 0..t.len() {
            let xbar = t[i].element_sum() as f64 / 3.0;
            let div = xbar * xbar + floor;
            for c in 0..3 {
                let p = (t[i][c] as f64 - a[i][c] as f64) * (t[i][c] as f64 - b[i][c] as f64) / div;
                s += p;
                s2 += p * p;
            }
        }
        let mse = s / n;
        let se_mse = ((s2 / n - mse * mse).max(0.0) / (n - 1.0).max(1.0)).sqrt();
        let rmse = mse.max(0.0).sqrt();
        // Through the root: d sqrt(x) = dx / (2 sqrt x), bounded by sqrt(dx) near 0.
        let se =
            if rmse > 0.0 { (se_mse / (2.0 * rmse)).min(se_mse.sqrt()) } else { se_mse.sqrt() };
        (rmse, se)
    };
    let (rel_rmse, standard_error) = one(test, half_a, half_b);
    let (dw, dh, td) = downsample(w, h, test, 4);
    let (rel_rmse_down4, standard_error_down4) = if dw * dh > 0 {
        let (_, _, ad) = downsample(w, h, half_a, 4);
        let (_, _, bd) = downsample(w, h, half_b, 4);
        one(&td, &ad, &bd)
    } else {
        (rel_rmse, standard_error)
    };
    Ok(TruthError { rel_rmse, standard_error, rel_rmse_down4, standard_error_down4 })
}

/// Writes a false-colour image of the per-pixel relative error `|t - r| / (|r| + 0.01)`:
/// black 0, through blue and green, to red at 20% and above.
pub fn write_diff(
    path: &Path,
    w: u32,
    h: u32,
    test: &[Vec3],
    reference: &[Vec3],
) -> Result<(), SolverError> {
    check(w, h, test, reference)?;
    let v: Vec<Vec3> = test
        .iter()
        .zip(reference)
        .map(|(a, b)| {
            let e = ((*a - *b).abs().element_sum() / (b.abs().element_sum() + 0.03)).min(0.2) / 0.2;
            // A simple ramp black -> blue -> green -> red, in display values, undone to linear so
            // write_png's sRGB encoding shows it as designed.
            let c = if e < 0.33 {
                Vec3::new(0.0, 0.0, e / 0.33)
            } else if e < 0.66 {
                Vec3::new(0.0, (e - 0.33) / 0.33, 1.0 - (e - 0.33) / 0.33)
            } else {
                Vec3::new((e - 0.66) / 0.34, 1.0 - (e - 0.66) / 0.34, 0.0)
            };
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
        assert!(
            (m.rel_l1 - 0.1).abs() < 1e-6
                && (m.rel_l1_down4 - 0.1).abs() < 1e-6
                && (m.energy_ratio - 1.1).abs() < 1e-6
        );
        // Zero-mean checkerboard noise: large per-pixel L1, almost none after downsampling.
        let n: Vec<Vec3> = r
            .iter()
            .enumerate()
            .map(|(i, p)| {
                *p + Vec3::splat(if (i % 2 == 0) ^ ((i / 16) % 2 == 0) { 0.2 } else { -0.2 })
            })
            .collect();
        let m = compare(w, h, &n, &r).unwrap();
        assert!(m.rel_l1 > 0.2 && m.rel_l1_down4 < 1e-6, "{m:?}");
        assert!(compare(w, h, &r[..10], &r).is_err());
    }

    /// The estimate against a closed form: a known truth, two halves with their own Gaussian
    /// noise and a test image with a known error. The naive RMSE against the halves' mean
    /// carries the reference's noise (here 4x the test's error); the cross-product estimate
    /// must recover the true error within 3 of its standard errors, and within 10%.
    #[test]
    fn the_error_against_the_truth_takes_the_reference_noise_out() {
        let (w, h) = (128u32, 128u32);
        let mut rng = crate::trace::sampling::Rng::new(7, 0, 0, 0);
        let gauss = |rng: &mut crate::trace::sampling::Rng| -> f32 {
            // Box-Muller.
            let (u1, u2) = (rng.f32().max(1e-7), rng.f32());
            (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
        };
        let truth: Vec<Vec3> = (0..w * h)
            .map(|i| Vec3::new(0.3, 0.5, 0.7) * (1.0 + 0.5 * ((i % w) as f32 / w as f32)))
            .collect();
        let (ref_sd, test_sd) = (0.08f32, 0.02f32);
        let mut noisy = |s: f32| -> Vec<Vec3> {
            truth
                .iter()
                .map(|t| *t + Vec3::new(gauss(&mut rng), gauss(&mut rng), gauss(&mut rng)) * s)
                .collect()
        };
        let (a, b, test) = (noisy(ref_sd), noisy(ref_sd), noisy(test_sd));
        // A 1% bias too, so the test image's error is not only noise.
        let test: Vec<Vec3> = test.iter().map(|x| *x * 1.01).collect();
        // The closed form the estimate aims at, with the same divisor (the reference's mean from
        // the halves, as the estimate takes it).
        let rel = |x: &[Vec3], t: &[Vec3], a: &[Vec3], b: &[Vec3]| -> f64 {
            let m = a.iter().zip(b).map(|(a, b)| 0.5 * (*a + *b).element_sum() as f64).sum::<f64>()
                / (a.len() * 3) as f64;
            let sum: f64 = x
                .iter()
                .zip(t)
                .map(|(x, t)| {
                    let xbar = x.element_sum() as f64 / 3.0;
                    ((*x - *t) * (*x - *t)).element_sum() as f64 / (xbar * xbar + (0.1 * m).powi(2))
                })
                .sum();
            (sum / (x.len() * 3) as f64).sqrt()
        };
        let exact = rel(&test, &truth, &a, &b);
        let e = truth_rel_rmse(w, h, &test, &a, &b).unwrap();
        let r: Vec<Vec3> = a.iter().zip(&b).map(|(a, b)| (*a + *b) * 0.5).collect();
        let naive = rel(&test, &r, &a, &b);
        eprintln!("exact {exact:.5}, naive {naive:.5}, estimate {e:?}");
        assert!(
            naive > 2.0 * exact,
            "the reference noise should dominate the naive figure: {naive} vs {exact}"
        );
        assert!(
            (e.rel_rmse - exact).abs() < 3.0 * e.standard_error
                && (e.rel_rmse / exact - 1.0).abs() < 0.1,
            "{e:?} vs exact {exact}"
        );
        // After 4x4 the test's noise averages down too: compare with the exact 4x4 figure.
        let d4 = |v: &[Vec3]| downsample(w, h, v, 4).2;
        let exact4 = rel(&d4(&test), &d4(&truth), &d4(&a), &d4(&b));
        eprintln!("exact 4x4 {exact4:.5}");
        assert!(
            (e.rel_rmse_down4 - exact4).abs() < 3.0 * e.standard_error_down4
                && (e.rel_rmse_down4 / exact4 - 1.0).abs() < 0.15,
            "{e:?} vs exact {exact4}"
        );
        // The truth itself measures (about) zero.
        let z = truth_rel_rmse(w, h, &truth, &a, &b).unwrap();
        assert!(z.rel_rmse < 3.0 * z.standard_error + 1e-9, "{z:?}");
    }
}

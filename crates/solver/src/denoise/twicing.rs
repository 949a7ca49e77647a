//! Residual twicing (Tukey 1977): the light the à-trous passes moved (out of a room's corner,
//! into a contact shadow) is found in the residual `input - output`, smoothed over the
//! surface (eight 3x3 passes with the denoiser's luminance stop), and given back times one
//! gain per page, `g = max(0, 1 - 1.5 E[n^2] / E[s^2])`: `E[s^2]` the smoothed residual's mean
//! square, `E[n^2]` the part of it the half-buffers say is noise. At few samples per texel
//! `g` is 0 and the output is unchanged bit for bit; at many, blur is what is left and `g`
//! rises. The 1.5 is a margin for the half-buffers' residual reading low. Measurements:
//! `docs/design/denoiser.md`.

use super::luminance_stop;
use super::neighbours::prefilter as smooth;
use crate::lightmap::page::{luminance, square_saturating};
use glam::Vec3;
use rayon::prelude::*;

/// Passes of the 3x3 smoothing applied to the residual.
const PASSES: usize = 8;
/// The luminance stop's width, in standard deviations of the output's residual noise.
const STOP_SIGMAS: f32 = 3.0;
/// The margin on the noise estimate in the gain (see the module docs).
const NOISE_MARGIN: f64 = 1.5;

/// The smoothing and the gain that a page's twicing chose: [`Twicing::new`] measures, then
/// [`Twicing::give_back`] returns `g` times the smoothed residual of any per-texel quantity
/// (the value, its half-difference, the directional planes), so all of them move alike.
pub(super) struct Twicing {
    /// Each valid texel's 3x3 surface neighbours with the luminance stop applied.
    weights: Vec<Vec<(u32, f32)>>,
    /// The share of the smoothed residual given back, in [0, 1] (0: nothing changes).
    pub gain: f32,
}

impl Twicing {
    /// Measures a denoised page's twicing gain.
    ///
    /// `input`, `value`: the page before and after the à-trous passes (per texel, the
    /// light map's units); `noise_removed`: per texel, the input's half-difference less the
    /// output's (the noise the passes removed, same units); `residual_variance`: the output's
    /// residual variance (luminance squared), for the stop; `eps`: the stop's floor. Invalid
    /// texels are never read.
    pub(super) fn new(
        nb: &[Vec<(u32, f32)>],
        valid: &[bool],
        input: &[Vec3],
        value: &[Vec3],
        noise_removed: &[Vec3],
        residual_variance: &[f32],
        eps: f32,
    ) -> Twicing {
        let n = value.len();
        // The neighbourhoods' weights with the luminance stop against the output.
        let weights: Vec<Vec<(u32, f32)>> = nb
            .par_iter()
            .enumerate()
            .map(|(p, list)| {
                let lp = luminance(value[p]);
                let width = STOP_SIGMAS * residual_variance[p].max(0.0).sqrt() + eps;
                list.iter()
                    .filter(|&&(q, _)| valid[q as usize])
                    .map(|&(q, k)| {
                        let q_ = q as usize;
                        (
                            q,
                            if q_ == p {
                                k
                            } else {
                                k * luminance_stop((lp - luminance(value[q_])) / width)
                            },
                        )
                    })
                    .collect()
            })
            .collect();
        // The gain needs only luminances (luminance is linear, so it commutes with the
        // smoothing): the colours are smoothed only where something is given back.
        let lum = |x: &dyn Fn(usize) -> Vec3| -> Vec<f32> {
            (0..n).map(|i| if valid[i] { luminance(x(i)) } else { 0.0 }).collect()
        };
        let (mut residual, mut noise) = (lum(&|i| input[i] - value[i]), lum(&|i| noise_removed[i]));
        for _ in 0..PASSES {
            residual = smooth(&weights, &residual);
            noise = smooth(&weights, &noise);
        }
        // Page sums in a fixed order (the result must not depend on the thread count).
        let (mut s2, mut n2) = (0.0f64, 0.0f64);
        for i in 0..n {
            if valid[i] {
                s2 += square_saturating(residual[i]) as f64;
                n2 += square_saturating(noise[i]) as f64;
            }
        }
        let gain = if s2 > 0.0 && s2.is_finite() && n2.is_finite() {
            (1.0 - NOISE_MARGIN * n2 / s2).max(0.0) as f32
        } else {
            0.0
        };
        Twicing { weights, gain }
    }

    /// `gain` times `residual` smoothed as the gain was measured (zero at invalid texels,
    /// which `residual` need not hold anything sensible at).
    pub(super) fn give_back(&self, valid: &[bool], mut residual: Vec<Vec3>) -> Vec<Vec3> {
        for (r, &v) in residual.iter_mut().zip(valid) {
            if !v {
                *r = Vec3::ZERO;
            }
        }
        for _ in 0..PASSES {
            residual = smooth(&self.weights, &residual);
        }
        residual
            .iter()
            .zip(valid)
            .map(|(r, &v)| if v { self.gain * *r } else { Vec3::ZERO })
            .collect()
    }
}

/// Twicing of a page's value and half-difference (the directional planes go through
/// [`Twicing::give_back`] in the caller): measures the gain and, where it is above 0, adds
/// the value's smoothed residual to `value` (kept non-negative) and the smoothed removed
/// noise to `diff`. Returns the twicing, for the planes.
#[allow(clippy::too_many_arguments)]
pub(super) fn twice(
    nb: &[Vec<(u32, f32)>],
    valid: &[bool],
    input: &[Vec3],
    noise_removed: &[Vec3],
    residual_variance: &[f32],
    eps: f32,
    value: &mut [Vec3],
    diff: &mut [Vec3],
) -> Twicing {
    let t = Twicing::new(nb, valid, input, value, noise_removed, residual_variance, eps);
    if t.gain > 0.0 {
        let n = value.len();
        let back = t.give_back(valid, (0..n).map(|i| input[i] - value[i]).collect());
        let noise = t.give_back(valid, noise_removed.to_vec());
        for i in 0..n {
            if valid[i] {
                value[i] = (value[i] + back[i]).max(Vec3::ZERO);
                diff[i] += noise[i];
            }
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::twice;
    use glam::Vec3;

    /// A `w` x `h` grid's 3x3 neighbourhoods, with the weights of `neighbours::neighbourhoods`
    /// (1/4 itself, 1/8 edge, 1/16 corner), cut at the grid's border.
    fn grid(w: usize, h: usize) -> Vec<Vec<(u32, f32)>> {
        (0..w * h)
            .map(|p| {
                let (x, y) = ((p % w) as i32, (p / w) as i32);
                let mut out = vec![(p as u32, 0.25)];
                for b in -1..=1i32 {
                    for a in -1..=1i32 {
                        let (u, v) = (x + a, y + b);
                        if (a, b) != (0, 0) && u >= 0 && v >= 0 && u < w as i32 && v < h as i32 {
                            out.push((
                                (v as usize * w + u as usize) as u32,
                                [0.25, 0.125, 0.0625][(a.abs() + b.abs()) as usize],
                            ));
                        }
                    }
                }
                out
            })
            .collect()
    }

    /// A reproducible standard normal stream (Box-Muller over a 64-bit LCG).
    fn normals(seed: u64, n: usize) -> Vec<f32> {
        let mut s = seed;
        let mut u = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| ((-2.0 * u().ln()).sqrt() * (std::f64::consts::TAU * u()).cos()) as f32)
            .collect()
    }

    const W: usize = 64;
    const H: usize = 64;

    /// The light a smoother took from a dark corner: 10% of a unit field at (0, 0), falling
    /// off over 12 texels (what the output lacks against the truth).
    fn blur_bias(p: usize) -> f32 {
        let (x, y) = ((p % W) as f32, (p / W) as f32);
        0.1 * (-(x * x + y * y) / (2.0 * 12.0 * 12.0)).exp()
    }

    fn rms(a: &[Vec3], b: &[Vec3]) -> f32 {
        (a.iter().zip(b).map(|(x, y)| (x.x - y.x).powi(2)).sum::<f32>() / a.len() as f32).sqrt()
    }

    #[test]
    fn a_residual_that_is_all_noise_gives_nothing_back() {
        // The half-buffers say the residual is noise of the residual's own size: the gain is
        // max(0, 1 - 1.5 x 1) = 0, and the output stays what the passes made it, bit for bit.
        let n = W * H;
        let nb = grid(W, H);
        let noise: Vec<Vec3> = normals(1, n).into_iter().map(|z| Vec3::splat(0.1 * z)).collect();
        let value = vec![Vec3::ONE; n];
        let input: Vec<Vec3> = noise.iter().map(|z| Vec3::ONE + *z).collect();
        let (mut out, mut diff) = (value.clone(), vec![Vec3::ZERO; n]);
        let g =
            twice(&nb, &vec![true; n], &input, &noise, &vec![1e-4; n], 1e-6, &mut out, &mut diff);
        assert_eq!(g.gain, 0.0);
        assert_eq!(out, value);
        assert_eq!(diff, vec![Vec3::ZERO; n]);
    }

    #[test]
    fn a_smooth_bias_without_noise_is_given_back() {
        // No noise (the half-buffers agree): the gain is 1 and the smoothed residual is the
        // bias itself but for its own small blur (eight 3x3 passes, a variance of 4 texels^2
        // against the bias's 144): within 5% of it in RMS.
        let n = W * H;
        let nb = grid(W, H);
        let truth = vec![Vec3::ONE; n];
        let value: Vec<Vec3> = (0..n).map(|p| Vec3::splat(1.0 - blur_bias(p))).collect();
        let (mut out, mut diff) = (value.clone(), vec![Vec3::ZERO; n]);
        // (The stop's width, 3 x 0.01, passes the bias's largest step between neighbours, 0.005.)
        let g = twice(
            &nb,
            &vec![true; n],
            &truth,
            &vec![Vec3::ZERO; n],
            &vec![1e-4; n],
            1e-6,
            &mut out,
            &mut diff,
        );
        assert_eq!(g.gain, 1.0);
        let (before, after) = (rms(&value, &truth), rms(&out, &truth));
        assert!(after < 0.05 * before, "RMS error against the truth {before} -> {after}");
    }

    #[test]
    fn bias_under_noise_comes_back_in_the_wiener_proportion() {
        // Bias plus independent noise in the input (sigma 0.02 per texel), and the
        // half-buffers' own draw of that noise: the gain lands between 0 and 1, the output
        // moves towards the truth, and the noise it takes with it is added to `diff`.
        let n = W * H;
        let nb = grid(W, H);
        let truth = vec![Vec3::ONE; n];
        let value: Vec<Vec3> = (0..n).map(|p| Vec3::splat(1.0 - blur_bias(p))).collect();
        let input: Vec<Vec3> =
            normals(2, n).into_iter().map(|z| Vec3::splat(1.0 + 0.02 * z)).collect();
        let removed: Vec<Vec3> = normals(3, n).into_iter().map(|z| Vec3::splat(0.02 * z)).collect();
        let (mut out, mut diff) = (value.clone(), vec![Vec3::ZERO; n]);
        let g =
            twice(&nb, &vec![true; n], &input, &removed, &vec![4e-4; n], 1e-6, &mut out, &mut diff);
        let g = g.gain;
        assert!(g > 0.3 && g < 1.0, "gain {g}");
        let (before, after) = (rms(&value, &truth), rms(&out, &truth));
        assert!(after < 0.7 * before, "RMS error against the truth {before} -> {after} (gain {g})");
        assert!(diff.iter().any(|d| d.x != 0.0));
    }

    #[test]
    fn invalid_texels_are_neither_read_nor_written() {
        // The left half of the grid is invalid and holds garbage, two different fills of it:
        // the valid half's output is the same bit for bit, and the invalid texels keep theirs.
        let n = W * H;
        let nb = grid(W, H);
        let valid: Vec<bool> = (0..n).map(|p| p % W >= W / 2).collect();
        let run = |garbage: f32| {
            let input: Vec<Vec3> =
                (0..n).map(|p| if valid[p] { Vec3::ONE } else { Vec3::splat(garbage) }).collect();
            let removed: Vec<Vec3> =
                (0..n).map(|p| if valid[p] { Vec3::ZERO } else { Vec3::splat(-garbage) }).collect();
            let value: Vec<Vec3> =
                (0..n)
                    .map(|p| {
                        if valid[p] {
                            Vec3::splat(1.0 - blur_bias(p))
                        } else {
                            Vec3::splat(garbage)
                        }
                    })
                    .collect();
            let (mut out, mut diff) = (value.clone(), vec![Vec3::ZERO; n]);
            let g = twice(&nb, &valid, &input, &removed, &vec![1e-4; n], 1e-6, &mut out, &mut diff);
            for p in (0..n).filter(|&p| !valid[p]) {
                assert_eq!(
                    (out[p], diff[p]),
                    (value[p], Vec3::ZERO),
                    "invalid texel {p} was written"
                );
            }
            (g.gain, (0..n).filter(|&p| valid[p]).map(|p| (out[p], diff[p])).collect::<Vec<_>>())
        };
        let (a, b) = (run(1e6), run(1.0));
        assert_eq!(a.0, 1.0);
        assert_eq!(a, b);
    }
}

//! How a light map's texel errors are correlated with their neighbours', measured from the map's
//! own residual, for carrying texel variances through a camera render
//! ([`crate::render::render_noise`]).
//!
//! A raw map's texels are sampled independently, so their errors are too. A denoised map's are
//! not: each texel averages its neighbours' samples, so neighbours share error. How far that
//! reaches depends on the page (wide on an evenly lit wall at few samples, narrow where the
//! edge stops cut the filter short), so it is measured, not assumed: the residual
//! half-difference the denoiser leaves ([`crate::lightmap::page::PageResult::half_difference`], half
//! the difference of two filtered independent halves) has the covariance of the denoised
//! map's error, up to a factor, whatever the filter did. Its autocorrelation over atlas
//! offsets, pooled over the offsets of each rounded distance (isotropic: charts lie in the
//! atlas at every rotation).
//!
//! The estimate is noisy where the true correlation is small, and many far pairs in a block
//! would add that noise up, so the sequence is cut at the first lag whose estimate is not
//! positive, the initial positive sequence of Geyer (1992, "Practical Markov chain Monte
//! Carlo", Statistical Science 7(4)) for autocorrelations of MCMC chains.

use rayon::prelude::*;

/// The longest lag measured, texels: the correlation of texels further apart is taken as 0.
/// À-trous's five passes reach 62 texels, but their weight falls off long before that; 16
/// keeps the measurement at 430 offsets (products) per texel. On the open plane at 4 samples
/// per texel the residual's correlation is still 0.40 at 16 texels (0.32 the true error's), so
/// a block much wider than 16 texels is predicted low; a 4 x 4 block of a render rarely spans
/// that many.
pub const MAX_LAG: usize = 16;

/// The correlation of two texels' errors on one page as a function of their atlas distance.
#[derive(Clone, Debug, PartialEq)]
pub struct TexelCorrelation {
    /// `rho[r]`: the correlation of the errors of two texels `r` texels apart (Euclidean
    /// distance in the atlas, rounded), `rho[0] = 1`; `beyond` for distances past the end.
    pub rho: Vec<f32>,
    /// The correlation past the end of `rho`.
    pub beyond: f32,
}

impl TexelCorrelation {
    /// Independent texels (a raw map).
    pub fn independent() -> TexelCorrelation {
        TexelCorrelation { rho: vec![1.0], beyond: 0.0 }
    }

    /// Every texel's error shared with every other's: the bound used where no residual was
    /// kept (a bake written before the residual travelled in `pageN.error.exr`).
    pub fn full() -> TexelCorrelation {
        TexelCorrelation { rho: vec![1.0], beyond: 1.0 }
    }

    /// Measured from a page's residual `residual[i]` (signed, luminance), over texels with a
    /// positive `variance[i]` (the valid texels that have an error estimate); `width x height`
    /// texels, rows first. `full()` where nothing can be measured (no residual at all: every
    /// value 0).
    pub fn measure(
        width: u32,
        height: u32,
        variance: &[f32],
        residual: &[f32],
    ) -> TexelCorrelation {
        let (w, h) = (width as i64, height as i64);
        // The residual as it is, not in units of each texel's own standard deviation: that is
        // the 3x3 mean of the residual's own square, which follows the field where it is
        // correlated wider than 3 texels, so the normalised residual is nearly its sign, whose
        // correlation is (2/pi) asin(rho), lower than rho (on the open plane of
        // `tests/denoise.rs` at 16 samples per texel, 0.69 against the true error's 0.86 at one
        // texel; as it is, 0.84 against 0.85). So the noisier texels weigh more, as they do in
        // a render's error.
        let z: Vec<Option<f32>> = variance
            .iter()
            .zip(residual)
            .map(|(v, d)| (*v > 0.0 && v.is_finite() && d.is_finite()).then_some(*d))
            .collect();
        let lag = MAX_LAG as i64;
        // One half of the offsets (the other half repeats the pairs).
        let offsets: Vec<(i64, i64)> = (0..=lag)
            .flat_map(|dy| (-lag..=lag).map(move |dx| (dx, dy)))
            .filter(|&(dx, dy)| dy > 0 || dx > 0)
            .filter(|&(dx, dy)| dist(dx, dy) <= MAX_LAG)
            .collect();
        // Per offset, sum z_a z_b, z_a^2, z_b^2 over the pairs: each offset's sums are
        // accumulated in a fixed order, so the result does not depend on the thread count.
        let sums: Vec<[f64; 3]> = offsets
            .par_iter()
            .map(|&(dx, dy)| {
                let mut s = [0.0f64; 3];
                for y in 0..(h - dy).max(0) {
                    for x in (-dx).max(0)..(w - dx.max(0)) {
                        let (a, b) = ((y * w + x) as usize, ((y + dy) * w + x + dx) as usize);
                        if let (Some(za), Some(zb)) = (z[a], z[b]) {
                            s[0] += (za * zb) as f64;
                            s[1] += (za * za) as f64;
                            s[2] += (zb * zb) as f64;
                        }
                    }
                }
                s
            })
            .collect();
        let zero: f64 = z.iter().flatten().map(|v| (v * v) as f64).sum();
        if zero <= 0.0 {
            return TexelCorrelation::full();
        }
        let mut bins = vec![[0.0f64; 3]; MAX_LAG + 1];
        for (&(dx, dy), s) in offsets.iter().zip(&sums) {
            let b = &mut bins[dist(dx, dy)];
            for k in 0..3 {
                b[k] += s[k];
            }
        }
        let mut rho = vec![1.0f32];
        for b in &bins[1..] {
            let r = if b[1] > 0.0 && b[2] > 0.0 { b[0] / (b[1] * b[2]).sqrt() } else { 0.0 };
            if r <= 0.0 {
                break;
            }
            rho.push(r.min(1.0) as f32);
        }
        TexelCorrelation { rho, beyond: 0.0 }
    }

    /// [`TexelCorrelation::measure`] on a page's variance and the luminance of its residual
    /// half-difference (after denoising: what the denoiser left).
    pub fn of_page(p: &crate::lightmap::page::PageResult) -> TexelCorrelation {
        let residual: Vec<f32> =
            p.half_difference.iter().map(|d| crate::lightmap::page::luminance(*d)).collect();
        TexelCorrelation::measure(p.width, p.height, &p.variance, &residual)
    }

    /// The correlation of two texels `(dx, dy)` apart.
    pub fn at(&self, dx: i64, dy: i64) -> f32 {
        self.rho.get(dist(dx, dy)).copied().unwrap_or(self.beyond)
    }

    /// The largest distance at which the correlation is not 0 (`None`: everywhere).
    pub fn reach(&self) -> Option<usize> {
        (self.beyond == 0.0).then(|| self.rho.len() - 1)
    }
}

/// Rounded Euclidean distance of an offset, texels.
fn dist(dx: i64, dy: i64) -> usize {
    (((dx * dx + dy * dy) as f64).sqrt().round()) as usize
}

/// The variance of `sum_i a_i e_i` for texel errors `e_i` of unit variance with the
/// correlation `corr[page]` (a page past the end of `corr`: fully correlated, the bound):
/// `entries` are `(page, x, y, a_i)`, each texel once. Sorted here (so the sum does not depend
/// on the caller's order), then every pair within the correlation's reach. Never negative.
pub fn combined_variance(entries: &mut [(u32, u32, u32, f32)], corr: &[TexelCorrelation]) -> f32 {
    entries.sort_by_key(|a| (a.0, a.2, a.1));
    let full = TexelCorrelation::full();
    let mut v = 0.0f64;
    for (i, &(p, x, y, a)) in entries.iter().enumerate() {
        v += (a as f64) * (a as f64);
        let c = corr.get(p as usize).unwrap_or(&full);
        let reach = c.reach();
        for &(q, x2, y2, b) in &entries[i + 1..] {
            if q != p || reach.is_some_and(|r| (y2 - y) as usize > r) {
                break;
            }
            let (dx, dy) = (x2 as i64 - x as i64, y2 as i64 - y as i64);
            let rho = c.at(dx, dy);
            if rho != 0.0 {
                v += 2.0 * (a as f64) * (b as f64) * rho as f64;
            }
        }
    }
    v.max(0.0) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::trace::sampling::Rng;

    /// White noise, box-filtered over `(2k+1)^2` texels: its correlation at offset `(dx, dy)`
    /// is the overlap of two boxes, `(2k+1-|dx|)(2k+1-|dy|) / (2k+1)^2`.
    fn boxed_noise(w: usize, h: usize, k: i64, seed: u64) -> Vec<f32> {
        let mut rng = Rng::new(seed, 1, 2, 3);
        let white: Vec<f32> = (0..w * h).map(|_| rng.f32() - 0.5).collect();
        let mut out = vec![0.0f32; w * h];
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let mut s = 0.0;
                for dy in -k..=k {
                    for dx in -k..=k {
                        let (xx, yy) =
                            ((x + dx).rem_euclid(w as i64), (y + dy).rem_euclid(h as i64));
                        s += white[(yy * w as i64 + xx) as usize];
                    }
                }
                out[(y * w as i64 + x) as usize] = s;
            }
        }
        out
    }

    #[test]
    fn a_box_filtered_noise_measures_the_boxes_overlap() {
        let (w, h, k) = (256usize, 256usize, 2i64);
        let d = boxed_noise(w, h, k, 7);
        let var = vec![(25.0 / 12.0) as f32; w * h];
        let c = TexelCorrelation::measure(w as u32, h as u32, &var, &d);
        // Along an axis at distance r the overlap is (5 - r) / 5; the rounded-distance bin
        // pools offsets whose overlaps differ (e.g. (1, 1) at 1.41 rounds to 1: 16/25), so
        // compare each bin with the mean overlap of its offsets.
        for r in 1..c.rho.len() {
            let (mut s, mut n) = (0.0f64, 0.0f64);
            for dy in 0..=MAX_LAG as i64 {
                for dx in -(MAX_LAG as i64)..=MAX_LAG as i64 {
                    if (dy > 0 || dx > 0) && dist(dx, dy) == r {
                        let o = ((5 - dx.abs()).max(0) * (5 - dy.abs()).max(0)) as f64 / 25.0;
                        s += o;
                        n += 1.0;
                    }
                }
            }
            let expect = s / n;
            // 65k texels, correlated over 25: a standard error of about 0.02 per bin.
            assert!(
                (c.rho[r] as f64 - expect).abs() < 0.05,
                "lag {r}: {} against {expect}",
                c.rho[r]
            );
        }
        // Boxes 5 apart do not overlap: the sequence ends by lag 7 (diagonal offsets of
        // distance up to 5.66 overlap a little, and noise adds a lag or two).
        assert!(c.rho.len() >= 4 && c.rho.len() <= 9, "{:?}", c.rho);
    }

    #[test]
    fn white_noise_is_independent_and_no_residual_is_the_full_bound() {
        let (w, h) = (128usize, 128usize);
        let d = boxed_noise(w, h, 0, 3);
        let c = TexelCorrelation::measure(w as u32, h as u32, &vec![1.0 / 12.0; w * h], &d);
        assert!(c.rho.iter().skip(1).all(|r| *r < 0.05), "{:?}", c.rho);
        let none =
            TexelCorrelation::measure(w as u32, h as u32, &vec![1.0; w * h], &vec![0.0; w * h]);
        assert_eq!(none, TexelCorrelation::full());
    }

    #[test]
    fn the_combined_variance_is_the_quadratic_form() {
        // Two texels 1 apart with rho 0.5, one 2 apart with rho 0.25, one on another page.
        let c = TexelCorrelation { rho: vec![1.0, 0.5, 0.25], beyond: 0.0 };
        let mut e = vec![(0, 0, 0, 1.0), (0, 1, 0, 2.0), (0, 2, 0, 3.0), (1, 0, 0, 4.0)];
        // 1 + 4 + 9 + 16 + 2 (1*2*0.5 + 2*3*0.5 + 1*3*0.25) = 30 + 2 * 4.75
        let v = combined_variance(&mut e, &[c.clone(), c]);
        assert!((v - 39.5).abs() < 1e-5, "{v}");
        // Full: the square of the sum per page; independent: the sum of squares.
        let mut e = vec![(0, 0, 0, 1.0), (0, 9, 30, 2.0)];
        assert!((combined_variance(&mut e, &[TexelCorrelation::full()]) - 9.0).abs() < 1e-6);
        assert!((combined_variance(&mut e, &[TexelCorrelation::independent()]) - 5.0).abs() < 1e-6);
    }
}

//! The local regressions each à-trous pass fits through its taps, as equivalent kernels: per
//! tap, the factor its value enters the fitted value at the centre with (they sum to 1), so
//! that the same kernel can be applied to either half-buffer, the directional planes and the
//! variances (the cross-filter of `super`).
//!
//! Why a regression rather than a mean: a weighted mean is biased by the light's gradient
//! wherever the weights are lopsided (next to a chart's border, a contact shadow, a stop that
//! cut one side off), and by its curvature everywhere. A first-order fit (a plane through the
//! taps, as NFOR's, Bitterli et al. 2016, but over the tap offsets only) removes the first; a
//! second-order fit (a quadratic in the offsets, the local polynomial regression of
//! statistics, Cleveland and Loader 1996) the second too, at some cost in variance. Measured on
//! the Cornell box (64Ki texels, against a 4096-sample bake at the same layout): with planes
//! the denoised map lost contrast, 0.7% of the light from the brightest quarter of the texels
//! at 64 samples per texel, 0.73% dark over all at 16, 0.46% at 64, 0.26% at 256; with
//! quadratics at every pass +0.02%, +0.02% and 0.00%, and the error over 8 x 8 blocks fell from
//! 1.46% to 1.12% (16 samples), 1.00% to 0.73% (64) and 0.60% to 0.44% (256, where raw is
//! 0.45%), per texel about alike (2.08% -> 2.12%, 1.52% -> 1.51%, 1.14% -> 1.15%).

/// One tap: texel index, weight before the luminance stop, offset in steps along the page's
/// x and y.
pub(super) type Tap = (usize, f32, f32, f32);

/// The local regression each à-trous pass fits through its taps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum FitOrder {
    /// A plane in the tap offsets (`first_order_weights`).
    Plane,
    /// A quadratic in the tap offsets (`second_order_weights`; the default).
    Quadratic,
}

/// The most taps a pass fits through (the 5 x 5 grid).
pub(super) const MAX_TAPS: usize = 25;

/// Per-tap factors of one fit, `len` of them used (no allocation per texel and pass: the
/// denoiser computes two or four of these for every texel of every pass).
pub(super) type Kernel = [f32; MAX_TAPS];

impl FitOrder {
    /// The fit's equivalent kernel at the centre for taps `taps` with weights `w` (at most
    /// [`MAX_TAPS`] of each; entries past `taps.len()` are zero).
    pub(super) fn weights(self, taps: &[Tap], w: &[f32]) -> Kernel {
        match self {
            FitOrder::Plane => first_order_weights(taps, w),
            FitOrder::Quadratic => second_order_weights(taps, w),
        }
    }
}

/// The equivalent kernel of a weighted first-order (planar) fit at the centre: per tap, the
/// factor its value enters the fitted intercept with (they sum to 1). A weighted mean is
/// biased wherever the light has a gradient and the weights are lopsided (next to a chart's
/// border, a contact shadow, a stop that cut one side off); a plane through the taps is not.
/// Where the taps do not span a plane (fewer than three, or collinear), it is the weighted mean.
pub(super) fn first_order_weights(taps: &[Tap], w: &[f32]) -> Kernel {
    let mut m = [[0.0f64; 3]; 3];
    let mut sw = 0.0f64;
    for (&(_, _, x, y), &wi) in taps.iter().zip(w) {
        let r = [1.0, x as f64, y as f64];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += wi as f64 * r[i] * r[j];
            }
        }
        sw += wi as f64;
    }
    let mut out = [0.0f32; MAX_TAPS];
    // The first row of M^-1 by cofactors; a determinant that is small against the spread of
    // the taps means a degenerate fit.
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    if !(sw > 0.0) || !(det > 1e-6 * sw * sw * sw) {
        for (o, wi) in out.iter_mut().zip(w) {
            *o = (*wi as f64 / sw) as f32;
        }
        return out;
    }
    let row = [c00 / det, c01 / det, c02 / det];
    for (o, (&(_, _, x, y), &wi)) in out.iter_mut().zip(taps.iter().zip(w)) {
        *o = (wi as f64 * (row[0] + row[1] * x as f64 + row[2] * y as f64)) as f32;
    }
    out
}

/// The equivalent kernel of a weighted second-order fit at the centre (`1, a, b, a^2, a b,
/// b^2` in the taps' offsets), or the first-order one (see [`first_order_weights`]) where the
/// taps do not determine a quadratic (fewer than six, or all on a line or conic through the
/// 5 x 5 grid: a chart border that leaves one row or column).
pub(super) fn second_order_weights(taps: &[Tap], w: &[f32]) -> Kernel {
    const K: usize = 6;
    let basis = |x: f64, y: f64| [1.0, x, y, x * x, x * y, y * y];
    // The moment matrix from its 15 distinct moments `sum w a^i b^j` (i + j <= 4): the
    // offsets are small integers (|a|, |b| <= 4), so every product `w a^i b^j` of an f32
    // weight is exact in f64, and each entry `sum w r_i r_j` is its moment summed in the same
    // tap order, bit for bit: 14 products and 15 sums per tap instead of 27 and 21. Counted
    // by callgrind on the Cornell box at 16Ki texels (4 samples per texel, one thread), the
    // fits' instructions fell from 525M to 434M, the denoiser's about 4%, with the light maps
    // the same bit for bit.
    // Moments by degree, then by falling power of `a`: 1; a, b; a^2, ab, b^2; a^3, ...
    const fn moment(i: usize, j: usize) -> usize {
        (i + j) * (i + j + 1) / 2 + j
    }
    // The exponents of `a` and `b` in each basis function.
    const EXP: [(usize, usize); K] = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)];
    let mut mom = [0.0f64; 15];
    for (&(_, _, x, y), &wi) in taps.iter().zip(w) {
        let (a, b, w1) = (x as f64, y as f64, wi as f64);
        let (wa, wb) = (w1 * a, w1 * b);
        let (waa, wab, wbb) = (wa * a, wa * b, wb * b);
        let (waaa, waab, wabb, wbbb) = (waa * a, waa * b, wab * b, wbb * b);
        let terms = [
            w1,
            wa,
            wb,
            waa,
            wab,
            wbb,
            waaa,
            waab,
            wabb,
            wbbb,
            waaa * a,
            waaa * b,
            waab * b,
            wabb * b,
            wbbb * b,
        ];
        for (m, t) in mom.iter_mut().zip(terms) {
            *m += t;
        }
    }
    let mut m = [[0.0f64; K]; K];
    for i in 0..K {
        for j in 0..K {
            m[i][j] = mom[moment(EXP[i].0 + EXP[j].0, EXP[i].1 + EXP[j].1)];
        }
    }
    // The intercept's row of M^-1 (M is symmetric): solve M z = e0 by Gauss-Jordan
    // elimination with partial pivoting; a pivot small against M's diagonal means a
    // degenerate fit.
    let scale = (0..K).map(|i| m[i][i].abs()).fold(0.0, f64::max);
    let mut z = [0.0f64; K];
    z[0] = 1.0;
    for c in 0..K {
        let Some(piv) = (c..K).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs())) else {
            return first_order_weights(taps, w);
        };
        if !(m[piv][c].abs() > 1e-9 * scale) {
            return first_order_weights(taps, w);
        }
        m.swap(c, piv);
        z.swap(c, piv);
        for i in 0..K {
            if i != c {
                let f = m[i][c] / m[c][c];
                for j in c..K {
                    m[i][j] -= f * m[c][j];
                }
                z[i] -= f * z[c];
            }
        }
    }
    for c in 0..K {
        z[c] /= m[c][c];
    }
    let mut out = [0.0f32; MAX_TAPS];
    for (o, (&(_, _, x, y), &wi)) in out.iter_mut().zip(taps.iter().zip(w)) {
        let r = basis(x as f64, y as f64);
        *o = (wi as f64 * (0..K).map(|i| z[i] * r[i]).sum::<f64>()) as f32;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Taps on the 5 x 5 grid with the B3 kernel's weights, `keep` choosing which.
    fn grid(keep: impl Fn(i32, i32) -> bool) -> (Vec<Tap>, Vec<f32>) {
        let b3 = [1.0 / 16.0, 0.25, 0.375, 0.25, 1.0 / 16.0];
        let mut taps = Vec::new();
        let mut w = Vec::new();
        for b in -2..=2i32 {
            for a in -2..=2i32 {
                if keep(a, b) {
                    taps.push((taps.len(), 0.0, a as f32, b as f32));
                    w.push(b3[(a + 2) as usize] * b3[(b + 2) as usize]);
                }
            }
        }
        (taps, w)
    }

    fn apply(taps: &[Tap], l: &[f32], f: impl Fn(f32, f32) -> f32) -> f32 {
        taps.iter().zip(l).map(|(&(_, _, x, y), &k)| k * f(x, y)).sum()
    }

    #[test]
    fn the_kernels_reproduce_the_polynomials_of_their_order_even_one_sided() {
        // A chart border: only the taps with a >= 0 (15 of 25), and a corner (9 of 25).
        let quad =
            |x: f32, y: f32| 1.0 + 0.3 * x - 0.2 * y + 0.05 * x * x + 0.04 * x * y - 0.03 * y * y;
        let plane = |x: f32, y: f32| 1.0 + 0.3 * x - 0.2 * y;
        for (name, keep) in [
            ("full", &(|_: i32, _: i32| true) as &dyn Fn(i32, i32) -> bool),
            ("half", &|a: i32, _: i32| a >= 0),
            ("corner", &|a: i32, b: i32| a >= 0 && b >= 0),
        ] {
            let (taps, w) = grid(keep);
            let (l1, l2) = (first_order_weights(&taps, &w), second_order_weights(&taps, &w));
            assert!(
                (l1.iter().sum::<f32>() - 1.0).abs() < 1e-5
                    && (l2.iter().sum::<f32>() - 1.0).abs() < 1e-5,
                "{name}: kernels must sum to 1"
            );
            assert!(
                (apply(&taps, &l1, plane) - 1.0).abs() < 1e-5,
                "{name}: the first-order fit reproduces a plane"
            );
            assert!(
                (apply(&taps, &l2, quad) - 1.0).abs() < 1e-4,
                "{name}: the second-order fit reproduces a quadratic: {}",
                apply(&taps, &l2, quad)
            );
            // The plane misses a quadratic's curvature where the taps are lopsided.
            if name != "full" {
                assert!(
                    (apply(&taps, &l1, quad) - 1.0).abs() > 1e-2,
                    "{name}: {}",
                    apply(&taps, &l1, quad)
                );
            }
        }
    }

    #[test]
    fn a_degenerate_quadratic_falls_back_to_the_plane() {
        // One column and one row of taps (a cross) do not determine the x y term.
        let (taps, w) = grid(|a, b| a == 0 || b == 0);
        assert_eq!(second_order_weights(&taps, &w), first_order_weights(&taps, &w));
    }
}

//! A light-map page: the texel arrays that the integrator produces and that the denoiser,
//! dilation, seam stitching, the palette and the output consume, and the bilinear reads that
//! every later stage (radiosity gathering, detail, rendering) shares.
//!
//! A texel stores irradiance / pi (linear HDR) in `value`; the other arrays describe how far
//! that value can be trusted.

use glam::{Vec2, Vec3};

/// One solved light-map page.
#[derive(Clone, Debug, PartialEq)]
pub struct PageResult {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// Irradiance / pi per texel (linear), zero where not covered.
    pub value: Vec<Vec3>,
    /// Estimated variance of each texel's mean (luminance), for the noise estimate.
    pub variance: Vec<f32>,
    /// Texels with samples.
    pub covered: Vec<bool>,
    /// Covered texels whose every sample point lies inside or under geometry.
    pub invalid: Vec<bool>,
    /// Samples taken per texel (differs between texels under adaptive sampling).
    pub samples: Vec<u32>,
    /// Mean squared difference between the light map read back bilinearly at each of a
    /// texel's sample points (its 2x2 strata) and that point's own mean, beyond what noise
    /// explains: the lighting inside the texel that a light map of this density cannot show
    /// (luminance of irradiance / pi, squared). The resolution bias of the bake, as its noise
    /// is `variance`. Direct light only under the radiosity solver (bounces are smooth).
    pub detail: Vec<f32>,
    /// Half the difference of the means of the texel's two independent half-buffers (its
    /// samples split in two, see `integrator::texel::half_of`), RGB: an estimate of the mean's
    /// own error that is independent of the mean, which the denoiser filters alongside the
    /// value to estimate its residual error. Zero where a texel has fewer than two samples.
    pub half_difference: Vec<Vec3>,
    /// What the sub-texel probe saw on this page, when it ran ([`crate::integrator::ProbeStats`]).
    pub probe: Option<crate::integrator::ProbeStats>,
    /// Directional data beside `value`, when the bake stores it ([`crate::lightmap::directional`]):
    /// denoised, dilated and repacked with `value`.
    pub directional: Option<crate::lightmap::directional::DirectionalPage>,
    /// The part of `value` that punctual lights (point, spot, directional) give at the texel's
    /// own sample points, when the path solver keeps it apart for the denoiser (which filters
    /// only the rest); the bake drops it after denoising, so later stages never see it.
    pub punctual: Option<PunctualPart>,
}

/// The part of a page's texels that punctual lights give at their own sample points: a
/// delta light's shadow at a fixed point has no noise (only the sun disc and stochastic
/// opacity add any), so its sharp edges (a sun pattern through blinds, a contact shadow) are
/// resolved exactly by the raw texels, and any filtering could only blur them.
#[derive(Clone, Debug, PartialEq)]
pub struct PunctualPart {
    /// Irradiance / pi per texel from punctual lights, linear; at most `value`.
    pub value: Vec<Vec3>,
    /// Half the difference of its two half-buffer means (as [`PageResult::half_difference`]).
    pub half_difference: Vec<Vec3>,
    /// The same lights' part of each directional plane ([`PageResult::directional`], in its
    /// accumulated form), `planes[k][texel]`; empty without directional data. Noise-free
    /// like `value`, and left unfiltered with it: the planes carry a grazing light's
    /// direction across its own shadow and cone edges, which the filter, whose weights see only
    /// the rest of the light, would otherwise blur.
    pub planes: Vec<Vec<Vec3>>,
}

impl PunctualPart {
    /// `n` zero texels, with `planes` zero directional planes.
    pub fn zeros(n: usize, planes: usize) -> PunctualPart {
        PunctualPart {
            value: vec![Vec3::ZERO; n],
            half_difference: vec![Vec3::ZERO; n],
            planes: vec![vec![Vec3::ZERO; n]; planes],
        }
    }
}

/// `x^2`, saturated at `f32::MAX`: the variances of texels brighter than 1.8e19 (a light of
/// 1e30 W/sr) are then underestimated rather than infinite, which would turn the denoiser's
/// weights and the report's noise into NaN.
pub fn square_saturating(x: f32) -> f32 {
    ((x as f64) * (x as f64)).min(f32::MAX as f64) as f32
}

impl PageResult {
    /// A page of `width x height` texels, all zero and uncovered.
    pub fn empty(width: u32, height: u32) -> PageResult {
        let k = (width * height) as usize;
        PageResult {
            width,
            height,
            value: vec![Vec3::ZERO; k],
            variance: vec![0.0; k],
            covered: vec![false; k],
            invalid: vec![false; k],
            samples: vec![0; k],
            detail: vec![0.0; k],
            half_difference: vec![Vec3::ZERO; k],
            probe: None,
            directional: None,
            punctual: None,
        }
    }

    /// Whether texel `i` has samples and is not invalid: the texels later stages may read.
    pub fn valid(&self, i: usize) -> bool {
        self.covered[i] && !self.invalid[i]
    }

    /// Over valid texels: the sum of `sqrt(var(i))` and the sum of luminances.
    pub fn sums(&self, var: impl Fn(usize) -> f32) -> (f64, f64) {
        let (mut s, mut m) = (0.0f64, 0.0f64);
        for i in 0..self.value.len() {
            if self.valid(i) {
                s += (var(i) as f64).max(0.0).sqrt();
                m += luminance(self.value[i]) as f64;
            }
        }
        (s, m)
    }

    /// The predicted relative L1 error of the page's texels from their own noise:
    /// `sqrt(2/pi) sum sigma_i / sum mu_i` over valid texels (the mean absolute deviation of a
    /// Gaussian is `sqrt(2/pi) sigma`; weighting by the texel values matches the relative L1
    /// of a render, which sums absolute errors over the image and divides by its sum).
    pub fn noise(&self) -> f64 {
        let (s, m) = self.sums(|i| self.variance[i]);
        if m > 0.0 {
            (2.0 / std::f64::consts::PI).sqrt() * s / m
        } else {
            0.0
        }
    }
}

/// Rec. 709 luminance of linear RGB.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// The bilinear footprint at texel coordinates `uv` of a `w x h` page (texel centres at +0.5,
/// clamped to the edge): the two columns, the two rows and the weights of the second ones.
fn bilinear_footprint(w: u32, h: u32, uv: Vec2) -> ([u32; 2], [u32; 2], Vec2) {
    let x = (uv.x - 0.5).clamp(0.0, w as f32 - 1.0);
    let y = (uv.y - 0.5).clamp(0.0, h as f32 - 1.0);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    ([x0, (x0 + 1).min(w - 1)], [y0, (y0 + 1).min(h - 1)], Vec2::new(x - x0 as f32, y - y0 as f32))
}

/// Bilinear read of a dilated page at texel coordinates (texel centres at +0.5).
pub fn bilinear(v: &[Vec3], w: u32, h: u32, uv: Vec2) -> Vec3 {
    let ([x0, x1], [y0, y1], f) = bilinear_footprint(w, h, uv);
    let at = |x: u32, y: u32| v[(y * w + x) as usize];
    at(x0, y0).lerp(at(x1, y0), f.x).lerp(at(x0, y1).lerp(at(x1, y1), f.x), f.y)
}

/// The four texels (indices into the page) and weights that [`bilinear`] blends at `uv`.
pub fn bilinear_taps(w: u32, h: u32, uv: Vec2) -> [(u32, f32); 4] {
    let ([x0, x1], [y0, y1], f) = bilinear_footprint(w, h, uv);
    [
        (y0 * w + x0, (1.0 - f.x) * (1.0 - f.y)),
        (y0 * w + x1, f.x * (1.0 - f.y)),
        (y1 * w + x0, (1.0 - f.x) * f.y),
        (y1 * w + x1, f.x * f.y),
    ]
}

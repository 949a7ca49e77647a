//! The bake's predicted error, by its parts: what `report.json`'s `predicted_error`, the batch
//! summary and the density advice read (the render-space prediction is
//! [`crate::render::render_noise`]).

use crate::bake::BakeResult;

/// A predicted relative L1 error of light-map texels against the converged truth, by its
/// parts ([`BakeResult::predicted_error`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PredictedError {
    /// From the texels' noise (the denoised residual when the denoiser ran).
    pub noise: f64,
    /// From the light maps' resolution (their bilinear miss at the texels' sample points).
    pub resolution: f64,
    /// Both, combined per texel (not the sum of the parts: they add in variance).
    pub total: f64,
}

impl PredictedError {
    fn from_sums(k: f64, s: [f64; 4]) -> PredictedError {
        if s[3] > 0.0 {
            PredictedError {
                noise: k * s[0] / s[3],
                resolution: k * s[1] / s[3],
                total: k * s[2] / s[3],
            }
        } else {
            PredictedError::default()
        }
    }

    /// The `--texels-per-unit` at which the resolution part would fall to the noise part,
    /// when resolution dominates a total above 2%. `exponent` is how the resolution part
    /// falls with the texel size (a doubling of the density divides it by `2^exponent`:
    /// [`BakeResult::resolution_exponent`]), so the density scales by
    /// `(resolution / noise)^(1 / exponent)`. `None` when the advice does not apply.
    pub fn density_advice(&self, texels_per_unit: f32, exponent: f64) -> Option<f32> {
        (self.total > 0.02 && self.resolution > self.noise && self.noise > 0.0 && exponent > 0.0)
            .then(|| texels_per_unit * (self.resolution / self.noise).powf(1.0 / exponent) as f32)
    }
}

/// How the resolution part falls with the density: a doubling of the texels per metre divides
/// it by `2^exponent` (`report.json`'s `predicted_error.resolution_exponent`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ResolutionExponent {
    /// The exponent of the texel size.
    pub exponent: f64,
    /// Its standard error from the probed texels; `None` when only a bound was measured (the
    /// finer level's miss lost in its noise) or nothing was.
    pub standard_error: Option<f64>,
    /// Whether the probe measured it (else [`ASSUMED_EXPONENT`]).
    pub measured: bool,
}

/// The exponent the density advice and the density steps assume when the probe measured too
/// little detail to say: a sharp edge's (the RMS miss that `detail` is falls as the square root
/// of the texel size there), about the median of what the probe and the bakes' own resolution
/// parts show on the bundled scenes and the breakfast room (0.26-0.54 where the probe measured;
/// docs/results/exponent.md). Assuming linear, as before the probe measured it, advised too little
/// density wherever detail was not a smooth gradient.
pub const ASSUMED_EXPONENT: f64 = 0.5;

impl BakeResult {
    /// How the resolution part falls with the density, as the sub-texel probe measured it
    /// over every page ([`crate::integrator::ProbeStats::resolution_exponent`], its sums
    /// pooled); [`ASSUMED_EXPONENT`] with `measured = false` where the probe did not run or
    /// saw too little detail.
    pub fn resolution_exponent(&self) -> ResolutionExponent {
        let pooled = crate::integrator::ProbeStats::pooled(
            self.pages.iter().filter_map(|p| p.probe.as_ref()),
        );
        match pooled.resolution_exponent() {
            Some((exponent, se)) => ResolutionExponent {
                exponent,
                standard_error: se.is_finite().then_some(se),
                measured: true,
            },
            None => ResolutionExponent {
                exponent: ASSUMED_EXPONENT,
                standard_error: None,
                measured: false,
            },
        }
    }

    /// The predicted relative L1 error of the light maps, per page and for the whole bake,
    /// by its parts: `noise` from the texels' variances (after denoising, the residual the
    /// half-buffers measure), `resolution` from their `detail` (the bilinear miss at their own
    /// sample points), and `total` from both per texel, `sqrt(2/pi) sum sqrt(var_i +
    /// detail_i) / sum mu_i` over valid texels (the two are independent, so their variances
    /// add).
    pub fn predicted_error(&self) -> (Vec<PredictedError>, PredictedError) {
        let k = (2.0 / std::f64::consts::PI).sqrt();
        let mut all = [0.0f64; 4];
        let pages = self
            .pages
            .iter()
            .map(|p| {
                let mut s = [0.0f64; 4];
                for i in 0..p.value.len() {
                    if p.valid(i) {
                        let (v, d) = (
                            p.variance[i].max(0.0) as f64,
                            p.detail.get(i).copied().unwrap_or(0.0).max(0.0) as f64,
                        );
                        s[0] += v.sqrt();
                        s[1] += d.sqrt();
                        s[2] += (v + d).sqrt();
                        s[3] += crate::lightmap::page::luminance(p.value[i]) as f64;
                    }
                }
                for j in 0..4 {
                    all[j] += s[j];
                }
                PredictedError::from_sums(k, s)
            })
            .collect();
        (pages, PredictedError::from_sums(k, all))
    }
}

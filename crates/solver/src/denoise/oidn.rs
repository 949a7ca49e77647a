//! `--denoise oidn`: Open Image Denoise's `RTLightmap` filter as the second denoiser, on the
//! dilated page (it reads every texel), with the built-in filter's rules where they apply: both
//! half-buffers are filtered on their own, so their difference measures the residual, and the
//! punctual lights' part of each texel is left unfiltered.

use super::DenoiseStats;
use crate::page::{luminance, PageResult};
use glam::Vec3;

/// `--denoise oidn`: Open Image Denoise's `RTLightmap` filter on each page, after dilation
/// (it reads every texel), on what is left of each texel after its punctual part
/// ([`crate::page::PunctualPart`], unfiltered and added back). Both half-buffers are dilated and filtered on their own, and the
/// page is their mean, so that, as for [`denoise`], half their difference measures the error
/// that is left (its square averaged over the valid texels of the 3x3 atlas neighbourhood
/// becomes the texel's variance). Errors from OIDN, or a build without the `oidn` feature, are
/// reported as [`SolverError::Unsupported`].
pub fn oidn_pages(pages: &mut [PageResult], rings: u32) -> Result<Vec<DenoiseStats>, crate::SolverError> {
    let mut out = Vec::with_capacity(pages.len());
    for r in pages.iter_mut() {
        let noise_before = r.noise();
        let n = r.value.len();
        if !(0..n).any(|i| r.valid(i)) {
            r.punctual = None;
            out.push(DenoiseStats { noise_before, noise_after: noise_before, ..Default::default() });
            continue;
        }
        // The punctual part, where the solver kept it apart, is not filtered (as in
        // [`denoise`]): OIDN sees the rest, dilated on its own, and each half gets its own
        // punctual half back (the padding the dilated punctual value).
        let punctual = r.punctual.take().filter(|p| p.value.len() == n);
        let kept_padding = punctual.as_ref().map(|p| crate::dilate::dilated_values(r, &p.value, rings));
        let mut halves: Vec<Vec<Vec3>> = Vec::with_capacity(2);
        for sign in [1.0f32, -1.0] {
            let kept = |i: usize| punctual.as_ref().map_or(Vec3::ZERO, |p| p.value[i] + sign * p.half_difference[i]);
            let mut h = r.clone();
            for i in 0..n {
                if r.valid(i) {
                    h.value[i] = (r.value[i] + sign * r.half_difference[i] - kept(i)).max(Vec3::ZERO);
                }
            }
            let mut flat: Vec<f32> = crate::dilate::dilated(&h, rings).iter().flat_map(|v| v.to_array()).collect();
            lightbake_oidn::denoise_lightmap(r.width, r.height, &mut flat).map_err(|e| crate::SolverError::Unsupported(e.to_string()))?;
            halves.push(
                flat.chunks_exact(3)
                    .enumerate()
                    .map(|(i, c)| {
                        let back = if r.valid(i) { kept(i) } else { kept_padding.as_ref().map_or(Vec3::ZERO, |k| k[i]) };
                        Vec3::new(c[0], c[1], c[2]).max(Vec3::ZERO) + back
                    })
                    .collect(),
            );
        }
        let input = r.value.clone();
        let diff: Vec<Vec3> = halves[0].iter().zip(&halves[1]).map(|(a, b)| 0.5 * (*a - *b)).collect();
        let (w, h) = (r.width as i64, r.height as i64);
        let (mut change, mut base) = (0.0f64, 0.0f64);
        for i in 0..n {
            r.value[i] = 0.5 * (halves[0][i] + halves[1][i]);
            if !r.valid(i) {
                continue;
            }
            let (x, y) = (i as i64 % w, i as i64 / w);
            let (mut s, mut k) = (0.0f32, 0u32);
            for yy in (y - 1).max(0)..=(y + 1).min(h - 1) {
                for xx in (x - 1).max(0)..=(x + 1).min(w - 1) {
                    let j = (yy * w + xx) as usize;
                    if r.valid(j) {
                        s += crate::page::square_saturating(luminance(diff[j]));
                        k += 1;
                    }
                }
            }
            r.variance[i] = (s / k.max(1) as f32).min(f32::MAX);
            r.half_difference[i] = diff[i];
            change += (luminance(r.value[i]) - luminance(input[i])).abs() as f64;
            base += luminance(input[i]) as f64;
        }
        out.push(DenoiseStats { mean_abs_change: if base > 0.0 { change / base } else { 0.0 }, noise_before, noise_after: r.noise(), ..Default::default() });
    }
    Ok(out)
}

//! `--denoise oidn`: Open Image Denoise's `RTLightmap` filter as the second denoiser, on the
//! dilated page (it reads every texel), with the built-in filter's rules where they apply: both
//! half-buffers are filtered on their own, so their difference measures the residual, and the
//! punctual lights' part of each texel is left unfiltered. The directional planes are filtered
//! too ([`denoise_planes`]): SH's band 0 as a light map, its band 1 normalised by band 0 in
//! `RTLightmap`'s directional mode, and the dominant direction's weight plane as a light map.

use super::DenoiseStats;
use crate::lightmap::directional::Directional;
use crate::lightmap::page::{luminance, PageResult, PunctualPart};
use glam::Vec3;

fn oidn_error(e: lightbake_oidn::OidnError) -> crate::SolverError {
    crate::SolverError::Unsupported(e.to_string())
}

/// Runs `RTLightmap` on per-texel RGB values (HDR, or with `directional` normalised
/// coefficients in [-1, 1]).
fn filter(r: &PageResult, v: &[Vec3], directional: bool) -> Result<Vec<Vec3>, crate::SolverError> {
    let mut flat: Vec<f32> = v.iter().flat_map(|c| c.to_array()).collect();
    if directional {
        lightbake_oidn::denoise_directional(r.width, r.height, &mut flat).map_err(oidn_error)?;
    } else {
        lightbake_oidn::denoise_lightmap(r.width, r.height, &mut flat).map_err(oidn_error)?;
    }
    Ok(flat.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
}

/// The page's directional planes through OIDN, or `None` without planes. As the value, each
/// plane less its punctual part (unfiltered, added back; dilated for the padding) is dilated
/// and filtered. SH (`a`, `b_x`, `b_y`, `b_z`): `a` as a light map; each `b_k` normalised per
/// channel to `b_k / 2a` (in [-1, 1] for any non-negative radiance over the hemisphere, since
/// `|b_k| <= 2a`; clamped, 0 where `a` is 0) in `RTLightmap`'s directional mode, and scaled
/// back by the filtered `2a`. Dominant: the weight plane (every contribution's luminance)
/// as a light map; the direction plane is the punctual lights' alone, which has no noise to
/// filter.
pub(crate) fn denoise_planes(
    r: &PageResult,
    kept: Option<&PunctualPart>,
    rings: u32,
) -> Result<Option<Vec<Vec<Vec3>>>, crate::SolverError> {
    let Some(d) = r.directional.as_ref() else { return Ok(None) };
    let n = r.value.len();
    let kept_plane = |k: usize| kept.and_then(|p| p.planes.get(k)).filter(|pl| pl.len() == n);
    // Per plane: the part to filter (dilated) and the part to add back (dilated likewise).
    let mut part: Vec<Vec<Vec3>> = Vec::with_capacity(d.planes.len());
    let mut back: Vec<Vec<Vec3>> = Vec::with_capacity(d.planes.len());
    for (k, pl) in d.planes.iter().enumerate() {
        let kp = kept_plane(k);
        let p: Vec<Vec3> = (0..n)
            .map(
                |i| if r.valid(i) { pl[i] - kp.map_or(Vec3::ZERO, |kp| kp[i]) } else { Vec3::ZERO },
            )
            .collect();
        part.push(crate::lightmap::dilate::dilated_values(r, &p, rings));
        back.push(kp.map_or_else(
            || vec![Vec3::ZERO; n],
            |kp| crate::lightmap::dilate::dilated_values(r, kp, rings),
        ));
    }
    match d.mode {
        Directional::Sh if part.len() == 4 => {
            let a: Vec<Vec3> = part[0].iter().map(|v| v.max(Vec3::ZERO)).collect();
            let a_f: Vec<Vec3> =
                filter(r, &a, false)?.into_iter().map(|v| v.max(Vec3::ZERO)).collect();
            for bk in part.iter_mut().skip(1) {
                let norm: Vec<Vec3> = bk
                    .iter()
                    .zip(&a)
                    .map(|(b, a)| {
                        Vec3::select(
                            a.cmpgt(Vec3::ZERO),
                            (*b / (2.0 * *a)).clamp(Vec3::NEG_ONE, Vec3::ONE),
                            Vec3::ZERO,
                        )
                    })
                    .map(|v| if v.is_finite() { v } else { Vec3::ZERO })
                    .collect();
                let f = filter(r, &norm, true)?;
                *bk = f
                    .iter()
                    .zip(&a_f)
                    .map(|(c, a)| c.clamp(Vec3::NEG_ONE, Vec3::ONE) * 2.0 * *a)
                    .collect();
            }
            part[0] = a_f;
        }
        Directional::Dominant if part.len() == 2 => {
            // (sum of weights, 0, 0): the scalar filtered in all three channels.
            let w: Vec<Vec3> = part[1].iter().map(|v| Vec3::splat(v.x.max(0.0))).collect();
            part[1] = filter(r, &w, false)?
                .into_iter()
                .map(|v| Vec3::new(v.x.max(0.0), 0.0, 0.0))
                .collect();
        }
        _ => return Ok(None),
    }
    Ok(Some(
        part.into_iter()
            .zip(back)
            .map(|(p, b)| p.into_iter().zip(b).map(|(p, b)| p + b).collect())
            .collect(),
    ))
}

/// `--denoise oidn`: Open Image Denoise's `RTLightmap` filter on each page, after dilation
/// (it reads every texel), on what is left of each texel after its punctual part
/// ([`crate::lightmap::page::PunctualPart`], unfiltered and added back). Both half-buffers are dilated and filtered on their own, and the
/// page is their mean, so that, as for [`denoise`], half their difference measures the error
/// that is left (its square averaged over the valid texels of the 3x3 atlas neighbourhood
/// becomes the texel's variance). Errors from OIDN, or a build without the `oidn` feature, are
/// reported as [`SolverError::Unsupported`].
pub fn oidn_pages(
    pages: &mut [PageResult],
    rings: u32,
) -> Result<Vec<DenoiseStats>, crate::SolverError> {
    let mut out = Vec::with_capacity(pages.len());
    for r in pages.iter_mut() {
        let noise_before = r.noise();
        let n = r.value.len();
        if !(0..n).any(|i| r.valid(i)) {
            r.punctual = None;
            out.push(DenoiseStats {
                noise_before,
                noise_after: noise_before,
                ..Default::default()
            });
            continue;
        }
        // The punctual part, where the solver kept it apart, is not filtered (as in
        // [`denoise`]): OIDN sees the rest, dilated on its own, and each half gets its own
        // punctual half back (the padding the dilated punctual value).
        let punctual = r.punctual.take().filter(|p| p.value.len() == n);
        let kept_padding =
            punctual.as_ref().map(|p| crate::lightmap::dilate::dilated_values(r, &p.value, rings));
        let mut halves: Vec<Vec<Vec3>> = Vec::with_capacity(2);
        for sign in [1.0f32, -1.0] {
            let kept = |i: usize| {
                punctual.as_ref().map_or(Vec3::ZERO, |p| p.value[i] + sign * p.half_difference[i])
            };
            let mut h = r.clone();
            for i in 0..n {
                if r.valid(i) {
                    h.value[i] =
                        (r.value[i] + sign * r.half_difference[i] - kept(i)).max(Vec3::ZERO);
                }
            }
            let f = filter(r, &crate::lightmap::dilate::dilated(&h, rings), false)?;
            halves.push(
                f.into_iter()
                    .enumerate()
                    .map(|(i, c)| {
                        let back = if r.valid(i) {
                            kept(i)
                        } else {
                            kept_padding.as_ref().map_or(Vec3::ZERO, |k| k[i])
                        };
                        c.max(Vec3::ZERO) + back
                    })
                    .collect(),
            );
        }
        if let Some(planes) = denoise_planes(r, punctual.as_ref(), rings)? {
            if let Some(d) = r.directional.as_mut() {
                d.planes = planes;
            }
        }
        let input = r.value.clone();
        let diff: Vec<Vec3> =
            halves[0].iter().zip(&halves[1]).map(|(a, b)| 0.5 * (*a - *b)).collect();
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
                        s += crate::lightmap::page::square_saturating(luminance(diff[j]));
                        k += 1;
                    }
                }
            }
            r.variance[i] = (s / k.max(1) as f32).min(f32::MAX);
            r.half_difference[i] = diff[i];
            change += (luminance(r.value[i]) - luminance(input[i])).abs() as f64;
            base += luminance(input[i]) as f64;
        }
        out.push(DenoiseStats {
            mean_abs_change: if base > 0.0 { change / base } else { 0.0 },
            noise_before,
            noise_after: r.noise(),
            ..Default::default()
        });
    }
    Ok(out)
}

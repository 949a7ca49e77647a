//! Radiosity gathering bounces over the light maps of the previous bounce.

use super::{variance_of_mean, Ctx, Hooks, RayCounts, SolveSettings};
use crate::lightmap::page::{bilinear, luminance, PageResult};
use crate::lightmap::raster::PageTexels;
use crate::trace::sampling::Rng;
use crate::SolverError;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

pub(super) fn radiosity(
    ctx: &Ctx,
    texels: &[PageTexels],
    pages: &mut [PageResult],
    st: &SolveSettings,
    max_bounces: u32,
    hooks: &Hooks,
) -> Result<(u32, RayCounts), SolverError> {
    let energy = |ps: &[PageResult]| -> f64 {
        ps.iter().flat_map(|p| p.value.iter()).map(|v| luminance(*v) as f64).sum()
    };
    let e0 = energy(pages).max(1e-30);
    let mut prev: Vec<Vec<Vec3>> =
        pages.iter().map(|p| crate::lightmap::dilate::dilated(p, 4)).collect();
    let mut counts = RayCounts::default();
    let mut done = 0;
    let rows: u64 = texels.iter().map(|p| p.height as u64).sum();
    for k in 1..=max_bounces {
        // The loop may stop before the cap (converged), so each bounce is a stage of its own.
        hooks.progress.begin(&format!("bounce {k}"), rows, "rows");
        let mut bounce: Vec<Vec<Vec3>> = Vec::new();
        for (pi, page) in texels.iter().enumerate() {
            let w = page.width as usize;
            let rows: Vec<(Vec<(Vec3, f32, Vec3)>, u64, u64)> = (0..page.height as usize)
                .into_par_iter()
                .map(|y| {
                    if hooks.cancel.load(Ordering::Relaxed) {
                        return (Vec::new(), 0, 0);
                    }
                    let mut rays = 0u64;
                    let mut bad = 0u64;
                    let row = (0..w)
                        .map(|x| {
                            let i = y * w + x;
                            let samples = page.texel(i);
                            if samples.is_empty() || pages[pi].invalid[i] {
                                return (Vec3::ZERO, 0.0, Vec3::ZERO);
                            }
                            let mut rng = Rng::new(st.seed, pi as u64, i as u64, k as u64);
                            let mut sum = Vec3::ZERO;
                            let mut half = [Vec3::ZERO; 2];
                            let mut sq = 0.0f64;
                            let n = st.samples.max(1);
                            for j in 0..n as usize {
                                let smp = samples[j % samples.len()];
                                let ng = ctx.s.tris[smp.triangle as usize].ng;
                                let sp = ctx.s.point(smp.triangle, smp.b[0], smp.b[1], -ng);
                                // The same lobe as the path tracer's.
                                let dir = sp.sample_lobe(rng.vec2(), ctx.s.lobe);
                                if sp.lobe_cos(dir, ctx.s.lobe) <= 0.0 {
                                    continue;
                                }
                                rays += 1;
                                let (hit, tint) = ctx.s.trace(
                                    ctx.s.offset(sp.p, sp.ng, sp.triangle),
                                    dir,
                                    &mut rng,
                                );
                                let Some(h) = hit else { continue };
                                let hp = ctx.s.point(h.triangle, h.uv[0], h.uv[1], dir);
                                if !ctx.s.lit_side(&hp) {
                                    continue;
                                }
                                let d = &ctx.s.tris[h.triangle as usize];
                                let Some((hpage, uv)) = d.lm else { continue };
                                let b = [1.0 - h.uv[0] - h.uv[1], h.uv[0], h.uv[1]];
                                let luv = uv[0] * b[0] + uv[1] * b[1] + uv[2] * b[2];
                                let pr = &pages[hpage as usize];
                                let lm = bilinear(&prev[hpage as usize], pr.width, pr.height, luv);
                                let v = super::finite_or_counted(
                                    tint * ctx.s.albedo(h.triangle, hp.uv0) * lm,
                                    &mut bad,
                                );
                                sum += v;
                                half[super::texel::half_of(j, samples.len())] += v;
                                sq += (luminance(v) as f64).powi(2);
                            }
                            let mean = sum / n as f32;
                            let m = luminance(mean) as f64;
                            let var = variance_of_mean(sq, m, n);
                            // Each half took every other sample: its mean is its sum over n / 2.
                            let d = if n > 1 { (half[0] - half[1]) / n as f32 } else { Vec3::ZERO };
                            (mean, var, d)
                        })
                        .collect();
                    hooks.progress.advance(1);
                    (row, rays, bad)
                })
                .collect();
            if hooks.cancel.load(Ordering::Relaxed) {
                return Err(SolverError::Interrupted);
            }
            let mut v = Vec::with_capacity(w * page.height as usize);
            for (row, r, bad) in rows {
                counts.gather += r;
                counts.non_finite.gather += bad;
                for (x, var, d) in row {
                    // Bounce estimates are independent given the previous bounce: variances add.
                    let i = v.len();
                    pages[pi].variance[i] += var;
                    pages[pi].half_difference[i] += d;
                    v.push(x);
                }
            }
            bounce.push(v);
        }
        let mut ek = 0.0;
        for (pi, b) in bounce.iter().enumerate() {
            for (i, x) in b.iter().enumerate() {
                pages[pi].value[i] += *x;
                ek += luminance(*x) as f64;
            }
        }
        hooks.progress.end();
        done = k;
        prev = bounce
            .into_iter()
            .zip(pages.iter())
            .map(|(b, p)| {
                crate::lightmap::dilate::dilated(&PageResult { value: b, ..p.clone() }, 4)
            })
            .collect();
        if ek / e0 < st.tolerance as f64 {
            break;
        }
    }
    Ok((done, counts))
}

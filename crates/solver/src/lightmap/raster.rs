//! Texel sample points: every chart triangle is rasterised conservatively into its page, so
//! each texel a triangle touches gets sample points inside that triangle: a 2x2 stratified set
//! clipped to it, or, where no stratum centre falls inside (slivers, corners), the point of the
//! triangle closest to the texel centre.

use crate::trace::surface::BakeScene;
use glam::Vec2;
use lightbake_geometry::metrics::touched_texels;

/// A sample point: a triangle and barycentrics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelSample {
    /// Triangle id.
    pub triangle: u32,
    /// Barycentrics of vertices 1 and 2.
    pub b: [f32; 2],
}

/// The sample points of one page.
pub struct PageTexels {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    /// For texel `i`, its samples are `samples[start[i]..start[i + 1]]`.
    pub start: Vec<u32>,
    /// All samples, texel by texel.
    pub samples: Vec<TexelSample>,
}

impl PageTexels {
    /// Samples of texel (x, y).
    pub fn texel(&self, i: usize) -> &[TexelSample] {
        &self.samples[self.start[i] as usize..self.start[i + 1] as usize]
    }
    /// Number of texels with samples.
    pub fn covered(&self) -> usize {
        (0..(self.width * self.height) as usize)
            .filter(|&i| self.start[i + 1] > self.start[i])
            .count()
    }
}

fn barycentric(p: Vec2, a: Vec2, b: Vec2, c: Vec2) -> Option<(f32, f32, f32)> {
    let d = (b - a).perp_dot(c - a);
    if d.abs() < 1e-20 {
        return None;
    }
    let b1 = (p - a).perp_dot(c - a) / d;
    let b2 = (b - a).perp_dot(p - a) / d;
    Some((1.0 - b1 - b2, b1, b2))
}

fn closest_on_segment(p: Vec2, a: Vec2, b: Vec2) -> (Vec2, f32) {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t, t)
}

/// Rasterises all triangles with light-map UVs into per-page sample lists.
pub fn rasterize(s: &BakeScene) -> Vec<PageTexels> {
    let mut per_page: Vec<Vec<Vec<TexelSample>>> =
        s.pages.iter().map(|&(w, h)| vec![Vec::new(); (w * h) as usize]).collect();
    for (t, d) in s.tris.iter().enumerate() {
        let Some((page, uv)) = d.lm else { continue };
        let (w, h) = s.pages[page as usize];
        if (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]).abs() < 1e-12 {
            continue; // zero UV area: no texels
        }
        let texels = &mut per_page[page as usize];
        touched_texels(&uv, w, h, |x, y| {
            let mut got = false;
            // Diagonal pairs first: samples go to a texel's points in this order, cycling
            // ([`crate::integrator`]'s `take`), so a count that is not a multiple of four (2
            // or 3 samples per texel, any adaptive count) favours the first points. A diagonal
            // pair's centroid is the texel's centre; a row's is a quarter texel off it. In row
            // order, the sunroom at 64Ki texels and 2 samples per texel measured a per-texel
            // RMS deviation from a 256-sample bake of 12.8% beyond its noise (mean of 8 seeds;
            // 4 samples: 2.5%), and 2.3% in this order.
            for (sx, sy) in [(0.25, 0.25), (0.75, 0.75), (0.75, 0.25), (0.25, 0.75)] {
                let p = Vec2::new(x as f32 + sx, y as f32 + sy);
                if let Some((b0, b1, b2)) = barycentric(p, uv[0], uv[1], uv[2]) {
                    if b0 >= 0.0 && b1 >= 0.0 && b2 >= 0.0 {
                        texels[(y * w + x) as usize]
                            .push(TexelSample { triangle: t as u32, b: [b1, b2] });
                        got = true;
                    }
                }
            }
            if !got {
                // Closest point of the triangle to the texel centre.
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let mut best = (f32::INFINITY, [0.0f32, 0.0f32]);
                for (i, j) in [(0usize, 1usize), (1, 2), (2, 0)] {
                    let (q, tt) = closest_on_segment(c, uv[i], uv[j]);
                    let dist = (q - c).length_squared();
                    if dist < best.0 {
                        let mut bary = [0.0f32; 3];
                        bary[i] = 1.0 - tt;
                        bary[j] = tt;
                        best = (dist, [bary[1], bary[2]]);
                    }
                }
                texels[(y * w + x) as usize].push(TexelSample { triangle: t as u32, b: best.1 });
            }
        });
    }
    // Pull every sample a hair (1e-4 of the way) towards its triangle's centroid: a point
    // exactly on an edge where two walls meet would, after the offset along its own normal,
    // start exactly on the other wall's plane, and its rays would slip out through the corner.
    const INSET: f32 = 1e-4;
    for texels in per_page.iter_mut() {
        for t in texels.iter_mut() {
            for smp in t.iter_mut() {
                smp.b = smp.b.map(|b| b * (1.0 - INSET) + INSET / 3.0);
            }
        }
    }
    per_page
        .into_iter()
        .zip(&s.pages)
        .map(|(texels, &(w, h))| {
            let mut start = Vec::with_capacity(texels.len() + 1);
            let mut samples = Vec::new();
            start.push(0u32);
            for t in texels {
                samples.extend(t);
                start.push(samples.len() as u32);
            }
            PageTexels { width: w, height: h, start, samples }
        })
        .collect()
}

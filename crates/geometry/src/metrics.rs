//! Quality metrics of a light-map layout: coverage, L2 stretch (Sander, Snyder, Gortler and
//! Hoppe, "Texture Mapping Progressive Meshes", SIGGRAPH 2001), texels claimed by two charts,
//! and overlapping triangles inside a chart.

use crate::chart::triangles_overlap;
use crate::unwrap::{InstanceInput, Unwrapped};
use glam::{Vec2, Vec3};
use std::collections::HashMap;

/// Layout quality of an [`Unwrapped`] scene.
#[derive(Clone, Debug, PartialEq)]
pub struct LayoutMetrics {
    /// Charts.
    pub charts: usize,
    /// Sum of the triangles' UV areas over the pages' total area (0..1).
    pub coverage: f64,
    /// Sander's normalised L2 stretch over all triangles (1 = isometric up to scale).
    pub l2_stretch: f64,
    /// Texels touched by triangles of two different charts (must be 0).
    pub shared_texels: usize,
    /// Pairs of triangles of one chart whose UVs overlap (must be 0).
    pub overlapping_pairs: usize,
    /// Texels touched by some triangle.
    pub used_texels: usize,
    /// Texels of all pages.
    pub total_texels: usize,
}

/// Texels a UV triangle touches (conservative: any overlap of the closed texel square).
pub fn touched_texels(uv: &[Vec2; 3], width: u32, height: u32, mut f: impl FnMut(u32, u32)) {
    let lo = uv[0].min(uv[1]).min(uv[2]);
    let hi = uv[0].max(uv[1]).max(uv[2]);
    let x0 = (lo.x.floor().max(0.0)) as u32;
    let y0 = (lo.y.floor().max(0.0)) as u32;
    let x1 = (hi.x.ceil().min(width as f32)) as u32;
    let y1 = (hi.y.ceil().min(height as f32)) as u32;
    for y in y0..y1 {
        for x in x0..x1 {
            let sq = [Vec2::new(x as f32, y as f32), Vec2::new(x as f32 + 1.0, y as f32), Vec2::new(x as f32 + 1.0, y as f32 + 1.0)];
            let sq2 = [Vec2::new(x as f32, y as f32), Vec2::new(x as f32 + 1.0, y as f32 + 1.0), Vec2::new(x as f32, y as f32 + 1.0)];
            if tri_touches(uv, &sq) || tri_touches(uv, &sq2) {
                f(x, y);
            }
        }
    }
}

fn tri_touches(a: &[Vec2; 3], b: &[Vec2; 3]) -> bool {
    // Separating axis test that counts touching as overlap (closed sets), so texels that a
    // triangle only grazes still get samples.
    for tri in [a, b] {
        for i in 0..3 {
            let e = tri[(i + 1) % 3] - tri[i];
            let axis = Vec2::new(-e.y, e.x);
            if axis == Vec2::ZERO {
                continue;
            }
            let pa = a.iter().map(|q| q.dot(axis));
            let pb = b.iter().map(|q| q.dot(axis));
            let (amin, amax) = pa.fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            let (bmin, bmax) = pb.fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            if amax < bmin || bmax < amin {
                return false;
            }
        }
    }
    true
}

/// One triangle's squared L2 stretch (Sander et al. 2001: the mean squared singular value of
/// the map from UV back to the surface), its UV area and its surface area; `None` when either
/// area is not positive (degenerate or folded over).
pub fn triangle_l2sq(q: [Vec3; 3], p: [Vec2; 3]) -> Option<(f64, f64, f64)> {
    let a2 = ((p[1] - p[0]).perp_dot(p[2] - p[0])) as f64 * 0.5;
    let a3 = 0.5 * (q[1] - q[0]).cross(q[2] - q[0]).length() as f64;
    if !(a2 > 0.0 && a3 > 0.0) {
        return None;
    }
    let (s1, s2, s3) = (p[0].x as f64, p[1].x as f64, p[2].x as f64);
    let (t1, t2, t3) = (p[0].y as f64, p[1].y as f64, p[2].y as f64);
    let qd = q.map(|v| v.as_dvec3());
    let ss = (qd[0] * (t2 - t3) + qd[1] * (t3 - t1) + qd[2] * (t1 - t2)) / (2.0 * a2);
    let st = (qd[0] * (s3 - s2) + qd[1] * (s1 - s3) + qd[2] * (s2 - s1)) / (2.0 * a2);
    Some(((ss.length_squared() + st.length_squared()) / 2.0, a2, a3))
}

/// Measures a layout. `instances` are the unwrap inputs in the same order.
pub fn layout_metrics(instances: &[InstanceInput], u: &Unwrapped) -> LayoutMetrics {
    let mut uv_area = 0.0f64;
    let mut area3 = 0.0f64;
    let mut stretch_sum = 0.0f64;
    let mut owner: Vec<HashMap<(u32, u32), (usize, u32)>> = vec![HashMap::new(); u.pages.len()];
    let mut shared = std::collections::HashSet::new();
    let mut overlapping = 0;
    let mut charts = 0;
    for (ii, (inst, uvi)) in instances.iter().zip(&u.instances).enumerate() {
        let page = u.pages[uvi.page];
        let mut by_chart: HashMap<u32, Vec<usize>> = HashMap::new();
        for t in 0..uvi.indices.len() / 3 {
            let Some(c) = uvi.triangle_chart[t] else { continue };
            by_chart.entry(c).or_default().push(t);
            let v = [0, 1, 2].map(|k| uvi.indices[3 * t + k] as usize);
            let q: [Vec3; 3] = v.map(|k| inst.world_positions[uvi.vertex_xref[k] as usize]);
            let p: [Vec2; 3] = v.map(|k| uvi.uv_texels[k]);
            if let Some((l2sq, a2, a3)) = triangle_l2sq(q, p) {
                stretch_sum += l2sq * a3;
                uv_area += a2;
                area3 += a3;
            }
            touched_texels(&p, page.x, page.y, |x, y| {
                let e = owner[uvi.page].entry((x, y)).or_insert((ii, c));
                if *e != (ii, c) {
                    shared.insert((uvi.page, x, y));
                }
            });
        }
        charts += by_chart.len();
        for tris in by_chart.values() {
            for (a, &i) in tris.iter().enumerate() {
                let vi: Vec<u32> = (0..3).map(|k| uvi.indices[3 * i + k]).collect();
                let pi = [0, 1, 2].map(|k| uvi.uv_texels[vi[k] as usize]);
                for &j in &tris[..a] {
                    let vj: Vec<u32> = (0..3).map(|k| uvi.indices[3 * j + k]).collect();
                    if vi.iter().filter(|v| vj.contains(v)).count() >= 2 {
                        continue;
                    }
                    let pj = [0, 1, 2].map(|k| uvi.uv_texels[vj[k] as usize]);
                    if triangles_overlap(&pi, &pj) {
                        overlapping += 1;
                    }
                }
            }
        }
    }
    let total: usize = u.pages.iter().map(|p| (p.x * p.y) as usize).sum();
    let used: usize = owner.iter().map(|m| m.len()).sum();
    // Sander's normalisation: scale UV so its total area equals the surface area.
    let l2 = if area3 > 0.0 { (stretch_sum / area3).sqrt() * (uv_area / area3).sqrt() } else { 1.0 };
    LayoutMetrics {
        charts,
        coverage: if total > 0 { uv_area / total as f64 } else { 0.0 },
        l2_stretch: l2,
        shared_texels: shared.len(),
        overlapping_pairs: overlapping,
        used_texels: used,
        total_texels: total,
    }
}

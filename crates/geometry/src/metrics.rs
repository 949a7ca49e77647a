//! Quality metrics of a light-map layout: coverage, L2 stretch (Sander, Snyder, Gortler and
//! Hoppe, "Texture Mapping Progressive Meshes", SIGGRAPH 2001), texels claimed by two charts,
//! and overlapping triangles inside a chart.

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
    /// Pairs of triangles of one chart whose UVs overlap (must be 0): every pair, whether it
    /// shares a vertex, an edge or nothing, by the exact area of their intersection
    /// ([`overlap_area`]) above [`OVERLAP_EPS`] texel^2.
    pub overlapping_pairs: usize,
    /// Their intersection area summed, texel^2.
    pub overlap_area: f64,
    /// Charts made of pieces that touch only at a vertex (must be 0): in the atlas such
    /// pieces share the texels around that vertex though they run off in different
    /// directions on the surface.
    pub vertex_joined_charts: usize,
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
            let sq = [
                Vec2::new(x as f32, y as f32),
                Vec2::new(x as f32 + 1.0, y as f32),
                Vec2::new(x as f32 + 1.0, y as f32 + 1.0),
            ];
            let sq2 = [
                Vec2::new(x as f32, y as f32),
                Vec2::new(x as f32 + 1.0, y as f32 + 1.0),
                Vec2::new(x as f32, y as f32 + 1.0),
            ];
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
            let (amin, amax) =
                pa.fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            let (bmin, bmax) =
                pb.fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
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
    let mut overlap_area_sum = 0.0f64;
    let mut vertex_joined = 0;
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
        let pos = |v: u32| inst.world_positions[uvi.vertex_xref[v as usize] as usize];
        for tris in by_chart.values() {
            let uv_of =
                |t: usize| [0, 1, 2].map(|k| uvi.uv_texels[uvi.indices[3 * t + k] as usize]);
            // A uniform grid over the chart's UV box finds the candidate pairs.
            let boxes: Vec<(Vec2, Vec2)> = tris.iter().map(|&t| bbox3(&uv_of(t))).collect();
            let (lo, hi) = boxes
                .iter()
                .fold((Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)), |(l, h), b| {
                    (l.min(b.0), h.max(b.1))
                });
            let cell =
                ((hi - lo).max_element() / (tris.len() as f32).sqrt().ceil().max(1.0)).max(1e-6);
            let key = |q: Vec2| (((q.x - lo.x) / cell) as i64, ((q.y - lo.y) / cell) as i64);
            let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
            for (a, &i) in tris.iter().enumerate() {
                let pi = uv_of(i);
                let (k0, k1) = (key(boxes[a].0), key(boxes[a].1));
                let mut seen = std::collections::HashSet::new();
                for x in k0.0..=k1.0 {
                    for y in k0.1..=k1.1 {
                        let cellv = grid.entry((x, y)).or_default();
                        for &b in cellv.iter() {
                            if !seen.insert(b) {
                                continue;
                            }
                            let area = overlap_area(&pi, &uv_of(tris[b]));
                            if area > OVERLAP_EPS {
                                overlapping += 1;
                                overlap_area_sum += area;
                            }
                        }
                        cellv.push(a);
                    }
                }
            }
            if pieces_touching_at_a_vertex(
                tris.iter().map(|&t| [0, 1, 2].map(|k| pos(uvi.indices[3 * t + k]))),
            ) {
                vertex_joined += 1;
            }
        }
    }
    let total: usize = u.pages.iter().map(|p| (p.x * p.y) as usize).sum();
    let used: usize = owner.iter().map(|m| m.len()).sum();
    // Sander's normalisation: scale UV so its total area equals the surface area.
    let l2 =
        if area3 > 0.0 { (stretch_sum / area3).sqrt() * (uv_area / area3).sqrt() } else { 1.0 };
    LayoutMetrics {
        charts,
        coverage: if total > 0 { uv_area / total as f64 } else { 0.0 },
        l2_stretch: l2,
        shared_texels: shared.len(),
        overlapping_pairs: overlapping,
        overlap_area: overlap_area_sum,
        vertex_joined_charts: vertex_joined,
        used_texels: used,
        total_texels: total,
    }
}

/// Intersection area below which two triangles count as touching, not overlapping, texel^2
/// (about what f32 rounding of UVs a few thousand texels from the origin leaves).
pub const OVERLAP_EPS: f64 = 1e-6;

fn bbox3(t: &[Vec2; 3]) -> (Vec2, Vec2) {
    (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))
}

/// Exact area of the intersection of two triangles, in the square of their units: `a` clipped
/// by the three half-planes of `b` (Sutherland and Hodgman 1974), in f64. Either winding;
/// degenerate triangles have zero area.
pub fn overlap_area(a: &[Vec2; 3], b: &[Vec2; 3]) -> f64 {
    let d = |q: Vec2| glam::DVec2::new(q.x as f64, q.y as f64);
    let cross = |u: glam::DVec2, v: glam::DVec2| u.x * v.y - u.y * v.x;
    let mut bb = b.map(d);
    let orient = cross(bb[1] - bb[0], bb[2] - bb[0]);
    if orient == 0.0 || cross(d(a[1]) - d(a[0]), d(a[2]) - d(a[0])) == 0.0 {
        return 0.0;
    }
    if orient < 0.0 {
        bb.swap(1, 2);
    }
    let mut poly: Vec<glam::DVec2> = a.iter().map(|q| d(*q)).collect();
    for i in 0..3 {
        let (e0, e1) = (bb[i], bb[(i + 1) % 3]);
        let side = |q: glam::DVec2| cross(e1 - e0, q - e0);
        let mut out = Vec::with_capacity(poly.len() + 2);
        for k in 0..poly.len() {
            let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 {
                out.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                out.push(p + (q - p) * (sp / (sp - sq)));
            }
        }
        poly = out;
        if poly.len() < 3 {
            return 0.0;
        }
    }
    let mut area = 0.0;
    for k in 0..poly.len() {
        area += cross(poly[k], poly[(k + 1) % poly.len()]);
    }
    (area * 0.5).abs()
}

/// Whether a chart's triangles (by world corners) form several edge-connected pieces of which
/// two share a vertex. Vertices are the same when their positions are bit-identical (as the
/// charting welds them).
pub fn pieces_touching_at_a_vertex(tris: impl Iterator<Item = [Vec3; 3]>) -> bool {
    let corners: Vec<Vec3> = tris.flatten().collect();
    let welded = crate::chart::weld_by_position(&corners);
    let indices: Vec<u32> = (0..corners.len() as u32).collect();
    let all: Vec<u32> = (0..(corners.len() / 3) as u32).collect();
    let pieces = crate::chart::edge_connected_groups(&indices, &welded, &all);
    // A (welded) vertex used by two pieces.
    let mut piece_of_vertex: HashMap<u32, usize> = HashMap::new();
    for (k, piece) in pieces.iter().enumerate() {
        for &t in piece {
            for c in 0..3 {
                let v = welded[3 * t as usize + c];
                if *piece_of_vertex.entry(v).or_insert(k) != k {
                    return true;
                }
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Monte Carlo area of the intersection on a fine grid: an independent check of the
    /// clipping (its error is about the grid's perimeter term, under 1% here).
    fn grid_area(a: &[Vec2; 3], b: &[Vec2; 3]) -> f64 {
        let inside = |t: &[Vec2; 3], q: Vec2| {
            let s = |u: Vec2, v: Vec2, w: Vec2| (v - u).perp_dot(w - u);
            let (d0, d1, d2) = (s(t[0], t[1], q), s(t[1], t[2], q), s(t[2], t[0], q));
            (d0 >= 0.0 && d1 >= 0.0 && d2 >= 0.0) || (d0 <= 0.0 && d1 <= 0.0 && d2 <= 0.0)
        };
        let n = 800;
        let mut hits = 0u64;
        for y in 0..n {
            for x in 0..n {
                let q = Vec2::new(
                    (x as f32 + 0.5) / n as f32 * 4.0 - 2.0,
                    (y as f32 + 0.5) / n as f32 * 4.0 - 2.0,
                );
                if inside(a, q) && inside(b, q) {
                    hits += 1;
                }
            }
        }
        hits as f64 * 16.0 / (n * n) as f64
    }

    #[test]
    fn overlap_area_matches_a_brute_force_count() {
        let v = Vec2::new;
        let mut seed = 12345u64;
        let mut r = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 33) as f32 / (1u64 << 31) as f32) * 3.6 - 1.8
        };
        for _ in 0..40 {
            let a = [v(r(), r()), v(r(), r()), v(r(), r())];
            let b = [v(r(), r()), v(r(), r()), v(r(), r())];
            let exact = overlap_area(&a, &b);
            let est = grid_area(&a, &b);
            assert!((exact - est).abs() <= 0.01 + 0.02 * exact, "{a:?} {b:?}: {exact} vs {est}");
            assert!((exact - overlap_area(&b, &a)).abs() < 1e-9, "symmetric");
        }
        // Closed forms: a triangle with itself, two sharing an edge on opposite sides, two
        // sharing a vertex that wrap onto each other.
        let t = [v(0.0, 0.0), v(1.0, 0.0), v(0.0, 1.0)];
        assert!((overlap_area(&t, &t) - 0.5).abs() < 1e-12);
        assert_eq!(overlap_area(&t, &[v(1.0, 0.0), v(0.0, 1.0), v(1.0, 1.0)]), 0.0);
        let u = [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0)];
        assert!((overlap_area(&t, &u) - 0.25).abs() < 1e-12, "{}", overlap_area(&t, &u));
    }

    #[test]
    fn pieces_joined_at_a_vertex_are_seen() {
        let v = Vec3::new;
        let bowtie = [
            [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(1.0, 0.0, 1.0)],
            [v(0.0, 0.0, 0.0), v(-1.0, 0.0, 0.0), v(-1.0, 0.0, -1.0)],
        ];
        assert!(pieces_touching_at_a_vertex(bowtie.into_iter()));
        let quad = [
            [v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), v(1.0, 0.0, 1.0)],
            [v(0.0, 0.0, 0.0), v(1.0, 0.0, 1.0), v(0.0, 0.0, 1.0)],
        ];
        assert!(!pieces_touching_at_a_vertex(quad.into_iter()));
        let apart = [quad[0], [v(5.0, 0.0, 0.0), v(6.0, 0.0, 0.0), v(6.0, 0.0, 1.0)]];
        assert!(!pieces_touching_at_a_vertex(apart.into_iter()));
    }
}

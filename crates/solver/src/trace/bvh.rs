//! One BVH over every instance's world-space triangles, built with obvhs (a compressed wide
//! BVH8, Ylitie, Karras and Laine, "Efficient Incoherent Ray Traversal on GPUs Through
//! Compressed Wide BVHs", HPG 2017), with the pitfalls of obvhs 0.4 handled here:
//!
//! - obvhs's own triangle test is not watertight; [`intersect_watertight`] implements Woop,
//!   Benthin and Wald, "Watertight Ray/Triangle Intersection" (JCGT 2013);
//! - a direction component of `-0.0` makes the CWBVH traversal miss everything: every ray
//!   direction goes through [`sanitize_direction`];
//! - `hit.primitive_id` indexes `primitive_indices`; the closure here maps it to our triangle;
//!   shadow rays use `ray_traverse_miss` (the first hit ends the traversal);
//! - the traversal stack holds 32 entries: [`SceneBvh::build`] checks the depth and fails
//!   rather than traverse a BVH that would overflow it.
//!
//! Ray origins are offset off surfaces by a bound on the rounding error of the point itself, as
//! pbrt-v4 does (Pharr, Jakob and Humphreys, 4th ed., section 6.8): proportional to the
//! magnitude of its own triangle's coordinates, per axis, then rounded one ULP further
//! ([`offset_ray_origin`]). Neither a fixed epsilon nor the scene's size enters: a point near
//! the origin of a 2 km scene moves by micrometres, one 5 km from it by millimetres (a few ULPs,
//! as in Waechter and Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray
//! Tracing Gems ch. 6, whose per-point integer-ULP idea this keeps).

use crate::SolverError;
use glam::{Vec3, Vec3A};
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

/// BVH build quality, mapped onto obvhs presets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BvhQuality {
    /// `fast_build`.
    Fast,
    /// `medium_build`.
    Medium,
    /// `slow_build` (spatial pre-splits; the default). Measured on the breakfast room (262k
    /// triangles, 4 samples per texel, 262k texels): the build 0.45 -> 0.7 s, the solve 7.9 ->
    /// 5.0 s and the probe 6.6 -> 5.4 s against `Medium`, whose leaves overlap more where
    /// large and small triangles mix.
    #[default]
    High,
}

/// How far behind its origin a ray's traversal starts (metres): twice obvhs's absolute box
/// epsilon (it culls boxes that end within 1e-4 of the ray's start), so that no box in front of
/// the origin is culled. Only the traversal starts there: every candidate triangle is
/// intersected with the exact ray from the origin, and only hits strictly in front of it count.
pub const BACKOFF: f32 = 2e-4;

/// The start of the traversal of a ray from `org` along `dir`, and a distance at least the
/// traversal parameter of `org` itself.
///
/// Backing off rounds the start off the exact line by up to half a ULP of its coordinates per
/// axis, and a traversal along a line that misses the origin's can miss a box that the exact
/// ray would enter (at a cube's edge, the ray from the origin then finds neither face). So the
/// backoff is used only where the coordinates resolve it finely: where 8 ULPs of the origin's
/// largest coordinate exceed [`BACKOFF`] (beyond about 200 m from the origin) the traversal
/// starts at the origin itself, and what obvhs culls is what lies within 1e-4 m of it, under
/// a few ULPs there, closer than the coordinates can place anything.
#[inline]
pub fn backoff(org: Vec3, dir: Vec3) -> (Vec3, f32) {
    let m = org.abs().max_element();
    if 8.0 * f32::EPSILON * m >= BACKOFF {
        return (org, 0.0);
    }
    let start = org - dir * BACKOFF;
    // |org - start| is BACKOFF up to the start's rounding, half a ULP of m per axis.
    let slack = BACKOFF * (1.0 + 1e-6) + 4.0 * f32::EPSILON * m;
    (start, slack)
}

/// A closest hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Index into [`SceneBvh::triangles`].
    pub triangle: u32,
    /// Distance along the (unit) ray direction.
    pub t: f32,
    /// Barycentric coordinates of vertices 1 and 2.
    pub uv: [f32; 2],
}

/// The scene's triangles and their BVH.
pub struct SceneBvh {
    bvh: CwBvh,
    /// World-space triangles, in our order (primitive ids are mapped back to this).
    pub triangles: Vec<[Vec3; 3]>,
    /// The same triangles in the BVH's leaf order (`triangles[primitive_indices[i]]`), so a
    /// leaf's candidates are read side by side rather than one cache miss each across the
    /// scene (262k triangles, 9.4 MB, on the breakfast room).
    leaf_triangles: Vec<[Vec3; 3]>,
    /// Depth of the built BVH.
    pub depth: u32,
}

/// Replaces `-0.0` components by `+0.0` (obvhs's CWBVH misses everything otherwise) and
/// normalises.
#[inline]
pub fn sanitize_direction(d: Vec3) -> Vec3 {
    let d = d.normalize_or(Vec3::Y);
    Vec3::new(d.x + 0.0, d.y + 0.0, d.z + 0.0)
}

/// Relative rounding error allowed per term: pbrt-v4 bounds barycentric interpolation of an
/// intersection by gamma(7) = 7 u / (1 - 7 u) (u = 2^-24) times the vertices' magnitudes;
/// 4 f32::EPSILON = gamma(8) leaves room for the ray start's own rounding.
const POINT_ERROR: f32 = 4.0 * f32::EPSILON;

/// Offsets `p`, a point of the triangle `tri` (interpolated from its vertices), along its
/// geometric normal `n` (pointing to the side the ray leaves from) past the two rounding
/// errors that could put it behind its own surface, then one ULP further on every axis `n`
/// moves, so the origin is strictly on `n`'s side whatever was rounded:
///
/// - the point's own, per axis: [`POINT_ERROR`] times the largest magnitude of that axis among
///   `p` and the vertices (pbrt-v4's bound). A wall 5 km from the origin along x moves by
///   2.4 mm in x; a floor at y = 0 there by nothing in y.
/// - the intersection test's, which works in coordinates relative to the ray start and so
///   scales with the triangle's own extent, not its position: [`POINT_ERROR`] times the
///   triangle's largest extent.
///
/// Nothing but the point and its triangle enters: a scene scaled by any factor bakes the same,
/// a contact shadow under a 1 mm gap holds at 5 km, and no origin steps through a 1 cm wall.
#[inline]
pub fn offset_ray_origin(p: Vec3, n: Vec3, tri: &[Vec3; 3]) -> Vec3 {
    let mag = p.abs().max(tri[0].abs()).max(tri[1].abs()).max(tri[2].abs());
    let extent = (tri[0].max(tri[1]).max(tri[2]) - tri[0].min(tri[1]).min(tri[2])).max_element();
    let d = POINT_ERROR * (n.abs().dot(mag) + extent);
    let o = p + n * d;
    let away = |x: f32, nk: f32| {
        if nk > 0.0 {
            x.next_up()
        } else if nk < 0.0 {
            x.next_down()
        } else {
            x
        }
    };
    Vec3::new(away(o.x, n.x), away(o.y, n.y), away(o.z, n.z))
}

/// Woop, Benthin and Wald 2013: watertight ray/triangle intersection. Returns `(t, b1, b2)`
/// for a hit with `tmin < t < tmax`, both faces.
#[inline]
pub fn intersect_watertight(
    org: Vec3,
    dir: Vec3,
    tri: &[Vec3; 3],
    tmin: f32,
    tmax: f32,
) -> Option<(f32, f32, f32)> {
    WatertightRay::new(org, dir).intersect(tri, tmin, tmax)
}

/// A ray prepared for [`intersect_watertight`]: the axis permutation and shear that depend on
/// the ray alone, computed once per ray rather than once per candidate triangle (the test was
/// half of a bake's time on the breakfast room). Each triangle's arithmetic is the same, in the
/// same order, as the one-shot test's, so the hits are the same bit for bit.
#[derive(Clone, Copy, Debug)]
pub struct WatertightRay {
    org: Vec3,
    /// The axis the ray travels most along (the shear's z), and the other two, swapped where
    /// the ray runs towards -z so the winding is kept.
    k: [usize; 3],
    /// The shear: `dir[kx] / dir[kz]`, `dir[ky] / dir[kz]`, `1 / dir[kz]`.
    shear: [f32; 3],
}

impl WatertightRay {
    /// Prepares the ray from `org` along `dir` (any length; not normalised here).
    #[inline]
    pub fn new(org: Vec3, dir: Vec3) -> WatertightRay {
        // Permute so that the largest direction component is z.
        let ad = dir.abs();
        let kz = if ad.x > ad.y {
            if ad.x > ad.z {
                0
            } else {
                2
            }
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let sz = 1.0 / dir[kz];
        let sx = dir[kx] * sz;
        let sy = dir[ky] * sz;
        WatertightRay { org, k: [kx, ky, kz], shear: [sx, sy, sz] }
    }

    /// The hit `(t, b1, b2)` on `tri` with `tmin < t < tmax`, both faces.
    #[inline]
    pub fn intersect(&self, tri: &[Vec3; 3], tmin: f32, tmax: f32) -> Option<(f32, f32, f32)> {
        let [kx, ky, kz] = self.k;
        let [sx, sy, sz] = self.shear;
        let a = (tri[0] - self.org).to_array();
        let b = (tri[1] - self.org).to_array();
        let c = (tri[2] - self.org).to_array();
        let ax = a[kx] - sx * a[kz];
        let ay = a[ky] - sy * a[kz];
        let bx = b[kx] - sx * b[kz];
        let by = b[ky] - sy * b[kz];
        let cx = c[kx] - sx * c[kz];
        let cy = c[ky] - sy * c[kz];
        let mut u = cx * by - cy * bx;
        let mut v = ax * cy - ay * cx;
        let mut w = bx * ay - by * ax;
        if u == 0.0 || v == 0.0 || w == 0.0 {
            // Fall back to double precision on the edges, as the paper prescribes.
            let (cxd, cyd, bxd, byd, axd, ayd) =
                (cx as f64, cy as f64, bx as f64, by as f64, ax as f64, ay as f64);
            u = (cxd * byd - cyd * bxd) as f32;
            v = (axd * cyd - ayd * cxd) as f32;
            w = (bxd * ayd - byd * axd) as f32;
        }
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 {
            return None;
        }
        let az = sz * a[kz];
        let bz = sz * b[kz];
        let cz = sz * c[kz];
        let t = u * az + v * bz + w * cz;
        let inv = 1.0 / det;
        let t = t * inv;
        if !(t > tmin && t < tmax) {
            return None;
        }
        Some((t, v * inv, w * inv))
    }
}

impl SceneBvh {
    /// Builds the BVH. Fails if the scene has no triangles or the BVH is too deep to traverse.
    pub fn build(triangles: Vec<[Vec3; 3]>, quality: BvhQuality) -> Result<SceneBvh, SolverError> {
        if triangles.is_empty() {
            return Err(SolverError::EmptyScene);
        }
        let tris: Vec<Triangle> = triangles
            .iter()
            .map(|t| Triangle {
                v0: Vec3A::from(t[0]),
                v1: Vec3A::from(t[1]),
                v2: Vec3A::from(t[2]),
            })
            .collect();
        let params = match quality {
            BvhQuality::Fast => BvhBuildParams::fast_build(),
            BvhQuality::Medium => BvhBuildParams::medium_build(),
            BvhQuality::High => BvhBuildParams::slow_build(),
        };
        let mut t = std::time::Duration::ZERO;
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(&tris, params, &mut t);
        let depth = depth(&bvh, 0, 0);
        if depth + 1 >= 32 {
            return Err(SolverError::BvhTooDeep(depth));
        }
        let leaf_triangles = bvh.primitive_indices.iter().map(|&i| triangles[i as usize]).collect();
        Ok(SceneBvh { bvh, triangles, leaf_triangles, depth })
    }

    /// The closest hit along `dir` (unit) from `org` within `(0, tmax)`, both faces;
    /// `accept(triangle, b1, b2)` may reject a hit (alpha cut-outs).
    pub fn closest(
        &self,
        org: Vec3,
        dir: Vec3,
        tmax: f32,
        mut accept: impl FnMut(u32, f32, f32) -> bool,
    ) -> Option<Hit> {
        let dir = sanitize_direction(dir);
        let (start, slack) = backoff(org, dir);
        let ray = Ray::new(Vec3A::from(start), Vec3A::from(dir), 0.0, tmax + slack);
        let mut hit = RayHit::none();
        let mut best: Option<Hit> = None;
        let exact = WatertightRay::new(org, dir);
        self.bvh.ray_traverse(ray, &mut hit, |r, id| {
            let tri_id = self.bvh.primitive_indices[id];
            let tri = &self.leaf_triangles[id];
            // Ties (a ray through a shared edge hits both triangles at the same t) go to the
            // lower triangle id, so the hit does not depend on the BVH's layout, which obvhs's
            // parallel build does not keep identical from run to run.
            let tmax = match best {
                Some(b) => b.t.next_up(),
                None => r.tmax,
            };
            // The exact ray from `org`: only hits strictly in front of it count.
            match exact.intersect(tri, 0.0, tmax) {
                Some((t, b1, b2))
                    if best.is_none_or(|b| t < b.t || tri_id < b.triangle)
                        && accept(tri_id, b1, b2) =>
                {
                    best = Some(Hit { triangle: tri_id, t, uv: [b1, b2] });
                    // In the traversal's parameter (from `start`), rounded up: it may cull
                    // only boxes that lie wholly beyond this hit.
                    t + slack
                }
                _ => f32::INFINITY,
            }
        });
        best
    }

    /// Whether anything blocks the segment from `org` along `dir` (unit) up to `tmax`; `accept`
    /// as in [`SceneBvh::closest`].
    pub fn occluded(
        &self,
        org: Vec3,
        dir: Vec3,
        tmax: f32,
        mut accept: impl FnMut(u32, f32, f32) -> bool,
    ) -> bool {
        let dir = sanitize_direction(dir);
        let (start, slack) = backoff(org, dir);
        let ray = Ray::new(Vec3A::from(start), Vec3A::from(dir), 0.0, tmax + slack);
        let exact = WatertightRay::new(org, dir);
        !self.bvh.ray_traverse_miss(ray, |_, id| {
            let tri_id = self.bvh.primitive_indices[id];
            let tri = &self.leaf_triangles[id];
            match exact.intersect(tri, 0.0, tmax) {
                Some((t, b1, b2)) if accept(tri_id, b1, b2) => t + slack,
                _ => f32::INFINITY,
            }
        })
    }
}

fn depth(bvh: &CwBvh, node: usize, d: u32) -> u32 {
    if bvh.nodes.is_empty() {
        return 0;
    }
    let n = &bvh.nodes[node];
    let mut best = d;
    for ch in 0..8 {
        let meta = n.child_meta[ch];
        if meta == 0 || (n.imask & (1 << ch)) == 0 {
            continue;
        }
        // Internal children's meta holds 24 + their slot; anything lower is a leaf's
        // triangle offset, which `imask` should already have excluded: skip it rather than
        // underflow.
        let Some(slot) = ((meta & 0b11111) as u32).checked_sub(24) else { continue };
        let rel = (n.imask as u32 & !(0xffff_ffffu32 << slot)).count_ones();
        best = best.max(depth(bvh, n.child_base_idx as usize + rel as usize, d + 1));
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terrain(n: usize) -> Vec<[Vec3; 3]> {
        let h = |x: usize, z: usize| ((x * 7 + z * 13) % 5) as f32 * 0.1;
        let mut t = Vec::new();
        for z in 0..n {
            for x in 0..n {
                let p = |x: usize, z: usize| Vec3::new(x as f32, h(x, z), z as f32);
                t.push([p(x, z), p(x, z + 1), p(x + 1, z)]);
                t.push([p(x + 1, z), p(x, z + 1), p(x + 1, z + 1)]);
            }
        }
        t
    }

    #[test]
    fn watertight_no_ray_slips_through_shared_edges_and_vertices() {
        let n = 16;
        let bvh = SceneBvh::build(terrain(n), BvhQuality::Medium).unwrap();
        let mut misses = 0;
        // Rays aimed exactly at shared vertices and edge midpoints, from oblique directions.
        for z in 1..n {
            for x in 1..n {
                for (dx, dz) in [(0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.5, 0.5)] {
                    let target = Vec3::new(x as f32 + dx, 0.2, z as f32 + dz);
                    let dir = Vec3::new(0.31, -1.0, 0.17).normalize();
                    let org = target - dir * 10.0;
                    if bvh.closest(org, dir, f32::INFINITY, |_, _, _| true).is_none() {
                        misses += 1;
                    }
                }
            }
        }
        assert_eq!(misses, 0);
    }

    #[test]
    fn closest_and_occluded_agree_with_brute_force_for_every_preset() {
        // A seeded soup of 400 triangles of mixed sizes (slivers, near-degenerate, large) in a
        // 4 m box, and 2,000 rays from inside and outside it: the BVH's closest hit is the
        // lowest t over every triangle (ties to the lower index, as `closest` breaks them), and
        // a shadow ray is blocked exactly when some triangle is hit before its end.
        let mut rng = crate::trace::sampling::Rng::new(0x2545_F491, 0, 0, 0);
        let mut u = || rng.f32();
        let mut tris = Vec::new();
        for i in 0..400 {
            let c = Vec3::new(u(), u(), u()) * 4.0 - 2.0;
            let size = [0.05, 0.3, 1.5][i % 3];
            let e1 = (Vec3::new(u(), u(), u()) - 0.5) * size;
            // Every seventh a sliver: its third vertex a hair off the first edge.
            let e2 = if i % 7 == 0 {
                e1 * 0.5 + Vec3::splat(1e-5)
            } else {
                (Vec3::new(u(), u(), u()) - 0.5) * size
            };
            tris.push([c, c + e1, c + e2]);
        }
        let rays: Vec<(Vec3, Vec3, f32)> = (0..2000)
            .map(|_| {
                (
                    Vec3::new(u(), u(), u()) * 6.0 - 3.0,
                    (Vec3::new(u(), u(), u()) - 0.5).normalize_or(Vec3::Y),
                    0.5 + 4.0 * u(),
                )
            })
            .collect();
        for quality in [BvhQuality::Fast, BvhQuality::Medium, BvhQuality::High] {
            let bvh = SceneBvh::build(tris.clone(), quality).unwrap();
            let (mut hits, mut blocked) = (0, 0);
            for &(org, raw_dir, tmax) in &rays {
                // The direction `closest` and `occluded` trace (they sanitise their argument).
                let dir = sanitize_direction(raw_dir);
                let mut want: Option<(f32, u32)> = None;
                for (i, t) in tris.iter().enumerate() {
                    if let Some((th, _, _)) = intersect_watertight(org, dir, t, 0.0, f32::INFINITY)
                    {
                        if want.is_none_or(|w| th < w.0 || (th == w.0 && (i as u32) < w.1)) {
                            want = Some((th, i as u32));
                        }
                    }
                }
                let got = bvh
                    .closest(org, raw_dir, f32::INFINITY, |_, _, _| true)
                    .map(|h| (h.t, h.triangle));
                assert_eq!(got, want, "{quality:?}: ray from {org} along {dir}");
                let want_blocked =
                    tris.iter().any(|t| intersect_watertight(org, dir, t, 0.0, tmax).is_some());
                assert_eq!(
                    bvh.occluded(org, raw_dir, tmax, |_, _, _| true),
                    want_blocked,
                    "{quality:?}: shadow ray from {org} along {dir} to {tmax}"
                );
                hits += got.is_some() as u32;
                blocked += want_blocked as u32;
            }
            // Both answers occur often enough to mean something.
            assert!(
                hits > 200 && hits < 1900 && blocked > 100 && blocked < 1900,
                "{quality:?}: {hits} hits, {blocked} blocked of 2000"
            );
        }
    }

    #[test]
    fn negative_zero_direction_still_hits() {
        let bvh = SceneBvh::build(
            vec![[Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 1.0)]],
            BvhQuality::Medium,
        )
        .unwrap();
        let dir = Vec3::new(-0.0, -1.0, -0.0);
        assert!(bvh
            .closest(Vec3::new(0.0, 5.0, 0.0), dir, f32::INFINITY, |_, _, _| true)
            .is_some());
        assert!(bvh.occluded(Vec3::new(0.0, 5.0, 0.0), dir, 10.0, |_, _, _| true));
    }

    #[test]
    fn primitive_ids_map_to_input_triangles() {
        let tris = terrain(8);
        let bvh = SceneBvh::build(tris.clone(), BvhQuality::High).unwrap();
        for (i, t) in tris.iter().enumerate().step_by(7) {
            let c = (t[0] + t[1] + t[2]) / 3.0;
            let h =
                bvh.closest(c + Vec3::Y * 5.0, Vec3::NEG_Y, f32::INFINITY, |_, _, _| true).unwrap();
            // The centroid is hit on this triangle (it is a height field, so nothing else is above).
            assert_eq!(h.triangle as usize, i);
        }
        assert!(bvh.depth < 31);
    }

    #[test]
    fn offset_origin_escapes_surface_at_every_scale() {
        for scale in [1e-3f32, 1.0, 1e3, 1e5] {
            let tri = [
                Vec3::new(-1.0, 0.0, -1.0) * scale + Vec3::splat(scale),
                Vec3::new(1.0, 0.0, -1.0) * scale + Vec3::splat(scale),
                Vec3::new(0.0, 0.0, 1.0) * scale + Vec3::splat(scale),
            ];
            let bvh = SceneBvh::build(vec![tri], BvhQuality::Medium).unwrap();
            let p = (tri[0] + tri[1] + tri[2]) / 3.0;
            let o = offset_ray_origin(p, Vec3::Y, &tri);
            for d in [Vec3::new(1.0, 0.001, 0.0), Vec3::new(0.3, 1.0, 0.2)] {
                assert!(
                    !bvh.occluded(o, d.normalize(), f32::INFINITY, |_, _, _| true),
                    "scale {scale}"
                );
            }
        }
    }

    #[test]
    fn no_ray_escapes_a_closed_box_at_any_scale() {
        // Twelve triangles of a closed cube; rays from inside in every direction must hit.
        let cube = |s: f32, o: Vec3| -> Vec<[Vec3; 3]> {
            let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * s + o;
            let c = [
                v(-1., -1., -1.),
                v(1., -1., -1.),
                v(1., 1., -1.),
                v(-1., 1., -1.),
                v(-1., -1., 1.),
                v(1., -1., 1.),
                v(1., 1., 1.),
                v(-1., 1., 1.),
            ];
            let q = [
                [0, 1, 2, 3],
                [4, 5, 6, 7],
                [0, 1, 5, 4],
                [2, 3, 7, 6],
                [0, 3, 7, 4],
                [1, 2, 6, 5],
            ];
            q.iter()
                .flat_map(|f| [[c[f[0]], c[f[1]], c[f[2]]], [c[f[0]], c[f[2]], c[f[3]]]])
                .collect()
        };
        for (scale, offset) in [
            (1e-3f32, Vec3::ZERO),
            (1.0, Vec3::ZERO),
            (1e3, Vec3::ZERO),
            (1.0, Vec3::new(5000.0, 20.0, -3000.0)),
            (1e-3, Vec3::new(0.5, 0.0, 0.0)),
        ] {
            let bvh = SceneBvh::build(cube(scale, offset), BvhQuality::Medium).unwrap();
            let mut misses = 0;
            let mut rng = crate::trace::sampling::Rng::new(1, 2, 3, 4);
            for _ in 0..20000 {
                let o = offset + (rng.vec2().extend(rng.f32()) * 1.8 - Vec3::splat(0.9)) * scale;
                let u = rng.vec2();
                let z = 1.0 - 2.0 * u.x;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let phi = std::f32::consts::TAU * u.y;
                let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
                if bvh.closest(o, d, f32::INFINITY, |_, _, _| true).is_none() {
                    misses += 1;
                }
            }
            assert_eq!(misses, 0, "scale {scale} offset {offset}");
        }
    }
}
#[cfg(test)]
mod offset_tests {
    use super::*;

    /// Origins offset off a plane 14 km from the origin (where a ULP of x and z is 1 mm)
    /// never hit their own plane: the offset follows the point's own axis magnitudes and the
    /// hit test runs from the exact origin, so the plane's y (50 m, ULP 4 um) is what counts.
    #[test]
    fn offset_origins_never_self_hit_far_from_the_origin() {
        let o = Vec3::new(1e4, 50.0, -1e4);
        let v = |x: f32, z: f32| Vec3::new(x, 0.0, z) + o;
        let tris =
            vec![[v(0.0, 0.0), v(1.0, 1.0), v(1.0, 0.0)], [v(0.0, 0.0), v(0.0, 1.0), v(1.0, 1.0)]];
        let bvh = SceneBvh::build(tris.clone(), BvhQuality::Medium).unwrap();
        let mut rng = crate::trace::sampling::Rng::new(1, 2, 3, 4);
        let mut hits = 0;
        for _ in 0..10000 {
            let b = rng.vec2();
            let (b1, b2) = if b.x + b.y > 1.0 { (1.0 - b.x, 1.0 - b.y) } else { (b.x, b.y) };
            let t = &tris[0];
            let p = t[0] * (1.0 - b1 - b2) + t[1] * b1 + t[2] * b2;
            let org = offset_ray_origin(p, Vec3::Y, t);
            assert!(
                org.y - p.y < 1e-4,
                "the offset is micrometres, not millimetres: {}",
                org.y - p.y
            );
            let d = crate::trace::sampling::cosine_hemisphere(Vec3::Y, rng.vec2());
            hits += bvh.closest(org, d, f32::INFINITY, |_, _, _| true).is_some() as u32;
        }
        assert_eq!(hits, 0);
    }
}

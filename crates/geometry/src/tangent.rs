//! Per-vertex tangent frames for normal mapping.
//!
//! Two methods from the lecture:
//! - [`TangentMethod::Lengyel`]: per triangle, solve for the directions of increasing s and t
//!   (`r = 1/(ds1*dt2 - dt1*ds2)`, `s = (ab*dt2 - ac*dt1)*r`, `t = (ac*ds1 - ab*ds2)*r`), weight
//!   by triangle area (implicit in the unnormalised result... made explicit here so that UV scale
//!   does not weight faces), accumulate per vertex, Gram-Schmidt against the normal, and take
//!   the handedness `w = sign(dot(cross(n, s), t))` so mirrored UVs work (E. Lengyel,
//!   "Computing Tangent Space Basis Vectors for an Arbitrary Mesh", 2001).
//! - [`TangentMethod::Approximate`]: each edge contributes its unit direction times its change in
//!   s (and t): `s_ab = ab/|ab| * (s_b - s_a)`.
//!
//! Where a vertex gets no usable contribution (zero-area UV or 3D triangles, contributions that
//! cancel, no UVs) its frame is built from the normal alone with the branchless orthonormal
//! basis of Duff et al., "Building an Orthonormal Basis, Revisited" (JCGT 2017), and counted.

use glam::{Vec2, Vec3, Vec4};

/// How tangents are derived from texture coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TangentMethod {
    /// Lengyel's exact per-triangle solve (default).
    #[default]
    Lengyel,
    /// The lecture's approximative per-edge method.
    Approximate,
}

/// Tangent frames of a mesh and how many vertices needed the fallback.
#[derive(Clone, Debug, PartialEq)]
pub struct TangentFrames {
    /// Per vertex: xyz the unit tangent (along +s), orthogonal to the normal; w = ±1 handedness,
    /// so that the bitangent is `w * cross(n, t)`.
    pub tangents: Vec<Vec4>,
    /// Vertices whose frame came from the normal alone (degenerate or missing UVs).
    pub fallback_vertices: usize,
}

/// Duff et al. 2017: an orthonormal basis `(t, b)` around unit `n`, continuous except at the
/// sign flip of `n.z`, with no division by a quantity that can vanish.
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = Vec3::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt)
}

/// Computes per-vertex tangent frames.
///
/// `normals` must be unit length; `uvs` are the texture coordinates the normal map is read with
/// (`None` gives every vertex the fallback frame). Every output is finite, unit and orthogonal
/// to its normal.
pub fn compute_tangents(
    positions: &[Vec3],
    normals: &[Vec3],
    uvs: Option<&[Vec2]>,
    indices: &[u32],
    method: TangentMethod,
) -> TangentFrames {
    let n = positions.len();
    let mut s_acc = vec![Vec3::ZERO; n];
    let mut t_acc = vec![Vec3::ZERO; n];
    if let Some(uv) = uvs {
        for tri in indices.chunks_exact(3) {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
            let (ab, ac) = (positions[b] - positions[a], positions[c] - positions[a]);
            let (ds1, ds2) = (uv[b].x - uv[a].x, uv[c].x - uv[a].x);
            let (dt1, dt2) = (uv[b].y - uv[a].y, uv[c].y - uv[a].y);
            match method {
                TangentMethod::Lengyel => {
                    let det = ds1 * dt2 - dt1 * ds2;
                    let area3 = ab.cross(ac).length();
                    // A UV triangle of (near) zero area has no defined s/t directions; skip it
                    // rather than divide by ~0. The threshold is relative to the UV edge scale.
                    let uv_scale = (ds1 * ds1 + dt1 * dt1).max(ds2 * ds2 + dt2 * dt2);
                    if !(det.abs() > 1e-12 * uv_scale.max(1e-30)) || !(area3 > 0.0) {
                        continue;
                    }
                    let r = 1.0 / det;
                    let s = (ab * dt2 - ac * dt1) * r;
                    let t = (ac * ds1 - ab * ds2) * r;
                    // Weight by the 3D area, independent of the UV scale.
                    let (s, t) = (s.normalize_or_zero() * area3, t.normalize_or_zero() * area3);
                    if !s.is_finite() || !t.is_finite() {
                        continue;
                    }
                    for v in [a, b, c] {
                        s_acc[v] += s;
                        t_acc[v] += t;
                    }
                }
                TangentMethod::Approximate => {
                    for (p, q) in [(a, b), (b, c), (c, a)] {
                        let e = positions[q] - positions[p];
                        let len = e.length();
                        if !(len > 0.0) {
                            continue;
                        }
                        let dir = e / len;
                        let s = dir * (uv[q].x - uv[p].x);
                        let t = dir * (uv[q].y - uv[p].y);
                        for v in [p, q] {
                            s_acc[v] += s;
                            t_acc[v] += t;
                        }
                    }
                }
            }
        }
    }
    let mut fallback = 0;
    let tangents = (0..n)
        .map(|v| {
            let nrm = normals[v];
            // Gram-Schmidt: remove the normal component of s.
            let s = s_acc[v] - nrm * nrm.dot(s_acc[v]);
            let len = s.length();
            if len > 1e-20
                && len.is_finite()
                && s_acc[v].length() > 0.0
                && len > 1e-4 * s_acc[v].length()
            {
                let s = s / len;
                let w = if nrm.cross(s).dot(t_acc[v]) < 0.0 { -1.0 } else { 1.0 };
                Vec4::new(s.x, s.y, s.z, w)
            } else {
                fallback += 1;
                let (t, _) = orthonormal_basis(nrm);
                Vec4::new(t.x, t.y, t.z, 1.0)
            }
        })
        .collect();
    TangentFrames { tangents, fallback_vertices: fallback }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube with 24 vertices (4 per face) and per-face UVs with u along a known axis.
    fn cube() -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec2>, Vec<u32>, Vec<(Vec3, Vec3)>) {
        // (normal, u axis, v axis) per face; UV v grows along -vaxis (glTF: v down).
        let faces = [
            (Vec3::X, Vec3::NEG_Z, Vec3::Y),
            (Vec3::NEG_X, Vec3::Z, Vec3::Y),
            (Vec3::Y, Vec3::X, Vec3::NEG_Z),
            (Vec3::NEG_Y, Vec3::X, Vec3::Z),
            (Vec3::Z, Vec3::X, Vec3::Y),
            (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
        ];
        let (mut p, mut n, mut uv, mut idx, mut expect) = (vec![], vec![], vec![], vec![], vec![]);
        for (nrm, u, v) in faces {
            let base = p.len() as u32;
            for (su, sv) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
                p.push(nrm * 0.5 + u * (su - 0.5) - v * (sv - 0.5));
                n.push(nrm);
                uv.push(Vec2::new(su, sv));
                expect.push((u, -v));
            }
            // Counter-clockwise seen from outside.
            let ccw = (p[base as usize + 1] - p[base as usize])
                .cross(p[base as usize + 2] - p[base as usize])
                .dot(nrm)
                > 0.0;
            if ccw {
                idx.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            } else {
                idx.extend([base, base + 2, base + 1, base, base + 3, base + 2]);
            }
        }
        (p, n, uv, idx, expect)
    }

    #[test]
    fn cube_tangents_match_hand_computed_axes() {
        let (p, n, uv, idx, expect) = cube();
        for m in [TangentMethod::Lengyel, TangentMethod::Approximate] {
            let f = compute_tangents(&p, &n, Some(&uv), &idx, m);
            assert_eq!(f.fallback_vertices, 0);
            for (i, t) in f.tangents.iter().enumerate() {
                let (es, et) = expect[i];
                let bit = t.w * n[i].cross(t.truncate());
                if m == TangentMethod::Lengyel {
                    // Exact on a cube.
                    assert!((t.truncate() - es).length() < 1e-5, "{m:?} vertex {i}: {t} vs {es}");
                    assert!(
                        (bit - et).length() < 1e-5,
                        "{m:?} vertex {i}: bitangent {bit} vs {et}"
                    );
                } else {
                    // The approximative method lets the quad's diagonal pull the tangent off
                    // the axis (by 30 degrees at a corner of one triangle); handedness is right.
                    assert!(t.truncate().dot(es) > 0.85, "{m:?} vertex {i}: {t} vs {es}");
                    assert!(bit.dot(et) > 0.85, "{m:?} vertex {i}: bitangent {bit} vs {et}");
                }
            }
        }
    }

    #[test]
    fn mirrored_uvs_flip_handedness() {
        let (p, n, mut uv, idx, _) = cube();
        let f0 = compute_tangents(&p, &n, Some(&uv), &idx, TangentMethod::Lengyel);
        for t in uv.iter_mut() {
            t.x = 1.0 - t.x;
        }
        let f1 = compute_tangents(&p, &n, Some(&uv), &idx, TangentMethod::Lengyel);
        for (a, b) in f0.tangents.iter().zip(&f1.tangents) {
            assert!((a.truncate() + b.truncate()).length() < 1e-5, "tangent reverses");
            assert_eq!(a.w, -b.w, "handedness flips");
        }
    }

    #[test]
    fn degenerate_cases_fall_back_to_a_unit_orthogonal_frame() {
        // zero-area UV triangle, zero-area 3D triangle, missing UVs.
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO];
        let n = vec![Vec3::Z; 6];
        let uv = vec![Vec2::ZERO, Vec2::ZERO, Vec2::ZERO, Vec2::ZERO, Vec2::X, Vec2::Y];
        let idx = vec![0, 1, 2, 3, 4, 5];
        for uvs in [Some(uv.as_slice()), None] {
            for m in [TangentMethod::Lengyel, TangentMethod::Approximate] {
                let f = compute_tangents(&p, &n, uvs, &idx, m);
                assert_eq!(f.fallback_vertices, 6);
                for t in &f.tangents {
                    assert!(t.is_finite());
                    assert!((t.truncate().length() - 1.0).abs() < 1e-5);
                    assert!(t.truncate().dot(Vec3::Z).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn orthonormal_basis_is_orthonormal_everywhere() {
        for i in 0..1000 {
            let z = -1.0 + 2.0 * (i as f32 + 0.5) / 1000.0;
            let phi = i as f32 * 2.399963;
            let r = (1.0 - z * z).sqrt();
            let n = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            let (t, b) = orthonormal_basis(n);
            assert!((t.length() - 1.0).abs() < 1e-4 && (b.length() - 1.0).abs() < 1e-4);
            assert!(t.dot(n).abs() < 1e-4 && b.dot(n).abs() < 1e-4 && t.dot(b).abs() < 1e-4);
        }
        let (t, _) = orthonormal_basis(Vec3::NEG_Z);
        assert!(t.is_finite());
    }
}

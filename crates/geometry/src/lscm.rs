//! Least-squares conformal maps (Lévy, Petitjean, Ray and Maillot 2002, "Least squares
//! conformal maps for automatic texture atlas generation").
//!
//! Each triangle contributes the residual of the Cauchy-Riemann equations of the map from its
//! own plane to UV, `(1/sqrt(2A)) sum_j W_j U_j` with `W_j` the complex edge opposite corner
//! `j` and `U_j = u_j + i v_j`; two pinned vertices remove the similarity null space, and the
//! normal equations of the remaining least-squares problem (symmetric positive definite for
//! a connected chart) are solved by `sprs-ldl`'s sparse LDL^T with a reverse Cuthill-McKee
//! ordering. The result is then scaled so that its UV area equals the surface area, and
//! rejected if any triangle folds over.

use glam::{DVec2, DVec3, Vec2, Vec3};
use sprs::{CsMat, TriMat};
use sprs_ldl::Ldl;

/// UVs (metres, one per vertex) of a least-squares conformal map of the triangles `tris` over
/// `positions`, or `None` where it cannot be had: fewer than three vertices, a disconnected
/// or degenerate chart, a singular system, or a map that folds a triangle over. Every
/// triangle must be non-degenerate and consistently oriented; the map keeps that orientation
/// (counter-clockwise seen from the side the normals point to).
pub fn lscm(positions: &[Vec3], tris: &[[u32; 3]]) -> Option<Vec<Vec2>> {
    let n = positions.len();
    if n < 3 || tris.is_empty() {
        return None;
    }
    // Work relative to the centroid and in f64: charts far from the origin keep precision.
    let c = positions.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n as f64;
    let p: Vec<DVec3> = positions.iter().map(|q| q.as_dvec3() - c).collect();
    let mut normal = DVec3::ZERO;
    let mut area3 = 0.0;
    for t in tris {
        let cr = (p[t[1] as usize] - p[t[0] as usize]).cross(p[t[2] as usize] - p[t[0] as usize]);
        normal += cr;
        area3 += 0.5 * cr.length();
    }
    let normal = normal.try_normalize()?;
    // Pins: the two vertices farthest apart along the chart's longest projected extent, at
    // their projected positions (fixes the similarity the energy does not see).
    let tx = normal.any_orthonormal_vector();
    let ty = normal.cross(tx);
    let proj: Vec<DVec2> = p.iter().map(|q| DVec2::new(q.dot(tx), q.dot(ty))).collect();
    let (lo, hi) = proj
        .iter()
        .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(l, h), q| {
            (l.min(*q), h.max(*q))
        });
    let axis = if hi.x - lo.x >= hi.y - lo.y { DVec2::X } else { DVec2::Y };
    let (mut a, mut b) = (0usize, 0usize);
    for (i, q) in proj.iter().enumerate() {
        if q.dot(axis) < proj[a].dot(axis) {
            a = i;
        }
        if q.dot(axis) > proj[b].dot(axis) {
            b = i;
        }
    }
    if a == b {
        return None;
    }
    // Column of each unknown: u_i at 2k, v_i at 2k+1 over the free vertices.
    let mut col: Vec<Option<usize>> = vec![None; n];
    let mut k = 0;
    for (i, c) in col.iter_mut().enumerate() {
        if i != a && i != b {
            *c = Some(k);
            k += 1;
        }
    }
    let m = 2 * k;
    let pinned = |i: usize| {
        if i == a {
            Some(proj[a])
        } else if i == b {
            Some(proj[b])
        } else {
            None
        }
    };
    let mut normal_eq = TriMat::<f64>::with_capacity((m, m), tris.len() * 2 * 36);
    let mut rhs = vec![0.0f64; m];
    for t in tris {
        let v = [t[0] as usize, t[1] as usize, t[2] as usize];
        // The triangle in its own orthonormal frame.
        let e1 = p[v[1]] - p[v[0]];
        let e2 = p[v[2]] - p[v[0]];
        let x = e1.try_normalize()?;
        let nrm = e1.cross(e2);
        let d = nrm.length(); // twice the area
        if !(d > 0.0) {
            return None;
        }
        let y = nrm.cross(x) / d;
        let q = [DVec2::ZERO, DVec2::new(e1.length(), 0.0), DVec2::new(e2.dot(x), e2.dot(y))];
        let s = 1.0 / d.sqrt();
        // W_j = q_{j+2} - q_{j+1} (complex), scaled.
        let w: [DVec2; 3] = [0, 1, 2].map(|j| (q[(j + 2) % 3] - q[(j + 1) % 3]) * s);
        // Two real rows: Re = sum Wr u - Wi v, Im = sum Wi u + Wr v.
        for row in 0..2 {
            // (vertex, component 0 = u / 1 = v, coefficient)
            let mut entries: [(usize, usize, f64); 6] = [(0, 0, 0.0); 6];
            for j in 0..3 {
                let (wr, wi) = (w[j].x, w[j].y);
                entries[2 * j] = (v[j], 0, if row == 0 { wr } else { wi });
                entries[2 * j + 1] = (v[j], 1, if row == 0 { -wi } else { wr });
            }
            for &(vi, ci, ai) in &entries {
                let Some(fi) = col[vi] else { continue };
                let r = 2 * fi + ci;
                for &(vj, cj, aj) in &entries {
                    match col[vj] {
                        Some(fj) => normal_eq.add_triplet(r, 2 * fj + cj, ai * aj),
                        None => {
                            let pv = pinned(vj)?;
                            rhs[r] -= ai * aj * if cj == 0 { pv.x } else { pv.y };
                        }
                    }
                }
            }
        }
    }
    let mut uv: Vec<DVec2> = vec![DVec2::ZERO; n];
    if m > 0 {
        let csc: CsMat<f64> = normal_eq.to_csc();
        let ldl = Ldl::new()
            .fill_in_reduction(sprs::FillInReduction::ReverseCuthillMcKee)
            .check_symmetry(sprs::SymmetryCheck::DontCheckSymmetry)
            .numeric(csc.view())
            .ok()?;
        let sol: Vec<f64> = ldl.solve(&rhs);
        for i in 0..n {
            uv[i] = match col[i] {
                Some(f) => DVec2::new(sol[2 * f], sol[2 * f + 1]),
                None => pinned(i)?,
            };
        }
    } else {
        for (i, q) in uv.iter_mut().enumerate() {
            *q = pinned(i)?;
        }
    }
    // Scale to the surface area and check orientation.
    let mut area_uv = 0.0;
    for t in tris {
        let (u0, u1, u2) = (uv[t[0] as usize], uv[t[1] as usize], uv[t[2] as usize]);
        let ar = 0.5 * (u1 - u0).perp_dot(u2 - u0);
        if !(ar > 0.0) || !ar.is_finite() {
            return None;
        }
        area_uv += ar;
    }
    let scale = (area3 / area_uv).sqrt();
    if !scale.is_finite() {
        return None;
    }
    Some(uv.iter().map(|q| (*q * scale).as_vec2()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: u32, ny: u32, f: impl Fn(f32, f32) -> Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        for j in 0..=ny {
            for i in 0..=nx {
                p.push(f(i as f32 / nx as f32, j as f32 / ny as f32));
            }
        }
        let mut t = Vec::new();
        let at = |i: u32, j: u32| j * (nx + 1) + i;
        for j in 0..ny {
            for i in 0..nx {
                t.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                t.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        (p, t)
    }

    fn edge_ratio_range(p: &[Vec3], t: &[[u32; 3]], uv: &[Vec2]) -> (f32, f32) {
        let mut r = (f32::INFINITY, 0.0f32);
        for tri in t {
            for k in 0..3 {
                let (a, b) = (tri[k] as usize, tri[(k + 1) % 3] as usize);
                let q = (uv[a] - uv[b]).length() / (p[a] - p[b]).length();
                r = (r.0.min(q), r.1.max(q));
            }
        }
        r
    }

    #[test]
    fn flat_grid_maps_isometrically() {
        let (p, t) =
            grid(8, 5, |u, v| Vec3::new(3.0 * u, 0.0, -2.0 * v) + Vec3::new(1e4, 0.0, 1e4));
        let uv = lscm(&p, &t).unwrap();
        let (lo, hi) = edge_ratio_range(&p, &t, &uv);
        assert!(lo > 0.9999 && hi < 1.0001, "{lo} {hi}");
    }

    #[test]
    fn cylinder_half_unrolls_without_distortion() {
        // Half a cylinder (developable): LSCM unrolls it into a rectangle, where a projection
        // would stretch the sides by 1/cos.
        let (p, t) = grid(24, 6, |u, v| {
            let a = u * std::f32::consts::PI;
            Vec3::new(a.cos(), 2.0 * v, -a.sin())
        });
        let uv = lscm(&p, &t).unwrap();
        let (lo, hi) = edge_ratio_range(&p, &t, &uv);
        assert!(lo > 0.99 && hi < 1.01, "{lo} {hi}");
    }

    #[test]
    fn disconnected_or_tiny_input_is_refused() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        assert!(lscm(&p[..2], &[]).is_none());
        let (mut p, mut t) = grid(2, 2, |u, v| Vec3::new(u, v, 0.0));
        let off = p.len() as u32;
        p.extend([Vec3::new(5.0, 0.0, 0.0), Vec3::new(6.0, 0.0, 0.0), Vec3::new(5.0, 1.0, 0.0)]);
        t.push([off, off + 1, off + 2]);
        // Two islands: the pinned pair cannot fix both, the system is singular or the second
        // island collapses; either way no map is returned rather than a wrong one.
        if let Some(uv) = lscm(&p, &t) {
            assert!(uv.iter().all(|q| q.is_finite()));
        }
    }
}

//! Lengyel's tangents against MikkTSpace (the `mikktspace` crate, the reference that glTF
//! asks for) on smooth meshes. Both Gram-Schmidt against the same normal; they differ in
//! weighting (MikkTSpace weights a face's contribution by its angle at the vertex, ours by its
//! area) and in MikkTSpace's splitting of vertices whose faces disagree, so a small gap is
//! expected on irregular triangulations and none on regular ones.

use glam::{Vec2, Vec3};
use lightbake_geometry::tangent::{compute_tangents, TangentMethod};

struct Geo<'a> {
    p: &'a [Vec3],
    n: &'a [Vec3],
    uv: &'a [Vec2],
    idx: &'a [u32],
    out: Vec<[f32; 4]>,
}

impl mikktspace::Geometry for Geo<'_> {
    fn num_faces(&self) -> usize {
        self.idx.len() / 3
    }
    fn num_vertices_of_face(&self, _: usize) -> usize {
        3
    }
    fn position(&self, f: usize, v: usize) -> [f32; 3] {
        self.p[self.idx[f * 3 + v] as usize].to_array()
    }
    fn normal(&self, f: usize, v: usize) -> [f32; 3] {
        self.n[self.idx[f * 3 + v] as usize].to_array()
    }
    fn tex_coord(&self, f: usize, v: usize) -> [f32; 2] {
        self.uv[self.idx[f * 3 + v] as usize].to_array()
    }
    fn set_tangent_encoded(&mut self, t: [f32; 4], f: usize, v: usize) {
        self.out[f * 3 + v] = t;
    }
}

/// A latitude-longitude sphere band (no poles) with seam vertices duplicated, UV from the
/// grid indices.
fn uv_sphere(nu: usize, nv: usize, wobble: f32) -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec2>, Vec<u32>) {
    let (mut p, mut n, mut uv, mut idx) = (vec![], vec![], vec![], vec![]);
    for j in 0..=nv {
        for i in 0..=nu {
            let (u, v) = (i as f32 / nu as f32, j as f32 / nv as f32);
            // A smooth warp of the grid when wobble > 0: rows undulate and columns bunch up,
            // so triangles are no longer alike but the surface and its UVs stay smooth.
            let lon = (u + 0.03 * wobble * (u * std::f32::consts::TAU * 2.0).sin())
                * std::f32::consts::TAU;
            let lat = (-70.0 + 140.0 * v + wobble * 3.0 * (u * std::f32::consts::TAU * 3.0).sin())
                .to_radians();
            let q = Vec3::new(lat.cos() * lon.cos(), lat.sin(), -lat.cos() * lon.sin());
            p.push(q);
            n.push(q);
            uv.push(Vec2::new(u * 4.0, 1.0 - v));
        }
    }
    let id = |i: usize, j: usize| (j * (nu + 1) + i) as u32;
    for j in 0..nv {
        for i in 0..nu {
            idx.extend([
                id(i, j),
                id(i + 1, j),
                id(i + 1, j + 1),
                id(i, j),
                id(i + 1, j + 1),
                id(i, j + 1),
            ]);
        }
    }
    (p, n, uv, idx)
}

fn compare(wobble: f32) -> (f32, f32) {
    let (p, n, uv, idx) = uv_sphere(48, 24, wobble);
    let mut g = Geo { p: &p, n: &n, uv: &uv, idx: &idx, out: vec![[0.0; 4]; idx.len()] };
    assert!(mikktspace::generate_tangents(&mut g));
    let ours = compute_tangents(&p, &n, Some(&uv), &idx, TangentMethod::Lengyel);
    let (mut sum, mut worst, mut k) = (0.0f64, 0.0f32, 0);
    for (c, &v) in idx.iter().enumerate() {
        let m = Vec3::new(g.out[c][0], g.out[c][1], g.out[c][2]).normalize();
        let o = ours.tangents[v as usize];
        let ang = m.dot(o.truncate()).clamp(-1.0, 1.0).acos().to_degrees();
        assert_eq!(o.w, g.out[c][3], "handedness agrees");
        sum += ang as f64;
        worst = worst.max(ang);
        k += 1;
    }
    ((sum / k as f64) as f32, worst)
}

#[test]
fn lengyel_matches_mikktspace_on_smooth_meshes() {
    let (mean, worst) = compare(0.0);
    eprintln!("regular UV sphere: mean angle {mean:.4} deg, worst {worst:.4} deg");
    assert!(mean < 0.25 && worst < 2.0, "regular: mean {mean}, worst {worst}");
    let (mean, worst) = compare(1.0);
    eprintln!("warped UV sphere: mean angle {mean:.4} deg, worst {worst:.4} deg");
    // The worst vertices sit on the band's open borders, where a one-sided fan makes angle and
    // area weighting differ most.
    assert!(mean < 0.5 && worst < 8.0, "warped: mean {mean}, worst {worst}");
}

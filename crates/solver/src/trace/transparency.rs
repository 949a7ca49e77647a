//! Stochastic transparency along rays: alpha cut-outs (`MASK`), blended surfaces (`BLEND`)
//! and thin transmissive ones (`KHR_materials_transmission`).
//!
//! glTF's `BLEND` is the *over* operator: alpha is the fraction of the surface that is there
//! (its coverage), and the rest lets light through untinted. `KHR_materials_transmission`
//! lets the covered part transmit `transmission x baseColor` (a thin coloured sheet). So one
//! draw `u` per surface decides, for coverage `a` (alpha for `BLEND`, 1 otherwise) and
//! transmission `t`: `u < a (1 - t)` stops the ray, `u < a` passes it tinted by the base
//! colour, and the rest passes it untinted. One surface's expected transmittance is then
//! `(1 - a) + a t baseColor`: `1 - alpha` for a `BLEND` sheet whatever its colour, `t x
//! baseColor` for a transmissive one; a `MASK` cut-out passes (untinted) or stops.
//!
//! The decision at each surface is an independent draw: one random key per ray, hashed with
//! the triangle hit (Wyman and McGuire's hashed alpha testing, 2017, keyed per ray rather than
//! per object-space position). So two layers of opacity `o` pass `(1 - o)^2` of the light, as
//! they should, and not `1 - o` as one shared draw per ray gives; and since the draw depends on
//! the triangle, not on the order the BVH visits hits, results stay deterministic.

use crate::trace::bvh::Hit;
use crate::trace::sampling::{mix64, Rng};
use crate::trace::surface::BakeScene;
use glam::Vec3;

/// One ray's transparency draws: a key from the ray's random stream, hashed with each hit.
#[derive(Clone, Copy, Debug)]
pub struct RayKey(u64);

impl RayKey {
    /// Draws the key of one ray (two 32-bit numbers from `rng`).
    pub fn draw(rng: &mut Rng) -> RayKey {
        RayKey(((rng.next_u32() as u64) << 32) | rng.next_u32() as u64)
    }

    /// Uniform in [0, 1), independent between triangles (and between rays).
    pub fn uniform(self, triangle: u32) -> f32 {
        (mix64(self.0 ^ mix64(triangle as u64 ^ 0x7A4E_5B1D)) >> 40) as f32 * (1.0 / 16_777_216.0)
    }
}

/// The surfaces a ray passed, with the draw that let it through, for their tint (a triangle
/// can be met twice where the BVH references it from two leaves: it counts once).
#[derive(Default)]
struct Passed(Vec<(u32, f32, f32, f32)>);

impl Passed {
    /// Product of the tints of the passed surfaces that satisfy `keep(triangle, b1, b2)`.
    fn tint(mut self, s: &BakeScene, keep: impl Fn(u32, f32, f32) -> bool) -> Vec3 {
        self.0.sort_by_key(|p| p.0);
        self.0.dedup_by_key(|p| p.0);
        self.0
            .iter()
            .filter(|p| keep(p.0, p.1, p.2))
            .fold(Vec3::ONE, |acc, &(t, b1, b2, u)| acc * s.pass_tint(t, b1, b2, u))
    }
}

impl BakeScene<'_> {
    /// The colour that light passing through triangle `t` at `(b1, b2)` with the draw `u`
    /// (at least the surface's opacity) is multiplied by: the base colour where the draw fell
    /// in the covered part of a transmissive surface, `opacity <= u < coverage`, else white
    /// (the uncovered part of a `BLEND` surface, a `MASK` cut-out).
    pub fn pass_tint(&self, t: u32, b1: f32, b2: f32, u: f32) -> Vec3 {
        let m = self.material(t);
        if m.transmission > 0.0 && u < self.coverage(t, b1, b2) {
            self.base_color(m, self.uv0_at(t, b1, b2)).truncate().clamp(Vec3::ZERO, Vec3::ONE)
        } else {
            Vec3::ONE
        }
    }

    /// The closest surface that stops the ray from `org` along `dir` (unit), and the product
    /// of the tints of the surfaces it passed before it (see the module docs).
    pub fn trace(&self, org: Vec3, dir: Vec3, rng: &mut Rng) -> (Option<Hit>, Vec3) {
        if !self.alpha_test {
            return (self.bvh.closest(org, dir, f32::INFINITY, |_, _, _| true), Vec3::ONE);
        }
        let key = RayKey::draw(rng);
        let mut passed = Passed::default();
        let hit = self.bvh.closest(org, dir, f32::INFINITY, |t, b1, b2| {
            let u = key.uniform(t);
            let stops = self.opacity(t, b1, b2) > u;
            if !stops {
                passed.0.push((t, b1, b2, u));
            }
            stops
        });
        // Only the surfaces in front of the hit tint the ray (traversal may have passed some
        // beyond it before finding it).
        let limit = hit.map_or(f32::INFINITY, |h| h.t);
        let tint = passed.tint(self, |t, b1, b2| {
            let tri = &self.bvh.triangles[t as usize];
            let p = tri[0] * (1.0 - b1 - b2) + tri[1] * b1 + tri[2] * b2;
            hit.is_none_or(|h| h.triangle != t) && (p - org).dot(dir) < limit
        });
        (hit, tint)
    }

    /// The fraction of light (RGB) that crosses the segment from `org` along `dir` (unit) up
    /// to `dist`: zero when an opaque surface or a stochastic stop blocks it, else the tints of
    /// the surfaces passed.
    pub fn transmittance(&self, org: Vec3, dir: Vec3, dist: f32, rng: &mut Rng) -> Vec3 {
        if !self.alpha_test {
            return if self.bvh.occluded(org, dir, dist, |_, _, _| true) {
                Vec3::ZERO
            } else {
                Vec3::ONE
            };
        }
        let key = RayKey::draw(rng);
        let mut passed = Passed::default();
        let blocked = self.bvh.occluded(org, dir, dist, |t, b1, b2| {
            let u = key.uniform(t);
            let stops = self.opacity(t, b1, b2) > u;
            if !stops {
                passed.0.push((t, b1, b2, u));
            }
            stops
        });
        if blocked {
            Vec3::ZERO
        } else {
            passed.tint(self, |_, _, _| true)
        }
    }
}

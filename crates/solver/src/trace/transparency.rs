//! Stochastic transparency along rays: alpha cut-outs (`MASK`), blended surfaces (`BLEND`)
//! and thin transmissive ones (`KHR_materials_transmission`).
//!
//! A surface of opacity `o` stops a ray with probability `o` and otherwise lets it pass,
//! tinted by its base colour, so the expected transmittance of one surface is `(1 - o) x
//! baseColor`: `(1 - alpha) x baseColor` for `BLEND`, `transmission x baseColor` for
//! transmission (a thin coloured sheet), 1 or 0 for a `MASK` cut-out, which is not tinted.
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
use lightbake_scene::AlphaMode;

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

/// The surfaces a ray passed, for their tint (a triangle can be met twice where the BVH
/// references it from two leaves: it counts once).
#[derive(Default)]
struct Passed(Vec<(u32, f32, f32)>);

impl Passed {
    /// Product of the tints of the passed surfaces that satisfy `keep(triangle, b1, b2)`.
    fn tint(mut self, s: &BakeScene, keep: impl Fn(u32, f32, f32) -> bool) -> Vec3 {
        self.0.sort_by_key(|p| p.0);
        self.0.dedup_by_key(|p| p.0);
        self.0
            .iter()
            .filter(|p| keep(p.0, p.1, p.2))
            .fold(Vec3::ONE, |acc, &(t, b1, b2)| acc * s.pass_tint(t, b1, b2))
    }
}

impl BakeScene<'_> {
    /// The colour that light passing through triangle `t` at `(b1, b2)` is multiplied by:
    /// the base colour for `BLEND` and transmissive materials, white for a `MASK` cut-out.
    pub fn pass_tint(&self, t: u32, b1: f32, b2: f32) -> Vec3 {
        let m = self.material(t);
        if m.alpha_mode == AlphaMode::Blend || m.transmission > 0.0 {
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
            let stops = self.opacity(t, b1, b2) > key.uniform(t);
            if !stops {
                passed.0.push((t, b1, b2));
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
            let stops = self.opacity(t, b1, b2) > key.uniform(t);
            if !stops {
                passed.0.push((t, b1, b2));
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

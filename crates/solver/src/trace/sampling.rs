//! Random numbers and warps. Every texel seeds its own generator from (seed, page, texel,
//! pass), so results do not depend on the thread count or the order of work.

use glam::{Vec2, Vec3};

/// PCG32 (O'Neill 2014), XSH-RR output.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

/// SplitMix64 finaliser, to turn structured keys into well-mixed seeds.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator for the stream identified by the key parts.
    pub fn new(seed: u64, a: u64, b: u64, c: u64) -> Rng {
        let s = mix64(seed ^ mix64(a ^ mix64(b ^ mix64(c))));
        let mut r = Rng { state: 0, inc: (mix64(s ^ 0xDA3E_39CB_94B9_5BDB) << 1) | 1 };
        r.next_u32();
        r.state = r.state.wrapping_add(s);
        r.next_u32();
        r
    }

    /// Next 32 random bits.
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// Two uniforms.
    pub fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.f32(), self.f32())
    }
}

/// Cosine-weighted direction about unit `n` (pdf `cos / pi`), by Malley's method on a concentric
/// disk (Shirley and Chiu 1997).
pub fn cosine_hemisphere(n: Vec3, u: Vec2) -> Vec3 {
    let a = 2.0 * u - Vec2::ONE;
    let (r, phi) = if a.x == 0.0 && a.y == 0.0 {
        (0.0, 0.0)
    } else if a.x.abs() > a.y.abs() {
        (a.x, std::f32::consts::FRAC_PI_4 * (a.y / a.x))
    } else {
        (a.y, std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (a.x / a.y))
    };
    let (x, y) = (r * phi.cos(), r * phi.sin());
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    let (t, b) = lightbake_geometry::tangent::orthonormal_basis(n);
    (t * x + b * y + n * z).normalize_or(n)
}

/// Uniform direction on the hemisphere about unit `n` (pdf `1 / 2pi`).
pub fn uniform_hemisphere(n: Vec3, u: Vec2) -> Vec3 {
    let z = u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * u.y;
    let (t, b) = lightbake_geometry::tangent::orthonormal_basis(n);
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * z).normalize_or(n)
}

/// Uniform point on a triangle (barycentrics b1, b2), Turk's square-root map.
pub fn uniform_triangle(u: Vec2) -> (f32, f32) {
    let s = u.x.sqrt();
    (s * (1.0 - u.y), s * u.y)
}

/// Uniform direction in a cone of half-angle `theta_max` about unit `axis`.
pub fn uniform_cone(axis: Vec3, cos_max: f32, u: Vec2) -> Vec3 {
    let cos_t = 1.0 - u.x * (1.0 - cos_max);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = std::f32::consts::TAU * u.y;
    let (t, b) = lightbake_geometry::tangent::orthonormal_basis(axis);
    (t * (sin_t * phi.cos()) + b * (sin_t * phi.sin()) + axis * cos_t).normalize_or(axis)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_sampling_has_mean_cosine_two_thirds() {
        // E[cos] under pdf cos/pi is 2/3.
        let mut r = Rng::new(1, 2, 3, 4);
        let n = Vec3::new(0.3, 0.9, -0.2).normalize();
        let m: f64 =
            (0..200_000).map(|_| cosine_hemisphere(n, r.vec2()).dot(n) as f64).sum::<f64>()
                / 200_000.0;
        assert!((m - 2.0 / 3.0).abs() < 0.003, "{m}");
    }

    #[test]
    fn streams_differ_and_repeat() {
        let a: Vec<u32> = {
            let mut r = Rng::new(7, 0, 0, 1);
            (0..4).map(|_| r.next_u32()).collect()
        };
        let b: Vec<u32> = {
            let mut r = Rng::new(7, 0, 0, 1);
            (0..4).map(|_| r.next_u32()).collect()
        };
        let c: Vec<u32> = {
            let mut r = Rng::new(7, 0, 0, 2);
            (0..4).map(|_| r.next_u32()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}

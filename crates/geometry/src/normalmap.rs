//! Bump (height) maps to tangent-space normal maps, as in the lecture.
//!
//! The lecture's forward differences `-b_s = b[s,t] - b[s+1,t]`, `-b_t = b[s,t] - b[s,t+1]`
//! give the perturbed normal `(-b_s, -b_t, 1)` before normalisation; a central-difference and a
//! Sobel option are smoother. Normals are stored with the lecture's scale and bias,
//! `R = (x + 1) / 2`, and decoded by its inverse, `x = 2R - 1`.
//!
//! Conventions: heights are in [0, 1]; `strength` is the height, in texels, of a full-range
//! step (so a ramp rising by 1/W per texel with strength W has slope 1, a 45 degree normal).
//! Image rows run top to bottom, so +t (down the image) is texture space +v; the normal map's
//! green channel follows glTF (+Y up in tangent space is -v), hence the sign flip on t.

use glam::Vec3;

/// How the height map's derivatives are estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Derivative {
    /// The lecture's one-sided differences `b[s,t] - b[s+1,t]`.
    #[default]
    Forward,
    /// Central differences `(b[s+1,t] - b[s-1,t]) / 2`: symmetric, half a texel smoother.
    Central,
    /// The 3x3 Sobel operator (normalised to a unit slope response): smoothest.
    Sobel,
}

/// What happens at the image border.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Border {
    /// Wrap around (for tiling textures).
    #[default]
    Wrap,
    /// Repeat the edge texel.
    Clamp,
}

/// Options of [`height_to_normal`]; every field has a default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalMapOptions {
    /// Height of a full 0..1 step, in texels (default 1.0).
    pub strength: f32,
    /// Derivative estimator (default forward differences, as in the lecture).
    pub derivative: Derivative,
    /// Border handling (default wrap).
    pub border: Border,
}

impl Default for NormalMapOptions {
    fn default() -> Self {
        NormalMapOptions { strength: 1.0, derivative: Derivative::Forward, border: Border::Wrap }
    }
}

/// Converts a height map (`width x height`, values in [0, 1], row-major, top row first) to unit
/// tangent-space normals (x along +s, y along -t as glTF expects, z out of the surface).
pub fn height_to_normal(
    heights: &[f32],
    width: usize,
    height: usize,
    opts: &NormalMapOptions,
) -> Vec<Vec3> {
    assert_eq!(heights.len(), width * height, "height map size mismatch");
    let at = |x: isize, y: isize| -> f32 {
        let (w, h) = (width as isize, height as isize);
        let (x, y) = match opts.border {
            Border::Wrap => (x.rem_euclid(w), y.rem_euclid(h)),
            Border::Clamp => (x.clamp(0, w - 1), y.clamp(0, h - 1)),
        };
        heights[(y * w + x) as usize]
    };
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height as isize {
        for x in 0..width as isize {
            // (ds, dt): height change per texel along +s (right) and +t (down).
            let (ds, dt) = match opts.derivative {
                Derivative::Forward => (at(x + 1, y) - at(x, y), at(x, y + 1) - at(x, y)),
                Derivative::Central => {
                    (0.5 * (at(x + 1, y) - at(x - 1, y)), 0.5 * (at(x, y + 1) - at(x, y - 1)))
                }
                Derivative::Sobel => {
                    let gx = (at(x + 1, y - 1) + 2.0 * at(x + 1, y) + at(x + 1, y + 1))
                        - (at(x - 1, y - 1) + 2.0 * at(x - 1, y) + at(x - 1, y + 1));
                    let gy = (at(x - 1, y + 1) + 2.0 * at(x, y + 1) + at(x + 1, y + 1))
                        - (at(x - 1, y - 1) + 2.0 * at(x, y - 1) + at(x + 1, y - 1));
                    (gx / 8.0, gy / 8.0)
                }
            };
            let (bs, bt) = (ds * opts.strength, dt * opts.strength);
            // n' = (-b_s, -b_t, 1) in (s, t, n); tangent-space y points along -t.
            out.push(Vec3::new(-bs, bt, 1.0).normalize());
        }
    }
    out
}

/// Scale and bias a unit normal into 8-bit RGB: `R = (x + 1) / 2`.
pub fn encode_normal(n: Vec3) -> [u8; 3] {
    let e = |c: f32| (((c + 1.0) * 0.5).clamp(0.0, 1.0) * 255.0).round() as u8;
    [e(n.x), e(n.y), e(n.z)]
}

/// Inverse of [`encode_normal`]: `x = 2R - 1`, renormalised.
pub fn decode_normal(rgb: [u8; 3]) -> Vec3 {
    let d = |c: u8| c as f32 / 255.0 * 2.0 - 1.0;
    Vec3::new(d(rgb[0]), d(rgb[1]), d(rgb[2])).normalize_or(Vec3::Z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_height_map_gives_straight_up_normals() {
        let h = vec![0.37; 16 * 8];
        for d in [Derivative::Forward, Derivative::Central, Derivative::Sobel] {
            let n = height_to_normal(
                &h,
                16,
                8,
                &NormalMapOptions { derivative: d, strength: 5.0, ..Default::default() },
            );
            assert!(n.iter().all(|n| (*n - Vec3::Z).length() < 1e-6), "{d:?}");
        }
    }

    #[test]
    fn linear_ramp_gives_analytic_slope() {
        // Height rises by 1/64 per texel to the right; with strength 32 the slope is 0.5,
        // so n = (-0.5, 0, 1)/|.|. Clamp avoids the wrap-around seam.
        let (w, h) = (64usize, 4usize);
        let hm: Vec<f32> = (0..w * h).map(|i| (i % w) as f32 / w as f32).collect();
        for d in [Derivative::Forward, Derivative::Central, Derivative::Sobel] {
            let opts = NormalMapOptions { strength: 32.0, derivative: d, border: Border::Clamp };
            let n = height_to_normal(&hm, w, h, &opts);
            let expect = Vec3::new(-0.5, 0.0, 1.0).normalize();
            // Interior texels only: borders see the clamp.
            for y in 1..h - 1 {
                for x in 1..w - 1 {
                    assert!(
                        (n[y * w + x] - expect).length() < 1e-5,
                        "{d:?} at {x},{y}: {}",
                        n[y * w + x]
                    );
                }
            }
        }
    }

    #[test]
    fn ramp_down_the_image_tilts_normal_towards_plus_y() {
        // Height increasing downwards (+t) means the surface faces up the image, which is +Y in
        // glTF tangent space.
        let (w, h) = (4usize, 32usize);
        let hm: Vec<f32> = (0..w * h).map(|i| (i / w) as f32 / h as f32).collect();
        let n = height_to_normal(
            &hm,
            w,
            h,
            &NormalMapOptions { strength: 32.0, border: Border::Clamp, ..Default::default() },
        );
        assert!(n[5 * w + 1].y > 0.6);
    }

    #[test]
    fn encode_decode_round_trip_within_one_step() {
        let mut worst = 0.0f32;
        for i in 0..2000 {
            let a = i as f32 * 0.61803;
            let b = (i as f32 * 0.1234).sin() * 0.5 + 0.5;
            let n = Vec3::new(a.cos() * b, a.sin() * b, (1.0 - b * b).max(0.0).sqrt()).normalize();
            let r = decode_normal(encode_normal(n));
            // One 8-bit step in the encoded domain is 2/255 in [-1, 1].
            for c in 0..3 {
                worst = worst.max((r[c] - n[c]).abs());
            }
        }
        assert!(worst < 2.0 / 255.0, "worst component error {worst}");
    }
}

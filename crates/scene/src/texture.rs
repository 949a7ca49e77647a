//! Texture sampling: wrap modes, bilinear filtering and sRGB decoding.

use crate::model::{Texture, Wrap};
use glam::{Vec2, Vec4};

/// Converts one sRGB-encoded channel in [0, 1] to linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Something that can be sampled at a texture coordinate.
pub trait Sampled {
    /// Bilinear sample at `uv` (glTF convention: v = 0 is the top row). With `srgb`, RGB are
    /// decoded to linear before filtering; alpha is always linear.
    fn sample(&self, uv: Vec2, srgb: bool) -> Vec4;
}

fn wrap(i: i64, n: u32, mode: Wrap) -> usize {
    let n = n as i64;
    (match mode {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::Clamp => i.clamp(0, n - 1),
        Wrap::Mirror => {
            let p = i.rem_euclid(2 * n);
            if p < n {
                p
            } else {
                2 * n - 1 - p
            }
        }
    }) as usize
}

impl Texture {
    /// The texel at integer coordinates after wrapping, as floats in [0, 1].
    pub fn texel(&self, x: i64, y: i64, srgb: bool) -> Vec4 {
        let xi = wrap(x, self.width, self.wrap_s);
        let yi = wrap(y, self.height, self.wrap_t);
        let p = self.rgba8[yi * self.width as usize + xi];
        let f = |c: u8| c as f32 / 255.0;
        if srgb {
            Vec4::new(
                srgb_to_linear(f(p[0])),
                srgb_to_linear(f(p[1])),
                srgb_to_linear(f(p[2])),
                f(p[3]),
            )
        } else {
            Vec4::new(f(p[0]), f(p[1]), f(p[2]), f(p[3]))
        }
    }
}

impl Sampled for Texture {
    fn sample(&self, uv: Vec2, srgb: bool) -> Vec4 {
        if !uv.is_finite() {
            return self.texel(0, 0, srgb);
        }
        let x = uv.x as f64 * self.width as f64 - 0.5;
        let y = uv.y as f64 * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let a = self.texel(x0, y0, srgb).lerp(self.texel(x0 + 1, y0, srgb), fx);
        let b = self.texel(x0, y0 + 1, srgb).lerp(self.texel(x0 + 1, y0 + 1, srgb), fx);
        a.lerp(b, fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tex(px: Vec<[u8; 4]>, w: u32, h: u32, m: Wrap) -> Texture {
        Texture {
            name: "t".into(),
            width: w,
            height: h,
            rgba8: px,
            wrap_s: m,
            wrap_t: m,
            encoded: vec![],
            mime_type: "image/png".into(),
        }
    }

    #[test]
    fn bilinear_midpoint_and_wrap() {
        let t = tex(vec![[0, 0, 0, 255], [255, 255, 255, 255]], 2, 1, Wrap::Clamp);
        // Centre of the image lies between the two texel centres: the mean.
        let v = t.sample(Vec2::new(0.5, 0.5), false);
        assert!((v.x - 0.5).abs() < 1e-6);
        // Clamp: far left is the left texel.
        assert_eq!(t.sample(Vec2::new(-3.0, 0.5), false).x, 0.0);
        let r = tex(vec![[0, 0, 0, 255], [255, 255, 255, 255]], 2, 1, Wrap::Repeat);
        // Repeat: u = 1.25 is texel centre 0 of the next tile.
        assert!(r.sample(Vec2::new(1.25, 0.5), false).x.abs() < 1e-6);
    }

    #[test]
    fn srgb_decoding_matches_reference_points() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_to_linear(0.5) - 0.21404).abs() < 1e-4);
    }
}

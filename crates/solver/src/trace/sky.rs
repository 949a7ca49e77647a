//! The sky: a constant radiance, or an equirectangular environment map (linear EXR).
//!
//! Map convention (as Mitsuba's `envmap` once its +Y-up frame is matched): a direction `d`
//! maps to `u = 0.5 + atan2(d.x, -d.z) / (2 pi)`, `v = acos(d.y) / pi`, so the top row is
//! straight up and the image centre looks down -Z.

use crate::lightmap::files::read_exr;
use crate::SolverError;
use glam::Vec3;
use std::path::Path;
use std::sync::Arc;

/// An equirectangular radiance map.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvMap {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Linear radiance, row-major, top row = up.
    pub texels: Vec<Vec3>,
}

/// Where escaping rays take their radiance from.
#[derive(Clone, Debug, PartialEq)]
pub enum Sky {
    /// The same radiance in every direction, W sr^-1 m^-2.
    Constant(Vec3),
    /// An environment map.
    Map(Arc<EnvMap>),
}

impl EnvMap {
    /// Reads a map from an EXR file; fails on a zero-size or non-finite map.
    pub fn load(path: &Path) -> Result<EnvMap, SolverError> {
        let (width, height, texels) = read_exr(path)?;
        if width == 0 || height == 0 {
            return Err(SolverError::Output {
                path: path.to_owned(),
                message: "sky map has zero size".into(),
            });
        }
        if let Some(i) = texels.iter().position(|t| !t.is_finite() || t.min_element() < 0.0) {
            return Err(SolverError::Output {
                path: path.to_owned(),
                message: format!("sky map pixel {i} is negative, NaN or Inf"),
            });
        }
        Ok(EnvMap { width, height, texels })
    }

    /// Bilinear radiance seen along unit direction `d`.
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let u = 0.5 + d.x.atan2(-d.z) / std::f32::consts::TAU;
        let v = d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
        let x = u * self.width as f32 - 0.5;
        let y = (v * self.height as f32 - 0.5).clamp(0.0, self.height as f32 - 1.0);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let w = self.width as i64;
        let at = |xi: i64, yi: i64| {
            let xi = xi.rem_euclid(w) as usize;
            let yi = (yi.clamp(0, self.height as i64 - 1)) as usize;
            self.texels[yi * self.width as usize + xi]
        };
        let (x0, y0) = (x0 as i64, y0 as i64);
        at(x0, y0).lerp(at(x0 + 1, y0), fx).lerp(at(x0, y0 + 1).lerp(at(x0 + 1, y0 + 1), fx), fy)
    }

    /// Solid-angle-weighted mean radiance (for reports).
    pub fn mean(&self) -> Vec3 {
        let (mut s, mut wsum) = (Vec3::ZERO, 0.0f64);
        for y in 0..self.height {
            let theta = (y as f32 + 0.5) / self.height as f32 * std::f32::consts::PI;
            let w = theta.sin() as f64;
            for x in 0..self.width {
                s += self.texels[(y * self.width + x) as usize] * w as f32;
                wsum += w;
            }
        }
        s / wsum as f32
    }
}

impl Sky {
    /// Radiance along unit direction `d`.
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        match self {
            Sky::Constant(c) => *c,
            Sky::Map(m) => m.radiance(d),
        }
    }
    /// Mean radiance, for the plan and reports.
    pub fn mean(&self) -> Vec3 {
        match self {
            Sky::Constant(c) => *c,
            Sky::Map(m) => m.mean(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_directions_land_on_the_documented_pixels() {
        // 4 x 2 map: top row up, bottom row down; columns by azimuth.
        let texels = (0..8).map(|i| Vec3::splat(i as f32)).collect();
        let m = EnvMap { width: 4, height: 2, texels };
        assert!(m.radiance(Vec3::Y).x < 4.0, "up reads the top row");
        assert!(m.radiance(Vec3::NEG_Y).x >= 4.0, "down reads the bottom row");
        let uni = EnvMap { width: 8, height: 4, texels: vec![Vec3::splat(2.5); 32] };
        assert!((uni.mean() - Vec3::splat(2.5)).length() < 1e-5);
        assert!(
            (uni.radiance(Vec3::new(0.3, -0.2, 0.9).normalize()) - Vec3::splat(2.5)).length()
                < 1e-6
        );
    }
}

//! Light-map files: linear HDR EXR (32-bit float RGB) and tone-mapped sRGB PNG previews, both
//! written to a temporary name and renamed so an interrupted bake never leaves a half file.

use crate::SolverError;
use glam::Vec3;
use std::path::{Path, PathBuf};

fn tmp_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(format!(".{}.tmp", std::process::id()));
    PathBuf::from(s)
}

fn io(path: &Path, e: impl std::fmt::Display) -> SolverError {
    SolverError::Output { path: path.to_owned(), message: e.to_string() }
}

/// Writes linear RGB values (row-major, top row first) as a float EXR.
pub fn write_exr(path: &Path, width: u32, height: u32, v: &[Vec3]) -> Result<(), SolverError> {
    if width == 0 || height == 0 || v.len() != (width * height) as usize {
        return Err(io(path, format!("bad image size {width}x{height} for {} values", v.len())));
    }
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| io(path, e))?;
    }
    // The exr crate picks the format from the extension: keep `.exr` last in the temp name.
    let tmp = path.with_extension(format!("{}.tmp.exr", std::process::id()));
    use exr::prelude::*;
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let c = v[y * width as usize + x];
        (c.x, c.y, c.z)
    });
    // ZIP over scan lines in increasing order: lossless, and the same bytes every time (the
    // default, RLE tiles in unspecified order, is not).
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::default(),
        encoding,
        channels,
    );
    Image::from_layer(layer).write().non_parallel().to_file(&tmp).map_err(|e| io(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io(path, e))
}

/// Reads the first RGB(A) layer of an EXR as linear values.
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<Vec3>), SolverError> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), res.height(), vec![Vec3::ZERO; res.width() * res.height()]),
        |px: &mut (usize, usize, Vec<Vec3>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            let w = px.0;
            px.2[pos.y() * w + pos.x()] = Vec3::new(r, g, b);
        },
    )
    .map_err(|e| io(path, e))?;
    let (w, h, v) = img.layer_data.channel_data.pixels;
    Ok((w as u32, h as u32, v))
}

/// sRGB transfer of one linear channel.
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// How linear values become display values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToneMap {
    /// Multiplier before the curve (2^EV).
    pub exposure: f32,
    /// Whether to apply Reinhard's `x / (1 + x)` per channel before the sRGB transfer (the
    /// default clips instead, so that values below 1 are shown exactly).
    pub reinhard: bool,
}

impl Default for ToneMap {
    fn default() -> Self {
        ToneMap { exposure: 1.0, reinhard: false }
    }
}

impl ToneMap {
    /// Linear to 8-bit sRGB.
    pub fn apply(&self, c: Vec3) -> [u8; 3] {
        let c = (c * self.exposure).max(Vec3::ZERO);
        let c = if self.reinhard { c / (Vec3::ONE + c) } else { c };
        let e = |x: f32| (linear_to_srgb(x) * 255.0 + 0.5) as u8;
        [e(c.x), e(c.y), e(c.z)]
    }
}

/// Writes a tone-mapped PNG.
pub fn write_png(
    path: &Path,
    width: u32,
    height: u32,
    v: &[Vec3],
    tm: &ToneMap,
) -> Result<(), SolverError> {
    let mut img = image::RgbImage::new(width, height);
    for (i, p) in img.pixels_mut().enumerate() {
        p.0 = tm.apply(v[i]);
    }
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| io(path, e))?;
    }
    let tmp = tmp_path(path);
    img.save_with_format(&tmp, image::ImageFormat::Png).map_err(|e| io(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io(path, e))
}

/// Writes a light-map page as RGBM (linear 8-bit RGBA, value = `rgb x a x range`), atomically:
/// per texel `a = ceil(255 max(v) / range) / 255` (at least 1/255) and `rgb = v / (a range)`,
/// so each texel's channels use the full 8 bits at its own magnitude and dark texels keep
/// their relative precision (an sRGB page divided by one intensity gives a shadow 100x under
/// the page's peak only a few codes). Bilinear filtering of RGBM interpolates `rgb` and `a`
/// apart, which errs where neighbours' `a` differ (a few percent at a hard shadow edge).
pub fn write_png_rgbm(
    path: &Path,
    width: u32,
    height: u32,
    v: &[Vec3],
    range: f32,
) -> Result<(), SolverError> {
    let mut img = image::RgbaImage::new(width, height);
    let range = range.max(1e-30);
    for (i, p) in img.pixels_mut().enumerate() {
        let c = v[i].max(Vec3::ZERO);
        let m = ((c.max_element() / range * 255.0).ceil() / 255.0).clamp(1.0 / 255.0, 1.0);
        let rgb = (c / (m * range)).clamp(Vec3::ZERO, Vec3::ONE);
        p.0 = [
            (rgb.x * 255.0).round() as u8,
            (rgb.y * 255.0).round() as u8,
            (rgb.z * 255.0).round() as u8,
            (m * 255.0).round() as u8,
        ];
    }
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| io(path, e))?;
    }
    let tmp = tmp_path(path);
    img.save_with_format(&tmp, image::ImageFormat::Png).map_err(|e| io(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io(path, e))
}

/// Texel validity of a light-map page, as written beside it (`pageN.mask.png`, 8-bit grey):
/// covered by a triangle and valid.
pub const MASK_VALID: u8 = 255;
/// Covered, but the texel's samples were invalid (inside geometry) and its value came from
/// dilation.
pub const MASK_INVALID: u8 = 128;
/// Not covered by any triangle (padding, or an empty part of the page).
pub const MASK_EMPTY: u8 = 0;

/// Writes a page's texel mask (see [`MASK_VALID`]) as a grey PNG, atomically.
pub fn write_mask_png(
    path: &Path,
    width: u32,
    height: u32,
    covered: &[bool],
    invalid: &[bool],
) -> Result<(), SolverError> {
    if covered.len() != (width * height) as usize || invalid.len() != covered.len() {
        return Err(io(
            path,
            format!("bad mask size {width}x{height} for {} values", covered.len()),
        ));
    }
    let px = covered
        .iter()
        .zip(invalid)
        .map(|(&c, &i)| {
            if !c {
                MASK_EMPTY
            } else if i {
                MASK_INVALID
            } else {
                MASK_VALID
            }
        })
        .collect();
    let img = image::GrayImage::from_raw(width, height, px)
        .ok_or_else(|| io(path, "mask buffer size"))?;
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| io(path, e))?;
    }
    let tmp = tmp_path(path);
    img.save_with_format(&tmp, image::ImageFormat::Png).map_err(|e| io(path, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io(path, e))
}

/// Writes linear values as EXR or tone-mapped PNG by extension.
pub fn write_image(
    path: &Path,
    width: u32,
    height: u32,
    v: &[Vec3],
    tm: &ToneMap,
) -> Result<(), SolverError> {
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("exr") => write_exr(path, width, height, v),
        Some("png") => write_png(path, width, height, v, tm),
        _ => Err(io(path, "output must end in .exr or .png")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = std::env::temp_dir().join(format!("lb-exr-{}", std::process::id()));
        let p = dir.join("a.exr");
        let v: Vec<Vec3> = (0..12)
            .map(|i| Vec3::new(i as f32 * 0.37, 1e-4 * i as f32, 1000.0 + i as f32))
            .collect();
        write_exr(&p, 4, 3, &v).unwrap();
        let (w, h, r) = read_exr(&p).unwrap();
        assert_eq!((w, h), (4, 3));
        assert_eq!(r, v);
        std::fs::remove_dir_all(dir).ok();
    }
}

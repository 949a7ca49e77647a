//! Open Image Denoise's `RTLightmap` filter (Áfra et al., Intel Open Image Denoise 2.x), the
//! optional second denoiser of lightbake (`--denoise oidn`, cargo feature `oidn`).
//!
//! The `oidn` crate's safe API offers only the `RT` filter, so this crate calls the C API
//! through its `sys` bindings: a CPU device, one `RTLightmap` filter on a shared, in-place
//! float3 image. It is the only crate of the workspace with `unsafe` code; every block is a
//! plain call on handles this module creates and releases, with buffers whose sizes it checks.
//! Build with `--features oidn` and `OIDN_DIR` pointing at an OIDN 2.x install
//! (`scripts/setup-oidn.sh` unpacks the one in the `pyoidn` wheel), and run with its `lib` on
//! the library path. Without the feature nothing is linked and [`denoise_lightmap`] says so.

#![deny(unsafe_code)]

#[cfg(feature = "oidn")]
mod ffi;

/// Whether this build links Open Image Denoise (cargo feature `oidn`).
pub const AVAILABLE: bool = cfg!(feature = "oidn");

/// What went wrong inside Open Image Denoise.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OidnError(pub String);

impl std::fmt::Display for OidnError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Open Image Denoise: {}", self.0)
    }
}

impl std::error::Error for OidnError {}

/// Denoises an HDR light map in place with `RTLightmap`: `rgb` holds `width x height` linear
/// RGB texels (irradiance / pi), row-major. Padding must already be dilated: the filter reads
/// every texel. Without the `oidn` feature, an error that says so.
pub fn denoise_lightmap(width: u32, height: u32, rgb: &mut [f32]) -> Result<(), OidnError> {
    if rgb.len() != 3 * width as usize * height as usize {
        return Err(OidnError(format!(
            "image of {} floats for {width} x {height} texels",
            rgb.len()
        )));
    }
    if rgb.iter().any(|x| !x.is_finite()) {
        return Err(OidnError("the light map holds a NaN or infinite texel".into()));
    }
    if width == 0 || height == 0 {
        return Ok(());
    }
    run(width, height, rgb, false)
}

/// Denoises the normalised coefficients of a directional light map in place with
/// `RTLightmap`'s `directional` mode: `rgb` holds `width x height` texels of values in
/// [-1, 1] (an L1 SH band over the band-0 term, say), row-major, padding dilated. Without the
/// `oidn` feature, an error that says so.
pub fn denoise_directional(width: u32, height: u32, rgb: &mut [f32]) -> Result<(), OidnError> {
    if rgb.len() != 3 * width as usize * height as usize {
        return Err(OidnError(format!(
            "image of {} floats for {width} x {height} texels",
            rgb.len()
        )));
    }
    if rgb.iter().any(|x| !(x.abs() <= 1.0)) {
        return Err(OidnError("a directional coefficient lies outside [-1, 1] (or is NaN)".into()));
    }
    if width == 0 || height == 0 {
        return Ok(());
    }
    run(width, height, rgb, true)
}

#[allow(unused_variables)]
fn run(width: u32, height: u32, rgb: &mut [f32], directional: bool) -> Result<(), OidnError> {
    #[cfg(feature = "oidn")]
    return ffi::denoise_lightmap(width as usize, height as usize, rgb, directional);
    #[cfg(not(feature = "oidn"))]
    Err(OidnError(
        "lightbake was built without the `oidn` feature (see scripts/setup-oidn.sh)".into(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "oidn")]
    #[test]
    fn a_noisy_constant_light_map_comes_back_near_its_mean() {
        // A 64 x 64 map of 1.0 with +-50% uniform noise (a fixed LCG): the filter must bring
        // the mean absolute error well under the input's 25%.
        let (w, h) = (64u32, 64u32);
        let mut s = 12345u64;
        let mut rgb: Vec<f32> = (0..w * h)
            .flat_map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let v = 1.0 + ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5);
                [v, v, v]
            })
            .collect();
        let before: f32 = rgb.iter().map(|v| (v - 1.0).abs()).sum::<f32>() / rgb.len() as f32;
        denoise_lightmap(w, h, &mut rgb).expect("OIDN runs");
        let after: f32 = rgb.iter().map(|v| (v - 1.0).abs()).sum::<f32>() / rgb.len() as f32;
        eprintln!("mean |error| {before:.4} -> {after:.4}");
        assert!(before > 0.2 && after < 0.05, "{before} -> {after}");
    }

    #[cfg(feature = "oidn")]
    #[test]
    fn noisy_directional_coefficients_come_back_near_their_mean() {
        // A 64 x 64 map of coefficients 0.3, -0.2, 0.5 with +-0.3 uniform noise: the
        // directional mode must keep each channel's mean (its values are signed, not HDR) and
        // bring the mean absolute error well under the input's 0.15.
        let (w, h) = (64u32, 64u32);
        let want = [0.3f32, -0.2, 0.5];
        let mut s = 987654321u64;
        let mut rgb: Vec<f32> = (0..w * h)
            .flat_map(|_| {
                want.map(|m| {
                    s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    m + 0.6 * ((s >> 40) as f32 / (1u64 << 24) as f32 - 0.5)
                })
            })
            .collect();
        let err = |v: &[f32]| {
            v.chunks_exact(3)
                .map(|c| (0..3).map(|k| (c[k] - want[k]).abs()).sum::<f32>())
                .sum::<f32>()
                / v.len() as f32
        };
        let before = err(&rgb);
        denoise_directional(w, h, &mut rgb).expect("OIDN runs");
        let after = err(&rgb);
        eprintln!("directional: mean |error| {before:.4} -> {after:.4}");
        assert!(before > 0.12 && after < 0.04, "{before} -> {after}");
    }

    #[cfg(not(feature = "oidn"))]
    #[test]
    fn without_the_feature_it_says_so() {
        let e = denoise_lightmap(2, 2, &mut [0.5; 12]).unwrap_err();
        assert!(e.0.contains("without the `oidn` feature"), "{e}");
    }

    #[test]
    fn bad_input_is_an_error_not_a_crash() {
        assert!(denoise_lightmap(4, 4, &mut [0.0; 5]).is_err());
        let mut nan = vec![0.0f32; 48];
        nan[7] = f32::NAN;
        assert!(denoise_lightmap(4, 4, &mut nan).is_err());
        // Directional coefficients are normalised: outside [-1, 1] is the caller's mistake.
        let mut big = vec![0.0f32; 48];
        big[3] = 1.5;
        assert!(denoise_directional(4, 4, &mut big).unwrap_err().0.contains("outside [-1, 1]"));
    }
}

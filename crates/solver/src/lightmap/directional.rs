//! Directional light maps: per texel, beside the irradiance for the surface's own (vertex
//! interpolated) normal, enough of the incident light's direction that a normal map applied at
//! run time changes the lighting. Two modes, as engines offer them:
//!
//! - [`Directional::Sh`]: L1 spherical harmonics of the incident radiance over the upper
//!   hemisphere, RGB: `a = (1/4pi) int L`, `b = (1/2pi) int L w` (Ramamoorthi and Hanrahan
//!   2001), four planes. The texel's first hemisphere ray is drawn from an even mixture of the
//!   cosine lobe and the uniform hemisphere, since `L / pdf` under the cosine alone has
//!   infinite variance at the horizon.
//! - [`Directional::Dominant`]: one plane, the irradiance-weighted mean direction of the
//!   punctual lights over all the irradiance; its length `s` is the part that arrives from
//!   that direction, the rest is ambient.
//!
//! Reconstruction ([`reconstruct`]) is relative to the stored irradiance for the vertex normal
//! `n_v`, `E(n') = E(n_v) R(n') / R(n_v)`, so **a flat normal map renders exactly the plain
//! light map**. For SH, `R` reads the four numbers as one delta light plus a constant sky
//! (`sh_radiance_response`): exact for both, non-negative and ringing-free, where the linear
//! `a + b . n` flattens a grazing light's contrast. For the dominant direction,
//! `R(n') = (1 - s) (1 + n' . n_v) / 2 + s max(0, n' . d) / (n_v . d)`.
//!
//! The texel's own sample is taken with its vertex normal, not the normal map: the map is
//! applied when the light map is read (`lightbake render`, the preview, the three.js viewer).
//! The derivations and measurements: `docs/design/directional.md`.

use glam::Vec3;
use std::f32::consts::PI;

/// Which directional data a texture bake stores beside the irradiance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Directional {
    /// Irradiance only (one value per texel, the normal map baked in at texel resolution).
    #[default]
    None,
    /// L1 spherical harmonics, RGB: four planes (`a`, `b_x`, `b_y`, `b_z`, world axes).
    Sh,
    /// Dominant direction times directionality: one plane (world xyz).
    Dominant,
}

impl Directional {
    /// Planes of directional data per texel, each RGB (`Vec3`).
    pub fn planes(self) -> usize {
        match self {
            Directional::None => 0,
            // a, b_x, b_y, b_z.
            Directional::Sh => 4,
            // sum of punctual w * direction, and (sum of all w, 0, 0): the ratio is taken when
            // written.
            Directional::Dominant => 2,
        }
    }

    /// The file suffixes of the planes a bake writes beside `lightmaps/pageN.exr`
    /// (`pageN.<suffix>.exr`).
    pub fn file_suffixes(self) -> &'static [&'static str] {
        match self {
            Directional::None => &[],
            Directional::Sh => &["sh0", "sh1", "sh2", "sh3"],
            Directional::Dominant => &["dominant"],
        }
    }

    /// Whether the texel's first hemisphere ray is drawn from the cosine/uniform mixture (see
    /// the module docs).
    pub(crate) fn mixes_uniform(self) -> bool {
        self == Directional::Sh
    }
}

/// A page's directional data: `planes[k][texel]`, [`Directional::planes`] of them. Stages
/// that move or filter texel values (denoising, dilation, the palette's repack) do the same to
/// every plane; the bake's accumulated form ([`Directional::Dominant`] keeps the weight sum in
/// its second plane) is turned into the stored one by [`DirectionalPage::stored`].
#[derive(Clone, Debug, PartialEq)]
pub struct DirectionalPage {
    /// The mode (never `None`).
    pub mode: Directional,
    /// Per plane, per texel, RGB.
    pub planes: Vec<Vec<Vec3>>,
    /// Per plane, per texel: half the difference of the plane's two half-buffer means, less
    /// what punctual lights give at the texel's own points (the part the denoiser filters; as
    /// [`crate::lightmap::page::PageResult::half_difference`] is for the value). The path solver fills
    /// it and the denoiser reads it (the planes' own edge stop) and empties it; empty
    /// everywhere else, where it is not known or no longer needed.
    pub half_difference: Vec<Vec<Vec3>>,
}

impl DirectionalPage {
    /// An all-zero page of `texels` texels.
    pub fn zeros(mode: Directional, texels: usize) -> DirectionalPage {
        DirectionalPage {
            mode,
            planes: vec![vec![Vec3::ZERO; texels]; mode.planes()],
            half_difference: Vec::new(),
        }
    }

    /// The planes as written: SH as accumulated; dominant as `s d` (direction times
    /// directionality, world xyz) from the weighted sum and the weight.
    pub fn stored(&self) -> Vec<Vec<Vec3>> {
        match self.mode {
            Directional::Dominant => {
                let v = self.planes[0]
                    .iter()
                    .zip(&self.planes[1])
                    .map(
                        |(v, w)| {
                            if w.x > 0.0 {
                                (*v / w.x).clamp_length_max(1.0)
                            } else {
                                Vec3::ZERO
                            }
                        },
                    )
                    .collect();
                vec![v]
            }
            _ => self.planes.clone(),
        }
    }
}

/// Running sums of one sample point's directional contributions (the planes' form).
pub(crate) type DirSums = [Vec3; 4];

/// Adds one contribution to `sums`: `radiance_over_pdf` is the sample's `L / pdf` along the
/// unit direction `dir` (RGB), `e_over_pi` its irradiance contribution over pi, `punctual`
/// whether a punctual light's shadow ray made it.
pub(crate) fn accumulate(
    mode: Directional,
    sums: &mut DirSums,
    dir: Vec3,
    radiance_over_pdf: Vec3,
    e_over_pi: Vec3,
    punctual: bool,
) {
    match mode {
        Directional::None => {}
        Directional::Sh => {
            let f = radiance_over_pdf;
            sums[0] += f / (4.0 * PI);
            let g = f / (2.0 * PI);
            sums[1] += g * dir.x;
            sums[2] += g * dir.y;
            sums[3] += g * dir.z;
        }
        Directional::Dominant => {
            let w = crate::lightmap::page::luminance(e_over_pi).max(0.0);
            if punctual {
                sums[0] += w * dir;
            }
            sums[1].x += w;
        }
    }
}

/// The pdf of the SH mode's first hemisphere ray (see the module docs), for a direction whose
/// lobe cosine is `cos` and that lies above the geometric surface.
pub(crate) fn mixture_pdf(cos: f32) -> f32 {
    0.5 * cos / PI + 0.5 / (2.0 * PI)
}

/// Irradiance over pi for the normal-mapped normal `n_mapped`, from the stored irradiance over
/// pi `base` for the vertex normal `n_vertex` and the texel's stored planes (bilinearly read;
/// [`DirectionalPage::stored`]). Both normals unit, world space. Equals `base` when the two
/// normals are equal.
pub fn reconstruct(
    mode: Directional,
    base: Vec3,
    planes: &[Vec3],
    n_vertex: Vec3,
    n_mapped: Vec3,
) -> Vec3 {
    match mode {
        Directional::None => base,
        Directional::Sh => {
            let (a, bx, by, bz) = (planes[0], planes[1], planes[2], planes[3]);
            let b = |c: usize| Vec3::new(bx[c], by[c], bz[c]);
            let mut out = base;
            for c in 0..3 {
                let (num, den) = (
                    sh_radiance_response(a[c], b(c), n_vertex, n_mapped),
                    sh_radiance_response(a[c], b(c), n_vertex, n_vertex),
                );
                out[c] =
                    if den > 1e-6 * a[c].abs().max(1e-30) { base[c] * num / den } else { base[c] };
            }
            out
        }
        Directional::Dominant => {
            let v = planes[0];
            let s = v.length().min(1.0);
            if s <= 0.0 {
                return base * 0.5 * (1.0 + n_mapped.dot(n_vertex));
            }
            let d = v / v.length();
            let den = n_vertex.dot(d).max(1e-3);
            let ambient = 0.5 * (1.0 + n_mapped.dot(n_vertex));
            base * ((1.0 - s) * ambient + s * n_mapped.dot(d).max(0.0) / den)
        }
    }
}

/// The L1 data `(a, b)` of one channel read as one delta light plus a constant sky over the
/// vertex normal `n`'s hemisphere, and that light's irradiance over pi for the normal `m`:
/// `h (1 + m . n) + 4 u max(0, m . l)`. Such a light has `a = h + u`, `b = h n + 2 u l`; given
/// `(a, b)` and `n`, `|b - h n| = 2 (a - h)` is a quadratic in `h` with exactly one root in
/// `[0, a]` (its left side minus its right is `<= 0` at 0, as `|b| <= 2a` for any
/// non-negative radiance, and `>= 0` at `a`). Exact for a sun, for a sky and for the two
/// together, where the linear form `a + b . m` flattens a sun's contrast; non-negative, and
/// `a + b . n` at `m = n` as the linear form.
fn sh_radiance_response(a: f32, b: Vec3, n: Vec3, m: Vec3) -> f32 {
    if !(a > 0.0) {
        return 0.0;
    }
    // Noise can push |b| past 2a: clamp it to the physical range.
    let b = b.clamp_length_max(2.0 * a);
    // 3 h^2 - (8a - 2 b.n) h + (4a^2 - |b|^2) = 0: the smaller root.
    let bn = b.dot(n);
    let q = 8.0 * a - 2.0 * bn;
    let disc = (q * q - 12.0 * (4.0 * a * a - b.length_squared())).max(0.0);
    let h = ((q - disc.sqrt()) / 6.0).clamp(0.0, a);
    let u = a - h;
    let dir = b - h * n;
    let sun = if u > 1e-7 * a && dir.length_squared() > 0.0 {
        4.0 * u * m.dot(dir.normalize()).max(0.0)
    } else {
        0.0
    };
    h * (1.0 + m.dot(n)) + sun
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sh_of_a_constant_upper_hemisphere_reconstructs_the_tilted_irradiance_exactly() {
        // L = 1 over the upper hemisphere about +z: a = 1/2, b = z / 2 (closed forms of the
        // projection); E(n')/pi = (1 + cos t) / 2 for a normal tilted by t, and E(z)/pi = 1.
        let planes = [Vec3::splat(0.5), Vec3::ZERO, Vec3::ZERO, Vec3::splat(0.5)];
        let t = 30f32.to_radians();
        let n = Vec3::new(t.sin(), 0.0, t.cos());
        let e = reconstruct(Directional::Sh, Vec3::ONE, &planes, Vec3::Z, n);
        assert!((e.x - (1.0 + t.cos()) / 2.0).abs() < 1e-6, "{e}");
        assert_eq!(
            reconstruct(Directional::Sh, Vec3::splat(0.7), &planes, Vec3::Z, Vec3::Z),
            Vec3::splat(0.7)
        );
    }

    #[test]
    fn dominant_of_one_sun_is_lambert_and_clamps_below_the_horizon() {
        let l = Vec3::new(0.5, 0.0, 0.75f32.sqrt());
        let base = Vec3::splat(l.z); // E(z)/pi for a unit sun over pi
        let n = Vec3::X;
        let e = reconstruct(Directional::Dominant, base, &[l], Vec3::Z, n);
        assert!((e.x - 0.5).abs() < 1e-6, "{e}");
        assert_eq!(reconstruct(Directional::Dominant, base, &[l], Vec3::Z, -Vec3::X), Vec3::ZERO);
    }

    #[test]
    fn sh_read_as_a_sun_and_a_sky_is_exact_for_both_together() {
        // A sun of E0/pi = 0.6 from l at 50 degrees from n = z, plus a sky of radiance 0.3 over
        // the upper hemisphere: a = 0.3/2 + 0.6/4, b = 0.3/2 n + 0.6/2 l (the projections).
        let l = Vec3::new(50f32.to_radians().sin(), 0.0, 50f32.to_radians().cos());
        let (sun, sky) = (0.6f32, 0.3f32);
        let a = sky / 2.0 + sun / 4.0;
        let b = sky / 2.0 * Vec3::Z + sun / 2.0 * l;
        let planes = [Vec3::splat(a), Vec3::splat(b.x), Vec3::splat(b.y), Vec3::splat(b.z)];
        let truth = |m: Vec3| sun * m.dot(l).max(0.0) + sky * (1.0 + m.z) / 2.0;
        for deg in [-60.0f32, -30.0, 0.0, 20.0, 45.0] {
            let m = Vec3::new(deg.to_radians().sin(), 0.0, deg.to_radians().cos());
            let e = reconstruct(Directional::Sh, Vec3::splat(truth(Vec3::Z)), &planes, Vec3::Z, m);
            assert!(
                (e.x - truth(m)).abs() < 1e-4 * truth(Vec3::Z),
                "tilt {deg}: {} against {}",
                e.x,
                truth(m)
            );
        }
    }

    #[test]
    fn the_accumulated_sums_of_a_delta_light_give_the_closed_form() {
        // One sun of irradiance E0 = pi from l: L / pdf integrates to pi along l.
        let mut s: DirSums = [Vec3::ZERO; 4];
        let l = Vec3::Z;
        accumulate(Directional::Sh, &mut s, l, Vec3::splat(PI), Vec3::ONE, true);
        // a = 1/4, b = l/2: E(n')/pi = 1/4 + cos t'/2.
        assert!((s[0].x - 0.25).abs() < 1e-6 && (s[3].x - 0.5).abs() < 1e-6, "{s:?}");
    }
}

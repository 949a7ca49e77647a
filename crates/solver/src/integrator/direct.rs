//! Direct light: next-event estimation to punctual lights (point, spot with glTF's smooth cone
//! falloff, directional with an optional sun disc), and to emissive triangles sampled in
//! proportion to their power with a solid-angle pdf (combined with hemisphere sampling by the
//! power heuristic, Veach 1997).
//!
//! All estimators return irradiance E (W/m^2) at a point with a shading normal, and the unit
//! direction the light came from (for directional light maps, [`crate::lightmap::directional`]).

use crate::trace::sampling::{uniform_cone, uniform_triangle, Rng};
use crate::trace::surface::{BakeScene, SurfacePoint};
use glam::Vec3;
use lightbake_scene::{Light, LightKind};

/// Emissive triangles with a power CDF.
pub struct EmitterTable {
    /// Triangle ids.
    pub tris: Vec<u32>,
    /// Cumulative probabilities (last = 1).
    pub cdf: Vec<f32>,
    /// Probability of choosing each triangle, indexed by triangle id (0 for non-emitters).
    pub pick_pdf: Vec<f32>,
}

impl EmitterTable {
    /// Builds the table from every front-emitting triangle of positive area.
    pub fn new(s: &BakeScene) -> EmitterTable {
        let mut tris = Vec::new();
        let mut w = Vec::new();
        for (t, d) in s.tris.iter().enumerate() {
            let e = s.material(t as u32).emission();
            let power = e.x + e.y + e.z;
            if power > 0.0 && d.area > 0.0 {
                tris.push(t as u32);
                w.push(power as f64 * d.area as f64);
            }
        }
        let total: f64 = w.iter().sum();
        let mut acc = 0.0;
        let cdf = w
            .iter()
            .map(|x| {
                acc += x;
                (acc / total) as f32
            })
            .collect();
        let mut pick_pdf = vec![0.0; s.tris.len()];
        for (k, &t) in tris.iter().enumerate() {
            pick_pdf[t as usize] = (w[k] / total) as f32;
        }
        EmitterTable { tris, cdf, pick_pdf }
    }

    /// Whether there is anything to sample.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    fn pick(&self, u: f32) -> u32 {
        let i = self.cdf.partition_point(|&c| c < u).min(self.tris.len() - 1);
        self.tris[i]
    }

    /// Solid-angle pdf of sampling the point `q` on triangle `t` from `p`, by this table.
    pub fn pdf_solid_angle(&self, s: &BakeScene, t: u32, p: Vec3, q: Vec3, ng: Vec3) -> f32 {
        let d = q - p;
        let dist2 = d.length_squared();
        let cos_l = ng.dot(-d.normalize_or_zero()).abs();
        if cos_l <= 0.0 {
            return 0.0;
        }
        self.pick_pdf[t as usize] / s.tris[t as usize].area * dist2 / cos_l
    }
}

/// Irradiance from one punctual light at `sp` (with a shadow ray), and the direction towards
/// the light (zero irradiance: any direction).
pub fn punctual(
    s: &BakeScene,
    light: &Light,
    sp: &SurfacePoint,
    rng: &mut Rng,
    rays: &mut u64,
) -> (Vec3, Vec3) {
    let origin = s.offset(sp.p, sp.ng, sp.triangle);
    match light.kind {
        LightKind::Directional { angular_diameter } => {
            let to_sun = -light.direction;
            let dir = if angular_diameter > 0.0 {
                uniform_cone(to_sun, (0.5 * angular_diameter).cos(), rng.vec2())
            } else {
                to_sun
            };
            let cos = sp.lobe_cos(dir, s.lobe);
            if cos <= 0.0 {
                return (Vec3::ZERO, Vec3::ZERO);
            }
            *rays += 1;
            let tr = s.transmittance(origin, dir, f32::INFINITY, rng);
            if tr == Vec3::ZERO {
                return (Vec3::ZERO, Vec3::ZERO);
            }
            (tr * light.color * light.intensity * cos, dir)
        }
        LightKind::Point | LightKind::Spot { .. } => {
            // In double precision: a light 2e19 m away (or a texel 1e-20 m from one) squares
            // past the range of f32, which would give 0/inf directions and inf/NaN irradiance.
            let d = light.position.as_dvec3() - sp.p.as_dvec3();
            let dist2 = d.length_squared();
            if !(dist2 > 0.0) {
                return (Vec3::ZERO, Vec3::ZERO);
            }
            let dist64 = dist2.sqrt();
            let dir = (d / dist64).as_vec3();
            let dist = dist64 as f32;
            let cos = sp.lobe_cos(dir, s.lobe);
            if cos <= 0.0 {
                return (Vec3::ZERO, Vec3::ZERO);
            }
            let mut att = 1.0;
            if let LightKind::Spot { inner_cone_angle, outer_cone_angle } = light.kind {
                // glTF's smooth falloff (squared, linear in cos between the cones): the same
                // function the Mitsuba exporter projects, so the reference sees this falloff.
                att = lightbake_scene::spot_attenuation(
                    light.direction.dot(-dir),
                    inner_cone_angle,
                    outer_cone_angle,
                );
            }
            if let Some(r) = light.range {
                // glTF's recommended window: clamp(1 - (d/r)^4, 0, 1)^2 ... kept physical
                // inverse square inside it.
                let q = (dist / r).powi(4);
                att *= (1.0 - q).clamp(0.0, 1.0).powi(2);
            }
            if att <= 0.0 {
                return (Vec3::ZERO, Vec3::ZERO);
            }
            *rays += 1;
            // Shadow ray to just short of the light (a light on a surface is not self-shadowed).
            let tr = s.transmittance(origin, dir, dist * (1.0 - 1e-4), rng);
            if tr == Vec3::ZERO {
                return (Vec3::ZERO, Vec3::ZERO);
            }
            // The inverse square in f64, then saturated below f32::MAX / 4 (so that a few
            // lights' sums stay finite): only a texel nearer than 1e-19 m to a light of
            // 1e30 W/sr gets there, and it stays a (huge) number rather than inf or NaN.
            let e = (light.intensity as f64 * (att * cos) as f64 / dist2).min(f32::MAX as f64 / 4.0)
                as f32;
            (tr * light.color * e, dir)
        }
    }
}

/// Power-heuristic weight of `a` against `b`.
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 {
        a2 / (a2 + b2)
    } else {
        0.0
    }
}

/// Irradiance from the emissive triangles by one light sample, and its direction; with `mis`,
/// weighted by the power heuristic against hemisphere sampling (which then must also run): the
/// cosine lobe, or with `uniform_mix` = m the mixture `(1 - m) cos / pi + m / 2pi` (the first
/// ray of a [`crate::lightmap::directional::Directional::Sh`] texel sample).
pub fn emissive(
    s: &BakeScene,
    table: &EmitterTable,
    sp: &SurfacePoint,
    rng: &mut Rng,
    rays: &mut u64,
    mis: bool,
    uniform_mix: f32,
) -> (Vec3, Vec3) {
    if table.is_empty() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let t = table.pick(rng.f32());
    let (b1, b2) = uniform_triangle(rng.vec2());
    let tri = &s.bvh.triangles[t as usize];
    let q = tri[0] * (1.0 - b1 - b2) + tri[1] * b1 + tri[2] * b2;
    let d = q - sp.p;
    let dist2 = d.length_squared();
    if !(dist2 > 0.0) {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let dist = dist2.sqrt();
    let dir = d / dist;
    let ng_l = s.tris[t as usize].ng;
    let cos_l = -ng_l.dot(dir);
    let cos = sp.lobe_cos(dir, s.lobe);
    if cos_l <= 0.0 || cos <= 0.0 {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let pdf_light = table.pdf_solid_angle(s, t, sp.p, q, ng_l);
    if !(pdf_light > 0.0) || !pdf_light.is_finite() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    *rays += 1;
    let origin = s.offset(sp.p, sp.ng, sp.triangle);
    let target_origin = s.offset(q, ng_l, t);
    let seg = target_origin - origin;
    let seg_len = seg.length();
    let tr = s.transmittance(origin, seg / seg_len.max(1e-30), seg_len * (1.0 - 1e-5), rng);
    if tr == Vec3::ZERO {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    let le = tr * s.emission(t, s.uv0_at(t, b1, b2));
    let pi = std::f32::consts::PI;
    let pdf_bsdf = if uniform_mix > 0.0 {
        (1.0 - uniform_mix) * cos / pi + uniform_mix / (2.0 * pi)
    } else {
        cos / pi
    };
    let w = if mis { power_heuristic(pdf_light, pdf_bsdf) } else { 1.0 };
    (le * cos * w / pdf_light, dir)
}

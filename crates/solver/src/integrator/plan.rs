//! The effect plan: what a scene calls for, decided before tracing and recorded with reasons,
//! so that code paths for absent effects never run (no hemisphere rays in a direct-only bake of
//! a scene lit only by punctual lights; no alpha callback in an all-opaque scene).

use crate::trace::sampling::{cosine_hemisphere, Rng};
use crate::trace::surface::BakeScene;
use glam::Vec3;
use lightbake_scene::{AlphaMode, LightKind};

/// What to simulate, and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct EffectPlan {
    /// Point and spot lights.
    pub punctual_lights: usize,
    /// Directional lights.
    pub sun_lights: usize,
    /// Emissive triangles (sampled as area lights).
    pub emissive_triangles: usize,
    /// Sky radiance, the mean of the map for a sky map (zero: no sky).
    pub sky_radiance: Vec3,
    /// Whether the sky is an environment map.
    pub sky_map: bool,
    /// Whether any probe ray from a texel escaped the scene (false for a closed room).
    pub sky_visible: bool,
    /// Alpha-tested or transparent materials need a traversal callback.
    pub alpha_test: bool,
    /// Transmissive materials.
    pub transmission: bool,
    /// Normal-mapped materials.
    pub normal_maps: bool,
    /// Largest albedo of any material (after clamping below 1).
    pub max_albedo: f32,
    /// Bounces the albedos call for: the k at which max_albedo^k falls under the tolerance,
    /// at most [`BOUNCE_CAP`].
    pub bounces: u32,
    /// Whether [`BOUNCE_CAP`] cut the bounces short of the tolerance (albedos near 1): the
    /// light maps then miss the energy of the later bounces, and the bake warns.
    pub bounce_cap_binds: bool,
    /// One line per decision.
    pub reasons: Vec<String>,
}

impl EffectPlan {
    /// Whether hemisphere rays must be traced for a bake with `bounces` bounces.
    pub fn hemisphere_rays(&self, bounces: u32) -> bool {
        bounces > 0
            || (self.sky_visible && self.sky_radiance.max_element() > 0.0)
            || self.emissive_triangles > 0
    }
}

/// The most bounces a plan asks for.
pub const BOUNCE_CAP: u32 = 256;

/// Derives the plan. `tolerance` is the energy fraction below which a bounce is not worth
/// simulating; `probe_rays` the number of rays cast to decide whether the sky is visible.
pub fn derive(
    s: &BakeScene,
    sky: Option<&crate::trace::sky::Sky>,
    tolerance: f32,
    probe_rays: u32,
) -> EffectPlan {
    let sc = s.scene;
    let mut reasons = Vec::new();
    let punctual =
        sc.lights.iter().filter(|l| !matches!(l.kind, LightKind::Directional { .. })).count();
    let sun = sc.lights.len() - punctual;
    let emissive = s
        .tris
        .iter()
        .enumerate()
        .filter(|(t, d)| d.area > 0.0 && s.material(*t as u32).is_emissive())
        .count();
    reasons.push(format!(
        "{punctual} point/spot and {sun} directional lights: one shadow ray each per sample"
    ));
    reasons.push(if emissive > 0 {
        format!("{emissive} emissive triangles: sampled by power with a solid-angle pdf")
    } else {
        "no emissive surfaces: no emitter sampling".into()
    });
    let sky_radiance = sky.map_or(Vec3::ZERO, |k| k.mean()).max(Vec3::ZERO);
    let sky_map = matches!(sky, Some(crate::trace::sky::Sky::Map(_)));
    let mut sky_visible = false;
    if sky_radiance.max_element() > 0.0 {
        // Probe from texel-like points: first one on every instance (so a small object open
        // to the sky is not outvoted by a large closed one), then the rest spread over the
        // surface by area (so a small skylight in a large mesh is found in proportion to its
        // area, not to its share of the triangle indices). Deterministic: one fixed stream.
        let mut rng = Rng::new(0x5eed, 1, 2, 3);
        let mut cdf = Vec::with_capacity(s.tris.len());
        let mut acc = 0.0f64;
        for d in &s.tris {
            acc += d.area.max(0.0) as f64;
            cdf.push(acc);
        }
        let pick_in = |lo: usize, hi: usize, u: f64| -> Option<u32> {
            let (a, b) = (
                if lo == 0 { 0.0 } else { cdf[lo - 1] },
                cdf.get(hi.wrapping_sub(1)).copied().unwrap_or(0.0),
            );
            if !(b > a) {
                return None;
            }
            let x = a + u * (b - a);
            Some((cdf[lo..hi].partition_point(|&c| c <= x) + lo).min(hi - 1) as u32)
        };
        let mut firsts = Vec::new();
        let mut start = 0usize;
        for inst in &sc.instances {
            let end = start + inst.indices.len() / 3;
            firsts.push((start, end));
            start = end;
        }
        let mut probes = 0u32;
        let mut k = 0usize;
        while probes < probe_rays && !sky_visible {
            let (lo, hi) = if k < firsts.len() { firsts[k] } else { (0, s.tris.len()) };
            k += 1;
            let Some(t) = pick_in(lo, hi, rng.f32() as f64) else {
                if k > firsts.len() {
                    break; // no area anywhere
                }
                continue;
            };
            probes += 1;
            let (b1, b2) = crate::trace::sampling::uniform_triangle(rng.vec2());
            let ng = s.tris[t as usize].ng;
            let mut sides = vec![ng];
            if s.material(t).double_sided {
                sides.push(-ng);
            }
            for side in sides {
                let sp = s.point(t, b1, b2, -side);
                let dir = cosine_hemisphere(sp.ng, rng.vec2());
                if s.bvh
                    .closest(s.offset(sp.p, sp.ng, sp.triangle), dir, f32::INFINITY, |_, _, _| true)
                    .is_none()
                {
                    sky_visible = true;
                }
            }
        }
        reasons.push(if sky_visible {
            "sky radiance given and visible from the surfaces: hemisphere rays gather it".into()
        } else {
            format!("sky radiance given but none of {probe_rays} probe rays escaped: the scene is closed, no sky")
        });
    } else {
        reasons.push("no sky".into());
    }
    let alpha = sc.materials.iter().any(|m| m.alpha_mode != AlphaMode::Opaque);
    let transmission = sc.materials.iter().any(|m| m.transmission > 0.0);
    reasons.push(if alpha || transmission {
        "alpha-masked, blended or transmissive materials: traversal tests opacity at each hit"
            .into()
    } else {
        "all opaque: traversal without an opacity callback".into()
    });
    let normal_maps = sc.materials.iter().any(|m| m.normal_texture.is_some());
    reasons.push(if normal_maps {
        "normal maps: irradiance at the perturbed normal".into()
    } else {
        "no normal maps".into()
    });
    let used: std::collections::HashSet<u32> = s.tris.iter().map(|d| d.material).collect();
    let max_albedo = used
        .iter()
        .map(|&m| {
            let mat = &sc.materials[m as usize];
            let mut c = mat.base_color_factor.truncate();
            if let Some(r) = mat.base_color_texture {
                if let Some(t) = sc.textures.get(r.texture.0) {
                    let mx = t.rgba8.iter().map(|p| p[0].max(p[1]).max(p[2])).max().unwrap_or(255);
                    c *= lightbake_scene::srgb_to_linear(mx as f32 / 255.0);
                }
            }
            c.max_element().clamp(0.0, 0.999)
        })
        .fold(0.0f32, f32::max);
    let wanted = if max_albedo <= 0.0 {
        0.0
    } else {
        (tolerance.ln() / max_albedo.ln()).ceil().max(1.0) as f64
    };
    let bounce_cap_binds = wanted > BOUNCE_CAP as f64;
    let bounces = wanted.min(BOUNCE_CAP as f64) as u32;
    reasons.push(if bounce_cap_binds {
        format!(
            "largest albedo {max_albedo:.3}: the tolerance {tolerance} needs {wanted} bounces; capped at {BOUNCE_CAP}, which miss {:.1}% of the energy",
            100.0 * (max_albedo as f64).powi(BOUNCE_CAP as i32 + 1)
        )
    } else {
        format!("largest albedo {max_albedo:.3}: {bounces} bounces until {max_albedo:.3}^k < {tolerance}")
    });
    EffectPlan {
        punctual_lights: punctual,
        sun_lights: sun,
        emissive_triangles: emissive,
        sky_radiance: if sky_visible { sky_radiance } else { Vec3::ZERO },
        sky_visible,
        sky_map,
        alpha_test: alpha || transmission,
        transmission,
        normal_maps,
        max_albedo,
        bounces,
        bounce_cap_binds,
        reasons,
    }
}

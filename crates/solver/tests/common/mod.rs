//! Helpers shared by the solver's integration tests: quads, boxes, a scene builder and a
//! light-map lookup at a world point.
#![allow(dead_code)]

use glam::{Mat4, Vec2, Vec3, Vec4};
use lightbake_scene::*;
use lightbake_solver::bake::{bake, no_cancel, BakeOptions, BakeResult};
use lightbake_solver::integrator::Hooks;

pub fn quad_mesh(name: &str, corners: [Vec3; 4], material: usize) -> Mesh {
    let n = (corners[1] - corners[0]).cross(corners[2] - corners[0]).normalize();
    Mesh {
        name: name.into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions: corners.to_vec(),
        normals: vec![n; 4],
        tangents: None,
        uv0: Some(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ]),
        uv1: None,
        colors: None,
        indices: vec![0, 1, 2, 0, 2, 3],
        material: MaterialId(material),
        lightmap: None,
        lightmap_directional: None,
    }
}

/// The contact-shadow scene several tests share: a 2 m square floor at y = 0 (x, z in
/// [-1, 1]) and on its middle a closed 0.6 m box, both of one grey material of `albedo` (its
/// index returned beside the builder). No lights: each test adds its own.
#[allow(dead_code)]
pub fn box_on_floor(albedo: f32) -> (Builder, usize) {
    let mut b = Builder::new();
    let m = b.material(mat(albedo, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    b.boxed(Vec3::new(-0.3, 0.0, -0.3), Vec3::new(0.3, 0.6, 0.3), m, false);
    (b, m)
}

pub fn mat(albedo: f32, emission: Vec3) -> Material {
    Material {
        base_color_factor: Vec4::new(albedo, albedo, albedo, 1.0),
        emissive_factor: emission,
        ..Default::default()
    }
}

pub struct Builder {
    pub scene: Scene,
}

impl Builder {
    pub fn new() -> Self {
        Builder { scene: Scene::default() }
    }
    pub fn material(&mut self, m: Material) -> usize {
        self.scene.materials.push(m);
        self.scene.materials.len() - 1
    }
    /// A quad facing +Y (counter-clockwise from above) spanning [x0,x1] x [z0,z1] at height y.
    #[allow(clippy::too_many_arguments)]
    pub fn floor(&mut self, x0: f32, x1: f32, z0: f32, z1: f32, y: f32, m: usize, up: bool) {
        let c = [
            Vec3::new(x0, y, z0),
            Vec3::new(x0, y, z1),
            Vec3::new(x1, y, z1),
            Vec3::new(x1, y, z0),
        ];
        let c = if up { c } else { [c[0], c[3], c[2], c[1]] };
        self.add(quad_mesh("quad", c, m), Mat4::IDENTITY);
    }
    pub fn add(&mut self, mesh: Mesh, world: Mat4) {
        self.scene.meshes.push(mesh);
        let id = MeshId(self.scene.meshes.len() - 1);
        let inst = Instance::new(&self.scene.meshes[id.0], id, 0, "i".into(), world).unwrap();
        self.scene.instances.push(inst);
    }
    /// An axis-aligned box with faces pointing inwards (`inward`) or outwards.
    pub fn boxed(&mut self, lo: Vec3, hi: Vec3, m: usize, inward: bool) {
        let p = |x: bool, y: bool, z: bool| {
            Vec3::new(
                if x { hi.x } else { lo.x },
                if y { hi.y } else { lo.y },
                if z { hi.z } else { lo.z },
            )
        };
        let faces = [
            [
                p(false, false, false),
                p(true, false, false),
                p(true, false, true),
                p(false, false, true),
            ], // -Y outward
            [
                p(false, true, false),
                p(false, true, true),
                p(true, true, true),
                p(true, true, false),
            ], // +Y outward
            [
                p(false, false, false),
                p(false, false, true),
                p(false, true, true),
                p(false, true, false),
            ], // -X
            [
                p(true, false, false),
                p(true, true, false),
                p(true, true, true),
                p(true, false, true),
            ], // +X
            [
                p(false, false, false),
                p(false, true, false),
                p(true, true, false),
                p(true, false, false),
            ], // -Z
            [
                p(false, false, true),
                p(true, false, true),
                p(true, true, true),
                p(false, true, true),
            ], // +Z
        ];
        let c = (lo + hi) * 0.5;
        for f in faces {
            let n = (f[1] - f[0]).cross(f[2] - f[0]);
            let out = n.dot((f[0] + f[2]) * 0.5 - c) > 0.0;
            let f = if out != inward { f } else { [f[0], f[3], f[2], f[1]] };
            self.add(quad_mesh("box", f, m), Mat4::IDENTITY);
        }
    }
}

/// A black floor over [-2, 2]^2 at y = 0 under a sun travelling +x and down at 45 degrees
/// (irradiance 3), and a black occluder covering x < 0 at height 1 (facing up; it blocks from
/// both sides): the floor's shadow edge is the line x = 1. Returns the scene and the sun's
/// direction.
pub fn shadow_edge_scene() -> (Builder, Vec3) {
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-2.0, 2.0, -2.0, 2.0, 0.0, m, true);
    b.floor(-3.0, 0.0, -3.0, 3.0, 1.0, m, true);
    let dir = Vec3::new(1.0, -1.0, 0.0).normalize();
    b.scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 3.0,
        range: None,
        position: Vec3::ZERO,
        direction: dir,
        node: 0,
    });
    (b, dir)
}

/// Irradiance (W/m^2) at `p` on an upward-facing plane from a horizontal square emitter of
/// radiance `le` centred above the origin at height `h` with half-size `half`, facing down:
/// Lambert's polygon formula, `E = le / 2 sum_i theta_i (n . normalize(R_i x R_i+1))`.
pub fn lambert_square(le: f32, h: f32, half: f32, p: Vec3) -> f32 {
    let c = [
        Vec3::new(-half, h, -half),
        Vec3::new(half, h, -half),
        Vec3::new(half, h, half),
        Vec3::new(-half, h, half),
    ];
    let mut e = 0.0;
    for i in 0..4 {
        let a = (c[i] - p).normalize();
        let bb = (c[(i + 1) % 4] - p).normalize();
        let theta = a.dot(bb).clamp(-1.0, 1.0).acos();
        e += theta * a.cross(bb).normalize().dot(Vec3::Y);
    }
    0.5 * le * e.abs()
}

pub fn run(scene: &Scene, opts: &BakeOptions) -> BakeResult {
    let hooks = Hooks { progress: &lightbake_solver::progress::NoProgress, cancel: no_cancel() };
    bake(scene, opts, &hooks).expect("bake")
}

/// Light-map value (irradiance / pi) at world point `p` of instance `inst`, by the texel whose
/// samples are nearest (the texel containing the point).
pub fn value_at(scene: &Scene, r: &BakeResult, inst: usize, p: Vec3) -> Vec3 {
    lookup(scene, r, inst, p, false)
}

/// The directional planes (their stored form) of the texel that holds world point `p` of
/// instance `inst`, as [`value_at`] finds it.
#[allow(dead_code)]
pub fn planes_at(scene: &Scene, r: &BakeResult, inst: usize, p: Vec3) -> Vec<Vec3> {
    let (page, i) = texel_at(scene, r, inst, p);
    r.pages[page]
        .directional
        .as_ref()
        .expect("directional planes")
        .stored()
        .iter()
        .map(|pl| pl[i])
        .collect()
}

/// The page and texel index that hold world point `p` of instance `inst`.
fn texel_at(scene: &Scene, r: &BakeResult, inst: usize, p: Vec3) -> (usize, usize) {
    let (page, uv) = lightmap_uv(scene, r, inst, p);
    let w = r.pages[page].width;
    (page, (uv.y.floor() as u32 * w + uv.x.floor() as u32) as usize)
}

/// The light map read bilinearly at world point `p` of instance `inst`, as a renderer reads
/// it: between texel centres the error against a smooth field is second order in the texel
/// size, where the containing texel's value is off by its gradient times up to half a texel.
pub fn value_bilinear(scene: &Scene, r: &BakeResult, inst: usize, p: Vec3) -> Vec3 {
    lookup(scene, r, inst, p, true)
}

fn lookup(scene: &Scene, r: &BakeResult, inst: usize, p: Vec3, bilinear: bool) -> Vec3 {
    let (pi, uv) = lightmap_uv(scene, r, inst, p);
    let page = &r.pages[pi];
    if bilinear {
        return lightbake_solver::lightmap::page::bilinear(
            &page.value,
            page.width,
            page.height,
            uv,
        );
    }
    let (x, y) = (uv.x.floor() as u32, uv.y.floor() as u32);
    page.value[(y * page.width + x) as usize]
}

/// The page and texel-space light-map UV of world point `p` on instance `inst`.
fn lightmap_uv(scene: &Scene, r: &BakeResult, inst: usize, p: Vec3) -> (usize, glam::Vec2) {
    let iu = &r.layout.instances[inst];
    let pos = &scene.instances[inst].positions;
    // Find the triangle containing p (in its plane) and interpolate its light-map UV.
    for t in iu.indices.chunks_exact(3) {
        let v = [0, 1, 2].map(|k| t[k] as usize);
        let q = v.map(|k| pos[iu.vertex_xref[k] as usize]);
        let n = (q[1] - q[0]).cross(q[2] - q[0]);
        let a = n.length_squared();
        let b1 = (p - q[0]).cross(q[2] - q[0]).dot(n) / a;
        let b2 = (q[1] - q[0]).cross(p - q[0]).dot(n) / a;
        if b1 >= -1e-4 && b2 >= -1e-4 && b1 + b2 <= 1.0 + 1e-4 {
            let uv = iu.uv_texels[v[0]] * (1.0 - b1 - b2)
                + iu.uv_texels[v[1]] * b1
                + iu.uv_texels[v[2]] * b2;
            return (iu.page, uv);
        }
    }
    panic!("point {p} not on instance {inst}");
}

/// A floor with a box on it under a point light (3 W/sr at (0.6, 1.4, 0.2)), albedo 0.6: sunlit,
/// penumbra-free shadowed and (under a sky) sky-only texels, whose noise differs by an order
/// of magnitude.
pub fn floor_box_point_light() -> Scene {
    let mut b = Builder::new();
    let m = b.material(mat(0.6, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, m, true);
    b.boxed(Vec3::new(-0.3, 0.0, -0.3), Vec3::new(0.3, 0.6, 0.3), m, false);
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 3.0,
        range: None,
        position: Vec3::new(0.6, 1.4, 0.2),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    b.scene
}

/// A grille of black slats 8 cm wide at a 16 cm pitch, 0.5 m above a grey floor, under a sun
/// straight down and a noisy sky (radiance uniform on [0.5, 1.5] over the horizon): the floor
/// gets stripes of sun 4 texels wide at the returned options' 25 texels/m, whose contrast,
/// E/pi = 0.16, is about two standard deviations of a texel's sky noise at 16 samples: the
/// case where a denoiser's luminance stop cannot tell the stripes from noise.
pub fn sun_through_slats() -> (Scene, BakeOptions) {
    // Slats facing down, so the sky does not light their tops into the floor (black anyway).
    let scene = slatted_grille(0.5, 10, 0.16, 0.08, false, 0.5);
    let sky = std::sync::Arc::new(lightbake_solver::trace::sky::EnvMap {
        width: 2,
        height: 1,
        texels: vec![Vec3::splat(0.5), Vec3::splat(1.5)],
    });
    let opts = BakeOptions {
        samples: Some(16),
        density: lightbake_geometry::unwrap::Density::TexelsPerUnit(25.0),
        sky_map: Some(sky),
        bounces: Some(0),
        ..Default::default()
    };
    (scene, opts)
}

/// A floor of albedo `floor_albedo` over [-1, 1]^2 and, 0.5 m above it, `count` black slats
/// `width` wide at `pitch` from x = -0.8 (1.6 m long, facing up or down), under a sun of
/// `sun` W/m^2 straight down (a hair off the vertical, so no ray runs along a slat's edge).
pub fn slatted_grille(
    floor_albedo: f32,
    count: usize,
    pitch: f32,
    width: f32,
    slats_up: bool,
    sun: f32,
) -> Scene {
    let mut b = Builder::new();
    let floor = b.material(mat(floor_albedo, Vec3::ZERO));
    let black = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-1.0, 1.0, -1.0, 1.0, 0.0, floor, true);
    for k in 0..count {
        let x = -0.8 + pitch * k as f32;
        b.floor(x, x + width, -0.8, 0.8, 0.5, black, slats_up);
    }
    b.scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: sun,
        range: None,
        position: Vec3::ZERO,
        direction: Vec3::new(0.0001, -1.0, 0.0).normalize(),
        node: 0,
    });
    b.scene
}

/// What [`stripe_stats`] measures, over the floor's middle 60% under the grille.
pub struct StripeStats {
    pub texels: usize,
    /// Lit-stripe texels' mean minus shadowed ones' (split at the middle of the converged
    /// bake's range), in the converged (2048 raw samples), raw and denoised bakes.
    pub contrast_converged: f64,
    pub contrast_raw: f64,
    pub contrast: f64,
    /// Texel by texel relative L1 against the converged bake.
    pub error_raw: f64,
    pub error: f64,
}

/// Bakes `scene` converged, raw and with `denoise`, and compares them texel by texel (the
/// same layout in every bake).
pub fn stripe_stats(
    scene: &Scene,
    base: &BakeOptions,
    denoise: lightbake_solver::bake::DenoiseMode,
) -> StripeStats {
    use lightbake_solver::bake::DenoiseMode;
    use lightbake_solver::lightmap::page::luminance;
    let reference =
        run(scene, &BakeOptions { samples: Some(2048), denoise: DenoiseMode::Off, ..base.clone() });
    let raw = run(scene, &BakeOptions { denoise: DenoiseMode::Off, ..base.clone() });
    let den = run(scene, &BakeOptions { denoise, ..base.clone() });
    let iu = &reference.layout.instances[0];
    let (lo, hi) = iu
        .uv_texels
        .iter()
        .fold((Vec2::splat(f32::INFINITY), Vec2::ZERO), |(l, h), v| (l.min(*v), h.max(*v)));
    let p = &reference.pages[iu.page];
    let (x0, x1) = (lo.x + 0.2 * (hi.x - lo.x), lo.x + 0.8 * (hi.x - lo.x));
    let (y0, y1) = (lo.y + 0.2 * (hi.y - lo.y), lo.y + 0.8 * (hi.y - lo.y));
    let mut want = Vec::new();
    for y in y0 as u32..y1 as u32 {
        for x in x0 as u32..x1 as u32 {
            let i = (y * p.width + x) as usize;
            if p.valid(i) {
                want.push((i, luminance(p.value[i])));
            }
        }
    }
    let (wmin, wmax) =
        want.iter().fold((f32::INFINITY, 0.0f32), |(a, c), (_, v)| (a.min(*v), c.max(*v)));
    let mid = 0.5 * (wmin + wmax);
    let stats = |r: &BakeResult| {
        let p = &r.pages[iu.page];
        let (mut num, mut den, mut lit, mut nl, mut dark, mut nd) =
            (0.0f64, 0.0f64, 0.0f64, 0, 0.0f64, 0);
        for (i, w) in &want {
            let g = luminance(p.value[*i]);
            num += (g - w).abs() as f64;
            den += *w as f64;
            if *w > mid {
                lit += g as f64;
                nl += 1;
            } else {
                dark += g as f64;
                nd += 1;
            }
        }
        (num / den, lit / nl as f64 - dark / nd as f64)
    };
    let (_, c_ref) = stats(&reference);
    let (e_raw, c_raw) = stats(&raw);
    let (e_den, c_den) = stats(&den);
    StripeStats {
        texels: want.len(),
        contrast_converged: c_ref,
        contrast_raw: c_raw,
        contrast: c_den,
        error_raw: e_raw,
        error: e_den,
    }
}

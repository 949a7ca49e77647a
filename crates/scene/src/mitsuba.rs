//! Export to a Mitsuba 3 scene (`scene.xml`, version 3.0.0, world-space binary PLY meshes), so
//! bakes can be checked against Mitsuba's `path` integrator.
//!
//! Mapping, 1:1 in the units of the scene model:
//! - materials become `diffuse` BSDFs (inside `twosided` when double-sided) with the base colour
//!   factor, times a `bitmap` texture when there is one (glTF and Mitsuba both put uv (0,0) at
//!   the image's top-left, so PLY texture coordinates are written as they are);
//! - `MASK` and `BLEND` materials are wrapped in a `mask` BSDF whose opacity is their alpha
//!   (factor x texture; thresholded at `alphaCutoff` for `MASK`), glTF's coverage;
//!   `KHR_materials_transmission` is refused (no Mitsuba BSDF transmits diffusely, tinted);
//! - emissive materials give an `area` emitter with `emissiveFactor x strength` as radiance;
//!   an emissive texture is refused (Mitsuba's area emitter cannot multiply a bitmap by the
//!   factor), as is a light's `range` (Mitsuba's lights have no range window): a reference
//!   that silently left them out would be wrong;
//! - point lights: `point` with `intensity` (W/sr); spot lights: `spot` with `cutoff_angle` =
//!   outer cone and glTF's falloff between the cones (a squared linear ramp in cosine) as the
//!   spot's projected `texture` (`textures/spotN.exr`, see [`spot_profile`]), with `beam_width`
//!   equal to the cutoff so that Mitsuba's own falloff (linear in angle) does not apply: with
//!   `beam_width` = inner cone the reference was up to twice as bright in the penumbra, which on
//!   `scenes/textured.gltf`'s grazing spot was most of the render's error against it;
//!   directional lights: `directional` with `irradiance` (W/m^2); a sun disc (the light's
//!   `extras.angular_diameter`) becomes a far `disk` shape with an `area` emitter subtending
//!   the same cone, of radiance `intensity / (2 pi (1 - cos(angle / 2)))`, which is what the
//!   bake's uniform cone of directions integrates to;
//! - the sky is a `constant` emitter of the given radiance;
//! - the glTF camera becomes a `perspective` sensor with `fov_axis` y; Mitsuba cameras look
//!   down +Z with +X to the left, glTF's down -Z with +X to the right, so `to_world` is
//!   `world_from_camera x diag(-1, 1, -1)`;
//! - the `path` integrator with `max_depth` -1 (unlimited; 2 for direct light only) and the
//!   `box` reconstruction filter; `volpath` (no medium) where a material is `MASK` or `BLEND`,
//!   since `path`'s shadow rays do not pass `mask` surfaces.

use crate::error::{Result, SceneError};
use crate::model::*;
use crate::write::write_atomic;
use glam::{Mat4, Vec3};
use image::ImageEncoder;
use std::fmt::Write as _;
use std::path::Path;

/// Options of [`export_mitsuba`].
#[derive(Clone, Debug)]
pub struct MitsubaOptions {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// `path` integrator `max_depth` (-1: unlimited; 2: direct light only).
    pub max_depth: i32,
    /// Constant sky radiance (overrides the scene's).
    pub sky: Option<Vec3>,
    /// Camera index.
    pub camera: usize,
}

impl Default for MitsubaOptions {
    fn default() -> Self {
        MitsubaOptions { width: 128, height: 128, spp: 256, max_depth: -1, sky: None, camera: 0 }
    }
}

fn rgb(c: Vec3) -> String {
    format!("{:.7}, {:.7}, {:.7}", c.x, c.y, c.z)
}

fn matrix(m: &Mat4) -> String {
    // Mitsuba reads 16 values in row-major order.
    let c = m.to_cols_array_2d();
    let mut s = String::new();
    for r in 0..4 {
        for col in c.iter() {
            let _ = write!(s, "{:.9} ", col[r]);
        }
    }
    s.trim_end().to_string()
}

/// Binary little-endian PLY with positions, normals and texture coordinates.
fn ply(inst: &Instance, mesh: &Mesh) -> Vec<u8> {
    let n = inst.positions.len();
    let has_uv = mesh.uv0.is_some();
    let mut out = Vec::new();
    let mut header = format!("ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\n");
    if has_uv {
        header.push_str("property float u\nproperty float v\n");
    }
    let _ = write!(
        header,
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        inst.indices.len() / 3
    );
    out.extend_from_slice(header.as_bytes());
    for i in 0..n {
        for c in inst.positions[i].to_array().iter().chain(inst.normals[i].to_array().iter()) {
            out.extend_from_slice(&c.to_le_bytes());
        }
        if let Some(uv) = &mesh.uv0 {
            out.extend_from_slice(&uv[i].x.to_le_bytes());
            out.extend_from_slice(&uv[i].y.to_le_bytes());
        }
    }
    for t in inst.indices.chunks_exact(3) {
        out.push(3);
        for &i in t {
            out.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    out
}

/// Writes `dir/scene.xml`, `dir/meshes/*.ply` and `dir/textures/*`.
pub fn export_mitsuba(scene: &Scene, dir: &Path, opts: &MitsubaOptions) -> Result<()> {
    let werr = |message: String| SceneError::Write { path: dir.join("scene.xml"), message };
    let cam = scene
        .cameras
        .get(opts.camera)
        .ok_or_else(|| werr(format!("the scene has no camera {}", opts.camera)))?;
    if opts.width == 0 || opts.height == 0 || opts.spp == 0 {
        return Err(werr("width, height and spp must be positive".into()));
    }
    for l in &scene.lights {
        if let Some(r) = l.range {
            return Err(werr(format!("light {:?} has a range ({r} m): Mitsuba's lights have no range window, so the reference would be wrong; remove the range to compare", l.name)));
        }
    }
    for m in &scene.materials {
        if m.emissive_texture.is_some() && m.is_emissive() {
            return Err(werr(format!("material {:?} has an emissive texture: Mitsuba's area emitter cannot multiply a bitmap by the emissive factor, so the reference would be wrong", m.name)));
        }
        if m.transmission > 0.0 {
            return Err(werr(format!("material {:?} has KHR_materials_transmission: Mitsuba has no BSDF that passes transmission x baseColor diffusely (its thindielectric refracts specularly and untinted), so the reference would be wrong", m.name)));
        }
    }
    // `path` tests shadow rays against `mask` surfaces as if they were opaque (a sun behind a
    // half-transparent awning or a cut-out fence casts a full shadow); `volpath` (with no
    // medium, the same estimator otherwise) passes them with the mask's null transmission.
    let transparent = scene.materials.iter().any(|m| m.alpha_mode != AlphaMode::Opaque);
    let integrator = if transparent { "volpath" } else { "path" };
    let mut x = String::new();
    let _ = writeln!(x, "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<!-- Exported by lightbake {} -->\n<scene version=\"3.0.0\">", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(
        x,
        "  <integrator type=\"{}\"><integer name=\"max_depth\" value=\"{}\"/></integrator>",
        integrator, opts.max_depth
    );
    let to_world = cam.world_from_camera * Mat4::from_scale(Vec3::new(-1.0, 1.0, -1.0));
    let _ = writeln!(
        x,
        "  <sensor type=\"perspective\">\n    <string name=\"fov_axis\" value=\"y\"/>\n    <float name=\"fov\" value=\"{:.7}\"/>\n    <float name=\"near_clip\" value=\"{}\"/>\n    <transform name=\"to_world\"><matrix value=\"{}\"/></transform>\n    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"{}\"/></sampler>\n    <film type=\"hdrfilm\"><integer name=\"width\" value=\"{}\"/><integer name=\"height\" value=\"{}\"/><string name=\"pixel_format\" value=\"rgb\"/><rfilter type=\"box\"/></film>\n  </sensor>",
        cam.yfov.to_degrees(),
        cam.znear.max(1e-4),
        matrix(&to_world),
        opts.spp,
        opts.width,
        opts.height
    );
    // Textures used as base colour.
    let mut tex_files = std::collections::HashMap::new();
    for (mi, m) in scene.materials.iter().enumerate() {
        let albedo = m.base_color_factor.truncate().clamp(Vec3::ZERO, Vec3::ONE);
        let refl = match m
            .base_color_texture
            .and_then(|r| scene.textures.get(r.texture.0).map(|t| (r, t)))
        {
            Some((r, t)) => {
                let file = tex_files.entry(r.texture.0).or_insert_with(|| {
                    let ext = if t.mime_type.contains("jpeg") { "jpg" } else { "png" };
                    format!("textures/tex{}.{ext}", r.texture.0)
                });
                if !dir.join(&*file).exists() {
                    write_atomic(&dir.join(&*file), &t.encoded)?;
                }
                // The factor multiplies the texture; Mitsuba's bitmap decodes sRGB to linear.
                format!(
                    "<texture type=\"bitmap\" name=\"reflectance\"><string name=\"filename\" value=\"{file}\"/><string name=\"filter_type\" value=\"bilinear\"/></texture>"
                ) + &if albedo != Vec3::ONE { format!("<!-- base colour factor {} not applied to the texture -->", rgb(albedo)) } else { String::new() }
            }
            None => format!("<rgb name=\"reflectance\" value=\"{}\"/>", rgb(albedo)),
        };
        let mut bsdf = format!("<bsdf type=\"diffuse\">{refl}</bsdf>");
        if let Some(t) =
            m.normal_texture.and_then(|r| scene.textures.get(r.texture.0).map(|t| (r, t)))
        {
            // Mitsuba's normalmap uses the frame (dp/du, n x dp/du): the same as glTF's for
            // unmirrored UVs; it has no handedness, so mirrored UVs and normalTexture.scale are
            // not reproduced. Its default shadowing function (Estevez et al. 2019, against the
            // bump terminator) is turned off: glTF's normal-mapped diffuse has no such term, so
            // a light map (or any glTF viewer) would be held to a darker reference.
            let file = format!("textures/normal{}.png", t.0.texture.0);
            if !dir.join(&file).exists() {
                write_atomic(&dir.join(&file), &t.1.encoded)?;
            }
            bsdf = format!("<bsdf type=\"normalmap\"><boolean name=\"use_shadowing_function\" value=\"false\"/><texture type=\"bitmap\" name=\"normalmap\"><boolean name=\"raw\" value=\"true\"/><string name=\"filename\" value=\"{file}\"/></texture>{bsdf}</bsdf>");
        }
        if m.double_sided {
            bsdf = format!("<bsdf type=\"twosided\">{bsdf}</bsdf>");
        }
        if let Some(opacity) = opacity_xml(scene, m, mi, dir)? {
            bsdf = format!("<bsdf type=\"mask\">{opacity}{bsdf}</bsdf>");
        }
        // Give the outermost BSDF the id.
        let bsdf = bsdf.replacen("<bsdf type=", &format!("<bsdf id=\"mat{mi}\" type="), 1);
        let _ = writeln!(x, "  {bsdf}");
    }
    for (ii, inst) in scene.instances.iter().enumerate() {
        let mesh = &scene.meshes[inst.mesh.0];
        let file = format!("meshes/instance{ii}.ply");
        write_atomic(&dir.join(&file), &ply(inst, mesh))?;
        let m = &scene.materials[mesh.material.0];
        let emitter = if m.is_emissive() {
            format!(
                "<emitter type=\"area\"><rgb name=\"radiance\" value=\"{}\"/></emitter>",
                rgb(m.emission())
            )
        } else {
            String::new()
        };
        let _ = writeln!(x, "  <shape type=\"ply\"><string name=\"filename\" value=\"{file}\"/><ref id=\"mat{}\"/>{emitter}</shape>", mesh.material.0);
    }
    for (li, l) in scene.lights.iter().enumerate() {
        let c = l.color * l.intensity;
        match l.kind {
            LightKind::Point => {
                let p = l.position;
                let _ = writeln!(x, "  <emitter type=\"point\"><point name=\"position\" x=\"{}\" y=\"{}\" z=\"{}\"/><rgb name=\"intensity\" value=\"{}\"/></emitter>", p.x, p.y, p.z, rgb(c));
            }
            LightKind::Spot { inner_cone_angle, outer_cone_angle } => {
                let (o, t) = (l.position, l.position + l.direction);
                let up = if l.direction.y.abs() > 0.99 { Vec3::X } else { Vec3::Y };
                let file = format!("textures/spot{li}.exr");
                let profile = spot_profile(inner_cone_angle, outer_cone_angle, SPOT_PROFILE_SIZE);
                write_atomic(
                    &dir.join(&file),
                    &grey_exr(SPOT_PROFILE_SIZE, &profile)
                        .map_err(|e| SceneError::Write { path: dir.join(&file), message: e })?,
                )?;
                let _ = writeln!(
                    x,
                    "  <emitter type=\"spot\"><transform name=\"to_world\"><lookat origin=\"{}, {}, {}\" target=\"{}, {}, {}\" up=\"{}, {}, {}\"/></transform><rgb name=\"intensity\" value=\"{}\"/><float name=\"cutoff_angle\" value=\"{}\"/><float name=\"beam_width\" value=\"{}\"/><texture type=\"bitmap\" name=\"texture\"><string name=\"filename\" value=\"{file}\"/><boolean name=\"raw\" value=\"true\"/><string name=\"filter_type\" value=\"bilinear\"/><string name=\"wrap_mode\" value=\"clamp\"/></texture></emitter>",
                    o.x, o.y, o.z, t.x, t.y, t.z, up.x, up.y, up.z, rgb(c), outer_cone_angle.to_degrees(), outer_cone_angle.to_degrees()
                );
            }
            LightKind::Directional { angular_diameter } if angular_diameter > 0.0 => {
                // A disc far outside the scene, facing it, subtending the sun's cone from the
                // scene's centre (1000 scene sizes away, the cone varies by 0.1% across it).
                let b = scene.bounds();
                let centre = b.map_or(Vec3::ZERO, |b| (b.min + b.max) * 0.5);
                let size = b.map_or(1.0, |b| (b.max - b.min).length()).max(1.0);
                let half = 0.5 * angular_diameter;
                let dist = 1000.0 * size;
                let radius = dist * half.tan();
                let pos = centre - l.direction * dist;
                let target = pos + l.direction;
                let radiance = c / (std::f32::consts::TAU * (1.0 - half.cos()));
                let up = if l.direction.y.abs() > 0.99 { Vec3::X } else { Vec3::Y };
                let _ = writeln!(
                    x,
                    "  <shape type=\"disk\"><transform name=\"to_world\"><scale value=\"{radius}\"/><lookat origin=\"{}, {}, {}\" target=\"{}, {}, {}\" up=\"{}, {}, {}\"/></transform><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0\"/></bsdf><emitter type=\"area\"><rgb name=\"radiance\" value=\"{}\"/></emitter></shape>",
                    pos.x, pos.y, pos.z, target.x, target.y, target.z, up.x, up.y, up.z, rgb(radiance)
                );
            }
            LightKind::Directional { .. } => {
                let d = l.direction;
                let _ = writeln!(x, "  <emitter type=\"directional\"><vector name=\"direction\" x=\"{}\" y=\"{}\" z=\"{}\"/><rgb name=\"irradiance\" value=\"{}\"/></emitter>", d.x, d.y, d.z, rgb(c));
            }
        }
    }
    if let Some(sky) = opts.sky.or(scene.sky).filter(|s| s.max_element() > 0.0) {
        let _ = writeln!(
            x,
            "  <emitter type=\"constant\"><rgb name=\"radiance\" value=\"{}\"/></emitter>",
            rgb(sky)
        );
    }
    x.push_str("</scene>\n");
    write_atomic(&dir.join("scene.xml"), x.as_bytes())
}

/// Width and height of a spot light's profile texture, texels: glTF's penumbra between cones
/// 0.04 rad apart at 0.8 rad spans about 40 of them, so bilinear reads follow the ramp to well
/// under 0.1%.
pub const SPOT_PROFILE_SIZE: usize = 1024;

/// glTF's spot attenuation (KHR_lights_punctual's recommended smooth falloff: `t^2`, with `t`
/// linear in the cosine from the outer cone (0) to the inner cone (1)), for the direction at
/// cosine `cos_angle` from the spot's axis. Unitless, in [0, 1]; the same formula as the
/// solver's direct light.
pub fn spot_attenuation(cos_angle: f32, inner_cone_angle: f32, outer_cone_angle: f32) -> f32 {
    let (ci, co) = (inner_cone_angle.cos(), outer_cone_angle.cos());
    let t = ((cos_angle - co) / (ci - co).max(1e-4)).clamp(0.0, 1.0);
    t * t
}

/// The spot's falloff as Mitsuba's `spot` projects a `texture`: `size x size` texels, row-major,
/// where texel centre `(u, v)` looks along the local direction `((2u - 1) tan(outer),
/// (2v - 1) tan(outer), 1)` (Mitsuba's `direction_to_uv`), holding [`spot_attenuation`] there.
/// Radially symmetric, so Mitsuba's orientation of its local x and y does not matter.
pub fn spot_profile(inner_cone_angle: f32, outer_cone_angle: f32, size: usize) -> Vec<f32> {
    let tan_outer = outer_cone_angle.tan() as f64;
    let mut v = Vec::with_capacity(size * size);
    for j in 0..size {
        let y = (2.0 * (j as f64 + 0.5) / size as f64 - 1.0) * tan_outer;
        for i in 0..size {
            let x = (2.0 * (i as f64 + 0.5) / size as f64 - 1.0) * tan_outer;
            let cos = 1.0 / (1.0 + x * x + y * y).sqrt();
            v.push(spot_attenuation(cos as f32, inner_cone_angle, outer_cone_angle));
        }
    }
    v
}

/// A square single-value image as the bytes of an RGB float EXR (ZIP, scan lines in order: the
/// same bytes every time).
fn grey_exr(size: usize, v: &[f32]) -> std::result::Result<Vec<u8>, String> {
    use exr::prelude::*;
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let g = v[y * size + x];
        (g, g, g)
    });
    let encoding = Encoding {
        compression: Compression::ZIP16,
        blocks: Blocks::ScanLines,
        line_order: LineOrder::Increasing,
    };
    let layer = Layer::new((size, size), LayerAttributes::default(), encoding, channels);
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(&mut bytes)
        .map_err(|e| e.to_string())?;
    Ok(bytes.into_inner())
}

/// The `opacity` of a `mask` BSDF for a `MASK` or `BLEND` material (`None` where the surface
/// is opaque): alpha, the base colour factor's times the texture's, is coverage (glTF's over
/// operator, as the bake reads it). `MASK` thresholds it at `alphaCutoff`, texel by texel (the
/// bake thresholds the bilinear read, so edges may differ by under a texel); a textured alpha
/// is written as a linear grey PNG, `textures/alphaN.png`.
fn opacity_xml(scene: &Scene, m: &Material, mi: usize, dir: &Path) -> Result<Option<String>> {
    let factor = m.base_color_factor.w.clamp(0.0, 1.0);
    let mask = match m.alpha_mode {
        AlphaMode::Opaque => return Ok(None),
        AlphaMode::Mask => true,
        AlphaMode::Blend => false,
    };
    let texture = m.base_color_texture.and_then(|r| scene.textures.get(r.texture.0));
    let alpha = |a: f32| if mask { (a >= m.alpha_cutoff) as u8 as f32 } else { a };
    let Some(t) = texture.filter(|t| t.rgba8.iter().any(|p| p[3] < 255)) else {
        let a = alpha(factor);
        return Ok((a < 1.0).then(|| format!("<float name=\"opacity\" value=\"{a}\"/>")));
    };
    let grey: Vec<u8> = t
        .rgba8
        .iter()
        .map(|p| (alpha(factor * p[3] as f32 / 255.0) * 255.0).round() as u8)
        .collect();
    let file = format!("textures/alpha{mi}.png");
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&grey, t.width, t.height, image::ExtendedColorType::L8)
        .map_err(|e| SceneError::Write { path: dir.join(&file), message: e.to_string() })?;
    write_atomic(&dir.join(&file), &png)?;
    let filter = if mask { "nearest" } else { "bilinear" };
    Ok(Some(format!("<texture type=\"bitmap\" name=\"opacity\"><string name=\"filename\" value=\"{file}\"/><boolean name=\"raw\" value=\"true\"/><string name=\"filter_type\" value=\"{filter}\"/></texture>")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spot_profile_is_gltf_falloff_at_each_texel_direction() {
        let (inner, outer, n) = (0.3f32, 0.6f32, 64usize);
        let p = spot_profile(inner, outer, n);
        // The centre texels look down the axis: full intensity; the corners lie outside the cone.
        assert_eq!(p[(n / 2) * n + n / 2], 1.0);
        assert_eq!(p[0], 0.0);
        // Texel (i, j) looks along ((2u - 1) tan(outer), (2v - 1) tan(outer), 1): its angle
        // from the axis gives glTF's t^2, in f64 here.
        let tan = (outer as f64).tan();
        let (ci, co) = ((inner as f64).cos(), (outer as f64).cos());
        let mut penumbra = 0;
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (
                    (2.0 * (i as f64 + 0.5) / n as f64 - 1.0) * tan,
                    (2.0 * (j as f64 + 0.5) / n as f64 - 1.0) * tan,
                );
                let cos = 1.0 / (1.0 + x * x + y * y).sqrt();
                let t = ((cos - co) / (ci - co)).clamp(0.0, 1.0);
                let got = p[j * n + i] as f64;
                assert!((got - t * t).abs() < 1e-5, "texel ({i}, {j}): {got} against {}", t * t);
                penumbra += (got > 0.0 && got < 1.0) as usize;
            }
        }
        assert!(penumbra > n, "only {penumbra} texels in the penumbra");
        // Inner == outer: a hard cone, no NaN.
        assert!(spot_profile(0.5, 0.5, 8).iter().all(|v| v.is_finite()));
    }
}

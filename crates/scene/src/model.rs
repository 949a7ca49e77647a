//! The flat, world-space scene model that the solver and the preview read.
//!
//! Every node instance of every glTF mesh primitive becomes one [`Instance`] with its geometry
//! already transformed into world space, so that later stages never walk the node hierarchy.
//! Instances keep the [`MeshId`] of their source primitive so that work which depends only on the
//! local-space mesh (UV charting, tangent frames) can be shared between them.

use glam::{Mat4, Vec2, Vec3, Vec4};
use std::path::PathBuf;

/// Index of a source mesh primitive in [`Scene::meshes`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MeshId(pub usize);

/// Index of a material in [`Scene::materials`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MaterialId(pub usize);

/// Index of a texture in [`Scene::textures`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TextureId(pub usize);

/// Index of an instance in [`Scene::instances`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct InstanceId(pub usize);

/// One triangle primitive of a glTF mesh, in its local (mesh) frame.
///
/// Invariants: `positions`, `normals` and every present attribute have the same length; every
/// index is below that length; `indices.len()` is a multiple of 3; all values are finite and
/// every normal has unit length.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Human-readable name: the glTF mesh name and primitive index.
    pub name: String,
    /// glTF mesh index this primitive came from (for writing the scene back out).
    pub gltf_mesh: usize,
    /// Primitive index inside that glTF mesh.
    pub gltf_primitive: usize,
    /// Vertex positions, metres, local frame.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, local frame (recomputed from faces where the file had none or zero).
    pub normals: Vec<Vec3>,
    /// Tangents (xyz unit, w = handedness ±1), local frame, if the file had them.
    pub tangents: Option<Vec<Vec4>>,
    /// `TEXCOORD_0`: material texture coordinates.
    pub uv0: Option<Vec<Vec2>>,
    /// `TEXCOORD_1`: light-map coordinates, if the file already had them.
    pub uv1: Option<Vec<Vec2>>,
    /// `COLOR_0` as linear RGBA, if present (vertex light maps are written here).
    pub colors: Option<Vec<Vec4>>,
    /// Triangle list, counter-clockwise front faces in the local frame.
    pub indices: Vec<u32>,
    /// Material of this primitive (the default material when the file names none).
    pub material: MaterialId,
    /// URI of this primitive's baked light-map EXR (`extras.lightbake.lightmap`), relative to
    /// the glTF file, when the file is a lightbake output.
    pub lightmap: Option<String>,
    /// The directional light map beside it (`extras.lightbake.directional`): its mode (`"sh"`
    /// or `"dominant"`) and the URIs of its planes, relative to the glTF file.
    pub lightmap_directional: Option<(String, Vec<String>)>,
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// The three vertex indices of triangle `t`.
    pub fn triangle(&self, t: usize) -> [usize; 3] {
        [
            self.indices[3 * t] as usize,
            self.indices[3 * t + 1] as usize,
            self.indices[3 * t + 2] as usize,
        ]
    }
}

/// One node instance of a [`Mesh`], with its geometry in world space.
///
/// Invariants: `positions.len() == normals.len() == mesh.positions.len()`; `indices` are the
/// mesh's indices, with the winding of every triangle reversed when
/// `world_from_local` has a negative determinant, so that counter-clockwise is always front.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// The source mesh primitive.
    pub mesh: MeshId,
    /// glTF node index that placed this instance.
    pub node: usize,
    /// Node name, or `node<N>`.
    pub name: String,
    /// The composed transform of the node hierarchy: local mesh frame to world (metres).
    pub world_from_local: Mat4,
    /// Whether the winding was flipped (negative determinant).
    pub flipped: bool,
    /// World-space positions, metres.
    pub positions: Vec<Vec3>,
    /// World-space unit normals, transformed by the normal matrix (inverse transpose).
    pub normals: Vec<Vec3>,
    /// World-space tangents (xyz unit, w handedness), when the mesh has them.
    pub tangents: Option<Vec<Vec4>>,
    /// Triangle list with world-space front faces counter-clockwise.
    pub indices: Vec<u32>,
}

impl Instance {
    /// Places `mesh` in the world: positions by `world_from_local`, normals by its normal matrix
    /// (the inverse transpose of the upper 3x3, so non-uniform scale keeps them perpendicular to
    /// the surface), tangents by the matrix itself, and the winding reversed where the
    /// determinant is negative. Fails (with the reason) for singular or overflowing transforms.
    pub fn new(
        mesh: &Mesh,
        id: MeshId,
        node: usize,
        name: String,
        world_from_local: Mat4,
    ) -> Result<Instance, String> {
        let m3 = glam::Mat3::from_mat4(world_from_local);
        let det = m3.determinant();
        if !det.is_normal() {
            return Err("singular transform (zero scale)".into());
        }
        let normal_from_local = m3.inverse().transpose();
        let flipped = det < 0.0;
        let positions: Vec<Vec3> =
            mesh.positions.iter().map(|&p| world_from_local.transform_point3(p)).collect();
        if positions.iter().any(|p| !p.is_finite()) {
            return Err("world positions overflow".into());
        }
        let normals =
            mesh.normals.iter().map(|&n| (normal_from_local * n).normalize_or(Vec3::Y)).collect();
        let tangents = mesh.tangents.as_ref().map(|ts| {
            ts.iter()
                .map(|t| {
                    let xyz = (m3 * t.truncate()).normalize_or_zero();
                    Vec4::new(xyz.x, xyz.y, xyz.z, if flipped { -t.w } else { t.w })
                })
                .collect()
        });
        let mut indices = mesh.indices.clone();
        if flipped {
            for t in indices.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
        Ok(Instance {
            mesh: id,
            node,
            name,
            world_from_local,
            flipped,
            positions,
            normals,
            tangents,
            indices,
        })
    }
}

/// How the alpha channel of the base colour is interpreted (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AlphaMode {
    /// Alpha is ignored; the surface is opaque.
    #[default]
    Opaque,
    /// Alpha below the cutoff is fully transparent (cut-out).
    Mask,
    /// Alpha blends the surface with what is behind it.
    Blend,
}

/// Wrap mode of a texture coordinate axis (glTF sampler `wrapS`/`wrapT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wrap {
    /// Repeat (the glTF default).
    #[default]
    Repeat,
    /// Clamp to edge.
    Clamp,
    /// Mirrored repeat.
    Mirror,
}

/// A reference from a material to a texture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// The texture.
    pub texture: TextureId,
    /// Which `TEXCOORD_n` set it is read with.
    pub tex_coord: u32,
}

/// A glTF PBR material, reduced to what a diffuse light-map bake needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Material name.
    pub name: String,
    /// Linear RGBA base colour factor (albedo), each in [0, 1] in valid files.
    pub base_color_factor: Vec4,
    /// Base colour texture (sRGB encoded), multiplied with the factor.
    pub base_color_texture: Option<TextureRef>,
    /// Linear emissive factor.
    pub emissive_factor: Vec3,
    /// `KHR_materials_emissive_strength` (1 when absent). Radiance = factor x strength x texture.
    pub emissive_strength: f32,
    /// Emissive texture (sRGB encoded).
    pub emissive_texture: Option<TextureRef>,
    /// Tangent-space normal texture (linear).
    pub normal_texture: Option<TextureRef>,
    /// Normal texture scale (glTF `normalTexture.scale`).
    pub normal_scale: f32,
    /// How alpha is used.
    pub alpha_mode: AlphaMode,
    /// Alpha cutoff for [`AlphaMode::Mask`] (glTF default 0.5).
    pub alpha_cutoff: f32,
    /// Whether both faces are rendered and lit.
    pub double_sided: bool,
    /// `KHR_materials_transmission` factor (0 when absent).
    pub transmission: f32,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color_factor: Vec4::ONE,
            base_color_texture: None,
            emissive_factor: Vec3::ZERO,
            emissive_strength: 1.0,
            emissive_texture: None,
            normal_texture: None,
            normal_scale: 1.0,
            alpha_mode: AlphaMode::Opaque,
            alpha_cutoff: 0.5,
            double_sided: false,
            transmission: 0.0,
        }
    }
}

impl Material {
    /// Emitted radiance factor, W/(sr m^2) per channel, before any emissive texture.
    pub fn emission(&self) -> Vec3 {
        self.emissive_factor * self.emissive_strength
    }

    /// Whether any part of a surface with this material can emit.
    pub fn is_emissive(&self) -> bool {
        self.emission().max_element() > 0.0
    }
}

/// A decoded texture image with its sampler.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// Name (image name or URI).
    pub name: String,
    /// Width in pixels (> 0).
    pub width: u32,
    /// Height in pixels (> 0).
    pub height: u32,
    /// Raw RGBA8 pixels, row-major, top row first, *not* colour-converted.
    pub rgba8: Vec<[u8; 4]>,
    /// Wrap mode along s (u).
    pub wrap_s: Wrap,
    /// Wrap mode along t (v).
    pub wrap_t: Wrap,
    /// The encoded image file as it was read (PNG or JPEG), for writing the scene back out.
    pub encoded: Vec<u8>,
    /// MIME type of `encoded`.
    pub mime_type: String,
}

/// The kind of a `KHR_lights_punctual` light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Point light; `intensity` is W/sr.
    Point,
    /// Spot light; `intensity` is W/sr on the axis, smooth falloff between the cone angles.
    Spot {
        /// Inner cone angle, radians (full intensity inside).
        inner_cone_angle: f32,
        /// Outer cone angle, radians (zero outside).
        outer_cone_angle: f32,
    },
    /// Directional light (sun); `intensity` is irradiance, W/m^2, on a surface facing it.
    Directional {
        /// Angular diameter of the sun disc, radians (0 = hard shadows). Read from
        /// `extras.angular_diameter` on the light, an extension of ours.
        angular_diameter: f32,
    },
}

/// A punctual light placed in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    /// Light name.
    pub name: String,
    /// Kind and cone parameters.
    pub kind: LightKind,
    /// Linear RGB colour.
    pub color: Vec3,
    /// Intensity in the units of [`LightKind`] (W/sr or W/m^2), multiplied by `color`.
    pub intensity: f32,
    /// Range cut-off, metres, if given (glTF's smooth window is applied).
    pub range: Option<f32>,
    /// World position, metres (unused for directional lights).
    pub position: Vec3,
    /// Unit world direction in which the light travels (the node's -Z).
    pub direction: Vec3,
    /// glTF node index that placed it.
    pub node: usize,
}

/// A perspective camera placed in world space.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Camera name.
    pub name: String,
    /// Vertical field of view, radians.
    pub yfov: f32,
    /// Aspect ratio (width / height), if the file fixes it.
    pub aspect_ratio: Option<f32>,
    /// Near plane distance, metres.
    pub znear: f32,
    /// Far plane distance, metres, if finite.
    pub zfar: Option<f32>,
    /// Camera frame (looking down -Z, +Y up) to world, rigid.
    pub world_from_camera: Mat4,
    /// glTF node index that placed it.
    pub node: usize,
}

/// Severity-free notes about things the loader repaired or skipped.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Warning {
    /// JSON path of the culprit, e.g. `meshes[2].primitives[0]`.
    pub path: String,
    /// What was wrong and what was done about it.
    pub message: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.message)
    }
}

/// A loaded scene.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// The file it was loaded from (empty for generated scenes).
    pub source: PathBuf,
    /// Source mesh primitives, local frame.
    pub meshes: Vec<Mesh>,
    /// Node instances, world frame.
    pub instances: Vec<Instance>,
    /// Materials; the last one may be the implicit default material.
    pub materials: Vec<Material>,
    /// Decoded textures.
    pub textures: Vec<Texture>,
    /// Punctual lights.
    pub lights: Vec<Light>,
    /// Perspective cameras.
    pub cameras: Vec<Camera>,
    /// Constant sky radiance (W sr^-1 m^-2 per channel), from the glTF scene's
    /// `extras.sky_radiance`, if the file gives one. The command line can override it.
    pub sky: Option<Vec3>,
    /// An equirectangular sky map (linear EXR), from `scenes[0].extras.sky_map`: a URI
    /// relative to the glTF file (a baked glTF records the map its bake used). It overrides
    /// `sky` where a reader can load it; the command line overrides both.
    pub sky_map: Option<String>,
}

/// Axis-aligned bounds in world space, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
}

impl Scene {
    /// World-space bounds of all instances, or `None` for an empty scene.
    pub fn bounds(&self) -> Option<Bounds> {
        let mut it = self.instances.iter().flat_map(|i| i.positions.iter().copied());
        let first = it.next()?;
        let (min, max) = it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p)));
        Some(Bounds { min, max })
    }

    /// Total number of world-space triangles over all instances.
    pub fn triangle_count(&self) -> usize {
        self.instances.iter().map(|i| i.indices.len() / 3).sum()
    }

    /// The material of an instance.
    pub fn instance_material(&self, instance: &Instance) -> &Material {
        &self.materials[self.meshes[instance.mesh.0].material.0]
    }

    /// Total emitted power of the emissive surfaces, W per channel, from front faces only
    /// (`pi x radiance x area`, ignoring emissive textures, which are taken as white).
    pub fn emitted_power(&self) -> Vec3 {
        let mut power = Vec3::ZERO;
        for inst in &self.instances {
            let m = self.instance_material(inst);
            if !m.is_emissive() {
                continue;
            }
            let area: f32 = inst
                .indices
                .chunks_exact(3)
                .map(|t| {
                    let [a, b, c] = [t[0], t[1], t[2]].map(|i| inst.positions[i as usize]);
                    0.5 * (b - a).cross(c - a).length()
                })
                .sum();
            power += std::f32::consts::PI * m.emission() * area;
        }
        power
    }
}

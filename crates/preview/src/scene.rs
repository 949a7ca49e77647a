//! The CPU side of a preview: a baked scene flattened into one world-space vertex list, with
//! one [`DrawItem`] per instance and the light-map pages it reads.

use crate::PreviewError;
use glam::{Vec2, Vec3, Vec4};
use lightbake_scene::{AlphaMode, Camera, Material, Scene};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// One vertex as the GPU reads it. Positions are world-space metres; `uv1` is normalised to the
/// instance's light-map page (0..1, v = 0 at the top row); `color` is the vertex light map
/// (linear irradiance / pi) with `w = 1` where the bake wrote one.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// World position, metres.
    pub position: [f32; 3],
    /// `TEXCOORD_0`, material texture coordinates.
    pub uv0: [f32; 2],
    /// `TEXCOORD_1`, light-map coordinates normalised to the page.
    pub uv1: [f32; 2],
    /// `COLOR_0` vertex light map (linear), `w` = 1 where present.
    pub color: [f32; 4],
    /// Vertex normal, world space (unit).
    pub normal: [f32; 3],
    /// Tangent, world space, `w` the handedness (for normal maps; as the solver derives it:
    /// the file's, else Lengyel's from `TEXCOORD_0`).
    pub tangent: [f32; 4],
}

/// One light-map page: linear RGB values (irradiance / pi), row-major, top row first, and the
/// texel mask written beside it (see [`lightbake_solver::lightmap::files::MASK_VALID`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LightmapPage {
    /// Width, texels (> 0).
    pub width: u32,
    /// Height, texels (> 0).
    pub height: u32,
    /// `width x height` linear values.
    pub values: Vec<Vec3>,
    /// `width x height` mask bytes, or `None` when the bake wrote no mask (older bakes): the
    /// debug views then treat every texel as valid.
    pub mask: Option<Vec<u8>>,
    /// The page's directional planes when the bake stored them (`extras.lightbake.directional`,
    /// [`lightbake_solver::lightmap::directional`]): the mode and `width x height` values per plane.
    pub directional: Option<(lightbake_solver::lightmap::directional::Directional, Vec<Vec<Vec3>>)>,
}

/// A run of the index list drawn with one material and one light-map page.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawItem {
    /// The instance this came from.
    pub instance: usize,
    /// First index in [`PreviewScene::indices`].
    pub first_index: u32,
    /// Number of indices (a multiple of 3).
    pub index_count: u32,
    /// Material index in the scene.
    pub material: usize,
    /// Light-map page, where the instance has a texture light map.
    pub page: Option<usize>,
    /// Whether the vertices carry a vertex light map.
    pub vertex_lightmap: bool,
    /// Whether this item is composited back to front (`BLEND` or transmissive) rather than
    /// drawn opaque or alpha-tested.
    pub blended: bool,
}

/// A baked scene ready to upload.
pub struct PreviewScene {
    /// The scene (materials, textures, cameras, sky).
    pub scene: Scene,
    /// All instances' vertices, world space.
    pub vertices: Vec<Vertex>,
    /// Triangle list into `vertices`, counter-clockwise front faces.
    pub indices: Vec<u32>,
    /// One per instance that has triangles.
    pub items: Vec<DrawItem>,
    /// Light-map pages, in the order items name them.
    pub pages: Vec<LightmapPage>,
}

/// Whether a material is composited back to front rather than drawn into the depth buffer.
pub fn is_blended(m: &Material) -> bool {
    m.alpha_mode == AlphaMode::Blend || m.transmission > 0.0
}

impl PreviewScene {
    /// Loads a lightbake output (`baked.gltf`/`.glb`) with the light-map pages its primitives
    /// name (`extras.lightbake.lightmap`) and their masks (`pageN.mask.png` beside each EXR).
    pub fn load(path: &Path) -> Result<PreviewScene, PreviewError> {
        let loaded = lightbake_scene::load(path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut pages = Vec::new();
        let mut page_of: HashMap<String, usize> = HashMap::new();
        for m in &loaded.scene.meshes {
            if let Some(uri) = &m.lightmap {
                if !page_of.contains_key(uri) {
                    page_of.insert(uri.clone(), pages.len());
                    let mut page = read_page(&base.join(uri))?;
                    if let Some((mode, uris)) = &m.lightmap_directional {
                        let planes = lightbake_solver::render::read_directional(
                            base,
                            mode,
                            uris,
                            (page.width, page.height),
                        )
                        .map_err(|e| PreviewError::Lightmap {
                            path: base.join(uris.first().map_or("", |u| u.as_str())),
                            message: e.to_string(),
                        })?;
                        page.directional = Some(planes);
                    }
                    pages.push(page);
                }
            }
        }
        let mesh_page: Vec<Option<usize>> =
            loaded.scene.meshes.iter().map(|m| m.lightmap.as_ref().map(|u| page_of[u])).collect();
        let mut scene = loaded.scene;
        // The preview's background is one colour: a recorded sky map shows as its mean
        // radiance (the light maps already hold the light it casts).
        if let Some(uri) = &scene.sky_map {
            let p = base.join(uri);
            let map = lightbake_solver::trace::sky::EnvMap::load(&p).map_err(|e| {
                PreviewError::Lightmap { path: p.clone(), message: format!("sky map: {e}") }
            })?;
            scene.sky = Some(map.mean());
        }
        Ok(PreviewScene::new(scene, pages, &mesh_page))
    }

    /// Flattens `scene`, reading mesh `m`'s light map from `pages[mesh_page[m]]` (with its
    /// `TEXCOORD_1`); meshes without one use their `COLOR_0` vertex light map if any, else
    /// show black where lit (only emission).
    pub fn new(
        scene: Scene,
        pages: Vec<LightmapPage>,
        mesh_page: &[Option<usize>],
    ) -> PreviewScene {
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut items = Vec::new();
        for (ii, inst) in scene.instances.iter().enumerate() {
            let mesh = &scene.meshes[inst.mesh.0];
            if inst.indices.is_empty() {
                continue;
            }
            let page = mesh_page
                .get(inst.mesh.0)
                .copied()
                .flatten()
                .filter(|p| *p < pages.len() && mesh.uv1.is_some());
            let base = vertices.len() as u32;
            let normal_mapped =
                scene.materials.get(mesh.material.0).is_some_and(|m| m.normal_texture.is_some());
            let (tangents, _) = lightbake_solver::trace::surface::instance_tangents(
                inst,
                mesh.uv0.as_deref(),
                normal_mapped,
            );
            for (v, p) in inst.positions.iter().enumerate() {
                let uv0 = mesh.uv0.as_ref().map_or(Vec2::ZERO, |u| u[v]);
                let uv1 = mesh.uv1.as_ref().map_or(Vec2::ZERO, |u| u[v]);
                let color =
                    mesh.colors.as_ref().map_or(Vec4::ZERO, |c| c[v].truncate().extend(1.0));
                let normal = inst.normals.get(v).copied().unwrap_or(Vec3::Y);
                vertices.push(Vertex {
                    position: p.to_array(),
                    uv0: uv0.to_array(),
                    uv1: uv1.to_array(),
                    color: color.to_array(),
                    normal: normal.to_array(),
                    tangent: tangents[v].to_array(),
                });
            }
            let first_index = indices.len() as u32;
            indices.extend(inst.indices.iter().map(|i| i + base));
            let material = mesh.material.0.min(scene.materials.len().saturating_sub(1));
            items.push(DrawItem {
                instance: ii,
                first_index,
                index_count: inst.indices.len() as u32,
                material,
                page,
                vertex_lightmap: page.is_none() && mesh.colors.is_some(),
                blended: scene.materials.get(material).is_some_and(is_blended),
            });
        }
        PreviewScene { scene, vertices, indices, items, pages }
    }

    /// The camera to start from: the scene's camera `index`, or, where the scene has none, one
    /// looking at the whole scene from its +Z side.
    pub fn camera(&self, index: usize) -> Result<Camera, PreviewError> {
        if let Some(c) = self.scene.cameras.get(index) {
            return Ok(c.clone());
        }
        if index > 0 || !self.scene.cameras.is_empty() {
            return Err(PreviewError::NoCamera(index));
        }
        let b = self.scene.bounds();
        let (lo, hi) = b.map_or((Vec3::splat(-1.0), Vec3::splat(1.0)), |b| (b.min, b.max));
        let center = 0.5 * (lo + hi);
        let radius = (0.5 * (hi - lo).length()).max(1e-3);
        let yfov = 45f32.to_radians();
        let eye = center + Vec3::Z * radius / (0.5 * yfov).sin();
        Ok(Camera {
            name: "fit".into(),
            yfov,
            aspect_ratio: None,
            znear: radius * 1e-3,
            zfar: None,
            world_from_camera: glam::camera::rh::view::look_at_mat4(eye, center, Vec3::Y).inverse(),
            node: 0,
        })
    }
}

fn read_page(exr: &Path) -> Result<LightmapPage, PreviewError> {
    let (width, height, values) = lightbake_solver::lightmap::files::read_exr(exr)
        .map_err(|e| PreviewError::Lightmap { path: exr.to_owned(), message: e.to_string() })?;
    let mask_path = mask_path(exr);
    let mask = if mask_path.exists() {
        let img = image::open(&mask_path)
            .map_err(|e| PreviewError::Lightmap {
                path: mask_path.clone(),
                message: e.to_string(),
            })?
            .into_luma8();
        if img.width() != width || img.height() != height {
            return Err(PreviewError::Lightmap {
                path: mask_path,
                message: format!(
                    "mask is {}x{}, its page {width}x{height}",
                    img.width(),
                    img.height()
                ),
            });
        }
        Some(img.into_raw())
    } else {
        None
    };
    Ok(LightmapPage { width, height, values, mask, directional: None })
}

/// `lightmaps/page3.exr` → `lightmaps/page3.mask.png`.
fn mask_path(exr: &Path) -> PathBuf {
    exr.with_extension("mask.png")
}

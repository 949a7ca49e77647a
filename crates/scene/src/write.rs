//! Writing a scene, and the baked result, back out as glTF 2.0 (`.gltf` + `.bin`, or `.glb`).
//!
//! The output format (documented in the README):
//! - nodes are flattened: every instance becomes one root node whose `matrix` is its
//!   `world_from_local`, so the hierarchy is not preserved but every world position is;
//! - instances without their own light-map region share one glTF mesh per source primitive,
//!   so instancing survives; an instance with a light-map region gets its own mesh whose
//!   `TEXCOORD_1` addresses that region of its page;
//! - a baked primitive's material is a copy of its source material carrying the `MOZ_lightmap`
//!   extension (`{"index": T, "texCoord": 1, "intensity": S}`, T a PNG of the page encoded
//!   as sRGB of `value / S`), and the primitive's `extras.lightbake.lightmap` names the linear
//!   HDR EXR of the page (irradiance / pi), which is what lightbake itself reads back;
//! - images are embedded in the binary buffer.

use crate::error::{Result, SceneError};
use crate::model::*;
use glam::{Quat, Vec2, Vec3};
use serde_json::{json, Value};
use std::collections::HashMap;
use std::path::Path;

/// One light-map page of a bake.
#[derive(Clone, Debug, PartialEq)]
pub struct LightmapPage {
    /// URI of the linear HDR EXR, relative to the glTF file.
    pub exr_uri: String,
    /// URI of the tone-mapped PNG used by `MOZ_lightmap`, relative to the glTF file.
    pub png_uri: String,
    /// Scale that the PNG's decoded values are multiplied by (`MOZ_lightmap.intensity`).
    pub png_intensity: f32,
    /// Whether the PNG is RGBM (`--png-encoding rgbm`): linear 8-bit RGBA whose value is
    /// `rgb x a x intensity`, flagged as `MOZ_lightmap.extras.lightbake_encoding = "rgbm"`
    /// (a loader that does not know it reads a wrong light map). Otherwise sRGB RGB of
    /// `value / intensity`.
    pub png_rgbm: bool,
    /// Page width in texels.
    pub width: u32,
    /// Page height in texels.
    pub height: u32,
    /// Directional light maps beside the EXR, when baked: the mode (`"sh"`, `"dominant"`) and
    /// the URIs of its planes (linear float EXR, world-space axes), recorded in the
    /// primitive's `extras.lightbake.directional` as `{"mode", "planes"}`.
    pub directional: Option<(String, Vec<String>)>,
}

/// Where one instance's light map lives. Light-map charts split vertices at their seams, so
/// the instance gets its own vertex list: new vertex `i` copies source vertex `vertex_xref[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceLightmap {
    /// Index into [`BakedOutput::pages`].
    pub page: usize,
    /// New vertex -> source mesh vertex.
    pub vertex_xref: Vec<u32>,
    /// Triangle list over the new vertices, in the instance's world winding.
    pub indices: Vec<u32>,
    /// Per new vertex, light-map UV normalised to the page (glTF convention, v = 0 top row).
    pub uv1: Vec<Vec2>,
}

/// What a bake adds to the written scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BakedOutput {
    /// The light-map pages.
    pub pages: Vec<LightmapPage>,
    /// Per instance (same order as `Scene::instances`), its light-map region if baked.
    pub instances: Vec<Option<InstanceLightmap>>,
    /// Per instance, vertex light map (`COLOR_0`, linear irradiance / pi) if baked.
    pub vertex_colors: Vec<Option<Vec<Vec3>>>,
    /// JSON merged into `asset.extras` (e.g. `uv2_atlas`).
    pub asset_extras: Option<Value>,
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename, so a
/// reader never sees a half-written file and an interrupted write leaves the old file intact.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let io = |source| SceneError::Io { path: path.to_owned(), source };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(format!(".{}.tmp", std::process::id()));
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|source| SceneError::Io { path: tmp.clone(), source })?;
    std::fs::rename(&tmp, path).map_err(io)
}

#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Bin {
    fn align(&mut self) {
        while !self.data.len().is_multiple_of(4) {
            self.data.push(0);
        }
    }
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        self.align();
        let mut v = json!({"buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.data.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }
    fn floats<const N: usize>(&mut self, items: &[[f32; N]], with_bounds: bool) -> usize {
        let bytes: Vec<u8> =
            items.iter().flat_map(|a| a.iter().flat_map(|f| f.to_le_bytes())).collect();
        let view = self.view(&bytes, Some(34962));
        let ty = ["SCALAR", "VEC2", "VEC3", "VEC4"][N - 1];
        let mut acc =
            json!({"bufferView": view, "componentType": 5126, "count": items.len(), "type": ty});
        if with_bounds && !items.is_empty() {
            let mut lo = [f32::INFINITY; N];
            let mut hi = [f32::NEG_INFINITY; N];
            for a in items {
                for c in 0..N {
                    lo[c] = lo[c].min(a[c]);
                    hi[c] = hi[c].max(a[c]);
                }
            }
            acc["min"] = json!(lo.to_vec());
            acc["max"] = json!(hi.to_vec());
        }
        self.accessors.push(acc);
        self.accessors.len() - 1
    }
    fn indices(&mut self, idx: &[u32]) -> usize {
        let bytes: Vec<u8> = idx.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(34963));
        self.accessors.push(json!({"bufferView": view, "componentType": 5125, "count": idx.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }
}

fn wrap_code(w: Wrap) -> u32 {
    match w {
        Wrap::Repeat => 10497,
        Wrap::Clamp => 33071,
        Wrap::Mirror => 33648,
    }
}

fn material_json(m: &Material, used: &mut Vec<&'static str>) -> Value {
    let tex =
        |t: &Option<TextureRef>| t.map(|r| json!({"index": r.texture.0, "texCoord": r.tex_coord}));
    let mut pbr = json!({"baseColorFactor": m.base_color_factor.to_array(), "metallicFactor": 0.0, "roughnessFactor": 1.0});
    if let Some(t) = tex(&m.base_color_texture) {
        pbr["baseColorTexture"] = t;
    }
    let mut v = json!({"name": m.name, "pbrMetallicRoughness": pbr, "doubleSided": m.double_sided});
    if m.emissive_factor != Vec3::ZERO {
        // glTF limits emissiveFactor to [0, 1]; anything brighter goes into the strength.
        let peak = m.emissive_factor.max_element().max(1.0);
        v["emissiveFactor"] = json!((m.emissive_factor / peak).to_array());
        let strength = m.emissive_strength * peak;
        if strength != 1.0 {
            v["extensions"] =
                json!({"KHR_materials_emissive_strength": {"emissiveStrength": strength}});
            push_unique(used, "KHR_materials_emissive_strength");
        }
    }
    if let Some(t) = tex(&m.emissive_texture) {
        v["emissiveTexture"] = t;
    }
    if let Some(r) = m.normal_texture {
        v["normalTexture"] =
            json!({"index": r.texture.0, "texCoord": r.tex_coord, "scale": m.normal_scale});
    }
    match m.alpha_mode {
        AlphaMode::Opaque => {}
        AlphaMode::Mask => {
            v["alphaMode"] = json!("MASK");
            v["alphaCutoff"] = json!(m.alpha_cutoff);
        }
        AlphaMode::Blend => v["alphaMode"] = json!("BLEND"),
    }
    if m.transmission > 0.0 {
        let ext = v.as_object_mut().unwrap().entry("extensions").or_insert(json!({}));
        ext["KHR_materials_transmission"] = json!({"transmissionFactor": m.transmission});
        push_unique(used, "KHR_materials_transmission");
    }
    v
}

fn push_unique(v: &mut Vec<&'static str>, s: &'static str) {
    if !v.contains(&s) {
        v.push(s);
    }
}

/// Writes `scene` (and, if given, the bake's light-map data) to `path`: `.glb` gives one
/// binary file, anything else a `.gltf` with a `.bin` beside it. Files are written atomically.
pub fn write_gltf(scene: &Scene, baked: Option<&BakedOutput>, path: &Path) -> Result<()> {
    let werr = |message: String| SceneError::Write { path: path.to_owned(), message };
    let glb = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene").to_string();
    let mut bin = Bin::default();
    let mut used: Vec<&'static str> = Vec::new();

    // Images (embedded), samplers, textures: one of each per scene texture.
    let mut images = Vec::new();
    let mut samplers = Vec::new();
    let mut textures = Vec::new();
    for (i, t) in scene.textures.iter().enumerate() {
        let view = bin.view(&t.encoded, None);
        images.push(json!({"bufferView": view, "mimeType": t.mime_type, "name": t.name}));
        samplers.push(json!({"wrapS": wrap_code(t.wrap_s), "wrapT": wrap_code(t.wrap_t), "magFilter": 9729, "minFilter": 9987}));
        textures.push(json!({"source": i, "sampler": i}));
    }
    let mut materials: Vec<Value> =
        scene.materials.iter().map(|m| material_json(m, &mut used)).collect();

    // Light-map page textures, referenced by URI so engines load the PNG beside the file.
    let mut page_texture = Vec::new();
    let mut lit_material: HashMap<(usize, usize), usize> = HashMap::new();
    if let Some(b) = baked {
        for p in &b.pages {
            images.push(json!({"uri": p.png_uri, "mimeType": "image/png", "name": p.exr_uri}));
            samplers.push(
                json!({"wrapS": 33071, "wrapT": 33071, "magFilter": 9729, "minFilter": 9729}),
            );
            textures.push(json!({"source": images.len() - 1, "sampler": samplers.len() - 1}));
            page_texture.push(textures.len() - 1);
        }
    }

    let mut meshes: Vec<Value> = Vec::new();
    let mut shared_mesh: HashMap<MeshId, usize> = HashMap::new();
    let mut nodes: Vec<Value> = Vec::new();
    let count = |v: Option<&Vec<Option<InstanceLightmap>>>, i: usize| {
        v.and_then(|v| v.get(i).cloned().flatten())
    };
    for (ii, inst) in scene.instances.iter().enumerate() {
        let mesh = &scene.meshes[inst.mesh.0];
        let lm = count(baked.map(|b| &b.instances), ii);
        let vcol = baked.and_then(|b| b.vertex_colors.get(ii).cloned().flatten());
        if let Some(l) = &lm {
            if l.uv1.len() != l.vertex_xref.len()
                || l.vertex_xref.iter().any(|&v| v as usize >= mesh.positions.len())
                || l.indices.iter().any(|&i| i as usize >= l.uv1.len())
            {
                return Err(werr(format!("instance {ii}: inconsistent light-map vertex data")));
            }
            if l.page >= baked.map_or(0, |b| b.pages.len()) {
                return Err(werr(format!(
                    "instance {ii}: light-map page {} does not exist",
                    l.page
                )));
            }
        }
        let own = lm.is_some() || vcol.is_some();
        let mesh_index = if !own && shared_mesh.contains_key(&inst.mesh) {
            shared_mesh[&inst.mesh]
        } else {
            // Vertex order: the light map's split vertices, or the mesh's own.
            let xref: Vec<usize> = match &lm {
                Some(l) => l.vertex_xref.iter().map(|&v| v as usize).collect(),
                None => (0..mesh.positions.len()).collect(),
            };
            let gather =
                |v: &[Vec3]| -> Vec<[f32; 3]> { xref.iter().map(|&i| v[i].to_array()).collect() };
            let pos = gather(&mesh.positions);
            let mut attrs = serde_json::Map::new();
            attrs.insert("POSITION".into(), json!(bin.floats(&pos, true)));
            let nrm = gather(&mesh.normals);
            attrs.insert("NORMAL".into(), json!(bin.floats(&nrm, false)));
            if let Some(t) = &mesh.tangents {
                let t: Vec<[f32; 4]> = xref.iter().map(|&i| t[i].to_array()).collect();
                attrs.insert("TANGENT".into(), json!(bin.floats(&t, false)));
            }
            if let Some(uv) = &mesh.uv0 {
                let uv: Vec<[f32; 2]> = xref.iter().map(|&i| uv[i].to_array()).collect();
                attrs.insert("TEXCOORD_0".into(), json!(bin.floats(&uv, false)));
            }
            let uv1: Option<Vec<[f32; 2]>> = match &lm {
                Some(l) => Some(l.uv1.iter().map(|p| p.to_array()).collect()),
                None => mesh.uv1.as_ref().map(|u| u.iter().map(|p| p.to_array()).collect()),
            };
            if let Some(uv) = uv1 {
                attrs.insert("TEXCOORD_1".into(), json!(bin.floats(&uv, false)));
            }
            let colors: Option<Vec<[f32; 4]>> = match &vcol {
                Some(c) => Some(xref.iter().map(|&i| [c[i].x, c[i].y, c[i].z, 1.0]).collect()),
                None => {
                    mesh.colors.as_ref().map(|c| xref.iter().map(|&i| c[i].to_array()).collect())
                }
            };
            if let Some(c) = colors {
                attrs.insert("COLOR_0".into(), json!(bin.floats(&c, false)));
            }
            let idx = match &lm {
                // The light map's indices follow the instance's world winding; the node's
                // matrix mirrors again, so write them back in the mesh's local winding.
                Some(l) if inst.flipped => {
                    let mut v = l.indices.clone();
                    for t in v.chunks_exact_mut(3) {
                        t.swap(1, 2);
                    }
                    bin.indices(&v)
                }
                Some(l) => bin.indices(&l.indices),
                None => bin.indices(&mesh.indices),
            };
            let material = match &lm {
                Some(l) => *lit_material.entry((mesh.material.0, l.page)).or_insert_with(|| {
                    let b = baked.unwrap();
                    let mut m = materials[mesh.material.0].clone();
                    m["name"] = json!(format!("{}@lightmap{}", scene.materials[mesh.material.0].name, l.page));
                    let ext = m.as_object_mut().unwrap().entry("extensions").or_insert(json!({}));
                    ext["MOZ_lightmap"] = json!({"index": page_texture[l.page], "texCoord": 1, "intensity": b.pages[l.page].png_intensity});
                    if b.pages[l.page].png_rgbm {
                        ext["MOZ_lightmap"]["extras"] = json!({"lightbake_encoding": "rgbm"});
                    }
                    materials.push(m);
                    materials.len() - 1
                }),
                None => mesh.material.0,
            };
            let mut prim =
                json!({"attributes": attrs, "indices": idx, "material": material, "mode": 4});
            if let Some(l) = &lm {
                let b = baked.unwrap();
                push_unique(&mut used, "MOZ_lightmap");
                prim["extras"] =
                    json!({"lightbake": {"lightmap": b.pages[l.page].exr_uri, "page": l.page}});
                if let Some((mode, planes)) = &b.pages[l.page].directional {
                    prim["extras"]["lightbake"]["directional"] =
                        json!({"mode": mode, "planes": planes});
                }
            }
            meshes.push(json!({"name": mesh.name, "primitives": [prim]}));
            if !own {
                shared_mesh.insert(inst.mesh, meshes.len() - 1);
            }
            meshes.len() - 1
        };
        nodes.push(json!({"name": inst.name, "mesh": mesh_index, "matrix": inst.world_from_local.to_cols_array()}));
    }

    let mut lights = Vec::new();
    for l in &scene.lights {
        let mut lj = json!({"name": l.name, "color": l.color.to_array(), "intensity": l.intensity});
        match l.kind {
            LightKind::Point => lj["type"] = json!("point"),
            LightKind::Spot { inner_cone_angle, outer_cone_angle } => {
                lj["type"] = json!("spot");
                lj["spot"] =
                    json!({"innerConeAngle": inner_cone_angle, "outerConeAngle": outer_cone_angle});
            }
            LightKind::Directional { angular_diameter } => {
                lj["type"] = json!("directional");
                if angular_diameter > 0.0 {
                    lj["extras"] = json!({"angular_diameter": angular_diameter});
                }
            }
        }
        if let Some(r) = l.range {
            lj["range"] = json!(r);
        }
        lights.push(lj);
        let rot = Quat::from_rotation_arc(Vec3::NEG_Z, l.direction.normalize_or(Vec3::NEG_Z));
        nodes.push(json!({
            "name": l.name,
            "rotation": rot.normalize().to_array(),
            "translation": l.position.to_array(),
            "extensions": {"KHR_lights_punctual": {"light": lights.len() - 1}}
        }));
    }
    if !lights.is_empty() {
        push_unique(&mut used, "KHR_lights_punctual");
    }
    let mut cameras = Vec::new();
    for c in &scene.cameras {
        let mut p = json!({"yfov": c.yfov, "znear": c.znear});
        if let Some(a) = c.aspect_ratio {
            p["aspectRatio"] = json!(a);
        }
        if let Some(f) = c.zfar {
            p["zfar"] = json!(f);
        }
        cameras.push(json!({"name": c.name, "type": "perspective", "perspective": p}));
        nodes.push(json!({"name": c.name, "camera": cameras.len() - 1, "matrix": c.world_from_camera.to_cols_array()}));
    }

    bin.align();
    let mut root = json!({
        "asset": {"version": "2.0", "generator": concat!("lightbake ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
    });
    if let Some(sky) = scene.sky {
        root["scenes"][0]["extras"]["sky_radiance"] = json!(sky.to_array());
    }
    if let Some(map) = &scene.sky_map {
        root["scenes"][0]["extras"]["sky_map"] = json!(map);
    }
    if let Some(extra) = baked.and_then(|b| b.asset_extras.clone()) {
        root["asset"]["extras"] = extra;
    }
    let obj = root.as_object_mut().unwrap();
    if !meshes.is_empty() {
        obj.insert("meshes".into(), json!(meshes));
    }
    if !materials.is_empty() {
        obj.insert("materials".into(), json!(materials));
    }
    if !images.is_empty() {
        obj.insert("images".into(), json!(images));
        obj.insert("samplers".into(), json!(samplers));
        obj.insert("textures".into(), json!(textures));
    }
    if !cameras.is_empty() {
        obj.insert("cameras".into(), json!(cameras));
    }
    if !lights.is_empty() {
        obj.insert("extensions".into(), json!({"KHR_lights_punctual": {"lights": lights}}));
    }
    if !used.is_empty() {
        obj.insert("extensionsUsed".into(), json!(used));
    }
    if !bin.data.is_empty() {
        obj.insert("bufferViews".into(), json!(bin.views));
        obj.insert("accessors".into(), json!(bin.accessors));
        let mut buffer = json!({"byteLength": bin.data.len()});
        if !glb {
            buffer["uri"] = json!(format!("{stem}.bin"));
        }
        obj.insert("buffers".into(), json!([buffer]));
    }
    let text = serde_json::to_string_pretty(&root).map_err(|e| werr(e.to_string()))?;
    if glb {
        write_atomic(path, &glb_bytes(text.into_bytes(), bin.data))
    } else {
        if !bin.data.is_empty() {
            write_atomic(&path.with_file_name(format!("{stem}.bin")), &bin.data)?;
        }
        write_atomic(path, text.as_bytes())
    }
}

/// Packs JSON and binary chunks into a GLB container (glTF 2.0 section 4.4).
fn glb_bytes(mut json: Vec<u8>, mut bin: Vec<u8>) -> Vec<u8> {
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}

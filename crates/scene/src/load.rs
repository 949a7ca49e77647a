//! glTF 2.0 loading (`.gltf` with external or base64 buffers, and `.glb`) into the flat model.

use crate::accessor::{read_indices, read_vec};
use crate::error::{Result, SceneError};
use crate::model::*;
use base64::Engine as _;
use glam::{Mat4, Vec2, Vec3, Vec4};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Extensions whose presence in `extensionsRequired` we honour.
const SUPPORTED_REQUIRED: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_texture_transform",
    "MOZ_lightmap",
];

/// A loaded scene and the warnings about what the loader repaired or skipped.
#[derive(Debug)]
pub struct Loaded {
    /// The scene.
    pub scene: Scene,
    /// Everything repaired or skipped, with JSON paths.
    pub warnings: Vec<Warning>,
}

/// Loads a `.gltf` or `.glb` file.
///
/// Never panics on bad input: every problem is a [`SceneError`] naming the file and, where
/// there is one, the JSON path of the culprit.
pub fn load(path: &Path) -> Result<Loaded> {
    let bytes =
        std::fs::read(path).map_err(|source| SceneError::Io { path: path.to_owned(), source })?;
    let base = path.parent().map(Path::to_owned).unwrap_or_default();
    load_from_slice(&bytes, &base, path)
}

/// Loads a glTF or GLB held in memory; external URIs are resolved against `base_dir`, and
/// `name` is the file named in errors.
pub fn load_from_slice(bytes: &[u8], base_dir: &Path, name: &Path) -> Result<Loaded> {
    let mut cx =
        Loader { path: name.to_owned(), base_dir: base_dir.to_owned(), warnings: Vec::new() };
    let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| cx.gltf_err(e))?;
    // gltf-json 1.4's validator indexes `accessors` with a primitive's POSITION before checking
    // that the index exists, and panics on a file that names a missing accessor: check first.
    {
        let root = gltf.document.as_json();
        for (mi, m) in root.meshes.iter().enumerate() {
            for (pi, p) in m.primitives.iter().enumerate() {
                for (sem, acc) in &p.attributes {
                    if acc.value() >= root.accessors.len() {
                        let name = match sem {
                            gltf::json::validation::Checked::Valid(s) => s.to_string(),
                            gltf::json::validation::Checked::Invalid => "?".into(),
                        };
                        return Err(cx.invalid(
                            format!("meshes[{mi}].primitives[{pi}].attributes.{name}"),
                            format!(
                                "accessor {} does not exist (the file has {})",
                                acc.value(),
                                root.accessors.len()
                            ),
                        ));
                    }
                }
            }
        }
    }
    // Now the full validation (parsing again is cheap next to reading the buffers).
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| cx.gltf_err(e))?;
    for ext in gltf.extensions_required() {
        if !SUPPORTED_REQUIRED.contains(&ext) {
            return Err(
                cx.invalid("extensionsRequired", format!("unsupported required extension {ext}"))
            );
        }
    }
    let buffers = cx.load_buffers(&gltf)?;
    let textures = cx.load_textures(&gltf.document, &buffers)?;
    let mut scene = Scene { source: name.to_owned(), textures, ..Default::default() };
    scene.materials = gltf.document.materials().map(|m| cx.material(&m)).collect();
    let default_material = MaterialId(scene.materials.len());
    scene.materials.push(Material::default());

    // Walk the default scene (or the first, or every root node when the file has no scenes).
    let chosen = gltf.document.default_scene().or_else(|| gltf.document.scenes().next());
    if let Some(raw) = chosen.as_ref().and_then(|s| s.extras().as_ref()) {
        let v: serde_json::Value = serde_json::from_str(raw.get()).unwrap_or_default();
        if let Some(arr) = v.get("sky_radiance").and_then(|a| a.as_array()) {
            let c: Vec<f32> = arr.iter().filter_map(|x| x.as_f64()).map(|x| x as f32).collect();
            if c.len() == 3 && c.iter().all(|x| x.is_finite() && *x >= 0.0) {
                scene.sky = Some(Vec3::new(c[0], c[1], c[2]));
            } else {
                return Err(cx.invalid(
                    "scenes[0].extras.sky_radiance",
                    "must be three finite non-negative numbers".into(),
                ));
            }
        }
        if let Some(m) = v.get("sky_map") {
            match m.as_str() {
                Some(uri) if !uri.is_empty() => scene.sky_map = Some(uri.to_owned()),
                _ => {
                    return Err(cx.invalid(
                        "scenes[0].extras.sky_map",
                        "must be a non-empty URI string".into(),
                    ))
                }
            }
        }
    }
    let roots: Vec<gltf::Node> = match chosen {
        Some(s) => s.nodes().collect(),
        None => {
            let mut is_child = vec![false; gltf.document.nodes().len()];
            for n in gltf.document.nodes() {
                for c in n.children() {
                    is_child[c.index()] = true;
                }
            }
            gltf.document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    let mut mesh_ids: HashMap<(usize, usize), Option<MeshId>> = HashMap::new();
    let mut stack: Vec<(gltf::Node, Mat4, usize)> =
        roots.into_iter().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    let node_count = gltf.document.nodes().len();
    let mut visits = 0usize;
    while let Some((node, parent, depth)) = stack.pop() {
        // A node listed as the child of several parents is instanced once per path; a hostile
        // file can make that exponential, so bound the total.
        visits += 1;
        if visits > 4_000_000 {
            return Err(cx.invalid(
                "nodes",
                "the node hierarchy expands to more than 4 million node instances".into(),
            ));
        }
        if depth > node_count {
            return Err(
                cx.invalid(format!("nodes[{}]", node.index()), "node hierarchy has a cycle".into())
            );
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        if !local.is_finite() {
            return Err(cx.invalid(
                format!("nodes[{}].{}", node.index(), transform_field(&node)),
                "transform is not finite (NaN or Inf)".into(),
            ));
        }
        let world = parent * local;
        if !world.is_finite() {
            return Err(cx.invalid(
                format!("nodes[{}]", node.index()),
                "composed transform overflows".into(),
            ));
        }
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let key = (mesh.index(), prim.index());
                let id = match mesh_ids.get(&key) {
                    Some(id) => *id,
                    None => {
                        let id = cx.mesh(&mesh, &prim, &buffers, default_material)?.map(|m| {
                            scene.meshes.push(m);
                            MeshId(scene.meshes.len() - 1)
                        });
                        mesh_ids.insert(key, id);
                        id
                    }
                };
                if let Some(id) = id {
                    if let Some(inst) = cx.instance(&scene.meshes[id.0], id, &node, world) {
                        scene.instances.push(inst);
                    }
                }
            }
        }
        if let Some(light) = node.light() {
            scene.lights.push(cx.light(&light, &node, world)?);
        }
        if let Some(camera) = node.camera() {
            if let Some(cam) = cx.camera(&camera, &node, world) {
                scene.cameras.push(cam);
            }
        }
        for child in node.children() {
            stack.push((child, world, depth + 1));
        }
    }
    // Nodes were visited depth-first from a stack; sort so output order follows the file.
    scene.instances.sort_by_key(|i| (i.node, i.mesh));
    scene.lights.sort_by_key(|l| l.node);
    scene.cameras.sort_by_key(|c| c.node);
    for (i, m) in scene.materials.iter_mut().enumerate() {
        let c = m.base_color_factor;
        if c.truncate().max_element() > 1.0 {
            cx.warn(
                format!("materials[{i}].pbrMetallicRoughness.baseColorFactor"),
                "albedo above 1 does not conserve energy".into(),
            );
        }
    }
    Ok(Loaded { scene, warnings: cx.warnings })
}

fn transform_field(node: &gltf::Node) -> &'static str {
    match node.transform() {
        gltf::scene::Transform::Matrix { .. } => "matrix",
        gltf::scene::Transform::Decomposed { .. } => "translation/rotation/scale",
    }
}

struct Loader {
    path: PathBuf,
    base_dir: PathBuf,
    warnings: Vec<Warning>,
}

impl Loader {
    fn invalid(&self, json_path: impl Into<String>, message: String) -> SceneError {
        SceneError::Invalid { path: self.path.clone(), json_path: json_path.into(), message }
    }

    fn warn(&mut self, path: impl Into<String>, message: String) {
        self.warnings.push(Warning { path: path.into(), message });
    }

    fn gltf_err(&self, e: gltf::Error) -> SceneError {
        let message = match e {
            gltf::Error::Validation(errs) => errs
                .iter()
                .map(|(p, e)| format!("{}: {e}", p.as_str()))
                .collect::<Vec<_>>()
                .join("; "),
            other => other.to_string(),
        };
        SceneError::Gltf { path: self.path.clone(), message }
    }

    fn read_uri(&self, uri: &str, json_path: &str) -> Result<Vec<u8>> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, data) = rest
                .split_once(";base64,")
                .ok_or_else(|| self.invalid(json_path, "data URI is not base64".into()))?;
            return base64::engine::general_purpose::STANDARD
                .decode(data)
                .map_err(|e| self.invalid(json_path, format!("bad base64 data URI: {e}")));
        }
        let decoded = percent_decode(uri);
        let file = self.base_dir.join(&decoded);
        std::fs::read(&file)
            .map_err(|e| self.invalid(json_path, format!("cannot read {}: {e}", file.display())))
    }

    fn load_buffers(&self, gltf: &gltf::Gltf) -> Result<Vec<Vec<u8>>> {
        let mut out = Vec::new();
        for b in gltf.buffers() {
            let jp = format!("buffers[{}]", b.index());
            let mut data = match b.source() {
                gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                    self.invalid(&jp, "refers to the GLB binary chunk but there is none".into())
                })?,
                gltf::buffer::Source::Uri(uri) => self.read_uri(uri, &jp)?,
            };
            if data.len() < b.length() {
                return Err(self.invalid(
                    jp,
                    format!("buffer is {} bytes but byteLength says {}", data.len(), b.length()),
                ));
            }
            data.truncate(b.length());
            out.push(data);
        }
        Ok(out)
    }

    fn load_textures(&self, gltf: &gltf::Document, buffers: &[Vec<u8>]) -> Result<Vec<Texture>> {
        let doc = gltf;
        let mut decoded: HashMap<usize, (u32, u32, Vec<[u8; 4]>, Vec<u8>, String, String)> =
            HashMap::new();
        let mut out = Vec::new();
        for tex in doc.textures() {
            let img = tex.source();
            let jp = format!("images[{}]", img.index());
            // `Image::source` unwraps fields that validation does not guarantee; check first.
            let json = &gltf.as_json().images[img.index()];
            match (&json.buffer_view, &json.mime_type, &json.uri) {
                (Some(_), None, _) => {
                    return Err(self.invalid(&jp, "image in a buffer view needs a mimeType".into()))
                }
                (None, _, None) => {
                    return Err(self.invalid(&jp, "image has neither a uri nor a bufferView".into()))
                }
                _ => {}
            }
            if let std::collections::hash_map::Entry::Vacant(e) = decoded.entry(img.index()) {
                let (bytes, mime, name) = match img.source() {
                    gltf::image::Source::View { view, mime_type } => {
                        let bytes = crate::accessor::view_bytes(&view, buffers)
                            .map_err(|m| self.invalid(&jp, m))?;
                        (
                            bytes.to_vec(),
                            mime_type.to_string(),
                            img.name().unwrap_or("embedded").to_string(),
                        )
                    }
                    gltf::image::Source::Uri { uri, mime_type } => {
                        let bytes = self.read_uri(uri, &jp)?;
                        let mime = mime_type.map(str::to_string).unwrap_or_else(|| {
                            if uri.to_ascii_lowercase().ends_with(".jpg")
                                || uri.to_ascii_lowercase().ends_with(".jpeg")
                            {
                                "image/jpeg".into()
                            } else {
                                "image/png".into()
                            }
                        });
                        let name = if uri.starts_with("data:") {
                            "embedded".to_string()
                        } else {
                            uri.to_string()
                        };
                        (bytes, mime, name)
                    }
                };
                let im = image::load_from_memory(&bytes)
                    .map_err(|e| self.invalid(&jp, format!("cannot decode image: {e}")))?
                    .to_rgba8();
                let (w, h) = im.dimensions();
                if w == 0 || h == 0 {
                    return Err(self.invalid(&jp, "image has zero size".into()));
                }
                let px = im.pixels().map(|p| p.0).collect();
                e.insert((w, h, px, bytes, mime, name));
            }
            let (w, h, px, bytes, mime, name) = decoded[&img.index()].clone();
            let wrap = |m: gltf::texture::WrappingMode| match m {
                gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
                gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
                gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
            };
            out.push(Texture {
                name,
                width: w,
                height: h,
                rgba8: px,
                wrap_s: wrap(tex.sampler().wrap_s()),
                wrap_t: wrap(tex.sampler().wrap_t()),
                encoded: bytes,
                mime_type: mime,
            });
        }
        Ok(out)
    }

    fn material(&mut self, m: &gltf::Material) -> Material {
        let pbr = m.pbr_metallic_roughness();
        let tref = |info: Option<gltf::texture::Info>| {
            info.map(|i| TextureRef {
                texture: TextureId(i.texture().index()),
                tex_coord: i.tex_coord(),
            })
        };
        Material {
            name: m
                .name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("material{}", m.index().unwrap_or(0))),
            base_color_factor: Vec4::from_array(pbr.base_color_factor()),
            base_color_texture: tref(pbr.base_color_texture()),
            emissive_factor: Vec3::from_array(m.emissive_factor()),
            emissive_strength: m.emissive_strength().unwrap_or(1.0),
            emissive_texture: tref(m.emissive_texture()),
            normal_texture: m.normal_texture().map(|n| TextureRef {
                texture: TextureId(n.texture().index()),
                tex_coord: n.tex_coord(),
            }),
            normal_scale: m.normal_texture().map(|n| n.scale()).unwrap_or(1.0),
            alpha_mode: match m.alpha_mode() {
                gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                gltf::material::AlphaMode::Mask => AlphaMode::Mask,
                gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            },
            alpha_cutoff: m.alpha_cutoff().unwrap_or(0.5),
            double_sided: m.double_sided(),
            transmission: m.transmission().map(|t| t.transmission_factor()).unwrap_or(0.0),
        }
    }

    /// Reads one primitive; `Ok(None)` for primitives that are skipped with a warning.
    fn mesh(
        &mut self,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
        buffers: &[Vec<u8>],
        default_material: MaterialId,
    ) -> Result<Option<Mesh>> {
        let jp = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
        use gltf::mesh::Mode;
        let mode = prim.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            self.warn(&jp, format!("{mode:?} primitive skipped: only triangles are baked"));
            return Ok(None);
        }
        let attr = |sem: gltf::Semantic| prim.get(&sem);
        let Some(pos_acc) = attr(gltf::Semantic::Positions) else {
            self.warn(&jp, "primitive without POSITION skipped".into());
            return Ok(None);
        };
        let ctx = |what: &str, acc: &gltf::Accessor, m: String| {
            self.invalid(format!("{jp}.{what} (accessors[{}])", acc.index()), m)
        };
        let positions: Vec<Vec3> = read_vec::<3>(&pos_acc, buffers)
            .map_err(|m| ctx("attributes.POSITION", &pos_acc, m))?
            .into_iter()
            .map(Vec3::from_array)
            .collect();
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(ctx(
                "attributes.POSITION",
                &pos_acc,
                format!("vertex {i} is not finite (NaN or Inf)"),
            ));
        }
        let n = positions.len();
        let read_attr = |sem: gltf::Semantic, name: &str| -> Result<Option<Vec<Vec4>>> {
            let Some(acc) = attr(sem) else { return Ok(None) };
            let dims = acc.dimensions().multiplicity();
            let v: Vec<Vec4> = match dims {
                2 => read_vec::<2>(&acc, buffers)
                    .map(|v| v.into_iter().map(|a| Vec4::new(a[0], a[1], 0.0, 0.0)).collect()),
                3 => read_vec::<3>(&acc, buffers)
                    .map(|v| v.into_iter().map(|a| Vec4::new(a[0], a[1], a[2], 1.0)).collect()),
                4 => read_vec::<4>(&acc, buffers)
                    .map(|v| v.into_iter().map(Vec4::from_array).collect()),
                d => Err(format!("unexpected {d}-component attribute")),
            }
            .map_err(|m| {
                self.invalid(format!("{jp}.attributes.{name} (accessors[{}])", acc.index()), m)
            })?;
            if v.len() != n {
                return Err(self.invalid(
                    format!("{jp}.attributes.{name}"),
                    format!("has {} elements but POSITION has {n}", v.len()),
                ));
            }
            if v.iter().any(|x| !x.is_finite()) {
                return Err(
                    self.invalid(format!("{jp}.attributes.{name}"), "contains NaN or Inf".into())
                );
            }
            Ok(Some(v))
        };
        let normals_raw = read_attr(gltf::Semantic::Normals, "NORMAL")?;
        let tangents = read_attr(gltf::Semantic::Tangents, "TANGENT")?;
        let uv0 = read_attr(gltf::Semantic::TexCoords(0), "TEXCOORD_0")?;
        let uv1 = read_attr(gltf::Semantic::TexCoords(1), "TEXCOORD_1")?;
        let colors = read_attr(gltf::Semantic::Colors(0), "COLOR_0")?;

        let raw_indices: Vec<u32> = match prim.indices() {
            Some(acc) => {
                let idx = read_indices(&acc, buffers).map_err(|m| {
                    self.invalid(format!("{jp}.indices (accessors[{}])", acc.index()), m)
                })?;
                if let Some(bad) = idx.iter().find(|&&i| i as usize >= n) {
                    return Err(self.invalid(
                        format!("{jp}.indices (accessors[{}])", acc.index()),
                        format!("index {bad} is out of range for {n} vertices"),
                    ));
                }
                idx
            }
            None => (0..n as u32).collect(),
        };
        let indices = match mode {
            Mode::TriangleStrip => (2..raw_indices.len())
                .flat_map(|i| {
                    let (a, b, c) = (raw_indices[i - 2], raw_indices[i - 1], raw_indices[i]);
                    if i % 2 == 0 {
                        [a, b, c]
                    } else {
                        [b, a, c]
                    }
                })
                .collect(),
            Mode::TriangleFan => (2..raw_indices.len())
                .flat_map(|i| [raw_indices[0], raw_indices[i - 1], raw_indices[i]])
                .collect(),
            _ => {
                if !raw_indices.len().is_multiple_of(3) {
                    self.warn(
                        &jp,
                        format!(
                            "{} indices is not a multiple of 3; the rest is dropped",
                            raw_indices.len()
                        ),
                    );
                }
                let k = raw_indices.len() / 3 * 3;
                raw_indices[..k].to_vec()
            }
        };

        let face_normals = crate::area_weighted_normals(&positions, &indices);
        let normals: Vec<Vec3> = match normals_raw {
            Some(v) => {
                let mut fixed = 0;
                let out = v
                    .iter()
                    .zip(&face_normals)
                    .map(|(n, f)| {
                        let n = n.truncate();
                        if n.length_squared() > 1e-12 {
                            n.normalize()
                        } else {
                            fixed += 1;
                            *f
                        }
                    })
                    .collect();
                if fixed > 0 {
                    self.warn(
                        format!("{jp}.attributes.NORMAL"),
                        format!("{fixed} zero-length normals recomputed from faces"),
                    );
                }
                out
            }
            None => face_normals,
        };
        let material = match prim.material().index() {
            Some(i) => MaterialId(i),
            None => default_material,
        };
        Ok(Some(Mesh {
            name: format!(
                "{}#{}",
                mesh.name().unwrap_or(&format!("mesh{}", mesh.index())),
                prim.index()
            ),
            gltf_mesh: mesh.index(),
            gltf_primitive: prim.index(),
            positions,
            normals,
            tangents: tangents.map(|t| {
                t.into_iter()
                    .map(|t| {
                        let xyz = t.truncate().normalize_or_zero();
                        Vec4::new(xyz.x, xyz.y, xyz.z, if t.w < 0.0 { -1.0 } else { 1.0 })
                    })
                    .collect()
            }),
            uv0: uv0.map(|v| v.into_iter().map(|a| Vec2::new(a.x, a.y)).collect()),
            uv1: uv1.map(|v| v.into_iter().map(|a| Vec2::new(a.x, a.y)).collect()),
            colors,
            indices,
            material,
            lightmap: prim.extras().as_ref().and_then(|raw| {
                let v: serde_json::Value = serde_json::from_str(raw.get()).ok()?;
                v.get("lightbake")?.get("lightmap")?.as_str().map(str::to_string)
            }),
            lightmap_directional: prim.extras().as_ref().and_then(|raw| {
                let v: serde_json::Value = serde_json::from_str(raw.get()).ok()?;
                let d = v.get("lightbake")?.get("directional")?;
                let planes = d
                    .get("planes")?
                    .as_array()?
                    .iter()
                    .filter_map(|p| p.as_str().map(str::to_string))
                    .collect();
                Some((d.get("mode")?.as_str()?.to_string(), planes))
            }),
        }))
    }

    fn instance(
        &mut self,
        mesh: &Mesh,
        id: MeshId,
        node: &gltf::Node,
        world_from_local: Mat4,
    ) -> Option<Instance> {
        let name =
            node.name().map(str::to_string).unwrap_or_else(|| format!("node{}", node.index()));
        match Instance::new(mesh, id, node.index(), name, world_from_local) {
            Ok(i) => Some(i),
            Err(why) => {
                self.warn(format!("nodes[{}]", node.index()), format!("{why}: instance skipped"));
                None
            }
        }
    }

    fn light(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        node: &gltf::Node,
        world: Mat4,
    ) -> Result<Light> {
        use gltf::khr_lights_punctual::Kind;
        let jp = format!("extensions.KHR_lights_punctual.lights[{}]", light.index());
        let extra_f32 = |key: &str| -> Option<f32> {
            let raw = light.extras().as_ref()?;
            let v: serde_json::Value = serde_json::from_str(raw.get()).ok()?;
            v.get(key)?.as_f64().map(|x| x as f32)
        };
        let kind = match light.kind() {
            Kind::Point => LightKind::Point,
            Kind::Spot { inner_cone_angle, outer_cone_angle } => {
                LightKind::Spot { inner_cone_angle, outer_cone_angle }
            }
            Kind::Directional => LightKind::Directional {
                angular_diameter: extra_f32("angular_diameter").unwrap_or(0.0).max(0.0),
            },
        };
        let intensity = light.intensity();
        let color = Vec3::from_array(light.color());
        if !intensity.is_finite() || !color.is_finite() || intensity < 0.0 {
            return Err(self.invalid(
                jp,
                format!(
                    "intensity {intensity} / colour {color} is not a finite non-negative value"
                ),
            ));
        }
        let direction = world.transform_vector3(Vec3::NEG_Z).normalize_or(Vec3::NEG_Y);
        Ok(Light {
            name: light
                .name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("light{}", light.index())),
            kind,
            color,
            intensity,
            range: light.range(),
            position: world.transform_point3(Vec3::ZERO),
            direction,
            node: node.index(),
        })
    }

    fn camera(&mut self, camera: &gltf::Camera, node: &gltf::Node, world: Mat4) -> Option<Camera> {
        match camera.projection() {
            gltf::camera::Projection::Perspective(p) => {
                // Cameras ignore scale: rebuild a rigid frame from the transform.
                let (_, rot, t) = world.to_scale_rotation_translation();
                Some(Camera {
                    name: camera
                        .name()
                        .map(str::to_string)
                        .unwrap_or_else(|| format!("camera{}", camera.index())),
                    yfov: p.yfov(),
                    aspect_ratio: p.aspect_ratio(),
                    znear: p.znear(),
                    zfar: p.zfar(),
                    world_from_camera: Mat4::from_rotation_translation(rot.normalize(), t),
                    node: node.index(),
                })
            }
            gltf::camera::Projection::Orthographic(_) => {
                self.warn(
                    format!("cameras[{}]", camera.index()),
                    "orthographic camera skipped".into(),
                );
                None
            }
        }
    }
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let hex = |c: u8| (c as char).to_digit(16).map(|d| d as u8);
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            if let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2])) {
                out.push(h * 16 + l);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

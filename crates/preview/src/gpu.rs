//! A [`PreviewScene`] uploaded to a device: one vertex and one index buffer for the whole
//! scene, textures (sRGB, and a linear view for normal maps), light-map pages (32-bit float,
//! filtered in the shader), their masks and directional planes, and
//! one bind group per draw item.

use crate::renderer::Renderer;
use crate::scene::PreviewScene;
use glam::Vec3;
use lightbake_scene::{AlphaMode, Wrap};
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct DrawUniform {
    base_color: [f32; 4],
    emission: [f32; 4],
    alpha_mode: u32,
    double_sided: u32,
    lightmap: u32,
    has_mask: u32,
    alpha_cutoff: f32,
    transmission: f32,
    /// 0 none, 1 SH, 2 dominant direction ([`lightbake_solver::lightmap::directional`]).
    directional: u32,
    has_normal_map: u32,
    normal_scale: f32,
    pad: [f32; 3],
}

/// A scene's GPU resources, made for one [`Renderer`]'s bind-group layout.
pub struct GpuScene {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) items: Vec<crate::DrawItem>,
    pub(crate) binds: Vec<wgpu::BindGroup>,
    /// Blended triangles: (item, its three indices, world centroid).
    blended: Vec<(usize, [u32; 3], Vec3)>,
}

fn address(w: Wrap) -> wgpu::AddressMode {
    match w {
        Wrap::Repeat => wgpu::AddressMode::Repeat,
        Wrap::Clamp => wgpu::AddressMode::ClampToEdge,
        Wrap::Mirror => wgpu::AddressMode::MirrorRepeat,
    }
}

#[allow(clippy::too_many_arguments)]
fn texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
    format: wgpu::TextureFormat,
    width: u32,
    height: u32,
    bytes_per_texel: u32,
    data: &[u8],
) -> wgpu::TextureView {
    let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
    let t = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &t,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        data,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(width * bytes_per_texel),
            rows_per_image: Some(height),
        },
        size,
    );
    t.create_view(&Default::default())
}

impl GpuScene {
    /// Uploads `scene` for drawing with `renderer`.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &PreviewScene,
        renderer: &Renderer,
    ) -> GpuScene {
        // wgpu rejects empty buffers in draws; one degenerate vertex and index keep them valid.
        let verts = if scene.vertices.is_empty() {
            vec![crate::Vertex::default()]
        } else {
            scene.vertices.clone()
        };
        let idx = if scene.indices.is_empty() { vec![0u32; 3] } else { scene.indices.clone() };
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&verts),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&idx),
            usage: wgpu::BufferUsages::INDEX,
        });

        let white = texture(
            device,
            queue,
            "white",
            wgpu::TextureFormat::Rgba8UnormSrgb,
            1,
            1,
            4,
            &[255; 4],
        );
        let black = texture(
            device,
            queue,
            "no light map",
            wgpu::TextureFormat::Rgba32Float,
            1,
            1,
            16,
            bytemuck::cast_slice(&[0f32; 4]),
        );
        let all_valid =
            texture(device, queue, "no mask", wgpu::TextureFormat::R8Unorm, 1, 1, 1, &[255]);
        let linear_sampler = |u: Wrap, v: Wrap| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("material"),
                address_mode_u: address(u),
                address_mode_v: address(v),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            })
        };
        let default_sampler = linear_sampler(Wrap::Repeat, Wrap::Repeat);
        // Base colour and emissive textures are sRGB-encoded: the sRGB format decodes them
        // before filtering, as the CPU renderer does.
        let textures: Vec<(wgpu::TextureView, wgpu::Sampler)> = scene
            .scene
            .textures
            .iter()
            .map(|t| {
                (
                    texture(
                        device,
                        queue,
                        &t.name,
                        wgpu::TextureFormat::Rgba8UnormSrgb,
                        t.width,
                        t.height,
                        4,
                        bytemuck::cast_slice(&t.rgba8),
                    ),
                    linear_sampler(t.wrap_s, t.wrap_t),
                )
            })
            .collect();
        // Normal maps are linear data: a UNORM view of the same texels.
        let normal_textures: Vec<wgpu::TextureView> = scene
            .scene
            .textures
            .iter()
            .map(|t| {
                texture(
                    device,
                    queue,
                    &format!("{} (linear)", t.name),
                    wgpu::TextureFormat::Rgba8Unorm,
                    t.width,
                    t.height,
                    4,
                    bytemuck::cast_slice(&t.rgba8),
                )
            })
            .collect();
        let float_texture = |label: &str, w: u32, h: u32, v: &[Vec3]| {
            let rgba: Vec<f32> = v.iter().flat_map(|v| [v.x, v.y, v.z, 1.0]).collect();
            texture(
                device,
                queue,
                label,
                wgpu::TextureFormat::Rgba32Float,
                w,
                h,
                16,
                bytemuck::cast_slice(&rgba),
            )
        };
        // Per page, its directional planes (as stored: SH a, b_x, b_y, b_z; dominant s d).
        let planes: Vec<Vec<wgpu::TextureView>> = scene
            .pages
            .iter()
            .enumerate()
            .map(|(i, p)| {
                p.directional.as_ref().map_or(Vec::new(), |(_, pl)| {
                    pl.iter()
                        .enumerate()
                        .map(|(k, v)| {
                            float_texture(&format!("page {i} plane {k}"), p.width, p.height, v)
                        })
                        .collect()
                })
            })
            .collect();
        let pages: Vec<(wgpu::TextureView, Option<wgpu::TextureView>)> = scene
            .pages
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let rgba: Vec<f32> = p.values.iter().flat_map(|v| [v.x, v.y, v.z, 1.0]).collect();
                let values = texture(
                    device,
                    queue,
                    &format!("light map {i}"),
                    wgpu::TextureFormat::Rgba32Float,
                    p.width,
                    p.height,
                    16,
                    bytemuck::cast_slice(&rgba),
                );
                let mask = p.mask.as_ref().map(|m| {
                    texture(
                        device,
                        queue,
                        &format!("mask {i}"),
                        wgpu::TextureFormat::R8Unorm,
                        p.width,
                        p.height,
                        1,
                        m,
                    )
                });
                (values, mask)
            })
            .collect();

        let mut binds = Vec::new();
        let mut blended = Vec::new();
        for (k, item) in scene.items.iter().enumerate() {
            let m = scene.scene.materials.get(item.material).cloned().unwrap_or_default();
            let base = m.base_color_texture.and_then(|r| textures.get(r.texture.0));
            let emissive = m.emissive_texture.and_then(|r| textures.get(r.texture.0));
            let page = item.page.and_then(|p| pages.get(p));
            let page_planes =
                item.page.and_then(|p| planes.get(p)).map_or(&[][..], |v| v.as_slice());
            let mode = item
                .page
                .and_then(|p| scene.pages.get(p))
                .and_then(|p| p.directional.as_ref())
                .map(|d| d.0);
            let normal_map = m.normal_texture.and_then(|r| {
                normal_textures.get(r.texture.0).map(|v| (v, &textures[r.texture.0].1))
            });
            let u = DrawUniform {
                base_color: m.base_color_factor.to_array(),
                emission: m.emission().extend(0.0).to_array(),
                alpha_mode: match m.alpha_mode {
                    AlphaMode::Opaque => 0,
                    AlphaMode::Mask => 1,
                    AlphaMode::Blend => 2,
                },
                double_sided: m.double_sided as u32,
                lightmap: if page.is_some() {
                    1
                } else if item.vertex_lightmap {
                    2
                } else {
                    0
                },
                has_mask: page.is_some_and(|p| p.1.is_some()) as u32,
                alpha_cutoff: m.alpha_cutoff,
                transmission: m.transmission,
                directional: match mode {
                    Some(lightbake_solver::lightmap::directional::Directional::Sh) => 1,
                    Some(lightbake_solver::lightmap::directional::Directional::Dominant) => 2,
                    _ => 0,
                },
                has_normal_map: normal_map.is_some() as u32,
                normal_scale: m.normal_scale,
                pad: [0.0; 3],
            };
            let ub = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("draw"),
                contents: bytemuck::bytes_of(&u),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let (bt, bs) = base.map_or((&white, &default_sampler), |(v, s)| (v, s));
            let (et, es) = emissive.map_or((&white, &default_sampler), |(v, s)| (v, s));
            let lm = page.map_or(&black, |p| &p.0);
            let mask = page.and_then(|p| p.1.as_ref()).unwrap_or(&all_valid);
            let plane = |k: usize| page_planes.get(k).unwrap_or(&black);
            let (nt, ns) = normal_map.unwrap_or((&white, &default_sampler));
            binds.push(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("draw"),
                layout: &renderer.draw_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: ub.as_entire_binding() },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(bt),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(bs),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(et),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::Sampler(es),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: wgpu::BindingResource::TextureView(lm),
                    },
                    wgpu::BindGroupEntry {
                        binding: 6,
                        resource: wgpu::BindingResource::TextureView(mask),
                    },
                    wgpu::BindGroupEntry {
                        binding: 7,
                        resource: wgpu::BindingResource::TextureView(plane(0)),
                    },
                    wgpu::BindGroupEntry {
                        binding: 8,
                        resource: wgpu::BindingResource::TextureView(plane(1)),
                    },
                    wgpu::BindGroupEntry {
                        binding: 9,
                        resource: wgpu::BindingResource::TextureView(plane(2)),
                    },
                    wgpu::BindGroupEntry {
                        binding: 10,
                        resource: wgpu::BindingResource::TextureView(plane(3)),
                    },
                    wgpu::BindGroupEntry {
                        binding: 11,
                        resource: wgpu::BindingResource::TextureView(nt),
                    },
                    wgpu::BindGroupEntry {
                        binding: 12,
                        resource: wgpu::BindingResource::Sampler(ns),
                    },
                ],
            }));
            if item.blended {
                let range =
                    item.first_index as usize..(item.first_index + item.index_count) as usize;
                for t in scene.indices[range].chunks_exact(3) {
                    let c = t
                        .iter()
                        .map(|&i| Vec3::from(scene.vertices[i as usize].position))
                        .sum::<Vec3>()
                        / 3.0;
                    blended.push((k, [t[0], t[1], t[2]], c));
                }
            }
        }
        GpuScene { vertices, indices, items: scene.items.clone(), binds, blended }
    }

    /// Blended triangles ordered farthest first from `eye` (ties by draw order, so the order
    /// is deterministic), as an index list and runs `(item, first index, index count)` of
    /// consecutive triangles that share an item.
    pub fn sorted_blended(&self, eye: Vec3) -> (Vec<u32>, Vec<(usize, u32, u32)>) {
        let mut order: Vec<(f32, usize)> = self
            .blended
            .iter()
            .enumerate()
            .map(|(i, (_, _, c))| (c.distance_squared(eye), i))
            .collect();
        order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut indices = Vec::with_capacity(order.len() * 3);
        let mut runs: Vec<(usize, u32, u32)> = Vec::new();
        for (_, i) in order {
            let (item, tri, _) = self.blended[i];
            let start = indices.len() as u32;
            indices.extend_from_slice(&tri);
            match runs.last_mut() {
                Some(r) if r.0 == item => r.2 += 3,
                _ => runs.push((item, start, 3)),
            }
        }
        (indices, runs)
    }
}

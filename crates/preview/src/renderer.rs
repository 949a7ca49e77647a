//! The renderer: an HDR surface pass (opaque and alpha-tested draws, then blended triangles
//! sorted back to front) and a tone-map pass into the caller's target view.

use crate::gpu::GpuScene;
use glam::{Mat4, Vec3};

/// Format of the intermediate radiance target: linear HDR, blendable on every adapter
/// (half floats: a relative precision of 2^-11, well under the preview's tolerances).
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// What the surface pass shows, for a user debugging a bake.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ViewMode {
    /// Base colour x light map + emission: what an engine shows.
    #[default]
    Composite,
    /// The light map alone (irradiance / pi), on lit sides.
    Lightmap,
    /// Base colour (factor x texture) alone, linear.
    BaseColor,
    /// The composite with the light-map texel grid and chart borders (covered texels next to
    /// uncovered ones) drawn over it.
    TexelGrid,
    /// The composite with invalid texels (covered, value dilated) in magenta and uncovered
    /// texels that filtering reads in cyan.
    InvalidTexels,
    /// The directional light map's dominant direction as colour (`0.5 + 0.5 d`, world axes;
    /// for SH the direction of `b`, luminance-weighted), grey where the page has none.
    Direction,
}

impl ViewMode {
    /// Every mode, in the order the window's number keys select them.
    pub const ALL: [ViewMode; 6] = [
        ViewMode::Composite,
        ViewMode::Lightmap,
        ViewMode::BaseColor,
        ViewMode::TexelGrid,
        ViewMode::InvalidTexels,
        ViewMode::Direction,
    ];

    /// Parses the command-line name (`composite`, `lightmap`, `basecolor`, `grid`, `invalid`,
    /// `direction`).
    pub fn parse(s: &str) -> Option<ViewMode> {
        Some(match s.to_ascii_lowercase().as_str() {
            "composite" => ViewMode::Composite,
            "lightmap" | "light-map" => ViewMode::Lightmap,
            "basecolor" | "base-color" | "base" | "albedo" => ViewMode::BaseColor,
            "grid" | "texels" | "charts" => ViewMode::TexelGrid,
            "invalid" => ViewMode::InvalidTexels,
            "direction" | "dominant" => ViewMode::Direction,
            _ => return None,
        })
    }

    fn index(self) -> u32 {
        ViewMode::ALL.iter().position(|m| *m == self).unwrap_or(0) as u32
    }
}

/// One frame's view: camera, mode and tone map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewParams {
    /// Camera frame (looking down -Z, +Y up) to world, rigid.
    pub world_from_camera: Mat4,
    /// Vertical field of view, radians.
    pub yfov: f32,
    /// Near plane, metres (> 0).
    pub znear: f32,
    /// Far plane, metres; `None` for an infinite far plane.
    pub zfar: Option<f32>,
    /// What to show.
    pub mode: ViewMode,
    /// Linear multiplier before the tone curve (2^EV; 1 shows values below 1 exactly).
    pub exposure: f32,
    /// Reinhard `x / (1 + x)` before the clip, instead of a plain clip.
    pub reinhard: bool,
    /// Copy linear radiance to the target unchanged (no exposure, curve or clip): for reading
    /// the radiance back into an `Rgba32Float` target.
    pub linear_output: bool,
    /// Radiance where nothing is drawn (the scene's constant sky), linear RGB.
    pub background: Vec3,
}

impl ViewParams {
    /// The view through a glTF camera with default exposure (1) and the clipping tone map, as
    /// `lightbake render` writes PNGs.
    pub fn from_camera(cam: &lightbake_scene::Camera, background: Vec3) -> ViewParams {
        ViewParams {
            world_from_camera: cam.world_from_camera,
            yfov: cam.yfov,
            znear: cam.znear.max(1e-6),
            zfar: cam.zfar,
            mode: ViewMode::Composite,
            exposure: 1.0,
            reinhard: false,
            linear_output: false,
            background,
        }
    }

    /// Clip-space from world for an image of aspect `width / height` (wgpu depth 0..1).
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let proj = match self.zfar {
            Some(f) if f > self.znear => {
                glam::camera::rh::proj::directx::perspective(self.yfov, aspect, self.znear, f)
            }
            _ => {
                glam::camera::rh::proj::directx::perspective_infinite(self.yfov, aspect, self.znear)
            }
        };
        proj * self.world_from_camera.inverse()
    }

    /// Camera position, world metres.
    pub fn eye(&self) -> Vec3 {
        self.world_from_camera.transform_point3(Vec3::ZERO)
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    clip_from_world: [[f32; 4]; 4],
    mode: u32,
    pad: [u32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ToneUniform {
    exposure: f32,
    reinhard: u32,
    encode_srgb: u32,
    passthrough: u32,
}

struct Targets {
    size: (u32, u32),
    hdr_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    tone_bind: wgpu::BindGroup,
}

/// Draws a [`GpuScene`] into a target view of the format given at creation. Holds pipelines,
/// the HDR and depth targets (resized on demand) and the per-frame sorted index list of
/// blended triangles; never a window or a surface.
pub struct Renderer {
    target_format: wgpu::TextureFormat,
    pub(crate) draw_layout: wgpu::BindGroupLayout,
    frame_buffer: wgpu::Buffer,
    frame_bind: wgpu::BindGroup,
    tone_layout: wgpu::BindGroupLayout,
    tone_buffer: wgpu::Buffer,
    opaque: wgpu::RenderPipeline,
    blended: wgpu::RenderPipeline,
    tone: wgpu::RenderPipeline,
    targets: Option<Targets>,
    blend_indices: Option<(wgpu::Buffer, u64)>,
}

fn uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn texture_entry(binding: u32, filterable: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
        count: None,
    }
}

impl Renderer {
    /// Creates the pipelines for drawing into views of `target_format`. An sRGB format gets
    /// the hardware's sRGB encoding; a UNORM one gets it in the shader; a float one receives
    /// tone-mapped linear values (or, with [`ViewParams::linear_output`], raw radiance).
    pub fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Renderer {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("lightbake preview"),
            source: wgpu::ShaderSource::Wgsl(include_str!("preview.wgsl").into()),
        });
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[uniform_entry(0, wgpu::ShaderStages::VERTEX_FRAGMENT)],
        });
        let draw_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("draw"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::FRAGMENT),
                texture_entry(1, true),
                sampler_entry(2),
                texture_entry(3, true),
                sampler_entry(4),
                texture_entry(5, false),
                texture_entry(6, false),
                // Directional planes (filtered in the shader, like the page) and the normal map.
                texture_entry(7, false),
                texture_entry(8, false),
                texture_entry(9, false),
                texture_entry(10, false),
                texture_entry(11, true),
                sampler_entry(12),
            ],
        });
        let tone_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tone"),
            entries: &[uniform_entry(0, wgpu::ShaderStages::FRAGMENT), texture_entry(1, false)],
        });
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        let tone_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("tone"),
            size: std::mem::size_of::<ToneUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let surface_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("surface"),
            bind_group_layouts: &[Some(&frame_layout), Some(&draw_layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2, 2 => Float32x2, 3 => Float32x4, 4 => Float32x3, 5 => Float32x4];
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<crate::Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &attributes,
        };
        let surface = |label: &str, blend: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&surface_layout),
                vertex: wgpu::VertexState {
                    module: &shader,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(vertex_layout.clone())],
                },
                // No culling: single-sided back faces are drawn (black) and occlude, as in the
                // CPU renderer and in Mitsuba.
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    // Blended surfaces test depth against the opaque ones but do not write it,
                    // so that every blended layer behind the nearest is still composited.
                    depth_write_enabled: Some(!blend),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: HDR_FORMAT,
                        blend: blend.then_some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let opaque = surface("opaque", false);
        let blended = surface("blended", true);
        let tone_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tone"),
            bind_group_layouts: &[Some(&tone_layout)],
            immediate_size: 0,
        });
        let tone = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("tone"),
            layout: Some(&tone_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_fullscreen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_tone"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        Renderer {
            target_format,
            draw_layout,
            frame_buffer,
            frame_bind,
            tone_layout,
            tone_buffer,
            opaque,
            blended,
            tone,
            targets: None,
            blend_indices: None,
        }
    }

    /// The target format this renderer draws into.
    pub fn target_format(&self) -> wgpu::TextureFormat {
        self.target_format
    }

    fn ensure_targets(&mut self, device: &wgpu::Device, size: (u32, u32)) {
        if self.targets.as_ref().is_some_and(|t| t.size == size) {
            return;
        }
        let extent = wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 };
        let make = |label: &str, format: wgpu::TextureFormat, usage: wgpu::TextureUsages| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let hdr_view = make(
            "hdr",
            HDR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth_view = make("depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let tone_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tone"),
            layout: &self.tone_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: self.tone_buffer.as_entire_binding() },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&hdr_view),
                },
            ],
        });
        self.targets = Some(Targets { size, hdr_view, depth_view, tone_bind });
    }

    /// Draws `scene` as seen by `view` into `target` (a view of a `width x height` texture of
    /// this renderer's format) and submits the work to `queue`.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        scene: &GpuScene,
        view: &ViewParams,
        target: &wgpu::TextureView,
        width: u32,
        height: u32,
    ) {
        let (width, height) = (width.max(1), height.max(1));
        self.ensure_targets(device, (width, height));
        let frame = FrameUniform {
            clip_from_world: view.clip_from_world(width as f32 / height as f32).to_cols_array_2d(),
            mode: view.mode.index(),
            pad: [0; 3],
        };
        queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&frame));
        let encode_srgb = matches!(
            self.target_format,
            wgpu::TextureFormat::Rgba8Unorm | wgpu::TextureFormat::Bgra8Unorm
        );
        let tone = ToneUniform {
            exposure: view.exposure,
            reinhard: view.reinhard as u32,
            encode_srgb: encode_srgb as u32,
            passthrough: view.linear_output as u32,
        };
        queue.write_buffer(&self.tone_buffer, 0, bytemuck::bytes_of(&tone));

        // The painter's algorithm over blended triangles: farthest centroid first. Sorting
        // triangles rather than objects keeps intersecting and interleaved layers right.
        let (order, runs) = scene.sorted_blended(view.eye());
        if !order.is_empty() {
            let bytes: &[u8] = bytemuck::cast_slice(&order);
            let need = bytes.len() as u64;
            if self.blend_indices.as_ref().is_none_or(|(_, cap)| *cap < need) {
                let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("blended indices"),
                    size: need.next_power_of_two(),
                    usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                self.blend_indices = Some((buffer, need.next_power_of_two()));
            }
            if let Some((b, _)) = &self.blend_indices {
                queue.write_buffer(b, 0, bytes);
            }
        }

        let Some(targets) = self.targets.as_ref() else { return };
        let mut encoder = device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("preview") });
        {
            let bg = view.background;
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("surfaces"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &targets.hdr_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: bg.x as f64,
                            g: bg.y as f64,
                            b: bg.z as f64,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.frame_bind, &[]);
            pass.set_vertex_buffer(0, scene.vertices.slice(..));
            pass.set_pipeline(&self.opaque);
            pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
            for (item, bind) in scene.items.iter().zip(&scene.binds) {
                if !item.blended {
                    pass.set_bind_group(1, bind, &[]);
                    pass.draw_indexed(
                        item.first_index..item.first_index + item.index_count,
                        0,
                        0..1,
                    );
                }
            }
            if let (Some((buffer, _)), false) = (&self.blend_indices, order.is_empty()) {
                pass.set_pipeline(&self.blended);
                pass.set_index_buffer(buffer.slice(..), wgpu::IndexFormat::Uint32);
                for (item, start, count) in runs {
                    pass.set_bind_group(1, &scene.binds[item], &[]);
                    pass.draw_indexed(start..start + count, 0, 0..1);
                }
            }
        }
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("tone map"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.tone);
            pass.set_bind_group(0, &targets.tone_bind, &[]);
            pass.draw(0..3, 0..1);
        }
        queue.submit(Some(encoder.finish()));
    }
}

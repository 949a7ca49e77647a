//! Rendering without a window: a device on whatever adapter wgpu finds (Mesa's lavapipe on a
//! machine without a GPU), an offscreen `Rgba32Float` target, and a readback of linear radiance.

use crate::{GpuScene, PreviewError, PreviewScene, Renderer, ViewParams};
use glam::Vec3;

/// A device and queue opened for offscreen work.
pub struct Gpu {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter is (name, backend, device type), for logs and reports.
    pub info: wgpu::AdapterInfo,
}

impl Gpu {
    /// Opens the first adapter wgpu finds on Vulkan, else on GL (`WGPU_BACKEND` and
    /// `WGPU_ADAPTER_NAME` select another), without a surface.
    pub fn new() -> Result<Gpu, PreviewError> {
        let mut last = String::new();
        // Vulkan first: probing GL's EGL platforms prints noise on headless machines.
        for backends in [wgpu::Backends::VULKAN, wgpu::Backends::GL] {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
            desc.backends = backends;
            let instance = wgpu::Instance::new(desc.with_env());
            match pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter: false,
                compatible_surface: None,
                apply_limit_buckets: false,
            })) {
                Ok(adapter) => return Gpu::from_adapter(&adapter),
                Err(e) => last = e.to_string(),
            }
        }
        Err(PreviewError::NoAdapter(last))
    }

    /// Opens a device on `adapter` with the downlevel defaults raised to its texture limit.
    pub fn from_adapter(adapter: &wgpu::Adapter) -> Result<Gpu, PreviewError> {
        let info = adapter.get_info();
        let limits = wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits());
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("lightbake preview"),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| PreviewError::Device(e.to_string()))?;
        Ok(Gpu { device, queue, info })
    }

    /// Largest 2D texture side this device takes, pixels.
    pub fn max_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}

/// Renders `scene` seen by `view` at `width x height` with `supersample^2` samples per pixel
/// (a box filter over a regular grid, as `lightbake render` averages jittered ones) and returns
/// linear radiance, row-major, top row first. With `view.linear_output` false, the values are
/// tone-mapped (but not sRGB-encoded) instead.
pub fn render_linear(
    gpu: &Gpu,
    scene: &PreviewScene,
    view: &ViewParams,
    width: u32,
    height: u32,
    supersample: u32,
) -> Result<Vec<Vec3>, PreviewError> {
    let max = gpu.max_side();
    if width == 0 || height == 0 || width > max || height > max {
        return Err(PreviewError::BadSize { width, height, max });
    }
    // Keep the supersampled image inside the device's limit.
    let s = supersample.clamp(1, (max / width.max(height)).max(1));
    let (w, h) = (width * s, height * s);
    let format = wgpu::TextureFormat::Rgba32Float;
    let mut renderer = Renderer::new(&gpu.device, format);
    let gpu_scene = GpuScene::new(&gpu.device, &gpu.queue, scene, &renderer);
    let target = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("screenshot"),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view_tex = target.create_view(&Default::default());
    renderer.render(&gpu.device, &gpu.queue, &gpu_scene, view, &view_tex, w, h);
    let pixels = read_rgba32f(gpu, &target, w, h)?;
    let mut out = vec![Vec3::ZERO; (width * height) as usize];
    let norm = 1.0 / (s * s) as f32;
    for y in 0..height {
        for x in 0..width {
            let mut sum = Vec3::ZERO;
            for sy in 0..s {
                for sx in 0..s {
                    let i = ((y * s + sy) * w + x * s + sx) as usize;
                    sum += Vec3::from_slice(&pixels[i * 4..i * 4 + 3]);
                }
            }
            out[(y * width + x) as usize] = sum * norm;
        }
    }
    Ok(out)
}

fn read_rgba32f(
    gpu: &Gpu,
    texture: &wgpu::Texture,
    w: u32,
    h: u32,
) -> Result<Vec<f32>, PreviewError> {
    let row = w * 16;
    let padded =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: (padded * h) as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
    );
    gpu.queue.submit(Some(encoder.finish()));
    let slice = buffer.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        tx.send(r).ok();
    });
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| PreviewError::Readback(e.to_string()))?;
    rx.recv()
        .map_err(|e| PreviewError::Readback(e.to_string()))?
        .map_err(|e| PreviewError::Readback(e.to_string()))?;
    let data = slice.get_mapped_range().map_err(|e| PreviewError::Readback(e.to_string()))?;
    let mut out = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h as usize {
        let r = &data[y * padded as usize..y * padded as usize + row as usize];
        out.extend_from_slice(bytemuck::cast_slice::<u8, f32>(r));
    }
    drop(data);
    buffer.unmap();
    Ok(out)
}

/// Options of [`screenshot`].
#[derive(Clone, Debug)]
pub struct ScreenshotOptions {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Supersampling factor per axis (4: 16 samples per pixel, as `lightbake render`'s default).
    pub supersample: u32,
    /// Camera index in the scene.
    pub camera: usize,
    /// What to show.
    pub mode: crate::ViewMode,
    /// Linear multiplier before the tone curve.
    pub exposure: f32,
    /// Reinhard instead of a clip.
    pub reinhard: bool,
}

impl Default for ScreenshotOptions {
    fn default() -> Self {
        ScreenshotOptions {
            width: 256,
            height: 256,
            supersample: 4,
            camera: 0,
            mode: crate::ViewMode::Composite,
            exposure: 1.0,
            reinhard: false,
        }
    }
}

/// Renders a camera view and writes it as a tone-mapped PNG (the same tone map, in the same
/// code, as `lightbake render`) or a linear EXR, atomically. Returns the linear image.
pub fn screenshot(
    gpu: &Gpu,
    scene: &PreviewScene,
    opts: &ScreenshotOptions,
    out: &std::path::Path,
) -> Result<Vec<Vec3>, PreviewError> {
    let cam = scene.camera(opts.camera)?;
    let mut view = ViewParams::from_camera(&cam, scene.scene.sky.unwrap_or(Vec3::ZERO));
    view.mode = opts.mode;
    view.linear_output = true;
    let img = render_linear(gpu, scene, &view, opts.width, opts.height, opts.supersample)?;
    let tm = lightbake_solver::lightmap::files::ToneMap {
        exposure: opts.exposure,
        reinhard: opts.reinhard,
    };
    lightbake_solver::lightmap::files::write_image(out, opts.width, opts.height, &img, &tm)?;
    Ok(img)
}

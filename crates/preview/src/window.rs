//! The interactive preview window (feature `window`): winit owns the window and the event loop,
//! the [`Renderer`] only ever sees a target view of the surface's current texture.
//!
//! Controls: left drag orbits, the wheel dollies, `1`-`5` switch the view (composite, light
//! map, base colour, texel grid and charts, invalid texels), `+`/`-` change exposure by half a
//! stop, `R` toggles Reinhard, `Esc` closes.

use crate::{GpuScene, PreviewError, PreviewScene, Renderer, ViewMode, ViewParams};
use glam::{Mat4, Vec3};
use std::sync::Arc;
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

/// Options of [`run`].
#[derive(Clone, Debug)]
pub struct WindowOptions {
    /// Initial inner size, pixels.
    pub width: u32,
    /// Initial inner height, pixels.
    pub height: u32,
    /// Camera to start from.
    pub camera: usize,
    /// Initial view.
    pub mode: ViewMode,
    /// Initial exposure multiplier.
    pub exposure: f32,
    /// Initial tone map.
    pub reinhard: bool,
    /// Close after this many presented frames (for smoke tests); `None` runs until closed.
    pub frames: Option<u32>,
}

impl Default for WindowOptions {
    fn default() -> Self {
        WindowOptions {
            width: 960,
            height: 720,
            camera: 0,
            mode: ViewMode::Composite,
            exposure: 1.0,
            reinhard: false,
            frames: None,
        }
    }
}

/// An orbit camera around `target`: yaw about +Y, pitch above the horizon, both radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    /// Point orbited, world metres.
    pub target: Vec3,
    /// Eye distance from the target, metres (> 0).
    pub distance: f32,
    /// Rotation about +Y, radians.
    pub yaw: f32,
    /// Elevation, radians, within ±89°.
    pub pitch: f32,
}

impl Orbit {
    /// The orbit whose eye and view direction are those of `world_from_camera`, orbiting the
    /// point at `distance` in front of it.
    pub fn from_camera(world_from_camera: Mat4, distance: f32) -> Orbit {
        let eye = world_from_camera.transform_point3(Vec3::ZERO);
        let forward = world_from_camera.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
        let back = -forward;
        Orbit {
            target: eye + forward * distance,
            distance,
            yaw: back.x.atan2(back.z),
            pitch: back.y.clamp(-1.0, 1.0).asin(),
        }
    }

    /// Camera frame to world for this orbit.
    pub fn world_from_camera(&self) -> Mat4 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let eye = self.target + Vec3::new(sy * cp, sp, cy * cp) * self.distance;
        glam::camera::rh::view::look_at_mat4(eye, self.target, Vec3::Y).inverse()
    }
}

struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    device: wgpu::Device,
    queue: wgpu::Queue,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    scene: GpuScene,
}

struct App {
    preview: PreviewScene,
    opts: WindowOptions,
    view: ViewParams,
    orbit: Orbit,
    state: Option<State>,
    drag: Option<(f64, f64)>,
    cursor: (f64, f64),
    frames: u32,
    error: Option<PreviewError>,
}

impl App {
    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<(), PreviewError> {
        let attrs = Window::default_attributes()
            .with_title("lightbake preview")
            .with_inner_size(winit::dpi::PhysicalSize::new(self.opts.width, self.opts.height));
        let window = Arc::new(
            event_loop.create_window(attrs).map_err(|e| PreviewError::Window(e.to_string()))?,
        );
        let mut desc = wgpu::InstanceDescriptor::new_with_display_handle(Box::new(
            event_loop.owned_display_handle(),
        ));
        desc.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
        let instance = wgpu::Instance::new(desc.with_env());
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| PreviewError::Window(e.to_string()))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            apply_limit_buckets: false,
        }))
        .map_err(|e| PreviewError::NoAdapter(e.to_string()))?;
        let gpu = crate::headless::Gpu::from_adapter(&adapter)?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| {
                PreviewError::Window("the surface is not supported by the adapter".into())
            })?;
        // Prefer an sRGB format, so that the hardware encodes what the tone map produces.
        let caps = surface.get_capabilities(&adapter);
        if let Some(f) = caps.formats.iter().copied().find(|f| f.is_srgb()) {
            config.format = f;
        }
        surface.configure(&gpu.device, &config);
        let renderer = Renderer::new(&gpu.device, config.format);
        let scene = GpuScene::new(&gpu.device, &gpu.queue, &self.preview, &renderer);
        window.request_redraw();
        self.state = Some(State {
            window,
            surface,
            device: gpu.device,
            queue: gpu.queue,
            config,
            renderer,
            scene,
        });
        Ok(())
    }

    fn draw(&mut self) -> Result<bool, PreviewError> {
        let Some(st) = self.state.as_mut() else { return Ok(false) };
        let frame = match st.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                st.surface.configure(&st.device, &st.config);
                return Ok(false);
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(false)
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(PreviewError::Window("surface validation error".into()))
            }
        };
        let target = frame.texture.create_view(&Default::default());
        self.view.world_from_camera = self.orbit.world_from_camera();
        st.renderer.render(
            &st.device,
            &st.queue,
            &st.scene,
            &self.view,
            &target,
            st.config.width,
            st.config.height,
        );
        st.queue.present(frame);
        Ok(true)
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_none() {
            if let Err(e) = self.start(event_loop) {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                if let Some(st) = self.state.as_mut() {
                    st.config.width = size.width.max(1);
                    st.config.height = size.height.max(1);
                    st.surface.configure(&st.device, &st.config);
                    st.window.request_redraw();
                }
            }
            WindowEvent::RedrawRequested => {
                match self.draw() {
                    Ok(true) => self.frames += 1,
                    Ok(false) => {}
                    Err(e) => {
                        self.error = Some(e);
                        event_loop.exit();
                        return;
                    }
                }
                if self.opts.frames.is_some_and(|n| self.frames >= n) {
                    event_loop.exit();
                } else if let Some(st) = &self.state {
                    st.window.request_redraw();
                }
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                match event.logical_key.as_ref() {
                    Key::Named(NamedKey::Escape) => event_loop.exit(),
                    Key::Character("+") | Key::Character("=") => {
                        self.view.exposure *= std::f32::consts::SQRT_2
                    }
                    Key::Character("-") => self.view.exposure /= std::f32::consts::SQRT_2,
                    Key::Character("r") | Key::Character("R") => {
                        self.view.reinhard = !self.view.reinhard
                    }
                    Key::Character(c) => {
                        if let Some(m) = c
                            .parse::<usize>()
                            .ok()
                            .and_then(|d| d.checked_sub(1))
                            .and_then(|i| ViewMode::ALL.get(i))
                        {
                            self.view.mode = *m;
                        }
                    }
                    _ => {}
                }
                if let Some(st) = &self.state {
                    st.window.set_title(&format!(
                        "lightbake preview: {:?}, exposure {:.2}{}",
                        self.view.mode,
                        self.view.exposure,
                        if self.view.reinhard { ", Reinhard" } else { "" }
                    ));
                }
            }
            WindowEvent::MouseInput { state, button: MouseButton::Left, .. } => {
                self.drag = (state == ElementState::Pressed).then_some(self.cursor);
            }
            WindowEvent::CursorMoved { position, .. } => {
                self.cursor = (position.x, position.y);
                if let Some((x0, y0)) = self.drag {
                    self.orbit.yaw -= ((position.x - x0) * 0.005) as f32;
                    self.orbit.pitch =
                        (self.orbit.pitch + ((position.y - y0) * 0.005) as f32).clamp(-1.55, 1.55);
                    self.drag = Some((position.x, position.y));
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                self.orbit.distance = (self.orbit.distance * 0.9f32.powf(lines)).max(1e-4);
            }
            _ => {}
        }
    }
}

/// Opens a window on `preview` and runs until it is closed (or, with
/// [`WindowOptions::frames`], until that many frames were presented).
pub fn run(preview: PreviewScene, opts: WindowOptions) -> Result<(), PreviewError> {
    let cam = preview.camera(opts.camera)?;
    let mut view = ViewParams::from_camera(&cam, preview.scene.sky.unwrap_or(Vec3::ZERO));
    view.mode = opts.mode;
    view.exposure = opts.exposure;
    view.reinhard = opts.reinhard;
    // Orbit the scene centre's depth along the view direction, so that dragging turns about
    // what the camera looks at.
    let eye = view.eye();
    let forward = cam.world_from_camera.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
    let center = preview.scene.bounds().map_or(eye + forward, |b| 0.5 * (b.min + b.max));
    let distance = (center - eye).dot(forward).max(0.1 * (center - eye).length()).max(1e-3);
    let orbit = Orbit::from_camera(cam.world_from_camera, distance);
    let event_loop = EventLoop::new().map_err(|e| PreviewError::Window(e.to_string()))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        preview,
        opts,
        view,
        orbit,
        state: None,
        drag: None,
        cursor: (0.0, 0.0),
        frames: 0,
        error: None,
    };
    event_loop.run_app(&mut app).map_err(|e| PreviewError::Window(e.to_string()))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orbit_reproduces_the_camera_it_starts_from() {
        let cam = glam::camera::rh::view::look_at_mat4(
            Vec3::new(1.0, 2.0, 5.0),
            Vec3::new(0.0, 0.5, 0.0),
            Vec3::Y,
        )
        .inverse();
        let o = Orbit::from_camera(cam, 3.0);
        let back = o.world_from_camera();
        assert!(back.abs_diff_eq(cam, 1e-4), "{back:?} vs {cam:?}");
    }
}

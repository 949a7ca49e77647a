//! The wgpu preview of a lightbake result: what an engine would show a user of the bake.
//!
//! Each surface's outgoing radiance is the lecture's multitexture product,
//! `base_colour_factor x base_colour_texture x light_map + emission`, with the light map
//! (irradiance / pi, linear HDR) read bilinearly from `TEXCOORD_1`, or from `COLOR_0` for vertex
//! light maps. The shading rules are those of [`lightbake_solver::render`], the CPU renderer
//! that bakes are measured with, so that the two agree to a stated tolerance (the test
//! `agrees_with_cpu_render`): single-sided back faces are drawn black, emission is seen on
//! front faces only, `MASK` is an alpha test and `BLEND` (and transmissive) surfaces are
//! composited back to front (the painter's algorithm), with depth test on and depth writes off.
//!
//! Shape, after wgpu's own examples: [`Renderer`] takes a `&wgpu::Device`, a `&wgpu::Queue` and a
//! target view and never owns a window, so the same code draws into a window
//! (`window` feature, [`window::run`]) and into an offscreen texture ([`headless`]).
//!
//! Stages: [`PreviewScene`] (CPU: the baked glTF, its light-map pages and texel masks, flattened
//! into one world-space vertex list) → [`GpuScene`] (its buffers and textures on a device) →
//! [`Renderer::render`] (an HDR pass, then a tone-map pass into the target).

mod gpu;
pub mod headless;
mod renderer;
mod scene;
#[cfg(feature = "window")]
pub mod window;

pub use gpu::GpuScene;
pub use renderer::{Renderer, ViewMode, ViewParams, HDR_FORMAT};
pub use scene::{DrawItem, LightmapPage, PreviewScene, Vertex};

use std::path::PathBuf;

/// Everything that can go wrong previewing a bake.
#[derive(Debug, thiserror::Error)]
pub enum PreviewError {
    /// The baked scene could not be read.
    #[error(transparent)]
    Scene(#[from] lightbake_scene::SceneError),
    /// A light map or its mask could not be read.
    #[error("{path}: {message}")]
    Lightmap {
        /// The file.
        path: PathBuf,
        /// What was wrong with it.
        message: String,
    },
    /// No GPU adapter (not even Mesa's lavapipe or llvmpipe) could be opened.
    #[error("no wgpu adapter: {0} (install Mesa's lavapipe: apt-get install mesa-vulkan-drivers libvulkan1, or run scripts/setup-preview.sh)")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("wgpu device: {0}")]
    Device(String),
    /// The scene has no camera with this index, and none was given.
    #[error("the scene has no camera {0}")]
    NoCamera(usize),
    /// A requested image size is zero or beyond the device's texture limit.
    #[error("image size {width}x{height} is not drawable (1 to {max} pixels per side)")]
    BadSize {
        /// Requested width, pixels.
        width: u32,
        /// Requested height, pixels.
        height: u32,
        /// The device's largest 2D texture side.
        max: u32,
    },
    /// Reading the rendered image back from the GPU failed.
    #[error("reading the image back: {0}")]
    Readback(String),
    /// Writing an output image failed.
    #[error(transparent)]
    Output(#[from] lightbake_solver::SolverError),
    /// A window could not be opened or drawn into.
    #[error("window: {0}")]
    Window(String),
}

//! The lightbake solver: the obvhs BVH, texel sampling, the effect plan, direct light,
//! radiosity and path tracing, dilation, light-map writing and a CPU camera render of baked
//! results.
//!
//! Every texel stores irradiance / pi (linear HDR), so that a diffuse surface's outgoing
//! radiance is `base_colour x light_map + emission`.

pub mod bake;
pub mod denoise;
pub mod estimate;
pub mod integrator;
pub mod lightmap;
pub mod palette;
pub mod progress;
pub mod render;
pub mod trace;

use std::path::PathBuf;

/// The one error type of the solver crate.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// The scene has no triangles to bake.
    #[error("the scene has no triangles")]
    EmptyScene,
    /// The BVH is deeper than obvhs's traversal stack.
    #[error("BVH depth {0} exceeds the traversal stack of 32 entries (degenerate geometry?)")]
    BvhTooDeep(u32),
    /// The light-map layout failed.
    #[error("light-map layout: {0}")]
    Layout(#[from] lightbake_geometry::GeometryError),
    /// A file could not be written or read.
    #[error("{path}: {message}")]
    Output {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Writing the baked glTF failed.
    #[error(transparent)]
    Scene(#[from] lightbake_scene::SceneError),
    /// The requested camera does not exist.
    #[error("the scene has no camera {0}")]
    NoCamera(usize),
    /// The bake was cancelled.
    #[error("interrupted")]
    Interrupted,
    /// A combination of options that is not supported.
    #[error("{0}")]
    Unsupported(String),
    /// The bake would need more memory than allowed.
    #[error("the bake needs about {} MiB, over the limit of {} MiB (--memory-limit); lower the texel density", estimate >> 20, limit >> 20)]
    MemoryLimit {
        /// Estimated bytes.
        estimate: u64,
        /// Allowed bytes.
        limit: u64,
    },
}

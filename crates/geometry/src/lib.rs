//! Geometry for lightbake: tangent frames, bump-to-normal maps, and light-map UV charting and
//! packing. Pure computation on slices; no I/O.
//!
//! The UV pipeline is staged and re-runnable, as in xatlas: [`chart::compute_charts`], then
//! [`chart::parameterize`], then [`pack::pack_charts`]; [`unwrap::unwrap`] runs all three
//! for a scene of instanced meshes, and [`metrics::layout_metrics`] measures the result.

pub mod chart;
pub mod flatten;
pub mod lscm;
pub mod metrics;
pub mod normalmap;
pub mod pack;
pub mod split;
pub mod tangent;
pub mod testmeshes;
pub mod unwrap;

use glam::Vec2;

/// The one error type of the geometry crate.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeometryError {
    /// A chart is larger than a whole atlas page at the requested density.
    #[error("chart {chart} needs {size} texels, more than a {max_atlas_size}x{max_atlas_size} page; lower the texel density or raise the atlas size")]
    ChartTooLarge {
        /// The chart.
        chart: usize,
        /// Its size in texels.
        size: Vec2,
        /// The page limit.
        max_atlas_size: u32,
    },
    /// The texel density is not a positive finite number.
    #[error("texel density {0} texels per metre is not a positive finite number")]
    BadDensity(f32),
    /// The layout could not be made to fit even after lowering the density.
    #[error("could not fit the charts on {max_atlas_size}x{max_atlas_size} pages")]
    CannotFit {
        /// The page limit.
        max_atlas_size: u32,
    },
}

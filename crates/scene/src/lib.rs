//! glTF in and out for lightbake, and the flat world-space scene model.
//!
//! [`load`] reads a `.gltf` or `.glb` into a [`Scene`]: every node instance of every mesh
//! primitive with its geometry in world space ([`Instance`]), materials, `KHR_lights_punctual`
//! lights and perspective cameras. [`write_gltf`] writes a scene back out, with light-map UVs
//! and light-map references when a bake supplies them ([`BakedOutput`]).
//!
//! Units follow glTF and map 1:1 onto radiometry: metres, `emissiveFactor x emissiveStrength`
//! is radiance (W sr^-1 m^-2), point and spot intensities are W/sr, directional intensities
//! are irradiance (W/m^2).

mod accessor;
mod error;
mod load;
mod mitsuba;
mod model;
mod texture;
mod write;

pub use error::{Result, SceneError};
pub use load::{load, load_from_slice, Loaded};
pub use mitsuba::{
    export_mitsuba, spot_attenuation, spot_profile, MitsubaOptions, SPOT_PROFILE_SIZE,
};
pub use model::*;
pub use texture::{srgb_to_linear, Sampled};
pub use write::{write_atomic, write_gltf, BakedOutput, InstanceLightmap, LightmapPage};

use glam::Vec3;

/// Area-weighted vertex normals of a triangle list; vertices on no non-degenerate face get +Y.
///
/// Summing unnormalised face normals (whose length is twice the area) weights each face by its
/// area, so sliver triangles barely move a vertex's normal.
pub fn area_weighted_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        if n.is_finite() {
            acc[a] += n;
            acc[b] += n;
            acc[c] += n;
        }
    }
    acc.into_iter().map(|n| n.normalize_or(Vec3::Y)).collect()
}

//! What a ray sees: the BVH and its triangle test, the surface at a hit (albedo, emission,
//! opacity, shading normal), the sky, stochastic transparency, and the samplers every
//! integrator draws from.

pub mod bvh;
pub mod sampling;
pub mod sky;
pub mod surface;
pub mod transparency;

//! Vertex light maps: irradiance / pi per vertex, by the path solver.

use super::{Ctx, Hooks, RayCounts, SolveSettings};
use crate::integrator::direct::EmitterTable;
use crate::integrator::plan::EffectPlan;
use crate::trace::sampling::Rng;
use crate::trace::surface::BakeScene;
use crate::SolverError;
use glam::Vec3;
use rayon::prelude::*;
use std::sync::atomic::Ordering;

/// Vertex-level light maps (the lecture's cheapest kind): irradiance / pi at every vertex of
/// every instance, at its normal, with `settings.samples` path samples each (the path solver
/// whatever `settings.solver` says: radiosity gathers from light maps, which this mode has
/// not). Each vertex's point is pulled a hair into its first triangle so corner vertices do
/// not shoot rays along the neighbouring wall's plane.
pub fn solve_vertices(
    s: &BakeScene,
    plan: &EffectPlan,
    settings: &SolveSettings,
    bounces: u32,
    hooks: &Hooks,
) -> Result<(Vec<Vec<Vec3>>, RayCounts), SolverError> {
    let emitters = EmitterTable::new(s);
    let ctx = Ctx {
        s,
        plan,
        emitters: &emitters,
        sky: settings.sky.as_ref(),
        directional: crate::lightmap::directional::Directional::None,
    };
    // Global triangle index of each instance's first triangle.
    let mut first = Vec::with_capacity(s.scene.instances.len());
    let mut acc = 0u32;
    for inst in &s.scene.instances {
        first.push(acc);
        acc += (inst.indices.len() / 3) as u32;
    }
    let mut out = Vec::new();
    let mut counts = RayCounts::default();
    let vertices: u64 = s.scene.instances.iter().map(|i| i.positions.len() as u64).sum();
    hooks.progress.begin("vertices", vertices, "vertices");
    for (ii, inst) in s.scene.instances.iter().enumerate() {
        if hooks.cancel.load(Ordering::Relaxed) {
            return Err(SolverError::Interrupted);
        }
        // For each vertex, one triangle using it and the corner's barycentrics.
        let mut corner: Vec<Option<(u32, [f32; 2])>> = vec![None; inst.positions.len()];
        for (t, c) in inst.indices.chunks_exact(3).enumerate() {
            let tri = first[ii] + t as u32;
            if s.tris[tri as usize].area <= 0.0 {
                continue;
            }
            for (k, &v) in c.iter().enumerate() {
                if corner[v as usize].is_none() {
                    let b = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]][k];
                    let inset = 1e-3;
                    corner[v as usize] = Some((
                        tri,
                        [b[0] * (1.0 - inset) + inset / 3.0, b[1] * (1.0 - inset) + inset / 3.0],
                    ));
                }
            }
        }
        let rows: Vec<(Vec3, RayCounts)> = corner
            .par_iter()
            .enumerate()
            .map(|(v, c)| {
                let mut counts = RayCounts::default();
                // Per vertex, so that an interrupt lands promptly inside a large instance.
                if hooks.cancel.load(Ordering::Relaxed) {
                    return (Vec3::ZERO, counts);
                }
                let Some((tri, b)) = *c else { return (Vec3::ZERO, counts) };
                let mut rng = Rng::new(settings.seed, 0x7E47 + ii as u64, v as u64, 0);
                let ng = s.tris[tri as usize].ng;
                let mut sp = s.point(tri, b[0], b[1], -ng);
                // The vertex's own normal, not the interpolated one at the inset point.
                sp.ns = inst.normals[v];
                if sp.ns.dot(sp.ng) <= 0.0 {
                    sp.ns = sp.ng;
                }
                let mut sum = Vec3::ZERO;
                for _ in 0..settings.samples.max(1) {
                    let (x, _) = ctx.path(&sp, bounces, &mut rng, &mut counts);
                    sum += super::finite_or_counted(x, &mut counts.non_finite.punctual);
                }
                (sum / settings.samples.max(1) as f32, counts)
            })
            .collect();
        if hooks.cancel.load(Ordering::Relaxed) {
            return Err(SolverError::Interrupted);
        }
        hooks.progress.advance(inst.positions.len() as u64);
        let mut vals = Vec::with_capacity(rows.len());
        for (x, c) in rows {
            counts = counts.add(c);
            vals.push(x);
        }
        out.push(vals);
    }
    hooks.progress.end();
    Ok((out, counts))
}

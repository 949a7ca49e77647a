//! Instances too large for one light-map page at the density asked for are split into parts,
//! each its own instance on its own page, so the bake keeps the density (as xatlas keeps a
//! chart's density by splitting it at `maxChartSize`; a chart larger than a page is split by
//! [`lightbake_geometry::chart::split_to_fit`] on its own).
//!
//! An instance's charts share one page (the layout packs an instance's charts together: the
//! solver, the palette and the glTF writer address one page per instance), so before this an
//! instance whose charts together exceeded `--max-atlas` lowered the texels per metre of the
//! whole bake. Now its charts (the same segmentation the unwrap uses, on its world positions)
//! are ordered along the instance's longest axis and cut into runs whose padded texel area
//! stays under [`PAGE_FILL`] of a page; each run becomes a mesh of its own (the triangles in
//! their order, their vertices compacted, every attribute kept) placed by the same transform,
//! named `name#k`. The baked glTF then holds one node per part, which a renderer draws as the
//! instance; the parts' shared edges are chart seams like any other (seam stitching joins them).

use crate::bake::{unwrap_options, BakeOptions, Mode};
use glam::Vec3;
use lightbake_geometry::chart::compute_charts;
use lightbake_geometry::unwrap::{surface_area, Density, InstanceInput};
use lightbake_scene::{Instance, Mesh, MeshId, Scene};

/// The share of a page's area a part's charts may fill, padding included: the packer's
/// coverage of mixed charts is about 0.6-0.8, so parts of this size fit a page.
pub const PAGE_FILL: f64 = 0.5;

/// One instance split by [`split_for_pages`].
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct InstanceSplit {
    /// The instance's index in the scene given to the bake.
    pub instance: usize,
    /// Its name there (the parts are named `name#k`).
    pub name: String,
    /// Parts made (each an instance of the baked scene).
    pub parts: usize,
    /// Its charts' padded texel area at the density asked for, texels.
    pub texels: f64,
    /// A page's area for charts (its side less the packer's margins, squared), texels.
    pub page_texels: f64,
}

/// The scene with every instance whose charts would exceed [`PAGE_FILL`] of a page at the
/// bake's density split into parts (module docs), and what was split; `None` when nothing
/// needs it (vertex bakes, and every instance that fits).
pub fn split_for_pages(scene: &Scene, opts: &BakeOptions) -> Option<(Scene, Vec<InstanceSplit>)> {
    if opts.mode == Mode::Vertex || scene.instances.is_empty() {
        return None;
    }
    let area = |p: &[Vec3], ix: &[u32], t: usize| {
        0.5 * (p[ix[3 * t + 1] as usize] - p[ix[3 * t] as usize])
            .cross(p[ix[3 * t + 2] as usize] - p[ix[3 * t] as usize])
            .length() as f64
    };
    // The unwrap's own surface area, so the budget density below is the one it derives.
    let instance_area = |i: &Instance| {
        surface_area(&[InstanceInput {
            mesh: i.mesh.0,
            world_positions: &i.positions,
            world_indices: &i.indices,
            scale: 1.0,
        }])
    };
    let tpu = match opts.density {
        Density::TexelsPerUnit(t) => t as f64,
        // As the unwrap derives it.
        Density::TexelBudget(b) => {
            let a: f64 = scene.instances.iter().map(instance_area).sum();
            if a > 0.0 {
                (b as f64 / a).sqrt()
            } else {
                return None;
            }
        }
    };
    if !(tpu.is_finite() && tpu > 0.0) {
        return None;
    }
    let pad = opts.padding.max(1) as f64;
    let side = opts.max_atlas.saturating_sub(3 * opts.padding + 2) as f64;
    let page = side * side;
    let budget = PAGE_FILL * page;
    // Quick test first: the surface area alone, before any charting.
    let candidates: Vec<usize> = (0..scene.instances.len())
        .filter(|&i| instance_area(&scene.instances[i]) * tpu * tpu > budget)
        .collect();
    if candidates.is_empty() {
        return None;
    }
    let chart_opts = unwrap_options(opts).chart;
    let mut out = scene.clone();
    out.instances.clear();
    let mut splits = Vec::new();
    for (ii, inst) in scene.instances.iter().enumerate() {
        if !candidates.contains(&ii) {
            out.instances.push(inst.clone());
            continue;
        }
        let charts = compute_charts(&inst.positions, &inst.indices, None, &chart_opts);
        let nt = inst.indices.len() / 3;
        // Per chart: texel area padded as a square chart would be, and its centroid.
        let mut cs: Vec<(f64, Vec3, Vec<usize>)> =
            vec![(0.0, Vec3::ZERO, Vec::new()); charts.charts.len()];
        let mut loose = Vec::new();
        for t in 0..nt {
            match charts.triangle_chart[t] {
                Some(c) => {
                    let e = &mut cs[c.0];
                    let a = area(&inst.positions, &inst.indices, t);
                    let centre = (0..3)
                        .map(|k| inst.positions[inst.indices[3 * t + k] as usize])
                        .sum::<Vec3>()
                        / 3.0;
                    e.0 += a;
                    e.1 += centre * a as f32;
                    e.2.push(t);
                }
                None => loose.push(t),
            }
        }
        let padded = |a: f64| ((a * tpu * tpu).sqrt() + 2.0 * pad + 1.0).powi(2);
        let total: f64 = cs.iter().map(|c| padded(c.0)).sum();
        if total <= budget {
            out.instances.push(inst.clone());
            continue;
        }
        // Along the instance's longest axis, so parts are compact pieces of the surface.
        let (lo, hi) = inst
            .positions
            .iter()
            .fold((Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)), |(l, h), p| {
                (l.min(*p), h.max(*p))
            });
        let axis = (hi - lo).max_position();
        let centre = |t: usize| {
            (0..3).map(|k| inst.positions[inst.indices[3 * t + k] as usize][axis]).sum::<f32>()
                / 3.0
        };
        // A chart larger than a part is cut too, into runs of its triangles along the axis
        // (one triangle larger than a page stays whole: the layout lowers the density for it).
        let mut units: Vec<(f64, Vec3, Vec<usize>)> = Vec::new();
        for c in cs {
            if padded(c.0) <= budget {
                units.push(c);
                continue;
            }
            let mut tris = c.2;
            tris.sort_by(|a, b| centre(*a).total_cmp(&centre(*b)).then(a.cmp(b)));
            let mut run: (f64, Vec3, Vec<usize>) = (0.0, Vec3::ZERO, Vec::new());
            for t in tris {
                let a = area(&inst.positions, &inst.indices, t);
                if !run.2.is_empty() && padded(run.0 + a) > budget {
                    units.push(std::mem::take(&mut run));
                }
                let mid =
                    (0..3).map(|k| inst.positions[inst.indices[3 * t + k] as usize]).sum::<Vec3>()
                        / 3.0;
                run.0 += a;
                run.1 += mid * a as f32;
                run.2.push(t);
            }
            if !run.2.is_empty() {
                units.push(run);
            }
        }
        let key =
            |c: &(f64, Vec3, Vec<usize>)| if c.0 > 0.0 { c.1[axis] as f64 / c.0 } else { 0.0 };
        units.sort_by(|a, b| key(a).total_cmp(&key(b)).then(a.2[0].cmp(&b.2[0])));
        let cs = units;
        let mut parts: Vec<Vec<usize>> = vec![Vec::new()];
        let mut filled = 0.0;
        for c in &cs {
            let a = padded(c.0);
            if filled > 0.0 && filled + a > budget {
                parts.push(Vec::new());
                filled = 0.0;
            }
            parts.last_mut().unwrap().extend(&c.2);
            filled += a;
        }
        // Zero-area triangles get no texels: they go with the first part.
        parts[0].extend(&loose);
        let mesh = &scene.meshes[inst.mesh.0];
        let first = out.instances.len();
        for (k, mut tris) in parts.into_iter().enumerate() {
            tris.sort_unstable();
            let part = sub_mesh(mesh, &tris, k);
            out.meshes.push(part);
            let id = MeshId(out.meshes.len() - 1);
            // The transform already placed the whole instance, so it places every part.
            let placed = Instance::new(
                &out.meshes[id.0],
                id,
                inst.node,
                format!("{}#{k}", inst.name),
                inst.world_from_local,
            )
            .ok()?;
            out.instances.push(placed);
        }
        splits.push(InstanceSplit {
            instance: ii,
            name: inst.name.clone(),
            parts: out.instances.len() - first,
            texels: total,
            page_texels: page,
        });
    }
    if splits.is_empty() {
        return None;
    }
    Some((out, splits))
}

/// The triangles `tris` (ascending) of `mesh` as a mesh of their own: vertices compacted in
/// first-use order, every attribute carried.
fn sub_mesh(mesh: &Mesh, tris: &[usize], k: usize) -> Mesh {
    let mut map = vec![None; mesh.positions.len()];
    let mut keep = Vec::new();
    let mut indices = Vec::with_capacity(tris.len() * 3);
    for &t in tris {
        for c in 0..3 {
            let v = mesh.indices[3 * t + c] as usize;
            let id = *map[v].get_or_insert_with(|| {
                keep.push(v);
                keep.len() - 1
            });
            indices.push(id as u32);
        }
    }
    let n = mesh.positions.len();
    Mesh {
        name: format!("{}#{k}", mesh.name),
        gltf_mesh: mesh.gltf_mesh,
        gltf_primitive: mesh.gltf_primitive,
        positions: keep.iter().map(|&v| mesh.positions[v]).collect(),
        normals: pick(&keep, n, &mesh.normals),
        tangents: mesh.tangents.as_deref().map(|t| pick(&keep, n, t)),
        uv0: mesh.uv0.as_deref().map(|t| pick(&keep, n, t)),
        uv1: mesh.uv1.as_deref().map(|t| pick(&keep, n, t)),
        colors: mesh.colors.as_deref().map(|t| pick(&keep, n, t)),
        indices,
        material: mesh.material,
        lightmap: mesh.lightmap.clone(),
        lightmap_directional: mesh.lightmap_directional.clone(),
    }
}

/// A per-vertex attribute of the kept vertices; one whose length does not match the positions
/// (`n`; never from the loader) comes out empty rather than read out of bounds.
fn pick<T: Copy>(keep: &[usize], n: usize, vs: &[T]) -> Vec<T> {
    if vs.len() == n {
        keep.iter().map(|&v| vs[v]).collect()
    } else {
        Vec::new()
    }
}

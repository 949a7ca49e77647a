//! The whole light-map UV pipeline for a scene of instanced meshes: chart each source mesh once,
//! flatten every instance's charts at the scene's texel density in world units, pack all of
//! them, and split vertices at chart seams.

use crate::chart::{compute_charts, parameterize, split_to_fit, ChartOptions, Charts};
use crate::pack::{pack_charts, ChartShape, PackOptions};
use crate::GeometryError;
use glam::{UVec2, Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;

/// How many texels a square metre gets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Density {
    /// Texels per metre along a surface.
    TexelsPerUnit(f32),
    /// A budget of texels for the whole scene's surface area, from which texels per metre
    /// follow (`sqrt(budget / area)`), so a scene scaled by 100x gets the same layout.
    TexelBudget(u64),
}

impl Default for Density {
    fn default() -> Self {
        Density::TexelBudget(256 * 1024)
    }
}

/// Options of [`unwrap`]; every field has a default.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct UnwrapOptions {
    /// Segmentation.
    pub chart: ChartOptions,
    /// Packing.
    pub pack: PackOptions,
    /// Texel density.
    pub density: Density,
}

/// A source mesh, local frame.
#[derive(Clone, Copy, Debug)]
pub struct MeshInput<'a> {
    /// Local positions.
    pub positions: &'a [Vec3],
    /// Triangle list.
    pub indices: &'a [u32],
}

/// A placed copy of a source mesh.
#[derive(Clone, Copy, Debug)]
pub struct InstanceInput<'a> {
    /// Index into the mesh list.
    pub mesh: usize,
    /// World positions (same count as the mesh's).
    pub world_positions: &'a [Vec3],
    /// World triangle list (the mesh's, with winding reversed under mirroring).
    pub world_indices: &'a [u32],
    /// Extra density factor for this instance (1 = the scene density).
    pub scale: f32,
}

/// The light-map UVs of one instance, with vertices split at chart seams.
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceUv {
    /// Atlas page.
    pub page: usize,
    /// New vertex -> source mesh vertex.
    pub vertex_xref: Vec<u32>,
    /// Triangle list over the new vertices (same triangle order and winding as the input).
    pub indices: Vec<u32>,
    /// Per new vertex, UV in page texels (x right, y down).
    pub uv_texels: Vec<Vec2>,
    /// Per new vertex, UV normalised to the page (glTF `TEXCOORD_1`).
    pub uv: Vec<Vec2>,
    /// Per triangle, the index of its flat chart in this instance (None: zero-area triangle).
    pub triangle_chart: Vec<Option<u32>>,
}

/// Result of [`unwrap`].
#[derive(Clone, Debug, PartialEq)]
pub struct Unwrapped {
    /// Page sizes, texels.
    pub pages: Vec<UVec2>,
    /// Per instance.
    pub instances: Vec<InstanceUv>,
    /// The density used, texels per metre.
    pub texels_per_unit: f32,
    /// Charts over all instances.
    pub chart_count: usize,
    /// Triangles split off because a projected chart overlapped itself.
    pub overlap_splits: usize,
    /// Whether the density had to be lowered to fit the largest chart on a page.
    pub density_reduced: bool,
    /// Pieces made by splitting charts larger than a page ([`crate::chart::split_to_fit`]),
    /// beyond the charts they came from.
    pub size_splits: usize,
    /// Where the density had to be lowered: the instance whose single triangle (or whose
    /// charts together) did not fit a page at the density asked for, and that size in texels.
    pub lowered_for: Option<(usize, f32)>,
}

/// Total world surface area of the instances, m^2.
pub fn surface_area(instances: &[InstanceInput]) -> f64 {
    instances
        .iter()
        .map(|i| {
            i.world_indices
                .chunks_exact(3)
                .map(|t| {
                    let [a, b, c] = [t[0], t[1], t[2]].map(|k| i.world_positions[k as usize]);
                    0.5 * (b - a).cross(c - a).length() as f64
                })
                .sum::<f64>()
        })
        .sum()
}

/// Charts every mesh once and lays out every instance.
pub fn unwrap(
    meshes: &[MeshInput],
    instances: &[InstanceInput],
    opts: &UnwrapOptions,
) -> Result<Unwrapped, GeometryError> {
    // Segmentation depends only on the local mesh: shared by its instances.
    let charts: Vec<Charts> = meshes
        .par_iter()
        .map(|m| compute_charts(m.positions, m.indices, None, &opts.chart))
        .collect();
    layout_charted(&charts, instances, opts)
}

/// Lays out at the highest density whose atlas fits one `resolution x resolution` page (what
/// xatlas's `resolution` means): the density is found by bisection to 0.2% (about 8 layouts of
/// the charts, which are computed once), and the page is reported as `resolution x resolution` with the
/// UVs normalised to it, so coverage is measured against the atlas the caller asked for.
/// `opts.density` is ignored and `opts.pack.max_atlas_size` becomes `resolution`. Fails with
/// [`GeometryError::CannotFit`] when even a tiny density does not fit one page (more
/// instances than a page can hold).
pub fn unwrap_to_resolution(
    meshes: &[MeshInput],
    instances: &[InstanceInput],
    opts: &UnwrapOptions,
    resolution: u32,
) -> Result<Unwrapped, GeometryError> {
    let charts: Vec<Charts> = meshes
        .par_iter()
        .map(|m| compute_charts(m.positions, m.indices, None, &opts.chart))
        .collect();
    let area = surface_area(instances);
    if !(area > 0.0) || resolution == 0 {
        return Err(GeometryError::BadDensity(0.0));
    }
    let mut o = *opts;
    o.pack.max_atlas_size = resolution;
    let at = |tpu: f32| -> Option<Unwrapped> {
        let mut o = o;
        o.density = Density::TexelsPerUnit(tpu);
        let u = layout_charted(&charts, instances, &o).ok()?;
        (u.pages.len() == 1
            && !u.density_reduced
            && u.pages[0].x <= resolution
            && u.pages[0].y <= resolution)
            .then_some(u)
    };
    // Above this density the charts' area alone exceeds the page.
    let mut hi = (resolution as f64 * resolution as f64 / area).sqrt() as f32;
    // Coverage rarely passes 0.8 with padding, so start below sqrt(0.8) of that.
    let mut lo = hi * 0.85;
    let mut best = None;
    for _ in 0..16 {
        if let Some(u) = at(lo) {
            best = Some(u);
            break;
        }
        hi = lo;
        lo *= 0.7;
    }
    let Some(mut best) = best else {
        return Err(GeometryError::CannotFit { max_atlas_size: resolution });
    };
    while hi > 1.002 * lo {
        let mid = 0.5 * (lo + hi);
        match at(mid) {
            Some(u) => {
                lo = mid;
                best = u;
            }
            None => hi = mid,
        }
    }
    let size = Vec2::splat(resolution as f32);
    best.pages = vec![UVec2::splat(resolution)];
    for i in &mut best.instances {
        i.uv = i.uv_texels.iter().map(|q| *q / size).collect();
    }
    Ok(best)
}

/// The layout stage of [`unwrap`] for charts already computed (one [`Charts`] per mesh).
pub fn layout_charted(
    charts: &[Charts],
    instances: &[InstanceInput],
    opts: &UnwrapOptions,
) -> Result<Unwrapped, GeometryError> {
    let area = surface_area(instances);
    let mut tpu = match opts.density {
        Density::TexelsPerUnit(t) => t,
        Density::TexelBudget(b) => {
            if area > 0.0 {
                (b as f64 / area).sqrt() as f32
            } else {
                1.0
            }
        }
    };
    if !(tpu.is_finite() && tpu > 0.0) {
        return Err(GeometryError::BadDensity(tpu));
    }
    let mut reduced = false;
    let mut lowered_for = None;
    // The largest chart side a page holds with its padding.
    let limit = (opts.pack.max_atlas_size.saturating_sub(3 * opts.pack.padding + 2)) as f32;
    for _attempt in 0..8 {
        let mut size_splits = 0;
        let pars: Vec<_> = instances
            .par_iter()
            .map(|i| {
                let mut p = parameterize(
                    i.world_positions,
                    i.world_indices,
                    &charts[i.mesh],
                    tpu * i.scale,
                );
                // Keep the density: split a chart that does not fit a page.
                let before = p.charts.len();
                p.charts = p.charts.into_iter().flat_map(|c| split_to_fit(c, limit)).collect();
                let split = p.charts.len() - before;
                (p, split)
            })
            .collect();
        let pars: Vec<_> = pars
            .into_iter()
            .map(|(p, s)| {
                size_splits += s;
                p
            })
            .collect();
        let mut sizes = Vec::new();
        let mut group = Vec::new();
        for (ii, p) in pars.iter().enumerate() {
            for c in &p.charts {
                sizes.push(c.size);
                group.push(ii);
            }
        }
        // Shrink the density only if a single triangle cannot fit a page (split charts can).
        let largest = sizes.iter().map(|s| s.max_element()).fold(0.0f32, f32::max);
        if largest > limit {
            if lowered_for.is_none() {
                let at = group[sizes.iter().position(|s| s.max_element() == largest).unwrap_or(0)];
                lowered_for = Some((at, largest));
            }
            tpu *= 0.95 * limit / largest;
            reduced = true;
            continue;
        }
        let shapes: Vec<ChartShape> = pars
            .iter()
            .flat_map(|p| p.charts.iter().map(|c| ChartShape { size: c.size, uvs: &c.uvs }))
            .collect();
        let atlas = match pack_charts(&shapes, &group, &opts.pack) {
            Ok(a) => a,
            Err(GeometryError::ChartTooLarge { chart, size, .. }) => {
                // An instance's charts together exceed a page (an instance lives on one page):
                // lower the density.
                if lowered_for.is_none() {
                    lowered_for =
                        Some((group.get(chart).copied().unwrap_or(0), size.max_element()));
                }
                tpu *= 0.7;
                reduced = true;
                continue;
            }
            Err(e) => return Err(e),
        };
        let mut k = 0;
        let mut out = Vec::with_capacity(instances.len());
        let mut splits = 0;
        for (ii, p) in pars.iter().enumerate() {
            splits += p.overlap_splits;
            let inst = &instances[ii];
            let nt = inst.world_indices.len() / 3;
            let mut triangle_chart = vec![None; nt];
            let mut corner_uv: Vec<Option<Vec2>> = vec![None; nt * 3];
            let mut page = 0;
            for (ci, c) in p.charts.iter().enumerate() {
                let pl = atlas.placements[k];
                k += 1;
                page = pl.page;
                for (t, uvs) in c.triangles.iter().zip(&c.uvs) {
                    triangle_chart[*t as usize] = Some(ci as u32);
                    for corner in 0..3 {
                        corner_uv[*t as usize * 3 + corner] = Some(pl.apply(uvs[corner], c.size));
                    }
                }
            }
            // Split vertices: one new vertex per (source vertex, chart).
            let mut map: HashMap<(u32, Option<u32>), u32> = HashMap::new();
            let mut vertex_xref = Vec::new();
            let mut uv_texels = Vec::new();
            let mut indices = Vec::with_capacity(nt * 3);
            for t in 0..nt {
                for corner in 0..3 {
                    let v = inst.world_indices[t * 3 + corner];
                    let key = (v, triangle_chart[t]);
                    let id = *map.entry(key).or_insert_with(|| {
                        vertex_xref.push(v);
                        // Zero-area triangles get the UV of the chart's copy of this vertex if
                        // there is one, else a valid (finite) UV at the page origin; they cover
                        // no texels either way.
                        uv_texels.push(corner_uv[t * 3 + corner].unwrap_or(Vec2::ZERO));
                        (vertex_xref.len() - 1) as u32
                    });
                    indices.push(id);
                }
            }
            let size = atlas.pages.get(page).copied().unwrap_or(UVec2::ONE).as_vec2();
            let uv = uv_texels.iter().map(|q| *q / size).collect();
            out.push(InstanceUv { page, vertex_xref, indices, uv_texels, uv, triangle_chart });
        }
        return Ok(Unwrapped {
            pages: atlas.pages,
            instances: out,
            texels_per_unit: tpu,
            chart_count: sizes.len(),
            overlap_splits: splits,
            density_reduced: reduced,
            size_splits,
            lowered_for,
        });
    }
    Err(GeometryError::CannotFit { max_atlas_size: opts.pack.max_atlas_size })
}

//! Light-map UV charting, in stages as in xatlas: [`compute_charts`] (this file) segments a
//! mesh into near-planar charts, [`parameterize`] ([`crate::flatten`]) flattens each chart of
//! one placed copy of the mesh into texel units, and [`crate::pack::pack_charts`] places every
//! chart on atlas pages.
//!
//! Charts grow from the largest unassigned triangle over edges whose neighbour's normal is
//! within `max_normal_deviation` of the chart's running area-weighted normal, never across
//! hard edges or material boundaries. A planar chart grows only while its estimated L2
//! stretch under projection (Sander et al. 2001; a triangle tilted by `a` has
//! `L2^2 = (1 + 1/cos^2 a)/2`) stays under `max_chart_stretch`, and is flattened by
//! orthogonal projection onto the plane of its mean normal. A curved region (a cylinder's
//! side, a gently bumpy terrain) is instead tried as least-squares conformal charts
//! ([`crate::lscm`], Lévy et al. 2002): the whole region, bisected along its longest axis
//! until each piece's map is within the same stretch budget and does not overlap itself; the
//! region keeps whichever of the two segmentations has fewer charts. Either map can still
//! overlap itself in a placed copy (a spiral ramp): every pair of triangles that do not share
//! an edge is tested exactly, and offenders are split off into new planar charts until none
//! remain.

use glam::{Vec2, Vec3};
use std::collections::HashMap;

/// Index of a chart in [`Charts::charts`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ChartId(pub usize);

/// Options of [`compute_charts`]; every field has a default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChartOptions {
    /// Largest angle, radians, between a triangle's normal and its chart's mean normal
    /// (default 60 degrees, so projection never comes near folding a triangle over).
    pub max_normal_deviation: f32,
    /// Largest estimated L2 stretch (Sander's normalised measure) of a chart; a triangle joins
    /// only while the chart stays under it (default 1.005).
    pub max_chart_stretch: f32,
    /// Edges whose two faces' normals differ by more than this, radians, are hard edges that
    /// charts never cross (default 60 degrees).
    pub hard_edge_angle: f32,
    /// Try least-squares conformal charts on curved regions (default true); without it every
    /// chart is planar.
    pub conformal: bool,
    /// Rough surfaces (scans, noisy terrain: see [`roughness`]) admit no near-isometric chart
    /// bigger than a few triangles, so they are charted under a looser stretch budget: fewer,
    /// larger charts at a few percent of texel-density variation, rather than thousands of
    /// slivers whose padding eats the atlas. Below this mean dihedral angle, radians (default
    /// 5 degrees), a mesh is smooth and gets `max_chart_stretch`...
    pub smooth_dihedral: f32,
    /// ... from this one up (default 15 degrees) it gets `rough_chart_stretch`, and in between
    /// a linear blend of the two.
    pub rough_dihedral: f32,
    /// The stretch budget of rough surfaces (default 1.02).
    pub rough_chart_stretch: f32,
}

impl Default for ChartOptions {
    fn default() -> Self {
        ChartOptions {
            max_normal_deviation: 60f32.to_radians(),
            max_chart_stretch: 1.005,
            hard_edge_angle: 60f32.to_radians(),
            conformal: true,
            smooth_dihedral: 5f32.to_radians(),
            rough_dihedral: 15f32.to_radians(),
            rough_chart_stretch: 1.02,
        }
    }
}

/// One chart: a connected set of triangles of one mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// Triangle indices (into the mesh's triangle list).
    pub triangles: Vec<u32>,
    /// Whether [`parameterize`] maps it by least-squares conformal maps (a curved chart)
    /// rather than by projection onto its mean plane.
    pub conformal: bool,
}

/// The segmentation of one mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Charts {
    /// The charts.
    pub charts: Vec<Chart>,
    /// Per triangle, its chart; `None` for zero-area triangles, which get no texels.
    pub triangle_chart: Vec<Option<ChartId>>,
}

pub(crate) fn face_normal(p: &[Vec3], t: [usize; 3]) -> Vec3 {
    (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]])
}

pub(crate) fn tri(indices: &[u32], t: usize) -> [usize; 3] {
    [indices[3 * t] as usize, indices[3 * t + 1] as usize, indices[3 * t + 2] as usize]
}

/// Whether a triangle has (numerically) zero area relative to its own edge lengths.
pub fn is_degenerate(p: &[Vec3], t: [usize; 3]) -> bool {
    let n = face_normal(p, t);
    let e = (p[t[1]] - p[t[0]]).length_squared().max((p[t[2]] - p[t[0]]).length_squared());
    !(n.length_squared() > 1e-14 * e * e) || !n.is_finite()
}

/// Adjacency and per-triangle data shared by the growth passes.
struct Surface<'a> {
    positions: &'a [Vec3],
    indices: &'a [u32],
    material_of: Option<&'a [u32]>,
    welded: Vec<u32>,
    /// A source vertex of each welded vertex.
    first_vertex: Vec<u32>,
    normals: Vec<Vec3>,
    areas: Vec<f32>,
    unit: Vec<Vec3>,
    edges: HashMap<(u32, u32), Vec<u32>>,
}

impl<'a> Surface<'a> {
    fn new(
        positions: &'a [Vec3],
        indices: &'a [u32],
        material_of: Option<&'a [u32]>,
        degenerate: &[bool],
    ) -> Surface<'a> {
        let nt = indices.len() / 3;
        // Weld vertices by exact position.
        let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
        let welded: Vec<u32> = positions
            .iter()
            .map(|p| {
                let key = p.to_array().map(|f| if f == 0.0 { 0 } else { f.to_bits() });
                let next = weld.len() as u32;
                *weld.entry(key).or_insert(next)
            })
            .collect();
        let normals: Vec<Vec3> = (0..nt).map(|t| face_normal(positions, tri(indices, t))).collect();
        let areas: Vec<f32> = normals.iter().map(|n| 0.5 * n.length()).collect();
        let unit: Vec<Vec3> = normals.iter().map(|n| n.normalize_or_zero()).collect();
        // Edge -> triangles over welded vertices.
        let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
        for (t, &d) in degenerate.iter().enumerate() {
            if d {
                continue;
            }
            let v = tri(indices, t).map(|i| welded[i]);
            for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
                edges.entry((a.min(b), a.max(b))).or_default().push(t as u32);
            }
        }
        let mut first_vertex = vec![0u32; weld.len()];
        for (v, &w) in welded.iter().enumerate().rev() {
            first_vertex[w as usize] = v as u32;
        }
        Surface {
            positions,
            indices,
            material_of,
            welded,
            first_vertex,
            normals,
            areas,
            unit,
            edges,
        }
    }

    /// Mean dihedral angle, radians, over edges shared by exactly two faces, weighted by edge
    /// length: about 0.02 on a finely tessellated sphere, 0.5 and more on a scan or terrain
    /// with per-vertex noise. Hard edges (beyond 60 degrees) are left out, so a box is smooth.
    fn roughness(&self) -> f32 {
        let (mut sum, mut wsum) = (0.0f64, 0.0f64);
        for (&(a, b), ts) in &self.edges {
            if ts.len() != 2 {
                continue;
            }
            let c = self.unit[ts[0] as usize].dot(self.unit[ts[1] as usize]).clamp(-1.0, 1.0);
            if c < 0.5 {
                continue;
            }
            let (pa, pb) = (self.positions[self.first_of(a)], self.positions[self.first_of(b)]);
            let w = (pa - pb).length() as f64;
            sum += w * c.acos() as f64;
            wsum += w;
        }
        if wsum > 0.0 {
            (sum / wsum) as f32
        } else {
            0.0
        }
    }

    fn first_of(&self, welded: u32) -> usize {
        self.first_vertex[welded as usize] as usize
    }

    /// Grows charts over the triangles of `set` (all non-degenerate, sorted by decreasing
    /// area), each from its largest unassigned triangle, within the normal cone and, when
    /// `stretch_budget` is given, under that estimated projection stretch.
    fn grow(&self, set: &[u32], opts: &ChartOptions, stretch_budget: Option<f32>) -> Vec<Vec<u32>> {
        let mut local: HashMap<u32, usize> = HashMap::with_capacity(set.len());
        for (k, &t) in set.iter().enumerate() {
            local.insert(t, k);
        }
        let mut taken = vec![false; set.len()];
        // Thresholds a thousandth of a cosine looser than asked: a regular mesh (a cylinder's
        // segments, a sphere's rings) puts normals exactly on the cone, where rounding alone
        // (positions far from the origin) would decide, and congruent geometry must chart
        // alike wherever it is.
        let cos_dev = opts.max_normal_deviation.cos() - 1e-3;
        let cos_hard = opts.hard_edge_angle.cos() - 1e-3;
        let (normals, areas, unit) = (&self.normals, &self.areas, &self.unit);
        let mut out = Vec::new();
        for (k0, &seed) in set.iter().enumerate() {
            if taken[k0] {
                continue;
            }
            let seed = seed as usize;
            taken[k0] = true;
            let mut members = vec![seed as u32];
            let mut sum_n = normals[seed];
            // Running sums for the chart's estimated stretch under projection on its mean
            // normal: a triangle tilted by angle a maps with singular values 1 and 1/cos a, so
            // its L2^2 is (1 + 1/cos^2 a)/2 and its projected area A cos a. Cosines are taken
            // against the mean when the triangle joins, and all of them are refreshed whenever
            // the chart doubles.
            let (mut s0, mut s1, mut sc) =
                (areas[seed] as f64, areas[seed] as f64, areas[seed] as f64);
            let mut refresh_at = 2usize;
            let budget = stretch_budget.map(|b| (b as f64).powi(2));
            let mut frontier = std::collections::VecDeque::from([seed]);
            while let Some(t) = frontier.pop_front() {
                let v = tri(self.indices, t).map(|i| self.welded[i]);
                for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
                    let Some(nb) = self.edges.get(&(a.min(b), a.max(b))) else { continue };
                    for &u in nb {
                        let Some(&ku) = local.get(&u) else { continue };
                        if taken[ku] {
                            continue;
                        }
                        let u = u as usize;
                        if let Some(m) = self.material_of {
                            if m[u] != m[seed] {
                                continue;
                            }
                        }
                        if unit[u].dot(unit[t]) < cos_hard {
                            continue;
                        }
                        let mean = sum_n.normalize_or_zero();
                        if unit[u].dot(mean) < cos_dev {
                            continue;
                        }
                        // Keep every member within the cone of the updated mean, too.
                        let new_mean = (sum_n + normals[u]).normalize_or_zero();
                        if unit[seed].dot(new_mean) < cos_dev {
                            continue;
                        }
                        if let Some(budget) = budget {
                            let c = (unit[u].dot(new_mean) as f64).max(1e-3);
                            let a = areas[u] as f64;
                            let (n0, n1, nc) =
                                (s0 + a, s1 + a * (1.0 + 1.0 / (c * c)) * 0.5, sc + a * c);
                            if (n1 / n0) * (nc / n0) > budget {
                                continue;
                            }
                            (s0, s1, sc) = (n0, n1, nc);
                        }
                        taken[ku] = true;
                        sum_n += normals[u];
                        members.push(u as u32);
                        frontier.push_back(u);
                        if budget.is_some() && members.len() >= refresh_at {
                            refresh_at *= 2;
                            let m = sum_n.normalize_or_zero();
                            (s1, sc) = (0.0, 0.0);
                            for &k in &members {
                                let c = (unit[k as usize].dot(m) as f64).max(1e-3);
                                let a = areas[k as usize] as f64;
                                s1 += a * (1.0 + 1.0 / (c * c)) * 0.5;
                                sc += a * c;
                            }
                        }
                    }
                }
            }
            out.push(members);
        }
        out
    }

    /// Conformal charts inside the region `tris`: pieces whose least-squares conformal map is
    /// within the stretch budget and does not overlap itself, found by bisecting the region
    /// along its longest axis. A piece is kept only where it replaces at least 1.5 planar
    /// charts' worth of triangles (`planar_of`, `planar_sizes`: the planar segmentation, a
    /// chart counted by the share of its triangles in the piece); triangles of no kept piece
    /// stay with their planar charts.
    fn conformal_pieces(
        &self,
        tris: Vec<u32>,
        opts: &ChartOptions,
        planar_of: &[usize],
        planar_sizes: &[usize],
    ) -> Vec<Vec<u32>> {
        let held = |tris: &[u32]| -> f64 {
            let mut share: HashMap<usize, usize> = HashMap::new();
            for &t in tris {
                *share.entry(planar_of[t as usize]).or_default() += 1;
            }
            share.iter().map(|(&k, &n)| n as f64 / planar_sizes[k] as f64).sum()
        };
        let mut out = Vec::new();
        let mut stack = vec![(tris, 0u32)];
        while let Some((tris, depth)) = stack.pop() {
            // A region must hold 1.5 planar charts' worth to gain from one conformal chart; a
            // bisected piece that holds fewer than three cannot gain much, and its halves even
            // less: stop there.
            if held(&tris) < if depth == 0 { 1.5 } else { 3.0 } {
                continue;
            }
            if tris.len() <= MAX_CONFORMAL_TRIANGLES {
                if let Some(uvs) = conformal_uvs(self.positions, self.indices, &tris, 1.0) {
                    let active = vec![true; tris.len()];
                    if chart_l2_stretch(self.positions, self.indices, &tris, &uvs)
                        <= opts.max_chart_stretch as f64
                        && find_overlaps(&tris, &uvs, &active).is_empty()
                    {
                        out.push(tris);
                        continue;
                    }
                }
            }
            if tris.len() < MIN_BISECTED_TRIANGLES {
                continue;
            }
            // Bisect at the median centroid along the longest axis of the piece's bounds.
            let cents: Vec<Vec3> = tris
                .iter()
                .map(|&t| {
                    tri(self.indices, t as usize).iter().map(|&v| self.positions[v]).sum::<Vec3>()
                        / 3.0
                })
                .collect();
            let (lo, hi) = cents
                .iter()
                .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(l, h), c| (l.min(*c), h.max(*c)));
            let ext = hi - lo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                Vec3::X
            } else if ext.y >= ext.z {
                Vec3::Y
            } else {
                Vec3::Z
            };
            let mut order: Vec<usize> = (0..tris.len()).collect();
            order.sort_by(|&a, &b| {
                cents[a].dot(axis).total_cmp(&cents[b].dot(axis)).then(tris[a].cmp(&tris[b]))
            });
            let half = order.len() / 2;
            for part in [&order[..half], &order[half..]] {
                let piece: Vec<u32> = part.iter().map(|&k| tris[k]).collect();
                for group in connected_groups_welded(self.indices, &self.welded, &piece) {
                    stack.push((group, depth + 1));
                }
            }
        }
        out
    }
}

/// Largest chart, in triangles, that is mapped conformally in one solve; larger ones are
/// bisected first (a solve's cost grows faster than linearly with its size).
const MAX_CONFORMAL_TRIANGLES: usize = 2048;
/// Pieces smaller than this are not bisected further; they stay planar.
const MIN_BISECTED_TRIANGLES: usize = 32;

/// Segments a mesh into charts.
///
/// `material_of`: per triangle, a material (or any grouping) key; charts never mix keys.
/// Vertices are welded by exact position for adjacency, so meshes split at texture seams still
/// chart as one surface.
///
/// With [`ChartOptions::conformal`], every region within the normal cone is first tried as
/// least-squares conformal charts (bisected until each maps within the stretch budget without
/// overlapping itself); the region keeps them where they are fewer than the planar charts the
/// projection-stretch budget would make of it, and the planar charts otherwise.
pub fn compute_charts(
    positions: &[Vec3],
    indices: &[u32],
    material_of: Option<&[u32]>,
    opts: &ChartOptions,
) -> Charts {
    use rayon::prelude::*;
    let nt = indices.len() / 3;
    let degenerate: Vec<bool> =
        (0..nt).map(|t| is_degenerate(positions, tri(indices, t))).collect();
    let surf = Surface::new(positions, indices, material_of, &degenerate);
    let mut opts = *opts;
    let blend = ((surf.roughness() - opts.smooth_dihedral)
        / (opts.rough_dihedral - opts.smooth_dihedral).max(1e-6))
    .clamp(0.0, 1.0);
    if blend > 0.0 {
        opts.max_chart_stretch = opts.max_chart_stretch
            + blend * (opts.rough_chart_stretch - opts.max_chart_stretch).max(0.0);
    }
    let opts = &opts;
    let mut order: Vec<u32> = (0..nt as u32).filter(|&t| !degenerate[t as usize]).collect();
    // Seeds largest first, by area in 1% steps and then by index: the areas of congruent
    // triangles differ by rounding where a mesh lies far from its origin (0.1% at 1 km for
    // 10 cm triangles), and an exact comparison would let that rounding pick the seeds, so the
    // same geometry would chart differently at different places (which the palette, sharing
    // congruent charts, relies on not happening).
    let area_step = |t: u32| -> i64 {
        (surf.areas[t as usize].max(f32::MIN_POSITIVE).ln() / 0.01).round() as i64
    };
    order.sort_by(|&a, &b| area_step(b).cmp(&area_step(a)).then(a.cmp(&b)));
    let planar = surf.grow(&order, opts, Some(opts.max_chart_stretch));
    let found: Vec<(Vec<u32>, bool)> = if opts.conformal {
        let mut planar_of = vec![usize::MAX; nt];
        for (k, c) in planar.iter().enumerate() {
            for &t in c {
                planar_of[t as usize] = k;
            }
        }
        let regions = surf.grow(&order, opts, None);
        let planar_sizes: Vec<usize> = planar.iter().map(|c| c.len()).collect();
        let decided: Vec<Vec<Vec<u32>>> = regions
            .into_par_iter()
            .map(|region| surf.conformal_pieces(region, opts, &planar_of, &planar_sizes))
            .collect();
        let mut taken = vec![false; nt];
        let mut out: Vec<(Vec<u32>, bool)> = Vec::new();
        for pieces in decided {
            for p in pieces {
                for &t in &p {
                    taken[t as usize] = true;
                }
                out.push((p, true));
            }
        }
        // The planar charts keep what no conformal chart took, split where that cut them.
        for c in planar {
            let rest: Vec<u32> = c.iter().copied().filter(|&t| !taken[t as usize]).collect();
            if rest.len() == c.len() {
                out.push((c, false));
            } else if !rest.is_empty() {
                out.extend(
                    connected_groups_welded(indices, &surf.welded, &rest)
                        .into_iter()
                        .map(|g| (g, false)),
                );
            }
        }
        out
    } else {
        planar.into_iter().map(|c| (c, false)).collect()
    };
    let mut triangle_chart: Vec<Option<ChartId>> = vec![None; nt];
    let mut charts = Vec::with_capacity(found.len());
    for (k, (triangles, conformal)) in found.into_iter().enumerate() {
        for &t in &triangles {
            triangle_chart[t as usize] = Some(ChartId(k));
        }
        charts.push(Chart { triangles, conformal });
    }
    Charts { charts, triangle_chart }
}

/// Mean dihedral angle of a mesh, radians (see [`ChartOptions::rough_dihedral`]).
pub fn roughness(positions: &[Vec3], indices: &[u32]) -> f32 {
    let nt = indices.len() / 3;
    let degenerate: Vec<bool> =
        (0..nt).map(|t| is_degenerate(positions, tri(indices, t))).collect();
    Surface::new(positions, indices, None, &degenerate).roughness()
}

/// Conformal UVs (texels at `tpu` per metre, per triangle corner) of the triangles `tris`,
/// vertices welded by position so that seams of the source mesh inside the chart stay closed.
pub(crate) fn conformal_uvs(
    p: &[Vec3],
    indices: &[u32],
    tris: &[u32],
    tpu: f32,
) -> Option<Vec<[Vec2; 3]>> {
    let mut local: HashMap<[u32; 3], u32> = HashMap::new();
    let mut pos = Vec::new();
    let ltris: Vec<[u32; 3]> = tris
        .iter()
        .map(|&t| {
            tri(indices, t as usize).map(|v| {
                let key = p[v].to_array().map(|f| if f == 0.0 { 0 } else { f.to_bits() });
                *local.entry(key).or_insert_with(|| {
                    pos.push(p[v]);
                    (pos.len() - 1) as u32
                })
            })
        })
        .collect();
    let uv = crate::lscm::lscm(&pos, &ltris)?;
    Some(ltris.iter().map(|t| t.map(|v| uv[v as usize] * tpu)).collect())
}

/// Sander's normalised L2 stretch of one chart's map (1 = isometric up to scale).
pub(crate) fn chart_l2_stretch(
    p: &[Vec3],
    indices: &[u32],
    tris: &[u32],
    uvs: &[[Vec2; 3]],
) -> f64 {
    let (mut sum, mut a3s, mut a2s) = (0.0, 0.0, 0.0);
    for (&t, uv) in tris.iter().zip(uvs) {
        let q = tri(indices, t as usize).map(|v| p[v]);
        if let Some((l2sq, a2, a3)) = crate::metrics::triangle_l2sq(q, *uv) {
            sum += l2sq * a3;
            a3s += a3;
            a2s += a2;
        } else {
            return f64::INFINITY;
        }
    }
    if a3s > 0.0 {
        (sum / a3s).sqrt() * (a2s / a3s).sqrt()
    } else {
        1.0
    }
}

pub(crate) use crate::flatten::{
    bbox, connected_groups_welded, edge_connected_groups, find_overlaps, weld_by_position,
};
pub use crate::flatten::{parameterize, triangles_overlap, FlatChart, Parameterization};
pub use crate::split::split_to_fit;

#[cfg(test)]
mod roughness_tests {
    use crate::testmeshes::*;

    #[test]
    fn smooth_and_rough_meshes_are_told_apart() {
        for m in [cube(), icosphere(5), torus(), capped_cylinder(), room_with_boxes()] {
            let r = super::roughness(&m.positions, &m.indices).to_degrees();
            assert!(r < 5.0, "{} is smooth: {r} degrees", m.name);
        }
        for m in [noisy_terrain(64), open_scan(316)] {
            let r = super::roughness(&m.positions, &m.indices).to_degrees();
            assert!(r > 15.0, "{} is rough: {r} degrees", m.name);
        }
    }

    #[test]
    fn a_cylinder_side_becomes_few_undistorted_conformal_charts() {
        let m = capped_cylinder();
        let charts = super::compute_charts(&m.positions, &m.indices, None, &Default::default());
        let planar = super::compute_charts(
            &m.positions,
            &m.indices,
            None,
            &super::ChartOptions { conformal: false, ..Default::default() },
        );
        let conformal: Vec<_> = charts.charts.iter().filter(|c| c.conformal).collect();
        assert!(
            !conformal.is_empty() && charts.charts.len() < planar.charts.len(),
            "{} charts, {} planar",
            charts.charts.len(),
            planar.charts.len()
        );
        let par = super::parameterize(&m.positions, &m.indices, &charts, 100.0);
        for c in &par.charts {
            let s = super::chart_l2_stretch(&m.positions, &m.indices, &c.triangles, &c.uvs);
            assert!(s < 1.005, "chart of {} triangles has stretch {s}", c.triangles.len());
        }
    }
}

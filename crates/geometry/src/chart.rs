//! Light-map UV charting, in stages as in xatlas: [`compute_charts`] segments a mesh into
//! near-planar charts, [`parameterize`] flattens each chart of one placed copy of the mesh
//! into texel units, and [`crate::pack::pack_charts`] places every chart on atlas pages.
//!
//! Charts grow from the largest unassigned triangle over edges whose neighbour's normal is
//! within `max_normal_deviation` of the chart's running area-weighted normal, never across
//! hard edges or material boundaries, and only while the chart's estimated L2 stretch (Sander
//! et al. 2001; a triangle tilted by `a` has `L2^2 = (1 + 1/cos^2 a)/2`) stays under
//! `max_chart_stretch`. A chart is flattened by orthogonal projection onto the plane of its
//! mean normal; the projection cannot fold a triangle over while every triangle faces the
//! projection direction (those that do not are split off). A projected chart can still overlap itself (a spiral ramp): every pair
//! of triangles that do not share an edge is tested exactly, and offenders are split off into
//! new charts until none remain. Least-squares conformal maps are not implemented: curved
//! surfaces become more, smaller planar charts instead.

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
}

impl Default for ChartOptions {
    fn default() -> Self {
        ChartOptions { max_normal_deviation: 60f32.to_radians(), max_chart_stretch: 1.005, hard_edge_angle: 60f32.to_radians() }
    }
}

/// One chart: a connected set of triangles of one mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// Triangle indices (into the mesh's triangle list).
    pub triangles: Vec<u32>,
}

/// The segmentation of one mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Charts {
    /// The charts.
    pub charts: Vec<Chart>,
    /// Per triangle, its chart; `None` for zero-area triangles, which get no texels.
    pub triangle_chart: Vec<Option<ChartId>>,
}

fn face_normal(p: &[Vec3], t: [usize; 3]) -> Vec3 {
    (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]])
}

fn tri(indices: &[u32], t: usize) -> [usize; 3] {
    [indices[3 * t] as usize, indices[3 * t + 1] as usize, indices[3 * t + 2] as usize]
}

/// Whether a triangle has (numerically) zero area relative to its own edge lengths.
pub fn is_degenerate(p: &[Vec3], t: [usize; 3]) -> bool {
    let n = face_normal(p, t);
    let e = (p[t[1]] - p[t[0]]).length_squared().max((p[t[2]] - p[t[0]]).length_squared());
    !(n.length_squared() > 1e-14 * e * e) || !n.is_finite()
}

/// Segments a mesh into charts.
///
/// `material_of`: per triangle, a material (or any grouping) key; charts never mix keys.
/// Vertices are welded by exact position for adjacency, so meshes split at texture seams still
/// chart as one surface.
pub fn compute_charts(positions: &[Vec3], indices: &[u32], material_of: Option<&[u32]>, opts: &ChartOptions) -> Charts {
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
    let degenerate: Vec<bool> = (0..nt).map(|t| is_degenerate(positions, tri(indices, t))).collect();
    // Edge -> triangles over welded vertices.
    let mut edges: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    for t in 0..nt {
        if degenerate[t] {
            continue;
        }
        let v = tri(indices, t).map(|i| welded[i]);
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            edges.entry((a.min(b), a.max(b))).or_default().push(t as u32);
        }
    }
    let cos_dev = opts.max_normal_deviation.cos();
    let cos_hard = opts.hard_edge_angle.cos();
    let mut order: Vec<usize> = (0..nt).filter(|&t| !degenerate[t]).collect();
    order.sort_by(|&a, &b| areas[b].total_cmp(&areas[a]).then(a.cmp(&b)));
    let mut triangle_chart: Vec<Option<ChartId>> = vec![None; nt];
    let mut charts = Vec::new();
    for &seed in &order {
        if triangle_chart[seed].is_some() {
            continue;
        }
        let id = ChartId(charts.len());
        let mut members = vec![seed as u32];
        triangle_chart[seed] = Some(id);
        let mut sum_n = normals[seed];
        // Running sums for the chart's estimated stretch under projection on its mean normal:
        // a triangle tilted by angle a maps with singular values 1 and 1/cos a, so its L2^2 is
        // (1 + 1/cos^2 a)/2 and its projected area A cos a. Cosines are taken against the mean
        // when the triangle joins, and all of them are refreshed whenever the chart doubles.
        let (mut s0, mut s1, mut sc) = (areas[seed] as f64, areas[seed] as f64, areas[seed] as f64);
        let mut refresh_at = 2usize;
        let budget = (opts.max_chart_stretch as f64).powi(2);
        let mut frontier = std::collections::VecDeque::from([seed]);
        while let Some(t) = frontier.pop_front() {
            let v = tri(indices, t).map(|i| welded[i]);
            for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
                let Some(nb) = edges.get(&(a.min(b), a.max(b))) else { continue };
                for &u in nb {
                    let u = u as usize;
                    if triangle_chart[u].is_some() {
                        continue;
                    }
                    if let Some(m) = material_of {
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
                    let c = (unit[u].dot(new_mean) as f64).max(1e-3);
                    let a = areas[u] as f64;
                    let (n0, n1, nc) = (s0 + a, s1 + a * (1.0 + 1.0 / (c * c)) * 0.5, sc + a * c);
                    if (n1 / n0) * (nc / n0) > budget {
                        continue;
                    }
                    (s0, s1, sc) = (n0, n1, nc);
                    triangle_chart[u] = Some(id);
                    sum_n += normals[u];
                    members.push(u as u32);
                    frontier.push_back(u);
                    if members.len() >= refresh_at {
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
        charts.push(Chart { triangles: members });
    }
    Charts { charts, triangle_chart }
}

/// A chart flattened into texel units.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatChart {
    /// Triangles of the chart (mesh triangle indices).
    pub triangles: Vec<u32>,
    /// Per triangle, per corner, the UV in texels, with the chart's bounding box at the origin.
    pub uvs: Vec<[Vec2; 3]>,
    /// Size of the bounding box, texels.
    pub size: Vec2,
}

/// The parameterisation of one placed copy of a mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameterization {
    /// Flat charts (may be more than [`Charts::charts`] after overlap splitting).
    pub charts: Vec<FlatChart>,
    /// Triangles that were split off because their chart overlapped itself.
    pub overlap_splits: usize,
}

/// Flattens each chart of `charts` for the mesh copy whose world positions are `world_positions`,
/// at `texels_per_unit` texels per metre, rotated to its smallest bounding box.
pub fn parameterize(world_positions: &[Vec3], indices: &[u32], charts: &Charts, texels_per_unit: f32) -> Parameterization {
    let mut out = Vec::new();
    let mut splits = 0;
    let mut queue: Vec<Vec<u32>> = charts.charts.iter().map(|c| c.triangles.clone()).collect();
    while let Some(tris) = queue.pop() {
        let (flat, rest) = flatten(world_positions, indices, &tris, texels_per_unit);
        if !rest.is_empty() {
            splits += rest.len();
            // Re-chart the offenders among themselves (they may still be connected).
            for group in connected_groups(indices, &rest) {
                queue.push(group);
            }
        }
        if let Some(f) = flat {
            out.push(f);
        }
    }
    // Deterministic order: biggest first, then by first triangle.
    out.sort_by(|a, b| (b.size.x * b.size.y).total_cmp(&(a.size.x * a.size.y)).then(a.triangles[0].cmp(&b.triangles[0])));
    Parameterization { charts: out, overlap_splits: splits }
}

fn connected_groups(indices: &[u32], tris: &[u32]) -> Vec<Vec<u32>> {
    // Union-find over shared vertex indices.
    let mut parent: Vec<usize> = (0..tris.len()).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut by_vertex: HashMap<u32, usize> = HashMap::new();
    for (k, &t) in tris.iter().enumerate() {
        for c in 0..3 {
            let v = indices[3 * t as usize + c];
            if let Some(&o) = by_vertex.get(&v) {
                let (a, b) = (find(&mut parent, k), find(&mut parent, o));
                parent[a] = b;
            } else {
                by_vertex.insert(v, k);
            }
        }
    }
    let mut groups: HashMap<usize, Vec<u32>> = HashMap::new();
    for k in 0..tris.len() {
        let r = find(&mut parent, k);
        groups.entry(r).or_default().push(tris[k]);
    }
    let mut g: Vec<Vec<u32>> = groups.into_values().collect();
    g.sort();
    g
}

/// Projects one chart; returns the flat chart of the triangles kept and the triangles that
/// overlapped others (to be charted again).
fn flatten(p: &[Vec3], indices: &[u32], tris: &[u32], tpu: f32) -> (Option<FlatChart>, Vec<u32>) {
    let mut sum = Vec3::ZERO;
    for &t in tris {
        sum += face_normal(p, tri(indices, t as usize));
    }
    let n = sum.normalize_or(Vec3::Z);
    let (tx, ty) = crate::tangent::orthonormal_basis(n);
    // Project relative to the first vertex: keeps precision far from the origin.
    let origin = p[tri(indices, tris[0] as usize)[0]];
    let proj = |v: Vec3| {
        let d = v - origin;
        Vec2::new(d.dot(tx), d.dot(ty)) * tpu
    };
    let mut uvs: Vec<[Vec2; 3]> = tris.iter().map(|&t| tri(indices, t as usize).map(|v| proj(p[v]))).collect();
    let mut kept: Vec<u32> = tris.to_vec();
    // Triangles that project with non-positive area (only possible when the mean drifted), and
    // overlaps, are split off.
    let mut rest = Vec::new();
    let mut keep = vec![true; kept.len()];
    for (k, uv) in uvs.iter().enumerate() {
        if cross2(uv[1] - uv[0], uv[2] - uv[0]) <= 0.0 && kept.len() > 1 {
            keep[k] = false;
        }
    }
    let overl = find_overlaps(indices, &kept, &uvs, &keep);
    for k in overl {
        keep[k] = false;
    }
    if keep.iter().all(|k| !k) {
        // Keep the first one alone: a single triangle cannot overlap itself.
        keep[0] = true;
    }
    let mut i = 0;
    kept.retain(|&t| {
        let k = keep[i];
        if !k {
            rest.push(t);
        }
        i += 1;
        k
    });
    let mut j = 0;
    uvs.retain(|_| {
        let k = keep[j];
        j += 1;
        k
    });
    // Rotate to the smallest-area bounding box: its best orientation is along a hull edge.
    let pts: Vec<Vec2> = uvs.iter().flatten().copied().collect();
    let hull = convex_hull(&pts);
    let mut best = (f32::INFINITY, Vec2::X);
    for w in 0..hull.len() {
        let e = (hull[(w + 1) % hull.len()] - hull[w]).normalize_or_zero();
        if e == Vec2::ZERO {
            continue;
        }
        let (lo, hi) = bbox(hull.iter().map(|q| rot(*q, e)));
        let area = (hi.x - lo.x) * (hi.y - lo.y);
        if area < best.0 {
            best = (area, e);
        }
    }
    let e = best.1;
    for uv in uvs.iter_mut() {
        for q in uv.iter_mut() {
            *q = rot(*q, e);
        }
    }
    let (mut lo, mut hi) = bbox(uvs.iter().flatten().copied());
    // Lay the chart landscape (wider than tall) for the packer.
    if hi.y - lo.y > hi.x - lo.x {
        for uv in uvs.iter_mut() {
            for q in uv.iter_mut() {
                *q = Vec2::new(q.y, -q.x);
            }
            // Rotation by -90 degrees keeps the orientation (counter-clockwise stays).
        }
        (lo, hi) = bbox(uvs.iter().flatten().copied());
    }
    for uv in uvs.iter_mut() {
        for q in uv.iter_mut() {
            *q -= lo;
        }
    }
    (Some(FlatChart { triangles: kept, uvs, size: hi - lo }), rest)
}

fn rot(q: Vec2, e: Vec2) -> Vec2 {
    Vec2::new(q.dot(e), cross2(e, q))
}

fn cross2(a: Vec2, b: Vec2) -> f32 {
    a.x * b.y - a.y * b.x
}

fn bbox(it: impl Iterator<Item = Vec2>) -> (Vec2, Vec2) {
    it.fold((Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)), |(l, h), q| (l.min(q), h.max(q)))
}

/// Andrew's monotone chain; returns the hull counter-clockwise.
fn convex_hull(pts: &[Vec2]) -> Vec<Vec2> {
    let mut p: Vec<Vec2> = pts.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut h: Vec<Vec2> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &Vec2>> = if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in it {
            while h.len() >= start + 2 && cross2(h[h.len() - 1] - h[h.len() - 2], q - h[h.len() - 2]) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// Strict interior overlap of two triangles (touching edges or vertices do not count), by the
/// separating axis theorem with a tolerance relative to their size.
pub fn triangles_overlap(a: &[Vec2; 3], b: &[Vec2; 3]) -> bool {
    let scale = a.iter().chain(b).fold(0.0f32, |m, q| m.max(q.abs().max_element())).max(1e-30);
    let eps = 1e-5 * scale;
    for tri in [a, b] {
        for i in 0..3 {
            let e = tri[(i + 1) % 3] - tri[i];
            let axis = Vec2::new(-e.y, e.x).normalize_or_zero();
            if axis == Vec2::ZERO {
                continue;
            }
            let (amin, amax) = a.iter().map(|q| q.dot(axis)).fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            let (bmin, bmax) = b.iter().map(|q| q.dot(axis)).fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            if amax <= bmin + eps || bmax <= amin + eps {
                return false;
            }
        }
    }
    true
}

/// Indices (into `tris`) of triangles that overlap an earlier triangle of the same set, with a
/// uniform grid to find candidate pairs. Pairs that share an edge are skipped (consistently
/// oriented neighbours lie on opposite sides of it).
fn find_overlaps(indices: &[u32], tris: &[u32], uvs: &[[Vec2; 3]], active: &[bool]) -> Vec<usize> {
    let n = tris.len();
    if n < 2 {
        return vec![];
    }
    let (lo, hi) = bbox(uvs.iter().flatten().copied());
    let cells = (n as f32).sqrt().ceil().max(1.0);
    let cell = ((hi - lo).max_element() / cells).max(1e-20);
    let key = |q: Vec2| (((q.x - lo.x) / cell) as i64, ((q.y - lo.y) / cell) as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let mut bad = Vec::new();
    let shares_edge = |i: usize, j: usize| {
        let a = tri(indices, tris[i] as usize);
        let b = tri(indices, tris[j] as usize);
        a.iter().filter(|v| b.contains(v)).count() >= 2
    };
    for i in 0..n {
        if !active[i] {
            continue;
        }
        let (l, h) = bbox(uvs[i].iter().copied());
        let (k0, k1) = (key(l), key(h));
        let mut hit = false;
        let mut seen: Vec<usize> = Vec::new();
        'cells: for x in k0.0..=k1.0 {
            for y in k0.1..=k1.1 {
                if let Some(list) = grid.get(&(x, y)) {
                    for &j in list {
                        if seen.contains(&j) {
                            continue;
                        }
                        seen.push(j);
                        if !shares_edge(i, j) && triangles_overlap(&uvs[i], &uvs[j]) {
                            hit = true;
                            break 'cells;
                        }
                    }
                }
            }
        }
        if hit {
            bad.push(i);
            continue;
        }
        for x in k0.0..=k1.0 {
            for y in k0.1..=k1.1 {
                grid.entry((x, y)).or_default().push(i);
            }
        }
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_test_separates_touching_and_overlapping() {
        let a = [Vec2::ZERO, Vec2::X, Vec2::Y];
        let touching = [Vec2::X, Vec2::new(1.0, 1.0), Vec2::Y];
        assert!(!triangles_overlap(&a, &touching));
        let over = [Vec2::new(0.2, 0.2), Vec2::new(1.2, 0.2), Vec2::new(0.2, 1.2)];
        assert!(triangles_overlap(&a, &over));
        let apart = [Vec2::new(2.0, 2.0), Vec2::new(3.0, 2.0), Vec2::new(2.0, 3.0)];
        assert!(!triangles_overlap(&a, &apart));
    }

    #[test]
    fn spiral_ramp_is_split_so_no_chart_overlaps_itself() {
        // A helical strip rising slowly: every normal is within a few degrees of +Y, but the
        // projection onto the ground overlaps after one turn.
        let (mut p, mut idx) = (vec![], vec![]);
        let steps = 80;
        for i in 0..=steps {
            let a = i as f32 / steps as f32 * 2.0 * std::f32::consts::TAU;
            let h = i as f32 * 0.002;
            p.push(Vec3::new(a.cos() * 1.0, h, a.sin() * 1.0));
            p.push(Vec3::new(a.cos() * 2.0, h, a.sin() * 2.0));
        }
        for i in 0..steps as u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
            idx.extend([a, c, b, b, c, d]);
        }
        // Orient up.
        let n = (p[idx[1] as usize] - p[idx[0] as usize]).cross(p[idx[2] as usize] - p[idx[0] as usize]);
        if n.y < 0.0 {
            for t in idx.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
        let opts = ChartOptions { max_normal_deviation: 20f32.to_radians(), ..Default::default() };
        let charts = compute_charts(&p, &idx, None, &opts);
        let par = parameterize(&p, &idx, &charts, 10.0);
        assert!(par.overlap_splits > 0);
        for c in &par.charts {
            for i in 0..c.uvs.len() {
                for j in 0..i {
                    let (ti, tj) = (tri(&idx, c.triangles[i] as usize), tri(&idx, c.triangles[j] as usize));
                    if ti.iter().filter(|v| tj.contains(v)).count() >= 2 {
                        continue;
                    }
                    assert!(!triangles_overlap(&c.uvs[i], &c.uvs[j]));
                }
            }
        }
    }
}

//! The second stage of charting: [`parameterize`] flattens each chart of one placed copy of
//! a mesh into texel units (planar projection, or least-squares conformal maps for curved
//! charts), rotated to its smallest bounding box; a chart whose map overlaps itself is split
//! (every pair of triangles tested exactly) and a chart of pieces joined only at a vertex is
//! made separate charts.

use crate::chart::{conformal_uvs, face_normal, tri, Charts};
use glam::{Vec2, Vec3};
use std::collections::HashMap;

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
    /// Charts that came out of flattening as pieces joined only at a vertex (what the overlap
    /// split can leave) and were made separate charts: in the atlas, such pieces would share
    /// the texels around that vertex while running off in different directions on the surface.
    pub piece_splits: usize,
}

/// Flattens each chart of `charts` for the mesh copy whose world positions are `world_positions`,
/// at `texels_per_unit` texels per metre, rotated to its smallest bounding box.
pub fn parameterize(
    world_positions: &[Vec3],
    indices: &[u32],
    charts: &Charts,
    texels_per_unit: f32,
) -> Parameterization {
    let mut out = Vec::new();
    let (mut splits, mut piece_splits) = (0, 0);
    // Edges over positions, not indices: a vertex split for its normal or UV still joins.
    let weld = weld_by_position(world_positions);
    let mut queue: Vec<(Vec<u32>, bool)> =
        charts.charts.iter().map(|c| (c.triangles.clone(), c.conformal)).collect();
    while let Some((tris, conformal)) = queue.pop() {
        let (flat, rest) = flatten(world_positions, indices, &tris, texels_per_unit, conformal);
        if !rest.is_empty() {
            splits += rest.len();
            // Re-chart the offenders among themselves, planar, by edge-connected piece.
            for group in edge_connected_groups(indices, &weld, &rest) {
                queue.push((group, false));
            }
        }
        if let Some(f) = flat {
            // What the split kept may have come apart into pieces that meet at a vertex: each
            // becomes a chart of its own (flattened again alone, so it packs tightly).
            if f.triangles.len() > 1 {
                let pieces = edge_connected_groups(indices, &weld, &f.triangles);
                if pieces.len() > 1 {
                    piece_splits += pieces.len() - 1;
                    queue.extend(pieces.into_iter().map(|g| (g, conformal)));
                    continue;
                }
            }
            out.push(f);
        }
    }
    // Deterministic order: biggest first, then by first triangle.
    out.sort_by(|a, b| {
        (b.size.x * b.size.y)
            .total_cmp(&(a.size.x * a.size.y))
            .then(a.triangles[0].cmp(&b.triangles[0]))
    });
    Parameterization { charts: out, overlap_splits: splits, piece_splits }
}

/// A welded id per vertex: vertices with bit-identical positions share one.
pub(crate) fn weld_by_position(p: &[Vec3]) -> Vec<u32> {
    let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
    p.iter()
        .map(|q| {
            let key = q.to_array().map(|f| if f == 0.0 { 0 } else { f.to_bits() });
            let next = weld.len() as u32;
            *weld.entry(key).or_insert(next)
        })
        .collect()
}

/// Groups of `tris` joined wherever two share a key (union-find), sorted, so the order is
/// deterministic.
pub(crate) fn groups_sharing<K: std::hash::Hash + Eq>(
    tris: &[u32],
    keys: impl Fn(u32) -> [K; 3],
) -> Vec<Vec<u32>> {
    let mut parent: Vec<usize> = (0..tris.len()).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    let mut first: HashMap<K, usize> = HashMap::new();
    for (k, &t) in tris.iter().enumerate() {
        for key in keys(t) {
            match first.get(&key) {
                Some(&o) => {
                    let (x, y) = (find(&mut parent, k), find(&mut parent, o));
                    parent[x] = y;
                }
                None => {
                    first.insert(key, k);
                }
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

/// Groups of `tris` connected through shared edges (over welded vertices): triangles that
/// meet only at a vertex are in different groups.
pub(crate) fn edge_connected_groups(
    indices: &[u32],
    welded: &[u32],
    tris: &[u32],
) -> Vec<Vec<u32>> {
    groups_sharing(tris, |t| {
        let v = tri(indices, t as usize).map(|i| welded[i]);
        [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])].map(|(a, b)| (a.min(b), a.max(b)))
    })
}

/// Connected groups over welded (position-identical) vertices.
pub(crate) fn connected_groups_welded(
    indices: &[u32],
    welded: &[u32],
    tris: &[u32],
) -> Vec<Vec<u32>> {
    groups_sharing(tris, |t| tri(indices, t as usize).map(|i| welded[i]))
}

/// Flattens one chart, conformally or by projection onto its mean plane; returns the flat
/// chart of the triangles kept and the triangles that folded over or overlapped others (to be
/// charted again).
fn flatten(
    p: &[Vec3],
    indices: &[u32],
    tris: &[u32],
    tpu: f32,
    conformal: bool,
) -> (Option<FlatChart>, Vec<u32>) {
    let conformal =
        if conformal && tris.len() > 1 { conformal_uvs(p, indices, tris, tpu) } else { None };
    let mut uvs: Vec<[Vec2; 3]> = match conformal {
        Some(uvs) => uvs,
        None => {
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
            tris.iter().map(|&t| tri(indices, t as usize).map(|v| proj(p[v]))).collect()
        }
    };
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
    let overl = find_overlaps(&kept, &uvs, &keep);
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

pub(crate) fn bbox(it: impl Iterator<Item = Vec2>) -> (Vec2, Vec2) {
    it.fold((Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)), |(l, h), q| {
        (l.min(q), h.max(q))
    })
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
        let it: Box<dyn Iterator<Item = &Vec2>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in it {
            while h.len() >= start + 2
                && cross2(h[h.len() - 1] - h[h.len() - 2], q - h[h.len() - 2]) <= 0.0
            {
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
            let (amin, amax) = a
                .iter()
                .map(|q| q.dot(axis))
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            let (bmin, bmax) = b
                .iter()
                .map(|q| q.dot(axis))
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
            if amax <= bmin + eps || bmax <= amin + eps {
                return false;
            }
        }
    }
    true
}

/// Indices (into `tris`) of triangles that overlap an earlier triangle of the same set, with a
/// uniform grid to find candidate pairs. Every pair counts, whether it shares an edge, a vertex
/// or nothing, by the exact area of the intersection ([`crate::metrics::overlap_area`]):
/// neighbours on opposite sides of their shared edge meet in area zero, while a fan wrapped
/// past 360 degrees or a face duplicated in place does not.
pub(crate) fn find_overlaps(tris: &[u32], uvs: &[[Vec2; 3]], active: &[bool]) -> Vec<usize> {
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
                        if crate::metrics::overlap_area(&uvs[i], &uvs[j])
                            > crate::metrics::OVERLAP_EPS
                        {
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
    use crate::chart::{compute_charts, Chart, ChartId, ChartOptions};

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
    fn pieces_joined_at_a_vertex_become_separate_charts() {
        // A bowtie: two coplanar triangles meeting only at the origin, handed over as one
        // chart (as an overlap split can leave one). Packed as one, they would share the
        // texels around that vertex.
        let v = Vec3::new;
        let p = vec![
            v(0.0, 0.0, 0.0),
            v(1.0, 0.0, 0.0),
            v(1.0, 0.0, -1.0),
            v(-1.0, 0.0, 0.0),
            v(-1.0, 0.0, 1.0),
        ];
        let idx = vec![0, 1, 2, 0, 3, 4];
        let charts = Charts {
            charts: vec![Chart { triangles: vec![0, 1], conformal: false }],
            triangle_chart: vec![Some(ChartId(0)); 2],
        };
        let par = parameterize(&p, &idx, &charts, 8.0);
        assert_eq!(par.charts.len(), 2);
        assert_eq!(par.piece_splits, 1);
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
        let n = (p[idx[1] as usize] - p[idx[0] as usize])
            .cross(p[idx[2] as usize] - p[idx[0] as usize]);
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
                    let (ti, tj) =
                        (tri(&idx, c.triangles[i] as usize), tri(&idx, c.triangles[j] as usize));
                    if ti.iter().filter(|v| tj.contains(v)).count() >= 2 {
                        continue;
                    }
                    assert!(!triangles_overlap(&c.uvs[i], &c.uvs[j]));
                }
            }
        }
    }
}

//! The palette's unit: one chart of one instance, as the bake's layout placed it, with what the
//! matching needs: its triangles' world edge lengths and connectivity (congruence), a
//! barycentric lattice of sample points (light), and its texel bounding box (repacking).
//!
//! Two charts are congruent when their triangles, taken in order (ascending triangle index,
//! which is what the unwrapper emits for a chart), are congruent one by one under one corner
//! correspondence `sigma` for the whole chart (one of the six permutations of a triangle's
//! corners: a mirrored copy reverses every triangle's winding, a rotated index buffer
//! rotates them), with the same vertex sharing. Then chart A's light-map UVs are a valid
//! parameterisation of chart B with the same stretch, whatever mesh, instance, position,
//! orientation or handedness B has: B can read A's texels. This is the raster congruence
//! "up to the 8 symmetries of the grid" made exact: the UVs are A's, so the footprints are
//! the same texels, and the symmetry is carried by `sigma` (a mirror) and by the packer's
//! placement (the rotation).

use crate::lightmap::page::{bilinear, PageResult};
use glam::{Vec2, Vec3};
use lightbake_geometry::unwrap::InstanceUv;
use lightbake_scene::Instance;

/// One chart of one instance.
pub(super) struct ChartBlock {
    /// Instance index.
    pub inst: usize,
    /// Page of the bake's layout.
    pub page: usize,
    /// Triangles of the instance in this chart, ascending.
    pub tris: Vec<u32>,
    /// Per corner (`3 k + m`), the chart-local vertex number (first-appearance order).
    pub pattern: Vec<u32>,
    /// Distinct chart-local vertices.
    pub vertices: u32,
    /// Per triangle, world edge lengths `|p1 - p0|, |p2 - p1|, |p0 - p2|` (metres).
    pub edges: Vec<[f32; 3]>,
    /// Per triangle, the world unit normal of its winding.
    pub normals: Vec<Vec3>,
    /// Sample points: (position in `tris`, barycentrics), about one per texel.
    pub points: Vec<(u32, [f32; 3])>,
    /// The light map at `points` (irradiance / pi).
    pub values: Vec<Vec3>,
    /// Standard deviation of the light map's mean at `points` (luminance).
    pub stds: Vec<f32>,
    /// Per point, its group for the group-mean test: the 4 x 4 texel block of the old page it
    /// lies in, numbered densely (see [`super::matches_grouped`]).
    pub groups: Vec<u32>,
    /// Perimeter of all triangles, texels (the congruence bucket).
    pub perimeter: f32,
    /// Texel bounding box on the old page.
    pub lo: Vec2,
    /// Texel bounding box on the old page.
    pub hi: Vec2,
}

/// The six corner permutations; `SIGMAS[0]` is the identity.
pub(super) const SIGMAS: [[usize; 3]; 6] =
    [[0, 1, 2], [1, 2, 0], [2, 0, 1], [0, 2, 1], [2, 1, 0], [1, 0, 2]];

/// Every chart of every instance, in (instance, chart) order.
pub(super) fn chart_blocks(
    instances: &[Instance],
    layout: &[InstanceUv],
    pages: &[PageResult],
    texels_per_unit: f32,
) -> Vec<ChartBlock> {
    let mut out = Vec::new();
    for (i, iu) in layout.iter().enumerate() {
        let inst = &instances[i];
        let nchart = iu.triangle_chart.iter().flatten().map(|c| *c as usize + 1).max().unwrap_or(0);
        let mut tris: Vec<Vec<u32>> = vec![Vec::new(); nchart];
        for (t, c) in iu.triangle_chart.iter().enumerate() {
            if let Some(c) = c {
                tris[*c as usize].push(t as u32);
            }
        }
        for t in tris.into_iter().filter(|t| !t.is_empty()) {
            out.push(block(i, inst, iu, &pages[iu.page], t, texels_per_unit));
        }
    }
    out
}

fn block(
    inst_index: usize,
    inst: &Instance,
    iu: &InstanceUv,
    page: &PageResult,
    tris: Vec<u32>,
    tpu: f32,
) -> ChartBlock {
    let mut local: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
    let mut pattern = Vec::with_capacity(tris.len() * 3);
    let mut edges = Vec::with_capacity(tris.len());
    let mut normals = Vec::with_capacity(tris.len());
    let mut points = Vec::new();
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    let mut perimeter = 0.0;
    for (k, &t) in tris.iter().enumerate() {
        let t = t as usize;
        let p = [0, 1, 2].map(|m| inst.positions[inst.indices[3 * t + m] as usize]);
        let e = [(p[1] - p[0]).length(), (p[2] - p[1]).length(), (p[0] - p[2]).length()];
        perimeter += (e[0] + e[1] + e[2]) * tpu;
        edges.push(e);
        normals.push((p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero());
        let uv = [0, 1, 2].map(|m| iu.uv_texels[iu.indices[3 * t + m] as usize]);
        for m in 0..3 {
            let next = local.len() as u32;
            pattern.push(*local.entry(iu.indices[3 * t + m]).or_insert(next));
            lo = lo.min(uv[m]);
            hi = hi.max(uv[m]);
        }
        // A barycentric lattice with about one point per texel, inset from the edges; the
        // set of points is symmetric under corner permutations, so a congruent chart read
        // through `sigma` samples the same surface points.
        let len =
            (uv[1] - uv[0]).length().max((uv[2] - uv[1]).length()).max((uv[0] - uv[2]).length());
        let n = (len.ceil() as usize).clamp(1, 64);
        for a in 0..=n {
            for b in 0..=(n - a) {
                let (b1, b2) = (a as f32 / n as f32, b as f32 / n as f32);
                points.push((k as u32, [1.0 - b1 - b2, b1, b2].map(|x| x * 0.98 + 0.02 / 3.0)));
            }
        }
    }
    let mut c = ChartBlock {
        inst: inst_index,
        page: iu.page,
        tris,
        pattern,
        vertices: local.len() as u32,
        edges,
        normals,
        points,
        values: Vec::new(),
        stds: Vec::new(),
        groups: Vec::new(),
        perimeter,
        lo,
        hi,
    };
    c.values = sample(&c, &c.points, iu, page, 0);
    let mut ids: std::collections::HashMap<(i32, i32), u32> = std::collections::HashMap::new();
    c.groups = uvs(&c, &c.points, iu, 0)
        .iter()
        .map(|q| {
            let next = ids.len() as u32;
            *ids.entry(((q.x / 4.0).floor() as i32, (q.y / 4.0).floor() as i32)).or_insert(next)
        })
        .collect();
    c.stds = sample_std(&c, iu, page);
    c
}

/// Chart `c`'s own UV (old page texels) at sample point `q` (a triangle's position in the
/// chart and barycentrics), its corners permuted by `SIGMAS[sigma]` (corner `m` of this chart
/// weighs `b[sigma[m]]`).
fn point_uv(c: &ChartBlock, iu: &InstanceUv, q: (u32, [f32; 3]), sigma: usize) -> Vec2 {
    let t = c.tris[q.0 as usize] as usize;
    let s = SIGMAS[sigma];
    (0..3).map(|m| iu.uv_texels[iu.indices[3 * t + m] as usize] * q.1[s[m]]).sum()
}

/// The light map of chart `c` at `points` (of `c` or of a chart congruent to it) read through
/// `sigma`.
pub(super) fn sample(
    c: &ChartBlock,
    points: &[(u32, [f32; 3])],
    iu: &InstanceUv,
    page: &PageResult,
    sigma: usize,
) -> Vec<Vec3> {
    points
        .iter()
        .map(|&q| bilinear(&page.value, page.width, page.height, point_uv(c, iu, q, sigma)))
        .collect()
}

/// The old page's UV of chart `c` at `points` through `sigma`.
pub(super) fn uvs(
    c: &ChartBlock,
    points: &[(u32, [f32; 3])],
    iu: &InstanceUv,
    sigma: usize,
) -> Vec<Vec2> {
    points.iter().map(|&q| point_uv(c, iu, q, sigma)).collect()
}

fn sample_std(c: &ChartBlock, iu: &InstanceUv, page: &PageResult) -> Vec<f32> {
    c.points
        .iter()
        .map(|&q| {
            let taps = crate::lightmap::page::bilinear_taps(
                page.width,
                page.height,
                point_uv(c, iu, q, 0),
            );
            taps.iter().map(|&(i, w)| page.variance[i as usize] * w).sum::<f32>().max(0.0).sqrt()
        })
        .collect()
}

/// The corner correspondences under which chart `b` is congruent to chart `a` (see the module
/// docs), first found first: edge lengths within 0.1% plus a twentieth of a texel, the same
/// vertex sharing and, when `same_normals` (world-space directional planes), the same world
/// normals.
pub(super) fn congruent(
    a: &ChartBlock,
    b: &ChartBlock,
    texels_per_unit: f32,
    same_normals: bool,
) -> Option<usize> {
    if a.tris.len() != b.tris.len() || a.vertices != b.vertices || a.page != b.page {
        return None;
    }
    let slack = 0.05 / texels_per_unit;
    let close = |x: f32, y: f32| (x - y).abs() <= 1e-3 * x.max(y) + slack;
    // Edge m of `b` joins its corners m and m+1; under sigma they are `a`'s corners s[m] and
    // s[m+1], whose edge is `a`'s edge starting at whichever of them precedes the other.
    let edge = |e: &[f32; 3], i: usize, j: usize| if (i + 1) % 3 == j { e[i] } else { e[j] };
    'sigma: for (si, s) in SIGMAS.iter().enumerate() {
        let mut map = vec![u32::MAX; a.vertices as usize];
        for k in 0..a.tris.len() {
            for m in 0..3 {
                if !close(b.edges[k][m], edge(&a.edges[k], s[m], s[(m + 1) % 3])) {
                    continue 'sigma;
                }
                let (vb, va) = (b.pattern[3 * k + m] as usize, a.pattern[3 * k + s[m]]);
                if map[vb] == u32::MAX {
                    map[vb] = va;
                } else if map[vb] != va {
                    continue 'sigma;
                }
            }
            if same_normals && a.normals[k].dot(b.normals[k]) < 0.9999 {
                continue 'sigma;
            }
        }
        // `map` is a function from b's vertices to a's; with equal counts and every corner
        // consistent it is a bijection unless two of b's vertices land on one of a's.
        let mut seen = vec![false; a.vertices as usize];
        for &v in &map {
            if v == u32::MAX || std::mem::replace(&mut seen[v as usize], true) {
                continue 'sigma;
            }
        }
        return Some(si);
    }
    None
}

//! A palette of light maps reused within a tolerance (the lecture's last advice), at the level
//! of charts: any chart of any mesh or instance may stand for any congruent chart on the same
//! page whose light agrees ([`charts`] says what congruent means: triangle by triangle, under
//! one corner correspondence, so mirrored and rotated copies, separate meshes of the same
//! geometry and repeated parts inside one mesh all count).
//!
//! Each chart is sampled on a barycentric lattice of its triangles at about one point per
//! texel. Candidates are bucketed by page, triangle and vertex counts, perimeter (2% bins) and
//! mean light (tolerance-wide bins), neighbouring bins included, so the exact checks run only
//! within buckets. The exact check compares every sample:
//! `|a - b| <= T max(|b|, floor) + 2 sigma`, with `floor` a fraction of the scene's mean so
//! that near-black texels do not block merging, and `sigma` the Monte Carlo noise of the
//! difference (from both charts' variance estimates), since two noisy bakes of the same light
//! differ by their noise alone. A chart uniform within the tolerance becomes a constant cell
//! (2x2 texels), which uniform charts of about the same light share. A kept chart whose light
//! a copy at a half, a quarter, ... of the bake's density reproduces within the same test is
//! stored at that density ([`reduce`]): smooth light that is not uniform (walls under the sky)
//! is most of a real interior's texels, and congruent charts there rarely see the same light.
//! The kept charts and the cells of each page are repacked onto a new page ([`repack`]), every
//! texel array copied or filtered, so the atlas shrinks and the noise data stay true.
//! `max_error` and `mean_change` are measured on the result: every chart's sample points read
//! through its new UVs on the new page against what it baked, noise included.
//!
//! A merged chart reads exactly its model's texels (its UVs are the model's), so no texel is
//! shared by two charts' bilinear footprints unless they are the same light. With directional
//! planes (world-space) a chart stands only for charts facing the same way, and cells are not
//! shared.
//!
//! Not supported: a chart reusing a congruent part of a larger chart; merging across pages
//! (each page is deduplicated on its own, so an instance keeps its one page); reduced density
//! with directional planes (only the value would be checked). Seams are stitched before the
//! palette and, by the bake, again after it (a copy, a cell or a reduced chart meets its
//! neighbour within the tolerance, not exactly): [`DedupStats::seams`].

mod charts;
mod reduce;
mod repack;

use crate::lightmap::page::PageResult;
use crate::SolverError;
use charts::{chart_blocks, congruent, SIGMAS};
use glam::{UVec2, Vec2, Vec3};
use lightbake_geometry::unwrap::{UnwrapOptions, Unwrapped};
use lightbake_scene::Scene;
use repack::{cell_centre, repack_page, summary, Cell};
use std::collections::HashMap;

/// The fewest texels a reduced chart keeps along its longest side (below that a constant cell
/// is the better reduction, and the uniform test decides it).
const MIN_REDUCED_TEXELS: f32 = 2.0;

/// Results of [`dedup`], as recorded in `report.json`'s `dedup` object.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DedupStats {
    /// Instances with light maps before.
    pub blocks_before: usize,
    /// Instances that still own texels after (at least one kept chart): the others read only
    /// other instances' charts and constant cells.
    pub blocks_after: usize,
    /// Constant cells after (each shared by one or more uniform charts).
    pub constants: usize,
    /// Charts before.
    pub charts_before: usize,
    /// Distinct charts after: kept charts plus constant cells.
    pub charts_after: usize,
    /// Charts that read another chart's texels.
    pub charts_shared: usize,
    /// Charts that became (or joined) constant cells.
    pub charts_constant: usize,
    /// Kept charts stored at a lower density (`1/2`, `1/4`, ... of the bake's) because that
    /// reproduces their light within the tolerance ([`reduce`]).
    pub charts_reduced: usize,
    /// Covered texels before.
    pub texels_before: usize,
    /// Covered texels after.
    pub texels_after: usize,
    /// Page bytes before (RGB f32).
    pub bytes_before: u64,
    /// Page bytes after.
    pub bytes_after: u64,
    /// Largest relative difference at one sample point between what a chart reads after and
    /// what it baked itself, noise included (a noisy texel standing for its noisy twin differs
    /// by both noises: this is not bounded by the tolerance, the noise-free part is).
    pub max_error: f32,
    /// The mean change: sum over every chart's sample points of `|after - before|` over the
    /// sum of `before` (max channel), noise included; kept charts contribute zero (their
    /// texels are copied).
    pub mean_change: f32,
    /// Pages left as they were because their kept charts did not repack onto one page.
    pub pages_unchanged: usize,
    /// Seam stitching run again on the repacked pages (the bake's, when stitching is on):
    /// the mismatch the palette left and what is left after. `max_error` and `mean_change`
    /// describe the pages before this.
    pub seams: Option<crate::lightmap::seams::SeamStats>,
    /// Per page of the result, per texel: how much surface reads it, in texels of the bake's
    /// density (1 for a texel of one kept chart, about `f^2` for a chart stored at `1/f`,
    /// more where copies or constant cells share it; at least 1): the weights of the
    /// re-stitch's soft constraint ([`crate::lightmap::seams::stitch_weighted`]). Not in the report.
    #[serde(skip)]
    pub texel_weights: Vec<Vec<f32>>,
    /// Per page of the result, per texel: whether the palette changed what reads it (texels
    /// of copies' models, of cells and of reduced charts; a kept chart that nobody else reads
    /// has its stitched texels copied as they were). The re-stitch solves only the seams
    /// that touch these. Not in the report.
    #[serde(skip)]
    pub texel_changed: Vec<Vec<bool>>,
}

/// Whether block `a` may stand for block `b`: every sample within `tol` of `b` (relative, with
/// an absolute `floor`).
pub fn matches(a: &[Vec3], b: &[Vec3], tol: f32, floor: f32) -> bool {
    matches_noisy(a, b, &[], tol, floor)
}

/// [`matches`] with a noise allowance: `noise[k]` is the standard deviation of the difference
/// at sample k (from both bakes' own variance estimates); two blocks that differ only by their
/// Monte Carlo noise are the same block, so twice that is allowed on top of the tolerance.
pub fn matches_noisy(a: &[Vec3], b: &[Vec3], noise: &[f32], tol: f32, floor: f32) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).enumerate().all(|(k, (x, y))| {
            (*x - *y).abs().max_element()
                <= tol * y.max_element().max(floor) + 2.0 * noise.get(k).copied().unwrap_or(0.0)
        })
}

/// [`matches_noisy`], and the same test on the means of groups of samples (`group[k]` numbers
/// sample k's group; the palette groups a chart's samples by 4 x 4 texel blocks) and on the
/// mean of them all. A
/// sample's own allowance of two standard deviations lets through a light that differs
/// everywhere by one (a gradient or an offset the noise hides sample by sample, which the
/// render would show); over a group of `m` samples (about one a texel) the noise of the mean
/// falls as `1 / sqrt(m)`, so the group test sees it. The texels' errors are treated as
/// independent; after the denoiser they are correlated, so the group allowance is then too
/// small and the test errs towards keeping charts apart.
pub fn matches_grouped(
    a: &[Vec3],
    b: &[Vec3],
    noise: &[f32],
    group: &[u32],
    tol: f32,
    floor: f32,
) -> bool {
    if !matches_noisy(a, b, noise, tol, floor) || group.len() != a.len() {
        return false;
    }
    let n = group.iter().map(|g| *g as usize + 1).max().unwrap_or(0);
    // Per group: summed difference, summed reference, summed variance, count.
    let mut acc = vec![(Vec3::ZERO, 0.0f32, 0.0f32, 0u32); n];
    for k in 0..a.len() {
        let g = &mut acc[group[k] as usize];
        g.0 += a[k] - b[k];
        g.1 += b[k].max_element().max(floor);
        let s = noise.get(k).copied().unwrap_or(0.0);
        g.2 += s * s;
        g.3 += 1;
    }
    let all = acc.iter().fold((Vec3::ZERO, 0.0f32, 0.0f32, 0u32), |s, g| {
        (s.0 + g.0, s.1 + g.1, s.2 + g.2, s.3 + g.3)
    });
    acc.iter()
        .chain(std::iter::once(&all))
        .all(|&(d, r, v, m)| m == 0 || d.abs().max_element() <= tol * r + 2.0 * v.sqrt())
}

/// Relative error of `a` standing for `b` (the largest over samples).
pub fn error(a: &[Vec3], b: &[Vec3], floor: f32) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).abs().max_element() / y.max_element().max(floor))
        .fold(0.0, f32::max)
}

/// Whether a block is uniform within the tolerance (ignoring noise); returns its mean if so.
pub fn uniform(a: &[Vec3], tol: f32, floor: f32) -> Option<Vec3> {
    if a.is_empty() {
        return None;
    }
    let mean = a.iter().copied().sum::<Vec3>() / a.len() as f32;
    let m = vec![mean; a.len()];
    (a.iter()
        .zip(&m)
        .all(|(x, y)| (*x - *y).abs().max_element() <= tol * x.max_element().max(floor)))
    .then_some(mean)
}

/// What the palette decided for one chart.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Role {
    /// Keeps its texels (repacked).
    Keep,
    /// Reads chart `of`'s texels, its corner m standing for `of`'s corner `SIGMAS[sigma][m]`.
    Copy { of: usize, sigma: usize },
    /// Reads a constant cell.
    Constant(usize),
}

/// Deduplicates a bake's light maps in place at the chart level (module docs); returns the
/// statistics. Every page stays one page (the instance -> page map is unchanged); a page whose
/// kept charts do not repack onto one page is left as it was.
pub fn dedup(
    scene: &Scene,
    layout: &mut Unwrapped,
    old_pages: &mut Vec<PageResult>,
    unwrap_opts: &UnwrapOptions,
    tol: f32,
) -> Result<DedupStats, SolverError> {
    let tpu = layout.texels_per_unit;
    let texels_before: usize =
        old_pages.iter().map(|p| p.covered.iter().filter(|c| **c).count()).sum();
    let bytes_before: u64 = old_pages.iter().map(|p| p.width as u64 * p.height as u64 * 12).sum();
    let charts = chart_blocks(&scene.instances, &layout.instances, old_pages, tpu);
    let all: Vec<f32> =
        charts.iter().flat_map(|c| c.values.iter().map(|v| v.max_element())).collect();
    let floor = 0.01 * all.iter().sum::<f32>() / all.len().max(1) as f32;
    let directional = old_pages.iter().any(|p| p.directional.is_some());
    let light_bin = |m: f32| ((m.max(floor)).ln() / (1.0 + tol).ln()).floor() as i64;
    let mean = |v: &[Vec3]| v.iter().copied().sum::<Vec3>() / v.len().max(1) as f32;
    let mut role = vec![Role::Keep; charts.len()];
    let mut cells: Vec<Cell> = Vec::new();
    // Kept charts by (page, triangles, vertices, perimeter bin, light bin); cells by (page, light bin).
    let mut buckets: HashMap<(usize, usize, u32, i64, i64), Vec<usize>> = HashMap::new();
    let mut cell_buckets: HashMap<(usize, i64), Vec<usize>> = HashMap::new();
    for b in 0..charts.len() {
        let cb = &charts[b];
        if cb.values.is_empty() {
            continue;
        }
        let m = mean(&cb.values);
        let lb = light_bin(m.max_element());
        let iu_b = &layout.instances[cb.inst];
        if matches_grouped(&vec![m; cb.values.len()], &cb.values, &cb.stds, &cb.groups, tol, floor)
        {
            // Uniform: join a cell of about the same light, else open one. Cells carry one set
            // of directional planes, so with planes every uniform chart has its own.
            let uvs = charts::uvs(cb, &cb.points, iu_b, 0);
            let noise = summary(&old_pages[cb.page], &uvs);
            let found = (!directional)
                .then(|| {
                    [0i64, -1, 1].iter().find_map(|dk| {
                        cell_buckets.get(&(cb.page, lb + dk))?.iter().copied().find(|&c| {
                            matches_grouped(
                                &vec![cells[c].value; cb.values.len()],
                                &cb.values,
                                &cb.stds,
                                &cb.groups,
                                tol,
                                floor,
                            )
                        })
                    })
                })
                .flatten();
            let c = match found {
                Some(c) => {
                    cells[c].noise.add(&noise);
                    c
                }
                None => {
                    cells.push(Cell { page: cb.page, value: m, noise });
                    cell_buckets.entry((cb.page, lb)).or_default().push(cells.len() - 1);
                    cells.len() - 1
                }
            };
            role[b] = Role::Constant(c);
            continue;
        }
        let pbin = (cb.perimeter.max(1e-6).ln() / 1.02f32.ln()).floor() as i64;
        let mut found = None;
        'search: for dp in [0i64, -1, 1] {
            for dl in [0i64, -1, 1, -2, 2] {
                let Some(list) =
                    buckets.get(&(cb.page, cb.tris.len(), cb.vertices, pbin + dp, lb + dl))
                else {
                    continue;
                };
                for &a in list {
                    let ca = &charts[a];
                    let Some(sigma) = congruent(ca, cb, tpu, directional) else { continue };
                    // b read at a's points through sigma: the same surface points.
                    let vb = if sigma == 0 && ca.points.len() == cb.points.len() {
                        cb.values.clone()
                    } else {
                        charts::sample(cb, &ca.points, iu_b, &old_pages[cb.page], sigma)
                    };
                    let sb: Vec<f32> = if sigma == 0 && ca.points.len() == cb.points.len() {
                        cb.stds.clone()
                    } else {
                        vec![cb.stds.iter().sum::<f32>() / cb.stds.len().max(1) as f32; vb.len()]
                    };
                    let noise: Vec<f32> =
                        ca.stds.iter().zip(&sb).map(|(x, y)| (x * x + y * y).sqrt()).collect();
                    if matches_grouped(&ca.values, &vb, &noise, &ca.groups, tol, floor) {
                        found = Some((a, sigma));
                        break 'search;
                    }
                }
            }
        }
        match found {
            Some((a, sigma)) => role[b] = Role::Copy { of: a, sigma },
            None => {
                buckets.entry((cb.page, cb.tris.len(), cb.vertices, pbin, lb)).or_default().push(b)
            }
        }
    }
    // Reduced density for the kept charts whose light allows it, checked against the chart's
    // own light and that of every chart that reads it (through its correspondence), so a
    // copy's error is still the tolerance, not twice it. Not with directional planes (only
    // the value is checked).
    let mut reduced: Vec<Option<reduce::Reduced>> = (0..charts.len()).map(|_| None).collect();
    if !directional {
        let mut readers: Vec<Vec<(usize, usize)>> = vec![Vec::new(); charts.len()];
        for (b, r) in role.iter().enumerate() {
            if let Role::Copy { of, sigma } = *r {
                readers[of].push((b, sigma));
            }
        }
        for a in 0..charts.len() {
            let ca = &charts[a];
            if role[a] != Role::Keep || ca.values.is_empty() {
                continue;
            }
            let iu_a = &layout.instances[ca.inst];
            let uv_a = charts::uvs(ca, &ca.points, iu_a, 0);
            // What the chart and each reader baked at the chart's points, with the noise of a
            // difference from it.
            let mut targets: Vec<(Vec<Vec3>, Vec<f32>)> =
                vec![(ca.values.clone(), ca.stds.clone())];
            for &(b, sigma) in &readers[a] {
                let cb = &charts[b];
                let vb = charts::sample(
                    cb,
                    &ca.points,
                    &layout.instances[cb.inst],
                    &old_pages[cb.page],
                    sigma,
                );
                let sb = cb.stds.iter().sum::<f32>() / cb.stds.len().max(1) as f32;
                targets.push((vb, ca.stds.iter().map(|x| (x * x + sb * sb).sqrt()).collect()));
            }
            let extent = (ca.hi - ca.lo).max_element();
            for f in reduce::FACTORS {
                if extent < MIN_REDUCED_TEXELS * f as f32 {
                    break;
                }
                let r = reduce::reduce(ca, iu_a, &old_pages[ca.page], f);
                let v: Vec<Vec3> = uv_a.iter().map(|u| r.read(*u)).collect();
                if !targets.iter().all(|(t, s)| matches_grouped(&v, t, s, &ca.groups, tol, floor)) {
                    break;
                }
                reduced[a] = Some(r);
            }
        }
    }
    let charts_before = charts.len();
    let charts_shared = role.iter().filter(|r| matches!(r, Role::Copy { .. })).count();
    let charts_constant = role.iter().filter(|r| matches!(r, Role::Constant(_))).count();
    let blocks_before =
        layout.instances.iter().filter(|iu| iu.triangle_chart.iter().any(Option::is_some)).count();
    if charts_shared + charts_constant == 0 && reduced.iter().all(Option::is_none) {
        // Nothing to share: keep the layout as it is.
        let k = charts_before;
        return Ok(DedupStats {
            blocks_before,
            blocks_after: blocks_before,
            charts_before: k,
            charts_after: k,
            texels_before,
            texels_after: texels_before,
            bytes_before,
            bytes_after: bytes_before,
            ..Default::default()
        });
    }
    // Repack each page.
    // Per instance, its new light-map UVs (page texels), written chart by chart below.
    let mut new_uv: Vec<Vec<Vec2>> =
        layout.instances.iter().map(|iu| iu.uv_texels.clone()).collect();
    let mut pages = Vec::with_capacity(old_pages.len());
    let mut placed_of: Vec<Option<repack::Placed>> = vec![None; charts.len()];
    let mut cell_at: Vec<Option<lightbake_geometry::pack::Placement>> = vec![None; cells.len()];
    let mut pages_unchanged = 0;
    for (pi, old) in old_pages.iter().enumerate() {
        let kept: Vec<usize> =
            (0..charts.len()).filter(|&c| charts[c].page == pi && role[c] == Role::Keep).collect();
        let page_cells: Vec<usize> = (0..cells.len()).filter(|&c| cells[c].page == pi).collect();
        let refs: Vec<&Cell> = page_cells.iter().map(|&c| &cells[c]).collect();
        match repack_page(
            old,
            &charts,
            &kept,
            &reduced,
            &refs,
            &layout.instances,
            &unwrap_opts.pack,
        ) {
            Some((page, placed, at)) => {
                for (k, &c) in kept.iter().enumerate() {
                    placed_of[c] = Some(placed[k]);
                }
                for (k, &c) in page_cells.iter().enumerate() {
                    cell_at[c] = Some(at[k]);
                }
                pages.push(page);
            }
            None => {
                // Left as it was: every chart of the page keeps its texels and UVs.
                pages_unchanged += 1;
                for c in 0..charts.len() {
                    if charts[c].page == pi {
                        role[c] = Role::Keep;
                        reduced[c] = None;
                    }
                }
                pages.push(old.clone());
            }
        }
    }
    // New UVs, chart by chart (vertices are split per chart, so no vertex is written twice).
    for (b, cb) in charts.iter().enumerate() {
        let iu = &layout.instances[cb.inst];
        let out = &mut new_uv[cb.inst];
        for (k, &t) in cb.tris.iter().enumerate() {
            for m in 0..3 {
                let v = iu.indices[3 * t as usize + m] as usize;
                out[v] = match role[b] {
                    Role::Keep => match &placed_of[b] {
                        Some(p) => p.map(iu.uv_texels[v]),
                        None => iu.uv_texels[v],
                    },
                    Role::Copy { of, sigma } => {
                        let a = &charts[of];
                        let ia = &layout.instances[a.inst];
                        let va = ia.indices[3 * a.tris[k] as usize + SIGMAS[sigma][m]] as usize;
                        placed_of[of].map_or(ia.uv_texels[va], |p| p.map(ia.uv_texels[va]))
                    }
                    Role::Constant(c) => cell_at[c].map_or(iu.uv_texels[v], |p| cell_centre(&p)),
                };
            }
        }
    }
    // What every chart reads after, through its new UVs on the new page, against what it baked
    // itself: the mean change and the largest error, measured on the output (not on the
    // decisions), so copies, cells, reductions and the repack's copying are all in it.
    let (mut change, mut reference, mut max_error) = (0.0f64, 0.0f64, 0.0f32);
    for cb in &charts {
        let iu = &layout.instances[cb.inst];
        let p = &pages[cb.page];
        let after: Vec<Vec3> = cb
            .points
            .iter()
            .map(|&(k, bary)| {
                let t = cb.tris[k as usize] as usize;
                let uv: Vec2 =
                    (0..3).map(|m| new_uv[cb.inst][iu.indices[3 * t + m] as usize] * bary[m]).sum();
                crate::lightmap::page::bilinear(&p.value, p.width, p.height, uv)
            })
            .collect();
        for (a, b) in after.iter().zip(&cb.values) {
            change += (*a - *b).abs().max_element() as f64;
            reference += b.max_element() as f64;
        }
        let e = error(&after, &cb.values, floor);
        max_error = max_error.max(e);
    }
    // How much surface reads each new texel: each chart spreads its old texel count over the
    // new texels its triangles touch.
    let mut texel_weights: Vec<Vec<f32>> = pages.iter().map(|p| vec![0.0; p.value.len()]).collect();
    let mut texel_changed: Vec<Vec<bool>> =
        pages.iter().map(|p| vec![false; p.value.len()]).collect();
    let read_by_others: std::collections::HashSet<usize> = role
        .iter()
        .filter_map(|r| if let Role::Copy { of, .. } = r { Some(*of) } else { None })
        .collect();
    for (b, cb) in charts.iter().enumerate() {
        let changed = role[b] != Role::Keep || reduced[b].is_some() || read_by_others.contains(&b);
        let iu = &layout.instances[cb.inst];
        let (op, np) = (&old_pages[cb.page], &pages[cb.page]);
        let mut old_touched = std::collections::HashSet::new();
        let mut new_touched = std::collections::HashSet::new();
        for &t in &cb.tris {
            let corner = |uv: &[Vec2], m: usize| uv[iu.indices[3 * t as usize + m] as usize];
            let q_old = [0, 1, 2].map(|m| corner(&iu.uv_texels, m));
            let q_new = [0, 1, 2].map(|m| corner(&new_uv[cb.inst], m));
            lightbake_geometry::metrics::touched_texels(&q_old, op.width, op.height, |x, y| {
                old_touched.insert((x, y));
            });
            lightbake_geometry::metrics::touched_texels(&q_new, np.width, np.height, |x, y| {
                new_touched.insert(y * np.width + x);
            });
        }
        let share = old_touched.len() as f32 / new_touched.len().max(1) as f32;
        for i in new_touched {
            texel_weights[cb.page][i as usize] += share;
            texel_changed[cb.page][i as usize] |= changed;
        }
    }
    for w in texel_weights.iter_mut().flatten() {
        *w = w.max(1.0);
    }
    let kept_owner: std::collections::HashSet<usize> =
        (0..charts.len()).filter(|&c| role[c] == Role::Keep).map(|c| charts[c].inst).collect();
    let used_cells: std::collections::HashSet<usize> = role
        .iter()
        .filter_map(|r| if let Role::Constant(c) = r { Some(*c) } else { None })
        .collect();
    let kept_count = role.iter().filter(|r| **r == Role::Keep).count();
    for (iu, e) in layout.instances.iter_mut().zip(new_uv) {
        let size = pages[iu.page].width.max(1) as f32;
        let size = Vec2::new(size, pages[iu.page].height.max(1) as f32);
        iu.uv = e.iter().map(|q| *q / size).collect();
        iu.uv_texels = e;
    }
    let texels_after: usize = pages.iter().map(|p| p.covered.iter().filter(|c| **c).count()).sum();
    let bytes_after: u64 = pages.iter().map(|p| p.width as u64 * p.height as u64 * 12).sum();
    let stats = DedupStats {
        blocks_before,
        blocks_after: kept_owner.len(),
        constants: used_cells.len(),
        charts_before,
        charts_after: kept_count + used_cells.len(),
        charts_shared: role.iter().filter(|r| matches!(r, Role::Copy { .. })).count(),
        charts_constant: role.iter().filter(|r| matches!(r, Role::Constant(_))).count(),
        charts_reduced: reduced.iter().filter(|r| r.is_some()).count(),
        texels_before,
        texels_after,
        bytes_before,
        bytes_after,
        max_error,
        mean_change: if reference > 0.0 { (change / reference) as f32 } else { 0.0 },
        pages_unchanged,
        seams: None,
        texel_weights,
        texel_changed,
    };
    layout.pages = pages.iter().map(|p| UVec2::new(p.width, p.height)).collect();
    layout.chart_count = stats.charts_after;
    *old_pages = pages;
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_merge_one_step_merges_two_steps_do_not() {
        let tol = 0.05;
        let b: Vec<Vec3> = (0..50).map(|i| Vec3::splat(0.2 + 0.01 * i as f32)).collect();
        assert!(matches(&b, &b, tol, 0.001), "identical blocks merge");
        // One tolerance step apart (just under T relative).
        let one: Vec<Vec3> = b.iter().map(|v| *v * (1.0 + 0.99 * tol)).collect();
        assert!(matches(&one, &b, tol, 0.001));
        let two: Vec<Vec3> = b.iter().map(|v| *v * (1.0 + 2.0 * tol)).collect();
        assert!(!matches(&two, &b, tol, 0.001));
        // Near-black texels are held to the floor instead of their own tiny value.
        let dark = vec![Vec3::splat(1e-6); 10];
        let dark2 = vec![Vec3::splat(5e-6); 10];
        assert!(matches(&dark2, &dark, tol, 0.001));
    }

    #[test]
    fn a_uniform_block_becomes_a_constant() {
        let b: Vec<Vec3> = (0..30).map(|i| Vec3::splat(1.0 + 0.001 * (i % 3) as f32)).collect();
        let c = uniform(&b, 0.01, 1e-3).expect("uniform within 1%");
        assert!((c.x - 1.001).abs() < 1e-3);
        let ramp: Vec<Vec3> = (0..30).map(|i| Vec3::splat(1.0 + 0.1 * i as f32)).collect();
        assert!(uniform(&ramp, 0.01, 1e-3).is_none());
    }
}

//! Seam stitching: where one surface edge lies on two charts (a UV seam of one mesh, or two
//! meshes that share an edge), the light map read bilinearly on either side of it should give
//! the same light, or users see a line. After denoising and dilation, the texels under every
//! seam are solved for in least squares (Iwanicki 2013, "Lighting technology of The Last of
//! Us"; the method of `ands/seamoptimizer`):
//!
//! `min_x sum_seam-samples (bilerp_1(x) - bilerp_2(x))^2 + lambda sum_texels (x - x_0)^2`,
//!
//! with the texels' own values `x_0` as the soft constraint, per colour channel. The normal
//! equations `(A^T A + lambda I) x = lambda x_0` are sparse and positive definite; `sprs-ldl`
//! solves them (one factorisation, three right-hand sides).
//!
//! Which edges are seams: two triangles share an edge by world position (to a millionth of the
//! scene's size), their light-map UVs along it differ (or they lie on different pages), and
//! their shading normals at both ends agree within [`SeamOptions::max_normal_angle`]. A hard
//! edge (a box's corner, a wall meeting the floor) is not stitched: the irradiance really
//! differs across it.
//!
//! Two passes, so that page shards still merge into the single bake byte for byte: first
//! every page's own seams, each page a function of its own texels (a shard can do it alone);
//! then, where seams cross pages, [`stitch_across_pages`] solves again over the texels the
//! cross-page seam samples read (and the same-page samples that share a texel with them),
//! from the first pass's values. `lightbake merge` runs that second pass on the shards' pages,
//! read back from their (lossless, 32-bit) EXRs, with the edges the shards wrote.

use crate::lightmap::page::{bilinear, bilinear_taps, luminance, PageResult};
use crate::trace::surface::BakeScene;
use crate::SolverError;
use glam::{Vec2, Vec3};
use rustc_hash::FxHashMap;
use sprs::TriMat;
use sprs_ldl::Ldl;

/// Stitching settings; every field has a default.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SeamOptions {
    /// Weight of each texel's own value against the seam terms (default 0.1, seamoptimizer's
    /// usual value: the seams close almost fully while no texel moves further than its
    /// neighbours across the seam ask).
    pub lambda: f32,
    /// Largest angle between the two sides' shading normals at an edge's ends for it to count
    /// as one smooth surface, degrees (default 30).
    pub max_normal_angle: f32,
    /// Seam samples per texel of seam length (default 3).
    pub samples_per_texel: f32,
}

impl Default for SeamOptions {
    fn default() -> Self {
        SeamOptions { lambda: 0.1, max_normal_angle: 30.0, samples_per_texel: 3.0 }
    }
}

/// One seam edge: the pages of its two sides and the light-map UVs (texels) of its two ends
/// on either side.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeamEdge {
    /// The pages of side one and side two (the same page for most seams).
    pub pages: [u32; 2],
    /// Side one's UVs at the edge's two ends, texels.
    pub side1: [Vec2; 2],
    /// Side two's UVs at the same two ends.
    pub side2: [Vec2; 2],
}

/// What stitching did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SeamStats {
    /// Seam edges found.
    pub edges: usize,
    /// Seam samples (bilinear lookups compared on both sides).
    pub samples: usize,
    /// Texels solved for (one solved in both passes counts twice).
    pub texels: usize,
    /// Mean |luminance difference| between the two sides over the mean luminance, over every
    /// seam sample, before stitching.
    pub mismatch_before: f64,
    /// The same after stitching.
    pub mismatch_after: f64,
    /// Of `edges`, those whose two sides lie on different pages (stitched by the second pass,
    /// see the module docs; a page shard leaves them to `lightbake merge`).
    pub cross_page_edges: usize,
    /// `mismatch_before` over the samples of the cross-page edges alone (0 where none).
    pub cross_page_mismatch_before: f64,
    /// `mismatch_after` over the samples of the cross-page edges alone.
    pub cross_page_mismatch_after: f64,
}

/// The seam edges of a bake scene (see the module docs for which edges count), those on one
/// page first, in a fixed order.
pub fn find_seams(s: &BakeScene, o: &SeamOptions) -> Vec<SeamEdge> {
    let quantum = (s.extent.max(1e-30) * 1e-6) as f64;
    let q = |p: Vec3| -> (i64, i64, i64) {
        let k = |x: f32| (x as f64 / quantum).round() as i64;
        (k(p.x), k(p.y), k(p.z))
    };
    // Edge key (the two ends, ordered) -> (triangle, corner at the key's first end, corner at
    // its second end).
    let mut edges: FxHashMap<((i64, i64, i64), (i64, i64, i64)), Vec<(u32, usize, usize)>> =
        FxHashMap::default();
    for (t, d) in s.tris.iter().enumerate() {
        if d.lm.is_none() || !(d.area > 0.0) {
            continue;
        }
        let p = &s.bvh.triangles[t];
        for k in 0..3 {
            let (i, j) = (k, (k + 1) % 3);
            let (a, b) = (q(p[i]), q(p[j]));
            if a == b {
                continue;
            }
            let entry = if a < b { ((a, b), (i, j)) } else { ((b, a), (j, i)) };
            edges.entry(entry.0).or_default().push((t as u32, entry.1 .0, entry.1 .1));
        }
    }
    let cos_max = o.max_normal_angle.to_radians().cos();
    let mut out: Vec<SeamEdge> = Vec::new();
    for list in edges.values() {
        // Only manifold edges: a fin of three or more faces has no one "other side".
        let [(t1, a1, b1), (t2, a2, b2)] = list[..] else { continue };
        let (d1, d2) = (&s.tris[t1 as usize], &s.tris[t2 as usize]);
        let (Some((p1, uv1)), Some((p2, uv2))) = (d1.lm, d2.lm) else { continue };
        // A triangle the unwrap left out of every chart (degenerate, or a sliver it could not
        // chart) has all its light-map UVs at the origin: no texels of its own to agree.
        let uv_area = |u: &[Vec2; 3]| (u[1] - u[0]).perp_dot(u[2] - u[0]).abs();
        if !(uv_area(&uv1) > 0.0) || !(uv_area(&uv2) > 0.0) {
            continue;
        }
        let side1 = [uv1[a1], uv1[b1]];
        let side2 = [uv2[a2], uv2[b2]];
        if p1 == p2 && side1[0].distance(side2[0]) < 1e-3 && side1[1].distance(side2[1]) < 1e-3 {
            continue; // the same UVs: bilinear reads already agree
        }
        if d1.ns[a1].dot(d2.ns[a2]) < cos_max || d1.ns[b1].dot(d2.ns[b2]) < cos_max {
            continue; // a hard edge
        }
        out.push(SeamEdge { pages: [p1, p2], side1, side2 });
    }
    // The hash map's order is not the scene's: sort for a deterministic system, same-page
    // edges first.
    out.sort_by(|a, b| {
        let k = |e: &SeamEdge| {
            [
                (e.pages[0] != e.pages[1]) as u32 as f32,
                e.pages[0] as f32,
                e.pages[1] as f32,
                e.side1[0].x,
                e.side1[0].y,
                e.side1[1].x,
                e.side1[1].y,
                e.side2[0].x,
                e.side2[0].y,
                e.side2[1].x,
                e.side2[1].y,
            ]
        };
        k(a).partial_cmp(&k(b)).unwrap_or(std::cmp::Ordering::Equal)
    });
    out
}

impl SeamEdge {
    /// Whether the two sides lie on different pages.
    pub fn crosses_pages(&self) -> bool {
        self.pages[0] != self.pages[1]
    }
}

/// One seam sample: the page and UV (texels) of each side.
type Sample = ([u32; 2], Vec2, Vec2);

/// The seam samples of `edges`.
fn seam_samples(edges: &[SeamEdge], o: &SeamOptions) -> Vec<Sample> {
    let mut out = Vec::new();
    for e in edges {
        let len = e.side1[0].distance(e.side1[1]).max(e.side2[0].distance(e.side2[1]));
        let n = ((len * o.samples_per_texel).ceil() as usize).clamp(2, 1 << 16);
        for k in 0..n {
            let t = (k as f32 + 0.5) / n as f32;
            out.push((e.pages, e.side1[0].lerp(e.side1[1], t), e.side2[0].lerp(e.side2[1], t)));
        }
    }
    out
}

/// Mean |difference| over mean of the bilinear luminance on the two sides of every sample.
fn mismatch(pages: &[PageResult], samples: &[Sample]) -> f64 {
    let (mut d, mut m) = (0.0f64, 0.0f64);
    let read = |p: u32, uv: Vec2| {
        let pg = &pages[p as usize];
        luminance(bilinear(&pg.value, pg.width, pg.height, uv)) as f64
    };
    for &(p, a, b) in samples {
        let (la, lb) = (read(p[0], a), read(p[1], b));
        d += (la - lb).abs();
        m += 0.5 * (la + lb);
    }
    if m > 0.0 {
        d / m
    } else {
        0.0
    }
}

/// Stitches the seams of dilated pages in place, both passes (see the module docs); returns
/// the mismatch before and after. With `across_pages` false only the first pass runs (a page
/// shard, which has no other page's texels): its cross-page edges are left to
/// [`stitch_across_pages`] in `lightbake merge`.
pub fn stitch(
    pages: &mut [PageResult],
    edges: &[SeamEdge],
    o: &SeamOptions,
    across_pages: bool,
) -> Result<SeamStats, SolverError> {
    let all = seam_samples(edges, o);
    let before = mismatch(pages, &all);
    let cross: Vec<SeamEdge> = edges.iter().filter(|e| e.crosses_pages()).copied().collect();
    let cross_samples = seam_samples(&cross, o);
    let cross_before = mismatch(pages, &cross_samples);
    let same: Vec<SeamEdge> = edges.iter().filter(|e| !e.crosses_pages()).copied().collect();
    let mut st = stitch_weighted(pages, &same, o, None, None)?;
    if across_pages {
        st.texels += stitch_across_pages(pages, edges, o)?.texels;
    }
    st.edges = edges.len();
    st.samples = all.len();
    st.mismatch_before = before;
    st.mismatch_after = mismatch(pages, &all);
    st.cross_page_edges = cross.len();
    st.cross_page_mismatch_before = cross_before;
    st.cross_page_mismatch_after = mismatch(pages, &cross_samples);
    Ok(st)
}

/// The second pass (see the module docs): solves again, from the pages as they are, over the
/// texels that the samples of `edges` crossing pages read, with every sample of `edges` that
/// reads one of them. Nothing changes where no edge crosses pages.
pub fn stitch_across_pages(
    pages: &mut [PageResult],
    edges: &[SeamEdge],
    o: &SeamOptions,
) -> Result<SeamStats, SolverError> {
    let mut marked: Vec<Vec<bool>> = pages.iter().map(|p| vec![false; p.value.len()]).collect();
    let cross: Vec<SeamEdge> = edges.iter().filter(|e| e.crosses_pages()).copied().collect();
    for &(p, a, b) in &seam_samples(&cross, o) {
        for (page, uv) in [(p[0], a), (p[1], b)] {
            let pg = &pages[page as usize];
            for (t, w) in bilinear_taps(pg.width, pg.height, uv) {
                if w > 0.0 {
                    marked[page as usize][t as usize] = true;
                }
            }
        }
    }
    let cross_samples = seam_samples(&cross, o);
    let cross_before = mismatch(pages, &cross_samples);
    let mut st = if cross.is_empty() {
        let m = mismatch(pages, &seam_samples(edges, o));
        SeamStats {
            edges: edges.len(),
            mismatch_before: m,
            mismatch_after: m,
            ..Default::default()
        }
    } else {
        stitch_weighted(pages, edges, o, None, Some(&marked))?
    };
    st.cross_page_edges = cross.len();
    st.cross_page_mismatch_before = cross_before;
    st.cross_page_mismatch_after = mismatch(pages, &cross_samples);
    Ok(st)
}

/// [`stitch`] with a weight per texel on its soft constraint (`lambda w`; `weights[page]
/// [texel]`, 1 where absent, at least 1): how much surface reads the texel, in texels of the
/// bake's density. After the palette a texel of a chart stored at 1/4 of the density stands for 16,
/// a constant cell's for every texel of the charts that share it: moving it to close one
/// seam would move all of that light, so the finer side moves instead. With `only`, the seam
/// samples none of whose texels is marked there are left out of the solve (pages stitched
/// before, where only the marked texels changed since); the mismatch is still reported over
/// every sample.
pub fn stitch_weighted(
    pages: &mut [PageResult],
    edges: &[SeamEdge],
    o: &SeamOptions,
    weights: Option<&[Vec<f32>]>,
    only: Option<&[Vec<bool>]>,
) -> Result<SeamStats, SolverError> {
    let all = seam_samples(edges, o);
    let before = mismatch(pages, &all);
    let marked = |p: u32, uv: Vec2| {
        let pg = &pages[p as usize];
        bilinear_taps(pg.width, pg.height, uv).iter().any(|&(t, w)| {
            w > 0.0
                && only.is_some_and(|m| {
                    m.get(p as usize).and_then(|m| m.get(t as usize)).copied().unwrap_or(false)
                })
        })
    };
    let samples: Vec<Sample> = match only {
        None => all.clone(),
        Some(_) => {
            all.iter().copied().filter(|&(p, a, b)| marked(p[0], a) || marked(p[1], b)).collect()
        }
    };
    // Variables: every texel a seam sample reads, numbered in order of first use.
    let mut index: FxHashMap<(u32, u32), usize> = FxHashMap::default();
    let mut vars: Vec<(u32, u32)> = Vec::new();
    let mut rows: Vec<Vec<(usize, f64)>> = Vec::with_capacity(samples.len());
    for &(pp, a, b) in &samples {
        let mut row: Vec<(usize, f64)> = Vec::with_capacity(8);
        for (p, uv, sign) in [(pp[0], a, 1.0f64), (pp[1], b, -1.0)] {
            let pg = &pages[p as usize];
            for (texel, w) in bilinear_taps(pg.width, pg.height, uv) {
                if w == 0.0 {
                    continue;
                }
                let v = *index.entry((p, texel)).or_insert_with(|| {
                    vars.push((p, texel));
                    vars.len() - 1
                });
                row.push((v, sign * w as f64));
            }
        }
        rows.push(row);
    }
    let n = vars.len();
    if n == 0 {
        return Ok(SeamStats {
            edges: edges.len(),
            samples: all.len(),
            texels: 0,
            mismatch_before: before,
            mismatch_after: before,
            ..Default::default()
        });
    }
    let lambda = o.lambda as f64;
    let texel_w = |p: u32, t: u32| -> f64 {
        weights
            .and_then(|w| w.get(p as usize)?.get(t as usize).copied())
            .map_or(1.0, |w| w.max(1.0) as f64)
    };
    let prior: Vec<f64> = vars.iter().map(|&(p, t)| lambda * texel_w(p, t)).collect();
    // Seam samples all weigh 1, texels their area: a seam between two coarse sides closes only
    // part way (2.1% -> 1.1% in the palette's test of two floors at 1/16), since moving a
    // texel that stands for 256 would shift the light of a large part of either chart (weighing
    // the samples by the seam length they stand for closed it to 0.2% but moved the inside of
    // the palette's test Ls by 2.3% on average, against 0.3%).
    let row_w: Vec<f64> = vec![1.0; rows.len()];
    let mut ata = TriMat::new((n, n));
    for (i, l) in prior.iter().enumerate() {
        ata.add_triplet(i, i, *l);
    }
    for (row, rw) in rows.iter().zip(&row_w) {
        for &(i, wi) in row {
            for &(j, wj) in row {
                ata.add_triplet(i, j, rw * wi * wj);
            }
        }
    }
    let csc: sprs::CsMat<f64> = ata.to_csc();
    let ldl = Ldl::new()
        .fill_in_reduction(sprs::FillInReduction::ReverseCuthillMcKee)
        .check_symmetry(sprs::SymmetryCheck::DontCheckSymmetry)
        .numeric(csc.view())
        .map_err(|e| {
            SolverError::Unsupported(format!(
                "seam stitching: the seam system could not be factorised ({e:?})"
            ))
        })?;
    let mut solved = vec![Vec3::ZERO; n];
    for c in 0..3 {
        let rhs: Vec<f64> = vars
            .iter()
            .zip(&prior)
            .map(|(&(p, t), l)| l * pages[p as usize].value[t as usize][c] as f64)
            .collect();
        let x: Vec<f64> = ldl.solve(&rhs);
        for (v, xi) in solved.iter_mut().zip(&x) {
            // Least squares can undershoot below zero next to a bright seam: light is never
            // negative.
            v[c] = (*xi as f32).max(0.0);
        }
    }
    for (&(p, t), v) in vars.iter().zip(&solved) {
        if v.is_finite() {
            pages[p as usize].value[t as usize] = *v;
        }
    }
    Ok(SeamStats {
        edges: edges.len(),
        samples: all.len(),
        texels: n,
        mismatch_before: before,
        mismatch_after: mismatch(pages, &all),
        ..Default::default()
    })
}

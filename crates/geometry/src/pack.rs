//! Packing charts onto atlas pages by their texel footprints, not their bounding boxes (as
//! xatlas does): each chart's footprint (every texel its triangles touch, grown by `padding`
//! texels) is placed at the lowest, then leftmost, position where it overlaps nothing already
//! placed, trying both 90-degree orientations. Round or L-shaped charts thus nest into each
//! other's corners. Candidate positions of a whole row are tested at once on 64-bit words: with
//! each footprint row reduced to its span `[a, b)`, the columns `x` where it would hit an
//! occupied texel are the occupied set shifted by `a..b`, a union computed by doubling shifts.
//! Rows whose longest free run is shorter than the footprint's row are skipped. Several pages
//! are opened when one is full; charts of one group (an instance) always share a page so that a
//! primitive needs one light-map texture.

use crate::GeometryError;
use glam::{UVec2, Vec2};

/// Options of [`pack_charts`]; every field has a default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackOptions {
    /// Empty texels between the footprints of two charts, and at page borders (default 2:
    /// enough for bilinear filtering and one ring of dilation on each side).
    pub padding: u32,
    /// Largest page width and height, texels (default 1024).
    pub max_atlas_size: u32,
}

impl Default for PackOptions {
    fn default() -> Self {
        PackOptions { padding: 2, max_atlas_size: 1024 }
    }
}

/// Where one chart went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Page index.
    pub page: usize,
    /// Texel offset added to the (possibly rotated) chart UVs.
    pub offset: Vec2,
    /// Whether the chart was rotated by 90 degrees: `(x, y) -> (h - y, x)`.
    pub rotated: bool,
}

impl Placement {
    /// Maps a chart-local UV (texels) of a chart of `size` to page texels.
    pub fn apply(&self, uv: Vec2, size: Vec2) -> Vec2 {
        let q = if self.rotated { Vec2::new(size.y - uv.y, uv.x) } else { uv };
        q + self.offset
    }
}

/// The packed atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct Atlas {
    /// Page sizes, texels.
    pub pages: Vec<UVec2>,
    /// One placement per input chart, in input order.
    pub placements: Vec<Placement>,
}

/// A chart's shape for packing: its size and its UV triangles, in texels from its bounding
/// box's corner (as [`crate::chart::FlatChart`] gives them).
#[derive(Clone, Copy, Debug)]
pub struct ChartShape<'a> {
    /// Bounding-box size, texels.
    pub size: Vec2,
    /// Triangles, texels.
    pub uvs: &'a [[Vec2; 3]],
}

/// Footprint rows: for each row, the span `[a, b)` of texels touched (already grown by the
/// padding), or `None` for an empty row.
struct Footprint {
    w: u32,
    h: u32,
    /// Spans grown by the padding: tested against what is placed.
    rows: Vec<Option<(u32, u32)>>,
    /// Spans of the touched texels themselves: what is marked as placed. Testing grown
    /// against ungrown keeps any two charts at least `padding` texels apart.
    core: Vec<Option<(u32, u32)>>,
}

/// The chart is placed with its bounding box's corner at `(X + 0.5, Y + 0.5)` for integer
/// `X, Y`, rotated or not, so the footprint is the same at every integer position.
fn footprint(shape: &ChartShape, rotated: bool, pad: u32) -> Footprint {
    let size = if rotated { Vec2::new(shape.size.y, shape.size.x) } else { shape.size };
    let w0 = (size.x + 0.5).ceil() as u32 + 1;
    let h0 = (size.y + 0.5).ceil() as u32 + 1;
    let pl = Placement { page: 0, offset: Vec2::splat(0.5), rotated };
    let mut spans: Vec<Option<(u32, u32)>> = vec![None; h0 as usize];
    for t in shape.uvs {
        let q = t.map(|p| pl.apply(p, shape.size));
        crate::metrics::touched_texels(&q, w0, h0, |x, y| {
            let s = &mut spans[y as usize];
            *s = Some(match *s {
                None => (x, x + 1),
                Some((a, b)) => (a.min(x), b.max(x + 1)),
            });
        });
    }
    // Grow by the padding: left/right by `pad` columns and up/down by `pad` rows; the
    // footprint grid gains `pad` on every side, so it starts at (-pad, -pad) of the chart's.
    let (w, h) = (w0 + 2 * pad, h0 + 2 * pad);
    let mut rows: Vec<Option<(u32, u32)>> = vec![None; h as usize];
    let mut core: Vec<Option<(u32, u32)>> = vec![None; h as usize];
    for (y, s) in spans.iter().enumerate() {
        core[y + pad as usize] = s.map(|(a, b)| (a + pad, b + pad));
        let Some((a, b)) = *s else { continue };
        for dy in 0..=2 * pad as usize {
            let r = &mut rows[y + dy];
            *r = Some(match *r {
                None => (a, b + 2 * pad),
                Some((c, d)) => (c.min(a), d.max(b + 2 * pad)),
            });
        }
    }
    Footprint { w, h, rows, core }
}

/// A page's occupancy, one bit per texel.
struct Bitmap {
    width: u32,
    height: u32,
    words: usize,
    bits: Vec<u64>,
    /// Longest run of free texels in each row (an upper bound, refreshed after placements).
    free_run: Vec<u32>,
    /// Per row, the covers computed for it so far ([`cover`], by span length): a row changes
    /// only when a chart is placed on it, so every later search reuses them. Cleared by
    /// `set_span`.
    covers: Vec<std::sync::Mutex<Vec<(u32, Box<[u64]>)>>>,
}

impl Bitmap {
    fn new(width: u32, height: u32) -> Self {
        let words = (width as usize).div_ceil(64);
        Bitmap {
            width,
            height,
            words,
            bits: vec![0; words * height as usize],
            free_run: vec![width; height as usize],
            covers: (0..height).map(|_| Default::default()).collect(),
        }
    }
    fn row(&self, y: u32) -> &[u64] {
        &self.bits[y as usize * self.words..(y as usize + 1) * self.words]
    }
    fn set_span(&mut self, y: u32, a: u32, b: u32) {
        let base = y as usize * self.words;
        for x in a..b.min(self.width) {
            self.bits[base + (x / 64) as usize] |= 1u64 << (x % 64);
        }
        // Recompute the row's longest free run.
        let mut best = 0;
        let mut run = 0;
        for x in 0..self.width {
            if self.bits[base + (x / 64) as usize] >> (x % 64) & 1 == 0 {
                run += 1;
                best = best.max(run);
            } else {
                run = 0;
            }
        }
        self.free_run[y as usize] = best;
        self.covers[y as usize].get_mut().unwrap_or_else(|e| e.into_inner()).clear();
    }
    /// `out |= cover(row y, len) >> a`: the columns x where a span [a, a + len) placed at x
    /// would touch an occupied texel of row `y`.
    fn or_blocked(&self, y: u32, a: u32, len: u32, out: &mut [u64]) {
        let occ = self.row(y);
        if occ.iter().all(|w| *w == 0) {
            return;
        }
        let mut cache = self.covers[y as usize].lock().unwrap_or_else(|e| e.into_inner());
        let k = match cache.iter().position(|(l, _)| *l == len) {
            Some(k) => k,
            None => {
                let mut c = vec![0u64; occ.len()].into_boxed_slice();
                cover(occ, len, &mut c);
                cache.push((len, c));
                cache.len() - 1
            }
        };
        or_shifted(out, &cache[k].1, a);
    }
}

/// Word `i` of the bitset `v` shifted down by `ws` words and `bs` bits (bit j moves to j - k).
fn shifted_word(v: &[u64], i: usize, ws: usize, bs: u32) -> u64 {
    let j = i + ws;
    let mut x = v.get(j).map_or(0, |w| w >> bs);
    if bs > 0 && j + 1 < v.len() {
        x |= v[j + 1] << (64 - bs);
    }
    x
}

/// `out |= src >> k` over a bitset of `n` words (bit i of src moves to bit i - k).
fn or_shifted(out: &mut [u64], src: &[u64], k: u32) {
    let (ws, bs) = ((k / 64) as usize, k % 64);
    for (i, o) in out.iter_mut().enumerate().take(src.len().saturating_sub(ws)) {
        *o |= shifted_word(src, i, ws, bs);
    }
}

/// `v |= v >> k` in place. Safe in ascending order: word i reads words i + k/64 and the one
/// after, which are not yet written.
fn or_shifted_in_place(v: &mut [u64], k: u32) {
    let (ws, bs) = ((k / 64) as usize, k % 64);
    for i in 0..v.len().saturating_sub(ws) {
        let x = shifted_word(v, i, ws, bs);
        v[i] |= x;
    }
}

/// `out = occ | occ >> 1 | ... | occ >> (len - 1)`: the columns x where a span of `len`
/// texels starting at x would touch an occupied bit of `occ` (by doubling).
fn cover(occ: &[u64], len: u32, out: &mut [u64]) {
    out.copy_from_slice(occ);
    let mut covered = 1u32;
    while covered < len {
        let step = covered.min(len - covered);
        or_shifted_in_place(out, step);
        covered += step;
    }
}

/// The leftmost feasible column of a footprint at row `y`, if any.
fn feasible_at(bm: &Bitmap, fp: &Footprint, y: u32, bad: &mut [u64]) -> Option<u32> {
    let max_x = bm.width - fp.w;
    for (r, s) in fp.rows.iter().enumerate() {
        if let Some((a, b)) = s {
            if bm.free_run[y as usize + r] < b - a {
                return None;
            }
        }
    }
    bad.iter_mut().for_each(|w| *w = 0);
    // Words wholly at or below max_x, and the mask of the last, partial one.
    let whole = ((max_x + 1) / 64) as usize;
    let rem = (max_x + 1) % 64;
    let last_mask = if rem == 0 { 0 } else { (1u64 << rem) - 1 };
    for (r, s) in fp.rows.iter().enumerate() {
        let Some((a, b)) = *s else { continue };
        bm.or_blocked(y + r as u32, a, b - a, bad);
        // Stop early when every column up to max_x is blocked.
        if bad[..whole].iter().all(|w| *w == u64::MAX)
            && (last_mask == 0 || bad[whole] & last_mask == last_mask)
        {
            return None;
        }
    }
    for (wi, w) in bad.iter().enumerate() {
        let free = !w;
        if free != 0 {
            let x = wi as u32 * 64 + free.trailing_zeros();
            return (x <= max_x).then_some(x);
        }
    }
    None
}

/// Lowest-then-leftmost position for a footprint at or above row `from`, if any. Rows are
/// tested in parallel; `find_first` keeps the answer independent of the thread count.
fn find(bm: &Bitmap, fp: &Footprint, from: u32) -> Option<(u32, u32)> {
    use rayon::prelude::*;
    if fp.w > bm.width || fp.h > bm.height || from > bm.height - fp.h {
        return None;
    }
    let words = bm.words;
    (from..(bm.height - fp.h + 1))
        .into_par_iter()
        .with_min_len(16)
        .map_init(|| vec![0u64; words], |bad, y| feasible_at(bm, fp, y, bad).map(|x| (x, y)))
        .find_first(Option::is_some)
        .flatten()
}

/// Packs charts; `group[i]` is the group of chart i (charts of one group share a page).
/// Fails only if a chart cannot fit an empty page.
pub fn pack_charts(
    shapes: &[ChartShape],
    group: &[usize],
    opts: &PackOptions,
) -> Result<Atlas, GeometryError> {
    let pad = opts.padding;
    let max = opts.max_atlas_size.max(8);
    let fps: Vec<[Footprint; 2]> =
        shapes.iter().map(|s| [footprint(s, false, pad), footprint(s, true, pad)]).collect();
    for (i, f) in fps.iter().enumerate() {
        if !shapes[i].size.is_finite() || f.iter().all(|f| f.w > max || f.h > max) {
            return Err(GeometryError::ChartTooLarge {
                chart: i,
                size: shapes[i].size,
                max_atlas_size: max,
            });
        }
    }
    let area = |i: usize| fps[i][0].rows.iter().flatten().map(|(a, b)| (b - a) as f64).sum::<f64>();
    let total: f64 = (0..shapes.len()).map(area).sum();
    let widest = fps.iter().map(|f| f[0].w.min(f[1].w)).max().unwrap_or(1);
    let width = ((total * 1.1).sqrt().ceil() as u32)
        .max(widest)
        .div_ceil(4)
        .saturating_mul(4)
        .clamp(widest.min(max), max);

    let ngroups = group.iter().copied().max().map_or(0, |g| g + 1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); ngroups];
    for (i, &g) in group.iter().enumerate() {
        members[g].push(i);
    }
    let mut placements =
        vec![Placement { page: 0, offset: Vec2::ZERO, rotated: false }; shapes.len()];
    let mut pages: Vec<UVec2> = Vec::new();
    let mut remaining: Vec<usize> = (0..ngroups).filter(|&g| !members[g].is_empty()).collect();
    while !remaining.is_empty() {
        let mut on_page: Vec<usize> = Vec::new();
        let mut next = Vec::new();
        let mut used = 0.0;
        let cap = width as f64 * max as f64 * 0.9;
        for &g in &remaining {
            let a: f64 = members[g].iter().map(|&i| area(i)).sum();
            if on_page.is_empty() || used + a <= cap {
                on_page.push(g);
                used += a;
            } else {
                next.push(g);
            }
        }
        loop {
            match best_page(shapes, &fps, &members, &on_page, width, widest, max) {
                Some((placed, w, h)) => {
                    let page = pages.len();
                    for (i, off, rot) in placed {
                        placements[i] = Placement { page, offset: off, rotated: rot };
                    }
                    pages.push(UVec2::new(w, h));
                    break;
                }
                None => {
                    if on_page.len() == 1 {
                        let c = members[on_page[0]][0];
                        return Err(GeometryError::ChartTooLarge {
                            chart: c,
                            size: shapes[c].size,
                            max_atlas_size: max,
                        });
                    }
                    let g = on_page.pop().unwrap();
                    next.insert(0, g);
                }
            }
        }
        remaining = next;
    }
    Ok(Atlas { pages, placements })
}

type Placed = Vec<(usize, Vec2, bool)>;

/// Packs a page at several widths around `width` (in parallel) and keeps the one with the
/// smallest area: with few, large charts the page's aspect matters more than any placement.
/// Ties go to the narrower width, so the result does not depend on scheduling.
fn best_page(
    shapes: &[ChartShape],
    fps: &[[Footprint; 2]],
    members: &[Vec<usize>],
    groups: &[usize],
    width: u32,
    widest: u32,
    max: u32,
) -> Option<(Placed, u32, u32)> {
    use rayon::prelude::*;
    let charts: usize = groups.iter().map(|&g| members[g].len()).sum();
    // Many small charts pack to nearly the same density at any width; few large ones do not.
    let factors: &[f64] = if charts > 2000 {
        &[1.0]
    } else if charts > 200 {
        &[0.9, 1.0, 1.15]
    } else {
        &[0.8, 0.87, 0.93, 1.0, 1.07, 1.15, 1.25, 1.4]
    };
    let mut widths: Vec<u32> = factors
        .iter()
        .map(|f| {
            ((width as f64 * f).round() as u32)
                .div_ceil(4)
                .saturating_mul(4)
                .clamp(widest.min(max), max)
        })
        .collect();
    widths.sort_unstable();
    widths.dedup();
    let tried: Vec<Option<(Placed, u32, u32)>> =
        widths.par_iter().map(|&w| try_page(shapes, fps, members, groups, w, max)).collect();
    tried.into_iter().flatten().min_by_key(|(_, w, h)| (*w as u64 * *h as u64, *w))
}

fn try_page(
    shapes: &[ChartShape],
    fps: &[[Footprint; 2]],
    members: &[Vec<usize>],
    groups: &[usize],
    width: u32,
    max: u32,
) -> Option<(Placed, u32, u32)> {
    let mut charts: Vec<usize> = groups.iter().flat_map(|&g| members[g].iter().copied()).collect();
    // Largest footprints first, ties by index for determinism.
    charts.sort_by(|&a, &b| {
        let (ha, hb) = (fps[a][0].h.min(fps[a][0].w), fps[b][0].h.min(fps[b][0].w));
        hb.cmp(&ha)
            .then(fps[b][0].w.max(fps[b][0].h).cmp(&fps[a][0].w.max(fps[a][0].h)))
            .then(a.cmp(&b))
    });
    let mut bm = Bitmap::new(width, max);
    let mut placed = Vec::with_capacity(charts.len());
    // Occupancy only grows, so an identical footprint can never fit below the row where the
    // last one went: start its search there.
    let mut hint: std::collections::HashMap<(u32, u32, Vec<Option<(u32, u32)>>), u32> =
        std::collections::HashMap::new();
    let (mut used_w, mut used_h) = (0u32, 0u32);
    for i in charts {
        let key = |f: &Footprint| (f.w, f.h, f.rows.clone());
        let (k0, k1) = (key(&fps[i][0]), key(&fps[i][1]));
        let a = find(&bm, &fps[i][0], hint.get(&k0).copied().unwrap_or(0)).map(|p| (p, false));
        let b = find(&bm, &fps[i][1], hint.get(&k1).copied().unwrap_or(0)).map(|p| (p, true));
        let ((x, y), rot) = match (a, b) {
            (Some(a), Some(b)) => {
                if (b.0 .1, b.0 .0) < (a.0 .1, a.0 .0) {
                    b
                } else {
                    a
                }
            }
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => return None,
        };
        let fp = &fps[i][rot as usize];
        hint.insert(if rot { k1 } else { k0 }, y);
        for (r, s) in fp.core.iter().enumerate() {
            if let Some((a, b)) = s {
                bm.set_span(y + r as u32, x + a, x + b);
            }
        }
        used_w = used_w.max(x + fp.w);
        used_h = used_h.max(y + fp.h);
        // The footprint grid starts `pad` texels before the chart's own grid.
        let pad = (fp.w
            - ((if rot { shapes[i].size.y } else { shapes[i].size.x } + 0.5).ceil() as u32 + 1))
            / 2;
        let off = Vec2::new((x + pad) as f32 + 0.5, (y + pad) as f32 + 0.5);
        placed.push((i, off, rot));
    }
    Some((placed, used_w.div_ceil(4) * 4, used_h.div_ceil(4) * 4))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn touched_texels_of_different_charts_stay_padding_apart() {
        // Right triangles and full rectangles of many sizes, on a small page limit so several
        // pages are needed.
        let sizes: Vec<Vec2> = (0..200)
            .map(|i| Vec2::new(3.0 + (i * 7 % 23) as f32 * 1.37, 2.0 + (i * 5 % 17) as f32 * 0.91))
            .collect();
        let group: Vec<usize> = (0..200).map(|i| i / 3).collect();
        let opts = PackOptions { padding: 2, max_atlas_size: 128 };
        let tris: Vec<Vec<[Vec2; 3]>> = sizes
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let mut t = vec![[Vec2::ZERO, Vec2::new(s.x, 0.0), *s]];
                if i % 2 == 0 {
                    t.push([Vec2::ZERO, *s, Vec2::new(0.0, s.y)]);
                }
                t
            })
            .collect();
        let shapes: Vec<ChartShape> =
            sizes.iter().zip(&tris).map(|(s, t)| ChartShape { size: *s, uvs: t }).collect();
        let atlas = pack_charts(&shapes, &group, &opts).unwrap();
        assert!(atlas.pages.len() > 1, "forced onto several pages");
        let mut owner: std::collections::HashMap<(usize, i64, i64), usize> =
            std::collections::HashMap::new();
        for (i, (sh, p)) in shapes.iter().zip(&atlas.placements).enumerate() {
            let page = atlas.pages[p.page];
            for t in sh.uvs {
                let q = t.map(|v| p.apply(v, sh.size));
                crate::metrics::touched_texels(&q, page.x, page.y, |x, y| {
                    owner.insert((p.page, x as i64, y as i64), i);
                });
                // Every corner lies inside its page.
                for v in q {
                    assert!(
                        v.x >= 0.0 && v.y >= 0.0 && v.x <= page.x as f32 && v.y <= page.y as f32,
                        "chart {i} outside its page"
                    );
                }
            }
        }
        for (&(pg, x, y), &i) in &owner {
            for dy in -2..=2 {
                for dx in -2..=2 {
                    if let Some(&j) = owner.get(&(pg, x + dx, y + dy)) {
                        assert!(
                            j == i || dx.abs() >= 2 || dy.abs() >= 2,
                            "charts {i} and {j} closer than the padding"
                        );
                    }
                }
            }
        }
        for g in 0..group.iter().max().unwrap() + 1 {
            let pages: std::collections::HashSet<usize> =
                (0..200).filter(|&i| group[i] == g).map(|i| atlas.placements[i].page).collect();
            assert_eq!(pages.len(), 1);
        }
    }

    #[test]
    fn a_chart_larger_than_a_page_is_an_error() {
        let s = Vec2::new(2000.0, 10.0);
        let t = [[Vec2::ZERO, Vec2::new(s.x, 0.0), s]];
        let e = pack_charts(&[ChartShape { size: s, uvs: &t }], &[0], &PackOptions::default());
        assert!(matches!(e, Err(GeometryError::ChartTooLarge { .. })));
    }
}

//! Packing charts onto atlas pages: a skyline packer (bottom-left rule, each chart tried in
//! both 90-degree orientations), with `padding` texels between the texel footprints of any two
//! charts, and several pages when one is full. Charts of one group (an instance) always share a
//! page so that a primitive needs one light-map texture.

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

/// The footprint of a chart of `size`: the texels it can touch wherever its origin falls in a
/// texel, plus the padding.
fn footprint(size: Vec2, pad: u32) -> (u32, u32) {
    ((size.x.ceil() as u32 + 1) + pad, (size.y.ceil() as u32 + 1) + pad)
}

struct Skyline {
    width: u32,
    max_height: u32,
    /// (x, width, y) segments covering [0, width).
    segs: Vec<(u32, u32, u32)>,
}

impl Skyline {
    fn new(width: u32, max_height: u32, pad: u32) -> Self {
        Skyline { width, max_height, segs: vec![(pad, width - pad, pad)] }
    }
    /// Best (top, x, y) for a w x h rect, bottom-left rule.
    fn find(&self, w: u32, h: u32) -> Option<(u32, u32, u32)> {
        let mut best: Option<(u32, u32, u32)> = None;
        for i in 0..self.segs.len() {
            let x = self.segs[i].0;
            if x + w > self.width {
                break;
            }
            let mut y = 0;
            let mut reach = 0;
            let mut j = i;
            while reach < w && j < self.segs.len() {
                y = y.max(self.segs[j].2);
                reach += self.segs[j].1;
                j += 1;
            }
            if reach < w || y + h > self.max_height {
                continue;
            }
            let cand = (y + h, x, y);
            if best.is_none_or(|b| (cand.0, cand.1) < (b.0, b.1)) {
                best = Some(cand);
            }
        }
        best
    }
    fn place(&mut self, x: u32, y: u32, w: u32, h: u32) {
        let mut out = Vec::with_capacity(self.segs.len() + 2);
        for &(sx, sw, sy) in &self.segs {
            if sx < x {
                out.push((sx, (sx + sw).min(x) - sx, sy));
            }
        }
        out.push((x, w, y + h));
        for &(sx, sw, sy) in &self.segs {
            let e = sx + sw;
            if e > x + w {
                let s = sx.max(x + w);
                out.push((s, e - s, sy));
            }
        }
        // Merge equal neighbours.
        let mut merged: Vec<(u32, u32, u32)> = Vec::with_capacity(out.len());
        for s in out {
            if let Some(l) = merged.last_mut() {
                if l.2 == s.2 && l.0 + l.1 == s.0 {
                    l.1 += s.1;
                    continue;
                }
            }
            merged.push(s);
        }
        self.segs = merged;
    }
    fn height(&self) -> u32 {
        self.segs.iter().map(|s| s.2).max().unwrap_or(0)
    }
}

/// Packs charts of the given sizes (texels); `group[i]` is the group of chart i (charts of one
/// group share a page). Fails only if a single chart cannot fit a page.
pub fn pack_charts(sizes: &[Vec2], group: &[usize], opts: &PackOptions) -> Result<Atlas, GeometryError> {
    let pad = opts.padding;
    let max = opts.max_atlas_size.max(8);
    for (i, s) in sizes.iter().enumerate() {
        let (w, h) = footprint(*s, pad);
        if w.min(h) + pad > max || w.max(h) + pad > max || !s.is_finite() {
            return Err(GeometryError::ChartTooLarge { chart: i, size: *s, max_atlas_size: max });
        }
    }
    let total: f64 = sizes.iter().map(|s| {
        let (w, h) = footprint(*s, pad);
        w as f64 * h as f64
    }).sum();
    let widest = sizes.iter().map(|s| footprint(*s, pad).0.min(footprint(*s, pad).1)).max().unwrap_or(1) + 2 * pad;
    let width = (((total * 1.15).sqrt().ceil() as u32).max(widest).div_ceil(4) * 4).min(max).max(widest.min(max));

    // Groups in order of first appearance; each group's charts tallest first.
    let ngroups = group.iter().copied().max().map_or(0, |g| g + 1);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); ngroups];
    for (i, &g) in group.iter().enumerate() {
        members[g].push(i);
    }
    let mut placements = vec![Placement { page: 0, offset: Vec2::ZERO, rotated: false }; sizes.len()];
    let mut pages: Vec<UVec2> = Vec::new();
    let mut remaining: Vec<usize> = (0..ngroups).filter(|&g| !members[g].is_empty()).collect();
    while !remaining.is_empty() {
        // Try to put as many whole groups as fit on one new page, packing all their charts
        // tallest first (better than group by group).
        let mut on_page: Vec<usize> = Vec::new();
        let mut next = Vec::new();
        let mut area = 0.0;
        let cap = width as f64 * max as f64 * 0.85;
        for &g in &remaining {
            let a: f64 = members[g].iter().map(|&i| {
                let (w, h) = footprint(sizes[i], pad);
                w as f64 * h as f64
            }).sum();
            if on_page.is_empty() || area + a <= cap {
                on_page.push(g);
                area += a;
            } else {
                next.push(g);
            }
        }
        loop {
            match try_page(sizes, &members, &on_page, width, max, pad) {
                Some((placed, h)) => {
                    let page = pages.len();
                    for (i, off, rot) in placed {
                        placements[i] = Placement { page, offset: off, rotated: rot };
                    }
                    pages.push(UVec2::new(width, (h + pad).div_ceil(4) * 4));
                    break;
                }
                None => {
                    if on_page.len() == 1 {
                        // One group too big for a page: pack it without the group constraint
                        // is not possible for one primitive; report the group's first chart.
                        let c = members[on_page[0]][0];
                        return Err(GeometryError::ChartTooLarge { chart: c, size: sizes[c], max_atlas_size: max });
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

fn try_page(sizes: &[Vec2], members: &[Vec<usize>], groups: &[usize], width: u32, max: u32, pad: u32) -> Option<(Placed, u32)> {
    let mut charts: Vec<usize> = groups.iter().flat_map(|&g| members[g].iter().copied()).collect();
    charts.sort_by(|&a, &b| {
        let (ha, hb) = (sizes[a].y.min(sizes[a].x), sizes[b].y.min(sizes[b].x));
        hb.total_cmp(&ha).then(sizes[b].x.total_cmp(&sizes[a].x)).then(a.cmp(&b))
    });
    let mut sky = Skyline::new(width, max, pad);
    let mut placed = Vec::with_capacity(charts.len());
    for i in charts {
        let s = sizes[i];
        let (w, h) = footprint(s, pad);
        let a = sky.find(w, h).map(|c| (c, false));
        let b = sky.find(h, w).map(|c| (c, true));
        let ((_, x, y), rot) = match (a, b) {
            (Some(a), Some(b)) => if (b.0 .0, b.0 .1) < (a.0 .0, a.0 .1) { b } else { a },
            (Some(a), None) => a,
            (None, Some(b)) => b,
            (None, None) => return None,
        };
        let (pw, ph) = if rot { (h, w) } else { (w, h) };
        sky.place(x, y, pw, ph);
        let extent = if rot { Vec2::new(s.y, s.x) } else { s };
        // Centre the chart in its footprint (less the padding) so it touches no texel outside.
        let inner = Vec2::new((pw - pad) as f32, (ph - pad) as f32);
        let off = Vec2::new(x as f32, y as f32) + (inner - extent) * 0.5;
        placed.push((i, off, rot));
    }
    Some((placed, sky.height()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprints_never_overlap_and_respect_padding() {
        let sizes: Vec<Vec2> = (0..200).map(|i| Vec2::new(3.0 + (i * 7 % 23) as f32 * 1.37, 2.0 + (i * 5 % 17) as f32 * 0.91)).collect();
        let group: Vec<usize> = (0..200).map(|i| i / 3).collect();
        let opts = PackOptions { padding: 2, max_atlas_size: 128 };
        let atlas = pack_charts(&sizes, &group, &opts).unwrap();
        assert!(atlas.pages.len() > 1, "forced onto several pages");
        // Texel footprints (touched texels) dilated by padding must not intersect.
        let rects: Vec<(usize, f32, f32, f32, f32)> = sizes.iter().zip(&atlas.placements).map(|(s, p)| {
            let a = p.apply(Vec2::ZERO, *s);
            let b = p.apply(*s, *s);
            let (lo, hi) = (a.min(b), a.max(b));
            (p.page, lo.x.floor(), lo.y.floor(), hi.x.ceil(), hi.y.ceil())
        }).collect();
        for (i, a) in rects.iter().enumerate() {
            let page = atlas.pages[a.0];
            assert!(a.1 >= 0.0 && a.2 >= 0.0 && a.3 <= page.x as f32 && a.4 <= page.y as f32, "chart {i} inside its page");
            for b in &rects[..i] {
                if a.0 != b.0 {
                    continue;
                }
                let sep_x = a.1 >= b.3 + 2.0 || b.1 >= a.3 + 2.0;
                let sep_y = a.2 >= b.4 + 2.0 || b.2 >= a.4 + 2.0;
                assert!(sep_x || sep_y, "charts overlap or are closer than the padding");
            }
        }
        // Groups stay on one page.
        for g in 0..group.iter().max().unwrap() + 1 {
            let pages: std::collections::HashSet<usize> = (0..200).filter(|&i| group[i] == g).map(|i| atlas.placements[i].page).collect();
            assert_eq!(pages.len(), 1);
        }
    }

    #[test]
    fn a_chart_larger_than_a_page_is_an_error() {
        let e = pack_charts(&[Vec2::new(2000.0, 10.0)], &[0], &PackOptions::default());
        assert!(matches!(e, Err(GeometryError::ChartTooLarge { .. })));
    }
}

//! The palette's repack: the charts kept on one page of the bake and the constant cells that
//! stand for uniform charts are packed onto a new, smaller page; every texel array (value,
//! half-difference, variance, detail, samples, validity, directional planes) is resampled from
//! the old page, so the report's noise, `--target-error` and the masks stay true.

use super::charts::ChartBlock;
use super::reduce::Reduced;
use crate::lightmap::page::{bilinear, PageResult};
use glam::{Vec2, Vec3};
use lightbake_geometry::pack::{pack_charts, ChartShape, PackOptions, Placement};
use lightbake_geometry::unwrap::InstanceUv;

/// A constant cell: one light value that uniform charts (of one page) share.
pub(super) struct Cell {
    /// Page of the bake's layout.
    pub page: usize,
    /// Irradiance / pi.
    pub value: Vec3,
    /// Sum of the member charts' noise summaries ([`summary`]).
    pub noise: TexelSum,
}

/// A cell's texels: a 1 x 1 texel square placed by the packer half a texel off the grid,
/// touching 2 x 2 texels, all filled with the value; its centre reads exactly the value.
const CELL_UVS: [[Vec2; 3]; 2] = [
    [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0)],
    [Vec2::new(0.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)],
];
const CELL_SIZE: Vec2 = Vec2::new(1.0, 1.0);

/// Where the repack put a kept chart.
#[derive(Clone, Copy)]
pub(super) struct Placed {
    pub placement: Placement,
    /// The chart's old bounding-box corner (old-page texels) and its size on the new page
    /// (whole texels).
    pub lo: Vec2,
    pub size: Vec2,
    /// New texels per old texel: 1, or `1 / factor` for a reduced chart ([`Reduced`]).
    pub scale: f32,
}

impl Placed {
    /// An old-page UV of the chart on the new page.
    pub fn map(&self, old: Vec2) -> Vec2 {
        self.placement.apply((old - self.lo) * self.scale, self.size)
    }

    /// The inverse of [`Placed::map`].
    pub fn unmap(&self, new: Vec2) -> Vec2 {
        let q = new - self.placement.offset;
        let local = if self.placement.rotated { Vec2::new(q.y, self.size.y - q.x) } else { q };
        local / self.scale + self.lo
    }
}

/// The UV (new page texels) that every vertex of a chart turned into `cell` gets.
pub(super) fn cell_centre(p: &Placement) -> Vec2 {
    p.apply(Vec2::splat(0.5), CELL_SIZE)
}

/// Packs `kept` (indices into `charts`, all on old page `old`; those with `reduced[c]` at
/// their reduced density) and `cells` onto one page and resamples the old page onto it.
/// `None` when they do not fit one page of the packer's maximum size (the caller keeps the
/// old page).
pub(super) fn repack_page(
    old: &PageResult,
    charts: &[ChartBlock],
    kept: &[usize],
    reduced: &[Option<Reduced>],
    cells: &[&Cell],
    layout: &[InstanceUv],
    pack: &PackOptions,
) -> Option<(PageResult, Vec<Placed>, Vec<Placement>)> {
    // Per kept chart: its corner and scale (old page -> shape) and its shape's size.
    let frames: Vec<(Vec2, f32, Vec2)> = kept
        .iter()
        .map(|&c| match &reduced[c] {
            Some(r) => (r.origin, 1.0 / r.factor as f32, r.size),
            // The corner on the old grid's half-texel lattice and a size of whole texels: the
            // packer places at half-texel offsets, so the placement is then a rigid motion of
            // the texel grid (a shift by whole texels, maybe a quarter turn) and every texel is
            // copied, not resampled. (The chart's own corner is off that lattice when the
            // unwrap's packer turned the chart: it moved by a fraction of a texel.)
            None => {
                let lo = (charts[c].lo - Vec2::splat(0.5)).floor() + Vec2::splat(0.5);
                (lo, 1.0, (charts[c].hi - lo).ceil())
            }
        })
        .collect();
    let tri_uvs: Vec<Vec<[Vec2; 3]>> = kept
        .iter()
        .zip(&frames)
        .map(|(&c, &(lo, scale, _))| {
            let ch = &charts[c];
            let iu = &layout[ch.inst];
            ch.tris
                .iter()
                .map(|&t| {
                    [0, 1, 2].map(|m| {
                        (iu.uv_texels[iu.indices[3 * t as usize + m] as usize] - lo) * scale
                    })
                })
                .collect()
        })
        .collect();
    let mut shapes: Vec<ChartShape> =
        frames.iter().zip(&tri_uvs).map(|(&(_, _, size), uvs)| ChartShape { size, uvs }).collect();
    shapes.extend(cells.iter().map(|_| ChartShape { size: CELL_SIZE, uvs: &CELL_UVS }));
    if shapes.is_empty() {
        return None;
    }
    let atlas = pack_charts(&shapes, &vec![0; shapes.len()], pack).ok()?;
    if atlas.pages.len() != 1 {
        return None;
    }
    let (w, h) = (atlas.pages[0].x, atlas.pages[0].y);
    let mut page = with_planes(PageResult::empty(w, h), old.directional.as_ref().map(|d| d.mode));
    page.probe = old.probe;
    let placed: Vec<Placed> = frames
        .iter()
        .enumerate()
        .map(|(k, &(lo, scale, size))| Placed { placement: atlas.placements[k], lo, size, scale })
        .collect();
    // (new texel, old texel) of every texel a kept chart touches, and of the ring around them
    // that bilinear reads inside the chart reach (padding on the old page, which dilation and
    // seam stitching set).
    let mut moved: Vec<(usize, usize)> = Vec::new();
    let mut ring: Vec<(usize, usize)> = Vec::new();
    let mut mark = vec![false; page.value.len()];
    // (new texel, local texel, own) of the reduced charts' texels and rings.
    let mut from_reduced: Vec<(usize, usize, usize, bool)> = Vec::new();
    for (k, &c) in kept.iter().enumerate() {
        let ch = &charts[c];
        if let Some(r) = &reduced[c] {
            for &(x, y, own) in &r.texels {
                let q = placed[k].placement.apply(r.centre(x, y), r.size);
                let (nx, ny) = (q.x.floor() as i64, q.y.floor() as i64);
                if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                    continue;
                }
                let i = (ny * w as i64 + nx) as usize;
                if !std::mem::replace(&mut mark[i], true) {
                    from_reduced.push((i, c, (y as u32 * r.local.width + x as u32) as usize, own));
                }
            }
            continue;
        }
        let iu = &layout[ch.inst];
        // The placement is a rigid motion of the old page's texel grid (a shift by whole
        // texels, maybe a quarter turn: the chart's size is whole texels), so every texel the
        // chart touches on the new page is one texel of the old page moved: copied exactly,
        // value, noise data, validity and planes.
        let old_of = |x: i64, y: i64| -> Option<usize> {
            if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                return None;
            }
            let o = placed[k].unmap(Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            (o.x >= 0.0 && o.y >= 0.0 && (o.x as u32) < old.width && (o.y as u32) < old.height)
                .then(|| (o.y as u32 * old.width + o.x as u32) as usize)
        };
        let mut own = Vec::new();
        for &t in &ch.tris {
            let q = [0, 1, 2]
                .map(|m| placed[k].map(iu.uv_texels[iu.indices[3 * t as usize + m] as usize]));
            lightbake_geometry::metrics::touched_texels(&q, w, h, |x, y| {
                own.push((x as i64, y as i64))
            });
        }
        for &(x, y) in &own {
            if let Some(o) = old_of(x, y) {
                let i = (y * w as i64 + x) as usize;
                if !std::mem::replace(&mut mark[i], true) {
                    moved.push((i, o));
                }
            }
        }
        for &(x, y) in &own {
            for (dx, dy) in
                [(-1i64, -1i64), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)]
            {
                if let Some(o) = old_of(x + dx, y + dy) {
                    let i = ((y + dy) * w as i64 + x + dx) as usize;
                    if !std::mem::replace(&mut mark[i], true) {
                        ring.push((i, o));
                    }
                }
            }
        }
    }
    for &(i, o) in &moved {
        copy_texel(old, o, &mut page, i);
    }
    for &(i, c, j, own) in &from_reduced {
        if own {
            copy_texel(&reduced[c].as_ref().unwrap().local, j, &mut page, i);
        }
    }
    let cell_at: Vec<Placement> = atlas.placements[kept.len()..].to_vec();
    // Cell texels, with their value, to put back after dilation: a cell whose charts' points
    // read mostly invalid texels (a face inside other geometry) is marked invalid, and
    // dilation would refill it from its neighbours.
    let mut cell_texels: Vec<(usize, usize)> = Vec::new();
    for (k, (cell, pl)) in cells.iter().zip(&cell_at).enumerate() {
        for tri in &CELL_UVS {
            let q = tri.map(|u| pl.apply(u, CELL_SIZE));
            let mut fill = Vec::new();
            lightbake_geometry::metrics::touched_texels(&q, w, h, |x, y| {
                fill.push((y * w + x) as usize)
            });
            for i in fill {
                cell.noise.write(&mut page, i);
                page.value[i] = cell.value;
                cell_texels.push((i, k));
            }
        }
    }
    if let Some(d) = &page.directional {
        let planes =
            d.planes.iter().map(|v| crate::lightmap::dilate::dilated_values(&page, v, 2)).collect();
        page.directional.as_mut().unwrap().planes = planes;
    }
    page.value = crate::lightmap::dilate::dilated(&page, 2);
    // Dilation refills invalid texels and the padding from the new neighbours; what a kept
    // chart reads must be what it read on the old page (after dilation and stitching), so its
    // texels' and its ring's values are put back.
    for &(i, o) in moved.iter().chain(&ring) {
        page.value[i] = old.value[o];
        if let (Some(a), Some(b)) = (&old.directional, page.directional.as_mut()) {
            for (pa, pb) in a.planes.iter().zip(b.planes.iter_mut()) {
                pb[i] = pa[o];
            }
        }
    }
    for &(i, k) in &cell_texels {
        cells[k].noise.write(&mut page, i);
        page.value[i] = cells[k].value;
    }
    // A reduced chart's texels and ring as verified (never with directional planes).
    for &(i, c, j, _) in &from_reduced {
        page.value[i] = reduced[c].as_ref().unwrap().local.value[j];
    }
    Some((page, placed, cell_at))
}

/// Copies texel `from` of `old` into texel `to` of `new`, every array.
fn copy_texel(old: &PageResult, from: usize, new: &mut PageResult, to: usize) {
    new.value[to] = old.value[from];
    new.half_difference[to] = old.half_difference[from];
    new.variance[to] = old.variance[from];
    new.detail[to] = old.detail[from];
    new.samples[to] = old.samples[from];
    new.covered[to] = old.covered[from];
    new.invalid[to] = old.invalid[from];
    if let (Some(a), Some(b)) = (&old.directional, new.directional.as_mut()) {
        for (pa, pb) in a.planes.iter().zip(b.planes.iter_mut()) {
            pb[to] = pa[from];
        }
    }
}

/// What a new texel gathers from the old page at the points it stands for.
#[derive(Clone, Copy, Default)]
pub(super) struct TexelSum {
    value: Vec3,
    half_difference: Vec3,
    variance: f32,
    detail: f32,
    samples: u64,
    invalid: u32,
    n: u32,
    /// Directional planes (bilinear; zero without them).
    dir: [Vec3; 4],
}

impl TexelSum {
    /// Texel `j` of `p` as it is (one point; its directional planes when `p` has them).
    pub fn of_texel(p: &PageResult, j: usize) -> TexelSum {
        let mut dir = [Vec3::ZERO; 4];
        if let Some(d) = &p.directional {
            for (m, pl) in d.planes.iter().enumerate() {
                dir[m] = pl[j];
            }
        }
        TexelSum {
            value: p.value[j],
            half_difference: p.half_difference[j],
            variance: p.variance[j],
            detail: p.detail[j],
            samples: p.samples[j] as u64,
            invalid: p.invalid[j] as u32,
            n: 1,
            dir,
        }
    }

    /// Points gathered.
    pub fn count(&self) -> u32 {
        self.n
    }

    pub fn add(&mut self, o: &TexelSum) {
        self.value += o.value;
        self.half_difference += o.half_difference;
        self.variance += o.variance;
        self.detail += o.detail;
        self.samples += o.samples;
        self.invalid += o.invalid;
        self.n += o.n;
        for m in 0..4 {
            self.dir[m] += o.dir[m];
        }
    }

    /// Writes the mean into texel `k` of `p` (nothing where no point landed). The texel is
    /// invalid when most of its points read invalid texels.
    pub fn write(&self, p: &mut PageResult, k: usize) {
        if self.n == 0 {
            return;
        }
        let n = self.n as f32;
        p.value[k] = self.value / n;
        p.half_difference[k] = self.half_difference / n;
        p.variance[k] = self.variance / n;
        p.detail[k] = self.detail / n;
        p.samples[k] = (self.samples / self.n as u64) as u32;
        p.covered[k] = true;
        p.invalid[k] = 2 * self.invalid > self.n;
        if let Some(d) = p.directional.as_mut() {
            for (m, pl) in d.planes.iter_mut().enumerate() {
                pl[k] = self.dir[m] / n;
            }
        }
    }
}

/// The old page read at `uv` (texels): value, half-difference, variance and detail bilinear,
/// samples and validity from the nearest texel. A resampled texel is (nearly) one old texel
/// moved, so it keeps that texel's noise: the variance is carried, not divided.
fn resample(old: &PageResult, uv: Vec2) -> TexelSum {
    let (w, h) = (old.width, old.height);
    let splat = |a: &[f32]| -> f32 {
        crate::lightmap::page::bilinear_taps(w, h, uv)
            .iter()
            .map(|&(i, wt)| a[i as usize] * wt)
            .sum()
    };
    let x = (uv.x.floor().max(0.0) as u32).min(w.saturating_sub(1));
    let y = (uv.y.floor().max(0.0) as u32).min(h.saturating_sub(1));
    let near = (y * w + x) as usize;
    TexelSum {
        value: bilinear(&old.value, w, h, uv),
        half_difference: bilinear(&old.half_difference, w, h, uv),
        variance: splat(&old.variance),
        detail: splat(&old.detail),
        samples: old.samples[near] as u64,
        invalid: (old.covered[near] && old.invalid[near]) as u32,
        n: 1,
        dir: {
            let mut d = [Vec3::ZERO; 4];
            if let Some(dp) = &old.directional {
                for (m, pl) in dp.planes.iter().enumerate() {
                    d[m] = bilinear(pl, w, h, uv);
                }
            }
            d
        },
    }
}

/// A chart's noise data as a constant cell carries it: the means over its sample points (one
/// summary, `n = 1`, so cells shared by several charts average them).
pub(super) fn summary(old: &PageResult, uvs: &[Vec2]) -> TexelSum {
    let mut t = TexelSum::default();
    for &uv in uvs {
        t.add(&resample(old, uv));
    }
    let n = t.n.max(1) as f32;
    TexelSum {
        value: t.value / n,
        half_difference: t.half_difference / n,
        variance: t.variance / n,
        detail: t.detail / n,
        samples: t.samples / t.n.max(1) as u64,
        invalid: (2 * t.invalid > t.n) as u32,
        n: 1,
        dir: t.dir.map(|d| d / n),
    }
}

/// `p` with zero directional planes of `mode`, when there is one.
fn with_planes(
    mut p: PageResult,
    mode: Option<crate::lightmap::directional::Directional>,
) -> PageResult {
    if let Some(m) = mode {
        p.directional =
            Some(crate::lightmap::directional::DirectionalPage::zeros(m, p.value.len()));
    }
    p
}

//! Splitting charts that do not fit a page, so the texel density asked for is kept (the
//! re-runnable stage between `chart::parameterize` and `pack::pack_charts`).

use crate::chart::{bbox, FlatChart};
use glam::Vec2;

/// Splits a flat chart whose bounding box exceeds `limit` texels on a side into pieces that
/// fit, cutting across its longer side between triangles (each triangle goes to the side of
/// its centroid; at the middle, else at the median), as xatlas's `maxChartSize` does, so a
/// large surface keeps the density asked for instead of the whole atlas losing it. Each piece
/// keeps its triangles' UVs (shifted to its own bounding box), so the parameterisation is the
/// same and only the packing changes; pieces meet at new seams. A piece of one triangle that
/// still exceeds the limit is returned as it is (the caller must lower the density).
pub fn split_to_fit(chart: FlatChart, limit: f32) -> Vec<FlatChart> {
    if (chart.size.x <= limit && chart.size.y <= limit) || chart.triangles.len() < 2 {
        return vec![chart];
    }
    let axis = if chart.size.x >= chart.size.y { 0 } else { 1 };
    let centre = |uv: &[Vec2; 3]| (uv[0][axis] + uv[1][axis] + uv[2][axis]) / 3.0;
    let mut order: Vec<usize> = (0..chart.triangles.len()).collect();
    order.sort_by(|&a, &b| centre(&chart.uvs[a]).total_cmp(&centre(&chart.uvs[b])).then(a.cmp(&b)));
    let mid = 0.5 * chart.size[axis];
    let mut k = order.partition_point(|&t| centre(&chart.uvs[t]) < mid);
    if k == 0 || k == order.len() {
        k = order.len() / 2;
    }
    let piece = |ids: &[usize]| -> FlatChart {
        let mut ids = ids.to_vec();
        ids.sort_unstable();
        let uvs: Vec<[Vec2; 3]> = ids.iter().map(|&t| chart.uvs[t]).collect();
        let (lo, hi) = bbox(uvs.iter().flatten().copied());
        FlatChart {
            triangles: ids.iter().map(|&t| chart.triangles[t]).collect(),
            uvs: uvs.iter().map(|uv| uv.map(|q| q - lo)).collect(),
            size: hi - lo,
        }
    };
    let (a, b) = (piece(&order[..k]), piece(&order[k..]));
    let mut out = split_to_fit(a, limit);
    out.extend(split_to_fit(b, limit));
    out
}

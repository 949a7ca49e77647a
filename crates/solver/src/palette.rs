//! A palette of light maps reused within a tolerance (the lecture's last advice).
//!
//! Blocks are instances' light-map regions. Instances of one mesh (with the same handedness)
//! share a chart structure, so one can point its `TEXCOORD_1` at another's region. Each block is
//! sampled on a barycentric lattice of every triangle at about one point per texel; a coarse
//! signature (the block's mean) buckets candidates, then the exact check compares every
//! sample: `|a - b| <= T max(|b|, floor) + 2 sigma`, with `floor` a fraction of the scene's mean
//! so that near-black texels do not block merging, and `sigma` the Monte Carlo noise of the
//! difference (from both blocks' variance estimates), since two noisy bakes of the same light
//! differ by their noise alone. `max_error` reports the raw largest difference, noise included. A block uniform within the tolerance becomes a
//! constant: a 4x4 cell of a constants page. The kept blocks are repacked onto new pages (their
//! values resampled from the old ones), so the atlas shrinks.
//!
//! Supported: instances of the same mesh. Not supported: matching blocks of different meshes,
//! or parts (charts) of instances.

use crate::page::{bilinear, PageResult};
use crate::SolverError;
use glam::{UVec2, Vec2, Vec3};
use lightbake_geometry::unwrap::{unwrap, InstanceInput, InstanceUv, MeshInput, UnwrapOptions, Unwrapped};
use lightbake_scene::Scene;
use std::collections::HashMap;

/// Results of [`dedup`], as recorded in `report.json`'s `dedup` object.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct DedupStats {
    /// Blocks (instances with light maps) before.
    pub blocks_before: usize,
    /// Distinct blocks kept after (constants included).
    pub blocks_after: usize,
    /// Blocks that became constants.
    pub constants: usize,
    /// Covered texels before.
    pub texels_before: usize,
    /// Covered texels after.
    pub texels_after: usize,
    /// Page bytes before (RGB f32).
    pub bytes_before: u64,
    /// Page bytes after.
    pub bytes_after: u64,
    /// Largest relative error introduced (merging, constants and resampling).
    pub max_error: f32,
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
        && a.iter().zip(b).enumerate().all(|(k, (x, y))| (*x - *y).abs().max_element() <= tol * y.max_element().max(floor) + 2.0 * noise.get(k).copied().unwrap_or(0.0))
}

/// Relative error of `a` standing for `b` (the largest over samples).
pub fn error(a: &[Vec3], b: &[Vec3], floor: f32) -> f32 {
    a.iter().zip(b).map(|(x, y)| (*x - *y).abs().max_element() / y.max_element().max(floor)).fold(0.0, f32::max)
}

/// Whether a block is uniform within the tolerance (ignoring noise); returns its mean if so.
pub fn uniform(a: &[Vec3], tol: f32, floor: f32) -> Option<Vec3> {
    if a.is_empty() {
        return None;
    }
    let mean = a.iter().copied().sum::<Vec3>() / a.len() as f32;
    let m = vec![mean; a.len()];
    (a.iter().zip(&m).all(|(x, y)| (*x - *y).abs().max_element() <= tol * x.max_element().max(floor))).then_some(mean)
}

/// Sample points of one instance's light map: per triangle, a barycentric lattice with about
/// one point per texel, inset from the edges.
fn lattice(iu: &InstanceUv) -> Vec<(usize, [f32; 3])> {
    let mut pts = Vec::new();
    for (t, c) in iu.indices.chunks_exact(3).enumerate() {
        if iu.triangle_chart[t].is_none() {
            continue;
        }
        let uv = [0, 1, 2].map(|k| iu.uv_texels[c[k] as usize]);
        let len = (uv[1] - uv[0]).length().max((uv[2] - uv[1]).length()).max((uv[0] - uv[2]).length());
        let n = (len.ceil() as usize).clamp(1, 64);
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (b1, b2) = (i as f32 / n as f32, j as f32 / n as f32);
                let b = [1.0 - b1 - b2, b1, b2].map(|x| x * 0.98 + 0.02 / 3.0);
                pts.push((t, b));
            }
        }
    }
    pts
}

fn sample_std(iu: &InstanceUv, page: &PageResult, pts: &[(usize, [f32; 3])]) -> Vec<f32> {
    let var: Vec<Vec3> = page.variance.iter().map(|v| Vec3::splat(*v)).collect();
    pts.iter()
        .map(|(t, b)| {
            let c = &iu.indices[3 * t..3 * t + 3];
            let uv = iu.uv_texels[c[0] as usize] * b[0] + iu.uv_texels[c[1] as usize] * b[1] + iu.uv_texels[c[2] as usize] * b[2];
            bilinear(&var, page.width, page.height, uv).x.max(0.0).sqrt()
        })
        .collect()
}

fn sample(iu: &InstanceUv, page: &PageResult, pts: &[(usize, [f32; 3])]) -> Vec<Vec3> {
    pts.iter()
        .map(|(t, b)| {
            let c = &iu.indices[3 * t..3 * t + 3];
            let uv = iu.uv_texels[c[0] as usize] * b[0] + iu.uv_texels[c[1] as usize] * b[1] + iu.uv_texels[c[2] as usize] * b[2];
            bilinear(&page.value, page.width, page.height, uv)
        })
        .collect()
}

/// Deduplicates a bake's light maps in place; returns the statistics.
pub fn dedup(scene: &Scene, layout: &mut Unwrapped, old_pages: &mut Vec<PageResult>, unwrap_opts: &UnwrapOptions, tol: f32) -> Result<DedupStats, SolverError> {
    let n = layout.instances.len();
    let texels_before: usize = old_pages.iter().map(|p| p.covered.iter().filter(|c| **c).count()).sum();
    let bytes_before: u64 = old_pages.iter().map(|p| p.width as u64 * p.height as u64 * 12).sum();
    let lattices: Vec<Vec<(usize, [f32; 3])>> = layout.instances.iter().map(lattice).collect();
    let values: Vec<Vec<Vec3>> = (0..n).map(|i| sample(&layout.instances[i], &old_pages[layout.instances[i].page], &lattices[i])).collect();
    let stds: Vec<Vec<f32>> = (0..n).map(|i| sample_std(&layout.instances[i], &old_pages[layout.instances[i].page], &lattices[i])).collect();
    let all: Vec<f32> = values.iter().flatten().map(|v| v.max_element()).collect();
    let floor = 0.01 * all.iter().sum::<f32>() / all.len().max(1) as f32;
    // Role of each instance.
    #[derive(Clone, Copy)]
    enum Role {
        Keep,
        Copy(usize),
        Constant(Vec3),
    }
    let mut role = vec![Role::Keep; n];
    let mut max_error = 0.0f32;
    // Buckets by (mesh, handedness, quantised log-mean).
    let mut buckets: HashMap<(usize, bool, u64, i64), Vec<usize>> = HashMap::new();
    let directional = old_pages.iter().find_map(|p| p.directional.as_ref().map(|d| d.mode));
    let bin = |v: &[Vec3]| {
        let m = v.iter().map(|x| x.max_element()).sum::<f32>() / v.len().max(1) as f32;
        ((m.max(floor)).ln() / (1.0 + tol).ln()).floor() as i64
    };
    for i in 0..n {
        if values[i].is_empty() {
            continue;
        }
        let mean_i = values[i].iter().copied().sum::<Vec3>() / values[i].len() as f32;
        if matches_noisy(&vec![mean_i; values[i].len()], &values[i], &stds[i], tol, floor) {
            let c = mean_i;
            max_error = max_error.max(error(&vec![c; values[i].len()], &values[i], floor));
            role[i] = Role::Constant(c);
            continue;
        }
        let inst = &scene.instances[i];
        // Directional planes are world-space: only instances turned the same way may share
        // them (the orientation, quantised, joins the key; 0 without directional maps).
        let turn = if directional.is_some() { orientation_key(inst.world_from_local) } else { 0 };
        let key = (inst.mesh.0, inst.flipped, turn, bin(&values[i]));
        let mut found = None;
        for dk in [0i64, -1, 1, -2, 2] {
            if let Some(list) = buckets.get(&(key.0, key.1, key.2, key.3 + dk)) {
                let fits = |j: usize| {
                    let noise: Vec<f32> = stds[i].iter().zip(&stds[j]).map(|(a, b)| (a * a + b * b).sqrt()).collect();
                    matches_noisy(&values[j], &values[i], &noise, tol, floor)
                };
                if let Some(&j) = list.iter().find(|&&j| fits(j)) {
                    found = Some(j);
                    break;
                }
            }
        }
        match found {
            Some(j) => {
                max_error = max_error.max(error(&values[j], &values[i], floor));
                role[i] = Role::Copy(j);
            }
            None => buckets.entry(key).or_default().push(i),
        }
    }
    let kept: Vec<usize> = (0..n).filter(|&i| matches!(role[i], Role::Keep)).collect();
    if kept.len() == n {
        // Nothing to share: keep the layout as it is.
        return Ok(DedupStats { blocks_before: n, blocks_after: n, constants: 0, texels_before, texels_after: texels_before, bytes_before, bytes_after: bytes_before, max_error: 0.0 });
    }
    // Repack the kept blocks.
    let meshes: Vec<MeshInput> = scene.meshes.iter().map(|m| MeshInput { positions: &m.positions, indices: &m.indices }).collect();
    let insts: Vec<InstanceInput> = kept
        .iter()
        .map(|&i| {
            let inst = &scene.instances[i];
            InstanceInput { mesh: inst.mesh.0, world_positions: &inst.positions, world_indices: &inst.indices, scale: 1.0 }
        })
        .collect();
    let mut uo = *unwrap_opts;
    uo.density = lightbake_geometry::unwrap::Density::TexelsPerUnit(layout.texels_per_unit);
    let new_layout = if insts.is_empty() { None } else { Some(unwrap(&meshes, &insts, &uo)?) };
    let mut pages: Vec<PageResult> = new_layout
        .as_ref()
        .map(|u| {
            u.pages
                .iter()
                .map(|p| with_planes(PageResult::empty(p.x, p.y), directional))
                .collect()
        })
        .unwrap_or_default();
    let mut new_uv: Vec<Option<InstanceUv>> = vec![None; n];
    let mut sums: Vec<Vec<TexelSum>> = pages.iter().map(|p| vec![TexelSum::default(); p.value.len()]).collect();
    if let Some(u) = &new_layout {
        for (k, &i) in kept.iter().enumerate() {
            let niu = &u.instances[k];
            let oiu = &layout.instances[i];
            let old_page = &old_pages[oiu.page];
            // Resample: every new texel a triangle touches reads the old map at the same
            // barycentric point (the texel centre, clamped into the triangle).
            for (t, c) in niu.indices.chunks_exact(3).enumerate() {
                if niu.triangle_chart[t].is_none() {
                    continue;
                }
                let q = [0, 1, 2].map(|m| niu.uv_texels[c[m] as usize]);
                let o = [0, 1, 2].map(|m| oiu.uv_texels[oiu.indices[3 * t + m] as usize]);
                let p = &pages[niu.page];
                let (w, h) = (p.width, p.height);
                lightbake_geometry::metrics::touched_texels(&q, w, h, |x, y| {
                    let centre = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let b = clamp_bary(centre, q);
                    let uv = o[0] * b[0] + o[1] * b[1] + o[2] * b[2];
                    let s = &mut sums[niu.page][(y * w + x) as usize];
                    s.add(&resample(old_page, uv));
                });
            }
            new_uv[i] = Some(niu.clone());
        }
    }
    for (p, s) in pages.iter_mut().zip(&sums) {
        for (k, t) in s.iter().enumerate() {
            t.write(p, k);
        }
        if let Some(d) = &p.directional {
            let planes = d.planes.iter().map(|v| crate::dilate::dilated_values(p, v, 2)).collect();
            p.directional.as_mut().unwrap().planes = planes;
        }
        p.value = crate::dilate::dilated(p, 2);
    }
    // Constants: 4x4 cells on one more page, filled entirely so bilinear reads are exact.
    let consts: Vec<(usize, Vec3)> = (0..n).filter_map(|i| if let Role::Constant(c) = role[i] { Some((i, c)) } else { None }).collect();
    if !consts.is_empty() {
        let per_row = ((consts.len() as f32).sqrt().ceil() as u32).max(1);
        let (w, h) = (per_row * 4, (consts.len() as u32).div_ceil(per_row) * 4);
        let mut page = with_planes(PageResult::empty(w, h), directional);
        let pi = pages.len();
        for (slot, &(i, c)) in consts.iter().enumerate() {
            let (cx, cy) = ((slot as u32 % per_row) * 4, (slot as u32 / per_row) * 4);
            // The cell stands for the whole block: it carries the block's own noise data (the
            // mean over its texels of variance, samples and detail), so the report's noise,
            // `--target-error` and the masks describe it as they described the block.
            let block = block_summary(&layout.instances[i], &old_pages[layout.instances[i].page], &lattices[i]);
            for y in cy..cy + 4 {
                for x in cx..cx + 4 {
                    let k = (y * w + x) as usize;
                    page.value[k] = c;
                    page.covered[k] = true;
                    page.variance[k] = block.variance;
                    page.samples[k] = block.samples as u32;
                    page.detail[k] = block.detail;
                    page.invalid[k] = block.invalid > 0;
                    if let Some(d) = page.directional.as_mut() {
                        for (m, pl) in d.planes.iter_mut().enumerate() {
                            pl[k] = block.dir[m];
                        }
                    }
                }
            }
            let mut iu = layout.instances[i].clone();
            let centre = Vec2::new(cx as f32 + 2.0, cy as f32 + 2.0);
            iu.page = pi;
            iu.uv_texels = vec![centre; iu.uv_texels.len()];
            iu.uv = vec![centre / Vec2::new(w as f32, h as f32); iu.uv.len()];
            new_uv[i] = Some(iu);
        }
        pages.push(page);
    }
    for i in 0..n {
        if let Role::Copy(j) = role[i] {
            new_uv[i] = new_uv[j].clone();
        }
    }
    // Resampling error of the kept blocks.
    for &i in &kept {
        if let Some(iu) = &new_uv[i] {
            let v = sample(iu, &pages[iu.page], &lattices[i]);
            max_error = max_error.max(error(&v, &values[i], floor));
        }
    }
    let new_instances: Vec<InstanceUv> = (0..n).map(|i| new_uv[i].clone().unwrap_or_else(|| layout.instances[i].clone())).collect();
    let texels_after: usize = pages.iter().map(|p| p.covered.iter().filter(|c| **c).count()).sum();
    let bytes_after: u64 = pages.iter().map(|p| p.width as u64 * p.height as u64 * 12).sum();
    let stats = DedupStats {
        blocks_before: n,
        blocks_after: kept.len() + consts.len(),
        constants: consts.len(),
        texels_before,
        texels_after,
        bytes_before,
        bytes_after,
        max_error,
    };
    *layout = Unwrapped {
        pages: pages.iter().map(|p| UVec2::new(p.width, p.height)).collect(),
        instances: new_instances,
        chart_count: new_layout.as_ref().map_or(0, |u| u.chart_count),
        ..layout.clone()
    };
    *old_pages = pages;
    Ok(stats)
}

/// What a new texel gathers from the old page at the points it stands for.
#[derive(Clone, Copy, Default)]
struct TexelSum {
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
    fn add(&mut self, o: &TexelSum) {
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
    fn write(&self, p: &mut PageResult, k: usize) {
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
        crate::page::bilinear_taps(w, h, uv).iter().map(|&(i, wt)| a[i as usize] * wt).sum()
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

/// A block's noise data as one constant cell carries it: the means over its lattice samples.
fn block_summary(iu: &InstanceUv, page: &PageResult, pts: &[(usize, [f32; 3])]) -> TexelSum {
    let mut t = TexelSum::default();
    for &(tri, b) in pts {
        let c = [0, 1, 2].map(|m| iu.uv_texels[iu.indices[3 * tri + m] as usize]);
        t.add(&resample(page, c[0] * b[0] + c[1] * b[1] + c[2] * b[2]));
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
fn with_planes(mut p: PageResult, mode: Option<crate::directional::Directional>) -> PageResult {
    if let Some(m) = mode {
        p.directional = Some(crate::directional::DirectionalPage::zeros(m, p.value.len()));
    }
    p
}

/// A hash of an instance's orientation (its linear part, normalised by scale and quantised
/// to 1e-3): instances turned the same way get the same key.
fn orientation_key(world_from_local: glam::Mat4) -> u64 {
    use std::hash::{Hash, Hasher};
    let m = glam::Mat3::from_mat4(world_from_local);
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for c in [m.x_axis, m.y_axis, m.z_axis] {
        let c = c.normalize_or_zero();
        for x in [c.x, c.y, c.z] {
            ((x * 1000.0).round() as i64).hash(&mut h);
        }
    }
    h.finish()
}

/// Barycentrics of `p` in triangle `q`, clamped into the triangle.
fn clamp_bary(p: Vec2, q: [Vec2; 3]) -> [f32; 3] {
    let d = (q[1] - q[0]).perp_dot(q[2] - q[0]);
    if d.abs() < 1e-20 {
        return [1.0 / 3.0; 3];
    }
    let b1 = (p - q[0]).perp_dot(q[2] - q[0]) / d;
    let b2 = (q[1] - q[0]).perp_dot(p - q[0]) / d;
    let mut b = [1.0 - b1 - b2, b1, b2].map(|x| x.max(0.0));
    let s: f32 = b.iter().sum();
    b.iter_mut().for_each(|x| *x /= s.max(1e-20));
    b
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

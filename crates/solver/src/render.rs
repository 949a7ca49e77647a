//! A CPU camera render of a baked result over the BVH: each pixel is base colour (factor x
//! texture) x light map (bilinear) + emission, averaged over jittered samples in the pixel (a
//! box filter, like Mitsuba's `box` reconstruction filter). Rays that leave the scene see the
//! sky radiance. This is how bakes are measured against Mitsuba.

use crate::estimate::correlation::{combined_variance, TexelCorrelation};
use crate::lightmap::directional::{reconstruct, Directional};
use crate::lightmap::files::read_exr;
use crate::lightmap::page::{bilinear, bilinear_taps, luminance};
use crate::trace::bvh::BvhQuality;
use crate::trace::sampling::Rng;
use crate::trace::surface::{BakeScene, InstanceLayout, SurfacePoint};
use crate::SolverError;
use glam::{Vec2, Vec3};
use lightbake_scene::{Camera, Scene};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::Path;

/// Options of [`render`].
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Samples per pixel (jittered, box filter).
    pub spp: u32,
    /// Camera index in the scene.
    pub camera: usize,
    /// Radiance seen where rays escape (the sky), overriding the scene's.
    pub sky: Option<crate::trace::sky::Sky>,
    /// Seed.
    pub seed: u64,
    /// Clamp every sample's radiance to [0, 1] before the pixel's samples are averaged: the
    /// expected value of a display-range rasteriser's point sample at the pixel (an emitter's
    /// edge pixel reads its coverage, not 1 whenever a sample touched it), for comparison with
    /// an engine's screenshot. Off (the default): the mean of the samples' HDR radiance, as a
    /// physical camera sees it.
    pub clamp_samples: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 256,
            height: 256,
            spp: 16,
            camera: 0,
            sky: None,
            seed: 0,
            clamp_samples: false,
        }
    }
}

/// Loaded light-map pages of a baked scene and the scene laid out on them.
pub struct LitScene<'a> {
    /// Scene prepared for tracing, with light-map UVs from `TEXCOORD_1`.
    pub bake: BakeScene<'a>,
    /// Page values (linear irradiance / pi).
    pub pages: Vec<Vec<Vec3>>,
    /// Per triangle, its vertex light map (`COLOR_0`), used where it has no texture light map.
    pub vertex: Vec<Option<[Vec3; 3]>>,
    /// Per page, its directional light map when the bake wrote one (`extras.lightbake.directional`):
    /// the mode and the stored planes ([`crate::lightmap::directional::DirectionalPage::stored`]).
    pub directional: Vec<Option<(Directional, Vec<Vec<Vec3>>)>>,
}

/// Reads the light maps named by a baked scene's primitives (`extras.lightbake.lightmap`).
pub fn load_lit<'a>(scene: &'a Scene, base_dir: &Path) -> Result<LitScene<'a>, SolverError> {
    load_lit_with(scene, base_dir, &read_exr)
}

/// [`load_lit`] with another reader of the pages: `read(path of the EXR page)` returns the
/// page's size and linear values (irradiance / pi). `lightbake render --lightmaps png` passes
/// one that decodes the 8-bit `MOZ_lightmap` PNG beside it instead, to measure that path.
pub type PageReader<'r> = dyn Fn(&Path) -> Result<(u32, u32, Vec<Vec3>), SolverError> + 'r;

/// See [`load_lit`] and [`PageReader`].
pub fn load_lit_with<'a>(
    scene: &'a Scene,
    base_dir: &Path,
    read: &PageReader,
) -> Result<LitScene<'a>, SolverError> {
    let mut page_of: HashMap<String, u32> = HashMap::new();
    let mut sizes = Vec::new();
    let mut pages = Vec::new();
    let mut layout: Vec<InstanceLayout> = Vec::new();
    let mut directional: Vec<Option<(Directional, Vec<Vec<Vec3>>)>> = Vec::new();
    for inst in &scene.instances {
        let mesh = &scene.meshes[inst.mesh.0];
        let (Some(uri), Some(uv1)) = (&mesh.lightmap, &mesh.uv1) else {
            layout.push(None);
            continue;
        };
        let page = match page_of.get(uri) {
            Some(p) => *p,
            None => {
                let (w, h, v) = read(&base_dir.join(uri))?;
                sizes.push((w, h));
                pages.push(v);
                directional.push(match &mesh.lightmap_directional {
                    Some((mode, uris)) => Some(read_directional(base_dir, mode, uris, (w, h))?),
                    None => None,
                });
                page_of.insert(uri.clone(), (pages.len() - 1) as u32);
                (pages.len() - 1) as u32
            }
        };
        let (w, h) = sizes[page as usize];
        let scale = Vec2::new(w as f32, h as f32);
        let tris = inst
            .indices
            .chunks_exact(3)
            .map(|t| [0, 1, 2].map(|k| uv1[t[k] as usize] * scale))
            .collect();
        layout.push(Some((page, tris)));
    }
    let bake = BakeScene::new(scene, &layout, sizes, BvhQuality::default())?;
    let mut vertex = Vec::with_capacity(bake.tris.len());
    for inst in &scene.instances {
        let colors = scene.meshes[inst.mesh.0].colors.as_ref();
        for t in inst.indices.chunks_exact(3) {
            vertex.push(colors.map(|c| [0, 1, 2].map(|k| c[t[k] as usize].truncate())));
        }
    }
    Ok(LitScene { bake, pages, vertex, directional })
}

/// Reads a page's directional planes (`extras.lightbake.directional`: the mode and the URIs,
/// relative to `base_dir`; linear EXR, the page's `size`), checking the mode, the plane count
/// and each plane's size.
pub fn read_directional(
    base_dir: &Path,
    mode: &str,
    uris: &[String],
    size: (u32, u32),
) -> Result<(Directional, Vec<Vec<Vec3>>), SolverError> {
    let m = match mode {
        "sh" => Directional::Sh,
        "dominant" => Directional::Dominant,
        other => {
            return Err(SolverError::Unsupported(format!(
                "extras.lightbake.directional: unknown mode {other:?} (sh or dominant)"
            )))
        }
    };
    if uris.len() != m.file_suffixes().len() {
        return Err(SolverError::Unsupported(format!(
            "extras.lightbake.directional: mode {mode} has {} planes, the file names {}",
            m.file_suffixes().len(),
            uris.len()
        )));
    }
    let mut planes = Vec::new();
    for u in uris {
        let path = base_dir.join(u);
        let (w, h, v) = read_exr(&path)?;
        if (w, h) != size {
            return Err(SolverError::Output {
                path,
                message: format!("directional plane is {w}x{h}, its page {}x{}", size.0, size.1),
            });
        }
        planes.push(v);
    }
    Ok((m, planes))
}

/// Camera ray direction (world, unit) through image point `(px, py)` in pixels.
pub fn camera_ray(cam: &Camera, width: u32, height: u32, px: f32, py: f32) -> (Vec3, Vec3) {
    let aspect = width as f32 / height as f32;
    let th = (0.5 * cam.yfov).tan();
    let x = (2.0 * px / width as f32 - 1.0) * th * aspect;
    let y = (1.0 - 2.0 * py / height as f32) * th;
    let d = cam.world_from_camera.transform_vector3(Vec3::new(x, y, -1.0)).normalize();
    (cam.world_from_camera.transform_point3(Vec3::ZERO), d)
}

/// Renders the camera view of a lit scene; returns linear radiance, row-major.
pub fn render(lit: &LitScene, opts: &RenderOptions) -> Result<Vec<Vec3>, SolverError> {
    let s = &lit.bake;
    let cam = s.scene.cameras.get(opts.camera).ok_or(SolverError::NoCamera(opts.camera))?;
    let sky = opts
        .sky
        .clone()
        .or(s.scene.sky.map(crate::trace::sky::Sky::Constant))
        .unwrap_or(crate::trace::sky::Sky::Constant(Vec3::ZERO));
    let (w, h) = (opts.width.max(1), opts.height.max(1));
    let n = opts.spp.max(1);
    let img: Vec<Vec3> = (0..(w * h) as usize)
        .into_par_iter()
        .map(|i| {
            let mut sum = Vec3::ZERO;
            let clamp = if opts.clamp_samples { Vec3::ONE } else { Vec3::INFINITY };
            for_each_camera_sample(cam, w, h, i as u32, opts.seed, n, |o, d, rng| {
                sum += radiance(lit, o, d, &sky, rng).min(clamp)
            });
            sum / n as f32
        })
        .collect();
    Ok(img)
}

/// Calls `f` with each of pixel `i`'s `n` camera rays (origin, unit direction) and the pixel's
/// random stream, jittered over an `n_x x n_y` grid. [`render`] and [`render_noise`] share it,
/// so the noise estimate follows the very samples of the render.
fn for_each_camera_sample(
    cam: &Camera,
    w: u32,
    h: u32,
    i: u32,
    seed: u64,
    n: u32,
    mut f: impl FnMut(Vec3, Vec3, &mut Rng),
) {
    let (x, y) = ((i % w) as f32, (i / w) as f32);
    let mut rng = Rng::new(seed, 0xCA3E, i as u64, 0);
    let nx = (n as f32).sqrt().ceil() as u32;
    for k in 0..n {
        let j = rng.vec2();
        let sx = ((k % nx) as f32 + j.x) / nx as f32;
        let sy = ((k / nx) as f32 + j.y) / n.div_ceil(nx) as f32;
        let (o, d) = camera_ray(cam, w, h, x + sx, y + sy.min(0.9999));
        f(o, d, &mut rng);
    }
}

/// The surface a camera ray sees (alpha-tested and blended surfaces stop it with their
/// opacity's probability, see [`crate::trace::transparency`]), with the hit's barycentrics of
/// vertices 1 and 2, and the tint of the surfaces the ray passed on its way.
fn visible(
    s: &BakeScene,
    o: Vec3,
    d: Vec3,
    rng: &mut Rng,
) -> (Option<(SurfacePoint, [f32; 2])>, Vec3) {
    let (hit, tint) = s.trace(o, d, rng);
    (hit.map(|hit| (s.point(hit.triangle, hit.uv[0], hit.uv[1], d), hit.uv)), tint)
}

/// Light-map page and texel coordinates of a point of triangle `t` at barycentrics `b`.
fn lightmap_uv(s: &BakeScene, t: u32, b: [f32; 2]) -> Option<(u32, Vec2)> {
    let (page, uv) = s.tris[t as usize].lm?;
    Some((page, uv[0] * (1.0 - b[0] - b[1]) + uv[1] * b[0] + uv[2] * b[1]))
}

fn radiance(lit: &LitScene, o: Vec3, d: Vec3, sky: &crate::trace::sky::Sky, rng: &mut Rng) -> Vec3 {
    let s = &lit.bake;
    let (seen, tint) = visible(s, o, d, rng);
    let Some((sp, hb)) = seen else { return tint * sky.radiance(d) };
    let t = sp.triangle;
    let mut l = Vec3::ZERO;
    if sp.front {
        l += s.emission(t, sp.uv0);
    }
    if s.lit_side(&sp) {
        if let Some((page, luv)) = lightmap_uv(s, t, hb) {
            let (pw, ph) = s.pages[page as usize];
            let mut lm = bilinear(&lit.pages[page as usize], pw, ph, luv);
            if let Some((mode, planes)) = &lit.directional[page as usize] {
                // The normal map lights here: the stored irradiance is the vertex normal's.
                let mut pl = [Vec3::ZERO; 4];
                for (k, p) in planes.iter().enumerate().take(4) {
                    pl[k] = bilinear(p, pw, ph, luv);
                }
                let nv = s.vertex_normal(t, hb[0], hb[1]);
                let nv = if sp.front { nv } else { -nv };
                lm = reconstruct(*mode, lm, &pl[..planes.len().min(4)], nv, sp.ns);
            }
            l += s.base_color(s.material(t), sp.uv0).truncate() * lm;
        } else if let Some(c) = lit.vertex[t as usize] {
            // Gouraud-interpolated vertex light map, multiplied like the texture one.
            let b = [1.0 - hb[0] - hb[1], hb[0], hb[1]];
            l += s.base_color(s.material(t), sp.uv0).truncate()
                * (c[0] * b[0] + c[1] * b[1] + c[2] * b[2]);
        }
    }
    tint * l
}

/// The standard deviation of a render's error from its light maps, per block of
/// `block x block` pixels (1: per pixel), in luminance radiance units.
///
/// Noise: each camera sample of [`render`] reads four texels bilinearly times its base colour,
/// so a block's value is a linear combination of texels whose means have the variances
/// `variance[page][texel]`, correlated between texels as `correlation[page]` says
/// ([`TexelCorrelation::independent`] for raw maps; for a denoised map, whose residual error
/// is shared by neighbours, as measured from its residual: [`TexelCorrelation::measure`]).
/// Texels without a variance (padding filled by dilation) take their covered neighbours' mean,
/// since they copy those values.
///
/// Resolution: `detail[page][texel]` is the variance of the lighting inside each texel (see
/// [`crate::lightmap::page::PageResult::detail`]), which the texel's one value cannot follow: one
/// error per texel cell (the texel nearest the sample), shared by every sample of the block
/// that lies in it and independent between cells, so a block's resolution variance is
/// `sum over cells (c_cell^2 d_cell)` with `c_cell` the cell's share of the block. Before,
/// pixels were independent and a pixel's samples saw one error whatever the texels under it:
/// where a pixel spans several texels that over-predicted (`instances` after 4x4: 2.3x).
///
/// Not all of a texel's miss is shared by a block that covers the whole texel, though: the
/// light map's value is the texel's mean, so the part of the miss that varies inside the texel
/// (a normal map's bumps) averages to zero over it. `texel_share[page]`
/// ([`crate::integrator::ProbeStats::texel_share`]) is the part that does not; the rest, for a
/// block that covers a fraction `a` of the texel (its samples' weight in the texel over the
/// whole image's), keeps `min(1, (1 - a) / (3 a))` of its mean square: the variance of a mean
/// of `4 a` of four quarters whose sum is zero. `textured`'s radiosity bakes at 16Ki texels
/// after 4x4 measured 0.35x their prediction with all of it shared. A page without a share
/// reads 1 (all of it shared: the model before).
/// Rows of blocks, top first.
pub fn render_noise(
    lit: &LitScene,
    variance: &[Vec<f32>],
    detail: &[Vec<f32>],
    texel_share: &[f32],
    opts: &RenderOptions,
    block: u32,
    correlation: &[TexelCorrelation],
) -> Result<Vec<f32>, SolverError> {
    let s = &lit.bake;
    let cam = s.scene.cameras.get(opts.camera).ok_or(SolverError::NoCamera(opts.camera))?;
    let (w, h) = (opts.width.max(1), opts.height.max(1));
    let k = block.max(1);
    let (bw, bh) = (w / k, h / k);
    // Padding texels copy their neighbours: dilate the variances as the values were, two
    // rings, taking texels with a variance as the ones to copy.
    let var: Vec<Vec<f32>> = variance
        .iter()
        .zip(&s.pages)
        .map(|(v, &(pw, ph))| {
            let mut p = crate::lightmap::page::PageResult::empty(pw, ph);
            p.value = v.iter().map(|x| Vec3::splat(*x)).collect();
            p.covered = v.iter().map(|x| *x > 0.0).collect();
            crate::lightmap::dilate::dilated(&p, 2).iter().map(|x| x.x).collect()
        })
        .collect();
    let n = opts.spp.max(1);
    let norm = 1.0 / (n * k * k) as f32;
    let per_block: Vec<(f32, Vec<((u32, u32), (f32, f32))>)> = (0..(bw * bh) as usize)
        .into_par_iter()
        .map(|b| {
            let (bx, by) = (b as u32 % bw, b as u32 / bw);
            let mut coef: HashMap<(u32, u32), f32> = HashMap::new();
            // Per texel cell a sample lies in (its nearest texel): the sum of the samples'
            // coefficients and of coefficient x detail. Ordered, so that their sum below does
            // not depend on a hash order (a hash map's made the prediction's last bits differ
            // from run to run).
            let mut cells: std::collections::BTreeMap<(u32, u32), (f32, f32)> =
                std::collections::BTreeMap::new();
            for py in by * k..(by + 1) * k {
                for px in bx * k..(bx + 1) * k {
                    for_each_camera_sample(cam, w, h, py * w + px, opts.seed, n, |o, d, rng| {
                        let (seen, tint) = visible(s, o, d, rng);
                        let Some((sp, hb)) = seen else { return };
                        let Some((page, luv)) =
                            lightmap_uv(s, sp.triangle, hb).filter(|_| s.lit_side(&sp))
                        else {
                            return;
                        };
                        let base = luminance(
                            tint * s.base_color(s.material(sp.triangle), sp.uv0).truncate(),
                        );
                        let (pw, ph) = s.pages[page as usize];
                        let mut d_here = 0.0f32;
                        for (t, wgt) in bilinear_taps(pw, ph, luv) {
                            *coef.entry((page, t)).or_default() += base * wgt * norm;
                            if let Some(d) =
                                detail.get(page as usize).and_then(|d| d.get(t as usize))
                            {
                                d_here += wgt * d;
                            }
                        }
                        let cx = (luv.x.max(0.0) as u32).min(pw.saturating_sub(1));
                        let cy = (luv.y.max(0.0) as u32).min(ph.saturating_sub(1));
                        let c = cells.entry((page, cy * pw + cx)).or_default();
                        c.0 += base * norm;
                        c.1 += base * norm * d_here;
                    });
                }
            }
            // Independent texel errors add in quadrature; a denoised map's, shared with their
            // neighbours', by their correlation (before it was measured, a denoised map's were
            // taken as fully correlated, which after 4x4 predicted the breakfast room at
            // 4 samples per texel 2.1x its measured error).
            let mut entries: Vec<(u32, u32, u32, f32)> = coef
                .iter()
                .map(|(&(page, t), c)| {
                    let pw = s.pages[page as usize].0.max(1);
                    (page, t % pw, t / pw, c * var[page as usize][t as usize].max(0.0).sqrt())
                })
                .collect();
            let noise_var = combined_variance(&mut entries, correlation);
            (noise_var, cells.into_iter().collect())
        })
        .collect();
    // Each texel cell's weight over the whole image, in block order (the same sum every run).
    let mut whole: std::collections::BTreeMap<(u32, u32), f32> = std::collections::BTreeMap::new();
    for (_, cells) in &per_block {
        for &(key, (c, _)) in cells {
            *whole.entry(key).or_default() += c;
        }
    }
    let out: Vec<f32> = per_block
        .par_iter()
        .map(|(noise_var, cells)| {
            // The light map's miss at sub-texel detail is one error per texel cell, shared by
            // every sample in it (a shadow edge through the texel misses the same way for all
            // of them) and independent between cells: a block reading many small texels
            // averages it down, one inside a large texel does not; and of the part that
            // averages to zero over the texel, a block covering most of it keeps little.
            let detail_var: f32 = cells
                .iter()
                .map(|&((page, t), (c, cd))| {
                    if !(c > 0.0) {
                        return 0.0;
                    }
                    let share = texel_share.get(page as usize).copied().unwrap_or(1.0);
                    let a = (c / whole[&(page, t)]).clamp(0.0, 1.0);
                    let inside = if a > 0.0 { ((1.0 - a) / (3.0 * a)).min(1.0) } else { 1.0 };
                    c * cd * (share + (1.0 - share) * inside)
                })
                .sum();
            (noise_var + detail_var).sqrt()
        })
        .collect();
    Ok(out)
}

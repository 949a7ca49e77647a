//! The solver's view of a scene: flat per-triangle arrays over all instances, and what a ray
//! hit needs to know about the surface there (albedo, emission, alpha, normals, light-map UV).

use crate::trace::bvh::{BvhQuality, SceneBvh};
use crate::SolverError;
use glam::{Vec2, Vec3, Vec4};
use lightbake_geometry::tangent::{compute_tangents, TangentMethod};
use lightbake_scene::{AlphaMode, Material, Sampled, Scene};

/// Per-triangle data, indexed like [`SceneBvh::triangles`].
#[derive(Clone, Debug)]
pub struct TriData {
    /// Instance index.
    pub instance: u32,
    /// Material index.
    pub material: u32,
    /// Unit geometric normal (front side, counter-clockwise).
    pub ng: Vec3,
    /// Vertex shading normals (world, unit).
    pub ns: [Vec3; 3],
    /// Vertex tangents (world; w handedness) for normal mapping.
    pub tangent: [Vec4; 3],
    /// Vertex `TEXCOORD_0`.
    pub uv0: [Vec2; 3],
    /// Vertex light-map UV in page texels and the page, if the triangle has texels.
    pub lm: Option<(u32, [Vec2; 3])>,
    /// Area, m^2.
    pub area: f32,
}

/// A point on a surface.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// World position.
    pub p: Vec3,
    /// Unit geometric normal on the side the query came from.
    pub ng: Vec3,
    /// Unit shading normal on that side (normal map applied).
    pub ns: Vec3,
    /// Material texture coordinate.
    pub uv0: Vec2,
    /// Whether the front face was hit.
    pub front: bool,
    /// Triangle index.
    pub triangle: u32,
}

/// How a shading normal's cosine lobe meets the geometric surface, where a normal map (or a
/// smooth vertex normal) tilts it so part of it points into the surface.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NormalLobe {
    /// The part below the surface is folded back above it (mirrored through the geometric
    /// plane): the lobe keeps its integral of pi, so a normal-mapped surface in a furnace reads
    /// the furnace's radiance (energy-conserving; the default). Without it a strong normal map
    /// darkens a surface by `(1 - cos tilt) / 2` per bounce: a third in the furnace test.
    #[default]
    Fold,
    /// The part below the surface is dropped (contributes zero), as Mitsuba 3's normal-mapped
    /// diffuse BSDF and most offline renderers do: energy is lost, but a bake then matches
    /// their renders. The Mitsuba comparison uses it.
    Clip,
}

impl SurfacePoint {
    /// The shading cosine towards `dir` under `lobe`, zero for directions below the geometric
    /// surface. [`NormalLobe::Fold`]: `max(0, ns . dir) + max(0, ns . R dir)`, where `R`
    /// mirrors `dir` through the geometric plane (the energy-conserving intent of Schüssler et
    /// al. 2017's microfacet normal mapping, with a mirror lobe rather than their second
    /// facet). [`NormalLobe::Clip`]: `max(0, ns . dir)`. Both equal `ns . dir` where `ns = ng`.
    pub fn lobe_cos(&self, dir: Vec3, lobe: NormalLobe) -> f32 {
        let g = self.ng.dot(dir);
        if g <= 0.0 {
            return 0.0;
        }
        match lobe {
            NormalLobe::Fold => {
                self.ns.dot(dir).max(0.0) + self.ns.dot(dir - 2.0 * g * self.ng).max(0.0)
            }
            NormalLobe::Clip => self.ns.dot(dir).max(0.0),
        }
    }

    /// A direction with pdf [`SurfacePoint::lobe_cos`] / pi (where that is positive):
    /// cosine-distributed about the shading normal; under [`NormalLobe::Fold`] mirrored
    /// through the geometric plane when it points into the surface, under
    /// [`NormalLobe::Clip`] left there (its `lobe_cos` is zero: the sample counts as black).
    pub fn sample_lobe(&self, u: Vec2, lobe: NormalLobe) -> Vec3 {
        let d = crate::trace::sampling::cosine_hemisphere(self.ns, u);
        let g = self.ng.dot(d);
        if g < 0.0 && lobe == NormalLobe::Fold {
            (d - 2.0 * g * self.ng).normalize_or(self.ng)
        } else {
            d
        }
    }
}

/// The scene prepared for tracing.
pub struct BakeScene<'a> {
    /// The source scene.
    pub scene: &'a Scene,
    /// The BVH over all triangles.
    pub bvh: SceneBvh,
    /// Per triangle.
    pub tris: Vec<TriData>,
    /// Light-map page sizes, texels.
    pub pages: Vec<(u32, u32)>,
    /// Whether any material needs an alpha test in traversal.
    pub alpha_test: bool,
    /// Vertices whose tangent frame fell back to the normal alone.
    pub tangent_fallbacks: usize,
    /// Size of the scene (bounding-box diagonal, metres), for scale-invariant tolerances (the
    /// seam finder's position quantum; ray offsets follow each point's own magnitude).
    pub extent: f32,
    /// How shading lobes meet the geometric surface (both solvers, direct light included).
    pub lobe: NormalLobe,
}

/// An instance's world tangents (`w` the handedness) as the bake and every renderer of its
/// light maps use them, and how many vertices fell back to a frame from the normal alone: the
/// file's `TANGENT`, else, for a normal-mapped material, Lengyel's from `TEXCOORD_0` (glTF's
/// bitangent, the normal map's +Y, points towards decreasing v, as MikkTSpace gives it on
/// `(u, 1 - v)`: v is flipped so the handedness sign means the same), else +X.
pub fn instance_tangents(
    inst: &lightbake_scene::Instance,
    uv0: Option<&[Vec2]>,
    normal_mapped: bool,
) -> (Vec<Vec4>, usize) {
    match (&inst.tangents, normal_mapped) {
        (Some(t), _) => (t.clone(), 0),
        (None, true) => {
            let flipped: Option<Vec<Vec2>> =
                uv0.map(|u| u.iter().map(|t| Vec2::new(t.x, 1.0 - t.y)).collect());
            let f = compute_tangents(
                &inst.positions,
                &inst.normals,
                flipped.as_deref(),
                &inst.indices,
                TangentMethod::Lengyel,
            );
            (f.tangents, f.fallback_vertices)
        }
        (None, false) => (vec![Vec4::X; inst.positions.len()], 0),
    }
}

/// Per instance, the light-map layout the bake uses: for each of the instance's triangles (in
/// `Instance::indices` order), the page and the three corner UVs in texels.
pub type InstanceLayout = Option<(u32, Vec<[Vec2; 3]>)>;

impl<'a> BakeScene<'a> {
    /// Flattens `scene` with the given light-map layout (one entry per instance; `None` for
    /// instances with no light map) and builds the BVH.
    pub fn new(
        scene: &'a Scene,
        layout: &[InstanceLayout],
        pages: Vec<(u32, u32)>,
        quality: BvhQuality,
    ) -> Result<Self, SolverError> {
        let mut tris = Vec::with_capacity(scene.triangle_count());
        let mut world = Vec::with_capacity(scene.triangle_count());
        let mut fallbacks = 0;
        for (ii, inst) in scene.instances.iter().enumerate() {
            let mesh = &scene.meshes[inst.mesh.0];
            let mat = &scene.materials[mesh.material.0];
            let uv0 = mesh.uv0.as_deref();
            // Tangents: the file's, else Lengyel's from TEXCOORD_0 (only needed for normal maps).
            let (tangents, f) = instance_tangents(inst, uv0, mat.normal_texture.is_some());
            fallbacks += f;
            let lay = layout.get(ii).and_then(|l| l.as_ref());
            for (t, c) in inst.indices.chunks_exact(3).enumerate() {
                let v = [c[0] as usize, c[1] as usize, c[2] as usize];
                let p = v.map(|k| inst.positions[k]);
                let n = (p[1] - p[0]).cross(p[2] - p[0]);
                let area = 0.5 * n.length();
                let ng = n.normalize_or(inst.normals[v[0]]);
                tris.push(TriData {
                    instance: ii as u32,
                    material: mesh.material.0 as u32,
                    ng,
                    ns: v.map(|k| inst.normals[k]),
                    tangent: v.map(|k| tangents[k]),
                    uv0: v.map(|k| uv0.map_or(Vec2::ZERO, |u| u[k])),
                    lm: lay.map(|(page, uvs)| (*page, uvs[t])),
                    area,
                });
                world.push(p);
            }
        }
        let alpha_test = scene
            .materials
            .iter()
            .any(|m| m.alpha_mode != AlphaMode::Opaque || m.transmission > 0.0);
        let extent = scene.bounds().map_or(1.0, |b| (b.max - b.min).length());
        let bvh = SceneBvh::build(world, quality)?;
        Ok(BakeScene {
            scene,
            bvh,
            tris,
            pages,
            alpha_test,
            tangent_fallbacks: fallbacks,
            extent,
            lobe: NormalLobe::default(),
        })
    }

    /// Replaces the light-map layout (as [`BakeScene::new`] takes it) and the page sizes, the
    /// geometry and BVH kept: for the stages after the palette repacked the pages.
    pub fn set_light_map_layout(&mut self, layout: &[InstanceLayout], pages: Vec<(u32, u32)>) {
        let mut k = 0;
        for (ii, inst) in self.scene.instances.iter().enumerate() {
            let lay = layout.get(ii).and_then(|l| l.as_ref());
            for t in 0..inst.indices.len() / 3 {
                self.tris[k].lm = lay.map(|(page, uvs)| (*page, uvs[t]));
                k += 1;
            }
        }
        self.pages = pages;
    }

    /// A ray origin just off the surface at `p`, a point of triangle `t`, on the side of `n`
    /// (see [`crate::trace::bvh::offset_ray_origin`]: the offset follows the point's own magnitude).
    pub fn offset(&self, p: Vec3, n: Vec3, t: u32) -> Vec3 {
        crate::trace::bvh::offset_ray_origin(p, n, &self.bvh.triangles[t as usize])
    }

    /// The material of triangle `t`.
    pub fn material(&self, t: u32) -> &Material {
        &self.scene.materials[self.tris[t as usize].material as usize]
    }

    /// Base colour (linear RGBA) at `uv0` of material `m`.
    pub fn base_color(&self, m: &Material, uv0: Vec2) -> Vec4 {
        let mut c = m.base_color_factor;
        if let Some(r) = m.base_color_texture {
            if let Some(tex) = self.scene.textures.get(r.texture.0) {
                c *= tex.sample(uv0, true);
            }
        }
        c
    }

    /// Diffuse albedo at a point, each channel clamped below 1 so every bounce loses energy.
    pub fn albedo(&self, t: u32, uv0: Vec2) -> Vec3 {
        self.base_color(self.material(t), uv0).truncate().clamp(Vec3::ZERO, Vec3::splat(0.999))
    }

    /// Emitted radiance of the front face at `uv0`.
    pub fn emission(&self, t: u32, uv0: Vec2) -> Vec3 {
        let m = self.material(t);
        let mut e = m.emission();
        if e == Vec3::ZERO {
            return e;
        }
        if let Some(r) = m.emissive_texture {
            if let Some(tex) = self.scene.textures.get(r.texture.0) {
                e *= tex.sample(uv0, true).truncate();
            }
        }
        e
    }

    /// Interpolated `TEXCOORD_0`.
    pub fn uv0_at(&self, t: u32, b1: f32, b2: f32) -> Vec2 {
        let d = &self.tris[t as usize];
        d.uv0[0] * (1.0 - b1 - b2) + d.uv0[1] * b1 + d.uv0[2] * b2
    }

    /// The fraction of the surface that is there at this hit: alpha for `BLEND` (glTF's over
    /// operator), the alpha test for `MASK` (0 or 1), 1 for opaque surfaces.
    pub fn coverage(&self, t: u32, b1: f32, b2: f32) -> f32 {
        let m = self.material(t);
        match m.alpha_mode {
            AlphaMode::Opaque => 1.0,
            AlphaMode::Mask => {
                if self.base_color(m, self.uv0_at(t, b1, b2)).w >= m.alpha_cutoff {
                    1.0
                } else {
                    0.0
                }
            }
            AlphaMode::Blend => self.base_color(m, self.uv0_at(t, b1, b2)).w.clamp(0.0, 1.0),
        }
    }

    /// Probability that a ray stops at this hit: the coverage times (1 - transmission) (a
    /// `MASK` cut-out where it is there stops the ray whatever its transmission). Rays that
    /// pass are tinted by [`BakeScene::pass_tint`] ([`crate::trace::transparency`]).
    pub fn opacity(&self, t: u32, b1: f32, b2: f32) -> f32 {
        let m = self.material(t);
        let coverage = self.coverage(t, b1, b2);
        match m.alpha_mode {
            AlphaMode::Mask => coverage,
            _ => coverage * (1.0 - m.transmission.clamp(0.0, 1.0)),
        }
    }

    /// The surface point of a hit at barycentrics `(b1, b2)` seen from direction `wo_dir`
    /// (the ray direction, pointing into the surface).
    pub fn point(&self, t: u32, b1: f32, b2: f32, ray_dir: Vec3) -> SurfacePoint {
        let d = &self.tris[t as usize];
        let tri = &self.bvh.triangles[t as usize];
        let b0 = 1.0 - b1 - b2;
        let p = tri[0] * b0 + tri[1] * b1 + tri[2] * b2;
        let front = d.ng.dot(ray_dir) < 0.0;
        let uv0 = d.uv0[0] * b0 + d.uv0[1] * b1 + d.uv0[2] * b2;
        let mut ns = (d.ns[0] * b0 + d.ns[1] * b1 + d.ns[2] * b2).normalize_or(d.ng);
        ns = self.apply_normal_map(t, ns, b0, b1, b2, uv0);
        let (ng, ns) = if front { (d.ng, ns) } else { (-d.ng, -ns) };
        SurfacePoint { p, ng, ns, uv0, front, triangle: t }
    }

    /// The interpolated vertex normal (unit, world, front side) at barycentrics `(b1, b2)` of
    /// triangle `t`: the shading normal before the normal map.
    pub fn vertex_normal(&self, t: u32, b1: f32, b2: f32) -> Vec3 {
        let d = &self.tris[t as usize];
        (d.ns[0] * (1.0 - b1 - b2) + d.ns[1] * b1 + d.ns[2] * b2).normalize_or(d.ng)
    }

    /// The shading normal perturbed by the material's normal map through the tangent frame.
    pub fn apply_normal_map(&self, t: u32, ns: Vec3, b0: f32, b1: f32, b2: f32, uv0: Vec2) -> Vec3 {
        let m = self.material(t);
        let Some(r) = m.normal_texture else { return ns };
        let Some(tex) = self.scene.textures.get(r.texture.0) else { return ns };
        let d = &self.tris[t as usize];
        let tg = d.tangent[0] * b0 + d.tangent[1] * b1 + d.tangent[2] * b2;
        let tan = (tg.truncate() - ns * ns.dot(tg.truncate()))
            .normalize_or(lightbake_geometry::tangent::orthonormal_basis(ns).0);
        let w = if tg.w < 0.0 { -1.0 } else { 1.0 };
        let bit = ns.cross(tan) * w;
        let s = tex.sample(uv0, false);
        let tn = Vec3::new(
            (2.0 * s.x - 1.0) * m.normal_scale,
            (2.0 * s.y - 1.0) * m.normal_scale,
            2.0 * s.z - 1.0,
        );
        (tan * tn.x + bit * tn.y + ns * tn.z).normalize_or(ns)
    }

    /// Whether the surface at a hit reflects light on the side that was hit: front faces
    /// always, back faces only for double-sided materials (single-sided back faces are black,
    /// as Mitsuba's one-sided diffuse BSDF).
    pub fn lit_side(&self, sp: &SurfacePoint) -> bool {
        sp.front || self.material(sp.triangle).double_sided
    }
}

//! The chart-level palette ([`lightbake_solver::palette`]): congruent charts of separate meshes
//! and of mirrored instances share texels when their light agrees, a shadow keeps a chart its
//! own, a uniformly lit wall becomes a constant, and the noise data survive the repack.

mod common;
use common::*;
use glam::{Mat4, Vec2, Vec3};
use lightbake_geometry::unwrap::Density;
use lightbake_scene::*;
use lightbake_solver::bake::{BakeOptions, BakeResult};

/// An L of a 2 m x 2 m floor and a 2 m x 1 m wall along its back edge, as one mesh
/// with its positions moved by `at` (baked into the mesh, so two copies are separate meshes of
/// the same geometry at different places). Black, under a constant sky, the floor sees half
/// the sky at the wall's foot and most of it at its front; the wall half at its top and a
/// quarter at its foot: neither is uniform.
fn l_mesh(at: Vec3, material: usize) -> Mesh {
    let p = [
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(2.0, 0.0, 2.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(2.0, 1.0, 0.0),
    ]
    .map(|q| q + at);
    // Floor (facing +y) split into a 4 x 4 grid would add nothing here: two triangles each.
    let indices = vec![0, 1, 2, 0, 2, 3, 0, 3, 5, 0, 5, 4];
    let normals = area_weighted_normals(&p, &indices);
    Mesh {
        name: "L".into(),
        gltf_mesh: 0,
        gltf_primitive: 0,
        positions: p.to_vec(),
        normals,
        tangents: None,
        uv0: None,
        uv1: None,
        colors: None,
        indices,
        material: MaterialId(material),
        lightmap: None,
        lightmap_directional: None,
    }
}

/// The palette's tolerance in the tests that share charts.
const TOLERANCE: f32 = 0.05;

fn opts(tol: Option<f32>) -> BakeOptions {
    // 20 texels per metre: the floor is 40 x 40 texels; 256 samples keep the texels' noise
    // near 1%, well under the tolerance, so matching is decided by the light, not the noise.
    BakeOptions {
        samples: Some(256),
        density: Density::TexelsPerUnit(20.0),
        sky: Some(Vec3::ONE),
        dedup_tolerance: tol,
        ..Default::default()
    }
}

/// Points of an L in its own frame: on the floor and on the wall, away from the edges.
fn l_points() -> Vec<Vec3> {
    let mut v = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            let (a, b) = (0.1 + 1.8 * i as f32 / 7.0, 0.1 + 1.8 * j as f32 / 7.0);
            v.push(Vec3::new(a, 0.0, b));
            v.push(Vec3::new(a, 0.05 + 0.9 * j as f32 / 7.0, 0.0));
        }
    }
    v
}

fn page_bytes(r: &BakeResult) -> u64 {
    r.pages.iter().map(|p| p.width as u64 * p.height as u64 * 12).sum()
}

#[test]
fn separate_meshes_of_the_same_geometry_and_a_mirrored_copy_share_their_charts() {
    // Three Ls 6 m apart under a unit sky (far enough that each sees the others only near the
    // horizon: their light agrees to well under the tolerance): two separate meshes of the
    // same geometry at different places, and an instance of the first mirrored in x (its
    // triangles' windings reverse, so its charts match through a corner permutation). Its
    // light is the first's mirrored: a constant sky is symmetric.
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.add(l_mesh(Vec3::ZERO, m), Mat4::IDENTITY);
    b.add(l_mesh(Vec3::new(6.0, 0.0, 0.0), m), Mat4::IDENTITY);
    let mirrored = Instance::new(
        &b.scene.meshes[0],
        MeshId(0),
        0,
        "mirror".into(),
        Mat4::from_translation(Vec3::new(-4.0, 0.0, 0.0))
            * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
    )
    .unwrap();
    assert!(mirrored.flipped);
    b.scene.instances.push(mirrored);
    let scene = b.scene;
    let plain = run(&scene, &opts(None));
    let dedup = run(&scene, &opts(Some(TOLERANCE)));
    let s = dedup.dedup.as_ref().expect("dedup ran");
    eprintln!("{s:?}");
    // Each L is two charts (floor, wall): the second and the mirrored one read the first's.
    assert_eq!(s.charts_before, 6, "{s:?}");
    assert_eq!(s.charts_shared + s.charts_constant, 4, "{s:?}");
    assert_eq!(s.blocks_after, 1, "only the first L keeps texels: {s:?}");
    // A third of the texels; the page shrinks with them (its padding and shape cost a bit).
    assert!((s.texels_after as f64) < 0.4 * s.texels_before as f64, "{s:?}");
    assert!(
        (page_bytes(&dedup) as f64) < 0.5 * page_bytes(&plain) as f64,
        "{} vs {}",
        page_bytes(&dedup),
        page_bytes(&plain)
    );
    // What every L reads after dedup against what it baked itself. The palette accepts a
    // stand-in within the tolerance (0.05) plus twice the noise per point, and within the
    // tolerance over each 4 x 4 block and the chart; here its third rule also stores the
    // shared charts at 1/16 of the density (their light is smooth, as the denoiser's quadratic
    // fit leaves it), which the reads show: mean 3.8% and worst 7.9% (24 texels in all). The
    // sharing
    // itself is exact: the second L and the mirrored one read the first L's texels, so at
    // corresponding points the three read the same light to rounding.
    let placements = [
        Mat4::IDENTITY,
        Mat4::from_translation(Vec3::new(6.0, 0.0, 0.0)),
        Mat4::from_translation(Vec3::new(-4.0, 0.0, 0.0))
            * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
    ];
    for (inst, world) in placements.iter().enumerate() {
        let (mut worst, mut sum, mut shared) = (0.0f32, 0.0f32, 0.0f32);
        for q in l_points() {
            let p = world.transform_point3(q);
            let (a, b) =
                (value_bilinear(&scene, &plain, inst, p), value_bilinear(&scene, &dedup, inst, p));
            let e = (a - b).abs().max_element() / a.max_element();
            worst = worst.max(e);
            sum += e;
            let first = value_bilinear(&scene, &dedup, 0, q);
            shared = shared.max((b - first).abs().max_element() / first.max_element());
        }
        let mean = sum / l_points().len() as f32;
        eprintln!(
            "L {inst}: worst {worst:.4}, mean {mean:.4}; against the first L's reads {shared:.2e}"
        );
        // The palette's own rules are the bounds: a chart's mean within the tolerance, and a
        // point within the tolerance plus the noise of the difference of two texels (3 of its
        // standard deviations: the L's points are not the palette's own sample points). The
        // texels' relative noise is the plain bake's, `page_noise` (a mean absolute error,
        // sqrt(2/pi) of a standard deviation).
        let sigma = plain.page_noise()[0] as f32 / (2.0 / std::f32::consts::PI).sqrt();
        let point_bound = TOLERANCE + 3.0 * 2f32.sqrt() * sigma;
        assert!(
            worst <= point_bound && mean <= TOLERANCE,
            "L {inst}: worst {worst} (bound {point_bound}), mean {mean} (bound {TOLERANCE})"
        );
        assert!(
            shared < 1e-4,
            "L {inst} reads {shared} off the first L's light at the same points"
        );
    }
    // The shared charts read the first L's texels: the second L's light-map UVs are the first's.
    let uv = |i: usize| {
        let iu = &dedup.layout.instances[i];
        let mut v: Vec<(i64, i64)> = iu
            .uv_texels
            .iter()
            .map(|q| ((q.x * 64.0).round() as i64, (q.y * 64.0).round() as i64))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    assert_eq!(uv(0), uv(1));
    assert_eq!(uv(0), uv(2));
}

/// A black floor of 4 m x 4 m at `at` under its own point light 1 m above its centre (the
/// other floors are 100 m away: their lights add under 1e-5 of its own).
fn lit_floor(b: &mut Builder, m: usize, at: Vec3) {
    b.add(
        quad_mesh(
            "floor",
            [
                Vec3::new(-2.0, 0.0, -2.0),
                Vec3::new(-2.0, 0.0, 2.0),
                Vec3::new(2.0, 0.0, 2.0),
                Vec3::new(2.0, 0.0, -2.0),
            ]
            .map(|q| q + at),
            m,
        ),
        Mat4::IDENTITY,
    );
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 3.0,
        range: None,
        position: at + Vec3::new(0.0, 1.0, 0.0),
        direction: Vec3::NEG_Y,
        node: 0,
    });
}

#[test]
fn a_shadowed_chart_keeps_its_texels_and_an_unshadowed_twin_shares() {
    // Three congruent floors, each under its own point light (the same bright-centre falloff,
    // not uniform): one has a small black card between light and floor casting a shadow near
    // its centre. At tolerance 0.05 the two unshadowed floors share one chart; the shadowed
    // one keeps its own, and its shadow survives the repack exactly.
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    lit_floor(&mut b, m, Vec3::ZERO);
    lit_floor(&mut b, m, Vec3::new(100.0, 0.0, 0.0));
    lit_floor(&mut b, m, Vec3::new(0.0, 0.0, 100.0));
    // The card: 0.4 m square at 0.5 m over the shadowed floor, facing down (its top is unlit).
    b.add(
        quad_mesh(
            "card",
            [
                Vec3::new(0.1, 0.5, 0.1),
                Vec3::new(0.5, 0.5, 0.1),
                Vec3::new(0.5, 0.5, 0.5),
                Vec3::new(0.1, 0.5, 0.5),
            ]
            .map(|q| q + Vec3::new(0.0, 0.0, 100.0)),
            m,
        ),
        Mat4::IDENTITY,
    );
    let scene = b.scene;
    let o = |tol| BakeOptions {
        samples: Some(64),
        density: Density::TexelsPerUnit(8.0),
        dedup_tolerance: tol,
        ..Default::default()
    };
    let plain = run(&scene, &o(None));
    let dedup = run(&scene, &o(Some(0.05)));
    let s = dedup.dedup.as_ref().unwrap();
    eprintln!("{s:?}");
    // The card (unlit both sides: zero, uniform) is a constant; one unshadowed floor reads the
    // other's chart; the shadowed floor is kept.
    assert_eq!((s.charts_before, s.charts_shared, s.charts_constant), (4, 1, 1), "{s:?}");
    let iu = |r: &BakeResult, i: usize| r.layout.instances[i].uv_texels.clone();
    assert_ne!(iu(&dedup, 2), iu(&dedup, 0), "the shadowed floor must not read an unshadowed one");
    // The shadow (its centre under the card's, at (0.6, 0, 100.6)... (0.2, 0, 100.2) from the
    // light at (0, 1, 100): the card's centre (0.3, 0.5, 100.3) projects to (0.6, 0, 100.6))
    // reads the same before and after: the kept chart's texels are copied, not resampled.
    let p = Vec3::new(0.6, 0.0, 100.6);
    let (a, c) = (value_bilinear(&scene, &plain, 2, p), value_bilinear(&scene, &dedup, 2, p));
    let lit = value_bilinear(&scene, &plain, 0, Vec3::new(0.6, 0.0, 0.6));
    assert!(a.x < 0.2 * lit.x, "the point is in the shadow: {a} vs lit {lit}");
    assert_eq!(a, c, "the shadowed chart's texels are copied exactly");
}

#[test]
fn a_uniformly_lit_wall_becomes_a_constant_with_the_closed_form_value() {
    // A wall facing +z under a sun 60 degrees off its normal (irradiance 2: E / pi =
    // 2 cos 60 / pi on the wall), nothing else: every sample is exactly that, so the wall is
    // one constant cell and reads the closed form everywhere after the repack.
    let mut b = Builder::new();
    let m = b.material(mat(0.5, Vec3::ZERO));
    b.add(
        quad_mesh(
            "wall",
            [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(3.0, 0.0, 0.0),
                Vec3::new(3.0, 2.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ],
            m,
        ),
        Mat4::IDENTITY,
    );
    let to_sun = Vec3::new(60f32.to_radians().sin(), 0.0, 60f32.to_radians().cos());
    b.scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 2.0,
        range: None,
        position: Vec3::ZERO,
        direction: -to_sun,
        node: 0,
    });
    let scene = b.scene;
    let o = |tol| BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        dedup_tolerance: tol,
        ..Default::default()
    };
    let plain = run(&scene, &o(None));
    let dedup = run(&scene, &o(Some(0.02)));
    let s = dedup.dedup.as_ref().unwrap();
    assert_eq!((s.charts_constant, s.constants), (1, 1), "{s:?}");
    assert!(
        page_bytes(&dedup) * 20 < page_bytes(&plain),
        "{} vs {}",
        page_bytes(&dedup),
        page_bytes(&plain)
    );
    let want = 2.0 * 0.5 / std::f32::consts::PI;
    for (x, y) in [(0.1, 0.1), (1.5, 1.0), (2.9, 1.9)] {
        let v = value_bilinear(&scene, &dedup, 0, Vec3::new(x, y, 0.0));
        assert!((v.x - want).abs() < 1e-5 * want, "{v} vs {want}");
    }
}

#[test]
fn the_noise_the_report_reads_is_the_same_after_dedup() {
    // The three Ls of the first test at 16 samples (noise about 4% a texel): dedup keeps the
    // first L's charts, whose texels (with their variance) are copied; the others' noise was
    // the same noise. The report's noise (relative L1 over all texels) thus agrees within the
    // tolerance's share: 10% (the copies' noise is of the same size, not the same values).
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.add(l_mesh(Vec3::ZERO, m), Mat4::IDENTITY);
    b.add(l_mesh(Vec3::new(6.0, 0.0, 0.0), m), Mat4::IDENTITY);
    let scene = b.scene;
    let o = |tol| BakeOptions {
        samples: Some(16),
        denoise: lightbake_solver::bake::DenoiseMode::Off,
        ..opts(tol)
    };
    let plain = run(&scene, &o(None));
    let dedup = run(&scene, &o(Some(0.1)));
    let s = dedup.dedup.as_ref().unwrap();
    assert!(s.charts_shared >= 1, "{s:?}");
    let noise = |r: &BakeResult| {
        let (s, m) = r
            .pages
            .iter()
            .map(|p| p.sums(|i| p.variance[i]))
            .fold((0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1));
        s / m
    };
    let (a, d) = (noise(&plain), noise(&dedup));
    eprintln!("noise: plain {a:.5}, dedup {d:.5}");
    assert!(a > 0.01 && (d / a - 1.0).abs() < 0.1, "{d} vs {a}");
    // And the samples and validity the masks read are the bake's own.
    for p in &dedup.pages {
        for i in 0..p.value.len() {
            if p.covered[i] {
                assert_eq!(p.samples[i], 16);
            }
        }
    }
    let _ = Vec2::ZERO;
}

#[test]
fn a_smooth_chart_is_stored_at_a_lower_density_and_reads_the_closed_form() {
    // A black 4 m floor (one chart) under a point light 3 m above its centre: irradiance
    // I h / d^3, smooth but not uniform (it falls to 0.44 of the centre's at the corners), and
    // no noise (a point light's shadow ray at a fixed sample point is exact; nothing bounces).
    // At tolerance 0.05 the palette stores it at a fraction of the density (the box filter of
    // a smooth light read back bilinearly is within a fraction of a percent of it), the page
    // shrinks by more than 3x, and every point reads the closed form within the tolerance.
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.add(
        quad_mesh(
            "floor",
            [
                Vec3::new(-2.0, 0.0, -2.0),
                Vec3::new(-2.0, 0.0, 2.0),
                Vec3::new(2.0, 0.0, 2.0),
                Vec3::new(2.0, 0.0, -2.0),
            ],
            m,
        ),
        Mat4::IDENTITY,
    );
    let (h, intensity) = (3.0f32, 9.0f32);
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity,
        range: None,
        position: Vec3::new(0.0, h, 0.0),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let scene = b.scene;
    let o = |tol| BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        dedup_tolerance: tol,
        ..Default::default()
    };
    let plain = run(&scene, &o(None));
    let dedup = run(&scene, &o(Some(0.05)));
    let s = dedup.dedup.as_ref().unwrap();
    eprintln!("{s:?}; bytes {} -> {}", page_bytes(&plain), page_bytes(&dedup));
    assert_eq!((s.charts_before, s.charts_reduced, s.charts_constant), (1, 1, 0), "{s:?}");
    // Measured: 62,208 -> 3,072 bytes (1/8 of the density, plus padding).
    assert!(
        page_bytes(&dedup) * 10 < page_bytes(&plain),
        "{} vs {}",
        page_bytes(&dedup),
        page_bytes(&plain)
    );
    let closed = |p: Vec3| {
        let d = (Vec3::new(0.0, h, 0.0) - p).length();
        intensity * h / (d * d * d) / std::f32::consts::PI
    };
    let (mut worst, mut sum, mut n) = (0.0f32, 0.0f32, 0);
    for i in 0..=20 {
        for j in 0..=20 {
            // Up to 2 cm from the floor's edges: the reduced texels there are the widest.
            let p = Vec3::new(-1.98 + 3.96 * i as f32 / 20.0, 0.0, -1.98 + 3.96 * j as f32 / 20.0);
            let e = (value_bilinear(&scene, &dedup, 0, p).x - closed(p)).abs() / closed(p);
            worst = worst.max(e);
            sum += e;
            n += 1;
        }
    }
    eprintln!("reduced floor against I h / (pi d^3): worst {worst:.4}, mean {:.4}", sum / n as f32);
    // Measured: worst 0.93%, mean 0.20% (the light is noise-free, so this is the reduction's
    // own error; the tolerance allows 5% a point). The box filter without the least-squares
    // fit gave 4.0% and 0.61% (its border texels hold only the inner side of their box).
    assert!(worst < 0.02 && sum / (n as f32) < 0.005, "worst {worst}, mean {}", sum / n as f32);
    // The report's own measure of the change (every sample point of the chart, read through
    // its new UVs) agrees with that: 0.22% mean, 1.2% worst.
    assert!(s.mean_change < 0.005 && s.max_error < 0.02, "{s:?}");
}

#[test]
fn a_sharp_shadow_keeps_its_density() {
    // The sun's shadow edge of a ledge on the floor below (x = 1 on the floor; the lit side
    // receives E = 3 cos 45): a step that the box filter of a reduced copy would smear over
    // one of its texels, far beyond the tolerance, so the floor keeps its texels; the ledge
    // (facing up, all of it in the sun) is uniform and becomes a constant.
    let (b, _) = shadow_edge_scene();
    let scene = b.scene;
    let o = |tol| BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        dedup_tolerance: tol,
        ..Default::default()
    };
    let plain = run(&scene, &o(None));
    let dedup = run(&scene, &o(Some(0.05)));
    let s = dedup.dedup.as_ref().unwrap();
    eprintln!("{s:?}");
    assert_eq!((s.charts_before, s.charts_reduced, s.charts_constant), (2, 0, 1), "{s:?}");
    // Across the edge the floor reads what it baked, texel for texel (copied, not filtered).
    for k in 0..40 {
        let p = Vec3::new(0.8 + 0.01 * k as f32, 0.0, 0.3);
        assert_eq!(
            value_bilinear(&scene, &plain, 0, p),
            value_bilinear(&scene, &dedup, 0, p),
            "at {p}"
        );
    }
}

#[test]
fn a_uniform_chart_of_invalid_texels_keeps_its_light_as_a_constant() {
    // A wall under a sun 60 degrees off its normal (uniform: E / pi = 2 cos 60 / pi) beside a
    // floor lit at 2 cos 30 (brighter), baked without the palette; then the wall's texels are
    // marked invalid, as a face buried in other geometry has them (its values are what
    // dilation gave it), and the palette runs on that. The wall is uniform, so it becomes a
    // constant cell, and the cell is invalid. Found by the palette's error measured on its
    // output (every chart's sample points read through its new UVs on the new page): the
    // repack's dilation refilled the invalid cell from its new neighbours (the floor's light
    // here; 2-6x their own light for such cells in the breakfast room).
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.add(
        quad_mesh(
            "wall",
            [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(3.0, 0.0, 0.0),
                Vec3::new(3.0, 2.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ],
            m,
        ),
        Mat4::IDENTITY,
    );
    b.floor(0.0, 3.0, 0.5, 3.5, 0.0, m, true);
    let to_sun = Vec3::new(0.0, 60f32.to_radians().sin(), 60f32.to_radians().cos());
    b.scene.lights.push(Light {
        name: "sun".into(),
        kind: LightKind::Directional { angular_diameter: 0.0 },
        color: Vec3::ONE,
        intensity: 2.0,
        range: None,
        position: Vec3::ZERO,
        direction: -to_sun,
        node: 0,
    });
    let scene = b.scene;
    let o = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        ..Default::default()
    };
    let mut r = run(&scene, &o);
    let wall = 0;
    let before = value_bilinear(&scene, &r, wall, Vec3::new(1.5, 1.0, 0.0));
    let want = 2.0 * 60f32.to_radians().cos() / std::f32::consts::PI;
    assert!((before.x - want).abs() < 1e-4, "{before} vs {want}");
    // The wall's own texels (those its triangles touch), marked invalid.
    let iu = &r.layout.instances[wall];
    let page = &mut r.pages[iu.page];
    let (w, h) = (page.width, page.height);
    for t in 0..iu.indices.len() / 3 {
        let q = [0, 1, 2].map(|k| iu.uv_texels[iu.indices[3 * t + k] as usize]);
        lightbake_geometry::metrics::touched_texels(&q, w, h, |x, y| {
            page.invalid[(y * w + x) as usize] = true
        });
    }
    let s = lightbake_solver::palette::dedup(
        &scene,
        &mut r.layout,
        &mut r.pages,
        &lightbake_solver::bake::unwrap_options(&o),
        0.05,
    )
    .unwrap();
    eprintln!("{s:?}");
    assert_eq!(s.charts_constant, 2, "wall and floor are uniform: {s:?}");
    let after = value_bilinear(&scene, &r, wall, Vec3::new(1.5, 1.0, 0.0));
    assert!(
        (after - before).abs().max_element() < 1e-4,
        "the invalid wall's cell reads {after}, it baked {before}"
    );
    assert!(s.max_error < 1e-3, "{s:?}");
}

#[test]
fn seams_the_palette_changes_are_stitched_again() {
    // Two coplanar 2 m x 4 m floors, separate meshes meeting at x = 0, under a point light 3 m
    // above the seam: smooth light, so the palette stores both at a lower density, and each
    // meets the other within the tolerance, not exactly. The bake stitches the seams the
    // palette changed again, each texel held by how much surface reads it (here 256: both
    // sides are at 1/16), so the seam closes part way: measured 2.09% -> 1.07% mean mismatch;
    // it must at least fall by 40%, and either side must read the closed form within 2%.
    let mut b = Builder::new();
    let m = b.material(mat(0.0, Vec3::ZERO));
    b.floor(-2.0, 0.0, -2.0, 2.0, 0.0, m, true);
    b.floor(0.0, 2.0, -2.0, 2.0, 0.0, m, true);
    b.scene.lights.push(Light {
        name: "p".into(),
        kind: LightKind::Point,
        color: Vec3::ONE,
        intensity: 9.0,
        range: None,
        position: Vec3::new(0.0, 3.0, 0.0),
        direction: Vec3::NEG_Y,
        node: 0,
    });
    let scene = b.scene;
    let o = BakeOptions {
        samples: Some(16),
        density: Density::TexelsPerUnit(16.0),
        dedup_tolerance: Some(0.05),
        ..Default::default()
    };
    let r = run(&scene, &o);
    let s = r.dedup.as_ref().unwrap();
    let seams = s.seams.expect("the palette's seams were stitched");
    eprintln!("{s:?}");
    assert_eq!(s.charts_reduced, 2, "{s:?}");
    assert!(seams.edges >= 1 && seams.mismatch_after < 0.6 * seams.mismatch_before, "{seams:?}");
    // And what the render reads at the seam, from either side, is the closed form's within 2%.
    for z in [-1.5f32, -0.5, 0.5, 1.5] {
        let d = (Vec3::new(0.0, 3.0, 0.0) - Vec3::new(0.0, 0.0, z)).length();
        let want = 9.0 * 3.0 / (d * d * d) / std::f32::consts::PI;
        for (inst, x) in [(0, -0.001f32), (1, 0.001)] {
            let v = value_bilinear(&scene, &r, inst, Vec3::new(x, 0.0, z)).x;
            assert!((v - want).abs() < 0.02 * want, "side {inst} at z = {z}: {v} vs {want}");
        }
    }
}

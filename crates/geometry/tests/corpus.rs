//! Layout invariants on the defect-named corpus and on the xatlas comparison meshes: finite
//! UVs, zero texels claimed by two charts, zero overlap inside a chart, no texels for zero-area
//! faces, stretch bounded on smooth meshes.

use glam::Vec3;
use lightbake_geometry::metrics::layout_metrics;
use lightbake_geometry::testmeshes::*;
use lightbake_geometry::unwrap::{unwrap, Density, InstanceInput, MeshInput, UnwrapOptions};

fn check(m: &TestMesh, texels_per_unit: f32) -> lightbake_geometry::metrics::LayoutMetrics {
    let meshes = [MeshInput { positions: &m.positions, indices: &m.indices }];
    let insts = [InstanceInput {
        mesh: 0,
        world_positions: &m.positions,
        world_indices: &m.indices,
        scale: 1.0,
    }];
    let opts =
        UnwrapOptions { density: Density::TexelsPerUnit(texels_per_unit), ..Default::default() };
    let u = unwrap(&meshes, &insts, &opts).unwrap_or_else(|e| panic!("{}: {e}", m.name));
    let iu = &u.instances[0];
    assert!(iu.uv.iter().all(|q| q.is_finite()), "{}: non-finite UV", m.name);
    assert_eq!(iu.indices.len(), m.indices.len(), "{}: triangle count kept", m.name);
    for (k, &v) in iu.vertex_xref.iter().enumerate() {
        assert!((v as usize) < m.positions.len(), "{}: xref {k} out of range", m.name);
    }
    let met = layout_metrics(&insts, &u);
    assert_eq!(met.shared_texels, 0, "{}: texels claimed by two charts", m.name);
    assert_eq!(
        met.overlapping_pairs, 0,
        "{}: overlap inside a chart ({} texel^2)",
        m.name, met.overlap_area
    );
    assert_eq!(
        met.vertex_joined_charts, 0,
        "{}: a chart of pieces joined only at a vertex",
        m.name
    );
    // Zero-area faces have no chart (so no texels).
    for t in 0..m.indices.len() / 3 {
        let tri = [0, 1, 2].map(|k| m.indices[3 * t + k] as usize);
        if lightbake_geometry::chart::is_degenerate(&m.positions, tri) {
            assert!(iu.triangle_chart[t].is_none(), "{}: zero-area face {t} got a chart", m.name);
        }
    }
    met
}

#[test]
fn defect_corpus_keeps_every_invariant() {
    for m in defect_corpus() {
        let met = check(&m, 16.0);
        eprintln!("{}: {} charts, coverage {:.3}", m.name, met.charts, met.coverage);
    }
}

#[test]
fn smooth_meshes_have_low_stretch_and_no_overlaps() {
    for (m, tpu) in [(icosphere(3), 64.0), (torus(), 64.0), (capped_cylinder(), 64.0)] {
        let met = check(&m, tpu);
        eprintln!(
            "{}: {} charts, coverage {:.3}, L2 {:.4}",
            m.name, met.charts, met.coverage, met.l2_stretch
        );
        assert!(met.l2_stretch <= 1.01, "{}: L2 stretch {}", m.name, met.l2_stretch);
    }
}

#[test]
fn a_fan_past_two_pi_at_a_boundary_vertex_is_split_until_nothing_overlaps() {
    // Every flattening that keeps the angles at the centre wraps this fan onto itself (its
    // angles sum to 450 degrees), and every overlapping pair shares the centre vertex: the
    // exact overlap area over all pairs of a chart must still be zero.
    let m = boundary_fan_over_2pi();
    let charts = lightbake_geometry::chart::compute_charts(
        &m.positions,
        &m.indices,
        None,
        &Default::default(),
    );
    assert_eq!(charts.charts.len(), 1, "one chart before flattening");
    let par = lightbake_geometry::chart::parameterize(&m.positions, &m.indices, &charts, 16.0);
    assert!(par.overlap_splits > 0, "the wrapped part is split off");
    let met = check(&m, 16.0);
    assert_eq!(met.overlap_area, 0.0);
}

#[test]
fn rough_open_meshes_have_no_fold_overs_nor_vertex_joined_pieces() {
    // Without splitting charts into edge-connected pieces, the layout bench counted 81
    // (noisy_terrain(128)) and 123 (open_scan(316)) charts of pieces joined at a vertex.
    for m in [noisy_terrain(48), open_scan(120)] {
        let met = check(&m, 32.0);
        eprintln!(
            "{}: {} charts, coverage {:.3}, overlap {} texel^2",
            m.name, met.charts, met.coverage, met.overlap_area
        );
    }
}

#[test]
fn at_a_resolution_the_torus_fills_its_page_as_xatlas_does() {
    // `lightbake unwrap --resolution 1024 --padding 2`: xatlas reaches 0.537 on this torus
    // (docs/results/layout.md shows ours). The bisection stops within 0.2% of the density,
    // and the packer's result is not monotone in it, so coverage can sit a little under its
    // optimum: assert xatlas's figure less that slack, 0.53.
    let m = torus();
    let mi = [MeshInput { positions: &m.positions, indices: &m.indices }];
    let ii = [InstanceInput {
        mesh: 0,
        world_positions: &m.positions,
        world_indices: &m.indices,
        scale: 1.0,
    }];
    let opts = UnwrapOptions {
        pack: lightbake_geometry::pack::PackOptions { padding: 2, max_atlas_size: 1024 },
        ..Default::default()
    };
    let u = lightbake_geometry::unwrap::unwrap_to_resolution(&mi, &ii, &opts, 1024).unwrap();
    assert_eq!(u.pages, vec![glam::UVec2::splat(1024)]);
    let met = layout_metrics(&ii, &u);
    assert!(met.coverage >= 0.53, "coverage {}", met.coverage);
    assert_eq!((met.shared_texels, met.overlapping_pairs), (0, 0));
    assert!(u.instances[0].uv.iter().all(|q| q.x >= 0.0 && q.x <= 1.0 && q.y >= 0.0 && q.y <= 1.0));
}

#[test]
fn far_from_origin_layout_matches_the_one_at_the_origin() {
    let far = defect_corpus().into_iter().find(|m| m.name == "far_from_origin").unwrap();
    let near = TestMesh {
        name: "near",
        positions: far.positions.iter().map(|p| *p - Vec3::new(1e4, 50.0, -1e4)).collect(),
        indices: far.indices.clone(),
    };
    let a = check(&far, 16.0);
    let b = check(&near, 16.0);
    assert!((a.coverage - b.coverage).abs() < 1e-3, "{} vs {}", a.coverage, b.coverage);
}

/// A wall of `nx x ny` quads spanning `w x h` metres in the XY plane.
fn tessellated_wall(w: f32, h: f32, nx: usize, ny: usize) -> (Vec<Vec3>, Vec<u32>) {
    let mut p = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            p.push(Vec3::new(w * i as f32 / nx as f32, h * j as f32 / ny as f32, 0.0));
        }
    }
    let at = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut idx = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            idx.extend([
                at(i, j),
                at(i + 1, j),
                at(i + 1, j + 1),
                at(i, j),
                at(i + 1, j + 1),
                at(i, j + 1),
            ]);
        }
    }
    (p, idx)
}

#[test]
fn a_chart_larger_than_a_page_is_split_and_the_density_kept() {
    // A 12 m x 2 m wall of 96 x 16 quads at 128 texels/m is 1536 x 256 texels: wider than a
    // 1024 page. It used to lower the density of the whole layout to 80 texels/m; its chart is
    // now split across its length and the density stays 128.
    let (p, idx) = tessellated_wall(12.0, 2.0, 96, 16);
    let meshes = [MeshInput { positions: &p, indices: &idx }];
    let insts = [InstanceInput { mesh: 0, world_positions: &p, world_indices: &idx, scale: 1.0 }];
    let opts = UnwrapOptions { density: Density::TexelsPerUnit(128.0), ..Default::default() };
    let u = unwrap(&meshes, &insts, &opts).unwrap();
    assert_eq!(u.texels_per_unit, 128.0, "the density asked for is kept");
    assert!(!u.density_reduced && u.lowered_for.is_none());
    assert!(u.size_splits >= 1, "the wall's chart was split: {} more pieces", u.size_splits);
    let met = layout_metrics(&insts, &u);
    assert_eq!(met.shared_texels, 0, "no texel claimed by two pieces");
    assert_eq!(met.overlapping_pairs, 0);
    assert!(u.pages.iter().all(|s| s.x <= 1024 && s.y <= 1024));
    // The same wall as two triangles cannot be split: the density is lowered, and the layout
    // says which instance needed how much.
    let quad = [
        Vec3::ZERO,
        Vec3::new(12.0, 0.0, 0.0),
        Vec3::new(12.0, 2.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    ];
    let qi = [0u32, 1, 2, 0, 2, 3];
    let meshes = [MeshInput { positions: &quad, indices: &qi }];
    let insts = [InstanceInput { mesh: 0, world_positions: &quad, world_indices: &qi, scale: 1.0 }];
    let u = unwrap(&meshes, &insts, &opts).unwrap();
    assert!(u.density_reduced && u.texels_per_unit < 128.0);
    let (i, size) = u.lowered_for.unwrap();
    assert_eq!(i, 0);
    assert!(size > 1024.0, "{size}");
}

/// Per triangle of one instance's layout: its chart (renumbered by first appearance) and its
/// light-map UV edge lengths, texels.
fn chart_signature(
    u: &lightbake_geometry::unwrap::Unwrapped,
    inst: usize,
) -> (Vec<Option<u32>>, Vec<[f32; 3]>) {
    let iu = &u.instances[inst];
    let mut renumber = std::collections::HashMap::new();
    let charts = iu
        .triangle_chart
        .iter()
        .map(|c| {
            c.map(|c| {
                let n = renumber.len() as u32;
                *renumber.entry(c).or_insert(n)
            })
        })
        .collect();
    let lengths = iu
        .indices
        .chunks_exact(3)
        .map(|t| {
            let q = [0, 1, 2].map(|k| iu.uv_texels[t[k] as usize]);
            [(q[1] - q[0]).length(), (q[2] - q[1]).length(), (q[0] - q[2]).length()]
        })
        .collect();
    (charts, lengths)
}

#[test]
fn congruent_meshes_get_the_same_charts_and_raster_wherever_they_are() {
    // The chart-level palette can share only what the unwrapper makes alike: the same
    // geometry, as separate meshes moved far away, turned or mixed with other meshes, must give
    // the same charts (triangle for triangle) and the same UV shapes (edge lengths in texels
    // within 1e-3), so that the packer's placement (a shift and maybe a quarter turn) is the
    // only difference between their rasters.
    let m = capped_cylinder();
    let turn = glam::Mat3::from_rotation_y(0.7) * glam::Mat3::from_rotation_x(0.3);
    let copies: Vec<Vec<Vec3>> = vec![
        m.positions.clone(),
        m.positions.iter().map(|p| *p + Vec3::new(1000.0, -20.0, 700.0)).collect(),
        m.positions.iter().map(|p| turn * *p + Vec3::new(3.0, 0.0, 0.0)).collect(),
    ];
    let other = torus();
    let mut meshes: Vec<MeshInput> =
        copies.iter().map(|p| MeshInput { positions: p, indices: &m.indices }).collect();
    meshes.insert(1, MeshInput { positions: &other.positions, indices: &other.indices });
    let insts: Vec<InstanceInput> = meshes
        .iter()
        .enumerate()
        .map(|(k, mi)| InstanceInput {
            mesh: k,
            world_positions: mi.positions,
            world_indices: mi.indices,
            scale: 1.0,
        })
        .collect();
    let u = unwrap(
        &meshes,
        &insts,
        &UnwrapOptions { density: Density::TexelsPerUnit(24.0), ..Default::default() },
    )
    .unwrap();
    let (charts0, len0) = chart_signature(&u, 0);
    assert!(charts0.iter().flatten().max().unwrap() >= &2, "the cylinder has several charts");
    for inst in [2, 3] {
        let (charts, len) = chart_signature(&u, inst);
        assert_eq!(charts, charts0, "copy {inst}: a different chart partition");
        let worst = len
            .iter()
            .zip(&len0)
            .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-3, "copy {inst}: UV edge lengths differ by {worst} texels");
    }
}

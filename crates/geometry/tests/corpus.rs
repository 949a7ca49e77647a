//! Layout invariants on the defect-named corpus and on the xatlas comparison meshes: finite
//! UVs, zero texels claimed by two charts, zero overlap inside a chart, no texels for zero-area
//! faces, stretch bounded on smooth meshes.

use glam::Vec3;
use lightbake_geometry::metrics::layout_metrics;
use lightbake_geometry::testmeshes::*;
use lightbake_geometry::unwrap::{unwrap, Density, InstanceInput, MeshInput, UnwrapOptions};

fn check(m: &TestMesh, texels_per_unit: f32) -> lightbake_geometry::metrics::LayoutMetrics {
    let meshes = [MeshInput { positions: &m.positions, indices: &m.indices }];
    let insts = [InstanceInput { mesh: 0, world_positions: &m.positions, world_indices: &m.indices, scale: 1.0 }];
    let opts = UnwrapOptions { density: Density::TexelsPerUnit(texels_per_unit), ..Default::default() };
    let u = unwrap(&meshes, &insts, &opts).unwrap_or_else(|e| panic!("{}: {e}", m.name));
    let iu = &u.instances[0];
    assert!(iu.uv.iter().all(|q| q.is_finite()), "{}: non-finite UV", m.name);
    assert_eq!(iu.indices.len(), m.indices.len(), "{}: triangle count kept", m.name);
    for (k, &v) in iu.vertex_xref.iter().enumerate() {
        assert!((v as usize) < m.positions.len(), "{}: xref {k} out of range", m.name);
    }
    let met = layout_metrics(&insts, &u);
    assert_eq!(met.shared_texels, 0, "{}: texels claimed by two charts", m.name);
    assert_eq!(met.overlapping_pairs, 0, "{}: overlap inside a chart", m.name);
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
        eprintln!("{}: {} charts, coverage {:.3}, L2 {:.4}", m.name, met.charts, met.coverage, met.l2_stretch);
        assert!(met.l2_stretch <= 1.01, "{}: L2 stretch {}", m.name, met.l2_stretch);
    }
}

#[test]
fn far_from_origin_layout_matches_the_one_at_the_origin() {
    let far = defect_corpus().into_iter().find(|m| m.name == "far_from_origin").unwrap();
    let near = TestMesh { name: "near", positions: far.positions.iter().map(|p| *p - Vec3::new(1e4, 50.0, -1e4)).collect(), indices: far.indices.clone() };
    let a = check(&far, 16.0);
    let b = check(&near, 16.0);
    assert!((a.coverage - b.coverage).abs() < 1e-3, "{} vs {}", a.coverage, b.coverage);
}

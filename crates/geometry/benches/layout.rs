//! Light-map layout report: charts, coverage, L2 stretch, overlaps and time per mesh, at a
//! texel budget that fills about a 1024 x 1024 atlas (the setting of the xatlas figures in
//! issue 3), padding 2. Run: `cargo bench -p lightbake-geometry --bench layout`. Meshes whose
//! roughness (mean dihedral angle) passes 15 degrees are charted under the rough stretch
//! budget (`ChartOptions::rough_chart_stretch`, 1.02); smooth ones under 1.005.

use lightbake_geometry::metrics::layout_metrics;
use lightbake_geometry::pack::PackOptions;
use lightbake_geometry::testmeshes::*;
use lightbake_geometry::unwrap::{
    surface_area, unwrap, Density, InstanceInput, MeshInput, UnwrapOptions,
};
use std::time::Instant;

fn main() {
    let meshes = [
        cube(),
        icosphere(5),
        torus(),
        capped_cylinder(),
        room_with_boxes(),
        noisy_terrain(128),
        open_scan(316),
        boundary_fan_over_2pi(),
    ];
    let xatlas = [
        ("cube", 0.82, None),
        ("icosphere", 0.60, Some(3.9)),
        ("torus", 0.54, None),
        ("capped_cylinder", 0.74, None),
        ("room_with_boxes", 0.88, None),
        ("noisy_terrain", 0.46, Some(8.7)),
        ("open_scan", 0.55, Some(21.6)),
        ("boundary_fan_over_2pi", 0.5, None),
    ];
    // LAYOUT_MESHES=a,b picks meshes by name; LAYOUT_RESOLUTION=0 leaves out the second table.
    let only: Option<Vec<String>> = std::env::var("LAYOUT_MESHES")
        .ok()
        .map(|v| v.split(',').map(|s| s.trim().to_string()).collect());
    let picked = |name: &str| only.as_ref().is_none_or(|o| o.iter().any(|n| n == name));
    println!("| mesh | triangles | roughness (deg) | charts (conformal) | pages | coverage | xatlas coverage | L2 stretch | shared texels | overlaps (texel^2) | vertex-joined charts | time (s) | xatlas time (s) |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for (m, x) in meshes.iter().zip(xatlas) {
        if !picked(m.name) {
            continue;
        }
        let mi = [MeshInput { positions: &m.positions, indices: &m.indices }];
        let ii = [InstanceInput {
            mesh: 0,
            world_positions: &m.positions,
            world_indices: &m.indices,
            scale: 1.0,
        }];
        // The texel budget of a 1024 x 1024 atlas at xatlas's coverage for this mesh.
        let budget = (1024.0 * 1024.0 * x.1) as u64;
        let opts = UnwrapOptions {
            density: Density::TexelBudget(budget),
            pack: PackOptions { padding: 2, max_atlas_size: 4096 },
            ..Default::default()
        };
        let t = Instant::now();
        let u = unwrap(&mi, &ii, &opts).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let met = layout_metrics(&ii, &u);
        let _ = surface_area(&ii);
        let rough = lightbake_geometry::chart::roughness(&m.positions, &m.indices).to_degrees();
        let conformal =
            lightbake_geometry::chart::compute_charts(&m.positions, &m.indices, None, &opts.chart)
                .charts
                .iter()
                .filter(|c| c.conformal)
                .count();
        println!(
            "| {} | {} | {:.1} | {} ({}) | {} | {:.3} | {:.2} | {:.4} | {} | {} ({:.2}) | {} | {:.3} | {} |",
            m.name,
            m.indices.len() / 3,
            rough,
            met.charts,
            conformal,
            u.pages.len(),
            met.coverage,
            x.1,
            met.l2_stretch,
            met.shared_texels,
            met.overlapping_pairs,
            met.overlap_area,
            met.vertex_joined_charts,
            secs,
            x.2.map_or("-".to_string(), |v: f64| format!("{v}"))
        );
    }
    // What `lightbake unwrap --resolution 1024 --padding 2` runs: the densest layout that fits
    // one 1024 x 1024 page, coverage against that page (xatlas's `resolution` semantics).
    if std::env::var("LAYOUT_RESOLUTION").is_ok_and(|v| v == "0") {
        return;
    }
    println!();
    println!("| mesh | coverage at --resolution 1024 | xatlas coverage | texels/m | time (s) |");
    println!("| --- | --- | --- | --- | --- |");
    for (m, x) in meshes.iter().zip(xatlas) {
        if !picked(m.name) {
            continue;
        }
        let mi = [MeshInput { positions: &m.positions, indices: &m.indices }];
        let ii = [InstanceInput {
            mesh: 0,
            world_positions: &m.positions,
            world_indices: &m.indices,
            scale: 1.0,
        }];
        let opts = UnwrapOptions {
            pack: PackOptions { padding: 2, max_atlas_size: 1024 },
            ..Default::default()
        };
        let t = Instant::now();
        let u = lightbake_geometry::unwrap::unwrap_to_resolution(&mi, &ii, &opts, 1024).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let met = layout_metrics(&ii, &u);
        println!(
            "| {} | {:.3} | {:.2} | {:.2} | {:.3} |",
            m.name, met.coverage, x.1, u.texels_per_unit, secs
        );
    }
}

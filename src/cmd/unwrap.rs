//! `lightbake unwrap`.

use anyhow::Result;
use lightbake_geometry::unwrap::Density;
use lightbake_solver::bake::BakeOptions;

use crate::cli::UnwrapArgs;
use crate::load_scene;

pub(crate) fn run(args: UnwrapArgs) -> Result<()> {
    let UnwrapArgs { scene, out, texels_per_unit, resolution, padding, max_atlas } = args;
    let (s, _) = load_scene(&scene)?;
    let density = match texels_per_unit {
        Some(t) => Density::TexelsPerUnit(t),
        None => Density::default(),
    };
    let opts = BakeOptions { density, padding, max_atlas, ..Default::default() };
    // --resolution N: one N x N page at the highest density that fits (as xatlas's
    // `resolution`), unless --texels-per-unit fixes the density.
    let u = lightbake_solver::bake::layout_with(
        &s,
        &opts,
        if texels_per_unit.is_none() { resolution } else { None },
    )?;
    let baked = lightbake_scene::BakedOutput {
        pages: vec![],
        instances: vec![],
        vertex_colors: vec![],
        asset_extras: Some(
            serde_json::json!({"uv2_atlas": {"width": u.pages.first().map_or(0, |p| p.x), "height": u.pages.first().map_or(0, |p| p.y), "pages": u.pages.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()}}),
        ),
    };
    // Write the UVs as the meshes' own TEXCOORD_1 (split vertices per instance).
    let mut s2 = s.clone();
    let mut meshes = Vec::new();
    for (ii, iu) in u.instances.iter().enumerate() {
        let inst = &s.instances[ii];
        let m = &s.meshes[inst.mesh.0];
        let x: Vec<usize> = iu.vertex_xref.iter().map(|&v| v as usize).collect();
        let mut idx = iu.indices.clone();
        if inst.flipped {
            for t in idx.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
        let mut nm = m.clone();
        nm.positions = x.iter().map(|&i| m.positions[i]).collect();
        nm.normals = x.iter().map(|&i| m.normals[i]).collect();
        nm.tangents = m.tangents.as_ref().map(|t| x.iter().map(|&i| t[i]).collect());
        nm.uv0 = m.uv0.as_ref().map(|t| x.iter().map(|&i| t[i]).collect());
        nm.colors = m.colors.as_ref().map(|t| x.iter().map(|&i| t[i]).collect());
        nm.uv1 = Some(iu.uv.clone());
        nm.indices = idx;
        meshes.push(nm);
        s2.instances[ii].mesh = lightbake_scene::MeshId(meshes.len() - 1);
    }
    s2.meshes = meshes;
    lightbake_scene::write_gltf(&s2, Some(&baked), &out)?;
    let insts: Vec<lightbake_geometry::unwrap::InstanceInput> = s
        .instances
        .iter()
        .map(|i| lightbake_geometry::unwrap::InstanceInput {
            mesh: i.mesh.0,
            world_positions: &i.positions,
            world_indices: &i.indices,
            scale: 1.0,
        })
        .collect();
    let m = lightbake_geometry::metrics::layout_metrics(&insts, &u);
    println!(
        "wrote {} ({} charts, {} pages, {:.2} texels/m, coverage {:.3}, L2 stretch {:.4}, shared texels {}, overlapping pairs {})",
        out.display(),
        u.chart_count,
        u.pages.len(),
        u.texels_per_unit,
        m.coverage,
        m.l2_stretch,
        m.shared_texels,
        m.overlapping_pairs
    );
    Ok(())
}

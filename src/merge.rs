//! `lightbake merge`: assembles the page shards of one scene (`bake --page-shard I/N`, run as N
//! processes of a job array) into one bake: every page from the shard that owns it, and the
//! glTF with each page's `MOZ_lightmap` intensity from its owner. Where seams cross pages
//! (the shards wrote `seams.json`), the seam stitcher's second pass runs here on every page, as
//! it runs in a single bake (`lightbake_solver::lightmap::seams::stitch_across_pages`), and the pages it
//! changes are written again: the merge matches the single bake byte for byte.

use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn read_json(p: &Path) -> Result<Value> {
    let text = std::fs::read(p).with_context(|| format!("{}: cannot read", p.display()))?;
    serde_json::from_slice(&text).with_context(|| format!("{}: not JSON", p.display()))
}

/// Merges shard folders into `out`.
pub fn merge(shards: &[PathBuf], out: &Path) -> Result<usize> {
    if shards.is_empty() {
        bail!("name the shard folders to merge");
    }
    let mut owner: BTreeMap<usize, (PathBuf, f64)> = BTreeMap::new();
    let mut count = None;
    let mut hash = None;
    let mut total_pages = None;
    let mut rays = 0u64;
    let reports: Vec<Value> =
        shards.iter().map(|s| read_json(&s.join("report.json"))).collect::<Result<_>>()?;
    for (dir, r) in shards.iter().zip(&reports) {
        let ps = r.get("page_shard").filter(|v| !v.is_null()).with_context(|| {
            format!("{}: not a page shard (bake it with --page-shard I/N)", dir.display())
        })?;
        let n = ps["count"].as_u64().context("page_shard.count")? as usize;
        if *count.get_or_insert(n) != n {
            bail!("{}: shard of {n}, but the others are of {}", dir.display(), count.unwrap());
        }
        let h = r["extra"]["inputs_hash"].as_str().unwrap_or("").to_string();
        if *hash.get_or_insert(h.clone()) != h {
            bail!("{}: baked from other inputs or settings than the first shard", dir.display());
        }
        let np = r["texels"]["pages"].as_array().map_or(0, |a| a.len());
        if *total_pages.get_or_insert(np) != np {
            bail!(
                "{}: {np} pages, but the first shard has {}",
                dir.display(),
                total_pages.unwrap()
            );
        }
        rays += r["rays_total"].as_u64().unwrap_or(0);
        for p in ps["pages"].as_array().into_iter().flatten() {
            let page = p["page"].as_u64().context("page index")? as usize;
            let scale = p["png_intensity"].as_f64().unwrap_or(1.0);
            if let Some((other, _)) = owner.insert(page, (dir.clone(), scale)) {
                bail!("page {page} is in both {} and {}", other.display(), dir.display());
            }
        }
    }
    let total = total_pages.unwrap_or(0);
    if let Some(missing) = (0..total).find(|p| !owner.contains_key(p)) {
        bail!(
            "page {missing} of {total} is in no shard: are all {} shards named?",
            count.unwrap_or(0)
        );
    }
    for (page, (dir, _)) in &owner {
        for ext in ["exr", "png", "mask.png"] {
            let rel = format!("lightmaps/page{page}.{ext}");
            let bytes = std::fs::read(dir.join(&rel))
                .with_context(|| format!("{}: missing {rel}", dir.display()))?;
            lightbake_scene::write_atomic(&out.join(&rel), &bytes)?;
        }
        // What travels with a page when the bake wrote it: its error map and its directional
        // planes (`extras.lightbake.directional`).
        for ext in ["error.exr", "sh0.exr", "sh1.exr", "sh2.exr", "sh3.exr", "dominant.exr"] {
            let rel = format!("lightmaps/page{page}.{ext}");
            if let Ok(bytes) = std::fs::read(dir.join(&rel)) {
                lightbake_scene::write_atomic(&out.join(&rel), &bytes)?;
            }
        }
    }
    // Seams across pages: the shards stitched each page's own seams; the second pass needs
    // every page, so it runs here.
    let seams_of = |d: &Path| -> Result<Option<Vec<lightbake_solver::lightmap::seams::SeamEdge>>> {
        let p = d.join("seams.json");
        match std::fs::read(&p) {
            Ok(b) => Ok(Some(
                serde_json::from_slice(&b)
                    .with_context(|| format!("{}: not a seam edge list", p.display()))?,
            )),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(e).with_context(|| format!("{}: cannot read", p.display())),
        }
    };
    let lists: Vec<_> = shards.iter().map(|d| seams_of(d)).collect::<Result<_>>()?;
    let mut seam_stats = None;
    if let Some(edges) = lists.iter().flatten().next() {
        if let Some((dir, _)) = shards.iter().zip(&lists).find(|(_, l)| l.as_ref() != Some(edges)) {
            bail!(
                "{}: its seams.json differs from the other shards' (baked from other inputs?)",
                dir.display()
            );
        }
        let rgbm = reports[0]["settings"]["png_encoding"].as_str() == Some("rgbm");
        let mut pages = Vec::with_capacity(total);
        for page in 0..total {
            let path = out.join(format!("lightmaps/page{page}.exr"));
            let (w, h, v) = lightbake_solver::lightmap::files::read_exr(&path)
                .with_context(|| format!("{}: cannot read the page back", path.display()))?;
            let mut p = lightbake_solver::lightmap::page::PageResult::empty(w, h);
            p.value = v;
            pages.push(p);
        }
        if let Some(e) = edges.iter().find(|e| e.pages.iter().any(|&p| p as usize >= total)) {
            bail!("seams.json names page {} of {total}", e.pages[0].max(e.pages[1]));
        }
        let before: Vec<_> = pages.iter().map(|p| p.value.clone()).collect();
        let o = lightbake_solver::lightmap::seams::SeamOptions::default();
        let st = lightbake_solver::lightmap::seams::stitch_across_pages(&mut pages, edges, &o)?;
        for (i, (p, b)) in pages.iter().zip(&before).enumerate() {
            if p.value != *b {
                let scale = lightbake_solver::bake::write::write_page_value(
                    out, i, p.width, p.height, &p.value, rgbm,
                )?;
                if let Some(o) = owner.get_mut(&i) {
                    o.1 = scale as f64;
                }
            }
        }
        seam_stats = Some(st);
    }
    // The glTF is the same in every shard but for the intensities of pages it did not own.
    let first = &shards[0];
    let mut gltf = read_json(&first.join("baked.gltf"))?;
    let images: Vec<String> = gltf["images"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|i| i["uri"].as_str().unwrap_or("").to_string())
        .collect();
    let sources: Vec<usize> = gltf["textures"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|t| t["source"].as_u64().unwrap_or(0) as usize)
        .collect();
    if let Some(mats) = gltf["materials"].as_array_mut() {
        for m in mats {
            let ext = &mut m["extensions"]["MOZ_lightmap"];
            if let Some(tex) = ext["index"].as_u64() {
                let uri = sources
                    .get(tex as usize)
                    .and_then(|s| images.get(*s))
                    .cloned()
                    .unwrap_or_default();
                if let Some(page) = uri
                    .strip_prefix("lightmaps/page")
                    .and_then(|r| r.strip_suffix(".png"))
                    .and_then(|n| n.parse::<usize>().ok())
                {
                    if let Some((_, scale)) = owner.get(&page) {
                        ext["intensity"] = serde_json::json!(scale);
                    }
                }
            }
        }
    }
    lightbake_scene::write_atomic(
        &out.join("baked.bin"),
        &std::fs::read(first.join("baked.bin")).context("baked.bin")?,
    )?;
    let mut report = reports[0].clone();
    report["page_shard"] = Value::Null;
    report["rays_total"] = serde_json::json!(rays);
    if let Some(st) = seam_stats {
        // After the second pass, over every seam sample; the mismatches before the first pass
        // need every page from before it, which no shard has.
        report["seams"]["mismatch_after"] = serde_json::json!(st.mismatch_after);
        report["seams"]["mismatch_before"] = Value::Null;
        report["seams"]["cross_page_edges"] = serde_json::json!(st.cross_page_edges);
        report["seams"]["cross_page_mismatch_before"] = Value::Null;
        report["seams"]["cross_page_mismatch_after"] =
            serde_json::json!(st.cross_page_mismatch_after);
    }
    report["merged_from"] =
        serde_json::json!(shards.iter().map(|s| s.display().to_string()).collect::<Vec<_>>());
    lightbake_scene::write_atomic(
        &out.join("report.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    lightbake_scene::write_atomic(
        &out.join("baked.gltf"),
        serde_json::to_string_pretty(&gltf)?.as_bytes(),
    )?;
    Ok(total)
}

//! `lightbake plan`.

use anyhow::Result;
use lightbake_solver::bake::BakeOptions;
use lightbake_solver::trace::bvh::BvhQuality;

use crate::cli::PlanArgs;
use crate::load_scene;

pub(crate) fn run(args: PlanArgs) -> Result<()> {
    let PlanArgs { scene, sky } = args;
    let (s, _) = load_scene(&scene)?;
    let opts = BakeOptions { sky, ..Default::default() };
    let layout = lightbake_solver::bake::layout(&s, &opts)?;
    let pages = layout.pages.iter().map(|p| (p.x, p.y)).collect();
    let bs = lightbake_solver::trace::surface::BakeScene::new(
        &s,
        &lightbake_solver::bake::instance_layouts(&layout),
        pages,
        BvhQuality::default(),
    )?;
    let plan = lightbake_solver::integrator::plan::derive(
        &bs,
        opts.effective_sky(&s).as_ref(),
        opts.tolerance,
        2048,
    );
    println!("effect plan for {}", scene.display());
    for r in &plan.reasons {
        println!("  - {r}");
    }
    println!("{}", serde_json::to_string_pretty(&plan)?);
    Ok(())
}

//! `lightbake compare`.

use anyhow::{bail, Result};

use crate::cli::CompareArgs;

pub(crate) fn run(args: CompareArgs) -> Result<()> {
    let CompareArgs { test, reference, diff, json } = args;
    let (w, h, t) = lightbake_solver::lightmap::files::read_exr(&test)?;
    let (rw, rh, r) = lightbake_solver::lightmap::files::read_exr(&reference)?;
    if (w, h) != (rw, rh) {
        bail!("{} is {w}x{h} but {} is {rw}x{rh}", test.display(), reference.display());
    }
    let m = lightbake_solver::estimate::compare::compare(w, h, &t, &r)?;
    if let Some(d) = diff {
        lightbake_solver::estimate::compare::write_diff(&d, w, h, &t, &r)?;
    }
    if json {
        println!("{}", serde_json::to_string(&m)?);
    } else {
        println!("relative L1          {:.5}", m.rel_l1);
        println!("relative L1 (4x4)    {:.5}", m.rel_l1_down4);
        println!("relative MSE         {:.5}", m.rel_mse);
        println!("mean-energy ratio    {:.5}", m.energy_ratio);
    }
    Ok(())
}

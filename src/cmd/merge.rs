//! `lightbake merge`.

use anyhow::Result;

use crate::cli::MergeArgs;
use crate::merge;

pub(crate) fn run(args: MergeArgs) -> Result<()> {
    let MergeArgs { shards, out } = args;
    let n = merge::merge(&shards, &out)?;
    println!("merged {} shards, {n} pages -> {}", shards.len(), out.display());
    Ok(())
}

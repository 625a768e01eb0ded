//! `vbspc merge`: joins the folders of a sharded study into exactly what one unsharded run writes.

use std::path::PathBuf;

use clap::Args;

use vbspc::error::Result;
use vbspc::jobs::{batch, study};

#[derive(Args)]
pub struct MergeArgs {
    /// The shards' folders (`study --shard i/N --out DIR_i`, or `batch --shard i/N -o DIR_i`).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// The merged folder: what one unsharded run writes, byte for byte.
    #[arg(long, short = 'o', visible_alias = "output")]
    out: PathBuf,
}

pub fn run(args: MergeArgs) -> Result<()> {
    let MergeArgs { dirs, out } = args;
    // A batch's folders carry the settings that made them; a study's, its spec.
    if dirs
        .first()
        .is_some_and(|d| d.join("settings.json").exists())
    {
        let passes = batch::merge(&dirs, &out)?;
        crate::cli::say!(
            "merged {} folder(s) of a batch, {passes} pass(es), into {}",
            dirs.len(),
            out.display()
        );
        return Ok(());
    }
    let s = study::merge(&dirs, &out)?;
    crate::cli::say!(
        "merged {} folder(s) of a {}-point study into {}",
        dirs.len(),
        s.points(),
        out.display()
    );
    Ok(())
}

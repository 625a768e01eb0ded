//! `vbspc merge`: joins the folders of a sharded study into exactly what one unsharded run writes.

use std::path::PathBuf;

use clap::Args;

use vbspc::error::Result;
use vbspc::jobs::study;

#[derive(Args)]
pub struct MergeArgs {
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: MergeArgs) -> Result<()> {
    let MergeArgs { dirs, out } = args;
    let s = study::merge(&dirs, &out)?;
    eprintln!(
        "merged {} folder(s) of a {}-point study into {}",
        dirs.len(),
        s.points(),
        out.display()
    );
    Ok(())
}

//! `ashlight compare`: image metrics of A against the reference B, or shadow-error classes of two
//! visibility images (`--shadow`).

use std::path::PathBuf;

use clap::Args;

#[derive(Args, Debug)]
pub(super) struct CompareArgs {
    a: PathBuf,
    /// The reference.
    b: PathBuf,
    /// Write the FLIP heat map here (.png or .exr).
    #[arg(long, value_name = "FILE")]
    diff: Option<PathBuf>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Also report the pixels inside and outside this mask (red > 0.5 = inside).
    #[arg(long, value_name = "FILE")]
    mask: Option<PathBuf>,
    /// A is `render --visibility`, B `reference --visibility` output: report the share wrongly
    /// in shadow (acne), wrongly lit (leaking) and the mean penumbra error instead.
    #[arg(long, conflicts_with_all = ["diff", "mask"])]
    shadow: bool,
}

pub(super) fn run(args: &CompareArgs) -> anyhow::Result<()> {
    let CompareArgs { a, b, diff, json, mask, shadow } = args;
    if *shadow {
        print!("{}", crate::bench::visibility::run_shadow_compare(a, b, *json)?);
    } else {
        print!("{}", crate::bench::run_compare(a, b, diff.as_deref(), *json, mask.as_deref())?);
    }
    Ok(())
}

//! `ashlight stress`: the numerical-stability suite (S20) with its Markdown report.

use std::path::PathBuf;

use anyhow::bail;
use clap::Args;

use super::GpuArgs;

#[derive(Args, Debug)]
pub(super) struct StressArgs {
    /// Also write the report to this file.
    #[arg(short, long, value_name = "FILE")]
    output: Option<PathBuf>,
}

pub(super) fn run(gpu: &GpuArgs, args: &StressArgs) -> anyhow::Result<()> {
    if !crate::stress::command(gpu.device, args.output.as_deref())? {
        bail!("some stress cases failed (see the report)");
    }
    Ok(())
}

//! The `ashlight` binary: parse the command line, run it, print the error. Every subcommand
//! lives in the library's `cli` module, one file each.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = ashlight::cli::Cli::parse();
    match ashlight::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", ashlight::cli::error_message(&e));
            ExitCode::FAILURE
        }
    }
}

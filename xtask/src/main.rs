//! Project automation: `cargo xtask <command>`.
//!
//! * `codegen [--check]`: compile every `models/*.toml` into `generated/src/`.
//! * `crosscheck`: compare every generated model with Pinocchio and MuJoCo (see `crosscheck.rs`).

mod codegen;
mod crosscheck;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "xtask", about = "Project automation for nmsim")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Regenerate `generated/` from `models/` (with `--check`: fail if it is stale).
    Codegen {
        #[arg(long)]
        check: bool,
    },
    /// Compare the generated models' mass matrix and inverse dynamics with Pinocchio and MuJoCo.
    Crosscheck(crosscheck::CrosscheckArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Cmd::Codegen { check } => codegen::run(check).map(|reports| {
            for r in reports {
                eprintln!(
                    "{:<20} {:>8.3} s {:>7} lines  {}",
                    r.name, r.seconds, r.lines, r.source_file
                );
            }
        }),
        Cmd::Crosscheck(args) => crosscheck::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

//! Project automation: `cargo xtask <command>`.
//!
//! * `codegen [--check]`: compile every `models/*.toml` into `generated/src/`.

mod codegen;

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
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

//! `nmsim compare-runs`: several optimisation runs on one convergence figure
//! ([`crate::walking::convergence_plot::draw_comparison`]), and a table of where each stands.

use std::io::Write;
use std::path::PathBuf;

use crate::walking::convergence_plot::{draw_comparison, RunHistory};

#[derive(clap::Args)]
pub struct CompareRunsArgs {
    /// The runs' folders (each with the `history.csv` of `nmsim optimize`).
    #[arg(required = true, num_args = 1..)]
    pub runs: Vec<PathBuf>,
    /// The figure (PNG).
    #[arg(long, default_value = "out/compare-runs.png")]
    pub out: PathBuf,
}

pub fn run(args: &CompareRunsArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let runs = args
        .runs
        .iter()
        .map(|d| RunHistory::read(d))
        .collect::<anyhow::Result<Vec<_>>>()?;
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| anyhow::anyhow!("cannot create `{}`: {e}", parent.display()))?;
    }
    draw_comparison(&runs, &args.out)?;
    for r in &runs {
        writeln!(out, "{}: {}", r.label, r.summary())?;
    }
    writeln!(out, "wrote {}", args.out.display())?;
    Ok(())
}

//! `nmsim list`: the generated models and their coordinates.

use std::io::Write;

/// Arguments of `nmsim list`.
#[derive(Debug, clap::Args)]
pub struct ListArgs {
    /// Print only the model names, one per line.
    #[arg(long)]
    pub names: bool,
}

/// Print one line per generated model: name, number of coordinates, coordinates, source file.
pub fn run(args: &ListArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let systems = generated::systems();
    if args.names {
        for sys in systems {
            writeln!(out, "{}", sys.name())?;
        }
        return Ok(());
    }
    if systems.is_empty() {
        writeln!(
            out,
            "no models are generated yet (run `cargo xtask codegen`)"
        )?;
    }
    for sys in systems {
        writeln!(
            out,
            "{}\t{} coordinate{}\t{}\t{}",
            sys.name(),
            sys.n_q(),
            if sys.n_q() == 1 { "" } else { "s" },
            sys.coordinate_names().join(","),
            sys.source_file()
        )?;
    }
    Ok(())
}

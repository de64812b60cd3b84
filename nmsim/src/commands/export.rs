//! `nmsim export`: write a model's kinematic tree as URDF or MJCF, or the whole
//! musculoskeletal model as an OpenSim `.osim` file.

use crate::export::{export, Format};
use std::io::Write;
use std::path::PathBuf;

/// Output formats on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    Urdf,
    Mjcf,
    /// OpenSim 4.x model: bodies, joints, muscles and passive moments (see `export::osim`).
    Osim,
}

/// Arguments of `nmsim export`.
#[derive(Debug, clap::Args)]
pub struct ExportArgs {
    /// Model name (a file `<models-dir>/<name>.toml`) or a path ending in `.toml`.
    #[arg(long)]
    pub model: String,
    /// Output format.
    #[arg(long, value_enum)]
    pub format: FormatArg,
    /// Output file; standard output when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Directory of the model files (default: the workspace's `models/`).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
}

/// `nmsim export`.
pub fn run(args: &ExportArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let dir = args
        .models_dir
        .clone()
        .unwrap_or_else(crate::models::default_models_dir);
    let text = if args.format == FormatArg::Osim {
        let path = crate::models::model_file(&args.model, &dir)?;
        let model = modelc::model::load(&path).map_err(|d| anyhow::anyhow!("{d}"))?;
        crate::export::osim::from_model(&model)?
    } else {
        let (tree, muscles) = crate::models::tree_and_muscles(&args.model, &dir)?;
        let format = match args.format {
            FormatArg::Urdf => Format::Urdf,
            _ => Format::Mjcf,
        };
        export(&tree, &muscles, format)?
    };
    match &args.out {
        Some(path) => {
            crate::models::create_parent_dir(path)?;
            std::fs::write(path, text)
                .map_err(|e| anyhow::anyhow!("cannot write `{}`: {e}", path.display()))?
        }
        None => out.write_all(text.as_bytes())?,
    }
    Ok(())
}

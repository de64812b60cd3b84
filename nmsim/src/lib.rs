//! The `nmsim` command-line program's library: model lookup, state files, the `.sto` writer,
//! the URDF and MJCF exporters, and one module per subcommand.

pub mod export;

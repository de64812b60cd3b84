//! One module per subcommand: its clap arguments and its `run`.

pub mod compare_runs;
pub mod eval;
pub mod export;
pub mod inverse_motion;
pub mod list;
pub mod objective;
pub mod optimize;
pub mod probe_sigma;
pub mod segments;
pub mod simulate;
pub mod stand;
pub mod static_opt;
pub mod torque_angle;
pub mod walk;

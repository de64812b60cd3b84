//! The committed optimisation result that `nmsim walk` simulates when no stimulation is given.

use std::path::{Path, PathBuf};

use super::config::read_config;

/// A committed walking result: the optimisation run's configuration file, relative to the
/// workspace root. The result is the run's best candidate, the stimulation file
/// [`BEST_STIMULATION`] that `nmsim optimize` writes into the run's output folder (the
/// configuration's `out_dir`, relative to its own folder).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BundledWalk {
    pub config: &'static str,
}

/// The file `nmsim optimize` writes its best candidate to, in the run's folder.
pub const BEST_STIMULATION: &str = "best_stimulation.csv";

/// The bundled result: the thesis's parametrisation of kudo2seg on the thesis's objective,
/// optimised by `nmsim optimize optimizations/kudo2seg-thesis-step-energy/config.toml` (the
/// last run of the chain in `optimizations/README.md`; scored at rtol 1e-4 with the integrator
/// stopped at the pulse edges and the energy integrated over the integrator's accepted steps).
/// Changing the bundled result is changing this one constant; the test
/// `the_bundled_walk_scores_its_runs_recorded_best_bit_for_bit` checks that the walk still
/// scores the run's recorded best.
pub const BUNDLED_WALK: BundledWalk = BundledWalk {
    config: "optimizations/kudo2seg-thesis-step-energy/config.toml",
};

impl BundledWalk {
    /// The workspace root (fixed at compile time).
    pub fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// Path of the configuration file.
    pub fn config_path(&self) -> PathBuf {
        Self::root().join(self.config)
    }

    /// The stimulation and configuration paths, or an error saying which file is missing
    /// and what to give instead.
    pub fn paths(&self) -> anyhow::Result<(PathBuf, PathBuf)> {
        let config = self.config_path();
        let run = read_config(&config)?;
        let stim = run.out_dir.join(BEST_STIMULATION);
        if !stim.is_file() {
            anyhow::bail!(
                "the bundled walking result `{}` is not there (the run `{}` has not been committed with a result yet); give a stimulation file with --stim FILE",
                stim.display(),
                config.display()
            );
        }
        Ok((stim, config))
    }
}

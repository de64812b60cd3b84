//! `nmsim probe-sigma CONFIG`: the objective around a run's starting point at several step
//! sizes, to choose CMA-ES's `sigma0` (docs/optimize.md, "Choosing σ₀").
//!
//! For each σ, `samples` candidates `x = x0 + σ·(upper − lower)·z`, `z ~ N(0, I)`, reflected
//! into the box as CMA-ES reflects its samples, are scored by the run's own problem (the same
//! simulation and objective as `nmsim optimize`) on the run's evaluator threads. Printed per σ:
//! the objective's minimum, quartiles and maximum, how many beat the start, and how many fell.
//! A σ whose samples nearly all score far worse than the start (or fall) leaves selection
//! nothing to choose between; one whose samples sit within a few units of the start's `J`
//! lets CMA-ES make progress from its first generation. One seed gives the same table on any
//! number of threads.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use optimize::rng::Stream;
use optimize::{Bounds, Problem};

use super::optimize::{batch_evaluator, start_point};
use crate::walking::config::read_config;
use crate::walking::problem::{WalkingProblem, TERM_NAMES};

#[derive(Debug, clap::Args)]
pub struct ProbeSigmaArgs {
    /// Run configuration (TOML; docs/optimize.md): its model, parametrisation, objective and
    /// `[start]` give the problem and the point to probe around.
    pub config: PathBuf,
    /// Step sizes, as fractions of each parameter's range, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.002, 0.005, 0.02, 0.05])]
    pub sigmas: Vec<f64>,
    /// Candidates per step size.
    #[arg(long, default_value_t = 12)]
    pub samples: usize,
    /// Seed of the perturbations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Evaluator threads (0: one per core) [default: the configuration's `threads`].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the table as JSON to this file as well.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The objectives at one σ.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SigmaProbe {
    pub sigma: f64,
    /// Sorted ascending.
    pub objectives: Vec<f64>,
    /// Samples that fell (or did not finish the steps asked for).
    pub falls: usize,
}

impl SigmaProbe {
    /// The `p`-quantile (0 to 1) of the sorted objectives, linearly interpolated.
    pub fn quantile(&self, p: f64) -> f64 {
        let v = &self.objectives;
        if v.is_empty() {
            return f64::NAN;
        }
        let h = p.clamp(0.0, 1.0) * (v.len() - 1) as f64;
        let (i, w) = (h.floor() as usize, h - h.floor());
        if i + 1 < v.len() {
            v[i] + w * (v[i + 1] - v[i])
        } else {
            v[i]
        }
    }

    /// How many beat `start`.
    pub fn better_than(&self, start: f64) -> usize {
        self.objectives.iter().filter(|&&j| j < start).count()
    }
}

/// The perturbed candidates at `sigma` around `x0` (parameter units), `samples` of them, from
/// `rng`, reflected into `bounds` ([`Bounds::reflect`], as CMA-ES reflects its samples).
pub fn perturbations(
    x0: &[f64],
    bounds: &Bounds,
    sigma: f64,
    samples: usize,
    rng: &mut Stream,
) -> Vec<Vec<f64>> {
    (0..samples)
        .map(|_| {
            let mut x: Vec<f64> = x0
                .iter()
                .zip(bounds.lower.iter().zip(&bounds.upper))
                .map(|(&x, (&lo, &hi))| x + sigma * (hi - lo) * rng.normal())
                .collect();
            bounds.reflect(&mut x);
            x
        })
        .collect()
}

pub fn run(args: &ProbeSigmaArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.samples == 0 {
        anyhow::bail!("--samples is 0; expected at least 1 candidate per step size");
    }
    if args.sigmas.is_empty() {
        anyhow::bail!("--sigmas is empty; expected step sizes such as 0.002,0.005,0.02");
    }
    if let Some(s) = args.sigmas.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        anyhow::bail!("--sigmas has {s}; expected positive fractions of each parameter's range");
    }
    let config = read_config(&args.config)?;
    let problem = WalkingProblem::new(&config)?;
    let (x0, notes) = start_point(&config, &problem.param)?;
    let threads = args.threads.unwrap_or(config.threads);
    let (evaluator, evaluator_name) = batch_evaluator(&problem, threads, None)?;
    let bounds = problem.bounds();
    let steps_index = TERM_NAMES
        .iter()
        .position(|n| *n == "n_steps")
        .expect("n_steps is a term");
    let fall_index = TERM_NAMES
        .iter()
        .position(|n| *n == "fall_penalty")
        .expect("fall_penalty is a term");
    writeln!(
        out,
        "nmsim probe-sigma: {} ({} parameters), {} samples per step size, seed {}, evaluator {evaluator_name}\n  {}",
        args.config.display(),
        x0.len(),
        args.samples,
        args.seed,
        notes.join("; ")
    )?;
    let start = evaluator.evaluate_batch(std::slice::from_ref(&x0));
    let j0 = start[0].value;
    writeln!(out, "  start: J = {j0:.4}")?;
    writeln!(
        out,
        "{:>8} {:>9} {:>9} {:>9} {:>9} {:>9}  {:>7}  {:>5}",
        "sigma", "min", "25 %", "median", "75 %", "max", "better", "falls"
    )?;
    let mut rng = Stream::new(args.seed);
    let mut probes = Vec::new();
    for &sigma in &args.sigmas {
        let batch = perturbations(&x0, bounds, sigma, args.samples, &mut rng);
        let results = evaluator.evaluate_batch(&batch);
        let falls = results
            .iter()
            .filter(|r| {
                let steps = r.terms.get(steps_index).copied().unwrap_or(f64::NAN);
                let fall = r.terms.get(fall_index).copied().unwrap_or(f64::NAN);
                !(steps >= config.steps as f64 && fall == 0.0)
            })
            .count();
        let mut objectives: Vec<f64> = results.iter().map(|r| r.value).collect();
        objectives.sort_by(f64::total_cmp);
        let p = SigmaProbe {
            sigma,
            objectives,
            falls,
        };
        writeln!(
            out,
            "{:>8} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3}  {:>3} / {:<3} {:>3}",
            sigma,
            p.quantile(0.0),
            p.quantile(0.25),
            p.quantile(0.5),
            p.quantile(0.75),
            p.quantile(1.0),
            p.better_than(j0),
            args.samples,
            p.falls
        )?;
        probes.push(p);
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "config": args.config.display().to_string(),
            "seed": args.seed,
            "start_objective": j0,
            "probes": probes,
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)? + "\n")
            .with_context(|| format!("cannot write `{}`", path.display()))?;
        writeln!(out, "wrote {}", path.display())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_and_counts() {
        let p = SigmaProbe {
            sigma: 0.01,
            objectives: vec![1.0, 2.0, 3.0, 10.0],
            falls: 1,
        };
        assert_eq!(p.quantile(0.0), 1.0);
        assert_eq!(p.quantile(1.0), 10.0);
        assert_eq!(p.quantile(0.5), 2.5);
        assert_eq!(p.better_than(2.5), 2);
    }

    #[test]
    fn perturbations_stay_in_the_box_and_scale_with_sigma() {
        // A narrow box (reflections happen at σ = 1) and a wide one (none at σ ≤ 1e-2).
        let lower = [0.0, -100.0];
        let upper = [1.12, 100.0];
        let x0 = [0.5, 0.0];
        let bounds = Bounds::new(lower.to_vec(), upper.to_vec()).unwrap();
        let draw = |sigma| perturbations(&x0, &bounds, sigma, 200, &mut Stream::new(3));
        let (small, medium, large) = (draw(1e-3), draw(1e-2), draw(1.0));
        for x in small.iter().chain(&medium).chain(&large) {
            for i in 0..2 {
                assert!(x[i] >= lower[i] && x[i] <= upper[i], "{x:?}");
            }
        }
        // The same normals: away from the bounds a step is σ·(upper − lower)·z.
        for (a, b) in small.iter().zip(&medium) {
            let za = (a[1] - x0[1]) / (1e-3 * 200.0);
            let zb = (b[1] - x0[1]) / (1e-2 * 200.0);
            assert!((za - zb).abs() < 1e-9, "{za} {zb}");
        }
        let spread = small.iter().map(|x| (x[0] - 0.5).abs()).fold(0.0, f64::max);
        assert!(spread > 0.0 && spread < 5e-3 * 1.12, "{spread}");
        // At σ = 1 the narrow coordinate, reflected at both ends, fills its box.
        let (lo, hi) = large
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                (l.min(x[0]), h.max(x[0]))
            });
        assert!(lo < 0.1 && hi > 1.0, "{lo} {hi}");
    }
}

//! `nmsim simulate`: integrate a passive model (zero inputs) and write an OpenSim `.sto` file.

use crate::state::{self, Need, States};
use crate::sto::StoWriter;
use runtime::dynamics::{Data, PassiveOde};
use runtime::integrate::{DormandPrince, IntegrateError, Ode, OdeError, Rk4};
use runtime::system::System;
use std::io::Write;
use std::ops::ControlFlow;
use std::path::PathBuf;

/// The integrators on offer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Integrator {
    /// Adaptive Dormand-Prince 5(4).
    Dopri5,
    /// Classical Runge-Kutta with the fixed step `--step`.
    Rk4,
}

/// Arguments of `nmsim simulate`.
#[derive(Debug, clap::Args)]
pub struct SimulateArgs {
    /// Generated model name (`nmsim list` shows them).
    #[arg(long)]
    pub model: String,
    /// Simulated time (s).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: f64,
    /// JSON file with the initial state {"q": [...], "u": [...]}; zero when absent.
    #[arg(long)]
    pub state: Option<PathBuf>,
    /// Output file; `<model>.sto` when absent.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Integrator.
    #[arg(long, value_enum, default_value_t = Integrator::Dopri5)]
    pub integrator: Integrator,
    /// Relative tolerance (dopri5).
    #[arg(long, default_value_t = 1e-8)]
    pub rtol: f64,
    /// Absolute tolerance (dopri5).
    #[arg(long, default_value_t = 1e-10)]
    pub atol: f64,
    /// Step (s): the fixed step of rk4, the largest step of dopri5.
    #[arg(long)]
    pub step: Option<f64>,
    /// Write rows at multiples of this interval (s) from the dense output (dopri5); every
    /// accepted step when absent.
    #[arg(long)]
    pub output_step: Option<f64>,
}

/// Integration settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    pub duration: f64,
    pub integrator: Integrator,
    pub rtol: f64,
    pub atol: f64,
    pub step: Option<f64>,
    pub output_step: Option<f64>,
}

/// What a finished simulation reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts (dopri5).
    pub rejected: usize,
    /// Derivative evaluations.
    pub evaluations: usize,
    /// Time reached (s).
    pub t_end: f64,
    /// Total energy at the first state passed to the sink (J).
    pub energy_start: f64,
    /// Largest |E(t) - E(0)| over the states passed to the sink (J).
    pub max_energy_drift: f64,
    /// Largest kinetic energy seen (J), a scale for the drift.
    pub max_kinetic: f64,
}

/// Why a simulation stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    #[error("invalid settings: {0}")]
    Invalid(String),
    #[error(
        "simulation of `{model}` diverged after t = {t} s: non-finite {} in the next step{}",
        .names.join(", "),
        .cause.as_ref().map(|c| format!(" ({c})")).unwrap_or_default()
    )]
    Diverged {
        model: String,
        t: f64,
        names: Vec<String>,
        /// The model's own message about the failed evaluation, if it gave one.
        cause: Option<String>,
    },
    #[error("simulation of `{model}` stopped at t = {t} s: {message}")]
    Failed {
        model: String,
        t: f64,
        message: String,
    },
    #[error("cannot write the output: {0}")]
    Io(std::io::Error),
}

/// An ODE that turns a failed or non-finite evaluation into non-finite derivatives instead of
/// an error. The model refuses to evaluate where its accelerations are not finite (a state
/// that overflowed, or a singular configuration), which would abort the integration as a model
/// error at the first trial step that went too far; with this guard Dormand-Prince retries
/// with smaller steps, and only a blow-up it cannot step around is reported, as divergence,
/// naming the non-finite variables and keeping the model's last complaint for the message.
struct FiniteGuard<O> {
    ode: O,
    last_error: Option<String>,
}

impl<O: Ode> Ode for FiniteGuard<O> {
    fn dim(&self) -> usize {
        self.ode.dim()
    }

    fn derivative(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        if !x.iter().all(|v| v.is_finite()) {
            dxdt.fill(f64::NAN);
            return Ok(());
        }
        if let Err(e) = self.ode.derivative(t, x, dxdt) {
            // Keep the components the model reported as non-finite, if it wrote them.
            if dxdt.iter().all(|v| v.is_finite()) {
                dxdt.fill(f64::NAN);
            }
            self.last_error = Some(e.message);
        }
        Ok(())
    }
}

/// Names of the state variables `[q, u]`: the coordinates, then `<coordinate>_u`.
pub fn state_names(sys: &dyn System) -> Vec<String> {
    let q = sys.coordinate_names().iter().map(|s| s.to_string());
    let u = sys.coordinate_names().iter().map(|s| format!("{s}_u"));
    q.chain(u).collect()
}

fn check(config: &Config) -> Result<(), SimulateError> {
    let positive = |x: f64| x.is_finite() && x > 0.0;
    let invalid = |m: String| Err(SimulateError::Invalid(m));
    if !positive(config.duration) {
        return invalid(format!(
            "--duration must be positive, got {}",
            config.duration
        ));
    }
    if let Some(h) = config.step {
        if !positive(h) {
            return invalid(format!("--step must be positive, got {h}"));
        }
    }
    match config.integrator {
        Integrator::Rk4 => {
            if config.step.is_none() {
                return invalid("rk4 needs a fixed step: give --step".to_string());
            }
            if config.output_step.is_some() {
                return invalid(
                    "--output-step needs dopri5's dense output; rk4 writes every step".into(),
                );
            }
        }
        Integrator::Dopri5 => {
            if !positive(config.rtol) || !positive(config.atol) {
                return invalid(format!(
                    "--rtol and --atol must be positive, got {} and {}",
                    config.rtol, config.atol
                ));
            }
            if let Some(dt) = config.output_step {
                if !positive(dt) {
                    return invalid(format!("--output-step must be positive, got {dt}"));
                }
                if config.duration / dt > 1e8 {
                    return invalid(format!(
                        "--output-step {dt} would write more than 1e8 rows over {} s",
                        config.duration
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Integrate the passive `sys` from the state `x = [q, u]` at t = 0 for `config.duration`,
/// passing `(t, x)` to `sink` for the initial state and every step (or output time). On error
/// `x` holds the last good state, which the sink has seen.
pub fn simulate(
    sys: &dyn System,
    x: &mut [f64],
    config: &Config,
    sink: &mut dyn FnMut(f64, &[f64]) -> std::io::Result<()>,
) -> Result<Summary, SimulateError> {
    check(config)?;
    let n = sys.n_q();
    assert_eq!(x.len(), 2 * n, "state has length 2 n_q");
    let energy_start = sys.energy(&x[..n], &x[n..]).total();
    let mut max_energy_drift: f64 = 0.0;
    let mut max_kinetic: f64 = 0.0;
    let mut io_error = None;
    let mut observe = |t: f64, x: &[f64]| {
        let energy = sys.energy(&x[..n], &x[n..]);
        max_energy_drift = max_energy_drift.max((energy.total() - energy_start).abs());
        max_kinetic = max_kinetic.max(energy.kinetic);
        match sink(t, x) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                io_error = Some(e);
                ControlFlow::Break(())
            }
        }
    };
    let names = state_names(sys);
    let model = sys.name().to_string();
    let mut data = Data::new(sys);
    let mut ode = FiniteGuard {
        ode: PassiveOde::new(sys, &mut data),
        last_error: None,
    };
    let (steps, rejected, evaluations, t_end) = match config.integrator {
        Integrator::Dopri5 => {
            let mut dp = DormandPrince::new(2 * n);
            dp.rtol = config.rtol;
            dp.atol = config.atol;
            dp.h_max = config.step;
            let result = match config.output_step {
                None => dp.integrate(&mut ode, 0.0, config.duration, x, &mut observe),
                Some(dt) => {
                    let count = (config.duration / dt * (1.0 + 1e-12)).floor() as usize;
                    let mut times: Vec<f64> = (0..=count).map(|i| i as f64 * dt).collect();
                    if config.duration - times[count] > 1e-12 * config.duration {
                        times.push(config.duration);
                    }
                    dp.integrate_to_grid(&mut ode, 0.0, &times, x, &mut |_, t, x| observe(t, x))
                }
            };
            let stats = result.map_err(|e| match e {
                IntegrateError::NonFinite { t, indices } => SimulateError::Diverged {
                    model: model.clone(),
                    t,
                    names: indices.iter().map(|&i| names[i].clone()).collect(),
                    cause: ode.last_error.take(),
                },
                IntegrateError::StepSizeUnderflow { t, .. }
                | IntegrateError::Ode { t, .. }
                | IntegrateError::TooManySteps { t, .. } => SimulateError::Failed {
                    model: model.clone(),
                    t,
                    message: e.to_string(),
                },
                IntegrateError::InvalidInput { message } => SimulateError::Invalid(message),
            })?;
            (
                stats.accepted,
                stats.rejected,
                stats.evaluations,
                stats.t_end,
            )
        }
        Integrator::Rk4 => {
            let h = config.step.expect("checked");
            let mut rk4 = Rk4::new(2 * n);
            let count = (config.duration / h * (1.0 - 1e-12)).ceil().max(1.0) as usize;
            let mut last_good = x.to_vec();
            let mut t_end = 0.0;
            let mut steps = 0;
            if observe(0.0, x).is_continue() {
                for i in 0..count {
                    let t = i as f64 * h;
                    let t_next = if i + 1 == count {
                        config.duration
                    } else {
                        (i + 1) as f64 * h
                    };
                    last_good.copy_from_slice(x);
                    rk4.step(&mut ode, t, x, t_next - t)
                        .map_err(|e| SimulateError::Failed {
                            model: model.clone(),
                            t,
                            message: e.to_string(),
                        })?;
                    let bad: Vec<String> = (0..2 * n)
                        .filter(|&k| !x[k].is_finite())
                        .map(|k| names[k].clone())
                        .collect();
                    if !bad.is_empty() {
                        x.copy_from_slice(&last_good);
                        return Err(SimulateError::Diverged {
                            model,
                            t,
                            names: bad,
                            cause: ode.last_error.take(),
                        });
                    }
                    steps += 1;
                    t_end = t_next;
                    if observe(t_next, x).is_break() {
                        break;
                    }
                }
            }
            (steps, 0, 4 * steps, t_end)
        }
    };
    if let Some(e) = io_error {
        return Err(SimulateError::Io(e));
    }
    Ok(Summary {
        steps,
        rejected,
        evaluations,
        t_end,
        energy_start,
        max_energy_drift,
        max_kinetic,
    })
}

/// `nmsim simulate`.
pub fn run(args: &SimulateArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let sys = crate::models::system(&args.model)?;
    let n = sys.n_q();
    let mut x = vec![0.0; 2 * n];
    if let Some(path) = &args.state {
        let states = state::read(path, sys, Need::State)?;
        let state = match &states {
            States::One(s) => s,
            States::Many(many) if many.len() == 1 => &many[0],
            States::Many(many) => anyhow::bail!(
                "state file `{}` holds {} states; simulate starts from one",
                path.display(),
                many.len()
            ),
        };
        if state
            .tau
            .as_ref()
            .is_some_and(|tau| tau.iter().any(|&t| t != 0.0))
        {
            anyhow::bail!(
                "state file `{}` gives `tau`, but simulate integrates the passive model (zero inputs)",
                path.display()
            );
        }
        x[..n].copy_from_slice(&state.q);
        x[n..].copy_from_slice(&state.u);
    }
    let config = Config {
        duration: args.duration,
        integrator: args.integrator,
        rtol: args.rtol,
        atol: args.atol,
        step: args.step,
        output_step: args.output_step,
    };
    check(&config)?;
    let path = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.sto", sys.name())));
    crate::models::create_parent_dir(&path)?;
    let mut writer = StoWriter::create(&path, sys.name(), &state_names(sys))
        .map_err(|e| anyhow::anyhow!("cannot create `{}`: {e}", path.display()))?;
    let result = simulate(sys, &mut x, &config, &mut |t, x| writer.row(t, x));
    let rows = writer
        .finish()
        .map_err(|e| anyhow::anyhow!("cannot write `{}`: {e}", path.display()))?;
    let summary = match result {
        Ok(summary) => summary,
        Err(e) => anyhow::bail!(
            "{e}\n(the {rows} rows computed before that are in `{}`)",
            path.display()
        ),
    };
    let method = match config.integrator {
        Integrator::Dopri5 => format!("dopri5 (rtol {:e}, atol {:e})", config.rtol, config.atol),
        Integrator::Rk4 => format!("rk4 (step {} s)", config.step.expect("checked")),
    };
    writeln!(
        out,
        "{}: t = 0 to {} s with {method}: {} steps, {} rejected, {} evaluations",
        sys.name(),
        summary.t_end,
        summary.steps,
        summary.rejected,
        summary.evaluations
    )?;
    writeln!(out, "wrote {rows} rows to {}", path.display())?;
    let scale = summary.energy_start.abs().max(summary.max_kinetic);
    let relative = if scale > 0.0 {
        format!(" ({:.2e} relative)", summary.max_energy_drift / scale)
    } else {
        String::new()
    };
    writeln!(
        out,
        "energy: E(0) = {} J, max |E(t) - E(0)| = {:.3e} J{relative}",
        summary.energy_start, summary.max_energy_drift
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{Pendulum, Spring};

    fn config(integrator: Integrator) -> Config {
        Config {
            duration: 2.0,
            integrator,
            rtol: 1e-10,
            atol: 1e-12,
            step: None,
            output_step: None,
        }
    }

    #[test]
    fn small_swing_follows_the_linear_solution_and_conserves_energy() {
        // θ(t) = θ0 cos(ω t) with ω² = m g d / I_pivot, to O(θ0³).
        let p = Pendulum::default();
        let omega = (p.mass * p.g * p.d / p.pivot_inertia()).sqrt();
        let theta0 = 1e-3;
        for (integrator, step) in [(Integrator::Dopri5, None), (Integrator::Rk4, Some(1e-3))] {
            let mut x = vec![theta0, 0.0];
            let mut rows = Vec::new();
            let c = Config {
                step,
                ..config(integrator)
            };
            let summary = simulate(&p, &mut x, &c, &mut |t, x| {
                rows.push((t, x[0]));
                Ok(())
            })
            .unwrap();
            assert_eq!(summary.t_end, 2.0);
            assert_eq!(rows.first().unwrap().0, 0.0);
            assert_eq!(rows.last().unwrap().0, 2.0);
            for &(t, theta) in &rows {
                let expected = theta0 * (omega * t).cos();
                assert!((theta - expected).abs() < 1e-9, "{integrator:?} t = {t}");
            }
            assert!(summary.max_energy_drift < 1e-12 * summary.energy_start.abs());
        }
    }

    #[test]
    fn output_grid_includes_the_end_time() {
        let p = Pendulum::default();
        let mut x = vec![0.5, 0.0];
        let mut times = Vec::new();
        let c = Config {
            duration: 1.05,
            output_step: Some(0.1),
            ..config(Integrator::Dopri5)
        };
        simulate(&p, &mut x, &c, &mut |t, _| {
            times.push(t);
            Ok(())
        })
        .unwrap();
        assert_eq!(times.len(), 12);
        assert!((times[10] - 1.0).abs() < 1e-15);
        assert_eq!(times[11], 1.05);
    }

    #[test]
    fn divergence_names_the_time_and_the_variables_and_keeps_the_last_good_state() {
        // An unstable spring grows like exp(100 t) and overflows near t = 7 s.
        let spring = Spring { stiffness: -1e4 };
        for (integrator, step) in [(Integrator::Dopri5, None), (Integrator::Rk4, Some(1e-3))] {
            let mut x = vec![1.0, 0.0];
            let mut rows = Vec::new();
            let c = Config {
                duration: 100.0,
                step,
                ..config(integrator)
            };
            let err = simulate(&spring, &mut x, &c, &mut |t, x| {
                rows.push((t, x.to_vec()));
                Ok(())
            })
            .unwrap_err();
            let SimulateError::Diverged { t, names, .. } = &err else {
                panic!("{integrator:?}: {err}")
            };
            assert!(names.iter().all(|n| n == "x" || n == "x_u"), "{names:?}");
            assert!(!names.is_empty());
            assert!((6.0..7.2).contains(t), "{integrator:?} diverged at {t}");
            let (t_last, x_last) = rows.last().unwrap();
            assert_eq!(t, t_last);
            assert_eq!(&x, x_last);
            assert!(x.iter().all(|v| v.is_finite()));
            let message = err.to_string();
            assert!(
                message.starts_with("simulation of `test_spring` diverged after t = "),
                "{message}"
            );
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        let p = Pendulum::default();
        let mut x = vec![0.0; 2];
        let c = config(Integrator::Rk4);
        let err = simulate(&p, &mut x, &c, &mut |_, _| Ok(())).unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid settings: rk4 needs a fixed step: give --step"
        );
        let c = Config {
            duration: -1.0,
            ..config(Integrator::Dopri5)
        };
        assert!(simulate(&p, &mut x, &c, &mut |_, _| Ok(())).is_err());
    }
}

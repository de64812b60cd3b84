//! The simulation driver: [`Simulator`] runs a [`Model`] from t = 0 over its
//! [`Settings`], delivering each row to a [`Sink`] as it is produced.

use std::ops::ControlFlow;

use crate::integrate::{DormandPrince, IntegrateError, IntegrationStats, Ode, Rk4, RosenbrockW};

use super::error::{SimulationError, SimulationStats, StepLeader};
use super::grid::OutputGrid;
use super::guard::Guarded;
use super::model::Model;
use super::settings::{Method, Output, Settings};

/// One output row: the time, the state and the model's outputs there
/// ([`Model::observe`]). Borrowed: a sink that keeps rows copies what it needs.
#[derive(Debug)]
pub struct Row<'a, O: ?Sized> {
    /// Time (s).
    pub t: f64,
    /// The state (the model's state vector).
    pub state: &'a [f64],
    /// The model's outputs at this state.
    pub outputs: &'a O,
}

impl<O: ?Sized> Clone for Row<'_, O> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<O: ?Sized> Copy for Row<'_, O> {}

/// What receives the rows of a simulation, in time order, as they are produced (the first at
/// t = 0). `Break` stops the simulation ([`SimulationError::Stopped`]); a sink that fails
/// (cannot write, say) keeps its own error and breaks. Closures `FnMut(Row) -> ControlFlow`
/// are sinks.
///
/// A sink that integrates something along the motion (the metabolic energy of the walking
/// objective, say) wants more than the rows of an output grid: a quantity that changes faster
/// than the grid resolves (a muscle's fibre transient after a stimulation edge) is sampled
/// where the integrator's error control put its steps, not where the grid happens to fall.
/// Such a sink says so ([`Sink::wants_steps`]) and receives, between the rows, the state and
/// the outputs at every accepted step ([`Sink::step`]). The trajectory is the same bit for bit
/// as without the steps (the integrator is called one step at a time, continuing its step
/// size and controller). With Rosenbrock-W it costs no extra evaluation: the model's
/// evaluation at an accepted step is the next step's first stage, handed to the integrator
/// as its starting rate; only the near side of each breakpoint
/// ([`Settings::stop_at_breakpoints`]) is an evaluation of its own, since the next step
/// starts from the far side. Dormand-Prince (whose last stage is the next step's first, but
/// inside the integrator) and RK4 pay one evaluation per step.
pub trait Sink<O: ?Sized> {
    fn row(&mut self, row: Row<'_, O>) -> ControlFlow<()>;

    /// Whether the sink wants [`Sink::step`] (no by default). Asked once per run.
    fn wants_steps(&self) -> bool {
        false
    }

    /// The state and the outputs at an accepted integrator step between two rows, in time
    /// order with the rows (a step that ends on a row's time is that row, not a step), and on
    /// both sides of a breakpoint (its left side `b − ε`, where the step stopped, and its right
    /// side `b + ε`, where the next one starts: the outputs jump there). Only with an output
    /// grid ([`Output::Interval`]): with [`Output::EveryStep`] every step is a row. `Break`
    /// stops the simulation as from [`Sink::row`].
    fn step(&mut self, step: Row<'_, O>) -> ControlFlow<()> {
        let _ = step;
        ControlFlow::Continue(())
    }
}

impl<O: ?Sized, F: FnMut(Row<'_, O>) -> ControlFlow<()>> Sink<O> for F {
    fn row(&mut self, row: Row<'_, O>) -> ControlFlow<()> {
        self(row)
    }
}

/// The integrator of one [`Method`], with its stages.
#[derive(Clone, Debug)]
// One stepper per simulator, made once: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Stepper {
    Rosenbrock(RosenbrockW),
    DormandPrince(DormandPrince),
    Rk4(Rk4, f64),
}

/// What the driver hands a sink at a time it evaluated: an output row ([`Sink::row`]) or an
/// accepted step between rows ([`Sink::step`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Delivery {
    Row,
    Step,
}

/// The simulation driver: the settings, the integrator's stages and the scratch of one
/// simulation at a time, allocated once by [`Simulator::new`]; [`Simulator::run`] allocates
/// nothing unless it fails. A run is a pure function of the model, the initial state and the
/// settings: nothing of one run (step sizes, rates, Jacobians) is carried into the next, so a
/// `Simulator` can be reused for many candidates, and, being `Send`, kept per thread.
#[derive(Clone, Debug)]
pub struct Simulator {
    settings: Settings,
    dim: usize,
    stepper: Stepper,
    /// The rate at the last row, where the next interval starts.
    rate: Vec<f64>,
    /// RK4: the state before the step, restored when the step diverges.
    last_good: Vec<f64>,
    /// The model's breakpoints in the current output interval
    /// ([`Settings::stop_at_breakpoints`]).
    breaks: Vec<f64>,
}

/// Breakpoints closer than this (s) to an interval's ends or to each other are not stops of
/// their own: a sliver of a step would cost an evaluation for nothing.
const BREAKPOINT_MIN_GAP: f64 = 1e-9;

/// A breakpoint `b` ends a step at `b − ε` and the next step starts from the rate at `b + ε`,
/// `ε = BREAKPOINT_SIDE · max(|b|, 1)` s: clear of the jump's rounding, and far below any
/// tolerance (the state moves by `2ε` times its rate, unaccounted).
const BREAKPOINT_SIDE: f64 = 1e-12;

impl Simulator {
    /// A driver for models of `dim` state variables; refuses settings that cannot run
    /// ([`Settings::check`]).
    pub fn new(dim: usize, settings: Settings) -> Result<Self, SimulationError> {
        settings.check()?;
        let h_max = match settings.output {
            Output::Interval(dt) => Some(settings.max_step.unwrap_or(dt)),
            Output::EveryStep => settings.max_step,
        };
        let stepper = match settings.method {
            Method::RosenbrockW => {
                let mut r = RosenbrockW::new(dim);
                r.rtol = settings.rtol;
                r.atol = settings.atol;
                r.h_max = h_max;
                r.jacobian_reuse = settings.jacobian_reuse;
                if settings.jacobian_reuse > 1 {
                    r.shift_tolerance = super::settings::REUSED_SHIFT_TOLERANCE;
                }
                Stepper::Rosenbrock(r)
            }
            Method::DormandPrince => {
                let mut dp = DormandPrince::new(dim);
                dp.rtol = settings.rtol;
                dp.atol = settings.atol;
                dp.h_max = h_max;
                Stepper::DormandPrince(dp)
            }
            Method::Rk4 { step } => Stepper::Rk4(Rk4::new(dim), step),
        };
        Ok(Simulator {
            settings,
            dim,
            stepper,
            rate: vec![0.0; dim],
            last_good: vec![0.0; dim],
            breaks: Vec::new(),
        })
    }

    /// Count, per state variable, the step attempts whose largest weighted local error was
    /// in it ([`Simulator::step_leaders`]): which variables set the step size, the first thing
    /// to look at when a model simulates slowly. Off by default; the steps are the same either
    /// way. RK4 has no error estimate and counts nothing.
    pub fn count_step_leaders(&mut self, on: bool) {
        let counts = on.then(|| vec![0; self.dim]);
        match &mut self.stepper {
            Stepper::Rosenbrock(r) => r.step_leaders = counts,
            Stepper::DormandPrince(dp) => dp.step_leaders = counts,
            Stepper::Rk4(..) => {}
        }
    }

    /// The last run's counts of [`Simulator::count_step_leaders`], one per state variable
    /// (their sum is the run's step attempts); `None` when not counting.
    pub fn step_leaders(&self) -> Option<&[u64]> {
        match &self.stepper {
            Stepper::Rosenbrock(r) => r.step_leaders.as_deref(),
            Stepper::DormandPrince(dp) => dp.step_leaders.as_deref(),
            Stepper::Rk4(..) => None,
        }
    }

    /// [`Simulator::step_leaders`] by the model's state names with their shares of all step
    /// attempts, most attempts first, those with none left out (empty when not counting).
    pub fn ranked_step_leaders<M: Model + ?Sized>(&self, model: &M) -> Vec<StepLeader> {
        let counts = self.step_leaders().unwrap_or_default();
        let total: u64 = counts.iter().sum();
        let mut ranked: Vec<StepLeader> = counts
            .iter()
            .enumerate()
            .filter(|&(_, &n)| n > 0)
            .map(|(i, &n)| StepLeader {
                variable: model.state_name(i),
                attempts: n,
                share: n as f64 / total as f64,
            })
            .collect();
        ranked.sort_by_key(|l| std::cmp::Reverse(l.attempts));
        ranked
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Simulate `model` from the state `x` at t = 0 to the duration, delivering a row to
    /// `sink` at t = 0 and at every output time ([`Output`]). On return `x` holds the state
    /// at the end, or on error the last good state, at the error's time (with
    /// [`Output::EveryStep`] the last row's; on a grid at most one interval after the last
    /// row).
    ///
    /// Errors: [`SimulationError::Invalid`] for a state or model of another dimension, or
    /// Rosenbrock-W on a model without [`Model::linearly_implicit`];
    /// [`SimulationError::Diverged`] naming the non-finite state variables
    /// ([`Model::state_name`]); [`SimulationError::Failed`] when the integrator gives up;
    /// [`SimulationError::Stopped`] when the sink breaks.
    pub fn run<M, S>(
        &mut self,
        model: &mut M,
        x: &mut [f64],
        sink: &mut S,
    ) -> Result<SimulationStats, SimulationError>
    where
        M: Model + ?Sized,
        S: Sink<M::Outputs> + ?Sized,
    {
        if model.dim() != self.dim || x.len() != self.dim {
            return Err(SimulationError::Invalid(format!(
                "the simulator was made for {} state variables, model `{}` has {} and the state {}",
                self.dim,
                model.model_name(),
                model.dim(),
                x.len()
            )));
        }
        if matches!(self.stepper, Stepper::Rosenbrock(_)) && model.linearly_implicit().is_none() {
            return Err(SimulationError::Invalid(format!(
                "Rosenbrock-W needs the stiff part of the Jacobian, which model `{}` does not supply; use Dormand-Prince or RK4",
                model.model_name()
            )));
        }
        // Nothing from an earlier run: the first step size is estimated afresh, and a kept
        // Jacobian approximation of another trajectory is not reused (so a run does not depend
        // on what the simulator ran before, as an optimiser's evaluator threads need).
        match &mut self.stepper {
            Stepper::Rosenbrock(r) => {
                r.h_init = None;
                r.forget_jacobian();
                r.step_leaders.iter_mut().for_each(|c| c.fill(0));
            }
            Stepper::DormandPrince(dp) => {
                dp.h_init = None;
                dp.step_leaders.iter_mut().for_each(|c| c.fill(0));
            }
            Stepper::Rk4(..) => {}
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(SimulationError::Diverged {
                model: model.model_name().to_string(),
                t: 0.0,
                variables: vec![model.state_name(i)],
                fastest: Vec::new(),
                cause: None,
            });
        }
        let mut stats = SimulationStats::default();
        self.deliver(model, 0.0, x, sink, &mut stats, Delivery::Row)?;
        match self.settings.output {
            Output::Interval(dt) => {
                let grid = OutputGrid::new(self.settings.duration, dt);
                let steps = sink.wants_steps();
                for i in 1..grid.len() {
                    let (t0, t1) = (grid.time(i - 1), grid.time(i));
                    let (t, near_side_at_row) = if self.settings.stop_at_breakpoints {
                        self.advance_to_breakpoints(model, t0, t1, x, sink, steps, &mut stats)?
                    } else {
                        (t0, None)
                    };
                    match near_side_at_row {
                        // A jump at the row: stop on its near side; the row, a sliver later
                        // with that state, is its far side.
                        Some(near) => {
                            self.advance_between_rows(model, t, near, x, sink, steps, &mut stats)?;
                            if steps {
                                self.deliver(model, near, x, sink, &mut stats, Delivery::Step)?;
                            }
                        }
                        None => {
                            self.advance_between_rows(model, t, t1, x, sink, steps, &mut stats)?
                        }
                    }
                    self.deliver(model, t1, x, sink, &mut stats, Delivery::Row)?;
                }
            }
            Output::EveryStep => {
                let duration = self.settings.duration;
                let mut t = 0.0;
                while t < duration {
                    t = self.advance(model, t, duration, true, x, &mut stats)?;
                    self.deliver(model, t, x, sink, &mut stats, Delivery::Row)?;
                }
            }
        }
        Ok(stats)
    }

    /// Integrate across the model's breakpoints in `(t0, t1)`, in order: a step that ended
    /// exactly at a breakpoint `b` would evaluate its last stage there, on the jump's far side
    /// (and a listed time may be a few ulps off the jump), so each stop is just before `b` and
    /// the next step starts from the rate just after it. With `steps` the sink sees every
    /// accepted step and both sides of each breakpoint ([`Sink::step`]).
    ///
    /// A breakpoint `b` at a row's time (within [`BREAKPOINT_MIN_GAP`], on either side of it,
    /// as the rows' and the model's rounding fall) makes the row one side of the jump. At the
    /// row `t0` that starts the interval, `b > t0` (the row was on the near side) has the
    /// interval start from the far side's rate. At the row `t1` that ends it, `b ≤ t1` (the
    /// row is the far side) is returned, beside the time reached (`t0` when there is no stop),
    /// as the time to stop at instead of `t1`: its near side `b − ε`, from which the row, a
    /// sliver later, takes its state (as a step across a breakpoint leaves `2ε` unaccounted).
    #[allow(clippy::too_many_arguments)]
    fn advance_to_breakpoints<M, S>(
        &mut self,
        model: &mut M,
        t0: f64,
        t1: f64,
        x: &mut [f64],
        sink: &mut S,
        steps: bool,
        stats: &mut SimulationStats,
    ) -> Result<(f64, Option<f64>), SimulationError>
    where
        M: Model + ?Sized,
        S: Sink<M::Outputs> + ?Sized,
    {
        let mut breaks = std::mem::take(&mut self.breaks);
        breaks.clear();
        model.breakpoints(
            t0 - BREAKPOINT_MIN_GAP,
            t1 + BREAKPOINT_MIN_GAP,
            &mut breaks,
        );
        breaks.sort_by(f64::total_cmp);
        let mut t = t0;
        let mut near_side_at_row = None;
        let mut result = Ok(());
        for &b in &breaks {
            let side = BREAKPOINT_SIDE * b.abs().max(1.0);
            if (b - t0).abs() < BREAKPOINT_MIN_GAP {
                if b > t0 && t == t0 {
                    // The row at t0 was the near side: start from the far side.
                    result = if steps {
                        self.deliver(model, b + side, x, sink, stats, Delivery::Step)
                    } else {
                        self.evaluate(model, b + side, x, stats)
                    };
                    if matches!(self.stepper, Stepper::Rk4(..)) {
                        t = b + side;
                    }
                }
            } else if (t1 - b).abs() < BREAKPOINT_MIN_GAP {
                if b <= t1 && near_side_at_row.is_none() && b - side > t {
                    near_side_at_row = Some(b - side);
                }
            } else if b > t0 && b < t1 && b - t >= BREAKPOINT_MIN_GAP {
                result = self
                    .advance_between_rows(model, t, b - side, x, sink, steps, stats)
                    .and_then(|()| {
                        if steps {
                            // The near side, an evaluation of its own; then the far side,
                            // where the next step starts (the model's last evaluation).
                            self.deliver(model, b - side, x, sink, stats, Delivery::Step)?;
                            self.deliver(model, b + side, x, sink, stats, Delivery::Step)
                        } else {
                            self.evaluate(model, b + side, x, stats)
                        }
                    });
                // RK4 evaluates its first stage itself: it starts on the far side.
                t = if matches!(self.stepper, Stepper::Rk4(..)) {
                    b + side
                } else {
                    b - side
                };
            }
            if result.is_err() {
                break;
            }
        }
        self.breaks = breaks;
        result.map(|()| (t, near_side_at_row))
    }

    /// Integrate from `t0` to `t1` (the next row or breakpoint); with `steps` one accepted
    /// step at a time, each but the last (which ends at `t1`) delivered to the sink
    /// ([`Sink::step`]). The evaluation there is the next step's starting rate, so both ways
    /// take the same steps.
    #[allow(clippy::too_many_arguments)]
    fn advance_between_rows<M, S>(
        &mut self,
        model: &mut M,
        t0: f64,
        t1: f64,
        x: &mut [f64],
        sink: &mut S,
        steps: bool,
        stats: &mut SimulationStats,
    ) -> Result<(), SimulationError>
    where
        M: Model + ?Sized,
        S: Sink<M::Outputs> + ?Sized,
    {
        if !steps {
            return self.advance(model, t0, t1, false, x, stats).map(|_| ());
        }
        if let Stepper::Rk4(_, step) = self.stepper {
            // The equal steps of `rk4_steps`, one call each (with the same times, so the same
            // steps bit for bit).
            let n = rk4_step_count(t1 - t0, step);
            let h = (t1 - t0) / n as f64;
            for k in 0..n {
                let (t, t_next) = if k + 1 == n {
                    (t0 + k as f64 * h, t1)
                } else {
                    (t0 + k as f64 * h, t0 + (k + 1) as f64 * h)
                };
                self.advance(model, t, t_next, false, x, stats)?;
                if k + 1 < n {
                    self.deliver(model, t_next, x, sink, stats, Delivery::Step)?;
                }
            }
            return Ok(());
        }
        let mut t = t0;
        loop {
            t = self.advance(model, t, t1, true, x, stats)?;
            if t >= t1 {
                return Ok(());
            }
            self.deliver(model, t, x, sink, stats, Delivery::Step)?;
        }
    }

    /// Evaluate the model at `(t, x)` (into `self.rate`, where the next step starts) without a
    /// row: at a breakpoint.
    fn evaluate<M: Model + ?Sized>(
        &mut self,
        model: &mut M,
        t: f64,
        x: &[f64],
        stats: &mut SimulationStats,
    ) -> Result<(), SimulationError> {
        if let Err(e) = model.observe(t, x, &mut self.rate) {
            return Err(self.evaluation_failed(model, t, e));
        }
        stats.evaluations += 1;
        Ok(())
    }

    /// The guard's rule: an evaluation that fails is a blow-up, named by the rates it left
    /// non-finite, with the model's complaint.
    fn evaluation_failed<M: Model + ?Sized>(
        &self,
        model: &M,
        t: f64,
        e: crate::integrate::OdeError,
    ) -> SimulationError {
        SimulationError::Diverged {
            model: model.model_name().to_string(),
            t,
            variables: (0..self.dim)
                .filter(|&i| !self.rate[i].is_finite())
                .map(|i| model.state_name(i))
                .collect(),
            fastest: Vec::new(),
            cause: Some(e.message),
        }
    }

    /// Evaluate the model at `(t, x)` (into `self.rate`, where the next step starts) and pass
    /// the state and outputs to the sink as a row or a step; a sink that breaks stops the run.
    fn deliver<M, S>(
        &mut self,
        model: &mut M,
        t: f64,
        x: &[f64],
        sink: &mut S,
        stats: &mut SimulationStats,
        delivery: Delivery,
    ) -> Result<(), SimulationError>
    where
        M: Model + ?Sized,
        S: Sink<M::Outputs> + ?Sized,
    {
        let outputs = match model.observe(t, x, &mut self.rate) {
            Ok(outputs) => outputs,
            Err(e) => return Err(self.evaluation_failed(model, t, e)),
        };
        stats.evaluations += 1;
        let row = Row {
            t,
            state: x,
            outputs,
        };
        let flow = match delivery {
            Delivery::Row => {
                stats.rows += 1;
                stats.t_end = t;
                sink.row(row)
            }
            Delivery::Step => sink.step(row),
        };
        if flow.is_break() {
            return Err(SimulationError::Stopped {
                model: model.model_name().to_string(),
                t,
            });
        }
        Ok(())
    }

    /// Integrate `x` from `t0` towards `t1`: to `t1`, or with `one_step` over one accepted
    /// step only. The model's last evaluation is at `(t0, x)` (the row there). Returns the
    /// time reached.
    fn advance<M: Model + ?Sized>(
        &mut self,
        model: &mut M,
        t0: f64,
        t1: f64,
        one_step: bool,
        x: &mut [f64],
        stats: &mut SimulationStats,
    ) -> Result<f64, SimulationError> {
        // With `one_step`, stop at the first accepted step (the observer first sees t0).
        let mut calls = 0;
        let mut observer = |_: f64, _: &[f64]| {
            calls += 1;
            if one_step && calls > 1 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        };
        let (result, cause): (Result<IntegrationStats, IntegrateError>, Option<String>) =
            match &mut self.stepper {
                Stepper::Rosenbrock(r) => {
                    r.set_initial_rate(&self.rate);
                    let Some(ode) = model.linearly_implicit() else {
                        unreachable!("checked at the start of the run")
                    };
                    let mut guarded = Guarded::new(ode);
                    let result = r.integrate(&mut guarded, t0, t1, x, &mut observer);
                    (result, guarded.last_error)
                }
                Stepper::DormandPrince(dp) => {
                    dp.set_initial_rate(&self.rate);
                    let mut guarded = Guarded::new(&mut *model);
                    let result = dp.integrate(&mut guarded, t0, t1, x, &mut observer);
                    (result, guarded.last_error)
                }
                Stepper::Rk4(rk4, step) => {
                    let mut guarded = Guarded::new(&mut *model);
                    let result = rk4_steps(
                        rk4,
                        *step,
                        &mut guarded,
                        t0,
                        t1,
                        one_step,
                        x,
                        &mut self.last_good,
                    );
                    (result, guarded.last_error)
                }
            };
        let step = result.map_err(|e| self.failure(model, x, e, cause))?;
        stats.accepted += step.accepted;
        stats.rejected += step.rejected;
        stats.evaluations += step.evaluations;
        if step.next_step > 0.0 {
            match &mut self.stepper {
                Stepper::Rosenbrock(r) => r.h_init = Some(step.next_step),
                Stepper::DormandPrince(dp) => dp.h_init = Some(step.next_step),
                Stepper::Rk4(..) => {}
            }
        }
        Ok(step.t_end)
    }

    /// The error for an integration that stopped with `e` at the last good state `x`.
    fn failure<M: Model + ?Sized>(
        &self,
        model: &mut M,
        x: &[f64],
        e: IntegrateError,
        cause: Option<String>,
    ) -> SimulationError {
        let model_name = model.model_name().to_string();
        let (rtol, atol) = (self.settings.rtol, self.settings.atol);
        match e {
            IntegrateError::NonFinite { t, indices } => SimulationError::Diverged {
                variables: indices.iter().map(|&i| model.state_name(i)).collect(),
                fastest: fastest_variables(model, t, x, rtol, atol, 3),
                model: model_name,
                t,
                cause,
            },
            IntegrateError::InvalidInput { message } => SimulationError::Invalid(message),
            IntegrateError::StepSizeUnderflow { t, .. }
            | IntegrateError::Ode { t, .. }
            | IntegrateError::TooManySteps { t, .. } => SimulationError::Failed {
                message: e.to_string(),
                fastest: fastest_variables(model, t, x, rtol, atol, 3),
                model: model_name,
                t,
            },
        }
    }
}

/// RK4 from `t0` to `t1`: equal steps of at most `step`, or with `one_step` one step of
/// `step` (shortened to end at `t1`). A step that gives non-finite values is undone (`x` back
/// at the last good state) and reported as [`IntegrateError::NonFinite`].
#[allow(clippy::too_many_arguments)]
fn rk4_steps<O: Ode>(
    rk4: &mut Rk4,
    step: f64,
    ode: &mut O,
    t0: f64,
    t1: f64,
    one_step: bool,
    x: &mut [f64],
    last_good: &mut [f64],
) -> Result<IntegrationStats, IntegrateError> {
    let span = t1 - t0;
    let (count, h) = if one_step {
        let h = if t1 - (t0 + step) <= 1e-9 * step {
            span
        } else {
            step
        };
        (1, h)
    } else {
        let n = rk4_step_count(span, step);
        (n, span / n as f64)
    };
    let mut stats = IntegrationStats {
        t_end: t0,
        ..Default::default()
    };
    for k in 0..count {
        let t = t0 + k as f64 * h;
        let t_next = if k + 1 == count && (!one_step || h == span) {
            t1
        } else {
            t0 + (k + 1) as f64 * h
        };
        last_good.copy_from_slice(x);
        rk4.step(ode, t, x, t_next - t)
            .map_err(|source| IntegrateError::Ode { t, source })?;
        stats.evaluations += 4;
        if x.iter().any(|v| !v.is_finite()) {
            let indices = (0..x.len()).filter(|&i| !x[i].is_finite()).collect();
            x.copy_from_slice(last_good);
            return Err(IntegrateError::NonFinite { t, indices });
        }
        stats.accepted += 1;
        stats.t_end = t_next;
        stats.last_step = t_next - t;
    }
    Ok(stats)
}

/// The number of equal RK4 steps of at most `step` over `span`.
fn rk4_step_count(span: f64, step: f64) -> usize {
    (span / step * (1.0 - 1e-12)).ceil().max(1.0) as usize
}

/// The names of the `count` state variables with the largest finite rates relative to the
/// error weights `atol + rtol·|x|` at `(t, x)`; empty if the derivative cannot be evaluated
/// there. Non-finite rates are left out (the divergence names those). Allocates: for error
/// reports.
pub fn fastest_variables<M: Model + ?Sized>(
    model: &mut M,
    t: f64,
    x: &[f64],
    rtol: f64,
    atol: f64,
    count: usize,
) -> Vec<String> {
    let mut dx = vec![0.0; x.len()];
    if model.derivative(t, x, &mut dx).is_err() {
        return Vec::new();
    }
    let mut rates: Vec<(usize, f64)> = dx
        .iter()
        .zip(x)
        .enumerate()
        .map(|(i, (d, v))| (i, d.abs() / (atol + rtol * v.abs())))
        .filter(|(_, r)| r.is_finite())
        .collect();
    rates.sort_by(|a, b| b.1.total_cmp(&a.1));
    rates
        .iter()
        .take(count)
        .map(|r| model.state_name(r.0))
        .collect()
}

/// Run one simulation of `model` from `x` with `settings`: [`Simulator::new`] then
/// [`Simulator::run`]. A caller simulating many candidates keeps one [`Simulator`] instead,
/// which allocates only once.
pub fn simulate<M, S>(
    model: &mut M,
    x: &mut [f64],
    settings: &Settings,
    sink: &mut S,
) -> Result<SimulationStats, SimulationError>
where
    M: Model + ?Sized,
    S: Sink<M::Outputs> + ?Sized,
{
    Simulator::new(model.dim(), *settings)?.run(model, x, sink)
}

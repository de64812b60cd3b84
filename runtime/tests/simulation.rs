//! The simulation driver (`runtime::simulation`): every method and output grid on an analytic
//! case, runs as pure functions of their inputs (one simulator reused, and threads, give the
//! same rows bit for bit), divergence named by state variable with the last good state kept,
//! the sink stopping a run, a sink given the accepted steps (the same rows bit for bit, a
//! jump's both sides, an exact integral across it), and refused settings.

mod musculoskeletal_leg;

use std::ops::ControlFlow;

use musculoskeletal_leg::Leg;
use runtime::integrate::{LinearlyImplicitOde, Ode, OdeError};
use runtime::musculoskeletal::{
    initial_state, MusculoskeletalOde, Outputs, ProfileStimulation, Recording, Support,
};
use runtime::simulation::{
    simulate, Method, Model, Output, Row, Settings, SimulationError, SimulationStats, Simulator,
    Sink,
};
use runtime::stimulation::StimulationProfile;

/// `x'' = −k x`: a harmonic oscillator for k > 0, an exponential blow-up for k < 0. Rows carry
/// the energy `(x'² + k x²)/2`. It supplies its exact Jacobian for Rosenbrock-W.
struct Spring {
    k: f64,
    energy: f64,
    shift: f64,
}

impl Spring {
    fn new(k: f64) -> Self {
        Spring {
            k,
            energy: 0.0,
            shift: 0.0,
        }
    }
}

impl Ode for Spring {
    fn dim(&self) -> usize {
        2
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), OdeError> {
        dx[0] = x[1];
        dx[1] = -self.k * x[0];
        Ok(())
    }
}

impl LinearlyImplicitOde for Spring {
    fn update_jacobian(&mut self, _t: f64, _x: &[f64], _fx: &[f64]) -> Result<(), OdeError> {
        Ok(())
    }
    /// `(I − c J) z = v` with `J = [[0, 1], [−k, 0]]`.
    fn solve_shifted(&mut self, c: f64, v: &mut [f64]) -> Result<(), OdeError> {
        self.shift = c;
        let det = 1.0 + c * c * self.k;
        let (a, b) = (v[0], v[1]);
        v[0] = (a + c * b) / det;
        v[1] = (b - c * self.k * a) / det;
        Ok(())
    }
}

impl Model for Spring {
    type Outputs = f64;
    fn model_name(&self) -> &str {
        "spring"
    }
    fn state_name(&self, i: usize) -> String {
        ["x", "x_u"][i].to_string()
    }
    fn observe(&mut self, t: f64, x: &[f64], rate: &mut [f64]) -> Result<&f64, OdeError> {
        self.derivative(t, x, rate)?;
        self.energy = 0.5 * (x[1] * x[1] + self.k * x[0] * x[0]);
        Ok(&self.energy)
    }
    fn linearly_implicit(&mut self) -> Option<&mut (dyn LinearlyImplicitOde + '_)> {
        Some(self)
    }
}

/// The same spring without the Jacobian.
struct ExplicitSpring(Spring);

impl Ode for ExplicitSpring {
    fn dim(&self) -> usize {
        2
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), OdeError> {
        self.0.derivative(t, x, dx)
    }
}

impl Model for ExplicitSpring {
    type Outputs = f64;
    fn model_name(&self) -> &str {
        "explicit spring"
    }
    fn state_name(&self, i: usize) -> String {
        self.0.state_name(i)
    }
    fn observe(&mut self, t: f64, x: &[f64], rate: &mut [f64]) -> Result<&f64, OdeError> {
        self.0.observe(t, x, rate)
    }
}

fn settings(method: Method, output: Output, duration: f64) -> Settings {
    Settings {
        duration,
        output,
        method,
        rtol: 1e-10,
        atol: 1e-12,
        max_step: None,
        jacobian_reuse: 1,
        stop_at_breakpoints: false,
    }
}

type Rows = Vec<(f64, Vec<f64>)>;

fn collect(rows: &mut Rows) -> impl FnMut(Row<f64>) -> ControlFlow<()> + '_ {
    |r| {
        rows.push((r.t, r.state.to_vec()));
        ControlFlow::Continue(())
    }
}

#[test]
fn every_method_and_grid_follows_the_oscillator() {
    // x = cos(ω t), ω = 2, over 3 s.
    let omega: f64 = 2.0;
    for method in [
        Method::RosenbrockW,
        Method::DormandPrince,
        Method::Rk4 { step: 1e-3 },
    ] {
        // Rosenbrock-W is third order: a looser bound at the same tolerance.
        let bound = if method == Method::RosenbrockW {
            1e-6
        } else {
            1e-8
        };
        for output in [Output::Interval(0.1), Output::EveryStep] {
            let mut rows = Rows::new();
            let mut x = [1.0, 0.0];
            let mut spring = Spring::new(omega * omega);
            let stats = simulate(
                &mut spring,
                &mut x,
                &settings(method, output, 3.0),
                &mut collect(&mut rows),
            )
            .unwrap();
            assert_eq!(stats.rows, rows.len());
            assert_eq!(stats.t_end, 3.0);
            assert_eq!(rows[0].0, 0.0);
            assert_eq!(rows.last().unwrap().0, 3.0);
            assert_eq!(x.to_vec(), rows.last().unwrap().1);
            if let Output::Interval(_) = output {
                assert_eq!(rows.len(), 31, "{method:?}");
                for (i, (t, _)) in rows.iter().enumerate() {
                    assert!((t - 0.1 * i as f64).abs() < 1e-12);
                }
            } else {
                assert_eq!(rows.len(), stats.accepted + 1, "{method:?}");
                assert!(rows.windows(2).all(|w| w[1].0 > w[0].0));
            }
            if let Method::Rk4 { .. } = method {
                if output == Output::EveryStep {
                    assert_eq!(stats.accepted, 3000);
                }
            }
            for (t, s) in &rows {
                let expected = (omega * t).cos();
                assert!(
                    (s[0] - expected).abs() < bound,
                    "{method:?} {output:?} t = {t}: {} vs {expected}",
                    s[0]
                );
            }
        }
    }
}

#[test]
fn rows_carry_the_models_outputs_at_the_rows_state() {
    let mut energies = Vec::new();
    let mut spring = Spring::new(4.0);
    let mut x = [1.0, 0.0];
    simulate(
        &mut spring,
        &mut x,
        &settings(Method::DormandPrince, Output::Interval(0.05), 1.0),
        &mut |r: Row<f64>| {
            let e = 0.5 * (r.state[1] * r.state[1] + 4.0 * r.state[0] * r.state[0]);
            energies.push((*r.outputs, e));
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    assert_eq!(energies.len(), 21);
    for (given, recomputed) in energies {
        assert_eq!(given, recomputed);
        assert!((given - 2.0).abs() < 1e-9);
    }
}

/// `x' = 0` before `jump`, `1` after: a right-hand side with one jump, declared as a breakpoint.
/// Rows carry the rate.
struct Switch {
    jump: f64,
    rate: f64,
}

impl Ode for Switch {
    fn dim(&self) -> usize {
        1
    }
    fn derivative(&mut self, t: f64, _x: &[f64], dx: &mut [f64]) -> Result<(), OdeError> {
        dx[0] = if t >= self.jump { 1.0 } else { 0.0 };
        Ok(())
    }
}

impl Model for Switch {
    type Outputs = f64;
    fn model_name(&self) -> &str {
        "switch"
    }
    fn state_name(&self, _i: usize) -> String {
        "x".to_string()
    }
    fn observe(&mut self, t: f64, x: &[f64], rate: &mut [f64]) -> Result<&f64, OdeError> {
        self.derivative(t, x, rate)?;
        self.rate = rate[0];
        Ok(&self.rate)
    }
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        if t0 < self.jump && self.jump < t1 {
            out.push(self.jump);
        }
    }
}

#[test]
fn stopping_at_breakpoints_integrates_across_a_jump_exactly_without_rejections() {
    let run = |stop: bool| {
        let mut m = Switch {
            jump: 0.0137,
            rate: 0.0,
        };
        let mut x = [0.0];
        let mut s = settings(Method::DormandPrince, Output::Interval(0.01), 0.03);
        s.rtol = 1e-6;
        s.atol = 1e-9;
        s.stop_at_breakpoints = stop;
        let mut rows = Vec::new();
        let stats = simulate(&mut m, &mut x, &s, &mut |r: Row<f64>| {
            rows.push((r.t, r.state[0]));
            ControlFlow::Continue(())
        })
        .unwrap();
        (x[0], rows, stats)
    };
    let (plain, plain_rows, plain_stats) = run(false);
    let (stopped, rows, stats) = run(true);
    // x(0.03) = 0.03 − 0.0137, to the 1e-12 s the stop keeps clear of the jump, and the
    // rows stay on the output grid.
    assert!((stopped - 0.0163).abs() < 1e-11, "{stopped}");
    assert_eq!(
        rows.iter().map(|r| r.0).collect::<Vec<_>>(),
        plain_rows.iter().map(|r| r.0).collect::<Vec<_>>()
    );
    assert_eq!(stats.rejected, 0, "{stats:?}");
    // Without the stop, a step across the jump is rejected until one ends near it.
    assert!(plain_stats.rejected > 0, "{plain_stats:?}");
    assert!((plain - 0.0163).abs() > (stopped - 0.0163).abs());
}

/// A sink that keeps the rows and, when `steps`, the accepted steps between them: each
/// sample's time, state and outputs, and which it was.
struct Samples<O: Clone> {
    steps: bool,
    rows: Vec<(f64, Vec<f64>, O)>,
    /// Rows and steps in the order received: `(t, is_row, outputs)`.
    all: Vec<(f64, bool, O)>,
}

impl<O: Clone> Samples<O> {
    fn new(steps: bool) -> Self {
        Samples {
            steps,
            rows: Vec::new(),
            all: Vec::new(),
        }
    }

    /// The trapezoid of a scalar output over every sample received.
    fn trapezoid(&self, f: impl Fn(&O) -> f64) -> f64 {
        self.all
            .windows(2)
            .map(|w| 0.5 * (f(&w[0].2) + f(&w[1].2)) * (w[1].0 - w[0].0))
            .sum()
    }
}

impl<O: Clone> Sink<O> for Samples<O> {
    fn row(&mut self, row: Row<'_, O>) -> ControlFlow<()> {
        self.rows
            .push((row.t, row.state.to_vec(), row.outputs.clone()));
        self.all.push((row.t, true, row.outputs.clone()));
        ControlFlow::Continue(())
    }
    fn wants_steps(&self) -> bool {
        self.steps
    }
    fn step(&mut self, step: Row<'_, O>) -> ControlFlow<()> {
        assert!(self.steps, "steps given to a sink that did not ask");
        self.all.push((step.t, false, step.outputs.clone()));
        ControlFlow::Continue(())
    }
}

#[test]
fn a_sink_given_the_steps_sees_both_sides_of_a_jump_and_integrates_across_it_exactly() {
    // ∫ x' dt over [0, 0.03] with x' jumping from 0 to 1 at `jump` is 0.03 − jump. The
    // trapezoid of the rate over the 10 ms rows misses it by up to half a row's jump; over the
    // steps and the jump's both sides it is exact, with the jump between rows, on a row, or a
    // few ulps either side of one.
    for jump in [0.0137, 0.02, 0.02 - 3e-12, 0.02 + 3e-12] {
        for method in [Method::DormandPrince, Method::Rk4 { step: 0.004 }] {
            let run = |steps: bool| {
                let mut m = Switch { jump, rate: 0.0 };
                let mut x = [0.0];
                let mut s = settings(method, Output::Interval(0.01), 0.03);
                s.rtol = 1e-6;
                s.atol = 1e-9;
                s.stop_at_breakpoints = true;
                let mut sink = Samples::new(steps);
                let stats = simulate(&mut m, &mut x, &s, &mut sink).unwrap();
                (sink, stats, x[0])
            };
            let (rows_only, plain, x_plain) = run(false);
            let (stepped, with_steps, x_stepped) = run(true);
            let what = format!("{method:?}, jump at {jump}");
            assert_eq!(rows_only.rows, stepped.rows, "{what}");
            assert_eq!(x_plain, x_stepped, "{what}");
            assert!(
                (x_stepped - (0.03 - jump)).abs() < 1e-11,
                "{what}: {x_stepped}"
            );
            assert_eq!(rows_only.all.len(), 4, "{what}");
            let times: Vec<f64> = stepped.all.iter().map(|s| s.0).collect();
            assert!(times.windows(2).all(|w| w[0] < w[1]), "{what}: {times:?}");
            let at_jump: Vec<f64> = stepped
                .all
                .iter()
                .filter(|s| (s.0 - jump).abs() < 1e-9)
                .map(|s| s.2)
                .collect();
            assert_eq!(at_jump, [0.0, 1.0], "{what}: {:?}", stepped.all);
            let exact = 0.03 - jump;
            let stepped_integral = stepped.trapezoid(|r| *r);
            assert!(
                (stepped_integral - exact).abs() < 1e-11,
                "{what}: {stepped_integral}"
            );
            if jump == 0.0137 {
                assert!((rows_only.trapezoid(|r| *r) - exact).abs() > 1e-3, "{what}");
            }
            assert_eq!(with_steps.accepted, plain.accepted, "{what}");
        }
    }
}

/// The hand-made leg standing on a support, driven by one profile on every muscle.
fn leg_run(
    simulator: &mut Simulator,
    leg: &Leg,
    amplitude: f64,
) -> Result<Recording, SimulationError> {
    let mut q = Leg::neutral_q().to_vec();
    q[1] -= 0.006;
    let x0 = initial_state(leg, &q, &[0.0; 6], &[0.05; 4]).unwrap().x;
    let profile = StimulationProfile {
        ramp: 0.01,
        ..StimulationProfile::new(0.02, 0.1, amplitude, 0.2)
    };
    let mut ode = MusculoskeletalOde::new(leg, Box::new(ProfileStimulation::uniform(4, profile)));
    ode.support =
        Support::on_coordinates(leg, &["pelvis_tx", "pelvis_tilt"], &q, 2e4, 1e3).unwrap();
    let mut x = x0;
    let mut recording = Recording::new(&ode);
    simulator.run(&mut ode, &mut x, &mut recording)?;
    Ok(recording)
}

#[test]
fn a_sink_given_the_steps_gets_the_same_rows_bit_for_bit() {
    // The musculoskeletal leg under a stimulation with jumps, with the walking optimiser's
    // Rosenbrock-W settings (a new W every step, and one kept for four) and Dormand-Prince:
    // the steps' evaluations are the next steps' starting rates, so the rows are the same bit
    // for bit, and the only extra evaluations are the jumps' left sides.
    let leg = Leg::new();
    let mut q = Leg::neutral_q().to_vec();
    q[1] -= 0.006;
    let x0 = initial_state(&leg, &q, &[0.0; 6], &[0.05; 4]).unwrap().x;
    // Jumps at 0.0237 and 0.2237 (between rows) and 0.1 (on a row).
    let profile = StimulationProfile::new(0.0237, 0.1, 0.6, 0.2);
    for (method, reuse) in [
        (Method::RosenbrockW, 1),
        (Method::RosenbrockW, 4),
        (Method::DormandPrince, 1),
    ] {
        let s = Settings {
            method,
            output: Output::Interval(0.01),
            jacobian_reuse: reuse,
            stop_at_breakpoints: true,
            ..Settings::musculoskeletal(0.25)
        };
        let run = |steps: bool| -> (Samples<Outputs>, SimulationStats) {
            let mut ode =
                MusculoskeletalOde::new(&leg, Box::new(ProfileStimulation::uniform(4, profile)));
            ode.support =
                Support::on_coordinates(&leg, &["pelvis_tx", "pelvis_tilt"], &q, 2e4, 1e3).unwrap();
            let mut x = x0.clone();
            let mut sink = Samples::new(steps);
            let stats = simulate(&mut ode, &mut x, &s, &mut sink).unwrap();
            (sink, stats)
        };
        let (plain, plain_stats) = run(false);
        let (stepped, stats) = run(true);
        assert_eq!(plain.rows.len(), 26);
        for (a, b) in plain.rows.iter().zip(&stepped.rows) {
            assert_eq!(a.0, b.0);
            assert_eq!(a.1, b.1, "{method:?} reuse {reuse} at t = {}", a.0);
            assert_eq!(a.2.udot, b.2.udot);
        }
        assert_eq!(stats.accepted, plain_stats.accepted);
        assert_eq!(stats.rejected, plain_stats.rejected);
        // Every jump seen from both sides: consecutive samples 2e-12 s apart (the near
        // side an evaluation of its own when it is a step, not a row).
        let sides: Vec<_> = stepped
            .all
            .windows(2)
            .filter(|w| w[1].0 - w[0].0 < 1e-9)
            .map(|w| (w[0].1, w[1].1))
            .collect();
        assert_eq!(sides.len(), 3, "{method:?}: {sides:?}");
        let near_side_steps = sides.iter().filter(|(row, _)| !row).count();
        if matches!(method, Method::RosenbrockW) {
            assert_eq!(
                stats.evaluations,
                plain_stats.evaluations + near_side_steps,
                "{method:?} reuse {reuse}"
            );
        }
        let steps = stepped.all.len() - stepped.rows.len();
        // Every accepted step is a row, a step, or the near side of a jump between rows (whose
        // far side is a step too); a jump on a row adds one side as a step.
        assert_eq!(
            steps,
            stats.accepted - (stepped.rows.len() - 1) + sides.len(),
            "{method:?} reuse {reuse}"
        );
        assert!(steps > 2 * stepped.rows.len(), "{steps} steps");
    }
}

#[test]
fn a_run_is_a_pure_function_of_its_inputs() {
    // One simulator for candidates A, B, A: the two runs of A are identical bit for bit and
    // equal to A on a fresh simulator (no step size, rate or Jacobian carried over), B differs.
    let leg = Leg::new();
    for method in [Method::RosenbrockW, Method::DormandPrince] {
        let s = Settings {
            method,
            output: Output::Interval(0.01),
            ..Settings::musculoskeletal(0.3)
        };
        let mut simulator = Simulator::new(20, s).unwrap();
        let a1 = leg_run(&mut simulator, &leg, 0.6).unwrap();
        let b = leg_run(&mut simulator, &leg, 0.2).unwrap();
        let a2 = leg_run(&mut simulator, &leg, 0.6).unwrap();
        let fresh = leg_run(&mut Simulator::new(20, s).unwrap(), &leg, 0.6).unwrap();
        assert_eq!(a1.len(), 31);
        assert_eq!(a1, a2, "{method:?}");
        assert_eq!(a1, fresh, "{method:?}");
        assert_ne!(a1.states, b.states, "{method:?}");
    }
}

#[test]
fn threads_give_the_same_rows_as_one_thread() {
    fn is_send<T: Send>() {}
    is_send::<Simulator>();
    is_send::<MusculoskeletalOde<'static>>();
    let leg = Leg::new();
    let s = Settings {
        output: Output::Interval(0.01),
        ..Settings::musculoskeletal(0.2)
    };
    let amplitudes = [0.1, 0.3, 0.5, 0.7];
    let serial: Vec<Recording> = {
        let mut simulator = Simulator::new(20, s).unwrap();
        amplitudes
            .iter()
            .map(|&a| leg_run(&mut simulator, &leg, a).unwrap())
            .collect()
    };
    // Two threads, each with one simulator made on the main thread and moved there.
    let parallel: Vec<Recording> = std::thread::scope(|scope| {
        let handles: Vec<_> = amplitudes
            .chunks(2)
            .map(|chunk| {
                let mut simulator = Simulator::new(20, s).unwrap();
                let leg = &leg;
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|&a| leg_run(&mut simulator, leg, a).unwrap())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    assert_eq!(serial, parallel);
}

#[test]
fn divergence_names_the_variables_and_keeps_the_last_good_state() {
    // k = −1e4: x grows like exp(100 t) and overflows near t = 7.1 s.
    for method in [
        Method::RosenbrockW,
        Method::DormandPrince,
        Method::Rk4 { step: 1e-3 },
    ] {
        for output in [Output::Interval(0.01), Output::EveryStep] {
            let mut rows = Rows::new();
            let mut x = [1.0, 0.0];
            let err = simulate(
                &mut Spring::new(-1e4),
                &mut x,
                &settings(method, output, 100.0),
                &mut collect(&mut rows),
            )
            .unwrap_err();
            let SimulationError::Diverged {
                t,
                variables,
                model,
                ..
            } = &err
            else {
                panic!("{method:?}: {err}")
            };
            assert_eq!(model, "spring");
            assert!(!variables.is_empty());
            assert!(
                variables.iter().all(|n| n == "x" || n == "x_u"),
                "{variables:?}"
            );
            assert!(
                (6.0..7.2).contains(t),
                "{method:?} {output:?} diverged at {t}"
            );
            // x is the last good state, at t; with a row after every step that is the last
            // row, on a grid the last row is at most an interval earlier.
            let (t_last, x_last) = rows.last().unwrap();
            if output == Output::EveryStep {
                assert_eq!(t_last, t);
                assert_eq!(&x.to_vec(), x_last);
            } else {
                assert!(*t_last <= *t && t - t_last < 0.01, "{t_last} {t}");
            }
            assert!(x.iter().all(|v| v.is_finite()));
            assert!(err
                .to_string()
                .starts_with("simulation of `spring` diverged after t = "));
        }
    }
    // A non-finite initial state is refused at once, by name.
    let err = simulate(
        &mut Spring::new(1.0),
        &mut [0.0, f64::NAN],
        &Settings::musculoskeletal(1.0),
        &mut |_: Row<f64>| ControlFlow::Continue(()),
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .starts_with("simulation of `spring` diverged after t = 0 s: non-finite x_u"),
        "{err}"
    );
}

#[test]
fn the_sink_stops_the_run() {
    let mut seen = 0;
    let mut x = [1.0, 0.0];
    let err = simulate(
        &mut Spring::new(1.0),
        &mut x,
        &settings(Method::DormandPrince, Output::Interval(0.1), 10.0),
        &mut |r: Row<f64>| {
            seen += 1;
            if r.t >= 0.5 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        },
    )
    .unwrap_err();
    assert_eq!(seen, 6);
    assert_eq!(err.time(), Some(0.5));
    assert_eq!(
        err.to_string(),
        "simulation of `spring` stopped by its output at t = 0.5 s"
    );
}

#[test]
fn bad_settings_and_mismatched_models_are_refused() {
    let message = |s: Settings| Simulator::new(2, s).unwrap_err().to_string();
    let ok = settings(Method::DormandPrince, Output::Interval(0.1), 1.0);
    assert_eq!(
        message(Settings {
            duration: -1.0,
            ..ok
        }),
        "invalid simulation settings: the duration must be a positive number of seconds, got -1"
    );
    assert!(message(Settings {
        output: Output::Interval(0.0),
        ..ok
    })
    .contains("the output interval must be a positive number of seconds, got 0"));
    assert!(message(Settings { rtol: 0.0, ..ok }).contains("the tolerances must be positive"));
    assert!(message(Settings {
        method: Method::Rk4 { step: f64::NAN },
        ..ok
    })
    .contains("the rk4 step must be a positive number of seconds, got NaN"));
    assert!(message(Settings {
        max_step: Some(-1.0),
        ..ok
    })
    .contains("the largest step must be a positive"));
    // Rosenbrock-W on a model without the stiff Jacobian, and a state of the wrong length.
    let rosenbrock = Settings {
        method: Method::RosenbrockW,
        ..ok
    };
    let err = simulate(
        &mut ExplicitSpring(Spring::new(1.0)),
        &mut [1.0, 0.0],
        &rosenbrock,
        &mut |_: Row<f64>| ControlFlow::Continue(()),
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains("Rosenbrock-W needs the stiff part of the Jacobian, which model `explicit spring` does not supply"),
        "{err}"
    );
    let err = Simulator::new(3, ok)
        .unwrap()
        .run(
            &mut Spring::new(1.0),
            &mut [1.0, 0.0, 0.0],
            &mut |_: Row<f64>| ControlFlow::Continue(()),
        )
        .unwrap_err();
    assert!(matches!(err, SimulationError::Invalid(_)), "{err}");
}

#[test]
fn the_musculoskeletal_rows_are_its_outputs_at_the_row_state() {
    // The outputs a row carries are those of an evaluation at the row's own (t, x).
    let leg = Leg::new();
    let mut q = Leg::neutral_q().to_vec();
    q[1] -= 0.006;
    let mut x = initial_state(&leg, &q, &[0.0; 6], &[0.05; 4]).unwrap().x;
    let profile = StimulationProfile::new(0.0, 0.1, 0.5, 0.2);
    let stim = ProfileStimulation::uniform(4, profile);
    let mut ode = MusculoskeletalOde::new(&leg, Box::new(stim.clone()));
    let mut check = MusculoskeletalOde::new(&leg, Box::new(stim));
    let mut worst: f64 = 0.0;
    simulate(
        &mut ode,
        &mut x,
        &Settings {
            output: Output::Interval(0.01),
            ..Settings::musculoskeletal(0.1)
        },
        &mut |r: Row<Outputs>| {
            let again = check.evaluate(r.t, r.state).unwrap();
            assert_eq!(again.t, r.outputs.t);
            for (a, b) in again.tensions.iter().zip(&r.outputs.tensions) {
                worst = worst.max((a - b).abs());
            }
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    assert_eq!(worst, 0.0);
}

#[test]
fn a_kept_jacobian_does_not_carry_over_to_the_next_run() {
    // With `jacobian_reuse` above 1, one simulator running two trajectories in turn (as an
    // optimiser's evaluator thread does) gives the second the result a fresh simulator gives
    // it: nothing of the first run's W is kept.
    let leg = Leg::new();
    let start = |drop: f64| {
        let mut q = Leg::neutral_q().to_vec();
        q[1] -= drop;
        initial_state(&leg, &q, &[0.0; 6], &[0.05; 4]).unwrap().x
    };
    let stim = ProfileStimulation::uniform(4, StimulationProfile::new(0.0, 0.1, 0.5, 0.2));
    let settings = |reuse: usize| Settings {
        jacobian_reuse: reuse,
        rtol: 1e-3,
        atol: 1e-5,
        ..Settings::musculoskeletal(0.2)
    };
    let run = |simulator: &mut Simulator, x0: Vec<f64>| {
        let mut ode = MusculoskeletalOde::new(&leg, Box::new(stim.clone()));
        let mut x = x0;
        let stats = simulator
            .run(&mut ode, &mut x, &mut |_: Row<Outputs>| {
                ControlFlow::Continue(())
            })
            .unwrap();
        (x, stats)
    };
    let dim = start(0.0).len();
    let mut shared = Simulator::new(dim, settings(4)).unwrap();
    run(&mut shared, start(0.004));
    let (second, second_stats) = run(&mut shared, start(0.006));
    let (fresh, fresh_stats) = run(&mut Simulator::new(dim, settings(4)).unwrap(), start(0.006));
    assert_eq!(second, fresh);
    assert_eq!(second_stats, fresh_stats);
    // The setting is in effect: a new W every step integrates differently.
    let (every_step, _) = run(&mut Simulator::new(dim, settings(1)).unwrap(), start(0.006));
    assert_ne!(every_step, fresh);
}

/// A slow and a fast oscillator side by side (`k` 1 and 400), both of amplitude 1; `W = 0`
/// for Rosenbrock-W (a W-method takes any `W`: explicit third order here).
struct TwoSprings;

impl Ode for TwoSprings {
    fn dim(&self) -> usize {
        4
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), OdeError> {
        dx[0] = x[1];
        dx[1] = -x[0];
        dx[2] = x[3];
        dx[3] = -400.0 * x[2];
        Ok(())
    }
}

impl LinearlyImplicitOde for TwoSprings {
    fn update_jacobian(&mut self, _t: f64, _x: &[f64], _fx: &[f64]) -> Result<(), OdeError> {
        Ok(())
    }
    fn solve_shifted(&mut self, _c: f64, _v: &mut [f64]) -> Result<(), OdeError> {
        Ok(())
    }
}

impl Model for TwoSprings {
    type Outputs = ();
    fn model_name(&self) -> &str {
        "two springs"
    }
    fn state_name(&self, i: usize) -> String {
        ["slow", "slow_u", "fast", "fast_u"][i].to_string()
    }
    fn observe(&mut self, t: f64, x: &[f64], rate: &mut [f64]) -> Result<&(), OdeError> {
        self.derivative(t, x, rate)?;
        Ok(&())
    }
    fn linearly_implicit(&mut self) -> Option<&mut (dyn LinearlyImplicitOde + '_)> {
        Some(self)
    }
}

#[test]
fn step_leaders_name_the_fast_oscillator_and_leave_the_steps_alone() {
    for method in [Method::RosenbrockW, Method::DormandPrince] {
        let mut s = settings(method, Output::Interval(0.05), 2.0);
        s.rtol = 1e-6;
        s.atol = 1e-8;
        let run = |count: bool| {
            let mut sim = Simulator::new(4, s).unwrap();
            sim.count_step_leaders(count);
            let mut results = Vec::new();
            // Twice with one simulator: the counts are the last run's, not a running total.
            for _ in 0..2 {
                let mut x = vec![1.0, 0.0, 1.0, 0.0];
                let mut rows: Vec<(f64, Vec<f64>)> = Vec::new();
                let stats = sim
                    .run(&mut TwoSprings, &mut x, &mut |r: Row<()>| {
                        rows.push((r.t, r.state.to_vec()));
                        ControlFlow::Continue(())
                    })
                    .unwrap();
                results.push((rows, stats, sim.step_leaders().map(<[u64]>::to_vec)));
            }
            results
        };
        let (off, on) = (run(false), run(true));
        for ((rows_off, stats_off, none), (rows_on, stats_on, counts)) in off.iter().zip(&on) {
            assert_eq!(rows_off, rows_on, "{method:?}: counting changed the rows");
            assert_eq!(stats_off, stats_on);
            assert!(none.is_none());
            let counts = counts.as_ref().expect("counting");
            let attempts = (stats_on.accepted + stats_on.rejected) as u64;
            assert_eq!(
                counts.iter().sum::<u64>(),
                attempts,
                "{method:?}: {counts:?}"
            );
            let fast = counts[2] + counts[3];
            assert!(
                fast as f64 > 0.9 * attempts as f64,
                "{method:?}: the fast oscillator led {fast} of {attempts} attempts ({counts:?})"
            );
        }
    }
}

//! Integrators against analytic solutions, and their error reporting.
#![allow(clippy::needless_range_loop)] // Index loops read like the formulas they check.

use std::ops::ControlFlow;

use runtime::integrate::{DormandPrince, IntegrateError, Ode, OdeError, Rk4};

/// `x' = -λ x`.
struct Decay {
    rate: f64,
    evaluations: usize,
}

impl Ode for Decay {
    fn dim(&self) -> usize {
        1
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        self.evaluations += 1;
        dxdt[0] = -self.rate * x[0];
        Ok(())
    }
}

/// `x'' = -ω² x` as `[x, v]`.
struct Oscillator {
    omega: f64,
}

impl Ode for Oscillator {
    fn dim(&self) -> usize {
        2
    }
    fn derivative(&mut self, _t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        dxdt[0] = x[1];
        dxdt[1] = -self.omega * self.omega * x[0];
        Ok(())
    }
}

fn oscillator_exact(omega: f64, t: f64) -> [f64; 2] {
    // x(0) = 1, v(0) = 0.
    [(omega * t).cos(), -omega * (omega * t).sin()]
}

fn continue_always(_: f64, _: &[f64]) -> ControlFlow<()> {
    ControlFlow::Continue(())
}

fn rk4_error(ode: &mut impl Ode, x0: &[f64], t1: f64, steps: usize, exact: &[f64]) -> f64 {
    let mut rk = Rk4::new(x0.len());
    let mut x = x0.to_vec();
    let h = t1 / steps as f64;
    for i in 0..steps {
        rk.step(ode, i as f64 * h, &mut x, h).unwrap();
    }
    x.iter()
        .zip(exact)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
}

#[test]
fn rk4_converges_at_fourth_order() {
    let mut decay = Decay {
        rate: 2.0,
        evaluations: 0,
    };
    let exact = [(-2.0f64 * 2.0).exp()];
    let mut oscillator = Oscillator { omega: 3.0 };
    let exact_osc = oscillator_exact(3.0, 2.0);
    for steps in [20, 40, 80] {
        let coarse = rk4_error(&mut decay, &[1.0], 2.0, steps, &exact);
        let fine = rk4_error(&mut decay, &[1.0], 2.0, 2 * steps, &exact);
        let ratio = coarse / fine;
        eprintln!("rk4 decay: {steps} steps error {coarse:e}, halved h ratio {ratio:.3}");
        assert!(
            (14.5..17.5).contains(&ratio),
            "decay ratio {ratio} at {steps} steps"
        );
        let coarse = rk4_error(&mut oscillator, &[1.0, 0.0], 2.0, steps, &exact_osc);
        let fine = rk4_error(&mut oscillator, &[1.0, 0.0], 2.0, 2 * steps, &exact_osc);
        let ratio = coarse / fine;
        eprintln!("rk4 oscillator: {steps} steps error {coarse:e}, halved h ratio {ratio:.3}");
        assert!(
            (14.5..17.5).contains(&ratio),
            "oscillator ratio {ratio} at {steps} steps"
        );
    }
    assert_eq!(decay.evaluations, 4 * (20 + 40 + 40 + 80 + 80 + 160));
}

#[test]
fn dormand_prince_meets_its_tolerance() {
    for &tol in &[1e-4, 1e-7, 1e-10] {
        let mut ode = Decay {
            rate: 1.5,
            evaluations: 0,
        };
        let mut dp = DormandPrince::new(1);
        dp.rtol = tol;
        dp.atol = tol;
        let mut x = [1.0];
        let stats = dp
            .integrate(&mut ode, 0.0, 4.0, &mut x, &mut continue_always)
            .unwrap();
        let error = (x[0] - (-1.5f64 * 4.0).exp()).abs();
        eprintln!(
            "dopri5 decay tol {tol:e}: error {error:e}, {} accepted, {} rejected",
            stats.accepted, stats.rejected
        );
        assert!(error < 10.0 * tol, "tol {tol}: error {error}");
        assert_eq!(stats.t_end, 4.0);
        assert_eq!(stats.evaluations, ode.evaluations);
        // One evaluation at the start, one for the starting-step probe, six per attempt (FSAL).
        assert_eq!(stats.evaluations, 2 + 6 * (stats.accepted + stats.rejected));

        let mut osc = Oscillator { omega: 2.0 };
        let mut dp = DormandPrince::new(2);
        dp.rtol = tol;
        dp.atol = tol;
        let mut x = [1.0, 0.0];
        dp.integrate(&mut osc, 0.0, 5.0, &mut x, &mut continue_always)
            .unwrap();
        let exact = oscillator_exact(2.0, 5.0);
        let error = (x[0] - exact[0]).abs().max((x[1] - exact[1]).abs());
        eprintln!("dopri5 oscillator tol {tol:e}: error {error:e}");
        assert!(error < 100.0 * tol, "oscillator tol {tol}: error {error}");
    }
}

#[test]
fn oscillator_energy_is_kept_at_tight_tolerance() {
    let omega = 2.0 * std::f64::consts::PI;
    let mut osc = Oscillator { omega };
    let mut dp = DormandPrince::new(2);
    dp.rtol = 1e-12;
    dp.atol = 1e-12;
    let mut x = [1.0, 0.0];
    let energy = |x: &[f64]| 0.5 * x[1] * x[1] + 0.5 * omega * omega * x[0] * x[0];
    let e0 = energy(&x);
    let mut worst: f64 = 0.0;
    let stats = dp
        .integrate(&mut osc, 0.0, 20.0, &mut x, &mut |_, x| {
            worst = worst.max((energy(x) - e0).abs() / e0);
            ControlFlow::Continue(())
        })
        .unwrap();
    eprintln!(
        "oscillator energy drift over 20 periods: {worst:e}, {} steps",
        stats.accepted
    );
    assert!(
        worst < 1e-9,
        "relative energy drift {worst:e} over 20 periods"
    );
    assert!(stats.accepted > 100);
}

#[test]
fn observer_sees_every_step_and_can_stop_early() {
    let mut ode = Decay {
        rate: 1.0,
        evaluations: 0,
    };
    let mut dp = DormandPrince::new(1);
    dp.rtol = 1e-8;
    let mut x = [1.0];
    let mut times = Vec::new();
    let stats = dp
        .integrate(&mut ode, 0.0, 10.0, &mut x, &mut |t, _| {
            times.push(t);
            if t > 1.0 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
    assert!(stats.stopped_early);
    assert_eq!(times[0], 0.0);
    assert_eq!(times.len(), stats.accepted + 1);
    assert_eq!(*times.last().unwrap(), stats.t_end);
    assert!(stats.t_end > 1.0 && stats.t_end < 10.0);
    assert!((x[0] - (-stats.t_end).exp()).abs() < 1e-7);
    assert!(times.windows(2).all(|w| w[1] > w[0]));
}

#[test]
fn grid_output_uses_dense_output() {
    let mut osc = Oscillator { omega: 3.0 };
    let mut dp = DormandPrince::new(2);
    dp.rtol = 1e-9;
    dp.atol = 1e-9;
    let grid: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
    let mut seen = Vec::new();
    let mut worst: f64 = 0.0;
    let mut x = [1.0, 0.0];
    let stats = dp
        .integrate_to_grid(&mut osc, 0.0, &grid, &mut x, &mut |i, t, state| {
            seen.push(i);
            let exact = oscillator_exact(3.0, t);
            worst = worst.max((state[0] - exact[0]).abs().max((state[1] - exact[1]).abs()));
            ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(seen, (0..grid.len()).collect::<Vec<_>>());
    eprintln!("dense output max error {worst:e}");
    assert!(worst < 1e-7, "dense output error {worst:e}");
    // The output times do not force steps: the same steps as a plain integration, and fewer
    // steps than outputs.
    let mut plain = [1.0, 0.0];
    let plain_stats = dp
        .integrate(&mut osc, 0.0, 2.0, &mut plain, &mut continue_always)
        .unwrap();
    assert_eq!(stats.accepted, plain_stats.accepted);
    assert_eq!(x, plain);
    assert!(stats.accepted < grid.len(), "{} steps", stats.accepted);
    assert_eq!(stats.t_end, 2.0);
    // A grid that goes back in time is an input error.
    let err = dp
        .integrate_to_grid(&mut osc, 0.0, &[0.5, 0.2], &mut x, &mut |_, _, _| {
            ControlFlow::Continue(())
        })
        .unwrap_err();
    assert!(matches!(err, IntegrateError::InvalidInput { .. }));
}

/// Component 1 of this system turns NaN once `t` passes 0.5 (like a model leaving its domain);
/// component 0 stays finite.
struct GoesNan;

impl Ode for GoesNan {
    fn dim(&self) -> usize {
        2
    }
    fn derivative(&mut self, t: f64, _x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        dxdt[0] = 1.0;
        dxdt[1] = if t > 0.5 { f64::NAN } else { 2.0 };
        Ok(())
    }
}

#[test]
fn non_finite_state_is_reported_with_the_last_good_state_kept() {
    let mut dp = DormandPrince::new(2);
    let mut x = [0.0, 0.0];
    let mut last_seen = (0.0, [0.0, 0.0]);
    let err = dp
        .integrate(&mut GoesNan, 0.0, 2.0, &mut x, &mut |t, x| {
            last_seen = (t, [x[0], x[1]]);
            ControlFlow::Continue(())
        })
        .unwrap_err();
    let IntegrateError::NonFinite { t, indices } = err else {
        panic!("expected NonFinite, got {err:?}");
    };
    assert_eq!(indices, vec![1]);
    assert!(t <= 0.5 && t > 0.49, "stopped at {t}");
    assert_eq!(t, last_seen.0);
    assert_eq!(x, last_seen.1);
    assert!((x[0] - t).abs() < 1e-12 && (x[1] - 2.0 * t).abs() < 1e-12);
}

struct FailsAfter(f64);

impl Ode for FailsAfter {
    fn dim(&self) -> usize {
        1
    }
    fn derivative(&mut self, t: f64, _x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
        if t > self.0 {
            return Err(OdeError::new("mass matrix is singular"));
        }
        dxdt[0] = 1.0;
        Ok(())
    }
}

#[test]
fn model_errors_steps_and_underflow_are_distinguished() {
    let mut dp = DormandPrince::new(1);
    let mut x = [0.0];
    let err = dp
        .integrate(&mut FailsAfter(0.3), 0.0, 1.0, &mut x, &mut continue_always)
        .unwrap_err();
    match err {
        IntegrateError::Ode { t, source } => {
            assert!(t <= 0.3);
            assert!(
                (x[0] - t).abs() < 1e-14,
                "the state at the error's time is kept"
            );
            assert_eq!(source.message, "mass matrix is singular");
        }
        other => panic!("expected an Ode error, got {other:?}"),
    }
    // Rk4 leaves the state alone on a model error.
    let mut x = [5.0];
    assert!(Rk4::new(1)
        .step(&mut FailsAfter(0.3), 0.2, &mut x, 0.2)
        .is_err());
    assert_eq!(x, [5.0]);

    let mut dp = DormandPrince::new(1);
    dp.max_steps = 5;
    dp.h_max = Some(0.01);
    let mut x = [1.0];
    let mut decay = Decay {
        rate: 1.0,
        evaluations: 0,
    };
    let err = dp
        .integrate(&mut decay, 0.0, 1.0, &mut x, &mut continue_always)
        .unwrap_err();
    let IntegrateError::TooManySteps { t, max_steps: 5 } = err else {
        panic!("expected TooManySteps, got {err:?}");
    };
    assert!((x[0] - (-t).exp()).abs() < 1e-9 && t > 0.0);

    // x' = x² from x(0) = 1 blows up at t = 1: the step size collapses there.
    struct BlowUp;
    impl Ode for BlowUp {
        fn dim(&self) -> usize {
            1
        }
        fn derivative(&mut self, _t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), OdeError> {
            dxdt[0] = x[0] * x[0];
            Ok(())
        }
    }
    let mut dp = DormandPrince::new(1);
    dp.h_min = 1e-10;
    let mut x = [1.0];
    let err = dp
        .integrate(&mut BlowUp, 0.0, 2.0, &mut x, &mut continue_always)
        .unwrap_err();
    let IntegrateError::StepSizeUnderflow { t, .. } = err else {
        panic!("expected StepSizeUnderflow, got {err:?}");
    };
    assert!((t - 1.0).abs() < 1e-3, "{t}");
    assert!(x[0].is_finite() && x[0] > 1e4, "{}", x[0]);
}

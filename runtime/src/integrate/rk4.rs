//! Classical fourth-order Runge-Kutta with a fixed step.

use super::{Ode, OdeError};

/// Classical RK4 with preallocated stages.
#[derive(Clone, Debug)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    stage: Vec<f64>,
}

impl Rk4 {
    /// Stages for a system of `dim` components.
    pub fn new(dim: usize) -> Self {
        Rk4 {
            k1: vec![0.0; dim],
            k2: vec![0.0; dim],
            k3: vec![0.0; dim],
            k4: vec![0.0; dim],
            stage: vec![0.0; dim],
        }
    }

    /// Dimension the stages were made for.
    pub fn dim(&self) -> usize {
        self.k1.len()
    }

    /// Advance `x` from `t` to `t + h` by one step. On error `x` is unchanged.
    ///
    /// # Panics
    /// If `x.len()` or `ode.dim()` differs from [`Rk4::dim`] (a caller contract).
    pub fn step<O: Ode + ?Sized>(
        &mut self,
        ode: &mut O,
        t: f64,
        x: &mut [f64],
        h: f64,
    ) -> Result<(), OdeError> {
        let n = self.dim();
        assert!(
            x.len() == n && ode.dim() == n,
            "Rk4 made for dimension {n} used with state of length {} and model of dimension {}",
            x.len(),
            ode.dim()
        );
        let Rk4 {
            k1,
            k2,
            k3,
            k4,
            stage,
        } = self;
        ode.derivative(t, x, k1)?;
        for i in 0..n {
            stage[i] = x[i] + 0.5 * h * k1[i];
        }
        ode.derivative(t + 0.5 * h, stage, k2)?;
        for i in 0..n {
            stage[i] = x[i] + 0.5 * h * k2[i];
        }
        ode.derivative(t + 0.5 * h, stage, k3)?;
        for i in 0..n {
            stage[i] = x[i] + h * k3[i];
        }
        ode.derivative(t + h, stage, k4)?;
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        Ok(())
    }
}

//! Standard test functions for optimisers, each with its known minimum.

use crate::evaluate::{Bounds, Evaluation, Problem};

/// Σ xᵢ², minimum 0 at the origin.
pub fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// Σ 100 (xᵢ₊₁ − xᵢ²)² + (1 − xᵢ)², minimum 0 at (1, …, 1).
pub fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

/// 10 n + Σ xᵢ² − 10 cos 2πxᵢ, minimum 0 at the origin, with 10ⁿ local minima.
pub fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
            .sum::<f64>()
}

/// Σ 10^(6 (i−1)/(n−1)) xᵢ², the separable ellipsoid (condition number 10⁶), minimum 0 at the
/// origin: what a per-parameter scale has to learn.
pub fn ellipsoid(x: &[f64]) -> f64 {
    let n = x.len();
    x.iter()
        .enumerate()
        .map(|(i, v)| {
            let e = if n > 1 {
                6.0 * i as f64 / (n - 1) as f64
            } else {
                0.0
            };
            10f64.powf(e) * v * v
        })
        .sum()
}

/// A test function over a box as a [`Problem`].
pub struct TestProblem {
    pub function: fn(&[f64]) -> f64,
    pub bounds: Bounds,
}

impl Problem for TestProblem {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        Evaluation::value((self.function)(x))
    }
}

/// Rastrigin with a deterministic, deliberately uneven cost, standing in for walking
/// simulations that fall early: a candidate "walks" (integrates a damped oscillator) for a
/// number of steps that grows as its Rastrigin value falls, from `steps / 20` for the worst
/// to `steps` for the best, so candidates of one batch differ in cost by up to 20 times, and
/// a batch gets dearer as the search improves. Terms: Rastrigin and the steps taken. The
/// value depends on the integration only through an exact zero (`0.0 * state`), so it is
/// Rastrigin's and the run is checkable against it.
pub struct VariableCost {
    pub bounds: Bounds,
    /// Steps of the best candidates.
    pub steps: u64,
}

impl VariableCost {
    /// The steps candidate `x` takes.
    pub fn steps_for(&self, x: &[f64]) -> u64 {
        let r = rastrigin(x) / x.len().max(1) as f64; // 0 at the minimum, ~ 10-40 far away
        let fraction = 1.0 / (1.0 + r); // 1 at the minimum
        let min = (self.steps / 20).max(1);
        min + ((self.steps - min) as f64 * fraction) as u64
    }
}

impl Problem for VariableCost {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn term_names(&self) -> Vec<String> {
        vec!["rastrigin".into(), "steps".into()]
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        let r = rastrigin(x);
        let steps = self.steps_for(x);
        // semi-implicit Euler of x'' = -x - 0.1 x', from x = 1
        let (mut p, mut v) = (1.0f64, 0.0f64);
        let h = 1e-3;
        for _ in 0..steps {
            v += h * (-p - 0.1 * v);
            p += h * v;
            p = std::hint::black_box(p);
        }
        let zero = 0.0 * p.abs().min(1.0);
        Evaluation {
            value: r + zero,
            terms: vec![r, steps as f64],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variable_cost_is_rastrigin_with_uneven_steps() {
        let p = VariableCost {
            bounds: Bounds::uniform(4, -5.12, 5.12).unwrap(),
            steps: 2000,
        };
        let best = [0.0; 4];
        let far = [4.5; 4];
        assert_eq!(p.steps_for(&best), 2000);
        assert!(p.steps_for(&far) < 200, "{}", p.steps_for(&far));
        for x in [best, far, [0.3, -1.2, 2.0, 4.0]] {
            let e = p.evaluate(&x);
            assert_eq!(e.value.to_bits(), rastrigin(&x).to_bits());
            assert_eq!(e.terms, vec![rastrigin(&x), p.steps_for(&x) as f64]);
        }
    }

    #[test]
    fn known_minima() {
        assert_eq!(sphere(&[0.0; 5]), 0.0);
        assert_eq!(rosenbrock(&[1.0; 5]), 0.0);
        assert!(rastrigin(&[0.0; 5]).abs() < 1e-12);
        assert_eq!(sphere(&[1.0, 2.0]), 5.0);
        assert_eq!(rosenbrock(&[0.0, 0.0]), 1.0);
        assert!((rastrigin(&[0.5]) - 20.25).abs() < 1e-12);
    }
}

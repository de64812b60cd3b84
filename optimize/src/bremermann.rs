//! Bremermann's (1970) optimiser: H. Bremermann, "A method of unconstrained global
//! optimization", Mathematical Biosciences 9, 1–15. The thesis (section 6.4), Anderson (1999)
//! and Nagano (2001) found their muscle stimulations with it.
//!
//! One iteration from the current point x (value f₀):
//! 1. draw a random direction r (independent normal components, `step` × each parameter's
//!    range);
//! 2. evaluate f at x + λr for λ = −2, −1, 1, 2 (one batch of four);
//! 3. fit the quartic through the five values (λ = 0 is f₀) and find the real roots of its
//!    derivative that are minima (p'' > 0), within |λ| ≤ `max_lambda`;
//! 4. evaluate f there (a second batch of one to three);
//! 5. move to the best point seen in this iteration if it is better than f₀.
//!
//! The thesis stops "when walking performance did not increase for 500 consecutive
//! iterations"; that is `stagnation_iterations`. Candidates are reflected into the bounds.

use serde::{Deserialize, Serialize};

use crate::evaluate::Bounds;
use crate::rng::Stream;
use crate::{rank, Optimizer};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BremermannSettings {
    /// Standard deviation of the direction's components, as a fraction of each range.
    pub step: f64,
    /// Largest |λ| at which a minimum of the fitted quartic is evaluated.
    #[serde(default = "default_max_lambda")]
    pub max_lambda: f64,
    /// Stop after this many iterations without improvement (the thesis: 500).
    #[serde(default = "default_stagnation")]
    pub stagnation_iterations: u64,
}

fn default_max_lambda() -> f64 {
    4.0
}
fn default_stagnation() -> u64 {
    500
}

impl Default for BremermannSettings {
    fn default() -> Self {
        BremermannSettings {
            step: 0.02,
            max_lambda: default_max_lambda(),
            stagnation_iterations: default_stagnation(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum Phase {
    /// f(x₀) is not known yet.
    Start,
    /// Next: the four line points.
    Line,
    /// Next: the minima of the fitted quartic at these λ.
    Minima { lambdas: Vec<f64> },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Bremermann {
    settings: BremermannSettings,
    bounds: Bounds,
    rng: Stream,
    x: Vec<f64>,
    /// `inf` until the start is evaluated, or while no finite value has been seen.
    #[serde(with = "crate::nonfinite::scalar")]
    value: f64,
    phase: Phase,
    direction: Vec<f64>,
    /// Values at λ = −2, −1, 1, 2 of the current iteration (any of them may be non-finite).
    #[serde(with = "crate::nonfinite::vec")]
    line_values: Vec<f64>,
    /// Best point of the current iteration so far.
    iteration_best: Option<(Vec<f64>, f64)>,
    pending: Vec<Vec<f64>>,
    iteration: u64,
    evaluations: u64,
    since_improvement: u64,
    stop: Option<String>,
}

impl Bremermann {
    pub fn new(
        settings: BremermannSettings,
        bounds: Bounds,
        x0: &[f64],
        seed: u64,
    ) -> Result<Self, String> {
        if x0.len() != bounds.dimension() {
            return Err(format!(
                "Bremermann: start point has {} values, the bounds {}",
                x0.len(),
                bounds.dimension()
            ));
        }
        if !(settings.step.is_finite() && settings.step > 0.0) {
            return Err(format!(
                "Bremermann: step must be positive, got {}",
                settings.step
            ));
        }
        for (i, &x) in x0.iter().enumerate() {
            if !(x >= bounds.lower[i] && x <= bounds.upper[i]) {
                return Err(format!(
                    "Bremermann: start value {x} of parameter {i} outside its bounds [{}, {}]",
                    bounds.lower[i], bounds.upper[i]
                ));
            }
        }
        Ok(Bremermann {
            settings,
            bounds,
            rng: Stream::new(seed),
            x: x0.to_vec(),
            value: f64::INFINITY,
            phase: Phase::Start,
            direction: Vec::new(),
            line_values: Vec::new(),
            iteration_best: None,
            pending: Vec::new(),
            iteration: 0,
            evaluations: 0,
            since_improvement: 0,
            stop: None,
        })
    }

    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    fn point(&self, lambda: f64) -> Vec<f64> {
        let mut p: Vec<f64> = self
            .x
            .iter()
            .zip(&self.direction)
            .map(|(x, r)| x + lambda * r)
            .collect();
        self.bounds.reflect(&mut p);
        p
    }

    fn consider(&mut self, x: &[f64], v: f64) {
        if !v.is_finite() {
            return;
        }
        if self.iteration_best.as_ref().is_none_or(|(_, b)| v < *b) {
            self.iteration_best = Some((x.to_vec(), v));
        }
    }

    fn finish_iteration(&mut self) {
        if let Some((x, v)) = self.iteration_best.take() {
            if v < self.value {
                self.x = x;
                self.value = v;
                self.since_improvement = 0;
            } else {
                self.since_improvement += 1;
            }
        } else {
            self.since_improvement += 1;
        }
        self.iteration += 1;
        self.phase = Phase::Line;
        if self.since_improvement >= self.settings.stagnation_iterations {
            self.stop = Some(format!(
                "no improvement for {} iterations",
                self.settings.stagnation_iterations
            ));
        }
    }
}

/// Coefficients c₀..c₄ of the quartic through (λ, f) for λ = −2, −1, 0, 1, 2.
pub fn quartic_through(fm2: f64, fm1: f64, f0: f64, f1: f64, f2: f64) -> [f64; 5] {
    let e1 = 0.5 * (f1 + fm1) - f0;
    let e2 = 0.5 * (f2 + fm2) - f0;
    let c4 = (e2 - 4.0 * e1) / 12.0;
    let c2 = e1 - c4;
    let o1 = 0.5 * (f1 - fm1);
    let o2 = 0.5 * (f2 - fm2);
    let c3 = (o2 - 2.0 * o1) / 6.0;
    let c1 = o1 - c3;
    [f0, c1, c2, c3, c4]
}

/// The real λ where the quartic `c` has a local minimum (p' = 0, p'' > 0), sorted.
pub fn quartic_minima(c: &[f64; 5]) -> Vec<f64> {
    // p'(λ) = 4c₄λ³ + 3c₃λ² + 2c₂λ + c₁
    let (a, b, cc, d) = (4.0 * c[4], 3.0 * c[3], 2.0 * c[2], c[1]);
    let scale = a.abs().max(b.abs()).max(cc.abs()).max(d.abs());
    if scale == 0.0 || !scale.is_finite() {
        return Vec::new();
    }
    let mut roots = Vec::new();
    if a.abs() > 1e-12 * scale {
        roots = cubic_roots(b / a, cc / a, d / a);
    } else if b.abs() > 1e-12 * scale {
        let disc = cc * cc - 4.0 * b * d;
        if disc >= 0.0 {
            let s = disc.sqrt();
            roots.push((-cc + s) / (2.0 * b));
            roots.push((-cc - s) / (2.0 * b));
        }
    } else if cc.abs() > 1e-12 * scale {
        roots.push(-d / cc);
    }
    let second = |l: f64| 12.0 * c[4] * l * l + 6.0 * c[3] * l + 2.0 * c[2];
    let mut minima: Vec<f64> = roots
        .into_iter()
        .filter(|l| l.is_finite() && second(*l) > 0.0)
        .collect();
    minima.sort_by(f64::total_cmp);
    minima.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    minima
}

/// Real roots of λ³ + pλ² + qλ + r (Cardano / trigonometric form, one Newton polish each).
fn cubic_roots(p: f64, q: f64, r: f64) -> Vec<f64> {
    let a = q - p * p / 3.0;
    let b = 2.0 * p * p * p / 27.0 - p * q / 3.0 + r;
    let shift = -p / 3.0;
    let disc = b * b / 4.0 + a * a * a / 27.0;
    let mut roots = if disc > 0.0 {
        let s = disc.sqrt();
        vec![(-b / 2.0 + s).cbrt() + (-b / 2.0 - s).cbrt() + shift]
    } else if a == 0.0 {
        vec![shift]
    } else {
        let m = 2.0 * (-a / 3.0).sqrt();
        let theta = ((3.0 * b) / (a * m)).clamp(-1.0, 1.0).acos() / 3.0;
        (0..3)
            .map(|k| m * (theta - 2.0 * std::f64::consts::PI * k as f64 / 3.0).cos() + shift)
            .collect()
    };
    for x in &mut roots {
        let f = ((*x + p) * *x + q) * *x + r;
        let df = (3.0 * *x + 2.0 * p) * *x + q;
        if df != 0.0 {
            *x -= f / df;
        }
    }
    roots
}

impl Optimizer for Bremermann {
    fn name(&self) -> &'static str {
        "bremermann"
    }

    fn ask(&mut self) -> Vec<Vec<f64>> {
        if !self.pending.is_empty() {
            return self.pending.clone();
        }
        let batch = match &self.phase {
            Phase::Start => vec![self.x.clone()],
            Phase::Line => {
                let n = self.x.len();
                self.direction = (0..n)
                    .map(|i| {
                        self.settings.step
                            * (self.bounds.upper[i] - self.bounds.lower[i])
                            * self.rng.normal()
                    })
                    .collect();
                [-2.0, -1.0, 1.0, 2.0]
                    .iter()
                    .map(|&l| self.point(l))
                    .collect()
            }
            Phase::Minima { lambdas } => lambdas.iter().map(|&l| self.point(l)).collect(),
        };
        self.pending = batch.clone();
        batch
    }

    fn tell(&mut self, values: &[f64]) {
        assert_eq!(
            values.len(),
            self.pending.len(),
            "Bremermann: tell() needs one value per candidate of the last ask()"
        );
        self.evaluations += values.len() as u64;
        let pending = std::mem::take(&mut self.pending);
        match std::mem::replace(&mut self.phase, Phase::Line) {
            Phase::Start => {
                self.value = if values[0].is_finite() {
                    values[0]
                } else {
                    f64::INFINITY
                };
            }
            Phase::Line => {
                for (x, &v) in pending.iter().zip(values) {
                    self.consider(x, v);
                }
                self.line_values = values.to_vec();
                let all_finite = self.value.is_finite() && values.iter().all(|v| v.is_finite());
                let lambdas: Vec<f64> = if all_finite {
                    let c = quartic_through(values[0], values[1], self.value, values[2], values[3]);
                    quartic_minima(&c)
                        .into_iter()
                        .filter(|l| l.abs() <= self.settings.max_lambda)
                        .filter(|l| ![-2.0, -1.0, 0.0, 1.0, 2.0].contains(l))
                        .collect()
                } else {
                    Vec::new()
                };
                if lambdas.is_empty() {
                    self.finish_iteration();
                } else {
                    self.phase = Phase::Minima { lambdas };
                }
            }
            Phase::Minima { .. } => {
                let order = rank(values);
                let k = order[0];
                self.consider(&pending[k], values[k]);
                self.finish_iteration();
            }
        }
    }

    fn best(&self) -> Option<(&[f64], f64)> {
        if self.value.is_finite() {
            Some((self.x.as_slice(), self.value))
        } else {
            None
        }
    }

    fn stop_reason(&self) -> Option<String> {
        self.stop.clone()
    }

    fn iteration(&self) -> u64 {
        self.iteration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quartic_fit_reproduces_a_quartic() {
        let p = |l: f64| 3.0 - 0.5 * l + 0.25 * l * l - 0.1 * l.powi(3) + 0.05 * l.powi(4);
        let c = quartic_through(p(-2.0), p(-1.0), p(0.0), p(1.0), p(2.0));
        for (got, want) in c.iter().zip([3.0, -0.5, 0.25, -0.1, 0.05]) {
            assert!((got - want).abs() < 1e-14, "{got} vs {want}");
        }
    }

    #[test]
    fn minima_of_a_double_well_and_a_parabola() {
        // (λ² − 1)² = λ⁴ − 2λ² + 1: minima at ±1, maximum at 0.
        let m = quartic_minima(&[1.0, 0.0, -2.0, 0.0, 1.0]);
        assert_eq!(m.len(), 2);
        assert!(
            (m[0] + 1.0).abs() < 1e-12 && (m[1] - 1.0).abs() < 1e-12,
            "{m:?}"
        );
        // (λ − 0.3)²: minimum at 0.3 (degenerate quartic).
        let m = quartic_minima(&[0.09, -0.6, 1.0, 0.0, 0.0]);
        assert_eq!(m.len(), 1);
        assert!((m[0] - 0.3).abs() < 1e-12);
        // a downward parabola has no minimum.
        assert!(quartic_minima(&[0.0, 0.0, -1.0, 0.0, 0.0]).is_empty());
    }

    #[test]
    fn cubic_with_one_real_root() {
        // λ³ + λ + 10 = 0 has the single real root −2.
        let r = cubic_roots(0.0, 1.0, 10.0);
        assert_eq!(r.len(), 1);
        assert!((r[0] + 2.0).abs() < 1e-12);
    }
}

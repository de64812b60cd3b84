//! CMA-ES, the covariance matrix adaptation evolution strategy, as in N. Hansen, "The CMA
//! Evolution Strategy: A Tutorial" (arXiv:1604.00772, 2016), with its default parameters
//! (table 1 of the tutorial, positive recombination weights) and bounds by reflection.
//!
//! The search runs in normalised coordinates `u = (x − lower) / (upper − lower)`, so that one
//! step size means the same fraction of every parameter's range; candidates handed out are
//! reflected into the box (the identity inside it), and the update uses the unreflected
//! samples, as pycma's `BoundTransform` does.
//!
//! **Diagonal (separable) CMA-ES** (`diagonal = true`; R. Ros and N. Hansen, "A simple
//! modification in CMA-ES achieving linear time and space complexity", PPSN X, 2008): the
//! covariance is kept diagonal and its learning rates `c_1`, `c_μ` are multiplied by
//! `(n + 2)/3`. Full CMA-ES learns its covariance on a time scale of about `1/c_μ`
//! generations, which for n = 135 and λ = 18 is 2600 generations (47 000 evaluations): longer
//! than a walking optimisation runs, so there it adapts little but the step size. The
//! diagonal form learns one scale per parameter about 45 times faster, at the price of no
//! correlations.

use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

use crate::evaluate::{reflect_into, Bounds};
use crate::rng::Stream;
use crate::{rank, Optimizer};

/// CMA-ES settings. `population = 0` takes the default λ = 4 + ⌊3 ln n⌋.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CmaesSettings {
    /// Initial step size as a fraction of each parameter's range.
    pub sigma0: f64,
    /// λ, candidates per generation (0: the default 4 + ⌊3 ln n⌋).
    #[serde(default)]
    pub population: usize,
    /// Stop when σ·√(max diag C) (normalised units) falls below this.
    #[serde(default = "default_tol_x")]
    pub tol_x: f64,
    /// Stop when the best value has not improved by more than `tol_fun` for
    /// `stagnation_generations` generations.
    #[serde(default = "default_tol_fun")]
    pub tol_fun: f64,
    #[serde(default = "default_stagnation")]
    pub stagnation_generations: u64,
    /// Separable CMA-ES: a diagonal covariance with the learning rates scaled by
    /// `(n + 2)/3` (module docs).
    #[serde(default)]
    pub diagonal: bool,
    /// Lower bound on every coordinate's standard deviation `σ·√C_ii` (normalised units, a
    /// fraction of each range; pycma's `minstd`). 0, the default, is none. Diagonal CMA-ES
    /// raises the variances `C_ii` below it; full CMA-ES raises σ so that `σ·min D`, the
    /// smallest standard deviation in any direction, is at least `min_std`. It keeps a run
    /// from collapsing its step size, and also from closing in on a minimum sharper than the
    /// floor: set it well below the σ at which a run still improves (docs/optimize.md).
    #[serde(default)]
    pub min_std: f64,
    /// Evaluate the start point first, as a batch of one that does not move the
    /// distribution, so that the run's best is never worse than its start (a restart from an
    /// earlier run's best then reports honest progress from its first generation). Off by
    /// default, which keeps the runs made before it reproducible.
    #[serde(default)]
    pub score_start: bool,
}

fn default_tol_x() -> f64 {
    1e-11
}
fn default_tol_fun() -> f64 {
    1e-12
}
fn default_stagnation() -> u64 {
    500
}

impl Default for CmaesSettings {
    fn default() -> Self {
        CmaesSettings {
            sigma0: 0.3,
            population: 0,
            tol_x: default_tol_x(),
            tol_fun: default_tol_fun(),
            stagnation_generations: default_stagnation(),
            diagonal: false,
            min_std: 0.0,
            score_start: false,
        }
    }
}

/// The strategy parameters derived from n and λ (tutorial, table 1).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Strategy {
    lambda: usize,
    mu: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    /// E‖N(0, I)‖.
    chi_n: f64,
}

impl Strategy {
    fn new(n: usize, lambda: usize, diagonal: bool) -> Self {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let mut c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let mut c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        if diagonal {
            let scale = (nf + 2.0) / 3.0;
            c_1 = (c_1 * scale).min(1.0);
            c_mu = (c_mu * scale).min(1.0 - c_1);
        }
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Strategy {
            lambda,
            mu,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
        }
    }
}

/// A CMA-ES run's complete state (serialisable: a checkpoint restores it exactly).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cmaes {
    settings: CmaesSettings,
    bounds: Bounds,
    strategy: Strategy,
    n: usize,
    /// Mean, normalised coordinates.
    mean: Vec<f64>,
    sigma: f64,
    /// Covariance C, row-major n × n.
    cov: Vec<f64>,
    /// Eigenvectors B (columns, row-major storage) and square roots of eigenvalues D of C.
    eig_vectors: Vec<f64>,
    eig_sqrt: Vec<f64>,
    p_sigma: Vec<f64>,
    p_c: Vec<f64>,
    generation: u64,
    evaluations: u64,
    rng: Stream,
    /// The batch handed out by `ask` and not yet told: normalised, unreflected samples and
    /// their y = (x − m)/σ.
    pending_x: Vec<Vec<f64>>,
    pending_y: Vec<Vec<f64>>,
    best_x: Vec<f64>,
    best_value: Option<f64>,
    /// Generation at which the best value last improved by more than `tol_fun`.
    improved_at: u64,
    stop: Option<String>,
    /// The start point is the next batch (`CmaesSettings::score_start`, until it is told).
    #[serde(default)]
    start_pending: bool,
}

impl Cmaes {
    /// A run starting at `x0` (inside the bounds), seeded with `seed`.
    pub fn new(
        settings: CmaesSettings,
        bounds: Bounds,
        x0: &[f64],
        seed: u64,
    ) -> Result<Self, String> {
        let n = bounds.dimension();
        if n == 0 {
            return Err("CMA-ES: no parameters".into());
        }
        if x0.len() != n {
            return Err(format!(
                "CMA-ES: start point has {} values, the bounds {}",
                x0.len(),
                n
            ));
        }
        if !(settings.sigma0.is_finite() && settings.sigma0 > 0.0) {
            return Err(format!(
                "CMA-ES: sigma0 must be positive, got {}",
                settings.sigma0
            ));
        }
        if !(settings.min_std.is_finite() && settings.min_std >= 0.0) {
            return Err(format!(
                "CMA-ES: min_std must be 0 or positive, got {}",
                settings.min_std
            ));
        }
        let lambda = if settings.population == 0 {
            4 + (3.0 * (n as f64).ln()).floor() as usize
        } else {
            settings.population
        };
        if lambda < 2 {
            return Err(format!(
                "CMA-ES: population must be at least 2, got {lambda}"
            ));
        }
        let mut mean = Vec::with_capacity(n);
        for (i, &x) in x0.iter().enumerate() {
            let (lo, hi) = (bounds.lower[i], bounds.upper[i]);
            if !(x >= lo && x <= hi) {
                return Err(format!(
                    "CMA-ES: start value {x} of parameter {i} outside its bounds [{lo}, {hi}]"
                ));
            }
            mean.push((x - lo) / (hi - lo));
        }
        let mut identity = vec![0.0; n * n];
        for i in 0..n {
            identity[i * n + i] = 1.0;
        }
        let score_start = settings.score_start;
        Ok(Cmaes {
            strategy: Strategy::new(n, lambda, settings.diagonal),
            n,
            sigma: settings.sigma0,
            settings,
            bounds,
            mean,
            cov: identity.clone(),
            eig_vectors: identity,
            eig_sqrt: vec![1.0; n],
            p_sigma: vec![0.0; n],
            p_c: vec![0.0; n],
            generation: 0,
            evaluations: 0,
            rng: Stream::new(seed),
            pending_x: Vec::new(),
            pending_y: Vec::new(),
            best_x: x0.to_vec(),
            best_value: None,
            start_pending: score_start,
            improved_at: 0,
            stop: None,
        })
    }

    /// λ, candidates per generation.
    pub fn population(&self) -> usize {
        self.strategy.lambda
    }

    /// The current step size (normalised units).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Each coordinate's current standard deviation `σ·√C_ii` (normalised units).
    pub fn coordinate_std(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| self.sigma * self.cov[i * self.n + i].sqrt())
            .collect()
    }

    /// The current mean in parameter units (reflected into the box).
    pub fn mean(&self) -> Vec<f64> {
        self.to_parameters(&self.mean)
    }

    /// Evaluations told so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    fn to_parameters(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .enumerate()
            .map(|(i, &v)| {
                let (lo, hi) = (self.bounds.lower[i], self.bounds.upper[i]);
                lo + reflect_into(v, 0.0, 1.0) * (hi - lo)
            })
            .collect()
    }

    fn sample(&mut self) {
        let n = self.n;
        self.pending_x.clear();
        self.pending_y.clear();
        for _ in 0..self.strategy.lambda {
            let z: Vec<f64> = (0..n).map(|_| self.rng.normal()).collect();
            // y = B D z
            let mut y = vec![0.0; n];
            for (r, yr) in y.iter_mut().enumerate() {
                let row = &self.eig_vectors[r * n..(r + 1) * n];
                *yr = row
                    .iter()
                    .zip(&self.eig_sqrt)
                    .zip(&z)
                    .map(|((b, d), z)| b * d * z)
                    .sum();
            }
            let x: Vec<f64> = self
                .mean
                .iter()
                .zip(&y)
                .map(|(m, y)| m + self.sigma * y)
                .collect();
            self.pending_x.push(x);
            self.pending_y.push(y);
        }
    }

    /// C^{-1/2} v = B D⁻¹ Bᵀ v.
    fn inv_sqrt_times(&self, v: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut bt_v = vec![0.0; n];
        for (c, out) in bt_v.iter_mut().enumerate() {
            let mut s = 0.0;
            for (r, vr) in v.iter().enumerate() {
                s += self.eig_vectors[r * n + c] * vr;
            }
            *out = s / self.eig_sqrt[c];
        }
        let mut res = vec![0.0; n];
        for (r, out) in res.iter_mut().enumerate() {
            let row = &self.eig_vectors[r * n..(r + 1) * n];
            *out = row.iter().zip(&bt_v).map(|(b, x)| b * x).sum();
        }
        res
    }

    fn decompose(&mut self) {
        let n = self.n;
        // The eigenvalues of C, and its eigenvectors unless C is kept diagonal (then B = I
        // and the eigenvalues are the diagonal).
        let (values, vectors): (Vec<f64>, Option<DMatrix<f64>>) = if self.settings.diagonal {
            ((0..n).map(|i| self.cov[i * n + i]).collect(), None)
        } else {
            // Enforce symmetry against rounding before the decomposition.
            let mut c = DMatrix::from_row_slice(n, n, &self.cov);
            c = (&c + c.transpose()) * 0.5;
            let eig = SymmetricEigen::new(c);
            (
                eig.eigenvalues.iter().copied().collect(),
                Some(eig.eigenvectors),
            )
        };
        let max = values.iter().cloned().fold(f64::MIN, f64::max);
        let min = values.iter().cloned().fold(f64::MAX, f64::min);
        if min.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !max.is_finite() {
            self.stop = Some(format!(
                "covariance matrix lost positive definiteness (eigenvalues {min:e} to {max:e})"
            ));
            return;
        }
        if max / min > 1e14 {
            self.stop = Some(format!(
                "condition number of C above 1e14 ({:e})",
                max / min
            ));
        }
        if let Some(vectors) = vectors {
            for r in 0..n {
                for col in 0..n {
                    self.eig_vectors[r * n + col] = vectors[(r, col)];
                }
            }
        }
        for (d, v) in self.eig_sqrt.iter_mut().zip(&values) {
            *d = v.sqrt();
        }
    }
}

impl Optimizer for Cmaes {
    fn name(&self) -> &'static str {
        "cmaes"
    }

    fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.start_pending {
            return vec![self.best_x.clone()];
        }
        if self.pending_x.is_empty() {
            self.sample();
        }
        self.pending_x
            .iter()
            .map(|u| self.to_parameters(u))
            .collect()
    }

    fn tell(&mut self, values: &[f64]) {
        if self.start_pending {
            assert_eq!(
                values.len(),
                1,
                "CMA-ES: tell() after the start point needs its one value"
            );
            self.evaluations += 1;
            self.start_pending = false;
            if values[0].is_finite() {
                self.best_value = Some(values[0]);
            }
            return;
        }
        assert_eq!(
            values.len(),
            self.pending_x.len(),
            "CMA-ES: tell() needs one value per candidate of the last ask()"
        );
        let n = self.n;
        let s = self.strategy.clone();
        let order = rank(values);
        self.evaluations += values.len() as u64;

        let best = order[0];
        if values[best].is_finite() {
            let better = match self.best_value {
                None => true,
                Some(b) => values[best] < b,
            };
            if better {
                if self
                    .best_value
                    .is_none_or(|b| b - values[best] > self.settings.tol_fun)
                {
                    self.improved_at = self.generation + 1;
                }
                self.best_value = Some(values[best]);
                self.best_x = self.to_parameters(&self.pending_x[best]);
            }
        }

        // Recombination: y_w = Σ w_i y_{i:λ}.
        let mut y_w = vec![0.0; n];
        for (k, &w) in s.weights.iter().enumerate() {
            for (a, b) in y_w.iter_mut().zip(&self.pending_y[order[k]]) {
                *a += w * b;
            }
        }
        for (m, y) in self.mean.iter_mut().zip(&y_w) {
            *m += self.sigma * y;
        }

        // Step-size path.
        let c_inv_y = self.inv_sqrt_times(&y_w);
        let cs = (s.c_sigma * (2.0 - s.c_sigma) * s.mu_eff).sqrt();
        for (p, v) in self.p_sigma.iter_mut().zip(&c_inv_y) {
            *p = (1.0 - s.c_sigma) * *p + cs * v;
        }
        let ps_norm = self.p_sigma.iter().map(|v| v * v).sum::<f64>().sqrt();
        let g = (self.generation + 1) as f64;
        let h_sigma = ps_norm / (1.0 - (1.0 - s.c_sigma).powf(2.0 * g)).sqrt()
            < (1.4 + 2.0 / (n as f64 + 1.0)) * s.chi_n;
        let h = if h_sigma { 1.0 } else { 0.0 };

        // Covariance path and rank-one + rank-μ update.
        let cc = (s.c_c * (2.0 - s.c_c) * s.mu_eff).sqrt();
        for (p, y) in self.p_c.iter_mut().zip(&y_w) {
            *p = (1.0 - s.c_c) * *p + h * cc * y;
        }
        let delta = (1.0 - h) * s.c_c * (2.0 - s.c_c);
        let sum_w: f64 = s.weights.iter().sum();
        let keep = 1.0 - s.c_1 - s.c_mu * sum_w + delta * s.c_1;
        for r in 0..n {
            // The diagonal form keeps C diagonal: only c = r.
            let first = if self.settings.diagonal { r } else { 0 };
            for c in first..=r {
                let mut rank_mu = 0.0;
                for (k, &w) in s.weights.iter().enumerate() {
                    let y = &self.pending_y[order[k]];
                    rank_mu += w * y[r] * y[c];
                }
                let v = keep * self.cov[r * n + c]
                    + s.c_1 * self.p_c[r] * self.p_c[c]
                    + s.c_mu * rank_mu;
                self.cov[r * n + c] = v;
                self.cov[c * n + r] = v;
            }
        }

        self.sigma *= ((s.c_sigma / s.d_sigma) * (ps_norm / s.chi_n - 1.0)).exp();
        self.generation += 1;
        self.pending_x.clear();
        self.pending_y.clear();
        let min_std = self.settings.min_std;
        if min_std > 0.0 && self.settings.diagonal && self.sigma.is_finite() {
            let floor = (min_std / self.sigma).powi(2);
            for i in 0..n {
                let c = &mut self.cov[i * n + i];
                *c = c.max(floor);
            }
        }
        self.decompose();
        if min_std > 0.0 && !self.settings.diagonal && self.stop.is_none() {
            let smallest = self.eig_sqrt.iter().cloned().fold(f64::MAX, f64::min);
            if self.sigma * smallest < min_std {
                self.sigma = min_std / smallest;
            }
        }

        if self.stop.is_none() {
            let max_sd = self.sigma
                * (0..n)
                    .map(|i| self.cov[i * n + i])
                    .fold(0.0f64, f64::max)
                    .sqrt();
            if max_sd < self.settings.tol_x {
                self.stop = Some(format!(
                    "step size below tol_x ({:e} < {:e})",
                    max_sd, self.settings.tol_x
                ));
            } else if self.generation - self.improved_at >= self.settings.stagnation_generations {
                self.stop = Some(format!(
                    "no improvement above {:e} for {} generations",
                    self.settings.tol_fun, self.settings.stagnation_generations
                ));
            } else if !self.sigma.is_finite() {
                self.stop = Some("step size is not finite".into());
            }
        }
    }

    fn best(&self) -> Option<(&[f64], f64)> {
        self.best_value.map(|v| (self.best_x.as_slice(), v))
    }

    fn stop_reason(&self) -> Option<String> {
        self.stop.clone()
    }

    fn iteration(&self) -> u64 {
        self.generation
    }
}

//! Compass search with combined moves: a coordinate-wise pattern search (Kolda, Lewis and
//! Torczon, "Optimization by direct search: new perspectives on some classical and modern
//! methods", SIAM Review 45(3), 2003, section 3.1), with one step size per coordinate and a
//! second batch that tries the improving coordinate moves together.
//!
//! Why a coordinate search beside CMA-ES: near a walking optimum the objective reacts to
//! moving *all* parameters a little far more than to moving one. Perturbing all 135 numbers
//! of the bundled stimulation by 0.1 % of their ranges costs 0.2–0.7 in the objective and
//! makes some candidates fall (`nmsim probe-sigma`, docs/optimize.md), so a distribution
//! over all coordinates at once finds few improvements there. Moving one number by one or a
//! few resolution steps at a time probes the landscape where it is still smooth enough to
//! descend, and every candidate of a poll is independent, so a poll is one batch.
//!
//! One iteration from the current point `x` (value `f₀`), with per-coordinate steps `δᵢ`
//! (fractions of each parameter's range, `rᵢ`):
//! 1. **Poll** (one batch): `x ± δᵢ rᵢ eᵢ` for every coordinate, clamped into the bounds; a
//!    move the bound leaves at `x` is not evaluated.
//! 2. The coordinates whose better move beats `f₀` are the improving set `I`, ordered by
//!    their gain. If it is empty, every step shrinks (`δᵢ ← max(δᵢ/2, min_step)`); when all
//!    steps were already at `min_step`, the search stops: `x` is a local minimum of the
//!    compass at its finest step.
//! 3. **Combine** (a second batch, when `|I| ≥ 2`): `x` plus the best `m` improving moves
//!    together, for `m = |I|, ⌈|I|/2⌉, ⌈|I|/4⌉, …, 2`. Where the moves add up (a separable
//!    landscape) the search moves many coordinates per iteration; where they do not, the
//!    smaller combinations and the best single move remain.
//! 4. Move to the best point of the iteration (the best single move or a combination). The
//!    coordinates moved double their step (up to `max_step`), the improving ones not moved
//!    keep theirs, the others halve theirs (down to `min_step`).
//!
//! The start point is evaluated first (a batch of one), so the search never reports a point
//! worse than its start. The search is deterministic: it draws no random numbers, and the
//! seed of a run does not change it.

use serde::{Deserialize, Serialize};

use crate::evaluate::Bounds;
use crate::Optimizer;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompassSettings {
    /// First step of every coordinate, as a fraction of its range.
    pub step: f64,
    /// Smallest step (fraction of each range). For parameters rounded to a resolution, at
    /// least the resolution over the range, or moves round back to the point.
    pub min_step: f64,
    /// Largest step (fraction of each range) a coordinate's step grows to.
    pub max_step: f64,
    /// Stop after this many iterations in a row without an improvement above
    /// [`STAGNATION_TOLERANCE`]. A failed poll halves every step, so failures in a row end at
    /// the smallest-step stop within about `log2(max_step / min_step) + 1` polls: this guard
    /// ends the other kind of run, one still moving but by ever smaller gains.
    pub stagnation_iterations: u64,
}

/// The smallest gain of the objective that resets the stagnation count (the same rule as
/// CMA-ES's `tol_fun`): smaller gains still move the search, but count as no improvement.
pub const STAGNATION_TOLERANCE: f64 = 1e-12;

impl Default for CompassSettings {
    fn default() -> Self {
        CompassSettings {
            step: 0.004,
            min_step: 0.001,
            max_step: 0.05,
            stagnation_iterations: 50,
        }
    }
}

/// What the next batch is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum Phase {
    /// `f(x₀)` is not known yet.
    Start,
    /// Next: the coordinate moves.
    Poll,
    /// Next: combinations of the improving moves, best first: `(coordinate, new value)`.
    Combine {
        moves: Vec<(usize, f64)>,
        best_single: (Vec<f64>, f64),
    },
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Compass {
    settings: CompassSettings,
    bounds: Bounds,
    x: Vec<f64>,
    /// `inf` until the start is evaluated, or while no finite value has been seen.
    #[serde(with = "crate::nonfinite::scalar")]
    value: f64,
    /// Per coordinate, the step as a fraction of its range.
    steps: Vec<f64>,
    phase: Phase,
    /// The poll's candidates: `(coordinate, its new value)`, in batch order.
    poll: Vec<(usize, f64)>,
    /// The combination sizes of the pending combine batch, in batch order.
    combine_sizes: Vec<usize>,
    pending: Vec<Vec<f64>>,
    iteration: u64,
    evaluations: u64,
    since_improvement: u64,
    /// Coordinates moved by the last iteration (for reports).
    last_moved: usize,
    stop: Option<String>,
}

impl Compass {
    pub fn new(settings: CompassSettings, bounds: Bounds, x0: &[f64]) -> Result<Self, String> {
        let n = bounds.dimension();
        if x0.len() != n {
            return Err(format!(
                "compass search: start point has {} values, the bounds {n}",
                x0.len()
            ));
        }
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("compass search: {name} must be positive, got {v}"))
            }
        };
        positive("step", settings.step)?;
        positive("min_step", settings.min_step)?;
        positive("max_step", settings.max_step)?;
        if !(settings.min_step <= settings.step && settings.step <= settings.max_step) {
            return Err(format!(
                "compass search: expected min_step ≤ step ≤ max_step, got {} ≤ {} ≤ {}",
                settings.min_step, settings.step, settings.max_step
            ));
        }
        if settings.stagnation_iterations == 0 {
            return Err("compass search: stagnation_iterations must be at least 1".into());
        }
        for (i, &x) in x0.iter().enumerate() {
            if !(x >= bounds.lower[i] && x <= bounds.upper[i]) {
                return Err(format!(
                    "compass search: start value {x} of parameter {i} outside its bounds [{}, {}]",
                    bounds.lower[i], bounds.upper[i]
                ));
            }
        }
        Ok(Compass {
            steps: vec![settings.step; n],
            settings,
            bounds,
            x: x0.to_vec(),
            value: f64::INFINITY,
            phase: Phase::Start,
            poll: Vec::new(),
            combine_sizes: Vec::new(),
            pending: Vec::new(),
            iteration: 0,
            evaluations: 0,
            since_improvement: 0,
            last_moved: 0,
            stop: None,
        })
    }

    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// The current step of every coordinate (fractions of the ranges).
    pub fn steps(&self) -> &[f64] {
        &self.steps
    }

    /// How many coordinates the last completed iteration moved (0 when it found nothing).
    pub fn last_moved(&self) -> usize {
        self.last_moved
    }

    fn range(&self, i: usize) -> f64 {
        self.bounds.upper[i] - self.bounds.lower[i]
    }

    /// The poll's candidates: both moves of every coordinate, those the bounds leave at `x`
    /// left out.
    fn poll_moves(&self) -> Vec<(usize, f64)> {
        let mut moves = Vec::with_capacity(2 * self.x.len());
        for (i, &xi) in self.x.iter().enumerate() {
            let d = self.steps[i] * self.range(i);
            for s in [1.0, -1.0] {
                let v = (xi + s * d).clamp(self.bounds.lower[i], self.bounds.upper[i]);
                if v != xi {
                    moves.push((i, v));
                }
            }
        }
        moves
    }

    fn with_moves(&self, moves: &[(usize, f64)]) -> Vec<f64> {
        let mut p = self.x.clone();
        for &(i, v) in moves {
            p[i] = v;
        }
        p
    }

    /// End an iteration at `next` (or at `x` when `None`), updating the steps: the moved
    /// coordinates grow, the improving ones not moved keep theirs, the others shrink.
    fn finish(&mut self, next: Option<(Vec<f64>, f64)>, improving: &[usize], moved: &[usize]) {
        let all_at_min = self.steps.iter().all(|&s| s <= self.settings.min_step);
        for (i, s) in self.steps.iter_mut().enumerate() {
            if moved.contains(&i) {
                *s = (*s * 2.0).min(self.settings.max_step);
            } else if !improving.contains(&i) {
                *s = (*s * 0.5).max(self.settings.min_step);
            }
        }
        self.last_moved = moved.len();
        match next {
            Some((x, v)) if v < self.value => {
                if self.value - v > STAGNATION_TOLERANCE {
                    self.since_improvement = 0;
                } else {
                    self.since_improvement += 1;
                }
                self.x = x;
                self.value = v;
            }
            _ => {
                self.since_improvement += 1;
                if all_at_min {
                    self.stop = Some(format!(
                        "no coordinate move improves at the smallest step ({} of each range)",
                        self.settings.min_step
                    ));
                }
            }
        }
        self.iteration += 1;
        self.phase = Phase::Poll;
        if self.stop.is_none() && self.since_improvement >= self.settings.stagnation_iterations {
            self.stop = Some(format!(
                "no improvement above {STAGNATION_TOLERANCE:e} for {} iterations",
                self.settings.stagnation_iterations
            ));
        }
    }
}

/// Combination sizes `k, ⌈k/2⌉, ⌈k/4⌉, …` down to 2 (none for `k < 2`).
fn combination_sizes(k: usize) -> Vec<usize> {
    let mut sizes = Vec::new();
    let mut m = k;
    while m >= 2 {
        if sizes.last() != Some(&m) {
            sizes.push(m);
        }
        m = m.div_ceil(2);
        if m == 2 {
            if sizes.last() != Some(&2) {
                sizes.push(2);
            }
            break;
        }
    }
    sizes
}

impl Optimizer for Compass {
    fn name(&self) -> &'static str {
        "compass"
    }

    fn ask(&mut self) -> Vec<Vec<f64>> {
        if !self.pending.is_empty() {
            return self.pending.clone();
        }
        let batch = match &self.phase {
            Phase::Start => vec![self.x.clone()],
            Phase::Poll => {
                self.poll = self.poll_moves();
                self.poll
                    .iter()
                    .map(|m| self.with_moves(std::slice::from_ref(m)))
                    .collect()
            }
            Phase::Combine { moves, .. } => {
                self.combine_sizes = combination_sizes(moves.len());
                self.combine_sizes
                    .iter()
                    .map(|&m| self.with_moves(&moves[..m]))
                    .collect()
            }
        };
        self.pending = batch.clone();
        batch
    }

    fn tell(&mut self, values: &[f64]) {
        assert_eq!(
            values.len(),
            self.pending.len(),
            "compass search: tell() needs one value per candidate of the last ask()"
        );
        self.evaluations += values.len() as u64;
        let pending = std::mem::take(&mut self.pending);
        let finite = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
        match std::mem::replace(&mut self.phase, Phase::Poll) {
            Phase::Start => {
                self.value = finite(values[0]);
            }
            Phase::Poll => {
                if pending.is_empty() {
                    // Every move is blocked by the bounds (all steps zero-width): nothing to do.
                    self.stop = Some("every coordinate move is blocked by the bounds".into());
                    return;
                }
                // Per coordinate, its better move, if it beats f₀.
                let mut best: Vec<Option<(f64, f64)>> = vec![None; self.x.len()];
                for (&(i, v), &f) in self.poll.iter().zip(values) {
                    let f = finite(f);
                    if f < self.value && best[i].is_none_or(|(bf, _)| f < bf) {
                        best[i] = Some((f, v));
                    }
                }
                let mut improving: Vec<(usize, f64, f64)> = best
                    .iter()
                    .enumerate()
                    .filter_map(|(i, b)| b.map(|(f, v)| (i, f, v)))
                    .collect();
                // Best first; ties by coordinate (deterministic).
                improving.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                let improving_idx: Vec<usize> = improving.iter().map(|m| m.0).collect();
                match improving.len() {
                    0 => self.finish(None, &[], &[]),
                    1 => {
                        let (i, f, v) = improving[0];
                        let x = self.with_moves(&[(i, v)]);
                        self.finish(Some((x, f)), &improving_idx, &[i]);
                    }
                    _ => {
                        let (i, f, v) = improving[0];
                        let best_single = (self.with_moves(&[(i, v)]), f);
                        self.phase = Phase::Combine {
                            moves: improving.iter().map(|&(i, _, v)| (i, v)).collect(),
                            best_single,
                        };
                    }
                }
            }
            Phase::Combine { moves, best_single } => {
                let improving: Vec<usize> = moves.iter().map(|m| m.0).collect();
                // The best combination, ties to the larger one (first in the batch).
                let mut choice: Option<(usize, f64)> = None;
                for (k, &f) in values.iter().enumerate() {
                    let f = finite(f);
                    if choice.is_none_or(|(_, bf)| f < bf) {
                        choice = Some((k, f));
                    }
                }
                match choice {
                    Some((k, f)) if f < best_single.1 => {
                        let m = self.combine_sizes[k];
                        let moved: Vec<usize> = moves[..m].iter().map(|m| m.0).collect();
                        self.finish(Some((pending[k].clone(), f)), &improving, &moved);
                    }
                    _ => {
                        let moved = [moves[0].0];
                        self.finish(Some(best_single), &improving, &moved);
                    }
                }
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

    fn step(o: &mut Compass, f: impl Fn(&[f64]) -> f64) -> usize {
        let batch = o.ask();
        let values: Vec<f64> = batch.iter().map(|x| f(x)).collect();
        o.tell(&values);
        batch.len()
    }

    #[test]
    fn combination_sizes_halve_down_to_two() {
        assert_eq!(combination_sizes(0), Vec::<usize>::new());
        assert_eq!(combination_sizes(1), Vec::<usize>::new());
        assert_eq!(combination_sizes(2), vec![2]);
        assert_eq!(combination_sizes(3), vec![3, 2]);
        assert_eq!(combination_sizes(9), vec![9, 5, 3, 2]);
        assert_eq!(combination_sizes(135), vec![135, 68, 34, 17, 9, 5, 3, 2]);
    }

    #[test]
    fn the_start_is_scored_first_and_a_separable_descent_moves_every_coordinate() {
        let b = Bounds::uniform(4, -1.0, 1.0).unwrap();
        let mut o = Compass::new(CompassSettings::default(), b, &[0.5; 4]).unwrap();
        let f = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
        assert_eq!(step(&mut o, f), 1);
        assert_eq!(o.best().unwrap().1, 1.0);
        // Poll: two moves per coordinate.
        assert_eq!(step(&mut o, f), 8);
        // Combine: all four improving moves, then two.
        assert_eq!(step(&mut o, f), 2);
        assert_eq!(o.last_moved(), 4);
        let d = 0.004 * 2.0;
        for v in o.best().unwrap().0 {
            assert!((v - (0.5 - d)).abs() < 1e-15, "{v}");
        }
        // The moved coordinates doubled their steps.
        assert!(o.steps().iter().all(|&s| s == 0.008));
    }

    #[test]
    fn it_never_accepts_a_worse_point_and_stops_at_a_lattice_minimum() {
        // A bumpy function, rounded to a lattice of 0.01 like the walking parameters.
        let f = |x: &[f64]| {
            x.iter()
                .map(|v| {
                    let r = (v * 100.0).round() / 100.0;
                    (r - 0.3).powi(2) + 0.01 * (40.0 * r).sin().abs()
                })
                .sum::<f64>()
        };
        let b = Bounds::uniform(3, 0.0, 1.0).unwrap();
        let s = CompassSettings {
            step: 0.04,
            min_step: 0.01,
            max_step: 0.2,
            stagnation_iterations: 1000,
        };
        let mut o = Compass::new(s, b, &[0.9, 0.1, 0.5]).unwrap();
        let mut last = f64::INFINITY;
        for _ in 0..2000 {
            if o.stop_reason().is_some() {
                break;
            }
            step(&mut o, f);
            let v = o.best().unwrap().1;
            assert!(v <= last, "{v} after {last}");
            last = v;
        }
        let reason = o.stop_reason().expect("stops on its own");
        assert!(reason.contains("smallest step"), "{reason}");
        // At the stop no single lattice move improves.
        let x = o.best().unwrap().0.to_vec();
        for i in 0..3 {
            for s in [0.01, -0.01] {
                let mut y = x.clone();
                y[i] = (y[i] + s).clamp(0.0, 1.0);
                assert!(f(&y) >= last, "{y:?}");
            }
        }
    }

    #[test]
    fn non_finite_values_never_count_as_improvements() {
        let b = Bounds::uniform(2, -1.0, 1.0).unwrap();
        let mut o = Compass::new(CompassSettings::default(), b, &[0.5, 0.5]).unwrap();
        step(&mut o, |x| x[0] + x[1]);
        step(&mut o, |_| f64::NAN);
        assert_eq!(o.best().unwrap().1, 1.0);
        assert_eq!(o.last_moved(), 0);
        assert!(o.steps().iter().all(|&s| s == 0.002));
    }

    #[test]
    fn bad_settings_and_start_points_are_refused() {
        let b = Bounds::uniform(2, 0.0, 1.0).unwrap();
        let bad = |s: CompassSettings| Compass::new(s, b.clone(), &[0.5, 0.5]).unwrap_err();
        let base = CompassSettings::default();
        assert!(bad(CompassSettings {
            step: 0.0,
            ..base.clone()
        })
        .contains("step must be positive"));
        assert!(bad(CompassSettings {
            min_step: 0.01,
            step: 0.005,
            ..base.clone()
        })
        .contains("min_step ≤ step ≤ max_step"));
        assert!(bad(CompassSettings {
            stagnation_iterations: 0,
            ..base.clone()
        })
        .contains("stagnation_iterations"));
        let e = Compass::new(base.clone(), b.clone(), &[0.5, 1.5]).unwrap_err();
        assert!(e.contains("parameter 1 outside"), "{e}");
        let e = Compass::new(base, b, &[0.5]).unwrap_err();
        assert!(e.contains("1 values"), "{e}");
    }
}

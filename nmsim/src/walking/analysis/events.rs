//! Gait events of a simulated walk and the window the analysis looks at.
//!
//! Toe-off and heel strike are the instants a foot's total contact force (the magnitude of the
//! vector sum over its five contact points) crosses 5 % of body weight downwards and upwards,
//! placed by linear interpolation between samples (the objective's toe-off rule, thesis
//! 6.2.1.5 and 6.2.2.2, [`runtime::walking::toe_offs`]).
//!
//! The thesis analyses the second step only, from left toe-off to right toe-off, normalised to
//! 0–100 % of the step (6.2.1). A walk that falls before the second step ends is analysed over
//! what exists, and the window says so ([`WindowKind`]): the first step (right toe-off at the
//! start to left toe-off) when it was completed, else the whole motion from the start to the
//! fall or the end.

use runtime::walking::objective::{heel_strikes, toe_offs};
use runtime::walking::{Fall, Foot};

use crate::walking::WalkRecord;

/// Toe-offs and heel strikes of each foot (s), indexed by [`Foot::index`].
#[derive(Clone, Debug, PartialEq, Default)]
pub struct GaitEvents {
    pub toe_offs: [Vec<f64>; 2],
    pub heel_strikes: [Vec<f64>; 2],
    /// The threshold (N): 5 % of body weight.
    pub threshold: f64,
}

impl GaitEvents {
    /// The events of `rec`.
    pub fn of(rec: &WalkRecord) -> GaitEvents {
        let s = &rec.objective_settings;
        let threshold = s.toe_off_fraction * rec.trajectory.body_mass * s.gravity;
        let feet = [Foot::Right, Foot::Left];
        GaitEvents {
            toe_offs: feet.map(|f| toe_offs(&rec.trajectory, f, threshold)),
            heel_strikes: feet.map(|f| heel_strikes(&rec.trajectory, f, threshold)),
            threshold,
        }
    }
}

/// Which part of the walk a window is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WindowKind {
    /// The thesis's: left toe-off to right toe-off.
    SecondStep,
    /// Right toe-off (the start) to left toe-off: the walk fell before the second step ended.
    FirstStep,
    /// No step was completed: the start (right toe-off) to the last sample.
    Partial,
}

/// The time window the analysis normalises to 0–100 %.
#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisWindow {
    pub start: f64,
    pub end: f64,
    pub kind: WindowKind,
    /// For figure titles and the summary.
    pub label: String,
}

impl AnalysisWindow {
    /// The window of `rec` (see the module docs), from the objective's toe-offs (the steps:
    /// left, right, left, ... from the start at right toe-off).
    pub fn of(rec: &WalkRecord) -> AnalysisWindow {
        let last = rec.times.last().copied().unwrap_or(0.0);
        AnalysisWindow::from_steps(&rec.terms.toe_offs, last, rec.terms.fall.as_ref())
    }

    /// The window of a walk whose steps end at the toe-offs `steps` (from the start at right
    /// toe-off), whose last sample is at `last` (s), and which fell with `fall`, if it did.
    pub fn from_steps(steps: &[(Foot, f64)], last: f64, fall: Option<&Fall>) -> AnalysisWindow {
        let fell = match fall {
            Some(f) => format!("fell at {:.3} s: {}", f.t, f.reason),
            None => format!("ended at {last:.3} s"),
        };
        match steps {
            [(_, a), (_, b), ..] => AnalysisWindow {
                start: *a,
                end: *b,
                kind: WindowKind::SecondStep,
                label: format!("second step, left toe-off {a:.3} s to right toe-off {b:.3} s"),
            },
            [(_, a)] => AnalysisWindow {
                start: 0.0,
                end: *a,
                kind: WindowKind::FirstStep,
                label: format!(
                    "FIRST step only (right toe-off 0 s to left toe-off {a:.3} s): the walk {fell} before the second step ended"
                ),
            },
            [] => AnalysisWindow {
                start: 0.0,
                end: last,
                kind: WindowKind::Partial,
                label: format!(
                    "NO STEP completed: the motion from right toe-off (0 s) to {last:.3} s; the walk {fell}"
                ),
            },
        }
    }

    /// The window's length (s).
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }

    /// The percent axis's label: `% of the step`, or for a partial window `% of the window`.
    pub fn x_label(&self) -> &'static str {
        match self.kind {
            WindowKind::SecondStep | WindowKind::FirstStep => "% of the step",
            WindowKind::Partial => "% of the simulated motion",
        }
    }

    /// Time at normalised time `tau` (0 to 1).
    pub fn time_at(&self, tau: f64) -> f64 {
        self.start + tau * self.duration()
    }
}

/// Linear interpolation of per-row quantities at chosen times.
#[derive(Clone, Debug, PartialEq)]
pub struct Resampler {
    /// Per output time: the rows before and after and the weight of the later one.
    pub points: Vec<(usize, usize, f64)>,
}

/// Percent points of the normalised curves: 0, 1, ..., 100.
pub const PERCENT_POINTS: usize = 101;

impl Resampler {
    /// Interpolation of rows sampled at `times` at each of `at` (clamped to the rows' span).
    pub fn new(times: &[f64], at: &[f64]) -> Resampler {
        let points = at
            .iter()
            .map(|&t| {
                let k = times.partition_point(|&s| s <= t);
                if k == 0 {
                    (0, 0, 0.0)
                } else if k >= times.len() {
                    let last = times.len() - 1;
                    (last, last, 0.0)
                } else {
                    let (t0, t1) = (times[k - 1], times[k]);
                    (k - 1, k, (t - t0) / (t1 - t0))
                }
            })
            .collect();
        Resampler { points }
    }

    /// [`PERCENT_POINTS`] times evenly over `window`.
    pub fn percent(rec: &WalkRecord, window: &AnalysisWindow) -> Resampler {
        let at: Vec<f64> = percent_axis()
            .iter()
            .map(|p| window.time_at(p / 100.0))
            .collect();
        Resampler::new(&rec.times, &at)
    }

    /// `f(row)` interpolated at each time.
    pub fn apply(&self, f: impl Fn(usize) -> f64) -> Vec<f64> {
        self.points
            .iter()
            .map(|&(a, b, w)| {
                if w == 0.0 {
                    f(a)
                } else {
                    (1.0 - w) * f(a) + w * f(b)
                }
            })
            .collect()
    }
}

/// 0, 1, ..., 100 (%).
pub fn percent_axis() -> Vec<f64> {
    (0..PERCENT_POINTS).map(|i| i as f64).collect()
}

/// A reference gait's events as fractions of its gait cycle (foot strike = 0) and its cycle
/// period (s): where the analysis window falls in a reference cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceEvents {
    pub left_toe_off: f64,
    pub right_toe_off: f64,
    pub period: f64,
}

impl ReferenceEvents {
    /// The cycle fractions (start, end) matching `window`: the second step is left toe-off to
    /// right toe-off, the first step right toe-off to the next left toe-off; a partial window
    /// starts at right toe-off and lasts as long in the reference's time as in the
    /// simulation's. The end may pass 1 (the next cycle: wrap when reading).
    pub fn span(&self, window: &AnalysisWindow) -> (f64, f64) {
        match window.kind {
            WindowKind::SecondStep => (self.left_toe_off, self.right_toe_off),
            WindowKind::FirstStep => (self.right_toe_off, self.left_toe_off + 1.0),
            WindowKind::Partial => (
                self.right_toe_off,
                self.right_toe_off + window.duration() / self.period,
            ),
        }
    }

    /// The cycle fraction at each percent point of `window` (not wrapped).
    pub fn phases(&self, window: &AnalysisWindow) -> Vec<f64> {
        let (a, b) = self.span(window);
        percent_axis()
            .iter()
            .map(|p| a + p / 100.0 * (b - a))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::walking::FallReason;

    #[test]
    fn windows_of_walks_with_and_without_their_steps() {
        let steps = [(Foot::Left, 0.55), (Foot::Right, 1.10), (Foot::Left, 1.66)];
        let w = AnalysisWindow::from_steps(&steps, 1.68, None);
        assert_eq!(
            (w.kind, w.start, w.end),
            (WindowKind::SecondStep, 0.55, 1.10)
        );
        assert!((w.time_at(0.5) - 0.825).abs() < 1e-15);
        let fall = Fall {
            t: 0.9,
            reason: FallReason::Diverged("test".into()),
        };
        let w = AnalysisWindow::from_steps(&steps[..1], 0.9, Some(&fall));
        assert_eq!((w.kind, w.start, w.end), (WindowKind::FirstStep, 0.0, 0.55));
        assert!(w.label.starts_with("FIRST step only") && w.label.contains("fell at 0.900 s"));
        let w = AnalysisWindow::from_steps(&[], 0.4, Some(&fall));
        assert_eq!((w.kind, w.end), (WindowKind::Partial, 0.4));
        assert_eq!(w.x_label(), "% of the simulated motion");
        // Where each window falls in a reference cycle (toe-offs at 12 % and 62 %, 1.2 s).
        let r = ReferenceEvents {
            left_toe_off: 0.12,
            right_toe_off: 0.62,
            period: 1.2,
        };
        let second = AnalysisWindow::from_steps(&steps, 1.68, None);
        assert_eq!(r.span(&second), (0.12, 0.62));
        let first = AnalysisWindow::from_steps(&steps[..1], 0.9, None);
        assert_eq!(r.span(&first), (0.62, 1.12));
        let (a, b) = r.span(&w);
        assert_eq!(a, 0.62);
        assert!((b - (0.62 + 0.4 / 1.2)).abs() < 1e-15);
        let phases = r.phases(&second);
        assert_eq!(phases.len(), PERCENT_POINTS);
        assert!((phases[50] - 0.37).abs() < 1e-15);
    }

    #[test]
    fn resampling_interpolates_and_clamps() {
        let r = Resampler::new(&[0.0, 1.0, 2.0], &[-1.0, 0.5, 1.0, 1.75, 3.0]);
        let v = r.apply(|i| [10.0, 20.0, 40.0][i]);
        assert_eq!(v, [10.0, 15.0, 20.0, 35.0, 40.0]);
    }
}

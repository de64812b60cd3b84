//! AICc model selection (chapter 4, equations 4.1 to 4.3).
//!
//! For one frame, the N position errors `PE_i` (distance between modelled and measured marker
//! `i`, in **millimetres**, the thesis's unit) of a model with `k` DOF give
//!
//! * `MLL = −Σ PE_i² / (2σ²) − (N/2) log(2πσ²)` (4.3), with σ² the maximum-likelihood
//!   variance of a zero-mean normal model of the PEs, `σ² = Σ PE_i² / N`, so that
//!   `MLL = −N/2 − (N/2) log(2πσ²)`;
//! * `AIC = −2 MLL + 2k` (4.2);
//! * `AICc = AIC + 2k(k + 1) / (N − k − 1)` (4.1).
//!
//! The frame is the one where M1's summed position error peaks within the gait cycle (4.2.3),
//! and the same frame is used for every model. The thesis does not say which variance it
//! used; "the variance of the PEs" could also be read as the sample variance about their mean,
//! which would not make (4.3) a maximised likelihood. Changing the length unit adds the same
//! constant `N log(unit²)` to every model's AICc, so the selection does not depend on it.

use crate::lrb::{ModelKind, TrialFit};

/// AICc and the quantities it is built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aicc {
    /// Number of position errors used (markers present at the frame).
    pub n: usize,
    /// Degrees of freedom of the model.
    pub dof: usize,
    /// Maximised log-likelihood (4.3), PEs in mm.
    pub mll: f64,
    /// AIC (4.2).
    pub aic: f64,
    /// AICc (4.1).
    pub aicc: f64,
}

/// Errors of the AICc computation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AiccError {
    /// AICc needs N > k + 1.
    #[error("AICc needs more position errors than DOF + 1: N = {n}, DOF = {dof}")]
    TooFewErrors {
        /// Errors available.
        n: usize,
        /// Model DOF.
        dof: usize,
    },
    /// All errors are zero: the likelihood is unbounded.
    #[error(
        "all position errors are zero: the model fits exactly and the likelihood is unbounded"
    )]
    PerfectFit,
    /// M1's fit is needed to choose the frame.
    #[error("the AICc frame is chosen from M1's fit, which is missing")]
    NoM1,
    /// Fits cover different frame counts.
    #[error("the fits cover different numbers of frames")]
    FrameMismatch,
    /// The frame range is empty or beyond the fits.
    #[error("the frame range {start}..{end} is empty or beyond the {n_frame} fitted frames")]
    BadRange {
        /// Range start.
        start: usize,
        /// Range end.
        end: usize,
        /// Frames fitted.
        n_frame: usize,
    },
}

/// AICc of one model from its position errors in metres (`NaN` entries are skipped).
pub fn aicc_from_errors(errors_m: &[f64], dof: usize) -> Result<Aicc, AiccError> {
    let pe_mm: Vec<f64> = errors_m
        .iter()
        .filter(|e| e.is_finite())
        .map(|e| e * 1e3)
        .collect();
    let n = pe_mm.len();
    if n <= dof + 1 {
        return Err(AiccError::TooFewErrors { n, dof });
    }
    let sum_sq: f64 = pe_mm.iter().map(|e| e * e).sum();
    if sum_sq <= 0.0 {
        return Err(AiccError::PerfectFit);
    }
    let nf = n as f64;
    let variance = sum_sq / nf;
    let mll = -sum_sq / (2.0 * variance) - 0.5 * nf * (2.0 * std::f64::consts::PI * variance).ln();
    let k = dof as f64;
    let aic = -2.0 * mll + 2.0 * k;
    let aicc = aic + 2.0 * k * (k + 1.0) / (nf - k - 1.0);
    Ok(Aicc {
        n,
        dof,
        mll,
        aic,
        aicc,
    })
}

/// AICc of every model at the frame of `start..end` where M1's summed error peaks.
#[derive(Debug, Clone)]
pub struct AiccSelection {
    /// The frame used (index into the fits).
    pub frame: usize,
    /// Each model's AICc, in the order of the fits given.
    pub values: Vec<(ModelKind, Aicc)>,
    /// The model with the smallest AICc.
    pub selected: ModelKind,
}

/// Chooses the frame in `start..end` where M1's summed position error peaks and computes
/// each model's AICc there. `fits` must include M1.
pub fn select_at_m1_peak(
    fits: &[TrialFit],
    start: usize,
    end: usize,
) -> Result<AiccSelection, AiccError> {
    let m1 = fits
        .iter()
        .find(|f| f.kind == ModelKind::M1)
        .ok_or(AiccError::NoM1)?;
    let n_frame = m1.errors.len();
    if fits.iter().any(|f| f.errors.len() != n_frame) {
        return Err(AiccError::FrameMismatch);
    }
    if start >= end || end > n_frame {
        return Err(AiccError::BadRange {
            start,
            end,
            n_frame,
        });
    }
    let frame = (start..end)
        .max_by(|&a, &b| m1.summed_error(a).total_cmp(&m1.summed_error(b)))
        .unwrap_or(start);
    let mut values = Vec::with_capacity(fits.len());
    for fit in fits {
        values.push((
            fit.kind,
            aicc_from_errors(&fit.errors[frame], fit.kind.dof())?,
        ));
    }
    let selected = values
        .iter()
        .min_by(|a, b| a.1.aicc.total_cmp(&b.1.aicc))
        .map(|v| v.0)
        .unwrap_or(ModelKind::M1);
    Ok(AiccSelection {
        frame,
        values,
        selected,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_a_hand_computation() {
        // N = 10 errors of 1 mm and 10 of 3 mm: Σ PE² = 100, σ² = 5.
        let mut e = vec![0.001; 10];
        e.extend(vec![0.003; 10]);
        let a = aicc_from_errors(&e, 6).unwrap();
        let mll = -10.0 - 10.0 * (2.0 * std::f64::consts::PI * 5.0).ln();
        assert!((a.mll - mll).abs() < 1e-9);
        assert!((a.aic - (-2.0 * mll + 12.0)).abs() < 1e-9);
        assert!((a.aicc - (a.aic + 2.0 * 6.0 * 7.0 / 13.0)).abs() < 1e-9);
    }

    #[test]
    fn rejects_too_few_errors_and_perfect_fits() {
        assert_eq!(
            aicc_from_errors(&[0.001; 7], 6),
            Err(AiccError::TooFewErrors { n: 7, dof: 6 })
        );
        assert_eq!(aicc_from_errors(&[0.0; 70], 6), Err(AiccError::PerfectFit));
    }
}

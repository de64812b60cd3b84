//! Trial-level analyses that combine the pieces: gait cycles of a trial, the fit summaries of
//! table 3.2, AICc over cycles (chapter 4) and the tests across subjects.

use crate::aicc::{select_at_m1_peak, AiccError, AiccSelection};
use crate::deformation::pelvic_frame;
use crate::gait_events::{cycles, detect, EventOptions};
use crate::layout::{fitting_grid_names, pelvis_indices, MIDFOOT};
use crate::lrb::fit::euler_yxz_of;
use crate::lrb::{FitOptions, LrbModel, ModelKind, TrialFit};
use crate::markers::{MarkerData, MarkerError};
use crate::stats::{friedman, holm, wilcoxon, TestResult};
use nalgebra::{Matrix3, Vector3};

/// Errors of the trial analyses.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// Marker problems (missing markers, malformed files).
    #[error(transparent)]
    Markers(#[from] MarkerError),
    /// Fitting problems.
    #[error("{source_name}: {source}")]
    Fit {
        /// The data set.
        source_name: String,
        /// The error.
        source: crate::lrb::FitError,
    },
    /// AICc problems.
    #[error("{source_name}: {source}")]
    Aicc {
        /// The data set.
        source_name: String,
        /// The error.
        source: AiccError,
    },
    /// No frame has every grid marker.
    #[error("{0}: no frame has all 70 grid markers, so there is no template posture")]
    NoTemplate(String),
}

/// Gait cycles of a trial, from consecutive right heel strikes (`R.Midfoot.Sup`); if the
/// marker is missing or fewer than two heel strikes are found, the whole trial is one cycle.
/// Returns the cycles and a sentence saying where they came from.
pub fn gait_cycles(data: &MarkerData, up_axis: usize) -> (Vec<(usize, usize)>, String) {
    let options = EventOptions {
        up_axis,
        ..EventOptions::default()
    };
    match detect(data, MIDFOOT[0], &options) {
        Ok(events) if events.heel_strikes.len() >= 2 => {
            let c = cycles(&events.heel_strikes);
            let times: Vec<String> = events
                .heel_strikes
                .iter()
                .map(|h| format!("{:.3}", h.time))
                .collect();
            (
                c,
                format!(
                    "right heel strikes at {} s ({})",
                    times.join(", "),
                    MIDFOOT[0]
                ),
            )
        }
        Ok(events) => (
            vec![(0, data.n_frame())],
            format!(
                "only {} right heel strike(s) found: the whole trial is used as one cycle",
                events.heel_strikes.len()
            ),
        ),
        Err(_) => (
            vec![(0, data.n_frame())],
            format!(
                "no {} marker: the whole trial is used as one cycle",
                MIDFOOT[0]
            ),
        ),
    }
}

/// The grid positions (70, layout order) of every frame.
pub fn grid_frames(data: &MarkerData) -> Result<Vec<Vec<Vector3<f64>>>, MarkerError> {
    crate::synth::grid_frames(data)
}

/// A template from a static trial: the mean grid position over its frames (missing samples
/// skipped).
pub fn template_from_static(data: &MarkerData) -> Result<Vec<Vector3<f64>>, StudyError> {
    let frames = grid_frames(data)?;
    let mut sum = vec![Vector3::zeros(); 70];
    let mut count = [0usize; 70];
    for frame in &frames {
        for (m, p) in frame.iter().enumerate() {
            if p.iter().all(|v| v.is_finite()) {
                sum[m] += p;
                count[m] += 1;
            }
        }
    }
    if count.contains(&0) {
        return Err(StudyError::NoTemplate(data.source.clone()));
    }
    Ok(sum
        .into_iter()
        .zip(count)
        .map(|(s, n)| s / n as f64)
        .collect())
}

/// A template from the first frame of a trial that has every grid marker, and that frame.
pub fn template_from_trial(
    frames: &[Vec<Vector3<f64>>],
    source: &str,
) -> Result<(Vec<Vector3<f64>>, usize), StudyError> {
    frames
        .iter()
        .position(|f| f.iter().all(|p| p.iter().all(|v| v.is_finite())))
        .map(|i| (frames[i].clone(), i))
        .ok_or_else(|| StudyError::NoTemplate(source.to_string()))
}

/// Fits each model to every frame.
pub fn fit_models(
    models: &[ModelKind],
    template: &[Vector3<f64>],
    frames: &[Vec<Vector3<f64>>],
    source: &str,
) -> Result<Vec<TrialFit>, StudyError> {
    let wrap = |e| StudyError::Fit {
        source_name: source.to_string(),
        source: e,
    };
    let mut fits = Vec::with_capacity(models.len());
    for &kind in models {
        let model = LrbModel::new(kind, template).map_err(wrap)?;
        fits.push(
            model
                .fit_trial(template, frames, &FitOptions::default())
                .map_err(wrap)?,
        );
    }
    Ok(fits)
}

/// Pelvic-frame rotation of every frame, if the pelvis markers are present.
pub fn pelvis_rotations(data: &MarkerData) -> Option<Vec<Matrix3<f64>>> {
    let (r, l, posterior) = pelvis_indices(data).ok()?;
    Some(
        (0..data.n_frame())
            .map(|f| {
                let post = posterior
                    .iter()
                    .map(|&i| data.position(f, i))
                    .sum::<Vector3<f64>>()
                    / posterior.len() as f64;
                pelvic_frame(data.position(f, r), data.position(f, l), post)
            })
            .collect(),
    )
}

/// Per-frame joint angles `[Y, X, Z]` (rad) of a fit, bottom-up, starting with the lowest
/// segment relative to the pelvis when `pelvis` (per-frame pelvic rotations) and
/// `pelvis_template` (the pelvic rotation in the template posture) are given.
pub fn joint_angles_with_pelvis(
    model: &LrbModel,
    fit: &TrialFit,
    pelvis: Option<(&[Matrix3<f64>], Matrix3<f64>)>,
) -> Vec<Vec<[f64; 3]>> {
    (0..fit.params.len())
        .map(|f| {
            let mut angles = Vec::new();
            if let Some((rotations, reference)) = pelvis {
                let pose = model.pose(&fit.params[f]);
                let m_ref = reference.transpose() * model.segment_rotation_ref[0];
                let m = rotations[f].transpose() * pose.rotations[0];
                let delta = m_ref.transpose() * m;
                if delta.iter().all(|v| v.is_finite()) {
                    angles.push(euler_yxz_of(&delta));
                }
            }
            angles.extend(fit.joint_angles(f));
            angles
        })
        .collect()
}

/// Table 3.2 quantities of one model for one cycle: the maximum over the cycle of the mean
/// position error (mm) and of the total angular displacements LB_x, AR_z, TE_y, TF_y (deg).
#[derive(Debug, Clone, Copy)]
pub struct CycleSummary {
    /// Maximum of the per-frame mean position error (mm).
    pub position_error_mm: f64,
    /// Maximum of Σ|X| (lateral bending), Σ|Z| (axial rotation), Σ max(−Y, 0) (extension)
    /// and Σ max(Y, 0) (flexion), degrees.
    pub angular_displacement_deg: [f64; 4],
}

/// Summaries of one fit over each cycle.
pub fn summarise(
    fit: &TrialFit,
    angles: &[Vec<[f64; 3]>],
    cycles: &[(usize, usize)],
) -> Vec<CycleSummary> {
    cycles
        .iter()
        .map(|&(start, end)| {
            let mut pe: f64 = 0.0;
            let mut tad = [0.0f64; 4];
            for f in start..end.min(fit.params.len()) {
                pe = pe.max(fit.mean_error(f) * 1e3);
                let mut sums = [0.0; 4];
                for a in &angles[f] {
                    sums[0] += a[1].abs();
                    sums[1] += a[2].abs();
                    sums[2] += (-a[0]).max(0.0);
                    sums[3] += a[0].max(0.0);
                }
                for k in 0..4 {
                    tad[k] = tad[k].max(sums[k].to_degrees());
                }
            }
            CycleSummary {
                position_error_mm: pe,
                angular_displacement_deg: tad,
            }
        })
        .collect()
}

/// AICc at M1's error peak in each cycle.
pub fn aicc_per_cycle(
    fits: &[TrialFit],
    cycles: &[(usize, usize)],
    source: &str,
) -> Result<Vec<AiccSelection>, StudyError> {
    cycles
        .iter()
        .map(|&(start, end)| {
            select_at_m1_peak(fits, start, end).map_err(|e| StudyError::Aicc {
                source_name: source.to_string(),
                source: e,
            })
        })
        .collect()
}

/// Mean AICc of each model over the cycles, in the fits' model order.
pub fn mean_aicc(selections: &[AiccSelection]) -> Vec<(ModelKind, f64)> {
    let Some(first) = selections.first() else {
        return Vec::new();
    };
    first
        .values
        .iter()
        .enumerate()
        .map(|(i, (kind, _))| {
            let mean = selections.iter().map(|s| s.values[i].1.aicc).sum::<f64>()
                / selections.len() as f64;
            (*kind, mean)
        })
        .collect()
}

/// Friedman's test across models and Holm-corrected pairwise Wilcoxon tests, with subjects
/// (trials) as blocks: `values[subject][model]`.
#[derive(Debug, Clone)]
pub struct ModelComparison {
    /// Friedman's test (None with fewer than 2 subjects).
    pub friedman: Option<TestResult>,
    /// Pairs `(i, j)`, the Wilcoxon result and the Holm-adjusted p-value.
    pub pairwise: Vec<((usize, usize), TestResult, f64)>,
}

/// Compares the models across subjects.
pub fn compare_models(values: &[Vec<f64>]) -> ModelComparison {
    let k = values.first().map(|v| v.len()).unwrap_or(0);
    let mut pairs = Vec::new();
    let mut results = Vec::new();
    if values.len() >= 2 {
        for i in 0..k {
            for j in i + 1..k {
                let x: Vec<f64> = values.iter().map(|v| v[i]).collect();
                let y: Vec<f64> = values.iter().map(|v| v[j]).collect();
                if let Some(r) = wilcoxon(&x, &y) {
                    pairs.push((i, j));
                    results.push(r);
                }
            }
        }
    }
    let adjusted = holm(&results.iter().map(|r| r.p_value).collect::<Vec<_>>());
    ModelComparison {
        friedman: friedman(values),
        pairwise: pairs
            .into_iter()
            .zip(results)
            .zip(adjusted)
            .map(|((p, r), a)| (p, r, a))
            .collect(),
    }
}

/// The 70 grid names, for messages.
pub fn expected_grid_names() -> Vec<String> {
    fitting_grid_names()
}

//! AICc picks the model that generated the data (chapter 4's criterion on a known truth).

use trunk::aicc::select_at_m1_peak;
use trunk::lrb::{FitOptions, LrbModel, ModelKind};
use trunk::synth::{generate, grid_frames, SynthConfig, Truth};

/// Fraction of `n_trial` noisy trials (2 mm white noise, 12 frames over one stride at 10 Hz)
/// in which AICc selects `truth` among M1, M2, M3 and M6.
fn selection_rate(truth: ModelKind, n_trial: u64) -> f64 {
    let mut hits = 0;
    for seed in 0..n_trial {
        let config = SynthConfig {
            truth: Truth::Rigid(truth),
            noise_sd: 0.002,
            seed: 1000 * (truth as u64 + 1) + seed,
            rate: 10.0,
            n_frame: 12,
            ..SynthConfig::default()
        };
        let synth = generate(&config);
        let frames = grid_frames(&synth.data).unwrap();
        let fits: Vec<_> = ModelKind::ALL
            .iter()
            .map(|&kind| {
                LrbModel::new(kind, &synth.template)
                    .unwrap()
                    .fit_trial(&synth.template, &frames, &FitOptions::default())
                    .unwrap()
            })
            .collect();
        let selection = select_at_m1_peak(&fits, 0, frames.len()).unwrap();
        if selection.selected == truth {
            hits += 1;
        }
    }
    hits as f64 / n_trial as f64
}

#[test]
fn aicc_selects_m1_when_m1_generated_the_data() {
    let rate = selection_rate(ModelKind::M1, 100);
    assert!(rate >= 0.9, "M1 selected in {rate}");
}

#[test]
fn aicc_selects_m2_when_m2_generated_the_data() {
    let rate = selection_rate(ModelKind::M2, 100);
    assert!(rate >= 0.9, "M2 selected in {rate}");
}

#[test]
fn aicc_selects_m3_when_m3_generated_the_data() {
    let rate = selection_rate(ModelKind::M3, 100);
    assert!(rate >= 0.9, "M3 selected in {rate}");
}

//! Prints how often AICc selects the generating model (exploration aid).
use trunk::aicc::select_at_m1_peak;
use trunk::lrb::{FitOptions, LrbModel, ModelKind};
use trunk::synth::{generate, grid_frames, SynthConfig, Truth};

fn main() {
    let noise: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    let noisy_template = std::env::args().nth(2).is_some();
    let t0 = std::time::Instant::now();
    for truth in [ModelKind::M1, ModelKind::M2, ModelKind::M3, ModelKind::M6] {
        let mut counts = std::collections::BTreeMap::new();
        for seed in 0..100 {
            let cfg = SynthConfig {
                truth: Truth::Rigid(truth),
                noise_sd: noise * 1e-3,
                seed,
                rate: 20.0,
                n_frame: 23,
                ..SynthConfig::default()
            };
            let s = generate(&cfg);
            let frames = grid_frames(&s.data).unwrap();
            let template = if noisy_template {
                frames[0].clone()
            } else {
                s.template.clone()
            };
            let fits: Vec<_> = ModelKind::ALL
                .iter()
                .map(|&k| {
                    LrbModel::new(k, &template)
                        .unwrap()
                        .fit_trial(&template, &frames, &FitOptions::default())
                        .unwrap()
                })
                .collect();
            let sel = select_at_m1_peak(&fits, 0, frames.len()).unwrap();
            *counts.entry(sel.selected).or_insert(0) += 1;
        }
        println!("truth {truth}: {counts:?}");
    }
    println!("{:?}", t0.elapsed());
}

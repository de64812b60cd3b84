//! Frames fitted per second for each linked-rigid-body model (warm-started per-frame
//! Levenberg–Marquardt on 100 frames of the deformable synthetic trunk with 1 mm noise).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use trunk::lrb::{FitOptions, LrbModel, ModelKind};
use trunk::synth::{generate, grid_frames, SynthConfig, Truth};

fn bench_fit(c: &mut Criterion) {
    let n_frame = 100;
    let synth = generate(&SynthConfig {
        truth: Truth::Deformable,
        noise_sd: 0.001,
        n_frame,
        ..SynthConfig::default()
    });
    let frames = grid_frames(&synth.data).unwrap();
    let mut group = c.benchmark_group("lrb_fit");
    group.throughput(Throughput::Elements(n_frame as u64));
    group.sample_size(20);
    for kind in ModelKind::ALL {
        let model = LrbModel::new(kind, &synth.template).unwrap();
        group.bench_with_input(BenchmarkId::from_parameter(kind), &model, |b, model| {
            b.iter(|| {
                let fit = model
                    .fit_trial(&synth.template, black_box(&frames), &FitOptions::default())
                    .unwrap();
                black_box(fit.params.len())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_fit);
criterion_main!(benches);

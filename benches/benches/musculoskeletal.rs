//! Criterion benchmarks of the musculoskeletal model kudo2seg (90 muscles, 10 contact points,
//! 18 passive moments): one full state derivative, and the 1.68 s simulation of
//! `nmsim simulate --model kudo2seg --constant-stim 0.05` held in memory (no files), with the
//! default integrator (Rosenbrock-W) at the default tolerance (rtol 1e-4), at OpenSim's
//! accuracy 1e-3 and at rtol 1e-6, and with explicit Dormand-Prince at the default tolerance. Run through `cargo xtask bench`, which
//! reports them next to OpenSim's forward simulation of the exported model.

use std::ops::ControlFlow;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use runtime::integrate::Ode;
use runtime::musculoskeletal::{
    initial_state, ConstantStimulation, MusculoskeletalOde, Outputs, Recording,
};
use runtime::simulation::{Method, Row, Settings, Simulator};

const MODEL: &str = "kudo2seg";
const STIM: f64 = 0.05;
const DURATION: f64 = 1.68;

fn benches(c: &mut Criterion) {
    let sys = generated::find(MODEL).expect("kudo2seg is generated");
    let (n, n_m) = (sys.n_q(), sys.muscle_names().len());
    let q = runtime::musculoskeletal::standing_posture(sys);
    let init = initial_state(sys, &q, &vec![0.0; n], &vec![STIM; n_m]).expect("initial state");
    let mut group = c.benchmark_group(format!("musculoskeletal/{MODEL}"));

    let mut ode = MusculoskeletalOde::new(sys, Box::new(ConstantStimulation(STIM)));
    // A state in motion: 0.1 s into the simulation.
    let mut moving = init.x.clone();
    Simulator::new(ode.dim(), Settings::musculoskeletal(0.1))
        .expect("settings")
        .run(&mut ode, &mut moving, &mut |_: Row<Outputs>| {
            ControlFlow::Continue(())
        })
        .expect("0.1 s of simulation");
    let mut dx = vec![0.0; moving.len()];
    group.bench_function("state_derivative", |b| {
        b.iter(|| ode.derivative(0.1, black_box(&moving), &mut dx).unwrap())
    });

    group.sample_size(10);
    // (name, method, rtol, atol, steps one W serves)
    for (name, integrator, rtol, atol, reuse) in [
        ("simulation_default", Method::RosenbrockW, None, None, 1),
        (
            "simulation_rtol_1e-3",
            Method::RosenbrockW,
            Some(1e-3),
            Some(1e-5),
            1,
        ),
        (
            "simulation_rtol_1e-3_jacobian_reuse_4",
            Method::RosenbrockW,
            Some(1e-3),
            Some(1e-5),
            4,
        ),
        (
            "simulation_rtol_1e-6",
            Method::RosenbrockW,
            Some(1e-6),
            Some(1e-8),
            1,
        ),
        (
            "simulation_dopri5_default",
            Method::DormandPrince,
            None,
            None,
            1,
        ),
    ] {
        let defaults = Settings::default();
        let settings = Settings {
            method: integrator,
            rtol: rtol.unwrap_or(defaults.rtol),
            atol: atol.unwrap_or(defaults.atol),
            jacobian_reuse: reuse,
            ..Settings::musculoskeletal(DURATION)
        };
        // One simulator for every iteration, as an optimiser keeps one per thread.
        let mut simulator = Simulator::new(ode.dim(), settings).expect("settings");
        let mut recording = Recording::new(&ode);
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut x = init.x.clone();
                recording = Recording::new(&ode);
                let stats = simulator
                    .run(&mut ode, &mut x, &mut recording)
                    .expect("simulation");
                black_box(stats)
            })
        });
    }
    group.finish();
}

criterion_group!(musculoskeletal, benches);
criterion_main!(musculoskeletal);

//! A fixed workload for instruction-counting profilers (`valgrind --tool=callgrind`), which
//! count repeatably on a loaded machine where timings do not: `RUSTFLAGS="-C
//! target-cpu=x86-64-v3" cargo build --release -p nmsim-benches --example profile_msk` (AVX2
//! and FMA, which valgrind runs; a generic x86-64 build turns every `f64::mul_add` into a libm
//! call), then `valgrind --tool=callgrind
//! target/release/examples/profile_msk derivative 1000` (1000 kudo2seg state derivatives at
//! the criterion benchmark's state) or `... simulate` (the 1.68 s simulation at the default
//! settings, as in `benches/benches/musculoskeletal.rs`; prints its step statistics). Optional
//! further arguments: `COUNT RTOL JACOBIAN_REUSE` (atol is rtol/100).
use std::hint::black_box;
use std::ops::ControlFlow;

use runtime::integrate::Ode;
use runtime::musculoskeletal::{
    initial_state, standing_posture, ConstantStimulation, MusculoskeletalOde, Outputs,
};
use runtime::simulation::{Row, Settings, Simulator};

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_else(|| "derivative".into());
    let count: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(1000);
    let rtol: Option<f64> = args.next().and_then(|s| s.parse().ok());
    let reuse: Option<usize> = args.next().and_then(|s| s.parse().ok());
    let sys = generated::find("kudo2seg").expect("kudo2seg is generated");
    let (n, n_m) = (sys.n_q(), sys.muscle_names().len());
    let q = standing_posture(sys);
    let init = initial_state(sys, &q, &vec![0.0; n], &vec![0.05; n_m]).expect("initial state");
    let mut ode = MusculoskeletalOde::new(sys, Box::new(ConstantStimulation(0.05)));
    let mut settings = Settings::musculoskeletal(1.68);
    if let Some(rtol) = rtol {
        settings.rtol = rtol;
        settings.atol = rtol / 100.0;
    }
    if let Some(reuse) = reuse {
        settings.jacobian_reuse = reuse;
    }
    let mut x = init.x.clone();
    match mode.as_str() {
        "derivative" => {
            Simulator::new(ode.dim(), Settings::musculoskeletal(0.1))
                .expect("settings")
                .run(&mut ode, &mut x, &mut |_: Row<Outputs>| {
                    ControlFlow::Continue(())
                })
                .expect("0.1 s of simulation");
            let mut dx = vec![0.0; x.len()];
            for _ in 0..count {
                ode.derivative(0.1, black_box(&x), &mut dx)
                    .expect("derivative");
            }
            black_box(&dx);
        }
        "simulate" | "every-step" => {
            if mode == "every-step" {
                settings.output = runtime::simulation::Output::EveryStep;
            }
            let stats = Simulator::new(ode.dim(), settings)
                .expect("settings")
                .run(&mut ode, &mut x, &mut |_: Row<Outputs>| {
                    ControlFlow::Continue(())
                })
                .expect("simulation");
            println!("{stats:?}");
        }
        "accuracy" => {
            // The default run against Dormand-Prince at rtol 1e-9 on the same 2 ms grid.
            let reference_file = std::env::temp_dir().join("profile_msk_reference.bin");
            let reference: Vec<f64> = match std::fs::read(&reference_file) {
                Ok(bytes) => bytes
                    .chunks_exact(8)
                    .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
                    .collect(),
                Err(_) => {
                    let mut tight = Settings::musculoskeletal(1.68);
                    tight.method = runtime::simulation::Method::DormandPrince;
                    tight.rtol = 1e-9;
                    tight.atol = 1e-11;
                    let mut rows = Vec::new();
                    let mut xr = init.x.clone();
                    Simulator::new(ode.dim(), tight)
                        .expect("settings")
                        .run(&mut ode, &mut xr, &mut |r: Row<Outputs>| {
                            rows.extend_from_slice(&r.state[..n]);
                            ControlFlow::Continue(())
                        })
                        .expect("reference");
                    let bytes: Vec<u8> = rows.iter().flat_map(|v| v.to_le_bytes()).collect();
                    std::fs::write(&reference_file, bytes).expect("write reference");
                    rows
                }
            };
            let mut rows = Vec::new();
            let stats = Simulator::new(ode.dim(), settings)
                .expect("settings")
                .run(&mut ode, &mut x, &mut |r: Row<Outputs>| {
                    rows.extend_from_slice(&r.state[..n]);
                    ControlFlow::Continue(())
                })
                .expect("simulation");
            let worst = rows
                .iter()
                .zip(&reference)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            println!("{stats:?}\nlargest coordinate difference to DOPRI5 rtol 1e-9: {worst:.3e}");
        }
        other => {
            panic!("mode `{other}`: expected `derivative`, `simulate`, `every-step` or `accuracy`")
        }
    }
}

//! Criterion benchmarks of the generated forward dynamics, for every generated model, at the
//! model's fixed random state ([`nmsim_benches::bench_state`]).
//!
//! Benchmark ids are `<model>/<stage>`:
//! * `mass_matrix`, `forcing`: the generated functions through the `System` trait;
//! * `solve`: the tree-sparse `LᵀDL` factorisation and solve of `M u' = F` (from a copy of M);
//! * `forward_dynamics`: the generated fused `accelerations` (M, F and the unrolled solve);
//! * `staged_forward_dynamics`: `runtime::dynamics::forward_dynamics` (M, F, q', generic solve);
//! * `direct_forward_dynamics`: the same with the fixed-array functions of the generated module
//!   and stack buffers, without the trait (no muscle tensions, as through the trait).
//!
//! And `trig/batch_21`, `trig/libm_21`: the sines and cosines of kudo_skeleton's 21 angles,
//! by `runtime::trig::sin_cos` (what the generated code calls) and by libm's `sin_cos` one
//! angle at a time (what it called before).
//!
//! Run through `cargo xtask bench`, which reads the results from `$CRITERION_HOME`.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use runtime::dynamics::forward_dynamics;
use runtime::solve::{ltdl_factor, ltdl_solve};
use std::time::Duration;

/// Benchmarks through the `System` trait.
fn trait_path(c: &mut Criterion, sys: &'static dyn runtime::system::System) {
    let state = match nmsim_benches::bench_state(sys) {
        Ok(d) => d,
        Err(e) => panic!("{e}"),
    };
    let n = state.n_q;
    let parents = sys.coordinate_parents();
    let mut group = c.benchmark_group(sys.name());

    let mut m = vec![0.0; n * n];
    group.bench_function("mass_matrix", |b| {
        b.iter(|| sys.mass_matrix(black_box(&state.q), &mut m))
    });

    let mut f = vec![0.0; n];
    group.bench_function("forcing", |b| {
        b.iter(|| {
            sys.forcing(
                black_box(&state.q),
                black_box(&state.u),
                black_box(&state.tau),
                &state.point_forces,
                &mut f,
            )
        })
    });

    let mut factor = vec![0.0; n * n];
    let mut x = vec![0.0; n];
    group.bench_function("solve", |b| {
        b.iter(|| {
            factor.copy_from_slice(black_box(&state.mass_matrix));
            if let Err(e) = ltdl_factor(&mut factor, n, parents) {
                panic!("{e}");
            }
            x.copy_from_slice(black_box(&state.forcing));
            ltdl_solve(&factor, n, parents, &mut x);
        })
    });

    // Forward dynamics as the integrators run it: the fused generated `accelerations`.
    let mut data = state.clone();
    group.bench_function("forward_dynamics", |b| {
        b.iter(|| {
            let d = &mut data;
            sys.accelerations(
                black_box(&d.q),
                &d.u,
                &d.tau,
                &d.point_forces,
                &d.tensions,
                &d.lines,
                &mut d.udot,
            );
            black_box(&d.udot);
        })
    });
    // The staged path of `runtime::dynamics::forward_dynamics` (M and F kept, generic solve).
    let mut data = state.clone();
    group.bench_function("staged_forward_dynamics", |b| {
        b.iter(|| {
            if let Err(e) = forward_dynamics(sys, black_box(&mut data)) {
                panic!("{e}");
            }
        })
    });
    group.finish();
}

/// `direct_forward_dynamics` of one generated module: fixed-size arrays on the stack.
macro_rules! direct_path {
    ($c:expr, $module:ident) => {{
        use generated::$module as g;
        let sys = match generated::find(stringify!($module)) {
            Some(s) => s,
            None => panic!(
                "module `{}` is not a registered system",
                stringify!($module)
            ),
        };
        let state = match nmsim_benches::bench_state(sys) {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        };
        let q: [f64; g::N_Q] = *runtime::system::fixed(&state.q);
        let u: [f64; g::N_Q] = *runtime::system::fixed(&state.u);
        let tau: [f64; g::N_Q] = *runtime::system::fixed(&state.tau);
        let point_forces = [[0.0; 3]; g::N_FORCE_POINTS];
        let tensions = [0.0; g::N_MUSCLES];
        let mut m = [0.0; g::N_Q * g::N_Q];
        let mut f = [0.0; g::N_Q];
        let mut step = || -> [f64; g::N_Q] {
            g::mass_matrix(black_box(&q), &mut m);
            g::forcing(
                black_box(&q),
                black_box(&u),
                black_box(&tau),
                &point_forces,
                &tensions,
                &mut f,
            );
            if let Err(e) = ltdl_factor(&mut m, g::N_Q, &g::COORDINATE_PARENTS) {
                panic!("{e}");
            }
            let mut udot = f;
            ltdl_solve(&m, g::N_Q, &g::COORDINATE_PARENTS, &mut udot);
            udot
        };
        // The direct path must agree with the trait path it is compared to.
        let worst = step()
            .iter()
            .zip(&state.udot)
            .map(|(a, b)| (a - b).abs() / (1.0 + b.abs()))
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-9,
            "{}: direct and trait forward dynamics differ by {worst:e}",
            stringify!($module)
        );
        $c.benchmark_group(stringify!($module))
            .bench_function("direct_forward_dynamics", |b| b.iter(|| black_box(step())));
    }};
}

/// The generated code's trigonometry batch against libm, at kudo_skeleton's 21 angles.
fn trig(c: &mut Criterion) {
    let sys = generated::find("kudo_skeleton").expect("kudo_skeleton is generated");
    let state = match nmsim_benches::bench_state(sys) {
        Ok(d) => d,
        Err(e) => panic!("{e}"),
    };
    let angles: [f64; 21] = state.q[3..24].try_into().expect("24 coordinates");
    let mut group = c.benchmark_group("trig");
    group.bench_function("batch_21", |b| {
        b.iter(|| runtime::trig::sin_cos(black_box(angles)))
    });
    group.bench_function("libm_21", |b| {
        b.iter(|| {
            let x = black_box(angles);
            let (mut s, mut c) = ([0.0; 21], [0.0; 21]);
            for i in 0..21 {
                (s[i], c[i]) = x[i].sin_cos();
            }
            (s, c)
        })
    });
}

fn benches(c: &mut Criterion) {
    trig(c);
    for sys in generated::systems() {
        trait_path(c, *sys);
    }
    macro_rules! direct {
        ($module:ident) => {
            direct_path!(c, $module)
        };
    }
    nmsim_benches::for_each_generated_module!(direct);
}

criterion_group! {
    name = dynamics;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_millis(1500))
        .sample_size(40);
    targets = benches
}
criterion_main!(dynamics);

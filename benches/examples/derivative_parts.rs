//! Times the parts of one musculoskeletal state-derivative evaluation (muscle paths, forward
//! dynamics, Hill models, contact kinematics) at a fixed state: `cargo run --release -p
//! nmsim-benches --example derivative_parts [MODEL]` (default kudo2seg). A diagnostic, not a
//! benchmark of record: `cargo xtask bench` times the full derivative with criterion.
use runtime::integrate::{LinearlyImplicitOde, Ode};
use runtime::musculoskeletal::*;
use std::hint::black_box;
use std::time::Instant;

fn time(name: &str, mut f: impl FnMut()) {
    for _ in 0..1000 {
        f();
    }
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let n = 20000;
        let s = Instant::now();
        for _ in 0..n {
            f();
        }
        best = best.min(s.elapsed().as_secs_f64() / n as f64 * 1e9);
    }
    println!("{name:30} {best:8.0} ns");
}

fn main() {
    let model = std::env::args().nth(1).unwrap_or("kudo2seg".into());
    let sys = generated::find(&model).unwrap();
    let n = sys.n_q();
    let nm = sys.muscle_names().len();
    let mut q = vec![0.0; n];
    q[1] = 0.93;
    for (i, v) in q.iter_mut().enumerate() {
        if i > 2 {
            *v = 0.05 * ((i as f64) * 1.3).sin();
        }
    }
    let u: Vec<f64> = (0..n).map(|i| 0.3 * ((i as f64) * 0.7).cos()).collect();
    let init = initial_state(sys, &q, &u, &vec![0.05; nm]).unwrap();
    let mut ode = MusculoskeletalOde::new(sys, Box::new(ConstantStimulation(0.05)));
    let x = init.x.clone();
    let mut dx = vec![0.0; x.len()];
    time("derivative", || {
        ode.derivative(0.0, black_box(&x), &mut dx).unwrap()
    });
    // The Rosenbrock-W step's extra work: one Jacobian update per step (every call here
    // refreshes what is refreshed per step; the moment arms are refreshed every few steps),
    // one shifted solve per stage.
    ode.derivative(0.0, &x, &mut dx).unwrap();
    let f0 = dx.clone();
    time("update_jacobian", || {
        ode.update_jacobian(0.0, black_box(&x), &f0).unwrap()
    });
    let mut shift = 1e-4;
    let mut v = dx.clone();
    time("solve_shifted (new shift)", || {
        shift *= 1.000001;
        v.copy_from_slice(&f0);
        ode.solve_shifted(shift, &mut v).unwrap()
    });
    time("solve_shifted (same shift)", || {
        v.copy_from_slice(&f0);
        ode.solve_shifted(shift, &mut v).unwrap()
    });
    let (mut l, mut s) = (vec![0.0; nm], vec![0.0; nm]);
    let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
    time("muscle_paths", || {
        sys.muscle_paths(black_box(&q), &u, &mut l, &mut s, &mut lines)
    });
    let nc = sys.contact_points().len();
    let (mut p, mut v) = (vec![[0.0; 3]; nc], vec![[0.0; 3]; nc]);
    time("contact_kinematics", || {
        sys.contact_kinematics(black_box(&q), &u, &mut p, &mut v)
    });
    let tau = vec![0.0; n];
    let pf = vec![[1.0; 3]; sys.force_points().len()];
    let t = vec![100.0; nm];
    let zero_t = vec![0.0; nm];
    let mut ud = vec![0.0; n];
    time("accelerations", || {
        sys.accelerations(black_box(&q), &u, &tau, &pf, &t, &lines, &mut ud)
    });
    time("accelerations (zero tension)", || {
        sys.accelerations(black_box(&q), &u, &tau, &pf, &zero_t, &lines, &mut ud)
    });
    let mut m = vec![0.0; n * n];
    time("mass_matrix", || sys.mass_matrix(black_box(&q), &mut m));
    let mut f = vec![0.0; n];
    time("forcing_with_tensions", || {
        sys.forcing_with_tensions(black_box(&q), &u, &tau, &pf, &t, &mut f)
    });
    time("forcing", || {
        sys.forcing(black_box(&q), &u, &tau, &pf, &mut f)
    });
    let params = sys.muscle_params();
    time("hill x nm", || {
        for i in 0..nm {
            let o = runtime::muscle::evaluate(
                &params[i],
                &runtime::muscle::MuscleState {
                    activation: 0.05,
                    l_ce: params[i].l_ce_opt,
                },
                0.05,
                black_box(l[i]),
            );
            black_box(o);
        }
    });
}

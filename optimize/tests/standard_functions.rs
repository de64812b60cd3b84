//! The optimisers on standard test functions with known minima.

use optimize::functions::{ellipsoid, rastrigin, rosenbrock, sphere, TestProblem};
use optimize::{
    run, Bounds, Bremermann, BremermannSettings, Cmaes, CmaesSettings, Compass, CompassSettings,
    Optimizer, Problem, RunSettings, SerialEvaluator,
};

fn minimise<O: Optimizer>(opt: O, p: &TestProblem, max_evals: u64) -> (Vec<f64>, f64, u64) {
    let dir = tempfile::tempdir().unwrap();
    let s = RunSettings {
        max_evaluations: Some(max_evals),
        skip_fsync: true,
        ..Default::default()
    };
    let summary = run(
        opt,
        vec![],
        &SerialEvaluator(p),
        dir.path(),
        &s,
        &mut |_| {},
    )
    .unwrap();
    let best = summary.best.unwrap();
    (best.x, best.value, summary.evaluations)
}

#[test]
fn cmaes_finds_the_sphere_minimum() {
    let p = TestProblem {
        function: sphere,
        bounds: Bounds::uniform(10, -5.0, 5.0).unwrap(),
    };
    let x0 = vec![3.0; 10];
    let o = Cmaes::new(CmaesSettings::default(), p.bounds().clone(), &x0, 1).unwrap();
    let (x, v, evals) = minimise(o, &p, 20_000);
    assert!(v < 1e-10, "sphere: best {v} after {evals} evaluations");
    assert!(x.iter().all(|xi| xi.abs() < 1e-4));
    // Hansen's tutorial: about 1e3 to 2e3 evaluations to 1e-10 at n = 10.
    assert!(evals < 20_000);
}

#[test]
fn cmaes_solves_rosenbrock_in_8_dimensions() {
    let p = TestProblem {
        function: rosenbrock,
        bounds: Bounds::uniform(8, -5.0, 5.0).unwrap(),
    };
    let x0 = vec![0.0; 8];
    let s = CmaesSettings {
        sigma0: 0.1,
        ..Default::default()
    };
    let o = Cmaes::new(s, p.bounds().clone(), &x0, 3).unwrap();
    let (x, v, _) = minimise(o, &p, 40_000);
    assert!(v < 1e-8, "rosenbrock: best {v}");
    assert!(x.iter().all(|xi| (xi - 1.0).abs() < 1e-3), "{x:?}");
}

/// Evaluations until the best value first fell below `target` within `max_evals`, or `None`.
fn evaluations_to(o: Cmaes, p: &TestProblem, target: f64, max_evals: u64) -> Option<u64> {
    let dir = tempfile::tempdir().unwrap();
    let s = RunSettings {
        max_evaluations: Some(max_evals),
        skip_fsync: true,
        ..Default::default()
    };
    let mut reached = None;
    run(o, vec![], &SerialEvaluator(p), dir.path(), &s, &mut |g| {
        if reached.is_none() && g.best.is_some_and(|b| b.value < target) {
            reached = Some(g.evaluations);
        }
    })
    .unwrap();
    reached
}

#[test]
fn diagonal_cmaes_learns_the_scales_of_a_separable_ellipsoid_faster() {
    // n = 40, condition 10⁶. Ros and Hansen (2008): sep-CMA-ES needs of the order of 10⁴
    // evaluations here; full CMA-ES, which must learn an n × n matrix at rate c_μ ~ 1/n², a
    // few times as many.
    let n = 40;
    let p = TestProblem {
        function: ellipsoid,
        bounds: Bounds::uniform(n, -5.0, 5.0).unwrap(),
    };
    let x0 = vec![2.0; n];
    let settings = |diagonal| CmaesSettings {
        sigma0: 0.2,
        diagonal,
        ..Default::default()
    };
    let run = |diagonal, seed| {
        let o = Cmaes::new(settings(diagonal), p.bounds().clone(), &x0, seed).unwrap();
        evaluations_to(o, &p, 1e-8, 200_000)
    };
    let sep = run(true, 5).expect("sep-CMA-ES reaches 1e-8");
    let full = run(false, 5).expect("CMA-ES reaches 1e-8");
    eprintln!("ellipsoid n = 40 to 1e-8: sep-CMA-ES {sep}, CMA-ES {full} evaluations");
    assert!(sep < 40_000, "sep-CMA-ES took {sep}");
    assert!(2 * sep < full, "sep {sep} against full {full}");
    // On a non-separable function it still converges (more slowly): Rosenbrock in 4-D.
    let q = TestProblem {
        function: rosenbrock,
        bounds: Bounds::uniform(4, -5.0, 5.0).unwrap(),
    };
    let o = Cmaes::new(
        CmaesSettings {
            sigma0: 0.1,
            diagonal: true,
            ..Default::default()
        },
        q.bounds().clone(),
        &[0.0; 4],
        9,
    )
    .unwrap();
    assert!(evaluations_to(o, &q, 1e-8, 100_000).is_some());
}

#[test]
fn cmaes_with_a_large_population_finds_rastrigins_global_minimum() {
    // Rastrigin has 10ⁿ local minima; with a large population (Hansen & Kern 2004) CMA-ES
    // finds the global one in 5 dimensions.
    let p = TestProblem {
        function: rastrigin,
        bounds: Bounds::uniform(5, -5.12, 5.12).unwrap(),
    };
    let x0 = vec![3.0; 5];
    let s = CmaesSettings {
        sigma0: 0.3,
        population: 100,
        ..Default::default()
    };
    let o = Cmaes::new(s, p.bounds().clone(), &x0, 11).unwrap();
    let (x, v, _) = minimise(o, &p, 60_000);
    assert!(v < 1e-8, "rastrigin: best {v} at {x:?}");
}

#[test]
fn cmaes_respects_the_bounds() {
    // The minimum of the sphere shifted to x = −2 lies outside [0, 1]: the best feasible
    // point is the corner 0.
    let p = TestProblem {
        function: |x: &[f64]| x.iter().map(|v| (v + 2.0).powi(2)).sum(),
        bounds: Bounds::uniform(4, 0.0, 1.0).unwrap(),
    };
    let o = Cmaes::new(CmaesSettings::default(), p.bounds().clone(), &[0.5; 4], 5).unwrap();
    let (x, v, _) = minimise(o, &p, 5_000);
    assert!(x.iter().all(|xi| (0.0..=1.0).contains(xi)));
    assert!((v - 16.0).abs() < 1e-6, "{v}");
}

#[test]
fn bremermann_finds_the_sphere_minimum() {
    let p = TestProblem {
        function: sphere,
        bounds: Bounds::uniform(5, -5.0, 5.0).unwrap(),
    };
    let s = BremermannSettings {
        step: 0.05,
        ..Default::default()
    };
    let o = Bremermann::new(s, p.bounds().clone(), &[2.0; 5], 2).unwrap();
    let (_, v, evals) = minimise(o, &p, 20_000);
    // On a quadratic the quartic fit is exact, so each line search lands on the line's
    // minimum.
    assert!(v < 1e-8, "sphere: best {v} after {evals}");
}

#[test]
fn bremermann_improves_rosenbrock() {
    let p = TestProblem {
        function: rosenbrock,
        bounds: Bounds::uniform(4, -5.0, 5.0).unwrap(),
    };
    let o = Bremermann::new(
        BremermannSettings::default(),
        p.bounds().clone(),
        &[-1.0; 4],
        9,
    )
    .unwrap();
    let (_, v, _) = minimise(o, &p, 30_000);
    let start = rosenbrock(&[-1.0; 4]);
    assert!(v < 1e-2 * start, "rosenbrock: {start} -> {v}");
}

#[test]
fn cmaes_score_start_evaluates_the_start_first_and_then_samples_as_without_it() {
    let b = Bounds::uniform(6, -5.0, 5.0).unwrap();
    let x0 = [1.0, -2.0, 0.5, 3.0, -1.0, 2.0];
    let with = CmaesSettings {
        sigma0: 0.2,
        score_start: true,
        ..Default::default()
    };
    let without = CmaesSettings {
        score_start: false,
        ..with.clone()
    };
    let mut a = Cmaes::new(with, b.clone(), &x0, 3).unwrap();
    let mut c = Cmaes::new(without, b, &x0, 3).unwrap();
    let start = a.ask();
    assert_eq!(start, vec![x0.to_vec()]);
    assert_eq!(a.ask(), start, "asking twice gives the same batch");
    a.tell(&[sphere(&x0)]);
    assert_eq!(a.best().unwrap(), (&x0[..], sphere(&x0)));
    assert_eq!(a.iteration(), 0);
    for _ in 0..20 {
        let batch = a.ask();
        assert_eq!(
            batch,
            c.ask(),
            "the same samples as a run without the start batch"
        );
        let values: Vec<f64> = batch.iter().map(|x| sphere(x)).collect();
        a.tell(&values);
        c.tell(&values);
        assert!(a.best().unwrap().1 <= sphere(&x0));
    }
    assert_eq!(a.iteration(), c.iteration());
}

#[test]
fn compass_search_finds_the_sphere_and_ellipsoid_minima_to_its_smallest_step() {
    // The ellipsoid's axes differ by 10⁶ in curvature; per-coordinate steps need no scaling.
    // The start is off the grid of the first step (0.05 of the range 10: multiples of 0.5), so
    // the search cannot land on the minimum exactly and has to shrink its steps to get close.
    for f in [sphere as fn(&[f64]) -> f64, ellipsoid] {
        let p = TestProblem {
            function: f,
            bounds: Bounds::uniform(8, -5.0, 5.0).unwrap(),
        };
        let s = CompassSettings {
            step: 0.05,
            min_step: 1e-9,
            max_step: 0.2,
            stagnation_iterations: 100,
        };
        let o = Compass::new(
            s,
            p.bounds().clone(),
            &[2.03, -1.07, 3.11, 0.47, -3.93, 1.58, -2.41, 4.62],
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let settings = RunSettings {
            max_evaluations: Some(100_000),
            skip_fsync: true,
            ..Default::default()
        };
        let summary = run(
            o,
            vec![],
            &SerialEvaluator(&p),
            dir.path(),
            &settings,
            &mut |_| {},
        )
        .unwrap();
        let best = summary.best.unwrap();
        let (x, v, evals) = (best.x, best.value, summary.evaluations);
        assert!(
            summary.stop.contains("smallest step"),
            "stopped by `{}`",
            summary.stop
        );
        assert!(v < 1e-8, "best {v} after {evals} evaluations");
        assert!(x.iter().all(|xi| xi.abs() < 1e-4), "{x:?}");
        // Separable: the combined moves walk all coordinates together, so far fewer
        // evaluations than coordinate-by-coordinate descent.
        assert!(evals < 10_000, "{evals} evaluations");
    }
}

#[test]
fn compass_search_improves_rosenbrock() {
    let p = TestProblem {
        function: rosenbrock,
        bounds: Bounds::uniform(4, -5.0, 5.0).unwrap(),
    };
    let s = CompassSettings {
        step: 0.05,
        min_step: 1e-8,
        max_step: 0.2,
        stagnation_iterations: 100,
    };
    let o = Compass::new(s, p.bounds().clone(), &[-1.0; 4]).unwrap();
    let (_, v, _) = minimise(o, &p, 30_000);
    let start = rosenbrock(&[-1.0; 4]);
    // A coordinate search crawls along the curved valley, but it descends.
    assert!(v < 1e-2 * start, "rosenbrock: {start} -> {v}");
}

/// A staircase descending to 0 at the lower bound: `Σ ⌊x_i / 0.02⌋` on `[0, 1]ⁿ`, flat within
/// each step, like a parameter rounded to a resolution.
fn staircase(x: &[f64]) -> f64 {
    x.iter().map(|v| (v / 0.02).floor()).sum()
}

#[test]
fn min_std_keeps_every_coordinate_above_it_and_still_descends() {
    let p = TestProblem {
        function: staircase,
        bounds: Bounds::uniform(10, 0.0, 1.0).unwrap(),
    };
    for diagonal in [true, false] {
        let outcome = |min_std: f64| {
            let mut o = Cmaes::new(
                CmaesSettings {
                    // A tenth of a step: most samples land on the mean's step.
                    sigma0: 0.002,
                    diagonal,
                    min_std,
                    ..Default::default()
                },
                p.bounds().clone(),
                &[0.71; 10],
                3,
            )
            .unwrap();
            let mut best = f64::INFINITY;
            while o.evaluations() < 6000 && o.stop_reason().is_none() {
                let xs = o.ask();
                let values: Vec<f64> = xs.iter().map(|x| staircase(x)).collect();
                best = values.iter().cloned().fold(best, f64::min);
                o.tell(&values);
                let smallest = o.coordinate_std().into_iter().fold(f64::MAX, f64::min);
                assert!(
                    smallest >= min_std * (1.0 - 1e-12),
                    "diagonal {diagonal}: a coordinate's std {smallest} < min_std {min_std}"
                );
            }
            best
        };
        let with = outcome(0.02);
        // Without the floor the run reaches it too (ties rank arbitrarily, so σ random-walks
        // up until a sample crosses a step); the floor must not get in the way.
        assert_eq!(
            with, 0.0,
            "diagonal {diagonal}: with min_std the run reaches the bottom"
        );
    }
}

#[test]
fn bad_settings_are_rejected() {
    let b = Bounds::uniform(2, 0.0, 1.0).unwrap();
    let bad_sigma = CmaesSettings {
        sigma0: 0.0,
        ..Default::default()
    };
    assert!(Cmaes::new(bad_sigma, b.clone(), &[0.5, 0.5], 0).is_err());
    let bad_min_std = CmaesSettings {
        min_std: -0.1,
        ..Default::default()
    };
    let err = Cmaes::new(bad_min_std, b.clone(), &[0.5, 0.5], 0).unwrap_err();
    assert!(err.contains("min_std"), "{err}");
    assert!(Cmaes::new(CmaesSettings::default(), b.clone(), &[0.5], 0).is_err());
    let err = Cmaes::new(CmaesSettings::default(), b.clone(), &[0.5, 2.0], 0).unwrap_err();
    assert!(err.contains("parameter 1"), "{err}");
    assert!(Bremermann::new(BremermannSettings::default(), b, &[1.5, 0.5], 0).is_err());
}

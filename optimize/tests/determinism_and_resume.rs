//! A seed gives the same run on any number of threads, and a run killed after any batch
//! resumes to exactly the uninterrupted result (files included).

use std::fs;
use std::path::Path;

use optimize::functions::{rastrigin, TestProblem};
use optimize::{
    resume, run, Bounds, Bremermann, BremermannSettings, Cmaes, CmaesSettings, Compass,
    CompassSettings, Evaluation, Optimizer, Problem, RayonEvaluator, RunError, RunSettings,
    SerialEvaluator,
};

/// A problem with terms, slow enough that threads interleave.
struct Terms;
impl Problem for Terms {
    fn bounds(&self) -> &Bounds {
        static B: std::sync::OnceLock<Bounds> = std::sync::OnceLock::new();
        B.get_or_init(|| Bounds::uniform(6, -3.0, 3.0).unwrap())
    }
    fn term_names(&self) -> Vec<String> {
        vec!["rastrigin".into(), "norm1".into()]
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        let mut r = rastrigin(x);
        // busy work so that candidates finish out of order on several threads
        for _ in 0..(2000.0 * x[0].abs()) as usize {
            r = std::hint::black_box(r);
        }
        let n1: f64 = x.iter().map(|v| v.abs()).sum();
        Evaluation {
            value: r + 0.1 * n1,
            terms: vec![r, n1],
        }
    }
}

fn cmaes() -> Cmaes {
    Cmaes::new(
        CmaesSettings::default(),
        Terms.bounds().clone(),
        &[1.0; 6],
        42,
    )
    .unwrap()
}

fn files(dir: &Path) -> (String, String, String) {
    (
        fs::read_to_string(dir.join("checkpoint.json")).unwrap(),
        fs::read_to_string(dir.join("history.csv")).unwrap(),
        fs::read_to_string(dir.join("best.json")).unwrap(),
    )
}

fn limit(n: u64) -> RunSettings {
    RunSettings {
        max_iterations: Some(n),
        skip_fsync: true,
        ..Default::default()
    }
}

#[test]
fn one_seed_gives_the_same_run_on_one_and_two_threads() {
    let one = tempfile::tempdir().unwrap();
    let two = tempfile::tempdir().unwrap();
    let e1 = RayonEvaluator::new(&Terms, 1).unwrap();
    let e2 = RayonEvaluator::new(&Terms, 2).unwrap();
    let s1 = run(
        cmaes(),
        Terms.term_names(),
        &e1,
        one.path(),
        &limit(40),
        &mut |_| {},
    )
    .unwrap();
    let s2 = run(
        cmaes(),
        Terms.term_names(),
        &e2,
        two.path(),
        &limit(40),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(s1.best, s2.best);
    assert_eq!(files(one.path()), files(two.path()));
}

#[test]
fn a_cmaes_run_resumed_after_any_batch_equals_the_uninterrupted_run() {
    let whole = tempfile::tempdir().unwrap();
    let e = SerialEvaluator(&Terms);
    run(
        cmaes(),
        Terms.term_names(),
        &e,
        whole.path(),
        &limit(30),
        &mut |_| {},
    )
    .unwrap();
    let reference = files(whole.path());
    for stop_after in [1u64, 7, 29] {
        let dir = tempfile::tempdir().unwrap();
        run(
            cmaes(),
            Terms.term_names(),
            &e,
            dir.path(),
            &limit(stop_after),
            &mut |_| {},
        )
        .unwrap();
        // a kill between the history row and the checkpoint leaves an extra row
        let mut h = fs::OpenOptions::new()
            .append(true)
            .open(dir.path().join("history.csv"))
            .unwrap();
        std::io::Write::write_all(&mut h, b"999,999,999,1,1,1,1\n").unwrap();
        resume::<Cmaes, _>(&e, dir.path(), &limit(30), &mut |_| {}).unwrap();
        assert_eq!(files(dir.path()), reference, "resumed after {stop_after}");
    }
}

#[test]
fn a_bremermann_run_resumed_mid_iteration_equals_the_uninterrupted_run() {
    let p = TestProblem {
        function: rastrigin,
        bounds: Bounds::uniform(5, -5.12, 5.12).unwrap(),
    };
    let make = || {
        Bremermann::new(
            BremermannSettings::default(),
            p.bounds().clone(),
            &[2.0; 5],
            7,
        )
        .unwrap()
    };
    let e = SerialEvaluator(&p);
    let whole = tempfile::tempdir().unwrap();
    let all = RunSettings {
        max_evaluations: Some(400),
        skip_fsync: true,
        ..Default::default()
    };
    run(make(), vec![], &e, whole.path(), &all, &mut |_| {}).unwrap();
    // stop after 3 evaluations: in the middle of an iteration's two batches
    let dir = tempfile::tempdir().unwrap();
    let part = RunSettings {
        max_evaluations: Some(3),
        skip_fsync: true,
        ..Default::default()
    };
    run(make(), vec![], &e, dir.path(), &part, &mut |_| {}).unwrap();
    resume::<Bremermann, _>(&e, dir.path(), &all, &mut |_| {}).unwrap();
    assert_eq!(files(dir.path()), files(whole.path()));
}

#[test]
fn a_compass_run_resumed_between_its_poll_and_combine_batches_equals_the_uninterrupted_run() {
    let p = TestProblem {
        function: rastrigin,
        bounds: Bounds::uniform(5, -5.12, 5.12).unwrap(),
    };
    let make = || {
        let s = CompassSettings {
            step: 0.02,
            ..Default::default()
        };
        Compass::new(s, p.bounds().clone(), &[2.0, -1.3, 0.4, 3.1, -2.2]).unwrap()
    };
    let whole = tempfile::tempdir().unwrap();
    let all = RunSettings {
        max_iterations: Some(12),
        skip_fsync: true,
        ..Default::default()
    };
    // Two threads for the whole run, one for the pieces: the search draws no random numbers
    // and sees whole batches, so neither changes it.
    let e2 = RayonEvaluator::new(&p, 2).unwrap();
    run(make(), vec![], &e2, whole.path(), &all, &mut |_| {}).unwrap();
    let e = SerialEvaluator(&p);
    // 1 + 10 evaluations: the start and the first poll, before its combine batch.
    for stop_after in [1u64, 11, 40] {
        let dir = tempfile::tempdir().unwrap();
        let part = RunSettings {
            max_evaluations: Some(stop_after),
            skip_fsync: true,
            ..Default::default()
        };
        run(make(), vec![], &e, dir.path(), &part, &mut |_| {}).unwrap();
        resume::<Compass, _>(&e, dir.path(), &all, &mut |_| {}).unwrap();
        assert_eq!(
            files(dir.path()),
            files(whole.path()),
            "resumed after {stop_after}"
        );
    }
}

#[test]
fn resume_errors_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let e = SerialEvaluator(&Terms);
    let missing = resume::<Cmaes, _>(&e, dir.path(), &limit(1), &mut |_| {}).unwrap_err();
    assert!(matches!(missing, RunError::Missing { .. }), "{missing}");
    fs::write(dir.path().join("checkpoint.json"), "{ not json").unwrap();
    let bad = resume::<Cmaes, _>(&e, dir.path(), &limit(1), &mut |_| {}).unwrap_err();
    let msg = bad.to_string();
    assert!(msg.contains("checkpoint.json"), "{msg}");
    // a new run refuses to overwrite an existing one
    let exists = run(cmaes(), vec![], &e, dir.path(), &limit(1), &mut |_| {}).unwrap_err();
    assert!(matches!(exists, RunError::Exists { .. }), "{exists}");
    // the checkpoint's optimiser must be the one asked for
    let other = tempfile::tempdir().unwrap();
    run(cmaes(), vec![], &e, other.path(), &limit(1), &mut |_| {}).unwrap();
    let wrong = resume::<Bremermann, _>(&e, other.path(), &limit(2), &mut |_| {}).unwrap_err();
    assert!(matches!(wrong, RunError::BadCheckpoint { .. }), "{wrong}");
    assert_eq!(cmaes().name(), "cmaes");
}

/// Sphere, except at one point: there the value is `start_value` and the terms NaN (a walking
/// candidate whose simulation failed: a finite penalty with NaN terms, or no value at all).
struct FailsAtStart {
    start: Vec<f64>,
    start_value: f64,
}
impl Problem for FailsAtStart {
    fn bounds(&self) -> &Bounds {
        static B: std::sync::OnceLock<Bounds> = std::sync::OnceLock::new();
        B.get_or_init(|| Bounds::uniform(4, -3.0, 3.0).unwrap())
    }
    fn term_names(&self) -> Vec<String> {
        vec!["sphere".into()]
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        if x == self.start.as_slice() {
            return Evaluation {
                value: self.start_value,
                terms: vec![f64::NAN],
            };
        }
        let v: f64 = x.iter().map(|xi| xi * xi).sum();
        Evaluation {
            value: v,
            terms: vec![v],
        }
    }
}

#[test]
fn runs_whose_start_fails_resume_after_any_batch() {
    // JSON has no NaN or inf: checkpoints write them as strings (optimize's `nonfinite`), so a
    // run is resumable while its only value is the failed start's.
    let start = vec![1.3, -0.7, 2.1, 0.4];
    for start_value in [f64::NAN, f64::INFINITY, 1e10] {
        let p = FailsAtStart {
            start: start.clone(),
            start_value,
        };
        let e = SerialEvaluator(&p);
        let compass = || Compass::new(CompassSettings::default(), p.bounds().clone(), &start);
        let bremermann =
            || Bremermann::new(BremermannSettings::default(), p.bounds().clone(), &start, 5);
        let cmaes = || {
            let s = CmaesSettings {
                score_start: true,
                ..Default::default()
            };
            Cmaes::new(s, p.bounds().clone(), &start, 5)
        };
        let all = RunSettings {
            max_iterations: Some(6),
            skip_fsync: true,
            ..Default::default()
        };
        let part = RunSettings {
            max_evaluations: Some(1),
            skip_fsync: true,
            ..Default::default()
        };
        macro_rules! check {
            ($make:expr, $ty:ty, $name:literal) => {{
                let whole = tempfile::tempdir().unwrap();
                run(
                    $make().unwrap(),
                    vec![],
                    &e,
                    whole.path(),
                    &all,
                    &mut |_| {},
                )
                .unwrap();
                let dir = tempfile::tempdir().unwrap();
                run($make().unwrap(), vec![], &e, dir.path(), &part, &mut |_| {}).unwrap();
                let checkpoint = fs::read_to_string(dir.path().join("checkpoint.json")).unwrap();
                resume::<$ty, _>(&e, dir.path(), &all, &mut |_| {}).unwrap_or_else(|err| {
                    panic!(
                        "{} with start value {start_value}: {err}\n{checkpoint}",
                        $name
                    )
                });
                assert_eq!(
                    files(dir.path()),
                    files(whole.path()),
                    "{} with start value {start_value}",
                    $name
                );
            }};
        }
        check!(compass, Compass, "compass");
        check!(bremermann, Bremermann, "Bremermann");
        check!(cmaes, Cmaes, "CMA-ES with score_start");
    }
}

//! Tests of `nmsim torque-angle` (thesis figures 5.6 to 5.9) on kudo2seg.
//!
//! The committed figures and CSV files in `docs/figures/kudo2seg/` come from
//! `nmsim torque-angle --out-dir docs/figures/kudo2seg --range-deg=-30,30 --step-deg 1`.

use nmsim::commands::torque_angle;

use clap::Parser;
use runtime::muscle::{contraction, isometric_fibre_length, tendon_force};
use runtime::system::System;
use std::path::PathBuf;
use torque_angle::{sweep, Curves, TorqueAngleArgs, LUMBAR};

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    args: TorqueAngleArgs,
}

fn parse(argv: &[&str]) -> Result<TorqueAngleArgs, clap::Error> {
    Cli::try_parse_from(std::iter::once("torque-angle").chain(argv.iter().copied())).map(|c| c.args)
}

fn kudo2seg() -> &'static dyn System {
    generated::find("kudo2seg").expect("kudo2seg is generated")
}

fn index(system: &dyn System, name: &str) -> usize {
    system
        .coordinate_names()
        .iter()
        .position(|c| *c == name)
        .unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("nmsim-torque-angle-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Lumbar torque at the neutral posture, recomputed independently: moment arms by central
/// differences of the path lengths (not `System::moment_arms`, which goes through the
/// forcing), forces from the isometric CE length checked to have zero contraction velocity.
#[test]
fn neutral_torque_equals_finite_difference_arms_times_forces() {
    let s = kudo2seg();
    let n = s.n_q();
    let n_m = s.muscle_names().len();
    let zeros = vec![0.0; n];
    let lengths_at = |q: &[f64]| {
        let (mut l, mut v) = (vec![0.0; n_m], vec![0.0; n_m]);
        let mut lines = vec![[0.0; 6]; s.muscle_segments()];
        s.muscle_paths(q, &zeros, &mut l, &mut v, &mut lines);
        l
    };
    let l0 = lengths_at(&zeros);
    // Forces at full activation, with the equilibrium checked through the contraction dynamics.
    let forces: Vec<f64> = s
        .muscle_params()
        .iter()
        .zip(&l0)
        .map(|(p, &l)| {
            if l <= p.l_slack {
                return 0.0;
            }
            let l_ce = isometric_fibre_length(p, 1.0, l).unwrap();
            let c = contraction(p, 1.0, l_ce, l);
            assert!(c.v_ce.abs() < 1e-9, "not isometric: v_ce = {}", c.v_ce);
            tendon_force(p, l_ce, l)
        })
        .collect();
    for name in LUMBAR {
        let k = index(s, name);
        let h = 1e-6;
        let (mut qp, mut qm) = (zeros.clone(), zeros.clone());
        qp[k] = h;
        qm[k] = -h;
        let (lp, lm) = (lengths_at(&qp), lengths_at(&qm));
        let (mut pos, mut neg) = (0.0, 0.0);
        for m in 0..n_m {
            let arm = -(lp[m] - lm[m]) / (2.0 * h);
            let t = arm * forces[m];
            // Muscles that do not cross the joint have exactly zero arm in the sweep; here
            // rounding leaves ~1e-10 m, so count only real arms.
            if arm.abs() > 1e-7 {
                if t > 0.0 {
                    pos += t;
                } else {
                    neg += t;
                }
            }
        }
        let c = sweep(s, k, &[0.0], 1.0).unwrap();
        let tol = 1e-6 * (pos - neg);
        assert!(
            (c.positive[0] - pos).abs() < tol && (c.negative[0] - neg).abs() < tol,
            "{name}: sweep ({}, {}) vs finite differences ({pos}, {neg})",
            c.positive[0],
            c.negative[0]
        );
        // A real trunk has hundreds of N·m of capacity each way; zero would mean no muscles.
        assert!(pos > 50.0 && neg < -50.0, "{name}: ({pos}, {neg})");
    }
}

fn lumbar(name: &str, range: (f64, f64)) -> Curves {
    let s = kudo2seg();
    let angles = torque_angle::angle_grid(range.0, range.1, 2.0);
    sweep(s, index(s, name), &angles, 1.0).unwrap()
}

/// The model is left–right symmetric, so bending and rotation curves are odd: the positive
/// group at θ equals minus the negative group at −θ, and the net torque and passive moment are
/// odd in θ.
#[test]
fn bending_and_rotation_are_mirror_symmetric() {
    for name in ["lumbar_bending", "lumbar_rotation"] {
        let c = lumbar(name, (-30.0, 30.0));
        let n = c.angles_deg.len();
        let (net, scale) = (c.net(), c.positive[n / 2]);
        for i in 0..n {
            let j = n - 1 - i;
            assert_eq!(c.angles_deg[i], -c.angles_deg[j]);
            assert!(
                (c.positive[i] + c.negative[j]).abs() < 1e-9 * scale,
                "{name} at {} deg: {} vs {}",
                c.angles_deg[i],
                c.positive[i],
                -c.negative[j]
            );
            assert!((net[i] + net[j]).abs() < 1e-9 * scale);
            assert!((c.passive_joint[i] + c.passive_joint[j]).abs() < 1e-9);
        }
    }
}

/// Physical shape of the curves (documented in docs/torque-angle.md): finite everywhere; the
/// groups have their signs; the passive joint moment is strictly decreasing and the passive
/// (zero-activation) muscle torque non-increasing in the angle, both resisting the motion;
/// bending and rotation towards one side stretch the opposite muscles, so the net torque of
/// all fully active muscles pulls back, opposite in sign to the angle; in flexion–extension
/// the rectus abdominis flexes and the multifidus extends over the whole range.
#[test]
fn curves_are_finite_with_the_expected_signs() {
    for name in LUMBAR {
        let c = lumbar(name, (-30.0, 30.0));
        let net = c.net();
        for (i, &a) in c.angles_deg.iter().enumerate() {
            assert!(c.positive[i].is_finite() && c.negative[i].is_finite());
            assert!(c.positive[i] >= 0.0 && c.negative[i] <= 0.0);
            assert!(c.muscle_torque[i].iter().all(|t| t.is_finite()));
            let sum: f64 = c.muscle_torque[i].iter().sum();
            assert!((sum - net[i]).abs() < 1e-9 * (c.positive[i] - c.negative[i]));
            if i > 0 {
                assert!(c.passive_joint[i] < c.passive_joint[i - 1], "{name}");
                assert!(
                    c.passive_muscles[i] <= c.passive_muscles[i - 1] + 1e-9,
                    "{name} at {} deg: passive muscle torque rises",
                    c.angles_deg[i]
                );
            }
            if name != "lumbar_extension" && a.abs() > 1.0 {
                assert!(net[i] * a < 0.0, "{name} at {a} deg: net {}", net[i]);
            }
        }
        // Muscles that cannot reach the lumbar joint have no moment arm about it.
        for absent in [
            "SOLEU_r",
            "EXTOB1_r",
            "QUADLUMB_MID_l",
            "LONGISTHOR_THOR2_r",
        ] {
            assert!(!c.muscles.iter().any(|m| m == absent), "{name}: {absent}");
        }
        assert_eq!(c.muscles.len(), 32, "{name}: {:?}", c.muscles);
        assert!(c.muscles.iter().any(|m| m.starts_with("PSOASM")));
    }
    let c = lumbar("lumbar_extension", (-30.0, 30.0));
    let col = |m: &str| c.muscles.iter().position(|x| x == m).unwrap();
    let (recabd, mulfid) = (col("RECABD_r"), col("MULFID_r"));
    for row in &c.muscle_torque {
        assert!(row[recabd] < 0.0 && row[mulfid] > 0.0);
    }
}

#[test]
fn run_writes_csv_and_png_and_rejects_bad_input() {
    let dir = temp_dir("run");
    let d = dir.to_str().unwrap();
    let args = parse(&[
        "--out-dir",
        d,
        "--coordinate",
        "lumbar_bending,lumbar_extension",
        "--range-deg",
        "-10,10",
        "--step-deg",
        "5",
    ])
    .unwrap();
    let mut out = Vec::new();
    torque_angle::run(&args, &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(text.contains("peak right bending torque"), "{text}");
    for f in [
        "lumbar_bending.csv",
        "lumbar_bending_muscles.csv",
        "lumbar_bending.png",
        "lumbar_flexion.png",
        "lumbar_extension.png",
        "lumbar_extension.csv",
    ] {
        let p = dir.join(f);
        assert!(
            std::fs::metadata(&p)
                .map(|m| m.len() > 100)
                .unwrap_or(false),
            "{}",
            p.display()
        );
    }
    let png = std::fs::read(dir.join("lumbar_flexion.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // The CSV holds the sweep's numbers.
    let csv = std::fs::read_to_string(dir.join("lumbar_bending.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 5);
    let zero: Vec<f64> = rows[3].split(',').map(|x| x.parse().unwrap()).collect();
    let c = lumbar("lumbar_bending", (0.0, 0.0 + 2.0));
    assert_eq!(zero[0], 0.0);
    assert!((zero[1] - c.positive[0]).abs() < 1e-9 * c.positive[0]);

    let bad = |argv: &[&str], needle: &str| {
        let mut full = vec!["--out-dir", d];
        full.extend_from_slice(argv);
        let err = torque_angle::run(&parse(&full).unwrap(), &mut Vec::new()).unwrap_err();
        assert!(err.to_string().contains(needle), "{err}");
    };
    bad(&["--model", "nope"], "available models");
    bad(&["--model", "pendulum"], "has no muscles");
    bad(
        &["--coordinate", "lumbar_twist"],
        "no coordinate `lumbar_twist`",
    );
    bad(&["--activation", "1.5"], "--activation");
    bad(&["--range-deg", "10,-10"], "--range-deg");
    bad(&["--step-deg", "0"], "--step-deg");
    bad(&["--range-deg", "5"], "--range-deg");
    bad(&["--range-deg", "-200,0"], "--range-deg");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The direction names in the figures match the geometry (gait2392 axes: x forward, y up,
/// z to the right) and the anatomy: positive lumbar_bending moves the head to the right,
/// positive lumbar_rotation turns the sternum to the left, positive lumbar_extension moves
/// the head backwards; the right external oblique rotates the trunk to the opposite side
/// (left) and the right internal oblique to its own side.
#[test]
fn direction_names_match_geometry_and_anatomy() {
    let s = kudo2seg();
    let n = s.n_q();
    let point = |name: &str, coordinate: &str, angle: f64| {
        let mut q = vec![0.0; n];
        q[index(s, coordinate)] = angle;
        let mut p = vec![[0.0; 3]; s.point_names().len()];
        s.point_positions(&q, &mut p);
        p[s.point_names().iter().position(|x| *x == name).unwrap()]
    };
    let moved = |name: &str, coordinate: &str| {
        let (a, b) = (point(name, coordinate, 0.0), point(name, coordinate, 0.1));
        [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
    };
    assert!(moved("head_top", "lumbar_bending")[2] > 0.01);
    assert!(moved("head_top", "lumbar_extension")[0] < -0.01);
    assert!(moved("suprasternale", "lumbar_rotation")[2] < -0.005);
    let c = sweep(s, index(s, "lumbar_rotation"), &[0.0], 1.0).unwrap();
    let t = |m: &str| c.muscle_torque[0][c.muscles.iter().position(|x| x == m).unwrap()];
    assert!(t("EXTOB2_r") > 0.0 && t("EXTOB2_l") < 0.0);
    assert!(t("INTOB1_r") < 0.0 && t("INTOB1_l") > 0.0);
}

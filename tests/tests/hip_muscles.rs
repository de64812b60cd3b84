//! The lumped hip muscles against the gait2392 muscle groups they stand for (an independent
//! source: OpenSim 4.6's `computeMomentArm` on gait2392's generic model, whose pelvis and
//! thigh frames kudo2seg uses).
//!
//! Appendix F lumps gait2392's three bundles of gluteus maximus, medius, minimus and adductor
//! magnus into one muscle each but copies ONE bundle's path (glut_max1, glut_med1, glut_min3,
//! add_mag1) with the whole group's F_max. The reference below is the group's capacity
//! rescaled to kudo's F_max, `F_max · Σ_b F_b·r_b / Σ_b F_b` (N·m, `r = −∂L/∂q`), computed with
//! OpenSim from gait2392's bundles (scripts outside the repository, numbers recorded here;
//! models/kudo2seg_hip.toml gives the method). `kudo2seg` keeps appendix F (the thesis's
//! model) and differs from its groups as recorded; `kudo2seg_hip` re-paths the four muscles and
//! must act like the groups.
//!
//! The moment arms here are central differences of the generated path lengths.

use runtime::system::System;

/// (muscle, pose, [hip flexion, hip adduction, hip rotation] capacity in N·m).
type Capacities = [(&'static str, Pose, [f64; 3]); 8];

#[derive(Clone, Copy, Debug)]
enum Pose {
    Neutral,
    /// Hip flexion +30°, everything else zero.
    HipFlexed30,
}

/// The gait2392 groups' capacities at kudo's F_max (OpenSim 4.6, gait2392 generic).
const GAIT2392_GROUPS: Capacities = [
    ("GMAXI_r", Pose::Neutral, [-136.1, 2.9, -52.0]),
    ("GMEDI_r", Pose::Neutral, [-47.6, -103.6, -8.1]),
    ("GMINI_r", Pose::Neutral, [-6.8, -42.7, 5.2]),
    ("ADDMA_r", Pose::Neutral, [-55.7, 136.1, 1.5]),
    ("GMAXI_r", Pose::HipFlexed30, [-117.5, -16.5, -25.9]),
    ("GMEDI_r", Pose::HipFlexed30, [-34.6, -88.0, 41.9]),
    ("GMINI_r", Pose::HipFlexed30, [-2.0, -34.3, 24.8]),
    ("ADDMA_r", Pose::HipFlexed30, [-106.0, 125.8, -4.4]),
];

/// kudo2seg (appendix F's single bundles) as OpenSim computes it on the exported model.
const KUDO2SEG_APPENDIX_F: Capacities = [
    ("GMAXI_r", Pose::Neutral, [-107.8, -65.9, -49.0]),
    ("GMEDI_r", Pose::Neutral, [-35.0, -115.7, 49.4]),
    ("GMINI_r", Pose::Neutral, [-11.1, -40.1, -8.1]),
    ("ADDMA_r", Pose::Neutral, [-1.5, 179.1, -7.1]),
    ("GMAXI_r", Pose::HipFlexed30, [-86.3, -69.4, -8.4]),
    ("GMEDI_r", Pose::HipFlexed30, [-12.0, -81.3, 94.4]),
    ("GMINI_r", Pose::HipFlexed30, [-7.2, -37.0, 12.3]),
    ("ADDMA_r", Pose::HipFlexed30, [-61.0, 163.2, -23.1]),
];

const HIP: [&str; 3] = ["hip_flexion_r", "hip_adduction_r", "hip_rotation_r"];

fn index(names: &[&str], name: &str) -> usize {
    names
        .iter()
        .position(|n| *n == name)
        .unwrap_or_else(|| panic!("no {name}"))
}

/// `F_max · (−∂L/∂q)` of muscle `m` about the three hip coordinates of its side at `pose`
/// (N·m; the pose flexes that side's hip).
fn capacity(sys: &dyn System, m: &str, pose: Pose) -> [f64; 3] {
    let n = sys.n_q();
    let side = |c: &str| {
        if m.ends_with("_l") {
            format!(
                "{}_l",
                c.strip_suffix("_r").expect("a right-side coordinate")
            )
        } else {
            c.to_string()
        }
    };
    let mut q = vec![0.0; n];
    if let Pose::HipFlexed30 = pose {
        q[index(sys.coordinate_names(), &side("hip_flexion_r"))] = 30f64.to_radians();
    }
    let i = index(sys.muscle_names(), m);
    let length = |q: &[f64]| path_lengths(sys, q)[i];
    let fmax = sys.muscle_params()[i].fmax;
    HIP.map(|c| {
        let k = index(sys.coordinate_names(), &side(c));
        let h = 1e-6;
        let (mut plus, mut minus) = (q.clone(), q.clone());
        plus[k] += h;
        minus[k] -= h;
        -fmax * (length(&plus) - length(&minus)) / (2.0 * h)
    })
}

/// Every muscle's path length (m) at coordinates `q`, at rest.
fn path_lengths(sys: &dyn System, q: &[f64]) -> Vec<f64> {
    let n_m = sys.muscle_names().len();
    let (mut l, mut v) = (vec![0.0; n_m], vec![0.0; n_m]);
    let mut lines = vec![[0.0; 6]; sys.muscle_segments()];
    sys.muscle_paths(q, &vec![0.0; q.len()], &mut l, &mut v, &mut lines);
    l
}

fn model(name: &str) -> &'static dyn System {
    generated::find(name).unwrap_or_else(|| panic!("{name} is generated"))
}

/// The generated kudo2seg reproduces the OpenSim figures of its own export (an independent
/// path computation) to 0.1 N·m (the recorded figures' rounding): this is appendix F as
/// transcribed, differences from the groups included.
#[test]
fn kudo2seg_hips_are_appendix_fs_single_bundles() {
    let sys = model("kudo2seg");
    for (m, pose, expected) in KUDO2SEG_APPENDIX_F {
        let got = capacity(sys, m, pose);
        for (c, (g, e)) in HIP.iter().zip(got.iter().zip(expected)) {
            assert!((g - e).abs() < 0.11, "{m} {pose:?} {c}: {g:.2} vs {e}");
        }
    }
    // The finding, in the generated model: GMAXI abducts strongly where its group is about
    // neutral, GMEDI rotates internally where its group rotates externally.
    assert!(capacity(sys, "GMAXI_r", Pose::Neutral)[1] < -60.0);
    assert!(capacity(sys, "GMEDI_r", Pose::Neutral)[2] > 40.0);
}

/// kudo2seg_hip acts about the hip like the gait2392 groups: every capacity within 12 N·m or
/// 15 % of the group's, with the group's sign where the group's exceeds 5 N·m, where kudo2seg
/// is off by up to 66 N·m with the wrong sign.
#[test]
fn kudo2seg_hip_acts_like_the_gait2392_groups() {
    let sys = model("kudo2seg_hip");
    let base = model("kudo2seg");
    for (m, pose, group) in GAIT2392_GROUPS {
        let got = capacity(sys, m, pose);
        let before = capacity(base, m, pose);
        for (k, c) in HIP.iter().enumerate() {
            let (g, r) = (got[k], group[k]);
            assert!(
                (g - r).abs() <= 12f64.max(0.15 * r.abs()),
                "{m} {pose:?} {c}: {g:.1} N m against the group's {r} (kudo2seg {:.1})",
                before[k]
            );
            if r.abs() > 5.0 {
                assert_eq!(g.signum(), r.signum(), "{m} {pose:?} {c}: {g:.1} vs {r}");
            }
        }
        // The left side mirrors the right: the same capacity about the left coordinates.
        let left = capacity(sys, &format!("{}_l", m.strip_suffix("_r").unwrap()), pose);
        for k in 0..3 {
            assert!(
                (left[k] - got[k]).abs() < 1e-6,
                "{m} {pose:?}: left {left:?} right {got:?}"
            );
        }
    }
    // Everything else is kudo2seg's: same muscles in the same order, same strengths.
    assert_eq!(sys.muscle_names(), base.muscle_names());
    for (a, b) in sys.muscle_params().iter().zip(base.muscle_params()) {
        assert_eq!(
            (a.fmax, a.fast_twitch_fraction, a.mass),
            (b.fmax, b.fast_twitch_fraction, b.mass)
        );
    }
    assert_eq!(sys.total_mass(), base.total_mass());
}

/// The homotopy's steps to the corrected hips (models/blend_hip_paths.py: the four muscles'
/// points and lengths a fraction λ of the way from kudo2seg's to kudo2seg_hip's) move every
/// capacity monotonically (within 1 N·m) from kudo2seg's towards kudo2seg_hip's: each lies
/// between the two and no step is farther from kudo2seg_hip than the step before. Not
/// linearly: moment arms are not linear in the points, and ADDMA's adduction at neutral first
/// rises (179.1, 180.1 at 10 %) and has hardly moved at 20 % (178.5 N·m on the way to 136.6; a
/// fifth of the way would be 170.6).
/// The other 82 muscles are exactly kudo2seg's.
#[test]
fn the_homotopy_models_move_monotonically_to_kudo2seg_hip() {
    let (base, hip) = (model("kudo2seg"), model("kudo2seg_hip"));
    let steps = [
        ("kudo2seg_hip10", 0.1),
        ("kudo2seg_hip20", 0.2),
        ("kudo2seg_hip30", 0.3),
        ("kudo2seg_hip40", 0.4),
        ("kudo2seg_hip50", 0.5),
        ("kudo2seg_hip60", 0.6),
        ("kudo2seg_hip70", 0.7),
        ("kudo2seg_hip80", 0.8),
        ("kudo2seg_hip90", 0.9),
    ];
    for (m, pose, _) in GAIT2392_GROUPS {
        for m in [
            m.to_string(),
            format!("{}_l", m.strip_suffix("_r").unwrap()),
        ] {
            let (from, to) = (capacity(base, &m, pose), capacity(hip, &m, pose));
            let mut previous = from;
            for (name, lambda) in steps {
                let got = capacity(model(name), &m, pose);
                for k in 0..3 {
                    let (lo, hi) = (from[k].min(to[k]), from[k].max(to[k]));
                    assert!(
                        got[k] >= lo - 1.0 && got[k] <= hi + 1.0,
                        "{name} {m} {pose:?} {}: {:.2} N m outside {lo:.1} .. {hi:.1}",
                        HIP[k],
                        got[k]
                    );
                    assert!(
                        (got[k] - to[k]).abs() <= (previous[k] - to[k]).abs() + 1.0,
                        "{name} {m} {pose:?} {}: {:.2} N m is farther from kudo2seg_hip's {:.1} than the step before ({:.2})",
                        HIP[k],
                        got[k],
                        to[k],
                        previous[k]
                    );
                    let expected = (1.0 - lambda) * from[k] + lambda * to[k];
                    if (got[k] - expected).abs() > 3.0 {
                        eprintln!(
                            "{name} {m} {pose:?} {}: {:.2} N m, {lambda} of the way {expected:.2}",
                            HIP[k], got[k]
                        );
                    }
                }
                previous = got;
            }
        }
    }
    let q: Vec<f64> = (0..base.n_q())
        .map(|k| 0.05 * ((k as f64) * 0.7).sin())
        .collect();
    let base_lengths = path_lengths(base, &q);
    let changed = ["GMAXI", "GMEDI", "GMINI", "ADDMA"];
    for (name, _) in steps {
        let blend = model(name);
        assert_eq!(blend.muscle_names(), base.muscle_names());
        for ((muscle, a), b) in base
            .muscle_names()
            .iter()
            .zip(path_lengths(blend, &q))
            .zip(&base_lengths)
        {
            if !changed.iter().any(|c| muscle.starts_with(c)) {
                assert_eq!(a, *b, "{name} {muscle}");
            }
        }
        for (a, b) in blend.muscle_params().iter().zip(base.muscle_params()) {
            assert_eq!(
                (a.fmax, a.fast_twitch_fraction, a.mass),
                (b.fmax, b.fast_twitch_fraction, b.mass)
            );
        }
    }
}

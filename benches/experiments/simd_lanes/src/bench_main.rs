// The body of both binaries (`src/bin/*.rs` include it after choosing the lane type).
use generated::kudo2seg as g;
use lanes::{Lanes, LANES};
use std::hint::black_box;
use std::time::Instant;

/// Scalar outputs of `kinematics` for one candidate.
#[derive(Clone)]
struct Out {
    length: [f64; 90],
    speed: [f64; 90],
    lines: [[f64; 6]; 126],
    positions: [[f64; 3]; 10],
    velocities: [[f64; 3]; 10],
    shared: [f64; 281],
}

fn main() {
    // LANES different states, as from LANES candidates' simulations.
    let q: Vec<[f64; 24]> = (0..LANES)
        .map(|l| {
            let mut q: [f64; 24] =
                std::array::from_fn(|i| ((i * 7 + l * 3) as f64 * 0.37).sin() * 0.8);
            q[1] = 0.93;
            q
        })
        .collect();
    let u: Vec<[f64; 24]> = (0..LANES)
        .map(|l| std::array::from_fn(|i| ((i * 5 + l * 11) as f64 * 0.23).cos()))
        .collect();
    let zero = Out {
        length: [0.0; 90],
        speed: [0.0; 90],
        lines: [[0.0; 6]; 126],
        positions: [[0.0; 3]; 10],
        velocities: [[0.0; 3]; 10],
        shared: [0.0; 281],
    };
    let mut out = vec![zero; LANES];
    let scalar = |out: &mut [Out]| {
        for (l, o) in out.iter_mut().enumerate() {
            g::kinematics(
                black_box(&q[l]),
                black_box(&u[l]),
                &mut o.length,
                &mut o.speed,
                &mut o.lines,
                &mut o.positions,
                &mut o.velocities,
                &mut o.shared,
            );
        }
    };
    scalar(&mut out);

    let pack = |x: &[[f64; 24]]| -> [Lanes; 24] {
        std::array::from_fn(|i| Lanes::from_array(std::array::from_fn(|l| x[l][i])))
    };
    let (q4, u4) = (pack(&q), pack(&u));
    let z = Lanes::splat(0.0);
    let (mut length, mut speed, mut shared) = ([z; 90], [z; 90], [z; 281]);
    let (mut lines, mut positions, mut velocities) = ([[z; 6]; 126], [[z; 3]; 10], [[z; 3]; 10]);
    kin::kinematics_lanes(
        &q4,
        &u4,
        &mut length,
        &mut speed,
        &mut lines,
        &mut positions,
        &mut velocities,
        &mut shared,
    );
    let mut same = true;
    for (l, o) in out.iter().enumerate() {
        let eq = |a: Lanes, b: f64| a.to_array()[l].to_bits() == b.to_bits();
        for i in 0..90 {
            same &= eq(length[i], o.length[i]) && eq(speed[i], o.speed[i]);
        }
        for i in 0..126 {
            same &= (0..6).all(|k| eq(lines[i][k], o.lines[i][k]));
        }
        for i in 0..10 {
            same &= (0..3).all(|k| eq(positions[i][k], o.positions[i][k]));
            same &= (0..3).all(|k| eq(velocities[i][k], o.velocities[i][k]));
        }
        for i in 0..281 {
            same &= eq(shared[i], o.shared[i]);
        }
    }
    println!(
        "{LANES} lanes: every lane bit for bit the scalar kinematics of its candidate: {same}"
    );
    assert!(same, "the lanes differ from the scalar code");

    // The second stage, from the first stage's outputs, with tensions and point forces.
    let tau: Vec<[f64; 24]> = (0..LANES)
        .map(|l| std::array::from_fn(|i| ((i * 3 + l) as f64 * 0.41).sin() * 10.0))
        .collect();
    let tensions: Vec<[f64; 90]> = (0..LANES)
        .map(|l| std::array::from_fn(|i| 100.0 + ((i + 7 * l) as f64).cos() * 50.0))
        .collect();
    let forces: Vec<[[f64; 3]; 10]> = (0..LANES)
        .map(|l| std::array::from_fn(|i| [((i + l) as f64).sin(), 300.0 + i as f64, 0.5]))
        .collect();
    let mut udot = vec![[0.0f64; 24]; LANES];
    let second = |out: &[Out], udot: &mut [[f64; 24]]| {
        for (l, o) in out.iter().enumerate() {
            g::accelerations_from_kinematics(
                black_box(&o.shared),
                &q[l],
                &u[l],
                &tau[l],
                &forces[l],
                &tensions[l],
                &o.lines,
                &mut udot[l],
            );
        }
    };
    second(&out, &mut udot);
    let tau4 = pack(&tau);
    let tensions4: [Lanes; 90] =
        std::array::from_fn(|i| Lanes::from_array(std::array::from_fn(|l| tensions[l][i])));
    let forces4: [[Lanes; 3]; 10] = std::array::from_fn(|i| {
        std::array::from_fn(|k| Lanes::from_array(std::array::from_fn(|l| forces[l][i][k])))
    });
    let mut udot4 = [z; 24];
    kin::accelerations_from_kinematics_lanes(
        &shared, &q4, &u4, &tau4, &forces4, &tensions4, &lines, &mut udot4,
    );
    let same2 = (0..LANES)
        .all(|l| (0..24).all(|i| udot4[i].to_array()[l].to_bits() == udot[l][i].to_bits()));
    println!(
        "{LANES} lanes: every lane bit for bit the scalar accelerations_from_kinematics: {same2}"
    );
    assert!(same2, "the lanes differ from the scalar code");

    for _ in 0..5 {
        let scalar_ns = per_call(|| {
            scalar(&mut out);
            black_box(&out);
        });
        let lanes_ns = per_call(|| {
            kin::kinematics_lanes(
                black_box(&q4),
                black_box(&u4),
                &mut length,
                &mut speed,
                &mut lines,
                &mut positions,
                &mut velocities,
                &mut shared,
            );
            black_box(&length);
        });
        report("kinematics", scalar_ns, lanes_ns);
        let scalar_ns = per_call(|| {
            second(&out, &mut udot);
            black_box(&udot);
        });
        let lanes_ns = per_call(|| {
            kin::accelerations_from_kinematics_lanes(
                black_box(&shared),
                &q4,
                &u4,
                &tau4,
                &forces4,
                &tensions4,
                &lines,
                &mut udot4,
            );
            black_box(&udot4);
        });
        report("accelerations_from_kinematics", scalar_ns, lanes_ns);
    }
}

/// Mean wall time of `f` over 200 000 calls (ns).
fn per_call(mut f: impl FnMut()) -> f64 {
    let n = 200_000;
    let t = Instant::now();
    for _ in 0..n {
        f();
    }
    t.elapsed().as_nanos() as f64 / n as f64
}

/// One line: `LANES` scalar calls of `stage` against one lane call.
fn report(stage: &str, scalar_ns: f64, lanes_ns: f64) {
    println!(
        "{LANES} scalar `{stage}` {scalar_ns:.0} ns ({:.0} each), one {LANES}-lane call {lanes_ns:.0} ns: {:.2}x the throughput",
        scalar_ns / LANES as f64,
        scalar_ns / lanes_ns
    );
}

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

    let n = 200_000;
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..n {
            scalar(&mut out);
            black_box(&out);
        }
        let a = t.elapsed().as_nanos() as f64 / n as f64;
        let t = Instant::now();
        for _ in 0..n {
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
        }
        let b = t.elapsed().as_nanos() as f64 / n as f64;
        println!(
            "{LANES} scalar `kinematics` {a:.0} ns ({:.0} each), one {LANES}-lane call {b:.0} ns: {:.2}x the throughput",
            a / LANES as f64,
            a / b
        );
    }
}

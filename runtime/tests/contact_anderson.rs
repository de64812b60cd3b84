//! Ground contact (thesis 5.12 to 5.14, Anderson 1999).

use runtime::contact::anderson::{
    contact_force, damping_coefficient, elastic_force, friction_force, static_height,
    vertical_force, THESIS,
};

#[test]
fn values_by_hand() {
    // At y = 0 the elastic term is α1·exp(α2·β1) = 1.039·exp(0.42147).
    let f0 = elastic_force(&THESIS, 0.0);
    assert!((f0 - 1.039 * (491.804f64 * 0.857e-3).exp()).abs() < 1e-12);
    assert!((f0 - 1.5837).abs() < 1e-3, "{f0}");
    // At y = β2 the damping coefficient is α3 / (1 + α4).
    let c = damping_coefficient(&THESIS, -2.325e-3);
    assert!((c - 963.321 / (1.0 + 44.715)).abs() < 1e-12);
    // Deep in the floor the full α3 acts.
    assert!((damping_coefficient(&THESIS, -0.05) - 963.321).abs() < 1e-6);
    // Downward velocity adds force, upward velocity removes it.
    let y = -0.008;
    assert!(vertical_force(&THESIS, y, -0.1) > vertical_force(&THESIS, y, 0.0));
    assert!(vertical_force(&THESIS, y, 0.1) < vertical_force(&THESIS, y, 0.0));
}

#[test]
fn negligible_force_above_the_floor() {
    for h in [0.01, 0.02, 0.05, 0.1, 1.0, 1e3] {
        for vy in [-2.0, 0.0, 2.0] {
            let f = contact_force([0.3, h, -0.1], [1.0, vy, 0.5], &THESIS);
            let bound = if h >= 0.05 { 1e-9 } else { 0.05 };
            assert!(f.iter().all(|x| x.abs() < bound), "h={h} vy={vy}: {f:?}");
        }
    }
}

#[test]
fn force_increases_with_penetration() {
    let mut prev = 0.0;
    for i in 0..=300 {
        let y = 0.01 - i as f64 * 1e-4; // from 1 cm above to 2 cm below
        let f = contact_force([0.0, y, 0.0], [0.0, 0.0, 0.0], &THESIS)[1];
        assert!(f > prev, "y={y}");
        prev = f;
    }
    // 2 cm below the floor, about 30 kN: stiff enough that a foot stays within millimetres.
    assert!(prev > 2e4 && prev < 4e4, "{prev}");
}

#[test]
fn static_weight_support() {
    // Body weight 72.8 kg on the five points of one foot: each carries about 143 N.
    let load = 72.8 * 9.81 / 5.0;
    let y = static_height(&THESIS, load).unwrap();
    assert!(y < 0.0 && y > -0.02, "{y}");
    let f = contact_force([0.0, y, 0.0], [0.0, 0.0, 0.0], &THESIS);
    assert!((f[1] - load).abs() < 1e-9 * load, "{f:?}");
    // Independently by bisection on the force itself.
    let (mut lo, mut hi) = (-0.1, 0.1);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if vertical_force(&THESIS, mid, 0.0) > load {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    assert!((0.5 * (lo + hi) - y).abs() < 1e-12);
    // Beyond the exponent cap the inverse still matches the force.
    let huge = 1e12;
    let y = static_height(&THESIS, huge).unwrap();
    assert!((vertical_force(&THESIS, y, 0.0) - huge).abs() < 1e-6 * huge);
    assert!(static_height(&THESIS, 0.0).is_none());
}

#[test]
fn vertical_force_is_never_negative_and_always_finite() {
    for iy in -50..=50 {
        let y = iy as f64 * 0.002;
        for iv in -20..=20 {
            let v = iv as f64 * 0.5;
            let f = contact_force([0.0, y, 0.0], [v, v, -v], &THESIS);
            assert!(
                f[1] >= 0.0 && f.iter().all(|x| x.is_finite()),
                "y={y} v={v}: {f:?}"
            );
        }
    }
    for y in [-1e6, -10.0, -1.5] {
        let f = contact_force([0.0, y, 0.0], [1e3, -1e3, 1e3], &THESIS);
        assert!(f.iter().all(|x| x.is_finite()), "{f:?}");
    }
    // Rising fast out of the floor, the printed formula would pull; the clamp gives zero.
    assert_eq!(vertical_force(&THESIS, -0.005, 0.5), 0.0);
}

#[test]
fn friction_opposes_sliding_is_bounded_and_continuous() {
    let normal = 500.0;
    let mu = THESIS.friction_coefficient;
    for i in 0..360 {
        let angle = (i as f64).to_radians();
        for speed in [1e-9, 1e-4, 0.01, 0.1, 1.0, 10.0] {
            let v = [speed * angle.cos(), speed * angle.sin()];
            let f = friction_force(&THESIS, normal, v);
            let mag = (f[0] * f[0] + f[1] * f[1]).sqrt();
            // Opposite to the sliding velocity, never above μ·N.
            let dot = f[0] * v[0] + f[1] * v[1];
            assert!((dot + mag * speed).abs() <= 1e-9 * mag * speed + 1e-300);
            assert!(mag <= mu * normal * (1.0 + 1e-12));
        }
    }
    // Slope 3000 N·s/m at zero speed, zero force at zero speed, continuous through it.
    assert_eq!(friction_force(&THESIS, normal, [0.0, 0.0]), [0.0, 0.0]);
    let h = 1e-7;
    let slope = -(friction_force(&THESIS, normal, [h, 0.0])[0]
        - friction_force(&THESIS, normal, [-h, 0.0])[0])
        / (2.0 * h);
    assert!((slope - 3000.0).abs() < 1e-6, "{slope}");
    let mut prev = friction_force(&THESIS, normal, [-0.5, 0.0])[0];
    for i in 1..=10_000 {
        let v = -0.5 + i as f64 * 1e-4;
        let f = friction_force(&THESIS, normal, [v, 0.0])[0];
        assert!(
            f <= prev && (prev - f) <= 3000.0 * 1e-4 * (1.0 + 1e-9),
            "v={v}"
        );
        prev = f;
    }
    // Fast sliding approaches Coulomb: −μ·N·sign(v).
    let f = friction_force(&THESIS, normal, [0.0, -5.0]);
    assert!((f[1] - mu * normal).abs() < 1e-6 * normal && f[0] == 0.0);
    // No normal force, no friction.
    assert_eq!(friction_force(&THESIS, 0.0, [1.0, 1.0]), [0.0, 0.0]);
    // In contact_force, the friction uses the point's own normal force.
    let y = static_height(&THESIS, normal).unwrap();
    let f = contact_force([0.0, y, 0.0], [2.0, 0.0, 0.0], &THESIS);
    assert!((f[0] + mu * f[1]).abs() < 1e-6 * f[1], "{f:?}");
}

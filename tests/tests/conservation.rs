//! Conservation: the passive energy of the 3-D chain and the skeleton over 10 s.

use integration_tests::{random_state, system, tree_of};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use runtime::dynamics::{Data, PassiveOde};
use runtime::integrate::DormandPrince;
use std::ops::ControlFlow;

/// Integrates `name` passively for `duration` s from a random state at tight tolerance and
/// returns the largest drift of the total energy relative to the energy scale of the motion
/// (the largest `|T| + |V|` seen).
fn energy_drift(name: &str, duration: f64, seed: u64) -> f64 {
    let sys = system(name);
    let tree = tree_of(sys);
    let n = sys.n_q();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (q, u) = random_state(&tree, &mut rng);
    let u: Vec<f64> = u.iter().map(|x| 0.5 * x).collect();
    let mut x = [q, u].concat();
    let e0 = sys.energy(&x[..n], &x[n..]);
    let mut data = Data::new(sys);
    let mut ode = PassiveOde::new(sys, &mut data);
    let mut dp = DormandPrince::new(2 * n);
    dp.rtol = 1e-12;
    dp.atol = 1e-12;
    let (mut drift, mut scale) = (0.0f64, e0.kinetic.abs() + e0.potential.abs());
    dp.integrate(&mut ode, 0.0, duration, &mut x, &mut |_, s| {
        let e = sys.energy(&s[..n], &s[n..]);
        drift = drift.max((e.total() - e0.total()).abs());
        scale = scale.max(e.kinetic.abs() + e.potential.abs());
        ControlFlow::Continue(())
    })
    .unwrap_or_else(|e| panic!("{name}: {e}"));
    drift / scale
}

#[test]
fn chain_energy_is_conserved_over_10_s() {
    let drift = energy_drift("chain", 10.0, 11);
    assert!(drift <= 1e-6, "chain: relative energy drift {drift:e}");
}

#[test]
fn skeleton_energy_is_conserved_over_10_s() {
    let drift = energy_drift("kudo_skeleton", 10.0, 12);
    assert!(
        drift <= 1e-6,
        "kudo_skeleton: relative energy drift {drift:e}"
    );
}

#[test]
fn double_pendulum_energy_is_conserved_over_10_s() {
    let drift = energy_drift("double_pendulum", 10.0, 13);
    assert!(
        drift <= 1e-6,
        "double_pendulum: relative energy drift {drift:e}"
    );
}

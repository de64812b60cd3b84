//! The musculoskeletal derivative of `kudo2seg` does not allocate, counted with a global
//! allocator.

use std::alloc::{GlobalAlloc, Layout, System as SystemAllocator};
use std::cell::Cell;

use runtime::integrate::Ode;
use runtime::musculoskeletal::{
    initial_state, MusculoskeletalOde, PelvisSupportGains, ProfileStimulation, Support,
};
use runtime::stimulation::StimulationProfile;
use runtime::system::System;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|a| a.set(a.get() + 1));
        unsafe { SystemAllocator.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { SystemAllocator.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(|a| a.get());
    f();
    ALLOCATIONS.with(|a| a.get()) - before
}

#[test]
fn kudo2seg_derivative_does_not_allocate() {
    let sys: &dyn System = generated::find("kudo2seg").expect("kudo2seg is generated");
    let mut q = vec![0.0; sys.n_q()];
    q[1] = 0.95;
    let u: Vec<f64> = (0..sys.n_q()).map(|k| 0.01 * k as f64).collect();
    let x = initial_state(sys, &q, &u, &vec![0.1; 90]).unwrap().x;
    let stimulation = ProfileStimulation::uniform(90, StimulationProfile::new(0.1, 0.4, 0.5, 1.12));
    let mut ode = MusculoskeletalOde::new(sys, Box::new(stimulation));
    ode.support = Support::pelvis_except_height(sys, &q, PelvisSupportGains::default()).unwrap();
    let mut dx = vec![0.0; ode.dim()];
    ode.derivative(0.0, &x, &mut dx).unwrap();
    let count = allocations_in(|| {
        for i in 0..5 {
            ode.derivative(0.1 * i as f64, &x, &mut dx).unwrap();
        }
    });
    assert_eq!(count, 0);
    assert!(dx.iter().all(|v| v.is_finite()));
}

#[test]
fn kudo2seg_rosenbrock_steps_do_not_allocate_after_the_first() {
    // The first integration sizes the Jacobian's probe plans; afterwards the steps (stages,
    // Jacobian updates with moment-arm refreshes and full probe passes, solves) allocate
    // nothing.
    use runtime::integrate::RosenbrockW;
    use runtime::musculoskeletal::{standing_posture, ConstantStimulation};
    use std::ops::ControlFlow;
    let sys: &dyn System = generated::find("kudo2seg").expect("kudo2seg is generated");
    let q = standing_posture(sys);
    let mut x = initial_state(sys, &q, &vec![0.0; sys.n_q()], &vec![0.05; 90])
        .unwrap()
        .x;
    let mut ode = MusculoskeletalOde::new(sys, Box::new(ConstantStimulation(0.05)));
    let mut r = RosenbrockW::new(ode.dim());
    r.rtol = 1e-4;
    r.atol = 1e-6;
    r.h_max = Some(0.002);
    let mut go_on = |_: f64, _: &[f64]| ControlFlow::Continue(());
    r.integrate(&mut ode, 0.0, 0.01, &mut x, &mut go_on)
        .unwrap();
    let mut steps = 0;
    let count = allocations_in(|| {
        // Long enough for moment-arm refreshes and a full probe pass (every 64 refreshes).
        let stats = r
            .integrate(&mut ode, 0.01, 0.6, &mut x, &mut go_on)
            .unwrap();
        steps = stats.accepted;
    });
    assert!(steps > 300, "{steps} steps");
    assert_eq!(count, 0, "{count} allocations in {steps} steps");
}

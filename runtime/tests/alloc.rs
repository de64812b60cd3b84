//! Nothing allocates after set-up: the recursive algorithms, the sparse solve, forward
//! dynamics and both integrators, counted with a global allocator.

mod common;

use std::alloc::{GlobalAlloc, Layout, System as SystemAllocator};
use std::cell::Cell;
use std::ops::ControlFlow;

use common::*;
use runtime::dynamics::{forward_dynamics, Data, PassiveOde};
use runtime::integrate::{DormandPrince, Rk4};
use runtime::rbd::{self, RbdWorkspace};
use runtime::solve::{ltdl_factor, ltdl_solve};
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

/// Allocations made on this thread while running `f`.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(|a| a.get());
    f();
    ALLOCATIONS.with(|a| a.get()) - before
}

#[test]
fn hot_paths_do_not_allocate() {
    let mut rng = rng(31);
    let tree = random_tree_with(&mut rng, 6, [0.0, -9.81, 0.0], false);
    let n = tree.n_q();
    let q = random_state(&mut rng, n, 1.0);
    let u = random_state(&mut rng, n, 1.0);
    let forces = vec![[1.0, 2.0, 3.0]; tree.force_points().len()];
    let parents = rbd::coordinate_parents(&tree);
    let mut ws = RbdWorkspace::new(&tree);
    let mut m = vec![0.0; n * n];
    let mut f = vec![0.0; n];
    let mut tau = vec![0.0; n];
    let mut points = vec![[0.0; 3]; tree.points.len()];
    let count = allocations_in(|| {
        rbd::mass_matrix(&tree, &mut ws, &q, &mut m);
        rbd::forcing(&tree, &mut ws, &q, &u, &u, &forces, &mut f);
        rbd::inverse_dynamics(&tree, &mut ws, &q, &u, &u, &forces, &mut tau);
        rbd::point_positions(&tree, &mut ws, &q, &mut points);
        rbd::point_velocities(&tree, &mut ws, &q, &u, &mut points);
        rbd::energy(&tree, &mut ws, &q, &u);
        rbd::center_of_mass(&tree, &mut ws, &q);
        ltdl_factor(&mut m, n, &parents).unwrap();
        ltdl_solve(&m, n, &parents, &mut f);
    });
    assert_eq!(count, 0, "rbd and solve");

    let sys = RbdSystem::new(tree);
    let mut data = Data::new(&sys);
    data.q.copy_from_slice(&q);
    data.u.copy_from_slice(&u);
    assert_eq!(
        allocations_in(|| forward_dynamics(&sys, &mut data).unwrap()),
        0
    );

    let mut x = vec![0.0; 2 * n];
    data.state_to(&mut x);
    let mut ode = PassiveOde::new(&sys, &mut data);
    let mut dp = DormandPrince::new(2 * n);
    let mut rk = Rk4::new(2 * n);
    let grid: Vec<f64> = (1..=50).map(|i| i as f64 * 0.01).collect();
    let mut steps = 0;
    let count = allocations_in(|| {
        for i in 0..10 {
            rk.step(&mut ode, i as f64 * 1e-3, &mut x, 1e-3).unwrap();
        }
        let stats = dp
            .integrate(&mut ode, 0.0, 0.3, &mut x, &mut |_, _| {
                ControlFlow::Continue(())
            })
            .unwrap();
        steps += stats.accepted;
        let stats = dp
            .integrate_to_grid(&mut ode, 0.0, &grid, &mut x, &mut |_, _, _| {
                ControlFlow::Continue(())
            })
            .unwrap();
        steps += stats.accepted;
    });
    assert!(steps > 10);
    assert_eq!(count, 0, "integrators over {steps} steps");
    let _ = sys.n_q();
}

//! A control period's heap allocations: the yaw-reaction root search of the allocation runs
//! several allocations per period, and a controller sampled at 1 kHz in every case of a sweep must
//! not pay an allocation for each (they were half the controller's cost). One test in this
//! file, so no other thread allocates while it counts.

use multirotor::control::{CascadedController, CascadedGains, Controller, Reference};
use multirotor::{Preset, RigidBodyState};
use nalgebra::Vector3;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_control_period_allocates_a_few_vectors_not_one_per_root_search_step() {
    for name in ["thesis-quad", "six-motor"] {
        let vehicle = Preset::shipped(name).unwrap().build().unwrap();
        let mut controller =
            CascadedController::new(&vehicle.airframe, CascadedGains::default()).unwrap();
        controller.set_rotor_speed_time_constant(0.03);
        // A heading step from a climb: the yaw torque and the rotor speeds change every
        // period, so that the spin-up reaction is counted (the root search runs).
        let state = RigidBodyState::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.0, 0.0, 0.0);
        let reference = Reference::position(0.5, 0.0, 2.0, 0.8);
        let dt_s = 1e-3;
        let first = controller.update(dt_s, &state, &reference);
        let periods = 200;
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        let mut last = first;
        let mut changed = 0;
        for _ in 0..periods {
            let speeds = controller.update(dt_s, &state, &reference);
            changed += usize::from(speeds != last);
            last = speeds;
        }
        let allocated = ALLOCATIONS.load(Ordering::Relaxed) - before;
        // The speeds are returned in a vector of their own (and the allocation's first
        // solution is one): a handful per period, not two per step of the root search.
        assert!(
            allocated <= 3 * periods,
            "{name}: {allocated} allocations in {periods} control periods"
        );
        assert!(
            changed > periods / 2,
            "{name}: the commands moved in {changed} periods"
        );
    }
}

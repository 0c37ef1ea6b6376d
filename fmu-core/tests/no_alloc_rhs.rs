//! A right-hand-side evaluation of PassiveExo5, and a whole communication step of the simulation,
//! make no heap allocation: counted by a `#[global_allocator]` in this test binary (fmu-core is
//! linked in as an rlib, so every allocation it makes goes through it). The count is per thread,
//! so the harness's other tests cannot disturb it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use fmu_core::passive_exo5::{
    info, vr, Coords, PassiveExo5, PassiveExo5Sim, RhsCache, State, NL, NQ,
};
use fmu_core::sim::Simulation;

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        System.alloc(l)
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        System.alloc_zeroed(l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        System.realloc(p, l, n)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCS.with(|c| c.get())
}

#[test]
fn a_right_hand_side_evaluation_allocates_nothing() {
    let model = PassiveExo5::default();
    let mut x = State::zeros();
    let q0 = [1.609, 0.2688, -0.4171, -0.7976, -0.3072];
    for i in 0..NL {
        x[i] = q0[i];
        x[NL + i] = 0.07 + 0.002 * i as f64;
        x[NQ + i] = 0.5 - 0.2 * i as f64;
        x[NQ + NL + i] = 0.01;
    }
    let mut cache = RhsCache::default();
    let mut dx = State::zeros();
    let tau = [10.0, -3.0, 2.0, 1.0, 0.5];
    let f = [0.0; NL];
    // Warm-up: the first call of the process detects the CPU features once.
    model
        .state_derivative(&mut cache, &x, &tau, &f, &mut dx)
        .unwrap();
    let before = allocations();
    for k in 0..100 {
        x[0] += 1e-4; // a new state: the full evaluation
        model
            .state_derivative(&mut cache, &x, &tau, &f, &mut dx)
            .unwrap();
        let tau2 = [tau[0] + k as f64, tau[1], tau[2], tau[3], tau[4]];
        // the same state with new inputs: the cached factorization
        model
            .state_derivative(&mut cache, &x, &tau2, &f, &mut dx)
            .unwrap();
        let q = Coords::from_column_slice(&x.as_slice()[..NQ]);
        let qd = Coords::from_column_slice(&x.as_slice()[NQ..2 * NQ]);
        let (qdd, terms) = model.accelerations(&q, &qd, &tau, &f).unwrap();
        assert!(qdd[0].is_finite() && terms.e_kin > 0.0);
    }
    assert!(dx.iter().all(|v| v.is_finite()));
    assert_eq!(
        allocations() - before,
        0,
        "heap allocations in 300 evaluations"
    );
    let v: Vec<u8> = Vec::with_capacity(8);
    drop(v);
    assert!(allocations() > before, "the counting allocator counts");
}

#[test]
fn a_communication_step_allocates_nothing() {
    for solver in [0.0, 1.0, 2.0, 3.0, 6.0] {
        let info = info();
        let mut values = info.start_values();
        values[vr::SOLVER as usize] = solver;
        values[vr::INIT_EQUILIBRIUM as usize] = 1.0;
        for i in 0..NL {
            values[vr::DPHI as usize + i] = 0.3 * (i as f64 - 2.0);
        }
        let derivs = vec![0.0; values.len()];
        let mut sim = PassiveExo5Sim::new();
        sim.initialize(&mut values, 0.0, Some(1e-6)).unwrap();
        sim.do_step(&mut values, 1e-3, &derivs).unwrap();
        let before = allocations();
        for k in 2..=200 {
            for i in 0..NL {
                values[vr::TAU as usize + i] = 5.0 * ((k + i) as f64 * 0.1).sin();
            }
            sim.do_step(&mut values, k as f64 * 1e-3, &derivs).unwrap();
            sim.step_outputs(&mut values).unwrap();
        }
        assert_eq!(
            allocations() - before,
            0,
            "solver {solver}: heap allocations in 199 steps and their outputs"
        );
    }
}

/// The walking FMU's steps through a heel strike, double support and lift-off (no inputs, from
/// its default start: the swing foot comes down at 0.052 s) allocate nothing either: the event
/// location, the impact map and the double-support solve work on fixed-size values.
#[test]
fn walking_steps_through_events_allocate_nothing() {
    use fmu_core::passive_exo5::walk::{self, PassiveExo5WalkSim};
    for solver in [0.0, 2.0, 6.0] {
        let info = walk::info();
        let mut values = info.start_values();
        values[walk::vr::SOLVER as usize] = solver;
        let derivs = vec![0.0; values.len()];
        let mut sim = PassiveExo5WalkSim::new();
        sim.initialize(&mut values, 0.0, Some(1e-6)).unwrap();
        sim.do_step(&mut values, 1e-3, &derivs).unwrap();
        let before = allocations();
        let mut doubles = 0;
        for k in 2..=300 {
            sim.do_step(&mut values, k as f64 * 1e-3, &derivs).unwrap();
            sim.step_outputs(&mut values).unwrap();
            doubles += values[walk::vr::DOUBLE_SUPPORT as usize] as usize;
        }
        assert_eq!(
            allocations() - before,
            0,
            "solver {solver}: heap allocations in 299 walking steps"
        );
        assert_eq!(values[walk::vr::N_STRIKES as usize], 1.0, "solver {solver}");
        assert!(doubles > 0, "solver {solver}: the run has double support");
    }
}

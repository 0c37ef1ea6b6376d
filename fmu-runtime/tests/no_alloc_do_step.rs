//! fmi2DoStep (and the fmi2GetReal / fmi2SetReal calls a master makes around it) allocates nothing
//! on the heap, proved by counting.
//!
//! How the count is sound: this test binary links fmu-runtime as an rlib, so the library's Rust
//! code, the `extern "C" fn fmi2*` entry points included, is compiled into this binary and every
//! heap allocation it makes goes through the `#[global_allocator]` below. (The packaged cdylib has
//! its own copy of std and allocates through the system allocator; it runs the same code.) The
//! count is per thread, so the other tests of the harness cannot disturb it. The test calls the
//! C entry points themselves, with the argument checks, the state machine guard, the panic
//! boundary and the instance's value table, not only the safe `Instance` methods.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::CString;

use fmi::*;
use fmu_core::passive_exo5::vr;
use fmu_runtime::ffi::*;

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

/// An instance of the model `model` (by its build-time GUID), without a logger.
///
/// # Safety
/// Calls the C entry points; the caller frees the instance.
unsafe fn instantiate(model: &str) -> fmi2Component {
    let (_, guid) = fmu_runtime::guids::GUIDS
        .iter()
        .find(|(n, _)| *n == model)
        .expect("the model is in the GUID table");
    let guid = CString::new(*guid).unwrap();
    let name = CString::new(format!("no_alloc_{model}")).unwrap();
    let callbacks = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    // fmi2Instantiate copies what it keeps of the callbacks and the strings.
    let c = fmi2Instantiate(
        name.as_ptr(),
        fmi2CoSimulation,
        guid.as_ptr(),
        std::ptr::null(),
        &callbacks,
        fmi2False,
        fmi2False,
    );
    assert!(!c.is_null());
    c
}

fn vrs(base: u32) -> [u32; 5] {
    [base, base + 1, base + 2, base + 3, base + 4]
}

fn run_with(solver: i32, rtol: f64, derivatives: bool) {
    unsafe {
        let c = instantiate("PassiveExo5");
        assert_eq!(
            fmi2SetupExperiment(c, fmi2True, rtol, 0.0, fmi2True, 0.36),
            fmi2OK
        );
        let phi0 = [1.609, 0.2688, -0.4171, -0.7976, -0.3072];
        let dphi0 = [-1.458, -0.0197, 5.209, -5.209, 1.475];
        assert_eq!(
            fmi2SetReal(c, vrs(vr::PHI).as_ptr(), 5, phi0.as_ptr()),
            fmi2OK
        );
        assert_eq!(
            fmi2SetReal(c, vrs(vr::DPHI).as_ptr(), 5, dphi0.as_ptr()),
            fmi2OK
        );
        assert_eq!(
            fmi2SetInteger(c, [vr::SOLVER].as_ptr(), 1, [solver].as_ptr()),
            fmi2OK
        );
        assert_eq!(
            fmi2SetBoolean(c, [vr::INIT_EQUILIBRIUM].as_ptr(), 1, [fmi2True].as_ptr()),
            fmi2OK
        );
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);

        let mut obs_vrs = [0u32; 10];
        obs_vrs[..5].copy_from_slice(&vrs(vr::PHI));
        obs_vrs[5..].copy_from_slice(&vrs(vr::DPHI));
        let energy_vrs = [vr::E_TOTAL, vr::W_IN, vr::W_DISS, vr::A_X + 5, vr::DDPHI];
        let mut obs = [0.0; 10];
        let mut energy = [0.0; 5];
        let tau_vrs = vrs(vr::TAU);
        let orders = [1; 5];
        let dtau = [10.0, -5.0, 2.0, 1.0, -3.0];
        // A few steps first: the first step may set up what later steps reuse.
        let step = |k: usize, obs: &mut [f64; 10], energy: &mut [f64; 5]| {
            assert_eq!(
                fmi2GetReal(c, obs_vrs.as_ptr(), 10, obs.as_mut_ptr()),
                fmi2OK
            );
            assert_eq!(
                fmi2GetReal(c, energy_vrs.as_ptr(), 5, energy.as_mut_ptr()),
                fmi2OK
            );
            let tau = [
                -120.0 + 100.0 * obs[5],
                -90.0 - 50.0 * obs[6],
                -20.0 - 10.0 * obs[7],
                -50.0 - 5.0 * obs[8],
                -15.0 - 20.0 * obs[9],
            ];
            assert_eq!(fmi2SetReal(c, tau_vrs.as_ptr(), 5, tau.as_ptr()), fmi2OK);
            if derivatives {
                assert_eq!(
                    fmi2SetRealInputDerivatives(
                        c,
                        tau_vrs.as_ptr(),
                        5,
                        orders.as_ptr(),
                        dtau.as_ptr()
                    ),
                    fmi2OK
                );
            }
            assert_eq!(fmi2DoStep(c, k as f64 * 1e-3, 1e-3, fmi2True), fmi2OK);
        };
        for k in 0..5 {
            step(k, &mut obs, &mut energy);
        }
        let before = allocations();
        for k in 5..360 {
            step(k, &mut obs, &mut energy);
        }
        let after = allocations();
        assert!(obs.iter().all(|v| v.is_finite()) && energy[0].is_finite());
        assert_eq!(
            after - before,
            0,
            "solver {solver}: {} heap allocations in 355 communication steps",
            after - before
        );
        // The counter works: the calls above that build strings do allocate.
        let before = allocations();
        assert_eq!(fmi2Terminate(c), fmi2OK);
        fmi2FreeInstance(c);
        assert!(allocations() >= before);
        let v: Vec<u8> = Vec::with_capacity(16);
        drop(v);
        assert!(allocations() > before, "the counting allocator counts");
    }
}

#[test]
fn do_step_allocates_nothing_with_every_solver() {
    run_with(0, 1e-6, false); // auto
    run_with(1, 1e-6, false); // Dormand-Prince 5(4)
    run_with(2, 1e-6, false); // Bogacki-Shampine 3(2)
    run_with(3, 1e-6, false); // RK4
    run_with(4, 1e-6, false); // Runge-Kutta-Nystrom 3(2)
    run_with(5, 1e-6, false); // Kutta-Nystrom 3(2)
    run_with(6, 1e-6, false); // TR-BDF2
}

#[test]
fn do_step_with_input_derivatives_allocates_nothing() {
    run_with(0, 1e-6, true);
}

/// KneeExo4Bar computes its outputs inside every fmi2DoStep (not when they are read): that path
/// allocates nothing either, held and ramped inputs alike.
fn knee_run(derivatives: bool) {
    use fmu_core::knee_exo4bar::vr as knee;
    unsafe {
        let c = instantiate("KneeExo4Bar");
        assert_eq!(
            fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0),
            fmi2OK
        );
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        let inputs = [knee::TAU_CRANK, knee::TAU_STAB];
        let obs_vrs = [knee::KNEE, knee::W_CRANK, knee::FN_HEEL, knee::E_TOTAL];
        let mut hold = [0.0; 2];
        assert_eq!(
            fmi2GetReal(c, inputs.as_ptr(), 2, hold.as_mut_ptr()),
            fmi2OK
        );
        let mut obs = [0.0; 4];
        let step = |k: usize, obs: &mut [f64; 4]| {
            assert_eq!(
                fmi2GetReal(c, obs_vrs.as_ptr(), 4, obs.as_mut_ptr()),
                fmi2OK
            );
            let u = [
                hold[0] + 2.0 * (k as f64 * 0.01).sin() - 0.5 * obs[1],
                hold[1],
            ];
            assert_eq!(fmi2SetReal(c, inputs.as_ptr(), 2, u.as_ptr()), fmi2OK);
            if derivatives {
                let (orders, du) = ([1, 1], [3.0, -1.0]);
                assert_eq!(
                    fmi2SetRealInputDerivatives(
                        c,
                        inputs.as_ptr(),
                        2,
                        orders.as_ptr(),
                        du.as_ptr()
                    ),
                    fmi2OK
                );
            }
            assert_eq!(fmi2DoStep(c, k as f64 * 1e-3, 1e-3, fmi2True), fmi2OK);
        };
        for k in 0..5 {
            step(k, &mut obs);
        }
        let before = allocations();
        for k in 5..300 {
            step(k, &mut obs);
        }
        let after = allocations();
        assert!(
            obs.iter().all(|v| v.is_finite()) && obs[1] != 0.0,
            "{obs:?}"
        );
        assert_eq!(
            after - before,
            0,
            "{} heap allocations in 295 steps",
            after - before
        );
        fmi2FreeInstance(c);
    }
}

#[test]
fn knee_do_step_with_outputs_at_every_step_allocates_nothing() {
    knee_run(false);
    knee_run(true);
}

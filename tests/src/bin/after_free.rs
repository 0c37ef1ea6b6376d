//! A careless host: it frees an instance twice and calls it after freeing it, and calls with
//! pointers that never were instances (one on the heap, one on the stack, an FMU state). Every
//! call must be refused with fmi2Error without reading the memory the pointer names; run under
//! valgrind by tests/tests/leaks.rs, which asserts no invalid read.
//!
//! Usage: `after_free FMU`. Prints `refused N` and exits 0 when every call was refused.

use std::ffi::c_void;
use std::path::PathBuf;

use fmi::*;
use fmu_import::Fmu;

fn main() {
    let path = PathBuf::from(std::env::args().nth(1).expect("usage: after_free FMU"));
    let fmu = Fmu::load(&path).expect("load");
    let api = &fmu.api;
    let i = fmu.instantiate("careless").expect("instantiate");
    i.setup_experiment(Some(1e-6), 0.0, None).unwrap();
    i.enter_initialization_mode().unwrap();
    i.exit_initialization_mode().unwrap();
    i.do_step(0.0, 1e-3).unwrap();
    let state = i.get_state().unwrap();
    let freed = i.c;
    // The wrapper frees on drop; free by hand first, so the drop is the second free.
    unsafe { (api.free_instance)(freed) };
    let heap = Box::into_raw(Box::new([0u64; 64])) as *mut c_void;
    let mut on_stack = [0u64; 64];
    let stack = on_stack.as_mut_ptr() as *mut c_void;
    // An FMU state is the same pointer type as a component, so it goes in unconverted. Address
    // 1 is a pointer no allocator returns; `std::ptr::dangling_mut` spells it only from Rust
    // 1.84, above the workspace's rust-version.
    #[allow(clippy::manual_dangling_ptr)]
    let random = 1usize as *mut c_void;
    let mut refused = 0;
    for c in [freed, heap, stack, state, random] {
        let vr = [0u32];
        let mut x = [0.0];
        let mut b = fmi2False;
        let mut st: fmi2FMUstate = std::ptr::null_mut();
        let statuses = unsafe {
            [
                (api.do_step)(c, 1e-3, 1e-3, fmi2True),
                (api.get_real)(c, vr.as_ptr(), 1, x.as_mut_ptr()),
                (api.set_real)(c, vr.as_ptr(), 1, x.as_ptr()),
                (api.setup_experiment)(c, fmi2False, 0.0, 0.0, fmi2False, 0.0),
                (api.get_boolean_status)(c, fmi2Terminated, &mut b),
                (api.get_fmu_state)(c, &mut st),
                (api.reset)(c),
                (api.terminate)(c),
            ]
        };
        assert!(statuses.iter().all(|s| *s == fmi2Error), "{statuses:?}");
        refused += statuses.len();
        unsafe { (api.free_instance)(c) };
    }
    drop(i);
    drop(unsafe { Box::from_raw(heap as *mut [u64; 64]) });
    println!("refused {refused}");
}

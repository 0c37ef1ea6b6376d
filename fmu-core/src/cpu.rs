//! The one place that decides whether the AVX + FMA versions of the hot code run: detected once
//! per process from the CPU; `EXO_FMU_NO_AVX` in the environment at the first call forces the
//! baseline (for tests and comparisons). Every AVX dispatch (the driver's integrator advance,
//! PassiveExo5's kernels) asks this function; both versions give the same bits.

#[cfg(target_arch = "x86_64")]
use std::sync::atomic::{AtomicU8, Ordering};

/// Whether the AVX + FMA versions run (detected once; `EXO_FMU_NO_AVX` in the environment at the
/// first call forces the baseline, for tests and comparisons).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub fn use_avx() -> bool {
    match STATE.load(Ordering::Relaxed) {
        1 => false,
        2 => true,
        _ => detect(),
    }
}

#[cfg(target_arch = "x86_64")]
static STATE: AtomicU8 = AtomicU8::new(0);

#[cfg(target_arch = "x86_64")]
#[cold]
#[inline(never)]
fn detect() -> bool {
    let on = std::is_x86_feature_detected!("avx")
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
        && std::env::var_os("EXO_FMU_NO_AVX").is_none();
    STATE.store(if on { 2 } else { 1 }, Ordering::Relaxed);
    on
}

/// Whether the AVX + FMA versions run: never off x86-64.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
pub fn use_avx() -> bool {
    false
}

//! The one place that decides whether the AVX + FMA versions of the hot code run: detected once
//! per process from the CPU; `EXO_FMU_NO_AVX` in the environment at the first call forces the
//! baseline (for tests and comparisons). Both versions give the same bits.

/// Whether the AVX + FMA versions run.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
pub fn use_avx() -> bool {
    crate::passive_exo5::dynamics::simd::use_avx()
}

/// Whether the AVX + FMA versions run: never off x86-64.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
pub fn use_avx() -> bool {
    false
}

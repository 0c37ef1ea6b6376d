//! The hot path compiled twice: for the x86-64 baseline (SSE2) and with AVX and FMA enabled,
//! chosen at run time. AVX's three-operand instructions save the register copies SSE2 needs.
//! Fused multiply-adds appear only where the source asks for them (`mul_add`, in the
//! factorization and the solve): the FMA version computes them in one instruction, the baseline
//! by libm's correctly rounded `fma`, so both versions perform the same IEEE operations in the
//! same order and give bit-identical results (a test checks it). The compiler never fuses a
//! plain `a * b + c`.

use super::{ModelError, PassiveExo5, Workspace, NL, NQ};

#[inline(always)]
fn evaluate_impl(
    model: &PassiveExo5,
    q: &[f64; NQ],
    qd: &[f64; NQ],
    ws: &mut Workspace,
) -> Result<(), ModelError> {
    model.kernel(q, qd, ws);
    ws.factor()
}

/// Defines `$avx`, compiled with AVX + FMA (x86-64 only), and `$base`, the baseline, with one
/// signature and body. The baseline is out of line on x86-64, where it runs only without AVX:
/// inlined next to the AVX call, it would make every caller of the dispatch (the right-hand
/// side) too large to inline itself.
macro_rules! two_versions {
    ($avx:ident, $base:ident, fn($($arg:ident: $ty:ty),*) $(-> $ret:ty)? $body:block) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx,fma")]
        fn $avx($($arg: $ty),*) $(-> $ret)? $body

        #[cfg_attr(target_arch = "x86_64", inline(never))]
        fn $base($($arg: $ty),*) $(-> $ret)? $body
    };
}

two_versions!(evaluate_avx, evaluate_baseline, fn(
    model: &PassiveExo5,
    q: &[f64; NQ],
    qd: &[f64; NQ],
    ws: &mut Workspace
) -> Result<(), ModelError> {
    evaluate_impl(model, q, qd, ws)
});

two_versions!(velocities_avx, velocities_baseline, fn(
    model: &PassiveExo5,
    q: &[f64; NQ],
    qd: &[f64; NQ],
    ws: &mut Workspace
) {
    model.velocity_terms(q, qd, &ws.e, &mut ws.h)
});

two_versions!(accelerations_avx, accelerations_baseline, fn(
    ws: &Workspace,
    model: &PassiveExo5,
    qd: &[f64; NQ],
    tau: &[f64; NL],
    force: &[f64; NL],
    qdd: &mut [f64; NQ]
) {
    ws.accelerations_impl(model, qd, tau, force, qdd)
});

#[inline]
pub(super) fn velocities(model: &PassiveExo5, q: &[f64; NQ], qd: &[f64; NQ], ws: &mut Workspace) {
    #[cfg(target_arch = "x86_64")]
    if use_avx() {
        // SAFETY: the CPU has AVX (checked by use_avx).
        return unsafe { velocities_avx(model, q, qd, ws) };
    }
    velocities_baseline(model, q, qd, ws)
}

pub use crate::cpu::use_avx;

#[inline]
pub(super) fn evaluate(
    model: &PassiveExo5,
    q: &[f64; NQ],
    qd: &[f64; NQ],
    ws: &mut Workspace,
) -> Result<(), ModelError> {
    #[cfg(target_arch = "x86_64")]
    if use_avx() {
        // SAFETY: the CPU has AVX (checked by use_avx).
        return unsafe { evaluate_avx(model, q, qd, ws) };
    }
    evaluate_baseline(model, q, qd, ws)
}

#[inline]
pub(super) fn accelerations(
    ws: &Workspace,
    model: &PassiveExo5,
    qd: &[f64; NQ],
    tau: &[f64; NL],
    force: &[f64; NL],
    qdd: &mut [f64; NQ],
) {
    #[cfg(target_arch = "x86_64")]
    if use_avx() {
        // SAFETY: the CPU has AVX (checked by use_avx).
        return unsafe { accelerations_avx(ws, model, qd, tau, force, qdd) };
    }
    accelerations_baseline(ws, model, qd, tau, force, qdd)
}

/// Both versions, for the test that they agree bit for bit.
#[cfg(test)]
pub(super) fn both(
    model: &PassiveExo5,
    q: &super::Coords,
    qd: &super::Coords,
    tau: &[f64; NL],
    force: &[f64; NL],
) -> Option<([f64; NQ], [f64; NQ])> {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx")
        && std::is_x86_feature_detected!("avx2")
        && std::is_x86_feature_detected!("fma")
    {
        let (q, qd) = (super::arr(q), super::arr(qd));
        let mut a = Workspace::default();
        let mut b = Workspace::default();
        evaluate_impl(model, q, qd, &mut a).ok()?;
        // SAFETY: the CPU has AVX.
        unsafe { evaluate_avx(model, q, qd, &mut b) }.ok()?;
        let mut qa = [0.0; NQ];
        let mut qb = [0.0; NQ];
        a.accelerations_impl(model, qd, tau, force, &mut qa);
        // SAFETY: as above.
        unsafe { accelerations_avx(&b, model, qd, tau, force, &mut qb) };
        return (a == b).then_some((qa, qb));
    }
    None
}
